"""Hydrostatic tank: pressure along the depth against p = rho g (H - z).

Measured after the start-up transient (t >= settle), sampled every
`sample` seconds:

* the pressure of fluid particles binned by height (bins one l0 thick),
  averaged over time; its relative L2 error against rho g (H - z) over the
  lower 90 % of the column (the top bins hold surface particles at p = 0);
* the spread: the standard deviation over time of each bin's mean, relative
  to rho g H (the pressure noise a user sees at a fixed depth);
* the bottom pressure (lowest bin) over time;
* interior particles (deeper than 2.5 l0) flagged as free surface, the
  most at any sample after settling;
* the rms and maximum speed, the largest displacement from the initial
  lattice (units of l0), and the number of fluid particles found outside
  the tank interior (through a wall) at any sample.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..case import Case, tomllib  # tomli before Python 3.11
from ..geometry import KIND_FLUID
from ..progress import make_reporter, setup_stage
from ..simulation import Simulation
from . import save_figure


@dataclass
class HydrostaticResult:
    case: str
    scheme: str
    dim: int
    l0: float
    depth: float
    settle: float
    end: float
    rel_l2_error: float
    bottom_pressure_ratio: float
    #: The bottom bin's pressure over exact, averaged over the last second
    #: only (issue 3's measure; the whole second half above).
    bottom_pressure_last_second: float
    pressure_spread: float
    max_rms_speed: float
    max_displacement_l0: float
    wall_passes: int
    max_ppe_iterations: int
    spurious_surface: int
    z: list = field(default_factory=list)
    p_mean: list = field(default_factory=list)
    p_std: list = field(default_factory=list)
    p_exact: list = field(default_factory=list)
    t: list = field(default_factory=list)
    p_bottom: list = field(default_factory=list)
    rms_speed: list = field(default_factory=list)
    max_speed: list = field(default_factory=list)


def measure(case: Case, *, settle: float | None = None, sample: float = 0.01,
            threads: int | None = None, quiet: bool = False) -> HydrostaticResult:
    """Run `case` to its end time and measure it (see the module docstring);
    progress on stderr unless quiet."""
    end = case.time.end
    settle = end / 2 if settle is None else settle
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    reporter = make_reporter(sim.time, end, quiet=quiet)
    fluid = sim.kind() == KIND_FLUID
    up = case.dim - 1
    x0 = sim.positions()[fluid]
    floor = case.tank.min[up]
    depth = case.fluid_height
    nb = max(1, int(round(depth / case.l0)))
    rho = float(sim.density()[fluid][0])
    g = float(np.linalg.norm(case.gravity))
    lo = np.array(case.tank.min)
    hi = np.array(case.tank.max)
    samples, times, bottom, rms, vmax = [], [], [], [], []
    max_it, passes, disp, spurious = 0, 0, 0.0, 0
    t = 0.0
    while t < end - 1e-12:
        t = min(end, t + sample)
        s = sim.advance(t)
        reporter.update(sim.time, s, sim.step_count)
        max_it = max(max_it, s["ppe_iterations_max"])
        r = sim.positions()[fluid]
        u = sim.velocities()[fluid]
        passes = max(passes, int(np.any((r < lo - 0.5 * case.l0) | (r > np.where(np.arange(case.dim) == up, np.inf, hi + 0.5 * case.l0)), axis=1).sum()))
        disp = max(disp, float(np.linalg.norm(r - x0, axis=1).max() / case.l0))
        speed2 = (u ** 2).sum(axis=1)
        # Interior particles flagged as free surface: deeper than 2.5 l0.
        deep = (r[:, up] - floor) < depth - 2.5 * case.l0
        if sim.time >= settle - 1e-12:
            spurious = max(spurious, int(np.count_nonzero(deep & sim.free_surface()[fluid])))
        times.append(sim.time)
        rms.append(float(math.sqrt(speed2.mean())))
        vmax.append(float(math.sqrt(speed2.max())))
        b = np.clip(((r[:, up] - floor) / case.l0).astype(int), 0, nb - 1)
        p = sim.pressure()[fluid]
        means = np.bincount(b, weights=p, minlength=nb) / np.maximum(np.bincount(b, minlength=nb), 1)
        bottom.append(float(means[0]))
        if sim.time >= settle - 1e-12:
            samples.append(means)
    reporter.close()
    a = np.array(samples)
    z = (np.arange(nb) + 0.5) * case.l0
    exact = rho * g * (depth - z)
    mean, std = a.mean(axis=0), a.std(axis=0)
    k = max(1, int(nb * 0.9))
    err = float(np.sqrt(((mean[:k] - exact[:k]) ** 2).sum() / (exact[:k] ** 2).sum()))
    return HydrostaticResult(
        case=case.name, scheme=case.scheme["name"], dim=case.dim, l0=case.l0, depth=depth, settle=settle, end=end,
        rel_l2_error=err, bottom_pressure_ratio=float(mean[0] / exact[0]),
        bottom_pressure_last_second=float(np.mean([b for tt, b in zip(times, bottom) if tt > end - 1.0 + 1e-12]) / exact[0]),
        pressure_spread=float(std[:k].max() / (rho * g * depth)),
        max_rms_speed=float(max(rms[len(rms) // 2:])), max_displacement_l0=disp,
        wall_passes=passes, max_ppe_iterations=max_it, spurious_surface=spurious,
        z=z.tolist(), p_mean=mean.tolist(), p_std=std.tolist(), p_exact=exact.tolist(),
        t=times, p_bottom=bottom, rms_speed=rms, max_speed=vmax)


def plot(res: HydrostaticResult, out_dir: str | Path) -> list[Path]:
    """Pressure profile and bottom-pressure/speed histories as PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    z, m, s = np.array(res.z), np.array(res.p_mean), np.array(res.p_std)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(res.p_exact, z, "k-", label=r"$\rho g (H - z)$")
    ax[0].errorbar(m, z, xerr=s, fmt="o", ms=3, capsize=2, label=f"demps, mean ± std over t ≥ {res.settle:g} s")
    ax[0].set_xlabel("pressure [Pa]")
    ax[0].set_ylabel("height above floor [m]")
    ax[0].set_title(f"{res.case} ({res.scheme}): relative L2 error {100 * res.rel_l2_error:.2f} %")
    ax[0].legend(fontsize=8)
    t = np.array(res.t)
    ax[1].plot(t, np.array(res.p_bottom) / res.p_exact[0], label="bottom-bin pressure / exact")
    ax[1].axhline(1.0, color="k", lw=0.8)
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("pressure ratio")
    ax2 = ax[1].twinx()
    ax2.plot(t, res.rms_speed, color="tab:red", lw=0.8, label="rms speed")
    ax2.set_ylabel("rms speed [m/s]", color="tab:red")
    ax[1].set_title("bottom pressure and velocity noise")
    path = save_figure(fig, out, f"{res.case}_{res.scheme}.png")
    jpath = out / f"{res.case}_{res.scheme}.json"
    summary = {k: v for k, v in asdict(res).items() if not isinstance(v, list)}
    jpath.write_text(json.dumps(summary, indent=2) + "\n")
    return [path, jpath]


def with_scheme(case: Case, scheme: str, **keys) -> Case:
    """`case` with its [scheme] replaced by the named preset and `keys`."""
    from pathlib import Path as _P

    d = tomllib.loads(_P(case.source).read_text())
    d["scheme"] = {"name": scheme, **keys}
    d["time"]["end"] = case.time.end
    return Case.from_dict(d, source=case.source)


def table(results: list[HydrostaticResult]) -> str:
    rows = ["| case | scheme | end | binned p L2 error | bottom p / rho g H | bottom p / rho g H, last second | spread (std / rho g H) | rms speed | max displacement | spurious interior surface flags | wall passes |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(f"| {r.case} | {r.scheme} | {r.end:g} s | {100 * r.rel_l2_error:.2f} % | {r.bottom_pressure_ratio:.3f} | {r.bottom_pressure_last_second:.3f} | "
                    f"{100 * r.pressure_spread:.1f} % | {r.max_rms_speed:.3f} m/s | {r.max_displacement_l0:.1f} l0 | {r.spurious_surface} | {r.wall_passes} |")
    return "\n".join(rows)


# --- the long run at rest -----------------------------------------------------

#: Windows [a, b] s over which the long run's speeds are summarised.
REST_WINDOWS = ((0.0, 1.0), (1.0, 5.0), (5.0, 10.0), (10.0, 15.0), (15.0, 20.0))


def rest(case: Case, *, threads: int | None = None, quiet: bool = False) -> HydrostaticResult:
    """The tank of `case` run to its end (20 s for the long run), sampled
    every 0.02 s; the speeds are in `max_speed` and `rms_speed`."""
    return measure(case, settle=1.0, sample=0.02, threads=threads, quiet=quiet)


def window(res: HydrostaticResult, a: float, b: float) -> tuple[float, float]:
    """(largest speed, mean rms speed) of the samples with a < t <= b."""
    t = np.array(res.t)
    k = (t > a) & (t <= b + 1e-9)
    return float(np.max(np.array(res.max_speed)[k])), float(np.mean(np.array(res.rms_speed)[k]))


def rest_table(results: list[HydrostaticResult]) -> str:
    rows = ["| scheme | " + " | ".join(f"t = {a:g}-{b:g} s" for a, b in REST_WINDOWS)
            + " | max displacement | wall passes | bottom p / rho g H |",
            "|---|" + "---|" * len(REST_WINDOWS) + "---|---|---|"]
    for r in results:
        cells = []
        for a, b in REST_WINDOWS:
            if r.t and r.t[-1] >= b - 1e-9:
                vmax, rms = window(r, a, b)
                cells.append(f"{vmax:.3f} / {rms:.3f}")
            else:
                cells.append("-")
        rows.append(f"| {r.scheme} | " + " | ".join(cells)
                    + f" | {r.max_displacement_l0:.1f} l0 | {r.wall_passes} | "
                      f"{r.bottom_pressure_ratio:.3f} |")
    return "\n".join(rows)


def rest_plot(results: list[HydrostaticResult], out_dir: str | Path) -> Path:
    """Largest and rms speed against time, one colour per scheme."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(9, 4))
    for r, c in zip(results, ("tab:blue", "tab:orange", "tab:green")):
        ax.plot(r.t, r.max_speed, color=c, lw=0.6, alpha=0.6, label=f"{r.scheme}: largest speed")
        ax.plot(r.t, r.rms_speed, color=c, lw=1.4, label=f"{r.scheme}: rms speed")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("speed [m/s]")
    if results:
        r = results[0]
        ax.set_title(f"{r.case}: still water {r.depth:g} m deep for {r.end:g} s "
                     f"(sqrt(2 g H) = {math.sqrt(2 * 9.81 * r.depth):.2f} m/s)")
    ax.legend(fontsize=8, ncol=2)
    return save_figure(fig, out, "rest_2d.png")
