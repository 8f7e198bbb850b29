"""The core's key table reaches the Python front unchanged: the generated
`demps/core_keys.py` is the compiled core's `parameter_table()` and
`scheme_presets()`, the declarations and presets of `demps.params` are built
from it, and a case sends the core every key it declares, each at the
default the core itself would take."""
from pathlib import Path

import pytest

core = pytest.importorskip("demps._core")
from core_api import CORE_PARAM_KEYS  # noqa: E402
from demps import core_keys  # noqa: E402
from demps import params as P  # noqa: E402
from demps import reference as R  # noqa: E402
from demps.case import Case  # noqa: E402
from test_case_validation import BASE, SRC  # noqa: E402


def test_core_keys_module_is_the_compiled_cores():
    text = Path(core_keys.__file__).read_text(encoding="utf-8")
    assert text == R.core_keys_text(core), (
        f"python/demps/core_keys.py is out of date with the core: run `{R.REGENERATE}`, "
        "reinstall and commit the result")


@pytest.mark.parametrize("name", sorted(core.scheme_presets()))
def test_python_preset_is_the_cores(name):
    preset = core.scheme_presets()[name]
    for k in core.parameter_table():
        section, _, key = (k["case_key"] or "").partition(".")
        if section != "scheme" or key == "name":
            continue
        want = preset[k["key"]] if k["default_from"] == "preset" else k["default"]
        got = P.SCHEMES[name][key]
        assert (got, type(got)) == (want, type(want)), f"scheme {name}: {key}"


def test_case_declarations_carry_the_cores_types_and_defaults():
    for k in core.parameter_table():
        if k["case_key"] is None:
            continue
        p = P.lookup(*k["case_key"].split(".", 1))
        assert p is not None, k["case_key"]
        choices = None if k["choices"] is None else tuple(k["choices"])
        assert (p.type, p.choices) == (k["type"], choices), k["case_key"]
    assert P.lookup("scheme", "name").default == next(
        k["default"] for k in core.parameter_table() if k["key"] == "scheme")


def test_params_keys_sent_are_the_cores():
    sent = Case.from_dict(BASE, source=SRC).sim_params()
    assert set(sent) == CORE_PARAM_KEYS == {k["key"] for k in core.parameter_table()}


def test_a_default_case_sends_the_cores_own_defaults():
    """What the binding takes for an omitted key is what a case file that
    omits it resolves to: no layer has a default of its own."""
    sent = Case.from_dict(BASE, source=SRC).sim_params()
    presets = core.scheme_presets()
    for k in core.parameter_table():
        if k["default_from"] == "fixed" and k["case_key"] is not None:
            assert sent[k["key"]] == k["default"], k["key"]
        elif k["default_from"] == "preset":
            assert sent[k["key"]] == presets[sent["scheme"]][k["key"]], k["key"]
    assert sent["scheme"] == P.lookup("scheme", "name").default


def test_the_binding_alone_takes_the_same_defaults():
    """A core built from the required keys only runs bit for bit as one
    given every key of a default case."""
    import numpy as np

    from demps.geometry import build_particles

    case = Case.from_dict(BASE, source=SRC)
    full = case.sim_params()
    # the keys without a default, and those the front computes from the tank
    required = {k["key"]: full[k["key"]] for k in core.parameter_table()
                if k["default_from"] == "required" or k["case_key"] is None}
    p = build_particles(case)
    runs = []
    for params in (full, required):
        sim = core.Simulation(case.dim, p.positions, p.velocities, p.kind, p.density,
                              p.viscosity, params)
        sim.advance(5 * case.time.dt)
        runs.append((sim.positions(), sim.pressure()))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)


def test_regenerate_command_writes_core_keys(tmp_path):
    import subprocess
    import sys

    src = tmp_path / "src"
    src.mkdir()
    run = [sys.executable, "-m", "demps.reference", "--docs", str(tmp_path / "docs"),
           "--source", str(src)]
    assert subprocess.run(run + ["--check"], capture_output=True).returncode == 1
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (src / R.CORE_KEYS_FILE).read_text(encoding="utf-8") == R.core_keys_text(core)
    assert "reinstall" in r.stdout  # the docs derive from it
    assert subprocess.run(run + ["--check"], capture_output=True).returncode == 0
