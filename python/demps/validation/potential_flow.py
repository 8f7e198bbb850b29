"""How fast can a 2D block rise, how fast does it roll? Potential-flow limits
for Wu's floating block and a floating box's roll.

A rectangular block of width w and height b rises from the floor of a
rectangular tank of width L with water of still depth H. In inviscid flow
started from rest the water's velocity is u = grad phi with

    lap phi = 0 in the water,
    d phi / dn = n_y on the block (unit upward speed),   d phi / dn = 0 on the
    tank walls and floor,

and at the still surface either

    phi = 0          (the impulsive, high-frequency limit: the surface is
                      free to move and gravity has no time to act), or
    d phi / dn = 0   (the rigid-lid, low-frequency limit: gravity holds the
                      surface flat).

The added mass per metre of depth is m_a = rho_w int |grad phi|^2 dA [kg/m];
it grows without bound as the gap under the block closes (the water must be
drawn into the gap) and, under a lid, as the block nears the lid. With the
kinetic energy (m + m_a(y)) ydot^2 / 2 and the net buoyancy F = (rho_w -
rho_b) w b g, Lagrange's equation gives the block's rise

    (m + m_a(y)) yddot + m_a'(y) ydot^2 / 2 = F,        (PF)

with no drag. Real 2D water lies between the two surface limits, and drag
only slows it. The experiment of Wu et al. (2014) rises faster than the
free-surface limit from any start on the floor (docs/validation.md "Rigid
blocks"), which no 2D model can do.

A floating block's roll about its centroid has the added inertia of the
same problem with d phi/dn = (e_z x r).n on its wetted faces, and its small
oscillations the period 2 pi sqrt((I + I_a)/(rho g A GM)) (`roll_period`).

phi is solved by finite volumes on a uniform grid of square cells (cell
centres, five-point stencil, the body's and the walls' fluxes exact, the
surface phi = 0 through a mirror cell), m_a from the discrete energy
phi^T A phi = phi^T f, which the linear system gives exactly. The block's
sides must be whole numbers of cells (checked).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# scipy is imported where it is used: this module is loaded with the
# validation suite by every `demps` command, and scipy would add a third of
# a second to each start (a sweep's workers and a user's `demps --help`).

G = 9.81
TOPS = ("free", "lid")


@dataclass(frozen=True)
class Tank:
    """A block of `width` x `height` [m] in water of still `depth` in a tank
    `length` wide, the block centred across the tank; densities [kg/m^3]."""
    length: float
    depth: float
    width: float
    height: float
    body_density: float
    water_density: float = 1000.0

    @property
    def mass(self) -> float:
        return self.body_density * self.width * self.height

    @property
    def net_buoyancy(self) -> float:
        return (self.water_density - self.body_density) * self.width * self.height * G


def _cells(x: float, cell: float, what: str) -> int:
    n = round(x / cell)
    if n < 1 or abs(n * cell - x) > 1e-9 * max(1.0, x / cell):
        raise ValueError(f"{what} = {x:g} m is not a whole number of cells of {cell:g} m")
    return n


def added_mass(tank: Tank, gap: float, *, top: str = "free", cell: float = 5e-4) -> float:
    """m_a [kg/m] of the block with its bottom `gap` above the floor and the
    still surface `top` ("free": phi = 0, "lid": d phi/dn = 0)."""
    nx, ny = _cells(tank.length, cell, "tank length"), _cells(tank.depth, cell, "water depth")
    i0 = _cells((tank.length - tank.width) / 2, cell, "wall-to-block distance")
    i1 = i0 + _cells(tank.width, cell, "block width")
    j0 = _cells(gap, cell, "gap under the block") if gap > 0 else 0
    j1 = j0 + _cells(tank.height, cell, "block height")
    if j0 < 1 or j1 > ny - 1:
        raise ValueError(f"gap = {gap:g} m: the block must have water under and over it")
    body = np.zeros((nx, ny), bool)
    body[i0:i1, j0:j1] = True
    return _kinetic_energy(body, cell, lambda x, y: (0.0 * x, 1.0 + 0.0 * y), top,
                           tank.water_density)


def roll_added_inertia(tank: Tank, *, top: str = "free", cell: float = 5e-4) -> float:
    """I_a [kg m^2/m] of the block floating at its draft (rho_b/rho_w) height,
    turning at unit rate about its centroid (its roll, uncoupled from
    sway), the still surface `top` as in `added_mass`: the potential has
    d phi/dn = (e_z x r).n on the wetted faces, r from the centroid."""
    nx, ny = _cells(tank.length, cell, "tank length"), _cells(tank.depth, cell, "water depth")
    draft = tank.body_density / tank.water_density * tank.height
    i0 = _cells((tank.length - tank.width) / 2, cell, "wall-to-block distance")
    i1 = i0 + _cells(tank.width, cell, "block width")
    j0 = ny - _cells(draft, cell, "draft")
    if not 0 < draft < tank.height or j0 < 1:
        raise ValueError(f"draft {draft:g} m: the block must float with water under it")
    body = np.zeros((nx, ny), bool)
    body[i0:i1, j0:] = True
    xc, yc = tank.length / 2, tank.depth - draft + tank.height / 2
    return _kinetic_energy(body, cell, lambda x, y: (-(y - yc), x - xc), top, tank.water_density)


def roll_period(tank: Tank, *, top: str = "free", cell: float = 5e-4) -> float:
    """The natural roll period [s] of the floating block, small angles:
    T = 2 pi sqrt((I + I_a)/(rho_w g A GM)), A the submerged area (draft d
    times width b) and GM = b^2/(12 d) + d/2 - h/2 the metacentric height
    (nan when it is not positive: the upright block is unstable)."""
    b, h = tank.width, tank.height
    d = tank.body_density / tank.water_density * h
    gm = b * b / (12 * d) + d / 2 - h / 2
    if gm <= 0:
        return float("nan")
    inertia = tank.mass * (b * b + h * h) / 12
    i_a = roll_added_inertia(tank, top=top, cell=cell)
    return float(2 * np.pi * np.sqrt((inertia + i_a) / (tank.water_density * G * b * d * gm)))


def _kinetic_energy(body: np.ndarray, cell: float, speed, top: str, rho: float) -> float:
    """rho int |grad phi|^2 dA of the water round the cells `body` (True:
    solid; the grid is the tank, its last row the still surface) moving at
    speed(x, y) -> (u, v) at its faces (module docs)."""
    if top not in TOPS:
        raise ValueError(f"top = {top!r}: must be one of {', '.join(TOPS)}")
    nx, ny = body.shape
    index = np.full((nx, ny), -1)
    index[~body] = np.arange((~body).sum())
    n = int((~body).sum())
    diag = np.zeros(n)
    rhs = np.zeros(n)
    rows, cols = [], []
    ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    fluid = index >= 0
    for axis, step in ((0, 1), (0, -1), (1, 1), (1, -1)):
        # each fluid cell against its neighbour in direction `step` on `axis`
        shift = (step, 0) if axis == 0 else (0, step)
        oi, oj = ci + shift[0], cj + shift[1]
        inside = (oi >= 0) & (oi < nx) & (oj >= 0) & (oj < ny)
        other = np.full((nx, ny), -2)          # -2: outside the tank
        other[inside] = index[oi[inside], oj[inside]]
        pair = fluid & (other >= 0)
        rows.append(index[pair])
        cols.append(other[pair])
        np.add.at(diag, index[pair], 1.0)
        # a face on the body: the water's normal speed there is the body's,
        # flux cell * u . e, with e the face's direction
        on_body = fluid & (other == -1)
        xf = (ci[on_body] + 0.5 + 0.5 * shift[0]) * cell
        yf = (cj[on_body] + 0.5 + 0.5 * shift[1]) * cell
        np.add.at(rhs, index[on_body], cell * step * speed(xf, yf)[axis])
    if top == "free":
        surface = index[:, ny - 1]
        diag[surface[surface >= 0]] += 2.0    # mirror cell phi = -phi
    import scipy.sparse as sparse
    import scipy.sparse.linalg as sparse_linalg
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    a = sparse.csr_matrix((np.concatenate([-np.ones(len(rows)), diag]),
                           (np.concatenate([rows, np.arange(n)]),
                            np.concatenate([cols, np.arange(n)]))), shape=(n, n))
    if top == "lid":
        # phi is fixed only up to a constant: pin one cell far from the body
        a = a.tolil()
        a[0, :] = 0.0
        a[0, 0] = 1.0
        rhs[0] = 0.0
        a = a.tocsr()
    phi = sparse_linalg.spsolve(a.tocsc(), rhs)
    return float(rho * phi @ rhs)


@dataclass
class Rise:
    """The rise of (PF) from rest at centre height `start`: times [s] and
    centre heights [m]; `top` and the added-mass table it used."""
    top: str
    t: np.ndarray
    y: np.ndarray

    def reaches(self, height: float) -> float:
        return first_passage(self.t, self.y, height)


def first_passage(t: np.ndarray, y: np.ndarray, height: float) -> float:
    """First time y(t) reaches `height`, linear between samples (nan if it
    does not)."""
    k = np.flatnonzero(np.asarray(y) >= height)
    if not len(k):
        return float("nan")
    i = k[0]
    if i == 0:
        return float(t[0])
    f = (height - y[i - 1]) / (y[i] - y[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def rise(tank: Tank, start_gap: float, *, top: str = "free", end: float = 0.8,
         cell: float = 5e-4, gaps: int = 24) -> Rise:
    """Integrate (PF) from rest with the bottom `start_gap` above the floor
    until `end` or until the top reaches the still surface; m_a(y) is
    tabulated at `gaps` gaps (denser near the floor and, under a lid, near
    the lid) and interpolated linearly, m_a' from the same table."""
    highest = tank.depth - tank.height - cell
    u = np.linspace(0.0, 1.0, gaps)
    shape = 0.5 - 0.5 * np.cos(np.pi * u) if top == "lid" else u ** 2
    g = start_gap + (highest - start_gap) * shape
    g = np.unique(np.round(g / cell) * cell)
    g = g[(g >= start_gap - 1e-12) & (g <= highest + 1e-12)]
    m_a = np.array([added_mass(tank, x, top=top, cell=cell) for x in g])
    slope = np.gradient(m_a, g)

    def rhs(_t, s):
        y, v = s
        x = np.clip(y, g[0], g[-1])
        return [v, (tank.net_buoyancy - 0.5 * np.interp(x, g, slope) * v * v)
                / (tank.mass + np.interp(x, g, m_a))]

    def at_surface(_t, s):
        return s[0] - highest
    at_surface.terminal = True
    from scipy.integrate import solve_ivp
    sol = solve_ivp(rhs, (0.0, end), [g[0], 0.0], max_step=2e-3, events=at_surface,
                    rtol=1e-8, atol=1e-10)
    return Rise(top, sol.t, sol.y[0] + tank.height / 2)
