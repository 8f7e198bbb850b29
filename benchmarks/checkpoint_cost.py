#!/usr/bin/env python3
"""What a checkpoint at every output time costs (docs/guide.md, "Resuming a run").

Runs each case whole, as `demps run` does (frames, CSV files, run.json),
with the default checkpoint settings (`checkpoint.at_outputs = true`: one
checkpoint after every output time) and with `at_outputs = false` (the
settings before it: one every 600 s of wall time, so none in these runs,
plus the one at the end), alternating the two `--repeat` times so that the
load of a shared machine falls on both alike. Prints, per case and
setting, the fastest wall time, the checkpoints written and their size,
the time spent writing them (measured around each write, which the load
of other processes disturbs much less than the wall time of a whole run)
and the differences.

    python benchmarks/checkpoint_cost.py [--cases mud_drop,dam_break] [--repeat 2] [--threads N]
"""
import argparse
import tempfile
import time
from pathlib import Path

from demps.case import Case, load_case
from demps.checkpoint import Checkpointer
from demps.orchestrate import open_simulation

ROOT = Path(__file__).resolve().parents[1]


def case_with(path: Path, at_outputs: bool, out: Path) -> Case:
    d = load_case(path).resolved()
    d["checkpoint"]["at_outputs"] = at_outputs
    d["output"]["directory"] = str(out)
    return Case.from_dict(d, source=str(path))


class _WriteClock:
    """Time spent in Checkpointer.write, summed (installed around it)."""

    def __init__(self):
        self.seconds, self.count = 0.0, 0
        real = Checkpointer.write

        def timed(ckpt, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return real(ckpt, *args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0
                self.count += 1

        Checkpointer.write = timed


CLOCK = _WriteClock()


def timed_run(case: Case, threads: int | None) -> tuple[float, float, int, int]:
    """Wall time of the whole run (building the case excluded), time spent
    writing checkpoints (the first one's import of h5py excluded: every run
    pays it once, at its end), checkpoints written and the bytes of the newest."""
    _h5py_imported()
    sim = open_simulation(case, threads=threads)
    CLOCK.seconds, CLOCK.count = 0.0, 0
    t0 = time.perf_counter()
    sim.run(quiet=True, force=True)
    wall = time.perf_counter() - t0
    cks = sorted((Path(case.output.directory) / "checkpoints").glob("step_*"),
                 key=lambda p: p.stat().st_mtime)
    return wall, CLOCK.seconds, CLOCK.count, cks[-2 if len(cks) > 1 else -1].stat().st_size


def _h5py_imported() -> None:
    import h5py  # noqa: F401 - imported before the timing, as in a long run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="mud_drop,dam_break")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    for name in args.cases.split(","):
        path = ROOT / "cases" / f"{name}.toml"
        best = {True: float("inf"), False: float("inf")}
        writing, written = {}, {}
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(args.repeat):
                for at_outputs in (True, False):
                    case = case_with(path, at_outputs, Path(tmp) / str(at_outputs))
                    wall, w, n, size = timed_run(case, args.threads)
                    if wall < best[at_outputs]:
                        best[at_outputs], writing[at_outputs] = wall, w
                    written[at_outputs] = (n, size)
        for at_outputs in (True, False):
            n, size = written[at_outputs]
            label = "at every output time" if at_outputs else "at the end only     "
            print(f"{name}: checkpoints {label}: {best[at_outputs]:6.2f} s, {n} checkpoints "
                  f"({size / 1e3:.0f} kB each), {writing[at_outputs]:.3f} s writing them")
        a, b = best[False], best[True]
        wa, wb = writing[False], writing[True]
        extra = max(written[True][0] - written[False][0], 1)
        print(f"{name}: wall time {b - a:+.2f} s ({100 * (b - a) / a:+.1f} %); writing "
              f"{wb - wa:+.3f} s ({100 * (wb - wa) / a:+.1f} % of the run, "
              f"{1e3 * (wb - wa) / extra:.1f} ms per checkpoint)")


if __name__ == "__main__":
    main()
