"""A run directory: the files demps writes into it, who owns it now.

* **Own files.** demps recognises its files by name (`OWN_FILES`,
  `OWN_PATTERNS`): `demps run --force` removes those and nothing else, and a
  resume removes only those of them that lie past its checkpoint. A file
  of any other name in a run directory is never touched.
* **The lock.** One run at a time owns a directory: it holds an exclusive
  `flock` on `RUN/.demps.lock` for its whole life and writes its pid, host
  and start into the file. The kernel drops the lock when the process
  ends, however it ends (Ctrl-C, kill -9, a crash), so a dead run never
  leaves a stale lock behind; a second run into a locked directory gets
  `RunDirError` naming the directory and the owner's pid.
* **Writes.** `atomic_write` writes a whole file under a temporary name and
  renames it, so a reader (or a resume) never sees half a file; an error
  names the file and leaves no temporary behind.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import socket
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["LOCK_NAME", "RunDirError", "RunLock", "own_files", "holds_a_run", "remove_own_files",
           "atomic_write", "named_os_error", "lock_owner", "TMP_SUFFIX"]

LOCK_NAME = ".demps.lock"
TMP_SUFFIX = ".tmp"

#: Files at the top of a run directory that demps writes.
OWN_FILES = ("run.json", "case.toml", "failure.json", "particles.pvd", "contacts.pvd",
             "diagnostics.csv", "solid_metrics.csv", "broken_bonds.csv", "probes.csv",
             "bodies.csv")
#: (sub-directory, file-name pattern) of the other files demps writes.
OWN_PATTERNS = (("frames", re.compile(r"^((particles|contacts)_\d{6}|static)\.vtu$")),
                ("checkpoints", re.compile(r"^(failure_)?step_\d+\.(h5|ckpt)$")))


class RunDirError(ValueError):
    """A run directory that cannot be used as asked (one line: which and why)."""


def _is_own(sub: str, name: str) -> bool:
    base = name[:-len(TMP_SUFFIX)] if name.endswith(TMP_SUFFIX) else name
    if sub == "":
        return base in OWN_FILES
    return any(sub == d and p.match(base) for d, p in OWN_PATTERNS)


def own_files(run_dir: str | Path) -> list[Path]:
    """The files in run_dir that demps wrote (by name), temporaries included;
    not the lock file."""
    run_dir = Path(run_dir)
    found = []
    for sub in ("", *(d for d, _ in OWN_PATTERNS)):
        d = run_dir / sub
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if p.is_file() and _is_own(sub, p.name):
                found.append(p)
    return found


def holds_a_run(run_dir: str | Path) -> bool:
    """run_dir holds the output of a run (any file demps writes but the
    copy of the case and temporaries)."""
    return any(not p.name.endswith(TMP_SUFFIX) and p.name != "case.toml"
               for p in own_files(run_dir))


def remove_own_files(run_dir: str | Path) -> int:
    """Delete the files demps wrote into run_dir (`demps run --force`) and the
    frames/ and checkpoints/ folders if that empties them; returns how many."""
    run_dir = Path(run_dir)
    files = own_files(run_dir)
    for p in files:
        p.unlink(missing_ok=True)
    for d, _ in OWN_PATTERNS:
        try:
            (run_dir / d).rmdir()  # only when empty: foreign files stay
        except OSError:
            pass
    return len(files)


def named_os_error(e: OSError, path: str | Path) -> OSError:
    """`e` with the file it concerns (an error of write() names none)."""
    if e.filename is not None:
        return e
    if e.errno is None:  # h5py's errors carry a message only
        return OSError(0, str(e), str(path))
    return type(e)(e.errno, e.strerror or os.strerror(e.errno), str(path))


def atomic_write(path: str | Path, data: str | bytes, *, fsync: bool = False) -> None:
    """Write `data` as the whole of `path`: into path.tmp, then renamed over
    path. An OSError names the file and leaves no .tmp; fsync: flush the
    file to the disk before the rename (for files a resume relies on)."""
    path = Path(path)
    tmp = path.with_name(path.name + TMP_SUFFIX)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        with open(tmp, "wb") as f:
            f.write(raw)
            f.flush()
            if fsync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        _unlink_quietly(tmp)
        raise named_os_error(e, path) from None
    except BaseException:
        _unlink_quietly(tmp)
        raise


def _unlink_quietly(p: Path) -> None:
    try:
        p.unlink(missing_ok=True)
    except OSError:
        pass


def lock_owner(run_dir: str | Path) -> dict | None:
    """The pid, host and start written by the run that holds (or last held)
    the lock of run_dir; None if there is no readable one."""
    try:
        d = json.loads((Path(run_dir) / LOCK_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


class RunLock:
    """The exclusive lock of a run directory, held while a run writes it.

    `acquire` raises RunDirError when another process holds it; `is_held`
    tells `demps info` whether a run is alive in a directory."""

    def __init__(self, run_dir: str | Path):
        self.dir = Path(run_dir)
        self.path = self.dir / LOCK_NAME
        self._fd: int | None = None

    def acquire(self, command: str = "run") -> "RunLock":
        self.dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise named_os_error(e, self.path) from None
            raise RunDirError(self._busy_message()) from None
        me = {"pid": os.getpid(), "host": socket.gethostname(), "command": command,
              "since": datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(me) + "\n").encode(), 0)
        except OSError:
            pass  # a full disk: the lock holds all the same, unnamed
        self._fd = fd
        return self

    def _busy_message(self) -> str:
        o = lock_owner(self.dir) or {}
        who = f"pid {o['pid']}" if "pid" in o else "another process"
        if o.get("host") and o.get("host") != socket.gethostname():
            who += f" on {o['host']}"
        what = f" (demps {o['command']} since {o['since']})" if "command" in o and "since" in o else ""
        return f"{self.dir}: in use by {who}{what}; one run at a time writes a run directory"

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing drops the flock
            self._fd = None

    def __enter__(self) -> "RunLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    @staticmethod
    def is_held(run_dir: str | Path) -> bool:
        """Some live process holds the lock of run_dir now."""
        path = Path(run_dir) / LOCK_NAME
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return True
        finally:
            os.close(fd)
        return False
