//! Particle collision model (Koshizuka, Nobe & Oka 1998; Lee et al. 2011).
//!
//! Pairs closer than α l0 that approach each other exchange the momentum of
//! an inelastic collision with restitution e. It prevents the particle
//! clustering the explicit step can cause; momentum is conserved pairwise
//! (each side computes the same impulse from the pre-collision velocities).

use super::stencil::Stencil;
use crate::neighbour::NeighbourList;
use crate::particles::Kind;
use crate::vector::Vector;
use rayon::prelude::*;

/// Velocity change Δu_i of each fluid particle. Wall and dummy particles
/// are obstacles of infinite mass: a fluid particle that slips between two
/// wall particles still meets the dummy layers behind them.
pub fn collision_impulses<const D: usize>(
    pos: &[Vector<D>],
    vel: &[Vector<D>],
    kind: &[Kind],
    density: &[f64],
    nl: &NeighbourList<D>,
    distance: f64,
    restitution: f64,
    out: &mut [Vector<D>],
) {
    // Pairs closer than α l0: a stencil of that radius, coincident pairs
    // left out (no normal).
    let stencil = Stencil::new(distance);
    out.par_iter_mut().enumerate().for_each(|(i, du)| {
        *du = Vector::zero();
        if !kind[i].moves() || distance == 0.0 {
            return;
        }
        for &j in nl.of(i) {
            let j = j as usize;
            let r = pos[j] - pos[i];
            let d2 = r.norm_squared();
            if !stencil.within(d2) {
                continue;
            }
            let n = r * (1.0 / d2.sqrt());
            let vn = (vel[j] - vel[i]).dot(&n);
            if vn >= 0.0 {
                continue; // separating
            }
            let share = if kind[j].moves() { density[j] / (density[i] + density[j]) } else { 1.0 };
            *du += n * ((1.0 + restitution) * share * vn);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_pair_conserves_momentum_and_applies_restitution() {
        let pos = vec![Vector([0.0, 0.0]), Vector([0.4, 0.0])];
        let vel = vec![Vector([1.0, 0.0]), Vector([-1.0, 0.0])];
        let kind = vec![Kind::Fluid; 2];
        let rho = vec![1000.0, 3000.0];
        let mut nl = NeighbourList::default();
        nl.build(&pos, Vector([-1.0, -1.0]), Vector([1.0, 1.0]), 1.0);
        let mut du = vec![Vector::zero(); 2];
        collision_impulses(&pos, &vel, &kind, &rho, &nl, 0.5, 0.5, &mut du);
        let p_before = vel[0] * rho[0] + vel[1] * rho[1];
        let v: Vec<_> = (0..2).map(|i| vel[i] + du[i]).collect();
        let p_after = v[0] * rho[0] + v[1] * rho[1];
        assert!((p_after - p_before).norm() < 1e-12);
        // Relative normal velocity reversed and scaled by e.
        let rel = (v[1] - v[0])[0];
        assert!((rel - 0.5 * 2.0).abs() < 1e-12, "{rel}");
    }
}
