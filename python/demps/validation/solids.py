"""Rigid bodies in water against Wu et al. (2014), in 2D.

Two experiments of Wu, Tsai, Chen & Li (2014), Comput. Fluids 100:347, as
reused by Qiu et al. (2017); the digitised centre heights ship in
validation/data/ with their set-up and source in each file's header. Both
are in a tank 150 mm wide:

* falling block: a 20 x 20 mm square of 2120 kg/m^3 released from rest with
  its centre at the free surface of water 131 mm deep, falls to the floor;
* floating block: a 49 x 24 mm block of 800.52 kg/m^3 released from rest on
  the floor of water 52 mm deep, rises, overshoots and heaves about its
  floating position.

The simulated block's sides are whole numbers of l0 (the lattice of the
case builder), rounded from the experiment's; the water depth likewise.
`Setup` records what was run, so the table states the discretisation.

Measured (the block's centroid height y(t), sampled every `SAMPLE` s):

* falling: the RMS difference from the measured y at the measured times
  while both exist (the measured record ends at rest on the floor);
* floating: the first peak (largest y before the first trough) and its
  time, the mean height after 0.6 s (over the measured record's span),
  and the heave period: the mean spacing of successive peaks (and of
  troughs) of y after the first peak, found as extrema that stand out by
  more than `PROMINENCE` from their neighbourhood; and the rise time, when
  the centre first reaches `REACH` (the top still 8 mm under the still
  surface).

The experiment's record, read the same way, gives peak 51.2 mm at 0.376 s,
mean 43.9 mm after 0.6 s, period 0.357-0.378 s and the centre at 32 mm at
0.23 s. The floating block's rise is set beside the fastest and slowest
rises that 2D potential flow allows (`potential_flow`): no 2D model rises
faster than the first, and the experiment does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..case import Case
from ..geometry import KIND_FLUID, KIND_SOLID
from ..progress import setup_stage
from ..simulation import Simulation
from . import potential_flow, sampled, save_figure
from .dam_break import _read_reference, reference_dir

FALLING_DATA = "wu2014_falling_solid_exp.csv"
FLOATING_DATA = "wu2014_floating_solid_exp.csv"
TANK_WIDTH = 0.150
#: The floating block's density [kg/m^3].
FLOATING_DENSITY = 800.52
SAMPLE = 0.005
PROMINENCE = 0.001
FLOATING_MEAN_FROM = 0.6
#: The centre height whose first passage times the floating block's rise [m].
REACH = 0.032
#: The start of the potential-flow limits for a block released on the floor:
#: a start this far above it, which (PF) lifts sooner than any lower one [m].
FLOOR_GAP = 0.001
#: The two resolutions of `demps validate solids`: a block side in whole
#: spacings at both (the floating block is 49 x 24 mm exactly at 1 mm).
FALLING_L0 = (0.0025, 0.00125)
FLOATING_L0 = (0.002, 0.001)


@dataclass(frozen=True)
class Setup:
    """What a run stands for: the experiment, and how it was discretised."""
    experiment: str          # "falling" or "floating"
    scheme: str
    l0: float
    block: tuple[float, float]   # simulated width, height [m]
    depth: float                 # simulated still-water depth [m]
    gap: int = 0                 # floating: layers of water under the block at the start
    immersed: float = 0.5        # falling: the share of the block under the still surface at the start
    #: "particles" (a rigid body of particles, framework rigid) or "surface"
    #: (a free body of surface walls, docs/physics.md §18.12)
    body: str = "particles"


def _round(x: float, l0: float) -> float:
    return max(1, round(x / l0)) * l0


def _base(name: str, scheme: str, l0: float, depth: float, end: float, solid: dict) -> dict:
    return {
        "case": {"name": name, "dim": 2, "framework": "rigid"},
        "scheme": {"name": scheme},
        "particles": {"l0": l0},
        # the Courant limit of the case loader with the still-water head, as
        # the largest step too: the blocks' motion depends on the step (the
        # floating block rises 11 % sooner when the step may grow to the
        # Courant limit of its own speed; docs/validation.md, "Time step"),
        # so the tables are measured at this one
        "time": {"end": end, "dt": (dt := 0.2 * l0 / math.sqrt(2 * 9.81 * depth)),
                 "dt_max": dt, "adaptive": True, "courant_max": 0.2},
        "output": {"interval": 0.01},
        "materials": {"water": {"density": 1000.0, "viscosity": 1.0e-6}, "block": solid},
    }


#: A body of surface walls is held this long while the run's pressure
#: builds (docs/physics.md §18.12); its times are counted from there.
SURFACE_RELEASE = 0.3


def _as_surface_body(d: dict, lo: list[float], hi: list[float], depth: float) -> dict:
    """The case dict `d` with its block [lo, hi] a free body of surface
    walls in a tank of surface walls, full of water to `depth` around it,
    held for SURFACE_RELEASE s (the end moved on by as much), free to turn
    and keeping the default clearance (one l0) from the floor."""
    solid = d["materials"].pop("block")
    d["case"]["framework"] = "fluid"
    d["time"]["end"] += SURFACE_RELEASE
    tank = d["geometry"]["tank"]
    tank["walls"] = "surface"
    d["geometry"] = {"tank": tank,
                     "block": [{"material": "water", "min": [0.0, 0.0], "max": [tank["max"][0], depth]}],
                     "shape": [{"type": "box", "wall": True, "walls": "surface",
                                "center": [0.5 * (a + b) for a, b in zip(lo, hi)],
                                "size": [b - a for a, b in zip(lo, hi)],
                                "body_density": solid["density"], "body_release": SURFACE_RELEASE}]}
    return d


def _water_around(x0: float, x1: float, y0: float, y1: float, depth: float, l0: float) -> list[dict]:
    """Water blocks filling the tank to `depth` except the box [x0,x1] x [y0,y1]."""
    width = _round(TANK_WIDTH, l0)
    blocks = [{"material": "water", "min": [0.0, 0.0], "max": [x0, depth]},
              {"material": "water", "min": [x1, 0.0], "max": [width, depth]}]
    if y0 > 0:
        blocks.append({"material": "water", "min": [x0, 0.0], "max": [x1, y0]})
    if y1 < depth - 1e-12:
        blocks.append({"material": "water", "min": [x0, y1], "max": [x1, depth]})
    return blocks


def falling_case(l0: float = 0.0025, scheme: str = "modern", end: float = 0.45,
                 immersed: float = 0.5, body: str = "particles") -> tuple[Case, Setup]:
    """The falling block, released from rest with the share `immersed` of
    its height under the still surface: 0.5, its centre at the surface, as
    the record's header states; 1.0, its top at the surface. `body`:
    "particles" or "surface" (`_as_surface_body`)."""
    b, depth = _round(0.020, l0), _round(0.131, l0)
    x0 = _round((_round(TANK_WIDTH, l0) - b) / 2, l0)
    y0 = depth - _round(b * immersed, l0)
    d = _base("wu_falling_block", scheme, l0, depth, end, {"density": 2120.0, "phase": "solid"})
    d["geometry"] = {"tank": {"min": [0.0, 0.0], "max": [_round(TANK_WIDTH, l0), _round(0.2, l0)]},
                     "block": [*_water_around(x0, x0 + b, y0, y0 + b, depth, l0),
                               {"material": "block", "min": [x0, y0], "max": [x0 + b, y0 + b]}]}
    if body == "surface":
        d = _as_surface_body(d, [x0, y0], [x0 + b, y0 + b], depth)
    setup = Setup("falling", scheme, l0, (b, b), depth, immersed=(depth - y0) / b, body=body)
    return Case.from_dict(d, source="wu_falling_block"), setup


def floating_case(l0: float = 0.002, scheme: str = "modern", gap: int = 0,
                  end: float = 1.5, body: str = "particles") -> tuple[Case, Setup]:
    """The floating block on the floor (`gap` = 0, as in the experiment) or
    `gap` layers of water above it; `body` "particles" or "surface" (a body
    of surface walls needs water under it: gap >= 1, as it has no film
    model of a body resting on a wall)."""
    if body == "surface" and gap < 1:
        raise ValueError("a floating block of surface walls starts with water under it (gap >= 1)")
    w, h, depth = _round(0.049, l0), _round(0.024, l0), _round(0.052, l0)
    x0 = _round((_round(TANK_WIDTH, l0) - w) / 2, l0)
    y0 = gap * l0
    d = _base("wu_floating_block", scheme, l0, depth, end, {"density": FLOATING_DENSITY, "phase": "solid"})
    d["geometry"] = {"tank": {"min": [0.0, 0.0], "max": [_round(TANK_WIDTH, l0), _round(0.14, l0)]},
                     "block": [*_water_around(x0, x0 + w, y0, y0 + h, depth, l0),
                               {"material": "block", "min": [x0, y0], "max": [x0 + w, y0 + h]}]}
    if body == "surface":
        d = _as_surface_body(d, [x0, y0], [x0 + w, y0 + h], depth)
    setup = Setup("floating", scheme, l0, (w, h), depth, gap, body=body)
    return Case.from_dict(d, source="wu_floating_block"), setup


def reference(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Measured (t [s], centre height [m])."""
    a = _read_reference(reference_dir() / name)
    return a[:, 0], a[:, 1]


@dataclass
class SolidResult:
    setup: Setup
    particles: int = 0
    wall_seconds: float = 0.0
    t: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    # falling
    rms: float = float("nan")
    drop_rms: float = float("nan")
    # floating
    peak: float = float("nan")
    peak_time: float = float("nan")
    mean_after: float = float("nan")
    period: float = float("nan")
    reach_time: float = float("nan")


def trajectory(case: Case, *, threads: int | None = None, quiet: bool = False
               ) -> tuple[np.ndarray, np.ndarray, int, float]:
    """The first body's centroid height every SAMPLE s to the case's end
    (progress unless quiet); a body of surface walls from its release on,
    its times counted from there."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    if sim.core.surface_bodies:
        # a body of surface walls: timed from its release (`_as_surface_body`)
        release = next(s.body["release"] for s in case.shapes if s.body is not None)
        t, y, wall = sampled(sim, case.time.end, SAMPLE,
                             lambda s: float(s.core.surface_body_positions()[0][1]), quiet=quiet)
        t, y = np.array(t) - release, np.array(y)
        keep = t >= -1e-9
        return np.maximum(t[keep], 0.0), y[keep], sim.num_particles, wall
    t, y, wall = sampled(sim, case.time.end, SAMPLE,
                         lambda s: s.core.rigid_bodies()[0]["centroid"][1], quiet=quiet)
    return np.array(t), np.array(y), sim.num_particles, wall


def extrema(t: np.ndarray, y: np.ndarray, prominence: float = PROMINENCE) -> tuple[list[int], list[int]]:
    """Indices of the peaks and troughs of y that stand out by more than
    `prominence` from the lowest (highest) value between them and the next
    extremum of the other kind: alternating, so that noise of a sample or
    two does not count as a swing."""
    peaks, troughs = [], []
    looking_for_peak = True
    best = 0
    for i in range(1, len(y)):
        if looking_for_peak:
            if y[i] > y[best]:
                best = i
            elif y[best] - y[i] > prominence:
                peaks.append(best)
                looking_for_peak, best = False, i
        else:
            if y[i] < y[best]:
                best = i
            elif y[i] - y[best] > prominence:
                troughs.append(best)
                looking_for_peak, best = True, i
    return peaks, troughs


def floating_metrics(t: np.ndarray, y: np.ndarray, t_end: float) -> dict:
    """First peak (height, time), mean height over [0.6 s, t_end], period,
    and the time the centre first reaches REACH."""
    peaks, troughs = extrema(t, y)
    out = {"peak": float("nan"), "peak_time": float("nan"), "mean_after": float("nan"),
           "period": float("nan"),
           "reach_time": potential_flow.first_passage(t, y, REACH)}
    if peaks:
        out["peak"], out["peak_time"] = float(y[peaks[0]]), float(t[peaks[0]])
    window = (t >= FLOATING_MEAN_FROM) & (t <= t_end)
    if window.any():
        out["mean_after"] = float(y[window].mean())
    spacings = [*np.diff(t[peaks]), *np.diff(t[troughs])]
    if spacings:
        out["period"] = float(np.mean(spacings))
    return out


def drop_rms(t: np.ndarray, y: np.ndarray, te: np.ndarray, ye: np.ndarray) -> float:
    """RMS difference of the drop from the start, y(0) - y(t), against the
    record's, at the record's times while it falls: from its start to the last
    time before it first reads its final (resting) height. It leaves out
    the start height and the resting height, which the record and a
    discretised tank need not share, and keeps the dynamics."""
    m = te <= t[-1]
    te, ye = np.maximum(te[m], 0.0), ye[m]     # the record's first time is -0.7 ms
    rest = np.flatnonzero(np.abs(ye - ye[-1]) < 1e-4)[0]
    te, ye = te[:rest], ye[:rest]
    sim = y[0] - np.interp(te, t, y)
    return float(np.sqrt(np.mean((sim - (ye[0] - ye)) ** 2)))


def measure(case: Case, setup: Setup, *, threads: int | None = None,
            quiet: bool = False) -> SolidResult:
    t, y, n, wall = trajectory(case, threads=threads, quiet=quiet)
    res = SolidResult(setup, particles=n, wall_seconds=wall, t=t.tolist(), y=y.tolist())
    if setup.experiment == "falling":
        te, ye = reference(FALLING_DATA)
        m = (te >= 0) & (te <= t[-1])
        res.rms = float(np.sqrt(np.mean((np.interp(te[m], t, y) - ye[m]) ** 2)))
        res.drop_rms = drop_rms(t, y, te, ye)
    else:
        te, _ = reference(FLOATING_DATA)
        for k, v in floating_metrics(t, y, min(t[-1], te[-1])).items():
            setattr(res, k, v)
    return res


#: Wu's floating block as (PF) sees it: the experiment's tank and block, not
#: a lattice's rounding of them.
WU_FLOATING = potential_flow.Tank(TANK_WIDTH, 0.052, 0.049, 0.024, FLOATING_DENSITY)


@dataclass
class Limit:
    """The fastest (free surface) and slowest (rigid lid) rise of 2D
    potential flow from rest with the bottom `start` above the floor."""
    start: float
    fast: potential_flow.Rise
    slow: potential_flow.Rise


def start_gap(s: Setup) -> float:
    """Where (PF) starts for a run: its gap, or FLOOR_GAP on the floor."""
    return s.gap * s.l0 if s.gap else FLOOR_GAP


def potential_limits(setups: list[Setup]) -> list[Limit]:
    """The limits of every start among the floating runs (seconds each)."""
    gaps = sorted({round(start_gap(s), 9) for s in setups if s.experiment == "floating"})
    return [Limit(g, potential_flow.rise(WU_FLOATING, g, top="free"),
                  potential_flow.rise(WU_FLOATING, g, top="lid")) for g in gaps]


def experiment_floating() -> dict:
    te, ye = reference(FLOATING_DATA)
    return floating_metrics(te, ye, te[-1])


def _start(s: Setup) -> str:
    """The falling block's start, in words."""
    if abs(s.immersed - 0.5) < 1e-9:
        return "centre at the surface"
    if abs(s.immersed - 1.0) < 1e-9:
        return "top at the surface"
    return f"{100 * s.immersed:.0f} % immersed"


def _label(s: Setup) -> str:
    extra = f", {s.gap} l0 under" if s.experiment == "floating" and s.gap else (
        ", on the floor" if s.experiment == "floating" else (
            "" if abs(s.immersed - 0.5) < 1e-9 else f", {_start(s)}"))
    return f"{_model(s)}, l0 = {s.l0 * 1e3:g} mm{extra}"


def _model(s: Setup) -> str:
    """The scheme, and the body's model where it is not of particles."""
    return s.scheme + (" (surface body)" if s.body == "surface" else "")


def plot(results: list[SolidResult], out_dir: str | Path,
         limits: list[Limit] = ()) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for kind, data in (("falling", FALLING_DATA), ("floating", FLOATING_DATA)):
        rs = [r for r in results if r.setup.experiment == kind]
        if not rs:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        te, ye = reference(data)
        ax.plot(te, np.asarray(ye) * 1e3, "ko", ms=3, label="Wu et al. (2014), experiment")
        for r in rs:
            ax.plot(r.t, np.asarray(r.y) * 1e3, lw=1.2, label=_label(r.setup))
        for lim in limits if kind == "floating" else ():
            if abs(lim.start - FLOOR_GAP) < 1e-12:
                for rise, style, what in ((lim.fast, "k--", "free surface"), (lim.slow, "k:", "rigid lid")):
                    ax.plot(rise.t, rise.y * 1e3, style, lw=1.0,
                            label=f"2D potential flow, {what}, from {lim.start * 1e3:g} mm")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("block centre height [mm]")
        ax.set_title(f"Wu et al. (2014) {kind} block, demps rigid framework")
        ax.legend(fontsize=7)
        written.append(save_figure(fig, out, f"wu_{kind}_block.png"))
    return written


def table(results: list[SolidResult], limits: list[Limit] = ()) -> str:
    lines = []
    fall = [r for r in results if r.setup.experiment == "falling"]
    if fall:
        lines += ["Falling block (target: RMS error of the centre height <= 3 mm, not growing under "
                  "refinement):", "",
                  "| scheme | l0 [mm] | block [mm] | depth [mm] | start | particles | RMS error [mm] | "
                  "RMS error of the drop [mm] | wall [s] |",
                  "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {_model(r.setup)} | {r.setup.l0 * 1e3:g} | {r.setup.block[0] * 1e3:g} x "
                  f"{r.setup.block[1] * 1e3:g} | {r.setup.depth * 1e3:g} | {_start(r.setup)} | "
                  f"{r.particles} | {r.rms * 1e3:.2f} | {r.drop_rms * 1e3:.2f} | "
                  f"{r.wall_seconds:.0f} |" for r in fall]
        lines += ["", "The drop: y(0) - y(t) against the record's, while the record falls "
                  "(start and resting heights left out)."]
        lines.append("")
    flo = [r for r in results if r.setup.experiment == "floating"]
    if flo:
        e = experiment_floating()
        lines += ["Floating block (targets: first peak within 3 mm and 0.05 s, mean height after "
                  "0.6 s within 1 mm, heave period within 5 %):", "",
                  "| scheme | l0 [mm] | start | block [mm] | particles | first peak [mm] | at [s] | "
                  "mean after 0.6 s [mm] | period [s] | wall [s] |",
                  "|---|---|---|---|---|---|---|---|---|---|",
                  f"| experiment | | on the floor | 49 x 24 | | {e['peak'] * 1e3:.1f} | "
                  f"{e['peak_time']:.3f} | {e['mean_after'] * 1e3:.1f} | {e['period']:.3f} | |"]

        def f(v, scale=1.0, fmt=".1f"):
            return "-" if not np.isfinite(v) else format(v * scale, fmt)
        lines += [f"| {_model(r.setup)} | {r.setup.l0 * 1e3:g} | "
                  f"{'on the floor' if r.setup.gap == 0 else f'{r.setup.gap} l0 above'} | "
                  f"{r.setup.block[0] * 1e3:g} x {r.setup.block[1] * 1e3:g} | {r.particles} | "
                  f"{f(r.peak, 1e3)} | {f(r.peak_time, 1, '.3f')} | {f(r.mean_after, 1e3)} | "
                  f"{f(r.period, 1, '.3f')} | {r.wall_seconds:.0f} |" for r in flo]
        lines.append("")
        lines += rise_table(flo, limits, e["reach_time"])
    return "\n".join(lines)


def rise_table(flo: list[SolidResult], limits: list[Limit], experiment: float) -> list[str]:
    """The rise times against the potential-flow limits of the same start."""
    if not limits:
        return []
    lines = [f"Rise time, the centre first at {REACH * 1e3:g} mm (experiment, on the floor: "
             f"{experiment:.3f} s). 2D potential flow from rest (PF) with the still surface "
             "free (phi = 0, the fastest any 2D flow can rise: drag only slows it) or held "
             "flat (rigid lid, the slowest limit); a block on the floor is compared with the "
             f"limits from {FLOOR_GAP * 1e3:g} mm above it, which rise sooner than any lower "
             "start:", "",
             "| start | free-surface limit [s] | rigid-lid limit [s] | demps [s] |",
             "|---|---|---|---|"]
    for lim in limits:
        runs = [r for r in flo if abs(start_gap(r.setup) - lim.start) < 1e-9]
        demps = "; ".join(f"{r.reach_time:.3f} ({_label(r.setup)})" for r in runs) or "-"
        lines.append(f"| {lim.start * 1e3:g} mm above the floor | {lim.fast.reaches(REACH):.3f} | "
                     f"{lim.slow.reaches(REACH):.3f} | {demps} |")
    lines.append("")
    return lines


def summary(r: SolidResult) -> str:
    if r.setup.experiment == "falling":
        return (f"falling block ({_label(r.setup)}): RMS error {r.rms * 1e3:.2f} mm, "
                f"of the drop {r.drop_rms * 1e3:.2f} mm")
    return (f"floating block ({_label(r.setup)}): first peak {r.peak * 1e3:.1f} mm at "
            f"{r.peak_time:.3f} s, mean after 0.6 s {r.mean_after * 1e3:.1f} mm, "
            f"period {r.period:.3f} s, centre at {REACH * 1e3:g} mm at {r.reach_time:.3f} s")


#: The settled floating block: the run's end and where the average begins [s].
SETTLED_END, SETTLED_FROM = 3.0, 1.5
#: Its resolutions: the error is of the order of l0, so two of them.
SETTLED_L0 = (0.004, 0.002)


def water_level(sim: Simulation, lo: float, hi: float) -> float:
    """The still-water level away from a body spanning [lo, hi] in x: the
    mean over the l0-wide columns of water farther than (hi - lo)/2 from it
    of their highest particle centre, plus l0/2 (the surface half a
    spacing above it)."""
    x, kind, l0 = sim.positions(), sim.kind(), sim.case.l0
    water = x[kind == KIND_FLUID]
    far = water[(water[:, 0] < lo - (hi - lo) / 2) | (water[:, 0] > hi + (hi - lo) / 2)]
    columns = np.round(far[:, 0] / l0)
    return float(np.mean([far[columns == c, 1].max() for c in np.unique(columns)]) + l0 / 2)


@dataclass
class Settled:
    """The floating block at rest, means over [SETTLED_FROM, SETTLED_END]:
    its centre height and the still-water level (`water_level`) against 2D
    statics of the simulated tank (Archimedes, the water's area kept), and
    the heave left (rms of the centre height)."""
    l0: float
    block: tuple[float, float]
    centre: float
    level: float
    static_centre: float
    static_level: float
    heave_rms: float
    #: Water left standing on the block's top (`water_on_top`), weight [N/m].
    water_on_top: float = 0.0

    @property
    def water_on_top_draft(self) -> float:
        """The draft [m] that weight adds: it over rho_w g w."""
        return self.water_on_top / (1000.0 * 9.81 * self.block[0])


def static_floating(case_setup: Setup, tank_width: float) -> tuple[float, float]:
    """(centre, level) of the simulated block floating at rest: draft
    (rho_b/rho_w) h, and the water's area, the tank's to the still depth
    less the block's (all under water at the start), unchanged."""
    w, h = case_setup.block
    draft = FLOATING_DENSITY / 1000.0 * h
    level = (tank_width * case_setup.depth - w * h + w * draft) / tank_width
    return level - draft + h / 2, level


def water_on_top(sim: Simulation) -> float:
    """The weight [N/m] of the water particles standing on the body's top:
    centres over its width, not below its top row. A particle method's
    single particles on a flat top have no neighbours beside them and no
    pressure gradient along it, so they do not drain (docs/validation.md)."""
    x, kind, l0 = sim.positions(), sim.kind(), sim.case.l0
    body = x[kind == KIND_SOLID]
    lo, hi, top = body[:, 0].min() - l0 / 2, body[:, 0].max() + l0 / 2, body[:, 1].max()
    water = x[kind == KIND_FLUID]
    on = (water[:, 1] > top - 0.25 * l0) & (water[:, 0] > lo) & (water[:, 0] < hi)
    return float(on.sum()) * l0 ** 2 * 1000.0 * 9.81


def settled(l0: float, scheme: str = "modern", *, threads: int | None = None) -> Settled:
    """Wu's floating block started one l0 above the floor, run until its
    heave has died down, read every 2 SAMPLE s."""
    case, setup = floating_case(l0, scheme, gap=1, end=SETTLED_END)
    sim = Simulation.from_case(case, threads=threads)
    centre, level, on_top, k = [], [], [], 0
    while sim.time < SETTLED_END - 1e-9:
        k += 1
        sim.advance(k * SAMPLE * 2)
        if sim.time >= SETTLED_FROM - 1e-9:
            x = sim.positions()[sim.kind() == KIND_SOLID, 0]
            centre.append(sim.core.rigid_bodies()[0]["centroid"][1])
            level.append(water_level(sim, x.min() - l0 / 2, x.max() + l0 / 2))
            on_top.append(water_on_top(sim))
    c = np.array(centre)
    sc, sl = static_floating(setup, case.tank.max[0] - case.tank.min[0])
    return Settled(l0, setup.block, float(c.mean()), float(np.mean(level)), sc, sl, float(c.std()),
                   float(np.mean(on_top)))


def settled_table(results: list[Settled]) -> str:
    lines = ["Floating block at rest (started 1 l0 above the floor, means over "
             f"{SETTLED_FROM:g}-{SETTLED_END:g} s) against 2D statics of the simulated tank "
             "(draft (rho_b/rho_w) h, the water's area kept; the experiment's mean after 0.6 s "
             "is 43.9 mm):", "",
             "| l0 [mm] | block [mm] | centre [mm] | static [mm] | gap [mm] | water level [mm] | "
             "static [mm] | gap [mm] | heave rms [mm] | water standing on the block [% of its weight] "
             "| the draft it adds [mm] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r.l0 * 1e3:g} | {r.block[0] * 1e3:g} x {r.block[1] * 1e3:g} | "
              f"{r.centre * 1e3:.2f} | {r.static_centre * 1e3:.2f} | "
              f"{(r.centre - r.static_centre) * 1e3:+.2f} | {r.level * 1e3:.2f} | "
              f"{r.static_level * 1e3:.2f} | {(r.level - r.static_level) * 1e3:+.2f} | "
              f"{r.heave_rms * 1e3:.2f} | "
              f"{100 * r.water_on_top / (FLOATING_DENSITY * 9.81 * r.block[0] * r.block[1]):.1f} | "
              f"{r.water_on_top_draft * 1e3:.2f} |" for r in results]
    return "\n".join(lines + [""])


#: The window after impact over which the mud drop's lump pressure is read [s].
LUMP_WINDOW = 0.1


@dataclass
class LumpPressure:
    """Steps from impact to impact + LUMP_WINDOW in which every solid
    particle of the mud drop reads p = 0 (the issue's "stiff solids lose
    their pressure"), and of them the steps in which the water touching the
    lump is itself under pressure: some water particle within r_e of a
    solid particle reads p > 0 (`pressed_steps`). A lump in its own dry
    crater or in flight reads p = 0 because the water round it does; only
    the pressed steps are a lump that loses the pressure the water puts on
    it. Impact: the first step that ends with a solid particle centre at or
    below the still-water level."""
    framework: str
    impact: float
    steps: int
    zero_steps: int
    pressed_steps: int = 0

    @property
    def fraction(self) -> float:
        return self.zero_steps / self.steps if self.steps else float("nan")

    @property
    def pressed_fraction(self) -> float:
        return self.pressed_steps / self.steps if self.steps else float("nan")


def water_pressed(x_solid: np.ndarray, x_water: np.ndarray, p_water: np.ndarray, reach: float) -> bool:
    """Whether some water particle within `reach` of a solid particle reads
    p > 0."""
    from scipy.spatial import cKDTree
    wet = x_water[p_water > 0.0]
    if len(wet) == 0 or len(x_solid) == 0:
        return False
    d, _ = cKDTree(wet).query(x_solid, k=1, distance_upper_bound=reach)
    return bool(np.isfinite(d).any())


def lump_pressure(case: Case, *, threads: int | None = None) -> LumpPressure:
    """Count the steps of `case` (the mud drop in some framework) after
    impact in which the solid phase reads p = 0 everywhere, and those of
    them in which the water within r_e of the lump reads p > 0."""
    sim = Simulation.from_case(case, threads=threads)
    kind = np.asarray(sim.kind())
    solid, water = kind == KIND_SOLID, kind == KIND_FLUID
    reach = case.scheme["re_number_density"] * case.l0
    level, up = case.water_level, case.dim - 1
    while sim.positions()[solid, up].min() > level:
        sim.step()
    impact, steps, zero, pressed = sim.time, 0, 0, 0
    while sim.time < impact + LUMP_WINDOW - 1e-12:
        sim.step()
        steps += 1
        p = sim.pressure()
        if (p[solid] == 0.0).all():
            zero += 1
            x = sim.positions()
            pressed += water_pressed(x[solid], x[water], p[water], reach)
    return LumpPressure(case.framework, impact, steps, zero, pressed)


def lump_pressure_table(results: list[LumpPressure]) -> str:
    lines = [f"Mud drop, steps from impact to impact + {LUMP_WINDOW:g} s in which every solid "
             "particle reads p = 0, and of them those in which water within r_e of the lump "
             "reads p > 0 (the lump loses the water's pressure; target: rigid and DEM-coupled "
             "no more often than two-fluid):",
             "", "| framework | impact [s] | steps | all p = 0 | share | of them, water round it at p > 0 | share |",
             "|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.framework} | {r.impact:.4f} | {r.steps} | {r.zero_steps} | "
                     f"{100 * r.fraction:.0f} % | {r.pressed_steps} | {100 * r.pressed_fraction:.1f} % |")
    return "\n".join(lines) + "\n"
