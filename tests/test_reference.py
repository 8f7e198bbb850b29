"""The files generated from demps.params: docs/case-reference.md, the JSON
schema docs/case.schema.json and `demps show-defaults`. They must be up to
date, agree with the case loader, and the printed defaults must run."""

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(ROOT / "python"))

from demps import params as P  # noqa: E402
from demps import reference as R  # noqa: E402
from demps.case import CaseError, Case, load_case  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

jsonschema = pytest.importorskip("jsonschema", reason="the schema tests need the jsonschema "
                                                      "package (pip install .[test])")

DOCS = ROOT / "docs"
CASES = sorted((ROOT / "cases").glob("*.toml"))


@pytest.mark.parametrize("name", list(R.generated_files()))
def test_generated_file_is_up_to_date(name):
    path = DOCS / name
    fresh = R.generated_files()[name]
    assert path.is_file(), f"docs/{name} is missing: run `{R.REGENERATE}`"
    assert path.read_text(encoding="utf-8") == fresh, (
        f"docs/{name} is out of date with python/demps/params.py: run `{R.REGENERATE}` "
        "and commit the result")


def test_regenerate_command_writes_and_checks(tmp_path):
    # --source elsewhere: the test never writes the package's core_keys.py
    env_run = [sys.executable, "-m", "demps.reference", "--docs", str(tmp_path),
               "--source", str(tmp_path / "no-source")]
    assert subprocess.run(env_run + ["--check"], capture_output=True).returncode == 1
    r = subprocess.run(env_run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for name, text in R.generated_files().items():
        assert (tmp_path / name).read_text(encoding="utf-8") == text
    r = subprocess.run(env_run + ["--check"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stderr == ""


def test_reference_lists_every_key_with_its_facts():
    text = R.reference_markdown()
    for s in P.SECTIONS.values():
        assert f"## {R._toml_header(s).strip('[]')}\n" in text
    for p in P.PARAMS:
        rows = [ln for ln in text.splitlines() if ln.startswith(f"| `{p.name}` |")]
        assert rows, p.key
        if p.unit:
            assert any(f"| {p.unit} |" in r for r in rows), p.key
    # the scheme presets of both schemes, as in params.SCHEMES
    assert "| `scheme.re_laplacian` | `4.0` | `3.1` |" in text
    assert "from the scheme preset (paper: 4.5e-10, modern: 3e-07)" in text


# --- the schema --------------------------------------------------------------------

def validator():
    schema = case_schema_from_file()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def case_schema_from_file():
    return json.loads((DOCS / R.SCHEMA_FILE).read_text(encoding="utf-8"))


def errors(data):
    return [e.message for e in validator().iter_errors(data)]


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_shipped_case_satisfies_the_schema(case):
    assert errors(tomllib.loads(case.read_text(encoding="utf-8"))) == []


@pytest.mark.parametrize("scheme", list(P.SCHEMES))
@pytest.mark.parametrize("dim", [2, 3])
def test_printed_defaults_satisfy_the_schema(scheme, dim):
    assert errors(tomllib.loads(R.defaults_toml(scheme, dim))) == []


FLUID = {
    "case": {"name": "tiny", "dim": 2},
    "particles": {"l0": 0.01},
    "time": {"end": 0.1, "dt": 1e-3},
    "output": {},
    "scheme": {},
    "physics": {"gravity": [0.0, -9.81]},
    "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
    "geometry": {
        "tank": {"min": [0.0, 0.0], "max": [0.2, 0.2]},
        "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.05, 0.05]}],
        "lump": [{"material": "water", "center": [0.15, 0.15], "side": 2}],
        "shape": [{"type": "box", "material": "water", "center": [0.1, 0.05],
                   "size": [0.03, 0.03]}],
    },
}
DEM = {**copy.deepcopy(FLUID), "case": {"name": "grains", "dim": 2, "framework": "dem"},
       "dem": {}}


def table_of(d, section):
    """The table of `section` in the case dict d (the first of an array)."""
    head, _, rest = section.partition(".")
    if rest == "<name>":
        return d[head]["water"]
    if rest:
        return d[head][rest][0] if isinstance(d[head][rest], list) else d[head][rest]
    return d.setdefault(head, {})  # an optional section the base case leaves out


def base_for(section):
    return copy.deepcopy(DEM if section == "dem" else FLUID)


def place(p, value):
    """A valid case with p set to value."""
    d = base_for(p.section)
    table_of(d, p.section)[p.name] = value
    return d


def bad_values(p):
    """Values of p that the loader must refuse, each for one reason."""
    out = [1 if p.type == "str" else ["wrong"] if p.type != "list[str]" else "velocity"]
    if p.type in ("float", "int", "bool", "vector"):
        out.append("wrong")
    if p.choices is not None:
        out.append(["wrong"] if p.type == "list[str]" else
                   (99 if p.type == "int" else "wrong"))
    r = p.range
    if r is not None and p.type in ("float", "int"):
        if r.lo is not None:
            out.append(r.lo if r.lo_open else r.lo - 1)
        if r.hi is not None:
            out.append(r.hi if r.hi_open else r.hi + 1)
    return out


def test_the_bases_are_valid():
    for base in (FLUID, DEM):
        Case.from_dict(copy.deepcopy(base), source="base.toml")
        assert errors(base) == []


@pytest.mark.parametrize("p", P.PARAMS, ids=[p.key for p in P.PARAMS])
def test_schema_and_loader_refuse_the_same_values(p):
    for value in bad_values(p):
        d = place(p, value)
        with pytest.raises(CaseError):
            Case.from_dict(d, source="x.toml")
        assert errors(d), f"the schema accepts {p.key} = {value!r}, the loader does not"


@pytest.mark.parametrize("section", list(P.SECTIONS))
def test_schema_and_loader_refuse_unknown_keys(section):
    d = base_for(section)
    table_of(d, section)["no_such_key"] = 1
    with pytest.raises(CaseError, match="no_such_key"):
        Case.from_dict(d, source="x.toml")
    assert any("no_such_key" in e for e in errors(d)), section


def test_schema_refuses_an_unknown_section():
    assert any("'timing'" in e for e in errors({**FLUID, "timing": {}}))


def test_keyword_or_number():
    p = P.lookup("geometry.tank", "dummy_layers")
    assert errors(place(p, "auto")) == [] and errors(place(p, 2)) == []
    assert errors(place(p, "none")) and errors(place(p, -1))


def test_schema_structure():
    s = case_schema_from_file()
    assert s["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert s["additionalProperties"] is False
    assert set(s["required"]) == {"case", "particles", "time", "materials", "geometry"}
    geo = s["properties"]["geometry"]
    assert geo["properties"]["block"]["type"] == "array"
    assert geo["properties"]["lump"]["type"] == "array"
    mat = s["properties"]["materials"]
    assert mat["additionalProperties"] is False and list(mat["patternProperties"])
    dt = s["properties"]["time"]["properties"]["dt"]
    assert dt["exclusiveMinimum"] == 0 and "Unit: s." in dt["description"]
    # a material table is required to be a table; no materials at all fails
    d = copy.deepcopy(FLUID)
    d["materials"] = {}
    assert errors(d)
    d["materials"] = {"water": 1000.0}
    assert errors(d)


# --- demps show-defaults ------------------------------------------------------------

def test_every_required_key_has_an_example():
    for dim, example in R.EXAMPLES.items():
        for p in P.PARAMS:
            if p.required and p.key != "case.dim":
                assert p.key in example, (dim, p.key)


@pytest.mark.parametrize("scheme", list(P.SCHEMES))
@pytest.mark.parametrize("dim", [2, 3])
def test_printed_defaults_are_the_loaders_defaults(scheme, dim, tmp_path):
    text = R.defaults_toml(scheme, dim)
    f = tmp_path / "defaults.toml"
    f.write_text(text)
    case = load_case(f)
    assert case.dim == dim and case.scheme["name"] == scheme
    resolved = case.resolved()
    given = tomllib.loads(text)

    def walk(given_tbl, resolved_tbl, where):
        for k, v in given_tbl.items():
            if isinstance(v, dict):
                walk(v, resolved_tbl[k], f"{where}{k}.")
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for i, item in enumerate(v):
                    walk(item, resolved_tbl[k][i], f"{where}{k}[{i}].")
            elif k == "dummy_layers" and v == "auto":
                assert isinstance(resolved_tbl[k], int)
            else:
                r = resolved_tbl[k]
                assert (list(r) if isinstance(r, tuple) else r) == v, f"{where}{k}"
    walk(given, resolved, "")
    # every key is in the text, as a value or as a comment
    for p in P.PARAMS:
        assert f"\n{p.name} = " in text or f"\n# {p.name} = " in text, p.key
    # derived defaults are comments, not literal values
    assert "\n# interval = time.end / 50 (derived)\n" in text
    assert "interval" not in given["output"]
    assert "\n# dt_min = dt / 1000 (derived)\n" in text
    assert f"\nname = \"{scheme}\"\n" in text
    # the scheme's preset values, with both presets in the comment
    assert f"\nre_laplacian = {P.SCHEMES[scheme]['re_laplacian']}\n" in text
    flat = text.replace("\n# ", " ")  # comments unwrapped
    assert "default: from the scheme preset (paper: 4.0, modern: 3.1)" in flat


@pytest.mark.parametrize("scheme,dim", [("modern", 2), ("paper", 3)])
def test_printed_defaults_run(scheme, dim, tmp_path):
    pytest.importorskip("demps._core")
    r = subprocess.run([sys.executable, "-m", "demps", "show-defaults", "--scheme", scheme,
                        "--dim", str(dim)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout == R.defaults_toml(scheme, dim)
    f = tmp_path / "defaults.toml"
    f.write_text(r.stdout)
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "demps", "run", str(f), "--end", "0.003",
                        "--out", str(out), "--quiet"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and info["steps"] >= 3


def test_show_defaults_refuses_a_bad_dim():
    r = subprocess.run([sys.executable, "-m", "demps", "show-defaults", "--dim", "4"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--dim" in r.stderr and "Traceback" not in r.stderr
