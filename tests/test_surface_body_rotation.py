"""Free bodies of surface walls that turn (docs/physics.md §18.12): the
water's torque against hydrostatics, and a floating body's stability
against the metacentric criterion. The body's rotational mechanics
against exact answers (the inertia of a polygon and a mesh, a free spin, a
spin-up under a constant torque, a tumbling brick's angular momentum, a
tilted box falling onto its face) are the core's tests (`boundary::body`).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from demps import open_simulation
from demps import shapes as S
from demps.case import load_case

pytest.importorskip("demps._core")
from demps.runner import run  # noqa: E402

RHO, G = 1000.0, 9.81

CASE = """\
[case]
name = "turning_box"
dim = 2
framework = "fluid"

[particles]
l0 = {l0}

[time]
end = {end}
dt = 1.0e-3
dt_max = 1.0e-3
adaptive = true
courant_max = 0.2

[output]
interval = 0.1

[materials.water]
density = 1000.0
viscosity = 1.0e-6

[geometry.tank]
min = [0.0, 0.0]
max = [0.4, 0.3]
walls = "surface"

[[geometry.shape]]
type = "tank"
material = "water"
level = {level}

[[geometry.shape]]
type = "box"
wall = true
walls = "surface"
center = [0.2, {centre}]
size = [{width}, {height}]
rotation = {angle}
body_density = {density}
body_release = {release}
"""


def _case(tmp_path: Path, **kw) -> Path:
    p = tmp_path / "box.toml"
    p.write_text(CASE.format(**kw))
    return p


def _box(cx: float, cy: float, w: float, h: float, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    corners = np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])
    return corners @ np.array([[c, s], [-s, c]]) + [cx, cy]


def _submerged(poly: np.ndarray, level: float) -> tuple[float, np.ndarray]:
    """Area and centroid of the part of a convex polygon at or below y = level."""
    part = S.Polygon(tuple(map(tuple, S.Polygon(tuple(map(tuple, poly))).below(level))))
    return float(part.volume()), part.centroid()


def test_the_water_turns_a_held_tilted_box_by_the_buoyancy_moment(tmp_path):
    """A 80 x 40 mm box tilted 20 degrees, its centre at the still level,
    held in place: in still water the pressure integral over its surface
    is the buoyancy rho g A_sub (up) acting at the centroid of the
    submerged part, so the torque about the box's centre is
    (x_B - x_c) rho g A_sub (Archimedes; exact for hydrostatic pressure).
    Measured, means over 0.3-0.6 s: force +0.3 % and torque -0.7 % of
    those at l0 = 4 mm (-3.1 % and -1.4 % at 2 mm; the torque's per-step
    sd 8.5 % and 2.9 %). Bounds 5 % and 8 %: the surface reads the pressure
    carried hydrostatically from particles within 2 l0, and the wet line
    of a tilted face is resolved to about l0)."""
    w, h, angle, level = 0.08, 0.04, math.radians(20.0), 0.2
    case = load_case(_case(tmp_path, l0=0.004, end=0.6, level=level, centre=level, width=w,
                           height=h, angle=20.0, density=500.0, release=10.0))
    sim = open_simulation(case)
    loads = []
    while sim.time < 0.6 - 1e-9:
        sim.step()
        if sim.time >= 0.3:
            loads.append(np.asarray(sim.core.surface_body_loads())[0])
    fy, torque = np.mean([r[1] for r in loads]), np.mean([r[-1] for r in loads])
    area, centroid = _submerged(_box(0.2, level, w, h, angle), level)
    buoyancy = RHO * G * area
    exact = (centroid[0] - 0.2) * buoyancy
    assert exact < 0  # the deeper corner is to the right: the water turns it back, clockwise
    assert fy == pytest.approx(buoyancy, rel=0.05), (fy, buoyancy)
    assert torque == pytest.approx(exact, rel=0.08), (torque, exact)


def _roll(tmp_path: Path, width: float, height: float, angle: float, end: float) -> np.ndarray:
    """A box of half the water's density released tilted by `angle` at its
    floating draft: bodies.csv's rows."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    p = _case(tmp_path, l0=0.004, end=end, level=0.2, centre=0.2, width=width,
              height=height, angle=angle, density=500.0, release=0.3)
    run(open_simulation(load_case(p)), out_dir=tmp_path / "run", progress=False, quiet=True)
    return np.genfromtxt(tmp_path / "run" / "bodies.csv", delimiter=",", names=True)


def test_a_wide_box_rolls_at_the_potential_flow_period(tmp_path):
    """Metacentric stability of a floating box of half the water's density,
    width b and height h, at draft d = h/2: GM = b^2/(12 d) + d/2 - h/2.
    A box 2:1 (b = 80, h = 40 mm: GM = +16.7 mm) is stable upright and
    rolls back when released tilted by 10 degrees (after 0.3 s held).

    Its roll period lies between the 2D potential-flow limits of
    `potential_flow.roll_period` (free surface phi = 0: 0.498 s; rigid lid:
    0.501 s; the added inertia 0.54-0.56 I): measured 0.503 s from its
    zero crossings (bound: 3 % of the nearer limit), its amplitude falling
    from 7.9 to 3.2 degrees over two periods (bound: below 0.7 of the
    first swing). The square turns over and rocks about 45 degrees (mean of
    the last second 45.5; bound 4), never back past 25."""
    from demps.validation import potential_flow

    wide = _roll(tmp_path / "wide", 0.08, 0.04, 10.0, 1.8)
    free = wide["time"] > 0.3
    t, a = wide["time"][free], np.degrees(wide["angle"][free]) + 10.0
    up = np.flatnonzero((a[:-1] < 0) & (a[1:] >= 0))
    down = np.flatnonzero((a[:-1] > 0) & (a[1:] <= 0))
    cross = np.sort(np.concatenate([t[k] - a[k] * (t[k + 1] - t[k]) / (a[k + 1] - a[k])
                                    for k in (up, down)]))
    assert len(cross) >= 4, cross
    period = 2 * np.diff(cross).mean()
    tank = potential_flow.Tank(0.4, 0.2, 0.08, 0.04, 500.0)
    limits = [potential_flow.roll_period(tank, top=top, cell=1e-3) for top in ("free", "lid")]
    assert min(limits) * 0.97 < period < max(limits) * 1.03, (period, limits)
    first = np.abs(a[(t > cross[0]) & (t < cross[1])]).max()
    last = np.abs(a[t > cross[-2]]).max()
    assert last < 0.7 * first, (first, last)


@pytest.mark.slow
def test_a_square_log_turns_onto_its_corner(tmp_path):
    """A square (b = h = 48 mm) of half the water's density has GM = -4 mm:
    upright it is unstable, and it floats on its corner, turned 45 degrees
    (the symmetry of its two diagonals). Released tilted by 10 degrees it
    turns over and rocks about 45 degrees: measured, the mean of the last
    second 45.5 (bound 4), never back past 31 (bound 25)."""
    square = _roll(tmp_path / "square", 0.048, 0.048, 10.0, 2.3)
    turned = np.degrees(square["angle"]) + 10.0
    late = square["time"] > square["time"][-1] - 1.0
    assert abs(turned[late].mean() - 45.0) < 4.0, turned[late].mean()
    assert turned[square["time"] > 0.8].min() > 25.0, turned[square["time"] > 0.8].min()
