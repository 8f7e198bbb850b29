"""Coulomb friction of a free surface body's contacts (`body_friction`,
docs/physics.md §18.12) in water: a block of twice the water's density
resting on a 20° slope holds with mu = 0.5 and slides with mu = 0.

Set-up: 2D, l0 = 4 mm, a 40 x 20 mm block laid on a plane bed rising at
20° (tan 20° = 0.364), its face at its clearance (1 l0) from the bed,
water 0.16 m deep round it, the block held for 0.15 s while the pressure
builds, then 0.2 s free (one run each, about 15 s on 2 cores).

Physics: in still water the block's net weight (W - B) acts along and
across the bed as on dry land, so it holds while mu >= tan 20°; water
only adds the film's share of the normal force. Measured: the water's
force along the bed on the held block is -0.93 to -1.03 of B sin 20° in
10 ms windows (Archimedes: -1), across it +12 to +22 % over B cos 20°
(the one row of water under the face; the block then holds while
mu >= 0.44). With mu = 0.5 the block moved 0.015 mm in 0.3 s; with
mu = 0 it slid 19.4 mm in 0.2 s, against the 33.6 mm of the drag-free
limit (W - B) g sin 20° / m, which added mass and drag only lower.

Tolerances: held, under 0.05 l0 (0.2 mm, 13 times the measured drift);
sliding, more than 2 l0 and under the drag-free limit; the water's force
along the bed within 10 % of Archimedes' over the hold's last 50 ms.
The friction law itself is tested exactly in vacuum by the core
(`boundary::body`: a box stops after v0²/(2 mu g), holds on a slope
steeper than its friction, slides at g (sin - mu cos) on one less steep).
"""
import math

import numpy as np
import pytest

from demps.case import CaseError, load_case

pytest.importorskip("demps._core")
from demps import open_simulation  # noqa: E402

L0, THETA, RELEASE, END = 0.004, math.radians(20.0), 0.15, 0.35
RHO_B, SIZE = 2000.0, (0.04, 0.02)
NORMAL = np.array([-math.sin(THETA), math.cos(THETA)])
DOWN = -np.array([math.cos(THETA), math.sin(THETA)])


def case_text(friction: float) -> str:
    foot = np.array([0.15, 0.15 * math.tan(THETA)])
    c = foot + NORMAL * (SIZE[1] / 2 + L0)  # its face at the clearance, 1 l0
    return f"""\
[case]
name = "slope_block"
dim = 2
framework = "fluid"

[particles]
l0 = {L0}

[time]
end = {END}
dt = 4.5e-4

[output]
interval = 0.05

[materials.water]
density = 1000.0
viscosity = 1.0e-6

[geometry.tank]
min = [0.0, 0.0]
max = [0.32, 0.24]
walls = "surface"

[[geometry.shape]]
type = "tank"
material = "water"
level = 0.16

[[geometry.shape]]
type = "plane"
wall = true
walls = "surface"
point = [0.0, 0.0]
normal = [{float(NORMAL[0])!r}, {float(NORMAL[1])!r}]

[[geometry.shape]]
type = "box"
wall = true
walls = "surface"
center = [{float(c[0])!r}, {float(c[1])!r}]
size = [{SIZE[0]}, {SIZE[1]}]
rotation = 20.0
body_density = {RHO_B}
body_release = {RELEASE}
body_friction = {friction}
"""


def slide(tmp_path, friction: float) -> tuple[float, float]:
    """How far the block moves down the bed after its release [m], and the
    water's force along the bed over the hold's last 50 ms over B sin."""
    p = tmp_path / f"slope_{friction}.toml"
    p.write_text(case_text(friction))
    sim = open_simulation(load_case(p))
    along = []
    while sim.time < RELEASE - 1e-9:
        sim.advance(RELEASE, max_steps=1)
        if sim.time > RELEASE - 0.05:
            along.append(np.asarray(sim.core.surface_body_loads())[0, :2] @ DOWN)
    x0 = np.asarray(sim.core.surface_body_positions())[0]
    sim.advance(END)
    x1 = np.asarray(sim.core.surface_body_positions())[0]
    buoyancy = 1000.0 * 9.81 * SIZE[0] * SIZE[1]
    return float((x1 - x0) @ DOWN), float(np.mean(along) / (-buoyancy * math.sin(THETA)))


def test_a_block_holds_on_a_slope_with_friction_and_slides_without(tmp_path):
    held, archimedes = slide(tmp_path, 0.5)
    assert abs(held) < 0.05 * L0, f"mu = 0.5 > tan 20°: moved {held * 1e3:.3f} mm"
    assert abs(archimedes - 1.0) < 0.10, f"the water along the bed: {archimedes:.3f} B sin"
    slid, _ = slide(tmp_path, 0.0)
    t = END - RELEASE
    limit = 0.5 * (1.0 - 1000.0 / RHO_B) * 9.81 * math.sin(THETA) * t * t
    assert 2 * L0 < slid < limit, f"mu = 0: slid {slid * 1e3:.1f} mm (drag-free {limit * 1e3:.1f})"


def test_a_negative_friction_is_refused_naming_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(case_text(-0.5))
    with pytest.raises(CaseError, match=r"geometry\.shape\[2\]\.body_friction"):
        load_case(p)
    p.write_text(case_text(0.5).replace("body_density = 2000.0\n", "").replace(
        f"body_release = {RELEASE}\n", ""))
    with pytest.raises(CaseError, match=r"body_friction.*free body only"):
        load_case(p)
