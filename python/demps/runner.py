"""The run loop: advance the core from output time to output time.

Python sees the particles once per output interval (DESIGN §4). Between
output times it calls `advance(t_out, max_wall_seconds=0.5)` repeatedly so the
progress bar refreshes about twice a second however slow a step is. A frame
and a diagnostics row are written at every output time, t = start included,
and the last one lands exactly on `end`.
"""

from __future__ import annotations

import math
import platform
import shutil
import sys
import time as _time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from .native import core_version
from .output import RunOutput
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
        progress: bool = True, quiet: bool = False, stream=None) -> RunResult:
    """Run `sim` (a demps.Simulation) to `end` writing its output directory.

    end: default the case's time.end; out_dir: default output.directory.
    progress: bar on a terminal (lines otherwise); False: lines; quiet: no
    output on the console at all. Physics failures propagate (as
    _core.SimulationError) after run.json records status "failed".
    """
    from . import __version__

    case = sim.case
    end = case.time.end if end is None else float(end)
    from .output import DIAGNOSTICS_COLUMNS

    dem = getattr(sim, "has_contacts", False)
    out = RunOutput(out_dir if out_dir is not None else case.output.directory,
                    case.output.fields,
                    columns=getattr(sim, "diagnostics_columns", DIAGNOSTICS_COLUMNS),
                    contacts=dem, solids=case.has_solids)
    warnings = sim.warnings() if hasattr(sim, "warnings") else []
    if not quiet:
        for w in warnings:
            print(f"demps: warning: {w}", file=sys.stderr, flush=True)
    source, copy = Path(case.source), out.dir / "case.toml"
    if source.is_file() and not (copy.exists() and copy.samefile(source)):
        shutil.copyfile(source, copy)

    t0 = sim.time
    n = sim.num_particles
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
        "initial_bonds": int(getattr(sim, "initial_bonds", 0)),
        "start_time": _now(),
        "end_time": None,
        "sim_time_start": t0,
        "sim_time_end": t0,
        "wall_seconds": 0.0,
        "steps": 0,
        "steps_per_second": 0.0,
        "particle_steps_per_second": 0.0,
        "ppe_iterations_max": 0,
        "ppe_iterations_total": 0,
        "frames": 0,
        "warnings": warnings,
    }
    out.write_run_json(info)

    steps = ppe_max = ppe_total = 0
    reporter = make_reporter(t0, end, progress=progress, quiet=quiet, stream=stream)
    wall0 = _time.perf_counter()
    status, error = "failed", None
    try:
        out.write_frame(sim)
        out.write_diagnostics(sim.diagnostics())
        out.write_solid_metrics(sim)
        for t_out in output_times(t0, end, case.output.interval):
            while sim.time < t_out - 1e-9 * sim.dt:
                chunk = sim.advance(t_out, max_wall_seconds=REFRESH_SECONDS)
                steps += int(chunk.get("steps", 0))
                ppe_total += int(chunk.get("ppe_iterations_total", 0))
                ppe_max = max(ppe_max, int(chunk.get("ppe_iterations_max", 0)))
                reporter.update(sim.time, chunk, steps)
                if dem:
                    out.write_broken(sim.take_broken())
                if not chunk.get("steps", 0):
                    break  # the core made no progress: do not spin
            out.write_frame(sim)
            out.write_diagnostics(sim.diagnostics())
            out.write_solid_metrics(sim)
        status = "completed"
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted by the user"
        raise
    except BaseException as e:
        error = f"{type(e).__name__}: {e}"
        raise
    finally:
        reporter.close()
        wall = _time.perf_counter() - wall0
        info.update(
            status=status, error=error, end_time=_now(), sim_time_end=sim.time,
            wall_seconds=wall, steps=steps,
            steps_per_second=steps / wall if wall > 0 else 0.0,
            particle_steps_per_second=steps * n / wall if wall > 0 else 0.0,
            ppe_iterations_max=ppe_max, ppe_iterations_total=ppe_total, frames=out.frames,
        )
        out.write_run_json(info)

    result = RunResult(out_dir=str(out.dir), status=status, time=sim.time, steps=steps,
                       frames=out.frames, wall_seconds=info["wall_seconds"],
                       steps_per_second=info["steps_per_second"],
                       particle_steps_per_second=info["particle_steps_per_second"],
                       ppe_iterations_max=ppe_max, ppe_iterations_total=ppe_total)
    if not quiet:
        print(summary_text(result, n), file=sys.stdout, flush=True)
    return result


def summary_text(r: RunResult, num_particles: int) -> str:
    return (f"demps: {r.status}: t = {r.time:.6g} s, {r.steps} steps in "
            f"{format_duration(r.wall_seconds)} ({r.steps_per_second:.1f} steps/s, "
            f"{r.particle_steps_per_second:.3g} particle-steps/s, {num_particles} particles), "
            f"max PPE iterations {r.ppe_iterations_max}, {r.frames} frames in {r.out_dir}")
