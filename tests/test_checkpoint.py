"""Checkpoints and resume: a run resumed from a checkpoint repeats the
uninterrupted run bit for bit (state arrays, frames, CSV files), in every
framework, also after a SIGKILL at an arbitrary instant; bad checkpoints
are refused with one clear line."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from demps.case import Case, load_case
from demps.checkpoint import list_checkpoints, read_checkpoint, write_checkpoint
from demps.orchestrate import resume_run
from demps.output import read_pvd, read_vtu

pytest.importorskip("demps._core")

ROOT = Path(__file__).resolve().parents[1]


def case_with_checkpoints(path: str, every_steps: int, *, framework: str | None = None,
                          end: float, out: Path, scheme: dict | None = None,
                          probes: list | None = None) -> Case:
    d = load_case(ROOT / path).with_overrides(framework=framework).resolved()
    d["scheme"].update(scheme or {})
    if probes is not None:
        d["probes"] = probes
    d["checkpoint"] = {"every_steps": every_steps, "keep": 100, "every_wall_seconds": 0.0}
    d["time"]["end"] = end
    d["output"]["directory"] = str(out)
    return Case.from_dict(d, source=str(ROOT / path))


def assert_same_runs(a: Path, b: Path) -> None:
    """Two run directories hold the same results, bit for bit."""
    ka, kb = read_checkpoint(list_checkpoints(a)[-1]), read_checkpoint(list_checkpoints(b)[-1])
    assert ka.step == kb.step and ka.kind == kb.kind == "end"
    assert sorted(ka.state) == sorted(kb.state)
    differ = [k for k in ka.state if not np.array_equal(ka.state[k], kb.state[k])]
    assert not differ, f"state arrays differ: {differ}"
    fa, fb = read_pvd(a / "particles.pvd"), read_pvd(b / "particles.pvd")
    assert [t for t, _ in fa] == [t for t, _ in fb]
    for (_, pa), (_, pb) in zip(fa, fb):
        va, vb = read_vtu(pa), read_vtu(pb)
        assert np.array_equal(va.points, vb.points)
        for k in va.point_data:
            assert np.array_equal(va.point_data[k], vb.point_data[k]), (pa.name, k)
    for name in ("diagnostics.csv", "broken_bonds.csv", "solid_metrics.csv", "probes.csv",
                 "bodies.csv"):
        if (a / name).exists():
            assert (a / name).read_text() == (b / name).read_text(), name


# (case file, framework, end, checkpoint every, resume from step): each
# resumes after the interesting part has begun (impact, broken bonds, a
# changing adaptive dt).
RUNS = [
    ("cases/mud_drop.toml", "dem-mps", 0.16, 100, 600),
    # a bond breaks in the first sub-step after step 845: it must be written once
    ("cases/mud_drop.toml", "dem-mps", 0.22, 65, 845),
    ("cases/mud_drop.toml", "two-fluid", 0.16, 100, 600),
    ("cases/mud_drop.toml", "rigid", 0.16, 100, 600),
    # the Bingham mud: the implicit viscous solve at every step after impact
    ("cases/mud_drop.toml", "mixture", 0.16, 100, 600),
    ("cases/dem_lump_drop.toml", None, 0.2, 1000, 3000),
    # 77 adaptive steps to 0.1 s
    ("cases/dam_break.toml", None, 0.1, 25, 50),
]


@pytest.mark.parametrize("path,framework,end,every,at", RUNS,
                         ids=[f"{Path(r[0]).stem}-{r[1] or 'own'}" for r in RUNS])
def test_a_resumed_run_repeats_the_uninterrupted_one_bit_for_bit(tmp_path, path, framework,
                                                                  end, every, at):
    a = tmp_path / "a"
    _run_then_resume(case_with_checkpoints(path, every, framework=framework, end=end, out=a), at)
    if framework == "dem-mps":
        k = read_checkpoint(next(p for p in list_checkpoints(a) if read_checkpoint(p).step == at))
        assert k.state["dem.contact_bonded"].sum() < 90, "resumed after bonds broke"


def test_a_run_resumed_between_two_amg_rebuilds_repeats_the_uninterrupted_one(tmp_path):
    # The checkpoint at step 50 falls in the middle of a kept hierarchy's
    # 7 steps: the resumed run must rebuild that hierarchy from the matrix
    # the checkpoint saved, not from the matrix of step 50.
    a = tmp_path / "a"
    case = case_with_checkpoints("cases/dam_break.toml", 25, end=0.1, out=a,
                                 scheme={"preconditioner": "amg", "amg_rebuild_interval": 7})
    _run_then_resume(case, 50)
    k = read_checkpoint(next(p for p in list_checkpoints(a) if read_checkpoint(p).step == 50))
    assert 0 < int(k.state["ppe.amg.age"]) < 7
    assert k.state["ppe.amg.matrix_val"].size > 0


def test_a_resumed_run_continues_probes_csv_with_every_step_once(tmp_path):
    # probes.csv has one row per step: the resumed run drops the rows the
    # stopped run wrote after the checkpoint and writes them again, the
    # same bits (checked by assert_same_runs), none missing, none twice.
    a = tmp_path / "a"
    probes = [{"name": "corner", "kind": "pressure", "position": [0.0, 0.0]},
              {"name": "front", "kind": "gauge", "x": 0.3}]
    _run_then_resume(case_with_checkpoints("cases/dam_break.toml", 25, end=0.1, out=a,
                                           probes=probes), 50)
    for run in (a, tmp_path / "b"):
        rows = np.genfromtxt(run / "probes.csv", delimiter=",", names=True)
        assert len(rows) == read_checkpoint(list_checkpoints(run)[-1]).step
        assert np.all(np.diff(rows["time"]) > 0)
        assert not np.isnan(rows["corner"]).any()


def test_a_rigid_run_writes_bodies_csv_one_row_per_body_and_step(tmp_path):
    # (the resumed rigid run of RUNS checks its bits across a resume)
    case = case_with_checkpoints("cases/mud_drop.toml", 0, framework="rigid", end=0.02,
                                 out=tmp_path / "r")
    from demps import open_simulation

    sim = open_simulation(case)
    sim.run(quiet=True)
    rows = np.genfromtxt(tmp_path / "r" / "bodies.csv", delimiter=",", names=True)
    assert rows.dtype.names == ("time", "body", "x", "y", "vx", "vy", "angle", "omega",
                                "fx", "fy", "torque")
    assert len(rows) == sim.step_count * len(sim.core.rigid_bodies())
    last = sim.core.rigid_bodies()[0]
    assert rows["x"][-1] == last["centroid"][0] and rows["fy"][-1] == last["force"][1]


def _run_then_resume(case: Case, at: int) -> None:
    """Run `case` (checkpoints in its output directory a), copy a to b as a
    kill right after the checkpoint at step `at` leaves it, resume b and
    compare it with a."""
    from demps import open_simulation

    a = Path(case.output.directory)
    open_simulation(case).run(quiet=True)
    steps = [read_checkpoint(p).step for p in list_checkpoints(a)]
    assert at in steps and steps[-1] > at
    # b: the run as a kill right after the checkpoint at `at` leaves it,
    # with the output that the killed run wrote later still there.
    b = a.parent / "b"
    shutil.copytree(a, b)
    for p in list_checkpoints(b):
        if read_checkpoint(p).step > at:
            p.unlink()
    resume_run(b, quiet=True)
    assert_same_runs(a, b)


def _with_checkpoint_section(src: Path, dst: Path, section: str) -> Path:
    text = src.read_text()
    dst.write_text(text.replace("\n[time]", f"\n[checkpoint]\n{section}\n\n[time]", 1))
    return dst


def test_a_run_killed_at_any_instant_resumes_from_its_last_complete_checkpoint(tmp_path):
    case = _with_checkpoint_section(ROOT / "cases/mud_drop.toml", tmp_path / "mud.toml",
                                    "every_steps = 40\nkeep = 3")
    cli = [sys.executable, "-m", "demps"]
    ref = tmp_path / "ref"
    r = subprocess.run([*cli, "run", str(case), "--end", "0.18", "--out", str(ref), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    run = tmp_path / "killed"
    p = subprocess.Popen([*cli, "run", str(case), "--end", "0.18", "--out", str(run), "--quiet"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    # Kill it after bonds began to break (the checkpoint at step 600 exists)
    # while it writes the next checkpoint if the poll catches that (its .tmp
    # file exists for a few ms), else at whatever instant the poll ends.
    while not list((run / "checkpoints").glob("step_00000600.*")):
        assert p.poll() is None and time.monotonic() < deadline, "the run ended before the kill"
        time.sleep(0.005)
    spin = time.monotonic() + 1.0
    while not list((run / "checkpoints").glob("*.tmp")) and time.monotonic() < spin:
        pass
    p.send_signal(signal.SIGKILL)
    p.wait()
    left = list_checkpoints(run)
    assert 1 <= len(left) <= 3 + 1  # keep = 3 (+1 written before the old one is pruned)
    for ck in left:  # every checkpoint there is complete
        read_checkpoint(ck)
    r = subprocess.run([*cli, "resume", str(run), "--quiet"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert_same_runs(ref, run)


def test_resume_refuses_what_it_cannot_continue_with_one_line(tmp_path):
    from demps import open_simulation

    cli = [sys.executable, "-m", "demps", "resume"]

    def resume(*args):
        r = subprocess.run([*cli, *map(str, args)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, (r.returncode, r.stderr)
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("demps: error: "), r.stderr
        assert "Traceback" not in r.stderr
        return r.stderr

    assert "no such run directory" in resume(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    assert "no checkpoint to resume from" in resume(tmp_path / "empty")
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    (tmp_path / "empty" / "checkpoints").mkdir()
    assert "unreadable checkpoint" in resume(tmp_path / "empty", "--from", junk)
    # A checkpoint of one case does not fit another: the rigid framework has
    # no DEM arrays.
    run = tmp_path / "mud"
    open_simulation(case_with_checkpoints("cases/mud_drop.toml", 0, end=0.01, out=run)).run(
        quiet=True)
    ck = list_checkpoints(run)[-1]
    assert "the end 0.01 s is not after it" in resume(run)
    # A damaged file is refused by its checksum, naming it.
    with h5py.File(ck, "a") as f:
        del f["state/dem.contact_key"]
    err = resume(run, "--from", ck, "--end", "0.02")
    assert f"{ck}: damaged: its contents do not match their checksum" in err
    # With the checksum made to fit, the core names the array that is missing.
    restamp(ck)
    err = resume(run, "--from", ck, "--end", "0.02")
    assert "checkpoint.dem.contact_key: is missing" in err and str(ck) in err
    # A checkpoint without an attribute, or with a damaged case.
    with h5py.File(ck, "a") as f:
        del f.attrs["kind"]
    restamp(ck)
    err = resume(run, "--from", ck, "--end", "0.02")
    assert "unreadable checkpoint (missing: " in err and "kind" in err and "KeyError" not in err
    with h5py.File(ck, "a") as f:
        f.attrs["kind"] = "end"
        del f["case"]
        f["case"] = "{not json"
    err = resume(run, "--from", ck, "--end", "0.02")
    assert "unreadable checkpoint (not valid JSON: " in err and "JSONDecodeError" not in err
    # An HDF5 file that is not a checkpoint.
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1
    assert "not a demps checkpoint" in resume(run, "--from", other, "--end", "0.02")


def restamp(path: Path) -> None:
    """Give a checkpoint edited by a test the checksum of its new contents."""
    from demps.checkpoint import _checksum

    with h5py.File(path, "a") as f:
        attrs = {k: v for k, v in f.attrs.items()}
        case = f["case"][()]
        case = case.decode() if isinstance(case, bytes) else str(case)
        state = {k: np.array(v[()]) for k, v in f["state"].items()}
        groups = [dict(f[g].attrs) if g in f else {} for g in ("front", "run", "outputs")]
        f.attrs["checksum"] = _checksum(attrs, case, state, *groups)


def test_a_checkpoint_write_leaves_the_previous_one_when_it_cannot_finish(tmp_path,
                                                                           monkeypatch):
    """A write that dies half-way (here: an error inside the HDF5 writer)
    leaves only a .tmp file, which no reader lists."""
    from demps import open_simulation

    run = tmp_path / "r"
    sim = open_simulation(case_with_checkpoints("cases/mud_drop.toml", 0, end=0.005, out=run))
    sim.run(quiet=True)
    before = list_checkpoints(run)
    assert before
    monkeypatch.setattr(type(sim), "state", lambda self: {"core": {"x": object()}, "front": {}})
    for packed in (False, True):
        with pytest.raises(TypeError):
            write_checkpoint(run, sim, kind="periodic", run={}, packed=packed)
    assert list_checkpoints(run) == before
    assert not [p.name for p in (run / "checkpoints").iterdir() if p.suffix == ".tmp"]
    read_checkpoint(before[0])
    assert os.path.getsize(before[0]) > 0


def test_a_new_run_in_an_old_run_directory_needs_force_and_drops_the_old_checkpoints(tmp_path):
    from demps import open_simulation

    run = tmp_path / "r"
    long = case_with_checkpoints("cases/mud_drop.toml", 10, end=0.01, out=run)
    open_simulation(long).run(quiet=True)
    assert read_checkpoint(list_checkpoints(run)[-1]).step == 40
    short = case_with_checkpoints("cases/mud_drop.toml", 0, end=0.005, out=run)
    with pytest.raises(ValueError, match="holds a completed run already"):
        open_simulation(short).run(quiet=True)
    open_simulation(short).run(quiet=True, force=True)
    assert read_checkpoint(list_checkpoints(run)[-1]).step == 20
    assert all(read_checkpoint(p).step <= 20 for p in list_checkpoints(run))


def test_an_interrupt_between_a_chunk_and_its_frame_loses_no_frame(tmp_path, monkeypatch):
    """Ctrl-C right after the core reached an output time, before the frame
    of that time was written: the resumed run writes it."""
    from demps import open_simulation
    from demps.output import RunOutput

    a, b = tmp_path / "a", tmp_path / "b"
    open_simulation(case_with_checkpoints("cases/mud_drop.toml", 0, end=0.012, out=a)).run(
        quiet=True)
    real, calls = RunOutput.write_frame, []

    def interrupted(self, sim):
        calls.append(sim.time)
        if len(calls) == 4:  # t = 0.006: the chunk landed there, the frame is next
            raise KeyboardInterrupt
        return real(self, sim)

    monkeypatch.setattr(RunOutput, "write_frame", interrupted)
    sim = open_simulation(case_with_checkpoints("cases/mud_drop.toml", 0, end=0.012, out=b))
    with pytest.raises(KeyboardInterrupt):
        sim.run(quiet=True)
    monkeypatch.setattr(RunOutput, "write_frame", real)
    assert read_checkpoint(list_checkpoints(b)[-1]).kind == "interrupt"
    resume_run(b, quiet=True)
    assert_same_runs(a, b)
