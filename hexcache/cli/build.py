"""``hexcache build``: grow the forest around the gait cycle and write the cache artefact
(:func:`hexcache.build.build_cache`), locally or on a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.build import build_cache, interrupt_on_signals
from hexcache.cli.base import ConfigArg, reported
from hexcache.forest import terminal_progress
from hexrun.config import load_config


def build(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Artefact to write (HDF5).",
                                      show_default=False)],
    cycle: Annotated[Path | None, typer.Option(
        help="Cycle file (hexstab-cycle CSV); default: the config's generated gait.")] = None,
    seeds: Annotated[int | None, typer.Option(min=1, help="Trees (default: build.seeds).")] = None,
    nodes_per_tree: Annotated[int | None, typer.Option(
        min=1, help="Nodes per tree (default: build.nodes_per_tree).")] = None,
    seed: Annotated[int | None, typer.Option(min=0, help="Master seed (default: build.seed).")]
    = None,
    jobs: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")]
    = None,
    mode: Annotated[str | None, typer.Option(
        help="Constraints defining M_stable: tips, orientation or both (default: the config's).")]
    = None,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="Grow the trees on this Dask cluster (e.g. tcp://host:8786; "
        "docs/cluster.md) instead of local processes; same artefact.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Grow the RRT forest inside M_stable around the gait cycle and write the cache artefact."""
    with reported(out), interrupt_on_signals():  # SIGTERM too, up to the last line
        config = load_config(config_path)
        report = build_cache(config, out, cycle_path=cycle, seeds=seeds,
                             nodes_per_tree=nodes_per_tree, seed=seed, jobs=jobs, mode=mode,
                             progress=None if quiet else terminal_progress(),
                             notice=lambda line: typer.echo(line, err=True),
                             scheduler=scheduler)
        typer.echo(
            f"built {report.n_points:,} points in {report.n_trees} trees in "
            f"{report.total_seconds:.1f} s ({report.nodes_per_second:,.0f} nodes/s) -> "
            f"{report.path} ({report.file_bytes / 1e6:.1f} MB)")
