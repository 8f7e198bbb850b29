"""The paper's figures from synthetic run directories: Fig. 2 (runs side by
side at given times) and Fig. 3 (the contact network) come out as PNGs,
frames are picked by nearest time, and a run without a contact network is
refused with its path in the message."""

import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402

from demps.figures import compare_figure, contacts_figure, frame_at  # noqa: E402
from demps.geometry import (KIND_FLUID, KIND_SOLID, KIND_WALL,  # noqa: E402
                            block_positions, hexagon_positions)
from demps.output import (DiagnosticsCsv, PvdWriter, RunOutput, write_json,  # noqa: E402
                          write_vtu, write_vtu_lines)
from demps.solid_metrics import touching_pairs  # noqa: E402

L0 = 0.01
TIMES = (0.0, 0.01, 0.02, 0.03)


def lump_at(t):
    """The 37-grain lump falling from z = 0.15 under gravity."""
    return hexagon_positions([0.1, 0.15 - 0.5 * 9.81 * t * t], 4, L0)


def frame_points(t, dim):
    water = block_positions([0.0, 0.0], [0.2, 0.07], L0)
    floor = np.stack([np.arange(-1, 21) * L0 + L0 / 2, np.full(22, -L0 / 2)], axis=1)
    solid = lump_at(t)
    parts = [(water, KIND_FLUID), (solid, KIND_SOLID), (floor, KIND_WALL)]
    if dim == 3:  # three layers along y; the figure shows the middle one
        parts = [(np.insert(p, 1, y, axis=1), k) for p, k in parts
                 for y in (0.005, 0.015, 0.025)]
    pts = np.concatenate([p for p, _ in parts])
    kind = np.concatenate([np.full(len(p), k, np.uint8) for p, k in parts])
    return pts, kind


def make_run(path, framework="dem-mps", dim=2, contacts=True):
    path.mkdir(parents=True)
    (path / "frames").mkdir()
    write_json(path / "run.json", {"case": {
        "case": {"name": path.name, "dim": dim, "framework": framework},
        "particles": {"l0": L0},
        "geometry": {"tank": {"min": [0.0] * dim, "max": [0.2] + [0.03] * (dim == 3) + [0.2]}},
    }})
    pvd = PvdWriter(path / RunOutput.PVD_NAME)
    cpvd = PvdWriter(path / RunOutput.CONTACTS_PVD) if contacts else None
    for n, t in enumerate(TIMES):
        pts, kind = frame_points(t, dim)
        vel = np.zeros((len(pts), 3))
        f = path / "frames" / f"particles_{n:06d}.vtu"
        write_vtu(f, pts, {"velocity": vel, "kind": kind, "id": np.arange(len(pts))}, time=t)
        pvd.add(t, f)
        if contacts:
            write_contacts(path / "frames" / f"contacts_{n:06d}.vtu", t, cpvd)
    if contacts:
        broken = DiagnosticsCsv(path / RunOutput.BROKEN_CSV, RunOutput.BROKEN_COLUMNS)
        for t, x in ((0.015, 0.1), (0.025, 0.11)):
            broken.append({"time": t, "id_a": 1, "id_b": 2, "tension": 3.0, "x": x,
                           "y": 0.14, "z": 0.0})
    return path


def write_contacts(path, t, pvd):
    p = lump_at(t)
    pairs = touching_pairs(p, 1.1 * L0)
    rng = np.random.default_rng(len(pvd.entries))
    fn = rng.normal(0.0, 5.0, len(pairs))  # both signs: compression and tension
    write_vtu_lines(path, p[pairs[:, 0]], p[pairs[:, 1]], {
        "normal_force": fn, "tangential_force": np.abs(fn) * 0.1,
        "bonded": np.ones(len(pairs), np.uint8), "with_wall": np.zeros(len(pairs), np.uint8),
        "id_a": pairs[:, 0].astype(np.int64), "id_b": pairs[:, 1].astype(np.int64)}, time=t)
    pvd.add(t, path)


def assert_png(path, min_w=100, min_h=100):
    path = Path(path)
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] >= min_h and img.shape[1] >= min_w
    assert img[..., :3].std() > 0  # something was drawn
    return img


@pytest.fixture
def runs(tmp_path):
    return {"DEM-MPS": make_run(tmp_path / "dem_mps"),
            "two-fluid": make_run(tmp_path / "two_fluid", framework="two-fluid",
                                  contacts=False)}


def test_frame_at_picks_the_nearest_frame(runs):
    run = runs["DEM-MPS"]
    t, path = frame_at(run, 0.012)
    assert t == pytest.approx(0.01) and path.name == "particles_000001.vtu"
    t, path = frame_at(run, 0.0291)
    assert t == pytest.approx(0.03) and path.name == "particles_000003.vtu"
    assert frame_at(run, 0.0)[1].name == "particles_000000.vtu"


@pytest.mark.parametrize("time", [0.5, -0.1, 0.036])
def test_frame_at_outside_the_run_raises(runs, time):
    with pytest.raises(ValueError, match="no frame near"):
        frame_at(runs["DEM-MPS"], time)


def test_compare_figure_rows_per_run_columns_per_time(runs, tmp_path):
    out = compare_figure(runs, [0.0, 0.01, 0.03], tmp_path / "fig" / "fig2.png",
                         labels=["release", "impact", "impact + 0.02 s"], dpi=60)
    img = assert_png(out)
    assert img.shape[1] > img.shape[0]  # 3 columns of square-ish panels, 2 rows
    out = compare_figure(runs, [0.0, 0.02, 0.03], tmp_path / "fig2b.png",
                         window=((0.0, 0.0), (0.2, 0.2)), dpi=60)
    assert_png(out)


def test_compare_figure_argument_errors(runs, tmp_path):
    with pytest.raises(ValueError, match="labels"):
        compare_figure(runs, [0.0, 0.01], tmp_path / "x.png", labels=["one"])
    with pytest.raises(ValueError, match="no frame near"):
        compare_figure(runs, [0.0, 1.0], tmp_path / "x.png")


def test_compare_figure_3d_slab(tmp_path):
    run = make_run(tmp_path / "rigid3d", framework="rigid", dim=3, contacts=False)
    assert_png(compare_figure({"rigid 3D": run}, [0.0, 0.03], tmp_path / "f3d.png", dpi=60))


def test_contacts_figure(runs, tmp_path):
    out = contacts_figure(runs["DEM-MPS"], None, tmp_path / "fig3.png", dpi=60)
    assert_png(out)
    out = contacts_figure(runs["DEM-MPS"], [0.0, 0.03], tmp_path / "fig3b.png", dpi=60)
    img = assert_png(out)
    assert img.shape[1] > img.shape[0]  # two panels in a row


def test_contacts_figure_dry_dem_and_no_broken_csv(tmp_path):
    run = make_run(tmp_path / "dry", framework="dem")
    (run / RunOutput.BROKEN_CSV).unlink()
    assert_png(contacts_figure(run, [0.02], tmp_path / "dry.png", dpi=60))


def test_contacts_figure_without_contacts_names_the_run(runs, tmp_path):
    run = runs["two-fluid"]
    with pytest.raises(ValueError, match=re.escape(str(run)) + ".*no contacts.pvd"):
        contacts_figure(run, None, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_contacts_figure_time_outside_the_run(runs, tmp_path):
    with pytest.raises(ValueError, match="contacts.pvd: no frame near"):
        contacts_figure(runs["DEM-MPS"], [2.0], tmp_path / "x.png")

