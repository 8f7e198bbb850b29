//! Normal spring and dashpot, eqs (22)–(23):
//! e_n(t) = e_n(t − δt) + k_n Δξ_n,  d_n = η_n ξ̇_n,  f_n = e_n + d_n.

use super::ContactState;
use crate::dem::material::PairLaw;

/// Add the normal displacement Δξ_n = u_n δt of the last sub-step to the
/// spring and to the accumulated ξ_n that eq. (24) tests.
#[inline]
pub fn accumulate<const D: usize>(s: &mut ContactState<D>, u_n: f64, dt: f64, law: &PairLaw) {
    let dxi = u_n * dt;
    s.xi_n += dxi;
    s.spring_n += law.kn * dxi;
}

/// f_n = e_n + η_n u_n; a non-cohesive contact with `no_tension` never pulls.
#[inline]
pub fn force<const D: usize>(s: &ContactState<D>, u_n: f64, law: &PairLaw) -> f64 {
    let f = s.spring_n + law.eta_n * u_n;
    if !s.bonded && law.no_tension {
        f.max(0.0)
    } else {
        f
    }
}
