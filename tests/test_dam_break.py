"""Dam break against Martin & Moyce (1952): the fast subset (a/l0 = 25,
to T = 3.4) of `demps validate dam_break`.

What is asserted is what demps achieves and what would catch a regression:
the front within 20 % of the measurements on average over T in [0.8, 3.1]
(measured 11 % paper, 13 % modern at a/l0 = 25: MPS runs ahead of this
experiment, docs/validation.md), no particle inside a wall, the fluid volume
from the number density within 1 % after impact, and a front that moves
monotonically. The full resolution study runs with `pytest -m slow`.
"""
import math

import numpy as np
import pytest

pytest.importorskip("demps._core")
from demps.validation import dam_break  # noqa: E402


@pytest.mark.parametrize("scheme", ["paper", "modern"])
def test_dam_break_front_and_conservation(scheme):
    case = dam_break.case_for("cases/dam_break.toml", scheme, 25, end=0.35)
    r = dam_break.measure(case, sample=0.01)
    assert r.front_mean_deviation < 0.20, r.front_mean_deviation
    assert r.wall_passes == 0
    assert abs(r.volume_min - 1) < 0.01 and abs(r.volume_max - 1) < 0.01, (r.volume_min, r.volume_max)
    z = np.array(r.Z)
    assert np.all(np.diff(z[~np.isnan(z)]) > -0.05), "front moved back"
    assert r.wall_pressure_peak > 0


@pytest.mark.slow
def test_dam_break_front_converges():
    devs = []
    for n in (25, 50, 100):
        r = dam_break.measure(dam_break.case_for("cases/dam_break.toml", "modern", n, end=0.35))
        devs.append(r.front_mean_deviation)
        assert r.wall_passes == 0
    assert all(math.isfinite(d) for d in devs)
    # Converges: the change shrinks with resolution.
    assert abs(devs[2] - devs[1]) < abs(devs[1] - devs[0]) + 0.01


def test_spray_above_the_walls_is_not_counted_as_inside_them():
    # Found at a/l0 = 100: a droplet 0.29 m above the 1 m walls, drifted
    # half a spacing past the right wall's plane.
    case = dam_break.case_for("cases/dam_break.toml", "modern", 25, end=0.1)
    l0, (x0, y0), (x1, y1) = case.l0, case.tank.min, case.tank.max
    x = np.array([
        [x1 + 0.6 * l0, y1 + 0.29],   # spray above the right wall
        [x1 + 0.6 * l0, 0.5 * y1],    # in the right wall
        [x0 - 0.6 * l0, 0.1 * y1],    # in the left wall
        [0.5 * x1, y0 - 0.6 * l0],    # in the floor
        [x1 + 0.4 * l0, 0.5 * y1],    # within half a spacing: its own layer
    ])
    assert dam_break.inside_walls(x, case, l0).tolist() == [False, True, True, True, False]
