"""Running cases: open the simulation a case's framework asks for, run it,
resume a run from a checkpoint. `demps run`, `demps resume` and
`demps compare` (demps.compare) go through here.

The layers below know nothing of each other's callers: the storage modules
(demps.output, demps.checkpoint) only read and write, the run loop
(demps.runner) drives any `CoreRun`, and the simulations are built from a
case alone. Which simulation runs a framework is its `Engine`
(demps.frameworks).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .case import Case
from .checkpoint import (CHECKPOINT_DIR, Checkpoint, CheckpointError, case_differences,
                         case_fingerprint, list_checkpoints, read_checkpoint, step_of)
from .output import RunOutput, read_pvd
from .rundir import RunLock
from .dem_simulation import DemSimulation
from .frameworks import Engine
from .progress import setup_stage
from .runner import RunResult, run
from .simulation import CoreRun, Simulation

__all__ = ["SIMULATIONS", "open_simulation", "run_case", "resume_run"]

#: The simulation class of each engine.
SIMULATIONS: dict[Engine, type[CoreRun]] = {
    Engine.MPS: Simulation,
    Engine.DEM: DemSimulation,
}


def open_simulation(case: Case, *, threads: int | None = None) -> CoreRun:
    """The simulation class the case's framework asks for, built from `case`."""
    return SIMULATIONS[case.framework_spec.engine].from_case(case, threads=threads)


def run_case(case: Case, *, threads: int | None = None, progress: bool = True,
             quiet: bool = False, force: bool = False) -> RunResult:
    """Run `case` to its time.end into its output.directory (`demps run`);
    force: replace a run that is there (RunDirError otherwise). A big
    case's set-up says when it starts and how long it took."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = open_simulation(case, threads=threads)
    return sim.run(progress=progress, quiet=quiet, force=force)


def resume_run(run_dir: str | Path, *, checkpoint: str | Path | None = None,
               end: float | None = None, threads: int | None = None, progress: bool = True,
               quiet: bool = False) -> RunResult:
    """Continue the run in `run_dir` from `checkpoint` (default: its newest
    resumable one) to `end` (default: the end the run was asked for); the
    output files are cut back to what they held at the checkpoint and
    continue from there. Returns the runner's RunResult.

    The checkpoint must be whole (its checksum), belong to this run (its
    case fingerprint is run.json's) and the run directory must reach it
    (frames and CSV rows up to it): CheckpointError otherwise, naming the
    file and what differs. Without `checkpoint`, the newest one that
    passes is taken, and the newer ones that do not are reported."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(2, "no such run directory", str(run_dir))
    with RunLock(run_dir).acquire("resume") as lock:
        ck = _checkpoint_to_resume(run_dir, checkpoint)
        end = float(ck.run.get("end", ck.case["time"]["end"])) if end is None else float(end)
        if not end > ck.time:
            raise CheckpointError(f"{ck.path}: the checkpoint is at t = {ck.time:.6g} s, the end "
                                  f"{end:.6g} s is not after it (give a later --end)")
        case = Case.from_dict(ck.case, source=ck.case_source or str(ck.path))
        case = case.with_overrides(end=end, directory=str(run_dir))
        with setup_stage(case.name, case.estimated_particles, quiet=quiet):
            sim = open_simulation(case, threads=threads)
        try:
            sim.restore({"core": ck.state, "front": ck.front})
        except ValueError as e:
            raise CheckpointError(f"{ck.path}: does not fit its case: {e}") from None
        _drop_later_checkpoints(run_dir, ck)
        return run(sim, end=end, out_dir=run_dir, progress=progress, quiet=quiet, resume=ck,
                   lock=lock)


def _checkpoint_to_resume(run_dir: Path, given: str | Path | None) -> Checkpoint:
    """The checkpoint to resume run_dir from (see resume_run)."""
    expected = _run_identity(run_dir)
    if given is not None:
        ck = read_checkpoint(given)
        _check_belongs(ck, run_dir, expected)
        _check_reached(ck, run_dir)
        return ck
    found = list_checkpoints(run_dir)
    if not found:
        raise CheckpointError(f"{run_dir}: no checkpoint to resume from in "
                              f"{run_dir / CHECKPOINT_DIR} (a run stopped before its first "
                              f"one: start it again with `demps run --force`)")
    skipped = []
    for path in reversed(found):
        try:
            ck = read_checkpoint(path)
            _check_belongs(ck, run_dir, expected)
            _check_reached(ck, run_dir)
        except CheckpointError as e:
            skipped.append(str(e))
            continue
        for why in skipped:  # said also with --quiet: a damaged file is news
            print(f"demps: warning: skipped {why}", file=sys.stderr, flush=True)
        return ck
    raise CheckpointError(skipped[0] + (f" (and {len(skipped) - 1} older checkpoint(s) "
                                        f"cannot be used either)" if len(skipped) > 1 else ""))


def _run_identity(run_dir: Path) -> dict | None:
    """What run.json says the run is: fingerprint, dimension, particles,
    name, case (None without a readable run.json)."""
    try:
        info = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
        case = info["case"]
        return {"fingerprint": info.get("fingerprint") or case_fingerprint(case),
                "dim": case.get("case", {}).get("dim"), "name": case.get("case", {}).get("name"),
                "num_particles": info.get("num_particles"), "case": case}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _check_belongs(ck: Checkpoint, run_dir: Path, expected: dict | None) -> None:
    if expected is None or ck.fingerprint == expected["fingerprint"]:
        return
    ck_case = ck.case.get("case", {}) if isinstance(ck.case.get("case"), dict) else {}
    mine = (ck_case.get("dim"), ck.attrs.get("num_particles"))
    theirs = (expected["dim"], expected["num_particles"])
    if mine != theirs:
        raise CheckpointError(
            f"{ck.path}: belongs to a {mine[0]}D case with {_count(mine[1])} particles "
            f"({ck_case.get('name', '?')}); the run in {run_dir} is {theirs[0]}D with "
            f"{_count(theirs[1])} ({expected['name']})")
    keys = case_differences(ck.case, expected["case"])
    raise CheckpointError(f"{ck.path}: belongs to another case than the run in {run_dir} "
                          f"(run.json): they differ in {', '.join(keys) or 'their fingerprint'}")


def _count(n) -> str:
    return f"{n:,}".replace(",", " ") if isinstance(n, int) else str(n)


def _check_reached(ck: Checkpoint, run_dir: Path) -> None:
    """The run directory holds the outputs up to the checkpoint (a file cut
    short, by a crash of the machine say, would leave a gap)."""
    if not ck.outputs:
        raise CheckpointError(f"{ck.path}: records no outputs (not written by `demps run`)")
    for name, size in ck.outputs.items():
        if name == "frames":
            pvd = run_dir / RunOutput.PVD_NAME
            have = len(read_pvd(pvd)) if pvd.is_file() else 0
            if have < int(size):
                raise CheckpointError(f"{ck.path}: the run directory does not reach it: "
                                      f"{pvd.name} lists {have} frames, {size} when it was taken")
            continue
        have = (run_dir / name).stat().st_size if (run_dir / name).is_file() else 0
        if have < int(size):
            raise CheckpointError(f"{ck.path}: the run directory does not reach it: {name} "
                                  f"holds {have} bytes, {size} when it was taken")


def _drop_later_checkpoints(run_dir: Path, ck: Checkpoint) -> None:
    """The resumable checkpoints after `ck`: states of the run past the
    point it goes on from (it writes them again)."""
    for p in list_checkpoints(run_dir):
        if step_of(p) > ck.step and p.resolve() != ck.path.resolve():
            p.unlink(missing_ok=True)
