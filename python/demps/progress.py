"""Progress reporting over simulated time.

On a terminal: a tqdm bar whose length is simulated seconds, with tqdm's ETA
and a postfix of steps/s, dt, PPE iterations and Courant number. Otherwise
(CI logs, pipes, or progress=False): one short line every ~10 % of the run.
quiet: nothing at all.
"""

from __future__ import annotations

import os
import sys
import time as _time
from typing import TextIO

__all__ = ["Reporter", "BarReporter", "LineReporter", "make_reporter", "format_duration"]


def format_duration(seconds: float) -> str:
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


class Reporter:
    """Does nothing; the interface of the reporters below."""

    def __init__(self, t0: float, end: float):
        self.t0, self.end = t0, end

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        pass

    def close(self) -> None:
        pass


def _chunk_info(chunk: dict) -> tuple[float, float, int, float]:
    """(steps/s, dt, ppe iterations, courant) of one `advance` summary."""
    last = chunk.get("last") or {}
    wall = chunk.get("wall_seconds") or 0.0
    sps = chunk.get("steps", 0) / wall if wall > 0 else 0.0
    return (sps, float(last.get("dt", float("nan"))), int(last.get("ppe_iterations", 0)),
            float(last.get("courant", float("nan"))))


class BarReporter(Reporter):
    def __init__(self, t0: float, end: float, stream: TextIO | None = None,
                 desc: str = "demps"):
        super().__init__(t0, end)
        from tqdm import tqdm

        self._done = 0.0
        # a terminal that reports 0 columns (some ptys) would get an empty bar
        width = {"dynamic_ncols": True} if _columns(stream) > 0 else {"ncols": 100}
        self.bar = tqdm(total=max(end - t0, 0.0), desc=desc, unit="s", file=stream,
                        mininterval=0.25, **width,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s "
                                   "[{elapsed}<{remaining}{postfix}]")

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        sps, dt, it, c = _chunk_info(chunk)
        self.bar.set_postfix_str(f"{sps:.0f} steps/s, dt={dt:.2e}, PPE={it}, C={c:.2f}",
                                 refresh=False)
        done = min(time - self.t0, self.bar.total)
        self.bar.update(done - self._done)
        self._done = done

    def close(self) -> None:
        self.bar.close()


def _columns(stream) -> int:
    try:
        return os.get_terminal_size((stream or sys.stderr).fileno()).columns
    except (OSError, ValueError, AttributeError):
        return 0


class LineReporter(Reporter):
    """A line at every crossed 10 % of simulated time."""

    def __init__(self, t0: float, end: float, stream: TextIO | None = None,
                 every: float = 0.1):
        super().__init__(t0, end)
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self._next = every
        self._wall0 = _time.perf_counter()

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        span = self.end - self.t0
        frac = 1.0 if span <= 0 else (time - self.t0) / span
        if frac + 1e-9 < self._next:
            return
        while self._next <= frac + 1e-9:
            self._next += self.every
        elapsed = _time.perf_counter() - self._wall0
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("inf")
        sps, dt, it, c = _chunk_info(chunk)
        print(f"demps: t = {time:.4g}/{self.end:.4g} s ({100 * frac:3.0f}%), "
              f"{total_steps} steps, {sps:.0f} steps/s, dt = {dt:.2e} s, PPE {it}, "
              f"C = {c:.2f}, elapsed {format_duration(elapsed)}, "
              f"ETA {format_duration(eta) if eta != float('inf') else '?'}",
              file=self.stream, flush=True)


def make_reporter(t0: float, end: float, progress: bool = True, quiet: bool = False,
                  stream: TextIO | None = None) -> Reporter:
    """A bar if progress and the stream is a terminal, lines otherwise, nothing if quiet."""
    if quiet:
        return Reporter(t0, end)
    stream = stream if stream is not None else sys.stderr
    isatty = getattr(stream, "isatty", lambda: False)()
    if progress and isatty:
        return BarReporter(t0, end, stream=stream)
    return LineReporter(t0, end, stream=stream)
