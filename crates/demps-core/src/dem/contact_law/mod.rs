//! The contact law of Gotoh et al. (2003), eqs (21)–(24), assembled from
//! named parts the way LAMMPS GRANULAR or MercuryDPM build theirs:
//!
//! | part | equation | module |
//! |---|---|---|
//! | normal spring e_n(t) = e_n(t − δt) + k_n Δξ_n and dashpot d_n = η_n ξ̇_n | (22), (23) | [`normal`] |
//! | tangential spring e_s, dashpot d_s, Coulomb cap for non-cohesive contacts | (22), (23) | [`tangential`] |
//! | cohesion: tension until ξ_n < −0.1 (d_i + d_j)/2, then f_n = f_s = 0 | (24) | [`cohesion`] |
//! | force on i: −f_n n − f_s (eq. 21 written as vectors) | (21) | [`ContactForce::on_i`] |
//!
//! Sign conventions: n points from i to its partner j; u is the velocity of
//! i's contact point relative to j's; ξ_n grows as the pair approaches
//! (overlap positive, separation negative); f_n > 0 is compression.

pub mod cohesion;
pub mod normal;
pub mod tangential;

use super::kinematics::{moment, Spin};
use super::material::PairLaw;
use crate::vector::Vector;

/// Where a contact is at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactGeometry<const D: usize> {
    /// Unit normal from i to j.
    pub normal: Vector<D>,
    /// (d_i + d_j)/2 − |r_ij| (for a plane: d_i/2 − distance).
    pub overlap: f64,
    /// Distance from each centre to the contact point. For two grains the
    /// arms sum to |r_ij| (the contact point is mid-overlap), which makes
    /// the pair's torques balance its force couple exactly: angular
    /// momentum is conserved to round-off.
    pub arm_i: f64,
    pub arm_j: f64,
    /// (d_i + d_j)/2, the length eq. (24) scales with.
    pub mean_diameter: f64,
}

/// What a contact remembers between sub-steps and outer steps: eq. (23)'s
/// e_n(t − δt) and e_s(t − δt), the accumulated normal displacement ξ_n
/// that eq. (24) tests, and whether the contact is a cohesive bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactState<const D: usize> {
    /// The pair, by original ids (see [`pair_key`]): survives reordering.
    pub key: u64,
    pub spring_n: f64,
    pub spring_s: Vector<D>,
    pub xi_n: f64,
    pub bonded: bool,
}

/// Key of the pair of ids a and b, the same for (a, b) and (b, a).
#[inline]
pub fn pair_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

/// The two ids of a key, smaller first.
#[inline]
pub fn key_ids(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, key as u32)
}

/// Forces of one contact (eq. 22): normal magnitude and tangential vector.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce<const D: usize> {
    /// f_n = e_n + d_n; > 0 compression, < 0 tension (bonds only).
    pub normal: f64,
    /// f_s = e_s + d_s, along i's tangential motion relative to j.
    pub tangential: Vector<D>,
}

impl<const D: usize> ContactForce<D> {
    /// Force on i (eq. 21): −f_n n − f_s; j receives the opposite.
    #[inline]
    pub fn on_i(&self, n: &Vector<D>) -> Vector<D> {
        -(*n * self.normal + self.tangential)
    }
    /// Torques on i and on j about their centres.
    #[inline]
    pub fn torques(&self, g: &ContactGeometry<D>) -> (Spin, Spin) {
        // Both contact arms see −f_s (i at +arm_i n, j at −arm_j n with +f_s).
        let ti = moment(&(g.normal * g.arm_i), &(-self.tangential));
        let tj = moment(&(g.normal * g.arm_j), &(-self.tangential));
        (ti, tj)
    }
}

/// Result of evaluating a contact for one sub-step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// In contact (touching, or a bond under tension).
    Active,
    /// The grains have parted (non-cohesive, or a broken bond): forget it.
    Separated,
    /// Eq. (24) broke the bond in this sub-step; `tension` is the normal
    /// force [N] it carried just before.
    Broke { tension: f64 },
}

/// A contact that begins now, at overlap δ > 0: the springs start from the
/// overlap already reached, e_n = k_n δ, ξ_n = δ, e_s = 0.
pub fn begin<const D: usize>(key: u64, g: &ContactGeometry<D>, law: &PairLaw) -> ContactState<D> {
    ContactState { key, spring_n: law.kn * g.overlap, spring_s: Vector::zero(), xi_n: g.overlap, bonded: law.cohesion }
}

/// A cohesive bond between grains that are (about) touching at start-up:
/// the springs start from the overlap, which may be a small gap.
pub fn bond<const D: usize>(key: u64, g: &ContactGeometry<D>, law: &PairLaw) -> ContactState<D> {
    ContactState { bonded: true, ..begin(key, g, law) }
}

/// Advance a contact by one sub-step of length `dt` and return its forces.
/// `u` is the relative contact-point velocity of the last drift: its
/// displacement feeds the springs (eq. 23) and it feeds the dashpots
/// (symplectic Euler; see the collision test for what that costs).
/// `fresh`: the contact was begun at this instant, so its springs already
/// hold the displacement; its dashpots are weighted by the part of the
/// sub-step's impulse interval [t − δt/2, t + δt/2] that the pair has been in
/// contact, ½ + δ/(u_n δt) (the contact began during the last drift).
/// Without the weight the restitution at δt = t_c/50 depends by up to
/// ±3 % on where in a sub-step the grains touch. A contact that may pull
/// (not cohesive, not `no_tension`) and parts before t + δt/2 is weighted
/// likewise; one that parts later keeps an error of up to ζ ω_n δt (the
/// pull of its dashpot over the rest of an interval). With `no_tension`
/// the force falls to zero continuously at parting and needs no weight.
#[inline]
pub fn evaluate<const D: usize>(
    state: &mut ContactState<D>,
    g: &ContactGeometry<D>,
    u: &Vector<D>,
    dt: f64,
    law: &PairLaw,
    fresh: bool,
) -> (ContactForce<D>, Outcome) {
    let n = &g.normal;
    let mut rate = *u;
    if fresh {
        let approach = u.dot(n);
        if approach > 0.0 {
            rate = rate * (0.5 + g.overlap / (approach * dt)).clamp(0.5, 1.5);
        }
    }
    let rate_n = rate.dot(n);
    let rate_t = rate - *n * rate_n;
    let previous_normal = state.spring_n + law.eta_n * rate_n;
    if !fresh {
        let u_n = u.dot(n);
        normal::accumulate(state, u_n, dt, law);
        tangential::accumulate(&mut state.spring_s, n, &(*u - *n * u_n), dt, law);
    }
    if state.bonded {
        if cohesion::breaks(state.xi_n, g.mean_diameter, law.break_strain) {
            return (ContactForce::default(), Outcome::Broke { tension: -previous_normal });
        }
    } else if g.overlap <= 0.0 {
        return (ContactForce::default(), Outcome::Separated);
    }
    let mut f_n = normal::force(state, rate_n, law);
    let mut f_s = tangential::force(&state.spring_s, &rate_t, law);
    if !state.bonded {
        tangential::coulomb_cap(&mut state.spring_s, &mut f_s, &rate_t, f_n, law);
        if !law.no_tension && rate_n < 0.0 {
            // The pair parts at t + δ/|u_n|; if that is before the end of
            // this sub-step's impulse interval, only the time in contact
            // carries the force.
            let w = 0.5 + g.overlap / (-rate_n * dt);
            if w < 1.0 {
                f_n *= w;
                f_s = f_s * w;
            }
        }
    }
    (ContactForce { normal: f_n, tangential: f_s }, Outcome::Active)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::material::{ContactMaterial, PairLaw};

    fn geom(overlap: f64) -> ContactGeometry<2> {
        ContactGeometry { normal: Vector([1.0, 0.0]), overlap, arm_i: 0.005, arm_j: 0.005, mean_diameter: 0.01 }
    }

    #[test]
    fn incremental_normal_spring_matches_the_overlap_head_on() {
        let law = PairLaw::mix(&ContactMaterial::mud(), &ContactMaterial::mud());
        let mut s = begin(1, &geom(1e-5), &law);
        // Approach at 0.1 m/s for 10 sub-steps of 1e-6 s: overlap +1e-6.
        for _ in 0..10 {
            evaluate(&mut s, &geom(1.1e-5), &Vector([0.1, 0.0]), 1e-6, &law, false);
        }
        assert!((s.xi_n - 1.1e-5).abs() < 1e-19);
        assert!((s.spring_n - law.kn * 1.1e-5).abs() < 1e-12);
    }

    #[test]
    fn a_bond_holds_tension_until_ten_percent_separation() {
        let law = PairLaw::mix(&ContactMaterial::mud(), &ContactMaterial::mud());
        let mut s = bond(1, &geom(0.0), &law);
        // Separate at 1 m/s (u_n = −1): ξ_n falls by 1e-6 per sub-step.
        let mut broke_at = None;
        for k in 1..=2000 {
            let (f, out) = evaluate(&mut s, &geom(-(k as f64) * 1e-6), &Vector([-1.0, 0.0]), 1e-6, &law, false);
            match out {
                Outcome::Active => assert!(f.normal < 0.0, "a stretched bond pulls"),
                Outcome::Broke { tension } => {
                    assert!(tension > 0.0);
                    broke_at = Some(k);
                    break;
                }
                Outcome::Separated => panic!("a bond does not separate before breaking"),
            }
        }
        // 0.1 × 0.01 m = 1e-3 m = 1000 sub-steps; breaks on the first step
        // beyond (1000 or 1001, depending on how the sum of 1e-6 rounds).
        let k = broke_at.expect("the bond must break");
        assert!(k == 1000 || k == 1001, "broke at sub-step {k}");
    }

    #[test]
    fn coulomb_caps_a_frictional_contact_and_not_a_bond() {
        let mut m = ContactMaterial::mud();
        m.cohesion = false;
        let law = PairLaw::mix(&m, &m);
        let g = geom(1e-5);
        let mut s = begin(1, &g, &law);
        let mut last = ContactForce::default();
        for _ in 0..1000 {
            last = evaluate(&mut s, &g, &Vector([0.0, 1.0]), 1e-6, &law, false).0;
        }
        assert!((last.tangential.norm() - law.friction * last.normal).abs() < 1e-9 * last.normal);
        let mut b = bond(1, &g, &law);
        for _ in 0..1000 {
            last = evaluate(&mut b, &g, &Vector([0.0, 1.0]), 1e-6, &law, false).0;
        }
        assert!(last.tangential.norm() > 2.0 * law.friction * last.normal);
    }
}
