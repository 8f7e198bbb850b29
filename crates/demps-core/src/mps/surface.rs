//! Free-surface detection: which particles get the Dirichlet condition p = 0.

use super::operators::for_each_weighted;
use crate::neighbour::NeighbourList;
use crate::particles::Kind;
use crate::vector::Vector;
use rayon::prelude::*;

/// Number-density test (Koshizuka & Oka 1996): particle i is on the free surface
/// when n*_i < β n0. Dummies carry no pressure and are never flagged.
pub fn flag_by_number_density(kind: &[Kind], n: &[f64], beta: f64, n0: f64, out: &mut [bool]) {
    let limit = beta * n0;
    out.par_iter_mut().enumerate().for_each(|(i, s)| *s = kind[i].has_pressure() && n[i] < limit);
}

/// Asymmetry test (Khayyer, Gotoh & Shao 2009): a particle with
/// n*_i < β n0 is on the surface only if the weighted centroid of its
/// neighbours, Σ w_ij r_ij / Σ w_ij, lies more than `offset` [m] away; a
/// thinned but symmetric neighbourhood is interior. Isolated particles are
/// on the surface.
#[allow(clippy::too_many_arguments)]
pub fn flag_by_asymmetry<const D: usize>(
    pos: &[Vector<D>],
    kind: &[Kind],
    n: &[f64],
    nl: &NeighbourList<D>,
    re: f64,
    beta: f64,
    n0: f64,
    offset: f64,
    out: &mut [bool],
) {
    let limit = beta * n0;
    out.par_iter_mut().enumerate().for_each(|(i, s)| {
        *s = false;
        if !kind[i].has_pressure() || n[i] >= limit {
            return;
        }
        let (mut c, mut sw) = (Vector::<D>::zero(), 0.0);
        for_each_weighted(i, pos, nl, re, |_, r, _, w| {
            c += r * w;
            sw += w;
        });
        *s = sw == 0.0 || (c * (1.0 / sw)).norm() > offset;
    });
}
