//! The geometry of a static wall: half-spaces bounded by planes, each with
//! its inward normal (into the fluid). The fluid side of plane k is
//! {x : (x − x_k)·n_k ≥ 0}; the distance of a fluid point is d_k = (x − x_k)·n_k.
//!
//! The box tank is its 2d (open top: 2d − 1) faces; a plane may have any
//! orientation (a sloped bed). A wall of any other shape is a closed
//! surface of facets ([`FacetWall`]) and gives, per point, the tangent
//! plane of its nearest feature: [`SurfaceWalls::terms`] needs, per point,
//! only the planes within reach with their distances and normals.

use super::facets::FacetWall;
use super::weights::{WallSums, WallTables, WallTerms};
use crate::error::{input_err, Result};
use crate::framework::rigid::Motion;
use crate::vector::Vector;

/// One wall plane: a point on it and the unit normal pointing into the
/// fluid, and the plane's velocity and acceleration (zero but for a plane
/// with a prescribed motion, [`SurfaceWalls::set_motion`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane<const D: usize> {
    pub point: Vector<D>,
    pub normal: Vector<D>,
    pub velocity: Vector<D>,
    pub acceleration: Vector<D>,
}

/// A plane that translates by a prescribed motion: where it was at t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneMotion<const D: usize> {
    pub plane: usize,
    pub origin: Vector<D>,
    pub motion: Motion<D>,
}

impl<const D: usize> Plane<D> {
    /// Signed distance of `x` [m]: positive on the fluid side.
    #[inline]
    pub fn distance(&self, x: &Vector<D>) -> f64 {
        (*x - self.point).dot(&self.normal)
    }
}

/// The walls of a run and their tables.
#[derive(Clone, Debug)]
pub struct SurfaceWalls<const D: usize> {
    pub planes: Vec<Plane<D>>,
    /// Walls of any shape (polygons, meshes), after the planes.
    pub shapes: Vec<FacetWall<D>>,
    pub tables: WallTables,
    /// The planes that move (a piston wavemaker's paddle).
    pub motions: Vec<PlaneMotion<D>>,
}

/// Largest |n·n'| of two planes whose overlap is corrected as perpendicular.
const PERPENDICULAR: f64 = 1e-9;

/// |n·n'| up to which two face planes that are not perpendicular are
/// corrected as if they were (the fluid's angle between them within 45° of
/// 90°): cos 45°.
const NEAR_PERPENDICULAR: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How the tangent planes at a point that meet at an angle other than 90°
/// are combined (docs/physics.md §18.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Junction {
    /// By the angle, the model's rule ([`relation`]).
    ByAngle,
    /// Every plane counts, the overlap of non-perpendicular ones twice
    /// (the measurement's reference only).
    Sum,
    /// Of two non-perpendicular planes that face the same way only the
    /// nearer counts, whatever the angle (the measurement's reference only).
    Nearest,
}

/// What two tangent planes within reach of a point do to each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Relation {
    /// The overlap behind both is taken out with the perpendicular tables.
    Perpendicular,
    /// Only the nearer counts (the overlap is most of the farther's sites).
    Shadow,
    /// Both count (little overlap within reach).
    Apart,
}

/// The rule of [`Junction::ByAngle`] for planes with inward normals a, b,
/// `face` false for a plane of a shape's edge or vertex (docs/physics.md
/// §18.3): perpendicular pairs exactly; face planes with |a·b| ≤ cos 45°
/// as perpendicular (the fluid's angle α within 45° of 90°: the overlap
/// is a wedge of angle α, the table takes out 90°), a·b > cos 45°
/// (α > 135°) the nearer only, a·b < −cos 45° (α < 45°) both; an edge or
/// vertex plane, which holds more than the corner of the solid, the nearer
/// only when they face the same way (a·b > 0), else both.
fn relation<const D: usize>(a: &Vector<D>, a_face: bool, b: &Vector<D>, b_face: bool, junction: Junction) -> Relation {
    let c = a.dot(b);
    if c.abs() < PERPENDICULAR {
        return Relation::Perpendicular;
    }
    match junction {
        Junction::Sum => Relation::Apart,
        Junction::Nearest => {
            if c > 0.0 {
                Relation::Shadow
            } else {
                Relation::Apart
            }
        }
        Junction::ByAngle if a_face && b_face => {
            if c.abs() <= NEAR_PERPENDICULAR {
                Relation::Perpendicular
            } else if c > 0.0 {
                Relation::Shadow
            } else {
                Relation::Apart
            }
        }
        Junction::ByAngle => {
            if c > 0.0 {
                Relation::Shadow
            } else {
                Relation::Apart
            }
        }
    }
}

/// One tangent plane at a point: signed distance, inward normal, and
/// whether it is a face (a wall plane or a facet's interior) or a shape's
/// edge or vertex.
#[derive(Clone, Copy, Debug)]
struct Near<const D: usize> {
    d: f64,
    n: Vector<D>,
    /// The wall's velocity and acceleration there.
    u: Vector<D>,
    a: Vector<D>,
    face: bool,
    /// A shape's convex edge or corner of perpendicular faces: their
    /// planes (`Feature::corner`), 0 for a single plane.
    corner: [(f64, Vector<D>); 3],
    corner_planes: usize,
    /// Which wall: the plane's index, or planes.len() + the shape's.
    wall: usize,
}

impl<const D: usize> Near<D> {
    const NONE: Self = Near { d: 0.0, n: Vector::zero(), u: Vector::zero(), a: Vector::zero(), face: true, corner: [(0.0, Vector::zero()); 3], corner_planes: 0, wall: 0 };
}

/// Most tangent planes one point takes (a 3D corner of the box and three
/// shapes).
pub const MAX_NEAR: usize = 9;

impl<const D: usize> SurfaceWalls<D> {
    /// Planes from points and normals (normals must be unit vectors within
    /// 1e-9; the error names the plane).
    pub fn new(points: &[Vector<D>], normals: &[Vector<D>], tables: WallTables) -> Result<Self> {
        if points.len() != normals.len() {
            return input_err("walls.normals", format!("{} normals for {} points", normals.len(), points.len()));
        }
        let mut planes = Vec::with_capacity(points.len());
        for (k, (p, n)) in points.iter().zip(normals).enumerate() {
            if !p.is_finite() || !n.is_finite() || (n.norm() - 1.0).abs() > 1e-9 {
                return input_err("walls.normals", format!("plane {k}: normal {:?} at {:?} must be a finite unit vector", n.0, p.0));
            }
            planes.push(Plane { point: *p, normal: *n, velocity: Vector::zero(), acceleration: Vector::zero() });
        }
        Ok(SurfaceWalls { planes, shapes: Vec::new(), tables, motions: Vec::new() })
    }

    /// Plane `plane` moves by `motion` (a translation: `Motion::Sine` or
    /// `Series`), its displacement counted from where it is now, taken as
    /// its place at t = 0. Set before the first step.
    pub fn set_motion(&mut self, plane: usize, motion: Motion<D>) -> Result<()> {
        if plane >= self.planes.len() {
            return input_err("walls.motion", format!("plane {plane}: there are {} planes", self.planes.len()));
        }
        if matches!(motion, Motion::Flap { .. }) {
            return input_err("walls.motion", format!("plane {plane}: a surface-wall plane translates only (\"sine\" or \"series\"); a flap needs a wall of particles"));
        }
        motion.validate()?;
        self.motions.retain(|m| m.plane != plane);
        self.motions.push(PlaneMotion { plane, origin: self.planes[plane].point, motion });
        Ok(())
    }

    /// Put the moving planes where their motions have them at time `t`,
    /// with their velocity and acceleration then (the acceleration by a
    /// central difference of the velocity over 1e-6 s: the motions give
    /// displacement and velocity only).
    pub fn move_to(&mut self, t: f64) {
        const H: f64 = 1e-6;
        for m in &self.motions {
            let (x, v) = m.motion.at(t);
            let (vm, vp) = (m.motion.at((t - H).max(0.0)).1, m.motion.at(t + H).1);
            let pl = &mut self.planes[m.plane];
            pl.point = m.origin + x;
            pl.velocity = v;
            pl.acceleration = (vp - vm) * (1.0 / (t + H - (t - H).max(0.0)));
        }
    }

    /// Some plane moves by a prescribed motion.
    pub fn moves(&self) -> bool {
        !self.motions.is_empty()
    }

    /// Add a wall of any shape (vertices and oriented facets, see
    /// [`FacetWall::new`]); `name` is what an error names.
    pub fn add_shape(&mut self, name: &str, vertices: Vec<Vector<D>>, facets: Vec<[usize; D]>) -> Result<()> {
        // a shape answers to the tables' reach (at least l0, for the geometry tests)
        let reach = self.tables.reach.max(self.tables.l0).max(1e-12);
        self.shapes.push(FacetWall::new(name, vertices, facets, reach)?);
        Ok(())
    }

    /// The signed distance and inward normal of every plane, then of every
    /// shape's nearest feature within reach, into `out`; returns how many
    /// (planes farther than `reach` left out).
    #[inline]
    fn near(&self, x: &Vector<D>, reach: f64, out: &mut [Near<D>; MAX_NEAR]) -> usize {
        let mut k = 0;
        for (w, pl) in self.planes.iter().enumerate() {
            let d = pl.distance(x);
            if d < reach && k < MAX_NEAR {
                out[k] = Near { d, n: pl.normal, u: pl.velocity, a: pl.acceleration, wall: w, ..Near::NONE };
                k += 1;
            }
        }
        for (w, s) in self.shapes.iter().enumerate() {
            if let Some(f) = s.nearest(x) {
                if f.d < reach && k < MAX_NEAR {
                    // the surface's motion at the point nearest x (a turning body's differs along it)
                    let (u, a) = s.motion_at(&(*x - f.n * f.d));
                    out[k] = Near { d: f.d, n: f.n, u, a, face: f.face, corner: f.corner, corner_planes: f.corner_planes, wall: self.planes.len() + w };
                    k += 1;
                }
            }
        }
        k
    }

    /// The planes of the box [lo, hi]: one per face, without the top face
    /// (last axis) when `open_top`.
    pub fn box_planes(lo: Vector<D>, hi: Vector<D>, open_top: bool) -> (Vec<Vector<D>>, Vec<Vector<D>>) {
        let (mut points, mut normals) = (vec![], vec![]);
        for a in 0..D {
            let mut n = Vector::<D>::zero();
            n[a] = 1.0;
            points.push(lo);
            normals.push(n);
            if !(open_top && a == D - 1) {
                points.push(hi);
                normals.push(n * -1.0);
            }
        }
        (points, normals)
    }

    /// The first plane that `x` lies behind (d < 0), if any; then the
    /// first shape (index planes.len() + k) whose surface within reach it
    /// lies behind (a point deeper in a shape than the reach is not seen:
    /// a moving particle is caught on its way in).
    pub fn behind(&self, x: &Vector<D>) -> Option<usize> {
        self.planes.iter().position(|pl| pl.distance(x) < 0.0).or_else(|| self.shapes.iter().position(|s| s.nearest(x).is_some_and(|f| f.d < 0.0)).map(|k| self.planes.len() + k))
    }

    /// Call `f(d, n)` for every plane and shape with distance d < `reach`
    /// (d clamped at 0 from below).
    #[inline]
    pub fn for_each_near(&self, x: &Vector<D>, reach: f64, mut f: impl FnMut(f64, Vector<D>)) {
        self.for_each_near_moving(x, reach, |d, n, _| f(d, n));
    }

    /// [`Self::for_each_near`] with the wall's velocity there: `f(d, n, u_w)`.
    #[inline]
    pub fn for_each_near_moving(&self, x: &Vector<D>, reach: f64, mut f: impl FnMut(f64, Vector<D>, Vector<D>)) {
        for pl in &self.planes {
            let d = pl.distance(x);
            if d < reach {
                f(d.max(0.0), pl.normal, pl.velocity);
            }
        }
        for s in &self.shapes {
            if let Some(ft) = s.nearest(x) {
                if ft.d < reach {
                    f(ft.d.max(0.0), ft.n, s.motion_at(&(*x - ft.n * ft.d)).0);
                }
            }
        }
    }

    /// The wall's contribution to every sum at `x` (zero far from the
    /// walls): the planes within reach, and for each perpendicular pair
    /// (triple) within reach the overlap behind both (all three) taken out
    /// (added back), so that every virtual wall site is counted once
    /// (inclusion–exclusion, docs/physics.md §18.3).
    ///
    /// Tangent planes that meet at another angle are combined by
    /// [`Junction::ByAngle`].
    pub fn terms(&self, x: &Vector<D>) -> WallTerms<D> {
        self.terms_with(x, Junction::ByAngle)
    }

    /// [`Self::terms`] with the junction rule `junction`.
    pub fn terms_with(&self, x: &Vector<D>, junction: Junction) -> WallTerms<D> {
        let mut t = WallTerms::zero();
        t.close = self.visit(x, junction, |_, s, out, sign, u, a| t.add(s, out, sign, u, a));
        t
    }

    /// How many walls there are (planes, then shapes): the length of
    /// [`Self::terms_by_wall`]'s index range.
    pub fn count(&self) -> usize {
        self.planes.len() + self.shapes.len()
    }

    /// [`Self::terms`] split by wall: (wall index, its part) into `out`,
    /// returns how many. The sites of an overlap of two (three) planes are
    /// shared equally between them, so that the parts add up to `terms`
    /// (docs/physics.md §18.11: the force on each wall).
    pub fn terms_by_wall(&self, x: &Vector<D>, out: &mut [(usize, WallTerms<D>); MAX_NEAR]) -> usize {
        let mut k = 0;
        let close = self.visit(x, Junction::ByAngle, |owners, s, normals, sign, u, a| {
            let share = sign / owners.len() as f64;
            for &w in owners {
                let slot = match out[..k].iter().position(|(o, _)| *o == w) {
                    Some(slot) => slot,
                    None => {
                        out[k] = (w, WallTerms::zero());
                        k += 1;
                        k - 1
                    }
                };
                out[slot].1.add(s, normals, share, u, a);
            }
        });
        for (_, t) in &mut out[..k] {
            t.close = close;
        }
        k
    }

    /// Every group of virtual wall sites at `x`, as `sink(walls, sums,
    /// outward normals, sign, u_w, a_w)`: each plane within reach (or its
    /// convex corner), then each perpendicular pair's overlap (sign −1) and
    /// triple's (+1), by inclusion–exclusion (docs/physics.md §18.3), with
    /// the walls the group belongs to. Returns whether `x` is closer to a
    /// wall than l0/2.
    fn visit(&self, x: &Vector<D>, junction: Junction, mut sink: impl FnMut(&[usize], &WallSums, &[Vector<D>], f64, Vector<D>, Vector<D>)) -> bool {
        let mut all = [Near::NONE; MAX_NEAR];
        let n_all = self.near(x, self.tables.reach, &mut all);
        let mut close = false;
        if n_all == 0 {
            return close;
        }
        let rel = |a: &Near<D>, b: &Near<D>| relation(&a.n, a.face, &b.n, b.face, junction);
        // A plane shadowed by a nearer one (ties: the earlier wins) is dropped.
        let mut near = [Near::NONE; MAX_NEAR];
        let mut k = 0;
        for a in 0..n_all {
            let pa = all[a];
            let shadowed = (0..n_all).any(|b| b != a && (all[b].d < pa.d || (all[b].d == pa.d && b < a)) && rel(&pa, &all[b]) == Relation::Shadow);
            if !shadowed {
                near[k] = Near { d: pa.d.max(0.0), ..pa };
                k += 1;
            }
        }
        let near = &near[..k];
        for p in near {
            close |= p.d < 0.5 * self.tables.l0;
            // a convex edge or corner of perpendicular faces: the sites behind all of them
            let c = &p.corner;
            let corner = match p.corner_planes {
                2 => Some(self.tables.pair(c[0].0, c[1].0)),
                3 => Some(self.tables.triple(c[0].0, c[1].0, c[2].0)),
                _ => None,
            };
            match corner {
                Some(s) => {
                    if let Some(s) = s {
                        let out: Vec<Vector<D>> = c[..p.corner_planes].iter().map(|(_, n)| *n * -1.0).collect();
                        sink(&[p.wall], &s, &out, 1.0, p.u, p.a);
                    }
                }
                None => sink(&[p.wall], &self.tables.single(p.d), &[p.n * -1.0], 1.0, p.u, p.a),
            }
        }
        let perp = |a: &Near<D>, b: &Near<D>| rel(a, b) == Relation::Perpendicular;
        for a in 0..k {
            for b in a + 1..k {
                if !perp(&near[a], &near[b]) {
                    continue;
                }
                // the sites behind two walls that move differently move
                // with their mean (a paddle's foot on the floor)
                if let Some(s) = self.tables.pair(near[a].d, near[b].d) {
                    sink(&[near[a].wall, near[b].wall], &s, &[near[a].n * -1.0, near[b].n * -1.0], -1.0, (near[a].u + near[b].u) * 0.5, (near[a].a + near[b].a) * 0.5);
                }
                for c in b + 1..k {
                    if perp(&near[a], &near[c]) && perp(&near[b], &near[c]) {
                        if let Some(s) = self.tables.triple(near[a].d, near[b].d, near[c].d) {
                            let third = 1.0 / 3.0;
                            sink(&[near[a].wall, near[b].wall, near[c].wall], &s, &[near[a].n * -1.0, near[b].n * -1.0, near[c].n * -1.0], 1.0, (near[a].u + near[b].u + near[c].u) * third, (near[a].a + near[b].a + near[c].a) * third);
                        }
                    }
                }
            }
        }
        close
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_planes_point_inward_and_tell_the_side() {
        let (p, n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([1.0, 2.0]), true);
        assert_eq!(p.len(), 3, "open top: no lid");
        let w = SurfaceWalls::new(&p, &n, WallTables::empty()).unwrap();
        assert_eq!(w.behind(&Vector([0.5, 0.5])), None);
        assert_eq!(w.behind(&Vector([-0.1, 0.5])), Some(0));
        assert_eq!(w.behind(&Vector([1.1, 0.5])), Some(1));
        assert_eq!(w.behind(&Vector([0.5, -0.1])), Some(2));
        assert_eq!(w.behind(&Vector([0.5, 9.0])), None);
        assert!(SurfaceWalls::new(&p, &[n[0], n[1], n[2] * 2.0], WallTables::empty()).is_err());
    }

    /// A wall that moves as a whole by (u, a) gives the fluid the terms of
    /// the same wall at rest with every site moving at (u, a): Σ c r·u =
    /// (Σ c r)·u and so on, however its planes overlap (the corner of two
    /// perpendicular planes, the inclusion-exclusion of §18.3), and at
    /// rest the motion terms are zero. A paddle moving alone against a
    /// static floor: far from the floor the paddle's terms, at the floor
    /// none of them.
    #[test]
    fn the_terms_of_a_moving_wall_carry_its_velocity_and_acceleration() {
        use crate::mps::stencil::LaplacianWeights;
        use crate::scheme::Laplacian;
        let l0 = 0.01;
        let lap = LaplacianWeights { form: Laplacian::Standard, re: 3.1 * l0, coeff: 1.0 };
        let tables = WallTables::compute::<2>(l0, 2.1 * l0, &lap);
        let (p, n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([1.0, 0.4]), true);
        let mut w = SurfaceWalls::new(&p, &n, tables).unwrap();
        let (u, a) = (Vector([0.3, -0.2]), Vector([1.5, 0.5]));
        let corner = Vector([0.012, 0.017]);
        let rest = w.terms(&corner);
        assert!(rest.lap1.norm() > 0.0 && rest.visc0 > 0.0);
        assert_eq!((rest.lap1_u, rest.lap1_a, rest.visc_u, rest.moment_a), (0.0, 0.0, Vector::zero(), Vector::zero()));
        for k in 0..w.planes.len() {
            w.planes[k].velocity = u;
            w.planes[k].acceleration = a;
        }
        let t = w.terms(&corner);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + y.abs());
        assert!(close(t.lap1_u, rest.lap1.dot(&u)) && close(t.lap1_a, rest.lap1.dot(&a)), "{t:?}");
        for q in 0..2 {
            assert!(close(t.visc_u[q], rest.visc0 * u[q]));
            assert!(close(t.moment_a[q], rest.moment[q].dot(&a)));
        }
        // only the side wall (plane 0, x = 0) moves, along its normal
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<2>(l0, 2.1 * l0, &lap)).unwrap();
        w.set_motion(0, Motion::Sine { amplitude: Vector([0.02, 0.0]), period: 1.0, ramp: 0.0 }).unwrap();
        w.move_to(0.1);
        let (x, v) = Motion::Sine { amplitude: Vector([0.02, 0.0]), period: 1.0, ramp: 0.0 }.at(0.1);
        assert!((w.planes[0].point[0] - x[0]).abs() < 1e-15 && (w.planes[0].velocity[0] - v[0]).abs() < 1e-15);
        let w_exact = -(2.0 * std::f64::consts::PI).powi(2) * x[0];
        assert!((w.planes[0].acceleration[0] - w_exact).abs() < 1e-5 * w_exact.abs(), "{:?}", w.planes[0].acceleration);
        let far = Vector([x[0] + 0.012, 0.2]);
        let t = w.terms(&far);
        assert!(close(t.lap1_u, t.lap1.dot(&w.planes[0].velocity)));
        let floor = w.terms(&Vector([0.5, 0.012]));
        assert!(floor.lap1.norm() > 0.0 && floor.lap1_u == 0.0 && floor.visc_u == Vector::zero());
        assert!(w.set_motion(7, Motion::Sine { amplitude: Vector([0.02, 0.0]), period: 1.0, ramp: 0.0 }).is_err());
        assert!(w.set_motion(0, Motion::Flap { angle: 0.1, period: 1.0, ramp: 0.0, hinge: Vector::zero() }).is_err());
    }

    /// The terms split by wall add up to the terms (the overlap of two
    /// perpendicular planes shared between them), at a 2D corner, at a 3D
    /// corner of three planes, and beside a box shape standing on the floor.
    #[test]
    fn the_terms_split_by_wall_add_up_to_the_terms() {
        use crate::mps::stencil::LaplacianWeights;
        use crate::scheme::Laplacian;
        fn check<const D: usize>(w: &SurfaceWalls<D>, x: Vector<D>, walls: usize) {
            let whole = w.terms(&x);
            let mut parts = [(0usize, WallTerms::zero()); MAX_NEAR];
            let k = w.terms_by_wall(&x, &mut parts);
            assert_eq!(k, walls, "{x:?}");
            let mut sum = WallTerms::<D>::zero();
            for (_, t) in &parts[..k] {
                sum.z += t.z;
                sum.grad += t.grad;
                sum.visc0 += t.visc0;
                for p in 0..D {
                    sum.moment[p] += t.moment[p];
                }
            }
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(close(sum.z, whole.z) && close(sum.visc0, whole.visc0), "{x:?}");
            for p in 0..D {
                assert!(close(sum.grad[p], whole.grad[p]), "{x:?}");
                for q in 0..D {
                    assert!(close(sum.moment[p][q], whole.moment[p][q]), "{x:?}");
                }
            }
        }
        let l0 = 0.01;
        let lap = LaplacianWeights { form: Laplacian::Standard, re: 3.1 * l0, coeff: 1.0 };
        let (p, n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([0.6, 0.4]), true);
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<2>(l0, 2.1 * l0, &lap)).unwrap();
        check(&w, Vector([0.012, 0.017]), 2);
        w.add_shape("box", vec![Vector([0.2, 0.0]), Vector([0.3, 0.0]), Vector([0.3, 0.1]), Vector([0.2, 0.1])], vec![[0, 1], [1, 2], [2, 3], [3, 0]]).unwrap();
        assert_eq!(w.count(), 4);
        check(&w, Vector([0.188, 0.013]), 2);
        let (p, n) = SurfaceWalls::<3>::box_planes(Vector([0.0; 3]), Vector([0.3, 0.3, 0.4]), true);
        let w = SurfaceWalls::new(&p, &n, WallTables::compute::<3>(l0, 2.1 * l0, &lap)).unwrap();
        check(&w, Vector([0.011, 0.014, 0.016]), 3);
    }

    /// n/n0 of the initial state (the tank's lattice sites, water 0.2 m
    /// deep, in front of every wall) next to a beach of slope 1:`run` from
    /// x = 0.5 m on the floor of a 2D tank that ends at the beach's top
    /// `top`, the beach a plane (`as_plane`) or a polygon, the junctions
    /// by the rule `j`. (mean, min, max) over the sites within r_e of the
    /// beach on the slope, at the toe (within 4 l0 of it) and at the
    /// top's corner with the side wall (within 4 l0).
    fn beach_number_density(run: f64, top: f64, as_plane: bool, j: Junction) -> [(f64, f64, f64); 3] {
        use crate::mps::kernel::{weight, LatticeReference};
        use crate::mps::stencil::LaplacianWeights;
        use crate::scheme::Laplacian;
        let (l0, re_n, re_l) = (0.01, 2.1 * 0.01, 3.1 * 0.01);
        let lap = LaplacianWeights { form: Laplacian::Standard, re: re_l, coeff: 1.0 };
        let n0 = LatticeReference::compute::<2>(l0, re_n).n0;
        let x_toe = 0.5;
        let x_end = x_toe + run * top;
        let (mut p, mut n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([x_end, 0.4]), true);
        let s = (1.0 + run * run).sqrt();
        if as_plane {
            p.push(Vector([x_toe, 0.0]));
            n.push(Vector([-1.0 / s, run / s]));
        }
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<2>(l0, re_n, &lap)).unwrap();
        if !as_plane {
            w.add_shape("beach", vec![Vector([x_toe, 0.0]), Vector([x_end, 0.0]), Vector([x_end, top])], vec![[0, 1], [1, 2], [2, 0]]).unwrap();
        }
        let to_beach = |x: &Vector<2>| (x[1] - (x[0] - x_toe) / run) * run / s;
        let nx = (x_end / l0).round() as i64;
        let sites: Vec<Vector<2>> = (0..nx).flat_map(|i| (0..20).map(move |k| Vector([(i as f64 + 0.5) * l0, (k as f64 + 0.5) * l0]))).filter(|x| x[0] < x_toe || to_beach(x) > 1e-9 * l0).collect();
        let mut stats = [(0.0, f64::INFINITY, f64::NEG_INFINITY, 0usize); 3];
        for x in &sites {
            if x[0] < x_toe - 4.0 * l0 || to_beach(x) >= re_n {
                continue; // not next to the beach
            }
            let mut z = w.terms_with(x, j).z;
            for y in &sites {
                z += weight((*y - *x).norm(), re_n);
            }
            let r = if (x[0] - x_toe).abs() < 4.0 * l0 {
                1
            } else if x[0] > x_end - 4.0 * l0 {
                2
            } else {
                0
            };
            let st = &mut stats[r];
            st.0 += z / n0;
            st.1 = st.1.min(z / n0);
            st.2 = st.2.max(z / n0);
            st.3 += 1;
        }
        stats.map(|s| (s.0 / s.3.max(1) as f64, s.1, s.2))
    }

    /// Measured (docs/physics.md §18.3, §18.9): the initial state's n next
    /// to a sloped beach, its toe on the floor and its top against the side
    /// wall, as a plane and as a polygon, by the model's rule and the two
    /// references (`cargo test --release -p demps-core --lib
    /// number_density_next_to -- --nocapture` prints the table). Bounds:
    /// the rule's measured extremes with a margin of 0.02.
    #[test]
    fn number_density_next_to_a_sloped_beach_at_its_toe_and_top() {
        let mut worst: [(f64, f64); 3] = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for (run, top) in [(5.0, 0.12), (1.0, 0.12)] {
            for as_plane in [true, false] {
                for j in [Junction::ByAngle, Junction::Nearest, Junction::Sum] {
                    let r = beach_number_density(run, top, as_plane, j);
                    println!("1:{run} {:7} {:8}: slope mean {:.3} [{:.3}, {:.3}]  toe {:.3} [{:.3}, {:.3}]  top {:.3} [{:.3}, {:.3}]", if as_plane { "plane" } else { "polygon" }, format!("{j:?}"), r[0].0, r[0].1, r[0].2, r[1].0, r[1].1, r[1].2, r[2].0, r[2].1, r[2].2);
                    if j == Junction::ByAngle {
                        for k in 0..3 {
                            worst[k] = (worst[k].0.min(r[k].0), worst[k].1.max(r[k].0));
                        }
                    }
                }
            }
        }
        println!("ByAngle means: {worst:?}");
        // the rule's means: slope 0.858-0.981, toe 0.890-0.990, top 0.893-0.967 (1:1 and 1:5)
        assert!(worst[0].0 > 0.85 && worst[0].1 < 0.99, "{worst:?}");
        assert!(worst[1].0 > 0.88 && worst[1].1 < 1.0, "{worst:?}");
        assert!(worst[2].0 > 0.88 && worst[2].1 < 0.98, "{worst:?}");
    }

    /// n/n0 of the initial state around an obstacle polygon standing on
    /// the floor of a 2D tank, its edges on lattice lines: (min, max) over
    /// the sites within r_e of it, and over those within 2 l0 of `corner`.
    fn obstacle_number_density(vertices: &[[f64; 2]], corner: [f64; 2]) -> [(f64, f64); 2] {
        use crate::mps::kernel::{weight, LatticeReference};
        use crate::mps::stencil::LaplacianWeights;
        use crate::scheme::Laplacian;
        let (l0, re_n) = (0.01, 2.1 * 0.01);
        let lap = LaplacianWeights { form: Laplacian::Standard, re: 3.1 * l0, coeff: 1.0 };
        let n0 = LatticeReference::compute::<2>(l0, re_n).n0;
        let (p, n) = SurfaceWalls::<2>::box_planes(Vector([0.0, 0.0]), Vector([0.6, 0.4]), true);
        let mut w = SurfaceWalls::new(&p, &n, WallTables::compute::<2>(l0, re_n, &lap)).unwrap();
        let v: Vec<Vector<2>> = vertices.iter().map(|x| Vector(*x)).collect();
        let m = v.len();
        w.add_shape("obstacle", v, (0..m).map(|k| [k, (k + 1) % m]).collect()).unwrap();
        let sites: Vec<Vector<2>> = (0..60).flat_map(|i| (0..30).map(move |k| Vector([(i as f64 + 0.5) * l0, (k as f64 + 0.5) * l0]))).filter(|x| w.shapes[0].nearest(x).is_none_or(|f| f.d > 0.0)).collect();
        let mut out = [(f64::INFINITY, f64::NEG_INFINITY); 2];
        for x in &sites {
            if !w.shapes[0].nearest(x).is_some_and(|f| f.d < re_n) {
                continue;
            }
            let mut z = w.terms(x).z;
            for y in &sites {
                z += weight((*y - *x).norm(), re_n);
            }
            let r = z / n0;
            let near_corner = (*x - Vector(corner)).norm() < 2.0 * l0;
            for k in [0, 1] {
                if k == 0 || near_corner {
                    out[k] = (out[k].0.min(r), out[k].1.max(r));
                }
            }
        }
        out
    }

    /// A box standing on the floor, as a surface shape: its sides meet the
    /// floor at 90°, where the perpendicular tables make n = n0 exactly as
    /// at the tank's corners. Off its top corners (the vertex the nearest
    /// feature) the pair table's sites behind both faces are exact too; a
    /// site beside a face near the corner takes the face's whole plane,
    /// past the corner: n up to 1.074 n0 there (measured). An L-shaped polygon's
    /// concave corner takes only its nearer edge (one shape, one feature):
    /// n below n0 there, measured; two boxes would be exact.
    #[test]
    fn obstacles_on_the_floor_a_box_exact_all_round_an_l_shape_short_at_its_inner_corner() {
        let foot = obstacle_number_density(&[[0.2, 0.0], [0.3, 0.0], [0.3, 0.1], [0.2, 0.1]], [0.2, 0.0]);
        let top = obstacle_number_density(&[[0.2, 0.0], [0.3, 0.0], [0.3, 0.1], [0.2, 0.1]], [0.2, 0.1]);
        let l = obstacle_number_density(&[[0.2, 0.0], [0.4, 0.0], [0.4, 0.2], [0.3, 0.2], [0.3, 0.1], [0.2, 0.1]], [0.3, 0.1]);
        println!("box: all {:.4?}, at its foot {:.4?}, at its top corner {:.4?}; L: its inner corner {:.4?}", foot[0], foot[1], top[1], l[1]);
        assert!((foot[1].0 - 1.0).abs() < 1e-9 && (foot[1].1 - 1.0).abs() < 1e-9, "{:?}", foot[1]);
        assert!((foot[0].0 - 1.0).abs() < 1e-9 && foot[0].1 < 1.08, "all round: {:?}", foot[0]);
        assert!(l[1].0 > 0.74 && l[1].0 < 0.76, "one feature per shape misses a concave corner's second edge: {:?}", l[1]);
    }
}
