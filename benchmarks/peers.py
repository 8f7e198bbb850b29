"""demps against a peer code on the same dam break: simulated seconds per
wall second and the surge front, side by side, in one run.

    python benchmarks/peers.py                       # 2D a/l0 = 48, 100 and 3D a/l0 = 18
    python benchmarks/peers.py --only dam2d_48 --repeats 3
    python benchmarks/peers.py --peer-python /path/to/venv/bin/python

The peer is SPlisHSPlasH's DFSPH (Bender & Koschier 2015), from its PyPI
wheel `pysplishsplash`. This script installs nothing: where the wheel is
not importable by --peer-python (default: this interpreter) it runs demps
alone and says so. The case is the dam break of benchmarks/run.py
(column a x 2a, a = 0.2 m, in a 4a x 5a tank; 3D: a x a x 2a in
4a x a x 2.5a), the same particle spacing l0 = a/n in both codes, run
from rest to T = t sqrt(2g/a) = 1.98, where the front x/a is measured the
same way for both (benchmarks/run.py `surge_front`) and compared with
Martin & Moyce (1952), x/a = 2.33 at T = 1.98 (n^2 = 2, Table 2).

demps runs the shipped cases as a user gets them: 2D is
cases/dam_break.toml at l0 = a/n, 3D the dam3d case with adaptive steps,
both with the defaults of time.courant_max and time.dt_max; dam3d_18_surface
is the 3D case with the tank's walls as planes (geometry.tank.walls =
"surface"), which, like the peer's, has no wall particles. DFSPH runs
the settings of its own DamBreakModel_2D scene (CFL factor 1, maximal
step 0.005 s, density and divergence error 0.1 %, standard viscosity
0.01, micropolar vorticity; volume-map walls). Two things about the peer
were found, not chosen:

- at a = 0.2 m its 2D scene blows up within 0.05 s whatever the wall
  clearance or the smallest step, so the 2D peer runs at S = 7.5 times
  the size with the same number of particles and is Froude-scaled back
  (time / sqrt(S)): its simulated seconds per wall second are divided by
  sqrt(S), its front is in units of its own a;
- its volume-map walls need about 1.5 l0 between a wall and the outer
  fluid particle centres (closer, the 3D scene blows up); the peer's
  column is built with that clearance, demps's with its own l0/2.

Both codes use --threads worker threads (demps: its thread pool, the peer:
OMP_NUM_THREADS). Each run is a fresh process; the codes alternate, so a
drift of the machine's speed reaches both. Printed: one row per run and
the medians; written: JSON (--out).
"""

from __future__ import annotations

import argparse
import ctypes.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from run import FRONT_T, dam3d, machine, surge_front  # noqa: E402

A = 0.2
G = 9.81
#: Martin & Moyce (1952), n^2 = 2, Table 2: the front x/a at T = 1.98.
FRONT_EXPERIMENT = 2.33
#: size factor of the 2D peer (it blows up at a = 0.2 m).
PEER_SCALE_2D = 7.5
#: wall clearance of the peer's column, in l0.
PEER_CLEARANCE = 1.5
#: name: (dimension, a/l0, demps's tank walls)
CASES = {"dam2d_48": (2, 48, "particles"), "dam2d_100": (2, 100, "particles"),
         "dam3d_18": (3, 18, "particles"), "dam3d_18_surface": (3, 18, "surface")}


def end_time() -> float:
    return FRONT_T / math.sqrt(2 * G / A)


# --- demps ----------------------------------------------------------------------

def demps_child(name: str, threads: int | None) -> dict:
    import demps
    from demps.case import Case
    from demps.native import load_core
    from demps.validation.dam_break import case_for

    core = load_core()
    if threads:
        core.set_threads(threads)
    dim, n, walls = CASES[name]
    if dim == 2:
        case = case_for(ROOT / "cases" / "dam_break.toml", "modern", n, end_time())
    else:
        d = dam3d(n, walls)
        d["time"].update(end=end_time(), adaptive=True)
        case = Case.from_dict(d, source=name)
    sim = demps.open_simulation(case)
    t0 = time.perf_counter()
    s = sim.advance(case.time.end)
    wall = time.perf_counter() - t0
    fluid = sim.kind() == 0
    x = sim.positions()[fluid]
    return {"code": "demps", "case": name, "fluid_particles": int(fluid.sum()),
            "particles": int(sim.num_particles), "steps": int(s["steps"]),
            "simulated": sim.time, "wall_seconds": wall,
            "simulated_per_wall": sim.time / wall, "dt_mean": sim.time / int(s["steps"]),
            "front": surge_front(x, A, case.l0),
            "ppe_iterations_mean": s["ppe_iterations_total"] / int(s["steps"])}


# --- the peer ---------------------------------------------------------------------

def peer_scene(dim: int, n: int, scale: float, end: float, models: Path) -> dict:
    """SPlisHSPlasH's scene of the dam break at `scale` times the size
    (its y axis is up; demps's last axis is)."""
    a = A * scale
    l0 = a / n
    r = 0.5 * l0
    # The block's box starts at c, so the outer centres lie at c + r; n
    # particles fill [c, c + n l0] (the extra half l0 keeps the last one).
    c = PEER_CLEARANCE * l0 - r
    if dim == 2:
        size, block = [4 * a, 5 * a, 1.0], ([c, c, -1.0], [c + (n + 0.5) * l0, c + (2 * n + 0.5) * l0, 1.0])
    else:
        size, block = [4 * a, 2.5 * a, a], ([c, c, c], [c + (n + 0.5) * l0, c + (2 * n + 0.5) * l0, a - c])
    return {
        "Configuration": {
            "pause": False, "stopAt": end, "sim2D": dim == 2, "particleRadius": r,
            "simulationMethod": 4, "gravitation": [0, -G, 0], "cflMethod": 1, "cflFactor": 1,
            "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 2,
            "DFSPH": {"minIterations": 2, "maxIterations": 100, "maxError": 0.1,
                      "maxIterationsV": 100, "maxErrorV": 0.1, "enableDivergenceSolver": True}},
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1, "vorticityMethod": 1,
                       "Standard viscosity": {"viscosity": 0.01},
                       "Bender et al. 2017": {"vorticity": 0.1, "viscosityOmega": 0.05,
                                              "inertiaInverse": 0.5}}],
        "RigidBodies": [{"geometryFile": str(models / "UnitBox.obj"),
                         "translation": [0.5 * size[0], 0.5 * size[1], 0.5 * size[2] if dim == 3 else 0.0],
                         "scale": size, "isDynamic": False, "isWall": True, "mapInvert": True,
                         "mapThickness": 0.0, "mapResolution": [30, 30, 20]}],
        "FluidBlocks": [{"denseMode": 0, "start": block[0], "end": block[1],
                         "translation": [0, 0, 0], "scale": [1, 1, 1]}],
    }


def peer_child(name: str, threads: int | None) -> dict:
    import pysplishsplash as sph

    dim, n, _ = CASES[name]
    scale = PEER_SCALE_2D if dim == 2 else 1.0
    end = end_time() * math.sqrt(scale)
    models = Path(sys.executable).parent / "data" / "models"
    work = Path(tempfile.mkdtemp(prefix="peer-"))
    scene = work / "scene.json"
    scene.write_text(json.dumps(peer_scene(dim, n, scale, end, models)))
    base = sph.Exec.SimulatorBase()
    base.init(useGui=False, outputDir=str(work), sceneFile=str(scene))
    st = {"steps": 0, "t0": None, "x": None}

    def on_step():
        # The clock starts at the first step, after the volume maps are built
        # (demps's set-up is not timed either).
        tm = sph.TimeManager.getCurrent()
        if st["t0"] is None:
            st["t0"] = time.perf_counter()
        st["steps"] += 1
        st["t"], st["wall"] = tm.getTime(), time.perf_counter() - st["t0"]
        if tm.getTime() + 1.5 * tm.getTimeStepSize() >= end:
            fm = sph.Simulation.getCurrent().getFluidModel(0)
            st["x"] = np.array([fm.getPosition(i) for i in range(fm.numActiveParticles())])

    base.setTimeStepCB(on_step)
    base.run()
    x = st["x"]
    x = x[:, :2] if dim == 2 else x[:, [0, 2, 1]]  # height last, as in demps
    t_true = st["t"] / math.sqrt(scale)
    return {"code": "DFSPH", "case": name, "fluid_particles": int(len(x)), "particles": int(len(x)),
            "steps": st["steps"], "simulated": t_true, "wall_seconds": st["wall"],
            "simulated_per_wall": t_true / st["wall"], "dt_mean": t_true / st["steps"],
            "front": surge_front(x, A * scale, A * scale / n), "scale": scale}


def peer_available(python: str) -> bool:
    return subprocess.run([python, "-c", "import importlib.util, sys; "
                           "sys.exit(importlib.util.find_spec('pysplishsplash') is None)"]).returncode == 0


def run_child(python: str, code: str, name: str, threads: int | None) -> dict:
    cmd = [python, __file__, "--child", code, "--case", name] + (
        ["--threads", str(threads)] if threads else [])
    env = dict(os.environ)
    if threads:
        env["OMP_NUM_THREADS"] = str(threads)
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    gl = ctypes.util.find_library("GLdispatch")
    if p.returncode == -11 and code == "peer" and gl and "LD_PRELOAD" not in env:
        # The wheel bundles a libGLdispatch that crashes on import when the
        # system's libGLX is loaded beside it; the system's own copy works.
        print(f"  (the peer crashed on import; again with LD_PRELOAD={gl})", flush=True)
        env["LD_PRELOAD"] = gl
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        tail = (p.stderr.strip() or p.stdout.strip()).splitlines()[-1:]
        return {"code": code, "case": name, "failed": f"exit {p.returncode}: {tail}"}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma list of: " + ", ".join(CASES))
    ap.add_argument("--repeats", type=int, default=1, help="runs of each code per case (default 1)")
    ap.add_argument("--threads", type=int, help="worker threads of both codes (default: all cores)")
    ap.add_argument("--peer-python", default=sys.executable,
                    help="the interpreter that has pysplishsplash (default: this one)")
    ap.add_argument("--out", help="JSON file (default: benchmarks/results/peers.json)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child = demps_child if a.child == "demps" else peer_child
        print(json.dumps(child(a.case, a.threads)))
        return 0
    names = a.only.split(",") if a.only else list(CASES)
    unknown = [x for x in names if x not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {', '.join(unknown)}")
    peer = peer_available(a.peer_python)
    if not peer:
        print(f"pysplishsplash is not importable by {a.peer_python}: demps runs alone "
              f"(pip install pysplishsplash, or --peer-python)")
    print(f"{'case':<10} {'code':<6} {'fluid':>7} {'all':>7} {'steps':>6} {'mean dt':>9} "
          f"{'wall s':>8} {'sim s/wall s':>12} {'front x/a':>9}")
    records = []
    for rep in range(a.repeats):
        for name in names:
            for code, python in [("demps", sys.executable)] + ([("peer", a.peer_python)] if peer else []):
                r = run_child(python, code, name, a.threads)
                r["repeat"] = rep
                records.append(r)
                if "failed" in r:
                    print(f"{name:<10} {code:<6} failed: {r['failed']}", flush=True)
                    continue
                print(f"{name:<10} {r['code']:<6} {r['fluid_particles']:>7} {r['particles']:>7} "
                      f"{r['steps']:>6} {r['dt_mean']:>9.2e} {r['wall_seconds']:>8.2f} "
                      f"{r['simulated_per_wall']:>12.4f} {r['front']:>9.3f}", flush=True)
    print(f"\nmedians over {a.repeats} run(s); front at T = {FRONT_T} (experiment {FRONT_EXPERIMENT})")
    for name in names:
        ok = {c: [r for r in records if r["case"] == name and r.get("code") == c and "failed" not in r]
              for c in ("demps", "DFSPH")}
        med = {c: statistics.median(r["simulated_per_wall"] for r in v) for c, v in ok.items() if v}
        line = "  ".join(f"{c} {v:.4f} sim s/wall s, front {statistics.median(r['front'] for r in ok[c]):.3f}"
                         for c, v in med.items())
        if len(med) == 2:
            line += f"  ratio demps/DFSPH {med['demps'] / med['DFSPH']:.2f}"
        print(f"{name:<10} {line}")
    out = Path(a.out) if a.out else HERE / "results" / "peers.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": machine(), "date": time.strftime("%Y-%m-%d"),
                               "threads": a.threads, "results": records}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
