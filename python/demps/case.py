"""Case files: load, validate, resolve defaults.

A case is a TOML file (see `cases/`). Every key is declared in
`demps.params`; this module checks a parsed file against that table and the
few rules that involve several keys (geometry fits, Courant limit), and
returns a `Case` whose values are all resolved.

Every problem raises `CaseError` with a message of the form
``<file>: <dotted.key> = <value>: <what is wrong>`` so the user can find and
fix the line without reading code. Checking stops at the first problem.

Conventions (documented here because they change results):

* A block or tank extent must be a whole number of l0 (error otherwise): a
  block [min, max] holds particles at min + (i + 1/2) l0, so a non-integer
  width would leave a gap against a wall or another block. A
  [[geometry.shape]] has any size: it is cut from the tank's lattice
  (`demps.shapes`, `geometry.lay_out`), and wins over the blocks, lumps and
  shapes before it.
* The Courant check (fixed dt only) uses u_ref = sqrt(v0^2 + 2 |g| H), the
  free-fall speed over the fluid height H = max over blocks, lumps and
  shapes of (top - tank floor), plus the largest initial speed v0 (a
  spinning shape's |v| + |omega| times half its bounding box's diagonal).
* Relative output directories are relative to the working directory.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import os
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import core_keys
from . import frameworks as F
from . import geometry as G
from . import params as P
from . import shapes as S
from . import wavemaker

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["CaseError", "round_down", "Case", "set_key", "key_steps", "fmt_value", "to_toml", "Material", "Tank", "Block", "Shape", "TimeSettings",
           "OutputSettings", "Probe", "load_case"]

_MISSING = object()

#: tolerance, in units of l0, for "whole number of l0" and "inside the tank"
_LATTICE_TOL = 1e-6
#: Memory per particle the size check assumes [bytes]: the most the
#: benchmarks measured (2.7 kB, 3D, docs/performance.md), rounded up.
BYTES_PER_PARTICLE = 3000
#: Bounds that no real run reaches; beyond them a typo (end = 1e30) would
#: make a run that never ends or a frame list that fills the memory.
MAX_FRAMES = 1e6
MAX_STEPS = 1e10
#: The largest integer a case file may hold (TOML's and the core's 64 bits).
MAX_INT = 2**63 - 1


def _physical_memory() -> int | None:
    """Bytes of memory of this machine (None where it cannot be asked)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return None


class CaseError(ValueError):
    """An invalid case file. `str(err)` is one line naming file, key and value."""

    def __init__(self, source: str, key: str | None, value: Any = _MISSING,
                 problem: str = ""):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        if key is None:
            msg = f"{source}: {problem}"
        elif value is _MISSING:
            msg = f"{source}: {key} is missing: {problem}"
        else:
            msg = f"{source}: {key} = {fmt_value(value)}: {problem}"
        # One line whatever the keys and values hold (a key may be "\n").
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in msg))


def fmt_value(v: Any, limit: int = 80) -> str:
    """Format a value the way it would be written in TOML."""
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, str):
        s = '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(v, float):
        s = repr(v)
    elif isinstance(v, (list, tuple)):
        s = "[" + ", ".join(fmt_value(x, limit) for x in v) + "]"
    elif isinstance(v, dict):
        s = "{" + ", ".join(f"{k} = {fmt_value(x, limit)}" for k, x in v.items()) + "}"
    else:
        s = repr(v)
    return s if len(s) <= limit else s[: limit - 3] + "..."


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.match(k) else fmt_value(str(k), limit=10**9)


def to_toml(d: dict, _prefix: str = "") -> str:
    """A case dict (as from tomllib, or `Case.resolved()`) as TOML text that
    tomllib reads back to the same dict: plain values first, then a
    [table] per sub-table and a [[table]] per entry of a list of tables."""
    lines, tables = [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v, False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v, True))
        else:
            lines.append(f"{_toml_key(k)} = {fmt_value(_plain(v), limit=10**9)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v, many in tables:
        name = f"{_prefix}.{_toml_key(k)}" if _prefix else _toml_key(k)
        for entry in (v if many else [v]):
            body = to_toml(entry, name)
            header = f"[[{name}]]" if many else f"[{name}]"
            out += f"\n{header}\n{body}"
    return out


# --- resolved case -----------------------------------------------------------

@dataclass(frozen=True)
class Material:
    name: str
    density: float
    #: None when not given (allowed for DEM grains only)
    viscosity: float | None
    #: DEM contact constants (normal_stiffness, ..., no_tension), all resolved
    contact: dict[str, Any] = field(default_factory=dict)
    #: "liquid" or "solid" (the solid phase of the solid frameworks)
    phase: str = "liquid"
    #: The law as the core's mixture model takes it: {"rheology": name}, the
    #: constants with defaults and those of its law (`_RHEOLOGY_KEYS`).
    rheology: dict[str, Any] = field(default_factory=lambda: {"rheology": "newtonian"})

    @property
    def newtonian(self) -> bool:
        return self.rheology["rheology"] == "newtonian"


@dataclass(frozen=True)
class Tank:
    min: tuple[float, ...]
    max: tuple[float, ...]
    wall_layers: int
    dummy_layers: int
    open_top: bool
    #: "particles" (wall and dummy layers) or "surface" (planes, no particles)
    walls: str = "particles"

    @property
    def surface_walls(self) -> bool:
        return self.walls == "surface"

    @property
    def layers(self) -> int:
        """Layers of boundary particles around the interior (0 for surface walls)."""
        return 0 if self.surface_walls else self.wall_layers + self.dummy_layers


@dataclass(frozen=True)
class Block:
    material: str
    min: tuple[float, ...]
    max: tuple[float, ...]
    velocity: tuple[float, ...]
    packing: str = "square"
    #: A prescribed motion (`demps.wavemaker`), resolved: {"motion": kind,
    #: and its keys}; None: the block moves with the water.
    motion: dict | None = None


def _declared_motion(motion: dict | None) -> dict:
    """A block's motion as case keys (what `resolved` writes and a resume
    reads back): the derived depth, a flap's angle and a series' samples left
    out."""
    if motion is None:
        return {"motion": "none"}
    return {k: v for k, v in motion.items() if k not in ("depth", "times", "values", "angle")}


@dataclass(frozen=True)
class Lump:
    """A close-packed lump: a 2D hexagon of `side` particles a side, or a 3D
    fcc ball of radius (side - 1/2) spacings; `spacing` in units of l0."""

    material: str
    center: tuple[float, ...]
    side: int
    velocity: tuple[float, ...]
    spacing: float = 1.0

    def half_extent(self, l0: float) -> tuple[float, ...]:
        """Largest distance of a particle centre from the centre, per axis."""
        a = self.spacing * l0
        if len(self.center) == 2:
            r = self.side - 1
            return (r * a, r * a * math.sqrt(3) / 2)
        return tuple([(self.side - 0.5) * a] * 3)


@dataclass(frozen=True, eq=False)
class Shape:
    """One [[geometry.shape]] entry, resolved: `region` is where it is
    (`demps.shapes`, transform and level applied), `keys` the resolved
    keys as a case file gives them (what `Case.resolved` writes back)."""

    type: str
    #: None for a wall shape
    material: str | None
    region: S.Region
    keys: dict
    velocity: tuple[float, ...]
    #: the angular velocity: (omega,) in 2D, (wx, wy, wz) in 3D
    spin: tuple[float, ...]
    gap: float = 0.0
    packing: str = "square"
    wall: bool = False
    #: exact area/volume of the region (None: no closed form)
    exact_volume: float | None = None
    #: a wall shape as a surface for the core (walls = "surface":
    #: `shapes.SurfacePlane` or `shapes.SurfaceWall`); None: particles
    surface: Any = None
    #: a moving plane's prescribed motion, resolved as a block's
    #: (`Block.motion`); None: it stands still
    motion: dict | None = None
    #: a free body of surface walls (docs/physics.md §18.12): {"density",
    #: "added_mass" (in displaced water masses), "clearance" (in l0)}; None:
    #: the wall stands still
    body: dict | None = None

    @property
    def reference(self) -> tuple[float, ...]:
        """The point a free body is reported by: the region's centroid
        where it has one, else the centre of its box."""
        c = getattr(self.region, "centroid", None)
        if callable(c):
            return tuple(float(x) for x in c())
        lo, hi = self.region.bounds()
        return tuple(float(x) for x in 0.5 * (np.asarray(lo) + np.asarray(hi)))

    @property
    def top(self) -> float:
        """Highest point of the region on the last axis."""
        return float(self.region.bounds()[1][-1])

    def max_speed(self) -> float:
        """|v| + |omega| times the largest distance of the region's box
        corner from its centre: a bound of the initial particle speed."""
        lo, hi = self.region.bounds()
        reach = 0.5 * float(np.linalg.norm(hi - lo))
        return math.hypot(*self.velocity) + math.hypot(*self.spin) * reach


@dataclass(frozen=True)
class Probe:
    """One [[probes]] entry, resolved. A pressure sensor has `position`
    (dim numbers), `size` and `reading`; a wave gauge has `position` = its
    horizontal coordinates (dim - 1 numbers) and `half_width`."""

    name: str
    kind: str
    position: tuple[float, ...]
    size: float | None = None
    reading: str | None = None
    half_width: float | None = None

    def reach(self, case: "Case") -> float:
        """R = size/2 + re_number_density l0 (docs/physics.md §17.1)."""
        return 0.5 * self.size + case.scheme["re_number_density"] * case.l0

    def core(self, case: "Case") -> dict[str, Any]:
        """The probe as `_core.Simulation.set_probes` takes it."""
        if self.kind == "pressure":
            return {"kind": "pressure", "point": list(self.position),
                    "reach": self.reach(case), "nearest": self.reading == "nearest"}
        return {"kind": "gauge", "point": [*self.position, 0.0],
                "half_width": self.half_width, "top": 0.5 * case.l0}

    def resolved(self) -> dict[str, Any]:
        if self.kind == "pressure":
            return {"name": self.name, "kind": self.kind, "position": list(self.position),
                    "size": self.size, "reading": self.reading}
        out = {"name": self.name, "kind": self.kind, "x": self.position[0],
               "half_width": self.half_width}
        if len(self.position) == 2:
            out["y"] = self.position[1]
        return out


@dataclass(frozen=True)
class DemSettings:
    substeps: int
    integrator: str
    skin: float
    bond_tolerance: float
    wall_contacts: bool
    wall_material: str | None
    max_overlap: float = 0.5
    rotation_coupling: bool = False


@dataclass(frozen=True)
class CheckpointSettings:
    every_steps: int = 0
    every_wall_seconds: float = 600.0
    keep: int = 2
    at_outputs: bool = True


@dataclass(frozen=True)
class TimeSettings:
    end: float
    dt: float
    adaptive: bool
    courant_max: float
    dt_min: float
    dt_max: float


@dataclass(frozen=True)
class OutputSettings:
    interval: float
    fields: tuple[str, ...]
    directory: str
    compress: bool = True
    #: "once" (walls in frames/static.vtu) or "every_frame"
    walls: str = "once"


@dataclass(frozen=True)
class Case:
    """A validated case with every default resolved."""

    source: str
    name: str
    dim: int
    description: str
    scheme: dict[str, Any]
    l0: float
    gravity: tuple[float, ...]
    time: TimeSettings
    output: OutputSettings
    materials: dict[str, Material]
    tank: Tank
    blocks: tuple[Block, ...]
    framework: str = "fluid"
    lumps: tuple[Lump, ...] = ()
    dem: DemSettings | None = None
    checkpoint: CheckpointSettings = CheckpointSettings()
    probes: tuple[Probe, ...] = ()
    shapes: tuple[Shape, ...] = ()
    #: the particle sites of every block, lump and shape after the shapes'
    #: precedence (`geometry.lay_out`); None when the case has no shapes
    layout: tuple | None = field(default=None, compare=False, repr=False)
    #: the dict the case was loaded from (its keys as written, defaults left
    #: out), which `with_overrides(keys=...)` edits: values derived from
    #: other keys (output.interval from time.end, time.dt_max from time.dt)
    #: follow the keys changed, as they would in an edited case file
    raw: dict | None = field(default=None, compare=False, repr=False)

    # -- construction --
    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> "Case":
        """Validate a parsed case (as from tomllib) and resolve its defaults."""
        return _Loader(source).load(d)

    def with_overrides(self, *, end: float | None = None, directory: str | None = None,
                       framework: str | None = None, keys: Mapping[str, Any] | None = None,
                       origin: str | None = None) -> "Case":
        """The same case with the end time, output directory, framework
        and/or any dotted case keys replaced (what `demps run --end/--out`,
        `demps compare` and `demps sweep` do). Every value is validated as
        in a case file; a new framework drops the [dem] settings where it
        has no DEM and takes their defaults where it needs them.

        keys: {"materials.mud.normal_stiffness": 3e4, "geometry.block[0].max":
        [...], ...}: the case's own dict with these keys set, loaded again
        (`set_key`). origin: the file that asked for them (a sweep file),
        which an error names in place of the case file, together with the
        key and value that broke the case."""
        case = self
        if framework is not None and framework != self.framework:
            d = self.resolved()
            d["case"]["framework"] = framework
            spec = F.find(framework)  # an unknown name is refused by from_dict
            if spec is not None and spec.uses_dem:
                d.setdefault("dem", {})
            else:
                d.pop("dem", None)
            case = Case.from_dict(d, source=self.source)
        if keys:
            case = case._with_keys(keys, origin or self.source)
        if end is not None:
            end = _Loader(self.source).number(P.lookup("time", "end"), end, "time.end")
            case = replace(case, time=replace(case.time, end=end),
                           raw=_raw_with(case.raw, "time.end", end))
        if directory is not None:
            case = replace(case, output=replace(case.output, directory=str(directory)),
                           raw=_raw_with(case.raw, "output.directory", str(directory)))
        if end is not None:
            _Loader(case.source).size(case)  # --end 1e30 is refused as time.end = 1e30 is
        return case

    def _with_keys(self, keys: Mapping[str, Any], origin: str) -> "Case":
        d = copy.deepcopy(self.raw) if self.raw is not None else self.resolved()
        for key, value in keys.items():
            set_key(d, key, value, origin)
        try:
            return Case.from_dict(d, source=self.source)
        except CaseError as e:
            if origin == self.source:
                raise
            given = ", ".join(f"{k} = {fmt_value(v)}" for k, v in keys.items())
            raise CaseError(origin, e.key, e.value,
                            f"{e.problem} (case {self.source} with {given})") from None

    # -- derived quantities --
    @property
    def estimated_particles(self) -> int:
        """An upper bound of the particle count (before any are built): the
        tank's lattice with its wall and dummy layers, the interior filled
        at the hexagonal packing, the densest a block or lump uses."""
        t, l0 = self.tank, self.l0
        n_in, n_all = 1.0, 1.0
        for a in range(self.dim):
            cells = (t.max[a] - t.min[a]) / l0
            n_in *= cells
            n_all *= cells + 2 * t.layers
        return int(math.ceil(n_all + 0.16 * n_in))

    @property
    def estimated_interior_particles(self) -> int:
        """The part of `estimated_particles` inside the tank (no layers)."""
        n_in = 1.0
        for a in range(self.dim):
            n_in *= (self.tank.max[a] - self.tank.min[a]) / self.l0
        return int(math.ceil(1.16 * n_in))

    def shape_summary(self) -> list[dict]:
        """Per [[geometry.shape]]: its particles, the volume its lattice
        sites stand for (sites laid before any later shape removed some,
        times the cell volume l0^dim, or sqrt(3)/2 l0^2 hexagonal) against
        the shape's exact volume, and what later shapes removed (what
        `demps run` prints and run.json keeps under "shapes")."""
        if not self.shapes:
            return []
        first = len(self.blocks) + len(self.lumps)
        out = []
        for k, (s, sites) in enumerate(zip(self.shapes, self.layout[first:])):
            row = {"shape": f"geometry.shape[{k}]", "type": s.type,
                   "material": "wall" if s.wall else s.material,
                   "particles": int(len(sites.positions)), "sites": int(sites.laid),
                   "volume": sites.laid * S.cell_volume(s.packing, self.l0, self.dim),
                   "exact_volume": s.exact_volume}
            row["volume_error"] = (None if not s.exact_volume else
                                   row["volume"] / s.exact_volume - 1.0)
            row["removed_by"] = {_entry_name(self, j): n for j, n in sites.removed_by.items()}
            out.append(row)
        return out

    @property
    def material_names(self) -> list[str]:
        return list(self.materials)

    @property
    def framework_spec(self) -> F.Framework:
        """What the framework is (`demps.frameworks`)."""
        return F.get(self.framework)

    @property
    def has_solids(self) -> bool:
        """The framework moves a solid phase with the MPS step."""
        return self.framework_spec.solid_phase

    def is_solid(self, material: str) -> bool:
        """Particles of `material` are the solid phase of this run."""
        spec = self.framework_spec
        return spec.dry or (spec.solid_phase and self.materials[material].phase == "solid")

    @property
    def water_level(self) -> float:
        """Top of the highest liquid block (the still-water level)."""
        tops = [b.max[-1] for b in self.blocks if not self.is_solid(b.material)]
        tops += [s.top for s in self.shapes if s.material is not None
                 and not self.is_solid(s.material)]
        return max(tops, default=self.tank.min[-1])

    @property
    def fluid_height(self) -> float:
        """H: highest block or lump top above the tank floor (last axis)."""
        floor = self.tank.min[-1]
        tops = [b.max[-1] for b in self.blocks]
        tops += [u.center[-1] + u.half_extent(self.l0)[-1] for u in self.lumps]
        tops += [s.top for s in self.shapes if not s.wall]
        return max((t - floor for t in tops), default=0.0)

    @property
    def u_ref(self) -> float:
        """Reference speed sqrt(v0^2 + 2|g|H) for the Courant check."""
        g = math.sqrt(sum(x * x for x in self.gravity))
        v0 = max((math.sqrt(sum(x * x for x in b.velocity)) for b in self.blocks + self.lumps),
                 default=0.0)
        v0 = max([v0] + [s.max_speed() for s in self.shapes if not s.wall])
        return math.sqrt(v0 * v0 + 2.0 * g * self.fluid_height)

    @property
    def max_stable_dt(self) -> float:
        """Largest dt the Courant check accepts (inf if u_ref = 0)."""
        u = self.u_ref
        return math.inf if u == 0.0 else self.time.courant_max * self.l0 / u

    @property
    def domain(self) -> tuple[list[float], list[float]]:
        """Box a particle may not leave (the core raises if one does).

        The tank's outer wall box plus 2 l0 on every side; with an open top
        the box reaches five more tank heights above the tank top: MPS
        splashes can be fast, and what flies up comes down again.
        """
        t, l0 = self.tank, self.l0
        pad = (t.layers + 2) * l0
        lo = [a - pad for a in t.min]
        hi = [b + pad for b in t.max]
        if t.open_top:
            hi[-1] = t.max[-1] + 5 * (t.max[-1] - t.min[-1]) + 2 * l0
        return lo, hi

    # -- export --
    def resolved(self) -> dict:
        """Plain nested dict of every resolved value (valid input to from_dict)."""
        out = {
            "case": {"name": self.name, "dim": self.dim, "description": self.description,
                     "framework": self.framework},
            "scheme": dict(self.scheme),
            "particles": {"l0": self.l0},
            "physics": {"gravity": list(self.gravity)},
            "time": {
                "end": self.time.end, "dt": self.time.dt, "adaptive": self.time.adaptive,
                "courant_max": self.time.courant_max, "dt_min": self.time.dt_min,
                "dt_max": self.time.dt_max,
            },
            "output": {"interval": self.output.interval, "fields": list(self.output.fields),
                       "directory": self.output.directory, "compress": self.output.compress,
                       "walls": self.output.walls},
            "checkpoint": {"every_steps": self.checkpoint.every_steps,
                           "every_wall_seconds": self.checkpoint.every_wall_seconds,
                           "keep": self.checkpoint.keep,
                           "at_outputs": self.checkpoint.at_outputs},
            "materials": {m.name: {"density": m.density,
                                   **({} if m.viscosity is None else {"viscosity": m.viscosity}),
                                   "phase": m.phase, **m.contact, **m.rheology}
                          for m in self.materials.values()},
            "geometry": {
                "tank": {"min": list(self.tank.min), "max": list(self.tank.max),
                         "wall_layers": self.tank.wall_layers,
                         "dummy_layers": self.tank.dummy_layers,
                         "open_top": self.tank.open_top, "walls": self.tank.walls},
                "block": [{"material": b.material, "min": list(b.min), "max": list(b.max),
                           "velocity": list(b.velocity), "packing": b.packing,
                           **_declared_motion(b.motion)}
                          for b in self.blocks],
                "lump": [{"material": u.material, "center": list(u.center), "side": u.side,
                          "velocity": list(u.velocity), "spacing": u.spacing}
                         for u in self.lumps],
            },
        }
        if self.shapes:
            out["geometry"]["shape"] = [dict(s.keys) for s in self.shapes]
        if self.probes:
            out["probes"] = [p.resolved() for p in self.probes]
        if self.dem is not None:
            d = self.dem
            out["dem"] = {"substeps": d.substeps, "integrator": d.integrator, "skin": d.skin,
                          "bond_tolerance": d.bond_tolerance, "wall_contacts": d.wall_contacts,
                          "max_overlap": d.max_overlap, "rotation_coupling": d.rotation_coupling,
                          **({} if d.wall_material is None else
                             {"wall_material": d.wall_material})}
        return out

    def sim_params(self) -> dict:
        """The `params` dict of `demps._core.Simulation`: every key of the
        core's table (`demps.core_keys`), from the case key it names or, for
        the few without one, computed here."""
        lo, hi = self.domain
        computed = {
            "domain_min": lo,
            "domain_max": hi,
            # Spray leaving an open tank above its walls is removed, not fatal.
            "escape_height": self.tank.max[-1] if self.tank.open_top else math.inf,
        }
        return {k["key"]: computed[k["key"]] if k["case_key"] is None
                else self._core_value(k["case_key"]) for k in core_keys.KEYS}

    def _core_value(self, case_key: str) -> Any:
        """The resolved value of a case key the core reads."""
        section, _, name = case_key.partition(".")
        if section == "scheme":
            return self.scheme[name]
        if section == "time":
            return getattr(self.time, name)
        return {"particles.l0": self.l0, "physics.gravity": list(self.gravity)}[case_key]


def _entry_name(case: Case, j: int) -> str:
    """The case-file name of the j-th block, lump or shape (in that order)."""
    nb, nl = len(case.blocks), len(case.lumps)
    if j < nb:
        return f"geometry.block[{j}]"
    if j < nb + nl:
        return f"geometry.lump[{j - nb}]"
    return f"geometry.shape[{j - nb - nl}]"


def shape_lines(summary: list[dict], dim: int) -> list[str]:
    """`Case.shape_summary` as lines of text (the run's header, demps info)."""
    unit = "m^2" if dim == 2 else "m^3"
    out = []
    for r in summary:
        text = f"{r['shape']} {r['type']} ({r['material']}): {r['particles']} particles"
        if r["material"] != "wall":
            text += f", {r['sites']} sites = {r['volume']:.6g} {unit}"
            if r["exact_volume"]:
                text += (f" against {r['exact_volume']:.6g} {unit} exact "
                         f"({100 * r['volume_error']:+.2f} %)")
            else:
                text += " (no exact volume: a cut cylinder or mesh)"
        if r["removed_by"]:
            text += "; " + ", ".join(f"{n} removed by {who}" for who, n in r["removed_by"].items())
        out.append(text)
    return out


#: one step of a dotted case key: a table's key, or a list's entry `name[i]`
_KEY_STEP = re.compile(r"^([^.\[\]]+)(?:\[(\d+)\])?$")


def key_steps(key: str) -> list[str | int]:
    """The steps of a dotted case key: "geometry.block[0].max" and
    "geometry.block.0.max" are ["geometry", "block", 0, "max"]. ValueError
    for a key that is not of this form."""
    steps: list[str | int] = []
    if not isinstance(key, str) or not key:
        raise ValueError("a key must be a dotted name like materials.mud.density")
    for part in key.split("."):
        m = _KEY_STEP.match(part)
        if m is None:
            raise ValueError(f"{part!r} is not a key step (a name, or name[index])")
        steps.append(int(m.group(1)) if m.group(1).isdigit() else m.group(1))
        if m.group(2) is not None:
            steps.append(int(m.group(2)))
    return steps


def set_key(d: dict, key: str, value: Any, source: str) -> None:
    """Set the dotted case key `key` of a case dict `d` (as from tomllib) to
    `value`, making the tables on the way; whether the key and value are
    valid is for `Case.from_dict` to say. CaseError (naming `source`, the
    key and value) for a path no case has: a list entry past its end, a key
    under a value."""
    try:
        steps = key_steps(key)
    except ValueError as e:
        raise CaseError(source, key, value, str(e)) from None
    node: Any = d
    for i, step in enumerate(steps):
        last = i == len(steps) - 1
        where = _dotted(steps[:i]) or "the case"
        if isinstance(node, list):
            if not isinstance(step, int):
                raise CaseError(source, key, value, f"{where} is a list of {len(node)} "
                                f"entries: name one as {where}[i]")
            if not 0 <= step < len(node):
                raise CaseError(source, key, value, f"{where} has {len(node)} entries "
                                f"(index 0 to {len(node) - 1})")
        elif isinstance(node, dict):
            if isinstance(step, int):
                raise CaseError(source, key, value, f"{where} is a table, not a list")
        else:
            raise CaseError(source, key, value, f"{where} is a value "
                            f"({fmt_value(node)}), not a table")
        if last:
            node[step] = value
        elif isinstance(node, dict) and step not in node:
            node[step] = {}
            node = node[step]
        else:
            node = node[step]


def _dotted(steps: list[str | int]) -> str:
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def _raw_with(raw: dict | None, key: str, value: Any) -> dict | None:
    """A copy of a case's raw dict with one key set (None stays None)."""
    if raw is None:
        return None
    d = copy.deepcopy(raw)
    set_key(d, key, value, "<override>")
    return d


def load_case(path: str | Path) -> Case:
    """Read and validate a TOML case file.

    Raises FileNotFoundError if the file does not exist and CaseError for
    anything wrong inside it (TOML syntax included).
    """
    source = str(path)
    if not Path(path).is_file():
        raise FileNotFoundError(f"case file not found: {source}")
    return Case.from_dict(read_toml(path), source=source)


def read_toml(path: str | Path) -> dict:
    """The TOML file at `path` (a case, sweep or calibration file) as a
    dict; CaseError naming the file for bad syntax or a file not in UTF-8."""
    source = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise CaseError(source, None, problem=f"TOML syntax error: {e}") from None
    except UnicodeDecodeError as e:
        raise CaseError(source, None, problem=f"not a UTF-8 text file ({e.reason})") from None


# --- the loader ----------------------------------------------------------------

_TOP_LEVEL = ("case", "scheme", "particles", "physics", "time", "output", "checkpoint",
              "materials", "geometry", "probes", "dem")
_GEOMETRY_KEYS = ("tank", "block", "lump", "shape")
#: [[geometry.shape]]: the keys each type takes besides the general ones, and
#: the ones it needs
_SHAPE_KEYS = {"box": ("center", "size"), "disk": ("center", "diameter"),
               "sphere": ("center", "diameter"),
               "cylinder": ("center", "diameter", "length", "axis"),
               "polygon": ("vertices",), "mesh": ("file", "scale"), "tank": (),
               "plane": ("point", "normal")}
_SHAPE_NEEDS = {"box": ("center", "size"), "disk": ("center", "diameter"),
                "sphere": ("center", "diameter"), "cylinder": ("center", "diameter", "length"),
                "polygon": ("vertices",), "mesh": ("file",), "tank": (),
                "plane": ("point", "normal")}
#: The keys of a free surface body beyond its body_density (docs/physics.md §18.12).
FREE_BODY_KEYS = ("body_added_mass", "body_clearance", "body_release", "body_rotation",
                  "body_added_inertia", "body_friction")
_SHAPE_DIM = {"disk": 2, "polygon": 2, "sphere": 3, "cylinder": 3, "mesh": 3}
#: The constants of each non-Newtonian law (materials.<name>.rheology).
_RHEOLOGY_KEYS = {"bingham": ("yield_stress", "plastic_viscosity", "regularisation"),
                  "power_law": ("consistency", "flow_index", "min_shear_rate")}
_CONTACT_KEYS = ("normal_stiffness", "shear_stiffness", "normal_damping", "shear_damping",
                 "friction", "cohesion", "break_strain", "no_tension")


class _Loader:
    """One validation pass; keeps the source name and dim for messages."""

    def __init__(self, source: str):
        self.source = source
        self.dim = 0

    def error(self, key, value=_MISSING, problem=""):
        return CaseError(self.source, key, value, problem)

    # -- type checks --
    def number(self, p: P.Param, v: Any, key: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, v, f"must be a number ({_unit(p)}), not {_tname(v)}")
        x = float(v)
        if not math.isfinite(x):
            raise self.error(key, v, "must be a finite number")
        self.check_range(p, x, v, key)
        return x

    def check_range(self, p: P.Param, x: float, v: Any, key: str) -> None:
        if p.range is not None and not p.range.contains(x):
            raise self.error(key, v, f"must be {p.range}")

    def integer(self, p: P.Param, v: Any, key: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, v, f"must be an integer, not {_tname(v)}")
        if not -MAX_INT <= v <= MAX_INT:  # TOML integers are 64-bit; the core's too
            raise self.error(key, v, f"is beyond the 64-bit integers (at most {MAX_INT})")
        if p.choices is not None and v not in p.choices:
            raise self.error(key, v, f"must be one of {_choices(p.choices)}")
        self.check_range(p, v, v, key)
        return v

    def coerce(self, p: P.Param, v: Any, key: str) -> Any:
        if p.keyword is not None and v == p.keyword:
            return v
        if p.type == "float":
            return self.number(p, v, key)
        if p.type == "int":
            if p.keyword is not None and isinstance(v, str):
                raise self.error(key, v, f'must be an integer or "{p.keyword}"')
            return self.integer(p, v, key)
        if p.type == "bool":
            if not isinstance(v, bool):
                raise self.error(key, v, f"must be true or false, not {_tname(v)}")
            return v
        if p.type == "str":
            if not isinstance(v, str):
                raise self.error(key, v, f"must be a string, not {_tname(v)}")
            if p.choices is not None and v not in p.choices:
                raise self.error(key, v, f"must be one of {_choices(p.choices)}"
                                 + _did_you_mean(v, p.choices))
            return v
        if p.type == "vector":
            return self.vector(p, v, key)
        if p.type == "list[vector]":
            if not isinstance(v, list) or not all(isinstance(x, list) for x in v):
                raise self.error(key, v, f"must be a list of points, each a list of {self.dim} "
                                         f"numbers ({_unit(p)})")
            return tuple(self.vector(p, x, f"{key}[{i}]") for i, x in enumerate(v))
        if p.type == "spin":
            if self.dim == 2:
                return (self.number(p, v, key),)
            return self.vector(p, v, key)
        if p.type == "list[str]":
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise self.error(key, v, "must be a list of strings")
            for x in v:
                if p.choices is not None and x not in p.choices:
                    raise self.error(key, v, f'"{x}" is not one of {_choices(p.choices)}'
                                     + _did_you_mean(x, p.choices))
            return tuple(v)
        raise AssertionError(p.type)

    def vector(self, p: P.Param, v: Any, key: str) -> tuple[float, ...]:
        if not isinstance(v, list):
            raise self.error(key, v, f"must be a list of {self.dim} numbers ({_unit(p)}), "
                                     f"not {_tname(v)}")
        if len(v) != self.dim:
            raise self.error(key, v, f"must have {self.dim} components (case.dim = "
                                     f"{self.dim}), not {len(v)}")
        out = []
        for x in v:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise self.error(key, v, f"components must be finite numbers, not {_tname(x)}")
            out.append(float(x))
        return tuple(out)

    # -- sections --
    def table(self, parent: dict, name: str, key: str, required: bool) -> dict:
        v = parent.get(name, _MISSING)
        if v is _MISSING:
            if required:
                raise self.error(key, problem=f"required section [{key}] is missing")
            return {}
        if not isinstance(v, dict):
            raise self.error(key, v, f"must be a table [{key}], not {_tname(v)}")
        return v

    def section(self, raw: dict, section: str, key_prefix: str) -> dict[str, Any]:
        """Check the keys of one table against `section`'s params; return the
        given values, coerced, and the declared defaults of the others
        (params.PARAMS: the one place a default is written). Missing
        required keys raise; keys whose default is `Derived` from other
        values stay absent for the caller to resolve."""
        known = {p.name: p for p in P.params_in(section)}
        for k, v in raw.items():
            if k not in known:
                raise self.error(f"{key_prefix}.{k}", v, "unknown key"
                                 + _suggest(k, section, list(known)))
        out = {}
        for name, p in known.items():
            key = f"{key_prefix}.{name}"
            if name in raw:
                out[name] = self.coerce(p, raw[name], key)
            elif p.required:
                raise self.error(key, problem=f"required key: {p.doc.rstrip('.')}")
            elif not isinstance(p.default, P.Derived):
                out[name] = tuple(p.default) if isinstance(p.default, list) else p.default
        return out

    # -- whole case --
    def load(self, d: dict) -> Case:
        if not isinstance(d, dict):
            raise self.error(None, problem=f"a case must be a table, not {_tname(d)}")
        for k, v in d.items():
            if k not in _TOP_LEVEL:
                raise self.error(k, v, "unknown section or key" + _suggest_top(k))

        c = self.section(self.table(d, "case", "case", True), "case", "case")
        self.dim = c["dim"]
        name = c["name"] if "name" in c else _default_name(self.source)
        if not name.strip() or any(ch in name for ch in '/\\:') or name.startswith("."):
            raise self.error("case.name", name, "must be a plain name (it names the output "
                                                "directory runs/<name>)")
        description = c["description"]
        framework = c["framework"]

        scheme = self.scheme(self.table(d, "scheme", "scheme", False))
        l0 = self.section(self.table(d, "particles", "particles", True),
                          "particles", "particles")["l0"]
        phys = self.section(self.table(d, "physics", "physics", False), "physics", "physics")
        gravity = phys.get("gravity", tuple([0.0] * (self.dim - 1) + [-9.81]))
        self.g = math.sqrt(sum(x * x for x in gravity))

        out = self.section(self.table(d, "output", "output", False), "output", "output")
        time = self.time(self.table(d, "time", "time", True), out.get("interval"))
        output = OutputSettings(
            interval=out.get("interval", time.end / 50.0),
            fields=out["fields"],
            directory=out.get("directory", f"runs/{name}"),
            compress=out["compress"],
            walls=out["walls"],
        )
        ck = self.section(self.table(d, "checkpoint", "checkpoint", False), "checkpoint",
                          "checkpoint")
        checkpoint = CheckpointSettings(**ck)
        materials = self.materials(d)
        geometry = self.table(d, "geometry", "geometry", True)
        for k, v in geometry.items():
            if k not in _GEOMETRY_KEYS:
                raise self.error(f"geometry.{k}", v, "unknown key"
                                 + _did_you_mean(k, _GEOMETRY_KEYS, "geometry."))
        tank = self.tank(geometry, l0, scheme)
        blocks = self.blocks(geometry, l0, tank, materials)
        lumps = self.lumps(geometry, l0, tank, materials, blocks)
        shapes = self.shapes(geometry, tank, materials, l0)
        if not blocks and not lumps and not any(not s.wall for s in shapes):
            raise self.error("geometry.block", problem="add at least one [[geometry.block]]"
                             ", [[geometry.lump]] or [[geometry.shape]]")
        dem_raw = self.table(d, "dem", "dem", False)
        spec = F.get(framework)
        if dem_raw and not spec.uses_dem:
            allowed = " or ".join(f'"{n}"' for n in sorted(F.DEM_SECTION))
            raise self.error("dem", dem_raw, f'applies to case.framework = {allowed} '
                             f'only (case.framework = "{framework}")')
        for i, b in enumerate(blocks):
            if b.motion is not None and framework != "rigid":
                raise self.error(f"geometry.block[{i}].motion", b.motion["motion"],
                                 f'a prescribed motion needs case.framework = "rigid" '
                                 f'(case.framework = "{framework}")')
        if not spec.dry:
            materials = self.phases(spec, materials, blocks, lumps, shapes)
        dem = self.dem(dem_raw, materials, blocks, lumps) if spec.uses_dem else None
        if tank.surface_walls and spec.uses_dem:
            raise self.error("geometry.tank.walls", tank.walls,
                             f'surface walls have no DEM wall contacts yet; use "particles" '
                             f'with case.framework = "{framework}"')
        if scheme.get("viscous_term") == "central":
            self.central_viscosity(tank, dem)
        probes = self.probes(d.get("probes", []), l0, tank, spec)

        case = Case(source=self.source, name=name, dim=self.dim, description=description,
                    scheme=scheme, l0=l0, gravity=gravity, time=time, output=output,
                    materials=materials, tank=tank, blocks=blocks, framework=framework,
                    lumps=lumps, dem=dem, checkpoint=checkpoint, probes=probes,
                    shapes=shapes, raw=copy.deepcopy(d))
        if shapes:
            case = replace(case, layout=tuple(self.lay_out(case)))
        self.size(case)
        if not spec.dry:
            self.courant(case)
        self.interval_against_dt(output.interval, "interval" in out, time)
        return case

    def central_viscosity(self, tank, dem) -> None:
        """Refuse what the central viscous term does not support
        (docs/physics.md §5.1): the surface walls' mirror term is the
        laplacian form's, and the grains' spin never enters a central pair
        (omega x r is perpendicular to r)."""
        if tank.surface_walls:
            raise self.error("scheme.viscous_term", "central",
                             'is not available with geometry.tank.walls = "surface" (the '
                             'walls\' no-slip term is the laplacian form\'s); use "particles"')
        if dem is not None and dem.rotation_coupling:
            raise self.error("dem.rotation_coupling", True,
                             'has no effect with scheme.viscous_term = "central": a central '
                             "pair force is along r_ij, the spin's velocity omega x r across it")

    def interval_against_dt(self, interval: float, given: bool, t: TimeSettings) -> None:
        """Refuse an output interval shorter than the step: the core ends a
        step at every output time, so each step would be one interval long,
        a smaller time step than the case asks for, and nothing would say so."""
        key, step = ("time.dt_max", t.dt_max) if t.adaptive else ("time.dt", t.dt)
        if interval < step * (1 - 1e-9):
            what = "" if given else f" (derived: time.end / 50 = {t.end!r} / 50)"
            raise self.error("output.interval", interval,
                             f"is shorter than {key} = {step!r} s{what}: every step would "
                             f"end at an output time, so the run would step by "
                             f"{interval!r} s, not {key}; set output.interval >= {step!r} s "
                             f"or {key} <= {interval!r} s")

    def size(self, case: Case) -> None:
        """Refuse a case this machine cannot hold, or one with more frames or
        steps than any run takes, before a particle is built."""
        n = case.estimated_particles
        need, have = n * BYTES_PER_PARTICLE, _physical_memory()
        if have is not None and need > have:
            t = case.tank
            boundary = n - case.estimated_interior_particles
            fits = f"this machine has {have / 2**30:.3g} GiB"
            if boundary > n / 2:
                # most of them are the tank's layers: blame the layer count
                key = ("geometry.tank.wall_layers" if t.wall_layers >= t.dummy_layers
                       else "geometry.tank.dummy_layers")
                raise self.error(key, getattr(t, key.rpartition(".")[2]),
                                 f"the tank's {t.wall_layers} wall and {t.dummy_layers} dummy "
                                 f"layers would hold about {boundary:.3g} of the case's "
                                 f"{n:.3g} particles, which need about {need / 2**30:.3g} GiB; "
                                 f"{fits} (the scheme needs "
                                 f"{_layers_needed(case.scheme)} layers in all)")
            raise self.error("particles.l0", case.l0,
                             f"the case would hold about {n:.3g} particles, which need about "
                             f"{need / 2**30:.3g} GiB; {fits} (a larger l0 or a smaller tank)")
        frames = case.time.end / case.output.interval
        if frames > MAX_FRAMES:
            raise self.error("output.interval", case.output.interval,
                             f"gives {frames:.3g} frames over time.end = {case.time.end!r} s; "
                             f"at most {MAX_FRAMES:.0e} (a longer interval)")
        dt = case.time.dt_max if case.time.adaptive else case.time.dt
        steps = case.time.end / dt
        if steps > MAX_STEPS:
            raise self.error("time.end", case.time.end,
                             f"needs {steps:.3g} steps of dt = {dt!r} s; at most "
                             f"{MAX_STEPS:.0e} per run")

    def phases(self, spec: F.Framework, materials: dict[str, Material], blocks,
               lumps, shapes=()) -> dict[str, Material]:
        """Check which shapes are liquid and solid; resolve solid viscosities."""
        used = [(f"geometry.block[{i}]", b.material) for i, b in enumerate(blocks)]
        used += [(f"geometry.lump[{i}]", u.material) for i, u in enumerate(lumps)]
        used += [(f"geometry.shape[{i}]", u.material) for i, u in enumerate(shapes)
                 if u.material is not None]
        solid = [(k, m) for k, m in used if materials[m].phase == "solid"]
        if not spec.solid_phase and solid:
            key, m = solid[0]
            raise self.error(f"materials.{m}.phase", "solid",
                             f"{key} is solid but case.framework = \"{spec.name}\" has no solid "
                             f"phase; choose one of {_choices(F.SOLID)}")
        if spec.solid_phase and not solid:
            raise self.error("case.framework", spec.name,
                             'needs a block or lump of a material with phase = "solid"')
        if not spec.rheology:
            # A liquid's law would be silently Newtonian (a solid's is the
            # framework's own model: DEM, rigid, Newtonian two-fluid).
            for key, m in used:
                if not materials[m].newtonian and materials[m].phase == "liquid":
                    raise self.error(f"materials.{m}.rheology",
                                     materials[m].rheology["rheology"],
                                     f"a non-Newtonian liquid needs case.framework = "
                                     f"\"mixture\" (used by {key}; case.framework = "
                                     f"\"{spec.name}\")")
        out = dict(materials)
        for key, m in used:
            mat = out[m]
            if mat.viscosity is None:
                if mat.phase == "liquid":
                    raise self.error(f"materials.{m}.viscosity",
                                     problem=f"required for a liquid (used by {key})")
                out[m] = replace(mat, viscosity=P.SOLID_VISCOSITY)
        return out

    def dem(self, raw: dict, materials: dict[str, Material], blocks, lumps) -> DemSettings:
        v = self.section(raw, "dem", "dem")
        wall = v.get("wall_material")
        if wall is not None:
            self.known_material("dem.wall_material", wall, materials)
        return DemSettings(substeps=v["substeps"], integrator=v["integrator"], skin=v["skin"],
                           bond_tolerance=v["bond_tolerance"],
                           wall_contacts=v["wall_contacts"], wall_material=wall,
                           max_overlap=v["max_overlap"],
                           rotation_coupling=v["rotation_coupling"])

    def shapes(self, geometry: dict, tank: Tank, materials: dict[str, Material],
               l0: float) -> tuple[Shape, ...]:
        """[[geometry.shape]]: each type's keys, its dimension, its region
        (`demps.shapes`) with transform and level, a mesh read and checked."""
        raw = geometry.get("shape", [])
        # a moving plane's piston works in the water of the liquid blocks
        blocks = [b for b in geometry.get("block", []) if isinstance(b, dict)] \
            if isinstance(geometry.get("block", []), list) else []
        if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
            raise self.error("geometry.shape", raw,
                             "must be an array of tables: write [[geometry.shape]]")
        general = {p.name for p in P.params_in("geometry.shape")} - {
            k for ks in _SHAPE_KEYS.values() for k in ks}
        out = []
        for i, b in enumerate(raw):
            key = f"geometry.shape[{i}]"
            v = self.section(b, "geometry.shape", key)
            kind = v["type"]
            own = _SHAPE_KEYS[kind]
            for k in b:
                if k not in general and k not in own:
                    users = [t for t, ks in _SHAPE_KEYS.items() if k in ks]
                    raise self.error(f"{key}.{k}", b[k], f"applies to type = "
                                     f"{' or '.join(fmt_value(t) for t in users)} only "
                                     f"({key}.type = \"{kind}\")")
            for k in _SHAPE_NEEDS[kind]:
                if k not in v:
                    raise self.error(f"{key}.{k}", problem=f'required for type = "{kind}"')
            need_dim = _SHAPE_DIM.get(kind)
            if need_dim is not None and need_dim != self.dim:
                alt = {"disk": "sphere or cylinder", "polygon": "mesh", "sphere": "disk",
                       "cylinder": "disk", "mesh": "polygon"}[kind]
                raise self.error(f"{key}.type", kind, f"is {need_dim}D (case.dim = {self.dim}); "
                                                      f"use {alt}")
            if "rotation_axis" in b and self.dim == 2:
                raise self.error(f"{key}.rotation_axis", b["rotation_axis"],
                                 "is 3D only: a 2D rotation is about the normal of the plane")
            wall = v["wall"]
            if kind == "plane" and not wall:
                raise self.error(f"{key}.wall", wall, 'type = "plane" is a wall (the solid '
                                 'behind the plane): set wall = true')
            moving = [k for k in ("velocity", "spin") if k in b]
            if wall and moving:
                raise self.error(f"{key}.{moving[0]}", b[moving[0]],
                                 "a wall shape does not move with a velocity; a plane with "
                                 'walls = "surface" moves by a prescribed `motion`')
            motion = None
            if v["motion"] != "none":
                if kind != "plane" or v["walls"] != "surface":
                    raise self.error(f"{key}.motion", v["motion"], 'moves a plane with walls = '
                                     f'"surface" only (here type = "{kind}", walls = '
                                     f'"{v["walls"]}"); a moving body of particles is a '
                                     'geometry.block with motion')
                motion = self.prescribed_motion(key, v, b, materials, tank, blocks, l0)
            body = None
            if "body_density" in b:
                if not (wall and v["walls"] == "surface") or kind == "plane":
                    raise self.error(f"{key}.body_density", v["body_density"],
                                     'makes a free body of a surface wall shape only (wall = '
                                     'true, walls = "surface", not a plane; here type = '
                                     f'"{kind}", wall = {fmt_value(wall)}, walls = '
                                     f'"{v["walls"]}")')
                if motion is not None:
                    raise self.error(f"{key}.motion", v["motion"], "a free body moves with the "
                                     "water, not by a prescribed motion")
                body = {"density": v["body_density"], "added_mass": v["body_added_mass"],
                        "clearance": v["body_clearance"], "release": v["body_release"],
                        "rotation": v["body_rotation"], "added_inertia": v["body_added_inertia"],
                        "friction": v["body_friction"]}
            else:
                for k in FREE_BODY_KEYS:
                    if k in b:
                        raise self.error(f"{key}.{k}", b[k], "applies to a free body only "
                                         "(body_density set)")
            if wall and "material" in v:
                raise self.error(f"{key}.material", v["material"],
                                 "a wall shape has no material (its particles take the first "
                                 "material's density, as the tank's walls)")
            if not wall:
                if "material" not in v:
                    raise self.error(f"{key}.material", problem="required unless wall = true")
                self.known_material(f"{key}.material", v["material"], materials)
            moved = [k for k in ("rotation", "translate") if k in v and any(
                np.atleast_1d(v[k]))]
            if kind == "tank" and moved:
                raise self.error(f"{key}.{moved[0]}", _plain(v[moved[0]]),
                                 'type = "tank" is the tank interior: it cannot be moved')
            if v["packing"] == "hexagonal" and self.dim != 2:
                raise self.error(f"{key}.packing", "hexagonal", "hexagonal packing is 2D")
            region, pivot, resolved = self.shape_region(key, kind, v, tank)
            zero = tuple([0.0] * self.dim)
            rot = v["rotation"]
            if rot != 0.0:
                axis = None
                if self.dim == 3:
                    axis = v.get("rotation_axis", (0.0, 0.0, 1.0))
                    if not any(axis):
                        raise self.error(f"{key}.rotation_axis", list(axis), "must not be zero")
                region = S.Placed(region, S.rotation_matrix(rot, axis), np.asarray(pivot),
                                  np.asarray(v.get("translate", zero)))
            elif any(v.get("translate", zero)):
                region = S.Placed(region, np.eye(self.dim), np.asarray(pivot),
                                  np.asarray(v["translate"]))
            exact = region.volume()
            if "level" in v:
                level = v["level"]
                lo, hi = region.bounds()
                if level <= lo[-1]:
                    raise self.error(f"{key}.level", level,
                                     f"lies at or below the shape's lowest point "
                                     f"({_g(lo[-1])} m): nothing would be left")
                if level < hi[-1]:
                    exact = region.cut_volume(level)
                    region = S.Below(region, level)
            spin = v.get("spin", (0.0,) if self.dim == 2 else zero)
            keys = {**{k: _plain(x) for k, x in v.items() if k in general or k in own},
                    **resolved}
            if self.dim == 2 and "spin" in keys:
                keys["spin"] = keys["spin"][0]  # a 2D spin is a number
            if body is None:  # a free body's keys, defaults included, only on a free body
                for k in FREE_BODY_KEYS:
                    keys.pop(k, None)
            surface = self.surface_wall(key, kind, v, region, tank, l0)
            if motion is not None and "motion_file" in motion:
                keys["motion_file"] = motion["motion_file"]
            out.append(Shape(type=kind, material=v.get("material"), region=region, keys=keys,
                             velocity=v.get("velocity", zero), spin=spin, gap=v["gap"],
                             packing=v["packing"], wall=wall, exact_volume=exact,
                             surface=surface, motion=motion, body=body))
        return tuple(out)

    def surface_wall(self, key: str, kind: str, v: dict, region: S.Region, tank: Tank,
                     l0: float):
        """A wall shape's surface for the core when walls = "surface"
        (`shapes.surface_of`), else None; refused where the tank's walls
        are particles, for a shape that is not a wall, cut at a level, or
        of a type without a surface here."""
        if v["walls"] != "surface":
            return None
        if not v["wall"]:
            raise self.error(f"{key}.walls", "surface", "applies to a wall shape only (wall = "
                             "true)")
        if not tank.surface_walls:
            raise self.error(f"{key}.walls", "surface", 'needs geometry.tank.walls = "surface" '
                             '(surface walls and wall particles are not mixed that way round)')
        if "level" in v:
            raise self.error(f"{key}.level", v["level"], 'a surface wall is not cut at a level '
                             '(give the cut shape as a polygon or mesh)')
        try:
            return S.surface_of(region, l0)
        except ValueError as e:
            raise self.error(f"{key}.type", kind, f"walls = \"surface\": {e}") from None

    def shape_region(self, key: str, kind: str, v: dict,
                     tank: Tank) -> tuple[S.Region, np.ndarray, dict]:
        """The region of one shape before its transform, its pivot, and the
        keys whose resolved value differs from what was given (a mesh's
        file, made absolute)."""
        if kind == "tank":
            lo, hi = np.asarray(tank.min), np.asarray(tank.max)
            return S.Box(tuple(0.5 * (lo + hi)), tuple(hi - lo)), 0.5 * (lo + hi), {}
        if kind == "plane":
            n = np.asarray(v["normal"], dtype=np.float64)
            length = float(np.linalg.norm(n))
            if not length > 0.0 or not np.isfinite(length):
                raise self.error(f"{key}.normal", list(v["normal"]), "must be a non-zero vector "
                                 "(the direction into the fluid)")
            box = (tuple(tank.min), tuple(tank.max))
            return (S.HalfSpace(tuple(v["point"]), tuple(n / length), box),
                    np.asarray(v["point"], dtype=np.float64), {})
        if kind == "box":
            return S.Box(v["center"], v["size"]), np.asarray(v["center"]), {}
        if kind in ("disk", "sphere"):
            return S.Ball(v["center"], v["diameter"]), np.asarray(v["center"]), {}
        if kind == "cylinder":
            axis = v.get("axis", (0.0, 0.0, 1.0))
            if not any(axis):
                raise self.error(f"{key}.axis", list(axis), "must not be zero")
            return (S.Cylinder(v["center"], v["diameter"], v["length"], axis),
                    np.asarray(v["center"]), {})
        if kind == "polygon":
            problem = S.polygon_problem(np.asarray(v["vertices"]))
            if problem is not None:
                raise self.error(f"{key}.vertices", [list(x) for x in v["vertices"]],
                                 f"the polygon {problem}")
            poly = S.Polygon(v["vertices"])
            return poly, poly.centroid(), {}
        # a mesh
        path = Path(v["file"])
        if not path.is_absolute():
            base = Path(self.source).parent if not self.source.startswith("<") else Path(".")
            path = (base / path).resolve()
        if not path.is_file():
            raise self.error(f"{key}.file", v["file"], f"no such file ({path})")
        try:
            mesh = S.load_mesh(str(path), v["scale"])
        except ImportError as e:
            raise self.error(f"{key}.file", v["file"], str(e)) from None
        except S.MeshError as e:
            raise self.error(f"{key}.file", v["file"], f"the mesh {e}") from None
        region = S.Mesh(mesh)
        return region, region.centroid(), {"file": str(path)}

    def lay_out(self, case: Case) -> list:
        """The sites of every block, lump and shape (`geometry.lay_out`);
        a shape that reaches outside the tank interior (walls excepted) or
        is left without a particle is refused."""
        sites = G.lay_out(case)
        first = len(case.blocks) + len(case.lumps)
        for k, (shape, got) in enumerate(zip(case.shapes, sites[first:])):
            key = f"geometry.shape[{k}]"
            if got.outside is not None:
                raise self.error(key, _plain_shape(shape), f"reaches outside the tank interior "
                                 f"{fmt_value(list(case.tank.min))}..{fmt_value(list(case.tank.max))}"
                                 f" along axis {got.outside} (only a wall shape may: it is cut "
                                 f"to the interior)")
            if got.laid == 0 and shape.surface is None:
                raise self.error(key, _plain_shape(shape), f"holds no lattice site: smaller "
                                 f"than particles.l0 = {case.l0!r} or outside the tank")
        for j, got in enumerate(sites):
            if got.laid and not len(got.positions):
                who = ", ".join(_entry_name(case, w) for w in got.removed_by)
                raise self.error(_entry_name(case, j), problem=f"every particle of it is "
                                 f"removed by {who}, which comes later in the file and wins; "
                                 f"put it after them, or remove it")
        return sites

    def lumps(self, geometry: dict, l0: float, tank: Tank, materials: dict[str, Material],
              blocks: tuple[Block, ...] = ()) -> tuple[Lump, ...]:
        raw = geometry.get("lump", [])
        if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
            raise self.error("geometry.lump", raw,
                             "must be an array of tables: write [[geometry.lump]]")
        out = []
        for i, b in enumerate(raw):
            key = f"geometry.lump[{i}]"
            v = self.section(b, "geometry.lump", key)
            self.known_material(f"{key}.material", v["material"], materials)
            lump = Lump(v["material"], v["center"], v["side"],
                        v.get("velocity", tuple([0.0] * self.dim)),
                        v.get("spacing", P.LUMP_SPACING[self.dim]))
            half = lump.half_extent(l0)
            r = 0.5 * lump.spacing * l0
            for a in range(self.dim):
                if (lump.center[a] - half[a] - r < tank.min[a] - _LATTICE_TOL * l0
                        or lump.center[a] + half[a] + r > tank.max[a] + _LATTICE_TOL * l0):
                    raise self.error(f"{key}.center", list(lump.center),
                                     f"the lump (side {lump.side}) reaches outside the tank "
                                     f"interior along axis {a}")
            self.lump_overlaps(key, lump, l0, blocks, out)
            out.append(lump)
        return tuple(out)

    def lump_overlaps(self, key: str, lump: Lump, l0: float, blocks: tuple[Block, ...],
                      lumps: list[Lump]) -> None:
        """Refuse a lump that reaches into a block or into an earlier lump.

        Overlapping particles sit closer than the lattice spacing, so the
        number density there is far above n0: the first pressure solve
        blows them apart and the run dies at step 1 with a particle through
        a wall, naming neither shape. Each lump particle is taken as a disk
        (ball) of the lump's spacing a, as the tank check does: it may touch
        a block's face or another lump's particle, not reach into them.
        Blocks and lumps carve nothing; a solid in water is built as water
        blocks around it (validation/solids.py does so), or as a
        [[geometry.shape]] after the water's block or shape, which carves it."""
        tol = _LATTICE_TOL * l0
        a = lump.spacing * l0
        pts = G.lump_positions(lump.center, lump.side, a)
        own = _lump_box(lump, l0)
        value = {"center": list(lump.center), "side": lump.side}
        for j, b in enumerate(blocks):
            # distance of each particle centre from the block's box
            gap = np.maximum(np.maximum(np.asarray(b.min) - pts, pts - np.asarray(b.max)), 0.0)
            if (np.linalg.norm(gap, axis=1) < 0.5 * a - tol).any():
                raise self.error(key, value, (
                    f"overlaps geometry.block[{j}] {_box(b.min, b.max)} in "
                    f"{_box(*_intersection(own, (b.min, b.max)))}; a lump may touch a block "
                    f"but not reach into it (to put a lump in water, split the water into "
                    f"blocks around it; a [[geometry.shape]] carves blocks, but also lumps)"))
        for j, other in enumerate(lumps):
            b_ = other.spacing * l0
            reach = 0.5 * (a + b_) - tol
            if math.dist(lump.center, other.center) >= (_lump_radius(lump, l0)
                                                        + _lump_radius(other, l0) + reach):
                continue  # too far apart to touch
            theirs = G.lump_positions(other.center, other.side, b_)
            d = np.linalg.norm(pts[:, None, :] - theirs[None, :, :], axis=2)
            if (d < reach).any():
                raise self.error(key, value, (
                    f"overlaps geometry.lump[{j}] (center = "
                    f"{fmt_value(list(other.center))}, side = {other.side}) in "
                    f"{_box(*_intersection(own, _lump_box(other, l0)))}; lumps may touch "
                    f"but not overlap"))

    def probes(self, raw: Any, l0: float, tank: Tank, spec: F.Framework) -> tuple[Probe, ...]:
        """[[probes]]: each key checked against the probe's kind, the names
        unique, every position inside the tank interior or on its boundary."""
        if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
            raise self.error("probes", raw, "must be an array of tables: write [[probes]]")
        if raw and spec.dry:
            raise self.error("probes", raw, f'case.framework = "{spec.name}" has no fluid to '
                                            f'probe (probes read the MPS particles)')
        out: list[Probe] = []
        only = {"pressure": ("position", "size", "reading"), "gauge": ("x", "y", "half_width")}
        tol = _LATTICE_TOL * l0
        for i, b in enumerate(raw):
            key = f"probes[{i}]"
            v = self.section(b, "probes", key)
            name, kind = v["name"], v["kind"]
            if not name or not all(c.isalnum() or c in "_-" for c in name) or name == "time":
                raise self.error(f"{key}.name", name, 'must be letters, digits, _ and - only, '
                                                      'and not "time" (it names a column)')
            if any(p.name == name for p in out):
                raise self.error(f"{key}.name", name, "is already the name of another probe")
            other = "gauge" if kind == "pressure" else "pressure"
            for k in only[other]:
                if k in b:
                    raise self.error(f"{key}.{k}", b[k], f'applies to kind = "{other}" only '
                                                         f'({key}.kind = "{kind}")')
            if kind == "pressure":
                if "position" not in v:
                    raise self.error(f"{key}.position", problem='required for kind = "pressure"')
                pos = v["position"]
                for a in range(self.dim):
                    if not tank.min[a] - tol <= pos[a] <= tank.max[a] + tol:
                        raise self.error(f"{key}.position", list(pos),
                                         f"lies outside the tank interior "
                                         f"{fmt_value(list(tank.min))}..{fmt_value(list(tank.max))}"
                                         f" along axis {a}")
                out.append(Probe(name, kind, pos, size=v.get("size", l0),
                                 reading=v["reading"]))
                continue
            axes = ("x", "y")[: self.dim - 1]
            if "y" in v and self.dim == 2:
                raise self.error(f"{key}.y", v["y"], "a 2D gauge has x only (case.dim = 2)")
            pos = []
            for a, k in enumerate(axes):
                if k not in v:
                    raise self.error(f"{key}.{k}", problem=f'required for kind = "gauge" '
                                                           f'(case.dim = {self.dim})')
                if not tank.min[a] - tol <= v[k] <= tank.max[a] + tol:
                    raise self.error(f"{key}.{k}", v[k], f"lies outside the tank interior "
                                                         f"[{_g(tank.min[a])}, {_g(tank.max[a])}]")
                pos.append(v[k])
            out.append(Probe(name, kind, tuple(pos), half_width=v.get("half_width", l0)))
        return tuple(out)

    def known_material(self, key: str, name: str, materials: dict[str, Material]) -> None:
        if name not in materials:
            raise self.error(key, name, f"unknown material; defined: {_choices(tuple(materials))}"
                             + _did_you_mean(name, tuple(materials)))

    def scheme(self, raw: dict) -> dict[str, Any]:
        given = self.section(raw, "scheme", "scheme")
        name = given["name"]
        resolved = {"name": name, **P.SCHEMES[name]}
        resolved.update(given)
        if resolved.get("viscous_term") == "central" and resolved.get("turbulence") == "sps":
            raise self.error("scheme.viscous_term", "central",
                             'is not available with scheme.turbulence = "sps" (the SPS stress '
                             "divergence is built on the laplacian form; docs/physics.md §5.1)")
        if resolved["laplacian"] == "higher_order" and self.dim != 2:
            raise self.error("scheme.laplacian", "higher_order",
                             "is 2D only: for w = re/r - 1 its kernel (3 - d) re/r^3 vanishes in 3D")
        return resolved

    def time(self, raw: dict, interval: float | None) -> TimeSettings:
        """[time]; `interval` is output.interval if given. An adaptive step
        is capped by default only by the output interval (the steps end on
        the output times anyway): the stability limits the core applies
        (Courant number, explicit viscosity, explicit DEM) decide it."""
        t = self.section(raw, "time", "time")
        dt = t["dt"]
        if interval is None:
            interval = t["end"] / 50.0
        ts = TimeSettings(end=t["end"], dt=dt, adaptive=t["adaptive"],
                          courant_max=t["courant_max"],
                          dt_min=t.get("dt_min", dt / 1000.0),
                          dt_max=t.get("dt_max", max(dt, interval) if t["adaptive"] else dt))
        if ts.dt_min > ts.dt_max:
            raise self.error("time.dt_min", ts.dt_min,
                             f"must be <= time.dt_max = {fmt_value(ts.dt_max)}")
        if ts.adaptive and not ts.dt_min <= dt <= ts.dt_max:
            raise self.error("time.dt", dt, f"must lie in [time.dt_min, time.dt_max] = "
                                            f"[{ts.dt_min!r}, {ts.dt_max!r}] when adaptive")
        return ts

    def materials(self, d: dict) -> dict[str, Material]:
        raw = self.table(d, "materials", "materials", True)
        if not raw:
            raise self.error("materials", raw, "define at least one [materials.<name>] table")
        out = {}
        for name, tbl in raw.items():
            key = f"materials.{name}"
            if not isinstance(tbl, dict):
                raise self.error(key, tbl, f"must be a table [materials.{name}] with density "
                                           f"and viscosity, not {_tname(tbl)}")
            m = self.section(tbl, "materials.<name>", key)
            contact = {k: m[k]
                       for k in _CONTACT_KEYS}
            out[name] = Material(name, m["density"], m.get("viscosity"), contact,
                                 m["phase"], self.rheology(key, m))
        return out

    def rheology(self, key: str, m: dict) -> dict[str, Any]:
        """The law of a material table (types and ranges checked by the
        section already): the constants of a non-Newtonian law that have no
        default must be given; those of another law are not read (a case
        may keep them while it switches the law)."""
        law = m["rheology"]
        own = _RHEOLOGY_KEYS.get(law, ())
        for k in own:
            if m.get(k) is None:
                raise self.error(f"{key}.{k}", problem=f"required for rheology = \"{law}\"")
        defaults = {k: float(m[k]) for k in ("regularisation", "min_shear_rate")}
        return {"rheology": law, **defaults, **{k: float(m[k]) for k in own}}

    def tank(self, geometry: dict, l0: float, scheme: dict) -> Tank:
        raw = self.table(geometry, "tank", "geometry.tank", True)
        t = self.section(raw, "geometry.tank", "geometry.tank")
        lo, hi = t["min"], t["max"]
        for a in range(self.dim):
            if not hi[a] > lo[a]:
                raise self.error("geometry.tank.max", list(hi),
                                 f"must exceed geometry.tank.min = {fmt_value(list(lo))} "
                                 f"along axis {a}")
        self.whole_l0("geometry.tank.max", lo, hi, l0)
        wall = t["wall_layers"]
        dummy = t.get("dummy_layers", "auto")
        if dummy == "auto":
            dummy = max(0, _layers_needed(scheme) - wall)
        return Tank(min=lo, max=hi, wall_layers=wall, dummy_layers=dummy,
                    open_top=t["open_top"], walls=t["walls"])

    def blocks(self, geometry: dict, l0: float, tank: Tank,
               materials: dict[str, Material]) -> tuple[Block, ...]:
        raw = geometry.get("block", [])
        if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
            raise self.error("geometry.block", raw,
                             "must be an array of tables: write [[geometry.block]]")
        blocks: list[Block] = []
        tol = _LATTICE_TOL * l0
        for i, b in enumerate(raw):
            key = f"geometry.block[{i}]"
            v = self.section(b, "geometry.block", key)
            self.known_material(f"{key}.material", v["material"], materials)
            lo, hi = v["min"], v["max"]
            for a in range(self.dim):
                if not hi[a] > lo[a]:
                    raise self.error(f"{key}.max", list(hi),
                                     f"must exceed {key}.min = {fmt_value(list(lo))} "
                                     f"along axis {a}")
            self.whole_l0(f"{key}.max", lo, hi, l0)
            for a in range(self.dim):
                if lo[a] < tank.min[a] - tol or hi[a] > tank.max[a] + tol:
                    raise self.error(
                        key, {"min": list(lo), "max": list(hi)},
                        f"lies outside the tank interior {fmt_value(list(tank.min))}.."
                        f"{fmt_value(list(tank.max))} along axis {a}")
            for j, other in enumerate(blocks):
                if all(min(hi[a], other.max[a]) - max(lo[a], other.min[a]) > tol
                       for a in range(self.dim)):
                    raise self.error(
                        key, {"min": list(lo), "max": list(hi)},
                        f"overlaps geometry.block[{j}] {_box(other.min, other.max)} in "
                        f"{_box(*_intersection((lo, hi), (other.min, other.max)))}; blocks "
                        f"may touch but not overlap (to put one shape inside another, split "
                        f"the outer one into blocks around it, or make the inner one a "
                        f"[[geometry.shape]]: a shape carves the blocks before it)")
            vel = v.get("velocity", tuple([0.0] * self.dim))
            packing = v["packing"]
            if packing == "hexagonal" and self.dim != 2:
                raise self.error(f"{key}.packing", packing, "hexagonal packing is 2D")
            blocks.append(Block(v["material"], lo, hi, vel, packing,
                                self.block_motion(key, v, b, materials, tank, raw, l0)))
        return tuple(blocks)

    def block_motion(self, key: str, v: dict, raw: dict, materials: dict[str, Material],
                     tank: Tank, all_blocks: list[dict], l0: float) -> dict | None:
        """The resolved prescribed motion of block `key` (None without one):
        the piston's amplitude from linear wavemaker theory, in the water
        of the blocks before and after it (docs/physics.md §16.7)."""
        kind = v["motion"]
        if kind == "none":
            return None
        if materials[v["material"]].phase != "solid":
            raise self.error(f"{key}.motion", kind, f"needs a solid material, not "
                             f"{v['material']!r} (a {materials[v['material']].phase})")
        return self.prescribed_motion(key, v, raw, materials, tank, all_blocks, l0)

    def prescribed_motion(self, key: str, v: dict, raw: dict, materials: dict[str, Material],
                          tank: Tank, all_blocks: list[dict], l0: float) -> dict:
        """A motion = piston, flap, sine or series of a block or a plane
        (`key`), resolved: the piston's amplitude and the flap's angle by
        linear theory in the water of the liquid blocks."""
        kind = v["motion"]
        need = {"piston": ("wave_height", "wave_period"), "flap": ("wave_height", "wave_period"),
                "sine": ("amplitude", "period"), "series": ("motion_file",)}[kind]
        for k in need:
            if k not in raw:
                raise self.error(f"{key}.{k}", None, f"required for motion = {kind!r}")
        if kind == "series":
            base = Path(self.source).parent if not self.source.startswith("<") else Path(".")
            path = (base / raw["motion_file"]).resolve()
            try:
                times, values = wavemaker.read_series(path, self.dim)
            except ValueError as e:
                raise self.error(f"{key}.motion_file", raw["motion_file"], str(e)) from None
            return {"motion": kind, "motion_file": str(path), "times": times, "values": values}
        if kind == "sine":
            amplitude, period = list(v["amplitude"]), v["period"]
            if len(amplitude) != self.dim:
                raise self.error(f"{key}.amplitude", amplitude, f"needs {self.dim} components")
            out = {"motion": kind}
        else:
            period = v["wave_period"]
            depth = self.still_depth(key, all_blocks, materials, tank, kind)
            out = {"motion": kind, "wave_height": v["wave_height"], "wave_period": period,
                   "depth": depth}
            if kind == "flap":
                hinge = self.flap_hinge(key, v, raw, tank, l0)
                angle = wavemaker.flap_angle(v["wave_height"], period, depth, self.g)
                return {**out, "hinge": hinge, "angle": angle, "period": period,
                        "ramp": v.get("ramp", 2.0 * period)}
            a = wavemaker.piston_amplitude(v["wave_height"], period, depth, self.g)
            amplitude = [a] + [0.0] * (self.dim - 1)
        ramp = v.get("ramp", 2.0 * period)
        return {**out, "amplitude": amplitude, "period": period, "ramp": ramp}

    def flap_hinge(self, key: str, v: dict, raw: dict, tank: Tank, l0: float) -> list[float]:
        """A flap's hinge: given, or the bottom of the block's face towards
        +x; on the tank floor, where the theory's flap turns."""
        if "hinge" in raw:
            hinge = [float(x) for x in v["hinge"]]
            if len(hinge) != self.dim:
                raise self.error(f"{key}.hinge", raw["hinge"], f"needs {self.dim} components")
        else:
            lo, hi = v["min"], v["max"]
            hinge = [float(hi[0]), *(0.5 * (lo[a] + hi[a]) for a in range(1, self.dim - 1)),
                     float(lo[-1])]
        if abs(hinge[-1] - tank.min[-1]) > 0.5 * l0:
            raise self.error(f"{key}.hinge", hinge, f"must be on the tank floor (height "
                             f"{_g(tank.min[-1])}): linear theory's flap is hinged at the bottom")
        return hinge

    def still_depth(self, key: str, all_blocks: list[dict], materials: dict[str, Material],
                    tank: Tank, kind: str) -> float:
        """The depth of the water a wavemaker works in: the top of the liquid
        blocks of the file above the tank floor."""
        tops = [float(b["max"][-1]) for b in all_blocks
                if b.get("material") in materials and materials[b["material"]].phase == "liquid"]
        if not tops:
            raise self.error(f"{key}.motion", kind, "needs water: no liquid block in the case")
        return max(tops) - tank.min[-1]

    def whole_l0(self, key: str, lo, hi, l0: float) -> None:
        for a in range(self.dim):
            n = (hi[a] - lo[a]) / l0
            if abs(n - round(n)) > _LATTICE_TOL or round(n) < 1:
                lower = lo[a] + max(1, math.floor(n)) * l0
                upper = lo[a] + math.ceil(n) * l0
                raise self.error(
                    key, list(hi),
                    f"extent along axis {a} is {n:.4g} l0 (particles.l0 = {l0!r}); it must be "
                    f"a whole number of l0, e.g. {_g(lower)} or {_g(upper)} on axis {a}")

    def courant(self, case: Case) -> None:
        t = case.time
        if t.adaptive:
            return  # the core keeps the Courant number below courant_max itself
        u = case.u_ref
        if u == 0.0:
            return
        c = t.dt * u / case.l0
        if c > t.courant_max * (1 + 1e-12):
            raise self.error(
                "time.dt", t.dt,
                f"breaks the Courant limit: dt * u_ref / l0 = {c:.3g} > time.courant_max = "
                f"{t.courant_max!r}, with u_ref = sqrt(v0^2 + 2 |g| H) = {u:.3g} m/s "
                f"(free fall over the fluid height H = {case.fluid_height:.4g} m); "
                f"the largest allowed dt is {round_down(case.max_stable_dt)} s "
                f"(or set time.adaptive = true)")


# --- helpers ---------------------------------------------------------------------

def _plain(v: Any) -> Any:
    """A resolved value as a case file writes it (tuples as lists)."""
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def _plain_shape(shape: Shape) -> dict:
    """A short form of a shape for a message: its type and where it is."""
    k = shape.keys
    return {n: k[n] for n in ("type", "center", "size", "diameter", "file", "level") if n in k}


def _tname(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__  # dates and times from TOML


def _unit(p: P.Param) -> str:
    return f"in {p.unit}" if p.unit else "dimensionless"


def _choices(choices: tuple) -> str:
    return ", ".join(fmt_value(c) for c in choices)


def _did_you_mean(word: str, candidates, prefix: str = "") -> str:
    m = difflib.get_close_matches(str(word), [str(c) for c in candidates], n=1, cutoff=0.6)
    return f" (did you mean {prefix}{m[0]}?)" if m else ""


def _suggest(name: str, section: str, known: list[str]) -> str:
    """Closest key in this section, else the same key in another section."""
    m = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    if m:
        return f"; did you mean {m[0]}?"
    elsewhere = [p.key for p in P.PARAMS if p.name == name and p.section != section]
    if elsewhere:
        return f"; it belongs in another section: {elsewhere[0]}"
    return f"; known keys: {', '.join(known)}"


def _suggest_top(name: str) -> str:
    m = difflib.get_close_matches(name, _TOP_LEVEL, n=1, cutoff=0.6)
    if m:
        return f"; did you mean [{m[0]}]?"
    sec = [p.key for p in P.PARAMS if p.name == name]
    if sec:
        return f"; did you mean {sec[0]}?"
    return f"; sections are {', '.join(_TOP_LEVEL)}"


def _default_name(source: str) -> str:
    stem = Path(source).stem
    return stem if stem and not source.startswith("<") else "case"


def _g(x: float) -> str:
    return f"{x:.10g}"


def _box(lo, hi) -> str:
    """[x0, y0]..[x1, y1], short numbers."""
    return (f"[{', '.join(f'{x:.6g}' for x in lo)}]..[{', '.join(f'{x:.6g}' for x in hi)}]")


def _intersection(a, b) -> tuple[list[float], list[float]]:
    """The box where two boxes (lo, hi) overlap."""
    return ([max(x, y) for x, y in zip(a[0], b[0])], [min(x, y) for x, y in zip(a[1], b[1])])


def _lump_radius(lump: Lump, l0: float) -> float:
    """Largest distance of a lump particle's centre from the lump's centre:
    a hexagon's corner (side - 1) a, an fcc ball's (side - 1/2) a."""
    a = lump.spacing * l0
    return (lump.side - 1) * a if len(lump.center) == 2 else (lump.side - 0.5) * a


def _lump_box(lump: Lump, l0: float) -> tuple[list[float], list[float]]:
    """The box the lump's particles (disks or balls of its spacing) fill."""
    half = lump.half_extent(l0)
    r = 0.5 * lump.spacing * l0
    return ([c - h - r for c, h in zip(lump.center, half)],
            [c + h + r for c, h in zip(lump.center, half)])


def _layers_needed(scheme: dict) -> int:
    """Boundary layers that cover the largest influence radius (in l0)."""
    return math.ceil(max(scheme["re_number_density"], scheme["re_laplacian"]) - 1e-9)


def round_down(x: float, digits: int = 3) -> str:
    """x rounded down to `digits` significant figures (so it passes the check)."""
    if x <= 0 or not math.isfinite(x):
        return repr(x)
    e = math.floor(math.log10(x)) - digits + 1
    return f"{math.floor(x / 10.0 ** e) * 10.0 ** e:.{digits}g}"
