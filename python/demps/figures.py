"""The paper's figures of the mud-drop experiment, from run directories.

* `compare_figure` (Fig. 2): snapshots of several runs (one row per
  framework) at the same times (one column per time), every panel the same
  window and scale, so the rows can be compared by eye.
* `contacts_figure` (Fig. 3): the contact network of a dem or dem-mps run:
  one line between the centres of each contact, as wide as its normal force
  (one scale for all panels), compression and tension in two colours, and
  the bonds broken so far marked with a cross.

Conventions (as `demps.plot`): particles are discs of their true diameter
(l0 from run.json, else estimated from the frame), equal aspect; 2D runs
show x against y, 3D runs x against z: Fig. 2 the slab of particles within
l0/2 of the lattice layer nearest the tank's middle along y, Fig. 3 the
whole solid phase projected (a slab would cut most of the network). Water
is blue, the solid phase brown, walls grey. A dry DEM run (framework
"dem") writes its grains as kind 0, so there kind 0 counts as solid, not
water. Frames are picked by time: the nearest frame, which must lie within
half the median frame interval of the time asked for.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .frameworks import find as find_framework
from .geometry import KIND_DUMMY, KIND_FLUID, KIND_SOLID, KIND_WALL
from .output import RunOutput, VtuFrame, read_pvd, read_vtu
from .plot import _FLUID_BLUE, _estimate_l0, _run_info, _slab, find_frames

__all__ = ["frame_at", "compare_figure", "contacts_figure"]

_SOLID_BROWN = "#8B4513"
_GREY = {KIND_WALL: "0.45", KIND_DUMMY: "0.8"}
_COMPRESSION, _TENSION = "tab:blue", "tab:red"
_LINE_WIDTH = (0.3, 4.0)  # pt, for the weakest and the strongest contact
_PANEL_W = 3.0            # in


# --- picking frames ---------------------------------------------------------------

def _nearest(entries: list[tuple[float, Path]], time: float, source) -> tuple[float, Path]:
    """The entry nearest `time`; ValueError when it is farther than half the
    median frame interval (the run does not cover that time)."""
    if not entries:
        raise ValueError(f"{source}: the run has no frames")
    times = np.array([t for t, _ in entries])
    k = int(np.argmin(np.abs(times - time)))
    steps = np.diff(np.unique(times))
    tol = 0.5 * float(np.median(steps)) if len(steps) else 0.0
    tol += 1e-9 * max(1.0, abs(time))  # times round-trip through text
    if abs(times[k] - time) > tol:
        raise ValueError(f"{source}: no frame near t = {time:g} s (frames span "
                         f"{times.min():g} .. {times.max():g} s, nearest {times[k]:g} s)")
    return float(times[k]), entries[k][1]


def frame_at(run_dir: str | Path, time: float) -> tuple[float, Path]:
    """(time, path) of the particles.pvd frame nearest `time`."""
    _, entries = find_frames(run_dir)
    return _nearest(entries, time, Path(run_dir) / RunOutput.PVD_NAME)


def _spread(entries: list[tuple[float, Path]], most: int) -> list[tuple[float, Path]]:
    """Up to `most` entries evenly spread over the run, first and last included."""
    idx = np.unique(np.round(np.linspace(0, len(entries) - 1, min(most, len(entries)))))
    return [entries[int(i)] for i in idx]


# --- a run's frames as side views ---------------------------------------------------

@dataclass
class _View:
    """Frames of one run reduced to what a panel draws."""

    frames: list[VtuFrame]
    vaxis: int        # index of the vertical axis in the 3-component points
    l0: float
    dry_dem: bool     # kind 0 are DEM grains, not water


def _view(run_dir: Path, frames: list[VtuFrame], slab: bool) -> _View:
    case = _run_info(run_dir).get("case", {})
    dim = case.get("case", {}).get("dim") or (
        2 if all(np.all(f.points[:, 2] == 0) for f in frames) else 3)
    l0 = case.get("particles", {}).get("l0") or _estimate_l0(frames[0].points, dim)
    if dim == 3 and slab:
        mid = _mid_layer(frames[0], case)
        frames = [_slab(f, mid, l0) for f in frames]
    spec = find_framework(case.get("case", {}).get("framework"))
    dry = spec is not None and spec.dry
    return _View(frames, 1 if dim == 2 else 2, float(l0), dry)


def _mid_layer(frame: VtuFrame, case: dict) -> float:
    """y of the lattice layer nearest the tank's middle (as `demps.plot`),
    snapped to the wall particles, which never leave the lattice (a lump
    need not lie on it, and moving water does not)."""
    tank = case.get("geometry", {}).get("tank", {})
    fixed = np.isin(_kind(frame), (KIND_WALL, KIND_DUMMY))
    ys = frame.points[fixed, 1] if fixed.any() else frame.points[:, 1]
    mid = (0.5 * (tank["min"][1] + tank["max"][1]) if "min" in tank and "max" in tank
           else 0.5 * (ys.min() + ys.max()) if len(ys) else 0.0)
    return float(ys[np.argmin(np.abs(ys - mid))]) if len(ys) else mid


def _kind(f: VtuFrame) -> np.ndarray:
    return f.point_data.get("kind", np.zeros(f.num_points, dtype=np.uint8))


def _solid_mask(f: VtuFrame, dry_dem: bool) -> np.ndarray:
    k = _kind(f)
    return (k == KIND_SOLID) | ((k == KIND_FLUID) & dry_dem)


def _water_mask(f: VtuFrame, dry_dem: bool) -> np.ndarray:
    return (_kind(f) == KIND_FLUID) & (not dry_dem)


def _xy(points: np.ndarray, vaxis: int) -> np.ndarray:
    return points[..., [0, vaxis]]


# --- drawing helpers ------------------------------------------------------------------

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _set_disc_sizes(fig, discs: list[tuple[object, list, float]], dpi: int) -> None:
    """Marker areas so each disc has its diameter in data units (the idea of
    `demps.plot._set_disc_size`, with one draw for all axes)."""
    fig.set_dpi(dpi)
    fig.canvas.draw()
    for ax, scatters, diameter in discs:
        bbox = ax.get_window_extent()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        px_per_unit = min(bbox.width / (x1 - x0), bbox.height / (y1 - y0))
        size = max(diameter * px_per_unit * 72.0 / dpi, 0.5) ** 2
        for sc in scatters:
            sc.set_sizes([size])


def _grid(plt, nrows: int, ncols: int, window, legend_in: float = 0.35):
    (x0, y0), (x1, y1) = window
    panel_h = float(np.clip(_PANEL_W * (y1 - y0) / max(x1 - x0, 1e-30), 1.0, 6.0))
    # Each row also holds a title of up to two lines and the axis label.
    size = (_PANEL_W * ncols + 0.9, (panel_h + 0.9) * nrows + 0.2 + legend_in)
    fig, axes = plt.subplots(nrows, ncols, figsize=size, squeeze=False)
    return fig, axes, legend_in / size[1]


def _finish(fig, handles, legend_frac: float, out: str | Path, dpi: int, discs) -> Path:
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize="small",
               frameon=False)
    fig.tight_layout(rect=(0, legend_frac, 1, 1))
    _set_disc_sizes(fig, discs, dpi)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    _pyplot().close(fig)
    return out


def _disc_handle(color: str, label: str, alpha: float = 1.0):
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="", marker="o", ms=7, mew=0, color=color, alpha=alpha,
                  label=label)


def _window(boxes: list[np.ndarray], pad: float) -> tuple[tuple[float, float], ...]:
    """Bounding box of (k, 2) point sets, padded."""
    pts = np.concatenate(boxes)
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    return (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1]))


def _set_window(ax, window) -> None:
    (x0, y0), (x1, y1) = window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")


# --- Fig. 2: runs side by side ------------------------------------------------------

def compare_figure(runs: dict[str, str | Path], times: Sequence[float], out: str | Path,
                   labels: Sequence[str] | None = None,
                   window: tuple[tuple[float, float], tuple[float, float]] | None = None,
                   dpi: int = 150) -> Path:
    """One PNG: a row per run (`runs`: row label -> run directory), a column
    per time; window ((xmin, zmin), (xmax, zmax)), default the box around the
    water and solids of every drawn frame, padded by l0."""
    if not runs or not len(times):
        raise ValueError("compare_figure needs at least one run and one time")
    if labels is not None and len(labels) != len(times):
        raise ValueError(f"{len(labels)} labels for {len(times)} times")
    views = {name: _view(Path(d), [read_vtu(frame_at(d, t)[1]) for t in times], slab=True)
             for name, d in runs.items()}
    if window is None:
        window = _default_window(views)
    plt = _pyplot()
    fig, axes, legend_frac = _grid(plt, len(views), len(times), window)
    discs = []
    for r, (name, v) in enumerate(views.items()):
        for c, f in enumerate(v.frames):
            ax = axes[r, c]
            discs.append((ax, _draw_phases(ax, f, v), v.l0))
            _set_window(ax, window)
            _label_panel(ax, r, c, len(views), name, v.vaxis,
                         labels[c] if labels is not None else f"t = {times[c]:.4f} s")
    handles = [_disc_handle(_FLUID_BLUE, "water"), _disc_handle(_SOLID_BROWN, "solid"),
               _disc_handle(_GREY[KIND_WALL], "wall")]
    return _finish(fig, handles, legend_frac, out, dpi, discs)


def _default_window(views: dict[str, _View]):
    boxes, pad = [], max(v.l0 for v in views.values())
    for v in views.values():
        for f in v.frames:
            m = _solid_mask(f, v.dry_dem) | _water_mask(f, v.dry_dem)
            boxes.append(_xy(f.points[m], v.vaxis))
    if not sum(len(b) for b in boxes):  # nothing but walls: show them
        boxes = [_xy(f.points, v.vaxis) for v in views.values() for f in v.frames]
    if not sum(len(b) for b in boxes):
        raise ValueError("the selected frames have no particles to draw")
    return _window(boxes, pad)


def _draw_phases(ax, f: VtuFrame, v: _View) -> list:
    """Walls and dummies, water, then the solids on top; returns the scatters."""
    xy, kind = _xy(f.points, v.vaxis), _kind(f)
    out = [ax.scatter(*xy[kind == k].T, c=grey, linewidths=0, zorder=1)
           for k, grey in _GREY.items()]
    out.append(ax.scatter(*xy[_water_mask(f, v.dry_dem)].T, c=_FLUID_BLUE, linewidths=0,
                          zorder=2))
    out.append(ax.scatter(*xy[_solid_mask(f, v.dry_dem)].T, c=_SOLID_BROWN, linewidths=0,
                          zorder=3))
    return out


def _label_panel(ax, r: int, c: int, nrows: int, name: str, vaxis: int, title: str) -> None:
    """Column titles on the top row, run names and axis labels on the edges."""
    vname = "y" if vaxis == 1 else "z"
    if r == 0:
        ax.set_title(title)
    if c == 0:
        ax.set_ylabel(f"{name}\n{vname} [m]")
    else:
        ax.tick_params(labelleft=False)
    if r == nrows - 1:
        ax.set_xlabel("x [m]")
    else:
        ax.tick_params(labelbottom=False)


# --- Fig. 3: the contact network ----------------------------------------------------

@dataclass
class _ContactPanel:
    time: float
    segments: np.ndarray   # (K, 2, 2) line ends in the view plane
    normal_force: np.ndarray
    bonds: int
    particles: VtuFrame
    broken: np.ndarray     # (B, 2) positions of the bonds broken up to `time`


def contacts_figure(run_dir: str | Path, times: Sequence[float] | None, out: str | Path,
                    dpi: int = 150) -> Path:
    """One PNG of the contact network at the contacts frames nearest `times`
    (None: up to 6 frames spread over the run)."""
    run_dir = Path(run_dir)
    pvd = run_dir / RunOutput.CONTACTS_PVD
    if not pvd.is_file():
        raise ValueError(f"{run_dir}: no {RunOutput.CONTACTS_PVD}: the contact network is "
                         "written by dem and dem-mps runs")
    entries = sorted(read_pvd(pvd))
    if not entries:
        raise ValueError(f"{pvd}: the run has no contact frames")
    if times is not None and not len(times):
        raise ValueError("contacts_figure needs at least one time (or None)")
    picks = _spread(entries, 6) if times is None else [_nearest(entries, t, pvd) for t in times]
    frames = [read_vtu(frame_at(run_dir, t)[1]) for t, _ in picks]
    v = _view(run_dir, frames, slab=False)
    broken = _read_broken(run_dir)
    panels = [_contact_panel(t, path, f, v.vaxis, broken) for (t, path), f in zip(picks, frames)]
    return _draw_contacts(panels, v, out, dpi)


def _read_broken(run_dir: Path) -> np.ndarray:
    """(B, 4) time, x, y, z of broken_bonds.csv (empty when there is none)."""
    path = run_dir / RunOutput.BROKEN_CSV
    if not path.is_file():
        return np.empty((0, 4))
    with open(path, newline="", encoding="utf-8") as f:
        rows = [[float(r[c]) for c in ("time", "x", "y", "z")] for r in csv.DictReader(f)]
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def _contact_panel(time: float, path: Path, particles: VtuFrame, vaxis: int,
                   broken: np.ndarray) -> _ContactPanel:
    c = read_vtu(path)
    conn, offsets = c.cells.get("connectivity"), c.cells.get("offsets")
    k = len(c.cell_data.get("normal_force", []))
    if k and (conn is None or not np.array_equal(offsets, 2 * np.arange(1, k + 1))):
        raise ValueError(f"{path}: expected one two-point line per contact")
    ends = c.points[conn.reshape(-1, 2)] if k else np.empty((0, 2, 3))
    fn = np.asarray(c.cell_data.get("normal_force", np.empty(0)), dtype=np.float64)
    bonded = c.cell_data.get("bonded", np.zeros(k))
    gone = broken[broken[:, 0] <= time + 1e-9 * max(1.0, abs(time))]
    return _ContactPanel(time, _xy(ends, vaxis), fn, int(np.count_nonzero(bonded)),
                         particles, gone[:, [1, 1 + vaxis]])


def _contact_window(panels: list[_ContactPanel], v: _View) -> list:
    """Per panel: the solids' box centre; one size for all (largest box + 2 l0)."""
    centres, halves = [], []
    for p in panels:
        pts = _xy(p.particles.points[_solid_mask(p.particles, v.dry_dem)], v.vaxis)
        if not len(pts):  # no grains left: frame the contacts, else the whole frame
            pts = p.segments.reshape(-1, 2) if len(p.segments) else _xy(p.particles.points,
                                                                         v.vaxis)
        if not len(pts):
            pts = np.zeros((1, 2))
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centres.append(0.5 * (lo + hi))
        halves.append(0.5 * (hi - lo))
    half = np.max(halves, axis=0) + 2 * v.l0
    return [((c[0] - half[0], c[1] - half[1]), (c[0] + half[0], c[1] + half[1]))
            for c in centres]


def _draw_contacts(panels: list[_ContactPanel], v: _View, out: str | Path, dpi: int) -> Path:
    from matplotlib.lines import Line2D

    windows = _contact_window(panels, v)
    fmax = max((float(np.abs(p.normal_force).max()) for p in panels if len(p.normal_force)),
               default=0.0) or 1.0
    ncols = len(panels) if len(panels) <= 3 else -(-len(panels) // 2)  # 4: 2 x 2, 6: 2 x 3
    nrows = -(-len(panels) // ncols)
    plt = _pyplot()
    fig, axes, legend_frac = _grid(plt, nrows, ncols, windows[0])
    discs = []
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    for ax, p, w in zip(axes.ravel(), panels, windows):
        discs.append((ax, _draw_network(ax, p, v, fmax), _diameter(p.particles, v.l0)))
        _set_window(ax, w)
        ax.set_title(f"t = {p.time:.4f} s\n{p.bonds} bonds, {len(p.broken)} broken",
                     fontsize="medium")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(("y" if v.vaxis == 1 else "z") + " [m]")
    handles = [Line2D([], [], color=_COMPRESSION, lw=2, label="compression"),
               Line2D([], [], color=_TENSION, lw=2, label="tension"),
               Line2D([], [], ls="", marker="x", color="k", label="broken bond"),
               _disc_handle(_SOLID_BROWN, "solid", alpha=0.25)]
    return _finish(fig, handles, legend_frac, out, dpi, discs)


def _diameter(f: VtuFrame, l0: float) -> float:
    d = f.point_data.get("diameter")
    return float(np.median(d)) if d is not None and len(d) else l0


def _draw_network(ax, p: _ContactPanel, v: _View, fmax: float) -> list:
    """Faint grains and walls, the contact lines, the broken bonds; returns the
    disc scatters."""
    from matplotlib.collections import LineCollection

    f = p.particles
    xy = _xy(f.points, v.vaxis)
    # 3D: no walls, their projection would cover the whole panel
    walls = (_kind(f) == KIND_WALL) & (v.vaxis == 1)
    discs = [ax.scatter(*xy[walls].T, c=_GREY[KIND_WALL], alpha=0.3, linewidths=0, zorder=1),
             ax.scatter(*xy[_solid_mask(f, v.dry_dem)].T, c=_SOLID_BROWN, alpha=0.25,
                        linewidths=0, zorder=1)]
    lo, hi = _LINE_WIDTH
    widths = np.clip(hi * np.abs(p.normal_force) / fmax, lo, hi)
    colors = np.where(p.normal_force < 0, _TENSION, _COMPRESSION)
    ax.add_collection(LineCollection(p.segments, linewidths=widths, colors=list(colors),
                                     capstyle="round", zorder=2))
    if len(p.broken):
        ax.scatter(*p.broken.T, marker="x", c="k", s=30, linewidths=1.2, zorder=3)
    return discs
