"""The import structure of python/demps/, read from the source with `ast`
(no import of the package, so no compiled core is needed).

* No import circle among the package's modules, counting module-level and
  function-local imports, relative (`from . import x`, `from .x import y`)
  and absolute (`import demps.x`, `from demps.x import y`).
* No function-local import of a module of the package: a local import is
  how a circle hides. Local imports are for heavy optional third-party
  modules only (matplotlib, av, h5py, tqdm).
* Each module imports only from its own layer or the layers below it
  (LAYERS; docs/architecture.md describes them).
"""

from __future__ import annotations

import ast
from pathlib import Path

from import_graph import find_cycle

PKG = Path(__file__).resolve().parents[1] / "python" / "demps"

#: Bottom up. A module may import from its own layer (without a circle) and
#: from the layers before it.
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    # core_keys: the core's key table, generated (demps.reference), imports nothing
    ("base", ("demps._version", "demps.native", "demps.progress", "demps.core_keys",
              "demps.shipped", "demps.wavemaker")),
    ("declarations", ("demps.frameworks", "demps.params", "demps.shapes", "demps.case",
                      "demps.geometry",
                      "demps.reference", "demps.sweepfile")),
    ("measures", ("demps.solid_metrics",)),
    ("storage", ("demps.rundir", "demps.output", "demps.checkpoint")),
    ("run loop", ("demps.runner",)),
    ("simulations", ("demps.attachments", "demps.simulation", "demps.dem_simulation")),
    ("analysis", ("demps.plot", "demps.figures", "demps.info", "demps.validation",
                  "demps.validation.correspondence", "demps.validation.coupling", "demps.validation.couette", "demps.validation.dam_break",
                  "demps.validation.hydrostatic",
                  "demps.validation.potential_flow", "demps.validation.pressure",
                  "demps.validation.pressure_noise", "demps.validation.rheology",
                  "demps.validation.slump", "demps.validation.solids", "demps.validation.suite",
                  "demps.validation.surface_walls", "demps.validation.turbulence",
                  "demps.validation.viscous_term", "demps.validation.waves")),
    ("orchestration", ("demps.orchestrate", "demps.compare", "demps.sweeps",
                       "demps.calibrate")),
    ("command line", ("demps.cli", "demps.__main__")),
    ("public API", ("demps",)),
]
LAYER_OF = {m: i for i, (_, mods) in enumerate(LAYERS) for m in mods}


def module_name(path: Path) -> str:
    parts = ["demps", *path.relative_to(PKG).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _resolve(target: str) -> str | None:
    """The package module an imported name lives in (None: not the package's)."""
    if target != "demps" and not target.startswith("demps.") or target.startswith("demps._core"):
        return None  # third-party, standard library or the compiled core
    while target not in MODULES:
        target = target.rpartition(".")[0]  # `from .x import name`: name is in x
    return target


def parse_imports(src: str, name: str, is_package: bool = False) -> list[tuple[str, int, bool]]:
    """(package module, line, function-local) for each import in the source
    `src` of module `name`."""
    tree = ast.parse(src, name)
    package = name if is_package else name.rpartition(".")[0]
    local: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            local |= {id(n) for n in ast.walk(node) if n is not node}
    found = []
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # `from . import x` imports the module x where there is one
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod
                       for a in node.names]
        for t in targets:
            m = _resolve(t)
            if m is not None and m != name:
                found.append((m, node.lineno, id(node) in local))
    return sorted(set(found), key=lambda f: (f[1], f[0]))


def imports(name: str) -> list[tuple[str, int, bool]]:
    path = MODULES[name]
    return parse_imports(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")


GRAPH = {name: imports(name) for name in MODULES}


def test_the_checker_sees_every_form_of_import():
    src = ("from . import params as P\nfrom .case import Case\nimport demps.output\n"
           "from demps.geometry import KIND_FLUID\nfrom . import __version__\n"
           "import numpy\nfrom demps._core import Simulation\n"
           "def f():\n    from .runner import run\n    import matplotlib\n"
           "class C:\n    def g(self):\n        from .plot import find_frames\n")
    assert parse_imports(src, "demps.probe") == [
        ("demps.params", 1, False), ("demps.case", 2, False), ("demps.output", 3, False),
        ("demps.geometry", 4, False), ("demps", 5, False), ("demps.runner", 9, True),
        ("demps.plot", 13, True)]
    assert parse_imports("from ..case import Case\nfrom . import hydrostatic\n",
                         "demps.validation.dam_break") == [
        ("demps.case", 1, False), ("demps.validation.hydrostatic", 2, False)]


def test_no_import_circle():
    cycle = find_cycle({n: sorted({m for m, _, _ in deps}) for n, deps in GRAPH.items()})
    assert cycle is None, "import circle in python/demps/: " + " -> ".join(cycle)


def test_no_function_local_import_of_the_package():
    hidden = [f"{MODULES[n].relative_to(PKG.parent)}:{line} imports {m}"
              for n, deps in GRAPH.items() for m, line, local in deps if local]
    assert not hidden, "function-local imports of package modules:\n" + "\n".join(hidden)


def test_every_module_has_a_layer():
    assert set(MODULES) - set(LAYER_OF) == set(), "add the new modules to LAYERS"
    assert set(LAYER_OF) - set(MODULES) == set(), "LAYERS names modules that do not exist"


def test_modules_import_only_from_their_layer_and_below():
    up = [f"{n} ({LAYERS[LAYER_OF[n]][0]}) imports {m} ({LAYERS[LAYER_OF[m]][0]}) "
          f"at line {line}"
          for n, deps in GRAPH.items() for m, line, _ in deps
          if n in LAYER_OF and m in LAYER_OF and LAYER_OF[m] > LAYER_OF[n]]
    assert not up, "imports from a higher layer:\n" + "\n".join(up)
