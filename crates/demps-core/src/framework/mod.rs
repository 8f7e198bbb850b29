//! Solid frameworks (DESIGN §2): what acts on the solid-phase particles
//! (`Kind::Solid`) once the MPS step has moved them as a fluid of their own
//! density and viscosity. Each framework is the MPS step composed with one
//! of these:
//!
//! | framework | after the MPS step | module |
//! |---|---|---|
//! | `two-fluid` | nothing: phases interact through pressure and viscosity only (paper eqs 1–7, 14–16) | — |
//! | `dem-mps` | DEM contacts sub-cycled over the step on top of the MPS motion (eqs 21–24) | [`dem_mps`] |
//! | `rigid` | each body's particles projected onto a rigid motion (Koshizuka, Nobe & Oka 1998) | [`rigid`] |

pub mod dem_mps;
pub mod rigid;

pub use dem_mps::DemCoupling;
pub use rigid::{RigidBodies, RigidBody};

use crate::error::Result;
use crate::particles::Particles;
use crate::vector::Vector;

/// The solid model of a run.
#[derive(Default)]
pub enum Solids<const D: usize> {
    /// `fluid` and `two-fluid`.
    #[default]
    None,
    Dem(Box<DemCoupling<D>>),
    Rigid(RigidBodies<D>),
}

impl<const D: usize> Solids<D> {
    /// Act on the solid particles at the end of an MPS step of length `dt`
    /// that started from `start` (the positions r^n of every particle).
    pub fn after_step(&mut self, p: &mut Particles<D>, start: &[Vector<D>], dt: f64) -> Result<()> {
        match self {
            Solids::None => Ok(()),
            Solids::Dem(c) => c.after_step(p, start, dt),
            Solids::Rigid(b) => {
                b.after_step(p, dt);
                Ok(())
            }
        }
    }

    /// The particles were reordered: particle `old` is now at `new_index[old]`.
    pub fn renumber(&mut self, new_index: &[u32]) {
        let map = |v: &mut Vec<u32>| v.iter_mut().for_each(|i| *i = new_index[*i as usize]);
        match self {
            Solids::None => {}
            Solids::Dem(c) => map(&mut c.particle),
            Solids::Rigid(b) => b.bodies.iter_mut().for_each(|body| map(&mut body.particles)),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Solids::None => "none",
            Solids::Dem(_) => "dem",
            Solids::Rigid(_) => "rigid",
        }
    }
}
