//! Solid frameworks (docs/physics.md §16): what acts on the solid-phase
//! particles (`Kind::Solid`), which the MPS step moves as a fluid of their
//! own density and viscosity. Each framework is the MPS step composed with
//! one [`SolidModel`]:
//!
//! | framework | what the model does | module |
//! |---|---|---|
//! | `fluid`, `two-fluid` | nothing ([`NoSolids`]): phases interact through pressure and viscosity only (paper eqs 1–7, 14–16) | — |
//! | `dem-mps` | after the step: DEM contacts sub-cycled over the step on top of the MPS motion (eqs 21–24) | [`dem_mps`] |
//! | `rigid` | after the step: each body's particles projected onto a rigid motion (Koshizuka, Nobe & Oka 1998) | [`rigid`] |
//! | `mixture` | before the viscous term: each material's apparent viscosity μ_app(γ̇) (Bingham, power law; eqs 17–20), then the stress divergence's transpose term | [`mixture`] |
//!
//! Beside them: the grains' spin in their viscous pairs with the water and
//! the water's torque on them (`dem-mps` with `dem.rotation_coupling`,
//! [`grain_spin`]), and its validation, circular Couette flow ([`couette`]).
//!
//! The hooks of one step, in the order the integrator calls them
//! (`solver` module docs):
//!
//! 1. [`SolidModel::before_explicit`] at r^n, u^n, before the viscous term;
//! 2. [`SolidModel::add_acceleration`] after the viscous term, before u*, r*;
//! 3. [`SolidModel::before_pressure`] at u*, r* with n* and the surface flags, before the source and matrix;
//!    after the solve, [`SolidModel::given_pressures`] may give pressures of its own, and the PPE is solved again with them;
//! 4. [`SolidModel::after_pressure`] with the new pressure, before the correction;
//! 5. [`SolidModel::after_step`] after the correction and shifting, before the clock advances.
//!
//! A model also keeps its particle indices through a reordering of the
//! storage ([`SolidModel::renumber`]) and saves and restores its own part of
//! the state ([`SolidModel::save_state`], after every other part).

pub mod contact_film;
pub mod couette;
pub mod dem_mps;
pub mod grain_spin;
pub mod mixture;
pub mod rigid;

pub use dem_mps::DemCoupling;
pub use mixture::Mixture;
pub use rigid::{Motion, RigidBodies, RigidBody};

use crate::boundary::SurfaceWalls;
use crate::error::Result;
use crate::neighbour::NeighbourList;
use crate::params::Params;
use crate::particles::Particles;
use crate::state::State;
use crate::vector::Vector;
use std::any::Any;

/// What a hook sees of the step. A hook may change any particle field; a
/// model that changes positions between the hooks must keep within the
/// neighbour list's skin (the operators use the list as it is).
pub struct StepView<'a, const D: usize> {
    pub particles: &'a mut Particles<D>,
    /// The list the step's operators use: every pair within the largest
    /// radius + skin at or near the current positions (at r^n for hooks 1–2,
    /// r* for 3–4; at hook 5 the correction and shifting have moved the
    /// particles since).
    pub neighbours: &'a NeighbourList<D>,
    /// r^n and u^n, where the step started.
    pub start_pos: &'a [Vector<D>],
    pub start_vel: &'a [Vector<D>],
    pub params: &'a Params<D>,
    /// Static walls as planes, or None (wall particles, or no walls).
    pub walls: Option<&'a SurfaceWalls<D>>,
    /// n0, the number density of the initial lattice (weight eq. 13).
    pub n0: f64,
    /// Time at the start of the step, and the step's length [s].
    pub time: f64,
    pub dt: f64,
}

/// A solid model: what a framework does in the MPS step. Every hook does
/// nothing unless the model says otherwise. A hook's error ends the step:
/// at hooks 1–4 the particles are put back at r^n, u^n and the clock stays
/// (a field other than r and u that a hook changed is the model's to put
/// back); at hook 5 the step ends as it is, so that the run's clock and the
/// failure agree.
pub trait SolidModel<const D: usize>: AsAny + Send + Sync {
    /// The name the binding reports ("none", "dem", "rigid").
    fn name(&self) -> &'static str;

    /// Installed on a run (`Simulation::set_solids`): mark in the particles
    /// what the MPS step must know of the model (rigid: `Particles::body`).
    fn attach(&mut self, _p: &mut Particles<D>) {}

    /// Hook 1, at r^n, u^n: e.g. change a viscosity or a density.
    fn before_explicit(&mut self, _s: &mut StepView<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Hook 2: add a force per unit mass to `acc`, the explicit-stage
    /// acceleration (the viscous term; gravity is added after).
    fn add_acceleration(&mut self, _s: &mut StepView<'_, D>, _acc: &mut [Vector<D>]) -> Result<()> {
        Ok(())
    }

    /// Hook 3, at u*, r*: before the PPE's source and matrix.
    fn before_pressure(&mut self, _s: &mut StepView<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Between hooks 3 and 4, with the pressure of a first solve: the
    /// pressures the model gives in advance (`fixed[i]`, NaN where the PPE
    /// solves for it; `fixed` comes sized to the particles, all NaN). True
    /// if it gave any: the PPE is then solved again with them as Dirichlet
    /// values (rigid: the film under a body resting on a wall).
    fn given_pressures(&mut self, _s: &StepView<'_, D>, _fixed: &mut [f64]) -> Result<bool> {
        Ok(false)
    }

    /// Whether the model may give pressures (`given_pressures`): the step
    /// skips the hook and its buffer when not.
    fn gives_pressures(&self) -> bool {
        false
    }

    /// Hook 4: the pressure is solved, the correction not yet applied.
    fn after_pressure(&mut self, _s: &mut StepView<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Hook 5: the MPS step is done (u^{n+1}, r^{n+1} of the fluid).
    fn after_step(&mut self, _s: &mut StepView<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Whether the model sets every moving particle's viscosity each step
    /// from a rheology (hook 1): wall particles, which have none, then take
    /// the moving particle's μ in the viscous term
    /// (`mps::operators::pair_viscosity`).
    fn sets_viscosity(&self) -> bool {
        false
    }

    /// DEM pair evaluations of the last step (`StepStats::dem_contact_updates`).
    fn contact_updates(&self) -> u64 {
        0
    }

    /// The longest next step the model is stable at (explicit DEM sub-steps);
    /// an adaptive Δt stays below it (`solver::timestep`).
    fn max_dt(&self) -> f64 {
        f64::INFINITY
    }

    /// The particles were reordered: particle `old` is now at `new_index[old]`.
    fn renumber(&mut self, _new_index: &[u32]) {}

    /// Append the model's arrays to the state (`crate::state`).
    fn save_state(&self, _s: &mut State) {}

    /// Take the model's arrays from `s`, checked against the model rebuilt
    /// from the case and a run of `n_particles`; nothing changes on error.
    fn restore_state(&mut self, _s: &State, _n_particles: usize) -> Result<()> {
        Ok(())
    }
}

/// The model as `Any`, so that a caller that knows a framework reaches its
/// own type (`Simulation::solid_model`). Implemented for every type.
pub trait AsAny: Any {
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// No solid model: the frameworks `fluid` and `two-fluid`.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoSolids;

impl<const D: usize> SolidModel<D> for NoSolids {
    fn name(&self) -> &'static str {
        "none"
    }
}
