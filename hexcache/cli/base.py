"""The ``hexcache`` command line's common parts: the typer ``app`` (its usage mistakes one line
each: :mod:`hexcache.cli.usage`), the config argument, the config and robot loader, help text
for a default taken from the config, and :func:`reported`, which turns a project error
(:class:`~hexrun.errors.HexstabError`) into one line on stderr and exit code 1."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from hexcache import __version__
from hexcache.cli.usage import Group
from hexrun.config import HexstabConfig, load_config
from hexrun.config.docs import default_text
from hexrun.config.param import Param, params_of
from hexrun.errors import HexstabError
from hexrun.model.robot import Robot, build_robot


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

