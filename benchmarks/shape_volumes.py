#!/usr/bin/env python3
"""The discretisation error of [[geometry.shape]] (docs/validation.md, "Shapes").

For each shape at l0 = 1 cm, the volume its lattice sites stand for
(N l0^dim) against its exact volume, as the case loader states it; random
centres (a uniform offset within one lattice cell, `--samples` of them,
seeded) give the largest and rms error. A mesh sphere needs trimesh
(`pip install 'demps[mesh]'`); without it that row is left out. Prints a
Markdown table. About 20 s on 2 cores.

    python benchmarks/shape_volumes.py [--samples 50]
"""
import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from demps.case import Case

L0 = 0.01


def case(dim, shape, source="volumes.toml"):
    lo, hi = [0.0] * dim, [0.4] * dim
    return Case.from_dict({
        "case": {"dim": dim}, "particles": {"l0": L0}, "time": {"end": 0.1, "dt": 5e-4},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
        "geometry": {"tank": {"min": lo, "max": hi}, "shape": [dict(shape, material="water")]},
    }, source=source)


def error(dim, shape, source="volumes.toml"):
    s = case(dim, shape, source).shape_summary()[0]
    return s["volume_error"], s["particles"]


def row(name, dim, make, samples, rng, source="volumes.toml"):
    """make(offset) -> the shape with its centre moved by offset (in l0)."""
    site, n = error(dim, make(np.full(dim, 0.5)), source)
    corner, _ = error(dim, make(np.zeros(dim)), source)
    rand = np.array([error(dim, make(rng.random(dim)), source)[0] for _ in range(samples)])
    return (f"| {name} | {n} | {100 * site:+.2f} % | {100 * corner:+.2f} % | "
            f"{100 * np.abs(rand).max():.2f} % | {100 * math.sqrt((rand ** 2).mean()):.2f} % |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=50)
    args = ap.parse_args()
    rng = np.random.default_rng(20)
    c2, c3 = np.full(2, 0.2), np.full(3, 0.2)
    print("| shape (l0 = 1 cm) | sites | centre on a site | on a cell corner | random: largest "
          "| random: rms |")
    print("|---|---|---|---|---|---|")
    print(row("disk D = 20 l0", 2, lambda o: {"type": "disk", "center": list(c2 + o * L0),
                                               "diameter": 0.2}, args.samples, rng))
    print(row("disk D = 10 l0", 2, lambda o: {"type": "disk", "center": list(c2 + o * L0),
                                               "diameter": 0.1}, args.samples, rng))
    print(row("box 10.5 x 6.3 l0 turned 30 deg", 2,
              lambda o: {"type": "box", "center": list(c2 + o * L0), "size": [0.105, 0.063],
                         "rotation": 30.0}, args.samples, rng))
    print(row("triangle, legs 20 l0", 2,
              lambda o: {"type": "polygon", "vertices": [[0.1, 0.1], [0.3, 0.1], [0.1, 0.3]],
                         "translate": list(o * L0)}, args.samples, rng))
    print(row("sphere D = 20 l0", 3, lambda o: {"type": "sphere", "center": list(c3 + o * L0),
                                                 "diameter": 0.2}, max(5, args.samples // 5),
              rng))
    print(row("cylinder D = 10 l0, L = 12 l0, axis (1, 1, 0)", 3,
              lambda o: {"type": "cylinder", "center": list(c3 + o * L0), "diameter": 0.1,
                         "length": 0.12, "axis": [1.0, 1.0, 0.0]}, max(5, args.samples // 5),
              rng))
    try:
        import trimesh
    except ImportError:
        return
    with tempfile.TemporaryDirectory() as tmp:
        sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
        sphere.export(Path(tmp) / "sphere.stl")
        src = str(Path(tmp) / "case.toml")
        print(row("mesh icosphere (5 120 faces) D = 20 l0, against the mesh's volume", 3,
                  lambda o: {"type": "mesh", "file": "sphere.stl",
                             "translate": list(c3 + o * L0)}, 3, rng, source=src))


if __name__ == "__main__":
    main()
