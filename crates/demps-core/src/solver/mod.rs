//! The MPS time step (Koshizuka & Oka 1996; Gotoh et al. 2003, section 2)
//! as a sequence of named phases. `Simulation::step_with` calls them in
//! order; each is a method of the integrator that hands the particle arrays
//! and what it reads to a function of `phases` (or to the pressure solver),
//! and the solid model's hooks ([`crate::framework::SolidModel`]) run
//! between them:
//!
//! | phase | what | code |
//! |---|---|---|
//! | start | storage reordered (every `reorder_interval` steps), neighbour list at r^n, r^n and u^n kept | `start_step`, `neighbours.rs` |
//! | | hook 1 `before_explicit` | |
//! | 1. predict | explicit stage: the SPS eddy viscosity if asked (`crate::turbulence`), viscosity (eq. 10), hook 2 `add_acceleration`, gravity → u*, r* (eq. 6); neighbour list at r* | `predict`, `phases::viscosity`, `phases::predict` |
//! | 2. collide | particle collisions on u*, r* (Koshizuka et al. 1998) | `collide`, `phases::collide` |
//! | 3. detect surface | n* (weight eq. 13) and the free-surface flags | `detect_surface`, `phases::detect_surface` |
//! | | hook 3 `before_pressure` | |
//! | 4. solve pressure | source and matrix, preconditioner, PCG and its fallback (K&O 1996) | `solve_pressure`, `pressure.rs` |
//! | | hook 4 `after_pressure` | |
//! | 5. correct | u = u* − Δt ∇p/ρ, r = r* − Δt² ∇p/ρ (eq. 9) | `correct`, `phases::correct` |
//! | 6. shift | particle shifting, when the scheme asks for it | `shift`, `phases::shift` |
//! | 7. solids | hook 5 `after_step` (DEM contacts, rigid projection) | [`crate::framework`] |
//! | 8. finish | clock, lost spray, state checks, Courant number, next Δt | `finish`, `timestep.rs` |
//!
//! A step whose pressure solve fails, or whose hooks 1–4 fail, is undone:
//! the particles go back to r^n, u^n and the clock stays. Every phase
//! reads and writes flat per-particle arrays and named work buffers
//! (`Workspace`), one meaning each, sized once and reused.
//!
//! [`Simulation::step`] is a function of the particle state and the
//! parameters alone: the work buffers only hold values within a step, so a
//! restarted run repeats an uninterrupted one bit for bit.

mod neighbours;
mod phases;
mod pressure;
mod stats;
mod timestep;

pub use stats::{PhaseTimes, StepStats};

use crate::boundary::{BodyOptions, SurfaceBody, SurfaceWalls, WallForces, WallTables, WallTerms};
use crate::error::{check_lengths, input_err, Error, Result};
use crate::framework::{NoSolids, SolidModel, StepView};
use crate::mps::ghost::GhostReference;
use crate::mps::kernel::{higher_order_laplacian_coeff, LatticeReference};
use crate::mps::operators::number_density;
use crate::mps::ppe::LaplacianWeights;
use crate::mps::viscous_solve::{ImplicitViscosity, ViscousInput};
use crate::params::Params;
use crate::particles::Particles;
use crate::scheme::{Laplacian, SurfaceCondition, Turbulence, ViscositySolve, ViscousTerm};
use crate::turbulence::EddyViscosity;
use crate::vector::Vector;
use neighbours::NeighbourCache;
use pressure::{PressureInput, PressureSolver, Solved};
use rayon::prelude::*;
use stats::{Phase, Stopwatch};
use timestep::{CourantExceeded, StepControl};

/// r^n and u^n: the solid model starts from r^n, and a failed step is
/// undone from them.
#[derive(Default)]
struct Start<const D: usize> {
    pos: Vec<Vector<D>>,
    vel: Vec<Vector<D>>,
}

/// The work buffers of the step, one meaning each: sized once (on first
/// use), reused, never part of the state.
#[derive(Default)]
struct Workspace<const D: usize> {
    start: Start<D>,
    /// Explicit-stage acceleration: the viscous term and the solid model's
    /// forces (gravity is added in the update).
    acc: Vec<Vector<D>>,
    /// Collision velocity change Δu.
    collision_du: Vec<Vector<D>>,
    /// Dn/Dt of the mixed source.
    dn_dt: Vec<f64>,
    /// p̂_i, the smallest pressure around i (gradient).
    p_hat: Vec<f64>,
    /// Outward normals of the surface particles (ghost condition only).
    normal: Vec<Vector<D>>,
    /// Gradient correction matrices.
    correction: Vec<[Vector<D>; D]>,
    /// ⟨∇p⟩_i of the correction.
    grad_p: Vec<Vector<D>>,
    /// Shifting displacement δr.
    shift_dr: Vec<Vector<D>>,
    /// The implicit viscous system (`scheme.viscosity_solve`).
    viscous: ImplicitViscosity,
    /// The surface walls' terms at r* (empty without surface walls).
    wall: Vec<WallTerms<D>>,
    /// The pressures the solid model gives for a second solve (NaN: unknown).
    given_p: Vec<f64>,
    /// The SPS eddy viscosity at r^n, u^n and ν + ν_t (`scheme.turbulence`).
    eddy: EddyViscosity<D>,
    /// Cluster labels and queue of the unanchored-cluster test (surface walls).
    cluster_label: Vec<u32>,
    cluster_queue: Vec<u32>,
    /// Morton keys, the new order and its inverse (reordering).
    order_keys: Vec<(u64, u32)>,
    order: Vec<u32>,
    new_index: Vec<u32>,
}

pub struct Simulation<const D: usize> {
    pub particles: Particles<D>,
    pub params: Params<D>,
    /// Reference values for the number-density/gradient radius.
    pub reference: LatticeReference,
    /// Reference values for the Laplacian radius.
    pub reference_laplacian: LatticeReference,
    /// The PPE's Laplacian pair weight.
    pub laplacian: LaplacianWeights,
    /// The surface ghosts' constants (`SurfaceCondition::Ghost` only).
    pub ghost: Option<GhostReference>,
    pub time: f64,
    pub step_count: u64,
    /// Time step of the next step.
    pub dt: f64,
    pub last: StepStats,
    /// The solid model of the framework ([`NoSolids`] for fluid and
    /// two-fluid); installed by `set_solids`, which also marks its particles.
    pub(crate) solids: Box<dyn SolidModel<D>>,
    /// Static walls as planes (docs/physics.md §18), or None: the walls are
    /// particles (or there are none). Installed by `set_walls`; part of the
    /// case, not of the state.
    pub(crate) walls: Option<SurfaceWalls<D>>,
    /// The water's force on each surface wall at the last step (empty
    /// without surface walls; docs/physics.md §18.11).
    wall_force: WallForces<D>,
    /// Free bodies of surface walls (docs/physics.md §18.12): part of the
    /// state.
    pub(crate) bodies: Vec<SurfaceBody<D>>,
    neighbours: NeighbourCache<D>,
    pressure: PressureSolver,
    ws: Workspace<D>,
}

/// The lengths [m] and lattice constants a step reads.
#[derive(Clone, Copy)]
struct Constants {
    l0: f64,
    /// Number-density (and gradient) radius, Laplacian radius.
    re_n: f64,
    re_l: f64,
    n0: f64,
    /// d/n0 of the gradient and the shifting.
    d_n0: f64,
    /// The viscous term's coefficient: 2d/(λ n0) (Laplacian form) or
    /// 2d(d+2)/(λ n0) (central, `scheme.viscous_term`).
    visc_coeff: f64,
}

/// The hooks of the solid model that see the particles alone (hook 2,
/// `add_acceleration`, also sees the acceleration: `Simulation::predict`).
#[derive(Clone, Copy)]
enum Hook {
    BeforeExplicit,
    BeforePressure,
    AfterPressure,
    AfterStep,
}

/// What the hooks of the solid model see (`framework::StepView`).
#[allow(clippy::too_many_arguments)]
fn view<'a, const D: usize>(particles: &'a mut Particles<D>, nl: &'a NeighbourCache<D>, start: &'a Start<D>, params: &'a Params<D>, walls: Option<&'a SurfaceWalls<D>>, n0: f64, time: f64, dt: f64) -> StepView<'a, D> {
    StepView { particles, neighbours: &nl.list, start_pos: &start.pos, start_vel: &start.vel, params, walls, n0, time, dt }
}

impl<const D: usize> Simulation<D> {
    pub fn new(mut particles: Particles<D>, params: Params<D>) -> Result<Self> {
        params.validate()?;
        params.scheme.validate_for_dim(D)?;
        let n = particles.len();
        check_lengths(
            "",
            n,
            &[("velocities", particles.vel.len()), ("kind", particles.kind.len()), ("density", particles.density.len()), ("viscosity", particles.viscosity.len())],
        )?;
        if n == 0 {
            return input_err("positions", "no particles");
        }
        for i in 0..n {
            if !particles.pos[i].is_finite() || !particles.vel[i].is_finite() {
                return input_err("positions", format!("particle {i} has a non-finite position or velocity"));
            }
            if !(particles.density[i] > 0.0 && particles.density[i].is_finite()) {
                return input_err("density", format!("particle {i}: {} must be > 0", particles.density[i]));
            }
            if !(particles.viscosity[i] >= 0.0 && particles.viscosity[i].is_finite()) {
                return input_err("viscosity", format!("particle {i}: {} must be >= 0", particles.viscosity[i]));
            }
            if phases::outside(&particles.pos[i], &params) {
                return input_err("positions", format!("particle {i} at {:?} is outside the domain", particles.pos[i].0));
            }
        }
        particles.pressure.resize(n, 0.0);
        particles.number_density.resize(n, 0.0);
        particles.free_surface.resize(n, false);
        if particles.id.len() != n {
            particles.id = (0..n as u32).collect();
        }
        let s = &params.scheme;
        let reference = LatticeReference::compute::<D>(params.l0, s.re_number_density * params.l0);
        let (l0, re_l) = (params.l0, s.re_laplacian * params.l0);
        let reference_laplacian = LatticeReference::compute::<D>(l0, re_l);
        let laplacian = LaplacianWeights {
            form: s.laplacian,
            re: re_l,
            coeff: match s.laplacian {
                Laplacian::Standard => reference_laplacian.laplacian_coeff::<D>(),
                Laplacian::HigherOrder => higher_order_laplacian_coeff::<D>(l0, re_l),
            },
        };
        let ghost = (s.surface_condition == SurfaceCondition::Ghost).then(|| GhostReference::compute::<D>(&laplacian, l0, s.re_number_density * l0));
        let dt = params.time.dt;
        let mut sim = Simulation {
            particles,
            params,
            reference,
            reference_laplacian,
            laplacian,
            ghost,
            time: 0.0,
            step_count: 0,
            dt,
            last: StepStats::default(),
            solids: Box::new(NoSolids),
            walls: None,
            wall_force: WallForces::default(),
            bodies: Vec::new(),
            neighbours: NeighbourCache::default(),
            pressure: PressureSolver::default(),
            ws: Workspace::default(),
        };
        sim.initial_number_density();
        Ok(sim)
    }

    /// Install the solid model of the framework (after `new`, before the
    /// first step).
    pub fn set_solids(&mut self, mut model: impl SolidModel<D>) {
        self.particles.body.clear();
        model.attach(&mut self.particles);
        self.solids = Box::new(model);
    }

    /// Install static walls as planes (points on them and unit normals into
    /// the fluid; after `new`, before the first step): their tables are
    /// computed for this run's radii and Laplacian, and n and the surface
    /// flags of the initial state are taken again with them.
    pub fn set_walls(&mut self, points: &[Vector<D>], normals: &[Vector<D>]) -> Result<()> {
        self.set_surface_walls(points, normals, Vec::new())
    }

    /// `set_walls` with walls of any shape as well: each a name (for
    /// errors), its vertices and its facets (D vertex indices, wound so
    /// that the normal points into the fluid: `boundary::facets`).
    #[allow(clippy::type_complexity)]
    pub fn set_surface_walls(&mut self, points: &[Vector<D>], normals: &[Vector<D>], shapes: Vec<(String, Vec<Vector<D>>, Vec<[usize; D]>)>) -> Result<()> {
        if self.params.scheme.viscous_term == ViscousTerm::Central {
            // The walls' no-slip mirror term is the Laplacian form's
            // (Σ_wall w); the central one would need Σ_wall w ê ê, which the
            // wall tables do not hold (docs/physics.md §5.1).
            return input_err("scheme.viscous_term", "= \"central\": not supported with surface walls (geometry.tank.walls = \"surface\"); use wall particles");
        }
        let k = self.constants();
        let tables = WallTables::compute::<D>(k.l0, k.re_n, &self.laplacian);
        let mut walls = SurfaceWalls::new(points, normals, tables)?;
        for (name, v, f) in shapes {
            walls.add_shape(&name, v, f)?;
        }
        for (i, x) in self.particles.pos.iter().enumerate() {
            if self.particles.kind[i].moves() && walls.behind(x).is_some() {
                return input_err("positions", format!("particle {i} at {:?} is behind a wall plane or inside a wall shape", x.0));
            }
        }
        self.walls = Some(walls);
        self.initial_number_density();
        Ok(())
    }

    /// The surface walls, if the run has them.
    pub fn walls(&self) -> Option<&SurfaceWalls<D>> {
        self.walls.as_ref()
    }

    /// The water's force on each surface wall (planes, then shapes) at the
    /// last step, pressure and viscous parts (docs/physics.md §18.11);
    /// empty before the first step and without surface walls.
    pub fn wall_forces(&self) -> &WallForces<D> {
        &self.wall_force
    }

    /// Plane `plane` of the surface walls moves by `motion`, from where it
    /// is at t = 0 (docs/physics.md §18.10); after `set_surface_walls`,
    /// before the first step. The planes are put where the motion has them
    /// now (a run restored at a later time).
    pub fn set_wall_motion(&mut self, plane: usize, motion: crate::framework::rigid::Motion<D>) -> Result<()> {
        let Some(w) = self.walls.as_mut() else {
            return input_err("walls.motion", "the run has no surface walls (geometry.tank.walls = \"surface\")");
        };
        w.set_motion(plane, motion)?;
        w.move_to(self.time);
        Ok(())
    }

    /// Wall shape `shape` (its index among the shapes of
    /// `set_surface_walls`) is a free body of mass `mass` with the
    /// artificial added mass, clearance off the static planes, reference
    /// point, release time and freedom to turn of `options`
    /// (docs/physics.md §18.12); after `set_surface_walls`, before the
    /// first step. Returns its index.
    pub fn add_surface_body(&mut self, shape: usize, mass: f64, options: BodyOptions<D>) -> Result<usize> {
        let Some(w) = self.walls.as_ref() else {
            return input_err("surface_body", "the run has no surface walls (geometry.tank.walls = \"surface\")");
        };
        if self.bodies.iter().any(|b| b.shape == shape) {
            return input_err("surface_body.shape", format!("{shape} is a body already"));
        }
        self.bodies.push(SurfaceBody::new(w, shape, mass, options)?);
        Ok(self.bodies.len() - 1)
    }

    /// The free bodies of surface walls.
    pub fn surface_bodies(&self) -> &[SurfaceBody<D>] {
        &self.bodies
    }

    /// Each free body where the step of length `dt` ends at its velocity.
    fn place_bodies(&mut self, dt: f64) {
        if let Some(w) = self.walls.as_mut() {
            for b in &self.bodies {
                b.place(w, dt);
            }
        }
    }

    /// After the pressure correction: the water's force moves each free
    /// body (docs/physics.md §18.12), stopped by the static planes: the
    /// pressure integrated over its surface, and the viscous reaction of
    /// its wall sites (§18.11).
    fn advance_bodies(&mut self, dt: f64) {
        let Some(w) = self.walls.as_mut() else { return };
        let moving: Vec<usize> = w.motions.iter().map(|m| m.plane).collect();
        let fixed: Vec<usize> = (0..w.planes.len()).filter(|k| !moving.contains(k)).collect();
        let n_planes = w.planes.len();
        let p = &self.particles;
        let input = crate::probes::ProbeInput { pos: &p.pos, kind: &p.kind, pressure: &p.pressure, density: &p.density, gravity: self.params.gravity };
        let mut loads = Vec::with_capacity(self.bodies.len());
        for b in &self.bodies {
            let k = n_planes + b.shape;
            let f = &self.wall_force;
            let viscous = f.viscous.get(k).copied().unwrap_or_default();
            let viscous_moment = f.viscous_moment.get(k).copied().unwrap_or_default();
            // the pressure over its surface, not the reaction of the wall
            // sites: that one depends on the gaps of the first row, which
            // a moving body makes uneven (docs/physics.md §18.12)
            let (pressure, moment) = b.pressure_integral(&w.shapes[b.shape], &input, 2.0 * self.params.l0);
            let torque = std::array::from_fn(|a| moment[a] + viscous_moment[a]);
            loads.push((pressure + viscous, torque));
        }
        crate::boundary::advance_bodies(&mut self.bodies, w, &fixed, &loads, self.params.gravity, dt, self.time + dt);
    }

    /// The solid model of the run.
    pub fn solids(&self) -> &dyn SolidModel<D> {
        self.solids.as_ref()
    }

    /// The solid model, if it is an `M` (the binding's typed access to a
    /// framework, e.g. `DemCoupling`).
    pub fn solid_model<M: SolidModel<D>>(&self) -> Option<&M> {
        self.solids.as_any().downcast_ref()
    }

    pub fn solid_model_mut<M: SolidModel<D>>(&mut self) -> Option<&mut M> {
        self.solids.as_any_mut().downcast_mut()
    }

    /// n and surface flags of the initial state, so that frame 0 shows them.
    fn initial_number_density(&mut self) {
        self.neighbours.rebuild(&self.particles.pos, &self.particles.kind, &self.params);
        let re = self.params.scheme.re_number_density * self.params.l0;
        let p = &mut self.particles;
        number_density(&p.pos, &self.neighbours.list, re, &mut p.number_density);
        phases::wall_terms(p, self.walls.as_ref(), &mut self.ws.wall);
        phases::flag_surface(p, &self.neighbours.list, &self.params.scheme, re, self.params.l0, self.reference.n0, &self.ws.wall);
    }

    /// The kept AMG hierarchy (saved with the state).
    pub(crate) fn kept_amg(&self) -> &crate::linalg::ReusedAmg {
        self.pressure.kept_amg()
    }

    /// Take a checkpoint's AMG schedule (None: an older checkpoint without
    /// one; the next solve builds a hierarchy).
    pub(crate) fn restore_kept_amg(&mut self, saved: Option<crate::state::SavedAmg>) {
        let amg = self.pressure.kept_amg_mut();
        match saved {
            Some(a) => amg.restore(a.matrix, a.source_row, a.age, a.first_iterations, a.last_iterations),
            None => amg.void(),
        }
    }

    /// The list is void: the next step builds a new one.
    pub(crate) fn invalidate_neighbours(&mut self) {
        self.neighbours.invalidate();
    }

    /// Advance by one step of size `self.dt`.
    pub fn step(&mut self) -> Result<StepStats> {
        let dt = self.dt;
        self.step_with(dt)
    }

    /// Step until `t_end` (the steps before it evened out to land on it), until
    /// `max_wall` seconds have passed or after `max_steps` steps. Returns the
    /// number of steps taken.
    pub fn advance(&mut self, t_end: f64, max_wall: Option<f64>, max_steps: Option<u64>, mut on_step: impl FnMut(&StepStats)) -> Result<u64> {
        self.advance_observed(t_end, max_wall, max_steps, |s, _| on_step(s))
    }

    /// [`Simulation::advance`], with `on_step` also shown the run after
    /// each step (what the probes and the bodies' record read).
    pub fn advance_observed(&mut self, t_end: f64, max_wall: Option<f64>, max_steps: Option<u64>, mut on_step: impl FnMut(&StepStats, &Self)) -> Result<u64> {
        let start = std::time::Instant::now();
        let mut steps = 0;
        while t_end - self.time > 1e-9 * self.dt {
            // Whole steps no longer than dt up to t_end (see `even_steps`).
            let (_, dt) = crate::stepping::even_steps(t_end - self.time, self.dt);
            let s = self.step_with(dt)?;
            on_step(&s, self);
            steps += 1;
            if max_steps.is_some_and(|m| steps >= m) {
                break;
            }
            if let Some(w) = max_wall {
                if start.elapsed().as_secs_f64() > w {
                    break;
                }
            }
        }
        Ok(steps)
    }

    /// One step of length `dt`: the phases of the module docs in order.
    fn step_with(&mut self, dt: f64) -> Result<StepStats> {
        let k = self.constants();
        let mut stats = StepStats { dt, ..Default::default() };
        let mut sw = Stopwatch::start();
        // Walls with a prescribed motion stand where they are at the step's
        // end for the whole step, as r* and the PPE are taken there.
        if let Some(w) = self.walls.as_mut().filter(|w| w.moves()) {
            w.move_to(self.time + dt);
        }
        self.place_bodies(dt);
        self.start_step(&mut sw);
        self.hook(Hook::BeforeExplicit, dt, &mut sw)?;
        stats.rebuilt_at_prediction = self.predict(&k, dt, &mut sw)?;
        self.collide(&k, dt);
        stats.n_free_surface = self.detect_surface(&k);
        sw.lap(Phase::Operators);
        self.hook(Hook::BeforePressure, dt, &mut sw)?;
        let solved = self.solve_pressure(&k, dt, &mut sw)?;
        (stats.ppe, stats.ppe_fallback) = (solved.stats, solved.fallback);
        self.hook(Hook::AfterPressure, dt, &mut sw)?;
        self.correct(&k, dt);
        self.advance_bodies(dt);
        self.shift(&k);
        sw.lap(Phase::Operators);
        let solids = self.hook(Hook::AfterStep, dt, &mut sw);
        stats.dem_contact_updates = self.solids.contact_updates();
        self.finish(dt, solids, stats, sw)
    }

    /// The lengths and lattice constants of a step, from the parameters.
    fn constants(&self) -> Constants {
        let (l0, s) = (self.params.l0, &self.params.scheme);
        let n0 = self.reference.n0;
        Constants {
            l0,
            re_n: s.re_number_density * l0,
            re_l: s.re_laplacian * l0,
            n0,
            d_n0: D as f64 / n0,
            visc_coeff: self.reference_laplacian.viscous_coeff::<D>(s.viscous_term),
        }
    }

    /// Start: the storage reordered (every `reorder_interval` steps), the
    /// neighbour list at r^n, r^n and u^n kept.
    fn start_step(&mut self, sw: &mut Stopwatch) {
        let every = self.params.reorder_interval;
        if every > 0 && self.step_count % every == 0 {
            self.reorder();
        }
        self.neighbours.refresh(&self.particles.pos, &self.particles.kind, &self.params);
        sw.lap(Phase::Neighbours);
        self.keep_start();
        sw.lap(Phase::Operators);
    }

    /// Run one hook of the solid model (`framework` module docs). On an
    /// error of hooks 1–4 the particles are put back at r^n, u^n.
    fn hook(&mut self, hook: Hook, dt: f64, sw: &mut Stopwatch) -> Result<()> {
        let mut v = view(&mut self.particles, &self.neighbours, &self.ws.start, &self.params, self.walls.as_ref(), self.reference.n0, self.time, dt);
        let m = &mut self.solids;
        let r = match hook {
            Hook::BeforeExplicit => m.before_explicit(&mut v),
            Hook::BeforePressure => m.before_pressure(&mut v),
            Hook::AfterPressure => m.after_pressure(&mut v),
            Hook::AfterStep => m.after_step(&mut v),
        };
        sw.lap(Phase::Solids);
        if r.is_err() && !matches!(hook, Hook::AfterStep) {
            self.undo();
        }
        r
    }

    /// 1. Predict, the explicit stage (eqs 6, 10): viscosity (ν + ν_t with
    /// the SPS model), the solid model's forces (hook 2) and gravity → u*,
    /// r*; then the neighbour list at r*. True if the list had to be
    /// rebuilt there.
    /// The μ of a pair with a wall particle (`mps::operators::WallPair`):
    /// the harmonic mean unless the solid model sets the viscosities (then
    /// the moving particle's own, or with `scheme.wall_fluid_viscosity`
    /// the series mean with the fluid at the wall, which the model sets).
    fn wall_pair(&self) -> crate::mps::operators::WallPair {
        use crate::mps::operators::WallPair;
        match (self.solids.sets_viscosity(), self.params.wall_fluid_viscosity) {
            (false, _) => WallPair::Mean,
            (true, false) => WallPair::Own,
            (true, true) => WallPair::FluidAtWall,
        }
    }

    fn predict(&mut self, k: &Constants, dt: f64, sw: &mut Stopwatch) -> Result<bool> {
        self.eddy_viscosity(k);
        let implicit = self.implicit_viscosity(k, dt);
        let turbulent = self.turbulent();
        let wall_pair = self.wall_pair();
        let ws = &mut self.ws;
        ws.acc.resize(self.particles.len(), Vector::zero());
        let nu = if turbulent { &ws.eddy.effective[..] } else { &self.particles.viscosity[..] };
        if implicit {
            ws.acc.par_iter_mut().for_each(|a| *a = Vector::zero());
        } else {
            phases::viscosity(&self.particles, nu, &self.neighbours.list, k.re_l, k.visc_coeff, self.params.scheme.viscous_term, self.walls.as_ref(), wall_pair, &mut ws.acc);
        }
        if turbulent {
            ws.eddy.add_transpose_term(&self.particles, &self.neighbours.list, k.re_n, k.n0, &mut ws.acc);
        }
        sw.lap(Phase::Operators);
        let forces = self.solids.add_acceleration(&mut view(&mut self.particles, &self.neighbours, &ws.start, &self.params, self.walls.as_ref(), self.reference.n0, self.time, dt), &mut ws.acc);
        sw.lap(Phase::Solids);
        forces?;
        if implicit {
            phases::accelerate(&mut self.particles, &ws.acc, self.params.gravity, dt);
            let mut vel = std::mem::take(&mut self.particles.vel);
            let p = &self.particles;
            let input = ViscousInput {
                pos: &p.pos,
                kind: &p.kind,
                body: &p.body,
                density: &p.density,
                viscosity: if turbulent { &ws.eddy.effective } else { &p.viscosity },
                nl: &self.neighbours.list,
                re: k.re_l,
                coeff: k.visc_coeff,
                form: self.params.scheme.viscous_term,
                walls: self.walls.as_ref(),
                wall_pair,
                alias: &[],
                tolerance: self.params.ppe.tolerance,
                max_iterations: self.params.ppe.max_iterations,
                amg_from: crate::params::amg_from_rows(D),
            };
            let solved = ws.viscous.solve(&input, dt, &mut vel);
            self.particles.vel = vel;
            if let Err(f) = solved {
                self.undo();
                return Err(Error::ViscosityNotConverged { iterations: f.0.iterations, residual: f.0.relative_residual, time: self.time + dt, step: self.step_count + 1 });
            }
            phases::advect(&mut self.particles, dt);
        } else {
            phases::predict(&mut self.particles, &ws.acc, self.params.gravity, dt);
        }
        sw.lap(Phase::Operators);
        // Pairs within re at r* are all listed unless a particle moved more
        // than half the skin since the list was built.
        let rebuilt = self.neighbours.refresh(&self.particles.pos, &self.particles.kind, &self.params);
        sw.lap(Phase::Neighbours);
        Ok(rebuilt)
    }

    /// Whether the step adds the SPS eddy viscosity (`scheme.turbulence`).
    fn turbulent(&self) -> bool {
        self.params.scheme.turbulence == Turbulence::Sps
    }

    /// ν_t and ν + ν_t at r^n, u^n into `Workspace::eddy` (SPS only;
    /// `crate::turbulence`), over the gradient radius.
    fn eddy_viscosity(&mut self, k: &Constants) {
        if self.turbulent() {
            let s = &self.params.scheme;
            self.ws.eddy.evaluate(&self.particles, &self.neighbours.list, k.re_n, k.n0, s.sps_smagorinsky, s.sps_filter_width * k.l0);
        }
    }

    /// The viscosity the viscous term reads: ν, or ν + ν_t with SPS.
    fn viscous_viscosity(&self) -> &[f64] {
        if self.turbulent() {
            &self.ws.eddy.effective
        } else {
            &self.particles.viscosity
        }
    }

    /// Whether this step takes the viscous term implicitly
    /// (`scheme.viscosity_solve`; auto: when Δt exceeds the explicit limit
    /// 0.2 l0²/ν_max of the moving particles at r^n).
    fn implicit_viscosity(&self, k: &Constants, dt: f64) -> bool {
        match self.params.scheme.viscosity_solve {
            ViscositySolve::Explicit => false,
            ViscositySolve::Implicit => true,
            ViscositySolve::Auto => {
                let (p, nu) = (&self.particles, self.viscous_viscosity());
                let nu_max = (0..p.len()).filter(|&i| p.kind[i].moves()).map(|i| nu[i]).fold(0.0, f64::max);
                dt * nu_max > 0.2 * k.l0 * k.l0
            }
        }
    }

    /// 2. Collide (Koshizuka et al. 1998) on u*, r*.
    fn collide(&mut self, k: &Constants, dt: f64) {
        let s = &self.params.scheme;
        let du = &mut self.ws.collision_du;
        du.resize(self.particles.len(), Vector::zero());
        phases::collide(&mut self.particles, &self.neighbours.list, s.collision_distance * k.l0, s.collision_restitution, dt, self.walls.as_ref(), du);
    }

    /// 3. Detect surface: n* and the free-surface flags; returns how many
    /// particles are on the surface.
    fn detect_surface(&mut self, k: &Constants) -> usize {
        let ws = &mut self.ws;
        let b = phases::SurfaceBuffers { wall: &mut ws.wall, label: &mut ws.cluster_label, queue: &mut ws.cluster_queue };
        phases::detect_surface(&mut self.particles, &self.neighbours.list, &self.params.scheme, k.re_n, k.re_l, k.l0, k.n0, self.walls.as_ref(), b)
    }

    /// 4. Solve pressure: source and matrix at r*, preconditioner, PCG and
    /// its fallback (`pressure::PressureSolver`); the solution scattered to
    /// the particles. If the solid model then gives pressures of its own
    /// (`SolidModel::given_pressures`), the system is solved again with
    /// them as Dirichlet values. Last, the clamp at 0 where the scheme asks.
    /// A failed solve or hook undoes the step.
    fn solve_pressure(&mut self, k: &Constants, dt: f64, sw: &mut Stopwatch) -> Result<Solved> {
        let mut solved = self.solve_pressure_with(k, dt, None, sw)?;
        if self.solids.gives_pressures() {
            solved = self.solve_with_given_pressures(k, dt, solved, sw)?;
        }
        if self.params.scheme.clamp_negative_pressure {
            self.particles.pressure.par_iter_mut().for_each(|x| *x = x.max(0.0));
        }
        sw.lap(Phase::Operators);
        Ok(solved)
    }

    /// The solid model's given pressures after a first solve (`solved`),
    /// and the solve again with them if it gave any.
    fn solve_with_given_pressures(&mut self, k: &Constants, dt: f64, mut solved: Solved, sw: &mut Stopwatch) -> Result<Solved> {
        let mut given = std::mem::take(&mut self.ws.given_p);
        given.clear();
        given.resize(self.particles.len(), f64::NAN);
        let v = view(&mut self.particles, &self.neighbours, &self.ws.start, &self.params, self.walls.as_ref(), self.reference.n0, self.time, dt);
        let any = self.solids.given_pressures(&v, &mut given);
        sw.lap(Phase::Solids);
        let again = match any {
            Ok(true) => Some(self.solve_pressure_with(k, dt, Some(&given), sw)),
            Ok(false) => None,
            Err(e) => {
                self.undo();
                Some(Err(e))
            }
        };
        self.ws.given_p = given;
        if let Some(again) = again {
            let first = solved.stats.iterations;
            solved = again?;
            solved.stats.iterations += first;
        }
        Ok(solved)
    }

    /// One solve of the PPE with `fixed` pressures given (or none), the
    /// solution scattered to the particles.
    fn solve_pressure_with(&mut self, k: &Constants, dt: f64, fixed: Option<&[f64]>, sw: &mut Stopwatch) -> Result<Solved> {
        let wall = self.walls.as_ref().map(|_| &self.ws.wall[..]);
        let input = PressureInput { nl: &self.neighbours.list, scheme: &self.params.scheme, laplacian: self.laplacian, ghost: self.ghost, n0: k.n0, re_n: k.re_n, dt, wall, fixed, gravity: self.params.gravity };
        self.pressure.assemble(&self.particles, &input, &mut self.ws.dn_dt);
        sw.lap(Phase::PpeAssembly);
        self.pressure.precondition(&self.params.ppe, D);
        sw.lap(Phase::PpePreconditioner);
        let solved = match self.pressure.solve(&self.params.ppe) {
            Ok(solved) => solved,
            Err(failure) => {
                let (time, step) = (self.time + dt, self.step_count + 1);
                // A NaN in the state is the cause, not the solver.
                let nan = phases::non_finite(&self.particles, time, step);
                // Undo the step, so that the run stays at the state it had
                // before it (a consistent state to inspect or checkpoint).
                self.undo();
                return Err(nan.unwrap_or_else(|| failure.error(time, step)));
            }
        };
        sw.lap(Phase::PpeSolve);
        self.pressure.scatter(&mut self.particles.pressure, fixed);
        Ok(solved)
    }

    /// 5. Correct (eq. 9): u = u* − Δt ∇p/ρ, r = r* − Δt² ∇p/ρ.
    fn correct(&mut self, k: &Constants, dt: f64) {
        let ws = &mut self.ws;
        let volume = self.params.l0.powi(D as i32);
        let wall_force = self.walls.as_ref().map(|walls| phases::WallForceBuffers { walls, vel_n: &ws.start.vel[..], visc_coeff: k.visc_coeff, volume, out: &mut self.wall_force });
        let buffers = phases::CorrectionBuffers { p_hat: &mut ws.p_hat, normal: &mut ws.normal, correction: &mut ws.correction, grad_p: &mut ws.grad_p, wall_force };
        let g = self.params.gravity;
        phases::correct(&mut self.particles, &self.neighbours.list, &self.params.scheme, self.ghost, k.re_n, k.n0, k.d_n0, dt, &ws.wall, g, buffers);
    }

    /// 6. Shift, when the scheme asks for it.
    fn shift(&mut self, k: &Constants) {
        phases::shift(&mut self.particles, &self.neighbours.list, &self.params.scheme, k.re_n, k.d_n0, k.l0, self.walls.as_ref(), &mut self.ws.shift_dr);
    }

    /// 8. Finish: the clock, lost spray, state checks, Courant number and
    /// the next Δt. `solids` is what hook 5 returned: its error ends the
    /// step after the clock, so that the run's clock and the failure agree.
    fn finish(&mut self, dt: f64, solids: Result<()>, mut stats: StepStats, mut sw: Stopwatch) -> Result<StepStats> {
        self.time += dt;
        self.step_count += 1;
        solids?;
        stats.time = self.time;
        stats.n_lost = phases::remove_escaped(&mut self.particles, &self.params, self.walls.as_ref());
        if stats.n_lost > 0 {
            self.invalidate_neighbours();
        }
        phases::check_state(&self.particles, &self.params, self.walls.as_ref(), self.time, self.step_count)?;
        let (vmax, imax) = self.max_speed();
        stats.max_speed = vmax;
        stats.courant = vmax * dt / self.params.l0;
        sw.lap(Phase::Other);
        stats.phases = sw.times;
        self.last = stats;
        self.choose_next_dt(&stats, imax)?;
        Ok(stats)
    }

    /// r^n and u^n of the step about to run.
    fn keep_start(&mut self) {
        let (p, start) = (&self.particles, &mut self.ws.start);
        start.pos.clear();
        start.pos.extend_from_slice(&p.pos);
        start.vel.clear();
        start.vel.extend_from_slice(&p.vel);
    }

    /// Put the particles back at r^n, u^n (a failed step).
    fn undo(&mut self) {
        let (p, start) = (&mut self.particles, &self.ws.start);
        p.pos.copy_from_slice(&start.pos);
        p.vel.copy_from_slice(&start.vel);
    }

    /// Store each kind of particle along the Z-curve of the neighbour cells.
    fn reorder(&mut self) {
        let ws = &mut self.ws;
        let h = self.params.max_radius() + self.params.scheme.neighbour_skin * self.params.l0;
        let p = &self.particles;
        crate::neighbour::morton_order(&p.pos, &p.kind, self.params.domain_min, h, &mut ws.order_keys, &mut ws.order);
        if ws.order.iter().enumerate().all(|(k, &i)| k == i as usize) {
            return;
        }
        self.particles.permute(&ws.order);
        self.neighbours.invalidate();
        self.pressure.kept_amg_mut().void();
        ws.new_index.resize(ws.order.len(), 0);
        for (k, &old) in ws.order.iter().enumerate() {
            ws.new_index[old as usize] = k as u32;
        }
        self.solids.renumber(&ws.new_index);
    }

    /// Largest fluid speed and the storage index of the particle.
    pub fn max_speed(&self) -> (f64, usize) {
        phases::max_speed(&self.particles)
    }

    /// Courant check (fixed Δt) or Courant/diffusion-limited Δt (adaptive):
    /// `timestep::StepControl`.
    fn choose_next_dt(&mut self, s: &StepStats, fastest: usize) -> Result<()> {
        let t = &self.params.time;
        let solid_max_dt = if t.adaptive { self.solids.max_dt() } else { f64::INFINITY };
        let control = StepControl { time: t, l0: self.params.l0, solid_max_dt };
        // The explicit viscous limit binds only an explicit viscous term.
        let explicit = self.params.scheme.viscosity_solve == ViscositySolve::Explicit;
        let viscosity: &[f64] = if explicit { self.viscous_viscosity() } else { &[] };
        match control.next_dt(self.dt, s.dt, s.max_speed, s.courant, viscosity) {
            Ok(dt) => {
                self.dt = dt;
                Ok(())
            }
            Err(CourantExceeded(courant)) => {
                let p = &self.particles;
                Err(Error::Courant {
                    courant,
                    limit: t.courant_max,
                    max_speed: s.max_speed,
                    particle: p.id[fastest],
                    position: p.pos[fastest].0.to_vec(),
                    time: self.time,
                    step: self.step_count,
                })
            }
        }
    }

    /// Number of stored neighbour pairs (memory and speed diagnostics).
    pub fn neighbour_pairs(&self) -> usize {
        self.neighbours.list.total()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{PpeParams, TimeParams};
    use crate::particles::Kind;
    use crate::scheme::Scheme;

    /// Free particles (no walls) in a 1 m box, gravity along −y.
    fn free_particles(pos: &[[f64; 2]], vel: &[[f64; 2]], escape_height: f64) -> Simulation<2> {
        let n = pos.len();
        let p = Particles {
            pos: pos.iter().map(|&x| Vector(x)).collect(),
            vel: vel.iter().map(|&v| Vector(v)).collect(),
            kind: vec![Kind::Fluid; n],
            density: vec![1000.0; n],
            viscosity: vec![1e-6; n],
            ..Default::default()
        };
        let params = Params {
            l0: 0.01,
            gravity: Vector([0.0, -9.81]),
            scheme: Scheme::paper(),
            ppe: PpeParams { preconditioner: crate::params::Preconditioner::Ic0, tolerance: 1e-8, max_iterations: 100, amg_rebuild_interval: 1 },
            time: TimeParams { dt: 1e-3, adaptive: false, courant_max: 0.5, dt_min: 1e-6, dt_max: 1e-3 },
            domain_min: Vector([0.0, 0.0]),
            domain_max: Vector([1.0, 1.0]),
            escape_height,
            reorder_interval: 0,
            transpose_limit: false,
            viscous_correction: false,
            wall_fluid_viscosity: false,
        };
        Simulation::new(p, params).unwrap()
    }

    #[test]
    fn advance_lands_on_the_end_time_with_even_steps() {
        let mut s = free_particles(&[[0.5, 0.5]], &[[0.0, 0.0]], f64::INFINITY);
        let mut dts = vec![];
        let steps = s.advance(0.0105, None, None, |st| dts.push(st.dt)).unwrap();
        assert_eq!(steps, 11);
        assert!((s.time - 0.0105).abs() < 1e-15);
        let (lo, hi) = dts.iter().fold((f64::MAX, 0.0f64), |(a, b), &d| (a.min(d), b.max(d)));
        assert!(hi <= 1e-3 && lo > 0.9e-3, "steps between {lo} and {hi}");
    }

    #[test]
    fn a_free_particle_falls_ballistically() {
        // Alone, it is on the free surface (p = 0): only gravity acts, and
        // symplectic Euler gives y = y0 − g dt² n(n+1)/2 exactly.
        let mut s = free_particles(&[[0.5, 0.9]], &[[0.0, 0.0]], f64::INFINITY);
        s.advance(0.1, None, None, |_| {}).unwrap();
        let n = s.step_count as f64;
        let expect = 0.9 - 9.81 * 1e-6 * n * (n + 1.0) / 2.0;
        assert!((s.particles.pos[0][1] - expect).abs() < 1e-12);
    }

    #[test]
    fn spray_above_the_walls_is_lost_and_a_particle_through_a_wall_is_an_error() {
        // Flies out of the top above escape_height: removed, run goes on.
        let mut s = free_particles(&[[0.5, 0.99]], &[[0.0, 20.0]], 0.8);
        s.advance(0.01, None, None, |_| {}).unwrap();
        assert_eq!(s.particles.kind[0], Kind::Lost);
        s.advance(0.02, None, None, |_| {}).unwrap();
        // Leaves through the side below escape_height: a failure naming it.
        let mut s = free_particles(&[[0.99, 0.5]], &[[20.0, 0.0]], 0.8);
        match s.advance(0.01, None, None, |_| {}) {
            Err(Error::LeftDomain { particle: 0, .. }) => {}
            other => panic!("expected LeftDomain, got {other:?}"),
        }
    }
}
