"""Free bodies of surface walls (`body_density` on a surface wall shape;
docs/physics.md §18.12): what the case accepts and refuses,
a body held until its release and then moved by the water, its record in
bodies.csv, a resume that ends where the whole run ends, and the light
disk's rise against potential flow. The body's mechanics against exact
answers (a free fall, the artificial added mass's stability, the surface
points) are the core's tests (`boundary::body`)."""

from pathlib import Path

import numpy as np
import pytest

from demps import open_simulation, resume_run
from demps.case import CaseError, load_case

pytest.importorskip("demps._core")
from demps.runner import run  # noqa: E402

CASE = """\
[case]
name = "surface_disk"
dim = 2
framework = "fluid"

[particles]
l0 = 0.008

[time]
end = 0.08
dt = 7.0e-4

[output]
interval = 0.02

[materials.water]
density = 1000.0
viscosity = 1.0e-6

[geometry.tank]
min = [0.0, 0.0]
max = [0.24, 0.28]
walls = "surface"

[[geometry.shape]]
type = "tank"
material = "water"
level = 0.24

[[geometry.shape]]
type = "disk"
wall = true
walls = "surface"
center = [0.124, 0.124]
diameter = 0.064
{body}
"""
BODY = "body_density = 800.0\nbody_release = 0.03"


def _case(tmp_path: Path, body: str = BODY) -> Path:
    p = tmp_path / "disk.toml"
    p.write_text(CASE.replace("{body}", body))
    return p


def test_a_surface_body_is_held_until_its_release_then_the_water_moves_it(tmp_path):
    case = load_case(_case(tmp_path))
    assert case.shapes[1].body == {"density": 800.0, "added_mass": 10.0, "clearance": 1.0,
                                   "release": 0.03, "rotation": True, "added_inertia": 1.0,
                                   "friction": 0.0}
    sim = open_simulation(case)
    assert not sim.warnings()
    at_once = open_simulation(load_case(_case(tmp_path, "body_density = 800.0")))
    assert any("body_release" in w and "geometry.shape[1]" in w for w in at_once.warnings())
    run(sim, out_dir=tmp_path / "run", progress=False, quiet=True)
    b = np.genfromtxt(tmp_path / "run" / "bodies.csv", delimiter=",", names=True)
    assert len(b) == sim.step_count and np.all(b["body"] == 0)
    held = b["time"] <= 0.03 + 1e-12
    assert np.all(b["y"][held] == 0.124) and np.all(b["vy"][held] == 0.0)
    # held, the record's force is what holds it: its weight, up
    weight = 800.0 * np.pi * 0.032 ** 2 * 9.81
    assert np.allclose(b["fy"][held], weight, rtol=1e-9)
    # and its torque: the water's, taken by the hold (the sum is 0)
    assert np.all(b["torque"][held] == 0.0) and np.all(b["x"][held] == 0.124)
    assert np.all(np.isfinite(b["torque"])) and np.all(np.isfinite(b["angle"]))
    assert np.any(b["y"][~held] != 0.124) and np.all(np.isfinite(b["vy"]))
    w = np.genfromtxt(tmp_path / "run" / "walls.csv", delimiter=",", names=True)
    assert "shape1_fy" in w.dtype.names and len(w) == len(b)


def test_a_surface_body_run_resumes_bit_for_bit(tmp_path):
    case = load_case(_case(tmp_path))
    whole, part = tmp_path / "whole", tmp_path / "part"
    run(open_simulation(case), out_dir=whole, progress=False, quiet=True)
    run(open_simulation(case), out_dir=part, end=0.04, progress=False, quiet=True)
    resume_run(part, end=0.08, progress=False, quiet=True)
    for name in ("bodies.csv", "walls.csv", "diagnostics.csv"):
        assert (whole / name).read_bytes() == (part / name).read_bytes(), name


@pytest.mark.parametrize("body,key,words", [
    ("body_density = 800.0\nwall = false", "wall", "wall"),
    ("body_added_mass = 3.0", "geometry.shape[1].body_added_mass", "body_density"),
    ("body_density = -1.0", "geometry.shape[1].body_density", ""),
])
def test_bad_surface_bodies_are_refused_naming_the_key(tmp_path, body, key, words):
    text = CASE.replace("{body}", body)
    if "wall = false" in body:
        text = text.replace("wall = true\n", "").replace("wall = false", 'material = "water"')
        key, words = "geometry.shape[1].body_density", "wall = false"
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(CaseError) as e:
        load_case(p)
    assert key in str(e.value) and words in str(e.value), str(e.value)


def test_a_plane_is_no_free_body(tmp_path):
    p = tmp_path / "plane.toml"
    p.write_text(CASE.replace("{body}", "").replace(
        'type = "disk"', 'type = "plane"\npoint = [0.2, 0.0]\nnormal = [-1.0, 0.0]\n'
        'body_density = 800.0').replace("center = [0.124, 0.124]\ndiameter = 0.064\n", ""))
    with pytest.raises(CaseError, match="body_density"):
        load_case(p)


def test_a_light_disk_rises_close_to_potential_flow(tmp_path):
    """The disk (800 kg/m^3, 8 spacings across) held 0.3 s while the still
    water settles, then released: potential flow lifts it at
    a = (rho_w - rho_b)/(rho_w + rho_b) g. Measured at +0.15 s: 0.87 of
    potential flow's rise (0.90 for a 32 mm disk at the same 8 across,
    0.96 at 16 across; docs/physics.md §18.12), where the reaction of the
    wall sites gave 0.33 and a disk of particles 0.48-0.60. Bounds: 0.75 to
    1.05 of the rise, 0.7 of the velocity."""
    text = CASE.replace("{body}", "body_density = 800.0\nbody_release = 0.3").replace(
        "end = 0.08", "end = 0.45")
    p = tmp_path / "rise.toml"
    p.write_text(text)
    run(open_simulation(load_case(p)), out_dir=tmp_path / "run", progress=False, quiet=True)
    b = np.genfromtxt(tmp_path / "run" / "bodies.csv", delimiter=",", names=True)
    a = (1000.0 - 800.0) / (1000.0 + 800.0) * 9.81
    t, y, v = b["time"][-1] - 0.3, b["y"][-1] - 0.124, b["vy"][-1]
    rise, speed = y / (0.5 * a * t * t), v / (a * t)
    assert 0.75 < rise < 1.05 and speed > 0.7, (rise, speed)


def test_wus_blocks_as_surface_bodies_for_validate_solids():
    """`demps validate solids` runs Wu's blocks as free bodies of surface
    walls beside the bodies of particles: the same block, its water all
    round it, held SURFACE_RELEASE s; a floating block on the floor is
    refused (a body of surface walls has no film model of a resting
    contact)."""
    from demps.simulation import surface_bodies
    from demps.validation import solids
    case, setup = solids.floating_case(0.004, gap=1, body="surface")
    particles, _ = solids.floating_case(0.004, gap=1)
    assert setup.body == "surface" and case.framework == "fluid" and case.tank.surface_walls
    assert case.time.end == pytest.approx(particles.time.end + solids.SURFACE_RELEASE)
    ((shape, mass, _, clearance, reference, release, turns, _, friction),) = surface_bodies(case)
    w, h = setup.block
    assert mass == pytest.approx(solids.FLOATING_DENSITY * w * h) and release == solids.SURFACE_RELEASE
    assert turns and clearance == pytest.approx(0.004) and friction == 0.0  # the defaults
    lo = particles.blocks[-1].min  # the block of particles it stands for
    assert reference == pytest.approx((lo[0] + w / 2, lo[1] + h / 2), abs=1e-12)
    assert "surface body" in solids.summary(solids.SolidResult(setup))
    with pytest.raises(ValueError, match="gap >= 1"):
        solids.floating_case(0.004, gap=0, body="surface")
