//! What a step reports: its statistics and the wall time of its phases.

use crate::linalg::SolveStats;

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
    /// The solid model's hooks (DEM sub-steps, rigid projection).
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

/// Which field of [`PhaseTimes`] a lap goes to.
#[derive(Clone, Copy)]
pub(crate) enum Phase {
    Neighbours,
    Operators,
    PpeAssembly,
    PpePreconditioner,
    PpeSolve,
    Solids,
    Other,
}

/// Lap timer over the phases of a step.
pub(crate) struct Stopwatch {
    last: std::time::Instant,
    pub times: PhaseTimes,
}

impl Stopwatch {
    pub(crate) fn start() -> Self {
        Stopwatch { last: std::time::Instant::now(), times: PhaseTimes::default() }
    }

    /// Add the seconds since the last lap (or the start) to `phase`.
    pub(crate) fn lap(&mut self, phase: Phase) {
        let now = std::time::Instant::now();
        let dt = (now - self.last).as_secs_f64();
        self.last = now;
        let t = &mut self.times;
        *match phase {
            Phase::Neighbours => &mut t.neighbours,
            Phase::Operators => &mut t.operators,
            Phase::PpeAssembly => &mut t.ppe_assembly,
            Phase::PpePreconditioner => &mut t.ppe_preconditioner,
            Phase::PpeSolve => &mut t.ppe_solve,
            Phase::Solids => &mut t.solids,
            Phase::Other => &mut t.other,
        } += dt;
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
