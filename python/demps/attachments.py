"""How a framework's solids are attached to the core's MPS simulation.

`demps.Simulation.from_case` builds the MPS run of every particle, then
calls the attachment that the case's framework declares
(`demps.frameworks.Attachment`) with the case, its particles and the
`_core.Simulation`; each returns the number of cohesive bonds it made
(0 without bonds). `dem_materials` is shared with the dry DEM run.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .case import Case, CaseError, round_down
from .frameworks import Attachment
from .geometry import KIND_FLUID, KIND_SOLID, KIND_WALL, Particles
from . import wavemaker

__all__ = ["ATTACH", "attach_dem", "attach_rigid", "attach_mixture", "dem_materials", "dem_params", "dem_walls",
           "bodies_sealed_on_walls", "dem_outer_step", "refuse_unstable_dem"]


def dem_materials(case: Case, first_grain_material: int) -> tuple[list[dict], int]:
    """The DEM material table of a case (file order) and the index of the
    wall contacts' material: dem.wall_material, or the first grain material
    without cohesion (mud does not glue to the tank), appended."""
    names = list(case.materials)
    materials = [dict(case.materials[m].contact) for m in names]
    if case.dem.wall_material is not None:
        return materials, names.index(case.dem.wall_material)
    materials.append({**materials[first_grain_material], "cohesion": False})
    return materials, len(materials) - 1


def dem_walls(p: Particles, walls: np.ndarray, wall_material: int) -> dict[str, np.ndarray]:
    """The fixed wall disks of the DEM (the core's `walls` argument)."""
    return {
        "positions": np.ascontiguousarray(p.positions[walls]),
        "radius": 0.5 * p.diameter[walls],
        "material": np.full(len(walls), wall_material, dtype=np.uint16),
        "ids": walls.astype(np.uint32),
    }


def dem_params(case: Case) -> dict[str, Any]:
    """The [dem] sub-cycle's settings as the core's DEM takes them (the skin
    in metres), for the dem-mps coupling and the dry DEM alike."""
    return {"substeps": case.dem.substeps, "integrator": case.dem.integrator,
            "skin": case.dem.skin * case.l0,
            "max_overlap": case.dem.max_overlap}


def dem_outer_step(case: Case) -> tuple[str, float]:
    """The key and value of the step the DEM is first sub-cycled over,
    time.dt. An adaptive run's later steps stay below the explicit limit
    times dem.substeps by themselves (the core's step control), so only
    the first one can be refused; the dry DEM steps by time.dt always."""
    return ("time.dt", case.time.dt)


def refuse_unstable_dem(case: Case, core_sim: Any) -> None:
    """Refuse a DEM sub-step above an explicit stability limit
    (docs/physics.md §15: the spring 2 sqrt(m/k_n), the dashpot
    2 m/(Z eta_n), Z the largest coordination number at the start).

    Above either limit the contact forces grow every sub-step: the grains
    fly apart at step 1 and the run stops on an overlap or the Courant
    number, far from the cause. The core measures the limits on the built
    grains (it knows Z); the message names the keys that fix it, with the
    largest stable step and the fewest sub-steps."""
    key, dt = dem_outer_step(case)
    limits = core_sim.stability_limits(dt)
    if not limits:
        return
    w = min(limits, key=lambda x: x["limit_dt"])  # the tighter one decides
    n = int(w["substeps"])
    grains = sorted({s.material for s in (*case.blocks, *case.lumps, *case.shapes)
                     if s.material is not None and case.is_solid(s.material)})
    constants = ", ".join(f"materials.{m}" for m in grains)
    expr, _, values = w["formula"].partition(" with ")
    raise CaseError(case.source, key, dt,
                    f"with dem.substeps = {n} the DEM sub-step {w['dt']:.3g} s breaks the "
                    f"explicit {w['limit']} limit {expr} = {w['limit_dt']:.3g} s ({values}; "
                    f"contact constants of {constants}); use {key} <= "
                    f"{round_down(w['limit_dt'] * n)} s or dem.substeps >= "
                    f"{int(w['substeps_needed'])}, or softer contacts")


def attach_dem(case: Case, p: Particles, core_sim: Any) -> int:
    """dem-mps: the DEM on the solid particles, sub-cycled over each MPS step
    (grains of the lump's spacing as diameter, mass rho l0^dim, bonded where
    they touch at the start)."""
    grains = np.flatnonzero(p.kind == KIND_SOLID)
    names = list(case.materials)
    for m in sorted({names[int(k)] for k in p.material[grains]}):
        rho = case.materials[m].density
        # A density in range whose grain mass rho a^dim underflows to 0.
        if not rho * (case.l0 / 2) ** case.dim > 0:
            raise CaseError(case.source, f"materials.{m}.density", rho,
                            f"gives DEM grains of zero mass at l0 = {case.l0:g} m")
    walls = (np.flatnonzero(p.kind == KIND_WALL) if case.dem.wall_contacts
             else np.array([], dtype=np.int64))
    materials, wall_mat = dem_materials(case, int(p.material[grains[0]]))
    bonds = int(core_sim.attach_dem(grains.astype(np.uint32), 0.5 * p.diameter[grains],
                                    p.material[grains].astype(np.uint16),
                                    dem_walls(p, walls, wall_mat), materials, dem_params(case),
                                    case.dem.bond_tolerance))
    # The grains' spin felt by the water (docs/physics.md §16.8); off keeps
    # the paper's model bit for bit.
    core_sim.rotation_coupling = case.dem.rotation_coupling
    return bonds


def attach_rigid(case: Case, p: Particles, core_sim: Any) -> int:
    """rigid: each solid block or lump one rigid body (no bonds); a block
    with a prescribed motion follows it (`demps.wavemaker`)."""
    solid = p.kind == KIND_SOLID
    shapes = np.unique(p.shape[solid])
    motions = [wavemaker.core_motion(case.blocks[s].motion)
               if s < len(case.blocks) and case.blocks[s].motion is not None else None
               for s in shapes]
    core_sim.attach_rigid([np.flatnonzero(solid & (p.shape == s)).astype(np.uint32).tolist()
                           for s in shapes], motions)
    return 0


def attach_mixture(case: Case, p: Particles, core_sim: Any) -> int:
    """mixture: each material's rheology (materials.<name>.rheology) sets
    its particles' viscosity every step; the solid is a non-Newtonian fluid
    of its own density (no DEM, no bonds)."""
    laws = [dict(case.materials[m].rheology) for m in case.materials]
    material = np.zeros(len(p.kind), dtype=np.uint16)
    material[:] = p.material
    core_sim.attach_mixture(laws, material.tolist())
    return 0


def bodies_sealed_on_walls(case: Case, p: Particles) -> list[str]:
    """Warnings for rigid bodies lighter than the water that rest on a wall
    where no water reaches the contact.

    A body resting on a wall is pressed from below by the film of water
    under it, at the pressure of the water at the contact's edge
    (docs/physics.md §16.3, `framework::contact_film`). With no water
    particle within r_e of the contact (a body in a dry corner, or one that
    fills the tank's width) the film has nothing to take its pressure from,
    the wall seals the contact and the body stays down however light it is.
    A body on a wall is one whose every bottom-row particle has a wall
    particle (with surface walls: the tank's floor) within 1.5 l0 below it."""
    l0, up = case.l0, case.dim - 1
    re = case.scheme["re_number_density"] * l0
    x = p.positions
    solid = p.kind == KIND_SOLID
    walls = x[p.kind == KIND_WALL]
    fluid = p.kind == KIND_FLUID
    rho_fluid = float(p.density[fluid].max()) if fluid.any() else 0.0
    names = list(case.materials)
    out = []
    for s in np.unique(p.shape[solid]):
        mine = solid & (p.shape == s)
        rho = float(p.density[mine].max())
        if not rho < rho_fluid:
            continue
        body = x[mine]
        bottom = body[body[:, up] < body[:, up].min() + 0.5 * l0]
        lateral = [k for k in range(case.dim) if k != up]
        if case.tank.surface_walls:
            # the floor plane within 1.5 l0 under every bottom-row particle
            on_wall = bool((bottom[:, up] - case.tank.min[up] < 1.5 * l0).all())
        else:
            dz = bottom[:, None, up] - walls[None, :, up]
            dx = np.max(np.abs(bottom[:, None, lateral] - walls[None, :, lateral]), axis=2)
            on_wall = len(walls) > 0 and bool(((dz > 0) & (dz < 1.5 * l0) & (dx < 0.5 * l0)).any(axis=1).all())
        wet = fluid.any() and bool((np.linalg.norm(bottom[:, None, :] - x[fluid][None, :, :], axis=2) < re).any())
        if on_wall and not wet:
            material = names[int(p.material[mine][0])]
            out.append(f"the rigid body of material '{material}' (shape {int(s)}, "
                       f"{rho:g} kg/m^3, lighter than the water) rests on a wall and no water "
                       f"reaches its contact within r_e = {re:g} m: the film under it has no water "
                       f"to take its pressure from, so the wall seals the contact and it will not "
                       f"rise; let water reach the edge of the contact or start it above the wall")
    return out


#: The attachment of each `Attachment` that acts on the core (NONE: nothing).
ATTACH: dict[Attachment, Callable[[Case, Particles, Any], int]] = {
    Attachment.DEM: attach_dem,
    Attachment.RIGID: attach_rigid,
    Attachment.MIXTURE: attach_mixture,
}
