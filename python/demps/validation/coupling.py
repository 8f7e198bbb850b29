"""A rigid body's coupling to the water against potential flow, in 2D.

Wu's blocks (`solids`) mix the coupling with what a 2D model of a 3D
experiment cannot give; these two runs have an answer that potential flow
(PF) gives exactly, so what they miss is the scheme's:

* **heave**: Wu's floating block (its lattice's 48 x 24 mm, 800.52 kg/m^3)
  driven in a small vertical sine, y = A sin(2 pi t / T), deep under water
  in the tank of `solids`. The water's force on it, fitted over the periods
  after the ramp as F = F0 - m_a a - c v, gives the added mass m_a (PF:
  `potential_flow.added_mass` of the same tank, body and gap; the free and
  rigid-lid surface limits agree within 0.2 % this deep) and a damping c
  that inviscid flow does not have. Real water adds some at KC = 2 pi A / w
  = 0.26 (vortices shed at the corners, the Stokes layer), but that part
  does not depend on l0; the part that falls as l0 does is the scheme's.
* **rise**: a disk of 800 kg/m^3, D = 32 mm, released from rest at mid-depth
  of water 0.24 m deep and wide. PF from rest: added mass rho_w pi R^2, so
  a = (rho_w - rho_b)/(rho_w + rho_b) g = 1.090 m/s^2 (the walls, 7.5 R
  away, add about 1 % to the added mass: ignored). Measured: its rise at
  RISE_END/2 and RISE_END and its speed at RISE_END against PF's (PF's
  disk has then risen 0.77 R, less than a cylinder started from rest
  travels before its wake forms), and the slip of the first row of water
  along the disk's sides at RISE_END (the
  water's velocity relative to the disk, tangential, against the PF
  dipole's at the same particles).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..case import Case
from ..geometry import KIND_FLUID
from ..progress import make_reporter, setup_stage
from ..simulation import Simulation
from . import potential_flow, save_figure
from .solids import FLOATING_DENSITY, TANK_WIDTH, _water_around

G = 9.81
#: The heave: amplitude [m], period [s], periods fitted after a one-period ramp.
HEAVE_AMPLITUDE, HEAVE_PERIOD, HEAVE_PERIODS = 0.002, 0.4, 4
#: The block's bottom above the floor and the still depth of the heave [m].
HEAVE_GAP, HEAVE_DEPTH = 0.060, 0.160
HEAVE_L0 = (0.004, 0.002)
#: The rise: disk diameter, density, tank side (= depth), end [m, kg/m^3, m, s].
#: Also run at the middle resolution with the compressibility off, which
#: takes out the water column's settling at the start (docs/validation.md).
DISK_D, DISK_DENSITY, DISK_TANK, RISE_END = 0.032, 800.0, 0.24, 0.15
RISE_L0 = (0.004, 0.002, 0.001)
RISE_VARIANTS = (("modern", None), ("modern, compressibility = 0", {"scheme.compressibility": 0.0}))


def _round(x: float, l0: float) -> float:
    return round(x / l0) * l0


def _base(name: str, l0: float, end: float, depth: float, solid_density: float) -> dict:
    # The step as Wu's cases take it (0.2 l0 over the speed of a fall from
    # the surface), capped there: the same step at every moment of the run.
    dt = 0.2 * l0 / (2 * G * depth) ** 0.5
    return {"case": {"name": name, "dim": 2, "framework": "rigid"},
            "scheme": {"name": "modern"},
            "particles": {"l0": l0},
            "time": {"end": end, "dt": dt, "dt_max": dt, "adaptive": True, "courant_max": 0.2},
            "output": {"interval": 0.05},
            "materials": {"water": {"density": 1000.0, "viscosity": 1e-6},
                          "body": {"density": solid_density, "phase": "solid"}}}


def heave_case(l0: float, amplitude: float = HEAVE_AMPLITUDE, period: float = HEAVE_PERIOD,
               periods: int = HEAVE_PERIODS) -> Case:
    """Wu's floating block driven in a vertical sine deep under water: a
    one-period ramp, then `periods` periods."""
    width = _round(TANK_WIDTH, l0)
    w, h = _round(0.049, l0), _round(0.024, l0)
    x0, y0, depth = _round((width - w) / 2, l0), _round(HEAVE_GAP, l0), _round(HEAVE_DEPTH, l0)
    d = _base("heave", l0, period * (1 + periods), depth, FLOATING_DENSITY)
    d["geometry"] = {"tank": {"min": [0.0, 0.0], "max": [width, _round(0.2, l0)]},
                     "block": [*_water_around(x0, x0 + w, y0, y0 + h, depth, l0),
                               {"material": "body", "min": [x0, y0], "max": [x0 + w, y0 + h],
                                "motion": "sine", "amplitude": [0.0, amplitude], "period": period,
                                "ramp": period}]}
    return Case.from_dict(d, source="heave")


@dataclass
class Heave:
    l0: float
    block: tuple[float, float]
    amplitude: float
    period: float
    #: Fitted added mass and damping [kg/m, kg/(m s)], the mean force over buoyancy.
    added_mass: float
    damping: float
    mean_force: float
    #: PF's added mass, free-surface and rigid-lid limits [kg/m].
    pf_free: float
    pf_lid: float
    #: rms of the fit's residual over the added-mass force amplitude.
    residual: float
    steps: int

    @property
    def added_mass_error(self) -> float:
        return self.added_mass / self.pf_free - 1

    @property
    def damping_ratio(self) -> float:
        """c / (m_a omega): the damping force over the inertial one."""
        return self.damping / (self.pf_free * 2 * np.pi / self.period)


def fit_heave(t: np.ndarray, force: np.ndarray, amplitude: float, period: float
              ) -> tuple[float, float, float, float]:
    """(m_a, c, F0, residual rms) of F = F0 - m_a a - c v for y = A sin(omega t),
    by least squares; the residual over the added-mass force amplitude."""
    om = 2 * np.pi / period
    basis = np.column_stack([np.ones_like(t), np.sin(om * t), np.cos(om * t)])
    (f0, fs, fc), *_ = np.linalg.lstsq(basis, force, rcond=None)
    # a = -A om^2 sin, v = A om cos: -m_a a = m_a A om^2 sin, -c v = -c A om cos.
    ma, c = fs / (amplitude * om ** 2), -fc / (amplitude * om)
    resid = float(np.std(force - basis @ np.array([f0, fs, fc])) / (abs(fs) or 1.0))
    return float(ma), float(c), float(f0), resid


def _run(case: Case, threads: int | None, quiet: bool) -> tuple[Simulation, np.ndarray, float]:
    """Run `case` to its end with progress; the first body's bodies.csv rows
    of every step (columns `Simulation.body_columns`) and its starting
    height."""
    with setup_stage(case.name, case.estimated_particles, quiet=quiet):
        sim = Simulation.from_case(case, threads=threads)
    y0 = sim.core.rigid_bodies()[0]["centroid"][-1]
    reporter = make_reporter(sim.time, case.time.end, quiet=quiet)
    rows = []
    while sim.time < case.time.end - 1e-9:
        # By steps, not to set times: landing on them would insert short steps.
        chunk = sim.advance(case.time.end, max_steps=20)
        reporter.update(sim.time, chunk, sim.step_count)
        rows.append(sim.take_body_rows())
    reporter.close()
    r = np.concatenate(rows)
    return sim, r[r[:, sim.body_columns.index("body")] == 0], y0


def heave(l0: float, *, period: float = HEAVE_PERIOD, periods: int = HEAVE_PERIODS,
          threads: int | None = None, quiet: bool = True) -> Heave:
    case = heave_case(l0, period=period, periods=periods)
    sim, rows, _ = _run(case, threads, quiet)
    cols = sim.body_columns
    t, f = rows[:, cols.index("time")], rows[:, cols.index("fy")]
    keep = t > period * 1.5   # after the ramp and half a period of settling
    ma, c, f0, resid = fit_heave(t[keep], f[keep], HEAVE_AMPLITUDE, period)
    w, h = _round(0.049, l0), _round(0.024, l0)
    depth = _round(HEAVE_DEPTH, l0)
    tank = potential_flow.Tank(_round(TANK_WIDTH, l0), depth, w, h, FLOATING_DENSITY)
    gap = _round(HEAVE_GAP, l0)
    buoyancy = 1000.0 * G * w * h
    return Heave(l0, (w, h), HEAVE_AMPLITUDE, period, ma, c, f0 / buoyancy,
                 potential_flow.added_mass(tank, gap, top="free"),
                 potential_flow.added_mass(tank, gap, top="lid"), resid, sim.step_count)


def rise_case(l0: float) -> Case:
    """A light disk at rest at mid-depth of a square tank of water."""
    side = _round(DISK_TANK, l0)
    d = _base("rise", l0, RISE_END, side, DISK_DENSITY)
    # The centre on a lattice site: the disk is symmetric about it.
    centre = [side / 2 + l0 / 2, side / 2 + l0 / 2]
    d["geometry"] = {"tank": {"min": [0.0, 0.0], "max": [side, side + _round(0.04, l0)]},
                     "shape": [{"type": "tank", "material": "water", "level": side},
                               {"type": "disk", "material": "body", "center": centre,
                                "diameter": DISK_D}]}
    return Case.from_dict(d, source="rise")


def potential_acceleration(density: float = DISK_DENSITY) -> float:
    """A disk's acceleration from rest in unbounded PF: added mass rho_w pi R^2."""
    return (1000.0 - density) / (1000.0 + density) * G


def dipole_velocity(dx: np.ndarray, radius: float, speed: float) -> np.ndarray:
    """PF velocity at offsets dx from the centre of a disk moving up at `speed`
    in still water: phi = -speed R^2 sin(theta) / r."""
    r2 = np.maximum((dx ** 2).sum(axis=1), radius ** 2)
    x, y = dx[:, 0], dx[:, 1]
    k = speed * radius ** 2 / r2 ** 2
    # grad of -U R^2 y / r^2: (2 U R^2 x y / r^4, U R^2 (y^2 - x^2) / r^4)
    return np.column_stack([2 * k * x * y, k * (y * y - x * x)])


def side_slip(x: np.ndarray, u: np.ndarray, centre: np.ndarray, speed: float, radius: float,
              l0: float) -> float:
    """The first row of water along the disk's sides (|sin theta| < 1/2,
    centres within l0 of the surface): its mean tangential velocity relative
    to the disk over PF's at the same places."""
    dx = x - centre
    r = np.linalg.norm(dx, axis=1)
    first = (r >= radius) & (r < radius + l0) & (np.abs(dx[:, 1]) < 0.5 * r)
    if not first.any():
        return float("nan")
    et = np.column_stack([-dx[first, 1], dx[first, 0]]) / r[first, None]
    side = np.sign(dx[first, 0])
    rel = u[first] - np.array([0.0, speed])
    rel_pf = dipole_velocity(dx[first], radius, speed) - np.array([0.0, speed])
    return float(np.mean((rel * et).sum(axis=1) * side) / np.mean((rel_pf * et).sum(axis=1) * side))


@dataclass
class Rise:
    l0: float
    label: str
    particles: int
    #: y(t)/y_PF(t) at RISE_END/2 and RISE_END, v/v_PF at RISE_END.
    y_half: float
    y_end: float
    v_end: float
    #: The first row's side slip over PF's at RISE_END (`side_slip`).
    slip: float
    steps: int
    #: The rise y(t) - y(0) [s, m], every step.
    t: list = field(default_factory=list)
    y: list = field(default_factory=list)


def rise(l0: float, *, keys: dict | None = None, label: str = "modern",
         threads: int | None = None, quiet: bool = True) -> Rise:
    """The disk's rise (`keys`: scheme keys changed from the preset)."""
    case = rise_case(l0)
    if keys:
        case = case.with_overrides(keys=keys)
    sim, rows, y0 = _run(case, threads, quiet)
    cols = sim.body_columns
    t = np.concatenate([[0.0], rows[:, cols.index("time")]])
    y = np.concatenate([[0.0], rows[:, cols.index("y")] - y0])
    a, half = potential_acceleration(), RISE_END / 2
    body = sim.core.rigid_bodies()[0]
    water = sim.kind() == KIND_FLUID
    slip = side_slip(sim.positions()[water], sim.velocities()[water], np.array(body["centroid"]),
                     body["velocity"][1], DISK_D / 2, l0)
    return Rise(l0, label, sim.num_particles, float(np.interp(half, t, y) / (0.5 * a * half ** 2)),
                float(y[-1] / (0.5 * a * t[-1] ** 2)), float(body["velocity"][1] / (a * t[-1])),
                slip, sim.step_count, t.tolist(), y.tolist())


def heave_table(results: list[Heave]) -> str:
    lines = ["Heave: Wu's floating block driven at y = A sin(2 pi t/T) deep under water "
             "(added mass against potential flow of the same tank; damping: none in potential flow):",
             "",
             "| l0 [mm] | block [mm] | A [mm] | T [s] | added mass [kg/m] | PF, free / lid [kg/m] "
             "| error | damping c / (m_a omega) | mean force / buoyancy | fit residual | steps |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.l0 * 1e3:g} | {r.block[0] * 1e3:g} x {r.block[1] * 1e3:g} | "
                     f"{r.amplitude * 1e3:g} | {r.period:g} | {r.added_mass:.3f} | "
                     f"{r.pf_free:.3f} / {r.pf_lid:.3f} | {100 * r.added_mass_error:+.1f} % | "
                     f"{r.damping_ratio:.3f} | {r.mean_force:.4f} | {r.residual:.2f} | {r.steps} |")
    return "\n".join(lines)


def rise_table(results: list[Rise]) -> str:
    a = potential_acceleration()
    lines = [f"Rise: a {DISK_DENSITY:g} kg/m^3 disk, D = {DISK_D * 1e3:g} mm, released from rest at "
             f"mid-depth (potential flow: y = a t^2/2, a = {a:.3f} m/s^2; at {RISE_END:g} s it has "
             f"risen {0.5 * a * RISE_END ** 2 * 1e3:.1f} mm, {0.5 * a * RISE_END ** 2 / (DISK_D / 2):.2f} R):",
             "",
             f"| scheme | l0 [mm] | D / l0 | particles | rise at {RISE_END / 2:g} s / PF | "
             f"rise at {RISE_END:g} s / PF | speed at {RISE_END:g} s / PF | "
             f"first row's slip along the sides / PF | steps |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.label} | {r.l0 * 1e3:g} | {DISK_D / r.l0:g} | {r.particles} | "
                     f"{r.y_half:.3f} | {r.y_end:.3f} | {r.v_end:.3f} | {r.slip:.2f} | {r.steps} |")
    return "\n".join(lines)


def plot(results: list[Rise], out_dir: str | Path) -> Path | None:
    """The disks' rise against potential flow's (coupling_rise.png)."""
    if not results:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    t = np.linspace(0.0, RISE_END, 200)
    ax.plot(t, 0.5 * potential_acceleration() * t ** 2 * 1e3, "k--", lw=1.2,
            label="potential flow, a = (rho_w - rho_b)/(rho_w + rho_b) g")
    for r in results:
        ax.plot(r.t, np.asarray(r.y) * 1e3, lw=1.2, label=f"{r.label}, D/l0 = {DISK_D / r.l0:g}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rise of the disk's centre [mm]")
    ax.set_title(f"A {DISK_DENSITY:g} kg/m^3 disk released in deep water, demps rigid framework")
    ax.legend(fontsize=7)
    return save_figure(fig, out_dir, "coupling_rise.png")
