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


def test_params_keys_sent_are_the_cores():
    from core_api import CORE_PARAM_KEYS

    # The core also takes "scheme" (a preset name), which the front never
    # needs: it sends every piece explicitly.
    assert set(core.param_keys()) - {"scheme"} == set(CORE_PARAM_KEYS)
