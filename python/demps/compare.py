"""`demps compare`: one case in several solid frameworks, the paper's Fig. 2.

Each framework runs the same particle layout (case.framework overridden)
into OUT/<framework>; the figure shows every run at impact + 0.02, 0.04,
0.06, 0.08 and 0.10 s (the columns of Gotoh et al. 2003, Fig. 2). The
impact time is measured, not assumed: the first output time at which the
lowest solid particle reaches the still-water level (depth_below_surface
>= 0 in solid_metrics.csv), linearly interpolated between the two output
times around it, and averaged over the runs (the lump falls freely until
then, the same in every framework).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

from .case import Case
from .figures import compare_figure
from .frameworks import SOLID
from .orchestrate import run_case
from .output import RunOutput

__all__ = ["AFTER_IMPACT", "impact_time", "read_solid_metrics", "metrics_at", "compare"]

#: Columns of Fig. 2: seconds after impact.
AFTER_IMPACT = (0.02, 0.04, 0.06, 0.08, 0.10)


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


def metrics_at(rows: list[dict[str, float]], time: float) -> dict[str, float]:
    """The row nearest `time`."""
    return min(rows, key=lambda r: abs(r["time"] - time))


def compare(case: Case, models: Sequence[str], out: str | Path, *, threads: int | None = None,
            progress: bool = True, quiet: bool = False, figure: str | Path | None = None
            ) -> dict:
    """Run `case` in each framework of `models`, draw Fig. 2 and return
    {"figure", "impact", "times", "runs": {model: dir}, "metrics": {model: [rows]},
    "wall_seconds": {model: s}}."""
    out = Path(out)
    runs, wall = {}, {}
    for m in models:
        c = case.with_overrides(framework=m, directory=str(out / m))
        if not quiet:
            print(f"demps: compare: {m}", flush=True)
        # The runs under `out` are this comparison's own: a new one replaces them.
        r = run_case(c, threads=threads, progress=progress, quiet=quiet, force=True)
        runs[m], wall[m] = Path(r.out_dir), r.wall_seconds
    table = {m: read_solid_metrics(d) for m, d in runs.items()}
    impacts = [impact_time(rows) for rows in table.values()]
    impact = sum(impacts) / len(impacts)
    last = min(rows[-1]["time"] for rows in table.values())
    after = [a for a in AFTER_IMPACT if impact + a <= last + 1e-9]
    if not after:
        raise ValueError(f"the runs end at {last:g} s, before impact + {AFTER_IMPACT[0]} s "
                         f"(impact at {impact:.4f} s): run them longer (--end)")
    times = [impact + a for a in after]
    png = Path(figure) if figure is not None else out / "fig2_compare.png"
    compare_figure({m: runs[m] for m in models}, times, png,
                   labels=[f"impact + {a:.2f} s" for a in after])
    return {"figure": png, "impact": impact, "times": times, "after": after, "runs": runs,
            "metrics": {m: [metrics_at(table[m], t) for t in times] for m in models},
            "wall_seconds": wall}


def format_table(result: dict) -> str:
    """The solid metrics of every run at the figure's times, as text."""
    cols = ("clusters_bonded", "clusters_touching", "width", "thickness",
            "depth_below_surface", "splash_height", "broken_bonds")
    head = f"{'framework':<10} {'after':>6} " + " ".join(f"{c[:12]:>12}" for c in cols)
    lines = [f"impact at t = {result['impact']:.4f} s (lowest solid at the still-water level)",
             head]
    for m, rows in result["metrics"].items():
        for a, r in zip(result["after"], rows):
            cells = []
            for c in cols:
                v = r[c]
                cells.append(f"{'-':>12}" if math.isnan(v) else
                             f"{int(v):>12d}" if c.startswith(("clusters", "broken")) else
                             f"{v * 100:>10.2f}cm")
            lines.append(f"{m:<10} {a:>6.2f} " + " ".join(cells))
        lines.append(f"{m:<10} wall time {result['wall_seconds'][m]:.1f} s")
    return "\n".join(lines)
