"""Output files: VTK XML frames (.vtu + .pvd) for ParaView, diagnostics.csv, run.json.

VTU layout (hand-written to avoid a dependency): an UnstructuredGrid with one
VTK_VERTEX cell per particle; every DataArray is ``format="binary"``: one
base64 stream of a UInt64 byte count followed by the little-endian data
(``header_type="UInt64"``, uncompressed), which ParaView/VTK read. Points
always have 3 components (2D gets z = 0) and so does velocity, so ParaView
shows vectors. The frame's time is stored as the field array TimeValue.

A run directory holds::

    particles.pvd         collection of frames with their times
    frames/particles_000000.vtu ...
    diagnostics.csv       one row per output time
    probes.csv            one row per step: time, each [[probes]] reading (cases with probes)
    bodies.csv            one row per rigid body and step (framework rigid)
    run.json              resolved case, versions, timing, status
    case.toml             copy of the case file, when there was one

Every frame, .pvd and JSON file is written to a temporary name and renamed
(demps.rundir.atomic_write), and the .pvd is rewritten after each frame, so
a killed run still leaves a readable series. The CSV files are appended to;
`RunOutput.mark` says how far every file has got (frames written, bytes of
each CSV), a checkpoint stores that mark, and a resume cuts every file back
to its checkpoint's mark (`RunOutput(resume=...)`), so that what a stopped
run wrote after its checkpoint (a half row included) is gone.
"""

from __future__ import annotations

import base64
import binascii
import csv
import io
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from .checkpoint import CheckpointError
from .rundir import TMP_SUFFIX, atomic_write, named_os_error
from .solid_metrics import SOLID_METRICS_COLUMNS

__all__ = ["VTK_VERTEX", "VTK_LINE", "write_vtu_lines", "DIAGNOSTICS_COLUMNS", "VtuFrame", "write_vtu", "read_vtu",
           "PvdWriter", "read_pvd", "DiagnosticsCsv", "write_json", "frame_arrays",
           "RunOutput"]

VTK_VERTEX = 1
VTK_LINE = 3

DIAGNOSTICS_COLUMNS = ("time", "dt", "max_speed", "courant", "ppe_iterations",
                       "ppe_residual", "n_fluid", "n_solid", "n_wall", "n_dummy", "n_lost", "n_free_surface",
                       "kinetic_energy", "potential_energy", "mean_n_over_n0")

_VTK_TYPES = {
    np.dtype("float32"): "Float32", np.dtype("float64"): "Float64",
    np.dtype("int8"): "Int8", np.dtype("int16"): "Int16", np.dtype("int32"): "Int32",
    np.dtype("int64"): "Int64", np.dtype("uint8"): "UInt8", np.dtype("uint16"): "UInt16",
    np.dtype("uint32"): "UInt32", np.dtype("uint64"): "UInt64",
}
_NUMPY_TYPES = {v: k for k, v in _VTK_TYPES.items()}


def _atomic_write(path: Path, data: str | bytes) -> None:
    atomic_write(path, data)


# --- VTU -------------------------------------------------------------------------

def _data_array(name: str, values: np.ndarray, indent: str) -> str:
    a = np.asarray(values)
    if a.dtype == np.bool_:
        a = a.astype(np.uint8)
    vtk_type = _VTK_TYPES[np.dtype(a.dtype.name)]
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    ncomp = a.shape[1] if a.ndim == 2 else 1
    raw = a.tobytes()
    payload = base64.b64encode(np.uint64(len(raw)).astype("<u8").tobytes() + raw).decode()
    # NumberOfTuples: VTK reads a field-data array without it as empty.
    return (f'{indent}<DataArray type="{vtk_type}" Name="{name}" NumberOfTuples="{len(a)}" '
            f'NumberOfComponents="{ncomp}" format="binary">{payload}</DataArray>\n')


def write_vtu(path: str | Path, points: np.ndarray, point_data: dict[str, np.ndarray],
              time: float | None = None) -> None:
    """Write particles as a .vtu file. points: (N, 2|3); point_data: name -> (N,) or (N, k)."""
    n = len(points)
    _write_grid(path, points, point_data, {}, np.arange(n, dtype=np.int64),
                np.full(n, VTK_VERTEX, dtype=np.uint8), 1, time)


def write_vtu_lines(path: str | Path, a: np.ndarray, b: np.ndarray,
                    cell_data: dict[str, np.ndarray], time: float | None = None) -> None:
    """Write one VTK line per row from a[k] to b[k] (the contact network);
    cell_data: name -> (K,) per line."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    k = len(a)
    dim = a.shape[1] if a.ndim == 2 else 2
    pts = np.empty((2 * k, dim))
    pts[0::2], pts[1::2] = a.reshape(k, dim), b.reshape(k, dim)
    _write_grid(path, pts, {}, cell_data, np.arange(2 * k, dtype=np.int64),
                np.full(k, VTK_LINE, dtype=np.uint8), 2, time)


def _write_grid(path, points, point_data, cell_data, connectivity, types, per_cell, time):
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim == 1 and len(pts) == 0:
        pts = pts.reshape(0, 3)
    n = len(pts)
    ncell = len(types)
    if pts.ndim != 2 or pts.shape[1] not in (1, 2, 3):
        raise ValueError(f"points must be (N, 2) or (N, 3), got {pts.shape}")
    if pts.shape[1] < 3:
        pts = np.hstack([pts, np.zeros((n, 3 - pts.shape[1]))])
    for name, v in point_data.items():
        if len(v) != n:
            raise ValueError(f"point array {name!r} has {len(v)} values for {n} points")
    for name, v in cell_data.items():
        if len(v) != ncell:
            raise ValueError(f"cell array {name!r} has {len(v)} values for {ncell} cells")
    parts = ['<?xml version="1.0"?>\n',
             '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
             'header_type="UInt64">\n', '  <UnstructuredGrid>\n']
    if time is not None:
        parts += ['    <FieldData>\n',
                  _data_array("TimeValue", np.array([time], dtype=np.float64), "      "),
                  '    </FieldData>\n']
    parts += [f'    <Piece NumberOfPoints="{n}" NumberOfCells="{ncell}">\n',
              '      <PointData>\n']
    parts += [_data_array(name, v, "        ") for name, v in point_data.items()]
    parts += ['      </PointData>\n']
    if cell_data:
        parts += ['      <CellData>\n']
        parts += [_data_array(name, v, "        ") for name, v in cell_data.items()]
        parts += ['      </CellData>\n']
    parts += ['      <Points>\n',
              _data_array("Points", pts, "        "), '      </Points>\n',
              '      <Cells>\n',
              _data_array("connectivity", connectivity, "        "),
              _data_array("offsets", np.arange(1, ncell + 1, dtype=np.int64) * per_cell,
                          "        "),
              _data_array("types", types, "        "),
              '      </Cells>\n', '    </Piece>\n', '  </UnstructuredGrid>\n',
              '</VTKFile>\n']
    _atomic_write(Path(path), "".join(parts))


@dataclass
class VtuFrame:
    points: np.ndarray                 # (N, 3)
    point_data: dict[str, np.ndarray] = field(default_factory=dict)
    time: float | None = None
    cells: dict[str, np.ndarray] = field(default_factory=dict)
    cell_data: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def num_points(self) -> int:
        return len(self.points)


def _read_array(el: ET.Element, header_dtype: np.dtype) -> np.ndarray:
    dtype = _NUMPY_TYPES[el.get("type")].newbyteorder("<")  # KeyError: unknown type
    fmt = el.get("format", "ascii")
    text = (el.text or "").strip()
    if fmt == "ascii":
        a = np.array(text.split(), dtype=dtype)
    elif fmt == "binary":
        raw = base64.b64decode(text)
        nbytes = int(np.frombuffer(raw[:header_dtype.itemsize], dtype=header_dtype)[0])
        body = raw[header_dtype.itemsize:header_dtype.itemsize + nbytes]
        if len(body) != nbytes:
            raise ValueError(f"DataArray {el.get('Name')!r}: truncated data")
        a = np.frombuffer(body, dtype=dtype)
    else:
        raise ValueError(f"DataArray format {fmt!r} is not supported by this reader")
    ncomp = int(el.get("NumberOfComponents", "1"))
    a = a.astype(dtype.newbyteorder("="))
    return a.reshape(-1, ncomp) if ncomp > 1 else a


def _parse_xml(path: str | Path) -> ET.Element:
    """The root of an XML file; a file cut short or not XML is a ValueError
    naming it (ElementTree's ParseError names neither file nor cause)."""
    try:
        return ET.parse(str(path)).getroot()
    except ET.ParseError as e:
        raise ValueError(f"{path}: not a complete XML file ({e}); was it cut short "
                         f"(a run killed while writing it)?") from None


def read_vtu(path: str | Path) -> VtuFrame:
    """Read a .vtu written by `write_vtu` (inline binary or ascii, uncompressed).
    Anything unreadable is a ValueError naming the file."""
    root = _parse_xml(path)
    try:
        return _vtu_frame(root, path)
    except (KeyError, AttributeError, TypeError, IndexError, binascii.Error) as e:
        # a missing element or attribute, an unknown type, bad base64
        raise ValueError(f"{path}: not a VTU file this reader understands ({e})") from None
    except ValueError as e:
        msg = str(e)
        raise ValueError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def _vtu_frame(root: ET.Element, path: str | Path) -> VtuFrame:
    if root.tag != "VTKFile" or root.get("type") != "UnstructuredGrid":
        raise ValueError(f"{path}: not a VTK UnstructuredGrid file")
    if root.get("compressor"):
        raise ValueError(f"{path}: compressed VTU files are not supported by this reader")
    if root.get("byte_order", "LittleEndian") != "LittleEndian":
        raise ValueError(f"{path}: big-endian VTU files are not supported by this reader")
    header_type = root.get("header_type", "UInt32")
    if header_type not in ("UInt32", "UInt64"):
        raise ValueError(f"{path}: unknown header_type {header_type!r}")
    header = np.dtype("<u4" if header_type == "UInt32" else "<u8")
    grid = root.find("UnstructuredGrid")
    piece = grid.find("Piece")
    frame = VtuFrame(points=_read_array(piece.find("Points/DataArray"), header))
    t = grid.find("FieldData/DataArray[@Name='TimeValue']")
    if t is not None:
        frame.time = float(_read_array(t, header)[0])
    for el in piece.findall("PointData/DataArray"):
        frame.point_data[el.get("Name")] = _read_array(el, header)
    for el in piece.findall("CellData/DataArray"):
        frame.cell_data[el.get("Name")] = _read_array(el, header)
    for el in piece.findall("Cells/DataArray"):
        frame.cells[el.get("Name")] = _read_array(el, header)
    n = int(piece.get("NumberOfPoints"))
    if frame.points.shape != (n, 3):
        raise ValueError(f"{path}: {frame.points.shape[0]} points, header says {n}")
    return frame


# --- PVD -------------------------------------------------------------------------

class PvdWriter:
    """A .pvd collection, rewritten in full after every added frame.

    keep: continue an existing collection, keeping its first `keep` frames
    (CheckpointError if it has fewer); the frame files of later ones are
    deleted. None: a new collection."""

    def __init__(self, path: str | Path, keep: int | None = None):
        self.path = Path(path)
        self.entries: list[tuple[float, str]] = []
        if keep is not None:
            old = read_pvd(self.path) if self.path.is_file() else []
            if len(old) < keep:
                raise CheckpointError(f"{self.path}: has {len(old)} frames, the checkpoint was "
                                      f"taken after {keep}: the run directory does not reach it")
            for t, f in old[:keep]:
                if not f.is_file():
                    raise CheckpointError(f"{f}: missing, the checkpoint was taken after it "
                                          f"was written")
                self.entries.append((t, os.path.relpath(f, self.path.parent).replace(os.sep, "/")))
            self.write()

    def truncate(self, keep: int) -> None:
        """Forget the frames after the first `keep` (their files are the
        caller's to delete)."""
        if len(self.entries) > keep:
            del self.entries[keep:]
            self.write()

    def add(self, time: float, file: str | Path) -> None:
        rel = os.path.relpath(Path(file), self.path.parent).replace(os.sep, "/")
        self.entries.append((float(time), rel))
        self.write()

    def write(self) -> None:
        lines = ['<?xml version="1.0"?>\n',
                 '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">\n',
                 '  <Collection>\n']
        lines += [f'    <DataSet timestep="{t!r}" group="" part="0" file="{f}"/>\n'
                  for t, f in self.entries]
        lines += ['  </Collection>\n', '</VTKFile>\n']
        _atomic_write(self.path, "".join(lines))


def read_pvd(path: str | Path) -> list[tuple[float, Path]]:
    """(time, absolute frame path) of each DataSet of a .pvd file."""
    path = Path(path)
    root = _parse_xml(path)
    try:
        return [(float(d.get("timestep")), path.parent / d.get("file"))
                for d in root.iter("DataSet")]
    except (TypeError, ValueError):
        raise ValueError(f"{path}: a DataSet without a numeric timestep or a file") from None


# --- CSV and JSON ------------------------------------------------------------------

class DiagnosticsCsv:
    """diagnostics.csv (and the other CSV files): the header on creation,
    then rows appended, each call's rows in one write.

    keep: continue an existing file cut back to its first `keep` bytes (the
    length a checkpoint recorded; CheckpointError if it is shorter or its
    header is not `columns`). None: a new file."""

    def __init__(self, path: str | Path, columns: Iterable[str] = DIAGNOSTICS_COLUMNS,
                 keep: int | None = None):
        self.path = Path(path)
        self.columns = tuple(columns)
        header = _csv_line(self.columns)
        if keep is None or keep == 0:
            atomic_write(self.path, header)
            return
        size = self.path.stat().st_size if self.path.is_file() else 0
        if size < keep:
            raise CheckpointError(f"{self.path}: holds {size} bytes, the checkpoint was taken "
                                  f"when it held {keep}: the run directory does not reach it")
        with open(self.path, "rb") as f:
            first = f.readline().decode("utf-8", "replace")
        if first != header:
            raise CheckpointError(f"{self.path}: its header is not the run's columns "
                                  f"({', '.join(self.columns)})")
        self.truncate(keep)

    @property
    def size(self) -> int:
        """Bytes written so far (what a checkpoint records)."""
        return self.path.stat().st_size

    def truncate(self, size: int) -> None:
        """Cut the file back to `size` bytes (rows written after a mark)."""
        try:
            os.truncate(self.path, size)
        except OSError as e:
            raise named_os_error(e, self.path) from None

    def _append(self, text: str) -> None:
        try:
            with open(self.path, "a", newline="", encoding="utf-8") as f:
                f.write(text)
        except OSError as e:
            raise named_os_error(e, self.path) from None

    def append(self, row: dict) -> None:
        self._append(_csv_line([_csv_value(row[c]) for c in self.columns]))

    def extend(self, rows: np.ndarray) -> None:
        """Append the rows of a 2D array (one value per column), at once."""
        rows = np.asarray(rows, dtype=np.float64)
        if rows.size == 0:
            return
        if rows.ndim != 2 or rows.shape[1] != len(self.columns):
            raise ValueError(f"{self.path.name}: rows of shape {rows.shape} for "
                             f"{len(self.columns)} columns")
        self._append("".join(_csv_line([_csv_value(float(x)) for x in r]) for r in rows))


def _csv_line(values) -> str:
    """One CSV row as the csv module writes it (\\r\\n ended)."""
    buf = io.StringIO()
    csv.writer(buf).writerow(values)
    return buf.getvalue()


def _csv_value(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)


def write_json(path: str | Path, data: dict) -> None:
    _atomic_write(Path(path), json.dumps(data, indent=2, allow_nan=True) + "\n")


# --- a run directory -------------------------------------------------------------

def frame_arrays(sim, fields: Iterable[str]) -> dict[str, np.ndarray]:
    """The point arrays of one frame of a `demps.Simulation`, by output field name."""
    out: dict[str, np.ndarray] = {}
    for name in fields:
        if name == "velocity":
            v = sim.velocities()
            out[name] = np.hstack([v, np.zeros((len(v), 3 - v.shape[1]))]) if v.shape[1] < 3 else v
        elif name == "pressure":
            out[name] = sim.pressure()
        elif name == "number_density":
            out[name] = sim.n_over_n0()
        elif name == "kind":
            out[name] = sim.kind().astype(np.uint8)
        elif name == "free_surface":
            out[name] = sim.free_surface().astype(np.uint8)
        elif name == "id":
            out[name] = sim.ids()
        elif name == "density":
            out[name] = sim.density()
        elif name == "material":
            out[name] = sim.material().astype(np.int32)
        else:
            raise ValueError(f"unknown output field {name!r}")
    return out


class RunOutput:
    """Everything a run writes into its output directory."""

    FRAME_DIR = "frames"
    PVD_NAME = "particles.pvd"

    CONTACTS_PVD = "contacts.pvd"
    DIAGNOSTICS_CSV = "diagnostics.csv"
    SOLID_CSV = "solid_metrics.csv"
    BROKEN_CSV = "broken_bonds.csv"
    BROKEN_COLUMNS = ("time", "id_a", "id_b", "tension", "x", "y", "z")
    PROBES_CSV = "probes.csv"
    BODIES_CSV = "bodies.csv"
    _FRAME = re.compile(r"^(particles|contacts)_(\d{6})\.vtu$")

    def __init__(self, out_dir: str | Path, fields: Iterable[str],
                 columns: Iterable[str] = DIAGNOSTICS_COLUMNS, contacts: bool = False,
                 solids: bool = False, resume: dict | None = None, grains: bool = False,
                 probes: Iterable[str] = (), bodies: Iterable[str] = ()):
        """contacts: write the DEM's contact frames and broken_bonds.csv;
        solids: solid_metrics.csv; grains: the frames of a dry DEM run (its
        own points and arrays: `sim.frame_points`, `sim.frame_arrays`);
        probes, bodies: the columns of probes.csv and bodies.csv (empty:
        the file is not written), one row per step.
        resume: the `mark` a checkpoint recorded: every file is cut back to
        it (frames after it, and temporaries of writes a kill cut short,
        deleted), and the run continues from there. None: a new run (the
        directory holds no output of another: demps.runner sees to that)."""
        self.dir = Path(out_dir)
        self.fields = tuple(fields)
        self.grains = grains
        self.frame_dir = self.dir / self.FRAME_DIR
        self.frame_dir.mkdir(parents=True, exist_ok=True)
        mark = resume
        keep = None if mark is None else int(mark.get("frames", 0))

        def csv_file(name: str, cols) -> DiagnosticsCsv:
            return DiagnosticsCsv(self.dir / name, cols,
                                  None if mark is None else int(mark.get(name, 0)))

        self.pvd = PvdWriter(self.dir / self.PVD_NAME, keep)
        self.csv = csv_file(self.DIAGNOSTICS_CSV, columns)
        self.contacts_pvd = PvdWriter(self.dir / self.CONTACTS_PVD, keep) if contacts else None
        self.broken = csv_file(self.BROKEN_CSV, self.BROKEN_COLUMNS) if contacts else None
        self.solid_csv = csv_file(self.SOLID_CSV, SOLID_METRICS_COLUMNS) if solids else None
        self.probes_csv = csv_file(self.PROBES_CSV, probes) if tuple(probes) else None
        self.bodies_csv = csv_file(self.BODIES_CSV, bodies) if tuple(bodies) else None
        self.frames = len(self.pvd.entries)
        if mark is not None:
            self._drop_frames_from(self.frames, temporaries=True)

    def _csv_files(self) -> list[DiagnosticsCsv]:
        return [c for c in (self.csv, self.broken, self.solid_csv, self.probes_csv,
                            self.bodies_csv) if c is not None]

    def mark(self) -> dict:
        """How far the output has got: frames written and the bytes of each
        CSV file (what a checkpoint records, `rollback` and a resume return to)."""
        return {"frames": self.frames, **{c.path.name: c.size for c in self._csv_files()}}

    def rollback(self, mark: dict) -> None:
        """Undo what was written after `mark` (an output time's files that
        could not all be written): its frames and the CSV rows after it."""
        for c in self._csv_files():
            if c.path.name in mark and c.size > mark[c.path.name]:
                c.truncate(int(mark[c.path.name]))
        keep = int(mark["frames"])
        for pvd in (self.pvd, self.contacts_pvd):
            if pvd is not None:
                pvd.truncate(keep)
        self._drop_frames_from(keep, temporaries=True)
        self.frames = keep

    def _drop_frames_from(self, first: int, temporaries: bool) -> None:
        """Delete the frame files numbered `first` and later (demps's names
        only) and, if asked, the .tmp files of frame writes cut short."""
        for p in self.frame_dir.iterdir():
            name = p.name
            tmp = name.endswith(TMP_SUFFIX)
            m = self._FRAME.match(name[:-len(TMP_SUFFIX)] if tmp else name)
            if m and p.is_file() and ((tmp and temporaries) or int(m.group(2)) >= first):
                p.unlink(missing_ok=True)
        for name in (self.PVD_NAME, self.CONTACTS_PVD):
            (self.dir / (name + TMP_SUFFIX)).unlink(missing_ok=True)

    def write_probes(self, rows: np.ndarray) -> None:
        """Rows of probes.csv (time, then each probe's reading; nan: dry)."""
        if self.probes_csv is not None:
            self.probes_csv.extend(rows)

    def write_bodies(self, rows: np.ndarray) -> None:
        """Rows of bodies.csv (`demps.simulation.body_columns`)."""
        if self.bodies_csv is not None:
            self.bodies_csv.extend(rows)

    def write_solid_metrics(self, sim) -> dict | None:
        """One row of solid_metrics.csv (runs with a solid phase)."""
        if self.solid_csv is None:
            return None
        row = sim.solid_metrics()
        self.solid_csv.append(row)
        return row

    def has_frame_at(self, time: float) -> bool:
        return any(abs(t - time) <= 1e-12 * max(1.0, abs(time)) for t, _ in self.pvd.entries)

    def write_output_time(self, sim) -> None:
        """The frame, the diagnostics row and the solid metrics row of the
        time `sim` stands at: all of them or, if one cannot be written (a
        full disk), none (the error propagates)."""
        before = self.mark()
        try:
            self.write_frame(sim)
            self.write_diagnostics(sim.diagnostics())
            self.write_solid_metrics(sim)
        except BaseException:
            try:
                self.rollback(before)
            except OSError:
                pass  # the first error says what went wrong
            raise

    def write_frame(self, sim) -> Path:
        """The particle frame (and, for a DEM run, the contact network)."""
        path = self.frame_dir / f"particles_{self.frames:06d}.vtu"
        if self.grains:
            write_vtu(path, sim.frame_points(), sim.frame_arrays(self.fields), time=sim.time)
        else:
            write_vtu(path, sim.positions(), frame_arrays(sim, self.fields), time=sim.time)
        self.pvd.add(sim.time, path)
        if self.contacts_pvd is not None:
            c = sim.contacts()
            cpath = self.frame_dir / f"contacts_{self.frames:06d}.vtu"
            write_vtu_lines(cpath, c["a"], c["b"], {
                "normal_force": c["normal_force"], "tangential_force": c["tangential_force"],
                "bonded": c["bonded"].astype(np.uint8), "with_wall": c["with_wall"].astype(np.uint8),
                "id_a": c["ids"][:, 0].astype(np.int64), "id_b": c["ids"][:, 1].astype(np.int64),
            }, time=sim.time)
            self.contacts_pvd.add(sim.time, cpath)
        self.frames += 1
        return path

    def write_broken(self, broken: dict) -> int:
        """Append bonds broken since the last call (from `take_broken`)."""
        if self.broken is None:
            return 0
        pos = np.asarray(broken["position"])
        for k in range(len(broken["time"])):
            xyz = list(pos[k]) + [0.0] * (3 - pos.shape[1])
            self.broken.append({"time": float(broken["time"][k]),
                                "id_a": int(broken["id_a"][k]), "id_b": int(broken["id_b"][k]),
                                "tension": float(broken["tension"][k]),
                                "x": float(xyz[0]), "y": float(xyz[1]), "z": float(xyz[2])})
        return len(broken["time"])

    def write_diagnostics(self, diag: dict) -> None:
        self.csv.append(diag)

    def write_run_json(self, info: dict) -> None:
        write_json(self.dir / "run.json", info)
