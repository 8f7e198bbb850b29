//! Free bodies of surface walls (docs/physics.md §18.12): a wall shape that
//! moves and turns under the water's pressure integrated over its surface
//! ([`SurfaceBody::pressure_integral`]: force and torque), its weight and
//! its contact with the tank's planes — a floating or falling block
//! without particles, its surface smooth.
//!
//! The body and the water are stepped one after the other (partitioned):
//! the step's pressure is solved with the body where its velocity puts it
//! at the step's end, and its force then moves the body. A light body is
//! unstable so (the added-mass instability): the force answers the
//! body's last change of velocity with −m_a ΔV/Δt, and a step that takes
//! it at face value overshoots by m_a/m. The update therefore carries an
//! artificial added mass m* on both sides,
//!
//!   (m + m*) (V^{n+1} − V^n)/Δt = F^n + m g + m* A^{n−1},
//!
//! A^{n−1} the body's last acceleration: when the motion is steady
//! (A^n = A^{n−1}) the m* terms cancel and m A = F + m g exactly, and with
//! the force's lag F^n = F_0 − m_a A^{n−1} the step's error decays as
//! z = (m* − m_a)/(m + m*) per step: stable for every m* > (m_a − m)/2,
//! without oscillation for m* ≥ m_a. The price: a change of force reaches
//! the body's acceleration over about m*/(m + m*)/(1 − z) steps; a body
//! released from rest lags a free one by Δt g m*/m in velocity.
//!
//! The turn about the centroid is stepped the same way, with the inertia I
//! of the solid the facets close (of the body's uniform density) and an
//! artificial added inertia I* = k I:
//!
//!   (I + I*) (ω^{n+1} − ω^n)/Δt = τ^n − ω^n × (I ω^n) + I* α^{n−1},
//!
//! I in space (R I_body Rᵀ) at the step's start, then the orientation
//! turned by ω^{n+1} Δt. In 2D ω is along z and the gyroscopic term is 0.
//!
//! The lag has a price in an oscillation: with the water's lagged response
//! the update reads (m + m_a) A + (m* − m_a) Δt dA/dt = F_0, and under a
//! restoring force at frequency ω the jerk term is a damping of
//! −(m* − m_a) Δt ω² — negative for m* > m_a, a damping ratio
//! −(m* − m_a) Δt ω / (2 (m + m_a)). A floating box's roll (a 2:1 box of
//! half the water's density, 0.5 s period, Δt = 1e-3 s) kept its
//! amplitude with I* = 20 I and decayed with I* = 2 I: I* is its own
//! factor k, smaller by default than m*/m (docs/physics.md §18.12).

use super::facets::FacetWall;
use super::wall::SurfaceWalls;
use crate::dem::kinematics::{moment, solve_spin, spin_add, spin_cross, spin_times, Spin};
use crate::error::{input_err, Result};
use crate::framework::rigid::Orientation;
use crate::vector::Vector;

/// One free body: shape `shape` of the surface walls (its index among the
/// shapes, after the planes).
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceBody<const D: usize> {
    pub shape: usize,
    /// Mass [kg; kg/m in 2D].
    pub mass: f64,
    /// Its artificial added mass and inertia, clearance, reference point,
    /// release time and freedom to turn ([`BodyOptions`]).
    pub options: BodyOptions<D>,
    /// The centroid of the solid its facets close, as built (the point it
    /// turns about), and its inertia about it in the frame it was built in
    /// (3×3; 2D: I_zz) [kg m²; kg m²/m in 2D].
    pub centroid: Vector<D>,
    pub inertia: [[f64; 3]; 3],
    /// Displacement from where it was built, velocity, last acceleration
    /// (what the walls' mirrors take), and the last acceleration of the
    /// update before the contacts acted (the m* term's A^{n−1}: a contact's
    /// stop is not a lag of the water's force).
    pub displacement: Vector<D>,
    pub velocity: Vector<D>,
    pub acceleration: Vector<D>,
    pub free_acceleration: Vector<D>,
    /// Orientation from the frame it was built in, spin ω, its last rate
    /// and the rate before the contacts (the I* term's α^{n−1}).
    pub orientation: Orientation,
    pub spin: Spin,
    pub spin_rate: Spin,
    pub free_spin_rate: Spin,
    /// The water's force and torque (about the centroid) of the last step,
    /// and the contacts' (and, for a body that does not turn, the guide's
    /// torque) over it (zero where it touched nothing).
    pub force: Vector<D>,
    pub contact: Vector<D>,
    pub torque: Spin,
    pub contact_torque: Spin,
    /// Points of its surface in the frame it was built in: (point, normal
    /// into the fluid, length or area), every l0/2 (`FacetWall::quadrature`).
    pub quadrature: Vec<(Vector<D>, Vector<D>, f64)>,
}

/// Per-body settings of [`SurfaceBody::new`] beyond its shape and mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyOptions<const D: usize> {
    /// The artificial added mass m* [kg; kg/m in 2D] and the factor k of
    /// the artificial added inertia I* = k I (module docs).
    pub added_mass: f64,
    pub added_inertia: f64,
    /// The gap kept between its vertices and what it touches [m].
    pub clearance: f64,
    /// A point of the body as built, what its position is reported by.
    pub reference: Vector<D>,
    /// Held at rest until this time [s]: a run starts with no pressure
    /// (the PPE builds it over its first steps), and a body of surface
    /// walls, unlike one of particles, is not in the PPE that builds it.
    pub release: f64,
    /// It turns under the water's torque (false: it only translates, as if
    /// guided, its torque taken by the guide).
    pub rotates: bool,
    /// Coulomb friction coefficient μ of its contacts (0: frictionless);
    /// between two free bodies the geometric mean of theirs.
    pub friction: f64,
}

impl<const D: usize> SurfaceBody<D> {
    /// A body at rest where it was built, of uniform density: `mass` over
    /// the volume its facets close.
    pub fn new(walls: &SurfaceWalls<D>, shape: usize, mass: f64, o: BodyOptions<D>) -> Result<Self> {
        if shape >= walls.shapes.len() {
            return input_err("surface_body.shape", format!("{shape}: there are {} wall shapes", walls.shapes.len()));
        }
        if !(mass > 0.0 && mass.is_finite()) {
            return input_err("surface_body.mass", format!("{mass}: must be positive"));
        }
        if !(o.added_mass >= 0.0 && o.added_mass.is_finite()) {
            return input_err("surface_body.added_mass", format!("{}: must be >= 0", o.added_mass));
        }
        if !(o.added_inertia >= 0.0 && o.added_inertia.is_finite()) {
            return input_err("surface_body.added_inertia", format!("{}: must be >= 0", o.added_inertia));
        }
        if !(o.clearance >= 0.0 && o.clearance.is_finite()) {
            return input_err("surface_body.clearance", format!("{}: must be >= 0", o.clearance));
        }
        if !(o.release >= 0.0 && o.release.is_finite()) {
            return input_err("surface_body.release", format!("{}: must be >= 0", o.release));
        }
        if !(o.friction >= 0.0 && o.friction.is_finite()) {
            return input_err("surface_body.friction", format!("{}: must be >= 0", o.friction));
        }
        let s = &walls.shapes[shape];
        let (volume, centroid, second) = s.mass_properties();
        if !(volume > 0.0) {
            return input_err("surface_body.shape", format!("{shape}: its facets close a volume of {volume:e} (wound inside out?)"));
        }
        // I = ρ (tr S 1 − S), S the second moment about the centroid
        let rho = mass / volume;
        let trace = second[0][0] + second[1][1] + second[2][2];
        let inertia = std::array::from_fn(|a| std::array::from_fn(|b| rho * (if a == b { trace } else { 0.0 } - second[a][b])));
        let z = Vector::zero();
        let quadrature = s.quadrature(0.5 * walls.tables.l0.max(1e-6));
        Ok(SurfaceBody {
            shape,
            mass,
            options: o,
            centroid,
            inertia,
            displacement: z,
            velocity: z,
            acceleration: z,
            free_acceleration: z,
            orientation: Orientation::IDENTITY,
            spin: [0.0; 3],
            spin_rate: [0.0; 3],
            free_spin_rate: [0.0; 3],
            force: z,
            contact: z,
            torque: [0.0; 3],
            contact_torque: [0.0; 3],
            quadrature,
        })
    }

    /// The shape stood at displacement `x` and orientation `q`, moving as
    /// the body now does.
    fn put(&self, s: &mut FacetWall<D>, x: Vector<D>, q: Orientation) {
        s.pivot = self.centroid;
        s.offset = x;
        s.orientation = q;
        s.velocity = self.velocity;
        s.acceleration = self.acceleration;
        s.spin = self.spin;
        s.spin_rate = self.spin_rate;
    }

    /// Put the body's shape where the step of length `dt` ends at its
    /// present velocity and spin, moving with them and its last
    /// accelerations (what the step's PPE and mirrors see).
    pub fn place(&self, walls: &mut SurfaceWalls<D>, dt: f64) {
        self.put(&mut walls.shapes[self.shape], self.displacement + self.velocity * dt, self.orientation.turned(&self.spin, dt));
    }

    /// The shape where the body is now (a restored state).
    pub fn stand(&self, walls: &mut SurfaceWalls<D>) {
        self.put(&mut walls.shapes[self.shape], self.displacement, self.orientation);
    }

    /// After the step's pressure, for one body alone: [`advance_bodies`]
    /// with the water's force `force` and torque `torque`.
    #[allow(clippy::too_many_arguments)]
    pub fn advance(&mut self, walls: &mut SurfaceWalls<D>, static_planes: &[usize], force: Vector<D>, torque: Spin, g: Vector<D>, dt: f64, time: f64) {
        advance_bodies(std::slice::from_mut(self), walls, static_planes, &[(force, torque)], g, dt, time);
    }

    /// The free update of the step (module docs), before any contact: the
    /// body's velocity, spin, displacement and orientation where it would
    /// end. Returns false for a body still held (it stays at rest).
    fn free_step(&mut self, force: Vector<D>, torque: Spin, g: Vector<D>, dt: f64, time: f64) -> bool {
        let (m, ms) = (self.mass, self.options.added_mass);
        self.force = force;
        self.torque = torque;
        if time <= self.options.release {
            self.contact = -(force + g * m);
            self.contact_torque = torque.map(|t| -t);
            return false;
        }
        let (v_old, w_old) = (self.velocity, self.spin);
        let v = v_old + (force + g * m + self.free_acceleration * ms) * (dt / (m + ms));
        self.free_acceleration = (v - v_old) * (1.0 / dt);
        let mut w = w_old;
        if self.options.rotates {
            let i = self.orientation.rotate_tensor(&self.inertia);
            let ratio = self.options.added_inertia;
            let iw = spin_times(&i, &w_old);
            let gyro = if D == 3 { cross(&w_old, &iw) } else { [0.0; 3] };
            let ia = spin_times(&i, &self.free_spin_rate);
            let rhs: Spin = std::array::from_fn(|a| torque[a] - gyro[a] + ratio * ia[a]);
            let dw = solve_spin::<D>(&i, &rhs);
            spin_add(&mut w, &dw, dt / (1.0 + ratio));
            self.free_spin_rate = std::array::from_fn(|a| (w[a] - w_old[a]) / dt);
            self.orientation = self.orientation.turned(&w, dt);
        }
        self.velocity = v;
        self.spin = w;
        self.displacement += v * dt;
        true
    }

    /// After the contacts: the contacts' force and torque (what the body's
    /// own motion needs beyond the water's force, its weight and the
    /// water's torque; for a body that does not turn, the guide's torque)
    /// from the velocity and spin `before`, and the accelerations the
    /// walls' mirrors take. Those leave the contacts' stop out: a stop is a
    /// change of velocity within the step, and over a short step (one that
    /// lands on an output time) it read as an acceleration of 10⁴ m/s²,
    /// whose mirror pressure threw a resting block out of the water. A
    /// touching body's mirrors take the free update's acceleration less
    /// its part into each obstacle it touches (`normals`: zero for a body
    /// resting on the floor; each with the contact's friction coefficient)
    /// and the free update's spin rate. Friction's change of velocity
    /// `rubbed` enters them as an acceleration no larger than μ times that
    /// normal part: a steady slide's deceleration (μ g on a floor) and a
    /// hold against the slope, not the stop of a slide that arrived within
    /// the step.
    fn finish(&mut self, before: (Vector<D>, Spin), touched: bool, normals: &[(Vector<D>, f64)], rubbed: Vector<D>, g: Vector<D>, dt: f64) {
        let (v_old, w_old) = before;
        let m = self.mass;
        self.contact = if touched { (self.velocity - v_old) * (m / dt) - self.force - g * m } else { Vector::zero() };
        let rate: Spin = std::array::from_fn(|a| (self.spin[a] - w_old[a]) / dt);
        self.contact_torque = if !self.options.rotates {
            self.torque.map(|t| -t)
        } else if touched {
            let dl = spin_times(&self.orientation.rotate_tensor(&self.inertia), &rate);
            std::array::from_fn(|a| dl[a] - self.torque[a])
        } else {
            [0.0; 3]
        };
        if touched {
            let mut a = self.free_acceleration;
            let mut cap = 0.0;
            for (n, mu) in normals {
                let into = a.dot(n);
                if into < 0.0 {
                    a -= *n * into;
                    cap -= mu * into;
                }
            }
            let rub = rubbed * (1.0 / dt);
            let size = rub.norm();
            self.acceleration = if size > cap { a + rub * (cap / size) } else { a + rub };
            self.spin_rate = if self.options.rotates { self.free_spin_rate } else { [0.0; 3] };
        } else {
            self.acceleration = (self.velocity - v_old) * (1.0 / dt);
            self.spin_rate = rate;
        }
    }

    /// The inverse mass and inertia a contact sees (zero: it does not move).
    fn mobility(&self) -> (f64, Option<[[f64; 3]; 3]>) {
        (1.0 / self.mass, self.options.rotates.then(|| self.orientation.rotate_tensor(&self.inertia)))
    }

    /// The pressure force and torque (about the centroid) on the body as
    /// the integral of the water's pressure over its surface, −Σ p_q n_q A_q
    /// and −Σ r_q × p_q n_q A_q, each p_q the Shepard average of the wet
    /// particles within `reach` of the point carried hydrostatically to it
    /// (a pressure probe, docs/physics.md eq. 17.1; a dry point reads 0),
    /// the body standing where its shape `s` stands.
    pub fn pressure_integral(&self, s: &FacetWall<D>, input: &crate::probes::ProbeInput<'_, D>, reach: f64) -> (Vector<D>, Spin) {
        use crate::probes::{sample, Probe};
        let points: Vec<Vector<D>> = self.quadrature.iter().map(|(x, _, _)| s.to_space(x)).collect();
        let probes: Vec<Probe<D>> = points.iter().map(|x| Probe::Pressure { point: *x, reach, nearest: false }).collect();
        let mut p = Vec::with_capacity(probes.len());
        sample(&probes, input, &mut p);
        let c = s.to_space(&self.centroid);
        let (mut f, mut t) = (Vector::zero(), [0.0; 3]);
        for (((_, n, a), p), x) in self.quadrature.iter().zip(&p).zip(&points) {
            if p.is_finite() {
                let fq = s.direction_to_space(n) * -(p * a);
                f += fq;
                spin_add(&mut t, &moment(&(*x - c), &fq), 1.0);
            }
        }
        (f, t)
    }

    /// Where its reference point is now.
    pub fn position(&self) -> Vector<D> {
        if self.orientation == Orientation::IDENTITY {
            return self.options.reference + self.displacement;
        }
        self.centroid + self.displacement + self.orientation.rotate(&(self.options.reference - self.centroid))
    }
}

/// One contact of a step: body `a` touched at arm `ra` (from its
/// centroid) by body `b` at arm `rb` (None: a static plane or shape), `n`
/// the unit normal that pushes `a` away.
struct Contact<const D: usize> {
    a: usize,
    b: Option<usize>,
    n: Vector<D>,
    ra: Vector<D>,
    rb: Vector<D>,
}

impl<const D: usize> Contact<D> {
    /// The velocity of `a`'s point relative to `b`'s.
    fn relative_velocity(&self, bodies: &[SurfaceBody<D>]) -> Vector<D> {
        let mut u = bodies[self.a].velocity + spin_cross(&bodies[self.a].spin, &self.ra);
        if let Some(o) = self.b {
            u -= bodies[o].velocity + spin_cross(&bodies[o].spin, &self.rb);
        }
        u
    }

    /// The friction coefficient of the pair.
    fn friction(&self, bodies: &[SurfaceBody<D>]) -> f64 {
        let mu = bodies[self.a].options.friction;
        self.b.map_or(mu, |o| (mu * bodies[o].options.friction).sqrt())
    }
}

/// Every vertex of shape `s` (where it stands) closer than `reach` to the
/// surface of shape `t`, or inside it: `each(distance, point, normal out
/// of t)`.
fn vertices_near<const D: usize>(s: &FacetWall<D>, t: &FacetWall<D>, reach: f64, mut each: impl FnMut(f64, Vector<D>, Vector<D>)) {
    for p in &s.vertices {
        let x = s.to_space(p);
        if let Some(f) = t.nearest(&x) {
            if f.d < reach {
                each(f.d, x, f.n);
            }
        }
    }
}

/// After the step's pressure: the water's force and torque `loads[k]`
/// move and turn body k over `dt` with gravity `g` (module docs), then the
/// contacts stop the bodies at their clearance: with the static planes of
/// `walls` (the first `static_planes`), with the wall shapes that are no
/// body, with the bodies still held, and with each other. Each body is put
/// back out of what it touches by its deepest vertex (between two free
/// bodies, each by its share of the overlap, in inverse proportion to its
/// mass), and the velocity into the obstacle of every vertex within
/// (1 + `CONTACT_SLOP`) of the clearance taken out by impulses there,
/// found together by projected Gauss–Seidel: inelastic contacts, each
/// with Coulomb friction, a tangential impulse that stops the slip of its
/// point within the cone |J_t| ≤ μ J_n. The shapes are left where the
/// bodies end. `time` is the
/// step's end: before its release a body stays at rest, held by a contact
/// force and torque, and is an obstacle to the others.
#[allow(clippy::too_many_arguments)]
pub fn advance_bodies<const D: usize>(bodies: &mut [SurfaceBody<D>], walls: &mut SurfaceWalls<D>, static_planes: &[usize], loads: &[(Vector<D>, Spin)], g: Vector<D>, dt: f64, time: f64) {
    let before: Vec<(Vector<D>, Spin)> = bodies.iter().map(|b| (b.velocity, b.spin)).collect();
    let free: Vec<bool> = bodies.iter_mut().zip(loads).map(|(b, (f, t))| b.free_step(*f, *t, g, dt, time)).collect();
    let owner: Vec<Option<usize>> = (0..walls.shapes.len()).map(|s| bodies.iter().position(|b| b.shape == s)).collect();
    let mut touched = vec![false; bodies.len()];
    // positions: out of the planes, then out of the shapes
    for (k, b) in bodies.iter_mut().enumerate() {
        if !free[k] {
            continue;
        }
        for &p in static_planes {
            let pl = walls.planes[p];
            let lowest = walls.shapes[b.shape].vertices.iter().map(|v| pl.distance(&(b.centroid + b.displacement + b.orientation.rotate(&(*v - b.centroid))))).fold(f64::INFINITY, f64::min);
            if lowest < b.options.clearance {
                touched[k] = true;
                b.displacement += pl.normal * (b.options.clearance - lowest);
            }
        }
        b.stand(walls);
    }
    for a in 0..bodies.len() {
        for s in 0..walls.shapes.len() {
            let other = owner[s];
            if !free[a] || other == Some(a) || other.is_some_and(|o| o < a && free[o]) {
                continue; // a pair of free bodies is met once, from its first
            }
            let (sa, gap) = (bodies[a].shape, bodies[a].options.clearance);
            // the deepest overlap: a's vertices in s (pushes a along n), s's in a (against n)
            let mut deepest: Option<(f64, Vector<D>)> = None;
            let mut keep = |d: f64, n: Vector<D>| {
                if d < gap && deepest.is_none_or(|(e, _)| d < e) {
                    deepest = Some((d, n));
                }
            };
            vertices_near(&walls.shapes[sa], &walls.shapes[s], gap, |d, _, n| keep(d, n));
            vertices_near(&walls.shapes[s], &walls.shapes[sa], gap, |d, _, n| keep(d, n * -1.0));
            let Some((d, n)) = deepest else { continue };
            let share = match other {
                Some(o) if free[o] => bodies[o].mass / (bodies[a].mass + bodies[o].mass),
                _ => 1.0,
            };
            touched[a] = true;
            bodies[a].displacement += n * ((gap - d) * share);
            bodies[a].stand(walls);
            if let Some(o) = other.filter(|&o| free[o]) {
                touched[o] = true;
                bodies[o].displacement -= n * ((gap - d) * (1.0 - share));
                bodies[o].stand(walls);
            }
        }
    }
    // velocities: every vertex at the clearance
    let mut contacts: Vec<Contact<D>> = Vec::new();
    for a in 0..bodies.len() {
        if !touched[a] {
            continue;
        }
        let b = &bodies[a];
        let (reach, centre) = (b.options.clearance * (1.0 + CONTACT_SLOP) + 1e-12, b.centroid + b.displacement);
        let sa = &walls.shapes[b.shape];
        for &p in static_planes {
            let pl = walls.planes[p];
            for v in &sa.vertices {
                let x = sa.to_space(v);
                if pl.distance(&x) < reach {
                    contacts.push(Contact { a, b: None, n: pl.normal, ra: x - centre, rb: Vector::zero() });
                }
            }
        }
        for (s, t) in walls.shapes.iter().enumerate() {
            let other = owner[s].filter(|&o| free[o]);
            if owner[s] == Some(a) || other.is_some_and(|o| o < a && touched[o]) {
                continue;
            }
            let far = |o: Option<usize>, x: Vector<D>| o.map_or(Vector::zero(), |o| x - (bodies[o].centroid + bodies[o].displacement));
            vertices_near(sa, t, reach, |_, x, n| contacts.push(Contact { a, b: other, n, ra: x - centre, rb: far(other, x) }));
            vertices_near(t, sa, reach, |_, x, n| contacts.push(Contact { a, b: other, n: n * -1.0, ra: x - centre, rb: far(other, x) }));
        }
    }
    let mut rubbed = vec![Vector::<D>::zero(); bodies.len()];
    if !contacts.is_empty() {
        let mobility: Vec<(f64, Option<[[f64; 3]; 3]>)> = bodies.iter().map(|b| b.mobility()).collect();
        let turn = |k: usize, r: &Vector<D>, j: &Vector<D>| mobility[k].1.map_or([0.0; 3], |i| solve_spin::<D>(&i, &moment(r, j)));
        // a unit impulse along `dir` at contact c: the turns it gives each
        // side and the inverse of the pair's effective mass along it
        let response = |c: &Contact<D>, dir: &Vector<D>| {
            let (ta, tb) = (turn(c.a, &c.ra, dir), c.b.map_or([0.0; 3], |o| turn(o, &c.rb, dir)));
            let mut k = mobility[c.a].0 + spin_cross(&ta, &c.ra).dot(dir);
            if let Some(o) = c.b {
                k += mobility[o].0 + spin_cross(&tb, &c.rb).dot(dir);
            }
            (ta, tb, 1.0 / k)
        };
        let prepared: Vec<(Spin, Spin, f64)> = contacts.iter().map(|c| response(c, &c.n)).collect();
        let mu: Vec<f64> = contacts.iter().map(|c| c.friction(bodies)).collect();
        // an impulse j at contact c, acting on both sides
        let apply = |bodies: &mut [SurfaceBody<D>], rubbed: &mut [Vector<D>], c: &Contact<D>, j: Vector<D>, ta: &Spin, tb: &Spin, size: f64, rub: bool| {
            let ba = &mut bodies[c.a];
            ba.velocity += j * mobility[c.a].0;
            spin_add(&mut ba.spin, ta, size);
            if rub {
                rubbed[c.a] += j * mobility[c.a].0;
            }
            if let Some(o) = c.b {
                let bo = &mut bodies[o];
                bo.velocity -= j * mobility[o].0;
                spin_add(&mut bo.spin, tb, -size);
                if rub {
                    rubbed[o] -= j * mobility[o].0;
                }
            }
        };
        let mut sum = vec![0.0; contacts.len()];
        let mut shear = vec![Vector::<D>::zero(); contacts.len()];
        for _ in 0..CONTACT_PASSES {
            for (k, (c, (ta, tb, inv_k))) in contacts.iter().zip(&prepared).enumerate() {
                let next = (sum[k] - c.relative_velocity(bodies).dot(&c.n) * inv_k).max(0.0);
                let dj = next - sum[k];
                sum[k] = next;
                apply(bodies, &mut rubbed, c, c.n * dj, ta, tb, dj, false);
                if mu[k] == 0.0 {
                    continue;
                }
                // friction: stop the slip along its direction, within the cone
                let u = c.relative_velocity(bodies);
                let slip = u - c.n * u.dot(&c.n);
                let speed = slip.norm();
                if speed < 1e-14 {
                    continue;
                }
                let t = slip * (1.0 / speed);
                let (_, _, inv_kt) = response(c, &t);
                let mut next = shear[k] - t * (speed * inv_kt);
                let (size, cap) = (next.norm(), mu[k] * sum[k]);
                if size > cap {
                    next = next * (cap / size);
                }
                let dj = next - shear[k];
                shear[k] = next;
                let (ta, tb) = (turn(c.a, &c.ra, &dj), c.b.map_or([0.0; 3], |o| turn(o, &c.rb, &dj)));
                apply(bodies, &mut rubbed, c, dj, &ta, &tb, 1.0, true);
            }
        }
    }
    let mut normals: Vec<Vec<(Vector<D>, f64)>> = vec![Vec::new(); bodies.len()];
    for c in &contacts {
        let mu = c.friction(bodies);
        normals[c.a].push((c.n, mu));
        if let Some(o) = c.b {
            normals[o].push((c.n * -1.0, mu));
        }
    }
    for (k, b) in bodies.iter_mut().enumerate() {
        if free[k] {
            // the free step moved it at the velocity before friction, which
            // would creep a held body down a slope by g sin θ Δt² a step
            b.displacement += rubbed[k] * dt;
            b.finish(before[k], touched[k], &normals[k], rubbed[k], g, dt);
            b.stand(walls);
        }
    }
}

/// Vertices within (1 + slop) of the clearance count as touching: a face
/// resting on a plane touches by both ends, though one stands a little
/// higher (without it the body rocks on one corner at a tiny rate).
const CONTACT_SLOP: f64 = 0.05;

/// Sweeps of the contact impulses per step (a few vertices: cheap).
const CONTACT_PASSES: usize = 20;

fn cross(a: &Spin, b: &Spin) -> Spin {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::WallTables;

    fn tank_with_box() -> SurfaceWalls<2> {
        use crate::mps::stencil::LaplacianWeights;
        use crate::scheme::Laplacian;
        let l0 = 0.01;
        let lap = LaplacianWeights { form: Laplacian::Standard, re: 3.1 * l0, coeff: 1.0 };
        let (p, n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([1.0, 1.0]), true);
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<2>(l0, 2.1 * l0, &lap)).unwrap();
        w.add_shape("box", vec![Vector([0.4, 0.5]), Vector([0.6, 0.5]), Vector([0.6, 0.6]), Vector([0.4, 0.6])], vec![[0, 1], [1, 2], [2, 3], [3, 0]]).unwrap();
        w
    }

    /// A body of the box that turns, reported at its centroid.
    fn options(added_mass: f64, clearance: f64) -> BodyOptions<2> {
        BodyOptions { added_mass, added_inertia: added_mass / 1.5, clearance, reference: Vector([0.5, 0.55]), release: 0.0, rotates: true, friction: 0.0 }
    }

    fn turned_z(angle: f64) -> Orientation {
        Orientation::IDENTITY.turned(&[0.0, 0.0, 1.0], angle)
    }

    fn angle(q: &Orientation) -> f64 {
        2.0 * q.0[3].atan2(q.0[0])
    }

    /// The solid a polygon or mesh closes has the area, centroid and
    /// inertia of the formulas: a 0.2 × 0.1 box of mass 1.5, I = m (b² +
    /// h²)/12; a cube of side 0.1 and mass 2, I = m a²/6 on the diagonal.
    #[test]
    fn the_inertia_of_a_box_and_a_cube_is_exact() {
        let w = tank_with_box();
        let (area, c, _) = w.shapes[0].mass_properties();
        assert!((area - 0.02).abs() < 1e-15 && (c - Vector([0.5, 0.55])).norm() < 1e-15, "{area} {c:?}");
        let b = SurfaceBody::new(&w, 0, 1.5, options(0.0, 0.0)).unwrap();
        assert!((b.inertia[2][2] - 1.5 * (0.04 + 0.01) / 12.0).abs() < 1e-15, "{:?}", b.inertia);
        let v: Vec<Vector<3>> = (0..8).map(|k| Vector([0.3 + (k & 1) as f64 * 0.1, ((k >> 1) & 1) as f64 * 0.1, ((k >> 2) & 1) as f64 * 0.1])).collect();
        let f = vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        let cube = crate::boundary::FacetWall::<3>::new("cube", v, f, 0.03).unwrap();
        let (vol, c, s) = cube.mass_properties();
        assert!((vol - 1e-3).abs() < 1e-17 && (c - Vector([0.35, 0.05, 0.05])).norm() < 1e-15, "{vol} {c:?}");
        let i = 2.0 / vol * (s[1][1] + s[2][2]);
        assert!((i - 2.0 * 0.01 / 6.0).abs() < 1e-14 && s[0][1].abs() < 1e-18 && s[1][2].abs() < 1e-18, "{s:?}");
    }

    /// A shape turned about its pivot answers as the same shape built
    /// turned: distance and normal at points round it (faces and
    /// corners), and its surface moves at v + ω × r there.
    #[test]
    fn a_turned_shape_is_the_shape_built_turned() {
        let mut w = tank_with_box();
        let (c, a) = (Vector([0.5, 0.55]), 0.4f64);
        let (cs, sn) = (a.cos(), a.sin());
        let turn = |p: Vector<2>| {
            let r = p - c;
            c + Vector([0.03, -0.01]) + Vector([cs * r[0] - sn * r[1], sn * r[0] + cs * r[1]])
        };
        let built = w.shapes[0].vertices.iter().map(|p| turn(*p)).collect();
        let twin = crate::boundary::FacetWall::<2>::new("twin", built, vec![[0, 1], [1, 2], [2, 3], [3, 0]], 0.031).unwrap();
        let s = &mut w.shapes[0];
        (s.pivot, s.offset, s.orientation) = (c, Vector([0.03, -0.01]), turned_z(a));
        (s.velocity, s.spin) = (Vector([0.2, -0.1]), [0.0, 0.0, 3.0]);
        let mut seen = 0;
        for i in 0..40 {
            for j in 0..30 {
                let x = Vector([0.36 + 0.0075 * i as f64, 0.44 + 0.0075 * j as f64]);
                match (s.nearest(&x), twin.nearest(&x)) {
                    (Some(f), Some(g)) => {
                        assert!((f.d - g.d).abs() < 1e-12 && (f.n - g.n).norm() < 1e-9, "{x:?}: {f:?} against {g:?}");
                        seen += 1;
                    }
                    (None, None) => {}
                    (f, g) => assert!(f.or(g).unwrap().d.abs() > 0.031 - 1e-9, "{x:?}: {f:?} {g:?}"),
                }
            }
        }
        assert!(seen > 200, "{seen}");
        let x = Vector([0.6, 0.6]);
        let (u, acc) = s.motion_at(&x);
        let r = x - c - Vector([0.03, -0.01]);
        assert!((u - Vector([0.2 - 3.0 * r[1], -0.1 + 3.0 * r[0]])).norm() < 1e-14);
        assert!((acc - r * -9.0).norm() < 1e-13, "centripetal: {acc:?}");
    }

    /// With no torque a 2D body keeps its spin and turns by ω t; under a
    /// constant torque it spins up at τ/I once the artificial added
    /// inertia's start has passed (the m* claim of the module docs for the
    /// turn), whatever m*.
    #[test]
    fn a_free_body_keeps_its_spin_and_spins_up_at_torque_over_inertia() {
        let g = Vector::zero();
        for ms in [0.0, 15.0] {
            let mut w = tank_with_box();
            let mut b = SurfaceBody::new(&w, 0, 1.5, options(ms, 0.0)).unwrap();
            b.spin = [0.0, 0.0, 2.0];
            let dt = 1e-3;
            for _ in 0..500 {
                b.place(&mut w, dt);
                b.advance(&mut w, &[], Vector::zero(), [0.0; 3], g, dt, 1.0);
            }
            assert_eq!(b.spin, [0.0, 0.0, 2.0]);
            assert!((angle(&b.orientation) - 1.0).abs() < 1e-9, "{}", angle(&b.orientation));
            assert!((b.position() - Vector([0.5, 0.55])).norm() < 1e-15);
            let tau = 0.3;
            let i = b.inertia[2][2];
            let w0 = b.spin[2];
            for _ in 0..2000 {
                b.advance(&mut w, &[], Vector::zero(), [0.0, 0.0, tau], g, dt, 1.0);
            }
            let lag = dt * tau / i * ms / 1.5;
            assert!((b.spin[2] - w0 - 2.0 * tau / i + lag).abs() < 1e-6 * tau / i, "m* {ms}: {} against {}", b.spin[2] - w0, 2.0 * tau / i - lag);
            assert!((b.spin_rate[2] - tau / i).abs() < 1e-6 * tau / i);
        }
    }

    /// A 3D body without torque keeps its angular momentum I ω in space
    /// while its inertia turns with it (the gyroscopic term), to the
    /// first-order step's error.
    #[test]
    fn a_tumbling_box_keeps_its_angular_momentum() {
        let l0 = 0.01;
        let lap = crate::mps::stencil::LaplacianWeights { form: crate::scheme::Laplacian::Standard, re: 3.1 * l0, coeff: 1.0 };
        let (p, n) = SurfaceWalls::<3>::box_planes(Vector([0.0; 3]), Vector([1.0; 3]), true);
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<3>(l0, 2.1 * l0, &lap)).unwrap();
        let (a, b, c) = (0.3, 0.2, 0.1);
        let v: Vec<Vector<3>> = (0..8).map(|k| Vector([0.3 + (k & 1) as f64 * a, 0.3 + ((k >> 1) & 1) as f64 * b, 0.3 + ((k >> 2) & 1) as f64 * c])).collect();
        let f = vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        w.add_shape("brick", v, f).unwrap();
        let mut body = SurfaceBody::new(&w, 0, 1.0, BodyOptions { added_mass: 2.0, added_inertia: 2.0, clearance: 0.0, reference: Vector([0.45, 0.4, 0.35]), release: 0.0, rotates: true, friction: 0.0 }).unwrap();
        body.spin = [1.0, 0.5, 2.0];
        let l = |b: &SurfaceBody<3>| spin_times(&b.orientation.rotate_tensor(&b.inertia), &b.spin);
        let (l0v, dt) = (l(&body), 1e-4);
        for _ in 0..10_000 {
            body.advance(&mut w, &[], Vector::zero(), [0.0; 3], Vector::zero(), dt, 1.0);
        }
        let l1 = l(&body);
        let norm = (l0v.iter().map(|x| x * x).sum::<f64>()).sqrt();
        let err = (0..3).map(|k| (l1[k] - l0v[k]).powi(2)).sum::<f64>().sqrt();
        assert!(err < 1e-2 * norm, "{l0v:?} -> {l1:?}");
        assert!(body.orientation.0 != Orientation::IDENTITY.0 && (body.spin[0] - 1.0).abs() > 1e-3, "it tumbles: {:?}", body.spin);
    }

    /// Two boxes of the tank: the first, and one 0.2 × 0.1 beside it at x0.
    fn two_boxes(x0: f64, y0: f64) -> SurfaceWalls<2> {
        let mut w = tank_with_box();
        w.add_shape("box2", vec![Vector([x0, y0]), Vector([x0 + 0.2, y0]), Vector([x0 + 0.2, y0 + 0.1]), Vector([x0, y0 + 0.1])], vec![[0, 1], [1, 2], [2, 3], [3, 0]]).unwrap();
        w
    }

    /// Two boxes meeting in vacuum without gravity, one sliding past the
    /// other's face, stay together (an inelastic contact without
    /// friction, and with): their momentum is kept exactly, each got the
    /// other's impulse, equal and opposite, their angular momentum about a
    /// fixed point is kept (the impulses act at one point on both), and
    /// they end the clearance apart, turning together.
    #[test]
    fn two_bodies_that_meet_keep_their_momentum() {
        for friction in [0.0, 0.5] {
            two_bodies_meet(friction);
        }
    }

    fn two_bodies_meet(friction: f64) {
        let mut w = two_boxes(0.05, 0.5);
        let one = |x: f64| BodyOptions { reference: Vector([x, 0.55]), friction, ..options(5.0, 0.002) };
        let mut bodies = vec![SurfaceBody::new(&w, 0, 1.5, one(0.5)).unwrap(), SurfaceBody::new(&w, 1, 0.5, one(0.15)).unwrap()];
        bodies[0].velocity = Vector([-0.3, 0.0]);
        bodies[1].velocity = Vector([0.6, 0.02]);
        let momentum = |b: &[SurfaceBody<2>]| b[0].velocity * 1.5 + b[1].velocity * 0.5;
        let angular = |b: &[SurfaceBody<2>]| {
            b.iter().map(|b| {
                let c = b.centroid + b.displacement;
                b.mass * (c[0] * b.velocity[1] - c[1] * b.velocity[0]) + spin_times(&b.inertia, &b.spin)[2]
            }).sum::<f64>()
        };
        let (p0, l0) = (momentum(&bodies), angular(&bodies));
        let dt = 1e-3;
        let mut met = false;
        for _ in 0..400 {
            for b in &bodies {
                b.place(&mut w, dt);
            }
            advance_bodies(&mut bodies, &mut w, &[], &[(Vector::zero(), [0.0; 3]); 2], Vector::zero(), dt, 1.0);
            met |= bodies[0].contact.norm() > 0.0;
            assert!((momentum(&bodies) - p0).norm() < 1e-12, "{:?} against {p0:?}", momentum(&bodies));
            assert!((bodies[0].contact + bodies[1].contact).norm() < 1e-9 * (1.0 + bodies[0].contact.norm()));
        }
        assert!(met);
        assert!((angular(&bodies) - l0).abs() < 2e-3 * l0.abs(), "{} against {l0}", angular(&bodies));
        assert!((bodies[0].spin[2] - bodies[1].spin[2]).abs() < 1e-6 && bodies[0].spin[2] != 0.0, "{:?} {:?}", bodies[0].spin, bodies[1].spin);
        let (s0, s1) = (&w.shapes[0], &w.shapes[1]);
        let gap = s1.vertices.iter().filter_map(|v| s0.nearest(&s1.to_space(v))).map(|f| f.d).fold(f64::INFINITY, f64::min);
        assert!((0.002 - 1e-9..0.002 * (1.0 + CONTACT_SLOP)).contains(&gap), "gap {gap}");
    }

    /// A box dropped onto another resting on the floor comes to rest on it
    /// at the clearance, level, the lower box's contact carrying both
    /// weights: the floor pushes it up by (m1 + m2) g, the upper box down
    /// by m2 g.
    #[test]
    fn a_body_rests_on_another() {
        let mut w = two_boxes(0.45, 0.8);
        let g = Vector([0.0, -9.81]);
        let opt = |y: f64| BodyOptions { reference: Vector([0.5, y]), ..options(0.0, 0.002) };
        let mut bodies = vec![SurfaceBody::new(&w, 0, 1.5, opt(0.55)).unwrap(), SurfaceBody::new(&w, 1, 0.9, BodyOptions { reference: Vector([0.55, 0.85]), ..opt(0.85) }).unwrap()];
        let dt = 1e-4;
        for _ in 0..30_000 {
            for b in &bodies {
                b.place(&mut w, dt);
            }
            advance_bodies(&mut bodies, &mut w, &[0, 1, 2], &[(Vector::zero(), [0.0; 3]); 2], g, dt, 1.0);
        }
        let (low, high) = (&bodies[0], &bodies[1]);
        assert!((low.position()[1] - (0.05 + 0.002)).abs() < 1e-4, "{:?}", low.position());
        assert!((high.position()[1] - (0.1 + 0.002 + 0.002 + 0.05)).abs() < 2e-4, "{:?}", high.position());
        assert!(angle(&high.orientation).abs() < 1e-3 && high.velocity.norm() < 1e-3, "{} {:?}", angle(&high.orientation), high.velocity);
        assert!((low.contact[1] - 1.5 * 9.81).abs() < 0.05 * 1.5 * 9.81, "the floor's push less the upper box's: {:?}", low.contact);
        assert!((high.contact[1] - 0.9 * 9.81).abs() < 0.05 * 0.9 * 9.81, "{:?}", high.contact);
    }

    /// A body dropped onto a wall shape that is no body (an obstacle, a
    /// beach) comes to rest on it at the clearance.
    #[test]
    fn a_body_rests_on_a_static_shape() {
        let mut w = two_boxes(0.45, 0.8);
        let g = Vector([0.0, -9.81]);
        let mut bodies = vec![SurfaceBody::new(&w, 1, 0.9, BodyOptions { reference: Vector([0.55, 0.85]), ..options(0.0, 0.002) }).unwrap()];
        let dt = 1e-4;
        for _ in 0..10_000 {
            bodies[0].place(&mut w, dt);
            advance_bodies(&mut bodies, &mut w, &[0, 1, 2], &[(Vector::zero(), [0.0; 3])], g, dt, 1.0);
        }
        let b = &bodies[0];
        assert!((b.position()[1] - (0.6 + 0.002 + 0.05)).abs() < 2e-4 && b.velocity.norm() < 1e-3, "{:?} {:?}", b.position(), b.velocity);
        assert!((b.contact[1] - 0.9 * 9.81).abs() < 0.05 * 0.9 * 9.81, "{:?}", b.contact);
    }

    /// A box dropped tilted onto the floor in vacuum lands on a corner,
    /// turns onto its long face and comes to rest there: both bottom
    /// corners at the clearance, no spin, the contact carrying its weight.
    #[test]
    fn a_tilted_box_falls_onto_its_face() {
        let mut w = tank_with_box();
        let mut b = SurfaceBody::new(&w, 0, 1.5, options(0.0, 0.002)).unwrap();
        b.orientation = turned_z(0.3);
        let g = Vector([0.0, -9.81]);
        let dt = 1e-4;
        for _ in 0..30_000 {
            b.place(&mut w, dt);
            b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], g, dt, 1.0);
        }
        let a = angle(&b.orientation);
        assert!(a.abs() < 1e-3, "angle {a}");
        assert!(b.spin[2].abs() < 1e-3 && b.velocity.norm() < 1e-3, "{:?} {:?}", b.spin, b.velocity);
        assert!((b.position()[1] - 0.05 - 0.002).abs() < 1e-4, "{:?}", b.position());
        assert!((b.contact[1] - 1.5 * 9.81).abs() < 0.05 * 1.5 * 9.81, "{:?}", b.contact);
    }

    /// With no water a body falls freely, whatever m*: the artificial added
    /// mass cancels in a steady motion, after a start that lags by
    /// Δt g m*/m in velocity (the transient's sum, Σ z^k Δt g m/(m + m*),
    /// z = m*/(m + m*)), and the body stops on the floor at its clearance
    /// with no velocity into it, the contact carrying its weight.
    #[test]
    fn a_body_in_vacuum_falls_freely_and_stops_on_the_floor() {
        let g = Vector([0.0, -9.81]);
        for ms in [0.0, 3.0, 30.0] {
            let mut w = tank_with_box();
            let mut b = SurfaceBody::new(&w, 0, 1.5, options(ms, 0.002)).unwrap();
            let dt = 1e-3;
            let mut t = 0.0;
            while t < 0.2 - 1e-12 {
                b.place(&mut w, dt);
                b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], g, dt, 1.0);
                t += dt;
            }
            let lag = 9.81 * dt * ms / 1.5;
            let v_exact = -9.81 * t + lag;
            assert!((b.velocity[1] - v_exact).abs() < 1e-9 + 1e-3 * lag, "m* {ms}: v {:?} against {v_exact}", b.velocity);
            assert!((b.acceleration[1] + 9.81).abs() < 1e-3 * 9.81, "m* {ms}: {:?}", b.acceleration);
            // on to the floor: it stops 2 mm above it
            for _ in 0..2000 {
                b.place(&mut w, dt);
                b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], g, dt, 1.0);
            }
            assert!((b.position()[1] - 0.05 - 0.002).abs() < 1e-12, "{:?}", b.position());
            assert!(b.velocity[1].abs() < 1e-9 && (b.contact[1] - 1.5 * 9.81).abs() < 1e-6 * 9.81, "{:?} {:?}", b.velocity, b.contact);
            // resting, its mirrors see it still, even over a step of 1e-7 s
            b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], g, 1e-7, 1.0);
            assert!(b.acceleration.norm() < 1e-9, "{:?}", b.acceleration);
            // hitting the floor at 1 m/s within such a step, they do not see the stop
            b.velocity = Vector([0.0, -1.0]);
            b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], g, 1e-7, 1.0);
            assert!(b.velocity[1].abs() < 1e-9 && b.acceleration.norm() < 1e-9, "{:?} {:?}", b.velocity, b.acceleration);
            assert_eq!(w.shapes[0].offset, b.displacement);
        }
        assert!(SurfaceBody::new(&tank_with_box(), 1, 1.0, options(0.0, 0.0)).is_err());
        assert!(SurfaceBody::new(&tank_with_box(), 0, 0.0, options(0.0, 0.0)).is_err() && SurfaceBody::new(&tank_with_box(), 0, 1.0, BodyOptions { release: -1.0, ..options(0.0, 0.0) }).is_err());
    }

    /// A box sliding on the floor in vacuum, with Coulomb friction μ:
    /// it decelerates at μ g (its mirrors see that, not the stop), stops
    /// after v0²/(2 μ g) and stays; whether it turns or not (a 2:1 box
    /// does not tip at μ = 0.3: μ h < b).
    #[test]
    fn a_box_sliding_on_the_floor_stops_after_v0_squared_over_2_mu_g() {
        let (g, mu, v0, dt) = (9.81, 0.3, 0.5, 1e-4);
        for rotates in [false, true] {
            let mut w = tank_with_box();
            let mut b = SurfaceBody::new(&w, 0, 1.5, BodyOptions { rotates, friction: mu, ..options(0.0, 0.002) }).unwrap();
            b.displacement = Vector([0.0, -0.498]); // resting on the floor
            b.velocity = Vector([v0, 0.0]);
            let x0 = b.position()[0];
            let mut steps = 0;
            while b.velocity[0] > 1e-12 {
                assert!(steps < 100_000, "rotates {rotates}: still sliding at {:?}", b.velocity);
                b.place(&mut w, dt);
                b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], Vector([0.0, -g]), dt, 1.0);
                steps += 1;
                if steps == 100 {
                    assert!((b.acceleration[0] + mu * g).abs() < 1e-9 && b.acceleration[1].abs() < 1e-9, "sliding: {:?}", b.acceleration);
                    assert!((b.contact[0] + mu * g * 1.5).abs() < 1e-6 && (b.contact[1] - 1.5 * g).abs() < 1e-6, "{:?}", b.contact);
                }
            }
            let run = v0 * v0 / (2.0 * mu * g);
            assert!((b.position()[0] - x0 - run).abs() < v0 * dt, "rotates {rotates}: slid {} against {run}", b.position()[0] - x0);
            let x1 = b.position();
            for _ in 0..2000 {
                b.place(&mut w, dt);
                b.advance(&mut w, &[0, 1, 2], Vector::zero(), [0.0; 3], Vector([0.0, -g]), dt, 1.0);
            }
            assert!((b.position() - x1).norm() < 1e-12 && b.velocity.norm() < 1e-12 && b.acceleration.norm() < 1e-9, "at rest: {:?} {:?}", b.position() - x1, b.acceleration);
            assert!(angle(&b.orientation).abs() < 1e-9, "it does not tip: {}", angle(&b.orientation));
        }
    }

    /// A box dropped onto a slope of 20° in vacuum lands on its face and
    /// stays there for μ = 0.5 > tan 20° (its mirrors see it still); for
    /// μ = 0.2 it slides down at g (sin θ − μ cos θ).
    #[test]
    fn a_box_holds_on_a_slope_steeper_than_its_friction_and_slides_on_one_less_steep() {
        let (theta, g, dt) = (20f64.to_radians(), 9.81, 1e-4);
        let (s, c) = theta.sin_cos();
        let lap = crate::mps::stencil::LaplacianWeights { form: crate::scheme::Laplacian::Standard, re: 3.1 * 0.01, coeff: 1.0 };
        for mu in [0.5, 0.2] {
            let mut w = SurfaceWalls::new(&[Vector([0.0, 0.0])], &[Vector([-s, c])], WallTables::compute::<2>(0.01, 0.021, &lap)).unwrap();
            w.add_shape("box", vec![Vector([0.4, 0.5]), Vector([0.6, 0.5]), Vector([0.6, 0.6]), Vector([0.4, 0.6])], vec![[0, 1], [1, 2], [2, 3], [3, 0]]).unwrap();
            let mut b = SurfaceBody::new(&w, 0, 1.5, BodyOptions { rotates: true, friction: mu, ..options(0.0, 0.002) }).unwrap();
            b.orientation = turned_z(theta);
            let step = |b: &mut SurfaceBody<2>, w: &mut SurfaceWalls<2>| {
                b.place(w, dt);
                b.advance(w, &[0], Vector::zero(), [0.0; 3], Vector([0.0, -g]), dt, 1.0);
            };
            for _ in 0..5000 {
                step(&mut b, &mut w);
            }
            let down = Vector([-c, -s]);
            let (x0, v0) = (b.position(), b.velocity.dot(&down));
            for _ in 0..2000 {
                step(&mut b, &mut w);
            }
            assert!((angle(&b.orientation) - theta).abs() < 1e-6, "μ {mu}: on its face: {}", angle(&b.orientation));
            if mu > theta.tan() {
                assert!((b.position() - x0).norm() < 1e-12 && b.velocity.norm() < 1e-12, "μ {mu}: held: {:?} {:?}", b.position() - x0, b.velocity);
                assert!(b.acceleration.norm() < 1e-9, "μ {mu}: mirrors see it still: {:?}", b.acceleration);
            } else {
                let a = (b.velocity.dot(&down) - v0) / (2000.0 * dt);
                let exact = g * (s - mu * c);
                assert!((a - exact).abs() < 1e-6 * exact, "μ {mu}: {a} against {exact}");
                assert!((b.acceleration.dot(&down) - exact).abs() < 1e-6 * exact, "μ {mu}: mirrors: {:?}", b.acceleration);
            }
        }
    }

    /// The surface points of a body stand for its whole surface: a 2D box's
    /// pieces add up to its perimeter, a 3D cube's to its area, every piece
    /// no longer than the spacing asked, and the pressure integral of a
    /// uniform pressure is zero (a closed surface: Σ n A = 0).
    #[test]
    fn the_surface_points_cover_the_surface_once() {
        let w = tank_with_box();
        let q = w.shapes[0].quadrature(0.005);
        let total: f64 = q.iter().map(|(_, _, a)| a).sum();
        assert!((total - 0.6).abs() < 1e-12 && q.iter().all(|(_, _, a)| *a <= 0.005 + 1e-15), "{total}");
        let closure = q.iter().fold(Vector::<2>::zero(), |s, (_, n, a)| s + *n * *a);
        assert!(closure.norm() < 1e-12, "{closure:?}");
        let v: Vec<Vector<3>> = (0..8).map(|k| Vector([(k & 1) as f64 * 0.1, ((k >> 1) & 1) as f64 * 0.1, ((k >> 2) & 1) as f64 * 0.1])).collect();
        // the cube's 12 triangles, wound counter-clockwise seen from outside
        let f = vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        let cube = crate::boundary::FacetWall::<3>::new("cube", v, f, 0.03).unwrap();
        let q = cube.quadrature(0.02);
        let total: f64 = q.iter().map(|(_, _, a)| a).sum();
        let closure = q.iter().fold(Vector::<3>::zero(), |s, (_, n, a)| s + *n * *a);
        assert!((total - 0.06).abs() < 1e-12 && closure.norm() < 1e-12, "{total} {closure:?}");
        assert!(q.iter().all(|(x, _, _)| (0..3).all(|k| x[k] >= -1e-12 && x[k] <= 0.1 + 1e-12)));
    }

    /// The stability claim of the module docs on the model force
    /// F = F_0 − m_a A^{n−1}: a light body (m_a = 15 m, a block near the
    /// floor) accelerates at (F_0 + m g)/(m + m_a) once the transient has
    /// gone, for m* = m_a and m* = 10 m_a; with m* = 0 it diverges.
    #[test]
    fn the_artificial_added_mass_makes_the_lagged_added_mass_stable() {
        let (m, ma, f0) = (1.0, 15.0, 20.0);
        let g = Vector([0.0, -9.81]);
        let exact = (f0 - m * 9.81) / (m + ma);
        for (ms, stable) in [(0.0, false), (ma, true), (10.0 * ma, true), (0.5 * (ma - m) + 0.5, true)] {
            let mut w = tank_with_box();
            let mut b = SurfaceBody::new(&w, 0, m, options(ms, 0.0)).unwrap();
            for _ in 0..400 {
                let f = Vector([0.0, f0 - ma * b.acceleration[1]]);
                b.advance(&mut w, &[], f, [0.0; 3], g, 1e-4, 1.0);
            }
            let a = b.acceleration[1];
            assert_eq!((a - exact).abs() < 1e-6 * exact.abs(), stable, "m* {ms}: a {a} against {exact}");
        }
    }
}
