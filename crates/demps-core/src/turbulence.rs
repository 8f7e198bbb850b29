//! Sub-particle-scale (SPS) turbulence (Gotoh, Shibahara & Sakai 2001;
//! docs/physics.md §21): a Smagorinsky eddy viscosity over the particle
//! spacing,
//!
//!   ν_t,i = (C_s Δ)² √(2 e_ab e_ab)_i,
//!
//! e the strain rate of `mps::strain_rate` (the mixture model's operator:
//! the corrected gradient, exact for linear fields on disordered
//! particles, so ν_t = 0 in a rigid motion), C_s the Smagorinsky constant
//! (`scheme.sps_smagorinsky`) and Δ the filter width
//! (`scheme.sps_filter_width` × l0). The SPS stress τ = 2 ρ ν_t e enters the
//! momentum equation as an additive viscosity, by the same path as a
//! rheology's apparent viscosity: its divergence
//!
//!   ∇·(2 μ_t e) = ∇·(μ_t ∇u) + (∇u)ᵀ·∇μ_t,   μ_t = ρ ν_t,
//!
//! is the pairwise viscous term (explicit or implicit, `scheme.viscosity_solve`)
//! with ν + ν_t in place of ν, and the transpose term of
//! `rheology::field::add_transpose_term`. The isotropic part −(2/3) ρ k δ
//! of the SPS stress is left in the pressure: its divergence is a
//! gradient, which the incompressible pressure takes up.
//!
//! Wall treatment: wall particles carry no eddy viscosity (their strain
//! rate is not computed), so the viscous pair of a fluid particle and a
//! wall particle takes the harmonic mean of μ_i + μ_t,i and the wall's
//! molecular μ, at most twice the latter: the eddy viscosity is damped to
//! the molecular one across the wall pair (no wall function). A surface
//! wall's mirror particle is the image of i and takes i's μ + μ_t. The
//! strain rate sees wall particles with their velocity (no slip) and does
//! not see wall planes (as the mixture's, §20.5).
//!
//! No state: ν_t is evaluated at r^n, u^n every step.

use crate::mps::operators::gradient_correction;
use crate::mps::strain_rate::{shear_rate, velocity_gradient, VelocityGradient};
use crate::neighbour::NeighbourList;
use crate::particles::Particles;
use crate::rheology::field::add_transpose_term;
use crate::vector::Vector;
use rayon::prelude::*;

/// ν_t = (C_s Δ)² γ̇ of a velocity gradient, γ̇ = √(2 e_ab e_ab).
#[inline]
pub fn smagorinsky_viscosity<const D: usize>(g: &VelocityGradient<D>, smagorinsky: f64, filter_width: f64) -> f64 {
    let l = smagorinsky * filter_width;
    l * l * shear_rate(g)
}

/// The eddy viscosity of a step and its work arrays (storage order).
#[derive(Clone, Debug, Default)]
pub struct EddyViscosity<const D: usize> {
    correction: Vec<[Vector<D>; D]>,
    gradient: Vec<VelocityGradient<D>>,
    /// ν_t [m²/s] of each particle (0 for those that do not move).
    pub eddy: Vec<f64>,
    /// ν + ν_t: what the viscous term reads.
    pub effective: Vec<f64>,
    /// μ_t = ρ ν_t, and its gradient (transpose term).
    mu: Vec<f64>,
    grad_mu: Vec<Vector<D>>,
}

impl<const D: usize> EddyViscosity<D> {
    /// At r, u: ∇u over the radius `re` (corrected), ν_t of every moving
    /// particle, ν + ν_t into `effective`. `filter_width` in metres.
    pub fn evaluate(&mut self, p: &Particles<D>, nl: &NeighbourList<D>, re: f64, n0: f64, smagorinsky: f64, filter_width: f64) {
        let n = p.len();
        self.correction.resize(n, [Vector::zero(); D]);
        self.gradient.resize(n, [Vector::zero(); D]);
        self.eddy.resize(n, 0.0);
        self.effective.resize(n, 0.0);
        self.mu.resize(n, 0.0);
        gradient_correction(&p.pos, &p.kind, nl, re, n0, &[], &mut self.correction);
        velocity_gradient(&p.pos, &p.vel, &p.kind, nl, re, n0, &self.correction, &mut self.gradient);
        let g = &self.gradient;
        let (kind, nu, rho) = (&p.kind, &p.viscosity, &p.density);
        (&mut self.eddy, &mut self.effective, &mut self.mu).into_par_iter().enumerate().for_each(|(i, (t, e, m))| {
            *t = if kind[i].moves() { smagorinsky_viscosity(&g[i], smagorinsky, filter_width) } else { 0.0 };
            *e = nu[i] + *t;
            *m = rho[i] * *t;
        });
    }

    /// acc += (1/ρ)(∇u)ᵀ·∇μ_t for the moving particles (after `evaluate`,
    /// at the same positions), ∇μ_t within the particle's own phase (moving
    /// neighbours of its density; elsewhere μ_t,j is taken as μ_t,i).
    pub fn add_transpose_term(&mut self, p: &Particles<D>, nl: &NeighbourList<D>, re: f64, n0: f64, acc: &mut [Vector<D>]) {
        let (kind, rho) = (&p.kind, &p.density);
        let moving = |i: usize| kind[i].moves();
        let same = |i: usize, j: usize| kind[j].moves() && rho[j] == rho[i];
        add_transpose_term(p, nl, re, n0, &self.correction, &self.gradient, &self.mu, moving, same, &mut self.grad_mu, acc);
    }
}

/// ν_t of a set of fluid particles at positions `pos` with velocities
/// `vel` (lattice spacing `l0`, gradient radius `re` [m]): the model on a
/// particle set of the caller's (the validation's exactness checks).
pub fn eddy_viscosity_of<const D: usize>(pos: Vec<Vector<D>>, vel: Vec<Vector<D>>, l0: f64, re: f64, smagorinsky: f64, filter_width: f64) -> Vec<f64> {
    let n = pos.len();
    let p = Particles { pos, vel, kind: vec![crate::particles::Kind::Fluid; n], density: vec![1.0; n], viscosity: vec![0.0; n], ..Default::default() };
    let lo: Vector<D> = Vector(std::array::from_fn(|k| p.pos.iter().map(|x| x[k]).fold(f64::INFINITY, f64::min) - re));
    let hi: Vector<D> = Vector(std::array::from_fn(|k| p.pos.iter().map(|x| x[k]).fold(f64::NEG_INFINITY, f64::max) + re));
    let mut nl = NeighbourList::default();
    nl.build(&p.pos, lo, hi, re * (1.0 + 1e-9));
    let n0 = crate::mps::kernel::LatticeReference::compute::<D>(l0, re).n0;
    let mut e = EddyViscosity::default();
    e.evaluate(&p, &nl, re, n0, smagorinsky, filter_width);
    e.eddy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mps::kernel::LatticeReference;
    use crate::mps::operators::tests::lattice;
    use crate::particles::Kind;

    /// A (2m+1)^D lattice of spacing l0, every particle moved at random by
    /// up to ±15 % of l0, with u = A x + b.
    fn cloud<const D: usize>(a: [[f64; D]; D], b: Vector<D>) -> (Particles<D>, NeighbourList<D>, f64, f64, f64) {
        let l0 = 0.01;
        let mut s = 987654321u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut pos = lattice::<D>(4, l0);
        for v in pos.iter_mut() {
            for k in 0..D {
                v[k] += 0.3 * l0 * rnd();
            }
        }
        let n = pos.len();
        let vel = pos.iter().map(|x| b + Vector(std::array::from_fn(|r| (0..D).map(|c| a[r][c] * x[c]).sum()))).collect();
        let p = Particles { pos, vel, kind: vec![Kind::Fluid; n], density: vec![1000.0; n], viscosity: vec![1e-6; n], ..Default::default() };
        let mut nl = NeighbourList::default();
        nl.build(&p.pos, Vector([-0.1; D]), Vector([0.1; D]), 3.0 * l0);
        let re = 2.1 * l0;
        let n0 = LatticeReference::compute::<D>(l0, re).n0;
        (p, nl, l0, re, n0)
    }

    /// The particles whose stencil lies inside the cloud.
    fn interior<const D: usize>(p: &Particles<D>, l0: f64, re: f64) -> Vec<usize> {
        (0..p.len()).filter(|&i| (0..D).all(|k| p.pos[i][k].abs() < 4.0 * l0 - re - 0.2 * l0)).collect()
    }

    fn check_rigid_motion<const D: usize>() {
        // Rigid rotation (antisymmetric A) plus a translation: e = 0.
        let a: [[f64; D]; D] = std::array::from_fn(|r| std::array::from_fn(|c| (c as f64 - r as f64) * (1.5 + r as f64 + c as f64)));
        let b = Vector(std::array::from_fn(|k| 0.7 - 0.4 * k as f64));
        let (p, nl, l0, re, n0) = cloud::<D>(a, b);
        let mut e = EddyViscosity::default();
        e.evaluate(&p, &nl, re, n0, 0.12, l0);
        let inside = interior(&p, l0, re);
        assert!(inside.len() >= 9);
        // ν_t of a shear of rate 1 over the same Δ is 1.44e-6: compare
        // with round-off of the gradient (|A| l0 / l0 ~ 10 1/s).
        for &i in &inside {
            assert!(e.eddy[i] < 1e-12 * 1.44e-6 * 1e3, "D = {D}: ν_t[{i}] = {}", e.eddy[i]);
            assert_eq!(e.effective[i], p.viscosity[i] + e.eddy[i]);
        }
        // Pure translation: ν_t = 0 exactly (u_j − u_i = 0 to the bit).
        let (p, nl, ..) = cloud::<D>([[0.0; D]; D], b);
        e.evaluate(&p, &nl, re, n0, 0.12, l0);
        assert!(e.eddy.iter().all(|&x| x == 0.0), "D = {D}");
    }

    #[test]
    fn the_eddy_viscosity_vanishes_in_rigid_motion_on_disordered_particles_2d_3d() {
        check_rigid_motion::<2>();
        check_rigid_motion::<3>();
    }

    fn check_simple_shear<const D: usize>() {
        // u = (γ̇ y, 0[, 0]): γ̇ = √(2 e:e) = γ̇, ν_t = (C_s Δ)² γ̇.
        let rate = 3.0;
        let mut a = [[0.0; D]; D];
        a[0][1] = rate;
        let (p, nl, l0, re, n0) = cloud::<D>(a, Vector::zero());
        let (cs, delta) = (0.15, 1.5 * l0);
        let mut e = EddyViscosity::default();
        e.evaluate(&p, &nl, re, n0, cs, delta);
        let exact = (cs * delta).powi(2) * rate;
        for &i in &interior(&p, l0, re) {
            assert!((e.eddy[i] - exact).abs() < 1e-10 * exact, "D = {D}: ν_t[{i}] = {} vs {exact}", e.eddy[i]);
        }
        // A uniform ν_t: the transpose term vanishes (to round-off).
        let mut acc = vec![Vector::<D>::zero(); p.len()];
        e.add_transpose_term(&p, &nl, re, n0, &mut acc);
        for &i in &interior(&p, l0, 2.0 * re) {
            assert!(acc[i].norm() < 1e-8 * rate * exact / l0, "D = {D}: {:?}", acc[i]);
        }
    }

    #[test]
    fn the_eddy_viscosity_of_a_simple_shear_is_analytic_2d_3d() {
        check_simple_shear::<2>();
        check_simple_shear::<3>();
    }

    /// The steady SPS channel of `rows` particles across: walls at ±H, a
    /// body force g, ν = 1e-6 m²/s and ν_t = L² |u'| with L = C_s Δ fixed
    /// in metres, against the closed form: the stress ρ g |y| = ρ (ν + L²
    /// |u'|) |u'| gives |u'| = (√(ν² + 4 L² g |y|) − ν)/(2 L²), and u(y)
    /// its integral from the wall.
    pub(crate) fn sps_channel(rows: usize) -> (f64, f64) {
        use crate::rheology::channel::Channel;
        use crate::rheology::Rheology;
        use crate::scheme::Scheme;
        let (h, g, nu, cs, delta) = (0.05, 1e-3, 1e-6, 0.12, 0.005);
        let law = Rheology::PowerLaw { consistency: 1000.0 * nu, index: 1.0, min_shear_rate: 1e-3 };
        let c = Channel { half_width: h, rows, density: 1000.0, body_force: g, law, dt: 100.0, max_steps: 5000, tolerance: 1e-11, scheme: Scheme::modern(), mirror_walls: true, eddy: Some((cs, delta)) };
        let p = c.solve().unwrap();
        let l2 = (cs * delta).powi(2);
        let (a, b) = (nu * nu, 4.0 * l2 * g);
        let exact = |y: f64| ((2.0 / (3.0 * b)) * ((a + b * h).powf(1.5) - (a + b * y.abs()).powf(1.5)) - nu * (h - y.abs())) / (2.0 * l2);
        let (mut e2, mut x2) = (0.0, 0.0);
        for (y, u) in p.y.iter().zip(&p.u) {
            e2 += (u - exact(*y)).powi(2);
            x2 += exact(*y).powi(2);
        }
        let laminar = g * h * h / (2.0 * nu);
        ((e2 / x2).sqrt(), p.u.iter().cloned().fold(0.0, f64::max) / laminar)
    }

    #[test]
    fn a_channel_with_the_eddy_viscosity_meets_its_mixing_length_profile() {
        // Measured: 1.19 % and 0.30 % (second order); the eddy viscosity
        // holds the peak at 27 % of the laminar g H²/(2ν).
        let (coarse, ratio) = sps_channel(20);
        let (fine, _) = sps_channel(40);
        assert!(coarse < 0.02 && fine < 0.005 && fine < 0.4 * coarse, "{coarse} {fine}");
        assert!(ratio < 0.3, "{ratio}");
    }
}
