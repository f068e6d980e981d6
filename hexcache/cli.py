"""The ``hexcache`` command line: thin commands over library functions.

Each command parses its arguments, loads the config, calls the library and prints one
result line. Project errors (:class:`~hexrun.errors.HexstabError`) become one line on
stderr and exit code 1; add a command by writing a function under ``with _reported():``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from hexcache import __version__
from hexcache.cycle_file import write_cycle
from hexrun.config import HexstabConfig, load_config
from hexrun.errors import HexstabError
from hexrun.robot import Robot, build_robot
from hexsim.gait import MIN_SAMPLES, TripodGait, check_cycle_stable

app = typer.Typer(
    name="hexcache",
    help="Offline tools of hexstab: record gait cycles, build and inspect the stable cache.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

ConfigArg = Annotated[Path, typer.Argument(
    metavar="CONFIG", show_default=False,
    help="TOML config file, e.g. configs/phantomx_tripod.toml.")]


@contextmanager
def _reported() -> Iterator[None]:
    """Turn a project error into one line on stderr and exit code 1."""
    try:
        yield
    except HexstabError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from None


def _load(config_path: Path) -> tuple[HexstabConfig, Robot]:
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


@app.command("record-cycle")
def record_cycle(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Cycle file to write (CSV).",
                                      show_default=False)],
    samples: Annotated[int | None, typer.Option(
        min=MIN_SAMPLES, help="Samples per cycle (default: the config's gait.samples).")] = None,
) -> None:
    """Record the config's tripod gait cycle, check it stays in M_stable, write it to a file."""
    with _reported():
        config, robot = _load(config_path)
        cycle = TripodGait(robot, config.gait).cycle(samples)
        check_cycle_stable(robot.cmap, cycle)
        path = write_cycle(out, cycle)
        typer.echo(f"recorded {cycle.n_samples} samples, period {cycle.period:g} s -> {path}")


if __name__ == "__main__":
    app()
