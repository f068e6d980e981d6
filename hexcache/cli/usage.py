"""How the ``hexcache`` commands parse and answer mistakes: :class:`Group` prints a usage
mistake (a bad or missing option, an unknown command) as one line naming the option, e.g.
``error: --mode: 'tip' is not one of tips, orientation, both``, with exit code 2;
:class:`Command` lists flags without a type in --help and splits the values of the
:data:`COMMA_LISTS` options; :func:`choices` makes typer's own choices of a tuple of names."""

from __future__ import annotations

import sys
from enum import Enum
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

_ClickException = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")

COMMA_LISTS = ("--legs", "--conditions", "--scenario")
"""Options whose values may be comma-separated: ``--legs lf,rm`` is ``--legs lf --legs rm``."""


class Command(TyperCommand):
    """A hexcache command: flags listed without a type in --help, comma lists split."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _flags_untyped(super().get_params(ctx))

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        return super().parse_args(ctx, _split_lists(args))


def _flags_untyped(params: list[Any]) -> list[Any]:
    """``params``, each flag given an empty metavar: it takes no value, so --help shows no
    ``<bool>`` after it."""
    for param in params:
        if getattr(param, "is_flag", False) and param.metavar is None:
            param.metavar = ""
    return params


def _split_lists(args: list[str]) -> list[str]:
    """``args`` with every value of a :data:`COMMA_LISTS` option split at its commas."""
    out: list[str] = []
    it = iter(args)
    for arg in it:
        name, eq, value = arg.partition("=")
        if name not in COMMA_LISTS:
            out.append(arg)
            continue
        if not eq:
            value = next(it, None)
            if value is None:
                out.append(arg)
                continue
        parts = [v.strip() for v in value.split(",")]
        for part in [v for v in parts if v] or [value]:
            out.extend((name, part))
    return out


class Group(TyperGroup):
    """The ``hexcache`` group: a usage mistake is one line on stderr and exit code 2."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _flags_untyped(super().get_params(ctx))

    def main(self, args: Any = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except _ClickException as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # bare "hexcache": the help
                typer.echo(exc.format_message())
            else:
                typer.echo(f"error: {usage_line(exc)}", err=True)
            sys.exit(getattr(exc, "exit_code", 2))
        except typer.Abort:
            typer.echo("aborted", err=True)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


def usage_line(exc: Exception) -> str:
    """A usage error in one line, naming the option (or argument) it is about."""
    param = getattr(exc, "param", None)
    name = _param_name(param, getattr(exc, "param_hint", None))
    kind = type(exc).__name__
    if kind == "MissingParameter":
        return f"missing {'argument' if name.isupper() else 'option'} {name}".rstrip()
    if kind == "BadParameter" and name:
        cause = exc.__cause__
        first = cause.errors()[0] if hasattr(cause, "errors") else {}  # typer's (pydantic's)
        if first.get("msg", "").startswith("Input should be"):  # a type or range: the value
            return f"{name}: {first.get('input')!r} {first['msg'].replace('Input ', '', 1)}"
        return f"{name}: {_plain(str(getattr(exc, 'message', exc)))}"
    text = _plain(exc.format_message())  # type: ignore[attr-defined]
    return text[:1].lower() + text[1:]


def _param_name(param: Any, hint: Any) -> str:
    if isinstance(hint, str) and hint:
        return hint.strip("'")
    if param is None:
        return ""
    opts = [o for o in getattr(param, "opts", ()) if o.startswith("--")]
    return max(opts, key=len) if opts else (param.metavar or param.name or "").upper()


def _plain(message: str) -> str:
    """typer's wording made plain: no "Value error, ", choices without quotes, no final dot."""
    message = message.removeprefix("Value error, ").rstrip(".")
    head, sep, choices = message.partition(" is not one of ")
    if sep:
        message = head + sep + ", ".join(c.strip().strip("'") for c in choices.split(","))
    return message


def choices(name: str, values: tuple[str, ...]) -> Any:
    """``values`` as a string Enum, typer's own choices: --help lists them and typer refuses
    any other value (with the list) before the command runs. Take ``.value`` of what it
    gives."""
    return Enum(name, {v: v for v in values}, type=str)
