//! Free-surface detection: which particles get the Dirichlet condition p = 0.

use crate::particles::Kind;
use rayon::prelude::*;

/// Number-density test (Koshizuka & Oka 1996): particle i is on the free surface
/// when n*_i < β n0. Dummies carry no pressure and are never flagged.
pub fn flag_by_number_density(kind: &[Kind], n: &[f64], beta: f64, n0: f64, out: &mut [bool]) {
    let limit = beta * n0;
    out.par_iter_mut().enumerate().for_each(|(i, s)| *s = kind[i].has_pressure() && n[i] < limit);
}
