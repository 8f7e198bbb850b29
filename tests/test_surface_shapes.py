"""Walls of any shape as surfaces (docs/physics.md §18.9): a plane at any
orientation, a polygon (2D) and a triangle mesh (3D) with
walls = "surface" build no particle, take the water out of the solid as a
wall shape of particles does, give the initial state's number density n0
on average next to a sloped bed, hold still water over it at rest
(hydrostatic pressure within 2 %), and bad input is refused naming file,
key and value."""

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
from demps.case import Case, CaseError  # noqa: E402

SRC = "surface.toml"
L0 = 0.01
BEACH = [[0.1, 0.0], [0.3, 0.0], [0.3, 0.04]]  # 1:5 from x = 0.1 m to the side wall


def still_2d(shape, *, tank_walls="surface", end=1.0):
    """Water 0.2 m deep in a 0.3 m tank over a 1:5 bed from x = 0.1 m."""
    return {
        "case": {"name": "still_slope", "dim": 2},
        "particles": {"l0": L0},
        "time": {"end": end, "dt": 1e-3},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
        "geometry": {"tank": {"min": [0.0, 0.0], "max": [0.3, 0.3], "walls": tank_walls},
                     "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.3, 0.2]}],
                     "shape": [shape]},
    }


PLANE = {"type": "plane", "wall": True, "walls": "surface", "point": [0.1, 0.0],
         "normal": [-1.0, 5.0]}
POLYGON = {"type": "polygon", "wall": True, "walls": "surface", "vertices": BEACH}


def load(d, source=SRC):
    return Case.from_dict(d, source=source)


def refused(d, match, source=SRC):
    with pytest.raises(CaseError, match=match) as e:
        Case.from_dict(d, source=source)
    assert str(e.value).startswith(source + ": ")
    return str(e.value)


# --- what is built ---------------------------------------------------------------------

def test_a_plane_and_a_polygon_bed_build_no_particle_and_take_out_the_same_water():
    """Water sites in the solid go, as for a wall of particles; no wall or
    dummy particle is built; the core gets the tank's 3 planes and the
    plane (or the polygon)."""
    from demps.simulation import Simulation

    counts = {}
    for name, shape in (("plane", PLANE), ("polygon", POLYGON)):
        case = load(still_2d(shape))
        p = G.build_particles(case)
        assert (p.kind == G.KIND_FLUID).all(), name
        x = p.positions
        assert not np.any((x[:, 0] > 0.1) & (x[:, 1] < (x[:, 0] - 0.1) / 5.0 - 1e-12)), name
        counts[name] = len(x)
        sim = Simulation.from_case(case)
        assert (sim.core.wall_planes, sim.core.wall_shapes) == ((4, 0) if name == "plane" else (3, 1))
    # 600 sites, minus the 20 columns' sites below the bed: sum_i floor((i + 1/2)/5 + 1/2)
    below = sum(int(np.floor((i + 0.5) / 5.0 + 0.5)) for i in range(20))
    assert counts == {"plane": 600 - below, "polygon": 600 - below}


def test_the_initial_number_density_next_to_the_bed_is_n0_on_average():
    """The water's lattice is the tank's, not the slope's: a site's
    distance to the bed varies along it between 0 and l0, so n/n0 next to
    it spreads (measured 0.86..1.09, mean 0.98, in the core's test
    `number_density_next_to_a_sloped_beach_at_its_toe_and_top`); plane and
    polygon give the same away from the polygon's corners."""
    from demps.simulation import Simulation

    ratio = {}
    for name, shape in (("plane", PLANE), ("polygon", POLYGON)):
        sim = Simulation.from_case(load(still_2d(shape)))
        x = sim.positions()
        phi = (x[:, 1] - (x[:, 0] - 0.1) / 5.0) * 5.0 / np.sqrt(26.0)
        near = (phi < 2.1 * L0) & (x[:, 0] > 0.1 + 4 * L0) & (x[:, 0] < 0.3 - 4 * L0)
        ratio[name] = sim.n_over_n0()[near]
    r = ratio["plane"]
    assert abs(r.mean() - 0.98) < 0.02 and r.min() > 0.85 and r.max() < 1.10, (r.mean(), r.min(), r.max())
    np.testing.assert_allclose(ratio["polygon"], r, rtol=1e-12)


def test_still_water_over_a_sloped_bed_of_surface_walls_stays_at_rest():
    """Still water 0.2 m deep over the 1:5 bed, 1 s, the pressure binned by
    height over the second half (validation/hydrostatic.py's measure: over
    a sloped bed it is still rho g (H - z)). Measured: bottom pressure
    1.0016 rho g H (plane), L2 error 0.6 %, rms speed 0.03 m/s, no particle
    behind a wall (docs/validation.md). Bounds: 2 %, the criterion for
    water around immersed bodies (issue 20), which particle walls meet on
    the same case (1.008)."""
    from demps.validation import hydrostatic

    r = hydrostatic.measure(load(still_2d(PLANE)), settle=0.5, quiet=True)
    assert r.wall_passes == 0
    assert abs(r.bottom_pressure_ratio - 1.0) < 0.02, r.bottom_pressure_ratio
    assert r.rel_l2_error < 0.02, r.rel_l2_error
    assert r.max_rms_speed < 0.1, r.max_rms_speed


def test_still_water_meeting_a_surface_beach_stays_still():
    """Still water 6 cm deep meeting a 1:5 surface beach (a shoreline), the
    modern scheme's ghost surface, 1 s (validation/surface_walls.py's
    shoreline). With the wall's full Neumann flux in the surface rows the
    thin film's particles were thrown up the slope and the run stopped at
    0.3 s (2 m/s); with the hydrostatic mirror there (docs/physics.md
    §18.4) it measures 0.29 m/s largest, rms 0.068 m/s at 1 s, as the beach
    of wall particles (0.29, 0.070). Bounds: about 1.5 times those, below a
    third of sqrt(2 g h) = 1.08 m/s."""
    from demps.validation.surface_walls import shoreline

    top, last, rms, how = shoreline("polygon", end=1.0)
    assert how == "ran", how
    assert top < 0.45, top
    assert rms < 0.1, rms


def ramp_mesh(path: Path) -> Path:
    """A 1:2 ramp (a triangular prism) from x = 0.06 m, reaching past the
    tank's side walls in y, as an STL."""
    trimesh = pytest.importorskip("trimesh")
    v = np.array([[0.06, -0.05, 0.0], [0.16, -0.05, 0.0], [0.16, -0.05, 0.05],
                  [0.06, 0.09, 0.0], [0.16, 0.09, 0.0], [0.16, 0.09, 0.05]])
    f = [[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [0, 3, 5], [0, 5, 2]]
    m = trimesh.Trimesh(v, f, process=True)
    m.fix_normals()
    out = path / "ramp.stl"
    m.export(out)
    return out


def ramp_3d(shape, source: Path, end=0.2):
    """Water 0.1 m deep in a 0.16 x 0.04 m tank over the 1:2 ramp of
    `ramp_mesh` (as a mesh) or the same plane."""
    return load({"case": {"name": "ramp", "dim": 3}, "particles": {"l0": L0},
                 "time": {"end": end, "dt": 1e-3},
                 "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
                 "geometry": {"tank": {"min": [0.0, 0.0, 0.0], "max": [0.16, 0.04, 0.15],
                                       "walls": "surface"},
                              "block": [{"material": "water", "min": [0.0, 0.0, 0.0],
                                         "max": [0.16, 0.04, 0.1]}],
                              "shape": [shape]}}, source=str(source))


def test_a_mesh_ramp_in_3d_is_its_plane_on_its_face_and_holds_the_water(tmp_path):
    """3D: the mesh ramp's face gives the particles next to it the wall of
    the plane through it (the same n, to the file's single precision, away from its toe and
    the tank's walls), and water over it for 0.2 s passes no wall. Still
    water over a 1:2 ramp for 1 s, measured in docs/validation.md:
    bottom pressure 0.987 rho g H (mesh), 0.987 (plane), 0.986 (wall
    particles)."""
    from demps.simulation import Simulation

    ramp_mesh(tmp_path)
    src = tmp_path / "ramp.toml"
    mesh = ramp_3d({"type": "mesh", "file": "ramp.stl", "wall": True, "walls": "surface"}, src)
    plane = ramp_3d({"type": "plane", "wall": True, "walls": "surface",
                     "point": [0.06, 0.0, 0.0], "normal": [-1.0, 0.0, 2.0]}, src)
    assert (G.build_particles(mesh).kind == G.KIND_FLUID).all()
    s_mesh, s_plane = Simulation.from_case(mesh), Simulation.from_case(plane)
    x = s_mesh.positions()
    np.testing.assert_array_equal(x, s_plane.positions())
    phi = (2.0 * x[:, 2] - (x[:, 0] - 0.06)) / np.sqrt(5.0)
    # next to the face, away from the toe and the far wall (the side walls are in both)
    face = (phi < 3.1 * L0) & (x[:, 0] > 0.06 + 4 * L0) & (x[:, 0] < 0.16 - 4 * L0)
    assert face.sum() >= 24, face.sum()
    # to the STL file's single-precision vertices (measured: 1e-7)
    np.testing.assert_allclose(s_mesh.n_over_n0()[face], s_plane.n_over_n0()[face], rtol=1e-6)
    s_mesh.advance(mesh.time.end)
    r = s_mesh.positions()[s_mesh.kind() == G.KIND_FLUID]
    assert np.all(2.0 * r[:, 2] - (r[:, 0] - 0.06) > -1e-9), "behind the ramp"
    assert np.all((r >= -1e-9) & (r[:, :2] <= [0.16 + 1e-9, 0.04 + 1e-9]).all(axis=1)[:, None])


def test_a_plane_shape_of_particles_is_a_sloped_wall_of_wall_and_dummy_particles():
    """With walls = "particles" (the default) a plane shape is a wall of
    particles like any wall shape: the sites behind it within the layers."""
    shape = {k: v for k, v in PLANE.items() if k != "walls"}
    case = load(still_2d(shape, tank_walls="particles"))
    p = G.build_particles(case)
    x, k = p.positions, p.kind
    inside = (x[:, 0] > 0.0) & (x[:, 0] < 0.3) & (x[:, 1] > 0.0)
    phi = (x[:, 1] - (x[:, 0] - 0.1) / 5.0) * 5.0 / np.sqrt(26.0)
    walls = inside & ((k == G.KIND_WALL) | (k == G.KIND_DUMMY))
    assert walls.sum() > 0 and np.all(phi[walls] <= 1e-12)
    layers = case.tank.wall_layers + case.tank.dummy_layers
    assert np.all(-phi[walls] < layers * L0)


# --- hostile input -------------------------------------------------------------------

def test_surface_walls_need_a_wall_shape():
    refused(still_2d({"type": "polygon", "material": "water", "walls": "surface",
                      "vertices": BEACH}),
            r'geometry.shape\[0\].walls = "surface": applies to a wall shape only')


def test_surface_shape_walls_need_surface_tank_walls():
    refused(still_2d(POLYGON, tank_walls="particles"),
            r'geometry.shape\[0\].walls = "surface": needs geometry.tank.walls = "surface"')


def test_a_plane_is_a_wall():
    refused(still_2d({"type": "plane", "material": "water", "point": [0.1, 0.0],
                      "normal": [-1.0, 5.0]}),
            r'geometry.shape\[0\].wall = false: type = "plane" is a wall')


def test_a_plane_needs_a_normal_that_is_not_zero():
    refused(still_2d({**PLANE, "normal": [0.0, 0.0]}),
            r"geometry.shape\[0\].normal = \[0.0, 0.0\]: must be a non-zero vector")


def test_a_plane_needs_its_point():
    d = still_2d({k: v for k, v in PLANE.items() if k != "point"})
    refused(d, r'geometry.shape\[0\].point is missing: required for type = "plane"')


def test_a_surface_wall_is_not_cut_at_a_level():
    refused(still_2d({**POLYGON, "level": 0.02}),
            r"geometry.shape\[0\].level = 0.02: a surface wall is not cut at a level")


def test_a_sphere_surface_wall_is_refused_with_the_way_out():
    d = still_2d(POLYGON)
    d["case"]["dim"] = 3
    d["geometry"]["tank"].update(min=[0.0, 0.0, 0.0], max=[0.3, 0.3, 0.3])
    d["geometry"]["block"][0].update(min=[0.0, 0.0, 0.0], max=[0.3, 0.3, 0.1])
    d["geometry"]["shape"] = [{"type": "sphere", "wall": True, "walls": "surface",
                               "center": [0.15, 0.15, 0.2], "diameter": 0.05}]
    refused(d, r'geometry.shape\[0\].type = "sphere": walls = "surface": a ball has no '
               r'surface wall here; give it as type = "mesh"')


def test_an_unknown_wall_model_is_refused():
    refused(still_2d({**POLYGON, "walls": "mesh"}), r'geometry.shape\[0\].walls = "mesh"')
