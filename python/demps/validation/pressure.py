"""Wall pressure of a dam break against Lobovsky et al. (2014), H = 300 mm.

Runs `cases/lobovsky_dam_break.toml` (a 600 x 300 mm column in a 1610 mm
tank) and compares its wall pressure probes with the measured series of
sensor 1 (z = 3 mm) and sensor 3 (z = 30 mm) on the downstream wall
(validation/data/lobovsky2014_H300_sensor{1,3}_p.csv: p/(rho g H) against
T = t sqrt(g/H)). The probes are read after every step (docs/physics.md
§17): `s1`, `s3` averaged over the particles within reach, `s1_nearest`,
`s3_nearest` from the nearest particle.

Per sensor and run:

* impact time: the first T at which p/(rho g H) exceeds `IMPACT_LEVEL`
  (0.1: ten times the pre-impact level of the digitized series), in the
  simulation and in the measurement;
* peak: the largest p/(rho g H) over the run, against the measured largest;
* plateau: the mean of p/(rho g H) over T in `PLATEAU` = [3.5, 5.5] (the
  measured series interpolated linearly onto the simulation's steps, so
  both are means over time, not over points);
* smoothed peak: the largest value of the moving mean over `SMOOTH` = 0.05
  in T (the impact-time target's resolution; centred, over the steps
  within +-0.025 of each), which the per-step noise of MPS pressure does
  not dominate;
* zeros: over the steps from the simulated impact to the end (the sensor is
  under water in the experiment all that time), the fraction that read
  exactly 0, and that read <= 0, for the averaged and the nearest reading;
  and the fraction that read dry (nan).

Targets (from the issue that asked for the probes): impact time within
0.05 in T, peak within 20 %, plateau within 10 %, no exact zeros while wet.
They are reported, not asserted: the numbers are those of the code as it is.
"""

from __future__ import annotations

import json
import math
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..case import Case, CaseError, tomllib  # tomli before Python 3.11
from ..progress import make_reporter, setup_stage
from ..simulation import Simulation
from .dam_break import _read_reference, reference_dir

IMPACT_LEVEL = 0.1
PLATEAU = (3.5, 5.5)
SMOOTH = 0.05
#: The sensors compared: probe name (averaged), its nearest-particle twin,
#: and the measured series.
SENSORS = {
    "s1": ("s1_nearest", "lobovsky2014_H300_sensor1_p.csv"),
    "s3": ("s3_nearest", "lobovsky2014_H300_sensor3_p.csv"),
}
TARGETS = {"impact": 0.05, "peak": 0.20, "plateau": 0.10}


@dataclass
class SensorResult:
    sensor: str
    impact: float
    impact_measured: float
    peak: float
    peak_measured: float
    peak_smoothed: float
    plateau: float
    plateau_measured: float
    zero_average: float
    nonpositive_average: float
    zero_nearest: float
    nonpositive_nearest: float
    dry: float

    @property
    def impact_gap(self) -> float:
        return self.impact - self.impact_measured

    @property
    def peak_gap(self) -> float:
        return self.peak / self.peak_measured - 1.0

    @property
    def plateau_gap(self) -> float:
        return self.plateau / self.plateau_measured - 1.0


@dataclass
class PressureResult:
    scheme: str
    resolution: int
    l0: float
    particles: int
    steps: int
    wall_seconds: float
    sensors: list = field(default_factory=list)
    T: list = field(default_factory=list)
    series: dict = field(default_factory=dict)


def measured(sensor: str) -> tuple[np.ndarray, np.ndarray]:
    """The measured T and p/(rho g H) of a sensor, sorted by T."""
    r = _read_reference(reference_dir() / SENSORS[sensor][1])
    order = np.argsort(r[:, 0], kind="stable")
    return r[order, 0], r[order, 1]


def case_for(path: str | Path, scheme: str, resolution: int, end: float | None = None) -> Case:
    """The shipped case at H / l0 = `resolution` with `scheme`. The tank
    (1610 mm), column (600 x 300 mm) must be whole numbers of l0: H/l0 a
    multiple of 30."""

    path = Path(path)
    d = tomllib.loads(path.read_text())
    block = d["geometry"]["block"][0]
    height = block["max"][1] - block["min"][1]
    if resolution < 1 or resolution % 30:
        raise CaseError("--resolutions", None, resolution,
                        "H/l0 must be a multiple of 30 (l0 = 10 mm / k: the tank's 1610 mm "
                        "and the column's 600 x 300 mm are whole numbers of l0 only then)")
    d["particles"]["l0"] = height / resolution
    d["scheme"] = {"name": scheme}
    if end is not None:
        d["time"]["end"] = end
    d["case"]["name"] = f"lobovsky_{scheme}_{resolution}"
    return Case.from_dict(d, source=str(path))


def run_probes(case: Case, threads: int | None = None, quiet: bool = False
               ) -> tuple[dict[str, np.ndarray], Simulation, float]:
    """Run `case` to its end reading its probes after every step: {column:
    values}, the simulation and the wall time; progress unless quiet."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    reporter = make_reporter(sim.time, case.time.end, quiet=quiet)
    rows = []
    t0 = _time.perf_counter()
    while sim.time < case.time.end - 1e-9 * sim.dt:
        s = sim.advance(case.time.end, max_wall_seconds=5.0)
        reporter.update(sim.time, s, sim.step_count)
        rows.append(sim.take_probe_rows())
    reporter.close()
    wall = _time.perf_counter() - t0
    data = np.vstack(rows)
    return {c: data[:, k] for k, c in enumerate(sim.probe_columns)}, sim, wall


def moving_mean(T: np.ndarray, p: np.ndarray, width: float = SMOOTH) -> np.ndarray:
    """The mean of p over the steps within width/2 of each step (nan
    steps, dry, left out; nan where all are)."""
    wet = np.isfinite(p)
    c = np.concatenate([[0.0], np.cumsum(np.where(wet, p, 0.0))])
    n = np.concatenate([[0], np.cumsum(wet)])
    lo = np.searchsorted(T, T - 0.5 * width, side="left")
    hi = np.searchsorted(T, T + 0.5 * width, side="right")
    count = n[hi] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (c[hi] - c[lo]) / np.maximum(count, 1), np.nan)


def first_above(T: np.ndarray, p: np.ndarray, level: float) -> float:
    above = np.flatnonzero(np.nan_to_num(p, nan=-np.inf) > level)
    return float(T[above[0]]) if len(above) else math.nan


def sensor_result(sensor: str, T: np.ndarray, p: np.ndarray, p_nearest: np.ndarray) -> SensorResult:
    """The measures of the module docs for one sensor (p already / (rho g H))."""
    Tm, pm = measured(sensor)
    impact = first_above(T, p, IMPACT_LEVEL)
    window = (T >= PLATEAU[0]) & (T <= PLATEAU[1])
    wet = T >= impact if math.isfinite(impact) else np.zeros_like(T, dtype=bool)
    n = max(1, int(np.count_nonzero(wet)))

    def frac(mask):
        return float(np.count_nonzero(mask & wet)) / n

    return SensorResult(
        sensor=sensor, impact=impact, impact_measured=first_above(Tm, pm, IMPACT_LEVEL),
        peak=float(np.nanmax(p)) if np.isfinite(p).any() else math.nan,
        peak_measured=float(pm.max()),
        peak_smoothed=float(np.nanmax(moving_mean(T, p))) if np.isfinite(p).any() else math.nan,
        plateau=float(np.nanmean(p[window])) if window.any() else math.nan,
        plateau_measured=float(np.mean(np.interp(T[window], Tm, pm))) if window.any() else math.nan,
        zero_average=frac(p == 0.0), nonpositive_average=frac(p <= 0.0),
        zero_nearest=frac(p_nearest == 0.0), nonpositive_nearest=frac(p_nearest <= 0.0),
        dry=frac(np.isnan(p)))


def measure(case: Case, threads: int | None = None, quiet: bool = False) -> PressureResult:
    data, sim, wall = run_probes(case, threads=threads, quiet=quiet)
    block = case.blocks[0]
    H = block.max[-1] - block.min[-1]
    g = float(np.linalg.norm(case.gravity))
    rho = case.materials[block.material].density
    T = data["time"] * math.sqrt(g / H)
    scale = 1.0 / (rho * g * H)
    res = PressureResult(scheme=case.scheme["name"], resolution=int(round(H / case.l0)),
                         l0=case.l0, particles=sim.num_particles, steps=sim.step_count,
                         wall_seconds=wall, T=T.tolist())
    for sensor, (nearest, _) in SENSORS.items():
        p, pn = data[sensor] * scale, data[nearest] * scale
        res.sensors.append(sensor_result(sensor, T, p, pn))
        res.series[sensor] = p.tolist()
        res.series[nearest] = pn.tolist()
    return res


def plot(results: list[PressureResult], out_dir: str | Path) -> list[Path]:
    """p/(rho g H) of each sensor against the measurement: every run's
    moving mean over SMOOTH, and the finest run's per-step reading behind
    them; and the summary as JSON."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(len(SENSORS), 1, figsize=(10, 3.6 * len(SENSORS)), squeeze=False)
    for a, (sensor, (nearest, _)) in zip(ax[:, 0], SENSORS.items()):
        Tm, pm = measured(sensor)
        finest = max(results, key=lambda r: (r.resolution, r.scheme == "modern"))
        a.plot(finest.T, finest.series[sensor], color="0.75", lw=0.3, zorder=0,
               label=f"{finest.scheme}, H/l0 = {finest.resolution}, every step (averaged)")
        for r in results:
            ls = "-" if r.scheme == "modern" else "--"
            T = np.asarray(r.T)
            a.plot(T, moving_mean(T, np.asarray(r.series[sensor])), ls, lw=1.1,
                   label=f"{r.scheme}, H/l0 = {r.resolution}, mean over ΔT = {SMOOTH}")
        a.plot(Tm, pm, "k.-", lw=1.2, ms=3, label="Lobovsky et al. 2014")
        a.axvspan(*PLATEAU, color="0.93", zorder=-1)
        a.set(xlabel=r"$T = t\sqrt{g/H}$", ylabel=r"$p/(\rho g H)$", xlim=(2.0, 6.0),
               ylim=(-0.5, 5.0),
               title=f"sensor {sensor[1:]} on the downstream wall (grey: plateau window)")
        a.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    paths = [out / "lobovsky_pressure.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    summary = [{**{k: v for k, v in asdict(r).items() if not isinstance(v, (list, dict))},
                "sensors": [asdict(s) for s in r.sensors]} for r in results]
    paths.append(out / "lobovsky_pressure.json")
    paths[-1].write_text(json.dumps(summary, indent=2) + "\n")
    return paths


def _pct(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{100 * x:+.0f} %"


def table(results: list[PressureResult]) -> str:
    """Markdown table: one row per sensor and run, the targets' gaps stated."""
    rows = ["| sensor | scheme | H/l0 | impact T (exp.) | ΔT | peak (exp.) | peak gap | "
            f"peak of the ΔT = {SMOOTH} mean | "
            "plateau (exp.) | plateau gap | = 0 / ≤ 0 averaged | = 0 / ≤ 0 nearest | dry | "
            "steps | run time [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for s in r.sensors:
            rows.append(
                f"| {s.sensor[1:]} | {r.scheme} | {r.resolution} | {s.impact:.3f} "
                f"({s.impact_measured:.3f}) | {s.impact_gap:+.3f} | {s.peak:.2f} "
                f"({s.peak_measured:.2f}) | {_pct(s.peak_gap)} | {s.peak_smoothed:.2f} | "
                f"{s.plateau:.3f} "
                f"({s.plateau_measured:.3f}) | {_pct(s.plateau_gap)} | "
                f"{100 * s.zero_average:.1f} % / {100 * s.nonpositive_average:.1f} % | "
                f"{100 * s.zero_nearest:.1f} % / {100 * s.nonpositive_nearest:.1f} % | "
                f"{100 * s.dry:.1f} % | {r.steps} | {r.wall_seconds:.0f} |")
    return "\n".join(rows)


def misses(results: list[PressureResult]) -> list[str]:
    """Each target a run misses, one line each (what `demps validate` prints)."""
    out = []
    for r in results:
        for s in r.sensors:
            tag = f"sensor {s.sensor[1:]}, {r.scheme}, H/l0 = {r.resolution}"
            if not abs(s.impact_gap) <= TARGETS["impact"]:
                out.append(f"{tag}: impact T off by {s.impact_gap:+.3f} (target 0.05)")
            if not abs(s.peak_gap) <= TARGETS["peak"]:
                out.append(f"{tag}: peak off by {_pct(s.peak_gap)} (target 20 %)")
            if not abs(s.plateau_gap) <= TARGETS["plateau"]:
                out.append(f"{tag}: plateau off by {_pct(s.plateau_gap)} (target 10 %)")
            if s.zero_average > 0:
                out.append(f"{tag}: {100 * s.zero_average:.1f} % of the wet steps read exactly 0")
    return out
