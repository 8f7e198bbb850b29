"""The modules of crates/demps-core/src/mps/ import each other without a
circle: kernel under stencil under the operators, surface tests, ghosts
and PPE. Read from the Rust sources; needs no compiled core."""

from __future__ import annotations

import re
from pathlib import Path

from import_graph import find_cycle


MPS = Path(__file__).resolve().parent.parent / "crates" / "demps-core" / "src" / "mps"

# `crate::mps::X` and `super::X` (the parent of a file in mps/ is mps), as a
# path or the head of a `use` group.
PATH = re.compile(r"\b(?:crate::mps|super)::(\{|[A-Za-z_]\w*)")


def strip_comments(src: str) -> str:
    """Rust source without // and /* */ comments (doc links are no imports)."""
    src = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    return re.sub(r"//[^\n]*", "", src)


def group_heads(src: str, start: int) -> list[str]:
    """The first name of every item of the `{...}` group opening at `start`."""
    depth, item, items = 0, "", []
    for ch in src[start:]:
        if ch == "{":
            depth += 1
            if depth == 1:
                continue
        elif ch == "}":
            depth -= 1
            if depth == 0:
                items.append(item)
                break
        if depth == 1 and ch == ",":
            items.append(item)
            item = ""
        else:
            item += ch
    return [m.group(0) for m in (re.match(r"[A-Za-z_]\w*", s.strip()) for s in items) if m]


def referenced(src: str, modules: set[str]) -> set[str]:
    """The mps modules that `src` (one file of mps/) names."""
    found = set()
    src = strip_comments(src)
    for m in PATH.finditer(src):
        heads = group_heads(src, m.start(1)) if m.group(1) == "{" else [m.group(1)]
        found.update(h for h in heads if h in modules)
    return found


def mps_graph() -> dict[str, set[str]]:
    files = {p.stem: p for p in MPS.glob("*.rs") if p.stem != "mod"}
    modules = set(files)
    return {name: referenced(p.read_text(encoding="utf-8"), modules) - {name} for name, p in files.items()}


def test_find_cycle_reports_a_cycle_and_accepts_a_dag():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set(), "d": {"a", "c"}}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"x": {"y"}, "y": {"y"}}) == ["y", "y"]
    assert find_cycle({"p": {"q"}}) is None  # q is only a target


def test_references_are_read_from_paths_and_use_groups():
    mods = {"kernel", "stencil", "ppe"}
    src = """
    use super::{kernel::{weight, LatticeReference}, stencil::Stencil};
    // use super::ppe::X;  (a comment, no import)
    fn f() { let _ = crate::mps::ppe::NONE; }
    use super::*;
    """
    assert referenced(src, mods) == {"kernel", "stencil", "ppe"}
    assert referenced("use super::stencil;", mods) == {"stencil"}
    assert referenced("/// [`X`]: super::ppe::X\nuse super::helper;", mods) == set()


def test_mps_modules_import_each_other_without_a_circle():
    graph = mps_graph()
    cycle = find_cycle(graph)
    edges = ", ".join(f"{a} -> {b}" for a in sorted(graph) for b in sorted(graph[a]))
    assert cycle is None, f"import circle in mps/: {' -> '.join(cycle)} (edges: {edges})"
    # The parser must see the layer it guards, or the test proves nothing.
    assert "kernel" in graph["stencil"] and "stencil" in graph["operators"], edges
