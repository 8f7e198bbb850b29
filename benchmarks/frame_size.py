#!/usr/bin/env python3
"""Bytes per frame at about 12 000 particles (docs/validation.md, "Frame size").

Builds the dam break (cases/dam_break.toml) at l0 = a/64 = 3.125 mm:
8 192 water and 3 616 wall and dummy particles, 11 808 in all, runs it to
`--time` (default 0.1 s, the column collapsing, so positions and fields are
no longer a lattice), then writes that state as one frame with the default
fields in each output form and prints the bytes of each:

* raw: appended raw binary, every particle (output.compress = false,
  output.walls = "every_frame");
* zlib: the same, compressed (output.walls = "every_frame");
* zlib, walls once: compressed, the wall and dummy particles in the static
  file (the default), with the static file's own size (written once).

    python benchmarks/frame_size.py [--time 0.1] [--threads N]
"""
import argparse
import tempfile
import time
from pathlib import Path

from demps.case import Case, load_case
from demps.output import STATIC_FRAME, RunOutput
from demps.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
L0 = 0.2 / 64


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time", type=float, default=0.1)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    d = load_case(ROOT / "cases" / "dam_break.toml").resolved()
    d["particles"]["l0"] = L0
    d["time"]["dt"] = d["time"]["dt_max"] = 2.5e-4
    case = Case.from_dict(d, source="dam_break at l0 = a/64")
    sim = Simulation.from_case(case, threads=args.threads)
    t0 = time.perf_counter()
    sim.advance(args.time)
    print(f"{sim.num_particles} particles, t = {sim.time:.3g} s after "
          f"{sim.step_count} steps ({time.perf_counter() - t0:.0f} s)")
    fields = case.output.fields
    with tempfile.TemporaryDirectory() as tmp:
        for name, compress, once in (("raw", False, False), ("zlib", True, False),
                                     ("zlib, walls once", True, True)):
            out = RunOutput(Path(tmp) / name.replace(" ", "_").replace(",", ""), fields,
                            compress=compress, static_walls=once)
            t1 = time.perf_counter()
            frame = out.write_frame(sim)  # frame 0: writes the static file too
            ms = 1e3 * (time.perf_counter() - t1)
            size = frame.stat().st_size
            static = out.frame_dir / STATIC_FRAME
            extra = (f", static file {static.stat().st_size:,} bytes once"
                     if static.is_file() else "")
            print(f"{name:<17} {size:>10,} bytes per frame ({ms:.0f} ms to write){extra}")


if __name__ == "__main__":
    main()
