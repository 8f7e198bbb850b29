"""Output writers: the .vtu parses back (independently of our reader, by the
VTK file-format spec with numpy and zlib, and in VTK's own reader), the .pvd
lists every frame after each write, the walls go to the static file once,
diagnostics.csv has the documented header."""

import csv
import json
import sys
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

from demps.output import (DIAGNOSTICS_COLUMNS, STATIC_FRAME, DiagnosticsCsv,  # noqa: E402
                          PvdWriter, RunOutput, read_pvd, read_pvd_static, read_vtu,
                          write_json, write_vtu)


def parse(path):
    """(XML root, appended bytes) of a VTK XML file with raw appended data,
    split by hand: the XML up to <AppendedData>, the bytes after its '_'."""
    data = Path(path).read_bytes()
    at = data.index(b"<AppendedData")
    assert b'encoding="raw"' in data[at:data.index(b">", at)]
    start = data.index(b"_", at) + 1
    end = data.rindex(b"</AppendedData>")
    return ET.fromstring(data[:at] + b"</VTKFile>"), data[start:end]


def decode(el, appended, compressed=True):
    """Decode one appended DataArray by the VTK file-format spec: at its
    offset, UInt64 [blocks, block size, last block size, compressed sizes...]
    then each block's zlib stream (compressed), or a UInt64 byte count then
    the data (raw)."""
    assert el.get("format") == "appended"
    at = int(el.get("offset"))
    if compressed:
        nb, bs, last = np.frombuffer(appended[at:at + 24], dtype="<u8")
        sizes = np.frombuffer(appended[at + 24:at + 24 + 8 * int(nb)], dtype="<u8")
        at += 24 + 8 * int(nb)
        raw = b""
        for k, size in enumerate(sizes):
            block = zlib.decompress(appended[at:at + int(size)])
            assert len(block) == (last if k == nb - 1 else bs)
            raw += block
            at += int(size)
    else:
        (nbytes,) = np.frombuffer(appended[at:at + 8], dtype="<u8")
        raw = appended[at + 8:at + 8 + int(nbytes)]
    dtype = {"Float64": "<f8", "Int64": "<i8", "UInt8": "u1", "Int32": "<i4"}[el.get("type")]
    a = np.frombuffer(raw, dtype=dtype)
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


@pytest.mark.parametrize("compress", [True, False])
def test_vtu_decodes_by_the_spec(tmp_path, compress):
    pts, data = frame_2d()
    f = tmp_path / "f.vtu"
    write_vtu(f, pts, data, time=0.25, compress=compress)
    root, appended = parse(f)

    def decode(el):
        return decode_spec(el, appended, compress)

    assert root.tag == "VTKFile" and root.get("type") == "UnstructuredGrid"
    assert root.get("header_type") == "UInt64" and root.get("byte_order") == "LittleEndian"
    assert root.get("compressor") == ("vtkZLibDataCompressor" if compress else None)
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


decode_spec = decode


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


class TankSim(StubSim):
    """A moving state on a tank's lattice: `n` fluid particles (lattice
    plus noise, random velocities and pressures), walls and dummies that
    stay put; kind as the core reports it."""

    def __init__(self, n_fluid=8192, n_wall=3616, seed=1):
        rng = np.random.default_rng(seed)
        self.n, self.dim = n_fluid + n_wall, 2
        side = int(np.ceil(np.sqrt(n_fluid)))
        i = np.arange(n_fluid)
        lattice = np.stack([i % side, i // side], axis=1) * 0.003125
        walls = np.stack([np.arange(n_wall) * 0.003125, np.full(n_wall, -0.01)], axis=1)
        self.x = np.vstack([lattice + 1e-4 * rng.standard_normal((n_fluid, 2)), walls])
        self.v = np.vstack([rng.standard_normal((n_fluid, 2)), np.zeros((n_wall, 2))])
        self.p = np.concatenate([rng.random(n_fluid) * 4e3, rng.random(n_wall) * 4e3])
        self.k = np.concatenate([np.zeros(n_fluid, np.uint8), np.where(
            np.arange(n_wall) % 4 == 0, 1, 2).astype(np.uint8)])

    def positions(self):
        return self.x + self.time * self.v * (self.k == 0)[:, None]

    def velocities(self):
        return self.v

    def pressure(self):
        return self.p

    def kind(self):
        return self.k

    def n_over_n0(self):
        return 1 + 0.01 * np.sin(np.arange(self.n))


FIELDS = ("velocity", "pressure", "number_density", "kind", "free_surface", "id")


def test_walls_once_static_file_and_round_trip(tmp_path):
    out = RunOutput(tmp_path / "run", FIELDS)
    sim = TankSim(n_fluid=50, n_wall=20)
    frames = []
    for t in (0.0, 0.1, 0.2):
        sim.time = t
        frames.append(out.write_frame(sim))
    static = tmp_path / "run" / "frames" / STATIC_FRAME
    assert static.is_file()
    assert read_pvd_static(tmp_path / "run" / "particles.pvd") == static
    ds = ET.parse(tmp_path / "run" / "particles.pvd").getroot().findall("Collection/DataSet")
    # each timestep names its frame (part 0) and the one static file (part 1)
    assert [(d.get("timestep"), d.get("part")) for d in ds] == [
        (t, part) for t in ("0.0", "0.1", "0.2") for part in ("0", "1")]
    assert {d.get("file") for d in ds if d.get("part") == "1"} == {"frames/" + STATIC_FRAME}
    assert [t for t, _ in read_pvd(tmp_path / "run" / "particles.pvd")] == [0.0, 0.1, 0.2]
    root, _ = parse(frames[1])
    assert root.find("UnstructuredGrid/Piece").get("NumberOfPoints") == "50"  # walls left out
    f = read_vtu(frames[2])  # the static particles appended
    assert f.num_points == 70 and f.time == 0.2
    order = np.argsort(f.point_data["id"])
    np.testing.assert_array_equal(f.points[order, :2], sim.positions())
    np.testing.assert_array_equal(f.point_data["pressure"][order], sim.pressure())
    np.testing.assert_array_equal(f.point_data["kind"][order], sim.kind())
    assert read_vtu(frames[2], static=False).num_points == 50
    # a resume to frame 1 keeps the static file; to frame 0 drops it too
    mark = {"frames": 1, "diagnostics.csv": out.csv.size}
    RunOutput(tmp_path / "run", FIELDS, resume=mark)
    assert static.is_file() and read_pvd_static(tmp_path / "run" / "particles.pvd") == static
    RunOutput(tmp_path / "run", FIELDS, resume={"frames": 0, "diagnostics.csv": out.csv.size})
    assert not static.exists() and read_pvd_static(tmp_path / "run" / "particles.pvd") is None


def test_walls_every_frame(tmp_path):
    out = RunOutput(tmp_path / "run", FIELDS, static_walls=False, compress=False)
    sim = TankSim(n_fluid=30, n_wall=10)
    path = out.write_frame(sim)
    assert not (tmp_path / "run" / "frames" / STATIC_FRAME).exists()
    root, _ = parse(path)
    assert root.get("compressor") is None
    assert read_vtu(path).num_points == 40


def test_frame_three_times_smaller_at_12k_particles(tmp_path):
    """At the issue's 12k particles (8 192 moving, 3 616 walls and dummies,
    the dam break at l0 = a/64), the default frame is at most a third of the
    inline base64 frame of before: its raw data plus a third (base64), as
    the uncompressed every-frame file here holds the same raw data. The
    real dam break measured 1 434 575 -> 410 249 bytes (benchmarks/frame_size.py)."""
    sim = TankSim()
    sim.time = 0.05
    raw = RunOutput(tmp_path / "raw", FIELDS, compress=False, static_walls=False)
    lean = RunOutput(tmp_path / "lean", FIELDS)
    before = raw.write_frame(sim).stat().st_size * 4 / 3
    after = lean.write_frame(sim).stat().st_size
    assert after * 3 <= before, (after, before)
    a, b = read_vtu(tmp_path / "raw" / "frames" / "particles_000000.vtu"), \
        read_vtu(tmp_path / "lean" / "frames" / "particles_000000.vtu")
    ia, ib = np.argsort(a.point_data["id"]), np.argsort(b.point_data["id"])
    np.testing.assert_array_equal(a.points[ia], b.points[ib])  # lossless
    for k in FIELDS:
        np.testing.assert_array_equal(a.point_data[k][ia], b.point_data[k][ib])


def test_compressed_frames_open_in_vtk(tmp_path):
    vtk = pytest.importorskip("vtk")
    out = RunOutput(tmp_path / "run", FIELDS)
    sim = TankSim(n_fluid=200, n_wall=60)
    sim.time = 0.3
    path = out.write_frame(sim)
    for f, n in ((path, 200), (tmp_path / "run" / "frames" / STATIC_FRAME, 60)):
        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(str(f))
        r.Update()
        g = r.GetOutput()
        assert g.GetNumberOfPoints() == n and g.GetNumberOfCells() == n
        mine = read_vtu(f, static=False)
        p = g.GetPointData().GetArray("pressure")
        np.testing.assert_array_equal([p.GetValue(i) for i in range(n)],
                                      mine.point_data["pressure"])
        pts = g.GetPoints()
        np.testing.assert_array_equal([pts.GetPoint(i) for i in range(n)], mine.points)
        assert g.GetFieldData().GetArray("TimeValue").GetValue(0) == 0.3
    write_vtu(tmp_path / "empty.vtu", np.zeros((0, 2)), {"pressure": np.zeros(0)})
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(tmp_path / "empty.vtu"))
    r.Update()
    assert r.GetOutput().GetNumberOfPoints() == 0
