"""The scheme presets declared in Python (params.py) are the core's own."""
import pytest

core = pytest.importorskip("demps._core")
from demps.params import SCHEMES  # noqa: E402


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_python_preset_matches_core(name):
    rust = core.scheme_defaults(name)
    py = SCHEMES[name]
    for key, value in rust.items():
        assert py[key] == value, f"scheme {name}: {key} is {py[key]!r} in params.py, {value!r} in the core"
