"""`demps compare`: one case in several solid frameworks, the paper's Fig. 2.

Each framework runs the same particle layout (case.framework overridden)
into OUT/<framework>; the figure shows every run at impact + 0.02, 0.04,
0.06, 0.08 and 0.10 s (the columns of Gotoh et al. 2003, Fig. 2). The
impact time is measured, not assumed: the first output time at which the
lowest solid particle reaches the still-water level (depth_below_surface
>= 0 in solid_metrics.csv), linearly interpolated between the two output
times around it, and averaged over the runs (the lump falls freely until
then, the same in every framework).

Progress (stderr, none with quiet): a line as each framework's run starts,
with the whole comparison's share done and ETA, which each run's progress
repeats (demps.progress.Overall); the figure says how long it took when
slow.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

from .case import Case, CaseError
from .figures import compare_figure
from .frameworks import SOLID
from .orchestrate import open_simulation, run_case
from .output import RunOutput
from .progress import Overall, stage

__all__ = ["AFTER_IMPACT", "VARIANTS", "MODELS", "variant_case", "impact_time", "predicted_impact", "check_end", "read_solid_metrics",
           "metrics_at", "compare"]

#: Columns of Fig. 2: seconds after impact.
AFTER_IMPACT = (0.02, 0.04, 0.06, 0.08, 0.10)

#: Rows that run a framework with case keys set: name -> (framework, keys).
#: dem-mps+spin is dem-mps with the grains' spin felt by the water
#: (dem.rotation_coupling, docs/physics.md §16.8; docs/validation.md says what
#: it changes in the table).
VARIANTS: dict[str, tuple[str, dict]] = {
    "dem-mps+spin": ("dem-mps", {"dem.rotation_coupling": True}),
}

#: Every name `--models` takes: the frameworks with a solid phase, then the variants.
MODELS = (*SOLID, *VARIANTS)


def variant_case(case: Case, model: str, out: Path) -> Case:
    """`case` as row `model` runs it, into `out`/`model`: a framework, or a
    variant's framework with its keys."""
    framework, keys = VARIANTS.get(model, (model, {}))
    return case.with_overrides(framework=framework, keys=keys or None,
                               directory=str(out / model))


def read_solid_metrics(run_dir: str | Path) -> list[dict[str, float]]:
    path = Path(run_dir) / RunOutput.SOLID_CSV
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir}: no {RunOutput.SOLID_CSV} (written by runs with a "
                                f"solid phase: {', '.join(SOLID)})")
    with open(path, newline="", encoding="utf-8") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def impact_time(rows: list[dict[str, float]]) -> float:
    """When the lowest solid particle first reaches the still-water level."""
    for a, b in zip(rows, rows[1:]):
        if a["depth_below_surface"] < 0.0 <= b["depth_below_surface"]:
            f = -a["depth_below_surface"] / (b["depth_below_surface"] - a["depth_below_surface"])
            return a["time"] + f * (b["time"] - a["time"])
    if rows and rows[0]["depth_below_surface"] >= 0.0:
        return rows[0]["time"]
    raise ValueError("the solid never reaches the water level in this run")


def predicted_impact(case: Case) -> float:
    """When the lowest solid particle reaches the still-water level in free
    fall from its start (inf if it never does): for each solid shape, its
    lowest particle centre h above the level, falling at v0 (down) under g
    (down), reaches it at t = (sqrt(v0^2 + 2 g h) - v0)/g. Before impact
    the solid meets nothing (no air), so this is what `impact_time`
    measures, to the output interval."""
    level, l0 = case.water_level, case.l0
    g = -case.gravity[-1]
    first = math.inf
    for s in (*case.blocks, *case.lumps):
        if case.materials[s.material].phase != "solid":
            continue
        low = (s.min[-1] + 0.5 * l0 if hasattr(s, "min")
               else s.center[-1] - s.half_extent(l0)[-1])
        h, v = low - level, -s.velocity[-1]
        if h <= 0.0:
            return 0.0
        if g > 0.0:
            t = (math.sqrt(max(v * v + 2.0 * g * h, 0.0)) - v) / g
        else:
            t = h / v if v > 0.0 else math.inf
        first = min(first, t)
    return first


def check_end(case: Case, given: bool = False) -> None:
    """Refuse, before any run, an end time that leaves no column of the
    figure: the first is impact + AFTER_IMPACT[0], and one output interval
    more, since the measured impact is read from the frames (the mud drop:
    0.1466 s predicted, 0.1474 s measured with frames every 0.002 s).
    `given`: the end came from --end (named so), not from time.end."""
    impact = predicted_impact(case)
    key = "--end" if given else "time.end"
    if math.isinf(impact):
        raise CaseError(case.source, key, case.time.end,
                        "no solid ever reaches the still-water level (none falls towards it), "
                        "so the figure has no impact to count from")
    need = impact + AFTER_IMPACT[0] + case.output.interval
    if case.time.end < need:
        every = impact + AFTER_IMPACT[-1] + case.output.interval
        raise CaseError(case.source, key, case.time.end,
                        f"the runs would end before the first column of the figure, impact + "
                        f"{AFTER_IMPACT[0]} s (the solid reaches the still-water level at "
                        f"t = {impact:.4g} s in free fall; the first column needs the runs to "
                        f"reach {need:.4g} s with output.interval = {case.output.interval:g} s); "
                        f"use {key} >= {_round_up(need)}, or >= {_round_up(every)} for every "
                        f"column")


def _round_up(x: float) -> str:
    """x rounded up to 4 significant figures (so that it passes the check)."""
    e = math.floor(math.log10(x)) - 3
    return f"{math.ceil(x / 10.0 ** e) * 10.0 ** e:.4g}"


def metrics_at(rows: list[dict[str, float]], time: float) -> dict[str, float]:
    """The row nearest `time`."""
    return min(rows, key=lambda r: abs(r["time"] - time))


def compare(case: Case, models: Sequence[str], out: str | Path, *, threads: int | None = None,
            progress: bool = True, quiet: bool = False, figure: str | Path | None = None,
            end_given: bool = False) -> dict:
    """Run `case` in each framework or variant (`VARIANTS`) of `models`, draw Fig. 2 and return
    {"figure", "impact", "times", "runs": {model: dir}, "metrics": {model: [rows]},
    "wall_seconds": {model: s}}. An end before the first column is refused
    before anything runs (`check_end`)."""
    out = Path(out)
    cases = {m: variant_case(case, m, out) for m in models}
    check_end(case, given=end_given)
    for c in cases.values():
        if c.framework_spec.uses_dem:
            # the DEM's stability refusal needs the built grains: build them
            # now, so that a later run's refusal does not come after the others ran
            open_simulation(c, threads=threads)
    runs, wall = {}, {}
    # The frameworks run the same particles to the same end: equal weights.
    overall = Overall("compare", [1.0] * len(models), quiet=quiet)
    for i, (m, c) in enumerate(cases.items()):
        with overall.part(i, f"{m} -> {out / m}"):
            # The runs under `out` are this comparison's own: a new one replaces them.
            r = run_case(c, threads=threads, progress=progress, quiet=quiet, force=True)
        runs[m], wall[m] = Path(r.out_dir), r.wall_seconds
    overall.close()
    table = {m: read_solid_metrics(d) for m, d in runs.items()}
    impacts = [impact_time(rows) for rows in table.values()]
    impact = sum(impacts) / len(impacts)
    last = min(rows[-1]["time"] for rows in table.values())
    after = [a for a in AFTER_IMPACT if impact + a <= last + 1e-9]
    if not after:  # the measured impact came later than free fall predicts
        raise CaseError(case.source, "time.end", last,
                        f"the runs end before impact + {AFTER_IMPACT[0]} s (impact measured "
                        f"at {impact:.4f} s): run them longer (--end)")
    times = [impact + a for a in after]
    png = Path(figure) if figure is not None else out / "fig2_compare.png"
    with stage(f"drawing {png}", announce=not quiet, quiet=quiet):
        compare_figure({m: runs[m] for m in models}, times, png,
                       labels=[f"impact + {a:.2f} s" for a in after])
    return {"figure": png, "impact": impact, "times": times, "after": after, "runs": runs,
            "metrics": {m: [metrics_at(table[m], t) for t in times] for m in models},
            "wall_seconds": wall}


#: how the table prints each column: (header, format of one value)
_TABLE = {
    "clusters_bonded": ("clusters_bon", lambda v: f"{int(v):>12d}"),
    "clusters_touching": ("clusters_tou", lambda v: f"{int(v):>12d}"),
    "width": ("width", lambda v: f"{v * 100:>10.2f}cm"),
    "thickness": ("thickness", lambda v: f"{v * 100:>10.2f}cm"),
    "depth_below_surface": ("depth_below_", lambda v: f"{v * 100:>10.2f}cm"),
    "splash_height": ("splash_heigh", lambda v: f"{v * 100:>10.2f}cm"),
    "broken_bonds": ("broken_bonds", lambda v: f"{int(v):>12d}"),
    # the disturbance of the water (demps.solid_metrics): the frames' own
    # units, J per unit depth in 2D, the volume in l0^dim units is the count
    "water_raised": ("water_raised", lambda v: f"{int(v):>12d}"),
    "raised_potential_energy": ("raised_PE[J]", lambda v: f"{v:>12.4g}"),
    "water_kinetic_energy": ("water_KE[J]", lambda v: f"{v:>12.4g}"),
    "splash_connected": ("splash_conne", lambda v: f"{v * 100:>10.2f}cm"),
}


def format_table(result: dict) -> str:
    """The solid metrics of every run at the figure's times, as text (the
    water's energies in J, per metre of depth in 2D)."""
    head = f"{'framework':<10} {'after':>6} " + " ".join(f"{h:>12}" for h, _ in _TABLE.values())
    lines = [f"impact at t = {result['impact']:.4f} s (lowest solid at the still-water level)",
             head]
    for m, rows in result["metrics"].items():
        for a, r in zip(result["after"], rows):
            cells = [f"{'-':>12}" if math.isnan(r.get(c, math.nan)) else fmt(r[c])
                     for c, (_, fmt) in _TABLE.items()]
            lines.append(f"{m:<10} {a:>6.2f} " + " ".join(cells))
        lines.append(f"{m:<10} wall time {result['wall_seconds'][m]:.1f} s")
    return "\n".join(lines)
