"""The cases that ship inside the package, found by name from any folder.

The case files live in the package (demps/cases/*.toml; a clone's `cases/`
is a link to that folder), so an installed demps runs them without a
checkout: `demps run mud_drop`, `demps cases`. `resolve_case` is how the
command line turns its CASE argument into a file: a path that exists wins,
then a shipped case's name (with or without ``.toml``).

importlib.resources finds the folder, so this holds for any installation
that unpacks the package onto disk (a wheel, an editable install).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["DEFAULT_CASE", "cases_dir", "case_names", "case_path", "resolve_case"]

#: What `demps run` and `demps compare` run without a CASE: the paper's mud drop.
DEFAULT_CASE = "mud_drop"

_SUFFIX = ".toml"


def cases_dir() -> Path:
    """The folder of the shipped case files."""
    return Path(str(resources.files("demps").joinpath("cases")))


def case_names() -> list[str]:
    """The shipped cases' names (file names without .toml), sorted."""
    return sorted(p.stem for p in cases_dir().glob("*" + _SUFFIX))


def case_path(name: str) -> Path | None:
    """The file of the shipped case `name` (``mud_drop`` or ``mud_drop.toml``);
    None when no shipped case has that name."""
    if not name or "/" in name or "\\" in name:
        return None
    stem = name[:-len(_SUFFIX)] if name.endswith(_SUFFIX) else name
    path = cases_dir() / (stem + _SUFFIX)
    return path if stem in case_names() else None


def resolve_case(arg: str | Path) -> Path:
    """The case file meant by a CASE argument: the path `arg` when it exists
    (relative to the working directory), else the shipped case of that name.
    FileNotFoundError naming both and the shipped names otherwise."""
    path = Path(arg)
    if path.exists():
        return path
    shipped = case_path(str(arg))
    if shipped is not None:
        return shipped
    raise FileNotFoundError(f"case file not found: {arg} (not a file, nor the name of a "
                            f"shipped case: {', '.join(case_names())}; `demps cases` lists them)")
