"""Case-file validation: every class of bad input gives one message naming the
file, the dotted key and the value."""

import copy
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

from demps import params as P  # noqa: E402
from demps.case import Case, CaseError, load_case  # noqa: E402

SRC = "cases/x.toml"

BASE = {
    "case": {"name": "tiny", "dim": 2},
    "particles": {"l0": 0.01},
    "time": {"end": 0.1, "dt": 1e-3},
    "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
    "geometry": {
        "tank": {"min": [0.0, 0.0], "max": [0.1, 0.1]},
        "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.05, 0.05]}],
    },
}

BASE_TOML = """\
[case]
name = "tiny"
dim = 2

[particles]
l0 = 0.01

[time]
end = 0.1
dt = 1e-3

[materials.water]
density = 1000.0
viscosity = 1e-6

[geometry.tank]
min = [0.0, 0.0]
max = [0.1, 0.1]

[[geometry.block]]
material = "water"
min = [0.0, 0.0]
max = [0.05, 0.05]
"""

from core_api import CORE_PARAM_KEYS  # noqa: E402


def case_with(**changes):
    """BASE with dotted-key changes; value None deletes the key."""
    d = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *path, last = dotted.split("__")
        node = d
        for p in path:
            node = node[int(p)] if p.isdigit() else node.setdefault(p, {})
        if value is None:
            del node[last]
        else:
            node[last] = value
    return d


def error_of(d, source=SRC) -> str:
    with pytest.raises(CaseError) as info:
        Case.from_dict(d, source=source)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(source + ": ")
    return msg


# --- valid input -----------------------------------------------------------------

def test_base_case_resolves_defaults():
    c = Case.from_dict(BASE, source=SRC)
    assert c.dim == 2 and c.l0 == 0.01
    assert c.gravity == (0.0, -9.81)
    assert c.scheme == {"name": "modern", **P.SCHEMES["modern"]}  # the default for new cases
    assert c.time.adaptive is False and c.time.courant_max == 0.2
    assert c.time.dt_max == 1e-3 and c.time.dt_min == pytest.approx(1e-6)
    assert c.output.interval == pytest.approx(0.1 / 50)
    assert c.output.directory == "runs/tiny"
    assert c.tank.wall_layers == 1
    # auto: ceil(max(2.1, 4.0)) - 1 wall layer
    assert c.tank.dummy_layers == 3 and c.tank.open_top is True
    assert c.blocks[0].velocity == (0.0, 0.0)


def test_gravity_default_is_along_last_axis_in_3d():
    d = case_with(case__dim=3, geometry__tank__min=[0, 0, 0], geometry__tank__max=[0.1] * 3)
    d["geometry"]["block"][0].update(min=[0, 0, 0], max=[0.05] * 3)
    assert Case.from_dict(d).gravity == (0.0, 0.0, -9.81)


def test_resolved_round_trips_and_sim_params_match_core_api():
    c = Case.from_dict(BASE, source=SRC)
    again = Case.from_dict(c.resolved(), source=SRC)
    assert again == c
    sp = c.sim_params()
    assert set(sp) == CORE_PARAM_KEYS
    assert sp["adaptive_dt"] is False and sp["gravity"] == [0.0, -9.81]
    lo, hi = sp["domain_min"], sp["domain_max"]
    assert all(a < 0 for a in lo) and hi[0] > 0.1 and hi[1] > 0.1


def test_scheme_preset_then_explicit_override():
    c = Case.from_dict(case_with(scheme={"name": "paper", "re_laplacian": 3.1}))
    assert c.scheme["re_laplacian"] == 3.1
    assert c.scheme["re_number_density"] == P.SCHEMES["paper"]["re_number_density"]
    assert c.tank.dummy_layers == 3  # ceil(3.1) - 1


def test_int_accepted_for_float_and_name_defaults_to_file_stem(tmp_path):
    f = tmp_path / "my_case.toml"
    f.write_text(BASE_TOML.replace('name = "tiny"\n', "").replace("end = 0.1", "end = 1"))
    c = load_case(f)
    assert c.name == "my_case" and c.time.end == 1.0 and isinstance(c.time.end, float)


@pytest.mark.parametrize("name", ["dam_break", "hydrostatic_2d", "hydrostatic_3d"])
def test_shipped_cases_load(name):
    c = load_case(ROOT / "cases" / f"{name}.toml")
    assert c.time.dt <= c.max_stable_dt
    assert c.name == name


def test_dam_break_numbers():
    c = load_case(ROOT / "cases" / "dam_break.toml")
    assert c.l0 == 0.008 and c.fluid_height == pytest.approx(0.4)
    assert c.u_ref == pytest.approx(math.sqrt(2 * 9.81 * 0.4))
    assert c.max_stable_dt == pytest.approx(0.2 * 0.008 / math.sqrt(2 * 9.81 * 0.4))


# --- invalid input -----------------------------------------------------------------

def test_toml_syntax_error_names_file_and_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(BASE_TOML.replace("dt = 1e-3", "dt == 1e-3"))
    with pytest.raises(CaseError) as info:
        load_case(f)
    msg = str(info.value)
    assert msg.startswith(str(f)) and "TOML syntax error" in msg and "line 10" in msg


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="case file not found: nope.toml"):
        load_case("nope.toml")


def test_unknown_key_suggests_closest():
    msg = error_of(case_with(time__dtt=1e-3))
    assert "time.dtt = 0.001" in msg and "unknown key" in msg and "did you mean dt?" in msg


def test_unknown_key_from_another_section():
    msg = error_of(case_with(time__l0=0.01))
    assert "time.l0 = 0.01" in msg and "particles.l0" in msg


def test_unknown_section_suggests_closest():
    d = copy.deepcopy(BASE)
    d["tiem"] = {"end": 1.0}
    msg = error_of(d)
    assert "tiem = {end = 1.0}" in msg and "[time]" in msg


def test_unknown_material_key():
    d = copy.deepcopy(BASE)
    d["materials"]["water"]["densty"] = 1000.0
    msg = error_of(d)
    assert "materials.water.densty = 1000.0" in msg and "did you mean density?" in msg


def test_unknown_block_key():
    d = copy.deepcopy(BASE)
    d["geometry"]["block"][0]["materal"] = "water"
    msg = error_of(d)
    assert 'geometry.block[0].materal = "water"' in msg and "did you mean material?" in msg


@pytest.mark.parametrize("key, value, expect", [
    ("time__dt", "0.001", ['time.dt = "0.001"', "must be a number", "a string"]),
    ("time__end", True, ["time.end = true", "must be a number", "a boolean"]),
    ("particles__l0", False, ["particles.l0 = false", "must be a number"]),
    ("time__adaptive", 1, ["time.adaptive = 1", "must be true or false"]),
    ("geometry__tank__wall_layers", 1.5, ["geometry.tank.wall_layers = 1.5", "integer"]),
    ("geometry__tank__wall_layers", True, ["geometry.tank.wall_layers = true", "integer"]),
    ("case__dim", 4, ["case.dim = 4", "must be one of 2, 3"]),
    ("case__dim", 2.0, ["case.dim = 2.0", "must be an integer"]),
    ("scheme", {"preconditioner": "ilu"}, ['scheme.preconditioner = "ilu"', '"auto", "ic0", "jacobi", "amg"']),
    ("scheme", {"name": "papr"}, ['scheme.name = "papr"', 'did you mean paper']),
    ("output", {"fields": ["pressure", "presure"]},
     ["output.fields = ", '"presure" is not one of']),
    ("output", {"fields": "pressure"}, ['output.fields = "pressure"', "list of strings"]),
    ("geometry__tank__dummy_layers", "many", ['geometry.tank.dummy_layers = "many"', '"auto"']),
    ("physics", {"gravity": -9.81}, ["physics.gravity = -9.81", "must be a list of 2 numbers"]),
    ("geometry__tank__open_top", "yes", ['geometry.tank.open_top = "yes"', "true or false"]),
])
def test_wrong_types(key, value, expect):
    msg = error_of(case_with(**{key: value}))
    for e in expect:
        assert e in msg, msg


@pytest.mark.parametrize("l0", [0.0, -0.01])
def test_zero_or_negative_spacing(l0):
    msg = error_of(case_with(particles__l0=l0))
    assert f"particles.l0 = {l0!r}: must be > 0" in msg


@pytest.mark.parametrize("key, value, expect", [
    ("time__dt", -0.001, "time.dt = -0.001: must be > 0"),
    ("time__end", 0, "time.end = 0: must be > 0"),
    ("time__courant_max", 1.5, "time.courant_max = 1.5: must be in (0, 1]"),
    ("scheme", {"surface_beta": 1.0}, "scheme.surface_beta = 1.0: must be in (0, 1)"),
    ("scheme", {"re_laplacian": 0.9}, "scheme.re_laplacian = 0.9: must be > 1"),
    ("scheme", {"compressibility": -1e-9}, "scheme.compressibility = -1e-09: must be >= 0"),
    ("scheme", {"ppe_max_iterations": 0}, "scheme.ppe_max_iterations = 0: must be >= 1"),
    ("geometry__tank__wall_layers", 0, "geometry.tank.wall_layers = 0: must be >= 1"),
    ("time__dt", float("nan"), "time.dt = nan: must be a finite number"),
])
def test_out_of_range(key, value, expect):
    assert expect in error_of(case_with(**{key: value}))


def test_negative_density_and_viscosity():
    d = copy.deepcopy(BASE)
    d["materials"]["water"]["density"] = -1000
    assert "materials.water.density = -1000: must be > 0" in error_of(d)
    d = copy.deepcopy(BASE)
    d["materials"]["water"]["viscosity"] = -1e-6
    assert "materials.water.viscosity = -1e-06: must be >= 0" in error_of(d)


def test_missing_required_key_and_section():
    msg = error_of(case_with(particles__l0=None))
    assert "particles.l0 is missing" in msg and "required" in msg
    d = copy.deepcopy(BASE)
    del d["time"]
    assert "time is missing: required section [time]" in error_of(d)


@pytest.mark.parametrize("key, value, name", [
    ("geometry__tank__min", [0.0, 0.0, 0.0], "geometry.tank.min = [0.0, 0.0, 0.0]"),
    ("physics", {"gravity": [0.0, 0.0, -9.81]}, "physics.gravity = [0.0, 0.0, -9.81]"),
    ("geometry__block__0__velocity", [1.0], "geometry.block[0].velocity = [1.0]"),
])
def test_vector_of_wrong_length(key, value, name):
    msg = error_of(case_with(**{key: value}))
    assert name in msg and "must have 2 components (case.dim = 2)" in msg


def test_vector_with_non_number():
    msg = error_of(case_with(geometry__tank__max=[0.1, "0.1"]))
    assert 'geometry.tank.max = [0.1, "0.1"]' in msg and "finite numbers" in msg


def test_block_outside_tank():
    msg = error_of(case_with(geometry__block__0__max=[0.05, 0.12]))
    assert "geometry.block[0] = {min = [0.0, 0.0], max = [0.05, 0.12]}" in msg
    assert "outside the tank interior" in msg and "axis 1" in msg


def test_block_below_tank():
    msg = error_of(case_with(geometry__block__0__min=[0.0, -0.01]))
    assert "geometry.block[0]" in msg and "outside the tank" in msg


def test_overlapping_blocks():
    d = copy.deepcopy(BASE)
    d["geometry"]["block"].append({"material": "water", "min": [0.04, 0.0],
                                   "max": [0.08, 0.03]})
    msg = error_of(d)
    assert "geometry.block[1] = {min = [0.04, 0.0], max = [0.08, 0.03]}" in msg
    assert "overlaps geometry.block[0]" in msg


def test_touching_blocks_are_fine():
    d = copy.deepcopy(BASE)
    d["geometry"]["block"].append({"material": "water", "min": [0.05, 0.0],
                                   "max": [0.08, 0.03]})
    assert len(Case.from_dict(d).blocks) == 2


def test_unknown_material_suggests():
    msg = error_of(case_with(geometry__block__0__material="watr"))
    assert 'geometry.block[0].material = "watr": unknown material' in msg
    assert 'defined: "water"' in msg and "did you mean water?" in msg


def test_block_not_whole_number_of_l0():
    msg = error_of(case_with(geometry__block__0__max=[0.055, 0.05]))
    assert "geometry.block[0].max = [0.055, 0.05]" in msg
    assert "5.5 l0" in msg and "whole number of l0" in msg and "0.05 or 0.06" in msg


def test_tank_not_whole_number_of_l0():
    msg = error_of(case_with(geometry__tank__max=[0.105, 0.1]))
    assert "geometry.tank.max = [0.105, 0.1]" in msg and "whole number of l0" in msg


def test_inverted_boxes():
    msg = error_of(case_with(geometry__tank__max=[0.1, 0.0]))
    assert "geometry.tank.max = [0.1, 0.0]: must exceed geometry.tank.min" in msg
    msg = error_of(case_with(geometry__block__0__max=[0.0, 0.05]))
    assert "geometry.block[0].max = [0.0, 0.05]: must exceed" in msg


def test_block_must_be_array_of_tables():
    d = copy.deepcopy(BASE)
    d["geometry"]["block"] = d["geometry"]["block"][0]
    assert "write [[geometry.block]]" in error_of(d)


def test_no_materials():
    d = copy.deepcopy(BASE)
    d["materials"] = {}
    assert "materials = {}: define at least one" in error_of(d)


def test_courant_limit():
    # u_ref = sqrt(2 * 9.81 * 0.05) = 0.99 m/s; limit 0.2 * 0.01 / 0.99 = 2.02e-3 s
    msg = error_of(case_with(time__dt=3e-3))
    assert "time.dt = 0.003: breaks the Courant limit" in msg
    assert "time.courant_max = 0.2" in msg and "u_ref" in msg
    assert "largest allowed dt is 0.00201 s" in msg
    ok = Case.from_dict(case_with(time__dt=0.00201, output__interval=0.01))
    assert ok.time.dt <= ok.max_stable_dt


def test_courant_limit_waived_when_adaptive():
    c = Case.from_dict(case_with(time={"end": 0.1, "dt": 3e-3, "adaptive": True},
                                 output__interval=0.01))
    # no dt_max given: the steps may grow to the output interval, the
    # stability limits decide (docs/case-reference.md, time.dt_max)
    assert c.time.adaptive and c.time.dt_max == 0.01
    c = Case.from_dict(case_with(time={"end": 0.1, "dt": 3e-3, "adaptive": True,
                                       "dt_max": 4e-3}, output__interval=0.01))
    assert c.time.dt_max == 4e-3
    # an interval below the first step: dt_max is the step, not the interval
    c = Case.from_dict(case_with(time={"end": 0.1, "dt": 3e-3, "adaptive": True},
                                 output__interval=3e-3))
    assert c.time.dt_max == 3e-3


def test_adaptive_dt_outside_bounds():
    msg = error_of(case_with(time={"end": 0.1, "dt": 1e-3, "adaptive": True,
                                   "dt_max": 5e-4}))
    assert "time.dt = 0.001: must lie in [time.dt_min, time.dt_max]" in msg


def test_dt_min_above_dt_max():
    msg = error_of(case_with(time={"end": 0.1, "dt": 1e-3, "dt_min": 1e-2}))
    assert "time.dt_min = 0.01: must be <= time.dt_max" in msg


def test_end_override_is_validated():
    c = Case.from_dict(BASE, source=SRC)
    assert c.with_overrides(end=0.5).time.end == 0.5
    with pytest.raises(CaseError, match="time.end = -1.0: must be > 0"):
        c.with_overrides(end=-1.0)


@pytest.mark.parametrize("name", ["", "a/b", "../up"])
def test_case_name_must_be_plain(name):
    msg = error_of(case_with(case__name=name))
    assert f'case.name = "{name}"' in msg and "plain name" in msg


def test_every_param_documented():
    for p in P.PARAMS:
        assert p.doc, p.key
        assert p.describe_default()


# --- surface walls ---------------------------------------------------------------

def test_tank_walls_default_to_particles_and_surface_builds_none():
    from demps.geometry import KIND_FLUID, build_particles, tank_planes

    assert Case.from_dict(BASE, source=SRC).tank.walls == "particles"
    c = Case.from_dict(case_with(geometry__tank__walls="surface"), source=SRC)
    assert c.tank.surface_walls and c.tank.layers == 0
    p = build_particles(c)
    assert len(p.kind) == 25 and (p.kind == KIND_FLUID).all()
    assert Case.from_dict(c.resolved(), source=SRC).tank.walls == "surface"
    points, normals = tank_planes(c.tank.min, c.tank.max, c.tank.open_top)
    # floor and two side walls, normals into the tank
    assert normals.tolist() == [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]
    assert points.tolist() == [[0.0, 0.0], [0.1, 0.1], [0.0, 0.0]]


def test_tank_walls_bad_value_and_dem_frameworks_are_refused():
    msg = error_of(case_with(geometry__tank__walls="planes"))
    assert "geometry.tank.walls" in msg and "planes" in msg
    d = load_case(ROOT / "cases" / "mud_drop.toml").resolved()
    d["geometry"]["tank"]["walls"] = "surface"
    msg = error_of(d, source="cases/mud_drop.toml")
    assert "geometry.tank.walls" in msg and "DEM" in msg
