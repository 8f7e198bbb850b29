//! The pressure solve of a step (Koshizuka & Oka 1996): the PPE's source
//! and matrix at r*, and how the system is solved.
//!
//! The policy: the preconditioner is the one `ppe.preconditioner` names;
//! `auto` takes AMG from `params::amg_from_rows` rows up and IC(0) below.
//! The AMG hierarchy is kept over steps (`linalg::ReusedAmg`, saved with
//! the state). A solve that misses its tolerance is solved again from zero
//! with the Jacobi preconditioner and 10× the iterations; if that fails too,
//! the report ([`PpeFailure`]) goes back to the integrator, which undoes
//! the step.

use crate::error::Error;
use crate::linalg::{Ic0, Jacobi, Pcg, Preconditioner, ReusedAmg, SolveStats};
use crate::mps::ghost::GhostReference;
use crate::mps::operators::number_density_rate;
use crate::boundary::WallTerms;
use crate::mps::ppe::{LaplacianWeights, PpeInput, PressureSystem, WallNeumann};
use crate::mps::source::{ecs_source, mixed_source, number_density_source};
use crate::neighbour::NeighbourList;
use crate::params::{amg_from_rows, PpeParams, Preconditioner as PrecondKind};
use crate::particles::Particles;
use crate::scheme::{Scheme, SourceTerm};
use crate::vector::Vector;

/// The preconditioner set up for the current system.
#[derive(Clone, Copy, Default, PartialEq)]
enum Chosen {
    Amg,
    Jacobi,
    #[default]
    Ic0,
}

/// The PPE system, its solver and preconditioners, reused every step.
#[derive(Default)]
pub(crate) struct PressureSolver {
    system: PressureSystem,
    pcg: Pcg,
    jacobi: Jacobi,
    ic0: Ic0,
    amg: ReusedAmg,
    chosen: Chosen,
}

/// A solve that converged: its statistics, and whether it took the fallback.
pub(crate) struct Solved {
    pub stats: SolveStats,
    pub fallback: bool,
}

/// A solve whose fallback missed the tolerance too.
pub(crate) struct PpeFailure {
    pub stats: SolveStats,
    pub tolerance: f64,
}

impl PpeFailure {
    /// The run's error for the step `step` that would have ended at `time`.
    pub(crate) fn error(&self, time: f64, step: u64) -> Error {
        Error::PpeNotConverged { iterations: self.stats.iterations, residual: self.stats.relative_residual, tolerance: self.tolerance, time, step }
    }
}

/// What the assembly reads of the step beyond the particles.
pub(crate) struct PressureInput<'a, const D: usize> {
    pub nl: &'a NeighbourList<D>,
    pub scheme: &'a Scheme,
    pub laplacian: LaplacianWeights,
    pub ghost: Option<GhostReference>,
    pub n0: f64,
    /// Number-density radius [m] (the Dn/Dt of the mixed source).
    pub re_n: f64,
    pub dt: f64,
    /// The surface walls' terms at r* (None: wall particles or no walls).
    pub wall: Option<&'a [WallTerms<D>]>,
    /// Pressures given in advance (NaN: unknown), or None (`PpeInput::fixed`).
    pub fixed: Option<&'a [f64]>,
    /// Body force per unit mass [m/s²] (the surface rows' wall mirror).
    pub gravity: Vector<D>,
}

impl PressureSolver {
    /// Source term (number density, or mixed with Dn/Dt into `dn_dt`) and
    /// matrix at r*, warm-started from the pressure of the last step.
    pub(crate) fn assemble<const D: usize>(&mut self, p: &Particles<D>, c: &PressureInput<D>, dn_dt: &mut Vec<f64>) {
        let (scheme, dt, n0) = (c.scheme, c.dt, c.n0);
        // The time scale of the density-error term and the compressibility.
        let t = scheme.density_error_time(dt);
        let inp = PpeInput {
            pos: &p.pos,
            kind: &p.kind,
            density: &p.density,
            free_surface: &p.free_surface,
            nl: c.nl,
            laplacian: c.laplacian,
            pair_density: scheme.pair_density,
            compressibility_diag: scheme.compressibility / (t * t),
            ghost: c.ghost.map(|g| g.ppe),
            wall: c.wall.map(|terms| WallNeumann { terms, vel: &p.vel, dt, gravity: c.gravity }),
            fixed: c.fixed,
        };
        let nstar = &p.number_density;
        let gamma = scheme.source_relaxation;
        // Dn*/Dt: the divergence term of every source but the plain one.
        if scheme.source != SourceTerm::NumberDensity {
            dn_dt.resize(p.len(), 0.0);
            number_density_rate(&p.pos, &p.vel, &p.kind, c.nl, c.re_n, dn_dt);
        }
        let dn = &*dn_dt;
        match scheme.source {
            SourceTerm::NumberDensity => self.system.assemble(&inp, &p.pressure, |i| number_density_source(nstar[i], n0, t, gamma)),
            SourceTerm::Mixed => self.system.assemble(&inp, &p.pressure, |i| mixed_source(nstar[i], dn[i], n0, dt, t, gamma)),
            SourceTerm::Ecs => self.system.assemble(&inp, &p.pressure, |i| ecs_source(nstar[i], dn[i], n0, dt)),
        }
    }

    /// Choose the preconditioner of the assembled system (of a `dim`-
    /// dimensional run) and set it up.
    pub(crate) fn precondition(&mut self, ppe: &PpeParams, dim: usize) {
        let sys = &self.system;
        let use_amg = match ppe.preconditioner {
            PrecondKind::Amg => true,
            PrecondKind::Auto => sys.matrix.n >= amg_from_rows(dim),
            _ => false,
        };
        if use_amg {
            self.amg.prepare(&sys.matrix, &sys.row_of, &sys.particle_of, ppe.amg_rebuild_interval);
            self.chosen = Chosen::Amg;
            return;
        }
        self.amg.void();
        let pre: &mut dyn Preconditioner = match ppe.preconditioner {
            PrecondKind::Jacobi => {
                self.chosen = Chosen::Jacobi;
                &mut self.jacobi
            }
            _ => {
                self.chosen = Chosen::Ic0;
                &mut self.ic0
            }
        };
        pre.update(&sys.matrix);
    }

    /// Solve by PCG with the chosen preconditioner, and by the fallback if
    /// that misses the tolerance.
    pub(crate) fn solve(&mut self, ppe: &PpeParams) -> Result<Solved, PpeFailure> {
        let pre: &dyn Preconditioner = match self.chosen {
            Chosen::Amg => &self.amg.amg,
            Chosen::Jacobi => &self.jacobi,
            Chosen::Ic0 => &self.ic0,
        };
        let sys = &mut self.system;
        let (tol, max_it) = (ppe.tolerance, ppe.max_iterations);
        let mut stats = self.pcg.solve(&sys.matrix, &sys.rhs, &mut sys.x, pre, tol, max_it);
        if self.chosen == Chosen::Amg {
            self.amg.solved(stats.iterations);
        }
        if stats.converged {
            return Ok(Solved { stats, fallback: false });
        }
        self.amg.void();
        // Fallback: the Jacobi preconditioner cannot break down (IC(0)
        // can, on a matrix that is far from an M-matrix), and a zero start
        // forgets a warm start that may be the cause.
        sys.x.iter_mut().for_each(|x| *x = 0.0);
        self.jacobi.update(&sys.matrix);
        stats = self.pcg.solve(&sys.matrix, &sys.rhs, &mut sys.x, &self.jacobi, tol, 10 * max_it);
        if !stats.converged {
            return Err(PpeFailure { stats, tolerance: tol });
        }
        Ok(Solved { stats, fallback: true })
    }

    /// The solution as particle pressures (zero where a particle is no
    /// unknown).
    pub(crate) fn scatter(&self, pressure: &mut [f64], fixed: Option<&[f64]>) {
        self.system.scatter(pressure, fixed);
    }

    /// The kept AMG hierarchy (saved with the state).
    pub(crate) fn kept_amg(&self) -> &ReusedAmg {
        &self.amg
    }

    pub(crate) fn kept_amg_mut(&mut self) -> &mut ReusedAmg {
        &mut self.amg
    }
}
