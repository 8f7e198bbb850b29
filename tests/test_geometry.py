"""Particle layouts: exact counts and positions in 2D and 3D from one code path."""

import copy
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

from demps.case import Case, load_case  # noqa: E402
from demps.geometry import (KIND_DUMMY, KIND_FLUID, KIND_WALL, block_positions,  # noqa: E402
                            build_particles, tank_particles)


def boundary_count(n, layers, open_top):
    """Lattice sites within `layers` of the interior box (n per axis), minus the interior."""
    outer = 1
    for a, k in enumerate(n):
        outer *= k + (layers if (open_top and a == len(n) - 1) else 2 * layers)
    return outer - math.prod(n)


@pytest.mark.parametrize("lo, hi, l0, n", [
    ([0.0, 0.0], [0.2, 0.4], 0.008, (25, 50)),
    ([0.1, 0.3], [0.13, 0.35], 0.01, (3, 5)),
    ([0.0, 0.0, 0.0], [0.1, 0.1, 0.1], 0.01, (10, 10, 10)),
    ([-0.02, 0.01, 0.5], [0.02, 0.04, 0.52], 0.01, (4, 3, 2)),
])
def test_block_count_and_positions(lo, hi, l0, n):
    p = block_positions(lo, hi, l0)
    assert p.shape == (math.prod(n), len(lo))
    for a in range(len(lo)):
        coords = np.unique(np.round(p[:, a] / l0, 6))
        expected = np.round((lo[a] + (np.arange(n[a]) + 0.5) * l0) / l0, 6)
        np.testing.assert_allclose(coords, expected, atol=1e-9)
    idx = np.round((p - np.array(lo)) / l0 - 0.5).astype(np.int64)
    assert len(np.unique(idx, axis=0)) == len(p)


@pytest.mark.parametrize("n", [(5, 4), (3, 4, 2)])
@pytest.mark.parametrize("wall, dummy", [(1, 3), (2, 0), (3, 2)])
@pytest.mark.parametrize("open_top", [True, False])
def test_tank_counts(n, wall, dummy, open_top):
    l0 = 0.1
    lo = [0.0] * len(n)
    hi = [k * l0 for k in n]
    pos, kind = tank_particles(lo, hi, l0, wall, dummy, open_top)
    assert np.count_nonzero(kind == KIND_WALL) == boundary_count(n, wall, open_top)
    assert len(kind) == boundary_count(n, wall + dummy, open_top)
    assert np.count_nonzero(kind == KIND_DUMMY) == (boundary_count(n, wall + dummy, open_top)
                                                    - boundary_count(n, wall, open_top))
    # no wall particle inside the interior box
    inside = np.all((pos > np.array(lo)) & (pos < np.array(hi)), axis=1)
    assert not inside.any()
    # no duplicates
    assert len(np.unique(np.round(pos / l0 - 0.5).astype(np.int64), axis=0)) == len(pos)


def test_tank_layer_positions_and_corners_2d():
    l0, W, D = 0.01, 1, 3
    pos, kind = tank_particles([0.0, 0.0], [0.1, 0.2], l0, W, D, open_top=True)
    T = W + D
    floor_y = np.unique(np.round(pos[pos[:, 1] < 0][:, 1], 9))
    np.testing.assert_allclose(np.sort(floor_y), -(np.arange(T)[::-1] + 0.5) * l0)
    # the first layer is wall, the rest dummy
    wall = pos[kind == KIND_WALL]
    assert np.allclose(wall[wall[:, 1] < 0][:, 1], -0.5 * l0)
    # side walls reach up to the tank top, but no lid
    assert pos[:, 1].max() == pytest.approx(0.2 - 0.5 * l0)
    assert np.any(np.isclose(pos[:, 0], -0.5 * l0) & np.isclose(pos[:, 1], 0.2 - 0.5 * l0))
    # corners filled: the outermost corner site exists and is dummy
    corner = np.isclose(pos[:, 0], -(T - 0.5) * l0) & np.isclose(pos[:, 1], -(T - 0.5) * l0)
    assert corner.sum() == 1 and kind[corner][0] == KIND_DUMMY
    # the wall corner site (-l0/2, -l0/2) is wall
    c = np.isclose(pos[:, 0], -0.5 * l0) & np.isclose(pos[:, 1], -0.5 * l0)
    assert kind[c][0] == KIND_WALL
    # right wall at max + (k + 1/2) l0
    right = np.unique(np.round(pos[pos[:, 0] > 0.1][:, 0], 9))
    np.testing.assert_allclose(right, 0.1 + (np.arange(T) + 0.5) * l0)


def test_closed_tank_has_lid_3d():
    l0 = 0.01
    pos, kind = tank_particles([0.0] * 3, [0.03, 0.02, 0.04], l0, 1, 1, open_top=False)
    assert pos[:, 2].max() == pytest.approx(0.04 + 1.5 * l0)
    lid = pos[np.isclose(pos[:, 2], 0.04 + 0.5 * l0)]
    assert len(lid) == (3 + 4) * (2 + 4) - 0  # full layer over the outer box
    assert len(pos) == boundary_count((3, 2, 4), 2, open_top=False)


TINY = {
    "case": {"name": "tiny", "dim": 2},
    "particles": {"l0": 0.01},
    "time": {"end": 0.1, "dt": 1e-3},
    "materials": {"water": {"density": 1000.0, "viscosity": 1e-6},
                  "mud": {"density": 2650.0, "viscosity": 1e-3}},
    "geometry": {
        "tank": {"min": [0.0, 0.0], "max": [0.1, 0.1]},
        "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.1, 0.03]},
                  {"material": "mud", "min": [0.04, 0.05], "max": [0.06, 0.07],
                   "velocity": [0.0, -1.0]}],
    },
}


def test_build_particles_2d():
    case = Case.from_dict(TINY)
    p = build_particles(case)
    assert p.count(KIND_FLUID) == 10 * 3 + 2 * 2
    T = case.tank.layers
    assert p.count(KIND_WALL) + p.count(KIND_DUMMY) == boundary_count((10, 10), T, True)
    # order: blocks first (in file order), then boundary
    assert np.all(p.kind[:34] == KIND_FLUID) and np.all(p.kind[34:] != KIND_FLUID)
    assert np.all(p.material[:30] == 0) and np.all(p.material[30:34] == 1)
    np.testing.assert_array_equal(p.density[30:34], 2650.0)
    np.testing.assert_array_equal(p.viscosity[30:34], 1e-3)
    # walls take the first material
    np.testing.assert_array_equal(p.density[34:], 1000.0)
    np.testing.assert_array_equal(p.velocities[30:34], [[0.0, -1.0]] * 4)
    np.testing.assert_array_equal(p.velocities[:30], 0.0)
    np.testing.assert_array_equal(p.velocities[34:], 0.0)
    assert p.positions.dtype == np.float64 and p.positions.flags.c_contiguous
    assert p.kind.dtype == np.uint8 and p.positions.shape == (p.n, 2)
    # one lattice: every pair at least l0 apart (no overlap between blocks and walls)
    d = np.linalg.norm(p.positions[:, None, :] - p.positions[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() == pytest.approx(0.01)


def test_build_particles_3d_same_code():
    d = copy.deepcopy(TINY)
    d["case"]["dim"] = 3
    d["geometry"]["tank"] = {"min": [0.0] * 3, "max": [0.05, 0.04, 0.06],
                             "wall_layers": 2, "dummy_layers": 1}
    d["geometry"]["block"] = [{"material": "water", "min": [0.0] * 3,
                               "max": [0.05, 0.04, 0.03]}]
    case = Case.from_dict(d)
    p = build_particles(case)
    assert p.count(KIND_FLUID) == 5 * 4 * 3
    assert p.count(KIND_WALL) == boundary_count((5, 4, 6), 2, True)
    assert p.n == 60 + boundary_count((5, 4, 6), 3, True)
    assert p.positions.shape == (p.n, 3)


@pytest.mark.parametrize("name, fluid", [("dam_break", 25 * 50), ("hydrostatic_2d", 400),
                                          ("hydrostatic_3d", 1000)])
def test_shipped_case_counts(name, fluid):
    case = load_case(ROOT / "cases" / f"{name}.toml")
    p = build_particles(case)
    assert p.count(KIND_FLUID) == fluid
    n = tuple(round((b - a) / case.l0) for a, b in zip(case.tank.min, case.tank.max))
    assert p.n - fluid == boundary_count(n, case.tank.layers, case.tank.open_top)
