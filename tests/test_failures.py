"""A run that fails stops with one line saying what, where and when, exits 1,
and leaves failure.json and a checkpoint of the state it failed in."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from demps.checkpoint import list_checkpoints, read_checkpoint

pytest.importorskip("demps._core")

ROOT = Path(__file__).resolve().parents[1]
MUD = ROOT / "cases" / "mud_drop.toml"


def _edit(src: Path, dst: Path, section: str, line: str) -> Path:
    """The case file with `line` added at the top of [section]."""
    text = src.read_text()
    head = f"\n[{section}]\n"
    if head in text:
        text = text.replace(head, f"{head}{line}\n", 1)
    else:
        text = text.replace("\n[time]\n", f"{head}{line}\n\n[time]\n", 1)
    dst.write_text(text)
    return dst


def check_failure_report(run: Path, what: str) -> dict:
    report = json.loads((run / "failure.json").read_text())
    assert report["what"] == what
    assert report["step"] >= 1 and report["time"] > 0
    ck = read_checkpoint(run / report["checkpoint"])
    # The state the run failed in: after the failing step, or before it
    # where the step's pressure solve failed (the core undoes that step).
    assert ck.kind == "failure" and ck.step == report["checkpoint_step"]
    undone = {"ppe_not_converged": {1}, "nan": {0, 1}}.get(what, {0})
    assert report["step"] - ck.step in undone
    assert json.loads((run / "run.json").read_text())["status"] == "failed"
    return report


# (section, line added, what, words of the message)
CLI_FAILURES = [
    ("scheme", "ppe_max_iterations = 1", "ppe_not_converged",
     "the pressure solve did not converge"),
    ("dem", "max_overlap = 0.001", "dem_overlap",
     "overlap by"),
]


@pytest.mark.parametrize("section,line,what,words", CLI_FAILURES, ids=[f[2] for f in CLI_FAILURES])
def test_a_failing_run_stops_with_one_line_failure_json_and_a_checkpoint(tmp_path, section, line,
                                                                       what, words):
    case = _edit(MUD, tmp_path / "case.toml", section, line)
    run = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(case), "--out", str(run),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    report = check_failure_report(run, what)
    assert r.stderr.startswith(f"demps: error: simulation failed: step {report['step']}, t = ")
    assert words in r.stderr and str(run / "failure.json") in r.stderr
    assert report["message"] in r.stderr
    if what == "dem_overlap":
        # At the impact, not before: the lump falls 10 cm first.
        assert report["time"] > 0.14 and len(report["position"]) == 2
        assert report["resume_from"] is None or report["resume_from"].startswith("checkpoints/")


def _inject(case_path: Path, out: Path, particle: int, velocity) -> tuple:
    """A mud drop whose particle `particle` gets `velocity` before the run."""
    from demps.case import load_case
    from demps import open_simulation

    sim = open_simulation(load_case(case_path).with_overrides(end=0.01, directory=str(out)))
    st = sim.state()
    storage = int(np.flatnonzero(st["core"]["particles.id"] == particle)[0])
    st["core"]["particles.velocity"][storage] = velocity
    sim.restore(st)
    return sim


@pytest.mark.parametrize("velocity,what,field", [
    ((np.nan, 0.0), "nan", "non-finite position"),
    ((2000.0, 0.0), "outside_domain", "left the tank"),
    ((20.0, 0.0), "courant", "exceeds the limit 0.2"),
])
def test_nan_a_particle_through_a_wall_and_courant_are_caught_at_their_step(tmp_path, velocity,
                                                                             what, field):
    from demps import SimulationError
    from demps.runner import run

    out = tmp_path / "run"
    sim = _inject(MUD, out, 100, velocity)
    with pytest.raises(SimulationError) as e:
        run(sim, out_dir=out, quiet=True)
    assert e.value.what == what and e.value.step == 1
    # The NaN spreads to the neighbours within the step (viscosity), and the
    # fast particle's collisions throw others too: the first one in storage
    # order is named, with where it is.
    assert e.value.particle is not None and len(e.value.position) == 2
    if what == "outside_domain":
        x, y = e.value.position
        assert not (-0.02 <= x <= 0.80 and -0.02 <= y)
    assert str(e.value).startswith("step 1, t = 0.000250 s: ") and field in str(e.value)
    report = check_failure_report(out, what)
    assert report["particle"] == e.value.particle and report["message"] == str(e.value)
    assert len(report["position"]) == 2
    assert e.value.failure_json == str(out / "failure.json")


def test_a_run_that_succeeds_after_a_failure_removes_the_old_report(tmp_path):
    from demps.case import load_case
    from demps import open_simulation

    out = tmp_path / "run"
    out.mkdir()
    (out / "failure.json").write_text("{}")
    case = load_case(MUD).with_overrides(end=0.005, directory=str(out))
    with pytest.raises(ValueError, match="holds the output of a run already"):
        open_simulation(case).run(quiet=True)
    open_simulation(case).run(quiet=True, force=True)
    assert not (out / "failure.json").exists()
    # the newest two of the checkpoints at t = 0, 2, 4 ms and at the end
    assert [read_checkpoint(p).kind for p in list_checkpoints(out)] == ["output", "end"]
