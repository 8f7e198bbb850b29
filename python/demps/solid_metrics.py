"""Metrics of the solid phase of one snapshot (the mud-drop experiment).

Gotoh et al. (2003) drop a cohesive mud lump (37 grains) into still water
and describe how it spreads and breaks up; these numbers put that into a
time series that can be compared across frameworks (two-fluid, dem-mps,
rigid body) from the frames alone.

Conventions:

* positions are (N, dim), dim 2 or 3; the vertical axis is the last one, the
  others are horizontal. Solids are the particles of kind KIND_SOLID, water
  those of kind KIND_FLUID; walls, dummies and lost spray play no part.
* Lengths are in metres; ``diameter`` is the grain diameter d (l0).
* clusters_bonded: connected components of the solids joined by intact
  cohesive bonds (a solid with no bond is a cluster of its own); NaN when
  the framework has no bonds. clusters_touching: components of the solids
  joined when their centres are closer than 1.1 d (a lump that broke apart
  but whose pieces still touch counts as one).
* width: horizontal extent of the solids + d (3D: the larger of the x and y
  extents). thickness: median over the occupied columns (d wide, aligned to
  the leftmost solid) of the vertical extent + d, so a film one grain thick
  is d whatever its length, and the median ignores a few stray grains.
* depth_below_surface: still-water level - lowest solid (> 0 once the lump
  has entered the water); splash_height: highest water particle - level.
* A snapshot without solids gives NaN for every solid metric rather than an
  error (a series then keeps its rows).

How much the solid disturbs the water (the paper: dem-mps most, rigid
least), measures that no single droplet decides (docs/physics.md §16.5,
"Disturbance of the water"); y is the last coordinate, y_s the still-water
level, m_i = rho_i l0^dim the water particles' masses, g = |g_y|:

* water_raised: count of water particles with y_i > y_s (centre above the
  still level; still water has none, its top row is at y_s - l0/2), and
  water_raised_volume = water_raised * l0^dim (m^2 per unit depth in 2D).
* raised_potential_energy = sum over those of m_i g (y_i - y_s): the work
  done lifting water above the still level (J; J/m in 2D).
* water_kinetic_energy = sum over all water of 1/2 m_i |u_i|^2.
* splash_connected: highest particle of the main water body - y_s, the main
  body being the largest cluster of water particles joined when their
  centres are closer than CONNECT_FACTOR * l0 = 1.5 l0 (the still water's
  lattice is one cluster, joined at l0); a droplet or a detached sheet does
  not count, a jet still joined does.

The energies are NaN when the masses (or velocities, or g) are not given.
"""

from __future__ import annotations

import itertools

import numpy as np

from .geometry import KIND_FLUID, KIND_SOLID

__all__ = ["SOLID_METRICS_COLUMNS", "WATER_COLUMNS", "TOUCH_FACTOR", "CONNECT_FACTOR",
           "clusters", "touching_pairs", "water_disturbance", "solid_metrics"]

#: how much the water is disturbed (module docstring); after the solid's
#: columns, so that readers of the older files find theirs where they were
WATER_COLUMNS = ("water_raised", "water_raised_volume", "raised_potential_energy",
                 "water_kinetic_energy", "splash_connected")
SOLID_METRICS_COLUMNS = ("time", "clusters_bonded", "clusters_touching", "width", "thickness",
                         "depth_below_surface", "splash_height", "broken_bonds") + WATER_COLUMNS
#: solids closer than TOUCH_FACTOR * d count as touching (a little slack over
#: contact, so a lump compressed or stretched by a few percent stays whole)
TOUCH_FACTOR = 1.1
#: water particles closer than CONNECT_FACTOR * l0 belong to one body: half
#: a spacing of slack over the lattice's l0 (a body squeezed or stretched
#: by a few tens of percent stays one), below the 2 l0 of a missing row
CONNECT_FACTOR = 1.5


def clusters(n: int, pairs: np.ndarray) -> np.ndarray:
    """(n,) connected-component label 0..k-1 of each node, labels in order of
    first appearance; pairs: (m, 2) node indices joined by an edge.

    Union-find done array-wise: every round hooks each root to the smallest
    root among its edges' other ends, then pointer jumping flattens the
    trees. Parents only ever point to smaller indices, so there are no
    cycles and each root is its component's smallest node.
    """
    parent = np.arange(n, dtype=np.int64)
    e = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    a, b = e[:, 0], e[:, 1]
    while len(a):
        ra, rb = parent[a], parent[b]
        lo, hi = np.minimum(ra, rb), np.maximum(ra, rb)
        join = lo != hi
        if not join.any():
            break
        np.minimum.at(parent, hi[join], lo[join])
        parent = _flatten(parent)
        keep = parent[a] != parent[b]  # edges inside a finished tree are done
        a, b = a[keep], b[keep]
    # roots are component minima, so sorting them is first-appearance order
    return np.unique(parent, return_inverse=True)[1].reshape(n)


def _flatten(parent: np.ndarray) -> np.ndarray:
    """Point every node straight at its root (pointer jumping)."""
    while True:
        grand = parent[parent]
        if np.array_equal(grand, parent):
            return parent
        parent = grand


def touching_pairs(points: np.ndarray, cutoff: float) -> np.ndarray:
    """(m, 2) index pairs i < j with |x_i - x_j| < cutoff, sorted.

    Cell grid of side `cutoff`: each point is compared with the points of its
    own and the neighbouring cells only, so the cost grows with n (times the
    neighbours per cell), not n^2.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if n < 2 or not cutoff > 0:
        return np.empty((0, 2), dtype=np.int64)
    pts = pts.reshape(n, -1)
    cell = np.floor((pts - pts.min(axis=0)) / cutoff).astype(np.int64) + 1
    shape = cell.max(axis=0) + 2  # a margin of one empty cell on each side
    strides = np.cumprod(np.concatenate([[1], shape[:0:-1]]))[::-1]
    key = cell @ strides
    order = np.argsort(key, kind="stable")
    skey = key[order]
    ii, jj = [], []
    zero = (0,) * pts.shape[1]
    for off in itertools.product((-1, 0, 1), repeat=pts.shape[1]):
        if off < zero:  # half the stencil: the cell pair (c, c + off) is met once
            continue
        nkey = key + np.asarray(off, dtype=np.int64) @ strides
        start = np.searchsorted(skey, nkey, side="left")
        count = np.searchsorted(skey, nkey, side="right") - start
        i = np.repeat(np.arange(n), count)
        first = np.repeat(np.cumsum(count) - count, count)
        j = order[np.repeat(start, count) + np.arange(len(i)) - first]
        keep = i < j if off == zero else slice(None)
        ii.append(i[keep])
        jj.append(j[keep])
    i, j = np.concatenate(ii), np.concatenate(jj)
    i, j = np.minimum(i, j), np.maximum(i, j)
    close = np.sum((pts[i] - pts[j]) ** 2, axis=1) < cutoff * cutoff
    out = np.stack([i[close], j[close]], axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def _count(labels: np.ndarray) -> int:
    return int(labels.max()) + 1 if len(labels) else 0


def _bond_indices(bonds: np.ndarray, ids: np.ndarray, solid: np.ndarray) -> np.ndarray:
    """Bonds as (m, 2) indices into the solids; bonds to non-solids dropped."""
    sid = ids[solid]
    order = np.argsort(sid, kind="stable")
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    pos = np.clip(np.searchsorted(sid[order], b), 0, max(len(sid) - 1, 0))
    found = (sid[order][pos] == b).all(axis=1) if len(sid) else np.zeros(len(b), bool)
    return order[pos[found]]


def _thickness(solids: np.ndarray, d: float) -> float:
    """Median over d-wide columns of the solids' vertical extent + d."""
    horiz, z = solids[:, :-1], solids[:, -1]
    # tiny slack so a grain exactly on a bin edge (lattice layouts) stays put
    col = np.floor((horiz - horiz.min(axis=0)) / d + 1e-9).astype(np.int64)
    _, which = np.unique(col, axis=0, return_inverse=True)
    which = which.reshape(-1)
    k = which.max() + 1
    top = np.full(k, -np.inf)
    bottom = np.full(k, np.inf)
    np.maximum.at(top, which, z)
    np.minimum.at(bottom, which, z)
    return float(np.median(top - bottom) + d)


def water_disturbance(positions: np.ndarray, water_level: float, l0: float,
                      velocities: np.ndarray | None = None, mass=None,
                      gravity: float | None = None) -> dict:
    """The WATER_COLUMNS of the water particles `positions` (n, dim) (see
    the module docstring); mass: (n,) or one value for all, kg (kg/m in 2D);
    gravity: g = |g_y|, m/s^2."""
    w = np.asarray(positions, dtype=np.float64)
    w = w.reshape(len(w), -1) if len(w) else w.reshape(0, 1)
    y = w[:, -1] - water_level
    up = y > 0.0
    row = {"water_raised": int(up.sum()),
           "water_raised_volume": float(up.sum()) * l0 ** w.shape[1],
           "raised_potential_energy": float("nan"), "water_kinetic_energy": float("nan"),
           "splash_connected": float("nan")}
    if mass is not None:
        m = np.broadcast_to(np.asarray(mass, dtype=np.float64), y.shape)
        if gravity is not None:
            row["raised_potential_energy"] = float(np.sum(m[up] * gravity * y[up]))
        if velocities is not None:
            u = np.asarray(velocities, dtype=np.float64).reshape(w.shape)
            row["water_kinetic_energy"] = float(0.5 * np.sum(m * np.sum(u * u, axis=1)))
    if len(w):
        labels = clusters(len(w), touching_pairs(w, CONNECT_FACTOR * l0))
        main = np.argmax(np.bincount(labels))  # ties: the first-appearing body
        row["splash_connected"] = float(y[labels == main].max())
    return row


def solid_metrics(time: float, positions: np.ndarray, kind: np.ndarray, diameter: float,
                  water_level: float, bonds: np.ndarray | None = None,
                  broken_bonds: int = 0, ids: np.ndarray | None = None, *,
                  l0: float | None = None, velocities: np.ndarray | None = None,
                  mass=None, gravity: float | None = None) -> dict:
    """One row of SOLID_METRICS_COLUMNS for a snapshot (see module docstring).

    bonds: (m, 2) particle ids of the intact cohesive bonds (ids: (N,) id of
    each particle, default its index), None for a framework without bonds.
    l0: the particle spacing (default: diameter); velocities (N, dim),
    mass ((N,) or one value) and gravity (|g_y|) for the water's energies.
    """
    pos = np.asarray(positions, dtype=np.float64)
    kind = np.asarray(kind).reshape(-1)
    if pos.ndim != 2 or len(pos) != len(kind):
        raise ValueError(f"positions {pos.shape} do not match kind ({len(kind)},)")
    d = float(diameter)
    solid = kind == KIND_SOLID
    fluid = kind == KIND_FLUID
    water = pos[fluid, -1]
    row = {c: float("nan") for c in SOLID_METRICS_COLUMNS}
    row["time"] = float(time)
    row["broken_bonds"] = int(broken_bonds)
    row["splash_height"] = float(water.max() - water_level) if len(water) else float("nan")
    m = mass if mass is None or np.ndim(mass) == 0 else np.asarray(mass).reshape(-1)[fluid]
    u = None if velocities is None else np.asarray(velocities).reshape(pos.shape)[fluid]
    row.update(water_disturbance(pos[fluid], water_level, d if l0 is None else float(l0),
                                 velocities=u, mass=m, gravity=gravity))
    s = pos[solid]
    if not len(s):
        return row
    row["clusters_touching"] = _count(clusters(len(s), touching_pairs(s, TOUCH_FACTOR * d)))
    if bonds is not None:
        ids = np.arange(len(kind)) if ids is None else np.asarray(ids, dtype=np.int64)
        row["clusters_bonded"] = _count(clusters(len(s), _bond_indices(bonds, ids, solid)))
    row["width"] = float(np.ptp(s[:, :-1], axis=0).max() + d)
    row["thickness"] = _thickness(s, d)
    row["depth_below_surface"] = float(water_level - s[:, -1].min())
    return row
