"""[[geometry.shape]]: the lattice cut to a shape holds the shape's volume
(a disk and a mesh sphere of D = 20 l0 within 1 %), transforms and levels
place it, later shapes carve earlier ones (with a gap), a solid body gets a
rigid initial velocity, wall shapes are hollow shells of wall and dummy
particles, water filled around an immersed box and disk stays hydrostatic,
and bad input is refused naming file, key and value."""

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

from demps import geometry as G  # noqa: E402
from demps import shapes as S  # noqa: E402
from demps.case import Case, CaseError, shape_lines  # noqa: E402

SRC = "shapes.toml"
L0 = 0.01


def case_2d(*shapes, framework="fluid", tank=(0.4, 0.4), **extra):
    d = {
        "case": {"dim": 2, "framework": framework},
        "particles": {"l0": L0},
        "time": {"end": 0.1, "dt": 5e-4},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6},
                      "body": {"density": 500.0, "phase": "solid"}},
        "geometry": {"tank": {"min": [0.0, 0.0], "max": list(tank)}, "shape": list(shapes)},
    }
    d.update(extra)
    return d


def case_3d(*shapes, tank=(0.3, 0.3, 0.3)):
    return {
        "case": {"dim": 3},
        "particles": {"l0": L0},
        "time": {"end": 0.1, "dt": 5e-4},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
        "geometry": {"tank": {"min": [0.0, 0.0, 0.0], "max": list(tank)},
                     "shape": list(shapes)},
    }


def load(d, source=SRC) -> Case:
    return Case.from_dict(d, source=source)


def summary(case, k=0):
    return case.shape_summary()[k]


# --- volumes -----------------------------------------------------------------------

@pytest.mark.parametrize("where", ["a lattice site", "a cell corner"])
def test_disk_of_20_l0_holds_its_area_within_1_percent(where):
    c = 0.2 + (0.5 * L0 if where == "a lattice site" else 0.0)
    d = 20 * L0
    case = load(case_2d({"type": "disk", "material": "water", "center": [c, c],
                         "diameter": d}))
    s = summary(case)
    assert s["exact_volume"] == pytest.approx(math.pi * d * d / 4, rel=1e-12)
    assert s["volume"] == pytest.approx(s["particles"] * L0 ** 2)
    assert abs(s["volume_error"]) < 0.01, s


def test_mesh_sphere_of_20_l0_holds_its_volume_within_1_percent(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=10 * L0)
    sphere.apply_translation([0.15, 0.15, 0.15])
    sphere.export(tmp_path / "sphere.stl")
    case = load(case_3d({"type": "mesh", "material": "water", "file": "sphere.stl"}),
                source=str(tmp_path / "case.toml"))  # the file relative to the case
    s = summary(case)
    assert s["exact_volume"] == pytest.approx(sphere.volume)
    assert abs(s["volume_error"]) < 0.01, s
    # the same sphere as a primitive (a volume 0.3 % larger than the mesh's)
    ball = summary(load(case_3d({"type": "sphere", "material": "water",
                                 "center": [0.15] * 3, "diameter": 20 * L0})))
    assert abs(ball["volume_error"]) < 0.01, ball


def test_box_of_any_size_and_rotation():
    """A box 10.5 x 6.3 l0 turned by 30 degrees: its sites lie inside it and
    their area is its own within the lattice's resolution; the summary names
    both."""
    box = {"type": "box", "material": "water", "center": [0.2, 0.2], "size": [0.105, 0.063],
           "rotation": 30.0}
    case = load(case_2d(box))
    p = case.layout[0].positions
    # back into the box's frame: every site within the half sizes
    t = math.radians(30.0)
    rot = np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])
    q = (p - 0.2) @ rot.T
    assert np.all(np.abs(q) <= np.array([0.0525, 0.0315]) + 1e-12)
    assert abs(summary(case)["volume_error"]) < 0.05
    line = shape_lines(case.shape_summary(), 2)[0]
    assert line.startswith("geometry.shape[0] box (water): ") and "exact" in line


def test_polygon_level_and_translate():
    """A triangle moved by translate, cut at a level: the exact area is the
    clipped polygon's (a trapezoid here). Placed off the lattice's symmetry
    lines (an edge through a row of sites takes the whole row or none of
    it: docs/validation.md, "Shapes")."""
    tri = {"type": "polygon", "material": "water",
           "vertices": [[0.0, 0.0], [0.2, 0.0], [0.0, 0.2]], "translate": [0.1013, 0.0527],
           "level": 0.1527}
    s = summary(load(case_2d(tri)))
    # the trapezoid below the level: 0.2 -> 0.1 wide over 0.1 of height
    assert s["exact_volume"] == pytest.approx(0.5 * (0.2 + 0.1) * 0.1)
    # the sites along a diagonal are all at one distance from the 45-degree
    # edge: the count moves in steps of its 10 sites, 6.7 % of the 150 cells
    assert abs(s["volume_error"]) <= 0.5 * 10 / 150


def test_cylinder_along_an_axis():
    """D = 10 l0, off the lattice's symmetry points (at a cell corner the
    sites on its surface come in large equal-distance orbits: -4.9 %)."""
    c = [0.1513, 0.1471, 0.1502]
    cyl = {"type": "cylinder", "material": "water", "center": c,
           "diameter": 0.1, "length": 0.12, "axis": [1.0, 1.0, 0.0]}
    case = load(case_3d(cyl))
    s = summary(case)
    assert s["exact_volume"] == pytest.approx(math.pi * 0.05 ** 2 * 0.12)
    assert abs(s["volume_error"]) < 0.02
    p = case.layout[0].positions - np.array(c)
    a = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    assert np.all(np.abs(p @ a) <= 0.06 + 1e-12)


# --- precedence, velocity, walls ------------------------------------------------------

def test_fill_with_subtraction_shares_the_lattice():
    """Water up to a level with a body in it: the water's sites inside the
    body go, the rest keep the lattice, so no water particle is closer than
    l0 to a body particle and the two together are the plain fill."""
    water = {"type": "tank", "material": "water", "level": 0.3}
    disk = {"type": "disk", "material": "body", "center": [0.2, 0.2], "diameter": 0.15}
    case = load(case_2d(water, disk, framework="rigid"))
    w, b = case.layout[0].positions, case.layout[1].positions
    plain = load(case_2d(water)).layout[0].positions
    assert len(w) + len(b) == len(plain) == 40 * 30
    gaps = np.linalg.norm(w[:, None, :] - b[None, :, :], axis=2)
    assert gaps.min() == pytest.approx(L0)
    assert summary(case)["removed_by"] == {"geometry.shape[1]": len(b)}
    # a gap of 1.5 l0 clears one more ring around the body
    gapped = load(case_2d(water, dict(disk, gap=1.5), framework="rigid"))
    wg = gapped.layout[0].positions
    d = np.linalg.norm(wg - 0.2, axis=1) - 0.075
    assert d.min() > 1.5 * L0 and len(wg) < len(w)


def test_later_shape_wins_over_a_block():
    block = {"material": "water", "min": [0.0, 0.0], "max": [0.4, 0.2]}
    d = case_2d({"type": "box", "material": "body", "center": [0.2, 0.1], "size": [0.1, 0.1]},
                framework="rigid")
    d["geometry"]["block"] = [block]
    case = load(d)
    p = G.build_particles(case)
    assert p.count(G.KIND_FLUID) == 40 * 20 - 100 and p.count(G.KIND_SOLID) == 100
    assert case.shape_summary()[0]["removed_by"] == {}
    assert case.layout[0].removed_by == {1: 100}


def test_spin_gives_a_rigid_velocity():
    disk = {"type": "disk", "material": "body", "center": [0.2, 0.2], "diameter": 0.1,
            "velocity": [0.3, -0.2], "spin": 2.0}
    water = {"type": "tank", "material": "water", "level": 0.1}
    p = G.build_particles(load(case_2d(water, disk, framework="rigid")))
    body = p.kind == G.KIND_SOLID
    r = p.positions[body] - p.positions[body].mean(axis=0)
    expect = np.array([0.3, -0.2]) + 2.0 * np.stack([-r[:, 1], r[:, 0]], axis=1)
    np.testing.assert_allclose(p.velocities[body], expect, atol=1e-15)
    np.testing.assert_array_equal(p.velocities[~body], 0.0)


def test_wall_shape_is_a_shell_of_wall_and_dummy_particles():
    """A wall disk of 12 l0 radius: wall within 1 l0 of its surface, dummies
    the next 3 l0, nothing deeper; the water around it carved; a sloped
    polygon wall is cut to the tank interior."""
    water = {"type": "tank", "material": "water", "level": 0.3}
    wall = {"type": "disk", "wall": True, "center": [0.2, 0.2], "diameter": 0.24}
    case = load(case_2d(water, wall))
    sites = case.layout[1]
    depth = 0.12 - np.linalg.norm(sites.positions - 0.2, axis=1)
    assert np.all(depth[sites.kind == G.KIND_WALL] < L0)
    dummy = depth[sites.kind == G.KIND_DUMMY]
    assert dummy.min() >= L0 - 1e-12 and dummy.max() < 4 * L0
    p = G.build_particles(case)
    assert np.all(p.shape[p.kind != G.KIND_FLUID] == -1)
    assert "(wall): " in shape_lines(case.shape_summary(), 2)[1]
    beach = {"type": "polygon", "wall": True,
             "vertices": [[-0.1, -0.1], [0.5, -0.1], [0.5, 0.2]]}
    sloped = load(case_2d(water, beach))
    q = sloped.layout[1].positions
    assert q.min() > 0 and q[:, 0].max() < 0.4


def test_resolved_round_trip_and_header(tmp_path):
    d = case_2d({"type": "tank", "material": "water", "level": 0.2},
                {"type": "disk", "material": "body", "center": [0.2, 0.25], "diameter": 0.08,
                 "spin": 1.5, "velocity": [0.0, -0.5]}, framework="rigid")
    case = load(d)
    again = Case.from_dict(case.resolved(), source=SRC)
    assert again.resolved() == case.resolved()
    np.testing.assert_array_equal(G.build_particles(again).positions,
                                  G.build_particles(case).positions)


def test_cases_without_shapes_build_as_before():
    """No [[geometry.shape]]: the old builder, and resolved() has no shape key
    (so the fingerprints of existing cases hold)."""
    from demps.case import load_case
    case = load_case(ROOT / "cases" / "hydrostatic_2d.toml")
    assert case.layout is None and "shape" not in case.resolved()["geometry"]


# --- water around bodies at rest -------------------------------------------------------

def test_water_around_an_immersed_box_and_disk_stays_at_rest():
    """Water 0.2 m deep filled around a box (5.5 x 4.5 l0, not whole l0)
    and a disk (D = 7.5 l0), both rigid bodies of water's density: after
    0.5 s of settling the bottom pressure over the next 0.5 s is rho g h
    within 2 % (docs/validation.md; the hydrostatic validation's measure,
    validation/hydrostatic.py, on the same case gives the same), and the
    bodies stay where they are."""
    from demps.simulation import Simulation

    d = case_2d({"type": "tank", "material": "water", "level": 0.2},
                {"type": "box", "material": "body", "center": [0.08, 0.1],
                 "size": [0.055, 0.045]},
                {"type": "disk", "material": "body", "center": [0.22, 0.1],
                 "diameter": 0.075}, framework="rigid", tank=(0.3, 0.25))
    d["materials"]["body"]["density"] = 1000.0
    d["time"] = {"end": 1.0, "dt": 1e-3}
    case = load(d)
    sim = Simulation.from_case(case)
    fluid = sim.kind() == G.KIND_FLUID
    solid = sim.kind() == G.KIND_SOLID
    x0 = sim.positions()[solid]
    bottom, t = [], 0.0
    while t < 1.0 - 1e-12:
        t += 0.01
        sim.advance(t)
        if t > 0.5 + 1e-12:
            r, p = sim.positions()[fluid], sim.pressure()[fluid]
            bottom.append(p[r[:, 1] < L0].mean())
    exact = 1000.0 * 9.81 * (0.2 - 0.5 * L0)
    assert abs(np.mean(bottom) / exact - 1.0) < 0.02, np.mean(bottom) / exact
    # measured 0.70 l0 in 1 s; the water's own particles wander 2.5 l0
    drift = np.linalg.norm(sim.positions()[solid] - x0, axis=1).max()
    assert drift < L0, drift


# --- hostile input -------------------------------------------------------------------

def refused(d, match, source=SRC):
    with pytest.raises(CaseError, match=match) as e:
        Case.from_dict(d, source=source)
    assert str(e.value).startswith(source + ": ")
    return str(e.value)


def test_polygon_with_two_vertices():
    msg = refused(case_2d({"type": "polygon", "material": "water",
                           "vertices": [[0.1, 0.1], [0.2, 0.2]]}),
                  r"geometry.shape\[0\].vertices = \[\[0.1, 0.1\], \[0.2, 0.2\]\]: the polygon "
                  r"has 2 vertices; a polygon needs at least 3")
    assert "\n" not in msg


def test_self_intersecting_polygon():
    refused(case_2d({"type": "polygon", "material": "water",
                     "vertices": [[0.1, 0.1], [0.3, 0.3], [0.3, 0.1], [0.1, 0.3]]}),
            r"geometry.shape\[0\].vertices = .*: the polygon crosses itself: edge 0 .* meets "
            r"edge 2")


def test_missing_mesh_file(tmp_path):
    refused(case_3d({"type": "mesh", "material": "water", "file": "nowhere.stl"}),
            r'geometry.shape\[0\].file = "nowhere.stl": no such file \(.*nowhere.stl\)',
            source=str(tmp_path / "c.toml"))


def test_open_mesh_is_refused(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    box.apply_translation([0.15, 0.15, 0.15])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])  # one face missing
    open_box.export(tmp_path / "open.obj")
    refused(case_3d({"type": "mesh", "material": "water", "file": "open.obj"}),
            r'geometry.shape\[0\].file = "open.obj": the mesh is not a closed \(watertight\) '
            r"surface: \d+ edges belong to one triangle only",
            source=str(tmp_path / "c.toml"))


def test_mesh_without_trimesh(tmp_path, monkeypatch):
    (tmp_path / "m.stl").write_text("solid x\nendsolid x\n")
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh fails
    refused(case_3d({"type": "mesh", "material": "water", "file": "m.stl"}),
            r'geometry.shape\[0\].file = "m.stl": reading a mesh needs the trimesh package: '
            r"pip install 'demps\[mesh\]'", source=str(tmp_path / "c.toml"))


def test_shape_keys_checked_against_type_and_dim():
    refused(case_2d({"type": "disk", "material": "water", "center": [0.2, 0.2],
                     "diameter": 0.1, "size": [0.1, 0.1]}),
            r'geometry.shape\[0\].size = \[0.1, 0.1\]: applies to type = "box" only')
    refused(case_3d({"type": "disk", "material": "water", "center": [0.1] * 3,
                     "diameter": 0.1}),
            r'geometry.shape\[0\].type = "disk": is 2D \(case.dim = 3\); use sphere or cylinder')
    refused(case_2d({"type": "disk", "material": "water", "center": [0.2, 0.2]}),
            r'geometry.shape\[0\].diameter is missing: required for type = "disk"')
    refused(case_2d({"type": "disk", "wall": True, "material": "water", "center": [0.2, 0.2],
                     "diameter": 0.1}), r"geometry.shape\[0\].material = \"water\": a wall shape")


def test_shape_outside_the_tank_and_carved_away():
    refused(case_2d({"type": "disk", "material": "water", "center": [0.38, 0.2],
                     "diameter": 0.1}),
            r"geometry.shape\[0\] = \{.*\}: reaches outside the tank interior .* along axis 0")
    refused(case_2d({"type": "disk", "material": "water", "center": [0.2, 0.2],
                     "diameter": 0.05},
                    {"type": "tank", "material": "water", "level": 0.3}),
            r"geometry.shape\[0\] is missing: every particle of it is removed by "
            r"geometry.shape\[1\], which comes later in the file and wins")
    refused(case_2d({"type": "tank", "material": "water", "level": 0.3, "rotation": 10.0}),
            r'geometry.shape\[0\].rotation = 10.0: type = "tank" is the tank interior')


def test_region_primitives():
    """Signed distances of the primitives at a few points."""
    box = S.Box((0.0, 0.0), (2.0, 1.0))
    np.testing.assert_allclose(box.signed_distance(np.array([[0.0, 0.0], [2.0, 0.0],
                                                             [2.0, 1.5]])),
                               [-0.5, 1.0, math.hypot(1.0, 1.0)])
    poly = S.Polygon(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)))
    np.testing.assert_allclose(poly.signed_distance(np.array([[0.5, 0.5], [2.0, 0.5]])),
                               [-0.5, 1.0])
    assert poly.cut_volume(0.25) == pytest.approx(0.25)
    ball = S.Ball((0.0, 0.0, 0.0), 2.0)
    assert ball.cut_volume(0.0) == pytest.approx(2.0 / 3.0 * math.pi)
    assert S.Ball((0.0, 0.0), 2.0).cut_volume(0.0) == pytest.approx(math.pi / 2)


def test_hexagonal_packing_counts_its_own_cell():
    """A hexagonal disk (2D) of D = 20 l0: each site stands for sqrt(3)/2 l0^2,
    neighbours are l0 apart, the area within 1 %."""
    case = load(case_2d({"type": "disk", "material": "water", "center": [0.2013, 0.1987],
                         "diameter": 0.2, "packing": "hexagonal"}))
    s = summary(case)
    assert s["volume"] == pytest.approx(s["particles"] * math.sqrt(3) / 2 * L0 ** 2)
    assert abs(s["volume_error"]) < 0.01, s
    p = case.layout[0].positions
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() == pytest.approx(L0)


def test_wall_shapes_do_not_move():
    refused(case_2d({"type": "tank", "material": "water", "level": 0.2},
                    {"type": "disk", "wall": True, "center": [0.2, 0.1], "diameter": 0.1,
                     "velocity": [1.0, 0.0]}),
            r"geometry.shape\[1\].velocity = \[1.0, 0.0\]: a wall shape does not move")


def test_run_header_run_json_and_info_state_the_volumes(tmp_path):
    import json
    import subprocess

    pytest.importorskip("demps._core")
    case = tmp_path / "c.toml"
    case.write_text('''
[case]
dim = 2
framework = "rigid"
[particles]
l0 = 0.01
[time]
end = 0.002
dt = 5e-4
[output]
interval = 0.001
[materials.water]
density = 1000.0
viscosity = 1e-6
[materials.body]
density = 500.0
phase = "solid"
[geometry.tank]
min = [0.0, 0.0]
max = [0.3, 0.3]
[[geometry.shape]]
type = "tank"
material = "water"
level = 0.15
[[geometry.shape]]
type = "disk"
material = "body"
center = [0.15, 0.15]
diameter = 0.1
''')
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(case), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("demps: geometry.shape[")]
    assert len(lines) == 2 and "removed by geometry.shape[1]" in lines[0]
    assert "disk (body)" in lines[1] and "exact (" in lines[1]
    shapes = json.loads((out / "run.json").read_text())["shapes"]
    assert [s["shape"] for s in shapes] == ["geometry.shape[0]", "geometry.shape[1]"]
    assert shapes[1]["exact_volume"] == pytest.approx(math.pi * 0.05 ** 2)
    info = subprocess.run([sys.executable, "-m", "demps", "info", str(out)],
                          capture_output=True, text=True, timeout=60).stdout
    assert "shapes       geometry.shape[0] tank (water)" in info
    assert "             geometry.shape[1] disk (body)" in info


def test_a_solid_shape_is_dem_grains_in_dem_mps():
    """framework = "dem-mps": a solid shape's particles are DEM grains of
    diameter l0 (the lattice spacing) in the water filled around them."""
    d = case_2d({"type": "tank", "material": "water", "level": 0.1},
                {"type": "disk", "material": "body", "center": [0.2, 0.1], "diameter": 0.06},
                framework="dem-mps")
    d["time"] = {"end": 0.01, "dt": 5e-5}
    p = G.build_particles(load(d))
    grains = p.kind == G.KIND_SOLID
    assert grains.sum() == summary(load(d), 1)["particles"] > 0
    np.testing.assert_array_equal(p.diameter[grains], L0)
