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

from pathlib import Path

from .case import Case
from .checkpoint import CHECKPOINT_DIR, CheckpointError, latest_checkpoint, read_checkpoint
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
             quiet: bool = False) -> RunResult:
    """Run `case` to its time.end into its output.directory (`demps run`);
    a big case's set-up says when it starts and how long it took."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = open_simulation(case, threads=threads)
    return sim.run(progress=progress, quiet=quiet)


def resume_run(run_dir: str | Path, *, checkpoint: str | Path | None = None,
               end: float | None = None, threads: int | None = None, progress: bool = True,
               quiet: bool = False) -> RunResult:
    """Continue the run in `run_dir` from `checkpoint` (default: its newest
    resumable one) to `end` (default: the end the run was asked for); the
    output files continue where the checkpoint was taken. Returns the
    runner's RunResult."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(2, "no such run directory", str(run_dir))
    path = Path(checkpoint) if checkpoint is not None else latest_checkpoint(run_dir)
    if path is None:
        raise CheckpointError(f"{run_dir}: no checkpoint to resume from in "
                              f"{run_dir / CHECKPOINT_DIR}")
    ck = read_checkpoint(path)
    end = float(ck.run.get("end", ck.case["time"]["end"])) if end is None else float(end)
    if not end > ck.time:
        raise CheckpointError(f"{path}: the checkpoint is at t = {ck.time:.6g} s, the end "
                              f"{end:.6g} s is not after it (give a later --end)")
    case = Case.from_dict(ck.case, source=ck.case_source or str(path))
    case = case.with_overrides(end=end, directory=str(run_dir))
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = open_simulation(case, threads=threads)
    try:
        sim.restore({"core": ck.state, "front": ck.front})
    except ValueError as e:
        raise CheckpointError(f"{path}: does not fit its case: {e}") from None
    return run(sim, end=end, out_dir=run_dir, progress=progress, quiet=quiet, resume=ck)
