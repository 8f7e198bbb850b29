//! The MPS time step (Koshizuka & Oka 1996; Gotoh et al. 2003, section 2):
//!
//! 1. explicit stage: viscosity + gravity → u*, r*            (eqs 6, 10)
//! 2. particle collisions on u*, r*
//! 3. n* and free-surface flags                 (weight eq. 13)
//! 4. pressure Poisson equation, solved by PCG  (Koshizuka & Oka 1996)
//! 5. pressure correction u = u* − Δt ∇p/ρ, r = r* − Δt² ∇p/ρ (eq. 9)
//! 6. particle shifting, when the scheme asks for it
//! 7. the solid framework on the solid particles ([`crate::framework`])
//!
//! [`Simulation::step`] is a function of the particle state and the
//! parameters alone: the workspace only holds buffers, so a restarted run
//! repeats an uninterrupted one bit for bit.

use crate::error::{check_lengths, input_err, Error, Result};
use crate::framework::Solids;
use crate::linalg::{Ic0, Jacobi, Pcg, Preconditioner, ReusedAmg, SolveStats};
use crate::mps::collision::collision_impulses;
use crate::mps::kernel::{higher_order_laplacian_coeff, LatticeReference};
use crate::mps::operators::{apply_correction, gradient_correction, minimum_neighbour_pressure, number_density, number_density_rate, pressure_gradient, viscous_acceleration};
use crate::mps::ghost::{outward_normals, GhostReference, GradientGhosts};
use crate::mps::ppe::{LaplacianWeights, PpeInput, PressureSystem};
use crate::mps::shifting::shift_displacements;
use crate::mps::source::{mixed_source, number_density_source};
use crate::mps::surface::{flag_by_asymmetry, flag_by_number_density};
use crate::neighbour::NeighbourList;
use crate::params::{Params, Preconditioner as PrecondKind};
use crate::particles::{Kind, Particles};
use crate::scheme::{Laplacian, SourceTerm, SurfaceCondition, SurfaceTest};
use crate::vector::Vector;
use rayon::prelude::*;

/// Wall time [s] of the phases of one step (or a sum over steps), for the
/// benchmarks: measured with `Instant`, a few tens of nanoseconds each.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Neighbour list builds (at r^n, and at r* when the skin is exceeded).
    pub neighbours: f64,
    /// Viscosity, advection, collisions, number density, surface test,
    /// pressure gradient and correction, shifting.
    pub operators: f64,
    /// Source term and matrix assembly.
    pub ppe_assembly: f64,
    /// Preconditioner set-up (IC(0) factorisation).
    pub ppe_preconditioner: f64,
    /// Preconditioned CG iterations.
    pub ppe_solve: f64,
    /// The solid framework (DEM sub-steps, rigid projection).
    pub solids: f64,
    /// State checks, lost spray, Courant number.
    pub other: f64,
}

impl PhaseTimes {
    pub fn add(&mut self, o: &PhaseTimes) {
        self.neighbours += o.neighbours;
        self.operators += o.operators;
        self.ppe_assembly += o.ppe_assembly;
        self.ppe_preconditioner += o.ppe_preconditioner;
        self.ppe_solve += o.ppe_solve;
        self.solids += o.solids;
        self.other += o.other;
    }
    pub fn total(&self) -> f64 {
        self.neighbours + self.operators + self.ppe_assembly + self.ppe_preconditioner + self.ppe_solve + self.solids + self.other
    }
}

/// Lap timer over the phases of a step.
struct Laps(std::time::Instant);

impl Laps {
    /// Seconds since the last lap (or the start).
    fn lap(&mut self) -> f64 {
        let now = std::time::Instant::now();
        let dt = (now - self.0).as_secs_f64();
        self.0 = now;
        dt
    }
}

/// What one step did, for diagnostics and progress output.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Time at the end of the step [s].
    pub time: f64,
    pub dt: f64,
    /// Δt max|u| / l0 at the end of the step.
    pub courant: f64,
    pub max_speed: f64,
    pub ppe: SolveStats,
    pub n_free_surface: usize,
    /// Particles that left the domain above `escape_height` in this step.
    pub n_lost: usize,
    /// The neighbour list had to be rebuilt at r* (skin exceeded).
    pub rebuilt_at_prediction: bool,
    /// The PPE solve missed its tolerance and was solved again by the
    /// fallback (Jacobi, zero start, 10x the iterations); `ppe` is that solve.
    pub ppe_fallback: bool,
    pub phases: PhaseTimes,
    /// DEM pair evaluations in the step (dem-mps).
    pub dem_contact_updates: u64,
}

/// Scratch buffers of the step: sized once, reused, never part of the state.
#[derive(Default)]
struct Workspace<const D: usize> {
    nl: NeighbourList<D>,
    /// Positions the list was built at, and whether it still lists every
    /// present particle (a particle lost or the storage reordered since
    /// voids it). The list holds every pair within re + skin at `nl_at`, so
    /// it serves, unchanged, every later position while no particle has
    /// moved more than half the skin: the rows are sorted and the operators
    /// skip pairs beyond their radius, so the results are those of a fresh
    /// list, bit for bit, and the list is no part of the state.
    nl_at: Vec<Vector<D>>,
    nl_valid: bool,
    /// r^n and u^n: the solid framework starts from r^n, and a step whose
    /// pressure solve fails is undone from them.
    pos_old: Vec<Vector<D>>,
    vel_old: Vec<Vector<D>>,
    acc: Vec<Vector<D>>,
    /// Dn/Dt (mixed source), then p̂ (gradient): never needed at once.
    scalar: Vec<f64>,
    correction: Vec<[Vector<D>; D]>,
    /// Outward normals of the surface particles (ghost condition only).
    normal: Vec<Vector<D>>,
    system: PressureSystem,
    pcg: Pcg,
    jacobi: Jacobi,
    ic0: Ic0,
    amg: ReusedAmg,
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
    /// What acts on the solid phase after the MPS step.
    pub solids: Solids<D>,
    ws: Workspace<D>,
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
            if outside(&particles.pos[i], &params) {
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
            solids: Solids::None,
            ws: Workspace::default(),
        };
        sim.initial_number_density();
        Ok(sim)
    }

    /// Install the solid framework (after `new`, before the first step).
    pub fn set_solids(&mut self, solids: Solids<D>) {
        let p = &mut self.particles;
        p.body.clear();
        if let Solids::Rigid(b) = &solids {
            p.body.resize(p.len(), crate::particles::NO_BODY);
            for (k, body) in b.bodies.iter().enumerate() {
                for &i in &body.particles {
                    p.body[i as usize] = k as u32;
                }
            }
        }
        self.solids = solids;
    }

    /// n and surface flags of the initial state, so that frame 0 shows them.
    fn initial_number_density(&mut self) {
        self.rebuild_neighbours();
        let re = self.params.scheme.re_number_density * self.params.l0;
        let p = &mut self.particles;
        number_density(&p.pos, &self.ws.nl, re, &mut p.number_density);
        flag_surface(p, &self.ws.nl, &self.params.scheme, re, self.params.l0, self.reference.n0);
    }

    /// The list still serves the current positions (see `Workspace::nl_at`).
    fn neighbours_cover(&self) -> bool {
        let (p, at) = (&self.particles.pos, &self.ws.nl_at);
        let half_skin2 = (0.5 * self.params.scheme.neighbour_skin * self.params.l0).powi(2);
        self.ws.nl_valid && p.len() == at.len() && !p.par_iter().zip(at.par_iter()).any(|(a, b)| (*a - *b).norm_squared() > half_skin2)
    }

    /// Rebuild the list unless it still serves the current positions;
    /// true if it was rebuilt.
    fn refresh_neighbours(&mut self) -> bool {
        if self.neighbours_cover() {
            return false;
        }
        self.rebuild_neighbours();
        true
    }

    /// The kept AMG hierarchy (saved with the state).
    pub(crate) fn kept_amg(&self) -> &crate::linalg::ReusedAmg {
        &self.ws.amg
    }

    /// Take a checkpoint's AMG schedule (None: an older checkpoint without
    /// one; the next solve builds a hierarchy).
    pub(crate) fn restore_kept_amg(&mut self, saved: Option<crate::state::SavedAmg>) {
        match saved {
            Some(a) => self.ws.amg.restore(a.matrix, a.source_row, a.age, a.first_iterations, a.last_iterations),
            None => self.ws.amg.void(),
        }
    }

    /// The list is void: the next step builds a new one.
    pub(crate) fn invalidate_neighbours(&mut self) {
        self.ws.nl_valid = false;
    }

    fn rebuild_neighbours(&mut self) {
        let pad = Vector([self.params.l0; D]);
        let cutoff = self.params.max_radius() + self.params.scheme.neighbour_skin * self.params.l0;
        let kind = &self.particles.kind;
        self.ws.nl.build_for(
            &self.particles.pos,
            self.params.domain_min - pad,
            self.params.domain_max + pad,
            cutoff,
            |i| kind[i].has_pressure(),
            |j| kind[j].interacts(),
        );
        self.ws.nl_at.clear();
        self.ws.nl_at.extend_from_slice(&self.particles.pos);
        self.ws.nl_valid = true;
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
        let start = std::time::Instant::now();
        let mut steps = 0;
        while t_end - self.time > 1e-9 * self.dt {
            // Whole steps no longer than dt up to t_end (see `even_steps`).
            let (_, dt) = crate::stepping::even_steps(t_end - self.time, self.dt);
            let s = self.step_with(dt)?;
            on_step(&s);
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

    fn step_with(&mut self, dt: f64) -> Result<StepStats> {
        let l0 = self.params.l0;
        let d = D as f64;
        // A copy of plain values (no allocation): the step borrows the
        // particles mutably while it reads the scheme.
        let scheme = self.params.scheme.clone();
        let re_n = scheme.re_number_density * l0;
        let re_l = scheme.re_laplacian * l0;
        let n0 = self.reference.n0;
        let lap_coeff = self.reference_laplacian.laplacian_coeff::<D>();
        let (laplacian, ghost) = (self.laplacian, self.ghost);
        let g = self.params.gravity;
        let mut stats = StepStats { dt, ..Default::default() };
        let mut laps = Laps(std::time::Instant::now());
        let mut ph = PhaseTimes::default();

        // 1. Explicit stage at r^n.
        let every = self.params.reorder_interval;
        if every > 0 && self.step_count % every == 0 {
            self.reorder();
        }
        self.refresh_neighbours();
        ph.neighbours += laps.lap();
        {
            let p = &mut self.particles;
            let ws = &mut self.ws;
            ws.acc.resize(p.len(), Vector::zero());
            viscous_acceleration(&p.pos, &p.vel, &p.kind, &p.body, &p.density, &p.viscosity, &ws.nl, re_l, lap_coeff, &mut ws.acc);
            ws.pos_old.clear();
            ws.pos_old.extend_from_slice(&p.pos);
            ws.vel_old.clear();
            ws.vel_old.extend_from_slice(&p.vel);
            let acc = &ws.acc;
            p.vel.par_iter_mut().zip(p.pos.par_iter_mut()).enumerate().for_each(|(i, (u, r))| {
                if p.kind[i].moves() {
                    *u += (acc[i] + g) * dt;
                    *r += *u * dt;
                }
            });
        }
        ph.operators += laps.lap();
        // Pairs within re at r* are all listed unless a particle moved more
        // than half the skin since the list was built.
        stats.rebuilt_at_prediction = self.refresh_neighbours();
        ph.neighbours += laps.lap();

        let p = &mut self.particles;
        let ws = &mut self.ws;
        // 2. Collisions (Koshizuka et al. 1998).
        collision_impulses(&p.pos, &p.vel, &p.kind, &p.density, &ws.nl, scheme.collision_distance * l0, scheme.collision_restitution, &mut ws.acc);
        {
            let du = &ws.acc;
            p.vel.par_iter_mut().zip(p.pos.par_iter_mut()).enumerate().for_each(|(i, (u, r))| {
                *u += du[i];
                *r += du[i] * dt;
            });
        }

        // 3. n* and the free surface.
        number_density(&p.pos, &ws.nl, re_n, &mut p.number_density);
        flag_surface(p, &ws.nl, &scheme, re_n, l0, n0);
        stats.n_free_surface = p.free_surface.iter().filter(|&&s| s).count();
        ph.operators += laps.lap();

        // 4. Pressure Poisson equation.
        let inp = PpeInput {
            pos: &p.pos,
            kind: &p.kind,
            density: &p.density,
            free_surface: &p.free_surface,
            nl: &ws.nl,
            laplacian,
            pair_density: scheme.pair_density,
            compressibility_diag: scheme.compressibility / (dt * dt),
            ghost: ghost.map(|g| g.ppe),
        };
        let nstar = &p.number_density;
        let gamma = scheme.source_relaxation;
        match scheme.source {
            SourceTerm::NumberDensity => ws.system.assemble(&inp, &p.pressure, |i| number_density_source(nstar[i], n0, dt, gamma)),
            SourceTerm::Mixed => {
                ws.scalar.resize(p.len(), 0.0);
                number_density_rate(&p.pos, &p.vel, &p.kind, &ws.nl, re_n, &mut ws.scalar);
                let dn = &ws.scalar;
                ws.system.assemble(&inp, &p.pressure, |i| mixed_source(nstar[i], dn[i], n0, dt, gamma))
            }
        }
        ph.ppe_assembly += laps.lap();
        let use_amg = match self.params.ppe.preconditioner {
            PrecondKind::Amg => true,
            PrecondKind::Auto => ws.system.matrix.n >= crate::params::amg_from_rows(D),
            _ => false,
        };
        let pre: &mut dyn Preconditioner = if use_amg {
            let sys = &ws.system;
            ws.amg.prepare(&sys.matrix, &sys.row_of, &sys.particle_of, self.params.ppe.amg_rebuild_interval);
            &mut ws.amg.amg
        } else {
            ws.amg.void();
            let pre: &mut dyn Preconditioner = match self.params.ppe.preconditioner {
                PrecondKind::Jacobi => &mut ws.jacobi,
                _ => &mut ws.ic0,
            };
            pre.update(&ws.system.matrix);
            pre
        };
        ph.ppe_preconditioner += laps.lap();
        let sys = &mut ws.system;
        let (tol, max_it) = (self.params.ppe.tolerance, self.params.ppe.max_iterations);
        stats.ppe = ws.pcg.solve(&sys.matrix, &sys.rhs, &mut sys.x, pre, tol, max_it);
        if use_amg {
            ws.amg.solved(stats.ppe.iterations);
        }
        if !stats.ppe.converged {
            ws.amg.void();
            // Fallback: the Jacobi preconditioner cannot break down (IC(0)
            // can, on a matrix that is far from an M-matrix), and a zero
            // start forgets a warm start that may be the cause.
            sys.x.iter_mut().for_each(|x| *x = 0.0);
            ws.jacobi.update(&sys.matrix);
            stats.ppe = ws.pcg.solve(&sys.matrix, &sys.rhs, &mut sys.x, &mut ws.jacobi, tol, 10 * max_it);
            stats.ppe_fallback = true;
            if !stats.ppe.converged {
                // A NaN in the state is the cause, not the solver.
                let nan = non_finite(p, self.time + dt, self.step_count + 1);
                // Undo the step, so that the run stays at the state it had
                // before it (a consistent state to inspect or checkpoint).
                p.pos.copy_from_slice(&ws.pos_old);
                p.vel.copy_from_slice(&ws.vel_old);
                if let Some(e) = nan {
                    return Err(e);
                }
                return Err(Error::PpeNotConverged { iterations: stats.ppe.iterations, residual: stats.ppe.relative_residual, tolerance: tol, time: self.time + dt, step: self.step_count + 1 });
            }
        }
        ph.ppe_solve += laps.lap();
        sys.scatter(&mut p.pressure);
        if scheme.clamp_negative_pressure {
            p.pressure.par_iter_mut().for_each(|x| *x = x.max(0.0));
        }

        // 5. Pressure correction.
        ws.scalar.resize(p.len(), 0.0);
        minimum_neighbour_pressure(&p.pos, &p.kind, &p.pressure, &ws.nl, re_n, &mut ws.scalar);
        let ghosts = ghost.map(|g| {
            ws.normal.resize(p.len(), Vector::zero());
            outward_normals(&p.pos, &p.free_surface, &ws.nl, re_n, &mut ws.normal);
            GradientGhosts { normal: &ws.normal, number_density: &p.number_density, n0, nu: g.nu }
        });
        pressure_gradient(&p.pos, &p.kind, &p.pressure, &ws.scalar, &ws.nl, re_n, d / n0, scheme.gradient, ghosts.as_ref(), &mut ws.acc);
        if scheme.gradient_correction {
            ws.correction.resize(p.len(), [Vector::zero(); D]);
            gradient_correction(&p.pos, &p.kind, &ws.nl, re_n, n0, &mut ws.correction);
            let c = &ws.correction;
            ws.acc.par_iter_mut().enumerate().for_each(|(i, g)| *g = apply_correction(&c[i], *g));
        }
        {
            let grad = &ws.acc;
            let rho = &p.density;
            p.vel.par_iter_mut().zip(p.pos.par_iter_mut()).enumerate().for_each(|(i, (u, r))| {
                let du = grad[i] * (-dt / rho[i]);
                *u += du;
                *r += du * dt;
            });
        }

        // 6. Particle shifting (positions only; velocities are carried).
        if scheme.shifting > 0.0 {
            shift_displacements(&p.pos, &p.kind, &p.free_surface, &ws.nl, re_n, d / n0, scheme.shifting, l0, &mut ws.acc);
            let dr = &ws.acc;
            p.pos.par_iter_mut().enumerate().for_each(|(i, r)| *r += dr[i]);
        }

        ph.operators += laps.lap();

        // 7. The solid framework (DEM contacts or rigid-body projection).
        let solids = self.solids.after_step(&mut self.particles, &self.ws.pos_old, dt);
        if let Solids::Dem(c) = &self.solids {
            stats.dem_contact_updates = c.last.contact_updates;
        }
        ph.solids += laps.lap();

        self.time += dt;
        self.step_count += 1;
        // A failed framework (a DEM overlap) ends the step as it is, so that
        // the run's clock and the failure's agree.
        solids?;
        stats.time = self.time;
        stats.n_lost = self.remove_escaped();
        if stats.n_lost > 0 {
            self.invalidate_neighbours();
        }
        self.check_state()?;
        let (vmax, imax) = self.max_speed();
        stats.max_speed = vmax;
        stats.courant = vmax * dt / l0;
        ph.other += laps.lap();
        stats.phases = ph;
        self.last = stats;
        self.choose_next_dt(&stats, imax)?;
        Ok(stats)
    }

    /// Store the particles along the Z-curve of the neighbour cells.
    fn reorder(&mut self) {
        let ws = &mut self.ws;
        let h = self.params.max_radius() + self.params.scheme.neighbour_skin * self.params.l0;
        crate::neighbour::morton_order(&self.particles.pos, self.params.domain_min, h, &mut ws.order_keys, &mut ws.order);
        if ws.order.iter().enumerate().all(|(k, &i)| k == i as usize) {
            return;
        }
        self.particles.permute(&ws.order);
        ws.nl_valid = false;
        ws.amg.void();
        ws.new_index.resize(ws.order.len(), 0);
        for (k, &old) in ws.order.iter().enumerate() {
            ws.new_index[old as usize] = k as u32;
        }
        self.solids.renumber(&ws.new_index);
    }

    /// Largest fluid speed and the storage index of the particle.
    pub fn max_speed(&self) -> (f64, usize) {
        let p = &self.particles;
        let (v2, i) = p
            .vel
            .par_iter()
            .enumerate()
            .filter(|(i, _)| p.kind[*i].moves())
            .map(|(i, u)| (u.norm_squared(), i))
            .reduce(|| (0.0, 0), |a, b| if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) { b } else { a });
        (v2.sqrt(), i)
    }

    /// Spray that left the domain above the walls becomes `Kind::Lost`.
    fn remove_escaped(&mut self) -> usize {
        let (params, p) = (&self.params, &mut self.particles);
        let mut n = 0;
        for i in 0..p.len() {
            if p.kind[i].moves() && outside(&p.pos[i], params) && p.pos[i][D - 1] > params.escape_height {
                p.kind[i] = Kind::Lost;
                p.vel[i] = Vector::zero();
                p.pressure[i] = 0.0;
                n += 1;
            }
        }
        n
    }

    fn check_state(&self) -> Result<()> {
        let p = &self.particles;
        if let Some(e) = non_finite(p, self.time, self.step_count) {
            return Err(e);
        }
        if let Some(i) = (0..p.len()).into_par_iter().find_first(|&i| p.kind[i].interacts() && outside(&p.pos[i], &self.params)) {
            return Err(Error::LeftDomain { particle: p.id[i], position: p.pos[i].0.to_vec(), time: self.time, step: self.step_count });
        }
        Ok(())
    }

    /// Courant check (fixed Δt) or Courant/diffusion-limited Δt (adaptive).
    fn choose_next_dt(&mut self, s: &StepStats, fastest: usize) -> Result<()> {
        let t = &self.params.time;
        let l0 = self.params.l0;
        let p = &self.particles;
        let courant_err = |c: f64| Error::Courant {
            courant: c,
            limit: t.courant_max,
            max_speed: s.max_speed,
            particle: p.id[fastest],
            position: p.pos[fastest].0.to_vec(),
            time: self.time,
            step: self.step_count,
        };
        if !t.adaptive {
            if s.courant > t.courant_max {
                return Err(courant_err(s.courant));
            }
            return Ok(());
        }
        let nu_max = self.particles.viscosity.iter().cloned().fold(0.0, f64::max);
        let mut dt = t.dt_max.min(1.2 * self.dt.max(s.dt));
        if s.max_speed > 0.0 {
            dt = dt.min(t.courant_max * l0 / s.max_speed);
        }
        if nu_max > 0.0 {
            // Explicit viscosity: Δt ≤ 0.2 l0²/ν.
            dt = dt.min(0.2 * l0 * l0 / nu_max);
        }
        if dt < t.dt_min {
            return Err(courant_err(s.max_speed * t.dt_min / l0));
        }
        self.dt = dt;
        Ok(())
    }

    /// Number of stored neighbour pairs (memory and speed diagnostics).
    pub fn neighbour_pairs(&self) -> usize {
        self.ws.nl.total()
    }
}

/// The first particle with a non-finite position, velocity or pressure.
fn non_finite<const D: usize>(p: &Particles<D>, time: f64, step: u64) -> Option<Error> {
    let bad = |field: &'static str, i: usize| Error::NonFinite { field, particle: p.id[i], position: p.pos[i].0.to_vec(), time, step };
    let first = |f: &(dyn Fn(usize) -> bool + Sync)| (0..p.len()).into_par_iter().find_first(|&i| f(i));
    if let Some(i) = first(&|i| !p.pos[i].is_finite()) {
        return Some(bad("position", i));
    }
    if let Some(i) = first(&|i| !p.vel[i].is_finite()) {
        return Some(bad("velocity", i));
    }
    first(&|i| !p.pressure[i].is_finite()).map(|i| bad("pressure", i))
}

/// Free-surface flags by the scheme's test.
fn flag_surface<const D: usize>(p: &mut Particles<D>, nl: &NeighbourList<D>, s: &crate::scheme::Scheme, re: f64, l0: f64, n0: f64) {
    match s.surface {
        SurfaceTest::NumberDensity => flag_by_number_density(&p.kind, &p.number_density, s.surface_beta, n0, &mut p.free_surface),
        SurfaceTest::Asymmetry => flag_by_asymmetry(&p.pos, &p.kind, &p.number_density, nl, re, s.surface_beta, n0, s.surface_asymmetry * l0, &mut p.free_surface),
    }
}

fn outside<const D: usize>(r: &Vector<D>, p: &Params<D>) -> bool {
    (0..D).any(|k| !(r[k] >= p.domain_min[k] && r[k] <= p.domain_max[k]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{PpeParams, TimeParams};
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
