//! The water's force on each surface wall (docs/physics.md §18.11): the
//! reaction of the wall terms by which the walls push the particles.
//!
//! A surface wall acts on particle i through its virtual sites j, each at
//! the mirror pressure p_j = p_i + ρ_i (g − a_w)·r_ij (docs/physics.md
//! §18.4). Read as pairs of the momentum-conserving gradient (CMPS,
//! Khayyer & Gotoh 2008), each site and the particle exchange
//! V (d/n0) (p_i + p_j) r_ij w_ij/r_ij² (V = l0^D, the particle's volume),
//! so the particle pushes the wall by
//! F_i = V (d/n0) [2 p_i Σ_wall w r/r² + ρ_i (Σ_wall w r⊗r/r²)(g − a_w)],
//! whichever gradient form moves the particles: the minimum-pressure form
//! subtracts p̂_i, a stabiliser that is not a force, and the gradient
//! correction C_i is left out, as it does not keep pairs antisymmetric
//! (with it the still tank's loads read 1.5 % and 2.8 % high instead of
//! 0.7 % and 2.2 %: §18.11). The viscous mirror gives the particle
//! m_i a_i = V (2d/(λ n0)) μ_i Σ_wall w (2 u_w − 2 u_i), and the wall the
//! opposite. Summed over the particles within reach, wall by wall (the
//! sites of two walls' overlap shared equally: `SurfaceWalls::terms_by_wall`),
//! in a fixed order, so that the same state gives the same bits.

use super::wall::{SurfaceWalls, MAX_NEAR};
use super::weights::WallTerms;
use crate::dem::kinematics::{moment, spin_add, Spin};
use crate::particles::Kind;
use crate::vector::Vector;
use rayon::prelude::*;

/// What the force reads of the step: the state at the pressure correction
/// (positions r*, where the wall terms were taken) and the gradient's pieces.
pub struct WallForceInput<'a, const D: usize> {
    pub pos: &'a [Vector<D>],
    pub kind: &'a [Kind],
    pub pressure: &'a [f64],
    pub density: &'a [f64],
    /// The velocities the viscous mirror acts on (u^n).
    pub vel: &'a [Vector<D>],
    /// Kinematic viscosity per particle.
    pub viscosity: &'a [f64],
    /// d/n0.
    pub d_n0: f64,
    /// The viscous coefficient 2d/(λ n0).
    pub visc_coeff: f64,
    pub gravity: Vector<D>,
    /// The particle volume l0^D.
    pub volume: f64,
}

/// Particles summed in one block, in order: the blocks in order after.
const BLOCK: usize = 1024;

/// The water's force on every wall of a run, as of its last step: one
/// entry per wall (planes, then shapes) [N per metre of depth in 2D, N in 3D].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallForces<const D: usize> {
    /// From the pressure gradient's wall terms.
    pub pressure: Vec<Vector<D>>,
    /// From the viscous term's no-slip mirror.
    pub viscous: Vec<Vector<D>>,
    /// The viscous force's moment about each shape's pivot where it stands
    /// (a free body's centroid), each particle's force taken at the
    /// particle; zero for the planes.
    pub viscous_moment: Vec<Spin>,
}

/// The pressure and viscous force of the water on every wall into `out`.
pub fn wall_forces<const D: usize>(walls: &SurfaceWalls<D>, c: &WallForceInput<D>, out: &mut WallForces<D>) {
    let n_walls = walls.count();
    let n_planes = walls.planes.len();
    let centres: Vec<Vector<D>> = walls.shapes.iter().map(|s| s.pivot + s.offset).collect();
    let blocks: Vec<Vec<(Vector<D>, Vector<D>, Spin)>> = (0..c.pos.len().div_ceil(BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut sum = vec![(Vector::zero(), Vector::zero(), [0.0; 3]); n_walls];
            let mut parts = [(0usize, WallTerms::zero()); MAX_NEAR];
            for i in b * BLOCK..((b + 1) * BLOCK).min(c.pos.len()) {
                if !c.kind[i].moves() {
                    continue;
                }
                let k = walls.terms_by_wall(&c.pos[i], &mut parts);
                for (w, t) in &parts[..k] {
                    let (fp, fv) = particle_on_wall(c, i, t);
                    let s = &mut sum[*w];
                    s.0 += fp;
                    s.1 += fv;
                    if *w >= n_planes {
                        spin_add(&mut s.2, &moment(&(c.pos[i] - centres[*w - n_planes]), &fv), 1.0);
                    }
                }
            }
            sum
        })
        .collect();
    let WallForces { pressure, viscous, viscous_moment } = out;
    pressure.clear();
    pressure.resize(n_walls, Vector::zero());
    viscous.clear();
    viscous.resize(n_walls, Vector::zero());
    viscous_moment.clear();
    viscous_moment.resize(n_walls, [0.0; 3]);
    for block in blocks {
        for (w, (fp, fv, mv)) in block.into_iter().enumerate() {
            pressure[w] += fp;
            viscous[w] += fv;
            spin_add(&mut viscous_moment[w], &mv, 1.0);
        }
    }
}

/// Particle i's pressure and viscous force on the wall whose terms at it
/// are `t` (module docs).
fn particle_on_wall<const D: usize>(c: &WallForceInput<D>, i: usize, t: &WallTerms<D>) -> (Vector<D>, Vector<D>) {
    let g = (t.grad * (2.0 * c.pressure[i]) + (t.moment_times(&c.gravity) - t.moment_a) * c.density[i]) * c.d_n0;
    let mu = c.density[i] * c.viscosity[i];
    let visc = (c.vel[i] * (-2.0 * t.visc0) + t.visc_u * 2.0) * (mu * c.visc_coeff);
    (g * c.volume, visc * -c.volume)
}
