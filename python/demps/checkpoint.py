"""Checkpoints: the complete state of a run in one HDF5 file.

A run directory keeps them in ``checkpoints/``::

    checkpoints/step_00001200.h5           periodic, at the end, on Ctrl-C
    checkpoints/failure_step_00001234.h5   the state in which a run failed

Layout of a file (open it with h5py to inspect a run)::

    /            attrs: format, format_version, demps_version, core_version,
                        kind (periodic | end | interrupt | failure), time,
                        step, dt, dim, framework, created, case_source
    /case        the resolved case as JSON (the run is rebuilt from it)
    /state/...   the core's state arrays (demps_core::state): particles,
                 DEM grains and contact histories, rigid bodies, clock,
                 and the kept AMG hierarchy's schedule with the matrix
                 it was built from (ppe.amg.*)
    /front       attrs: counters the Python side keeps (broken bonds so far)
    /run         attrs: end time asked for, steps, PPE totals, wall time,
                 frames written (so a resumed run's run.json continues)

A run is resumed by rebuilding it from /case and giving it /state: nothing
else enters the next step, so the resumed run repeats the uninterrupted one
bit for bit. Every file is written under a temporary name, flushed to disk
and then renamed, so a kill at any instant leaves the previous checkpoint
complete and readable.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ._version import __version__
from .native import core_version

__all__ = ["CHECKPOINT_DIR", "FORMAT", "FORMAT_VERSION", "Checkpoint", "CheckpointError",
           "write_checkpoint", "read_checkpoint", "list_checkpoints", "latest_checkpoint", "step_of",
           "prune_checkpoints", "Checkpointer"]

CHECKPOINT_DIR = "checkpoints"
FORMAT = "demps-checkpoint"
FORMAT_VERSION = 1
_NAME = re.compile(r"^(failure_)?step_(\d+)\.h5$")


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


def _h5py():
    # Imported when a checkpoint is read or written, not with the package:
    # h5py is slow to import and `demps --help` or `demps info` need none.
    import h5py

    return h5py


def checkpoint_path(run_dir: str | Path, step: int, failure: bool = False) -> Path:
    name = f"{'failure_' if failure else ''}step_{int(step):08d}.h5"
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


def write_checkpoint(run_dir: str | Path, sim, *, kind: str, run: dict) -> Path:
    """Write the state of `sim` (a demps.Simulation or DemSimulation) into
    run_dir/checkpoints; returns the file. `run`: the run counters."""
    h5py = _h5py()
    path = checkpoint_path(run_dir, sim.step_count, failure=kind == "failure")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    state = sim.state()
    try:
        _write(h5py, tmp, sim, kind, state, run)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a write that failed leaves nothing behind
        raise
    _fsync_dir(path.parent)
    return path


def _write(h5py, tmp: Path, sim, kind: str, state: dict, run: dict) -> None:
    with h5py.File(tmp, "w") as f:
        a = f.attrs
        a["format"] = FORMAT
        a["format_version"] = FORMAT_VERSION
        a["demps_version"] = __version__
        a["core_version"] = core_version() or ""
        a["kind"] = kind
        a["time"] = sim.time
        a["step"] = sim.step_count
        a["dt"] = sim.dt
        a["dim"] = sim.case.dim
        a["framework"] = sim.case.framework
        a["created"] = datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")
        a["case_source"] = str(sim.case.source)
        f["case"] = json.dumps(sim.case.resolved())
        g = f.create_group("state")
        for name, arr in state["core"].items():
            g.create_dataset(name, data=arr)
        fr = f.create_group("front")
        for k, v in state["front"].items():
            fr.attrs[k] = v
        r = f.create_group("run")
        for k, v in run.items():
            r.attrs[k] = v


def read_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint; CheckpointError if it is not one."""
    h5py = _h5py()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "no such checkpoint", str(path))
    try:
        with h5py.File(path, "r") as f:
            a = dict(f.attrs)
            if a.get("format") != FORMAT:
                raise CheckpointError(f"{path}: not a demps checkpoint (no format = {FORMAT!r})")
            if int(a.get("format_version", -1)) > FORMAT_VERSION:
                raise CheckpointError(f"{path}: format_version {a['format_version']} is newer "
                                      f"than this demps reads ({FORMAT_VERSION})")
            case = json.loads(f["case"][()])
            if not isinstance(case, dict):
                raise ValueError("/case is not a table")
            state = {k: np.array(v[()]) for k, v in f["state"].items()}
            front = {k: _plain(v) for k, v in f["front"].attrs.items()}
            run = {k: _plain(v) for k, v in f["run"].attrs.items()}
            return Checkpoint(path=path, kind=str(_plain(a["kind"])), time=float(a["time"]),
                              step=int(a["step"]), case=case,
                              case_source=str(_plain(a.get("case_source", ""))),
                              state=state, front=front, run=run,
                              attrs={k: _plain(v) for k, v in a.items()})
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as e:
        # what is wrong, without the exception's type (a message, not a traceback)
        what = (f"missing: {e.args[0] if e.args else e}" if isinstance(e, KeyError) else
                f"not valid JSON: {e}" if isinstance(e, json.JSONDecodeError) else str(e))
        raise CheckpointError(f"{path}: unreadable checkpoint ({what})") from None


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
        raise CheckpointError(f"{path}: not a checkpoint file name (step_XXXXXXXX.h5)")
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
    for p in (Path(run_dir) / CHECKPOINT_DIR).glob("*.h5.tmp"):
        p.unlink(missing_ok=True)


class Checkpointer:
    """When the run loop writes a checkpoint ([checkpoint] of the case)."""

    def __init__(self, run_dir: Path, settings, wall_clock, step0: int):
        self.run_dir = Path(run_dir)
        self.every_steps = int(settings.every_steps)
        self.every_wall = float(settings.every_wall_seconds)
        self.keep = int(settings.keep)
        self._clock = wall_clock
        self._last_wall = wall_clock()
        self._last_step = step0
        self.written: list[Path] = []

    def steps_to_next(self, step: int) -> int | None:
        """Steps until the next checkpoint by step count (None: not by steps)."""
        if self.every_steps <= 0:
            return None
        return self.every_steps - step % self.every_steps

    def due(self, step: int) -> bool:
        if step == self._last_step:
            return False
        by_steps = self.every_steps > 0 and step % self.every_steps == 0
        by_wall = self.every_wall > 0 and self._clock() - self._last_wall >= self.every_wall
        return by_steps or by_wall

    def write(self, sim, kind: str, run: dict) -> Path:
        path = write_checkpoint(self.run_dir, sim, kind=kind, run=run)
        self._last_wall = self._clock()
        self._last_step = sim.step_count
        self.written.append(path)
        if kind != "failure":
            prune_checkpoints(self.run_dir, self.keep)
        return path

