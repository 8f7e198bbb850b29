//! A static wall of any shape as a closed surface of facets: segments of a
//! polygon (2D) or triangles of a mesh (3D), each oriented so that its
//! normal points out of the solid, into the fluid (docs/physics.md §18.9).
//!
//! A particle within reach takes the tangent plane of its nearest feature:
//! the signed distance φ to the closest point c on the surface and the
//! direction n = ±(x − c)/|x − c| (the face normal where x is on the face),
//! the gradient of φ. The tables of one plane then apply at (φ, n) as for
//! a wall plane; curvature below l0 is not seen (a vertex or edge feature
//! is a plane normal to the radius through it).
//!
//! The facets near a point come from a uniform grid of cells of side
//! `reach`: each cell lists the facets whose box grown by `reach` meets it,
//! so a query reads one cell.

use crate::dem::kinematics::{spin_cross, Spin};
use crate::error::{input_err, Result};
use crate::framework::rigid::Orientation;
use crate::vector::Vector;

/// A closed surface of D-vertex facets with a cell index for near queries.
#[derive(Clone, Debug)]
pub struct FacetWall<const D: usize> {
    pub vertices: Vec<Vector<D>>,
    pub facets: Vec<[usize; D]>,
    /// Unit normal of each facet, out of the solid (into the fluid).
    normals: Vec<Vector<D>>,
    /// Farthest distance a query answers [m].
    reach: f64,
    lo: Vector<D>,
    dims: [usize; D],
    cells: Vec<Vec<u32>>,
    /// Where the shape stands (identity but for a free body,
    /// `boundary::body`): a point of the vertices as given, `pivot`, moved
    /// by `offset` and the shape turned about it by `orientation`, so that
    /// a vertex p stands at pivot + offset + R (p − pivot); the pivot's
    /// velocity and acceleration, and the spin ω and its rate α, so that
    /// the surface at r from the moved pivot moves at v + ω × r.
    pub offset: Vector<D>,
    pub velocity: Vector<D>,
    pub acceleration: Vector<D>,
    pub pivot: Vector<D>,
    pub orientation: Orientation,
    pub spin: Spin,
    pub spin_rate: Spin,
}

/// The unit normal of a facet from its vertex order: 2D segment a→b of a
/// counter-clockwise polygon, (e_y, −e_x); 3D triangle wound
/// counter-clockwise seen from outside, (b − a) × (c − a). None when the
/// facet is degenerate.
fn facet_normal<const D: usize>(v: &[Vector<D>; D]) -> Option<Vector<D>> {
    let mut n = Vector::<D>::zero();
    let e1 = v[1] - v[0];
    if D == 2 {
        n[0] = e1[1];
        n[1] = -e1[0];
    } else {
        let e2 = v[2] - v[0];
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
    }
    let len = n.norm();
    (len > 0.0 && len.is_finite()).then(|| n * (1.0 / len))
}

/// The point of the facet closest to x: the projection on a segment
/// clamped to its ends (2D); Ericson's region test on a triangle (3D,
/// Real-Time Collision Detection §5.1.5: vertex, edge or face region from
/// the barycentric signs).
pub fn closest_on_facet<const D: usize>(x: &Vector<D>, v: &[Vector<D>; D]) -> Vector<D> {
    let (a, b) = (v[0], v[1]);
    let ab = b - a;
    if D == 2 {
        let t = ((*x - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
        return a + ab * t;
    }
    let c = v[2];
    let ac = c - a;
    let ap = *x - a;
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = *x - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = *x - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

impl<const D: usize> FacetWall<D> {
    /// A wall from vertices and facets (D vertex indices each, oriented as
    /// [`facet_normal`] reads them); `reach` the largest distance asked
    /// for. The error names the shape `name` and the facet.
    pub fn new(name: &str, vertices: Vec<Vector<D>>, facets: Vec<[usize; D]>, reach: f64) -> Result<Self> {
        if facets.is_empty() {
            return input_err(name, "has no facets");
        }
        if let Some(k) = vertices.iter().position(|v| !v.is_finite()) {
            return input_err(name, format!("vertex {k} is not finite: {:?}", vertices[k].0));
        }
        let mut normals = Vec::with_capacity(facets.len());
        for (k, f) in facets.iter().enumerate() {
            if let Some(&i) = f.iter().find(|&&i| i >= vertices.len()) {
                return input_err(name, format!("facet {k} names vertex {i} of {}", vertices.len()));
            }
            match facet_normal(&f.map(|i| vertices[i])) {
                Some(n) => normals.push(n),
                None => return input_err(name, format!("facet {k} {:?} is degenerate (no area)", f)),
            }
        }
        let mut lo = vertices[facets[0][0]];
        let mut hi = lo;
        for f in &facets {
            for &i in f {
                for a in 0..D {
                    lo[a] = lo[a].min(vertices[i][a]);
                    hi[a] = hi[a].max(vertices[i][a]);
                }
            }
        }
        let h = reach;
        for a in 0..D {
            lo[a] -= h;
            hi[a] += h;
        }
        let dims: [usize; D] = std::array::from_fn(|a| (((hi[a] - lo[a]) / h).ceil() as usize).max(1));
        let mut wall = FacetWall { vertices, facets, normals, reach, lo, dims, cells: vec![Vec::new(); dims.iter().product()], offset: Vector::zero(), velocity: Vector::zero(), acceleration: Vector::zero(), pivot: Vector::zero(), orientation: Orientation::IDENTITY, spin: [0.0; 3], spin_rate: [0.0; 3] };
        for k in 0..wall.facets.len() {
            let v = wall.corners(k);
            let (mut a0, mut a1) = ([0usize; D], [0usize; D]);
            for a in 0..D {
                let (mn, mx) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(mn, mx), p| (mn.min(p[a]), mx.max(p[a])));
                a0[a] = wall.axis_cell(a, mn - h);
                a1[a] = wall.axis_cell(a, mx + h);
            }
            let span: usize = (0..D).map(|a| a1[a] - a0[a] + 1).product();
            for code in 0..span {
                let mut rest = code;
                let mut idx = 0;
                let mut stride = 1;
                for a in 0..D {
                    let n = a1[a] - a0[a] + 1;
                    idx += (a0[a] + rest % n) * stride;
                    rest /= n;
                    stride *= wall.dims[a];
                }
                wall.cells[idx].push(k as u32);
            }
        }
        Ok(wall)
    }

    /// Points on the surface every `spacing` or less (the vertices as
    /// given, without `offset`): (point, unit normal into the fluid, the
    /// length (2D) or area (3D) it stands for). A segment is cut into equal
    /// pieces, a triangle into 4^k equal ones by its edges' midpoints; each
    /// piece is represented by its centroid.
    pub fn quadrature(&self, spacing: f64) -> Vec<(Vector<D>, Vector<D>, f64)> {
        let mut out = Vec::new();
        for (k, n) in self.normals.iter().enumerate() {
            let v = self.corners(k);
            if D == 2 {
                let e = v[1] - v[0];
                let m = ((e.norm() / spacing).ceil() as usize).max(1);
                for i in 0..m {
                    out.push((v[0] + e * ((i as f64 + 0.5) / m as f64), *n, e.norm() / m as f64));
                }
            } else {
                let longest = (0..3).map(|a| (v[(a + 1) % 3] - v[a]).norm()).fold(0.0, f64::max);
                let mut level = 0;
                while longest / (1u64 << level) as f64 > spacing && level < 12 {
                    level += 1;
                }
                let cuts = 1usize << level;
                let (a, b, c) = (v[0], v[1], v[2]);
                let (ab, ac) = ((b - a) * (1.0 / cuts as f64), (c - a) * (1.0 / cuts as f64));
                let area = {
                    let (x, y) = (b - a, c - a);
                    let cross = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
                    0.5 * (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt()
                } / (cuts * cuts) as f64;
                for i in 0..cuts {
                    for j in 0..cuts - i {
                        // the upright small triangle at (i, j), and the inverted one beside it
                        out.push((a + ab * (i as f64 + 1.0 / 3.0) + ac * (j as f64 + 1.0 / 3.0), *n, area));
                        if i + j + 1 < cuts {
                            out.push((a + ab * (i as f64 + 2.0 / 3.0) + ac * (j as f64 + 2.0 / 3.0), *n, area));
                        }
                    }
                }
            }
        }
        out
    }

    fn corners(&self, k: usize) -> [Vector<D>; D] {
        self.facets[k].map(|i| self.vertices[i])
    }

    fn axis_cell(&self, a: usize, x: f64) -> usize {
        (((x - self.lo[a]) / self.reach).floor().max(0.0) as usize).min(self.dims[a] - 1)
    }

    /// The tangent plane of the nearest feature, if one lies within reach
    /// ([`Feature`]). Among facets equally near (an edge or vertex shared
    /// by several) the sign is that of the facet whose plane is farthest
    /// from x, the one the point is most clearly in front of or behind
    /// (exact for a convex or concave edge).
    pub fn nearest(&self, x: &Vector<D>) -> Option<Feature<D>> {
        let mut f = self.nearest_as_given(&self.to_frame(x))?;
        if self.turned() {
            f.n = self.orientation.rotate(&f.n);
            for c in &mut f.corner {
                c.1 = self.orientation.rotate(&c.1);
            }
        }
        Some(f)
    }

    /// The shape is turned from the vertices as given.
    #[inline]
    pub fn turned(&self) -> bool {
        self.orientation != Orientation::IDENTITY
    }

    /// A point in space in the frame of the vertices as given: x − offset
    /// (a static shape's bits: x − 0 = x), pivot + R⁻¹ (x − offset − pivot)
    /// when turned.
    #[inline]
    pub fn to_frame(&self, x: &Vector<D>) -> Vector<D> {
        if self.turned() {
            self.pivot + self.orientation.inverse().rotate(&(*x - self.offset - self.pivot))
        } else {
            *x - self.offset
        }
    }

    /// A point of the vertices' frame in space (the inverse of
    /// [`Self::to_frame`]), and a direction.
    #[inline]
    pub fn to_space(&self, p: &Vector<D>) -> Vector<D> {
        if self.turned() {
            self.pivot + self.offset + self.orientation.rotate(&(*p - self.pivot))
        } else {
            *p + self.offset
        }
    }

    #[inline]
    pub fn direction_to_space(&self, n: &Vector<D>) -> Vector<D> {
        if self.turned() { self.orientation.rotate(n) } else { *n }
    }

    /// Velocity and acceleration of the surface at the point x of space:
    /// v + ω × r and a + α × r + ω × (ω × r), r from the moved pivot.
    #[inline]
    pub fn motion_at(&self, x: &Vector<D>) -> (Vector<D>, Vector<D>) {
        if self.spin == [0.0; 3] && self.spin_rate == [0.0; 3] {
            return (self.velocity, self.acceleration);
        }
        let r = *x - self.pivot - self.offset;
        let wr = spin_cross(&self.spin, &r);
        (self.velocity + wr, self.acceleration + spin_cross(&self.spin_rate, &r) + spin_cross(&self.spin, &wr))
    }

    /// Volume (area in 2D), centroid and second moment ∫ (r − c)(r − c)ᵀ
    /// about the centroid (as 3×3, z row and column zero in 2D) of the
    /// solid the facets close, from the simplices (0, facet): a simplex of
    /// edge vectors v_k has volume det/D! and ∫ x xᵀ = det/(D+2)!
    /// (Σ v_k v_kᵀ + (Σ v_k)(Σ v_k)ᵀ). Exact for the polygon or mesh.
    pub fn mass_properties(&self) -> (f64, Vector<D>, [[f64; 3]; 3]) {
        let o = self.vertices[self.facets[0][0]]; // the apex: near the shape, for round-off
        let (fact, fact2) = if D == 2 { (2.0, 24.0) } else { (6.0, 120.0) };
        let (mut vol, mut first, mut second) = (0.0, [0.0; 3], [[0.0; 3]; 3]);
        for k in 0..self.facets.len() {
            let v: [[f64; 3]; D] = self.corners(k).map(|p| {
                let d = p - o;
                [d[0], d[1], if D == 3 { d[2] } else { 0.0 }]
            });
            let det = if D == 2 {
                v[0][0] * v[1][1] - v[0][1] * v[1][0]
            } else {
                let (a, b, c) = (v[0], v[1 % D], v[2 % D]);
                a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
            };
            vol += det / fact;
            let sum: [f64; 3] = std::array::from_fn(|a| v.iter().map(|p| p[a]).sum());
            for a in 0..3 {
                first[a] += det / fact * sum[a] / (D as f64 + 1.0);
                for b in 0..3 {
                    second[a][b] += det / fact2 * (v.iter().map(|p| p[a] * p[b]).sum::<f64>() + sum[a] * sum[b]);
                }
            }
        }
        let c: [f64; 3] = first.map(|x| x / vol);
        let central = std::array::from_fn(|a| std::array::from_fn(|b| second[a][b] - vol * c[a] * c[b]));
        (vol, o + Vector(std::array::from_fn(|a| c[a])), central)
    }

    /// [`Self::nearest`] of a point already in the vertices' frame.
    fn nearest_as_given(&self, x: &Vector<D>) -> Option<Feature<D>> {
        let mut idx = 0;
        let mut stride = 1;
        for a in 0..D {
            let u = (x[a] - self.lo[a]) / self.reach;
            if !(u >= 0.0 && u < self.dims[a] as f64) {
                return None; // outside the grid: farther than reach
            }
            idx += (u as usize) * stride;
            stride *= self.dims[a];
        }
        let cell = &self.cells[idx];
        let tie = 1e-12 * self.reach * self.reach;
        let mut best: Option<(f64, f64, Vector<D>, usize)> = None; // (dist², |plane dist|, c, facet)
        for &k in cell {
            let k = k as usize;
            let c = closest_on_facet(x, &self.corners(k));
            let d2 = (*x - c).norm_squared();
            let side = (*x - c).dot(&self.normals[k]).abs();
            let better = match best {
                None => true,
                Some((b2, bs, _, _)) => d2 < b2 - tie || (d2 <= b2 + tie && side > bs),
            };
            if better {
                best = Some((d2, side, c, k));
            }
        }
        let (d2, _, c, k) = best?;
        let dist = d2.sqrt();
        if dist >= self.reach {
            return None;
        }
        let r = *x - c;
        let sign = if r.dot(&self.normals[k]) < 0.0 { -1.0 } else { 1.0 };
        let mut f = Feature { d: sign * dist, n: self.normals[k], face: true, corner: [(0.0, Vector::zero()); 3], corner_planes: 0 };
        if dist <= 1e-9 * self.reach || r.dot(&self.normals[k]).abs() >= (1.0 - 1e-9) * dist {
            return Some(f);
        }
        f.n = r * (sign / dist);
        f.face = false;
        if sign > 0.0 {
            self.convex_corner(x, cell, d2, &mut f);
        }
        Some(f)
    }

    /// At an edge or vertex outside the solid: the distinct planes of the
    /// facets that share the closest point (those as near as it); when they
    /// are 2 or 3 and mutually perpendicular (a box's edge or corner),
    /// `f.corner` gets their distances and normals.
    fn convex_corner(&self, x: &Vector<D>, cell: &[u32], d2: f64, f: &mut Feature<D>) {
        let tie = 1e-12 * self.reach * self.reach;
        let mut m = 0;
        for &k in cell {
            let k = k as usize;
            let c = closest_on_facet(x, &self.corners(k));
            if ((*x - c).norm_squared() - d2).abs() > tie {
                continue;
            }
            let nk = self.normals[k];
            if f.corner[..m].iter().any(|(_, n)| n.dot(&nk) > 1.0 - 1e-9) {
                continue; // coplanar with one already taken (a face's two triangles)
            }
            if m == 3 {
                m = 4;
                break;
            }
            f.corner[m] = ((*x - c).dot(&nk).max(0.0), nk);
            m += 1;
        }
        let perpendicular = (0..m.min(3)).all(|a| (a + 1..m.min(3)).all(|b| f.corner[a].1.dot(&f.corner[b].1).abs() < PERPENDICULAR_FACES));
        f.corner_planes = if (2..=3).contains(&m) && m <= D && perpendicular { m } else { 0 };
    }
}

/// Largest |n·n'| of two facets of a shape taken as perpendicular (a mesh's
/// normals carry round-off).
const PERPENDICULAR_FACES: f64 = 1e-6;

/// The nearest feature of a shape at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feature<const D: usize> {
    /// Signed distance φ [m] (negative inside the solid).
    pub d: f64,
    /// Unit normal into the fluid: ∇φ, the facet's normal on a face, along
    /// the radius from the closest point at an edge or vertex.
    pub n: Vector<D>,
    /// The closest point is inside a facet (false: an edge or vertex,
    /// whose radial plane holds more than the solid's corner).
    pub face: bool,
    /// A convex edge or corner of 2 or 3 perpendicular faces
    /// (`corner_planes` of them, 0 otherwise): each face's plane distance
    /// and inward normal, for the tables of the sites behind all of them.
    pub corner: [(f64, Vector<D>); 3],
    pub corner_planes: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The beach of cases/wave_slope.toml, counter-clockwise.
    fn beach() -> FacetWall<2> {
        let v = vec![Vector([2.5, 0.0]), Vector([4.0, 0.0]), Vector([4.0, 0.3])];
        FacetWall::new("beach", v, vec![[0, 1], [1, 2], [2, 0]], 0.031).unwrap()
    }

    #[test]
    fn a_polygon_gives_the_slope_plane_over_its_face_and_the_radius_at_its_toe() {
        let w = beach();
        // above the slope y = (x − 2.5)/5: distance (y − (x−2.5)/5) cos θ, normal (−1, 5)/√26
        let x = Vector([3.0, 0.11]);
        let Feature { d, n, .. } = w.nearest(&x).unwrap();
        let s = 26f64.sqrt();
        assert!((d - (0.11 - 0.1) * 5.0 / s).abs() < 1e-14, "{d}");
        assert!((n[0] + 1.0 / s).abs() < 1e-14 && (n[1] - 5.0 / s).abs() < 1e-14);
        // left of the toe: the vertex, the normal along the radius
        let Feature { d, n, .. } = w.nearest(&Vector([2.49, 0.005])).unwrap();
        assert!((d - (0.01f64.hypot(0.005))).abs() < 1e-14);
        assert!((n[0] * 0.005 - n[1] * -0.01).abs() < 1e-14, "{:?}", n.0);
        // inside: negative
        assert!(w.nearest(&Vector([3.5, 0.19])).unwrap().d < 0.0);
        // far away: nothing
        assert!(w.nearest(&Vector([1.0, 0.1])).is_none());
        assert!(w.nearest(&Vector([3.0, 0.3])).is_none());
    }

    #[test]
    fn a_cube_mesh_gives_signed_distances_at_faces_edges_and_corners() {
        // unit cube, 12 triangles wound outward
        let v: Vec<Vector<3>> = (0..8).map(|i| Vector([(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])).collect();
        let f = vec![[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]];
        let w = FacetWall::new("cube", v, f, 0.5).unwrap();
        let Feature { d, n, .. } = w.nearest(&Vector([0.5, 0.5, 1.2])).unwrap();
        assert!((d - 0.2).abs() < 1e-14 && (n[2] - 1.0).abs() < 1e-14);
        let Feature { d, n, corner_planes, .. } = w.nearest(&Vector([1.1, 0.5, 1.1])).unwrap();
        assert_eq!(corner_planes, 2, "an edge of two perpendicular faces");
        assert!((d - 0.02f64.sqrt()).abs() < 1e-14 && (n[0] - n[2]).abs() < 1e-14 && n[1].abs() < 1e-14);
        let Feature { d, corner_planes, corner, .. } = w.nearest(&Vector([1.1, 1.1, 1.1])).unwrap();
        assert_eq!(corner_planes, 3, "a corner of three");
        assert!(corner.iter().all(|(dk, _)| (dk - 0.1).abs() < 1e-14));
        assert!((d - 0.03f64.sqrt()).abs() < 1e-14);
        let Feature { d, n, .. } = w.nearest(&Vector([0.5, 0.5, 0.9])).unwrap();
        assert!((d + 0.1).abs() < 1e-14 && (n[2] - 1.0).abs() < 1e-14, "inside: {d} {:?}", n.0);
        assert!(FacetWall::new("bad", vec![Vector([0.0; 3]); 3], vec![[0, 1, 2]], 0.5).is_err());
    }
}
