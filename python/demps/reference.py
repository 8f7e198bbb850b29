"""The case-file reference, its JSON schema and a commented default case,
all generated from the one declaration of the parameters in `demps.params`;
and `demps/core_keys.py`, the core's key table that `demps.params` builds on,
generated from the compiled core.

    python -m demps.reference            # rewrite docs/case-reference.md, docs/case.schema.json
                                         # and (core built) python/demps/core_keys.py
    python -m demps.reference --check    # exit 1 if one is out of date

`demps show-defaults [--scheme S] [--dim D]` prints `defaults_toml(S, D)`:
every section and key with its meaning, unit, range and equation as
comments, the defaults as values (commented out where they are derived
from other values) and working example values for the required keys, so
that the printed text is itself a runnable case.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import textwrap
from pathlib import Path
from typing import Any

from . import params as P
from .case import fmt_value
from .native import load_core

__all__ = ["REGENERATE", "REFERENCE_FILE", "SCHEMA_FILE", "CORE_KEYS_FILE", "EXAMPLES",
           "reference_markdown", "case_schema", "schema_text", "defaults_toml",
           "core_keys_text", "generated_files", "main"]

#: the command that rewrites the generated files (named in their headers and
#: in the message of the test that finds them stale)
REGENERATE = "python -m demps.reference"
REFERENCE_FILE = "case-reference.md"
SCHEMA_FILE = "case.schema.json"
#: the core's key table, in the package's source directory
CORE_KEYS_FILE = "core_keys.py"

#: Values of the required keys (and of viscosity, required for a liquid) in
#: the case `demps show-defaults` prints: a water column collapsing in a
#: small tank, for the commented-out [[geometry.lump]] a lump that fits
#: beside it, and for the commented-out [[probes]] a pressure sensor on the
#: right wall.
EXAMPLES: dict[int, dict[str, Any]] = {
    2: {
        "particles.l0": 0.01,
        "time.end": 0.5,
        "time.dt": 1.0e-3,
        "materials.<name>.density": 1000.0,
        "materials.<name>.viscosity": 1.0e-6,
        "geometry.tank.min": [0.0, 0.0],
        "geometry.tank.max": [0.2, 0.2],
        "geometry.block.material": "water",
        "geometry.block.min": [0.0, 0.0],
        "geometry.block.max": [0.1, 0.1],
        "geometry.lump.material": "water",
        "geometry.lump.center": [0.15, 0.15],
        "geometry.shape.type": "disk",
        "probes.name": "bottom_right",
        "probes.kind": "pressure",
        "probes.position": [0.2, 0.005],
    },
    3: {
        "particles.l0": 0.01,
        "time.end": 0.3,
        "time.dt": 1.0e-3,
        "materials.<name>.density": 1000.0,
        "materials.<name>.viscosity": 1.0e-6,
        "geometry.tank.min": [0.0, 0.0, 0.0],
        "geometry.tank.max": [0.1, 0.1, 0.15],
        "geometry.block.material": "water",
        "geometry.block.min": [0.0, 0.0, 0.0],
        "geometry.block.max": [0.05, 0.05, 0.05],
        "geometry.lump.material": "water",
        "geometry.lump.center": [0.05, 0.05, 0.1],
        "geometry.shape.type": "sphere",
        "probes.name": "bottom_right",
        "probes.kind": "pressure",
        "probes.position": [0.1, 0.05, 0.005],
    },
}
#: the material name of the example
_EXAMPLE_MATERIAL = "water"

#: Optional sections that `show-defaults` prints commented out, and why.
_COMMENTED_SECTIONS = {
    "geometry.lump": "optional: uncomment to add a lump (repeat the table for more)",
    "geometry.shape": "optional: uncomment to add a shape (repeat the table for more; each "
                      "type takes its own keys: see the meaning of type)",
    "probes": "optional: uncomment to add a sensor (repeat the table for more; a gauge "
              "takes x (and y) and half_width instead of position, size and reading)",
    "dem": 'only for case.framework = "dem" or "dem-mps": uncomment with one of those',
}

_TYPE_NAMES = {"float": "number", "int": "integer", "bool": "boolean", "str": "string",
               "vector": "vector", "list[str]": "list of strings",
               "list[vector]": "list of vectors (case.dim numbers each)",
               "spin": "number (2D) or vector (3D)"}


# --- shared descriptions ---------------------------------------------------------

def _is_scheme_preset(p: P.Param) -> bool:
    """A [scheme] key whose default comes from the preset scheme.name."""
    return p.section == "scheme" and all(p.name in s for s in P.SCHEMES.values())


def _presets(p: P.Param) -> str:
    """'paper: 2.1, modern: 3.1' for a [scheme] key."""
    return ", ".join(f"{s}: {fmt_value(v[p.name])}" for s, v in P.SCHEMES.items())


def type_text(p: P.Param) -> str:
    t = _TYPE_NAMES[p.type]
    if p.type == "vector":
        t = "vector (case.dim numbers)"
    if p.keyword is not None:
        t += f' or "{p.keyword}"'
    return t


def default_text(p: P.Param) -> str:
    """The default as the docs show it."""
    if p.required:
        return "required"
    if _is_scheme_preset(p):
        return f"from the scheme preset ({_presets(p)})"
    if isinstance(p.default, P.Derived):
        return str(p.default)
    return fmt_value(p.default)


def allowed_text(p: P.Param) -> str:
    parts = []
    if p.choices is not None:
        what = "each one of" if p.type == "list[str]" else "one of"
        parts.append(f"{what} {', '.join(fmt_value(c) for c in p.choices)}")
    if p.range is not None:
        r = str(p.range)
        parts.append(f"each component {r}" if p.type == "vector" else r)
    if p.keyword is not None:
        parts.append(f'or "{p.keyword}"')
    if not parts:
        return {"bool": "true or false", "vector": "finite numbers"}.get(p.type, "any")
    return ", ".join(parts)


def _unit(p: P.Param) -> str:
    return p.unit if p.unit else "-"


def _sentence(s: str) -> str:
    s = s.strip()
    return s if not s or s.endswith((".", ")")) else s + "."


# --- docs/case-reference.md ------------------------------------------------------

def _md(s: str) -> str:
    """Text in a Markdown table cell: no raw HTML, pipes or emphasis."""
    s = re.sub(r"<(?=[A-Za-z/!?])", "&lt;", s)  # would start an HTML tag
    return s.replace("|", "\\|").replace("*", "\\*")


def _code(s: str) -> str:
    return "`" + s.replace("|", "\\|") + "`"


def _toml_header(section: P.Section) -> str:
    name = section.name.replace("<name>", "NAME")
    return f"[[{name}]]" if section.kind == "array_of_tables" else f"[{name}]"


def reference_markdown() -> str:
    out = [
        "# Case-file reference",
        "",
        f"<!-- Generated from python/demps/params.py by `{REGENERATE}`; do not edit. -->",
        "",
        "Every key a demps case file (TOML) accepts: its type, unit, default, allowed "
        "values, meaning and the equation it enters. The same declaration "
        "(`python/demps/params.py`) drives the case loader, so this page, the loader "
        f"and the JSON schema [`{SCHEMA_FILE}`]({SCHEMA_FILE}) cannot disagree; after "
        f"changing a parameter run `{REGENERATE}` (a test fails until you do).",
        "",
        "* `demps show-defaults [--scheme paper|modern] [--dim 2|3]` prints a complete, "
        "commented case with every key below; it runs as it is.",
        "* Vectors have `case.dim` components (2 or 3); the last axis is vertical.",
        "* *required*: the key has no default. A default in words is derived from other "
        "values when the case is loaded.",
        "* The `[scheme]` keys take their defaults from the preset `scheme.name` "
        "(`paper` or `modern`, see [physics.md](physics.md) §14); a key given in "
        "`[scheme]` overrides the preset.",
        f"* Editors that read JSON Schema for TOML (Taplo, Even Better TOML) check case "
        f"files against [`{SCHEMA_FILE}`]({SCHEMA_FILE}); the repository's `.taplo.toml` "
        "associates it with `cases/*.toml`. The loader also checks what a schema cannot "
        "(vector lengths against `case.dim`, geometry fitting the tank, the Courant limit).",
        "",
        "Sections:",
        "",
    ]
    for s in P.SECTIONS.values():
        anchor = _toml_header(s).strip("[]").replace(".", "").lower()
        req = " (required)" if s.required else ""
        out.append(f"* [`{_toml_header(s)}`](#{anchor}){req}: {_md(s.doc)}")
    for s in P.SECTIONS.values():
        out += ["", f"## {_toml_header(s).strip('[]')}", ""]
        kind = {"table": "A table", "named_tables": "One table per name",
                "array_of_tables": "An array of tables (zero or more)"}[s.kind]
        out.append(f"`{_toml_header(s)}`: {kind}, {'required' if s.required else 'optional'}. "
                   f"{_md(s.doc)}")
        out += ["", "| key | type | unit | default | allowed | meaning | equation |",
                "|---|---|---|---|---|---|---|"]
        for p in P.params_in(s.name):
            eq = _code(p.equation) if p.equation else ""
            out.append(f"| `{p.name}` | {_md(type_text(p))} | {_md(_unit(p))} | "
                       f"{_md(default_text(p))} | {_md(allowed_text(p))} | "
                       f"{_md(_sentence(p.doc))} | {eq} |")
    out += ["", "## Scheme presets", "",
            "The defaults of the `[scheme]` keys under each `scheme.name`:", "",
            "| key | " + " | ".join(f"`{s}`" for s in P.SCHEMES) + " |",
            "|---|" + "---|" * len(P.SCHEMES)]
    for p in P.params_in("scheme"):
        if _is_scheme_preset(p):
            out.append(f"| `scheme.{p.name}` | "
                       + " | ".join(_code(fmt_value(v[p.name])) for v in P.SCHEMES.values())
                       + " |")
    return "\n".join(out) + "\n"


# --- docs/case.schema.json --------------------------------------------------------

def _value_schema(p: P.Param) -> dict:
    def bounded(s: dict) -> dict:
        r = p.range
        if r is not None:
            if r.lo is not None:
                s["exclusiveMinimum" if r.lo_open else "minimum"] = _json_num(r.lo)
            if r.hi is not None:
                s["exclusiveMaximum" if r.hi_open else "maximum"] = _json_num(r.hi)
        return s

    if p.type == "float":
        s = bounded({"type": "number"})
    elif p.type == "int":
        s = bounded({"type": "integer"})
    elif p.type == "bool":
        s = {"type": "boolean"}
    elif p.type == "str":
        s = {"type": "string"}
    elif p.type == "vector":
        s = {"type": "array", "items": bounded({"type": "number"}), "minItems": 2,
             "maxItems": 3}
    elif p.type == "list[vector]":
        s = {"type": "array", "items": {"type": "array", "items": {"type": "number"},
                                        "minItems": 2, "maxItems": 3}}
    elif p.type == "spin":
        s = {"anyOf": [{"type": "number"},
                       {"type": "array", "items": {"type": "number"}, "minItems": 3,
                        "maxItems": 3}]}
    elif p.type == "list[str]":
        item: dict = {"type": "string"}
        if p.choices is not None:
            item["enum"] = list(p.choices)
        s = {"type": "array", "items": item}
    else:  # pragma: no cover - params._check_table forbids it
        raise AssertionError(p.type)
    if p.choices is not None and p.type != "list[str]":
        s["enum"] = list(p.choices)
    if p.keyword is not None:
        s = {"anyOf": [s, {"const": p.keyword}]}
    return s


def _json_num(x: float) -> int | float:
    return int(x) if float(x).is_integer() else x


def _description(p: P.Param) -> str:
    parts = [_sentence(p.doc)]
    if p.unit:
        parts.append(f"Unit: {p.unit}.")
    parts.append("Required." if p.required else f"Default: {default_text(p)}.")
    if p.equation:
        parts.append(f"Equation: {p.equation}.")
    return " ".join(parts)


def _table_schema(section: P.Section) -> dict:
    props = {}
    for p in P.params_in(section.name):
        s = _value_schema(p)
        s["description"] = _description(p)
        if not (p.required or isinstance(p.default, P.Derived) or _is_scheme_preset(p)):
            s["default"] = p.default
        props[p.name] = s
    out = {"type": "object", "description": section.doc, "properties": props,
           "additionalProperties": False}
    required = [p.name for p in P.params_in(section.name) if p.required]
    if required:
        out["required"] = required
    return out


def case_schema() -> dict:
    """JSON Schema (draft 2020-12) of a case file, as parsed from TOML."""
    top: dict[str, dict] = {}
    top_required: list[str] = []
    for s in P.SECTIONS.values():
        table = _table_schema(s)
        head, _, rest = s.name.partition(".")
        if s.kind == "named_tables":
            node = {"type": "object", "description": s.doc, "minProperties": 1,
                    "patternProperties": {"^.+$": table}, "additionalProperties": False}
        elif s.kind == "array_of_tables":
            node = {"type": "array", "description": s.doc, "items": table}
        else:
            node = table
        if not rest or s.kind == "named_tables":
            top[head] = node
            if s.required:
                top_required.append(head)
            continue
        parent = top.setdefault(head, {"type": "object", "properties": {},
                                       "additionalProperties": False})
        parent["properties"][rest] = node
        if s.required:
            parent.setdefault("required", []).append(rest)
            if head not in top_required:
                top_required.append(head)
    if "geometry" in top:
        top["geometry"]["description"] = "The tank and the particle shapes in it."
        shapes = [k for k, v in top["geometry"]["properties"].items() if v["type"] == "array"]
        top["geometry"]["anyOf"] = [{"required": [k]} for k in shapes]
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "demps case file",
        "description": f"A demps case (TOML). Generated from python/demps/params.py by "
                       f"`{REGENERATE}`; see docs/{REFERENCE_FILE}.",
        "type": "object",
        "properties": top,
        "required": top_required,
        "additionalProperties": False,
    }


def schema_text() -> str:
    return json.dumps(case_schema(), indent=2, ensure_ascii=False) + "\n"


# --- demps show-defaults ------------------------------------------------------------

def _comment(text: str, prefix: str = "# ") -> list[str]:
    return textwrap.wrap(text, width=88, initial_indent=prefix, subsequent_indent=prefix,
                         break_on_hyphens=False, break_long_words=False) or [prefix.rstrip()]


def _param_lines(p: P.Param, scheme: str, dim: int, commented: bool) -> list[str]:
    """The comment lines and the value line of one key."""
    facts = [f"type: {type_text(p)}"]
    if p.unit:
        facts.append(f"unit: {p.unit}")
    facts.append(f"allowed: {allowed_text(p)}")
    example = EXAMPLES[dim].get(p.key)
    # the default where the value line below does not show it
    if (_is_scheme_preset(p) or p.key == "scheme.name" or (example is not None and not p.required)
            or (isinstance(p.default, P.Derived) and p.keyword is not None)):
        facts.append(f"default: {default_text(p)}")
    if p.equation:
        facts.append(f"equation: {p.equation}")
    out = [""] + _comment(_sentence(p.doc)) + _comment("; ".join(facts))
    off = "# " if commented else ""
    if p.key == "case.dim":
        return out + [f"{off}{p.name} = {dim}  # required"]
    if p.required and example is None:
        raise KeyError(f"reference.EXAMPLES[{dim}] has no example value for the required "
                       f"key {p.key}")
    if example is not None:
        tag = "required, an example value" if p.required else "an example value"
        return out + [f"{off}{p.name} = {fmt_value(example, limit=10_000)}  # {tag}"]
    if _is_scheme_preset(p):
        value = P.SCHEMES[scheme][p.name]
    elif p.key == "scheme.name":
        value = scheme
    elif isinstance(p.default, P.Derived) and p.keyword is not None:
        value = p.keyword  # the keyword is how the file asks for the derived default
    elif isinstance(p.default, P.Derived):
        return out + _comment(f"{p.name} = {p.default} (derived)")
    else:
        value = p.default
    return out + [f"{off}{p.name} = {fmt_value(value, limit=10_000)}"]


def defaults_toml(scheme: str = P.lookup("scheme", "name").default, dim: int = 2) -> str:
    """A complete, commented case (every section and key) that runs as printed."""
    if scheme not in P.SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; one of {', '.join(P.SCHEMES)}")
    if dim not in EXAMPLES:
        raise ValueError(f"dim must be one of {', '.join(map(str, EXAMPLES))}, not {dim!r}")
    out = _comment(
        f"A demps case with every key (scheme {scheme}, {dim}D), printed by `demps "
        f"show-defaults --scheme {scheme} --dim {dim}`. Each key is preceded by its meaning "
        f"and its type, unit, allowed values and equation, and set to its default. Keys "
        f"marked required have no default: their values are a working example, a water "
        f"column collapsing in a small tank. Defaults that depend on other values are shown "
        f"as comments ending in (derived). Reference: docs/{REFERENCE_FILE}.")
    for s in P.SECTIONS.values():
        header = _toml_header(s).replace("NAME", _EXAMPLE_MATERIAL)
        why = _COMMENTED_SECTIONS.get(s.name)
        out += ["", ""] + _comment(s.doc)
        if why:
            out += _comment(why[0].upper() + why[1:] + ".")
        out += [("# " if why else "") + header]
        for p in P.params_in(s.name):
            out += _param_lines(p, scheme, dim, commented=why is not None)
    return "\n".join(out) + "\n"


# --- demps/core_keys.py -------------------------------------------------------------

def core_keys_text(core) -> str:
    """demps/core_keys.py as the compiled core `core` declares its keys."""
    def entry(k: dict) -> str:
        k = dict(k, choices=None if k["choices"] is None else tuple(k["choices"]))
        return "    {" + ", ".join(f"{n!r}: {v!r}" for n, v in k.items()) + "},"

    out = [
        '"""The parameter keys of the core, as `demps._core.parameter_table()` and',
        "`scheme_presets()` declare them: `Params::KEYS` in crates/demps-core/src/params.rs,",
        "the one place a key and its default are written. `demps.params` takes the type,",
        "choices and default of these case keys from here; `Case.sim_params` sends them.",
        "",
        f"Generated from the compiled core by `{REGENERATE}`; do not edit",
        '(tests/test_scheme_presets.py fails when this differs from the core)."""',
        "",
        "from math import inf  # noqa: F401 - a default may be infinite",
        "",
        "#: key, case_key (None: computed by the front), type, choices, default_from",
        '#: ("required", "preset": from SCHEMES, "fixed": `default`), default',
        "KEYS = [",
        *(entry(k) for k in core.parameter_table()),
        "]",
        "",
        "#: The value of every \"preset\" key in each scheme preset.",
        "PRESETS = {",
    ]
    for name, values in core.scheme_presets().items():
        out.append(f"    {name!r}: {{")
        out += [f"        {k!r}: {v!r}," for k, v in values.items()]
        out.append("    },")
    return "\n".join(out + ["}", ""])


# --- python -m demps.reference -----------------------------------------------------

def generated_files() -> dict[str, str]:
    """File name (in docs/) -> its generated text."""
    return {REFERENCE_FILE: reference_markdown(), SCHEMA_FILE: schema_text()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m demps.reference",
        description=f"Rewrite docs/{REFERENCE_FILE} and docs/{SCHEMA_FILE} from "
                    f"python/demps/params.py, and {CORE_KEYS_FILE} from the compiled core.")
    ap.add_argument("--docs", default="docs", metavar="DIR",
                    help="directory of the generated files (default: docs)")
    ap.add_argument("--source", default="python/demps", metavar="DIR",
                    help=f"package source directory of {CORE_KEYS_FILE}, written when the "
                         "core is built and the directory exists (default: python/demps)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a file is missing or out of date")
    args = ap.parse_args(argv)
    docs, source = Path(args.docs), Path(args.source)
    files = {docs / name: text for name, text in generated_files().items()}
    core = _core_or_none()
    if core is not None and source.is_dir():
        files[source / CORE_KEYS_FILE] = core_keys_text(core)
    stale = []
    for path, text in files.items():
        current = path.read_text(encoding="utf-8") if path.is_file() else None
        if current == text:
            continue
        stale.append(path)
        if not args.check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"demps: wrote {path}")
            if path.name == CORE_KEYS_FILE:
                print(f"demps: the docs derive from {path}: reinstall (pip install .) and run "
                      f"`{REGENERATE}` again")
    if args.check and stale:
        for path in stale:
            print(f"demps: {path} is out of date; run `{REGENERATE}`", file=sys.stderr)
        return 1
    return 0


def _core_or_none():
    try:
        return load_core()
    except ImportError:
        return None


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
