"""Progress reporting, on stderr, for everything that takes more than a few seconds.

Runs, over simulated time (`make_reporter`): on a terminal a tqdm bar whose
length is simulated seconds, with tqdm's ETA and a postfix of steps/s, dt,
PPE iterations and Courant number. Otherwise (CI logs, pipes, or
progress=False): a line after the first steps, then one at every crossed
10 % of the run and at least every LINE_SECONDS between, so a log shows a
slow run is alive without a line per step.

Counts of items (`make_counter`: the frames `demps plot` reads and draws,
the frames `--movie` encodes): a bar over the items on a terminal, lines at
the same 10 % / LINE_SECONDS rule otherwise, each with elapsed time and
ETA, from QUIET_SECONDS on (a count done sooner says nothing).

Commands made of several runs (`Overall`: the sub-runs of `demps validate`,
the frameworks of `demps compare`): a line as each part starts, with its
number, the whole command's share done, elapsed time and ETA; while a part
runs, every bar and line of its run ends with the whole's share and ETA.
The parts are weighted by their expected cost, so the ETA of a command
whose later runs are larger is not the first run's time the number of runs.
Reporters made while a part is open (`Overall.part`) pick it up themselves,
so the code that runs the part needs no knowledge of it.

Set-up (`stage`): a line when the set-up of a big run starts, and how long
it took when over SLOW_SECONDS.

quiet: nothing at all, from any of these.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time as _time
from contextvars import ContextVar
from typing import Iterator, Sequence, TextIO

__all__ = ["Reporter", "BarReporter", "LineReporter", "make_reporter", "format_duration",
           "Counter", "make_counter", "Overall", "stage", "setup_stage", "LINE_SECONDS",
           "SLOW_SECONDS"]

#: Not on a terminal: a progress line at least this often (s) while something runs.
LINE_SECONDS = 30.0
#: ... and at every crossed multiple of this fraction of it.
LINE_FRACTION = 0.1
#: A set-up that takes longer than this (s) says how long it took.
SLOW_SECONDS = 2.0
#: Not on a terminal, a count of items (frames) says nothing for this long (s):
#: a plot of a few frames is done by then.
QUIET_SECONDS = 1.0


def format_duration(seconds: float) -> str:
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def _eta(elapsed: float, frac: float) -> str:
    """Time left at `frac` done after `elapsed` s, at the rate so far."""
    if not frac > 0:
        return "?"
    return format_duration(elapsed * max(0.0, 1.0 - frac) / frac)


def _isatty(stream) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


def _columns(stream) -> int:
    try:
        return os.get_terminal_size((stream or sys.stderr).fileno()).columns
    except (OSError, ValueError, AttributeError):
        return 0


def _tqdm_width(stream) -> dict:
    # a terminal that reports 0 columns (some ptys) would get an empty bar
    return {"dynamic_ncols": True} if _columns(stream) > 0 else {"ncols": 100}


class _Throttle:
    """When a non-terminal progress line is due: at the first report, at
    every crossed LINE_FRACTION, at least every LINE_SECONDS, and at the end;
    none in the first `after` seconds (a task done by then says nothing)."""

    def __init__(self, after: float = 0.0, clock=_time.perf_counter):
        self.clock, self.after = clock, after
        self._start = clock()
        self._next = LINE_FRACTION
        self._last: float | None = None

    def due(self, frac: float) -> bool:
        now = self.clock()
        if now - self._start < self.after:
            return False
        crossed = frac + 1e-9 >= self._next
        first = self._last is None
        if not (first or crossed or now - self._last >= LINE_SECONDS):
            return False
        while self._next <= frac + 1e-9:
            self._next += LINE_FRACTION
        self._last = now
        return True


# --- commands of several parts -------------------------------------------------

#: The part of an `Overall` that is running now (None outside one).
_PART: ContextVar[tuple["Overall", int] | None] = ContextVar("demps_progress_part", default=None)


class Overall:
    """Progress of a command made of several parts (runs), weighted by
    their expected cost (`weights`, any unit; equal when all are 0).

        overall = Overall("validate", weights, quiet=args.quiet)
        for i, job in enumerate(jobs):
            with overall.part(i, job.title):
                job.run()          # its reporters add the overall share and ETA
        overall.close()
    """

    def __init__(self, what: str, weights: Sequence[float], *, quiet: bool = False,
                 stream: TextIO | None = None, clock=_time.perf_counter):
        w = [max(float(x), 0.0) for x in weights]
        self.weights = w if sum(w) > 0 else [1.0] * len(w)
        self.what, self.quiet, self.clock = what, quiet, clock
        self.stream = stream if stream is not None else sys.stderr
        self._done = 0.0  # summed weight of the finished parts
        self._t0 = clock()

    @property
    def total(self) -> float:
        return sum(self.weights) or 1.0

    def fraction(self, index: int, part_fraction: float) -> float:
        """The whole's share done while part `index` is `part_fraction` done."""
        f = min(max(part_fraction, 0.0), 1.0)
        return min((self._done + self.weights[index] * f) / self.total, 1.0)

    def status(self, index: int, part_fraction: float) -> str:
        """"<what> 34%, elapsed 1:02, ETA 2:00" for part `index` at `part_fraction`."""
        frac = self.fraction(index, part_fraction)
        elapsed = self.clock() - self._t0
        return (f"{self.what} {100 * frac:.0f}% done, elapsed {format_duration(elapsed)}, "
                f"ETA {_eta(elapsed, frac)}")

    @contextlib.contextmanager
    def part(self, index: int, title: str) -> Iterator[None]:
        """Run part `index` (from 0) inside the block: a line as it starts;
        reporters made inside it report the whole's share too."""
        if not self.quiet:
            print(f"demps: {self.what} [{index + 1}/{len(self.weights)}] {title} "
                  f"({self.status(index, 0.0)})", file=self.stream, flush=True)
        token = _PART.set((self, index))
        try:
            yield
        finally:
            _PART.reset(token)
            self._done += self.weights[index]

    def close(self) -> None:
        if not self.quiet:
            n = len(self.weights)
            print(f"demps: {self.what}: {n} run{'s' if n != 1 else ''} in "
                  f"{format_duration(self.clock() - self._t0)}", file=self.stream, flush=True)


def _overall_text(part_fraction: float) -> str:
    """The running part's whole-command status, "" outside an `Overall`."""
    active = _PART.get()
    return "" if active is None else active[0].status(active[1], part_fraction)


# --- runs, over simulated time ------------------------------------------------

class Reporter:
    """Does nothing; the interface of the reporters below."""

    def __init__(self, t0: float, end: float):
        self.t0, self.end = t0, end

    def fraction(self, time: float) -> float:
        span = self.end - self.t0
        return 1.0 if span <= 0 else min(max((time - self.t0) / span, 0.0), 1.0)

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        pass

    def close(self) -> None:
        pass


def _rate(steps_per_second: float) -> str:
    """Steps/s to show: whole numbers, two digits below 10 (a big run's
    0.3 steps/s must not read 0)."""
    return f"{steps_per_second:.2g}" if steps_per_second < 10 else f"{steps_per_second:.0f}"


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
        self.bar = tqdm(total=max(end - t0, 0.0), desc=desc, unit="s", file=stream,
                        mininterval=0.25, **_tqdm_width(stream),
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s "
                                   "[{elapsed}<{remaining}{postfix}]")

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        sps, dt, it, c = _chunk_info(chunk)
        whole = _overall_text(self.fraction(time))
        self.bar.set_postfix_str(f"{_rate(sps)} steps/s, dt={dt:.2e}, PPE={it}, C={c:.2f}"
                                 + (f" | {whole}" if whole else ""), refresh=False)
        done = min(time - self.t0, self.bar.total)
        self.bar.update(done - self._done)
        self._done = done

    def close(self) -> None:
        self.bar.close()


class LineReporter(Reporter):
    """A line after the first steps, at every crossed 10 % of simulated
    time and at least every LINE_SECONDS of wall time."""

    def __init__(self, t0: float, end: float, stream: TextIO | None = None):
        super().__init__(t0, end)
        self.stream = stream if stream is not None else sys.stderr
        self._wall0 = _time.perf_counter()
        self._throttle = _Throttle()

    def update(self, time: float, chunk: dict, total_steps: int) -> None:
        frac = self.fraction(time)
        if not self._throttle.due(frac):
            return
        elapsed = _time.perf_counter() - self._wall0
        sps, dt, it, c = _chunk_info(chunk)
        whole = _overall_text(frac)
        print(f"demps: t = {time:.4g}/{self.end:.4g} s ({100 * frac:3.0f}%), "
              f"{total_steps} steps, {_rate(sps)} steps/s, dt = {dt:.2e} s, PPE {it}, "
              f"C = {c:.2f}, elapsed {format_duration(elapsed)}, ETA {_eta(elapsed, frac)}"
              + (f"; {whole}" if whole else ""),
              file=self.stream, flush=True)


def make_reporter(t0: float, end: float, progress: bool = True, quiet: bool = False,
                  stream: TextIO | None = None) -> Reporter:
    """A bar if progress and the stream is a terminal, lines otherwise, nothing if quiet."""
    if quiet:
        return Reporter(t0, end)
    stream = stream if stream is not None else sys.stderr
    if progress and _isatty(stream):
        return BarReporter(t0, end, stream=stream)
    return LineReporter(t0, end, stream=stream)


# --- counts of items ------------------------------------------------------------

class Counter:
    """Progress over `total` items (frames); this one says nothing."""

    def __init__(self, total: int, what: str):
        self.total, self.what, self.count = int(total), what, 0

    def advance(self, n: int = 1) -> None:
        self.count += n

    def close(self) -> None:
        pass


class _BarCounter(Counter):
    def __init__(self, total: int, what: str, unit: str, stream: TextIO):
        super().__init__(total, what)
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, desc=f"demps: {what}", unit=f" {unit}", file=stream,
                        mininterval=0.25, **_tqdm_width(stream))

    def advance(self, n: int = 1) -> None:
        super().advance(n)
        self.bar.update(n)

    def close(self) -> None:
        self.bar.close()


class _LineCounter(Counter):
    def __init__(self, total: int, what: str, unit: str, stream: TextIO):
        super().__init__(total, what)
        self.unit, self.stream = unit, stream
        self._wall0 = _time.perf_counter()
        self._throttle = _Throttle(after=QUIET_SECONDS)

    def advance(self, n: int = 1) -> None:
        super().advance(n)
        frac = self.count / self.total if self.total > 0 else 1.0
        if not self._throttle.due(frac):
            return
        elapsed = _time.perf_counter() - self._wall0
        print(f"demps: {self.what}: {self.unit} {self.count}/{self.total} ({100 * frac:3.0f}%), "
              f"elapsed {format_duration(elapsed)}, ETA {_eta(elapsed, frac)}",
              file=self.stream, flush=True)


def make_counter(total: int, what: str, *, unit: str = "frame", quiet: bool = False,
                 stream: TextIO | None = None) -> Counter:
    """Progress over `total` items: a bar on a terminal, lines otherwise,
    nothing if quiet. Call `advance()` after each item and `close()` at the end."""
    if quiet:
        return Counter(total, what)
    stream = stream if stream is not None else sys.stderr
    if _isatty(stream):
        return _BarCounter(total, what, unit, stream)
    return _LineCounter(total, what, unit, stream)


# --- set-up ------------------------------------------------------------------------

@contextlib.contextmanager
def stage(what: str, *, announce: bool, quiet: bool = False,
          stream: TextIO | None = None) -> Iterator[None]:
    """Time the block: "demps: <what> ..." as it starts when `announce`
    (a big run), and "demps: <what>: took X s" after it when over SLOW_SECONDS."""
    stream = stream if stream is not None else sys.stderr
    if announce and not quiet:
        print(f"demps: {what} ...", file=stream, flush=True)
    t0 = _time.perf_counter()
    yield
    took = _time.perf_counter() - t0
    if took > SLOW_SECONDS and not quiet:
        print(f"demps: {what}: took {format_duration(took)}", file=stream, flush=True)


#: A run whose case may hold this many particles announces its set-up.
BIG_RUN_PARTICLES = 20_000


def setup_stage(name: str, particles: int, *, quiet: bool = False,
                stream: TextIO | None = None):
    """`stage` around building a run (its particles, the core's state and
    neighbour grid): announced when the case may hold BIG_RUN_PARTICLES or
    more (`particles`: the case's upper bound)."""
    return stage(f"setting up {name} (up to {particles:,} particles)",
                 announce=particles >= BIG_RUN_PARTICLES, quiet=quiet, stream=stream)
