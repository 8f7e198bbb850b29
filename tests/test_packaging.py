"""The installed package works outside a checkout: the shipped cases and the
measurements `demps validate` uses are inside it, found by name from an
empty folder, and nothing in it looks for files beside the repository or
in the environment.

The CLI tests run the command in a fresh interpreter with the working
directory an empty temporary folder, importing the package the test suite
imports (the installed one after `pip install .`); they install nothing.
"""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))
    import demps

from demps import shipped  # noqa: E402
from demps.validation import dam_break  # noqa: E402

PKG = Path(demps.__file__).resolve().parent
SOURCE = ROOT / "python" / "demps"


def demps_in(cwd: Path, *args, timeout=300):
    """`python -m demps ARGS` with `cwd` as the working directory:
    (returncode, stdout, stderr)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(PKG.parent) + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.run([sys.executable, "-m", "demps", *map(str, args)], cwd=cwd,
                       capture_output=True, text=True, env=env, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


# --- what ships ----------------------------------------------------------------------

def test_the_repository_cases_are_the_packages_one_copy():
    # cases/ at the repository root is a link to the package's folder
    assert (ROOT / "cases").resolve() == (SOURCE / "cases").resolve()
    repo = {p.name: p.read_bytes() for p in (SOURCE / "cases").glob("*.toml")}
    assert repo and shipped.case_names() == sorted(Path(n).stem for n in repo)
    for name, text in repo.items():
        assert (shipped.cases_dir() / name).read_bytes() == text, name


def test_the_shipped_folders_are_inside_the_imported_package():
    assert shipped.cases_dir().resolve().parent == PKG
    assert dam_break.reference_dir().resolve() == PKG / "validation" / "data"


def _code_strings(path: Path) -> list[str]:
    """The string constants of a module that are not docstrings."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = {id(n.body[0].value) for n in ast.walk(tree)
            if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
            and n.body and isinstance(n.body[0], ast.Expr)
            and isinstance(n.body[0].value, ast.Constant)}
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


@pytest.mark.parametrize("module", sorted((SOURCE / "validation").glob("*.py")) +
                         [SOURCE / "cli.py", SOURCE / "compare.py"], ids=lambda p: p.name)
def test_nothing_looks_beside_the_package(module):
    """No path into a checkout (cases/..., ../), no environment variable
    pointing at data: every file validate reads ships in the package."""
    source = module.read_text(encoding="utf-8")
    assert "environ" not in source and "getenv" not in source, module
    for s in _code_strings(module):
        assert "cases/" not in s and "../" not in s, f"{module.name}: {s!r}"


def test_every_reference_file_named_by_validation_ships():
    data = dam_break.reference_dir()
    named = {s for p in (SOURCE / "validation").glob("*.py") for s in _code_strings(p)
             if s.endswith(".csv")}
    assert named, "the validations name their measurement files"
    missing = [n for n in named if not (data / n).is_file()]
    assert not missing, f"not in {data}: {missing}"


# --- finding a case ---------------------------------------------------------------

def test_a_case_by_name_with_or_without_toml(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert shipped.resolve_case("mud_drop") == shipped.cases_dir() / "mud_drop.toml"
    assert shipped.resolve_case("dam_break.toml") == shipped.cases_dir() / "dam_break.toml"
    with pytest.raises(FileNotFoundError,
                       match=r"nor the name of a shipped case: (\w+, )*dam_break, "):
        shipped.resolve_case("no_such_case")
    # a path is never taken for a name
    with pytest.raises(FileNotFoundError):
        shipped.resolve_case("sub/mud_drop.toml")
    # the Python API's names for the same
    assert demps.shipped_case("mud_drop") == shipped.cases_dir() / "mud_drop.toml"
    assert demps.shipped_case("no_such_case") is None
    assert demps.shipped_cases() == shipped.case_names()
    assert demps.load_case(demps.shipped_case("dam_break")).name == "dam_break"


def test_a_path_that_exists_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mud_drop.toml").write_text("# mine\n")
    (tmp_path / "dam_break").write_text("# mine too\n")
    assert shipped.resolve_case("mud_drop.toml") == Path("mud_drop.toml")
    assert shipped.resolve_case("dam_break") == Path("dam_break")
    assert shipped.resolve_case("mud_drop") == shipped.cases_dir() / "mud_drop.toml"


# --- the command line from an empty folder ---------------------------------------------

def test_cases_lists_the_shipped_cases(tmp_path):
    code, out, err = demps_in(tmp_path, "cases")
    assert code == 0 and err == "", err
    names = [ln.split()[0] for ln in out.splitlines()[:-1]]
    assert names == shipped.case_names()
    assert "mud_drop" in out and "dem-mps" in out and str(shipped.cases_dir()) in out


def test_run_from_an_empty_folder(tmp_path):
    pytest.importorskip("demps._core")
    # no CASE: the shipped mud drop, into ./runs/mud_drop
    code, out, err = demps_in(tmp_path, "run", "--end", "0.002", "--quiet")
    assert code == 0, err
    info = json.loads((tmp_path / "runs" / "mud_drop" / "run.json").read_text())
    assert info["status"] == "completed" and info["case"]["case"]["name"] == "mud_drop"
    assert Path(info["case_file"]).resolve() == (shipped.cases_dir() / "mud_drop.toml").resolve()
    assert (tmp_path / "runs" / "mud_drop" / "case.toml").read_bytes() == \
        (shipped.cases_dir() / "mud_drop.toml").read_bytes()
    # a shipped case by name, to --out
    code, out, err = demps_in(tmp_path, "run", "dam_break", "--end", "0.002", "--out", "db",
                              "--quiet")
    assert code == 0, err
    assert json.loads((tmp_path / "db" / "run.json").read_text())["status"] == "completed"
    # an unknown name: one line naming it and the shipped ones
    code, _, err = demps_in(tmp_path, "run", "mud_dorp")
    assert code == 2 and err.count("\n") == 1 and "mud_dorp" in err and "mud_drop" in err


def test_validate_from_an_empty_folder(tmp_path):
    """The quick variant of the hydrostatic validation: its cases come from
    the package, its figures and table go to the working directory."""
    pytest.importorskip("demps._core")
    code, out, err = demps_in(tmp_path, "validate", "hydrostatic", "--schemes", "modern",
                              "--end", "0.02")
    assert code == 0, err
    text = (tmp_path / "docs" / "validation.md").read_text()
    assert "| hydrostatic_2d | modern |" in text and "| hydrostatic_3d | modern |" in text
    assert (tmp_path / "docs" / "figures" / "hydrostatic_3d_modern.png").stat().st_size > 10_000
    # progress of the whole on stderr: one line per sub-run, then the total
    starts = [ln for ln in err.splitlines() if ln.startswith("demps: validate [")]
    assert [ln.split("]")[0] for ln in starts] == ["demps: validate [1/2", "demps: validate [2/2"]
    assert "hydrostatic_2d (modern)" in starts[0] and "hydrostatic_3d (modern)" in starts[1]
    assert any(ln.startswith("demps: validate: 2 runs in ") for ln in err.splitlines()), err
    code, out, err = demps_in(tmp_path, "validate", "hydrostatic", "--schemes", "modern",
                              "--end", "0.02", "--quiet", "--out", "f", "--doc", "v/v.md")
    assert code == 0 and err == "", err
    assert (tmp_path / "v" / "v.md").is_file() and (tmp_path / "f").is_dir()
