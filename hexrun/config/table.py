"""Reading TOML tables, collecting every problem before reporting.

:class:`Table` is a table being read: its declared keys are read by
:func:`hexrun.config.param.read_params`, the few keys its own code reads (a path, a pattern,
a list whose length another key gives) by its getters; a bad or missing value is recorded
(and ``None`` returned) so that reading goes on and all problems are reported at once by
:meth:`Problems.raise_if_any`. :func:`unknown_keys` checks the data against the schema
(table -> keys) and names the closest known key of each unknown one.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from functools import wraps
from pathlib import Path
from typing import Any, TypeVar

from hexrun.errors import ConfigError, ConfigFileError, ConfigProblemsError

T = TypeVar("T")


class Problems:
    """The problems found in one config, in the order found."""

    def __init__(self, source: str = "") -> None:
        self.source = source
        self.items: list[ConfigError] = []

    def add(self, error: ConfigError) -> None:
        self.items.append(error)

    def raise_if_any(self) -> None:
        """Raise the one problem, or :class:`ConfigProblemsError` listing them all."""
        if len(self.items) == 1:
            raise self.items[0]
        if self.items:
            raise ConfigProblemsError(self.items, self.source)


def _collected(method: Callable[..., T]) -> Callable[..., T | None]:
    """A getter that records its ConfigError and returns None instead of raising."""
    @wraps(method)
    def wrapper(self: Table, *args: Any, **kwargs: Any) -> T | None:
        try:
            return method(self, *args, **kwargs)
        except ConfigError as exc:
            self.fail(exc)
            return None
    return wrapper


class Table:
    """A TOML table being read: its dotted path and where its problems go.

    Attributes:
        failed: a value of this table was bad or missing (skip cross-checks then).
    """

    def __init__(self, data: Any, path: str, problems: Problems) -> None:
        self.path, self.problems, self.failed = path, problems, False
        self.data: dict[str, Any] = data if isinstance(data, dict) else {}
        if not isinstance(data, dict):
            self.fail(ConfigError(path, data, "a table"))

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, error: ConfigError) -> None:
        self.failed = True
        self.problems.add(error)

    def _raw(self, name: str, default: Any = None) -> Any:
        if name not in self.data:
            if default is None:
                raise ConfigError(self.key(name), None, "this key to be present")
            return default
        return self.data[name]

    @_collected
    def raw(self, name: str, default: Any = None) -> Any:
        return self._raw(name, default)

    def table(self, name: str, default: Any = None) -> Table | None:
        """A sub-table (None, with the problem recorded, when missing or not a table)."""
        try:
            data = self._raw(name, default)
        except ConfigError as exc:
            self.fail(exc)
            return None
        sub = Table(data, self.key(name), self.problems)
        if sub.failed:
            self.failed = True
            return None
        return sub

    @_collected
    def string(self, name: str, choices: tuple[str, ...] | None = None,
               default: str | None = None) -> str:
        v = self._raw(name, default)
        if not isinstance(v, str) or not v:
            raise ConfigError(self.key(name), v, "a non-empty string")
        if choices is not None and v not in choices:
            raise ConfigError(self.key(name), v, f"one of {', '.join(choices)}")
        return v

    @_collected
    def numbers(self, name: str, n: int | None) -> tuple[float, ...]:
        """A list of ``n`` finite numbers (any length when ``n`` is None)."""
        v = self._raw(name)
        ok = isinstance(v, list) and (n is None or len(v) == n) and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v)
        if not ok:
            raise ConfigError(self.key(name), v, f"a list of {n or 'some'} finite numbers")
        return tuple(float(x) for x in v)

def unknown_keys(data: Mapping[str, Any], schema: Mapping[str, tuple[str, ...]],
                 tables: tuple[str, ...] | None = None,
                 passthrough: tuple[str, ...] = ()) -> list[ConfigError]:
    """Keys and tables of ``data`` the schema does not know, each with the closest known one.

    Args:
        data: the parsed TOML.
        schema: table name -> its keys; ``"NAME.*"`` is a table of named sub-tables
            ([NAME.anything]) that all have those keys.
        tables: check only these top-level tables (default: every top-level name).
        passthrough: top-level tables that are known but checked elsewhere (by whoever
            reads them, against a schema of their own).
    """
    found: list[ConfigError] = []
    top = {name.removesuffix(".*") for name in schema} | set(passthrough)
    names = data if tables is None else {t: data[t] for t in tables if t in data}
    for name, value in names.items():
        if name in passthrough:
            continue
        if name not in top:
            found.append(_unknown(name, value, sorted(top), "a known table"))
            continue
        if f"{name}.*" in schema:
            if isinstance(value, dict):
                for sub, inner in value.items():
                    if isinstance(inner, dict):
                        found += _keys(inner, f"{name}.{sub}", schema[f"{name}.*"])
            continue
        if isinstance(value, dict):
            found += _keys(value, name, schema[name])
    return found


def _keys(table: Mapping[str, Any], path: str, known: tuple[str, ...]) -> list[ConfigError]:
    return [_unknown(f"{path}.{k}", v, sorted(known), "a known key")
            for k, v in table.items() if k not in known]


def _unknown(key: str, value: Any, known: list[str], what: str) -> ConfigError:
    name = key.rsplit(".", 1)[-1]
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return ConfigError(key, value, f"{what} ({hint}allowed here: {', '.join(known)})",
                       unknown=True)


def check_fields(prefix: str, obj: object,
                 checks: tuple[tuple[str, bool, str], ...]) -> None:
    """Validate numeric fields of a settings object, in order.

    Args:
        prefix: dotted prefix of the keys in errors, e.g. ``"sim"``.
        obj: the object whose attributes are checked.
        checks: (attribute, condition on its value, what is allowed) triples.

    Raises:
        ConfigError: for the first attribute that is not finite or whose condition is False.
    """
    for key, ok, allowed in checks:
        value = getattr(obj, key)
        if not (math.isfinite(value) and ok):
            raise ConfigError(f"{prefix}.{key}", value, allowed)


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file. Raises ConfigFileError if unreadable or invalid."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigFileError(str(path), "no such file") from exc
    except IsADirectoryError as exc:
        raise ConfigFileError(str(path), "it is a folder") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigFileError(str(path), getattr(exc, "strerror", None) or str(exc)) from exc
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigFileError(str(path), f"not valid TOML ({exc})") from exc
