//! The MPS differential operators as particle interaction models.
//!
//! Each loops over the shared neighbour list, computes the weight from the
//! current positions and skips pairs beyond its own radius, so one list
//! (built with the largest radius plus a skin) serves all of them.

use super::kernel::weight;
use crate::neighbour::NeighbourList;
use crate::particles::Kind;
use crate::vector::Vector;
use rayon::prelude::*;

/// n_i = Σ_{j≠i} w(|r_ij|, re) over all particles, dummies included
/// (Koshizuka & Oka 1996; weight of paper eq. 13). Dummies have no neighbour list and get n = 0: their
/// number density is never used.
pub fn number_density<const D: usize>(pos: &[Vector<D>], nl: &NeighbourList<D>, re: f64, out: &mut [f64]) {
    out.par_iter_mut().enumerate().for_each(|(i, n)| {
        let mut s = 0.0;
        for &j in nl.of(i) {
            s += weight((pos[j as usize] - pos[i]).norm(), re);
        }
        *n = s;
    });
}

/// Viscous acceleration of fluid particles (paper eq. 10,
/// with per-particle viscosity as in the two-fluid eqs 14–16):
/// a_i = (2d/(λ n0)) Σ_j (μ_ij/ρ_i)(u_j − u_i) w_ij, μ = ρν and μ_ij the
/// harmonic mean. Walls take part with u = 0 (no slip); dummies do not.
#[allow(clippy::too_many_arguments)]
pub fn viscous_acceleration<const D: usize>(
    pos: &[Vector<D>],
    vel: &[Vector<D>],
    kind: &[Kind],
    density: &[f64],
    viscosity: &[f64],
    nl: &NeighbourList<D>,
    re: f64,
    coeff: f64,
    out: &mut [Vector<D>],
) {
    out.par_iter_mut().enumerate().for_each(|(i, a)| {
        *a = Vector::zero();
        if !kind[i].moves() {
            return;
        }
        let mu_i = density[i] * viscosity[i];
        for &j in nl.of(i) {
            let j = j as usize;
            if !kind[j].has_pressure() {
                continue;
            }
            let w = weight((pos[j] - pos[i]).norm(), re);
            if w == 0.0 {
                continue;
            }
            let mu_j = density[j] * viscosity[j];
            let mu_ij = harmonic_mean(mu_i, mu_j);
            *a += (vel[j] - vel[i]) * (mu_ij * w);
        }
        *a = *a * (coeff / density[i]);
    });
}

/// 2ab/(a + b), 0 when either is 0 (an inviscid phase stays inviscid).
#[inline]
pub fn harmonic_mean(a: f64, b: f64) -> f64 {
    if a + b > 0.0 {
        2.0 * a * b / (a + b)
    } else {
        0.0
    }
}

/// Minimum-pressure gradient of fluid particles (Koshizuka & Oka 1996; paper
/// eq. 9 with p_i replaced by p̂_i = min over neighbours within re):
/// ⟨∇p⟩_i = (d/n0) Σ_j (p_j − p̂_i) r_ij w_ij / |r_ij|².
/// Every term is repulsive, which is what keeps standard MPS stable.
pub fn pressure_gradient<const D: usize>(
    pos: &[Vector<D>],
    kind: &[Kind],
    pressure: &[f64],
    nl: &NeighbourList<D>,
    re: f64,
    coeff: f64,
    out: &mut [Vector<D>],
) {
    out.par_iter_mut().enumerate().for_each(|(i, g)| {
        *g = Vector::zero();
        if !kind[i].moves() {
            return;
        }
        let mut p_min = pressure[i];
        for &j in nl.of(i) {
            let j = j as usize;
            if kind[j].has_pressure() && (pos[j] - pos[i]).norm() < re {
                p_min = p_min.min(pressure[j]);
            }
        }
        for &j in nl.of(i) {
            let j = j as usize;
            if !kind[j].has_pressure() {
                continue;
            }
            let r = pos[j] - pos[i];
            let d2 = r.norm_squared();
            let w = weight(d2.sqrt(), re);
            if w == 0.0 {
                continue;
            }
            *g += r * ((pressure[j] - p_min) * w / d2);
        }
        *g = *g * coeff;
    });
}
