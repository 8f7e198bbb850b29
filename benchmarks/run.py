"""demps benchmarks: speed per particle-step, time per phase, PPE
iterations, memory and threads, for the cases of docs/performance.md.

    python benchmarks/run.py                    # every benchmark (about 15 min on 2 cores)
    python benchmarks/run.py --quick            # the small ones (about 1 min)
    python benchmarks/run.py --only dam2d_160k --threads 1
    python benchmarks/run.py --out benchmarks/results/mine.json
    python benchmarks/run.py --only dam3d_50k_front,dam3d_50k_surface_front

Each benchmark runs in a fresh interpreter, so its peak memory is its own.
A run builds the case, takes a few warm-up steps (buffers reach their
size), then times a fixed number of steps of fixed dt. The mud drop runs
whole (impact + 0.1 s). The `_implicit` variants take one implicit DEM
step per MPS step (dem.integrator = "implicit") instead of 100 explicit
sub-steps. The `_surface` variants build the tank's walls as
planes (geometry.tank.walls = "surface") instead of wall and dummy
particles. The `_front` runs go whole to T = t sqrt(2g/a) = 1.98 and report
the surge front x/a there and the simulated seconds per wall second.
Printed: one table; written: JSON with the machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

# name: (kind, size parameter, timed steps). The timed steps are whole
# multiples of the AMG rebuild interval (scheme.amg_rebuild_interval = 20),
# so each window pays its share of hierarchy set-ups.
BENCHMARKS = {
    "dam2d_7k": ("dam2d", 48, 200),
    "dam2d_10k": ("dam2d", 60, 160),
    "dam2d_40k": ("dam2d", 130, 60),
    "dam2d_160k": ("dam2d", 270, 40),
    "dam2d_640k": ("dam2d", 550, 20),
    "dam3d_50k": ("dam3d", 18, 20),
    "dam3d_200k": ("dam3d", 30, 20),
    "dam3d_50k_surface": ("dam3d", (18, "surface"), 20),
    "dam3d_50k_front": ("dam3d_front", (18, "particles"), None),
    "dam3d_50k_surface_front": ("dam3d_front", (18, "surface"), None),
    "dem_heavy": ("dem_heavy", 42, 20),
    "dem_heavy_implicit": ("dem_heavy", (42, "implicit"), 20),
    "mud_drop_dem-mps": ("mud_drop", "dem-mps", None),
    "mud_drop_dem-mps_implicit": ("mud_drop", "dem-mps/implicit", None),
    "mud_drop_two-fluid": ("mud_drop", "two-fluid", None),
    "mud_drop_rigid": ("mud_drop", "rigid", None),
}
QUICK = ("dam2d_7k", "dam2d_10k", "mud_drop_dem-mps", "mud_drop_two-fluid", "mud_drop_rigid")


def dam2d(n: int) -> dict:
    """Koshizuka & Oka's dam break, column a x 2a (a = n l0) in a 4a x 5a tank."""
    l0 = 0.2 / n
    return {
        "case": {"name": f"dam2d_{n}", "dim": 2},
        "particles": {"l0": l0},
        "time": {"end": 1.0, "dt": 0.15 * l0 / math.sqrt(2 * 9.81 * 0.4)},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
        "geometry": {"tank": {"min": [0.0, 0.0], "max": [0.8, 1.0]},
                     "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.2, 0.4]}]},
    }


def dam3d(n: int, walls: str = "particles") -> dict:
    """A 3D dam break: column a x a x 2a (a = n l0) in a 4a x a x 2.5a tank,
    its walls as particles or as planes (`walls` = "surface")."""
    a = 0.2
    l0 = a / n
    return {
        "case": {"name": f"dam3d_{n}", "dim": 3},
        "particles": {"l0": l0},
        "time": {"end": 1.0, "dt": 0.15 * l0 / math.sqrt(2 * 9.81 * 2 * a)},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
        "geometry": {"tank": {"min": [0.0, 0.0, 0.0], "max": [4 * a, a, 2.5 * a], "walls": walls},
                     "block": [{"material": "water", "min": [0.0, 0.0, 0.0],
                                "max": [a, a, 2 * a]}]},
    }


#: Martin & Moyce's T = t sqrt(2 g / a) of the front comparison.
FRONT_T = 1.98


def dam3d_front(n: int, walls: str) -> dict:
    """`dam3d` run whole to T = FRONT_T."""
    d = dam3d(n, walls)
    d["time"]["end"] = FRONT_T / math.sqrt(2 * 9.81 / 0.2)
    return d


def surge_front(x: np.ndarray, a: float, l0: float, min_neighbours: int = 3) -> float:
    """x_front / a: the farthest fluid particle in the lower half column
    (z < a/2) with at least `min_neighbours` others within 2.1 l0 (so that
    a lone droplet is not the front), as demps.validation.dam_break measures
    it in 2D."""
    r = 2.1 * l0
    low = x[x[:, -1] < 0.5 * a]
    cell = np.floor(low / r).astype(np.int64)
    cells: dict = {}
    for idx, c in enumerate(map(tuple, cell)):
        cells.setdefault(c, []).append(idx)
    best = -math.inf
    offsets = list(itertools.product((-1, 0, 1), repeat=x.shape[1]))
    for c, members in cells.items():
        cand = [j for o in offsets for j in cells.get(tuple(ci + oi for ci, oi in zip(c, o)), ())]
        d2 = ((low[cand][None, :, :] - low[members][:, None, :]) ** 2).sum(axis=-1)
        ok = np.count_nonzero(d2 < r * r, axis=1) - 1 >= min_neighbours
        if ok.any():
            best = max(best, float(low[members][ok, 0].max()))
    return best / a


def dem_heavy(side: int, integrator: str = "explicit") -> dict:
    """A cohesive mud lump (a hexagon of side `side`: 3 s (s - 1) + 1 grains)
    falling into a pool, dem-mps with the paper's 100 sub-steps (explicit)
    or one implicit DEM step per MPS step."""
    l0 = 0.002
    a = 1.0746 * l0
    width = 2 * (side - 1) * a
    tank_w = round(3 * width / l0) * l0
    depth = 40 * l0
    half_h = (side - 1) * a * math.sqrt(3) / 2
    return {
        "case": {"name": "dem_heavy", "dim": 2, "framework": "dem-mps"},
        "particles": {"l0": l0},
        "time": {"end": 1.0, "dt": 2e-5},
        "dem": {"substeps": 100 if integrator == "explicit" else 1, "integrator": integrator},
        "materials": {"water": {"density": 1000.0, "viscosity": 1e-6},
                      "mud": {"density": 2650.0, "phase": "solid", "normal_stiffness": 1e4,
                              "shear_stiffness": 1e3, "normal_damping": 20.0,
                              "shear_damping": 2.0}},
        "geometry": {"tank": {"min": [0.0, 0.0], "max": [tank_w, round((depth + 2 * half_h
                                                                          + 20 * l0) / l0) * l0]},
                     "block": [{"material": "water", "min": [0.0, 0.0], "max": [tank_w, depth]}],
                     "lump": [{"material": "mud", "center": [tank_w / 2, depth + half_h + 2 * l0],
                               "side": side, "velocity": [0.0, -1.0]}]},
    }


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version()}


def rss_mb() -> float:
    """Peak resident memory of this process so far [MB]."""
    import resource

    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024 if sys.platform != "darwin" else kb / 2**20


def child(name: str, threads: int | None) -> dict:
    """Run one benchmark in this process; returns its record."""
    import demps
    from demps.case import Case, load_case
    from demps.native import load_core

    core = load_core()
    if threads:
        core.set_threads(threads)
    kind, size, steps = BENCHMARKS[name]
    base_rss = rss_mb()
    if kind == "mud_drop":
        framework, _, integrator = size.partition("/")
        case = load_case(ROOT / "cases" / "mud_drop.toml").with_overrides(framework=framework)
        if integrator:  # one implicit DEM step per MPS step
            case = dataclasses.replace(case, dem=dataclasses.replace(
                case.dem, integrator=integrator, substeps=1))
    else:
        build = {"dam2d": dam2d, "dam3d": dam3d, "dam3d_front": dam3d_front, "dem_heavy": dem_heavy}[kind]
        d = build(*size) if isinstance(size, tuple) else build(size)
        case = Case.from_dict(d, source=name)
    t0 = time.perf_counter()
    sim = demps.open_simulation(case)
    setup = time.perf_counter() - t0
    n = sim.num_particles
    if steps is None:  # the whole run, as `demps run` does it (without output)
        t0 = time.perf_counter()
        s = sim.advance(case.time.end)
    else:
        sim.advance(5 * case.time.dt)  # warm-up: buffers reach their size
        t0 = time.perf_counter()
        s = sim.advance(sim.time + steps * case.time.dt)
    wall = time.perf_counter() - t0
    nsteps = int(s["steps"])
    phases = {k: v / nsteps for k, v in s["phase_seconds"].items()}
    peak = rss_mb()
    extra = {}
    if kind == "dam3d_front":
        fluid = sim.kind() == 0
        extra = {"front_T": FRONT_T, "front_x_over_a": surge_front(sim.positions()[fluid], 0.2, case.l0),
                 "simulated_seconds_per_wall_second": sim.time / wall,
                 "fluid_particles": int(np.count_nonzero(fluid))}
    return {**extra,
        "name": name, "particles": n, "steps": nsteps, "threads": int(core.threads()),
        "setup_seconds": setup, "wall_seconds": wall,
        "seconds_per_step": wall / nsteps, "particle_steps_per_second": n * nsteps / wall,
        "phase_seconds_per_step": phases,
        "ppe_iterations_mean": s["ppe_iterations_total"] / nsteps,
        "ppe_iterations_max": s["ppe_iterations_max"],
        "dem_contact_updates_per_second": s["dem_contact_updates"] / wall,
        "peak_rss_mb": peak, "bytes_per_particle": (peak - base_rss) * 2**20 / n,
        "neighbour_pairs": int(sim.core.neighbour_pairs),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma list of benchmarks: " + ", ".join(BENCHMARKS))
    ap.add_argument("--quick", action="store_true", help="only " + ", ".join(QUICK))
    ap.add_argument("--threads", type=int, help="worker threads (default: all cores)")
    ap.add_argument("--out", help="JSON file (default: benchmarks/results/<host>-<threads>t.json)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.child, a.threads)))
        return 0
    # The whole-run front comparisons only on request (--only).
    names = a.only.split(",") if a.only else list(QUICK if a.quick else
                                                  [b for b in BENCHMARKS if not b.endswith("_front")])
    unknown = [x for x in names if x not in BENCHMARKS]
    if unknown:
        ap.error(f"unknown benchmark(s) {', '.join(unknown)}")
    records = []
    head = (f"{'benchmark':<20} {'particles':>9} {'steps':>6} {'ms/step':>9} {'Mps/s':>7} "
            f"{'nbr':>5} {'ops':>5} {'asm':>5} {'pre':>5} {'cg':>5} {'solid':>5} {'PPE it':>6} "
            f"{'MB':>6} {'B/p':>6}")
    print(head)
    for name in names:
        cmd = [sys.executable, __file__, "--child", name] + (
            ["--threads", str(a.threads)] if a.threads else [])
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            print(f"{name:<20} failed: {p.stderr.strip().splitlines()[-1:]}")
            continue
        r = json.loads(p.stdout.strip().splitlines()[-1])
        records.append(r)
        ph = r["phase_seconds_per_step"]
        pct = {k: 100 * v / r["seconds_per_step"] for k, v in ph.items()}
        print(f"{name:<20} {r['particles']:>9} {r['steps']:>6} {1e3 * r['seconds_per_step']:>9.2f} "
              f"{r['particle_steps_per_second'] / 1e6:>7.3f} {pct['neighbours']:>4.0f}% "
              f"{pct['operators']:>4.0f}% {pct['ppe_assembly']:>4.0f}% "
              f"{pct['ppe_preconditioner']:>4.0f}% {pct['ppe_solve']:>4.0f}% {pct['solids']:>4.0f}% "
              f"{r['ppe_iterations_mean']:>6.1f} {r['peak_rss_mb']:>6.0f} "
              f"{r['bytes_per_particle']:>6.0f}", flush=True)
        if "front_x_over_a" in r:
            print(f"{'':<20} front x/a = {r['front_x_over_a']:.3f} at T = {r['front_T']}; "
                  f"{r['simulated_seconds_per_wall_second']:.4f} simulated s per wall s; "
                  f"{r['fluid_particles']} fluid particles")
        if r["dem_contact_updates_per_second"]:
            print(f"{'':<20} DEM: {r['dem_contact_updates_per_second'] / 1e6:.1f} M contact "
                  f"updates/s; whole run {r['wall_seconds']:.2f} s")
    threads = records[0]["threads"] if records else 0
    out = Path(a.out) if a.out else ROOT / "benchmarks" / "results" / (
        f"{platform.node() or 'machine'}-{threads}t.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": machine(), "date": time.strftime("%Y-%m-%d"),
                               "results": records}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
