"""Validation cases: each runs a shipped case, measures it against an
analytic solution or experiment, and draws the figures of docs/."""

import time as _time
from pathlib import Path
from typing import Callable

from ..progress import make_reporter


def sampled(sim, end: float, every: float, read: Callable[[object], float], *,
            quiet: bool = False) -> tuple[list[float], list[float], float]:
    """Advance `sim` to `end` with progress, landing every `every` s; the
    times (from the start), `read(sim)` at each and the wall seconds."""
    reporter = make_reporter(sim.time, end, quiet=quiet)
    t, v = [sim.time], [read(sim)]
    start = _time.perf_counter()
    k = 0
    while sim.time < end - 1e-9:
        k += 1
        s = sim.advance(min(end, k * every))
        reporter.update(sim.time, s, sim.step_count)
        t.append(sim.time)
        v.append(read(sim))
    reporter.close()
    return t, v, _time.perf_counter() - start


def save_figure(fig, out: str | Path, name: str, dpi: int = 120) -> Path:
    """Lay `fig` out, write it as out/name (making the folder) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(out) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
