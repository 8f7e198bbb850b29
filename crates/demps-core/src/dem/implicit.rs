//! The implicit DEM step (`dem.integrator = "implicit"`; docs/physics.md
//! §15.1): the contact forces of eqs (21)–(24) taken at the end of each
//! stage of a two-stage, L-stable, second-order SDIRK scheme (Alexander
//! 1977, γ = 1 − 1/√2), so that one step as long as the MPS step is stable
//! for any stiffness and damping.
//!
//! # The scheme
//!
//! Each grain moves on a known base motion (free flight under gravity in a
//! dry run; the MPS path in dem-mps) plus a deviation δq = (δv, δω) that
//! only the contacts cause. A contact sees the relative contact-point
//! velocity u = G q and the relative displacement D since the step began
//! (Ḋ = u); its springs are incremental in D (eq. 23), its dashpots act on
//! u (eq. 22), so its force is affine in δq:
//!
//!   f = f₀ + A G δq,  A = w_s τ K + w_d C,
//!
//! with K = k_n nnᵀ + k_s (I − nnᵀ), C the same with η, τ = γ h, and the
//! normal n and arms fixed within a stage. A stage is a
//! backward-Euler step of length τ from its start value δq̂:
//!
//!   (M + τ Gᵀ A G) δq = M δq̂ − τ Gᵀ f₀,
//!
//! symmetric positive definite; it is solved matrix-free by conjugate
//! gradients with a Jacobi preconditioner. Stage 1 starts at δq̂ = δq₀ and
//! D̂ = 0; stage 2 at δq̂ = δq₀ + ((1 − γ)/γ)(δq₁ − δq₀), D̂ = ((1 − γ)/γ) D₁,
//! and its result is the step's end (the method is stiffly accurate).
//!
//! After each solve the forces are recomputed from the solution and the
//! stage's δq is rebuilt from them (δq = δq̂ − τ M⁻¹ Gᵀ f): each contact's
//! force acts on its two grains with opposite signs, so momentum is
//! conserved to round-off whatever the solver's tolerance.
//!
//! # Contacts that change during a step (an active-set loop)
//!
//! - A pair not in contact at the start whose gap closes within the step
//!   at its start approach rate (touch at the fraction φ of the step) is a
//!   *fresh* contact: its spring starts from the gap, e_n = k_n (s₀ + n·D),
//!   and its dashpot is weighted by 1 − φ in both stages, which integrates
//!   the dashpot's jump at the touch exactly; its spring acts in stage 1
//!   only if the touch comes before that stage (φ < γ). Without the weight
//!   the restitution at h = t_c/10 depends by up to 9 % on where in the
//!   step the grains touch; with it by about 1 % (tests/dem.rs).
//! - A tension-free contact whose normal force would pull is released for
//!   the stage (and taken back if a later round presses it again); a
//!   pulling (not tension-free) contact is released once its overlap at
//!   the stage is gone.
//! - A frictional contact whose tangential force passes μ f_n slides: its
//!   tangential force is μ f_n along its trial direction, with f_n from the
//!   round before (lagged, so the system stays symmetric), until f_n
//!   settles.
//! - Each stage takes each pair's normal at the positions it reaches, and
//!   adds to the overlap the part the linearisation along that normal
//!   misses (the pair's turning); the positions come from the base motion,
//!   then from each solve, and the step is solved again until they settle.
//!   Frozen at the start of the step instead, a spinning bonded pair
//!   gained angular momentum at about π ωh per turn and flew apart.
//! - A bond whose accumulated normal displacement passes the break strain
//!   (eq. 24) at the end of the step is broken and the step solved again
//!   without it, as is a pair that was not expected to touch but overlaps
//!   at the end (it becomes fresh with φ from its end overlap).

use super::contact_law::{self, ContactGeometry, ContactState};
use super::grains::Grains;
use super::kinematics::{moment, spin_add, spin_cross, Spin};
use super::material::PairLaw;
use super::pairs::{PairList, PairSlot, Partner};
use crate::parallel::{any_mut, any_mut2, any_mut3};
use crate::vector::Vector;

/// γ = 1 − 1/√2 of the L-stable two-stage SDIRK scheme.
pub const GAMMA: f64 = 1.0 - std::f64::consts::FRAC_1_SQRT_2;

/// Relative tolerance of the stage solves (preconditioned residual).
const TOLERANCE: f64 = 1e-4;
/// A stage's geometry (normal, and overlap correction over the mean
/// diameter) that moves by more than this makes the step be solved again.
const GEOMETRY_TOLERANCE: f64 = 1e-6;
/// A sliding contact whose μ f_n moves by more than this fraction makes
/// the stage be solved again (f_n is lagged one round).
const CAP_TOLERANCE: f64 = 1e-10;
/// Iterations of one stage solve before the run stops.
pub const MAX_ITERATIONS: usize = 2000;
/// Active-set rounds per stage, and re-solves of a step for new events.
const MAX_ROUNDS: usize = 30;
const MAX_EVENTS: usize = 8;

/// How a candidate pair takes part in this step.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// In contact (or bonded) at the start of the step.
    Continuing,
    /// Touches at the fraction `phi` of the step.
    Fresh { phi: f64 },
    /// Not in contact during this step.
    Apart,
}

/// One candidate pair during a step: frozen geometry, its law, springs,
/// the stage's state. Kept small: every pass over the links streams them
/// (the stage's linearisation f = f₀ + A G δq is in its [`Op`]).
#[derive(Clone, Copy, Debug)]
struct Link<const D: usize> {
    mode: Mode,
    /// The stage's geometry (`geo.normal` is the stage's normal).
    geo: ContactGeometry<D>,
    /// Grain i, and the partner grain or `NO_GRAIN` for a wall or plane.
    i: u32,
    j: u32,
    /// The pair's law: its index in the step's law table.
    law: u32,
    bonded: bool,
    /// In this stage's system (not released).
    on: bool,
    /// Springs at the start (the tangential one turned into the tangent plane).
    spring_n: f64,
    spring_s: Vector<D>,
    xi_n: f64,
    /// Sliding: the tangential force's direction, and μ f_n of the last round.
    slide: Option<(Vector<D>, f64)>,
    /// Relative displacement at the end of stage 1 and of the step.
    d1: Vector<D>,
    d2: Vector<D>,
    /// Contact force now (on i: −f), and the relative velocity of the stage.
    f: Vector<D>,
    u: Vector<D>,
    /// The normal at the start of the step.
    n0: Vector<D>,
    /// The base relative velocity at the stage.
    ub: Vector<D>,
    /// The stage's correction of the overlap: geometric overlap at the
    /// stage's positions − (s₀ + n·ΔX), what the linearisation along n
    /// misses (the turning of the pair; ≤ 0).
    c: f64,
    /// Normal and correction of each stage, from the positions the last
    /// solve of the step predicted (the base motion's at first); the
    /// tangential spring at the start, in the start's tangent plane.
    ns: [Vector<D>; 2],
    cs: [f64; 2],
    es0: Vector<D>,
    /// The tension at which eq. (24) broke the bond at the step's end.
    broke: Option<f64>,
}

/// `Link::j` of a wall or a plane.
const NO_GRAIN: u32 = u32::MAX;

impl<const D: usize> Link<D> {
    #[inline]
    fn partner(&self) -> Option<usize> {
        (self.j != NO_GRAIN).then_some(self.j as usize)
    }
}

/// Buffers of the implicit step, kept between steps.
#[derive(Clone, Debug, Default)]
pub struct Implicit<const D: usize> {
    links: Vec<Link<D>>,
    /// Base motion of each grain at the current stage: velocity and spin;
    /// the velocity at stage 1 and at stage 2, for the passes that
    /// linearise a stage before it starts.
    base_v: Vec<Vector<D>>,
    base_w: Vec<Spin>,
    base1: Vec<Vector<D>>,
    base2: Vec<Vector<D>>,
    /// Grains whose translation, rotation is fixed (infinite mass, inertia).
    fixed: Vec<(bool, bool)>,
    /// δq₀, δq̂, the stage's δq, and stage 1's δq.
    dq0: (Vec<Vector<D>>, Vec<Spin>),
    hat: (Vec<Vector<D>>, Vec<Spin>),
    dq: (Vec<Vector<D>>, Vec<Spin>),
    dq1: (Vec<Vector<D>>, Vec<Spin>),
    cg: Cg<D>,
    /// The links of the stage's system in compact form, and each link's
    /// output of the last pass: force on i, torques on i and on j.
    ops: Vec<Op<D>>,
    out: Vec<(Vector<D>, Spin, Spin)>,
    /// A solve's start when warm, stage 2's last solution, and each
    /// stage's solver target of its cold start in this step.
    guess: Field<D>,
    last2: Field<D>,
    targets: [f64; 2],
    /// The grains' predicted displacement at the two stages.
    at: [Vec<Vector<D>>; 2],
    /// CG iterations of the last step.
    pub iterations: u64,
    /// Operator applications × links of the last step (pair evaluations).
    pub link_updates: u64,
    on_links: u64,
}

#[derive(Clone, Debug, Default)]
struct Cg<const D: usize> {
    grains: Vec<CgGrain<D>>,
    p: Field<D>,
    ap: Field<D>,
}

/// One grain's entries of the CG vectors that only the loops over the
/// grains touch: the solution's increment y = δq − δq̂, the residual r,
/// z = D⁻¹ r, and the Jacobi diagonal D (translation, rotation).
#[derive(Clone, Copy, Debug, Default)]
struct CgGrain<const D: usize> {
    y: Vector<D>,
    yw: Spin,
    r: Vector<D>,
    rw: Spin,
    z: Vector<D>,
    zw: Spin,
    dv: Vector<D>,
    dw: Spin,
}

impl<const D: usize> CgGrain<D> {
    /// z = D⁻¹ r.
    #[inline]
    fn precondition(&mut self) {
        for k in 0..D {
            self.z[k] = self.r[k] / self.dv[k];
        }
        for k in 0..3 {
            self.zw[k] = self.rw[k] / self.dw[k];
        }
    }
}

type Field<const D: usize> = (Vec<Vector<D>>, Vec<Spin>);

/// What a pass over the links needs of one of them (a link that is off
/// has a_n = a_t = 0 and f0 = 0): kept small, the passes are memory bound.
#[derive(Clone, Copy, Debug, Default)]
struct Op<const D: usize> {
    i: u32,
    /// The partner grain, or u32::MAX for a wall or plane.
    j: u32,
    n: Vector<D>,
    arm_i: f64,
    arm_j: f64,
    a_n: f64,
    a_t: f64,
    f0: Vector<D>,
}

impl<const D: usize> Op<D> {
    /// u = G x.
    #[inline]
    fn velocity(&self, v: &[Vector<D>], w: &[Spin]) -> Vector<D> {
        relative(self.i as usize, (self.j != NO_GRAIN).then_some(self.j as usize), &self.n, self.arm_i, self.arm_j, v, w)
    }
    /// A u.
    #[inline]
    fn a(&self, u: &Vector<D>) -> Vector<D> {
        let un = u.dot(&self.n);
        self.n * (self.a_n * un) + (*u - self.n * un) * self.a_t
    }
    /// (force on i, torque on i, torque on j) of a contact force f.
    #[inline]
    fn output(&self, f: &Vector<D>) -> (Vector<D>, Spin, Spin) {
        let fi = -*f;
        (fi, moment(&(self.n * self.arm_i), &fi), moment(&(self.n * self.arm_j), &fi))
    }
}

/// What a pass over the links computes.
#[derive(Clone, Copy)]
enum Pass<'a, const D: usize> {
    /// A G x.
    Operator(&'a Field<D>),
    /// f₀ + A G x: the forces at x.
    ForcesAt(&'a Field<D>),
}

/// How the grains move without contact forces over one step of length h.
#[derive(Clone, Copy)]
pub enum Base<'a, const D: usize> {
    /// Free flight: v(t) = v₀ + g t.
    Free { gravity: Vector<D> },
    /// Carried by the MPS step: the drift velocity of its path.
    Carried { drift: &'a [Vector<D>] },
}

/// What the step must know of the grains besides their state.
pub struct StepInput<'a, const D: usize> {
    pub h: f64,
    pub base: Base<'a, D>,
    /// δv at the start (carried: v − drift; free: zero).
    pub dv0: &'a [Vector<D>],
    /// With false, the contacts evolve on the base motion but move nothing.
    pub apply: bool,
}

/// What the step produced per grain: the deviation of velocity, spin and
/// position from the base motion at the end of the step.
pub struct StepOutput<const D: usize> {
    pub dv: Vec<Vector<D>>,
    pub dw: Vec<Spin>,
    pub dx: Vec<Vector<D>>,
}

/// A stage solve that did not converge.
#[derive(Clone, Copy, Debug)]
pub struct NotConverged {
    pub iterations: usize,
    pub residual: f64,
}

/// A field of n zeros, in the buffers it has.
fn reset<const D: usize>(f: &mut Field<D>, n: usize) {
    f.0.clear();
    f.0.resize(n, Vector::zero());
    f.1.clear();
    f.1.resize(n, [0.0; 3]);
}

impl<const D: usize> Implicit<D> {
    /// One implicit step of the candidate pairs in `pairs` (every pair that
    /// can touch within the step, `Dem`'s skin). Sets each slot's state, activity and
    /// output forces as the explicit sub-cycle does; `info(slot)` is the
    /// index of the pair's law in `laws` and its geometry at the start of the step.
    pub fn step(
        &mut self,
        g: &Grains<D>,
        pairs: &mut PairList<D>,
        input: &StepInput<D>,
        laws: &[PairLaw],
        info: &(dyn Fn(&PairSlot<D>) -> (u32, ContactGeometry<D>) + Sync),
    ) -> Result<StepOutput<D>, NotConverged> {
        let n = g.len();
        let h = input.h;
        let tau = GAMMA * h;
        self.iterations = 0;
        self.link_updates = 0;
        for f in [&mut self.dq0, &mut self.hat, &mut self.dq, &mut self.dq1] {
            reset(f, n);
        }
        self.dq0.0.copy_from_slice(input.dv0);
        self.base_v.resize(n, Vector::zero());
        self.base_w.clone_from(&g.spin);
        self.set_base(g, &input.base, 0.0);
        let mut fixed = std::mem::take(&mut self.fixed);
        fixed.clear();
        fixed.extend((0..n).map(|i| (!g.mass[i].is_finite(), !g.inertia[i].is_finite())));
        // The stages' normals from the base motion (the MPS path, or free
        // flight): most of a step's turning, so that one solve mostly does.
        self.stage_positions(g, &input.base, h);
        // The stages' base motion, for their linearisation in the set-up
        // pass (stage 1) and in stage 1's last pass (stage 2).
        let mut base1 = std::mem::take(&mut self.base1);
        base1.clear();
        base1.extend((0..n).map(|i| base_velocity(g, &input.base, i, GAMMA * h)));
        let mut base2 = std::mem::take(&mut self.base2);
        base2.clear();
        base2.extend((0..n).map(|i| base_velocity(g, &input.base, i, h)));
        // The links at the start of the step, their stage geometry and
        // stage 1's linearisation: one pass, in parallel when many.
        let (base_v, base_w, at) = (&self.base_v, &self.base_w, &self.at);
        let link_of = |s: &PairSlot<D>| -> (Link<D>, Op<D>) {
            let (law_index, geo) = info(s);
            let law = &laws[law_index as usize];
            let j = partner_grain(s.partner);
            let mut spring_s = s.state.spring_s;
            let mode = if s.active {
                // The stored tangential spring turned into today's tangent plane.
                contact_law::tangential::accumulate(&mut spring_s, &geo.normal, &Vector::zero(), 0.0, law);
                Mode::Continuing
            } else if geo.overlap > 0.0 {
                Mode::Fresh { phi: 0.0 }
            } else {
                let u0 = relative(s.i as usize, j, &geo.normal, geo.arm_i, geo.arm_j, base_v, base_w);
                let approach = u0.dot(&geo.normal) + input.dv0[s.i as usize].dot(&geo.normal) - j.map_or(0.0, |j| input.dv0[j].dot(&geo.normal));
                if approach > 0.0 && geo.overlap + h * approach > 0.0 {
                    Mode::Fresh { phi: (-geo.overlap / (h * approach)).clamp(0.0, 1.0) }
                } else {
                    Mode::Apart
                }
            };
            let (spring_n, xi_n, bonded) = if s.active { (s.state.spring_n, s.state.xi_n, s.state.bonded) } else { (0.0, 0.0, law.cohesion) };
            let mut l = Link {
                mode,
                geo,
                i: s.i,
                j: j.map_or(NO_GRAIN, |j| j as u32),
                law: law_index,
                bonded,
                on: mode != Mode::Apart,
                spring_n,
                spring_s: if s.active { spring_s } else { Vector::zero() },
                xi_n,
                slide: None,
                d1: Vector::zero(),
                d2: Vector::zero(),
                f: Vector::zero(),
                u: Vector::zero(),
                n0: geo.normal,
                ub: Vector::zero(),
                c: 0.0,
                ns: [geo.normal; 2],
                cs: [0.0; 2],
                es0: if s.active { spring_s } else { Vector::zero() },
                broke: None,
            };
            stage_geometry(&mut l, at, true);
            enter_stage(&mut l, law, 1, &base1, base_w);
            let op = stage_op(&l, law, 1, tau, 0.0);
            (l, op)
        };
        if pairs.slots.len() < crate::parallel::SEQUENTIAL_BELOW {
            self.links.clear();
            self.ops.clear();
            for (l, op) in pairs.slots.iter().map(link_of) {
                self.links.push(l);
                self.ops.push(op);
            }
        } else {
            use rayon::prelude::*;
            pairs.slots.par_iter().with_min_len(256).map(link_of).unzip_into_vecs(&mut self.links, &mut self.ops);
        }
        self.base1 = base1;
        for event in 0..MAX_EVENTS {
            // Stage 1 from δq₀, D̂ = 0.
            self.hat.0.clone_from(&self.dq0.0);
            self.hat.1.clone_from(&self.dq0.1);
            self.set_base(g, &input.base, GAMMA * h);
            // A step solved again starts each stage from its last solution.
            let warm = event > 0;
            if warm {
                self.guess.0.clone_from(&self.dq1.0);
                self.guess.1.clone_from(&self.dq1.1);
            }
            self.stage(g, pairs, laws, 1, tau, input.apply, warm, event == 0, Some(&base2), &fixed)?;
            self.dq1.0.clone_from(&self.dq.0);
            self.dq1.1.clone_from(&self.dq.1);
            // Stage 2 from the extrapolation of stage 1.
            let c = (1.0 - GAMMA) / GAMMA;
            for i in 0..n {
                self.hat.0[i] = self.dq0.0[i] + (self.dq1.0[i] - self.dq0.0[i]) * c;
                let mut w = self.dq0.1[i];
                for k in 0..3 {
                    w[k] += (self.dq1.1[i][k] - self.dq0.1[i][k]) * c;
                }
                self.hat.1[i] = w;
            }
            if warm {
                std::mem::swap(&mut self.guess, &mut self.last2);
            }
            self.stage(g, pairs, laws, 2, tau, input.apply, warm, true, None, &fixed)?;
            self.last2.0.clone_from(&self.dq.0);
            self.last2.1.clone_from(&self.dq.1);
            // One pass: the geometry at the end of the step (the distance
            // each pair really reaches, against the frozen normal's
            // s₀ + n·ΔX), the events there (bonds past eq. (24), pairs
            // that touch after all), and each slot's state, activity and
            // output forces as they stand (the last round's are kept).
            self.stage_positions(g, &input.base, h);
            let at = &self.at;
            let changed = any_mut2(&mut self.links, &mut pairs.slots, |_, l, s| {
                let law = &laws[l.law as usize];
                let moved = stage_geometry(l, at, false);
                let event = end_event(l, law);
                write_back(l, law, s);
                moved | event
            });
            if !changed {
                break;
            }
        }
        self.fixed = fixed;
        self.base2 = base2;
        // Deviations at the end: δq₂, and δx = h((1 − γ) δq₁ + γ δq₂).
        let mut out = StepOutput { dv: self.dq.0.clone(), dw: self.dq.1.clone(), dx: vec![Vector::zero(); n] };
        for i in 0..n {
            out.dx[i] = (self.dq1.0[i] * (1.0 - GAMMA) + self.dq.0[i] * GAMMA) * h;
        }
        Ok(out)
    }

    /// The grains' displacement at the two stages from the last solve
    /// (base motion plus δx; before the first, δq₁ = δq₂ = 0: the base
    /// motion alone), into `self.at`.
    fn stage_positions(&mut self, g: &Grains<D>, base: &Base<D>, h: f64) {
        let n = g.len();
        let moved = |t: f64, dx: &dyn Fn(usize) -> Vector<D>, out: &mut Vec<Vector<D>>| {
            out.clear();
            out.extend((0..n).map(|i| {
                let b = match base {
                    Base::Free { gravity } => {
                        if g.mass[i].is_finite() {
                            g.vel[i] * t + *gravity * (0.5 * t * t)
                        } else {
                            g.vel[i] * t
                        }
                    }
                    Base::Carried { drift } => drift[i] * t,
                };
                b + dx(i)
            }));
        };
        let (dq1, dq2) = (&self.dq1.0, &self.dq.0);
        let mut at = std::mem::take(&mut self.at);
        moved(GAMMA * h, &|i| dq1[i] * (GAMMA * h), &mut at[0]);
        moved(h, &|i| (dq1[i] * (1.0 - GAMMA) + dq2[i] * GAMMA) * h, &mut at[1]);
        self.at = at;
    }

    fn set_base(&mut self, g: &Grains<D>, base: &Base<D>, t: f64) {
        for i in 0..g.len() {
            self.base_v[i] = base_velocity(g, base, i, t);
        }
    }

    /// One stage: assemble, solve, check the active set; repeat until it
    /// settles. Leaves the stage's δq in `self.dq` and its D in d1 or d2.
    /// With `linearised`, the links already hold the stage's geometry and
    /// `self.ops` its linearisation (the set-up pass or stage 1 made them).
    /// With `next` (stage 1, the base velocities at stage 2), each pass
    /// that checks the active set also linearises the links for stage 2, in
    /// case it is the stage's last; a round after it takes stage 1's
    /// geometry again.
    #[allow(clippy::too_many_arguments)]
    fn stage(&mut self, g: &Grains<D>, pairs: &mut PairList<D>, laws: &[PairLaw], which: usize, tau: f64, apply: bool, warm: bool, linearised: bool, next: Option<&[Vector<D>]>, fixed: &[(bool, bool)]) -> Result<(), NotConverged> {
        let extrapolate = if which == 1 { 0.0 } else { (1.0 - GAMMA) / GAMMA };
        self.dq.0.clone_from(&self.hat.0);
        self.dq.1.clone_from(&self.hat.1);
        self.ops.resize(self.links.len(), Op::default());
        self.out.resize(self.links.len(), (Vector::zero(), [0.0; 3], [0.0; 3]));
        for round in 0..MAX_ROUNDS {
            // Linearisation of every link (with, first, its geometry at the
            // stage and its base relative velocity there), and its compact
            // record.
            if !(linearised && round == 0) {
                let (bv, bw) = (&self.base_v, &self.base_w);
                any_mut2(&mut self.links, &mut self.ops, |_, l, op| {
                    let law = &laws[l.law as usize];
                    if round == 0 || next.is_some() {
                        enter_stage(l, law, which, bv, bw);
                    }
                    *op = stage_op(l, law, which, tau, extrapolate);
                    false
                });
            }
            self.on_links = self.ops.iter().filter(|o| o.a_n != 0.0 || o.a_t != 0.0).count() as u64;
            if apply {
                // A later round starts from the last round's solution (its
                // system differs in the few links whose part changed).
                if round > 0 {
                    self.guess.0.clone_from(&self.dq.0);
                    self.guess.1.clone_from(&self.dq.1);
                }
                self.solve(g, pairs, which, tau, warm || round > 0, fixed)?;
            }
            // Forces from the solution, D of the stage, the active set; the
            // forces' output for the rebuild of δq.
            let (dv, dw, bw) = (&self.dq.0, &self.dq.1, &self.base_w);
            let changed = any_mut3(&mut self.links, &mut self.out, &mut self.ops, |_, l, o, op| {
                let law = &laws[l.law as usize];
                let u = l.ub + link_velocity(l, dv, dw);
                let d = l.d1 * extrapolate + u * tau;
                l.u = u;
                if which == 1 {
                    l.d1 = d;
                } else {
                    l.d2 = d;
                }
                let changed = if l.mode == Mode::Apart {
                    l.f = Vector::zero();
                    *o = (Vector::zero(), [0.0; 3], [0.0; 3]);
                    false
                } else {
                    let ub = l.ub;
                    let f = op.f0 + op.a(&(u - ub));
                    let changed = settle(l, law, which, &f, &d, tau, &u, &ub, round);
                    *o = op.output(&l.f);
                    changed
                };
                if let Some(bv2) = next {
                    enter_stage(l, law, 2, bv2, bw);
                    *op = stage_op(l, law, 2, tau, (1.0 - GAMMA) / GAMMA);
                }
                changed
            });
            // δq rebuilt from the forces (momentum to round-off).
            if apply {
                self.rebuild_dq(g, pairs, tau, fixed);
            }
            if !changed {
                break;
            }
        }
        Ok(())
    }

    /// One pass over the links into `out` (force on i, torques on i, j).
    fn pass(&mut self, what: Pass<D>) {
        let ops = &self.ops;
        self.out.resize(ops.len(), (Vector::zero(), [0.0; 3], [0.0; 3]));
        let body = |k: usize, o: &mut (Vector<D>, Spin, Spin)| {
            let op = &ops[k];
            if op.a_n == 0.0 && op.a_t == 0.0 && op.f0 == Vector::zero() {
                *o = (Vector::zero(), [0.0; 3], [0.0; 3]);
                return false;
            }
            let f = match what {
                Pass::Operator((v, w)) => op.a(&op.velocity(v, w)),
                Pass::ForcesAt((v, w)) => op.f0 + op.a(&op.velocity(v, w)),
            };
            *o = op.output(&f);
            false
        };
        any_mut(&mut self.out, body);
    }

    /// Σ of `out` over grain i's links: (force, torque) on i.
    #[inline]
    fn gather(out: &[(Vector<D>, Spin, Spin)], pairs: &PairList<D>, i: usize) -> (Vector<D>, Spin) {
        let (mut f, mut t) = (Vector::zero(), [0.0; 3]);
        for (k, as_partner) in pairs.incident(i) {
            let (fi, ti, tj) = &out[k];
            if as_partner {
                f -= *fi;
                spin_add(&mut t, tj, 1.0);
            } else {
                f += *fi;
                spin_add(&mut t, ti, 1.0);
            }
        }
        (f, t)
    }

    /// δq = δq̂ + τ M⁻¹ Σ (−Gᵀ f) from the links' forces.
    /// `out` must hold the links' forces (the settle pass writes them).
    fn rebuild_dq(&mut self, g: &Grains<D>, pairs: &PairList<D>, tau: f64, fixed: &[(bool, bool)]) {
        let (hat, out) = (&self.hat, &self.out);
        per_grain(&mut self.dq, |i, v, w| {
            let (f, t) = Self::gather(out, pairs, i);
            *v = if fixed[i].0 { Vector::zero() } else { hat.0[i] + f * (tau / g.mass[i]) };
            *w = hat.1[i];
            if fixed[i].1 {
                *w = [0.0; 3];
            } else {
                spin_add(w, &t, tau / g.inertia[i]);
            }
            if D == 2 {
                w[0] = 0.0;
                w[1] = 0.0;
            }
        });
    }

    /// Solve (M + τ Gᵀ A G) δq = M δq̂ − τ Gᵀ f₀ by Jacobi-preconditioned CG
    /// for the increment y = δq − δq̂ from zero: its right-hand side is
    /// −τ Gᵀ (f₀ + A G δq̂), the links' forces at δq̂, one pass.
    ///
    /// Each CG iteration is one pass over the links (the operator's
    /// forces) and three over the grains (their gather with p·Ap; the
    /// update of y, r and z with r·z; the new p), in parallel when many.
    /// The sums are formed over fixed chunks of grains and added in chunk
    /// order (translations, then rotations): the same bits for any number
    /// of threads.
    #[allow(clippy::too_many_arguments)]
    fn solve(&mut self, g: &Grains<D>, pairs: &PairList<D>, which: usize, tau: f64, warm: bool, fixed: &[(bool, bool)]) -> Result<(), NotConverged> {
        let n = g.len();
        let mut cg = std::mem::take(&mut self.cg);
        for f in [&mut cg.p, &mut cg.ap] {
            f.0.resize(n, Vector::zero());
            f.1.resize(n, [0.0; 3]);
        }
        cg.grains.clear();
        cg.grains.resize(n, CgGrain::default());
        self.link_updates += self.on_links;
        // The start x₀: δq̂ (y₀ = 0), or the guess when warm; the residual
        // there is −M y₀ − τ Gᵀ f(x₀), the links' forces at x₀ in one pass.
        let start = std::mem::take(if warm { &mut self.guess } else { &mut self.hat });
        self.pass(Pass::ForcesAt(&start));
        let hat = if warm { &self.hat } else { &start };
        // One pass over the grains: y₀, the residual, the Jacobi diagonal
        // (M plus the diagonal of τ Gᵀ A G), z = D⁻¹ r, and the scale of
        // the solution (M δq̂ and the force impulse, preconditioned norm).
        let (ops, out, start_ref) = (&self.ops, &self.out, &start);
        let sums = chunk_sums(&mut cg.grains, |first, chunk| {
            let mut s = [0.0; 4];
            for (k, c) in chunk.iter_mut().enumerate() {
                let i = first + k;
                let (is_fixed, spin_fixed) = fixed[i];
                if warm {
                    if !is_fixed {
                        c.y = start_ref.0[i] - hat.0[i];
                    }
                    for k in 0..3 {
                        if !(spin_fixed || (D == 2 && k < 2)) {
                            c.yw[k] = start_ref.1[i][k] - hat.1[i][k];
                        }
                    }
                }
                let (f, t) = Self::gather(out, pairs, i);
                c.r = if is_fixed { Vector::zero() } else { f * tau - c.y * g.mass[i] };
                for k in 0..3 {
                    c.rw[k] = if spin_fixed || (D == 2 && k < 2) { 0.0 } else { t[k] * tau - c.yw[k] * g.inertia[i] };
                }
                c.dv = Vector([if is_fixed { 1.0 } else { g.mass[i] }; D]);
                c.dw = [if spin_fixed { 1.0 } else { g.inertia[i] }; 3];
                for (k, as_partner) in pairs.incident(i) {
                    let op = &ops[k];
                    if op.a_n == 0.0 && op.a_t == 0.0 {
                        continue;
                    }
                    let arm = if as_partner { op.arm_j } else { op.arm_i };
                    if !is_fixed {
                        for d in 0..D {
                            c.dv[d] += tau * (op.a_t + (op.a_n - op.a_t) * op.n[d] * op.n[d]);
                        }
                    }
                    if !spin_fixed {
                        for d in 0..3 {
                            if D == 2 && d < 2 {
                                continue;
                            }
                            let along = if D == 2 { 0.0 } else { op.n[d] * op.n[d] };
                            c.dw[d] += tau * arm * arm * op.a_t * (1.0 - along);
                        }
                    }
                }
                let rhs_v = if is_fixed { Vector::zero() } else { hat.0[i] * g.mass[i] };
                let mut rhs_w = [0.0; 3];
                for k in 0..3 {
                    rhs_w[k] = if spin_fixed { 0.0 } else { hat.1[i][k] * g.inertia[i] };
                }
                let (mut zb_v, mut zb_w) = (Vector::zero(), [0.0; 3]);
                for k in 0..D {
                    zb_v[k] = rhs_v[k] / c.dv[k];
                }
                for k in 0..3 {
                    zb_w[k] = rhs_w[k] / c.dw[k];
                }
                c.precondition();
                s[0] += rhs_v.dot(&zb_v);
                s[1] += spin_dot(&rhs_w, &zb_w);
                s[2] += c.r.dot(&c.z);
                s[3] += spin_dot(&c.rw, &c.zw);
            }
            s
        });
        if warm {
            self.guess = start;
        } else {
            self.hat = start;
        }
        let scale = (sums[0] + sums[1]).sqrt();
        let mut rz = sums[2] + sums[3];
        // The tolerance is relative to the stage's cold start (M δq̂ and the
        // force impulse at δq̂), kept for its warm starts.
        if !warm {
            self.targets[which - 1] = TOLERANCE * (scale + rz.sqrt());
        }
        let target = self.targets[which - 1];
        let mut it = 0;
        if rz.sqrt() > target {
            for (i, c) in cg.grains.iter().enumerate() {
                cg.p.0[i] = c.z;
                cg.p.1[i] = c.zw;
            }
            loop {
                // Ap = (M + τ Gᵀ A G) p, matrix-free through the links' gather.
                self.link_updates += self.on_links;
                self.pass(Pass::Operator(&cg.p));
                let (out, p) = (&self.out, &cg.p);
                let pap = chunk_sums2(&mut cg.ap.0, &mut cg.ap.1, |first, av, aw| {
                    let mut s = [0.0; 2];
                    for (k, (apv, apw)) in av.iter_mut().zip(aw.iter_mut()).enumerate() {
                        let i = first + k;
                        let (f, t) = Self::gather(out, pairs, i);
                        let (xv, xw) = (&p.0[i], &p.1[i]);
                        *apv = if fixed[i].0 { *xv } else { *xv * g.mass[i] - f * tau };
                        for k in 0..3 {
                            apw[k] = if fixed[i].1 { xw[k] } else { xw[k] * g.inertia[i] - t[k] * tau };
                        }
                        s[0] += xv.dot(apv);
                        s[1] += spin_dot(xw, apw);
                    }
                    s
                });
                let alpha = rz / (pap[0] + pap[1]);
                let ap = &cg.ap;
                let rz_new = chunk_sums(&mut cg.grains, |first, chunk| {
                    let mut s = [0.0; 2];
                    for (k, c) in chunk.iter_mut().enumerate() {
                        let i = first + k;
                        c.y += p.0[i] * alpha;
                        c.r -= ap.0[i] * alpha;
                        for k in 0..3 {
                            c.yw[k] += p.1[i][k] * alpha;
                            c.rw[k] -= ap.1[i][k] * alpha;
                        }
                        c.precondition();
                        s[0] += c.r.dot(&c.z);
                        s[1] += spin_dot(&c.rw, &c.zw);
                    }
                    s
                });
                it += 1;
                let rz_new = rz_new[0] + rz_new[1];
                if rz_new.sqrt() <= target {
                    break;
                }
                if it >= MAX_ITERATIONS || !rz_new.is_finite() {
                    self.cg = cg;
                    return Err(NotConverged { iterations: it, residual: rz_new.sqrt() / (scale + target / TOLERANCE).max(f64::MIN_POSITIVE) });
                }
                let beta = rz_new / rz;
                rz = rz_new;
                let grains = &cg.grains;
                chunk_sums2(&mut cg.p.0, &mut cg.p.1, |first, pv, pw| {
                    for (k, (pv, pw)) in pv.iter_mut().zip(pw.iter_mut()).enumerate() {
                        let c = &grains[first + k];
                        *pv = c.z + *pv * beta;
                        for k in 0..3 {
                            pw[k] = c.zw[k] + pw[k] * beta;
                        }
                    }
                    [0.0; 0]
                });
            }
        }
        self.iterations += it as u64;
        for (i, c) in cg.grains.iter().enumerate() {
            self.dq.0[i] = self.hat.0[i] + c.y;
            for k in 0..3 {
                self.dq.1[i][k] = self.hat.1[i][k] + c.yw[k];
            }
        }
        self.cg = cg;
        Ok(())
    }
}

/// Grains per chunk of the CG's sums (about 10 chunks for `dem_heavy`).
const CG_CHUNK: usize = 512;

/// `f(first, chunk)` over fixed chunks of `items` (in parallel when many;
/// below `SEQUENTIAL_BELOW` the whole slice is one chunk), and the sum of
/// what it returns, added in chunk order.
fn chunk_sums<T: Send, const K: usize>(items: &mut [T], f: impl Fn(usize, &mut [T]) -> [f64; K] + Sync + Send) -> [f64; K] {
    if items.len() < crate::parallel::SEQUENTIAL_BELOW {
        return f(0, items);
    }
    use rayon::prelude::*;
    let parts: Vec<[f64; K]> = items.par_chunks_mut(CG_CHUNK).enumerate().map(|(c, chunk)| f(c * CG_CHUNK, chunk)).collect();
    add_parts(&parts)
}

/// [`chunk_sums`] over two slices of one length.
fn chunk_sums2<A: Send, B: Send, const K: usize>(a: &mut [A], b: &mut [B], f: impl Fn(usize, &mut [A], &mut [B]) -> [f64; K] + Sync + Send) -> [f64; K] {
    if a.len() < crate::parallel::SEQUENTIAL_BELOW {
        return f(0, a, b);
    }
    use rayon::prelude::*;
    let parts: Vec<[f64; K]> = a.par_chunks_mut(CG_CHUNK).zip(b.par_chunks_mut(CG_CHUNK)).enumerate().map(|(c, (x, y))| f(c * CG_CHUNK, x, y)).collect();
    add_parts(&parts)
}

fn add_parts<const K: usize>(parts: &[[f64; K]]) -> [f64; K] {
    let mut s = [0.0; K];
    for p in parts {
        for k in 0..K {
            s[k] += p[k];
        }
    }
    s
}

/// p·q of two spins, in component order.
#[inline]
fn spin_dot(p: &Spin, q: &Spin) -> f64 {
    p[0] * q[0] + p[1] * q[1] + p[2] * q[2]
}

/// u = G q of a pair (grain i, partner j, normal n, arms) for grain velocities and spins (v, w).
#[inline]
fn relative<const D: usize>(i: usize, j: Option<usize>, n: &Vector<D>, arm_i: f64, arm_j: f64, v: &[Vector<D>], w: &[Spin]) -> Vector<D> {
    let mut u = v[i] + spin_cross(&w[i], &(*n * arm_i));
    if let Some(j) = j {
        u -= v[j] + spin_cross(&w[j], &(*n * (-arm_j)));
    }
    u
}

/// u = G x of a link for grain velocities and spins (v, w) alone.
#[inline]
fn link_velocity<const D: usize>(l: &Link<D>, v: &[Vector<D>], w: &[Spin]) -> Vector<D> {
    relative(l.i as usize, l.partner(), &l.geo.normal, l.geo.arm_i, l.geo.arm_j, v, w)
}

/// Grain i's base velocity at the time t into the step.
#[inline]
fn base_velocity<const D: usize>(g: &Grains<D>, base: &Base<D>, i: usize, t: f64) -> Vector<D> {
    match base {
        Base::Free { gravity } => {
            if g.mass[i].is_finite() {
                g.vel[i] + *gravity * t
            } else {
                g.vel[i]
            }
        }
        Base::Carried { drift } => drift[i],
    }
}

/// A link's normal and overlap correction at each stage, from the grains'
/// displacements there (`at`, [`Implicit::stage_positions`]); true if one
/// moved by more than 1e-6 (normal) or 1e-6 of the mean diameter
/// (correction), so that the step is solved again with them. With
/// `predict`, before the first solve: the displacement of the base motion
/// stands for the contacts' D too.
fn stage_geometry<const D: usize>(l: &mut Link<D>, at: &[Vec<Vector<D>>; 2], predict: bool) -> bool {
    // Planes are flat: their normal is fixed and their overlap linear.
    if l.mode == Mode::Apart || (l.j == NO_GRAIN && l.geo.arm_j == 0.0) {
        return false;
    }
    let mut changed = false;
    let r0 = l.n0 * (l.geo.mean_diameter - l.geo.overlap);
    for (stage, moved) in at.iter().enumerate() {
        let rel = moved[l.i as usize] - l.partner().map_or(Vector::zero(), |j| moved[j]);
        let r = r0 - rel;
        let dist = r.norm();
        if !(dist > 0.0) {
            continue;
        }
        let normal = r * (1.0 / dist);
        // The spring sees n·D, D the contact points' relative
        // displacement of the last solve (spin included).
        let d = if predict {
            rel
        } else if stage == 0 {
            l.d1
        } else {
            l.d2
        };
        let c = (l.geo.mean_diameter - dist) - (l.geo.overlap + normal.dot(&d));
        if (normal - l.ns[stage]).norm() > GEOMETRY_TOLERANCE || (c - l.cs[stage]).abs() > GEOMETRY_TOLERANCE * l.geo.mean_diameter {
            changed = true;
        }
        l.ns[stage] = normal;
        l.cs[stage] = c;
    }
    changed
}

/// Round 0 of a stage: the link takes the stage's normal and overlap
/// correction, its start spring turned into that tangent plane, and its
/// base relative velocity there.
#[inline]
fn enter_stage<const D: usize>(l: &mut Link<D>, law: &PairLaw, which: usize, bv: &[Vector<D>], bw: &[Spin]) {
    l.geo.normal = l.ns[which - 1];
    l.c = l.cs[which - 1];
    let mut e = l.es0;
    contact_law::tangential::accumulate(&mut e, &l.geo.normal, &Vector::zero(), 0.0, law);
    l.spring_s = e;
    l.ub = link_velocity(l, bv, bw);
}

/// The link's part of the stage's system (zero when it is released or apart).
#[inline]
fn stage_op<const D: usize>(l: &Link<D>, law: &PairLaw, which: usize, tau: f64, extrapolate: f64) -> Op<D> {
    let d_hat = l.d1 * extrapolate;
    linearise(l, law, l.on && l.mode != Mode::Apart, which, tau, &d_hat, &l.ub)
}

/// The events at the end of the step: a bond past eq. (24) breaks (the
/// pair is apart for the step solved again), a pair not expected to touch
/// that overlaps after all becomes fresh. True if either happened.
fn end_event<const D: usize>(l: &mut Link<D>, law: &PairLaw) -> bool {
    let dn = l.d2.dot(&l.geo.normal);
    match l.mode {
        Mode::Apart if l.geo.overlap + dn > 0.0 && dn > 0.0 => {
            l.mode = Mode::Fresh { phi: (-l.geo.overlap / dn).clamp(0.0, 1.0) };
            l.on = true;
            true
        }
        Mode::Apart => false,
        _ if l.bonded && l.broke.is_none() && contact_law::cohesion::breaks(end_xi(l), l.geo.mean_diameter, law.break_strain) => {
            l.broke = Some(-l.f.dot(&l.geo.normal));
            l.mode = Mode::Apart;
            l.on = false;
            true
        }
        _ => false,
    }
}

/// The slot's state, activity and output forces from its link at the
/// step's end.
fn write_back<const D: usize>(l: &Link<D>, law: &PairLaw, s: &mut PairSlot<D>) {
    s.broke = l.broke;
    let dn = l.d2.dot(&l.geo.normal) + l.c;
    let s_end = l.geo.overlap + dn;
    if l.mode == Mode::Apart || (!l.bonded && s_end <= 0.0) {
        s.active = false;
        super::system::clear_output(s);
        return;
    }
    let mut st = ContactState { key: s.state.key, spring_n: 0.0, spring_s: Vector::zero(), xi_n: end_xi(l), bonded: l.bonded };
    let (ks_factor, e_n0, e_s0) = spring_start(l, law);
    let d_t = l.d2 - l.geo.normal * l.d2.dot(&l.geo.normal);
    st.spring_n = e_n0 + law.kn * dn;
    st.spring_s = e_s0 + d_t * (law.ks * ks_factor);
    let f_n = l.f.dot(&l.geo.normal);
    let f_t = l.f - l.geo.normal * f_n;
    if l.slide.is_some() {
        // As the explicit cap does: spring + dashpot give exactly the
        // sliding force.
        let u_t = l.u - l.geo.normal * l.u.dot(&l.geo.normal);
        st.spring_s = f_t - u_t * law.eta_s;
    }
    s.state = st;
    s.active = true;
    s.force_i = -l.f;
    let (ti, tj) = contact_law::ContactForce { normal: f_n, tangential: f_t }.torques(&l.geo);
    s.torque_i = ti;
    s.torque_j = tj;
    s.f_n = f_n;
    s.f_s = f_t.norm();
    s.strain = s_end / l.geo.mean_diameter;
}

/// `f(i, v, ω)` for every grain's entry of a field, in parallel when many.
fn per_grain<const D: usize>(field: &mut Field<D>, f: impl Fn(usize, &mut Vector<D>, &mut Spin) + Sync + Send) {
    let (v, w) = field;
    if v.len() < crate::parallel::SEQUENTIAL_BELOW {
        for i in 0..v.len() {
            f(i, &mut v[i], &mut w[i]);
        }
    } else {
        use rayon::prelude::*;
        v.par_iter_mut().zip(w.par_iter_mut()).enumerate().with_min_len(256).for_each(|(i, (a, b))| f(i, a, b));
    }
}

/// The springs a link starts the step with, and the factor of its
/// tangential stiffness: a fresh contact's normal spring starts from the
/// gap (e_n = k_n s₀), its tangential one from zero and only over the
/// part 1 − φ of the step it is in contact.
fn spring_start<const D: usize>(l: &Link<D>, law: &PairLaw) -> (f64, f64, Vector<D>) {
    match l.mode {
        Mode::Fresh { phi } => (1.0 - phi, law.kn * l.geo.overlap, Vector::zero()),
        _ => (1.0, l.spring_n, l.spring_s),
    }
}

/// ξ_n at the end of the step.
fn end_xi<const D: usize>(l: &Link<D>) -> f64 {
    let dn = l.d2.dot(&l.geo.normal) + l.c;
    match l.mode {
        Mode::Fresh { .. } => l.geo.overlap + dn,
        _ => l.xi_n + dn,
    }
}

/// The stage's f = f₀ + A G δq for a link (see the module docs), from its
/// start springs, the stage's D̂ and the base relative velocity u_b:
/// f₀ = spring + w_s K (D̂ + τ u_b) + w_d C u_b; A = 0 and f₀ = 0 unless `on`.
fn linearise<const D: usize>(l: &Link<D>, law: &PairLaw, on: bool, which: usize, tau: f64, d_hat: &Vector<D>, ub: &Vector<D>) -> Op<D> {
    let n = l.geo.normal;
    let mut op = Op { i: l.i, j: l.j, n, arm_i: l.geo.arm_i, arm_j: l.geo.arm_j, a_n: 0.0, a_t: 0.0, f0: Vector::zero() };
    if !on {
        return op;
    }
    let (ks_factor, e_n0, e_s0) = spring_start(l, law);
    let (ws, wd) = match l.mode {
        Mode::Fresh { phi } => (if which == 2 || phi < GAMMA { 1.0 } else { 0.0 }, 1.0 - phi),
        _ => (1.0, 1.0),
    };
    let (kn, ks) = (ws * law.kn, ws * law.ks * ks_factor);
    let (cn, cs) = (wd * law.eta_n, wd * law.eta_s);
    op.a_n = kn * tau + cn;
    op.a_t = ks * tau + cs;
    let d = *d_hat + *ub * tau;
    let dn = d.dot(&n);
    let ubn = ub.dot(&n);
    let f_n0 = ws * e_n0 + kn * (dn + l.c) + cn * ubn;
    let f_t0 = (e_s0 * ws) + (d - n * dn) * ks + (*ub - n * ubn) * cs;
    op.f0 = n * f_n0 + f_t0;
    if let Some((dir, cap)) = l.slide {
        op.a_t = 0.0;
        op.f0 = n * f_n0 + dir * cap;
    }
    op
}

/// After a solve: the link's force from the solution, then the active
/// set: release or take back a tension-free or parted contact, start or
/// update sliding. True if the link's part in the system changed.
#[allow(clippy::too_many_arguments)]
fn settle<const D: usize>(l: &mut Link<D>, law: &PairLaw, which: usize, f_trial: &Vector<D>, d: &Vector<D>, tau: f64, u: &Vector<D>, ub: &Vector<D>, round: usize) -> bool {
    let n = l.geo.normal;
    // The force the link would carry if it were on (for a released one too).
    let f_full = if l.on {
        *f_trial
    } else {
        let d_hat = *d - *u * tau;
        let probe = linearise(l, law, true, which, tau, &d_hat, ub);
        probe.f0 + probe.a(&(*u - *ub))
    };
    let f_n = f_full.dot(&n);
    let overlap = l.geo.overlap + d.dot(&n);
    let fresh_stage1 = matches!(l.mode, Mode::Fresh { .. }) && which == 1;
    let want_on = if l.bonded {
        true
    } else if law.no_tension {
        f_n > 0.0
    } else {
        overlap > 0.0 || fresh_stage1
    };
    let mut changed = false;
    if want_on != l.on && round + 1 < MAX_ROUNDS {
        l.on = want_on;
        changed = true;
    }
    l.f = if l.on { f_full } else { Vector::zero() };
    if l.on && !l.bonded {
        let cap = law.friction * f_n.max(0.0);
        let f_t = f_full - n * f_n;
        match l.slide {
            None if f_t.norm() > cap * (1.0 + 1e-12) && f_t.norm() > 0.0 => {
                l.slide = Some((f_t * (1.0 / f_t.norm()), cap));
                changed = true;
            }
            Some((dir, old)) => {
                if (cap - old).abs() > CAP_TOLERANCE * cap.max(1e-300) {
                    l.slide = Some((dir, cap));
                    changed = true;
                }
            }
            None => {}
        }
    }
    if l.on && law.no_tension && !l.bonded {
        // Never pull: the released contact is off in the next round.
        l.f = n * f_n.max(0.0) + (l.f - n * f_n);
    }
    changed
}

/// The partner grain of a slot, if any.
pub fn partner_grain(p: Partner) -> Option<usize> {
    match p {
        Partner::Grain(j) => Some(j as usize),
        _ => None,
    }
}

