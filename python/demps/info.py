"""`demps info RUN`: a summary of a run directory.

Reads what a run leaves behind, each file optional except run.json:

* run.json: case, versions, status, progress (written at the start, at
  every checkpoint and at the end of a run; "running" with no live run
  holding the directory's lock means the run was killed);
* diagnostics.csv: its last row, under readable names;
* failure.json: what stopped a failed run (keys what, message, step, time,
  particle, position, checkpoint; any of them may be missing or null);
* checkpoints/step_XXXXXXXX.h5: the checkpoints a run can resume from.

A missing or unreadable run.json raises `CaseError` (one line naming the
file; `demps` exits 2); everything else that is missing or garbled is said
in the summary instead.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from .case import CaseError, shape_lines
from .checkpoint import CHECKPOINT_DIR, list_checkpoints, step_of
from .progress import format_duration
from .rundir import RunLock, lock_owner
from .runner import FAILURE_JSON

__all__ = ["COLUMN_LABELS", "RUN_JSON", "FAILURE_JSON", "CHECKPOINT_DIR", "read_run_json",
           "read_failure", "last_diagnostics", "checkpoints", "summary"]

RUN_JSON = "run.json"

#: diagnostics.csv column -> (readable name, unit); energies of a 2D run are
#: per metre of depth (J/m)
COLUMN_LABELS: dict[str, tuple[str, str]] = {
    "time": ("simulated time", "s"),
    "dt": ("time step", "s"),
    "substeps": ("DEM sub-steps per step", ""),
    "max_speed": ("largest speed", "m/s"),
    "courant": ("Courant number", ""),
    "ppe_iterations": ("PPE iterations", ""),
    "ppe_residual": ("PPE relative residual", ""),
    "n_fluid": ("fluid particles", ""),
    "n_solid": ("solid particles", ""),
    "n_wall": ("wall particles", ""),
    "n_dummy": ("dummy particles", ""),
    "n_lost": ("lost particles (spray)", ""),
    "n_free_surface": ("free-surface particles", ""),
    "kinetic_energy": ("kinetic energy", "J"),
    "rotational_energy": ("rotational energy", "J"),
    "spring_energy": ("spring energy", "J"),
    "potential_energy": ("potential energy", "J"),
    "mean_n_over_n0": ("mean n/n0", ""),
    "contacts": ("contacts", ""),
    "bonds": ("intact bonds", ""),
    "broken_total": ("bonds broken so far", ""),
    "rebuilds": ("contact-list rebuilds", ""),
    "max_overlap": ("largest overlap / diameter", ""),
}


def read_run_json(run_dir: Path) -> dict:
    path = run_dir / RUN_JSON
    if not run_dir.is_dir():
        raise CaseError(str(run_dir), None, problem="no such run directory")
    if not path.is_file():
        raise CaseError(str(path), None, problem="not found (not a run directory: "
                                                 "demps run writes one)")
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CaseError(str(path), None, problem=f"not valid JSON ({e})") from None
    if not isinstance(info, dict):
        raise CaseError(str(path), None, problem=f"not a run.json of demps: a JSON "
                                                 f"{type(info).__name__}, not an object")
    return info


def read_failure(run_dir: Path) -> dict | str | None:
    """failure.json as a dict, None if there is none, or a one-line reason
    why it cannot be read."""
    path = run_dir / FAILURE_JSON
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        return f"{path.name} is not valid JSON ({e})"
    return d if isinstance(d, dict) else f"{path.name} is not a JSON object"


def last_diagnostics(run_dir: Path) -> dict[str, str] | None:
    """The last row of diagnostics.csv (strings), None without rows."""
    path = run_dir / "diagnostics.csv"
    if not path.is_file():
        return None
    last = None
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            if None not in row and all(v is not None for v in row.values()):
                last = row  # a row cut short by a killed run is skipped
    return last


def checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """(step, path) of each checkpoint, oldest first."""
    return [(step_of(p), p) for p in list_checkpoints(run_dir)]


# --- formatting ------------------------------------------------------------------

def _num(v: Any) -> str:
    """A number from run.json or diagnostics.csv, in at most 6 digits."""
    if isinstance(v, str):
        try:
            return str(int(v))
        except ValueError:
            pass
        try:
            v = float(v)
        except ValueError:
            return v
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n} B"  # pragma: no cover


def _point(p: Any) -> str:
    if isinstance(p, (list, tuple)):
        return "(" + ", ".join(_num(x) for x in p) + ")"
    return str(p)


def _where(f: dict) -> str:
    """'step 1234, t = 0.1234 s' from whatever failure.json gives."""
    parts = []
    if f.get("step") is not None:
        parts.append(f"step {f['step']}")
    if f.get("time") is not None:
        parts.append(f"t = {_num(f['time'])} s")
    return ", ".join(parts)


def _failure_lines(f: dict | str, run_dir: Path) -> list[str]:
    if isinstance(f, str):
        return [f"failure      {f}"]
    what = f.get("what") or "unknown"
    where = _where(f)
    out = [f"failure      {what}" + (f" at {where}" if where else "")]
    if f.get("message"):
        out.append(f"             {f['message']}")
    at = f"at {_point(f['position'])}" if f.get("position") is not None else ""
    who = f"particle {f['particle']}" if f.get("particle") is not None else ""
    if (who or at) and not (who and who in str(f.get("message", ""))):
        out.append("             " + " ".join(x for x in (who, at) if x))
    if f.get("checkpoint"):
        cp = run_dir / f["checkpoint"]
        note = "" if cp.is_file() else " (missing)"
        out.append(f"             checkpoint {f['checkpoint']}{note}")
    return out


def _running_status(run_dir: Path) -> str:
    """What run.json's "running" means: a live run holds the directory's
    lock; a run killed (or on a machine that went down) holds none."""
    if RunLock.is_held(run_dir):
        o = lock_owner(run_dir) or {}
        who = ", ".join(x for x in (f"pid {o['pid']}" if "pid" in o else "",
                                    f"on {o['host']}" if o.get("host") else "",
                                    f"since {o['since']}" if o.get("since") else "") if x)
        return f"running ({who})" if who else "running"
    return (f"stopped without a word (killed, or its machine went down); its counts are "
            f"from run.json's last update, at most a second before its last checkpoint: "
            f"continue with `demps resume {run_dir}`")


def summary(run_dir: str | Path) -> str:
    """The text `demps info RUN` prints."""
    run_dir = Path(run_dir)
    info = read_run_json(run_dir)
    case = info.get("case") if isinstance(info.get("case"), dict) else {}
    c = case.get("case", {}) if isinstance(case.get("case"), dict) else {}
    scheme = case.get("scheme", {}) if isinstance(case.get("scheme"), dict) else {}
    end = (case.get("time") or {}).get("end") if isinstance(case.get("time"), dict) else None
    dim = c.get("dim")

    out = [f"run          {run_dir}"]
    desc = [f"framework {c.get('framework', '?')}", f"scheme {scheme.get('name', '?')}",
            f"{dim}D" if dim else "dimension ?"]
    if info.get("num_particles") is not None:
        desc.append(f"{info['num_particles']} particles")
    out.append(f"case         {c.get('name', '?')} ({info.get('case_file', 'no case file')}): "
               + ", ".join(desc))
    version = f"demps {info.get('demps_version', '?')}"
    if info.get("core_version"):
        version += f" (core {info['core_version']})"
    out.append(f"version      {version}")

    status = info.get("status", "unknown")
    failure = read_failure(run_dir)
    if status == "running":
        status = _running_status(run_dir)
    out.append(f"status       {status}")

    row = last_diagnostics(run_dir)
    t = info.get("sim_time_end")
    if info.get("status") == "running" and row is not None:
        t = row.get("time", t)  # run.json still holds the start
    prog = [f"t = {_num(t)} s" + (f" of {_num(end)} s" if end is not None else "")]
    for key, word in (("steps", "steps"), ("frames", "frames")):
        if info.get(key) is not None:
            prog.append(f"{info[key]} {word}")
    if isinstance(info.get("wall_seconds"), (int, float)):
        prog.append(f"wall time {format_duration(info['wall_seconds'])}")
        if info.get("steps_per_second"):
            prog[-1] += f" ({info['steps_per_second']:.0f} steps/s)"
    out.append(f"progress     {', '.join(prog)}")
    if info.get("start_time"):
        out.append(f"started      {info['start_time']}"
                   + (f", ended {info['end_time']}" if info.get("end_time") else ""))
    if info.get("status") == "failed" and failure is None and info.get("error"):
        out.append(f"error        {info['error']}")
    if failure is not None:
        out += _failure_lines(failure, run_dir)

    shapes = info.get("shapes")
    if isinstance(shapes, list) and shapes:
        try:
            lines = shape_lines(shapes, dim or 2)
        except (KeyError, TypeError, ValueError):
            lines = ["(run.json's shapes cannot be read)"]
        out.append("shapes       " + lines[0])
        out += ["             " + ln for ln in lines[1:]]

    cps = checkpoints(run_dir)
    if cps:
        out.append(f"checkpoints  {len(cps)}, newest last:")
        out += [f"             step {step}: {p.relative_to(run_dir)} ({_size(p.stat().st_size)})"
                for step, p in cps]

    if row is None:
        out.append("diagnostics  none (no diagnostics.csv rows)")
    else:
        out.append(f"diagnostics  last row of diagnostics.csv (t = {_num(row.get('time'))} s):")
        width = max(len(COLUMN_LABELS.get(k, (k, ""))[0]) for k in row)
        for k, v in row.items():
            label, unit = COLUMN_LABELS.get(k, (k, ""))
            if unit == "J" and dim == 2:
                unit = "J/m"
            out.append(f"  {label:<{width}}  {_num(v)}" + (f" {unit}" if unit else ""))
    return "\n".join(out) + "\n"
