//! The DEM as a system of its own: grains, their contacts and the
//! sub-cycled integrator. Used alone for dry granular runs and, with
//! `gravity` zero and the fluid's kick applied by the MPS step, inside the
//! coupled DEM-MPS step (Gotoh et al. 2003, section 2(5)).
//!
//! One outer step of length Δt runs `substeps` sub-steps δt = Δt/substeps
//! (paper: 100) of symplectic Euler:
//!
//! 1. every candidate pair: geometry, springs advanced by the last drift
//!    (eq. 23), forces (eqs 22, 24);
//! 2. every grain: v += (F/m + g) δt, ω += (T/I) δt, x += v δt ([`Dem::step`]).
//!
//! In the coupled DEM-MPS step the MPS step has already moved each solid
//! particle from x^n to x_MPS^{n+1} with velocity u_MPS^{n+1} (fluid forces,
//! gravity). [`Dem::step_carried`] then sub-cycles the contacts on top of
//! that motion instead of advecting the grain a second time: in sub-step k
//! of N the grain sits at the MPS path x^n + (k/N)(x_MPS^{n+1} − x^n) plus
//! the displacement δx its contact forces have caused so far, and moves with
//! the drift velocity of that path plus their velocity δv:
//!
//!   δv += (F/m) δt,  δx += δv δt,
//!   x^{n+1} = x_MPS^{n+1} + δx,  u^{n+1} = u_MPS^{n+1} + δv,
//!
//! so the contact force enters the solid's momentum equation as
//! f_col = F/V per unit volume, and with no contact force the grain ends
//! exactly (bit for bit) where the MPS step put it.
//!
//! The candidate list is built once per outer step with a skin; if any
//! grain moves more than half the skin since then, the list is rebuilt at
//! once (counted in [`DemStats::rebuilds`]), so no contact is ever missed.
//! An implicit step keeps the list of the steps before while it still
//! covers the step (`Dem::implicit_list`).

use super::contact_law::{self, key_ids, ContactGeometry, ContactState, Outcome};
use super::grains::{Grains, Plane, WallDisks};
use super::implicit::{Base, Implicit, StepInput};
use super::kinematics::{spin_add, spin_cross, Spin};
use super::material::{ContactMaterial, LawTable, PairLaw};
use super::pairs::{PairList, PairSlot, Partner};
use crate::error::{check_lengths, input_err, Error, Result};
use crate::parallel::any_mut;
use crate::vector::Vector;

/// How the contact forces are integrated in time (docs/physics.md §15).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Integrator {
    /// Symplectic Euler, forces at the start of each sub-step (the paper's).
    #[default]
    Explicit,
    /// Two-stage L-stable SDIRK, forces at the end of each stage
    /// ([`super::implicit`]): stable for any stiffness and damping.
    Implicit,
}

impl Integrator {
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "explicit" => Ok(Integrator::Explicit),
            "implicit" => Ok(Integrator::Implicit),
            _ => input_err("dem.integrator", format!("= {name:?}: must be \"explicit\" or \"implicit\"")),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DemParams<const D: usize> {
    /// Sub-steps per outer step (paper: 100).
    pub substeps: usize,
    pub integrator: Integrator,
    /// Extra search distance of the candidate list [m].
    pub skin: f64,
    /// Applied in the sub-steps (dry runs); zero when the MPS step applies it.
    pub gravity: Vector<D>,
    /// A grain outside the box has passed a wall: the run stops.
    pub domain_min: Vector<D>,
    pub domain_max: Vector<D>,
    /// Largest overlap / mean diameter a contact may reach at the end of an
    /// outer step before the run stops ([`Error::DemOverlap`]).
    pub max_overlap: f64,
}

/// What one outer step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DemStats {
    pub time: f64,
    /// Contacts (touching or bonded) at the end of the step.
    pub contacts: usize,
    /// Of which cohesive bonds.
    pub bonds: usize,
    /// Bonds broken in this step.
    pub broken: usize,
    /// Extra candidate-list rebuilds inside the step (skin exceeded).
    pub rebuilds: usize,
    /// Largest overlap / mean diameter of any contact at the end of the step.
    pub max_overlap: f64,
    /// Pair evaluations in this step (candidates × sub-steps; implicit:
    /// links × operator applications).
    pub contact_updates: u64,
    /// Conjugate-gradient iterations of the implicit stage solves.
    pub iterations: u64,
}

/// A bond broken by eq. (24).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrokenBond<const D: usize> {
    pub time: f64,
    /// Original ids of the pair, smaller first.
    pub ids: (u32, u32),
    /// Normal tension [N] the bond carried just before it broke.
    pub tension: f64,
    /// Mid-point of the pair when it broke.
    pub position: Vector<D>,
}

/// Kinetic, rotational, spring and gravitational potential energy [J]
/// (per metre of depth in 2D).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    pub rotational: f64,
    pub spring: f64,
    pub potential: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.spring + self.potential
    }
}

/// One explicit stability limit that the sub-step exceeds.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityWarning {
    /// "spring" (δt < 2√(m/k_n)) or "dashpot" (δt < 2m/(Z η_n)).
    pub limit: &'static str,
    pub limit_dt: f64,
    pub dt: f64,
    /// The limit's formula with its values, e.g. "2 m/(Z eta_n) with m = ...".
    pub formula: String,
    /// The fewest sub-steps per outer step that meet the limit.
    pub substeps_needed: u64,
    pub message: String,
}

pub struct Dem<const D: usize> {
    pub grains: Grains<D>,
    pub walls: WallDisks<D>,
    pub planes: Vec<Plane<D>>,
    pub materials: Vec<ContactMaterial>,
    pub params: DemParams<D>,
    /// Contact histories between outer steps, sorted by pair key.
    pub contacts: Vec<ContactState<D>>,
    /// Positions at the start of a carried step (`step_carried`).
    start: Vec<Vector<D>>,
    pub time: f64,
    pub step_count: u64,
    /// Bonds broken since the caller last drained this log.
    pub broken: Vec<BrokenBond<D>>,
    laws: LawTable,
    pairs: PairList<D>,
    implicit: Implicit<D>,
    /// The skin of the candidate list when an implicit step may reuse it
    /// (None: the next step rebuilds it; set by an implicit step, cleared
    /// by a checkpoint's restore, which replaces `contacts`).
    pub(super) reusable_skin: Option<f64>,
}

impl<const D: usize> Dem<D> {
    pub fn new(grains: Grains<D>, walls: WallDisks<D>, planes: Vec<Plane<D>>, materials: Vec<ContactMaterial>, params: DemParams<D>) -> Result<Self> {
        let n = grains.len();
        check_lengths(
            "grains.",
            n,
            &[
                ("velocities", grains.vel.len()),
                ("spin", grains.spin.len()),
                ("radius", grains.radius.len()),
                ("mass", grains.mass.len()),
                ("inertia", grains.inertia.len()),
                ("material", grains.material.len()),
                ("id", grains.id.len()),
            ],
        )?;
        if params.substeps == 0 {
            return input_err("dem.substeps", "must be >= 1");
        }
        if !(params.max_overlap > 0.0) {
            return input_err("dem.max_overlap", format!("= {}: must be > 0", params.max_overlap));
        }
        if !(params.skin >= 0.0 && params.skin.is_finite()) {
            return input_err("dem.skin", format!("= {}: must be a finite number >= 0", params.skin));
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("material {k}"))?;
        }
        let nmat = materials.len() as u16;
        for i in 0..n {
            if !(grains.radius[i] > 0.0 && grains.radius[i].is_finite()) {
                return input_err("grains.radius", format!("grain {}: {} must be > 0", grains.id[i], grains.radius[i]));
            }
            if !(grains.mass[i] > 0.0) || !(grains.inertia[i] > 0.0) {
                return input_err("grains.mass", format!("grain {}: mass and inertia must be > 0", grains.id[i]));
            }
            if grains.material[i] >= nmat {
                return input_err("grains.material", format!("grain {}: material {} of {}", grains.id[i], grains.material[i], nmat));
            }
            if !grains.pos[i].is_finite() || !grains.vel[i].is_finite() {
                return input_err("grains.positions", format!("grain {} has a non-finite position or velocity", grains.id[i]));
            }
        }
        if walls.material.iter().chain(planes.iter().map(|p| &p.material)).any(|&m| m >= nmat) {
            return input_err("walls.material", format!("index beyond the {nmat} materials"));
        }
        let mut ids: Vec<u32> = grains.id.iter().chain(walls.id.iter()).copied().collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return input_err("grains.id", format!("id {} is used twice", w[0]));
        }
        let laws = LawTable::new(&materials);
        let mut dem = Dem { grains, walls, planes, materials, params, contacts: vec![], start: vec![], time: 0.0, step_count: 0, broken: vec![], laws, pairs: PairList::default(), implicit: Implicit::default(), reusable_skin: None };
        dem.rebuild();
        Ok(dem)
    }

    fn rebuild(&mut self) {
        self.rebuild_with(self.params.skin);
    }

    fn rebuild_with(&mut self, skin: f64) {
        self.pairs.build(&self.grains, &self.walls, &self.planes, &self.laws, skin, &self.contacts);
    }

    /// The skin of an implicit (sub-)step of length `h`: its contacts are
    /// found once, at its start, so the skin must cover what two grains can
    /// close in the step, 2 |v|max h (twice over, for the acceleration).
    fn implicit_skin(&self, h: f64) -> f64 {
        let g = &self.grains;
        let vmax = (0..g.len()).filter(|&i| g.mass[i].is_finite()).map(|i| g.vel[i].norm() + g.spin[i].iter().map(|w| w.abs()).sum::<f64>() * g.radius[i]).fold(0.0, f64::max);
        self.params.skin.max(4.0 * vmax * h)
    }

    /// The candidate list an implicit step of length `h` needs: the one it
    /// has if that still covers the step, else a new one (returned: its
    /// skin). The list with skin S built at X_b holds every pair whose gap
    /// was below S there; after each grain has moved at most δ since, a
    /// pair left out has a gap above S − 2δ now, so the list serves a step
    /// that needs the skin s = [`Self::implicit_skin`] while 2δ + s ≤ S.
    /// It is built with S = max(skin, 2 s), so it serves about s / (2 |v|max h)
    /// = 2 steps at the least, and more while the grains are slow or the
    /// configured skin is the larger. Which list a step uses does not change
    /// its result: a candidate that does not touch adds exact zeros.
    fn implicit_list(&mut self, h: f64) -> f64 {
        let need = self.implicit_skin(h);
        if let Some(built) = self.reusable_skin {
            let (pos, at) = (&self.grains.pos, &self.pairs.built_at);
            if at.len() == pos.len() {
                let moved = pos.iter().zip(at).map(|(x, b)| (*x - *b).norm_squared()).fold(0.0, f64::max).sqrt();
                if 2.0 * moved + need <= built {
                    return built;
                }
            }
        }
        let skin = self.params.skin.max(2.0 * need);
        self.rebuild_with(skin);
        self.reusable_skin = Some(skin);
        skin
    }

    /// Bond every cohesive pair of grains closer than (1 + tolerance) times
    /// their contact distance: the initial bonds of a lump. Returns how many.
    pub fn bond_touching(&mut self, tolerance: f64) -> usize {
        let (g, laws) = (&self.grains, &self.laws);
        let mut made = 0;
        for s in self.pairs.slots.iter_mut() {
            let Partner::Grain(j) = s.partner else { continue };
            let (i, j) = (s.i as usize, j as usize);
            let law = laws.get(g.material[i], g.material[j]);
            let geo = grain_pair_geometry(g, i, j);
            if law.cohesion && -geo.overlap < tolerance * geo.mean_diameter && !s.active {
                s.state = contact_law::bond(s.state.key, &geo, law);
                s.active = true;
                made += 1;
            }
        }
        self.pairs.flush(&mut self.contacts);
        made
    }

    /// One outer step of length `dt` (`substeps` sub-steps) of free grains
    /// under gravity and their contacts.
    pub fn step(&mut self, dt: f64) -> Result<DemStats> {
        self.sub_cycle(dt, None)
    }

    /// One outer step of length `dt` of grains carried by the MPS step (see
    /// the module docs): `end` and `end_velocity` are x_MPS^{n+1} and
    /// u_MPS^{n+1} of each grain; the grains start where they are now.
    /// Gravity is the MPS step's and is not applied again. With
    /// `apply_forces` false the contacts evolve (and bonds break) as usual
    /// but their forces do not move the grains: the DEM term switched off.
    pub fn step_carried(&mut self, dt: f64, end: &[Vector<D>], end_velocity: &[Vector<D>], apply_forces: bool) -> Result<DemStats> {
        let n = self.grains.len();
        check_lengths("carried.", n, &[("end", end.len()), ("end_velocity", end_velocity.len())])?;
        self.start.clear();
        self.start.extend_from_slice(&self.grains.pos);
        // The drift velocity of the MPS path (δv = 0 at the start).
        for i in 0..n {
            self.grains.vel[i] = (end[i] - self.start[i]) * (1.0 / dt);
        }
        self.sub_cycle(dt, Some((end, end_velocity, apply_forces)))
    }

    fn sub_cycle(&mut self, dt: f64, carried: Option<(&[Vector<D>], &[Vector<D>], bool)>) -> Result<DemStats> {
        let n_sub = self.params.substeps;
        let sub = dt / n_sub as f64;
        let mut stats = DemStats::default();
        let implicit = self.params.integrator == Integrator::Implicit;
        let t0 = self.time;
        // The list at the current positions (the caller may have moved the
        // grains since the last step, as the MPS step does); an implicit
        // step keeps the last one while it still covers the step.
        let skin = if implicit {
            self.implicit_list(sub)
        } else {
            self.reusable_skin = None;
            self.rebuild_with(self.params.skin);
            self.params.skin
        };
        let half_skin2 = (0.5 * skin).powi(2);
        for k in 1..=n_sub {
            // The end of this sub-step: a bond that breaks in it is logged
            // then, so every break of an outer step is later than its start
            // (a resumed run's output keeps the breaks up to its checkpoint).
            let t_k = if k == n_sub { t0 + dt } else { self.time + sub };
            let moved_too_far = if implicit {
                let far = self.implicit_substep(sub, half_skin2, (k, n_sub), carried, dt)?;
                self.log_breaks(&mut stats, t_k);
                stats.contact_updates += self.implicit.link_updates;
                stats.iterations += self.implicit.iterations;
                far
            } else {
                if self.evaluate_pairs(sub) {
                    self.log_breaks(&mut stats, t_k);
                }
                stats.contact_updates += self.pairs.slots.len() as u64;
                match carried {
                    None => self.integrate(sub, half_skin2),
                    Some((end, end_vel, apply)) => self.integrate_carried(sub, half_skin2, (k, n_sub), (end, end_vel), dt, apply),
                }
            };
            self.time = t_k;
            if moved_too_far {
                // A grain thrown out of the box (an unstable sub-step) would
                // make the candidate grid as large as its flight: stop first.
                self.check_state(self.step_count + 1)?;
                self.pairs.flush(&mut self.contacts);
                self.rebuild_with(skin);
                stats.rebuilds += 1;
            }
        }
        self.step_count += 1;
        self.pairs.flush(&mut self.contacts);
        self.check_state(self.step_count)?;
        stats.time = self.time;
        stats.contacts = self.contacts.len();
        stats.bonds = self.contacts.iter().filter(|c| c.bonded).count();
        let deepest = self.pairs.slots.iter().filter(|s| s.active).max_by(|a, b| a.strain.total_cmp(&b.strain));
        stats.max_overlap = deepest.map_or(0.0, |s| s.strain.max(0.0));
        if let Some(s) = deepest.filter(|s| s.strain > self.params.max_overlap) {
            return Err(Error::DemOverlap {
                ids: key_ids(s.state.key),
                overlap: s.strain,
                limit: self.params.max_overlap,
                position: self.grains.pos[s.i as usize].0.to_vec(),
                time: self.time,
                step: self.step_count,
            });
        }
        Ok(stats)
    }

    /// Outer steps of at most `dt` until `t_end` (evened out to land on it),
    /// until `max_wall` seconds of wall time have passed or after `max_steps`.
    pub fn advance(&mut self, t_end: f64, dt: f64, max_wall: Option<f64>, max_steps: Option<u64>, mut on_step: impl FnMut(&DemStats)) -> Result<u64> {
        let start = std::time::Instant::now();
        let mut steps = 0;
        while t_end - self.time > 1e-9 * dt {
            let (_, h) = crate::stepping::even_steps(t_end - self.time, dt);
            let s = self.step(h)?;
            on_step(&s);
            steps += 1;
            if max_steps.is_some_and(|m| steps >= m) || max_wall.is_some_and(|w| start.elapsed().as_secs_f64() > w) {
                break;
            }
        }
        Ok(steps)
    }

    /// Every candidate pair for one sub-step; true if a bond broke.
    fn evaluate_pairs(&mut self, dt: f64) -> bool {
        let (g, walls, planes, laws) = (&self.grains, &self.walls, &self.planes, &self.laws);
        any_mut(&mut self.pairs.slots, |_, s| {
            evaluate_slot(s, g, walls, planes, laws, dt);
            s.broke.is_some()
        })
    }

    fn log_breaks(&mut self, stats: &mut DemStats, time: f64) {
        for s in self.pairs.slots.iter_mut() {
            if let Some(tension) = s.broke.take() {
                let j = match s.partner {
                    Partner::Grain(j) => self.grains.pos[j as usize],
                    Partner::Wall(w) => self.walls.pos[w as usize],
                    Partner::Plane(_) => self.grains.pos[s.i as usize],
                };
                let mid = (self.grains.pos[s.i as usize] + j) * 0.5;
                self.broken.push(BrokenBond { time, ids: key_ids(s.state.key), tension, position: mid });
                stats.broken += 1;
            }
        }
    }

    /// One implicit sub-step of length `h` ([`super::implicit`]): the
    /// contacts solved at the end of its stages, then the grains moved by
    /// their base motion (free flight, or the MPS path when `carried`) plus
    /// the deviation the contacts caused. True if a grain has moved more
    /// than half the skin since the candidate list was built.
    fn implicit_substep(&mut self, h: f64, half_skin2: f64, (k, n): (usize, usize), carried: Option<(&[Vector<D>], &[Vector<D>], bool)>, outer_dt: f64) -> Result<bool> {
        let ng = self.grains.len();
        let drift: Vec<Vector<D>> = match carried {
            Some((end, _, _)) => (0..ng).map(|i| (end[i] - self.start[i]) * (1.0 / outer_dt)).collect(),
            None => vec![],
        };
        let dv0: Vec<Vector<D>> = match carried {
            Some(_) => (0..ng).map(|i| self.grains.vel[i] - drift[i]).collect(),
            None => vec![Vector::zero(); ng],
        };
        let base = match carried {
            Some(_) => Base::Carried { drift: &drift },
            None => Base::Free { gravity: self.params.gravity },
        };
        let apply = carried.is_none_or(|c| c.2);
        let input = StepInput { h, base, dv0: &dv0, apply };
        // Each candidate's law (its index in the table) and its geometry at the start.
        let (grains, walls, planes, laws) = (&self.grains, &self.walls, &self.planes, &self.laws);
        let info = |s: &PairSlot<D>| {
            let (mi, mj) = pair_materials(grains, walls, planes, s);
            (laws.index(mi, mj), slot_geometry(s, grains, walls, planes).0)
        };
        let out = self.implicit.step(&self.grains, &mut self.pairs, &input, laws.as_slice(), &info);
        let out = out.map_err(|e| Error::DemNotConverged {
            iterations: e.iterations,
            residual: e.residual,
            time: self.time,
            step: self.step_count + 1,
        })?;
        let (before, after) = ((k - 1) as f64 / n as f64, k as f64 / n as f64);
        let g = &mut self.grains;
        let mut far = false;
        for i in 0..ng {
            match carried {
                None => {
                    if g.mass[i].is_finite() {
                        g.pos[i] += g.vel[i] * h + self.params.gravity * (0.5 * h * h) + out.dx[i];
                        g.vel[i] += self.params.gravity * h + out.dv[i];
                    } else {
                        g.pos[i] += g.vel[i] * h;
                    }
                }
                Some((end, end_vel, _)) => {
                    let path = end[i] - self.start[i];
                    let dx = g.pos[i] - (self.start[i] + path * before) + out.dx[i];
                    if k == n {
                        g.pos[i] = end[i] + dx;
                        g.vel[i] = end_vel[i] + out.dv[i];
                    } else {
                        g.pos[i] = self.start[i] + path * after + dx;
                        g.vel[i] = drift[i] + out.dv[i];
                    }
                }
            }
            if g.inertia[i].is_finite() {
                spin_add(&mut g.spin[i], &out.dw[i], 1.0);
            }
            far |= (g.pos[i] - self.pairs.built_at[i]).norm_squared() > half_skin2;
        }
        Ok(far)
    }

    /// Kick and drift every grain; true if one has moved more than half
    /// the skin (squared: `half_skin2`) since the candidate list was built.
    fn integrate(&mut self, dt: f64, half_skin2: f64) -> bool {
        let (pairs, gravity) = (&self.pairs, self.params.gravity);
        let (mass, inertia) = (&self.grains.mass, &self.grains.inertia);
        // Velocities and spins first (forces at x^k), then positions.
        for_each_grain(&mut self.grains.vel, &mut self.grains.spin, &mut self.grains.pos, |i, v, w, x| {
            let (f, t) = pairs.gather(i);
            if mass[i].is_finite() {
                *v += (f * (1.0 / mass[i]) + gravity) * dt;
            }
            if inertia[i].is_finite() {
                spin_add(w, &t, dt / inertia[i]);
            }
            *x += *v * dt;
            (*x - pairs.built_at[i]).norm_squared() > half_skin2
        })
    }

    /// Sub-step `k` of `n` of a carried step (module docs). δv and δx are
    /// not stored: they are v − (drift velocity) and x − (MPS path), exact
    /// zeros as long as no contact force has acted.
    fn integrate_carried(&mut self, dt: f64, half_skin2: f64, (k, n): (usize, usize), (end, end_vel): (&[Vector<D>], &[Vector<D>]), outer_dt: f64, apply: bool) -> bool {
        let (pairs, start) = (&self.pairs, &self.start);
        let (mass, inertia) = (&self.grains.mass, &self.grains.inertia);
        let (before, after) = ((k - 1) as f64 / n as f64, k as f64 / n as f64);
        for_each_grain(&mut self.grains.vel, &mut self.grains.spin, &mut self.grains.pos, |i, v, w, x| {
            let (f, t) = if apply { pairs.gather(i) } else { (Vector::zero(), [0.0; 3]) };
            let path = end[i] - start[i];
            let drift = path * (1.0 / outer_dt);
            let mut dv = *v - drift;
            let mut dx = *x - (start[i] + path * before);
            if mass[i].is_finite() {
                dv += f * (dt / mass[i]);
            }
            if inertia[i].is_finite() {
                spin_add(w, &t, dt / inertia[i]);
            }
            dx += dv * dt;
            if k == n {
                *x = end[i] + dx;
                *v = end_vel[i] + dv;
            } else {
                *x = start[i] + path * after + dx;
                *v = drift + dv;
            }
            (*x - pairs.built_at[i]).norm_squared() > half_skin2
        })
    }

    /// NaN and grains outside the box, reported as in outer step `step`.
    fn check_state(&self, step: u64) -> Result<()> {
        let g = &self.grains;
        for i in 0..g.len() {
            let field = if !g.pos[i].is_finite() {
                "position"
            } else if !g.vel[i].is_finite() {
                "velocity"
            } else if !g.spin[i].iter().all(|x| x.is_finite()) {
                "spin"
            } else {
                if (0..D).any(|k| !(g.pos[i][k] >= self.params.domain_min[k] && g.pos[i][k] <= self.params.domain_max[k])) {
                    return Err(Error::LeftDomain { particle: g.id[i], position: g.pos[i].0.to_vec(), time: self.time, step });
                }
                continue;
            };
            return Err(Error::NonFinite { field, particle: g.id[i], position: g.pos[i].0.to_vec(), time: self.time, step });
        }
        Ok(())
    }

    /// Total linear momentum Σ m v and angular momentum about the origin
    /// Σ (x × m v + I ω) of the grains with finite mass.
    pub fn momentum(&self) -> (Vector<D>, Spin) {
        let g = &self.grains;
        let (mut p, mut l) = (Vector::zero(), [0.0; 3]);
        for i in 0..g.len() {
            if !g.mass[i].is_finite() {
                continue;
            }
            let mv = g.vel[i] * g.mass[i];
            p += mv;
            spin_add(&mut l, &super::kinematics::moment(&g.pos[i], &mv), 1.0);
            spin_add(&mut l, &g.spin[i], g.inertia[i]);
        }
        (p, l)
    }

    /// Energy of the grains and of the springs of their contacts.
    pub fn energy(&self) -> Energy {
        let g = &self.grains;
        let mut e = Energy::default();
        for i in 0..g.len() {
            e.kinetic += 0.5 * g.mass[i] * g.vel[i].norm_squared();
            e.rotational += 0.5 * g.inertia[i] * g.spin[i].iter().map(|w| w * w).sum::<f64>();
            e.potential -= g.mass[i] * self.params.gravity.dot(&g.pos[i]);
        }
        for s in self.pairs.slots.iter().filter(|s| s.active) {
            let law = self.slot_law(s);
            e.spring += 0.5 * s.state.spring_n * s.state.spring_n / law.kn;
            if law.ks > 0.0 {
                e.spring += 0.5 * s.state.spring_s.norm_squared() / law.ks;
            }
        }
        e
    }

    fn slot_law(&self, s: &PairSlot<D>) -> &super::material::PairLaw {
        pair_law(&self.grains, &self.walls, &self.planes, &self.laws, s)
    }

    /// The contacts now, for output: the two centres (for a plane, the
    /// contact point), normal force (> 0 compression), tangential force
    /// magnitude, and whether the contact is a bond.
    pub fn contact_network(&self) -> Vec<ContactRecord<D>> {
        let g = &self.grains;
        self.pairs
            .slots
            .iter()
            .filter(|s| s.active)
            .map(|s| {
                let a = g.pos[s.i as usize];
                let b = match s.partner {
                    Partner::Grain(j) => g.pos[j as usize],
                    Partner::Wall(w) => self.walls.pos[w as usize],
                    Partner::Plane(k) => {
                        let p = &self.planes[k as usize];
                        a - p.normal * (a - p.point).dot(&p.normal)
                    }
                };
                ContactRecord { ids: key_ids(s.state.key), a, b, normal_force: s.f_n, tangential_force: s.f_s, bonded: s.state.bonded, with_wall: !matches!(s.partner, Partner::Grain(_)) }
            })
            .collect()
    }

    /// Σ f_i ⊗ (x_j − x_i) over the grain–grain contacts whose mid-point
    /// `inside` accepts, f_i the force of the last evaluation on i: the
    /// contact part of the Love–Weber mean stress, V σ_ab = Σ f_a l_b
    /// (tension positive; docs/physics.md §15.9). Contacts with walls and
    /// planes are left out.
    pub fn contact_stress_sum(&self, inside: impl Fn(Vector<D>) -> bool) -> [[f64; D]; D] {
        let g = &self.grains;
        let mut sum = [[0.0; D]; D];
        for s in self.pairs.slots.iter().filter(|s| s.active) {
            let Partner::Grain(j) = s.partner else { continue };
            let (xi, xj) = (g.pos[s.i as usize], g.pos[j as usize]);
            if !inside((xi + xj) * 0.5) {
                continue;
            }
            let l = xj - xi;
            for (a, row) in sum.iter_mut().enumerate() {
                for (b, v) in row.iter_mut().enumerate() {
                    *v += s.force_i[a] * l[b];
                }
            }
        }
        sum
    }

    /// Contacts of each grain now (its coordination number).
    pub fn coordination(&self) -> Vec<usize> {
        (0..self.grains.len()).map(|i| self.pairs.active_count(i)).collect()
    }

    /// The explicit stability limits of a sub-step (docs/physics.md §15),
    /// the spring, δt < 2√(m/k_n), and the dashpot, δt < 2m/(Z η_n), with m
    /// the smallest grain mass and Z the largest coordination number now (at
    /// least 1): each as (name, limit, formula with its values). None for
    /// the implicit integrator, which has no such limit, or without grains.
    fn explicit_limits(&self) -> Option<[(&'static str, f64, String); 2]> {
        if self.params.integrator == Integrator::Implicit {
            return None;
        }
        let g = &self.grains;
        let m = g.mass.iter().cloned().filter(|m| m.is_finite()).fold(f64::INFINITY, f64::min);
        if !m.is_finite() {
            return None;
        }
        let used = |k: usize| g.material.iter().any(|&x| x as usize == k);
        let (kn, eta) = self.materials.iter().enumerate().filter(|(k, _)| used(*k)).fold((0.0f64, 0.0f64), |(a, b), (_, mat)| (a.max(mat.normal_stiffness), b.max(mat.normal_damping)));
        let z = self.coordination().into_iter().max().unwrap_or(0).max(1) as f64;
        let spring = 2.0 * (m / kn).sqrt();
        let dashpot = if eta > 0.0 { 2.0 * m / (z * eta) } else { f64::INFINITY };
        Some([
            ("spring", spring, format!("2 sqrt(m/k_n) with m = {m:.4e} kg, k_n = {kn:.3e} N/m")),
            ("dashpot", dashpot, format!("2 m/(Z eta_n) with m = {m:.4e} kg, Z = {z}, eta_n = {eta:.3e} N s/m")),
        ])
    }

    /// The explicit limits that a sub-step `dt` exceeds ([`Dem::explicit_limits`]);
    /// each warning says by how much and how many sub-steps would do.
    pub fn stability_warnings(&self, dt: f64) -> Vec<StabilityWarning> {
        let Some(limits) = self.explicit_limits() else { return vec![] };
        let outer = self.params.substeps as f64;
        let mut out = vec![];
        for (limit, limit_dt, what) in limits {
            if dt > limit_dt {
                let need = (outer * dt / limit_dt).ceil();
                out.push(StabilityWarning {
                    limit,
                    limit_dt,
                    dt,
                    message: format!("DEM sub-step {dt:.3e} s exceeds the explicit {limit} limit {what} = {limit_dt:.3e} s by {:.2}x; use at least {need} sub-steps per step", dt / limit_dt),
                    formula: what,
                    substeps_needed: need as u64,
                });
            }
        }
        out
    }

    /// The longest step the DEM can be sub-cycled over: `substeps` times the
    /// tighter explicit limit (infinite for the implicit integrator). An
    /// adaptive run keeps its steps below it.
    pub fn max_outer_dt(&self) -> f64 {
        self.explicit_limits().map_or(f64::INFINITY, |l| self.params.substeps as f64 * l[0].1.min(l[1].1))
    }
}

/// One contact of [`Dem::contact_network`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord<const D: usize> {
    pub ids: (u32, u32),
    pub a: Vector<D>,
    pub b: Vector<D>,
    pub normal_force: f64,
    pub tangential_force: f64,
    pub bonded: bool,
    pub with_wall: bool,
}

/// `f(i, v, ω, x)` for every grain, in parallel when there are many; true
/// if any call returned true.
fn for_each_grain<const D: usize>(vel: &mut [Vector<D>], spin: &mut [Spin], pos: &mut [Vector<D>], f: impl Fn(usize, &mut Vector<D>, &mut Spin, &mut Vector<D>) -> bool + Sync + Send) -> bool {
    if pos.len() < crate::parallel::SEQUENTIAL_BELOW {
        (0..pos.len()).fold(false, |any, i| f(i, &mut vel[i], &mut spin[i], &mut pos[i]) | any)
    } else {
        use rayon::prelude::*;
        vel.par_iter_mut()
            .zip(spin.par_iter_mut())
            .zip(pos.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .map(|(i, ((v, w), x))| f(i, v, w, x))
            .reduce(|| false, |a, b| a | b)
    }
}

fn grain_pair_geometry<const D: usize>(g: &Grains<D>, i: usize, j: usize) -> ContactGeometry<D> {
    two_disk_geometry(g.pos[i], g.radius[i], g.pos[j], g.radius[j])
}

#[inline]
fn two_disk_geometry<const D: usize>(xi: Vector<D>, ri: f64, xj: Vector<D>, rj: f64) -> ContactGeometry<D> {
    let r = xj - xi;
    let dist = r.norm();
    let normal = if dist > 0.0 { r * (1.0 / dist) } else { Vector::zero() };
    let overlap = ri + rj - dist;
    ContactGeometry { normal, overlap, arm_i: ri - 0.5 * overlap, arm_j: rj - 0.5 * overlap, mean_diameter: ri + rj }
}

/// Geometry, relative contact-point velocity, and the law's forces for one
/// candidate pair in one sub-step (inlined into the sub-step's pass: it
/// runs 100 times per step for every candidate).
#[inline(always)]
fn evaluate_slot<const D: usize>(s: &mut PairSlot<D>, g: &Grains<D>, walls: &WallDisks<D>, planes: &[Plane<D>], laws: &LawTable, dt: f64) {
    let i = s.i as usize;
    let (geo, vj, wj, mj) = slot_geometry(s, g, walls, planes);
    let law = laws.get(g.material[i], mj);
    let fresh = !s.active;
    if fresh {
        if geo.overlap <= 0.0 {
            clear_output(s);
            return;
        }
        s.state = contact_law::begin(s.state.key, &geo, law);
        s.active = true;
    }
    let ci = g.vel[i] + spin_cross(&g.spin[i], &(geo.normal * geo.arm_i));
    let cj = vj + spin_cross(&wj, &(geo.normal * (-geo.arm_j)));
    let u = ci - cj;
    let (f, outcome) = contact_law::evaluate(&mut s.state, &geo, &u, dt, law, fresh);
    match outcome {
        Outcome::Active => {
            s.force_i = f.on_i(&geo.normal);
            let (ti, tj) = f.torques(&geo);
            s.torque_i = ti;
            s.torque_j = tj;
            s.f_n = f.normal;
            s.f_s = f.tangential.norm();
            s.strain = geo.overlap / geo.mean_diameter;
        }
        Outcome::Separated => {
            s.active = false;
            clear_output(s);
        }
        Outcome::Broke { tension } => {
            s.active = false;
            s.broke = Some(tension);
            clear_output(s);
        }
    }
}

/// The contact law of a candidate pair.
#[inline]
fn pair_law<'a, const D: usize>(g: &Grains<D>, walls: &WallDisks<D>, planes: &[Plane<D>], laws: &'a LawTable, s: &PairSlot<D>) -> &'a PairLaw {
    let (mi, mj) = pair_materials(g, walls, planes, s);
    laws.get(mi, mj)
}

/// The materials of a candidate pair's two sides.
#[inline]
fn pair_materials<const D: usize>(g: &Grains<D>, walls: &WallDisks<D>, planes: &[Plane<D>], s: &PairSlot<D>) -> (u16, u16) {
    let mi = g.material[s.i as usize];
    let mj = match s.partner {
        Partner::Grain(j) => g.material[j as usize],
        Partner::Wall(w) => walls.material[w as usize],
        Partner::Plane(k) => planes[k as usize].material,
    };
    (mi, mj)
}

/// Geometry of a candidate pair now, and its partner's velocity, spin and
/// material (a wall or plane is at rest).
fn slot_geometry<const D: usize>(s: &PairSlot<D>, g: &Grains<D>, walls: &WallDisks<D>, planes: &[Plane<D>]) -> (ContactGeometry<D>, Vector<D>, Spin, u16) {
    let i = s.i as usize;
    let zero_spin: Spin = [0.0; 3];
    match s.partner {
        Partner::Grain(j) => {
            let j = j as usize;
            (grain_pair_geometry(g, i, j), g.vel[j], g.spin[j], g.material[j])
        }
        Partner::Wall(w) => {
            let w = w as usize;
            (two_disk_geometry(g.pos[i], g.radius[i], walls.pos[w], walls.radius[w]), Vector::zero(), zero_spin, walls.material[w])
        }
        Partner::Plane(k) => {
            let p = &planes[k as usize];
            let overlap = g.radius[i] - (g.pos[i] - p.point).dot(&p.normal);
            let geo = ContactGeometry { normal: -p.normal, overlap, arm_i: g.radius[i] - 0.5 * overlap, arm_j: 0.0, mean_diameter: 2.0 * g.radius[i] };
            (geo, Vector::zero(), zero_spin, p.material)
        }
    }
}

/// A slot that carries no force now.
pub(super) fn clear_output<const D: usize>(s: &mut PairSlot<D>) {
    s.force_i = Vector::zero();
    s.torque_i = [0.0; 3];
    s.torque_j = [0.0; 3];
    s.f_n = 0.0;
    s.f_s = 0.0;
    s.strain = 0.0;
}
