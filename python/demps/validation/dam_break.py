"""Dam break against Martin & Moyce (1952), as in Koshizuka & Oka (1996).

A water column a wide and 2a high collapses in a tank 4a long. Compared
with the measurements (validation/data/, n² = 2):

* surge front Z = x_front / a against T = t sqrt(2 g / a) (Table 2);
* residual column height H = h / (2a) at the back wall against
  tau = t sqrt(g / a) (Table 6).

Definitions (robust against spray):

* front: the largest x of a fluid particle that has at least
  `MIN_NEIGHBOURS` fluid neighbours within 2.1 l0 and lies below a/2 (the
  leading edge of the tongue on the floor, not a droplet ahead of it);
* residual height: the largest y of such a connected fluid particle within
  2 l0 of the back wall.

The mean relative deviation of the front is taken over the measured points
with T in [0.8, 3.1] (at T = 3.3 the measured front, Z = 4.11, is beyond the
4a tank of the simulation). Also measured: fluid particles found inside a
wall (counted), the fluid volume from the number density
V/V0 = mean of n0/n_i over fluid particles with n_i >= beta n0 (the same
rule for every scheme, whatever its surface test), and the pressure of
the downstream wall near the floor (mean over wall particles below 0.1 a).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..case import Case, load_case, tomllib  # tomli before Python 3.11
from ..geometry import KIND_FLUID, KIND_WALL
from ..progress import make_reporter, setup_stage
from ..simulation import Simulation

MIN_NEIGHBOURS = 3
T_WINDOW = (0.8, 3.1)


def _read_reference(path: Path) -> np.ndarray:
    rows = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return np.array([[float(v) for v in r.split(",")] for r in rows[1:]])


def reference_dir() -> Path:
    """The measurements demps validates against, shipped inside the package
    (demps/validation/data/, each file with its source in its header): the
    only place `demps validate` reads reference data from."""
    return Path(str(resources.files("demps.validation").joinpath("data")))


@dataclass
class DamBreakResult:
    scheme: str
    resolution: int
    l0: float
    particles: int
    steps: int
    wall_seconds: float
    front_mean_deviation: float
    wall_passes: int
    lost: int
    volume_min: float
    volume_max: float
    wall_pressure_peak: float
    T: list = field(default_factory=list)
    Z: list = field(default_factory=list)
    tau: list = field(default_factory=list)
    H: list = field(default_factory=list)
    t: list = field(default_factory=list)
    volume: list = field(default_factory=list)
    wall_pressure: list = field(default_factory=list)
    #: The fluid's mechanical energy sum m (|u|^2/2 + g y) [J per metre of
    #: depth] at each sample time t.
    energy: list = field(default_factory=list)
    snapshots: dict = field(default_factory=dict)


def case_for(base: Case | str | Path, scheme: str, resolution: int, end: float) -> Case:
    """The shipped dam-break case at a / l0 = `resolution` with `scheme`."""
    path = Path(base if not isinstance(base, Case) else base.source)
    d = tomllib.loads(path.read_text())
    a = d["geometry"]["block"][0]["max"][0] - d["geometry"]["block"][0]["min"][0]
    d["particles"]["l0"] = a / resolution
    d["scheme"] = {"name": scheme}
    d["time"]["end"] = end
    d["case"]["name"] = f"dam_break_{scheme}_{resolution}"
    return Case.from_dict(d, source=str(path))


def _neighbour_counts(pos: np.ndarray, r: float) -> np.ndarray:
    """Number of other points within r of each point (cell binning)."""
    counts = np.zeros(len(pos), dtype=np.int64)
    if len(pos) == 0:
        return counts
    cell = np.floor(pos / r).astype(np.int64)
    cells: dict[tuple, list] = {}
    for idx, c in enumerate(map(tuple, cell)):
        cells.setdefault(c, []).append(idx)
    for (cx, cy), members in cells.items():
        cand = [j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for j in cells.get((cx + dx, cy + dy), ())]
        d2 = ((pos[cand][None, :, :] - pos[members][:, None, :]) ** 2).sum(axis=-1)
        counts[members] = np.count_nonzero(d2 < r * r, axis=1) - 1
    return counts


def inside_walls(x: np.ndarray, case: Case, l0: float) -> np.ndarray:
    """Which of the 2D positions `x` lie inside a wall of the tank: more
    than l0/2 beyond the floor, or beyond a side wall below its top.
    Spray above the walls is not inside them, wherever it drifts."""
    lo, hi = np.array(case.tank.min), np.array(case.tank.max)
    side = (x[:, 0] < lo[0] - 0.5 * l0) | (x[:, 0] > hi[0] + 0.5 * l0)
    return (side & (x[:, 1] < hi[1])) | (x[:, 1] < lo[1] - 0.5 * l0)


def measure(case: Case, *, sample: float = 0.005, snapshot_T=(1.0, 2.0, 3.0),
            threads: int | None = None, quiet: bool = False) -> DamBreakResult:
    """Run `case` to its end and measure it (the module docstring); progress
    on stderr unless quiet."""
    import time as _time

    block = case.blocks[0]
    a = block.max[0] - block.min[0]
    x_back = case.tank.min[0]
    x_far = case.tank.max[0]
    g = float(np.linalg.norm(case.gravity))
    l0 = case.l0
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    reporter = make_reporter(sim.time, case.time.end, quiet=quiet)
    kind0 = sim.kind()
    n_fluid0 = int(np.count_nonzero(kind0 == KIND_FLUID))
    pos0 = sim.positions()
    right_wall = (kind0 == KIND_WALL) & (pos0[:, 0] > x_far) & (pos0[:, 0] < x_far + l0) & (pos0[:, 1] < 0.1 * a + l0)
    res = DamBreakResult(scheme=case.scheme["name"], resolution=int(round(a / l0)), l0=l0,
                         particles=sim.num_particles, steps=0, wall_seconds=0.0,
                         front_mean_deviation=math.nan, wall_passes=0, lost=0,
                         volume_min=math.nan, volume_max=math.nan, wall_pressure_peak=0.0)
    wanted_T = list(snapshot_T)
    # Every water particle's mass rho l0^dim (per metre of depth in 2D), the
    # height from the floor.
    mass = case.materials[block.material].density * l0 ** case.dim
    y_floor = case.tank.min[1]
    c_beta = case.scheme["surface_beta"]
    t0 = _time.perf_counter()
    t = 0.0
    vols = []
    while t < case.time.end - 1e-12:
        t = min(case.time.end, t + sample)
        s = sim.advance(t)
        reporter.update(sim.time, s, sim.step_count)
        res.steps += s["steps"]
        kind = sim.kind()
        fl = kind == KIND_FLUID
        x = sim.positions()[fl]
        res.wall_passes = max(res.wall_passes, int(np.count_nonzero(inside_walls(x, case, l0))))
        conn = _neighbour_counts(x, 2.1 * l0) >= MIN_NEIGHBOURS
        low = conn & (x[:, 1] < 0.5 * a)
        T = sim.time * math.sqrt(2 * g / a)
        res.T.append(T)
        res.Z.append(float((x[low, 0].max() - x_back) / a) if low.any() else math.nan)
        back = conn & (x[:, 0] < x_back + 2 * l0)
        res.tau.append(sim.time * math.sqrt(g / a))
        res.H.append(float(x[back, 1].max() / (2 * a)) if back.any() else 0.0)
        nn = sim.n_over_n0()[fl]
        # Interior by the number-density test for every scheme, so that the
        # measure does not depend on the surface test being compared.
        interior = nn >= c_beta
        vol = float(np.mean(1.0 / nn[interior])) * np.count_nonzero(fl) / n_fluid0 if interior.any() else math.nan
        res.t.append(sim.time)
        res.volume.append(vol)
        pw = float(sim.pressure()[right_wall].mean()) if right_wall.any() else 0.0
        res.wall_pressure.append(pw)
        u = sim.velocities()[fl]
        res.energy.append(float(mass * np.sum(0.5 * np.sum(u * u, axis=1) + g * (x[:, 1] - y_floor))))
        while wanted_T and T >= wanted_T[0] - 1e-9:
            res.snapshots[f"{wanted_T.pop(0):g}"] = x.tolist()
    reporter.close()
    res.wall_seconds = _time.perf_counter() - t0
    res.lost = int(np.count_nonzero(sim.kind() == 3))
    Tm, Zm = _reference_front()
    Tw = np.array(res.T)
    Zs = np.array(res.Z)
    sel = (Tm >= T_WINDOW[0]) & (Tm <= T_WINDOW[1])
    Zsim = np.interp(Tm[sel], Tw, Zs)
    res.front_mean_deviation = float(np.mean(np.abs(Zsim - Zm[sel]) / Zm[sel]))
    # Volume after impact on the far wall (front reaches it).
    hit = np.argmax(Zs >= (x_far - x_back) / a - 0.5 * l0 / a) if np.any(Zs >= (x_far - x_back) / a - 0.5 * l0 / a) else len(Zs)
    v = np.array(res.volume[hit:]) if hit < len(Zs) else np.array(res.volume)
    res.volume_min, res.volume_max = float(np.nanmin(v)), float(np.nanmax(v))
    res.wall_pressure_peak = float(max(res.wall_pressure))
    return res


def _reference_front():
    r = _read_reference(reference_dir() / "martin_moyce1952_table2_n2_2_front.csv")
    return r[:, 0], r[:, 1]


def _reference_height():
    r = _read_reference(reference_dir() / "martin_moyce1952_table6_n2_2_height.csv")
    return r[:, 0], r[:, 1]


def plot(results: list[DamBreakResult], out_dir: str | Path) -> list[Path]:
    """Front and residual height against Martin & Moyce, free-surface
    snapshots, and the downstream-wall pressure, for all runs."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    Tm, Zm = _reference_front()
    taum, Hm = _reference_height()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    ax[0].plot(Tm, Zm, "ko", label="Martin & Moyce 1952")
    ax[1].plot(taum, Hm, "ko", label="Martin & Moyce 1952")
    for r in results:
        lab = f"{r.scheme}, a/l0 = {r.resolution}"
        ls = "-" if r.scheme == "modern" else "--"
        ax[0].plot(r.T, r.Z, ls, label=f"{lab} ({100 * r.front_mean_deviation:.1f} %)")
        ax[1].plot(r.tau, r.H, ls, label=lab)
        ax[2].plot(r.t, np.array(r.wall_pressure) / 1000.0, ls, lw=0.8, label=lab)
    ax[0].axvspan(*T_WINDOW, color="0.93", zorder=0)
    ax[0].set(xlabel=r"$T = t\sqrt{2g/a}$", ylabel=r"$Z = x_{front}/a$", title="surge front (grey: compared range)", xlim=(0, 3.6), ylim=(1, 4.2))
    ax[1].set(xlabel=r"$\tau = t\sqrt{g/a}$", ylabel=r"$H = h/(2a)$", title="residual column height", xlim=(0, max(r.tau[-1] for r in results) + 0.2))
    ax[2].set(xlabel="t [s]", ylabel="p [kPa]", title="downstream wall, below 0.1 a")
    for a_ in ax:
        a_.legend(fontsize=7)
    fig.tight_layout()
    paths = [out / "dam_break_front.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    # Free-surface shapes.
    keys = sorted({k for r in results for k in r.snapshots}, key=float)
    fig, ax = plt.subplots(len(results), len(keys), figsize=(4 * len(keys), 1.6 * len(results) + 0.6), squeeze=False)
    for i, r in enumerate(results):
        for j, k in enumerate(keys):
            a_ = ax[i][j]
            if k in r.snapshots:
                x = np.array(r.snapshots[k])
                a_.scatter(x[:, 0], x[:, 1], s=max(0.3, 60.0 / r.resolution ** 1.3), c="tab:blue")
            a_.set_aspect("equal")
            a_.set_xlim(0, 0.8)
            a_.set_ylim(0, 0.45)
            a_.set_title(f"{r.scheme}, a/l0 = {r.resolution}, T = {k}", fontsize=8)
            a_.tick_params(labelsize=6)
    fig.tight_layout()
    paths.append(out / "dam_break_shapes.png")
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    summary = [{k: v for k, v in asdict(r).items() if not isinstance(v, (list, dict))} for r in results]
    paths.append(out / "dam_break.json")
    paths[-1].write_text(json.dumps(summary, indent=2) + "\n")
    return paths


def table(results: list[DamBreakResult]) -> str:
    """Markdown table of the runs."""
    rows = ["| scheme | a/l0 | particles | front deviation, T in [0.8, 3.1] | wall passes | lost | V/V0 after impact | peak wall p [kPa] | steps | run time [s] |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        rows.append(f"| {r.scheme} | {r.resolution} | {r.particles} | {100 * r.front_mean_deviation:.1f} % | {r.wall_passes} | {r.lost} | "
                    f"{r.volume_min:.4f} – {r.volume_max:.4f} | {r.wall_pressure_peak / 1000:.1f} | {r.steps} | {r.wall_seconds:.0f} |")
    return "\n".join(rows)


def write_section(doc: Path, name: str, text: str) -> None:
    """Replace the text between `<!-- BEGIN name -->` and `<!-- END name -->`
    in `doc` (appending the markers if absent)."""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    s = doc.read_text() if doc.exists() else ""
    block = f"{begin}\n{text}\n{end}"
    if begin in s and end in s:
        s = s[: s.index(begin)] + block + s[s.index(end) + len(end):]
    else:
        s = s.rstrip("\n") + "\n\n" + block + "\n"
    doc.write_text(s)
