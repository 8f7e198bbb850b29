"""`demps.Simulation`: a case running in the Rust core, seen from Python.

This is the API the CLI itself uses, so a parameter study in a script does
exactly what `demps run` does. The time loop runs in Rust (`advance`); Python
sees the particles only between calls. Arrays are always in particle-id order
(the order of `demps.geometry.build_particles`), whatever order the core keeps
internally.

The solid frameworks (case.framework two-fluid, dem-mps, rigid) run in the
same core simulation: the solid particles (kind 4) take part in the MPS step
as a fluid of their own density and viscosity, and the core then applies the
framework to them: nothing (two-fluid), the DEM contacts sub-cycled over the
step (dem-mps: grains of the lump's spacing as diameter, mass rho l0^dim,
bonded where they touch at the start), or the rigid projection of each solid
block or lump (rigid).

Energies (fluid particles only, 2D per unit depth), with m = rho l0^dim:

* kinetic_energy = sum 1/2 m |u|^2
* potential_energy = -sum m g . (r - r_floor), r_floor = tank min corner; for
  g along the last axis this is sum m |g| (height above the tank floor).
"""

from __future__ import annotations

import json
import math
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any

import numpy as np

from .attachments import ATTACH, bodies_sealed_on_walls, refuse_unstable_dem
from .case import Case, load_case
from .frameworks import Attachment
from .geometry import (KIND_DUMMY, KIND_FLUID, KIND_LOST, KIND_SOLID, KIND_WALL, Particles,
                       build_particles, moving_walls, surface_walls)
from .native import load_core
from .output import DIAGNOSTICS_COLUMNS
from .runner import run as run_loop
from .shapes import SurfacePlane
from .solid_metrics import solid_metrics

__all__ = ["CoreRun", "Simulation", "body_columns", "body_rows", "surface_bodies", "wall_names",
           "wall_columns"]


def body_columns(dim: int) -> tuple[str, ...]:
    """Columns of bodies.csv: time [s], body (index, in the order of the
    solid blocks and lumps of the case), centroid [m], velocity T [m/s],
    orientation (2D: angle about z [rad] in (-pi, pi]; 3D: the unit
    quaternion qw, qx, qy, qz), angular velocity [rad/s] (2D: omega about
    z), force F other than the weight and torque about the centroid
    (2D: per metre of depth, N/m and N m/m; 3D: N and N m), over the step
    that ended at `time` (docs/physics.md §16.3)."""
    axes = "xyz"[:dim]
    if dim == 2:
        turn = ("angle", "omega")
        torque: tuple[str, ...] = ("torque",)
    else:
        turn = ("qw", "qx", "qy", "qz", "wx", "wy", "wz")
        torque = ("tx", "ty", "tz")
    return ("time", "body", *axes, *(f"v{a}" for a in axes), *turn,
            *(f"f{a}" for a in axes), *torque)


def body_rows(raw: np.ndarray, dim: int) -> np.ndarray:
    """The core's body rows (time, body, centroid, T, quaternion, spin (3),
    force, torque (3)) in the columns of `body_columns(dim)`."""
    d = dim
    time, body = raw[:, :1], raw[:, 1:2]
    c, v = raw[:, 2:2 + d], raw[:, 2 + d:2 + 2 * d]
    q, w = raw[:, 2 + 2 * d:6 + 2 * d], raw[:, 6 + 2 * d:9 + 2 * d]
    f, tq = raw[:, 9 + 2 * d:9 + 3 * d], raw[:, 9 + 3 * d:12 + 3 * d]
    if dim == 3:
        return np.hstack([time, body, c, v, q, w, f, tq])
    # A 2D body turns about z only: q = (cos(a/2), 0, 0, sin(a/2)).
    angle = 2.0 * np.arctan2(q[:, 3], q[:, 0])
    angle = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    return np.hstack([time, body, c, v, angle[:, None], w[:, 2:3], f, tq[:, 2:3]])


def surface_bodies(case) -> list[tuple[int, float, float, float, tuple[float, ...], float, bool,
                                      float]]:
    """The free bodies of surface walls of a case (docs/physics.md §18.12),
    as `add_surface_body` takes them: (index among the core's shapes, mass
    [kg; kg/m in 2D], artificial added mass [kg], clearance [m], reference
    point, release time [s], whether it turns, the factor of its artificial added
    inertia, its friction coefficient), in case order. The added mass is counted in masses of the water
    the body's volume holds (the first liquid's density)."""
    water = next(m.density for m in case.materials.values() if m.phase == "liquid")
    out, index = [], 0
    for shape in case.shapes:
        if shape.surface is None or isinstance(shape.surface, SurfacePlane):
            continue
        if shape.body is not None:
            volume = float(shape.exact_volume)
            out.append((index, shape.body["density"] * volume,
                        shape.body["added_mass"] * water * volume,
                        shape.body["clearance"] * case.l0, shape.reference,
                        shape.body["release"], shape.body["rotation"],
                        shape.body["added_inertia"], shape.body["friction"]))
        index += 1
    return out


def wall_names(case) -> list[str]:
    """The names of a case's surface walls in the core's order: the tank's
    faces (x_min, x_max, y_min, y_max in 3D, then the floor, and the lid of
    a closed tank), then each surface [[geometry.shape]] as shape<k>, k its
    index among the case's shapes (docs/physics.md §18.11)."""
    axes = "xyz"[:case.dim - 1]
    names = [f"{a}_{end}" for a in axes for end in ("min", "max")] + ["floor"]
    if not case.tank.open_top:
        names.append("lid")
    planes = [f"shape{k}" for k, s in enumerate(case.shapes)
              if isinstance(s.surface, SurfacePlane)]
    others = [f"shape{k}" for k, s in enumerate(case.shapes)
              if s.surface is not None and not isinstance(s.surface, SurfacePlane)]
    return names + planes + others


def wall_columns(case) -> tuple[str, ...]:
    """Columns of walls.csv: time [s], then <wall>_fx, <wall>_fy (, _fz): the
    water's force on each surface wall over the step that ended at `time`,
    pressure and viscous stress (2D: N per metre of depth; 3D: N)."""
    axes = "xyz"[:case.dim]
    return ("time", *(f"{w}_f{a}" for w in wall_names(case) for a in axes))


class CoreRun(ABC):
    """What every run in the core offers the run loop: a `case`, the core
    object `core` (with time, dt, step_count), the columns of its
    diagnostics and `from_case` and `warnings`, which each kind of run
    (`Simulation`, `DemSimulation`) defines."""

    case: Case
    core: Any
    #: The keys of `diagnostics()`: the columns of diagnostics.csv.
    diagnostics_columns: tuple[str, ...]

    @classmethod
    @abstractmethod
    def from_case(cls, case: Case, **kwargs) -> "CoreRun":
        """Build the run of `case` in the core."""

    @classmethod
    def from_file(cls, path: str | Path, **kwargs):
        return cls.from_case(load_case(path), **kwargs)

    @property
    def time(self) -> float:
        return float(self.core.time)

    @property
    def dt(self) -> float:
        """Time step of the next step."""
        return float(self.core.dt)

    @property
    def step_count(self) -> int:
        return int(self.core.step_count)

    @property
    def dim(self) -> int:
        return self.case.dim

    @property
    def has_contacts(self) -> bool:
        """The framework runs a DEM: its contacts and bonds are written."""
        return self.case.framework_spec.contacts

    #: Columns of probes.csv, bodies.csv and walls.csv; empty: the run writes none.
    probe_columns: tuple[str, ...] = ()
    body_columns: tuple[str, ...] = ()
    wall_columns: tuple[str, ...] = ()

    def take_probe_rows(self) -> np.ndarray:
        """Rows of probes.csv recorded since the last call, one per step."""
        return np.empty((0, len(self.probe_columns)))

    def take_body_rows(self) -> np.ndarray:
        """Rows of bodies.csv recorded since the last call, one per body and step."""
        return np.empty((0, len(self.body_columns)))

    def take_wall_rows(self) -> np.ndarray:
        """Rows of walls.csv recorded since the last call, one per step."""
        return np.empty((0, len(self.wall_columns)))

    @abstractmethod
    def warnings(self) -> list[str]:
        """What the run loop says on stderr before the first step (model caveats
        that do not stop the run)."""

    #: Attributes of the Python side that a checkpoint keeps (counters that
    #: the output continues).
    #: Every run sets `broken_total` (bonds broken so far, counted by
    #: `take_broken`) and `initial_bonds`.
    front_state: tuple[str, ...] = ("broken_total", "initial_bonds")
    #: ... and those kept as JSON text: values that are no scalars (None, a
    #: dict), such as the last step's statistics that diagnostics.csv reads.
    front_json: tuple[str, ...] = ()

    # -- the DEM's contacts (runs with a DEM) --
    def contacts(self) -> dict[str, np.ndarray]:
        return self.core.contacts()

    def take_broken(self) -> dict[str, np.ndarray]:
        """Bonds broken since the last call (the core forgets them)."""
        b = self.core.take_broken()
        self.broken_total += len(b["time"])
        return b

    def state(self) -> dict:
        """The complete state: {"core": {name: array}, "front": {attr: value}}
        (what a checkpoint stores; see demps.checkpoint)."""
        return {"core": self.core.get_state(),
                "front": {**{k: getattr(self, k) for k in self.front_state},
                          **{k: json.dumps(getattr(self, k), allow_nan=True)
                             for k in self.front_json}}}

    def restore(self, state: dict) -> None:
        """Continue from `state` (of a run of the same case): ValueError naming
        the array that does not fit, and the run is unchanged then."""
        self.core.set_state(state["core"])
        for k in self.front_state:
            if k in state.get("front", {}):
                setattr(self, k, type(getattr(self, k))(state["front"][k]))
        for k in self.front_json:
            if k in state.get("front", {}):
                setattr(self, k, json.loads(state["front"][k]))

    def run(self, end: float | None = None, progress: bool = True,
            out_dir: str | Path | None = None, quiet: bool = False, force: bool = False):
        """Run to `end` (default: the case's time.end) writing output to
        `out_dir` (default: the case's output.directory); force: replace a
        run that is there. See `demps.runner.run`."""
        return run_loop(self, end=end, out_dir=out_dir, progress=progress, quiet=quiet,
                        force=force)


class Simulation(CoreRun):
    """A case and its `_core.Simulation`. Build one with `from_case`/`from_file`."""

    diagnostics_columns = DIAGNOSTICS_COLUMNS
    #: diagnostics.csv reads the last step's statistics (max_speed, courant,
    #: PPE): a resumed run needs them to write the rows the uninterrupted one does.
    front_json = ("_last_stats",)

    def __init__(self, case: Case, particles: Particles, core_sim: Any):
        self.case = case
        self.particles = particles
        self.core = core_sim
        self._last_stats: dict | None = None
        self._mass = particles.density * case.l0 ** case.dim
        self.initial_bonds = 0
        self.broken_total = 0

    @classmethod
    def from_case(cls, case: Case, *, threads: int | None = None) -> "Simulation":
        """Build the particles of `case` and hand them to the core.

        threads: size of the core's thread pool. It can be set once per
        process (before the first simulation); None leaves the core's default.
        """
        core = load_core()
        if threads is not None:
            core.set_threads(int(threads))
        p = build_particles(case)
        sim = core.Simulation(case.dim, p.positions, p.velocities, p.kind, p.density,
                              p.viscosity, case.sim_params())
        t = case.tank
        if t.surface_walls:
            sim.set_walls(*surface_walls(case))
            for plane, motion in moving_walls(case):
                sim.set_wall_motion(plane, motion)
            for body in surface_bodies(case):
                sim.add_surface_body(*body)
        out = cls(case, p, sim)
        attach = ATTACH.get(case.framework_spec.attachment)
        if attach is not None:
            out.initial_bonds = attach(case, p, sim)
        if out.has_contacts:
            refuse_unstable_dem(case, sim)
        if case.probes:
            sim.set_probes([probe.core(case) for probe in case.probes])
            out.probe_columns = ("time", *(probe.name for probe in case.probes))
        if sim.solids == "rigid" or sim.surface_bodies:
            out.body_columns = body_columns(case.dim)
        if t.surface_walls:
            out.wall_columns = wall_columns(case)
            if len(out.wall_columns) != 1 + case.dim * (sim.wall_planes + sim.wall_shapes):
                raise AssertionError(f"walls.csv: {len(out.wall_columns)} columns for "
                                     f"{sim.wall_planes} planes and {sim.wall_shapes} shapes")
        return out

    # -- probes and rigid bodies, recorded after every step --
    def take_probe_rows(self) -> np.ndarray:
        if not self.probe_columns:
            return super().take_probe_rows()
        return np.asarray(self.core.take_probe_rows())

    def take_body_rows(self) -> np.ndarray:
        if not self.body_columns:
            return super().take_body_rows()
        return body_rows(np.asarray(self.core.take_body_rows()), self.dim)

    def take_wall_rows(self) -> np.ndarray:
        if not self.wall_columns:
            return super().take_wall_rows()
        return np.asarray(self.core.take_wall_rows())

    # -- the solid framework --
    def warnings(self) -> list[str]:
        """Rigid bodies that the water cannot lift (`bodies_sealed_on_walls`),
        and free bodies of surface walls released before the pressure is there.
        A DEM sub-step above its explicit limit is not a warning: `from_case`
        refuses it (`refuse_unstable_dem`)."""
        out = []
        if self.case.framework_spec.attachment is Attachment.RIGID:
            out += bodies_sealed_on_walls(self.case, self.particles)
        for k, shape in enumerate(self.case.shapes):
            if shape.body is not None and shape.body["release"] == 0.0:
                out.append(f"geometry.shape[{k}] is a free body released at t = 0: the run's "
                           "pressure starts at zero and the PPE builds it over its first steps, "
                           "so the body first sinks (a light disk: 2.2 times potential flow's "
                           "rise, downward, at 0.025 s; docs/physics.md §18.12). Hold it with "
                           "body_release (0.3 s settles still water) and count its time from "
                           "there.")
        return out

    def solid_metrics(self) -> dict:
        """The solid metrics of `demps.solid_metrics` now."""
        bonds = None
        if self.has_contacts:
            c = self.contacts()
            bonds = c["ids"][c["bonded"] & ~c["with_wall"]]
        solid = self.particles.kind == KIND_SOLID
        d = float(self.particles.diameter[solid].mean()) if solid.any() else self.case.l0
        return solid_metrics(self.time, self.positions(), self.kind(), d,
                             self.case.water_level, bonds=bonds,
                             broken_bonds=self.broken_total, l0=self.case.l0,
                             velocities=self.velocities(), mass=self._mass,
                             gravity=abs(self.case.gravity[-1]))

    # -- state --
    @property
    def num_particles(self) -> int:
        return int(self.core.num_particles)

    @property
    def n0(self) -> float:
        return float(self.core.n0)

    @property
    def last_stats(self) -> dict | None:
        """Stats dict of the most recent step (None before the first)."""
        return self._last_stats

    # -- stepping --
    def step(self) -> dict:
        """One time step; returns the core's stats dict."""
        stats = self.core.step()
        self._last_stats = stats
        return stats

    def advance(self, t_end: float, max_wall_seconds: float | None = None,
                max_steps: int | None = None) -> dict:
        """Step until `t_end` (landing on it exactly), until the wall-clock
        budget is spent or after `max_steps` steps; returns the core's summary
        dict."""
        summary = self.core.advance(float(t_end), max_wall_seconds, max_steps)
        if summary.get("last"):
            self._last_stats = summary["last"]
        return summary

    # -- arrays (copies, id order) --
    def positions(self) -> np.ndarray:
        return np.asarray(self.core.positions())

    def velocities(self) -> np.ndarray:
        return np.asarray(self.core.velocities())

    def pressure(self) -> np.ndarray:
        return np.asarray(self.core.pressure())

    def number_density(self) -> np.ndarray:
        """Raw n_i (see n_over_n0 for the ratio)."""
        return np.asarray(self.core.number_density())

    def n_over_n0(self) -> np.ndarray:
        return self.number_density() / self.n0

    def kind(self) -> np.ndarray:
        return np.asarray(self.core.kind())

    def free_surface(self) -> np.ndarray:
        return np.asarray(self.core.free_surface(), dtype=bool)

    def density(self) -> np.ndarray:
        return np.asarray(self.core.density())

    def material(self) -> np.ndarray:
        """Material index per particle (into `case.materials`, file order)."""
        return self.particles.material

    def ids(self) -> np.ndarray:
        return np.arange(self.particles.n, dtype=np.int64)

    # -- diagnostics --
    def diagnostics(self) -> dict:
        """Scalar state for diagnostics.csv (see module docstring for energies).

        dt is the step in use (that of the next step); the PPE values are the
        last step's (0 and NaN before the first step).
        """
        st = self._last_stats
        kind = self.kind()
        fluid = kind == KIND_FLUID
        vel = self.velocities()[fluid]
        pos = self.positions()[fluid]
        m = self._mass[fluid]
        speed2 = np.einsum("ij,ij->i", vel, vel)
        dt = self.dt
        if st:
            max_speed = float(st["max_speed"])
            courant = float(st["courant"])
            ppe_it, ppe_res = int(st["ppe_iterations"]), float(st["ppe_residual"])
        else:
            max_speed = float(np.sqrt(speed2.max())) if len(speed2) else 0.0
            courant = max_speed * dt / self.case.l0
            ppe_it, ppe_res = 0, math.nan
        g = np.asarray(self.case.gravity, dtype=np.float64)
        floor = np.asarray(self.case.tank.min, dtype=np.float64)
        n_ratio = self.n_over_n0()[fluid]
        return {
            "time": self.time,
            "step": self.step_count,
            "dt": dt,
            "max_speed": max_speed,
            "courant": courant,
            "ppe_iterations": ppe_it,
            "ppe_residual": ppe_res,
            "n_fluid": int(np.count_nonzero(kind == KIND_FLUID)),
            "n_solid": int(np.count_nonzero(kind == KIND_SOLID)),
            "n_wall": int(np.count_nonzero(kind == KIND_WALL)),
            "n_dummy": int(np.count_nonzero(kind == KIND_DUMMY)),
            "n_lost": int(np.count_nonzero(kind == KIND_LOST)),
            "n_free_surface": int(np.count_nonzero(self.free_surface())),
            "kinetic_energy": float(0.5 * np.dot(m, speed2)),
            "potential_energy": float(-np.dot(m, (pos - floor) @ g)),
            "mean_n_over_n0": float(n_ratio.mean()) if len(n_ratio) else math.nan,
        }

    def __repr__(self) -> str:
        return (f"<demps.Simulation {self.case.name!r} dim={self.dim} "
                f"N={self.particles.n} t={self.time:.6g}>")
