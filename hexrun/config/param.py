"""A config parameter declared once: its TOML key, unit, bounds, default and meaning.

:func:`param` puts a :class:`Param` in a dataclass field's metadata (the field holds the SI
value, the default is the field's); :func:`params_of` lists a class's parameters and
:func:`read_params` reads a table against them: the key as the user writes it, bounds in
the user's unit, every problem recorded in the table (none raised), values converted to SI.
:func:`check_params` checks an object made in code against the same bounds (in SI), and
:mod:`hexrun.config.docs` renders the declarations as docs/config.md's tables.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from hexrun.config.table import Table
from hexrun.errors import ConfigError


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""The default of a parameter whose key must be present."""


@dataclass(frozen=True)
class Unit:
    """The unit a key is written in and how it becomes SI.

    Attributes:
        name: as in the key and the messages ("mm", "deg", "s"; "" for none).
        si: the SI unit it converts to ("m", "rad"; ``name`` when no conversion).
        to_si: user value -> SI value (None: the value is SI already). The exact arithmetic
            matters (``v / 1000`` and ``v * 1e-3`` differ in the last bit): each reader keeps
            the operation it has always used.
        per_si: user units per SI unit (1000 for mm), for showing SI values in the user's.
    """

    name: str = ""
    si: str = ""
    to_si: Callable[[float], float] | None = None
    per_si: float = 1.0

    def convert(self, v: Any) -> Any:
        """``v`` (a number or a tuple of them) in SI."""
        if self.to_si is None:
            return v
        if isinstance(v, tuple):
            return tuple(self.to_si(x) for x in v)
        return self.to_si(v)

    def shown(self, v: Any) -> Any:
        """An SI value ``v`` in this unit, for the docs (not bit-exact)."""
        if self.to_si is None or v is None:
            return v
        if isinstance(v, tuple):
            return tuple(x * self.per_si for x in v)
        return v * self.per_si


def si_unit(name: str) -> Unit:
    """A unit that needs no conversion ("s", "N m/rad", "" ...)."""
    return Unit(name, name)


def divided(name: str, si: str, per_si: float) -> Unit:
    """A unit converted as ``v / per_si`` (hexrun's readers: ``v / 1000`` for mm)."""
    return Unit(name, si, lambda v: v / per_si, per_si)


def scaled(name: str, si: str, factor: float) -> Unit:
    """A unit converted as ``v * factor`` (hexsim's readers: ``v * 1e-3`` for mm)."""
    return Unit(name, si, lambda v: v * factor, 1.0 / factor)


NONE = si_unit("")
MM = divided("mm", "m", 1000)
DEG = Unit("deg", "rad", math.radians, math.degrees(1.0))
"""[deg] -> [rad] by ``math.radians``."""

NUMBER, INTEGER, STRING, BOOLEAN, NUMBERS, NAMES, CUSTOM = (
    "number", "integer", "string", "boolean", "numbers", "names", "custom")
"""What a key holds: a finite number, an integer, a string, true/false, a list of ``n``
finite numbers, a list of names without repeats, or something its table's reader reads
itself (``custom``: declared here for the schema and the docs)."""


@dataclass(frozen=True)
class Param:
    """One key of a config table.

    Attributes:
        key: the TOML key as the user writes it (``thickness_mm``).
        meaning: one line for the docs.
        unit: what the key is written in.
        kind: :data:`NUMBER`, :data:`INTEGER`, :data:`STRING`, ... (what the value is).
        lo, hi: bounds in ``unit`` (None: none); for :data:`NUMBERS`, of every entry.
        lo_open, hi_open: the bound itself is excluded.
        choices: the allowed strings (or integers).
        n: entries of a :data:`NUMBERS` list (None: any number of them).
        rule: an extra condition on the value (in ``unit``) and what it allows, in words.
        field: the attribute it sets (filled in by :func:`params_of`).
        default: the attribute's default [SI]; :data:`REQUIRED`: the key must be present.
        default_text: the default in words, for the docs, when it is not a value.
        unit_text: the unit column of the docs, when more than ``unit.name`` is to be said.
        port: what to change for another robot (docs).
    """

    key: str
    meaning: str
    unit: Unit = NONE
    kind: str = NUMBER
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] | None = None
    n: int | None = None
    rule: tuple[Callable[[Any], bool], str] | None = None
    field: str = ""
    default: Any = REQUIRED
    default_text: str = ""
    unit_text: str = ""
    port: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def bounds(self) -> str:
        """The allowed range in words: ``(0, 20]``, ``> 0``, ``>= 1`` ('' when unbounded)."""
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            return (f"{'(' if self.lo_open else '['}{number_text(lo)}, "
                    f"{number_text(hi)}{')' if self.hi_open else ']'}")
        if lo is not None:
            return f"{'>' if self.lo_open else '>='} {number_text(lo)}"
        if hi is not None:
            return f"{'<' if self.hi_open else '<='} {number_text(hi)}"
        return ""

    def in_bounds(self, v: float) -> bool:
        lo, hi = self.lo, self.hi
        return ((lo is None or (v > lo if self.lo_open else v >= lo))
                and (hi is None or (v < hi if self.hi_open else v <= hi)))

    def _unit(self, unit: Unit | None = None) -> str:
        name = (unit or self.unit).name
        return f" [{name}]" if name else ""

    def read(self, key: str, v: Any) -> Any:
        """The SI value of ``v`` as written for ``key``.

        Raises:
            ConfigError: naming ``key``, the value as written and what is allowed, in the
                key's unit.
        """
        if self.kind == BOOLEAN:
            if not isinstance(v, bool):
                raise ConfigError(key, v, "true or false")
            return v
        if self.kind == STRING:
            if not isinstance(v, str) or not v:
                raise ConfigError(key, v, "a non-empty string")
            self._choose(key, v)
            return v
        if self.kind == NAMES:
            if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
                raise ConfigError(key, v, "a non-empty list of names")
            if len(set(v)) != len(v):
                raise ConfigError(key, v, "names without repeats")
            return tuple(v)
        if self.kind == NUMBERS:
            return self.unit.convert(self.numbers(key, v, self.n))
        if self.kind == INTEGER:
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(key, v, "an integer")
            self._choose(key, v)
            self._check(key, v, "an integer")
            return v
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(key, v, f"a finite number{self._unit()}")
        self._check(key, v, "a value")
        return self.unit.convert(float(v))

    def numbers(self, key: str, v: Any, n: int | None) -> tuple[float, ...]:
        """``v`` as a tuple of ``n`` finite numbers within the bounds (in ``unit``)."""
        ok = isinstance(v, list) and (n is None or len(v) == n) and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v)
        if not ok:
            raise ConfigError(key, v, f"a list of {n or 'some'} finite numbers{self._unit()}")
        if not all(self.in_bounds(x) for x in v):
            raise ConfigError(key, v, f"every entry {self._range()}{self._unit()}")
        return tuple(float(x) for x in v)

    def _range(self) -> str:
        b = self.bounds()
        return f"in {b}" if b[:1] in "([" else b

    def _choose(self, key: str, v: Any) -> None:
        if self.choices is not None and v not in self.choices:
            raise ConfigError(key, v, f"one of {', '.join(str(c) for c in self.choices)}")

    def _check(self, key: str, v: Any, what: str) -> None:
        if not self.in_bounds(v):
            raise ConfigError(key, v, f"{what} {self._range()}{self._unit()}")
        if self.rule is not None and not self.rule[0](v):
            raise ConfigError(key, v, self.rule[1])


def param(key: str, meaning: str, unit: Unit = NONE, *, default: Any = REQUIRED,
          **kwargs: Any) -> Any:
    """A dataclass field declared as the config key ``key`` (see :class:`Param`)."""
    metadata = {"param": Param(key, meaning, unit, default=default, **kwargs)}
    if default is REQUIRED:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def params_of(cls: type) -> tuple[Param, ...]:
    """The parameters a dataclass declares, in field order, each with its field and default."""
    out = []
    for f in dataclasses.fields(cls):
        if "param" in f.metadata:
            default = (f.default_factory() if f.default_factory is not dataclasses.MISSING
                       else REQUIRED if f.default is dataclasses.MISSING else f.default)
            out.append(dataclasses.replace(f.metadata["param"], field=f.name, default=default))
    return tuple(out)


def declared(key: str, meaning: str, unit: Unit = NONE, *, field: str, **kwargs: Any) -> Param:
    """A parameter of a class that does not declare its own (its field named; the default is
    filled in by :func:`params_for`)."""
    return Param(key, meaning, unit, field=field, **kwargs)


def params_for(cls: type, *params: Param) -> tuple[Param, ...]:
    """``params`` (declared outside ``cls``) with their defaults taken from ``cls``'s fields.

    Raises:
        TypeError: a parameter names a field ``cls`` does not have.
    """
    found = {f.name: f for f in dataclasses.fields(cls)}
    out = []
    for p in params:
        if p.field not in found:
            raise TypeError(f"{cls.__name__} has no field '{p.field}' (key '{p.key}')")
        f = found[p.field]
        default = (f.default_factory() if f.default_factory is not dataclasses.MISSING
                   else REQUIRED if f.default is dataclasses.MISSING else f.default)
        out.append(dataclasses.replace(p, default=default))
    return tuple(out)


def keys_of(params: Iterable[Param]) -> tuple[str, ...]:
    """The TOML keys, in order (a table's schema)."""
    return tuple(p.key for p in params)


def read_params(t: Table, params: Sequence[Param], *, defaults: bool = True) -> dict[str, Any]:
    """Field -> SI value for every parameter but the custom ones; a bad or missing value is
    recorded in ``t``'s problems (and ``t.failed`` set).

    Args:
        defaults: give absent keys their default (else only the keys present are in the
            result, for tables read over another object's values).
    """
    out: dict[str, Any] = {}
    for p in params:
        if p.kind == CUSTOM:
            continue
        if p.key not in t.data:
            if p.required:
                t.fail(ConfigError(t.key(p.key), None, "this key to be present"))
            elif defaults:
                out[p.field] = p.default
            continue
        try:
            out[p.field] = p.read(t.key(p.key), t.data[p.key])
        except ConfigError as exc:
            t.fail(exc)
    return out


def check_params(prefix: str, obj: object, params: Sequence[Param]) -> None:
    """Check the attributes of an object made in code against their declared bounds (in SI;
    None passes: an unset optional value).

    Raises:
        ConfigError: for the first attribute out of bounds, named ``prefix.attribute``.
    """
    for p in params:
        v, key = getattr(obj, p.field), f"{prefix}.{p.field}"
        if p.choices is not None and v not in p.choices:
            raise ConfigError(key, v, f"one of {', '.join(str(c) for c in p.choices)}")
        if p.kind not in (NUMBER, INTEGER) or v is None:
            continue
        if p.kind == INTEGER and not (isinstance(v, int) and not isinstance(v, bool)):
            raise ConfigError(key, v, "an integer")
        si = dataclasses.replace(
            p, unit=si_unit(p.unit.si),
            lo=None if p.lo is None else p.unit.convert(float(p.lo)),
            hi=None if p.hi is None else p.unit.convert(float(p.hi)), rule=None)
        if not math.isfinite(v) or not si.in_bounds(v):
            raise ConfigError(key, v, f"a value {si._range()}{si._unit()}")


def number_text(v: float) -> str:
    """A number as the docs and messages show it: ``20``, ``0.02``, ``1e-06``."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    if v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return f"{v:.10g}"
