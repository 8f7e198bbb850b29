"""Non-Newtonian channel flow: plane Poiseuille flow of a Bingham fluid and
of power-law fluids (n = 0.5, 1.5) on particles against the closed forms
(docs/validation.md, "Non-Newtonian channel flow"; docs/physics.md §20).

The core solves the steady flow between two walls at y = +-H driven by a
body force g along x (`_core.channel_flow`, `rheology/channel.rs`): the
corrected strain rate, the apparent viscosity of the law, the viscous term
by backward Euler, iterated until the profile no longer changes, on a strip
periodic in x with mirror walls. The measure is the L2 error of u(y) over
the particles across the channel, relative to the closed form's L2 norm, at
two resolutions.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..native import load_core
from . import save_figure

__all__ = ["H", "DENSITY", "BODY_FORCE", "ROWS", "LAWS", "ChannelResult", "exact", "measure",
           "table", "plot", "TOLERANCE"]

#: Half-width [m], density [kg/m^3] and body force [m/s^2] of the channel:
#: wall stress rho g H = 50 Pa.
H = 0.05
DENSITY = 1000.0
BODY_FORCE = 1.0
#: Particles across the channel of the two resolutions.
ROWS = (20, 40)
#: The issue's tolerance on the L2 error.
TOLERANCE = 0.02

#: The laws: plug half-width tau_y/(rho g) = 0.3 H; the power laws' constants
#: give peak speeds of 0.4 m/s (n = 0.5) and 0.41 m/s (n = 1.5).
LAWS: dict[str, dict] = {
    "Bingham": {"rheology": "bingham", "yield_stress": 0.3 * DENSITY * BODY_FORCE * H,
                "plastic_viscosity": 1.0, "regularisation": 100.0},
    "power law n = 0.5": {"rheology": "power_law", "consistency": 10.0, "flow_index": 0.5,
                          "min_shear_rate": 1.0e-3},
    "power law n = 1.5": {"rheology": "power_law", "consistency": 1.0, "flow_index": 1.5,
                          "min_shear_rate": 1.0e-3},
}


def exact(law: dict, y: np.ndarray) -> np.ndarray:
    """The closed-form u(y) of `law` between walls at +-H (force rho g per
    volume): Bingham with its plug |y| < tau_y/(rho g); power law
    n/(n+1) (rho g/K)^(1/n) (H^(1+1/n) - |y|^(1+1/n))."""
    f = DENSITY * BODY_FORCE
    a = np.abs(np.asarray(y, dtype=float))
    if law["rheology"] == "bingham":
        ty, eta = law["yield_stress"], law["plastic_viscosity"]
        s = np.maximum(a, min(ty / f, H))
        return f / (2 * eta) * (H * H - s * s) - ty / eta * (H - s)
    k, n = law["consistency"], law["flow_index"]
    return n / (n + 1) * (f / k) ** (1 / n) * (H ** (1 + 1 / n) - a ** (1 + 1 / n))


@dataclass
class ChannelResult:
    law: str
    rows: int
    #: L2 error of the profile relative to the closed form's norm.
    l2_error: float
    #: Peak speed, computed and closed form [m/s].
    u_max: float
    u_max_exact: float
    steps: int
    y: np.ndarray
    u: np.ndarray


def measure(name: str, rows: int) -> ChannelResult:
    """The steady channel flow of LAWS[name] with `rows` particles across."""
    law = LAWS[name]
    r = load_core().channel_flow(law, H, rows, DENSITY, BODY_FORCE, dt=1.0, max_steps=2000,
                                 tolerance=1e-10)
    y, u = np.asarray(r["y"]), np.asarray(r["u"])
    ue = exact(law, y)
    return ChannelResult(name, rows, float(np.sqrt(np.sum((u - ue) ** 2) / np.sum(ue ** 2))),
                         float(u.max()), float(ue.max()), int(r["steps"]), y, u)


def table(results: list[ChannelResult]) -> str:
    """The markdown table of the measured errors."""
    lines = ["| law | particles across | L2 error | u_max [m/s] | closed form [m/s] | "
             f"within {100 * TOLERANCE:.0f} % |",
             "|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r.law} | {r.rows} | {100 * r.l2_error:.2f} % | {r.u_max:.4f} | "
                     f"{r.u_max_exact:.4f} | {'yes' if r.l2_error < TOLERANCE else 'no'} |")
    return "\n".join(lines)


def plot(results: list[ChannelResult], out: str | Path) -> Path:
    """Profiles against the closed forms, one panel per law:
    `out`/rheology_poiseuille.png."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r.law for r in results))
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        yy = np.linspace(-H, H, 401)
        ax.plot(exact(LAWS[name], yy), yy / H, "k-", lw=1, label="closed form")
        for r, m in zip([r for r in results if r.law == name], ("o", "x", "+")):
            ax.plot(r.u, r.y / H, m, ms=4, label=f"{r.rows} across ({100 * r.l2_error:.2f} %)")
        ax.set_title(name)
        ax.set_xlabel("u [m/s]")
        ax.set_ylabel("y/H")
        ax.legend(fontsize=7)
    return save_figure(fig, out, "rheology_poiseuille.png")
