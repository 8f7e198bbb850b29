"""Walls of any shape as surfaces against walls of particles
(`python -m demps.validation.surface_walls`; docs/validation.md, "Surface
walls of any shape"; docs/physics.md §18.9).

Still water over a sloped bed: `cases/still_water_slope.toml` (2D, a 1:5
bed from x = 0.2 m, water 0.2 m deep, 2 s) with the bed as a plane, as a
polygon, both surface walls, and as a polygon of wall particles in a tank
of wall particles; and in 3D a 1:2 ramp (0.3 x 0.06 m tank, water 0.15 m
deep, 1 s) as a plane, a mesh (STL) and a mesh of wall particles. Each is
measured by `hydrostatic.measure` (the pressure binned by height, which
over a sloped bed is still rho g (H - z), over the second half of the run).

Regular waves on a beach: `cases/wave_slope.toml` (the beach of wall
particles) against `cases/wave_slope_surface.toml` (every wall a surface):
particles, the gauges' wave heights by `waves.fit` over 4-7 s, the
largest speed, the run time.
"""

from __future__ import annotations

import argparse
import tempfile
import time as clock
from pathlib import Path

import numpy as np

from ..case import Case, load_case
from ..geometry import KIND_FLUID
from ..output import RunOutput, read_pvd, read_vtu
from ..simulation import Simulation
from ..shipped import case_path
from . import hydrostatic
from .waves import fit

__all__ = ["still_slope", "ramp_3d", "still_rows", "shoreline", "gauge_heights", "run_up", "main"]

#: The 2D bed's polygon (the plane's solid within the tank).
BED = [[0.2, 0.0], [0.5, 0.0], [0.5, 0.06]]


def still_slope(kind: str) -> Case:
    """cases/still_water_slope.toml with its bed as `kind`: "plane",
    "polygon" (surface walls) or "particles" (wall particles, tank too)."""
    base = load_case(case_path("still_water_slope"))
    d = base.resolved()
    if kind == "polygon":
        d["geometry"]["shape"][0] = {"type": "polygon", "wall": True, "walls": "surface",
                                     "vertices": BED}
    elif kind == "particles":
        d["geometry"]["tank"]["walls"] = "particles"
        d["geometry"]["shape"][0] = {"type": "polygon", "wall": True, "vertices": BED}
    elif kind != "plane":
        raise ValueError(f"kind {kind!r}: plane, polygon or particles")
    return Case.from_dict(d, source=base.source)


def ramp_3d(kind: str, folder: Path, end: float = 1.0) -> Case:
    """3D still water 0.15 m deep over a 1:2 ramp from x = 0.1 m: "plane",
    "mesh" (a prism written as an STL into `folder`, both surface walls) or
    "particles" (the mesh of wall particles, the tank too)."""
    import trimesh  # optional: demps[mesh]

    v = np.array([[0.1, -0.05, 0.0], [0.3, -0.05, 0.0], [0.3, -0.05, 0.1],
                  [0.1, 0.11, 0.0], [0.3, 0.11, 0.0], [0.3, 0.11, 0.1]])
    f = [[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [0, 3, 5], [0, 5, 2]]
    m = trimesh.Trimesh(v, f, process=True)
    m.fix_normals()
    m.export(Path(folder) / "ramp.stl")
    shape = {"plane": {"type": "plane", "wall": True, "walls": "surface",
                       "point": [0.1, 0.0, 0.0], "normal": [-1.0, 0.0, 2.0]},
             "mesh": {"type": "mesh", "wall": True, "walls": "surface", "file": "ramp.stl"},
             "particles": {"type": "mesh", "wall": True, "file": "ramp.stl"}}[kind]
    d = {"case": {"name": f"ramp_3d_{kind}", "dim": 3}, "particles": {"l0": 0.01},
         "time": {"end": end, "dt": 1e-3},
         "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
         "geometry": {"tank": {"min": [0.0, 0.0, 0.0], "max": [0.3, 0.06, 0.25],
                               "walls": "particles" if kind == "particles" else "surface"},
                      "block": [{"material": "water", "min": [0.0, 0.0, 0.0],
                                 "max": [0.3, 0.06, 0.15]}],
                      "shape": [shape]}}
    return Case.from_dict(d, source=str(Path(folder) / "ramp_3d.toml"))


def still_rows(threads: int | None = None, surface_only: bool = False) -> list[str]:
    """The still-water table's rows: each variant run and measured (the
    surface walls' only if `surface_only`)."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tail = () if surface_only else ("particles",)
        cases = [(f"2D 1:5 bed, {k}", still_slope(k)) for k in ("plane", "polygon", *tail)]
        cases += [(f"3D 1:2 ramp, {k}", ramp_3d(k, Path(tmp))) for k in ("plane", "mesh", *tail)]
        for name, case in cases:
            t0 = clock.perf_counter()
            n = case.estimated_particles
            r = hydrostatic.measure(case, settle=case.time.end / 2, threads=threads, quiet=True)
            rows.append(f"| {name} | {n} | {r.bottom_pressure_ratio:.4f} | {r.rel_l2_error:.4f} | "
                        f"{r.pressure_spread:.4f} | {r.max_rms_speed:.3f} | {r.wall_passes} | "
                        f"{clock.perf_counter() - t0:.0f} |")
    return rows


def shoreline(kind: str, scheme: dict | None = None, end: float = 1.0,
              threads: int | None = None) -> tuple[float, float, float, str]:
    """Still water 6 cm deep meeting a 1:5 beach from x = 0.1 m at
    x = 0.4 m (a shoreline), `kind` "polygon" (a surface wall) or
    "particles", with the [scheme] keys `scheme`: (largest speed over the
    run [m/s], largest speed at the end [m/s], rms speed at the end
    [m/s], how it ended)."""
    surface = kind != "particles"
    shape = {"type": "polygon", "wall": True, "vertices": [[0.1, 0.0], [0.6, 0.0], [0.6, 0.1]],
             **({"walls": "surface"} if surface else {})}
    d = {"case": {"name": f"shoreline_{kind}", "dim": 2}, "particles": {"l0": 0.01},
         "time": {"end": end, "dt": 1e-3}, "scheme": dict(scheme or {}),
         "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
         "geometry": {"tank": {"min": [0.0, 0.0], "max": [0.6, 0.3],
                               "walls": "surface" if surface else "particles"},
                      "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.6, 0.06]}],
                      "shape": [shape]}}
    sim = Simulation.from_case(Case.from_dict(d, source="shoreline.toml"), threads=threads)
    fluid = sim.kind() == KIND_FLUID
    top, last, t, rms = 0.0, 0.0, 0.0, 0.0
    while t < end - 1e-9:
        t += 0.05
        try:
            sim.advance(t)
        except Exception as e:  # the run stops: report how
            return top, last, rms, f"stopped at {sim.time:.3f} s ({str(e).split(':')[-1].strip()[:60]})"
        sp = np.linalg.norm(sim.velocities()[fluid], axis=1)
        last, rms = float(sp.max()), float(np.sqrt((sp ** 2).mean()))
        top = max(top, last)
    return top, last, rms, "ran"


def gauge_heights(run_dir: str | Path, start: float = 4.0, end: float = 7.0,
                  period: float = 1.028) -> dict[str, float]:
    """Crest-to-trough height [m] of each gauge of a finished run's
    probes.csv over [start, end] (`waves.fit`)."""
    data = np.genfromtxt(Path(run_dir) / RunOutput.PROBES_CSV, delimiter=",", names=True)
    t = data["time"]
    keep = (t >= start) & (t <= end)
    return {name: fit(t[keep], data[name][keep], period)[0]
            for name in data.dtype.names if name != "time"}


def run_up(run_dir: str | Path, start: float = 4.0, end: float = 7.0, toe: float = 2.5,
           slope: float = 0.2, still: float = 0.2, l0: float = 0.01) -> tuple[float, float, float]:
    """(highest, mean of the frames' highest) water particle within 2 l0 of
    the beach (from x = `toe`, rising `slope`) above the still level
    `still` [m] over the frames of [start, end], and the largest water
    speed there [m/s]."""
    n = np.array([-slope, 1.0]) / np.hypot(slope, 1.0)
    tops, fastest = [], 0.0
    for t, path in read_pvd(Path(run_dir) / "particles.pvd"):
        if not start - 1e-9 <= t <= end + 1e-9:
            continue
        f = read_vtu(path)
        water = f.point_data["kind"] == KIND_FLUID
        x = f.points[water][:, :2]
        fastest = max(fastest, float(np.linalg.norm(f.point_data["velocity"][water], axis=1).max()))
        near = (x[:, 0] > toe) & ((x - [toe, 0.0]) @ n < 2 * l0)
        tops.append(float(x[near, 1].max()) - still if near.any() else -still)
    return max(tops), float(np.mean(tops)), fastest


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--shoreline", action="store_true", help="the shoreline table only")
    ap.add_argument("--end", type=float, default=1.0, help="the shoreline runs' end [s] (default 1)")
    ap.add_argument("--surface-only", action="store_true",
                    help="the still-water table's surface-wall rows only (not the wall particles')")
    ap.add_argument("--runs", nargs=2, metavar=("PARTICLES_RUN", "SURFACE_RUN"),
                    help="finished runs of wave_slope and wave_slope_surface: their gauges")
    a = ap.parse_args(argv)
    if a.runs:
        for run in a.runs:
            h = gauge_heights(run)
            top, mean, fastest = run_up(run)
            print(run, {k: round(100 * v, 2) for k, v in h.items()}, "cm; run-up "
                  f"{100 * top:.1f} cm highest, {100 * mean:.1f} cm mean of the frames'; "
                  f"largest speed {fastest:.2f} m/s (4-7 s)")
        return
    if a.shoreline:
        print(f"| beach | scheme keys | largest speed [m/s] | largest at {a.end:g} s [m/s] | "
              f"rms speed at {a.end:g} s [m/s] | run |")
        print("|---|---|---|---|---|---|")
        for kind, keys in (("polygon", {}), ("polygon", {"surface_condition": "particle"}),
                           ("polygon", {"name": "paper"}), ("particles", {})):
            top, last, rms, how = shoreline(kind, keys, end=a.end, threads=a.threads)
            print(f"| {kind} | {keys or 'modern'} | {top:.2f} | {last:.2f} | {rms:.3f} | {how} |", flush=True)
        return
    print("| case | particles | bottom p / rho g H | L2 error | spread / rho g H | "
          "rms speed [m/s] | wall passes | run time [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for row in still_rows(a.threads, a.surface_only):
        print(row, flush=True)


if __name__ == "__main__":
    main()
