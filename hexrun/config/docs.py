"""docs/config.md's tables, rendered from the keys' declarations
(:class:`~hexrun.config.param.Param`): :func:`markdown_table` for one table, and
:func:`with_tables` to put them between their markers in the page, so that a test can check
that the page holds exactly the generated tables."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Any

from hexrun.config.param import (
    BOOLEAN,
    INTEGER,
    NAMES,
    NUMBERS,
    STRING,
    Param,
    number_text,
)

BEGIN, END = "<!-- generated from the declarations: {name} -->", "<!-- end of generated table -->"
"""The markers around a generated table in the page."""
_KIND_UNIT = {BOOLEAN: "bool", STRING: "string", INTEGER: "integer", NAMES: "names"}


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        return v
    if isinstance(v, tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]" if v else "[]"
    if isinstance(v, float) and not v.is_integer():
        return f"{v:.6g}"
    return number_text(v)


def unit_text(p: Param) -> str:
    """The unit column: what the key is written in."""
    if p.unit_text:
        return p.unit_text
    if p.unit.name:
        return p.unit.name + (f", {p.n} values" if p.kind == NUMBERS and p.n else "")
    return _KIND_UNIT.get(p.kind, "-")


def default_text(p: Param) -> str:
    """The default column, in the key's unit ("-": the key must be present)."""
    if p.default_text:
        return p.default_text
    if p.required or p.default is None:
        return "-"
    return _value(p.unit.shown(p.default))


def bounds_text(p: Param) -> str:
    """The bounds column: the range in the key's unit, the choices, an extra rule."""
    parts = []
    if p.choices is not None:
        parts.append(" | ".join(str(c) for c in p.choices))
    b = p.bounds()
    if b and p.kind == NUMBERS:
        parts.append(f"every entry {'in ' if b[0] in '([' else ''}{b}")
    elif b:
        parts.append(b)
    if p.rule is not None:
        parts.append(p.rule[1])
    return "; ".join(parts) or "-"


def markdown_table(params: Iterable[Param]) -> str:
    """A markdown table of ``params``: key, unit, default, bounds, meaning (and, when any
    parameter says what to change for another robot, port)."""
    params = tuple(params)
    port = any(p.port for p in params)
    head = ["key", "unit", "default", "bounds", "meaning"] + (["port"] if port else [])
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for p in params:
        row = [f"`{p.key}`", unit_text(p), default_text(p), bounds_text(p), p.meaning]
        if port:
            row.append(p.port)
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return "\n".join(lines)


def with_tables(page: str, tables: Mapping[str, str]) -> str:
    """``page`` with the text between each table's markers replaced by the table.

    Raises:
        KeyError: the page has a marker for a table not in ``tables``, or lacks one.
    """
    found: list[str] = []

    def put(match: re.Match[str]) -> str:
        name = match.group(1)
        found.append(name)
        return f"{BEGIN.format(name=name)}\n{tables[name]}\n{END}"

    pattern = re.escape(BEGIN).replace(re.escape("{name}"), "(.+?)") + r"\n.*?" + re.escape(END)
    out = re.sub(pattern, put, page, flags=re.S)
    missing = set(tables) - set(found)
    if missing:
        raise KeyError(f"no markers for the tables {sorted(missing)}")
    return out
