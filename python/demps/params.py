"""Every case-file parameter, declared once.

The case loader (`demps.case`), the documentation, a JSON schema and
`demps show-defaults` are all generated from the `PARAMS` table below, so a
parameter's type, unit, default, allowed range and meaning live in exactly one
place. `case.py` only resolves the few defaults that depend on other values
(marked `Derived`).

A key that reaches the core (every [scheme] key, particles.l0,
physics.gravity, most [time] keys) is declared by the core instead:
`Params::KEYS` in crates/demps-core/src/params.rs gives its type, choices
and default, and the presets `Scheme::paper`/`Scheme::modern` the values of
the [scheme] keys. They arrive here through the generated `core_keys` module
(`python -m demps.reference`); `_core_param` below adds what only the front
knows (unit, range, doc, equation) and takes the rest from there.

Sections are named like their TOML headers. Two are not plain tables:

* ``materials.<name>``: one table per material, any name (``[materials.water]``);
* ``geometry.block``, ``geometry.lump``, ``geometry.shape``, ``probes``: arrays
  of tables (``[[geometry.block]]``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import core_keys
from . import frameworks as _frameworks

__all__ = [
    "REQUIRED",
    "Derived",
    "Range",
    "Param",
    "Section",
    "SCHEMES",
    "CORE_KEYS",
    "SECTIONS",
    "PARAMS",
    "OUTPUT_FIELDS",
    "params_in",
    "lookup",
]


class _Required:
    """Sentinel: the key has no default and must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()


@dataclass(frozen=True)
class Derived:
    """A default computed from other values; `doc` says how (for the docs)."""

    doc: str

    def __str__(self) -> str:
        return self.doc


@dataclass(frozen=True)
class Range:
    """Numeric bounds; `None` means unbounded. `*_open` excludes the bound."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, x: float) -> bool:
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        if self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)):
            return False
        return True

    def __str__(self) -> str:
        if self.lo is not None and self.hi is not None:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open else "]"
            return f"in {left}{_num(self.lo)}, {_num(self.hi)}{right}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {_num(self.lo)}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {_num(self.hi)}"
        return "any value"


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


POSITIVE = Range(lo=0.0, lo_open=True)
NON_NEGATIVE = Range(lo=0.0)
UNIT_INTERVAL = Range(lo=0.0, hi=1.0)


@dataclass(frozen=True)
class Param:
    """One case-file key.

    type is one of: "float", "int", "bool", "str", "vector" (list of `dim`
    floats), "list[str]", "list[vector]" (a list of vectors), "spin" (an
    angular velocity: a number in 2D, a vector in 3D). `range` bounds numbers (each component of a
    vector); `choices` lists the allowed values of a str/int (or of each item
    of a list[str]). `equation` cites what the value enters (docs/physics.md).
    """

    section: str
    name: str
    type: str
    unit: str | None
    default: Any
    range: Range | None = None
    choices: tuple | None = None
    doc: str = ""
    equation: str | None = None
    #: a str-valued alternative accepted besides the numeric type (e.g. "auto")
    keyword: str | None = None

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}"

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def describe_default(self) -> str:
        if self.default is REQUIRED:
            return "required"
        if isinstance(self.default, Derived):
            return str(self.default)
        return repr(self.default)


@dataclass(frozen=True)
class Section:
    """A case-file section. kind: "table", "named_tables" or "array_of_tables"."""

    name: str
    kind: str
    required: bool
    doc: str


# --- the core's keys ----------------------------------------------------------
#: The core's keys (core_keys.KEYS) by case-file key, e.g. "scheme.re_laplacian".
CORE_KEYS: dict[str, dict[str, Any]] = {k["case_key"]: k for k in core_keys.KEYS
                                         if k["case_key"] is not None}

# A scheme name supplies the defaults of the [scheme] keys; keys given
# explicitly in [scheme] override the preset. The core's presets give the
# "preset" keys, its table the others (the solver settings); in table order.
SCHEMES: dict[str, dict[str, Any]] = {
    name: {k["case_key"].partition(".")[2]:
           preset[k["key"]] if k["default_from"] == "preset" else k["default"]
           for k in core_keys.KEYS
           if k["case_key"] is not None and k["case_key"].startswith("scheme.")
           and k["case_key"] != "scheme.name"}
    for name, preset in core_keys.PRESETS.items()
}


def _from_scheme(name: str) -> Derived:
    presets = ", ".join(f"{s}: {v[name]!r}" for s, v in SCHEMES.items())
    return Derived(f"from the [scheme] preset ({presets})")


def _core_param(section: str, name: str, unit: str | None, derived: Derived | None = None,
                **front: Any) -> Param:
    """A case key that reaches the core: type, choices and default come from
    the core's table (a [scheme] key's default from the preset); `derived`
    is how the front computes a value the core requires, `front` the rest
    (range, doc, equation)."""
    k = CORE_KEYS[f"{section}.{name}"]
    if section == "scheme" and name != "name":
        default: Any = _from_scheme(name)
    elif k["default_from"] == "required":
        default = REQUIRED if derived is None else derived
    else:
        default = k["default"]
    return Param(section, name, k["type"], unit, default, choices=k["choices"], **front)


SECTIONS: dict[str, Section] = {
    s.name: s
    for s in [
        Section("case", "table", True, "What the case is."),
        Section("scheme", "table", False,
                "Numerical method: a preset name plus optional overrides."),
        Section("particles", "table", True, "Particle lattice."),
        Section("physics", "table", False, "Body forces."),
        Section("time", "table", True, "Time integration."),
        Section("output", "table", False, "What is written and how often."),
        Section("checkpoint", "table", False,
                "Checkpoints (HDF5, in <output directory>/checkpoints): the complete state, "
                "from which `demps resume RUN` continues bit for bit. By default one at every "
                "output time; one is also written at the end of a run, on Ctrl-C and on a "
                "failure."),
        Section("materials.<name>", "named_tables", True,
                "Material properties, one table per material name."),
        Section("geometry.tank", "table", True,
                "Rectangular tank: walls and dummy particles around an interior box."),
        Section("geometry.block", "array_of_tables", False,
                "Boxes filled with particles of one material (repeat [[geometry.block]])."),
        Section("geometry.lump", "array_of_tables", False,
                "Close-packed lumps of one material: a 2D hexagon in hexagonal packing, as "
                "the paper's mud lump, or a 3D ball in face-centred cubic packing "
                "(repeat [[geometry.lump]])."),
        Section("geometry.shape", "array_of_tables", False,
                "Shapes filled with particles of one material, or with wall particles: box, "
                "disk (2D), sphere (3D), cylinder (3D), polygon (2D), a closed triangle mesh "
                "(STL or OBJ, 3D), or the tank interior, each placed by a rotation and a "
                "translation and cut at a level if asked. The case's lattice (the tank's) is "
                "laid over the shape and kept where a site lies inside; sizes need not be "
                "whole numbers of l0. Precedence: a shape wins over every block, lump and "
                "shape before it in the file: their particles inside it, or within its gap, "
                "are removed (water up to a level around a body: the water's shape first, "
                "then the body's). `demps run` and `demps info` state each shape's particle "
                "volume against its exact one (repeat [[geometry.shape]])."),
        Section("probes", "array_of_tables", False,
                "Sensors read after every step into probes.csv (a time column, then one "
                "column per probe, named by the probe): pressure sensors and wave gauges "
                "(repeat [[probes]]; docs/physics.md §17). A reading of nan means dry: no "
                "fluid or solid-phase particle within the probe's reach."),
        Section("dem", "table", False,
                "DEM integration (frameworks dem and dem-mps): sub-steps, contact search, "
                "bonds."),
    ]
}

#: Values of `case.framework` (declared in demps.frameworks).
FRAMEWORKS = _frameworks.NAMES
#: The frameworks in which solid-phase particles move with the MPS step.
SOLID_FRAMEWORKS = _frameworks.SOLID
#: Values of a material's `phase`.
PHASES = ("liquid", "solid")
#: The laws of materials.<name>.rheology.
RHEOLOGIES = ("newtonian", "bingham", "power_law")
#: Kinematic viscosity of a solid-phase material that sets none [m^2/s]:
#: that of water. The paper gives no solid viscosity; at its l0 = 1 cm and
#: impact speed 1.4 m/s the particle Reynolds number u l0/nu is 1.4e4 with
#: this value, so the viscous term hardly acts and the two-fluid lump is
#: held together by its density and the pressure alone (docs/physics.md).
SOLID_VISCOSITY = 1.0e-6
#: Default lattice spacing of a lump, in units of l0: the close packing
#: whose cell holds l0^dim, so each particle keeps the volume (and mass
#: rho l0^dim) of an MPS particle and the lump's number density matches n0
#: (hexagonal: (2/sqrt 3)^(1/2) = 1.0746; fcc: 2^(1/6) = 1.1225).
LUMP_SPACING = {2: (2.0 / 3.0 ** 0.5) ** 0.5, 3: 2.0 ** (1.0 / 6.0)}

#: Values of a [[geometry.shape]] `type`.
SHAPE_TYPES = ("box", "disk", "sphere", "cylinder", "polygon", "mesh", "tank", "plane")

#: Values of a probe's `kind` and of a pressure probe's `reading`.
PROBE_KINDS = ("pressure", "gauge")
PROBE_READINGS = ("average", "nearest")

#: Fields that `[output] fields` may list (arrays written to each .vtu frame).
OUTPUT_FIELDS = (
    "velocity", "pressure", "number_density", "kind", "free_surface", "id",
    "density", "material",
)

def _motion_params(section: str) -> list[Param]:
    """The keys of a prescribed motion, one declaration for the two things
    that move by one (docs/physics.md §16.7): a block, a rigid body of a
    solid material, and a plane of surface walls (§18.10), which only
    translates."""
    plane = section == "geometry.shape"
    what = ("a plane shape with walls = \"surface\": the wall moves as told (a piston "
            "wavemaker's paddle without particles); it translates only: no flap" if plane else
            "the block, a rigid body of a solid material (framework rigid): it moves as told "
            "instead of with the water")
    return [
        Param(section, "motion", "str", None, "none",
              choices=("none", "piston", "sine", "series") if plane else
              ("none", "piston", "flap", "sine", "series"),
              doc=f"A prescribed motion of {what}. piston: a wavemaker along the first axis "
                  "whose stroke linear wavemaker theory sets from wave_height, wave_period and "
                  "the water depth" + ("" if plane else "; flap: a paddle turning about `hinge` "
                                        "on the floor, its angle set by the same theory")
                  + "; sine: amplitude sin(2 pi t / period); series: displacements read from "
                  "motion_file. Piston" + ("" if plane else ", flap") + " and sine start over "
                  "`ramp` seconds" + ("." if plane else "; only the flap turns."),
              equation="docs/physics.md §18.10" if plane else "docs/physics.md §16.7"),
        Param(section, "wave_height", "float", "m", Derived("required for motion = piston"),
              range=POSITIVE, doc="motion = piston" + ("" if plane else " or flap")
              + ": the height H of the regular waves to make."),
        Param(section, "wave_period", "float", "s", Derived("required for motion = piston"),
              range=POSITIVE, doc="motion = piston" + ("" if plane else " or flap")
              + ": their period T (also the paddle's)."),
        *([] if plane else [Param(
            section, "hinge", "vector", "m", Derived("the bottom of the block's face towards +x"),
            doc="motion = flap: the point the flap turns about, on the tank floor (the "
                "theory's flap is hinged at the bottom); in 3D the flap turns about the axis "
                "through it along y.")]),
        Param(section, "amplitude", "vector", "m", Derived("required for motion = sine"),
              doc="motion = sine: the displacement amplitude, one component per axis."),
        Param(section, "period", "float", "s", Derived("required for motion = sine"),
              range=POSITIVE, doc="motion = sine: its period."),
        Param(section, "ramp", "float", "s", Derived("two periods"), range=NON_NEGATIVE,
              doc="motion = piston" + ("" if plane else ", flap") + " or sine: the motion "
                  "grows from rest over this time, by (1 - cos(pi t / ramp))/2."),
        Param(section, "motion_file", "str", None, Derived("required for motion = series"),
              doc="motion = series: a CSV file (relative to the case file) with a header and "
                  "columns time, then one displacement per axis [s, m]; linear in between, held "
                  "after the last row."),
    ]


PARAMS: list[Param] = [
    # [case]
    Param("case", "name", "str", None, Derived("the case file name without .toml"),
          doc="Short name; used for the default output directory."),
    Param("case", "dim", "int", None, REQUIRED, choices=(2, 3),
          doc="Number of space dimensions. 2D runs are per unit depth (1 m)."),
    Param("case", "description", "str", None, "",
          doc="Free text: what the case shows."),
    Param("case", "framework", "str", None, "fluid", choices=FRAMEWORKS,
          doc="What the particles are. fluid: MPS only. Solid frameworks of Gotoh et al. "
              "(2003), on the same particles (materials with phase = \"solid\"): two-fluid "
              "(the solid is a heavier fluid), dem-mps (two-fluid plus DEM contacts and "
              "cohesive bonds between the solid particles), rigid (each solid block or lump "
              "is a rigid body, Koshizuka et al. 1998), mixture (two-fluid in which each "
              "material's rheology sets its viscosity: the solid as a Bingham or power-law "
              "fluid, the paper's eqs 17-20). dem: dry DEM grains, no fluid (every "
              "block holds grains; the tank's wall particles are fixed disks)."),
    # [scheme]
    _core_param("scheme", "name", None,
          doc="Preset that supplies the defaults of the other [scheme] keys."),
    _core_param("scheme", "re_number_density", "l0", range=Range(lo=1.0, lo_open=True),
          doc="Influence radius of the number density and the gradient, in units of l0.",
          equation="w(r) = re/r - 1 (paper eq. 13)"),
    _core_param("scheme", "re_laplacian", "l0", range=Range(lo=1.0, lo_open=True),
          doc="Influence radius of the Laplacian (viscosity, PPE), in units of l0.",
          equation="<lap phi>_i = 2d/(lambda n0) sum (phi_j - phi_i) w_ij"),
    _core_param("scheme", "surface_beta", None,
          range=Range(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
          doc="A particle with n* < beta n0 is on the free surface (p = 0).",
          equation="n*_i < beta n0"),
    _core_param("scheme", "collision_distance", "l0", range=Range(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
          doc="Particles closer than this (units of l0) get a collision correction."),
    _core_param("scheme", "collision_restitution", None, range=UNIT_INTERVAL,
          doc="Restitution coefficient of the particle collision correction."),
    _core_param("scheme", "preconditioner", None,
          doc="Preconditioner of the conjugate-gradient pressure solve: ic0 (incomplete "
              "Cholesky), jacobi (diagonal), amg (smoothed-aggregation multigrid, one "
              "V-cycle: the fewest iterations on large cases), or auto: amg from 4 000 "
              "pressure unknowns in 2D and 10 000 in 3D, ic0 below (docs/performance.md)."),
    _core_param("scheme", "ppe_tolerance", None,
          range=Range(lo=0.0, hi=1.0, lo_open=True, hi_open=True),
          doc="Relative residual at which the pressure Poisson solve stops."),
    _core_param("scheme", "ppe_max_iterations", None, range=Range(lo=1),
          doc="Iteration cap of the pressure Poisson solve."),
    _core_param("scheme", "amg_rebuild_interval", "steps", range=Range(lo=1),
          doc="Steps an AMG hierarchy serves before it is rebuilt; sooner when a solve needs "
              "1.5 x + 2 the iterations of the hierarchy's first. Between rebuilds only the "
              "finest level takes the new matrix (1: rebuild every step; docs/performance.md)."),
    _core_param("scheme", "compressibility", "1/Pa", range=NON_NEGATIVE,
          doc="Artificial compressibility alpha added to the PPE diagonal (0: incompressible).",
          equation="sum_j (a/rho_ij) w_ij (p_i - p_j) + alpha p_i/t^2 = source, t = max(source_time_scale, dt)"),
    _core_param("scheme", "source_relaxation", None, range=Range(lo=0.0, hi=1.0, lo_open=True),
          doc="Relaxation gamma of the PPE source term; 1 is the plain method.",
          equation="source = gamma (n* - n0)/(n0 t^2), t = max(source_time_scale, dt)"),
    _core_param("scheme", "source_time_scale", "s", range=NON_NEGATIVE,
          doc="Time scale tau of the density-error term of the PPE source and of the "
              "compressibility, never shorter than the step (t = max(tau, dt)): a fixed tau "
              "makes the pressure a density error asks for independent of the time step "
              "(0: t = dt, the paper's form, which grows as 1/dt^2; docs/physics.md).",
          equation="gamma (n* - n0)/(n0 t^2), alpha p/t^2, t = max(tau, dt)"),
    _core_param("scheme", "clamp_negative_pressure", None,
          doc="Set negative pressures from the PPE to zero before the gradient."),
    _core_param("scheme", "source", None,
          doc="PPE source: number-density deviation (Koshizuka & Oka 1996) or the mixed "
              "HS divergence + density-error term (Khayyer & Gotoh 2009; Tanaka & Masunaga 2010), "
              "or HS + the error-compensating source ECS (Khayyer & Gotoh 2011).",
          equation="mixed: (1/(n0 dt)) Dn*/Dt + gamma (n* - n0)/(n0 t^2); "
                   "ecs: (1 + |eps|) (1/(n0 dt)) Dn*/Dt + |dt Dn*/Dt/n0| eps/dt^2, eps = (n* - n0)/n0"),
    _core_param("scheme", "gradient", None,
          doc="Pressure gradient: minimum-pressure form (Koshizuka & Oka 1996) or the "
              "momentum-conserving CMPS form (Khayyer & Gotoh 2008).",
          equation="cmps: (d/n0) sum ((p_i + p_j) - (p^_i + p^_j)) r_ij w_ij / r_ij^2"),
    _core_param("scheme", "gradient_correction", None,
          doc="Multiply the pressure gradient by the correction matrix C_i, exact for linear "
              "fields on disordered particles (Khayyer & Gotoh 2011).",
          equation="C_i = [(1/n0) sum w_ij r_ij r_ij^T / r_ij^2]^-1"),
    _core_param("scheme", "laplacian", None,
          doc="PPE Laplacian: standard (Koshizuka & Oka 1996) or higher order HL "
              "(Khayyer & Gotoh 2010; 2D only).",
          equation="HL: (1/n0) sum (p_j - p_i) re / r_ij^3"),
    _core_param("scheme", "surface", None,
          doc="Free-surface test: n* < beta n0, or that and an asymmetric neighbourhood "
              "(Khayyer, Gotoh & Shao 2009)."),
    _core_param("scheme", "surface_condition", None,
          doc="Where p = 0 holds: at the surface particles (Koshizuka & Oka 1996), or half a "
              "spacing beyond them, through ghost neighbours that extrapolate the pressure "
              "linearly (ghost fluid method, Gibou et al. 2002).",
          equation="ghost: sum_j (c_ij/rho_ij)(p_s - p_j) + kappa (C0 - sum_j c_sj) p_s/rho_s = 0"),
    _core_param("scheme", "surface_asymmetry", "l0", range=Range(lo=0.0, hi=1.0),
          doc="Centroid offset of the neighbours beyond which a thinned particle is on the surface."),
    _core_param("scheme", "shifting", None, range=Range(lo=0.0, hi=1.0),
          doc="Particle shifting coefficient A (0: off); each step moves fluid particles by "
              "-A l0^2 grad(n/n0), tangentially only next to the free surface (Lind et al. 2012).",
          equation="dr_i = -A l0^2 (d/n0) sum r_ij w_ij / r_ij^2"),
    _core_param("scheme", "pair_density", None,
          doc="Symmetric pair density rho_ij of the PPE between two phases: (rho_i + rho_j)/2 "
              "or 2 rho_i rho_j/(rho_i + rho_j).",
          equation="sum_j (c_ij / rho_ij)(p_i - p_j) = source_i"),
    _core_param("scheme", "viscosity_solve", None,
          doc="How the viscous term is stepped: explicit (forward Euler, stable for "
              "dt <= 0.2 l0^2/nu), implicit (backward Euler, a symmetric system solved by "
              "PCG with IC(0) or AMG) or auto (implicit in a step whose dt exceeds "
              "0.2 l0^2/nu_max, e.g. a Bingham material's apparent viscosity).",
          equation="docs/physics.md section 20.5"),
    _core_param("scheme", "viscous_term", None,
          doc="Viscous pair term: laplacian (paper eq. 10, the pair force along u_j - u_i; "
              "not central, so the fluid's own pairs take up a torque mu * vorticity) or central "
              "(the pair force along r_ij, K = 2d(d+2): conserves angular momentum, no force in "
              "a rigid rotation; not with surface walls, dem.rotation_coupling or "
              "turbulence = \"sps\").",
          equation="central: a_i = (2d(d+2)/(lambda n0)) (1/rho_i) sum mu_ij ((u_j - u_i).e_ij) "
                   "e_ij w_ij, e_ij = r_ij/|r_ij| (docs/physics.md section 5.1)"),
    _core_param("scheme", "turbulence", None,
          doc="Sub-particle-scale turbulence model: none, or sps (a Smagorinsky eddy viscosity "
              "over the particle spacing, Gotoh, Shibahara & Sakai 2001, added to the viscosity "
              "of every moving particle in every framework; wall particles carry none).",
          equation="nu_t = (C_s Delta)^2 sqrt(2 e_ij e_ij) (docs/physics.md section 21)"),
    _core_param("scheme", "sps_smagorinsky", None, range=NON_NEGATIVE,
          doc="Smagorinsky constant C_s of the SPS eddy viscosity (scheme.turbulence = \"sps\").",
          equation="nu_t = (C_s Delta)^2 sqrt(2 e_ij e_ij)"),
    _core_param("scheme", "sps_filter_width", "l0", range=POSITIVE,
          doc="Filter width Delta of the SPS eddy viscosity (scheme.turbulence = \"sps\").",
          equation="nu_t = (C_s Delta)^2 sqrt(2 e_ij e_ij)"),
    _core_param("scheme", "reorder_interval", None, range=Range(lo=0),
          doc="Steps between two reorderings of the particle storage along a space-filling "
              "(Morton) curve, so that neighbours are near in memory; 0: never. Results "
              "change only by round-off. Off by default: the lattice order a case starts in "
              "measured faster (docs/performance.md)."),
    _core_param("scheme", "transpose_limit", None,
          doc="framework = \"mixture\": the explicit transpose term (grad u)^T . grad mu of "
              "the stress divergence takes mu no larger than its explicit limit "
              "0.2 rho l0^2/dt, so a stiff Bingham plug (tau_y >= 1e4 Pa in the mud drop) is "
              "not thrown apart at impact. Off by default: the mixture's results as measured "
              "before it (docs/physics.md section 20.5).",
          equation="mu_T = min(mu_app, 0.2 rho l0^2 / dt)"),
    _core_param("scheme", "viscous_correction", None,
          doc="framework = \"mixture\": the pressure correction's velocity -dt grad p/rho "
              "passes through the implicit viscous operator before it moves the particles, "
              "so a Bingham plug resists the pressure's particle-scale noise as it resists "
              "any other force; without it a deposit at rest creeps by dt grad p'/rho "
              "(the Bingham slump, docs/physics.md section 20.6). Off by default: the "
              "mixture's results as measured before it.",
          equation="(rho/dt) du' - div(mu grad du') = (rho/dt) du, du = -dt grad p/rho"),
    _core_param("scheme", "wall_fluid_viscosity", None,
          doc="framework = \"mixture\": a pair of a moving particle with a wall particle takes "
              "the series (harmonic) mean of the particle's apparent viscosity and that of the "
              "fluid at the wall (the least among the wall particle's moving neighbours), "
              "never more than the particle's own; without it the pair takes the particle's "
              "own, so that a plug row above a sheared floor row is held by the wall with the "
              "plug's viscosity and a thin Bingham layer stops at about 1.6 tau_y "
              "(docs/physics.md section 20.7). Off by default: the mixture's results as "
              "measured before it.",
          equation="mu_iw = min(mu_i, 2 mu_i mu_w/(mu_i + mu_w)), mu_w = min_k mu_k"),
    _core_param("scheme", "neighbour_skin", "l0", range=NON_NEGATIVE,
          doc="Extra radius of the neighbour list, so one list built at r^n also serves r*."),
    # [particles]
    _core_param("particles", "l0", "m", range=POSITIVE,
          doc="Initial particle spacing (lattice constant). Mass m = rho l0^dim."),
    # [physics]
    _core_param("physics", "gravity", "m/s^2",
                derived=Derived("[0, -9.81] in 2D, [0, 0, -9.81] in 3D (along the last axis)"),
          doc="Gravitational acceleration. The last axis is vertical."),
    # [time]
    Param("time", "end", "float", "s", REQUIRED, range=POSITIVE,
          doc="Simulated time at which the run stops."),
    _core_param("time", "dt", "s", range=POSITIVE,
          doc="Time step (the initial one if adaptive). Checked against the Courant "
              "limit dt <= courant_max l0 / sqrt(2 |g| H), H the fluid height, when "
              "adaptive = false.",
          equation="C = dt u_max / l0"),
    _core_param("time", "adaptive", None,
          doc="Let the core choose dt from the Courant number, within [dt_min, dt_max]."),
    _core_param("time", "courant_max", None, range=Range(lo=0.0, hi=1.0, lo_open=True),
          doc="Largest allowed Courant number dt u / l0."),
    _core_param("time", "dt_min", "s", derived=Derived("dt / 1000"), range=POSITIVE,
          doc="Smallest time step when adaptive."),
    _core_param("time", "dt_max", "s",
                derived=Derived("output.interval when adaptive (at least dt), else dt"),
                range=POSITIVE,
          doc="Largest time step when adaptive. By default no cap below the output interval "
              "(the steps end on the output times anyway): the limits the core applies each "
              "step decide, the Courant number (courant_max), the explicit viscosity "
              "0.2 l0^2/nu and, with explicit DEM sub-steps, their stability limit times "
              "dem.substeps."),
    # [output]
    Param("output", "interval", "float", "s", Derived("time.end / 50"), range=POSITIVE,
          doc="Simulated time between frames (a frame is also written at t = 0 and at the end). "
              "At least time.dt (time.dt_max when adaptive): the steps end on the output times, "
              "so a shorter interval would shorten every step; such a case is refused."),
    Param("output", "fields", "list[str]", None, list(OUTPUT_FIELDS[:6]),
          choices=OUTPUT_FIELDS,
          doc="Point arrays written to each .vtu frame (the positions always are; fewer "
              "fields, smaller frames)."),
    Param("output", "compress", "bool", None, True,
          doc="Compress the frames' arrays with zlib (VTK's vtkZLibDataCompressor, which "
              "ParaView and VTK's XML readers read); false: raw binary."),
    Param("output", "walls", "str", None, "once", choices=("once", "every_frame"),
          doc="once: the wall and dummy particles, which do not move, are written with the "
              "first frame to frames/static.vtu only, which particles.pvd lists "
              "beside every frame (their fields as at that time: follow wall pressures with "
              "[[probes]]); every_frame: in every frame, as the other particles."),
    Param("output", "directory", "str", None, Derived("runs/<case name>, relative to the "
                                                     "working directory"),
          doc="Where frames, diagnostics.csv and run.json go."),
    # [checkpoint]
    Param("checkpoint", "every_steps", "int", None, 0, range=Range(lo=0),
          doc="Steps between two checkpoints; 0: none by step count."),
    Param("checkpoint", "every_wall_seconds", "float", "s", 600.0, range=NON_NEGATIVE,
          doc="Wall-clock time between two checkpoints; 0: none by wall time."),
    Param("checkpoint", "at_outputs", "bool", None, True,
          doc="Write a checkpoint at every output time (after its frame and rows), so a "
              "run killed at any instant resumes from its last output time; false: only "
              "as every_steps and every_wall_seconds ask (and at the end, on Ctrl-C)."),
    Param("checkpoint", "keep", "int", None, 2, range=Range(lo=1),
          doc="How many of the newest periodic checkpoints are kept (older ones are "
              "deleted once a newer one is complete)."),
    # [materials.<name>]
    Param("materials.<name>", "density", "float", "kg/m^3", REQUIRED, range=POSITIVE,
          doc="Mass density rho."),
    Param("materials.<name>", "viscosity", "float", "m^2/s",
          Derived("required for a liquid; a solid's defaults to 1.0e-6 (water's); unused by "
                  "dry DEM grains"), range=NON_NEGATIVE,
          doc="Kinematic viscosity nu (water at 20 C: 1.0e-6). Pairs of particles use the "
              "harmonic mean of rho nu.", equation="paper eqs (14)-(16)"),
    Param("materials.<name>", "phase", "str", None, "liquid", choices=PHASES,
          doc="liquid, or solid: in the solid frameworks (two-fluid, dem-mps, rigid, mixture) the "
              "material's particles are the solid phase."),
    # Rheology of a material (framework = "mixture"; docs/physics.md section 20).
    Param("materials.<name>", "rheology", "str", None, "newtonian", choices=RHEOLOGIES,
          doc="newtonian (the viscosity above), bingham (yield_stress, plastic_viscosity, "
              "regularisation) or power_law (consistency, flow_index, min_shear_rate). A "
              "non-Newtonian law acts in case.framework = \"mixture\" only; the other solid "
              "frameworks model a solid material their own way and do not read it.",
          equation="Gotoh et al. 2003 eqs (17)-(20)"),
    Param("materials.<name>", "yield_stress", "float", "Pa",
          Derived("required for rheology = bingham"), range=NON_NEGATIVE,
          doc="Bingham yield stress tau_y.", equation="eq. (18)"),
    Param("materials.<name>", "plastic_viscosity", "float", "Pa s",
          Derived("required for rheology = bingham"), range=POSITIVE,
          doc="Bingham plastic (dynamic) viscosity eta_B.", equation="eq. (18)"),
    Param("materials.<name>", "regularisation", "float", "s", 100.0, range=POSITIVE,
          doc="Papanastasiou exponent m: mu_app = eta_B + tau_y (1 - exp(-m gamma))/gamma, "
              "finite (eta_B + tau_y m) where the material does not shear; the ideal Bingham "
              "law once m gamma >> 1.", equation="Papanastasiou (1987)"),
    Param("materials.<name>", "consistency", "float", "Pa s^n",
          Derived("required for rheology = power_law"), range=POSITIVE,
          doc="Power-law consistency K (mu_NN).", equation="eq. (17)"),
    Param("materials.<name>", "flow_index", "float", None,
          Derived("required for rheology = power_law"), range=POSITIVE,
          doc="Power-law index n: mu_app = K gamma^(n-1); n > 1 dilatant, n < 1 "
              "shear-thinning.", equation="eq. (17)"),
    Param("materials.<name>", "min_shear_rate", "float", "1/s", 1.0e-3, range=POSITIVE,
          doc="Power law: the shear rate below which mu_app stays K gamma_min^(n-1) (finite "
              "for n < 1, non-zero for n > 1).", equation="docs/physics.md section 20.2"),
    # DEM contact constants of a solid material (defaults: the paper's mud).
    Param("materials.<name>", "normal_stiffness", "float", "N/m", 1.0e6, range=POSITIVE,
          doc="Normal spring k_n (paper's mud: 1e6; per metre of depth in 2D).",
          equation="Gotoh et al. 2003 eq. (23)"),
    Param("materials.<name>", "shear_stiffness", "float", "N/m", 1.0e5, range=NON_NEGATIVE,
          doc="Tangential spring k_s (paper's mud: 1e5).", equation="eq. (23)"),
    Param("materials.<name>", "normal_damping", "float", "N s/m", 1.0e5, range=NON_NEGATIVE,
          doc="Normal dashpot eta_n (paper's mud: 1e5).", equation="eq. (23)"),
    Param("materials.<name>", "shear_damping", "float", "N s/m", 1.0e4, range=NON_NEGATIVE,
          doc="Tangential dashpot eta_s (paper's mud: 1e4).", equation="eq. (23)"),
    Param("materials.<name>", "friction", "float", None, 0.5, range=NON_NEGATIVE,
          doc="Coulomb coefficient mu of non-cohesive contacts, |f_s| <= mu f_n (the paper "
              "gives none)."),
    Param("materials.<name>", "cohesion", "bool", None, True,
          doc="Contacts carry tension until eq. (24) breaks them (the paper's mud)."),
    Param("materials.<name>", "break_strain", "float", None, 0.1, range=NON_NEGATIVE,
          doc="A bond breaks when the accumulated normal separation exceeds this fraction "
              "of the mean diameter.", equation="eq. (24)"),
    Param("materials.<name>", "no_tension", "bool", None, True,
          doc="A non-cohesive contact never pulls: f_n = max(e_n + d_n, 0)."),
    # [geometry.tank]
    Param("geometry.tank", "min", "vector", "m", REQUIRED,
          doc="Lower corner of the tank interior (the fluid domain)."),
    Param("geometry.tank", "max", "vector", "m", REQUIRED,
          doc="Upper corner of the tank interior. Each extent must be a whole number of l0."),
    Param("geometry.tank", "wall_layers", "int", None, 1, range=Range(lo=1),
          doc="Layers of wall particles (take part in the pressure solve)."),
    Param("geometry.tank", "dummy_layers", "int", None,
          Derived("auto: ceil(max(re_number_density, re_laplacian)) - wall_layers, "
                  "at least 0, so the wall is as thick as the largest influence radius"),
          range=Range(lo=0), keyword="auto",
          doc="Layers of dummy particles outside the wall (only counted in n)."),
    Param("geometry.tank", "open_top", "bool", None, True,
          doc="No lid. The side walls reach up to tank max along the last axis."),
    Param("geometry.tank", "walls", "str", None, "particles", choices=("particles", "surface"),
          doc="How the tank walls are modelled: \"particles\", layers of wall and dummy "
              "particles (wall_layers, dummy_layers); \"surface\", the tank's faces as planes "
              "whose contributions to every sum are tabulated functions of the distance "
              "(wall weight functions, no boundary particles; wall_layers and dummy_layers "
              "are then unused). Not with the DEM frameworks.",
          equation="docs/physics.md §18"),
    # [[geometry.block]]
    Param("geometry.block", "material", "str", None, REQUIRED,
          doc="Name of a [materials.<name>] table."),
    Param("geometry.block", "min", "vector", "m", REQUIRED,
          doc="Lower corner of the box. Particles sit at min + (i + 1/2) l0."),
    Param("geometry.block", "max", "vector", "m", REQUIRED,
          doc="Upper corner of the box; each extent a whole number of l0. Blocks may touch "
              "but not overlap each other or a lump (a solid in water: water blocks around "
              "it)."),
    Param("geometry.block", "velocity", "vector", "m/s", Derived("zero"),
          doc="Initial velocity of the block's particles."),
    Param("geometry.block", "packing", "str", None, "square", choices=("square", "hexagonal"),
          doc="Lattice of the block: square (the MPS lattice) or hexagonal (2D grains: rows "
              "l0 sqrt(3)/2 apart, every other row shifted by l0/2)."),
    *_motion_params("geometry.block"),
    # [[geometry.lump]]
    Param("geometry.lump", "material", "str", None, REQUIRED,
          doc="Name of a [materials.<name>] table."),
    Param("geometry.lump", "center", "vector", "m", REQUIRED,
          doc="Centre of the lump (a lattice site). The lump's particles, disks (balls) of "
              "its spacing, must stay inside the tank and may touch but not reach into a "
              "block or another lump."),
    Param("geometry.lump", "side", "int", None, 4, range=Range(lo=2),
          doc="2D: particles along each side of the hexagon, 3 s (s - 1) + 1 in all (paper: "
              "4, 37 particles, 90 bonds). 3D: the ball holds the fcc sites within "
              "(s - 1/2) spacings of the centre (s = 4: 249 particles)."),
    Param("geometry.lump", "spacing", "float", "l0",
          Derived("(2/sqrt 3)^(1/2) = 1.0746 in 2D, 2^(1/6) = 1.1225 in 3D: the close packing "
                  "whose cell holds l0^dim"), range=POSITIVE,
          doc="Distance between neighbouring particles of the lump, which is also the "
              "diameter of its DEM grains. The default keeps the particle volume l0^dim and "
              "the number density of the lump within 1 % of n0."),
    Param("geometry.lump", "velocity", "vector", "m/s", Derived("zero"),
          doc="Initial velocity of the lump."),
    # [[geometry.shape]]
    Param("geometry.shape", "type", "str", None, REQUIRED, choices=SHAPE_TYPES,
          doc="box (center, size), disk (2D: center, diameter), sphere (3D: center, "
              "diameter), cylinder (3D: center, diameter, length, axis), polygon (2D: "
              "vertices), mesh (3D: file, scale), tank (the tank interior, for a fill up to "
              "a level), plane (a wall only: the solid behind a plane through point with "
              "the unit normal into the fluid, a sloped bed)."),
    Param("geometry.shape", "material", "str", None,
          Derived("required unless wall = true"),
          doc="Name of a [materials.<name>] table: a liquid, or in the solid frameworks a "
              "solid (a rigid body, DEM grains), as for a block."),
    Param("geometry.shape", "wall", "bool", None, False,
          doc="Fill the shape with fixed wall particles instead (an obstacle, a sloped bed): "
              "sites within geometry.tank.wall_layers l0 of its surface are wall particles, "
              "those up to dummy_layers l0 deeper dummy particles, deeper sites are left "
              "empty. Sites outside the tank interior are dropped. No material."),
    Param("geometry.shape", "walls", "str", None, "particles", choices=("particles", "surface"),
          doc="A wall shape's model: \"particles\", wall and dummy particles as above; "
              "\"surface\", no particles: each particle within reach takes the tangent plane "
              "of the shape's nearest feature (signed distance and normal) and the tables of "
              "geometry.tank.walls = \"surface\", which it needs. Types plane, box, disk, "
              "polygon and mesh (a sphere or cylinder: as a mesh); no level.",
          equation="docs/physics.md §18.9"),
    *_motion_params("geometry.shape"),
    Param("geometry.shape", "body_density", "float", "kg/m^3", Derived("none: a fixed wall"),
          range=POSITIVE,
          doc="A surface wall shape (wall = true, walls = \"surface\"; not a plane) with a "
              "density is a free body: it moves and turns under the water's pressure "
              "integrated over its surface (force and torque), its weight and its contacts "
              "with the tank's static planes, the other wall shapes and the other free "
              "bodies, without particles and with a smooth surface; "
              "of uniform density, its inertia that of the solid its facets close. Its "
              "motion, force and torque are in bodies.csv.",
          equation="docs/physics.md §18.12"),
    Param("geometry.shape", "body_added_mass", "float", "displaced water masses", 10.0,
          range=NON_NEGATIVE,
          doc="A free surface body's artificial added mass m*, in masses of the water its "
              "volume holds: the partitioned step with a light body is stable while the "
              "body's true added mass m_a stays below 2 m* + m (near a wall it grows to many "
              "times the body's mass); it delays a start by dt g m*/m in velocity, and "
              "cancels in a steady motion.",
          equation="docs/physics.md §18.12: (m + m*)(V' - V)/dt = F + m g + m* A"),
    Param("geometry.shape", "body_release", "float", "s", 0.0, range=NON_NEGATIVE,
          doc="A free surface body is held at rest until this time: a run's pressure starts "
              "at zero and the PPE builds it over its first steps, overshooting for about "
              "0.1 s in a tank 0.24 m deep, and a body "
              "of surface walls, unlike one of particles, is not part of that PPE, so "
              "released at once it sinks until the water's pressure is there (0.3 s settles "
              "still water; count the body's time from its release)."),
    Param("geometry.shape", "body_clearance", "float", "l0", 1.0, range=NON_NEGATIVE,
          doc="The gap a free surface body's vertices keep from the tank's static planes, "
              "the other wall shapes and the other free bodies (whose vertices keep it from "
              "this one): there the velocity into the obstacle of every vertex that touches "
              "is taken out by impulses (inelastic contacts; friction: body_friction). One "
              "l0 holds one row of water particles, each l0/2 from both surfaces; a thinner "
              "gap cannot hold a particle, and one that enters it is squeezed to many times "
              "the hydrostatic pressure (0.5 l0: a block resting on a slope got 8 to 26 "
              "times its buoyancy from the water under it)."),
    Param("geometry.shape", "body_rotation", "bool", None, True,
          doc="A free surface body turns under the water's torque (about its centroid, "
              "with the artificial added inertia of body_added_inertia). false: it only translates, as "
              "if guided, and bodies.csv's torque is then zero (the guide's torque "
              "cancels the water's).",
          equation="docs/physics.md §18.12: (I + I*)(w' - w)/dt = T - w x I w + I* alpha"),
    Param("geometry.shape", "body_added_inertia", "float", "the body's own inertia", 1.0,
          range=NON_NEGATIVE,
          doc="A free surface body's artificial added inertia I* = k I, in its own inertia "
              "I: as body_added_mass for the turn, stable while the true added inertia "
              "stays below 2 I* + I. Keep it near the true added inertia: past it the "
              "update's lag damps an oscillation negatively (a floating box's roll with "
              "I* = 20 I kept its amplitude; with 2 I it decayed).",
          equation="docs/physics.md §18.12"),
    Param("geometry.shape", "body_friction", "float", None, 0.0, range=NON_NEGATIVE,
          doc="A free surface body's Coulomb friction coefficient mu in its contacts with the "
              "tank's static planes, the other wall shapes and the other free bodies (between "
              "two free bodies the geometric mean of theirs): a tangential impulse stops the "
              "slip of each touching vertex within |J_t| <= mu J_n. 0: frictionless, the "
              "bodies slide on the floor with only the water to stop them. A block rests on "
              "a slope of angle theta when tan(theta) <= mu.",
          equation="docs/physics.md §18.12"),
    Param("geometry.shape", "point", "vector", "m", Derived("required for plane"),
          doc="Plane: a point on it (also the pivot of its rotation)."),
    Param("geometry.shape", "normal", "vector", None, Derived("required for plane"),
          doc="Plane: its normal, pointing out of the solid into the fluid (any length but "
              "zero). A 1:5 beach rising along x: [-1, 5]."),
    Param("geometry.shape", "center", "vector", "m",
          Derived("required for box, disk, sphere, cylinder"),
          doc="Centre of the box, disk, sphere or cylinder (before the transform); also the "
              "pivot of its rotation."),
    Param("geometry.shape", "size", "vector", "m", Derived("required for box"),
          range=POSITIVE, doc="Box: its side lengths along the axes (before the rotation)."),
    Param("geometry.shape", "diameter", "float", "m",
          Derived("required for disk, sphere, cylinder"), range=POSITIVE,
          doc="Disk, sphere, cylinder: the diameter D (D = 20 l0 holds its area within 1 % "
              "of pi D^2/4; docs/validation.md)."),
    Param("geometry.shape", "length", "float", "m", Derived("required for cylinder"),
          range=POSITIVE, doc="Cylinder: its length along its axis."),
    Param("geometry.shape", "axis", "vector", None, Derived("[0, 0, 1]"),
          doc="Cylinder: the direction of its axis (any length but zero)."),
    Param("geometry.shape", "vertices", "list[vector]", "m", Derived("required for polygon"),
          doc="Polygon: its corners in order (either sense), at least 3; the edges may not "
              "cross."),
    Param("geometry.shape", "file", "str", None, Derived("required for mesh"),
          doc="Mesh: an STL or OBJ file of one closed (watertight) triangle surface, "
              "relative to the case file's folder. Needs the trimesh package: "
              "pip install 'demps[mesh]'."),
    Param("geometry.shape", "scale", "float", None, 1.0, range=POSITIVE,
          doc="Mesh: factor from the file's units to metres."),
    Param("geometry.shape", "rotation", "float", "deg", 0.0,
          doc="Rotation of the shape about its pivot, counter-clockwise in 2D, right-handed "
              "about rotation_axis in 3D. Pivot: the centre; a polygon's area centroid; a "
              "mesh's volume centroid."),
    Param("geometry.shape", "rotation_axis", "vector", None, Derived("[0, 0, 1]"),
          doc="3D: the axis of the rotation (any length but zero)."),
    Param("geometry.shape", "translate", "vector", "m", Derived("zero"),
          doc="Translation applied after the rotation."),
    Param("geometry.shape", "level", "float", "m", Derived("none: the whole shape"),
          doc="Keep only the part of the shape at or below this height (last axis): "
              "type = \"tank\" with a level is water up to that level."),
    Param("geometry.shape", "gap", "float", "l0", 0.0, range=NON_NEGATIVE,
          doc="Particles of earlier blocks, lumps and shapes closer than gap l0 to this "
              "shape's surface are removed too (0: only those inside it; the shapes then "
              "share the lattice and touch at l0)."),
    Param("geometry.shape", "velocity", "vector", "m/s", Derived("zero"),
          doc="Initial velocity v of the shape (of its centroid when it spins)."),
    Param("geometry.shape", "spin", "spin", "rad/s", Derived("zero"),
          doc="Initial angular velocity omega (2D: a number, counter-clockwise; 3D: a "
              "vector): each particle starts at v + omega x (r - c), c the centroid of the "
              "shape's particles (a rigid motion)."),
    Param("geometry.shape", "packing", "str", None, "square", choices=("square", "hexagonal"),
          doc="Lattice the shape is cut from: square (the MPS lattice) or hexagonal (2D, as "
              "a block's)."),
    # [[probes]]
    Param("probes", "name", "str", None, REQUIRED,
          doc="The probe's column in probes.csv: letters, digits, _ and -, unique, not "
              "\"time\"."),
    Param("probes", "kind", "str", None, REQUIRED, choices=PROBE_KINDS,
          doc="pressure: a pressure sensor at a point (on a wall or in the fluid); gauge: a "
              "wave gauge, the free-surface elevation above a horizontal position."),
    Param("probes", "position", "vector", "m", Derived("required for kind = \"pressure\""),
          doc="Pressure sensor: the point it reads, inside the tank interior or on its "
              "boundary (a wall sensor sits on the wall: e.g. x = tank max on the right wall)."),
    Param("probes", "size", "float", "m", Derived("l0"), range=POSITIVE,
          doc="Pressure sensor: the diameter of its face. It reads the particles within "
              "R = size/2 + re_number_density l0 of its point.",
          equation="docs/physics.md eq. (17.1)"),
    Param("probes", "reading", "str", None, "average", choices=PROBE_READINGS,
          doc="Pressure sensor: average (Shepard average of the particles within R, each "
              "carried to the point hydrostatically) or nearest (the nearest particle within "
              "R, carried the same way: what reading one particle by hand gives).",
          equation="docs/physics.md eqs (17.1), (17.2)"),
    Param("probes", "x", "float", "m", Derived("required for kind = \"gauge\""),
          doc="Wave gauge: its position along the first axis."),
    Param("probes", "y", "float", "m", Derived("required for kind = \"gauge\" in 3D"),
          doc="Wave gauge, 3D only: its position along the second axis."),
    Param("probes", "half_width", "float", "m", Derived("l0"), range=POSITIVE,
          doc="Wave gauge: it reads the highest fluid particle within this horizontal "
              "distance of its position, plus l0/2.",
          equation="docs/physics.md eq. (17.3)"),
    # [dem]
    Param("dem", "substeps", "int", None, 100, range=Range(lo=1),
          doc="DEM sub-steps per time step: delta t = time.dt / substeps (paper: 100). With the "
              "explicit integrator a delta t above the spring or dashpot limit of the grains' "
              "contact constants is refused when the run is set up, with the largest stable "
              "time.dt and the sub-steps needed; the implicit integrator has no such limit.",
          equation="delta t <= 2 sqrt(m/k_n) and delta t <= 2 m/(Z eta_n) (docs/physics.md §15)"),
    Param("dem", "integrator", "str", None, "explicit", choices=("explicit", "implicit"),
          doc="explicit: the paper's symplectic Euler, contact forces at the start of each "
              "sub-step, stable only below the spring and dashpot limits. implicit: a two-stage "
              "L-stable SDIRK scheme with the contact forces at the end of each stage, solved "
              "as one sparse system: stable for any stiffness and damping, so one sub-step per "
              "time step will do (set substeps = 1).",
          equation="docs/physics.md §15.1"),
    Param("dem", "skin", "float", "l0", 0.1, range=NON_NEGATIVE,
          doc="Extra search distance of the contact list, built once per time step; a grain "
              "that moves half of it forces a rebuild."),
    Param("dem", "bond_tolerance", "float", None, 1.0e-3, range=NON_NEGATIVE,
          doc="At start, cohesive grains closer than (1 + this) x their contact distance are "
              "bonded."),
    Param("dem", "max_overlap", "float", None, 0.5, range=POSITIVE,
          doc="The run stops when a contact overlaps by more than this fraction of the mean "
              "diameter of its grains (the contacts are too soft or the step too long)."),
    Param("dem", "wall_contacts", "bool", None, True,
          doc="Grains touch the tank's wall particles as fixed disks of diameter l0."),
    Param("dem", "rotation_coupling", "bool", None, False,
          doc="The grains' spin is felt by the water: the viscous pair of a grain and a fluid "
              "particle takes the grain's rigid velocity u + omega x r at the fluid particle, "
              "and the fluid's torque on the grain turns it (implicit in omega). Off: the "
              "paper's model, in which the water sees only the grains' translation.",
          equation="docs/physics.md §16.8"),
    Param("dem", "wall_material", "str", None,
          Derived("the first grain material, without cohesion"),
          doc="Material whose constants the wall contacts use."),
]

_BY_KEY: dict[tuple[str, str], Param] = {(p.section, p.name): p for p in PARAMS}


def params_in(section: str) -> list[Param]:
    """The parameters of one section, in declaration order."""
    return [p for p in PARAMS if p.section == section]


def lookup(section: str, name: str) -> Param | None:
    return _BY_KEY.get((section, name))


def _check_table() -> None:
    """Import-time sanity check of the table itself."""
    for p in PARAMS:
        assert p.section in SECTIONS, p
        assert p.type in ("float", "int", "bool", "str", "vector", "list[str]", "list[vector]",
                      "spin"), p
    for name, preset in SCHEMES.items():
        assert set(preset) == {p.name for p in params_in("scheme")} - {"name"}, name
    # Every key the core reads from a case is declared, with the core's type
    # and choices (`_core_param`), so that the two cannot disagree.
    for case_key, k in CORE_KEYS.items():
        p = _BY_KEY.get(tuple(case_key.split(".", 1)))
        assert p is not None, f"the core's key {case_key} is not declared in PARAMS"
        assert (p.type, p.choices) == (k["type"], k["choices"]), case_key
        if k["default_from"] == "fixed" and not isinstance(p.default, Derived):
            assert p.default == k["default"], case_key


_check_table()
