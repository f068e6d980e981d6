"""The ``hexcache`` command line's common parts: the typer ``app`` (whose commands print a
usage mistake as one line naming the option, list flags without a type, and split
comma-separated lists), the config argument, the config and robot loader, help text for a
default taken from the config, and :func:`reported`, which turns a project error
(:class:`~hexrun.errors.HexstabError`) into one line on stderr and exit code 1."""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from typer.core import TyperCommand, TyperGroup

from hexcache import __version__
from hexrun.config import HexstabConfig, load_config
from hexrun.config.docs import default_text
from hexrun.config.param import Param, params_of
from hexrun.errors import HexstabError
from hexrun.model.robot import Robot, build_robot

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
    """The ``hexcache`` group: a usage mistake (a bad or missing option, an unknown command)
    is one line on stderr, ``error: --mode: 'tip' is not one of ...``, and exit code 2."""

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


def from_config(declared: type | Sequence[Param], field: str, table: str) -> str:
    """Help text for an option whose default is the config's ``[table]`` value of ``field``
    (declared by the dataclass ``declared``, or among the ``declared`` parameters) and, when
    the key may be left out, the value it then has."""
    params = params_of(declared) if isinstance(declared, type) else declared
    p = next(p for p in params if p.field == field)
    unit = f" {p.unit.name}" if p.unit.name else ""
    unset = ("" if p.required or p.default is None
             else f"; {default_text(p)}{unit} if it has none")
    return escape(f"default: the config's [{table}] {p.key}{unset}")


app = typer.Typer(
    name="hexcache",
    help="Offline tools of hexstab: record gait cycles, build and inspect the stable cache.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    cls=Group,
)

ConfigArg = Annotated[Path, typer.Argument(
    metavar="CONFIG", show_default=False,
    help="TOML config file, e.g. configs/phantomx_tripod.toml.")]


def _file_id(path: Path | None) -> tuple[int, int, int] | None:
    """What identifies the file at ``path`` (device, inode, modification time), or None."""
    try:
        st = path.stat() if path is not None else None
    except OSError:
        return None
    return None if st is None else (st.st_dev, st.st_ino, st.st_mtime_ns)


@contextmanager
def reported(output: Path | None = None) -> Iterator[None]:
    """Turn a project error into one line on stderr and exit code 1, an interrupt into one
    line and exit code 130 that says whether ``output`` was written (it was if the file there
    is another one than before: the writer replaces it atomically)."""
    before = _file_id(output)
    try:
        yield
    except HexstabError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt:
        written = output is not None and _file_id(output) not in (before, None)
        typer.echo(f"interrupted after {output} was written (it is complete)" if written
                   else "interrupted: nothing was written", err=True)
        raise typer.Exit(code=130) from None
    except ModuleNotFoundError as exc:  # an optional extra that is not installed
        package = (exc.name or "").split(".")[0]
        extra = _EXTRAS.get(package)
        hint = f": pip install -e '.[{extra}]'" if extra else ""
        typer.echo(f"error: this command needs the Python package {package or exc}{hint}",
                   err=True)
        raise typer.Exit(code=1) from None


_EXTRAS = {"mujoco": "sim", "matplotlib": "plot", "rosbags": "ros"}
"""Optional packages and the extra that installs each."""


def config_and_robot(config_path: Path) -> tuple[HexstabConfig, Robot]:
    """The config at ``config_path`` and the robot it describes."""
    config = load_config(config_path)
    return config, build_robot(config)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hexcache {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Offline tools of hexstab: record gait cycles, build and inspect the stable cache."""

