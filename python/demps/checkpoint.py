"""Checkpoints: the complete state of a run in one file (HDF5, or packed).

A run directory keeps them in ``checkpoints/``::

    checkpoints/step_00001200.ckpt         at an output time (packed layout, below)
    checkpoints/step_00001234.h5           periodic, at the end, on Ctrl-C
    checkpoints/failure_step_00001234.h5   the state in which a run failed

Layout of a file (open it with h5py to inspect a run)::

    /            attrs: format, format_version, demps_version, core_version,
                        kind (output | periodic | end | interrupt | failure),
                        time, step, dt, dim, framework, num_particles,
                        created, case_source, fingerprint, checksum
    /case        the resolved case as JSON (the run is rebuilt from it)
    /state/...   the core's state arrays (demps_core::state): particles,
                 DEM grains and contact histories, rigid bodies, clock,
                 and the kept AMG hierarchy's schedule with the matrix
                 it was built from (ppe.amg.*)
    /front       attrs: counters the Python side keeps (broken bonds so far,
                 the last step's statistics)
    /run         attrs: end time asked for, steps, PPE totals, wall time,
                 frames written (so a resumed run's run.json continues)
    /outputs     attrs: what the run directory held when the checkpoint was
                 taken: `frames`, and the length in bytes of each CSV file
                 the run appends to (a resume cuts them back to it)

The checkpoints at output times (kind `output`), being many, are written in
a packed layout instead, `step_XXXXXXXX.ckpt`, several times faster than
h5py writes the HDF5 one: the bytes ``DEMPS-CHECKPOINT\n``, one line of JSON
(`attrs`: every attribute above; `front`, `run`, `outputs`: the groups;
`arrays`: each state array's name, dtype, shape and byte offset;
`case_bytes`, `state_bytes`), the case JSON, then the state arrays back to
back. `read_checkpoint` reads either.

A run is resumed by rebuilding it from /case and giving it /state: nothing
else enters the next step, so the resumed run repeats the uninterrupted one
bit for bit. Every file is written under a temporary name and then renamed
(those not at output times flushed to the disk first), so a kill at any
instant leaves the previous checkpoint complete and readable.

Verified on reading (format_version 2):

* `checksum`: SHA-256 of the contents (the attributes above but `checksum`
  itself, /case, every /state array's name, type, shape and bytes,
  /front, /run, /outputs): a file damaged on disk is refused, naming it.
* `fingerprint`: SHA-256 of the resolved case without what a resume may
  change (time.end, output.directory, [checkpoint]): `demps resume`
  refuses a checkpoint whose fingerprint is not the run directory's
  (run.json), saying how the two cases differ.

Files of format_version 1 (no checksum) are refused: they cannot be
verified.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ._version import __version__
from .native import core_version
from .rundir import TMP_SUFFIX, named_os_error

__all__ = ["CHECKPOINT_DIR", "FORMAT", "FORMAT_VERSION", "Checkpoint", "CheckpointError",
           "write_checkpoint", "read_checkpoint", "list_checkpoints", "latest_checkpoint", "step_of",
           "prune_checkpoints", "Checkpointer", "case_fingerprint", "case_differences"]

CHECKPOINT_DIR = "checkpoints"
FORMAT = "demps-checkpoint"
FORMAT_VERSION = 2
_NAME = re.compile(r"^(failure_)?step_(\d+)\.(h5|ckpt)$")
#: first bytes of a checkpoint in the packed layout
PACKED_MAGIC = b"DEMPS-CHECKPOINT\n"


class CheckpointError(ValueError):
    """A file that is not a readable demps checkpoint (names file and why)."""


@dataclass
class Checkpoint:
    path: Path
    kind: str
    time: float
    step: int
    case: dict
    case_source: str
    state: dict[str, np.ndarray]
    front: dict
    run: dict
    attrs: dict
    #: /outputs: frames and CSV lengths of the run directory at this state
    outputs: dict

    @property
    def fingerprint(self) -> str:
        return str(self.attrs.get("fingerprint", ""))


#: Keys of the resolved case that a resume may change or that do not enter
#: the run's results: they are left out of its fingerprint.
_NOT_FINGERPRINTED = (("time", "end"), ("output", "directory"), ("checkpoint", None))


def _fingerprinted(case: dict) -> dict:
    c = json.loads(json.dumps(case))  # a deep copy of plain values
    for section, key in _NOT_FINGERPRINTED:
        if key is None:
            c.pop(section, None)
        elif isinstance(c.get(section), dict):
            c[section].pop(key, None)
    return c


def case_fingerprint(case: dict) -> str:
    """SHA-256 (hex) of a resolved case (`Case.resolved()`) without what a
    resume may change: two runs with the same fingerprint are one run."""
    text = json.dumps(_fingerprinted(case), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def case_differences(a: dict, b: dict, limit: int = 4) -> list[str]:
    """The dotted keys in which two resolved cases differ (fingerprinted
    keys only), at most `limit` of them."""
    fa, fb = _flatten(_fingerprinted(a)), _flatten(_fingerprinted(b))
    keys = sorted(k for k in set(fa) | set(fb) if fa.get(k, "<none>") != fb.get(k, "<none>"))
    return keys[:limit] + ([f"{len(keys) - limit} more"] if len(keys) > limit else [])


def _flatten(d, prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    else:
        out[prefix] = json.dumps(d, sort_keys=True, allow_nan=True)
    return out


def _h5py():
    # Imported when a checkpoint is read or written, not with the package:
    # h5py is slow to import and `demps --help` or `demps info` need none.
    import h5py

    return h5py


def checkpoint_path(run_dir: str | Path, step: int, failure: bool = False,
                    packed: bool = False) -> Path:
    name = f"{'failure_' if failure else ''}step_{int(step):08d}.{'ckpt' if packed else 'h5'}"
    return Path(run_dir) / CHECKPOINT_DIR / name


def _fsync_dir(d: Path) -> None:
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_checkpoint(run_dir: str | Path, sim, *, kind: str, run: dict,
                     outputs: dict | None = None, fsync: bool = True, packed: bool = False,
                     fingerprint: str | None = None) -> Path:
    """Write the state of `sim` (a demps.Simulation or DemSimulation) into
    run_dir/checkpoints; returns the file. `run`: the run counters;
    `outputs`: what the run directory holds at this state (RunOutput.mark);
    fsync: flush the file to the disk before it replaces anything (a kill
    of the process needs none, a crash of the machine does); packed: the
    fast layout, step_XXXXXXXX.ckpt (see the module's docstring);
    fingerprint: the case's, if the caller has it already."""
    path = checkpoint_path(run_dir, sim.step_count, failure=kind == "failure", packed=packed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + TMP_SUFFIX)
    try:
        contents = _contents(sim, kind, sim.state(), run, outputs or {}, fingerprint)
        if packed:
            _write_packed(tmp, *contents)
        else:
            _write_hdf5(_h5py(), tmp, *contents)
        if fsync:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        try:
            tmp.unlink(missing_ok=True)  # a write that failed leaves nothing behind
        except OSError:
            pass
        if isinstance(e, OSError):
            raise named_os_error(e, path) from None
        raise
    if fsync:
        _fsync_dir(path.parent)
    return path


def _attr_value(v):
    """A value as it is stored as an HDF5 attribute (None as ""), so that the
    checksum of what is written is the checksum of what is read back."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    return v


def _checksum(attrs: dict, case_json: str, state: dict, front: dict, run: dict,
              outputs: dict) -> str:
    h = hashlib.sha256()

    def part(tag: str, d: dict) -> None:
        plain = {k: _plain(v) for k, v in d.items() if k != "checksum"}
        h.update(f"{tag}:{json.dumps(plain, sort_keys=True, allow_nan=True)}\n".encode())

    part("attrs", attrs)
    h.update(b"case:" + case_json.encode() + b"\n")
    for name in sorted(state):
        a = np.asarray(state[name])
        h.update(f"state:{name}:{a.dtype.str}:{a.shape}\n".encode())
        h.update(a.tobytes())  # C order, whatever the array's layout
    part("front", front)
    part("run", run)
    part("outputs", outputs)
    return h.hexdigest()


def _contents(sim, kind: str, state: dict, run: dict, outputs: dict,
              fingerprint: str | None) -> tuple[dict, str, dict, dict, dict, dict]:
    """(attrs with their checksum, case JSON, state arrays, front, run,
    outputs): what either layout stores."""
    resolved = sim.case.resolved()
    attrs = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "demps_version": __version__,
        "core_version": core_version() or "", "kind": kind, "time": float(sim.time),
        "step": int(sim.step_count), "dt": float(sim.dt), "dim": int(sim.case.dim),
        "framework": sim.case.framework, "num_particles": int(sim.num_particles),
        "created": datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds"),
        "case_source": str(sim.case.source),
        "fingerprint": fingerprint or case_fingerprint(resolved),
    }
    case_json = json.dumps(resolved)
    core = {k: np.asarray(v) for k, v in state["core"].items()}
    for k, a in core.items():
        if a.dtype.kind not in "biuf":  # bytes of objects would be addresses
            raise TypeError(f"state array {k}: dtype {a.dtype} is not a number type")
    front = {k: _attr_value(v) for k, v in state["front"].items()}
    run = {k: _attr_value(v) for k, v in run.items()}
    outputs = {k: _attr_value(v) for k, v in outputs.items()}
    attrs["checksum"] = _checksum(attrs, case_json, core, front, run, outputs)
    return attrs, case_json, core, front, run, outputs


def _write_hdf5(h5py, tmp: Path, attrs: dict, case_json: str, core: dict, front: dict,
                run: dict, outputs: dict) -> None:
    with h5py.File(tmp, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        f["case"] = case_json
        g = f.create_group("state")
        for name, arr in core.items():
            g.create_dataset(name, data=arr)
        for group, d in (("front", front), ("run", run), ("outputs", outputs)):
            gr = f.create_group(group)
            for k, v in d.items():
                gr.attrs[k] = v


def _write_packed(tmp: Path, attrs: dict, case_json: str, core: dict, front: dict, run: dict,
                  outputs: dict) -> None:
    """The packed layout: PACKED_MAGIC, one line of JSON (every attribute and
    group of the HDF5 layout, and `arrays`: each state array's name, dtype,
    shape and byte offset, `case_bytes`), the case JSON, then the state
    arrays back to back. One write of one file, no HDF5 object to make:
    what makes a checkpoint at every output time cheap."""
    index, offset = [], 0
    for name, a in core.items():
        index.append([name, a.dtype.str, list(a.shape), offset])
        offset += a.nbytes
    case_bytes = case_json.encode()
    header = {"attrs": {k: _plain(v) for k, v in attrs.items()}, "front": front, "run": run,
              "outputs": outputs, "arrays": index, "case_bytes": len(case_bytes),
              "state_bytes": offset}
    with open(tmp, "wb") as f:
        f.write(PACKED_MAGIC + json.dumps(header, allow_nan=True).encode() + b"\n" + case_bytes)
        for a in core.values():
            f.write(a.tobytes())


def _read_packed(path: Path) -> tuple[dict, str, dict, dict]:
    """(attrs, case JSON, state, groups) of a file in the packed layout."""
    with open(path, "rb") as f:
        if f.read(len(PACKED_MAGIC)) != PACKED_MAGIC:
            raise ValueError("not a packed checkpoint")
        header = json.loads(f.readline())
        case_json = f.read(int(header["case_bytes"])).decode()
        blob = f.read()
    if len(blob) != int(header["state_bytes"]):
        raise ValueError(f"the state has {len(blob)} bytes, the header says "
                         f"{header['state_bytes']} (a file cut short)")
    state = {}
    for name, dtype, shape, off in header["arrays"]:
        dt = np.dtype(dtype)
        n = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
        state[name] = np.frombuffer(blob, dtype=dt, count=n // dt.itemsize,
                                    offset=off).reshape(tuple(shape)).copy()
    groups = {g: dict(header.get(g, {})) for g in ("front", "run", "outputs")}
    return dict(header["attrs"]), case_json, state, groups


def _is_packed(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(len(PACKED_MAGIC)) == PACKED_MAGIC
    except OSError:
        return False


def _check_version(path: Path, a: dict, verify: bool) -> None:
    if a.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a demps checkpoint (no format = {FORMAT!r})")
    version = int(a.get("format_version", -1))
    if version > FORMAT_VERSION:
        raise CheckpointError(f"{path}: format_version {a['format_version']} is newer "
                              f"than this demps reads ({FORMAT_VERSION})")
    if version < 2 and verify:
        raise CheckpointError(
            f"{path}: written by an older demps (format_version {version}) without "
            f"a checksum, so it cannot be verified; start the run again with "
            f"`demps run --force`")


def _read_hdf5(path: Path, verify: bool) -> tuple[dict, str, dict, dict]:
    with _h5py().File(path, "r") as f:
        a = {k: _plain(v) for k, v in f.attrs.items()}
        _check_version(path, a, verify)
        case_json = f["case"][()]
        case_json = case_json.decode() if isinstance(case_json, bytes) else str(case_json)
        state = {k: np.array(v[()]) for k, v in f["state"].items()}
        groups = {g: ({k: _plain(v) for k, v in f[g].attrs.items()} if g in f else {})
                  for g in ("front", "run", "outputs")}
    return a, case_json, state, groups


def read_checkpoint(path: str | Path, *, verify: bool = True) -> Checkpoint:
    """Read a checkpoint of either layout; CheckpointError if it is not
    one, or (verify) if its contents do not match its checksum."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "no such checkpoint", str(path))
    try:
        if _is_packed(path):
            a, case_json, state, groups = _read_packed(path)
            _check_version(path, a, verify)
        else:
            a, case_json, state, groups = _read_hdf5(path, verify)
        case = json.loads(case_json)
        if not isinstance(case, dict):
            raise ValueError("/case is not a table")
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as e:
        raise CheckpointError(f"{path}: unreadable checkpoint ({_what(e)})") from None
    attrs = {k: _plain(v) for k, v in a.items()}
    if verify:
        want = str(attrs.get("checksum", ""))
        got = _checksum(attrs, case_json, state, groups["front"], groups["run"],
                        groups["outputs"])
        if got != want:
            raise CheckpointError(f"{path}: damaged: its contents do not match their checksum "
                                  f"(sha256 {got[:12]}..., stored {want[:12] or 'none'})")
    try:
        return Checkpoint(path=path, kind=str(attrs["kind"]), time=float(attrs["time"]),
                          step=int(attrs["step"]), case=case,
                          case_source=str(attrs.get("case_source", "")),
                          state=state, front=groups["front"], run=groups["run"], attrs=attrs,
                          outputs=groups["outputs"])
    except (KeyError, ValueError, TypeError) as e:
        raise CheckpointError(f"{path}: unreadable checkpoint ({_what(e)})") from None


def _plain(v):
    """An HDF5 attribute as a plain Python value."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, bytes):
        return v.decode()
    return v


def step_of(path: str | Path) -> int:
    """The step number in a checkpoint's file name."""
    m = _NAME.match(Path(path).name)
    if m is None:
        raise CheckpointError(f"{path}: not a checkpoint file name (step_XXXXXXXX.h5 or .ckpt)")
    return int(m.group(2))


def list_checkpoints(run_dir: str | Path, failures: bool = False) -> list[Path]:
    """Complete checkpoints of a run, oldest first (failure ones if asked)."""
    d = Path(run_dir) / CHECKPOINT_DIR
    if not d.is_dir():
        return []
    found = []
    for p in d.iterdir():
        m = _NAME.match(p.name)
        if m and p.is_file() and bool(m.group(1)) == failures:
            found.append((int(m.group(2)), p))
    return [p for _, p in sorted(found)]


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest checkpoint a run can be resumed from (failures excluded)."""
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def prune_checkpoints(run_dir: str | Path, keep: int) -> None:
    """Delete all but the `keep` newest resumable checkpoints, and the
    temporary files of writes that a kill cut short."""
    for p in list_checkpoints(run_dir)[:-keep]:
        p.unlink(missing_ok=True)
    for p in (Path(run_dir) / CHECKPOINT_DIR).glob("*" + TMP_SUFFIX):
        if _NAME.match(p.name[:-len(TMP_SUFFIX)]):
            p.unlink(missing_ok=True)


class Checkpointer:
    """When the run loop writes a checkpoint ([checkpoint] of the case):
    at every output time (`at_outputs`), every `every_steps` steps, every
    `every_wall_seconds` of wall time; the newest `keep` are kept."""

    def __init__(self, run_dir: Path, settings, wall_clock, step0: int):
        self.run_dir = Path(run_dir)
        self.every_steps = int(settings.every_steps)
        self.every_wall = float(settings.every_wall_seconds)
        self.keep = int(settings.keep)
        self.at_outputs = bool(getattr(settings, "at_outputs", True))
        self._clock = wall_clock
        self._last_wall = wall_clock()
        self._last_step = step0
        self.written: list[Path] = []

    def steps_to_next(self, step: int) -> int | None:
        """Steps until the next checkpoint by step count (None: not by steps)."""
        if self.every_steps <= 0:
            return None
        return self.every_steps - step % self.every_steps

    def due(self, step: int, at_output: bool = False) -> bool:
        """A checkpoint is due after `step` (at_output: the outputs of an
        output time were just written)."""
        if step == self._last_step:
            return False
        by_steps = self.every_steps > 0 and step % self.every_steps == 0
        by_wall = self.every_wall > 0 and self._clock() - self._last_wall >= self.every_wall
        return by_steps or by_wall or (at_output and self.at_outputs)

    def write(self, sim, kind: str, run: dict, outputs: dict | None = None,
              fingerprint: str | None = None) -> Path:
        # Those at output times are many: packed, and not flushed to the disk
        # (a killed process loses nothing without; after a crash of the
        # machine a torn one fails its checksum and the one before is taken).
        often = kind == "output"
        path = write_checkpoint(self.run_dir, sim, kind=kind, run=run, outputs=outputs,
                                fsync=not often, packed=often, fingerprint=fingerprint)
        self._last_wall = self._clock()
        self._last_step = sim.step_count
        self.written.append(path)
        if kind != "failure":
            prune_checkpoints(self.run_dir, self.keep)
        return path


def _what(e: Exception) -> str:
    """What is wrong with a checkpoint, without the exception's type (a
    message, not a traceback)."""
    if isinstance(e, KeyError):
        return f"missing: {e.args[0] if e.args else e}"
    if isinstance(e, json.JSONDecodeError):
        return f"not valid JSON: {e}"
    return str(e)
