"""Regions of space for [[geometry.shape]]: inside tests, signed distances,
exact volumes, and the lattice sites a region holds.

One code path for 2D and 3D wherever the geometry allows: a region is a
set of points in its own (local) coordinates, placed by a rigid transform
(`Placed`: a rotation about a pivot, then a translation). A region answers

* `inside(p)`: is each point inside or on the surface (a site on the
  surface counts as inside, up to `ON_SURFACE` l0: a disk whose centre is a
  lattice site keeps the sites on its circle, as the Gauss circle count);
* `signed_distance(p)`: distance to the surface, negative inside (the
  depth of a wall particle, the gap around a shape);
* `volume()`: the exact area (2D) or volume (3D), None where it has no
  closed form (a cylinder or a mesh cut by a level);
* `bounds()`: a box (lo, hi) that holds it.

Primitives: `HalfSpace` (the solid behind a plane: a sloped bed),
`Box`, `Ball` (disk in 2D, sphere in 3D), `Cylinder` (3D),
`Polygon` (2D), `Mesh` (3D, a closed triangle mesh through trimesh: its
signed distance, and so its inside test, is trimesh's
`trimesh.proximity.signed_distance`), and `Below`, a region cut at a level
along the last (vertical) axis.

`lattice_sites` lays the case's lattice (the tank's: sites at
tank.min + (i + 1/2) l0, or its hexagonal rows in 2D) over a region's
bounds and keeps the sites inside, so every shape sits on one lattice and
two touching shapes neither overlap nor leave a gap.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["ON_SURFACE", "Region", "Box", "Ball", "Cylinder", "Polygon", "Mesh", "Below",
           "HalfSpace", "Placed", "surface_of", "SurfaceWall", "SurfacePlane", "rotation_matrix", "polygon_problem", "lattice_sites", "cell_volume",
           "load_mesh", "MeshError", "MESH_INSTALL"]

#: A site this close to the surface (in units of l0) counts as inside.
ON_SURFACE = 1e-9
#: How to get the optional mesh support.
MESH_INSTALL = "pip install 'demps[mesh]'"


class Region(abc.ABC):
    """A closed region of space (see the module docstring); each kind of
    shape gives its signed distance, volume and bounds."""

    dim: int

    def inside(self, p: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(N,) bool: the points within `tol` of the region (tol >= 0)."""
        return self.signed_distance(p) <= tol

    @abc.abstractmethod
    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """(N,) signed distance of the points to the surface (< 0 inside)."""

    @abc.abstractmethod
    def volume(self) -> float | None:
        """The exact volume (area in 2D); None where there is no closed form."""

    @abc.abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) corners of a box holding the region."""

    def cut_volume(self, level: float) -> float | None:
        """Exact volume of the part below `level` on the last axis (None:
        no closed form here)."""
        lo, hi = self.bounds()
        if level >= hi[-1]:
            return self.volume()
        if level <= lo[-1]:
            return 0.0
        return None


def _box_distance(q: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Signed distance of points q (relative to a box centre) from the box
    of half-sizes `half`: |max(d, 0)| outside, max(d) inside, d = |q| - half."""
    d = np.abs(q) - half
    return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)


@dataclass(frozen=True)
class Box(Region):
    center: tuple[float, ...]
    size: tuple[float, ...]

    @property
    def dim(self) -> int:
        return len(self.center)

    def signed_distance(self, p):
        return _box_distance(np.asarray(p) - np.asarray(self.center), 0.5 * np.asarray(self.size))

    def volume(self):
        return float(np.prod(self.size))

    def bounds(self):
        c, h = np.asarray(self.center), 0.5 * np.asarray(self.size)
        return c - h, c + h

    def cut_volume(self, level):
        lo, hi = self.bounds()
        return float(np.prod(hi[:-1] - lo[:-1]) * np.clip(level - lo[-1], 0.0, hi[-1] - lo[-1]))


@dataclass(frozen=True)
class Ball(Region):
    """A disk (2D) or sphere (3D)."""

    center: tuple[float, ...]
    diameter: float

    @property
    def dim(self) -> int:
        return len(self.center)

    def signed_distance(self, p):
        return np.linalg.norm(np.asarray(p) - np.asarray(self.center), axis=1) - 0.5 * self.diameter

    def volume(self):
        r = 0.5 * self.diameter
        return math.pi * r * r if self.dim == 2 else 4.0 / 3.0 * math.pi * r ** 3

    def bounds(self):
        c = np.asarray(self.center)
        return c - 0.5 * self.diameter, c + 0.5 * self.diameter

    def cut_volume(self, level):
        """The circular segment (2D) or spherical cap (3D) below the level."""
        r = 0.5 * self.diameter
        h = float(np.clip(level - (self.center[-1] - r), 0.0, 2 * r))  # height of the part
        if self.dim == 2:
            return r * r * math.acos((r - h) / r) - (r - h) * math.sqrt(max(2 * r * h - h * h, 0.0))
        return math.pi * h * h * (3 * r - h) / 3.0


@dataclass(frozen=True)
class Cylinder(Region):
    """A 3D circular cylinder: `center`, `diameter`, `length` along the unit `axis`."""

    center: tuple[float, float, float]
    diameter: float
    length: float
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    dim = 3

    def signed_distance(self, p):
        a = np.asarray(self.axis) / np.linalg.norm(self.axis)
        q = np.asarray(p) - np.asarray(self.center)
        along = q @ a
        radial = np.linalg.norm(q - along[:, None] * a, axis=1)
        d = np.stack([radial - 0.5 * self.diameter, np.abs(along) - 0.5 * self.length], axis=1)
        return np.linalg.norm(np.maximum(d, 0.0), axis=1) + np.minimum(d.max(axis=1), 0.0)

    def volume(self):
        return math.pi * (0.5 * self.diameter) ** 2 * self.length

    def bounds(self):
        a = np.asarray(self.axis) / np.linalg.norm(self.axis)
        r = 0.5 * self.diameter
        # half-extent per axis of a disk of radius r normal to a: r sqrt(1 - a_k^2)
        half = 0.5 * self.length * np.abs(a) + r * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))
        c = np.asarray(self.center)
        return c - half, c + half


def polygon_problem(vertices: np.ndarray) -> str | None:
    """Why `vertices` (M, 2) is not a simple polygon, or None: fewer than
    three vertices, zero area, or two edges that cross (O(M^2) pairs)."""
    v = np.asarray(vertices, dtype=np.float64)
    m = len(v)
    if m < 3:
        return f"has {m} vertices; a polygon needs at least 3"
    a, b = v, np.roll(v, -1, axis=0)
    for i in range(m):
        for j in range(i + 1, m):
            if j == i + 1 or (i == 0 and j == m - 1):
                continue  # neighbouring edges share a vertex
            if _segments_cross(a[i], b[i], a[j], b[j]):
                return (f"crosses itself: edge {i} ({_pt(a[i])} to {_pt(b[i])}) meets edge {j} "
                        f"({_pt(a[j])} to {_pt(b[j])})")
    if abs(_shoelace(v)) <= 1e-12 * float(np.ptp(v, axis=0).max()) ** 2:
        return "encloses no area (its vertices lie on one line)"
    return None


def _pt(x) -> str:
    return "[" + ", ".join(f"{c:.6g}" for c in x) + "]"


def _cross2(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_cross(p1, p2, q1, q2) -> bool:
    """The closed segments p1p2 and q1q2 share a point."""
    d1, d2 = _cross2(q1, q2, p1), _cross2(q1, q2, p2)
    d3, d4 = _cross2(p1, p2, q1), _cross2(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True

    def on(a, b, c):  # c on segment ab, given collinear
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and \
            min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
    return any(d == 0 and on(a, b, c) for d, a, b, c in
               ((d1, q1, q2, p1), (d2, q1, q2, p2), (d3, p1, p2, q1), (d4, p1, p2, q2)))


def _shoelace(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True)
class Polygon(Region):
    """A simple 2D polygon (vertices in either order; `polygon_problem` first)."""

    vertices: tuple[tuple[float, float], ...]

    dim = 2

    def signed_distance(self, p):
        p = np.asarray(p, dtype=np.float64)
        # points x edges arrays: in chunks, so a large fill stays in memory
        step = max(1, 2_000_000 // len(self.vertices))
        return np.concatenate([self._signed_distance(p[i:i + step])
                               for i in range(0, len(p), step)] or [np.zeros(0)])

    def _signed_distance(self, p):
        a = np.asarray(self.vertices, dtype=np.float64)
        b = np.roll(a, -1, axis=0)
        e = b - a
        # distance to each edge (points x edges), then the even-odd rule for the sign
        w = p[:, None, :] - a[None, :, :]
        t = np.clip((w * e).sum(axis=2) / (e * e).sum(axis=1), 0.0, 1.0)
        dist = np.linalg.norm(w - t[:, :, None] * e[None], axis=2).min(axis=1)
        py = p[:, 1:2]
        crosses = ((a[:, 1] > py) != (b[:, 1] > py))
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[:, 0] + (py - a[:, 1]) * e[:, 0] / e[:, 1]
        odd = (crosses & (p[:, 0:1] < xc)).sum(axis=1) % 2 == 1
        return np.where(odd, -dist, dist)

    def volume(self):
        return abs(_shoelace(np.asarray(self.vertices)))

    def centroid(self) -> np.ndarray:
        v = np.asarray(self.vertices, dtype=np.float64)
        w = np.roll(v, -1, axis=0)
        c = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        area = 0.5 * c.sum()
        return ((v + w) * c[:, None]).sum(axis=0) / (6.0 * area)

    def bounds(self):
        v = np.asarray(self.vertices)
        return v.min(axis=0), v.max(axis=0)

    def below(self, level) -> np.ndarray:
        """The vertices of the polygon clipped to y <= level
        (Sutherland-Hodgman, one edge; a convex polygon stays one piece)."""
        v = np.asarray(self.vertices, dtype=np.float64)
        out = []
        for k in range(len(v)):
            p, q = v[k], v[(k + 1) % len(v)]
            pin, qin = p[1] <= level, q[1] <= level
            if pin:
                out.append(p)
            if pin != qin:
                s = (level - p[1]) / (q[1] - p[1])
                out.append(p + s * (q - p))
        return np.asarray(out).reshape(-1, 2)

    def cut_volume(self, level):
        """The area of the polygon at or below y = level."""
        out = self.below(level)
        return abs(_shoelace(out)) if len(out) >= 3 else 0.0


class MeshError(ValueError):
    """A mesh file that cannot be used; the message says why."""


def load_mesh(path: str, scale: float = 1.0):
    """A closed triangle mesh from an STL or OBJ file, through trimesh.

    ImportError (with the install command) when trimesh is missing,
    MeshError when the file holds no single closed surface."""
    try:
        import trimesh
    except ImportError:
        raise ImportError(f"reading a mesh needs the trimesh package: {MESH_INSTALL}") from None
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as e:  # trimesh raises many types for a bad file
        raise MeshError(f"trimesh cannot read it ({type(e).__name__}: {e})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError("holds no triangles")
    if scale != 1.0:
        mesh.apply_scale(scale)
    if not mesh.is_watertight:
        edges = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
        raise MeshError(f"is not a closed (watertight) surface: {len(edges)} edges belong to "
                        f"one triangle only, so inside and outside are not defined")
    if mesh.volume < 0:
        mesh.invert()  # faces wound inwards: turn them out
    return mesh


@dataclass(frozen=True, eq=False)
class Mesh(Region):
    """A closed triangle mesh (trimesh.Trimesh), 3D."""

    mesh: object

    dim = 3

    def inside(self, p, tol=0.0):
        # trimesh's signed distance, whose sign is the closest face's normal
        # (ray casting where that is ambiguous): measured 5x faster than
        # Trimesh.contains (ray casting only) without embree
        p = np.asarray(p, dtype=np.float64)
        out = np.zeros(len(p), dtype=bool)
        lo, hi = self.bounds()
        box = np.flatnonzero(np.all((p >= lo - tol) & (p <= hi + tol), axis=1))
        if len(box):
            out[box] = self.signed_distance(p[box]) <= tol
        return out

    def signed_distance(self, p):
        import trimesh.proximity  # optional: demps[mesh]
        p = np.asarray(p, dtype=np.float64)
        if len(p) == 0:
            return np.zeros(0)
        return -trimesh.proximity.signed_distance(self.mesh, p)  # trimesh: > 0 inside

    def volume(self):
        return float(self.mesh.volume)

    def centroid(self) -> np.ndarray:
        return np.asarray(self.mesh.center_mass, dtype=np.float64)

    def bounds(self):
        b = np.asarray(self.mesh.bounds, dtype=np.float64)
        return b[0], b[1]


@dataclass(frozen=True, eq=False)
class Below(Region):
    """The part of `region` at or below `level` on the last axis."""

    region: Region
    level: float

    @property
    def dim(self) -> int:
        return self.region.dim

    def inside(self, p, tol=0.0):
        p = np.asarray(p)
        return (p[:, -1] <= self.level + tol) & self.region.inside(p, tol)

    def signed_distance(self, p):
        # exact inside and off the cut's rim; an upper bound of the distance beyond the rim
        return np.maximum(self.region.signed_distance(p), np.asarray(p)[:, -1] - self.level)

    def volume(self):
        return self.region.cut_volume(self.level)

    def bounds(self):
        lo, hi = self.region.bounds()
        hi = hi.copy()
        hi[-1] = min(hi[-1], self.level)
        return lo, hi


def rotation_matrix(angle_deg: float, axis: Sequence[float] | None) -> np.ndarray:
    """2D: the rotation by `angle_deg` counter-clockwise (axis None); 3D:
    about the unit `axis` by the right-hand rule (Rodrigues' formula)."""
    t = math.radians(angle_deg)
    c, s = math.cos(t), math.sin(t)
    if axis is None:
        return np.array([[c, -s], [s, c]])
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


@dataclass(frozen=True, eq=False)
class Placed(Region):
    """`region` rotated by `rotation` (a matrix) about `pivot`, then moved by
    `translate`: x = pivot + R (x_local - pivot) + translate."""

    region: Region
    rotation: np.ndarray
    pivot: np.ndarray
    translate: np.ndarray

    @property
    def dim(self) -> int:
        return self.region.dim

    def _local(self, p):
        # R^T (x - pivot - translate) + pivot, row-wise
        return (np.asarray(p) - self.pivot - self.translate) @ self.rotation + self.pivot

    def inside(self, p, tol=0.0):
        return self.region.inside(self._local(p), tol)

    def signed_distance(self, p):
        return self.region.signed_distance(self._local(p))

    def volume(self):
        return self.region.volume()

    def bounds(self):
        lo, hi = self.region.bounds()
        corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(len(lo), -1).T
        world = (corners - self.pivot) @ self.rotation.T + self.pivot + self.translate
        return world.min(axis=0), world.max(axis=0)

    def cut_volume(self, level):
        if np.allclose(self.rotation, np.eye(self.dim)):
            return self.region.cut_volume(level - self.translate[-1])
        if isinstance(self.region, Ball):
            return self.region.cut_volume(level - self.translate[-1])  # any rotation
        return super().cut_volume(level)


@dataclass(frozen=True, eq=False)
class HalfSpace(Region):
    """The solid behind a plane: the points x with (x - point).normal <= 0,
    `normal` a unit vector out of the solid (into the fluid). Unbounded:
    `box` (lo, hi), the tank interior, stands for its bounds."""

    point: tuple[float, ...]
    normal: tuple[float, ...]
    box: tuple[tuple[float, ...], tuple[float, ...]]

    @property
    def dim(self) -> int:
        return len(self.point)

    def signed_distance(self, p):
        return (np.asarray(p, dtype=np.float64) - np.asarray(self.point)) @ np.asarray(self.normal)

    def volume(self):
        return None

    def bounds(self):
        return np.asarray(self.box[0], dtype=np.float64), np.asarray(self.box[1], dtype=np.float64)


@dataclass(frozen=True)
class SurfacePlane:
    """A wall plane for the core: a point on it, the unit normal into the fluid."""

    point: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class SurfaceWall:
    """A closed wall surface for the core: vertices (V, dim) and facets
    (F, dim) of vertex indices, each wound so that its normal points out of
    the solid: a 2D edge a -> b of a counter-clockwise polygon, a 3D
    triangle counter-clockwise seen from outside."""

    vertices: np.ndarray
    facets: np.ndarray


#: A disk as a surface wall is a regular polygon whose edges' midpoints lie
#: at most this far (in l0) inside the circle.
DISK_SAGITTA = 1e-3


def surface_of(region: Region, l0: float) -> SurfacePlane | SurfaceWall:
    """The surface of a wall region as the core takes it (docs/physics.md
    §18.9): a plane for a half-space, oriented facets for a box, polygon,
    disk (a regular polygon whose sagitta is DISK_SAGITTA l0) or mesh, moved
    by its transform. ValueError for a region without one here (a sphere,
    a cylinder, a cut at a level: give them as a mesh)."""
    if isinstance(region, Placed):
        inner = surface_of(region.region, l0)
        R, piv, t = region.rotation, region.pivot, region.translate
        move = lambda x: (np.asarray(x) - piv) @ R.T + piv + t  # noqa: E731
        if isinstance(inner, SurfacePlane):
            return SurfacePlane(move(inner.point[None])[0], inner.normal @ R.T)
        return SurfaceWall(move(inner.vertices), inner.facets)  # a rotation keeps the winding
    if isinstance(region, HalfSpace):
        return SurfacePlane(np.asarray(region.point, dtype=np.float64),
                            np.asarray(region.normal, dtype=np.float64))
    if isinstance(region, Polygon):
        return _ring(np.asarray(region.vertices, dtype=np.float64))
    if isinstance(region, Ball) and region.dim == 2:
        r = 0.5 * region.diameter
        m = max(8, math.ceil(math.pi / math.acos(max(-1.0, 1.0 - DISK_SAGITTA * l0 / r))))
        a = 2 * math.pi * np.arange(m) / m
        return _ring(np.asarray(region.center) + r * np.stack([np.cos(a), np.sin(a)], axis=1))
    if isinstance(region, Box):
        lo, hi = region.bounds()
        if region.dim == 2:
            return _ring(np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]))
        import trimesh.creation  # optional: demps[mesh]
        box = trimesh.creation.box(extents=hi - lo)
        box.apply_translation(0.5 * (lo + hi))
        return SurfaceWall(np.asarray(box.vertices, dtype=np.float64),
                           np.asarray(box.faces, dtype=np.int64))
    if isinstance(region, Mesh):
        return SurfaceWall(np.asarray(region.mesh.vertices, dtype=np.float64),
                           np.asarray(region.mesh.faces, dtype=np.int64))
    raise ValueError(f"a {type(region).__name__.lower()} has no surface wall here; "
                     f"give it as type = \"mesh\"")


def _ring(v: np.ndarray) -> SurfaceWall:
    """A polygon's edges, counter-clockwise (outward normals (e_y, -e_x))."""
    if _shoelace(v) < 0:
        v = v[::-1]
    m = len(v)
    return SurfaceWall(np.ascontiguousarray(v), np.stack([np.arange(m), (np.arange(m) + 1) % m],
                                                         axis=1).astype(np.int64))


def cell_volume(packing: str, l0: float, dim: int) -> float:
    """The space one lattice site stands for: l0^dim on the square lattice,
    sqrt(3)/2 l0^2 in hexagonal packing."""
    return l0 ** dim if packing == "square" else math.sqrt(3.0) / 2.0 * l0 * l0


def lattice_candidates(region: Region, origin: Sequence[float], l0: float, packing: str,
                       margin: float) -> np.ndarray:
    """The sites of the case lattice (anchored at `origin`, the tank's lower
    corner) in the region's bounds grown by `margin`, in lattice order (the
    first axis varying slowest, as `geometry.block_positions`)."""
    lo, hi = region.bounds()
    lo, hi = lo - margin, hi + margin
    o = np.asarray(origin, dtype=np.float64)
    if packing == "square":
        ranges = [np.arange(math.floor((a - b) / l0 - 0.5), math.ceil((c - b) / l0 - 0.5) + 1)
                  for a, b, c in zip(lo, o, hi)]
        grids = np.meshgrid(*ranges, indexing="ij")
        return o + (np.stack([g.ravel() for g in grids], axis=1) + 0.5) * l0
    # hexagonal rows (2D): y = o + l0/2 + j dy, odd rows shifted by l0/2
    dy = l0 * math.sqrt(3.0) / 2.0
    rows = np.arange(math.floor((lo[1] - o[1] - 0.5 * l0) / dy),
                     math.ceil((hi[1] - o[1] - 0.5 * l0) / dy) + 1)
    cols = np.arange(math.floor((lo[0] - o[0]) / l0) - 1, math.ceil((hi[0] - o[0]) / l0) + 1)
    j, i = np.meshgrid(rows, cols, indexing="ij")
    x = o[0] + 0.5 * l0 + 0.5 * l0 * (j % 2) + i * l0
    y = o[1] + 0.5 * l0 + j * dy
    return np.stack([x.ravel(), y.ravel()], axis=1)


def matched_offset(phi: np.ndarray, cell: float, volume: float | None, l0: float) -> float:
    """The offset delta of the surface, |delta| <= l0/2, for which the sites
    with phi <= delta stand for the volume best: N(delta) cell closest to
    `volume` (phi: the sites' signed distances; the smallest |delta| among
    equals). Each candidate lies half-way between two distances more than
    ON_SURFACE l0 apart, so the sites of one lattice orbit (equal distances
    up to round-off) stay together and round-off decides nothing.
    ON_SURFACE l0 (the plain inside test) without a volume."""
    tol = ON_SURFACE * l0
    if volume is None or not len(phi):
        return tol
    band = np.sort(phi[np.abs(phi) <= 0.5 * l0 + tol])
    inside = int(np.count_nonzero(phi < -0.5 * l0 - tol))
    # thresholds: the plain test, and half-way across every gap between groups
    gaps = np.flatnonzero(np.diff(band) > tol)
    cuts = np.concatenate([[tol], 0.5 * (band[gaps] + band[gaps + 1])])
    cuts = cuts[np.abs(cuts) <= 0.5 * l0]
    counts = inside + np.searchsorted(band, cuts, side="right")
    err = np.abs(counts * cell - volume)
    best = np.flatnonzero(err <= err.min() + 1e-12 * volume)
    return float(cuts[best[np.argmin(np.abs(cuts[best]))]])


def lattice_sites(region: Region, origin: Sequence[float], l0: float, packing: str,
                  match_volume: bool = False) -> tuple[np.ndarray, float]:
    """(sites, delta): the sites of the case lattice inside `region` or on
    its surface, and the offset delta of the surface used. match_volume:
    the surface is moved by at most l0/2 so that the sites' cells hold the
    region's exact volume as nearly as the lattice can (`matched_offset`);
    else delta = 0 (within ON_SURFACE l0)."""
    margin = 0.5 * l0 if match_volume else 0.0
    p = lattice_candidates(region, origin, l0, packing, margin)
    if not match_volume:
        tol = ON_SURFACE * l0
        return p[region.inside(p, tol)], tol
    phi = region.signed_distance(p)
    delta = matched_offset(phi, cell_volume(packing, l0, len(origin)), region.volume(), l0)
    return p[phi <= delta], delta
