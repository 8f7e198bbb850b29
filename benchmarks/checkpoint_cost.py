#!/usr/bin/env python3
"""What a checkpoint at every output time costs (docs/guide.md, "Resuming a run").

Runs each case whole, as `demps run` does (frames, CSV files, run.json),
with the default checkpoint settings (`checkpoint.at_outputs = true`: one
checkpoint after every output time) and with `at_outputs = false` (the
settings before it: one every 600 s of wall time, so none in these runs,
plus the one at the end), alternating the two `--repeat` times so that the
load of a shared machine falls on both alike. Prints, per case and
setting, the fastest wall time, the checkpoints written and their size,
and the difference.

    python benchmarks/checkpoint_cost.py [--cases mud_drop,dam_break] [--repeat 2] [--threads N]
"""
import argparse
import tempfile
import time
from pathlib import Path

from demps.case import Case, load_case
from demps.orchestrate import open_simulation

ROOT = Path(__file__).resolve().parents[1]


def case_with(path: Path, at_outputs: bool, out: Path) -> Case:
    d = load_case(path).resolved()
    d["checkpoint"]["at_outputs"] = at_outputs
    d["output"]["directory"] = str(out)
    return Case.from_dict(d, source=str(path))


def timed_run(case: Case, threads: int | None) -> tuple[float, int, int]:
    """Wall time of the whole run (building the case excluded), checkpoints
    written and the bytes of the last one."""
    sim = open_simulation(case, threads=threads)
    t0 = time.perf_counter()
    sim.run(quiet=True, force=True)
    wall = time.perf_counter() - t0
    cks = sorted((Path(case.output.directory) / "checkpoints").glob("step_*.h5"))
    return wall, len(cks), cks[-1].stat().st_size if cks else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="mud_drop,dam_break")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    for name in args.cases.split(","):
        path = ROOT / "cases" / f"{name}.toml"
        best = {True: float("inf"), False: float("inf")}
        written = {}
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(args.repeat):
                for at_outputs in (True, False):
                    case = case_with(path, at_outputs, Path(tmp) / str(at_outputs))
                    wall, _, size = timed_run(case, args.threads)
                    best[at_outputs] = min(best[at_outputs], wall)
                    steps_outputs = len(list((Path(tmp) / str(at_outputs) / "frames")
                                             .glob("particles_*.vtu")))
                    written[at_outputs] = (steps_outputs if at_outputs else 1, size)
        for at_outputs in (True, False):
            n, size = written[at_outputs]
            label = "at every output time" if at_outputs else "at the end only    "
            print(f"{name}: checkpoints {label}: {best[at_outputs]:6.2f} s "
                  f"({n} checkpoints of {size / 1e3:.0f} kB)")
        a, b = best[False], best[True]
        print(f"{name}: difference {b - a:+.2f} s ({100 * (b - a) / a:+.1f} %), "
              f"{1e3 * (b - a) / max(written[True][0], 1):.1f} ms per checkpoint")


if __name__ == "__main__":
    main()
