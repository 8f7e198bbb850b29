"""A run directory is one run's: the lock, no overwrite without --force
(and then only demps's own files go), checkpoints verified (checksum, case
fingerprint), a full disk leaves run.json "failed", no temporaries, and a
resumable run; `demps info` tells a live run from a killed one."""
from __future__ import annotations

import errno
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from demps.case import load_case
from demps.checkpoint import list_checkpoints, read_checkpoint
from demps.orchestrate import open_simulation, resume_run
from demps.rundir import LOCK_NAME, RunLock, own_files
from test_kill_resume import assert_same_files

pytest.importorskip("demps._core")

ROOT = Path(__file__).resolve().parents[1]
MUD = "cases/mud_drop.toml"


def demps(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "demps", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("demps: error: "), r.stderr
    return r.stderr


def test_a_second_run_into_a_busy_directory_is_refused_naming_it_and_the_owner(tmp_path):
    run = tmp_path / "run"
    first = subprocess.Popen([sys.executable, "-m", "demps", "run", MUD, "--end", "0.25",
                              "--out", str(run), "--quiet"], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (run / "diagnostics.csv").is_file():
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        for args in (("run", MUD, "--end", "0.02", "--out", run, "--force"),
                     ("resume", run)):
            err = one_line_error(demps(*args))
            assert f"{run}: in use by pid {first.pid}" in err, err
        info = demps("info", run).stdout
        assert f"running (pid {first.pid}" in info, info
        # run.json follows the checkpoints at most once a second: on a loaded
        # machine the first update can come after the checks above
        while json.loads((run / "run.json").read_text()).get("steps", 0) == 0:
            assert first.poll() is None and time.monotonic() < deadline + 60
            time.sleep(0.05)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    # The kill left run.json "running" and the lock file, but no lock.
    assert json.loads((run / "run.json").read_text())["status"] == "running"
    assert (run / LOCK_NAME).is_file() and not RunLock.is_held(run)
    info = demps("info", run).stdout
    assert "stopped without a word" in info and f"demps resume {run}" in info
    # run.json follows the checkpoints (once a second): it says about how
    # far the killed run got.
    ck = read_checkpoint(list_checkpoints(run)[-1])
    progress = next(ln for ln in info.splitlines() if ln.startswith("progress"))
    steps, frames = (int(progress.split(f" {w},")[0].split()[-1]) for w in ("steps", "frames"))
    assert 0 < steps <= ck.step and 0 < frames <= ck.outputs["frames"], (progress, ck.step)
    r = demps("resume", run, "--end", f"{ck.time + 0.01:.4f}", "--quiet")
    assert r.returncode == 0, r.stderr


def test_an_existing_run_is_replaced_only_with_force_and_foreign_files_stay(tmp_path):
    run = tmp_path / "run"
    assert demps("run", MUD, "--end", "0.01", "--out", run, "--quiet").returncode == 0
    before = {p: p.read_bytes() for p in own_files(run)}
    err = one_line_error(demps("run", MUD, "--end", "0.005", "--out", run, "--quiet"))
    assert f"{run}: holds a completed run already" in err and "--force" in err
    assert {p: p.read_bytes() for p in own_files(run)} == before, "the refusal touched files"
    foreign = [run / "notes.txt", run / "frames" / "particles_1.vtu",
               run / "frames" / "mine.vtu", run / "checkpoints" / "step_7.h5.bak",
               run / "checkpoints" / "keep.h5", run / "plots" / "x.png"]
    for p in foreign:
        p.parent.mkdir(exist_ok=True)
        p.write_text("not demps's")
    r = demps("run", MUD, "--end", "0.005", "--out", run, "--quiet", "--force")
    assert r.returncode == 0, r.stderr
    assert all(p.read_text() == "not demps's" for p in foreign)
    frames = sorted(p.name for p in (run / "frames").glob("particles_??????.vtu"))
    assert frames == [f"particles_{k:06d}.vtu" for k in range(4)]  # t = 0, 2, 4, 5 ms
    assert read_checkpoint(list_checkpoints(run)[-1]).step == 20
    assert all(read_checkpoint(p).step <= 20 for p in list_checkpoints(run))


def test_resume_refuses_a_checkpoint_of_another_case_naming_what_differs(tmp_path):
    two, three, soft = tmp_path / "two", tmp_path / "three", tmp_path / "soft"
    assert demps("run", MUD, "--end", "0.01", "--out", two, "--quiet").returncode == 0
    assert demps("run", "cases/mud_drop_3d.toml", "--end", "0.002", "--out", three,
                 "--quiet").returncode == 0
    run_json = (two / "run.json").read_bytes()
    frames = sorted(p.name for p in (two / "frames").iterdir())
    ck3 = list_checkpoints(three)[-1]
    err = one_line_error(demps("resume", two, "--from", ck3, "--end", "0.02"))
    assert (f"{ck3}: belongs to a 3D case with 15 729 particles (mud_drop_3d); the run in "
            f"{two} is 2D with 1 207 (mud_drop)") in err, err
    # Same dimension and particles, other physics.
    d = load_case(ROOT / MUD).with_overrides(end=0.01, directory=str(soft)).resolved()
    d["physics"]["gravity"] = [0.0, -9.0]
    from demps.case import Case

    open_simulation(Case.from_dict(d, source=str(ROOT / MUD))).run(quiet=True)
    cks = list_checkpoints(soft)[-1]
    err = one_line_error(demps("resume", two, "--from", cks, "--end", "0.02"))
    assert f"{cks}: belongs to another case than the run in {two}" in err
    assert "physics.gravity" in err, err
    assert (two / "run.json").read_bytes() == run_json
    assert sorted(p.name for p in (two / "frames").iterdir()) == frames


def _zero_middle(path: Path, n: int = 4096) -> None:
    b = bytearray(path.read_bytes())
    m = len(b) // 2
    b[m:m + n] = bytes(n)
    path.write_bytes(bytes(b))


def test_a_damaged_checkpoint_is_refused_and_resume_falls_back_to_the_one_before(tmp_path):
    ref, run = tmp_path / "ref", tmp_path / "run"
    assert demps("run", MUD, "--end", "0.03", "--out", ref, "--quiet").returncode == 0
    assert demps("run", MUD, "--end", "0.02", "--out", run, "--quiet").returncode == 0
    newest, older = list_checkpoints(run)[-1], list_checkpoints(run)[-2]
    older_step = read_checkpoint(older).step
    _zero_middle(newest)
    err = one_line_error(demps("resume", run, "--from", newest, "--end", "0.03"))
    assert f"{newest}: damaged: its contents do not match their checksum" in err \
        or f"{newest}: unreadable checkpoint" in err, err
    r = demps("resume", run, "--end", "0.03", "--quiet")
    assert r.returncode == 0, r.stderr
    assert f"demps: warning: skipped {newest}: " in r.stderr
    resumed = json.loads((run / "run.json").read_text())["resumed_from"]
    assert [r["step"] for r in resumed] == [older_step]  # it went on from the older one
    assert_same_files(ref, run)


def test_an_old_checkpoint_without_a_checksum_is_refused(tmp_path):
    import h5py

    run = tmp_path / "run"
    assert demps("run", MUD, "--end", "0.005", "--out", run, "--quiet").returncode == 0
    ck = list_checkpoints(run)[-1]
    with h5py.File(ck, "a") as f:
        f.attrs["format_version"] = 1
        del f.attrs["checksum"]
    err = one_line_error(demps("resume", run, "--from", ck, "--end", "0.01"))
    assert "without a checksum, so it cannot be verified" in err


class _Disk:
    """A disk that fills up: files opened for writing through `open` take
    `room` bytes in all, then a write stores what fits and fails with ENOSPC."""

    def __init__(self, room: int):
        self.room = room
        self.full = False

    def open(self, file, mode="r", *args, **kwargs):
        f = open(file, mode, *args, **kwargs)
        if not any(c in mode for c in "wax+"):
            return f
        disk, real_write = self, f.write

        def write(data):
            n = len(data)
            if n > disk.room:
                real_write(data[:disk.room])
                disk.room, disk.full = 0, True
                raise OSError(errno.ENOSPC, "No space left on device")
            disk.room -= n
            return real_write(data)

        f.write = write
        return f


def test_a_full_disk_fails_the_run_naming_the_file_and_the_run_resumes_exactly(tmp_path,
                                                                              monkeypatch):
    import demps.output
    import demps.rundir

    ref, run = tmp_path / "ref", tmp_path / "run"
    case = load_case(ROOT / MUD).with_overrides(end=0.03)
    open_simulation(case.with_overrides(directory=str(ref))).run(quiet=True)
    disk = _Disk(room=200_000)  # under half of the 460 kB the run writes (frames, rows, .pvd)
    for module in (demps.output, demps.rundir):
        monkeypatch.setattr(module, "open", disk.open, raising=False)
    with pytest.raises(OSError) as e:
        open_simulation(case.with_overrides(directory=str(run))).run(quiet=True)
    assert disk.full and e.value.errno == errno.ENOSPC
    assert e.value.filename and Path(e.value.filename).parent in (run, run / "frames"), e.value
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "failed" and "No space left on device" in info["error"]
    assert not [p for p in run.rglob("*.tmp")], "temporaries left behind"
    for module in (demps.output, demps.rundir):
        monkeypatch.delattr(module, "open")
    # The space is back: the run resumes from its last output time, and
    # ends with the files of the run that had room throughout.
    for p in list_checkpoints(run, failures=True):
        p.unlink()  # the failure checkpoint: for inspection, not in the reference
    resume_run(run, quiet=True)
    assert_same_files(ref, run)


def test_a_full_disk_through_the_command_line_is_one_line_naming_the_file(tmp_path):
    """The same through `demps run` (the writer fails in the child)."""
    run = tmp_path / "run"
    code = ("import errno, sys, demps.output as o, builtins\n"
            "real = builtins.open\n"
            "def full(file, mode='r', *a, **k):\n"
            "    if 'a' in mode and str(file).endswith('solid_metrics.csv'):\n"
            "        raise OSError(errno.ENOSPC, 'No space left on device')\n"
            "    return real(file, mode, *a, **k)\n"
            "o.open = full\n"
            "from demps.cli import main\n"
            f"sys.exit(main(['run', {MUD!r}, '--end', '0.01', '--out', {str(run)!r}, '--quiet']))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode != 0 and r.stderr.count("\n") == 1, r.stderr
    assert f"No space left on device: {run / 'solid_metrics.csv'}" in r.stderr, r.stderr
    assert json.loads((run / "run.json").read_text())["status"] == "failed"
    # The output time it failed in was undone: as many frames as rows.
    rows = (run / "diagnostics.csv").read_text().count("\n") - 1
    assert rows == len(list((run / "frames").glob("particles_*.vtu")))
    assert not [p for p in run.rglob("*.tmp")]
