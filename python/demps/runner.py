"""The run loop: advance the core from output time to output time.

Python sees the particles once per output interval (docs/architecture.md). Between
output times it calls `advance(t_out, max_wall_seconds=0.5)` repeatedly so the
progress bar refreshes about twice a second however slow a step is. A frame
and a diagnostics row are written at every output time, t = start included,
and the last one lands exactly on `end`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import sys
import time as _time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from ._version import __version__
from .checkpoint import Checkpointer, latest_checkpoint
from .native import core_version, is_simulation_error
from .output import RunOutput, write_json
from .progress import format_duration, make_reporter

__all__ = ["RunResult", "output_times", "run"]

#: wall-clock budget of one `advance` call: the progress refresh period
REFRESH_SECONDS = 0.5


@dataclass
class RunResult:
    out_dir: str
    status: str
    time: float
    steps: int
    frames: int
    wall_seconds: float
    steps_per_second: float
    particle_steps_per_second: float
    ppe_iterations_max: int
    ppe_iterations_total: int


def output_times(t0: float, end: float, interval: float) -> list[float]:
    """Output times after t0: multiples of interval (computed, not summed, so
    they do not drift) below end, then end itself."""
    eps = 1e-9 * interval
    k = math.floor(t0 / interval + 1e-9) + 1
    times = []
    while k * interval < end - eps:
        times.append(k * interval)
        k += 1
    if end > t0 + eps:
        times.append(end)
    return times


def _now() -> str:
    return datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")


def run(sim, *, end: float | None = None, out_dir: str | Path | None = None,
        progress: bool = True, quiet: bool = False, stream=None,
        resume=None) -> RunResult:
    """Run `sim` (a demps.Simulation or DemSimulation: a `CoreRun`) to `end`
    writing its output directory.

    end: default the case's time.end; out_dir: default output.directory.
    progress: bar on a terminal (lines otherwise); False: lines; quiet: no
    progress and no summary (warnings still go to stderr). resume: the demps.checkpoint.Checkpoint
    that `sim` was restored from; the output directory's files then continue
    from its time. Checkpoints are written as [checkpoint] asks, at the end,
    on Ctrl-C (KeyboardInterrupt propagates) and on a failure, which also
    writes failure.json and propagates (as _core.SimulationError) after
    run.json records status "failed".
    """
    case = sim.case
    spec = case.framework_spec
    end = case.time.end if end is None else float(end)
    t0 = sim.time
    out = RunOutput(out_dir if out_dir is not None else case.output.directory,
                    case.output.fields, columns=sim.diagnostics_columns,
                    contacts=spec.contacts, solids=spec.solid_metrics, grains=spec.dry,
                    probes=sim.probe_columns, bodies=sim.body_columns,
                    resume_at=None if resume is None else t0)
    (out.dir / FAILURE_JSON).unlink(missing_ok=True)
    warnings = sim.warnings()
    for w in warnings:  # also with quiet: a caveat about the results, not progress
        print(f"demps: warning: {w}", file=sys.stderr, flush=True)
    source, copy = Path(case.source), out.dir / "case.toml"
    if resume is None and source.is_file() and not (copy.exists() and copy.samefile(source)):
        shutil.copyfile(source, copy)

    n = sim.num_particles
    before = dict(resume.run) if resume is not None else {}
    info = {
        "status": "running",
        "error": None,
        "demps_version": __version__,
        "core_version": core_version(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "case_file": case.source,
        "case": case.resolved(),
        "num_particles": n,
        "counts": {k: int(v) for k, v in
                   zip(("fluid", "wall", "dummy", "lost", "solid"),
                       (sim.particles.count(i) for i in range(5)))},
        "initial_bonds": int(sim.initial_bonds),
        "start_time": before.get("start_time", _now()),
        "end_time": None,
        "sim_time_start": before.get("sim_time_start", t0),
        "sim_time_end": t0,
        "sim_time_requested": end,
        "wall_seconds": 0.0,
        "steps": 0,
        "steps_per_second": 0.0,
        "particle_steps_per_second": 0.0,
        "ppe_iterations_max": 0,
        "ppe_iterations_total": 0,
        "ppe_fallbacks": 0,
        "frames": 0,
        "checkpoint": None,
        "resumed_from": [] if resume is None else [*json.loads(before.get("resumed_from", "[]")), {
            "checkpoint": str(resume.path), "time": t0, "step": resume.step, "at": _now()}],
        "warnings": warnings,
    }
    out.write_run_json(info)

    step0 = sim.step_count
    ppe_max = int(before.get("ppe_iterations_max", 0))
    ppe_total = int(before.get("ppe_iterations_total", 0))
    fallbacks = int(before.get("ppe_fallbacks", 0))
    wall_before = float(before.get("wall_seconds", 0.0))
    reporter = make_reporter(t0, end, progress=progress, quiet=quiet, stream=stream)
    wall0 = _time.perf_counter()
    ckpt = Checkpointer(out.dir, case.checkpoint, _time.perf_counter, sim.step_count)

    def counters() -> dict:
        wall = wall_before + _time.perf_counter() - wall0
        return {"end": end, "steps": sim.step_count, "ppe_iterations_max": ppe_max,
                "ppe_iterations_total": ppe_total, "ppe_fallbacks": fallbacks,
                "wall_seconds": wall, "frames": out.frames,
                "start_time": info["start_time"], "sim_time_start": info["sim_time_start"],
                "resumed_from": json.dumps(info["resumed_from"])}

    def checkpoint(kind: str) -> Path:
        path = ckpt.write(sim, kind, counters())
        info["checkpoint"] = os.path.relpath(path, out.dir)
        return path

    def collect_broken() -> None:
        """Bonds broken since the last collection, into broken_bonds.csv, and
        the probe and body rows of the steps since, into probes.csv and
        bodies.csv (before any checkpoint, so that a resumed run's files
        hold every step up to the checkpoint)."""
        if spec.contacts:
            out.write_broken(sim.take_broken())
        out.write_probes(sim.take_probe_rows())
        out.write_bodies(sim.take_body_rows())

    def write_outputs() -> None:
        out.write_frame(sim)
        out.write_diagnostics(sim.diagnostics())
        out.write_solid_metrics(sim)

    def frame_due() -> bool:
        """The core stands at an output time whose frame is not written yet."""
        at_output = ((resume is None and sim.time == t0)
                     or _is_output_time(sim.time, case.output.interval, sim.dt))
        return at_output and not out.has_frame_at(sim.time)

    status, error = "failed", None
    try:
        if resume is None:
            write_outputs()
        for t_out in output_times(t0, end, case.output.interval):
            while sim.time < t_out - 1e-9 * sim.dt:
                chunk = sim.advance(t_out, max_wall_seconds=REFRESH_SECONDS,
                                    max_steps=ckpt.steps_to_next(sim.step_count))
                ppe_total += int(chunk.get("ppe_iterations_total", 0))
                ppe_max = max(ppe_max, int(chunk.get("ppe_iterations_max", 0)))
                fallbacks += int(chunk.get("ppe_fallbacks", 0))
                reporter.update(sim.time, chunk, sim.step_count)
                collect_broken()
                if not chunk.get("steps", 0):
                    break  # the core made no progress: do not spin
                if sim.time < t_out - 1e-9 * sim.dt and ckpt.due(sim.step_count):
                    checkpoint("periodic")
            write_outputs()
            if ckpt.due(sim.step_count):
                checkpoint("periodic")
        checkpoint("end")
        status = "completed"
    except KeyboardInterrupt as e:
        status, error = "interrupted", "interrupted by the user"
        collect_broken()
        # Interrupted between reaching an output time and writing it: write
        # it now, as the resumed run starts after the checkpoint's time.
        if frame_due():
            write_outputs()
        checkpoint("interrupt")
        e.run_dir = str(out.dir)
        raise
    except BaseException as e:
        error = f"{type(e).__name__}: {e}"
        try:
            collect_broken()  # the bonds that broke before the failure
        except Exception:  # noqa: BLE001 - the failure report comes first
            pass
        _report_failure(e, sim, out.dir, checkpoint)
        raise
    finally:
        reporter.close()
        wall = wall_before + _time.perf_counter() - wall0
        steps = sim.step_count  # the core's count: also a chunk that failed half-way
        run_steps = steps - step0
        this_wall = _time.perf_counter() - wall0
        info.update(
            status=status, error=error, end_time=_now(), sim_time_end=sim.time,
            wall_seconds=wall, steps=steps,
            steps_per_second=run_steps / this_wall if this_wall > 0 else 0.0,
            particle_steps_per_second=run_steps * n / this_wall if this_wall > 0 else 0.0,
            ppe_iterations_max=ppe_max, ppe_iterations_total=ppe_total,
            ppe_fallbacks=fallbacks, frames=out.frames,
        )
        try:
            out.write_run_json(info)
        except OSError as e:
            if status == "completed":
                raise
            # A full disk must not hide why the run stopped.
            print(f"demps: warning: could not write run.json: {e}", file=sys.stderr)

    result = RunResult(out_dir=str(out.dir), status=status, time=sim.time, steps=steps,
                       frames=out.frames, wall_seconds=info["wall_seconds"],
                       steps_per_second=info["steps_per_second"],
                       particle_steps_per_second=info["particle_steps_per_second"],
                       ppe_iterations_max=ppe_max, ppe_iterations_total=ppe_total)
    if not quiet:
        print(summary_text(result, n), file=sys.stdout, flush=True)
    return result


def _is_output_time(t: float, interval: float, dt: float) -> bool:
    """t is one of the output times k * interval (as the loop reaches them)."""
    k = round(t / interval)
    return k > 0 and abs(t - k * interval) <= 1e-9 * max(interval, dt)


#: What a failed run leaves next to run.json (demps.runner._report_failure).
FAILURE_JSON = "failure.json"


def _report_failure(e: BaseException, sim, run_dir: Path, checkpoint) -> None:
    """failure.json and a checkpoint of the state the run failed in; the
    file's path is attached to the exception as `failure_json`."""
    ck = None
    try:
        ck = os.path.relpath(checkpoint("failure"), run_dir)
    except Exception as ce:  # noqa: BLE001 - report the failure even if this fails
        ck = f"not written: {type(ce).__name__}: {ce}"
    last = latest_checkpoint(run_dir)
    simulated = is_simulation_error(e)
    report = {
        "what": getattr(e, "what", None) if simulated else "internal",
        "message": str(e) if simulated else f"{type(e).__name__}: {e}",
        "step": getattr(e, "step", None) if simulated else sim.step_count,
        "time": getattr(e, "time", None) if simulated else sim.time,
        "particle": getattr(e, "particle", None),
        "position": getattr(e, "position", None),
        "checkpoint": ck,
        # Steps done in the checkpointed state: the failing step's number, or
        # one less where the core undid a step whose pressure solve failed.
        "checkpoint_step": sim.step_count,
        "resume_from": None if last is None else os.path.relpath(last, run_dir),
        "case_file": sim.case.source,
        "created": _now(),
    }
    path = run_dir / FAILURE_JSON
    try:
        write_json(path, report)
        e.failure_json = str(path)
    except OSError as we:  # a full disk must not hide the failure itself
        print(f"demps: warning: could not write {path}: {we}", file=sys.stderr)
    except AttributeError:
        pass


def summary_text(r: RunResult, num_particles: int) -> str:
    return (f"demps: {r.status}: t = {r.time:.6g} s, {r.steps} steps in "
            f"{format_duration(r.wall_seconds)} ({r.steps_per_second:.1f} steps/s, "
            f"{r.particle_steps_per_second:.3g} particle-steps/s, {num_particles} particles), "
            f"max PPE iterations {r.ppe_iterations_max}, {r.frames} frames in {r.out_dir}")
