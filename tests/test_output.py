"""Output writers: the .vtu parses back (independently of our reader), the .pvd
lists every frame after each write, diagnostics.csv has the documented header."""

import base64
import csv
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

from demps.output import (DIAGNOSTICS_COLUMNS, DiagnosticsCsv, PvdWriter,  # noqa: E402
                          RunOutput, read_pvd, read_vtu, write_json, write_vtu)


def decode(el):
    """Decode one binary DataArray by hand: base64(UInt64 byte count + data)."""
    assert el.get("format") == "binary"
    raw = base64.b64decode(el.text.strip())
    nbytes = int(np.frombuffer(raw[:8], dtype="<u8")[0])
    assert nbytes == len(raw) - 8
    dtype = {"Float64": "<f8", "Int64": "<i8", "UInt8": "u1", "Int32": "<i4"}[el.get("type")]
    a = np.frombuffer(raw[8:], dtype=dtype)
    nc = int(el.get("NumberOfComponents", "1"))
    return a.reshape(-1, nc) if nc > 1 else a


def frame_2d(n=7, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.random((n, 2))
    vel = np.hstack([rng.random((n, 2)), np.zeros((n, 1))])
    data = {
        "velocity": vel,
        "pressure": rng.random(n) * 1e3,
        "number_density": 1 + 0.01 * rng.random(n),
        "kind": np.array([0, 0, 0, 1, 1, 2, 2], dtype=np.uint8)[:n],
        "free_surface": (rng.random(n) > 0.5),
        "id": np.arange(n, dtype=np.int64),
    }
    return pts, data


def test_vtu_parses_with_xml_etree(tmp_path):
    pts, data = frame_2d()
    f = tmp_path / "f.vtu"
    write_vtu(f, pts, data, time=0.25)
    root = ET.parse(f).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "UnstructuredGrid"
    assert root.get("header_type") == "UInt64" and root.get("byte_order") == "LittleEndian"
    piece = root.find("UnstructuredGrid/Piece")
    assert piece.get("NumberOfPoints") == "7" and piece.get("NumberOfCells") == "7"
    points = decode(piece.find("Points/DataArray"))
    assert points.shape == (7, 3)
    np.testing.assert_array_equal(points[:, :2], pts)
    np.testing.assert_array_equal(points[:, 2], 0.0)  # 2D: z = 0
    arrays = {el.get("Name"): el for el in piece.findall("PointData/DataArray")}
    assert set(arrays) == set(data)
    v = decode(arrays["velocity"])
    assert arrays["velocity"].get("NumberOfComponents") == "3" and v.shape == (7, 3)
    np.testing.assert_array_equal(v, data["velocity"])
    np.testing.assert_array_equal(decode(arrays["pressure"]), data["pressure"])
    np.testing.assert_array_equal(decode(arrays["kind"]), data["kind"])
    np.testing.assert_array_equal(decode(arrays["free_surface"]), data["free_surface"])
    assert arrays["free_surface"].get("type") == "UInt8"
    cells = {el.get("Name"): decode(el) for el in piece.findall("Cells/DataArray")}
    np.testing.assert_array_equal(cells["connectivity"], np.arange(7))
    np.testing.assert_array_equal(cells["offsets"], np.arange(1, 8))
    np.testing.assert_array_equal(cells["types"], 1)  # VTK_VERTEX
    t = root.find("UnstructuredGrid/FieldData/DataArray[@Name='TimeValue']")
    assert decode(t)[0] == 0.25


def test_vtu_round_trip_3d(tmp_path):
    pts = np.arange(12, dtype=np.float64).reshape(4, 3) * 0.1
    data = {"velocity": -pts, "id": np.arange(4, dtype=np.int64),
            "material": np.array([0, 1, 1, 0], dtype=np.int32)}
    write_vtu(tmp_path / "a.vtu", pts, data, time=1.5)
    frame = read_vtu(tmp_path / "a.vtu")
    assert frame.num_points == 4 and frame.time == 1.5
    np.testing.assert_array_equal(frame.points, pts)
    for k, v in data.items():
        np.testing.assert_array_equal(frame.point_data[k], v)
        assert frame.point_data[k].dtype == v.dtype


def test_vtu_empty_and_wrong_lengths(tmp_path):
    write_vtu(tmp_path / "e.vtu", np.zeros((0, 2)), {"pressure": np.zeros(0)})
    assert read_vtu(tmp_path / "e.vtu").num_points == 0
    with pytest.raises(ValueError, match="pressure"):
        write_vtu(tmp_path / "b.vtu", np.zeros((3, 2)), {"pressure": np.zeros(2)})


def test_pvd_valid_after_every_frame(tmp_path):
    pvd = PvdWriter(tmp_path / "run.pvd")
    (tmp_path / "frames").mkdir()
    for i, t in enumerate([0.0, 0.1, 0.2]):
        frame = tmp_path / "frames" / f"p_{i}.vtu"
        write_vtu(frame, np.zeros((1, 2)), {}, time=t)
        pvd.add(t, frame)
        entries = read_pvd(tmp_path / "run.pvd")
        assert [e[0] for e in entries] == [0.0, 0.1, 0.2][: i + 1]
        assert all(p.is_file() for _, p in entries)
    ds = ET.parse(tmp_path / "run.pvd").getroot().findall("Collection/DataSet")
    assert [d.get("file") for d in ds] == ["frames/p_0.vtu", "frames/p_1.vtu", "frames/p_2.vtu"]
    assert not list(tmp_path.glob("*.tmp"))


def test_diagnostics_csv_header_and_rows(tmp_path):
    assert DIAGNOSTICS_COLUMNS == (
        "time", "dt", "max_speed", "courant", "ppe_iterations", "ppe_residual", "n_fluid",
        "n_solid", "n_wall", "n_dummy", "n_lost", "n_free_surface", "kinetic_energy", "potential_energy",
        "mean_n_over_n0")
    c = DiagnosticsCsv(tmp_path / "d.csv")
    row = {k: 1.5 for k in DIAGNOSTICS_COLUMNS}
    row["ppe_residual"] = float("nan")
    c.append(row)
    c.append({**row, "time": 2.0, "extra": "ignored"})
    rows = list(csv.DictReader(open(tmp_path / "d.csv")))
    assert len(rows) == 2 and rows[1]["time"] == "2.0" and rows[0]["ppe_residual"] == "nan"
    assert tuple(rows[0]) == DIAGNOSTICS_COLUMNS


def test_json(tmp_path):
    write_json(tmp_path / "r.json", {"a": [1, 2], "b": None})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": [1, 2], "b": None}


class StubSim:
    """What RunOutput needs from a demps.Simulation."""

    time = 0.0

    def __init__(self, n=5, dim=2):
        self.n, self.dim = n, dim

    def positions(self):
        return np.ones((self.n, self.dim)) * self.time

    def velocities(self):
        return np.full((self.n, self.dim), 2.0)

    def pressure(self):
        return np.arange(self.n, dtype=float)

    def n_over_n0(self):
        return np.ones(self.n)

    def kind(self):
        return np.zeros(self.n, dtype=np.uint8)

    def free_surface(self):
        return np.zeros(self.n, dtype=bool)

    def ids(self):
        return np.arange(self.n, dtype=np.int64)

    def density(self):
        return np.full(self.n, 1000.0)

    def material(self):
        return np.zeros(self.n, dtype=np.int32)


@pytest.mark.parametrize("dim", [2, 3])
def test_run_output_frames(tmp_path, dim):
    from demps.params import OUTPUT_FIELDS

    out = RunOutput(tmp_path / "run", OUTPUT_FIELDS)
    sim = StubSim(dim=dim)
    for t in (0.0, 0.5):
        sim.time = t
        out.write_frame(sim)
    entries = read_pvd(tmp_path / "run" / "particles.pvd")
    assert [t for t, _ in entries] == [0.0, 0.5]
    f = read_vtu(entries[1][1])
    assert f.time == 0.5 and set(f.point_data) == set(OUTPUT_FIELDS)
    assert f.point_data["velocity"].shape == (5, 3)
    np.testing.assert_array_equal(f.point_data["velocity"][:, :dim], 2.0)
    # a resume after the first frame: the second goes, from the .pvd too
    mark = {"frames": 1, "diagnostics.csv": out.csv.size}
    again = RunOutput(tmp_path / "run", OUTPUT_FIELDS, resume=mark)
    assert [p.name for p in (tmp_path / "run" / "frames").glob("particles_*.vtu")] == \
        ["particles_000000.vtu"]
    assert [t for t, _ in read_pvd(tmp_path / "run" / "particles.pvd")] == [0.0]
    assert again.frames == 1 and again.mark() == mark


def test_plot_frames(tmp_path):
    from demps.plot import plot_run, select_frames

    out = RunOutput(tmp_path / "run", ["velocity", "pressure", "kind"])
    sim = StubSim(n=7)
    for t in (0.0, 0.1, 0.2):
        sim.time = t
        out.write_frame(sim)
    for color in ("pressure", "speed", "kind"):
        pngs = plot_run(tmp_path / "run", color=color, frames="0,-1")
        assert [p.name for p in pngs] == [f"{color}_000000.png", f"{color}_000002.png"]
        assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert select_frames([1, 2, 3], "last") == [2]
    assert select_frames([1, 2, 3], "all") == [0, 1, 2]
    with pytest.raises(ValueError, match="frame 5 does not exist"):
        select_frames([1, 2, 3], "5")
    with pytest.raises(ValueError, match="expected all, last"):
        select_frames([1, 2, 3], "first")
