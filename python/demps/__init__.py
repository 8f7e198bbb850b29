"""demps: DEM-MPS particle solver for solid-liquid two-phase flow.

The numerics live in the compiled Rust core `demps._core`; this package reads
case files, builds particle layouts, runs the time loop with progress output
and writes results. Importing it does not need the compiled core: that is
loaded when a `Simulation` is built.

    import demps
    case = demps.load_case("cases/dam_break.toml")
    sim = demps.Simulation.from_case(case)
    sim.run(end=0.1)
    print(sim.diagnostics())
"""

import os as _os
from importlib import metadata as _metadata

# numpy's BLAS threads spin for a while after each call and would take the
# cores from the core's own worker pool; demps does no heavy BLAS work.
# (Takes effect only when demps is imported before numpy.)
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:
    __version__ = _metadata.version("demps")
except _metadata.PackageNotFoundError:  # running from a source tree, not installed
    __version__ = "0.0.0+unknown"

from .case import Case, CaseError, load_case
from .native import CoreNotBuiltError
from .dem_simulation import DemSimulation, open_simulation
from .simulation import Simulation

__all__ = ["__version__", "Case", "CaseError", "CoreNotBuiltError", "DemSimulation",
           "Simulation", "open_simulation",
           "SimulationError", "load_case"]


def __getattr__(name):
    # _core.SimulationError without importing the core at package import time
    if name == "SimulationError":
        from .native import load_core

        return load_core().SimulationError
    raise AttributeError(f"module 'demps' has no attribute {name!r}")
