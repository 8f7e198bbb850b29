"""Pressure noise of still water against the time step.

A still tank (cases/hydrostatic_2d.toml) is run at fixed time steps
(adaptive off) with one scheme variant at a time, and every step after the
start-up transient (t >= settle) is sampled, so that a noise that lives for
one step is seen. Of the fluid particles deeper than `depth_l0` spacings
below the still-water level H (h = H - z > depth_l0 l0), it measures:

* the fraction reading p <= 0, over all particles of all steps sampled
  (a particle that deep should carry at least rho g depth_l0 l0);
* the step's mean pressure against the mean of rho g h of the same
  particles: its largest and its rms relative deviation over the steps;
* the largest and mean PPE iterations of those steps.

A scheme whose source grows as 1/dt^2 (a fixed density error turned into
pressure over one step) reads worse at the smaller step; a dt-independent
source reads the same at both (docs/physics.md §14.9).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..case import Case, tomllib  # tomli before Python 3.11
from ..geometry import KIND_FLUID
from ..progress import make_reporter, setup_stage
from ..simulation import Simulation

#: The time steps of the table [s]: the case's own 1e-3 s is the stability
#: limit of `paper`; these two are 5 and 25 times below the Courant bound.
TIME_STEPS = (2.5e-4, 5e-5)
#: Simulated time [s]; the second half is measured.
END = 0.6


@dataclass
class NoiseResult:
    label: str
    dt: float
    end: float
    settle: float
    steps: int
    #: Particle-steps measured (deep particles times steps sampled).
    samples: int
    nonpositive_fraction: float
    mean_max_deviation: float
    mean_rms_deviation: float
    #: The time-mean of the step means over rho g h (1: hydrostatic on average).
    mean_ratio: float
    iterations_max: int
    iterations_mean: float


def still_tank(path: str | Path, scheme: dict, dt: float, end: float) -> Case:
    """The case at `path` with `scheme` as its [scheme] section, a fixed
    time step `dt` and end time `end`."""
    d = tomllib.loads(Path(path).read_text())
    d["scheme"] = dict(scheme)
    d.setdefault("time", {})
    d["time"].update({"dt": dt, "end": end, "adaptive": False})
    return Case.from_dict(d, source=str(path))


class _StepTally:
    """Steps taken one by one, reported like an `advance` chunk about twice
    a second (a report per step would cost more than a small tank's step)."""

    PERIOD = 0.5  # s of wall time between reports

    def __init__(self):
        self._t0, self._steps = _time.perf_counter(), 0

    def step(self, sim, stats: dict, reporter) -> None:
        self._steps += 1
        wall = _time.perf_counter() - self._t0
        if wall >= self.PERIOD:
            reporter.update(sim.time, {"last": stats, "steps": self._steps, "wall_seconds": wall},
                            sim.step_count)
            self._t0, self._steps = _time.perf_counter(), 0


def measure(case: Case, label: str, *, settle: float, depth_l0: float = 3.0,
            threads: int | None = None, quiet: bool = False) -> NoiseResult:
    """Run `case` step by step to its end and sample every step after
    `settle` (see the module docstring); progress unless quiet."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    reporter = make_reporter(sim.time, case.time.end, quiet=quiet)
    tally = _StepTally()
    fluid = sim.kind() == KIND_FLUID
    up = case.dim - 1
    rho = sim.density()[fluid]
    g = float(np.linalg.norm(case.gravity))
    level = case.tank.min[up] + case.fluid_height
    end, dt = case.time.end, case.time.dt
    nonpos, count, steps = 0, 0, 0
    ratios, iters = [], []
    while sim.time < end - 0.5 * dt:
        s = sim.step()
        steps += 1
        tally.step(sim, s, reporter)
        if sim.time < settle - 1e-12:
            continue
        h = level - sim.positions()[fluid][:, up]
        deep = h > depth_l0 * case.l0
        p = sim.pressure()[fluid][deep]
        nonpos += int(np.count_nonzero(p <= 0.0))
        count += p.size
        ratios.append(float(p.mean() / (rho[deep] * g * h[deep]).mean()))
        iters.append(int(s["ppe_iterations"]))
    reporter.close()
    dev = np.array(ratios) - 1.0
    return NoiseResult(
        label=label, dt=dt, end=end, settle=settle, steps=steps, samples=count,
        nonpositive_fraction=nonpos / max(count, 1),
        mean_max_deviation=float(np.abs(dev).max()), mean_rms_deviation=float(math.sqrt((dev ** 2).mean())),
        mean_ratio=float(np.mean(ratios)), iterations_max=max(iters), iterations_mean=float(np.mean(iters)))


#: The variants of the table, one change at a time: (label, [scheme] section).
#: `modern` and `paper` are the presets; the others name what they change.
def variants() -> list[tuple[str, dict]]:
    before = {"source_time_scale": 0.0, "compressibility": 0.0}
    return [
        ("paper", {"name": "paper"}),
        ("paper, source_time_scale = 1e-3 s", {"name": "paper", "source_time_scale": 1e-3}),
        ("modern before (source_time_scale = 0, compressibility = 0)", {"name": "modern", **before}),
        ("modern, compressibility = 0 (tau only)", {"name": "modern", "compressibility": 0.0}),
        ("modern, source_time_scale = 0 (alpha p/dt^2, gamma/dt^2)", {"name": "modern", "source_time_scale": 0.0}),
        ("modern, source = ecs, compressibility = 0 (ECS only)", {"name": "modern", "source": "ecs", **before}),
        ("modern, source = ecs (ECS + alpha p/tau^2)", {"name": "modern", "source": "ecs"}),
        ("modern, laplacian = higher_order (HL)", {"name": "modern", "laplacian": "higher_order"}),
        ("modern, gradient_correction = false", {"name": "modern", "gradient_correction": False}),
        ("modern", {"name": "modern"}),
    ]


def table(results: list[NoiseResult], depth_l0: float = 3.0) -> str:
    rows = [f"| variant | dt | p <= 0 (deeper than {depth_l0:g} l0) | mean p / rho g h | max deviation of the step mean | rms deviation | PPE iterations (mean / max) |",
            "|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(f"| {r.label} | {r.dt:.2g} s | {100 * r.nonpositive_fraction:.2f} % | {r.mean_ratio:.3f} | "
                    f"{100 * r.mean_max_deviation:.1f} % | {100 * r.mean_rms_deviation:.2f} % | "
                    f"{r.iterations_mean:.0f} / {r.iterations_max} |")
    return "\n".join(rows)
