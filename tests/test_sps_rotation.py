"""The SPS eddy viscosity (docs/physics.md §21) and the grains' rotation
felt by the water (§16.8): the fast subset of `demps validate sps` and
`demps validate couette`, the keys and their errors, the compare variant,
and runs with each switch on that resume bit for bit."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

pytest.importorskip("demps._core")

from demps.case import Case, CaseError, load_case  # noqa: E402
from demps.compare import MODELS, variant_case  # noqa: E402
from demps.simulation import Simulation  # noqa: E402
from demps.validation import couette, turbulence  # noqa: E402

from test_checkpoint import _run_then_resume, case_with_checkpoints  # noqa: E402

MUD_DROP = ROOT / "cases" / "mud_drop.toml"
DAM_BREAK = ROOT / "cases" / "dam_break.toml"


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("flow", ["rotation", "translation", "shear"])
def test_the_eddy_viscosity_is_exact_on_disordered_particles(dim, flow):
    r = turbulence.measure(dim, flow)
    assert r.particles >= 25
    if flow == "translation":
        assert r.max_error == 0.0
    else:
        assert r.relative < 1e-12


def test_the_sps_channel_meets_its_mixing_length_profile_and_converges():
    coarse, fine = (turbulence.measure_channel(rows) for rows in turbulence.CHANNEL_ROWS)
    assert coarse.l2_error < 0.02 and fine.l2_error < 0.005 and fine.l2_error < 0.4 * coarse.l2_error
    # The model matters here: the peak is a quarter of the laminar one and
    # nu_t is several times nu next to the walls.
    assert fine.u_max < 0.3 * fine.u_laminar and fine.wall_ratio > 2.0


def test_couette_with_the_rotation_coupling_meets_the_targets_and_without_it_not():
    on, off = couette.measure(20, True), couette.measure(20, False)
    assert on.l2_error < couette.PROFILE_TOLERANCE
    assert abs(on.profile_torque_error) < couette.TORQUE_TOLERANCE
    assert off.l2_error > couette.PROFILE_TOLERANCE
    assert abs(off.profile_torque_error) > abs(on.profile_torque_error)


def test_the_switches_default_off_and_reach_the_core():
    case = load_case(MUD_DROP)
    assert case.dem.rotation_coupling is False
    assert case.sim_params()["turbulence"] == "none"
    on = case.with_overrides(keys={"dem.rotation_coupling": True,
                                   "scheme.turbulence": "sps"})
    assert on.dem.rotation_coupling and on.resolved()["dem"]["rotation_coupling"] is True
    s = Simulation.from_case(on)
    assert s.core.rotation_coupling is True
    s.advance(0.005)
    assert np.all(np.isfinite(s.velocities()))
    assert Simulation.from_case(case).core.rotation_coupling is False


@pytest.mark.parametrize("key,value,text", [
    ("scheme.turbulence", "les", "scheme.turbulence"),
    ("scheme.sps_smagorinsky", -0.1, "scheme.sps_smagorinsky"),
    ("scheme.sps_filter_width", 0.0, "scheme.sps_filter_width"),
    ("dem.rotation_coupling", "yes", "dem.rotation_coupling"),
])
def test_bad_values_are_refused_by_name(key, value, text):
    with pytest.raises(CaseError, match=text.replace(".", r"\.")):
        load_case(MUD_DROP).with_overrides(keys={key: value})


def test_sps_changes_a_dam_break_and_spins_no_still_water():
    # A still tank: u = 0 to the bit at the start, so nu_t = 0 and the
    # first step is the step without the model, bit for bit.
    d = load_case(DAM_BREAK).resolved()
    runs = {}
    for model in ("none", "sps"):
        d["scheme"]["turbulence"] = model
        s = Simulation.from_case(Case.from_dict(d, source=str(DAM_BREAK)))
        s.step()
        first = s.velocities().copy()
        s.advance(0.05)
        runs[model] = (first, s.velocities())
    assert np.array_equal(runs["none"][0], runs["sps"][0])
    assert not np.array_equal(runs["none"][1], runs["sps"][1])


def test_compare_runs_the_mud_drop_with_the_coupling_as_a_row_of_its_own(tmp_path):
    assert "dem-mps+spin" in MODELS
    c = variant_case(load_case(MUD_DROP), "dem-mps+spin", tmp_path)
    assert c.framework == "dem-mps" and c.dem.rotation_coupling
    assert Path(c.output.directory) == tmp_path / "dem-mps+spin"
    plain = variant_case(load_case(MUD_DROP), "dem-mps", tmp_path)
    assert not plain.dem.rotation_coupling


@pytest.mark.parametrize("path,scheme,keys,end,every,at", [
    ("cases/dam_break.toml", {"turbulence": "sps"}, None, 0.1, 25, 50),
    ("cases/mud_drop.toml", None, {"dem.rotation_coupling": True}, 0.16, 100, 600),
], ids=["dam_break-sps", "mud_drop-rotation"])
def test_a_run_with_a_switch_on_resumes_bit_for_bit(tmp_path, path, scheme, keys, end, every, at):
    case = case_with_checkpoints(path, every, end=end, out=tmp_path / "a", scheme=scheme)
    if keys:
        case = case.with_overrides(keys=keys)
    _run_then_resume(case, at)


@pytest.mark.parametrize("framework", ["two-fluid", "dem-mps", "rigid", "mixture"])
def test_sps_runs_in_every_framework_and_changes_a_moving_flow(framework):
    # The mud drop's lump 1 cm above the water, through impact: the model
    # acts (the runs differ from the runs without it) and stays finite.
    runs = {}
    for model in ("none", "sps"):
        d = load_case(MUD_DROP).with_overrides(framework=framework).resolved()
        d["scheme"]["turbulence"] = model
        d["geometry"]["lump"][0]["center"] = [0.39, 0.07 + 0.01 + 0.0054 + 0.0279]
        s = Simulation.from_case(Case.from_dict(d, source=str(MUD_DROP)))
        s.advance(0.06)
        runs[model] = s.velocities()
        assert np.all(np.isfinite(runs[model]))
    assert not np.array_equal(runs["none"], runs["sps"])
