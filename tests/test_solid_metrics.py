"""Solid-phase metrics of the mud drop: the paper's 37-grain hexagonal lump is
one cluster, cutting its bonds splits it, a film is one grain thick, and the
lengths come out exact on hand-built layouts (2D and 3D)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

from demps.geometry import (KIND_FLUID, KIND_SOLID, KIND_WALL,  # noqa: E402
                            block_positions, hexagon_positions)
from demps.solid_metrics import (SOLID_METRICS_COLUMNS, WATER_COLUMNS, clusters,  # noqa: E402
                                 solid_metrics, touching_pairs, water_disturbance)

D = 0.01            # grain diameter, m
SPACING = 1.07 * D  # the lump's centre spacing (slightly apart, as in a frame)


def brute_pairs(points, cutoff):
    dist = np.linalg.norm(points[:, None] - points[None], axis=2)
    i, j = np.nonzero(np.triu(dist < cutoff, 1))
    return np.stack([i, j], axis=1)


def lump(center=(0.2, 0.1)):
    return hexagon_positions(center, 4, SPACING)


def scene(solids, water=None, walls=None):
    """positions, kind, ids: water first, then solids, then walls; ids are
    not the indices (shuffled), as after a core that reorders particles."""
    parts = [(water, KIND_FLUID), (solids, KIND_SOLID), (walls, KIND_WALL)]
    dim = solids.shape[1] if solids is not None else 2
    pos = np.concatenate([p for p, _ in parts if p is not None] or [np.empty((0, dim))])
    kind = np.concatenate([np.full(len(p), k, dtype=np.uint8) for p, k in parts
                           if p is not None] or [np.empty(0, np.uint8)])
    ids = np.random.default_rng(3).permutation(len(pos)) * 7 + 5
    return pos, kind, ids


def solid_ids(kind, ids):
    return ids[kind == KIND_SOLID]


def test_columns_and_types():
    pos, kind, ids = scene(lump())
    row = solid_metrics(0.5, pos, kind, D, water_level=0.0, broken_bonds=3)
    assert tuple(row) == SOLID_METRICS_COLUMNS
    assert isinstance(row["clusters_touching"], int)
    assert isinstance(row["broken_bonds"], int) and row["broken_bonds"] == 3
    assert math.isnan(row["clusters_bonded"])  # no bonds given: a framework without them
    for c in ("time", "width", "thickness", "depth_below_surface", "splash_height"):
        assert isinstance(row[c], float)


def test_hexagonal_lump_is_one_cluster_and_about_seven_grains_thick():
    p = lump()
    assert len(p) == 37
    near = brute_pairs(p, 1.2 * SPACING)
    assert len(near) == 90  # the paper's 90 bonds
    walls = np.array([[0.0, 0.0], [0.01, 0.0]])
    pos, kind, ids = scene(p, water=np.array([[0.5, 0.05]]), walls=walls)
    sid = solid_ids(kind, ids)
    wall_id = ids[kind == KIND_WALL][0]
    bonds = np.concatenate([sid[near], [[sid[0], wall_id]]])  # a bond to a wall is ignored
    row = solid_metrics(0.0, pos, kind, D, water_level=0.05, bonds=bonds, ids=ids)
    assert row["clusters_touching"] == 1
    assert row["clusters_bonded"] == 1
    # centre columns span 6 rows of sqrt(3)/2 spacing: 6.56 d with the grain
    assert 6.0 * D < row["thickness"] < 7.5 * D
    assert row["width"] == pytest.approx(6 * SPACING + D)


def test_cutting_the_bonds_splits_the_bonded_lump_but_not_the_touching_one():
    p = lump()
    pos, kind, ids = scene(p)
    sid = solid_ids(kind, ids)
    near = brute_pairs(p, 1.2 * SPACING)
    cut = 0.2 + 0.25 * SPACING  # between two columns of grains
    left = p[:, 0] < cut
    across = left[near[:, 0]] != left[near[:, 1]]
    assert across.any()
    row = solid_metrics(0.0, pos, kind, D, 0.0, bonds=sid[near[~across]], ids=ids)
    assert row["clusters_bonded"] == 2
    assert row["clusters_touching"] == 1  # the halves still touch


def test_isolated_solid_is_its_own_bonded_cluster():
    p = lump()
    pos, kind, ids = scene(p)
    sid = solid_ids(kind, ids)
    near = brute_pairs(p, 1.2 * SPACING)
    keep = (near != 0).all(axis=1)  # free grain 0
    row = solid_metrics(0.0, pos, kind, D, 0.0, bonds=sid[near[keep]], ids=ids)
    assert row["clusters_bonded"] == 2
    row = solid_metrics(0.0, pos, kind, D, 0.0, bonds=np.empty((0, 2), int), ids=ids)
    assert row["clusters_bonded"] == 37


def test_lump_split_far_apart_gives_two_touching_clusters():
    p = lump().copy()
    p[p[:, 0] <= 0.2, 0] -= 0.1
    pos, kind, _ = scene(p)
    assert solid_metrics(0.0, pos, kind, D, 0.0)["clusters_touching"] == 2


def test_film_one_grain_thick():
    film = np.stack([0.1 + D * np.arange(12), np.full(12, 0.03)], axis=1)
    pos, kind, _ = scene(film)
    row = solid_metrics(1.0, pos, kind, D, water_level=0.07)
    assert row["thickness"] == pytest.approx(D)
    assert row["width"] == pytest.approx(12 * D)
    assert row["clusters_touching"] == 1
    assert row["depth_below_surface"] == pytest.approx(0.04)


def test_width_depth_splash_exact():
    solids = np.array([[0.10, 0.03], [0.13, 0.05], [0.12, 0.08]])
    water = np.array([[0.0, 0.01], [0.2, 0.09], [0.3, 0.06]])
    pos, kind, _ = scene(solids, water=water, walls=np.array([[0.0, 0.5]]))
    row = solid_metrics(0.25, pos, kind, D, water_level=0.07, broken_bonds=5)
    assert row["time"] == 0.25
    assert row["width"] == pytest.approx(0.04)
    assert row["depth_below_surface"] == pytest.approx(0.04)
    assert row["splash_height"] == pytest.approx(0.02)  # the wall at 0.5 is not water
    assert row["thickness"] == pytest.approx(D)          # one grain per column
    assert row["clusters_touching"] == 3
    assert row["broken_bonds"] == 5


def test_lump_above_the_water_has_negative_depth():
    pos, kind, _ = scene(lump((0.2, 0.3)), water=np.array([[0.1, 0.1]]))
    row = solid_metrics(0.0, pos, kind, D, water_level=0.1)
    assert row["depth_below_surface"] == pytest.approx(0.1 - (0.3 - 3 * SPACING * 3**0.5 / 2))
    assert row["depth_below_surface"] < 0
    assert row["splash_height"] == pytest.approx(0.0)


def test_cubic_block_3d():
    block = block_positions([0.1, 0.2, 0.2 - D / 2], [0.1 + 4 * D, 0.2 + 3 * D, 0.2 + 1.5 * D], D)
    assert len(block) == 4 * 3 * 2
    water = block_positions([0.0, 0.0, 0.0], [0.05, 0.05, 0.12], D)
    pos, kind, ids = scene(block, water=water)
    sid = solid_ids(kind, ids)
    near = brute_pairs(block, 1.05 * D)
    row = solid_metrics(0.0, pos, kind, D, water_level=0.1, bonds=sid[near], ids=ids)
    assert row["clusters_touching"] == 1 and row["clusters_bonded"] == 1
    assert row["width"] == pytest.approx(4 * D)      # x extent 3 d > y extent 2 d
    assert row["thickness"] == pytest.approx(2 * D)  # two layers in every column
    assert row["depth_below_surface"] == pytest.approx(0.1 - 0.2)
    assert row["splash_height"] == pytest.approx(0.115 - 0.1)
    left = block[:, 0] < 0.1 + 2 * D
    across = left[near[:, 0]] != left[near[:, 1]]
    row = solid_metrics(0.0, pos, kind, D, 0.1, bonds=sid[near[~across]], ids=ids)
    assert row["clusters_bonded"] == 2


@pytest.mark.parametrize("dim,n,cutoff", [(2, 400, 0.07), (3, 300, 0.2), (2, 50, 2.0),
                                          (3, 200, 0.001)])
def test_touching_pairs_equals_brute_force(dim, n, cutoff):
    pts = np.random.default_rng(dim * n).random((n, dim)) - 0.3
    got = touching_pairs(pts, cutoff)
    assert got.dtype.kind == "i"
    np.testing.assert_array_equal(got, brute_pairs(pts, cutoff))


def test_touching_pairs_degenerate():
    assert touching_pairs(np.empty((0, 2)), 1.0).shape == (0, 2)
    assert touching_pairs(np.zeros((1, 3)), 1.0).shape == (0, 2)
    np.testing.assert_array_equal(touching_pairs(np.zeros((3, 2)), 0.1),
                                  [[0, 1], [0, 2], [1, 2]])


def test_clusters_labels_in_order_of_first_appearance():
    np.testing.assert_array_equal(clusters(6, np.array([[4, 5], [3, 0]])), [0, 1, 2, 0, 3, 3])
    assert clusters(0, np.empty((0, 2), int)).shape == (0,)
    # a long chain given back to front still collapses to one component
    chain = np.stack([np.arange(999, 0, -1), np.arange(998, -1, -1)], axis=1)
    assert set(clusters(1000, chain)) == {0}


def test_clusters_matches_label_propagation_on_random_graph():
    rng = np.random.default_rng(1)
    n = 300
    pairs = rng.integers(0, n, size=(250, 2))
    labels = clusters(n, pairs)
    ref = np.arange(n)
    while True:  # slow reference: spread the minimum over edges until stable
        new = ref.copy()
        np.minimum.at(new, pairs[:, 0], ref[pairs[:, 1]])
        np.minimum.at(new, pairs[:, 1], ref[pairs[:, 0]])
        if np.array_equal(new, ref):
            break
        ref = new
    assert np.array_equal(labels[:, None] == labels[None], ref[:, None] == ref[None])
    first = [labels[i] for i in range(n) if labels[i] not in labels[:i]]
    assert first == list(range(labels.max() + 1))


def test_no_solids_gives_nan_without_error():
    water = np.array([[0.0, 0.02], [0.1, 0.05]])
    pos, kind, ids = scene(None, water=water)
    row = solid_metrics(0.1, pos, kind, D, water_level=0.04, bonds=np.empty((0, 2), int),
                        ids=ids)
    for c in ("clusters_bonded", "clusters_touching", "width", "thickness",
              "depth_below_surface"):
        assert math.isnan(row[c])
    assert row["splash_height"] == pytest.approx(0.01)
    row = solid_metrics(0.0, np.empty((0, 2)), np.empty(0, np.uint8), D, 0.0)
    solid_cols = SOLID_METRICS_COLUMNS[1:SOLID_METRICS_COLUMNS.index("broken_bonds")]
    assert all(math.isnan(row[c]) for c in solid_cols)
    assert row["water_raised"] == 0 and math.isnan(row["splash_connected"])


# -- the disturbance of the water --

L0 = 0.01
RHO = 1000.0
G = 9.81
M = RHO * L0**2     # a 2D water particle's mass per unit depth, kg/m


def still_water(dim=2, n=10, rows=4):
    """A lattice of water at spacing L0 filling [0, n L0] x ... x [0, rows L0]:
    centres at half spacings, the still level at rows L0."""
    top = [n * L0] * (dim - 1) + [rows * L0]
    return block_positions([0.0] * dim, top, L0), rows * L0


@pytest.mark.parametrize("dim", [2, 3])
def test_still_water_is_undisturbed(dim):
    w, level = still_water(dim, n=6 if dim == 3 else 10)
    pos, kind, _ = scene(lump((0.05, 0.2)) if dim == 2 else None, water=w)  # solids play no part
    row = solid_metrics(0.0, pos, kind, D, level, l0=L0, velocities=np.zeros_like(pos),
                        mass=np.full(len(pos), RHO * L0**dim), gravity=G)
    assert row["water_raised"] == 0
    assert row["water_raised_volume"] == 0.0
    assert row["raised_potential_energy"] == 0.0
    assert row["water_kinetic_energy"] == 0.0
    # the top row's centres are half a spacing under the level, all one body
    assert row["splash_connected"] == pytest.approx(-L0 / 2)
    assert row["splash_height"] == pytest.approx(-L0 / 2)


def test_raised_water_counted_with_its_volume_energy_and_connected_splash():
    w, level = still_water()
    jet = np.array([[0.005, level + 0.005], [0.006, level + 0.016], [0.005, level + 0.029]])
    drop = np.array([[0.05, level + 0.20]])     # far above: a lone droplet
    sheet = np.array([[0.08, level + 0.10], [0.09, level + 0.10]])  # two, detached
    water = np.concatenate([w, jet, drop, sheet])
    u = np.zeros_like(water)
    u[len(w)] = [1.0, 2.0]        # |u|^2 = 5
    u[-1] = [0.0, -3.0]           # |u|^2 = 9
    u[0] = [0.5, 0.0]             # a still-water particle moving: 0.25
    pos, kind, ids = scene(lump((0.3, 0.2)), water=water)
    vel = np.zeros_like(pos)
    vel[: len(water)] = u         # scene puts the water first
    mass = np.where(kind == KIND_FLUID, M, 2.65 * M)
    row = solid_metrics(0.1, pos, kind, D, level, l0=L0, velocities=vel, mass=mass,
                        gravity=G)
    assert row["water_raised"] == 6
    assert row["water_raised_volume"] == pytest.approx(6 * L0**2)
    heights = 0.005 + 0.016 + 0.029 + 0.20 + 0.10 + 0.10
    assert row["raised_potential_energy"] == pytest.approx(M * G * heights)
    assert row["water_kinetic_energy"] == pytest.approx(0.5 * M * (5 + 9 + 0.25))
    # the jet hangs on the body (gaps of 1.1 and 1.3 l0 < 1.5 l0); droplet and sheet not
    assert row["splash_connected"] == pytest.approx(0.029)
    assert row["splash_height"] == pytest.approx(0.20)


def test_connected_means_closer_than_one_and_a_half_spacings():
    w, level = still_water()
    top = w[:, -1].max()
    near = np.array([[0.005, top + 1.45 * L0]])
    far = np.array([[0.005, top + 1.55 * L0]])
    assert water_disturbance(np.concatenate([w, near]), level, L0)["splash_connected"] == \
        pytest.approx(top + 1.45 * L0 - level)
    assert water_disturbance(np.concatenate([w, far]), level, L0)["splash_connected"] == \
        pytest.approx(top - level)


def test_one_mass_for_all_and_3d_volume():
    w, level = still_water(3, n=4, rows=2)
    lifted = w.copy()
    lifted[:, -1] += 0.05            # the whole body lifted 5 cm: every particle raised
    m3 = RHO * L0**3
    u = np.tile([0.0, 0.0, 2.0], (len(w), 1))
    row = water_disturbance(lifted, level, L0, velocities=u, mass=m3, gravity=G)
    n = len(w)
    assert row["water_raised"] == n == 32
    assert row["water_raised_volume"] == pytest.approx(n * L0**3)
    assert row["raised_potential_energy"] == pytest.approx(m3 * G * np.sum(lifted[:, -1] - level))
    assert row["water_kinetic_energy"] == pytest.approx(0.5 * m3 * 4.0 * n)
    assert row["splash_connected"] == pytest.approx(lifted[:, -1].max() - level)


def test_energies_need_the_masses():
    w, level = still_water()
    row = water_disturbance(w, level, L0)
    assert math.isnan(row["raised_potential_energy"])
    assert math.isnan(row["water_kinetic_energy"])
    assert row["water_raised"] == 0 and tuple(row) == WATER_COLUMNS
