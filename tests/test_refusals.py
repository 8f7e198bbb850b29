"""Bad input and options that go together end in one clear line, before
anything runs: geometry overlaps, an output interval under the step, 64-bit
integers, the tank's layers blamed for their memory, a damaged frame given
to `demps plot`, `demps compare` ending before impact, plot and validate
options without the mode they apply to, --threads above the cores, and no
exception type name in any message. (The DEM's explicit-limit refusal is in
tests/test_dem.py.)"""

from __future__ import annotations

import copy
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))
    import demps

from demps import cli  # noqa: E402
from demps.case import Case, CaseError, load_case  # noqa: E402
from demps.compare import check_end, predicted_impact  # noqa: E402
from demps.geometry import KIND_SOLID, build_particles  # noqa: E402
from demps.params import LUMP_SPACING  # noqa: E402

SRC = "cases/x.toml"
MUD = "cases/mud_drop.toml"

#: The mud drop as a dict: water 7 cm deep, a 37-particle lump above it.
DROP = Case.from_dict(load_case(MUD).resolved(), source=SRC).resolved()


def error_of(d, source=SRC) -> str:
    with pytest.raises(CaseError) as e:
        Case.from_dict(d, source=source)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{source}: "), msg
    return msg


def with_lumps(*centres, side=4):
    d = copy.deepcopy(DROP)
    d["geometry"]["lump"] = [{"material": "mud", "center": list(c), "side": side}
                             for c in centres]
    return d


# --- 7. geometry overlaps ---------------------------------------------------------

def test_a_lump_inside_the_water_is_refused_naming_both_and_where():
    msg = error_of(with_lumps([0.39, 0.04]))
    assert msg.startswith(f"{SRC}: geometry.lump[0] = {{center = [0.39, 0.04], side = 4}}: "
                          f"overlaps geometry.block[0] [0, 0]..[0.78, 0.07] in "), msg
    # the lump's box (hexagon +- a/2) cut by the block: x 0.39 -+ 3.5 a, y up to 0.07
    a = LUMP_SPACING[2] * 0.01
    assert f"[{0.39 - 3.5 * a:.6g}, " in msg and ", 0.07]" in msg
    assert "split the water into blocks around it" in msg


def test_two_lumps_at_one_centre_are_refused():
    msg = error_of(with_lumps([0.39, 0.2], [0.39, 0.2]))
    assert "geometry.lump[1] = {center = [0.39, 0.2], side = 4}: overlaps geometry.lump[0]" \
        in msg


def test_lumps_and_blocks_that_only_touch_are_accepted():
    a = LUMP_SPACING[2] * 0.01
    # The lowest row's disks (diameter a) rest on the water surface y = 0.07:
    # the centre 3 a sqrt(3)/2 above that row, the row a/2 above 0.07.
    y = 0.07 + 0.5 * a + 3 * a * math.sqrt(3) / 2
    # Two hexagons side by side, their corner particles one spacing a apart.
    x2 = 0.39 + 7 * a
    case = Case.from_dict(with_lumps([0.39, y], [x2, y]), source=SRC)
    p = build_particles(case)
    mud = p.positions[p.material == list(case.materials).index("mud")]
    d = np.linalg.norm(mud[:37, None] - mud[None, 37:], axis=2)
    assert np.isclose(d.min(), a)  # they touch
    # A hair closer is an overlap.
    error_of(with_lumps([0.39, y], [x2 - 1e-4, y]))
    error_of(with_lumps([0.39, y - 1e-4]))


def test_a_lump_overlapping_a_solid_block_is_refused():
    d = with_lumps([0.39, 0.2])
    d["geometry"]["block"].append({"material": "mud", "min": [0.37, 0.15], "max": [0.41, 0.17]})
    msg = error_of(d)
    assert "geometry.lump[0]" in msg and "overlaps geometry.block[1] [0.37, 0.15]..[0.41, 0.17]" \
        in msg


def test_overlapping_blocks_name_where():
    d = copy.deepcopy(DROP)
    d["geometry"]["block"].append({"material": "water", "min": [0.5, 0.05], "max": [0.6, 0.1]})
    msg = error_of(d)
    assert "geometry.block[1] = {min = [0.5, 0.05], max = [0.6, 0.1]}: overlaps " \
           "geometry.block[0] [0, 0]..[0.78, 0.07] in [0.5, 0.05]..[0.6, 0.07]" in msg


def test_a_3d_lump_in_the_water_is_refused_and_the_shipped_3d_drop_loads():
    d = load_case("cases/mud_drop_3d.toml").resolved()
    d["geometry"]["lump"][0]["center"][2] = 0.06
    msg = error_of(d)
    assert "geometry.lump[0]" in msg and "overlaps geometry.block[0]" in msg


def test_water_built_around_a_solid_block_keeps_loading():
    # How a solid in water is built (nothing carves water around a shape):
    # the validation's blocks of water beside, under and over the solid.
    from demps.validation import solids
    for case, _ in (solids.falling_case(solids.FALLING_L0[0], "modern"),
                    solids.floating_case(solids.FLOATING_L0[0], "modern", gap=1)):
        p = build_particles(case)
        assert p.count(KIND_SOLID) > 0
        # every particle on its own lattice site: no two closer than l0
        sites = np.round(p.positions / case.l0 - 0.5).astype(np.int64)
        assert len(np.unique(sites, axis=0)) == p.n


def test_every_shipped_case_loads():
    for path in sorted((ROOT / "cases").glob("*.toml")):
        load_case(path)


# --- 8. values that used to fail far from their key ---------------------------------

def test_an_integer_beyond_64_bits_is_refused_by_its_key():
    d = copy.deepcopy(DROP)
    d["checkpoint"]["every_steps"] = 10 ** 20  # TOML reads any length; the core cannot
    msg = error_of(d)
    assert "checkpoint.every_steps = 100000000000000000000: is beyond the 64-bit integers" in msg


def test_too_many_wall_layers_blame_the_layers_not_l0():
    d = copy.deepcopy(DROP)
    d["geometry"]["tank"]["wall_layers"] = 100000
    msg = error_of(d)
    assert msg.startswith(f"{SRC}: geometry.tank.wall_layers = 100000: the tank's 100000 wall"), msg
    assert "particles.l0" not in msg
    d = copy.deepcopy(DROP)
    d["particles"]["l0"] = 1e-6  # many interior particles: l0 is to blame
    d["time"]["dt"] = 1e-9
    d["output"]["interval"] = 1.0
    assert error_of(d).startswith(f"{SRC}: particles.l0 = 1e-06: the case would hold")


def test_an_output_interval_under_the_step_is_refused_naming_both():
    d = copy.deepcopy(DROP)
    d["output"]["interval"] = 1e-4
    msg = error_of(d)
    assert "output.interval = 0.0001: is shorter than time.dt = 0.00025 s" in msg
    assert "set output.interval >= 0.00025 s or time.dt <= 0.0001 s" in msg
    d["output"]["interval"] = 2.5e-4  # one step per frame is fine
    Case.from_dict(d, source=SRC)


def test_a_derived_interval_under_the_step_says_where_it_came_from():
    d = copy.deepcopy(DROP)
    del d["output"]["interval"]
    d["time"]["end"] = 0.01  # interval 0.01/50 = 2e-4 < dt = 2.5e-4
    msg = error_of(d)
    assert "output.interval = 0.0002: is shorter than time.dt = 0.00025 s (derived: " \
           "time.end / 50 = 0.01 / 50)" in msg


def test_an_interval_under_the_adaptive_steps_largest_is_refused():
    d = load_case("cases/dam_break.toml").resolved()  # adaptive
    d["time"]["dt_max"] = 5e-4
    d["output"]["interval"] = 1e-4
    msg = error_of(d)
    assert "output.interval = 0.0001: is shorter than time.dt_max = 0.0005 s" in msg


def test_the_runs_steps_are_the_cases_when_the_interval_is_a_multiple():
    pytest.importorskip("demps._core")
    from demps import open_simulation
    case = load_case("cases/hydrostatic_2d.toml").with_overrides(end=0.004)
    sim = open_simulation(case)
    sim.advance(0.004)
    assert sim.step_count == 4  # dt = 1e-3: no step shortened


def test_a_truncated_frame_names_its_file(tmp_path, capsys):
    run = tmp_path / "run"
    (run / "frames").mkdir(parents=True)
    vtu = run / "frames" / "particles_000000.vtu"
    vtu.write_text('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid">\n<Unstructured')
    (run / "particles.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection"><Collection>'
        '<DataSet timestep="0.0" file="frames/particles_000000.vtu"/></Collection></VTKFile>\n')
    for target in (run, vtu):
        assert cli.main(["plot", str(target)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"demps: error: {vtu}: not a complete XML file") and \
            "\n" not in err and "ParseError" not in err, err
    (run / "particles.pvd").write_text('<?xml version="1.0"?>\n<VTKFile type="Coll')
    assert cli.main(["plot", str(run)]) == 2
    assert f"{run / 'particles.pvd'}: not a complete XML file" in capsys.readouterr().err


def test_compare_ending_before_impact_is_refused_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "cmp"
    # The mud drop: the lowest particle's edge 10 cm above the water, its
    # centre (what solid_metrics.csv measures) a/2 higher, at rest:
    # sqrt(2 x 0.10537 / 9.81) = 0.1466 s (measured: 0.1474 s, docs/guide.md).
    case = load_case(MUD)
    h = 0.10 + 0.5 * LUMP_SPACING[2] * 0.01
    assert predicted_impact(case) == pytest.approx(math.sqrt(2 * h / 9.81), rel=1e-3)
    assert cli.main(["compare", MUD, "--end", "0.1", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"demps: error: {MUD}: --end = 0.1: the runs would end before the "
                          f"first column of the figure, impact + 0.02 s (the solid reaches the "
                          f"still-water level at t = 0.1466 s in free fall;"), err
    # 0.1466 + 0.02 + one output interval 0.002
    assert "use --end >= 0.1686, or >= 0.2486 for every column" in err and "\n" not in err
    assert not out.exists()
    check_end(case.with_overrides(end=0.1686))  # the first column: accepted
    with pytest.raises(CaseError, match="time.end = 0.16:"):
        check_end(case.with_overrides(end=0.16))


def test_compare_impact_counts_the_initial_speed_and_a_solid_in_the_water():
    d = load_case(MUD).resolved()
    d["geometry"]["lump"][0]["velocity"] = [0.0, -1.0]
    h = 0.10 + 0.5 * LUMP_SPACING[2] * 0.01
    t = (math.sqrt(1.0 + 2 * 9.81 * h) - 1.0) / 9.81
    assert predicted_impact(Case.from_dict(d)) == pytest.approx(t, rel=1e-3)
    d["physics"]["gravity"] = [0.0, 0.0]
    d["geometry"]["lump"][0]["velocity"] = [0.0, 0.0]
    with pytest.raises(CaseError, match="no solid ever reaches the still-water level"):
        check_end(Case.from_dict(d))
    from demps.validation import solids
    case, _ = solids.floating_case(solids.FLOATING_L0[0], "modern")
    assert predicted_impact(case) == 0.0  # starts in the water


# --- 9. options that go together, --threads, the error handler -----------------------

@pytest.mark.parametrize("args, problem", [
    (["--times", "0.1"], "--times applies to --contacts only"),
    (["--fps", "5"], "--fps applies to --movie only"),
    (["--movie", "--times", "0.1"], "--times applies to --contacts only"),
    (["--probes", "--color", "speed"], "--color does not apply to --probes"),
    (["--contacts", "--frames", "last"], "--frames does not apply to --contacts"),
    (["--contacts", "--probes"], "not allowed with argument"),
    (["--movie", "--probes"], "not allowed with argument"),
])
def test_plot_options_without_their_mode_exit_2(tmp_path, capsys, args, problem):
    with pytest.raises(SystemExit) as e:
        cli.main(["plot", str(tmp_path), *args])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("demps plot: error: ") and problem in err[-1], err


@pytest.mark.parametrize("args, problem", [
    (["hydrostatic", "--coarse"], "--coarse applies to `validate solids`"),
    (["solids", "--resolutions", "30"], "--resolutions applies to"),
    (["dam_break", "--end", "1"], "--end applies to"),
])
def test_validate_options_the_validation_does_not_read_exit_2(capsys, args, problem):
    with pytest.raises(SystemExit) as e:
        cli.main(["validate", *args])
    assert e.value.code == 2
    assert problem in capsys.readouterr().err.strip().splitlines()[-1]


def test_threads_above_the_cores_are_capped_with_a_note(tmp_path, capsys, monkeypatch):
    seen = {}

    def fake_run(case, threads=None, **kw):
        seen["threads"] = threads

    monkeypatch.setattr(cli, "run_case", fake_run)
    cores = cli.available_cores()
    assert cli.main(["run", MUD, "--threads", str(cores + 998), "--out", str(tmp_path)]) == 0
    assert seen["threads"] == cores
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == (f"demps: note: --threads {cores + 998} is more than the {cores} cores "
                    f"available; using {cores}")
    assert cli.main(["run", MUD, "--threads", str(cores), "--out", str(tmp_path)]) == 0
    assert seen["threads"] == cores and capsys.readouterr().err == ""


def test_an_unexpected_error_is_one_line_without_its_type_name(monkeypatch, capsys):
    def boom(args):
        raise OverflowError("int too big to convert\nsecond line")

    monkeypatch.setattr(cli, "_cmd_info", boom)
    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    parser.commands["info"].set_defaults(func=boom)
    assert cli.main(["info", "x"]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == ("demps: error: internal error: int too big to convert; second line "
                    "(run with --debug for the traceback)")


def test_the_error_handler_prints_no_exception_type_names():
    src = (ROOT / "python" / "demps" / "cli.py").read_text()
    assert "type(e)" not in src and "__class__" not in src


def test_a_warning_is_printed_with_quiet_too(tmp_path, capsys):
    # A light rigid body on a dry floor (docs/physics.md §16.3): a caveat
    # about the results, which --quiet (no progress, no summary) must not hide.
    pytest.importorskip("demps._core")
    from demps import open_simulation
    from demps.case import Case
    l0 = 0.004
    case = Case.from_dict({
        "case": {"name": "dry_corner", "dim": 2, "framework": "rigid"}, "particles": {"l0": l0},
        "time": {"end": 2e-4, "dt": 1e-4}, "output": {"interval": 1e-4},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}, "block": {"density": 800.0, "phase": "solid"}},
        "geometry": {"tank": {"min": [0, 0], "max": [0.2, 0.2]},
                     "block": [{"material": "water", "min": [0.16, 0], "max": [0.2, 0.04]},
                               {"material": "block", "min": [0.02, 0], "max": [0.06, 0.02]}]}}, source="dry_corner")
    case = case.with_overrides(directory=str(tmp_path / "run"))
    open_simulation(case).run(quiet=True)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("demps: warning: the rigid body") \
        and "will not rise" in err[0], err
