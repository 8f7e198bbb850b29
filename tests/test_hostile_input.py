"""Hostile input: random and malformed case files and parameter values.
Each one ends in a clean error (CaseError: one line naming the file, key
and value) or in a valid run: never a panic, a hang, a traceback, or a
file written outside the run directory."""
import copy
import os
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from demps import cli
from demps.case import Case, CaseError

pytest.importorskip("demps._core")

ROOT = Path(__file__).resolve().parents[1]

#: A small water column (25 particles of water) and the paper's mud drop.
TINY = {
    "case": {"dim": 2, "name": "tiny"},
    "particles": {"l0": 0.05},
    "time": {"end": 0.004, "dt": 0.001},
    "output": {"interval": 0.002},
    "materials": {"water": {"density": 1000.0, "viscosity": 1e-6}},
    "geometry": {"tank": {"min": [0.0, 0.0], "max": [0.5, 0.5]},
                 "block": [{"material": "water", "min": [0.0, 0.0], "max": [0.25, 0.25]}]},
}
MUD = tomllib.loads((ROOT / "cases" / "mud_drop.toml").read_text())
BASES = {"tiny": TINY, "mud_drop": MUD}

#: Steps a run that passed validation takes in the test.
STEPS = 3
#: Cases larger than this are only validated (the run would be slow, not wrong).
MAX_PARTICLES = 20_000


def leaf_paths(d, prefix=()):
    """Every (path) to a value in a nested dict/list case."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from leaf_paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from leaf_paths(v, prefix + (i,))


def _get_parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


# Values a user (or a broken script) might put anywhere.
scalars = st.one_of(
    st.integers(min_value=-10**30, max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, -0.0, 2, 3, 4, 1e-9, 1e9]),
    st.booleans(),
    st.text(max_size=20),
    st.sampled_from(["auto", "modern", "paper", "dem-mps", "rigid", "dem", "fluid", "solid",
                     "water", "mud", "../x", "/abs", "", "amg", "ic0"]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=4), st.dictionaries(
    st.text(max_size=8), scalars, max_size=3))


@st.composite
def mutated_case(draw):
    base_name = draw(st.sampled_from(sorted(BASES)))
    d = copy.deepcopy(BASES[base_name])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = list(leaf_paths(d))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _get_parent(d, path)
        action = draw(st.sampled_from(["set", "set", "scale", "scale", "scale", "delete", "add"]))
        old = parent[path[-1]]
        if action == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
            # Near the valid value: the mutations that pass validation and run.
            f = draw(st.sampled_from([0.5, 0.9, 1.1, 2.0, 3.0, -1.0, 0.0, 10.0, 1e-3]))
            parent[path[-1]] = type(old)(old * f) if isinstance(old, float) else int(old * f)
        elif action in ("set", "scale"):
            parent[path[-1]] = draw(values)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=12))] = draw(values)
    return base_name, d


def _param_value(p):
    """A value of the declared type, anywhere in (and a little beyond) its
    declared range: valid to the loader, unusual for the core."""
    if p.choices is not None and p.type in ("str", "int"):
        return st.sampled_from(p.choices)
    if p.type == "bool":
        return st.booleans()
    lo = p.range.lo if p.range is not None and p.range.lo is not None else -1e6
    hi = p.range.hi if p.range is not None and p.range.hi is not None else 1e6
    if p.type == "int":
        return st.integers(min_value=int(max(lo, -5)), max_value=int(min(hi, 3000)))
    if p.type == "float":
        return st.floats(min_value=lo, max_value=hi, allow_nan=False,
                         exclude_min=bool(p.range and p.range.lo_open),
                         exclude_max=bool(p.range and p.range.hi_open))
    return st.nothing()


def _tunable(base: dict):
    """(path, Param) of the keys a user tunes: scheme, materials, DEM."""
    from demps import params as P

    out = [(("scheme", p.name), p) for p in P.params_in("scheme") if p.type != "str"
           or p.choices] + [(("time", "courant_max"), P.lookup("time", "courant_max"))]
    for m in base["materials"]:
        out += [(("materials", m, p.name), p) for p in P.params_in("materials.<name>")
                if p.name != "phase"]
    if "dem" in base:
        out += [(("dem", p.name), p) for p in P.params_in("dem") if p.name != "wall_material"]
    return out


@st.composite
def tuned_case(draw):
    """A valid-looking case with a few tunable parameters set to values
    anywhere in their declared ranges."""
    base_name = draw(st.sampled_from(sorted(BASES)))
    d = copy.deepcopy(BASES[base_name])
    options = _tunable(d)
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        path, p = draw(st.sampled_from(options))
        table = d
        for k in path[:-1]:
            table = table.setdefault(k, {})
        table[path[-1]] = draw(_param_value(p))
    return base_name, d


def _run_a_few_steps(case: Case, out: Path) -> bool:
    """Run a few steps; False if the case was refused when its run was set
    up (a DEM sub-step over its explicit limit: the limit needs the built
    grains), which must leave nothing written."""
    from demps import open_simulation
    from demps.native import is_simulation_error

    end = case.time.dt * STEPS
    case = case.with_overrides(end=end, directory=str(out))
    try:
        sim = open_simulation(case)
    except CaseError as e:
        msg = str(e)
        assert msg.startswith(case.source) and "\n" not in msg.strip(), msg
        return False
    if sim.num_particles > MAX_PARTICLES:
        return True
    try:
        sim.run(quiet=True)
    except Exception as e:  # noqa: BLE001 - a failed run is fine, a crash is not
        assert is_simulation_error(e), f"{type(e).__name__}: {e}"
    return True


@settings(max_examples=400, deadline=20_000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.one_of(mutated_case(), tuned_case()))
def test_a_mutated_case_is_a_clean_error_or_a_valid_run(tmp_path_factory, mutated):
    name, d = mutated
    tmp = tmp_path_factory.mktemp("hostile")
    try:
        case = Case.from_dict(d, source=f"{name}.toml")
    except CaseError as e:
        msg = str(e)
        assert msg.startswith(f"{name}.toml") and "\n" not in msg.strip(), msg
        event("refused by the case loader")
        return
    if case.estimated_particles > MAX_PARTICLES:
        event("valid, too large to run here")
        return
    # The run goes where the case says (relative to the working directory),
    # unless that is outside this test's directory.
    out = Path(case.output.directory)
    if out.is_absolute() or ".." in out.parts:
        out = Path("run")
    old = Path.cwd()
    try:
        os.chdir(tmp)
        ran = _run_a_few_steps(case, out)
    finally:
        os.chdir(old)
    written = {p for p in tmp.rglob("*")}
    if not ran:
        event("refused when its run was set up")
        assert not written, sorted(written)
        return
    event("valid: ran")
    out = tmp / out
    assert written and all(p == out or out in p.parents or p in out.parents
                           for p in written), sorted(written)


# --- whole files through the command line ------------------------------------

toml_like = st.one_of(
    st.binary(max_size=200),
    st.text(max_size=300).map(str.encode),
    st.sampled_from([b"", b"[case]\n", b"[case]\ndim = 2\n", b"\xff\xfe\x00", b"[[[",
                     b"case = 3", b"[case]\ndim = 2\n[particles]\nl0 = 1e-7\n",
                     (ROOT / "cases" / "mud_drop.toml").read_bytes()[:500]]),
)


@settings(max_examples=60, deadline=20_000, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(toml_like)
def test_a_malformed_case_file_is_one_line_on_stderr_and_exit_2(tmp_path_factory, data):
    tmp = tmp_path_factory.mktemp("file")
    case = tmp / "case.toml"
    case.write_bytes(data)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", str(case), "--out", str(tmp / "run"), "--quiet", "--end",
                         "0.001"])
    text = err.getvalue()
    assert code == 2, text
    assert text.count("\n") == 1 and text.startswith("demps: error: ") and str(case) in text
    assert "Traceback" not in text and "--debug" not in text


def test_a_case_too_large_for_the_memory_is_refused_before_it_is_built():
    d = copy.deepcopy(TINY)
    d["particles"]["l0"] = 1e-6
    d["geometry"]["tank"]["max"] = [0.5, 0.5]
    with pytest.raises(CaseError) as e:
        Case.from_dict(d, source="big.toml")
    assert "particles.l0" in str(e.value) and "particles" in str(e.value)


def test_more_frames_than_a_run_can_hold_are_refused():
    d = copy.deepcopy(TINY)
    d["time"]["end"] = 1e300
    with pytest.raises(CaseError) as e:
        Case.from_dict(d, source="long.toml")
    assert "output.interval" in str(e.value) or "time.end" in str(e.value)
    # The same through an override (what `demps run --end` does).
    with pytest.raises(CaseError, match="time.end"):
        Case.from_dict(copy.deepcopy(TINY), source="t.toml").with_overrides(end=1e12)
