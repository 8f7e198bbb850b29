"""The params keys of `demps._core.Simulation`, from the core's own table
(`demps.core_keys`, generated from it); `tests/test_scheme_presets.py`
checks that table against the compiled core."""

import sys
from pathlib import Path

try:
    import demps  # noqa: F401
except ImportError:  # not installed: use the source tree
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from demps import core_keys  # noqa: E402

CORE_PARAM_KEYS = frozenset(k["key"] for k in core_keys.KEYS)
