//! Tangential spring and dashpot, eqs (22)–(23), and the Coulomb cap of
//! non-cohesive contacts (Cundall & Strack 1979):
//! e_s(t) = e_s(t − δt) + k_s Δξ_s,  d_s = η_s ξ̇_s,  f_s = e_s + d_s,
//! |f_s| ≤ μ f_n.
//!
//! Δξ_s is the tangential displacement of the contact points, including the
//! grains' rotation (the caller builds u from v and ω).

use crate::dem::material::PairLaw;
use crate::vector::Vector;

/// Turn the stored spring into the current tangent plane (the pair may have
/// rolled around each other), keeping its length, then add k_s u_t δt.
#[inline]
pub fn accumulate<const D: usize>(spring: &mut Vector<D>, n: &Vector<D>, u_t: &Vector<D>, dt: f64, law: &PairLaw) {
    let len = spring.norm();
    if len > 0.0 {
        let projected = *spring - *n * spring.dot(n);
        let plen = projected.norm();
        *spring = if plen > 0.0 { projected * (len / plen) } else { Vector::zero() };
    }
    *spring += *u_t * (law.ks * dt);
}

/// f_s = e_s + η_s u_t.
#[inline]
pub fn force<const D: usize>(spring: &Vector<D>, u_t: &Vector<D>, law: &PairLaw) -> Vector<D> {
    *spring + *u_t * law.eta_s
}

/// Sliding: when |f_s| > μ f_n the force is μ f_n along f_s, and the
/// spring is reset so that spring + dashpot gives exactly that force (the
/// spring then holds the tangential displacement at which sliding began).
#[inline]
pub fn coulomb_cap<const D: usize>(spring: &mut Vector<D>, f_s: &mut Vector<D>, u_t: &Vector<D>, f_n: f64, law: &PairLaw) {
    let cap = law.friction * f_n.max(0.0);
    let mag = f_s.norm();
    if mag > cap {
        let scaled = if mag > 0.0 { *f_s * (cap / mag) } else { Vector::zero() };
        *f_s = scaled;
        *spring = scaled - *u_t * law.eta_s;
    }
}
