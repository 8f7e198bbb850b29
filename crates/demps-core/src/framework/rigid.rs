//! Passively moving rigid bodies in the MPS step (Koshizuka, Nobe & Oka
//! 1998; docs/physics.md §16.3).
//!
//! The body's particles take part in the MPS step as fluid of the body's
//! density. Then, per body, with m_k = ρ_k V and q_k the particle's offset
//! from the centroid at the start of the step:
//!
//!   T = Σ m_k u_k / Σ m_k,   L = Σ m_k q_k × (u_k − T),   ω = I⁻¹ L,
//!
//! the centroid moves by T Δt and the orientation turns by ω Δt; the
//! particles are re-placed from the stored reference shape,
//! r_k = c + R q_k^ref, and get u_k = T + ω × q_k. Re-placing from the
//! reference keeps the shape to round-off however long the run, and ω is
//! recomputed from L with the inertia of the new orientation, so a torque-
//! free body keeps its angular momentum exactly (in 3D I changes as the
//! body turns).

use super::contact_film::{give_film, FilmScratch};
use super::{SolidModel, StepView};
use crate::dem::kinematics::{det3, moment, solve_spin, spin_cross, spin_times, Spin};
use crate::error::{input_err, Result};
use crate::particles::{Kind, Particles, NO_BODY};
use crate::state::{State, Values};
use crate::vector::Vector;

/// A unit quaternion (w, x, y, z): the body's orientation. In 2D it stays
/// a rotation about z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orientation(pub [f64; 4]);

impl Orientation {
    pub const IDENTITY: Orientation = Orientation([1.0, 0.0, 0.0, 0.0]);

    /// Turned by the rotation vector ω Δt (applied after the current one).
    pub fn turned(self, w: &Spin, dt: f64) -> Orientation {
        let a = [w[0] * dt, w[1] * dt, w[2] * dt];
        let angle = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if angle == 0.0 {
            return self;
        }
        let (s, c) = (0.5 * angle).sin_cos();
        let r = [c, s * a[0] / angle, s * a[1] / angle, s * a[2] / angle];
        let q = self.0;
        let p = [
            r[0] * q[0] - r[1] * q[1] - r[2] * q[2] - r[3] * q[3],
            r[0] * q[1] + r[1] * q[0] + r[2] * q[3] - r[3] * q[2],
            r[0] * q[2] - r[1] * q[3] + r[2] * q[0] + r[3] * q[1],
            r[0] * q[3] + r[1] * q[2] - r[2] * q[1] + r[3] * q[0],
        ];
        let n = p.iter().map(|x| x * x).sum::<f64>().sqrt();
        Orientation(p.map(|x| x / n))
    }

    /// The inverse turn R⁻¹ = Rᵀ (the conjugate quaternion).
    pub fn inverse(self) -> Orientation {
        let [w, x, y, z] = self.0;
        Orientation([w, -x, -y, -z])
    }

    /// R as a 3×3 matrix (2D: a turn about z, the top-left block).
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        let [w, x, y, z] = self.0;
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    }

    /// R A Rᵀ: a tensor of the body's frame (its inertia) in space.
    pub fn rotate_tensor(&self, a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let r = self.matrix();
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| (0..3).map(|l| r[i][k] * a[k][l] * r[j][l]).sum::<f64>()).sum()))
    }

    /// R v for an in-space vector.
    pub fn rotate<const D: usize>(&self, v: &Vector<D>) -> Vector<D> {
        let [w, x, y, z] = self.0;
        let u = [v[0], v[1], if D == 3 { v[2] } else { 0.0 }];
        // v' = v + 2 w (q × v) + 2 q × (q × v), q = (x, y, z).
        let t = [2.0 * (y * u[2] - z * u[1]), 2.0 * (z * u[0] - x * u[2]), 2.0 * (x * u[1] - y * u[0])];
        let out = [
            u[0] + w * t[0] + (y * t[2] - z * t[1]),
            u[1] + w * t[1] + (z * t[0] - x * t[2]),
            u[2] + w * t[2] + (x * t[1] - y * t[0]),
        ];
        Vector(std::array::from_fn(|k| out[k]))
    }
}

/// A prescribed motion of a body (a wavemaker's piston or flap, a body
/// driven through the water): the displacement of its reference point from
/// where it was at t = 0 and the turn about that point, with their rates.
#[derive(Clone, Debug, PartialEq)]
pub enum Motion<const D: usize> {
    /// x(t) = r(t) a sin(2π t/T), ramped in over `ramp` seconds by
    /// r(t) = (1 − cos(π t/ramp))/2 (r = 1 after), so that the motion
    /// starts from rest without a jolt. The body does not turn.
    Sine { amplitude: Vector<D>, period: f64, ramp: f64 },
    /// Displacements at increasing times, linear in between (the velocity
    /// the slope), held at the ends. The body does not turn.
    Series { times: Vec<f64>, values: Vec<Vector<D>> },
    /// A flap hinged at `hinge`: it turns about the hinge by θ(t) = r(t) Θ
    /// sin(2π t/T) (`angle` Θ [rad], r the ramp of `Sine`), about the axis
    /// across the tank (`flap_axis`), θ > 0 tipping its top towards +x.
    Flap { angle: f64, period: f64, ramp: f64, hinge: Vector<D> },
}

/// r(t) sin(2π t/T) and its rate, r the ramp of `Motion::Sine`.
fn ramped_sine(t: f64, period: f64, ramp: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI / period;
    let (r, dr) = if ramp > 0.0 && t < ramp {
        let a = std::f64::consts::PI / ramp;
        (0.5 * (1.0 - (a * t).cos()), 0.5 * a * (a * t).sin())
    } else {
        (1.0, 0.0)
    };
    let (sn, cs) = (w * t).sin_cos();
    (r * sn, dr * sn + r * w * cs)
}

/// The unit axis a flap turns about: the one that tips the vertical (the
/// last axis) towards +x, −z in 2D and +y in 3D.
pub fn flap_axis<const D: usize>() -> Spin {
    if D == 2 { [0.0, 0.0, -1.0] } else { [0.0, 1.0, 0.0] }
}

impl<const D: usize> Motion<D> {
    pub fn validate(&self) -> Result<()> {
        let timing = |period: f64, ramp: f64| {
            if !(period.is_finite() && period > 0.0) || !(ramp.is_finite() && ramp >= 0.0) {
                return input_err("motion", format!("period {period} must be > 0 and ramp {ramp} >= 0"));
            }
            Ok(())
        };
        match self {
            Motion::Sine { amplitude, period, ramp } => {
                timing(*period, *ramp)?;
                if !amplitude.is_finite() {
                    return input_err("motion", "the amplitude is not finite");
                }
            }
            Motion::Series { times, values } => {
                if times.len() < 2 || times.len() != values.len() {
                    return input_err("motion", format!("{} times and {} displacements: need as many, at least 2", times.len(), values.len()));
                }
                if let Some(w) = times.windows(2).position(|w| !(w[1] > w[0])) {
                    return input_err("motion", format!("times must increase: {} then {}", times[w], times[w + 1]));
                }
                if values.iter().any(|v| !v.is_finite()) || times.iter().any(|t| !t.is_finite()) {
                    return input_err("motion", "a time or displacement is not finite");
                }
            }
            Motion::Flap { angle, period, ramp, hinge } => {
                timing(*period, *ramp)?;
                if !(angle.is_finite() && angle.abs() < 0.5 * std::f64::consts::PI) || !hinge.is_finite() {
                    return input_err("motion", format!("flap angle {angle} rad must be finite and under π/2, the hinge finite"));
                }
            }
        }
        Ok(())
    }

    /// Displacement and velocity at time t of the motion's reference point:
    /// the centroid for `Sine` and `Series`, the hinge (which stays put)
    /// for `Flap`.
    pub fn at(&self, t: f64) -> (Vector<D>, Vector<D>) {
        match self {
            Motion::Sine { amplitude, period, ramp } => {
                let (x, v) = ramped_sine(t, *period, *ramp);
                (*amplitude * x, *amplitude * v)
            }
            Motion::Series { times, values } => {
                let n = times.len();
                if t <= times[0] {
                    return (values[0], Vector::zero());
                }
                if t >= times[n - 1] {
                    return (values[n - 1], Vector::zero());
                }
                let k = times.partition_point(|&x| x <= t) - 1;
                let f = (t - times[k]) / (times[k + 1] - times[k]);
                let slope = (values[k + 1] - values[k]) * (1.0 / (times[k + 1] - times[k]));
                (values[k] + (values[k + 1] - values[k]) * f, slope)
            }
            Motion::Flap { .. } => (Vector::zero(), Vector::zero()),
        }
    }

    /// The turn θ(t) [rad] about the reference point and its rate (zero
    /// but for `Flap`), about `flap_axis`.
    pub fn angle_at(&self, t: f64) -> (f64, f64) {
        match self {
            Motion::Flap { angle, period, ramp, .. } => {
                let (x, v) = ramped_sine(t, *period, *ramp);
                (angle * x, angle * v)
            }
            _ => (0.0, 0.0),
        }
    }

    /// Moves a body from `time` to `time + dt`: its centroid and orientation
    /// by the increments of the motion (exact, wherever the body was when the
    /// motion began), and returns its translational velocity T and spin ω at
    /// the step's end (a particle at offset q moves at T + ω × q).
    pub fn advance(&self, centroid: &mut Vector<D>, orientation: &mut Orientation, time: f64, dt: f64) -> (Vector<D>, Spin) {
        let ((x0, _), (x1, v1)) = (self.at(time), self.at(time + dt));
        *centroid += x1 - x0;
        let ((a0, _), (a1, rate)) = (self.angle_at(time), self.angle_at(time + dt));
        if a1 == a0 && rate == 0.0 {
            return (v1, [0.0; 3]);
        }
        let axis = flap_axis::<D>();
        let pivot = match self {
            Motion::Flap { hinge, .. } => *hinge,
            _ => *centroid,
        };
        let turn = Orientation::IDENTITY.turned(&axis, a1 - a0);
        *centroid = pivot + turn.rotate(&(*centroid - pivot));
        *orientation = orientation.turned(&axis, a1 - a0);
        let w = axis.map(|c| c * rate);
        (v1 + spin_cross(&w, &(*centroid - pivot)), w)
    }
}

/// One body: its particles, their reference shape and its rigid state.
#[derive(Clone, Debug)]
pub struct RigidBody<const D: usize> {
    /// Particle indices of the body.
    pub particles: Vec<u32>,
    /// Offsets from the centroid at orientation identity.
    pub reference: Vec<Vector<D>>,
    /// Particle weights m_k / V (their densities).
    pub weight: Vec<f64>,
    pub centroid: Vector<D>,
    pub orientation: Orientation,
    /// Translational velocity T and angular velocity ω after the last step.
    pub velocity: Vector<D>,
    pub spin: Spin,
    /// Force on the body other than its weight over the last step, F =
    /// M (T^{n+1} − T^n)/Δt − M g, and torque about the centroid, τ =
    /// (L^{n+1} − L^n)/Δt, with M = Σ_k ρ_k V and L the angular momentum
    /// (V = l0^D the particle volume): the fluid's and the walls' action
    /// [N and N m in 3D; per metre of depth in 2D]. Recomputed every step
    /// (not state); zero before the first.
    pub force: Vector<D>,
    pub torque: Spin,
    /// A prescribed motion: the body follows it instead of the water (its
    /// `force` is then the one the water and gravity would have given it).
    pub motion: Option<Motion<D>>,
    /// Scratch of `after_step` (offsets, velocities), kept so that a step
    /// allocates nothing.
    q: Vec<Vector<D>>,
    u: Vec<Vector<D>>,
}

impl<const D: usize> RigidBody<D> {
    /// The body made of `particles` as they are now (their velocities give
    /// its initial T and ω in the least-squares sense of the step).
    pub fn new(particles: Vec<u32>, p: &Particles<D>) -> Result<Self> {
        if particles.is_empty() {
            return input_err("rigid.bodies", "a body without particles");
        }
        for &i in &particles {
            if i as usize >= p.len() || p.kind[i as usize] != Kind::Solid {
                return input_err("rigid.bodies", format!("particle {i} is not a solid particle"));
            }
        }
        let weight: Vec<f64> = particles.iter().map(|&i| p.density[i as usize]).collect();
        let total: f64 = weight.iter().sum();
        let mut c = Vector::zero();
        for (&i, &m) in particles.iter().zip(&weight) {
            c += p.pos[i as usize] * m;
        }
        let centroid = c * (1.0 / total);
        let reference: Vec<Vector<D>> = particles.iter().map(|&i| p.pos[i as usize] - centroid).collect();
        let mut body = RigidBody { particles, reference, weight, centroid, orientation: Orientation::IDENTITY, velocity: Vector::zero(), spin: [0.0; 3], force: Vector::zero(), torque: [0.0; 3], motion: None, q: vec![], u: vec![] };
        if body.particles.len() > 1 && !inverse_inertia_exists::<D>(&body.offsets(), &body.weight) {
            return input_err("rigid.bodies", "the body's particles are collinear: its inertia cannot be inverted");
        }
        let u: Vec<Vector<D>> = body.particles.iter().map(|&i| p.vel[i as usize]).collect();
        (body.velocity, body.spin) = body.rigid_motion(&u);
        Ok(body)
    }

    /// Offsets R q_k^ref at the current orientation.
    pub fn offsets(&self) -> Vec<Vector<D>> {
        let mut q = Vec::with_capacity(self.reference.len());
        self.offsets_into(&mut q);
        q
    }

    fn offsets_into(&self, q: &mut Vec<Vector<D>>) {
        q.clear();
        q.extend(self.reference.iter().map(|r| self.orientation.rotate(r)));
    }

    pub fn mass_per_volume(&self) -> f64 {
        self.weight.iter().sum()
    }

    /// T and L (about the centroid) of particle velocities `u` at offsets `q`.
    fn momentum(&self, q: &[Vector<D>], u: &[Vector<D>]) -> (Vector<D>, Spin) {
        let mut t = Vector::zero();
        for (uk, &m) in u.iter().zip(&self.weight) {
            t += *uk * m;
        }
        let t = t * (1.0 / self.mass_per_volume());
        (t, angular_momentum(q, &self.weight, u, &t))
    }

    /// T and ω of particle velocities `u` about the current offsets.
    fn rigid_motion(&self, u: &[Vector<D>]) -> (Vector<D>, Spin) {
        let q = self.offsets();
        let (t, l) = self.momentum(&q, u);
        (t, angular_velocity(&q, &self.weight, &l))
    }

    /// Angular momentum (per unit volume of particle) about the centroid.
    pub fn angular_momentum(&self) -> Spin {
        let q = self.offsets();
        let u: Vec<Vector<D>> = q.iter().map(|qk| self.velocity + spin_cross(&self.spin, qk)).collect();
        angular_momentum(&q, &self.weight, &u, &self.velocity)
    }

    /// The rigid projection of the step from `time` to `time + dt`;
    /// `gravity` and the particle volume `volume` give the body's force and
    /// torque (`force`, `torque`). A body with a prescribed motion is then
    /// put where the motion says, at its velocity (`Motion::advance`).
    fn after_step(&mut self, p: &mut Particles<D>, time: f64, dt: f64, gravity: Vector<D>, volume: f64) {
        let (mut q, mut u) = (std::mem::take(&mut self.q), std::mem::take(&mut self.u));
        self.offsets_into(&mut q);
        let (velocity_before, momentum_before) = (self.velocity, spin_times(&inertia(&q, &self.weight), &self.spin));
        u.clear();
        u.extend(self.particles.iter().map(|&i| p.vel[i as usize]));
        let (t, l) = self.momentum(&q, &u);
        let mut w = angular_velocity(&q, &self.weight, &l);
        let mut t_body = t;
        if let Some(m) = &self.motion {
            (t_body, w) = m.advance(&mut self.centroid, &mut self.orientation, time, dt);
            self.offsets_into(&mut q);
        } else {
            self.centroid += t * dt;
            self.orientation = self.orientation.turned(&w, dt);
            self.offsets_into(&mut q);
            // ω from L with the inertia of the new orientation (module docs).
            w = angular_velocity(&q, &self.weight, &l);
        }
        let (t_fluid, t) = (t, t_body);
        for (k, &i) in self.particles.iter().enumerate() {
            p.pos[i as usize] = self.centroid + q[k];
            p.vel[i as usize] = t + spin_cross(&w, &q[k]);
        }
        let free = self.motion.is_none();
        self.velocity = t;
        self.spin = w;
        (self.q, self.u) = (q, u);
        let mass = self.mass_per_volume() * volume;
        // A driven body: the force is what the step's water and gravity
        // would have given it, from the velocity they left it with.
        let t_force = if free { t } else { t_fluid };
        self.force = ((t_force - velocity_before) * (1.0 / dt) - gravity) * mass;
        self.torque = std::array::from_fn(|a| (l[a] - momentum_before[a]) * volume / dt);
    }
}

fn angular_momentum<const D: usize>(q: &[Vector<D>], m: &[f64], u: &[Vector<D>], t: &Vector<D>) -> Spin {
    let mut l = [0.0; 3];
    for k in 0..q.len() {
        let mk = moment(&q[k], &((u[k] - *t) * m[k]));
        for a in 0..3 {
            l[a] += mk[a];
        }
    }
    l
}

/// I = Σ m (|q|² 1 − q qᵀ) as a 3×3 matrix (2D: only I_zz matters).
fn inertia<const D: usize>(q: &[Vector<D>], m: &[f64]) -> [[f64; 3]; 3] {
    let mut i3 = [[0.0; 3]; 3];
    for (qk, &mk) in q.iter().zip(m) {
        let v = [qk[0], qk[1], if D == 3 { qk[2] } else { 0.0 }];
        let r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        for a in 0..3 {
            for b in 0..3 {
                i3[a][b] += mk * (if a == b { r2 } else { 0.0 } - v[a] * v[b]);
            }
        }
    }
    i3
}

fn inverse_inertia_exists<const D: usize>(q: &[Vector<D>], m: &[f64]) -> bool {
    let i = inertia(q, m);
    let scale = i[0][0] + i[1][1] + i[2][2];
    if D == 2 {
        i[2][2] > 1e-12 * scale
    } else {
        det3(&i).abs() > 1e-12 * scale.powi(3)
    }
}

/// ω = I⁻¹ L (a single particle, whose inertia is zero, does not rotate).
fn angular_velocity<const D: usize>(q: &[Vector<D>], m: &[f64], l: &Spin) -> Spin {
    solve_spin::<D>(&inertia(q, m), l)
}

/// Every rigid body of a run.
#[derive(Clone, Debug, Default)]
pub struct RigidBodies<const D: usize> {
    pub bodies: Vec<RigidBody<D>>,
    /// The bodies' n* between hooks 3 and 4 (`before_pressure`), body by body.
    kept_n: Vec<f64>,
    /// The film under a body resting on a wall (`contact_film`); off, the
    /// wall seals the contact (kept for the tests that measure the film).
    pub film: bool,
    film_scratch: FilmScratch,
}

impl<const D: usize> RigidBodies<D> {
    /// Bodies from groups of particle indices; a particle may belong to one body only.
    pub fn new(groups: Vec<Vec<u32>>, p: &Particles<D>) -> Result<Self> {
        let mut owner = vec![usize::MAX; p.len()];
        for (b, g) in groups.iter().enumerate() {
            for &i in g {
                if (i as usize) < owner.len() {
                    if owner[i as usize] != usize::MAX {
                        return input_err("rigid.bodies", format!("particle {i} is in bodies {} and {b}", owner[i as usize]));
                    }
                    owner[i as usize] = b;
                }
            }
        }
        let bodies = groups.into_iter().map(|g| RigidBody::new(g, p)).collect::<Result<Vec<_>>>()?;
        Ok(RigidBodies { bodies, kept_n: vec![], film: true, film_scratch: FilmScratch::default() })
    }

}

impl<const D: usize> SolidModel<D> for RigidBodies<D> {
    fn name(&self) -> &'static str {
        "rigid"
    }

    /// Each particle's body (`Particles::body`): the viscous term skips the
    /// pairs within a body.
    fn attach(&mut self, p: &mut Particles<D>) {
        p.body.resize(p.len(), NO_BODY);
        for (k, body) in self.bodies.iter().enumerate() {
            for &i in &body.particles {
                p.body[i as usize] = k as u32;
            }
        }
    }

    /// No density-error source in a body (docs/physics.md §16.3): its
    /// particles keep their relative places, so a number density other than
    /// n0 inside it (a hexagonal lump's packing, a row next to a wall) is
    /// not an error the pressure could correct. Left in, it is a constant
    /// source that the projection cannot remove, whose pressure (negative
    /// where the body is less dense than the lattice) is then clamped: the
    /// body's particles read p = 0 while it is under water. Setting n* = n0
    /// leaves the velocity-divergence part of the mixed source, which keeps
    /// the water from entering the body; the surface flags are already set,
    /// and `after_pressure` puts the body's n* back for the output.
    fn before_pressure(&mut self, s: &mut StepView<'_, D>) -> Result<()> {
        let p = &mut *s.particles;
        self.kept_n.clear();
        for b in &self.bodies {
            for &i in &b.particles {
                let i = i as usize;
                self.kept_n.push(p.number_density[i]);
                if !p.free_surface[i] {
                    p.number_density[i] = s.n0;
                }
            }
        }
        Ok(())
    }

    fn gives_pressures(&self) -> bool {
        self.film
    }

    /// The film under a body resting on a wall (docs/physics.md §16.3).
    fn given_pressures(&mut self, s: &StepView<'_, D>, fixed: &mut [f64]) -> Result<bool> {
        let mut any = false;
        if self.film {
            for b in &self.bodies {
                any |= give_film(s, &b.particles, fixed, &mut self.film_scratch);
            }
        }
        Ok(any)
    }

    fn after_pressure(&mut self, s: &mut StepView<'_, D>) -> Result<()> {
        let n = &mut s.particles.number_density;
        let mut kept = self.kept_n.iter();
        for b in &self.bodies {
            for &i in &b.particles {
                n[i as usize] = *kept.next().expect("one kept n* per body particle");
            }
        }
        Ok(())
    }

    fn after_step(&mut self, s: &mut StepView<'_, D>) -> Result<()> {
        let volume = s.params.l0.powi(D as i32);
        for b in &mut self.bodies {
            b.after_step(s.particles, s.time, s.dt, s.params.gravity, volume);
        }
        Ok(())
    }

    fn renumber(&mut self, new_index: &[u32]) {
        for body in &mut self.bodies {
            body.particles.iter_mut().for_each(|i| *i = new_index[*i as usize]);
        }
    }

    /// Each body's centroid, orientation, T, ω, and the particle indices of
    /// every body in turn (`rigid.`).
    fn save_state(&self, s: &mut State) {
        let b = &self.bodies;
        s.vectors("rigid.centroid", &b.iter().map(|b| b.centroid).collect::<Vec<_>>());
        s.rows("rigid.orientation", b.iter().map(|b| b.orientation.0));
        s.vectors("rigid.velocity", &b.iter().map(|b| b.velocity).collect::<Vec<_>>());
        s.rows("rigid.spin", b.iter().map(|b| b.spin));
        let idx: Vec<u32> = b.iter().flat_map(|b| b.particles.iter().copied()).collect();
        s.put("rigid.particles", vec![idx.len()], Values::U32(idx));
    }

    fn restore_state(&mut self, s: &State, n_particles: usize) -> Result<()> {
        let nb = self.bodies.len();
        let centroid = s.vectors_of::<D>("rigid.centroid", nb)?;
        let orientation = s.rows_array::<4>("rigid.orientation", nb)?;
        let velocity = s.vectors_of::<D>("rigid.velocity", nb)?;
        let spin = s.rows_array::<3>("rigid.spin", nb)?;
        let total = self.bodies.iter().map(|b| b.particles.len()).sum();
        let idx = s.u32s("rigid.particles", &[total])?;
        if let Some(&i) = idx.iter().find(|&&i| i as usize >= n_particles) {
            return input_err("checkpoint.rigid.particles", format!("{i} is not a particle index"));
        }
        let mut at = 0;
        for (k, b) in self.bodies.iter_mut().enumerate() {
            b.centroid = centroid[k];
            b.orientation = Orientation(orientation[k]);
            b.velocity = velocity[k];
            b.spin = spin[k];
            let m = b.particles.len();
            b.particles.copy_from_slice(&idx[at..at + m]);
            at += m;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_turn_about_z_maps_x_to_y_in_2d_and_3d() {
        let o = Orientation::IDENTITY.turned(&[0.0, 0.0, std::f64::consts::FRAC_PI_2], 1.0);
        let v2 = o.rotate(&Vector([1.0, 0.0]));
        let v3 = o.rotate(&Vector([1.0, 0.0, 0.0]));
        assert!((v2[0]).abs() < 1e-15 && (v2[1] - 1.0).abs() < 1e-15);
        assert!((v3[0]).abs() < 1e-15 && (v3[1] - 1.0).abs() < 1e-15 && v3[2].abs() < 1e-15);
    }

    #[test]
    fn angular_velocity_inverts_the_inertia_of_a_rigid_rotation() {
        // u = ω × q for an asymmetric set of points: I⁻¹ L gives ω back.
        let q: Vec<Vector<3>> = [[1.0, 0.2, -0.3], [-0.5, 0.8, 0.1], [0.1, -0.9, 0.7], [-0.6, -0.1, -0.5]].iter().map(|&v| Vector(v)).collect();
        let m = [1.0, 2.0, 0.5, 1.5];
        let w = [0.3, -1.2, 0.7];
        let u: Vec<Vector<3>> = q.iter().map(|qk| spin_cross(&w, qk)).collect();
        let l = angular_momentum(&q, &m, &u, &Vector::zero());
        let back = angular_velocity(&q, &m, &l);
        for k in 0..3 {
            assert!((back[k] - w[k]).abs() < 1e-12, "{back:?}");
        }
    }

    #[test]
    fn a_sine_motion_starts_at_rest_and_its_velocity_is_its_slope() {
        let m = Motion::<2>::Sine { amplitude: Vector([0.02, 0.0]), period: 1.0, ramp: 2.0 };
        let (x0, v0) = m.at(0.0);
        assert_eq!((x0[0], v0[0]), (0.0, 0.0));
        for &t in &[0.3, 1.7, 1.999, 2.0, 2.001, 3.4] {
            let h = 1e-6;
            let slope = (m.at(t + h).0 - m.at(t - h).0) * (0.5 / h);
            assert!((slope[0] - m.at(t).1[0]).abs() < 1e-7, "t = {t}");
        }
        // After the ramp: the plain sine.
        assert!((m.at(2.25).0[0] - 0.02).abs() < 1e-15);
    }

    #[test]
    fn a_flap_turns_its_body_about_the_hinge_by_its_angle() {
        let hinge = Vector([0.1, 0.0]);
        let m = Motion::<2>::Flap { angle: 0.1, period: 1.0, ramp: 0.5, hinge };
        m.validate().unwrap();
        let (mut c, mut o) = (Vector([0.08, 0.2]), Orientation::IDENTITY);
        let c0 = c;
        let dt = 1e-3;
        let mut v_before = Vector::zero();
        for n in 0..1250 {
            let before = c;
            let (v, w) = m.advance(&mut c, &mut o, n as f64 * dt, dt);
            // the mean of the velocities at the step's ends is the centroid's
            // slope over it, to O(dt²)
            let slope = (c - before) * (1.0 / dt);
            assert!(((v + v_before) * 0.5 - slope).norm() < 1e-5, "step {n}: {v:?} {slope:?}");
            v_before = v;
            assert!((w[2] + m.angle_at((n + 1) as f64 * dt).1).abs() < 1e-9);
        }
        // after the ramp, at t = 1.25: θ = Θ sin(2.5 π) = Θ, the top tipped towards +x
        let (theta, _) = m.angle_at(1.25);
        assert!((theta - 0.1).abs() < 1e-12);
        let exact = hinge + Orientation::IDENTITY.turned(&flap_axis::<2>(), theta).rotate(&(c0 - hinge));
        assert!((c - exact).norm() < 1e-12, "{c:?} {exact:?}");
        assert!(c[0] > c0[0]);
        assert!((o.rotate(&Vector([0.0, 1.0]))[0] - theta.sin()).abs() < 1e-12);
        let bad = Motion::<2>::Flap { angle: 2.0, period: 1.0, ramp: 0.0, hinge };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn a_series_motion_is_linear_between_its_samples_and_held_after() {
        let m = Motion::<2>::Series { times: vec![0.0, 1.0, 3.0], values: vec![Vector([0.0, 0.0]), Vector([1.0, 2.0]), Vector([1.0, 0.0])] };
        m.validate().unwrap();
        let (x, v) = m.at(0.5);
        assert_eq!((x.0, v.0), ([0.5, 1.0], [1.0, 2.0]));
        let (x, v) = m.at(2.0);
        assert_eq!((x.0, v.0), ([1.0, 1.0], [0.0, -1.0]));
        assert_eq!(m.at(5.0), (Vector([1.0, 0.0]), Vector::zero()));
        let bad = Motion::<2>::Series { times: vec![0.0, 0.0], values: vec![Vector::zero(); 2] };
        assert!(bad.validate().is_err());
    }
}
