"""`demps.DemSimulation`: a dry DEM case (case.framework = "dem") in the core.

The particles of the case's blocks and lumps are DEM grains of diameter l0
and mass rho l0^dim (per metre of depth in 2D, docs/physics.md Conventions); the tank's wall
particles are fixed disks of diameter l0 when dem.wall_contacts is on
(dummy layers play no part). The same run loop as MPS runs drives it
(`demps.runner.run`): each time step of time.dt is dem.substeps DEM
sub-steps.

Each output time writes, besides the particle frame:

* ``frames/contacts_NNNNNN.vtu`` (series ``contacts.pvd``): one VTK line
  between the centres of each contact, with cell arrays normal_force
  (N, > 0 compression, < 0 tension), tangential_force (N), bonded (1 for a
  cohesive bond) and with_wall;
* ``broken_bonds.csv``: every bond broken by eq. (24), with time, pair,
  tension at break and position, appended as they break.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .attachments import dem_materials, dem_params, dem_walls, refuse_unstable_dem
from .case import Case
from .frameworks import Engine
from .geometry import KIND_FLUID, KIND_WALL, Particles, build_particles
from .native import load_core
from .simulation import CoreRun

__all__ = ["DemSimulation", "DEM_DIAGNOSTICS_COLUMNS", "dem_materials"]

DEM_DIAGNOSTICS_COLUMNS = ("time", "dt", "substeps", "max_speed", "contacts", "bonds",
                           "broken_total", "rebuilds", "max_overlap", "kinetic_energy",
                           "rotational_energy", "spring_energy", "potential_energy")


class DemSimulation(CoreRun):
    """A dry DEM case and its `_core.DemSimulation`."""

    diagnostics_columns = DEM_DIAGNOSTICS_COLUMNS
    front_state = (*CoreRun.front_state, "_rebuilds")

    def __init__(self, case: Case, particles: Particles, core_sim: Any, grain_index: np.ndarray,
                 wall_index: np.ndarray, initial_bonds: int):
        self.case = case
        self.particles = particles
        self.core = core_sim
        self.grain_index = grain_index
        self.wall_index = wall_index
        self.initial_bonds = initial_bonds
        self.broken_total = 0
        self._rebuilds = 0
        self._floor = np.asarray(case.tank.min, dtype=np.float64)

    @classmethod
    def from_case(cls, case: Case, *, threads: int | None = None) -> "DemSimulation":
        if case.framework_spec.engine is not Engine.DEM or case.dem is None:
            raise ValueError(f"{case.source}: case.framework is {case.framework!r}, not \"dem\"")
        core = load_core()
        if threads is not None:
            core.set_threads(int(threads))
        p = build_particles(case)
        grains = np.flatnonzero(p.kind == KIND_FLUID)
        walls = np.flatnonzero(p.kind == KIND_WALL) if case.dem.wall_contacts else np.array([], int)
        l0, dim = case.l0, case.dim
        materials, wall_mat = dem_materials(case, int(p.material[grains[0]]))
        lo, hi = case.domain
        params = {
            "dt": case.time.dt,
            **dem_params(case),
            "gravity": list(case.gravity),
            "domain_min": lo,
            "domain_max": hi,
        }
        wall_arg = dem_walls(p, walls, wall_mat)
        sim = core.DemSimulation(
            dim, np.ascontiguousarray(p.positions[grains]), np.ascontiguousarray(p.velocities[grains]),
            0.5 * p.diameter[grains], p.density[grains] * l0 ** dim,
            p.material[grains].astype(np.uint16), grains.astype(np.uint32), wall_arg, [],
            materials, params)
        bonds = sim.bond_touching(case.dem.bond_tolerance)
        refuse_unstable_dem(case, sim)  # with the bonds made: Z counts them
        return cls(case, p, sim, grains, walls, bonds)

    # -- state --
    @property
    def num_particles(self) -> int:
        return int(self.core.num_grains)

    def warnings(self) -> list[str]:
        """None: a sub-step above its explicit limit is refused by `from_case`."""
        return []

    def advance(self, t_end: float, max_wall_seconds: float | None = None,
                max_steps: int | None = None) -> dict:
        summary = self.core.advance(float(t_end), max_wall_seconds, max_steps)
        self._rebuilds += int(summary["rebuilds"])
        summary["last"] = {**summary["last"], "dt": self.dt}
        return summary

    def positions(self) -> np.ndarray:
        return self.core.positions()

    def velocities(self) -> np.ndarray:
        return self.core.velocities()

    def spin(self) -> np.ndarray:
        return self.core.spin()

    def ids(self) -> np.ndarray:
        """Particle id of each grain (its index in the case's particle list)."""
        return self.grain_index

    # -- output --
    def frame_points(self) -> np.ndarray:
        return np.concatenate([self.positions(), self.particles.positions[self.wall_index]])

    def frame_arrays(self, fields=None) -> dict[str, np.ndarray]:
        """Point arrays of a frame: grains, then the fixed wall disks.
        (The MPS output fields do not apply; these are always written.)"""
        nw, dim = len(self.wall_index), self.dim

        def pad3(v):
            return np.hstack([v, np.zeros((len(v), 3 - dim))]) if dim < 3 else v

        vel = np.concatenate([self.velocities(), np.zeros((nw, dim))])
        spin = np.concatenate([self.spin(), np.zeros((nw, 3))])
        ids = np.concatenate([self.grain_index, self.wall_index]).astype(np.int64)
        return {
            "velocity": pad3(vel),
            "spin": spin,
            "kind": np.concatenate([np.zeros(self.num_particles), np.ones(nw)]).astype(np.uint8),
            "id": ids,
            "material": self.particles.material[ids].astype(np.int32),
            "coordination": np.concatenate([self.core.coordination(),
                                            np.zeros(nw, dtype=np.uint32)]),
            "diameter": self.particles.diameter[ids],
        }

    def diagnostics(self) -> dict:
        e = self.core.energy()
        last = self.core.last
        v = self.velocities()
        c = self.contacts()
        return {
            "time": self.time,
            "dt": self.dt,
            "substeps": self.core.substeps,
            "max_speed": float(np.sqrt((v * v).sum(axis=1).max())) if len(v) else 0.0,
            "contacts": len(c["normal_force"]),
            "bonds": int(np.count_nonzero(c["bonded"])),
            "broken_total": self.broken_total,
            "rebuilds": self._rebuilds,
            "max_overlap": float(last["max_overlap"]),
            "kinetic_energy": e["kinetic"],
            "rotational_energy": e["rotational"],
            "spring_energy": e["spring"],
            # Above the tank floor, as for MPS runs.
            "potential_energy": e["potential"] + float(
                self.core_masses().sum() * (self._floor @ np.asarray(self.case.gravity))),
        }

    def core_masses(self) -> np.ndarray:
        return self.particles.density[self.grain_index] * self.case.l0 ** self.dim

    def __repr__(self) -> str:
        return (f"<demps.DemSimulation {self.case.name!r} dim={self.dim} "
                f"grains={self.num_particles} t={self.time:.6g}>")
