"""The installed package's version, in a module of its own so that any
module can read it without importing the package's `__init__` (which
imports the simulations and the orchestration)."""

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("demps")
except _metadata.PackageNotFoundError:  # running from a source tree, not installed
    __version__ = "0.0.0+unknown"
