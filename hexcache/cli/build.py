"""``hexcache build``: grow the forest around the gait cycle and write the cache artefact
(:func:`hexcache.build.build_cache`), locally or on a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.build import build_cache, interrupt_on_signals
from hexcache.cli.base import ConfigArg, from_config, reported
from hexcache.cli.usage import choices
from hexcache.forest import terminal_progress
from hexcache.output import check_output_file, removed_on_failure
from hexrun.artefact.reader import is_artefact
from hexrun.config import MODES, BuildConfig, ConstraintConfig, load_config

Mode = choices("Mode", MODES)


def build(
    config_path: ConfigArg,
    out: Annotated[Path, typer.Option(
        "--out", "-o", show_default=False,
        help="Artefact to write (HDF5); an existing file there must be an artefact.")],
    cycle: Annotated[Path | None, typer.Option(
        help="Cycle file (hexstab-cycle CSV); default: the config's generated gait.")] = None,
    seeds: Annotated[int | None, typer.Option(
        min=1, help=f"Trees ({from_config(BuildConfig, 'seeds', 'build')}).")] = None,
    nodes_per_tree: Annotated[int | None, typer.Option(
        min=1, help=f"Nodes per tree ({from_config(BuildConfig, 'nodes_per_tree', 'build')})."
    )] = None,
    seed: Annotated[int | None, typer.Option(
        min=0, help=f"Master seed ({from_config(BuildConfig, 'seed', 'build')}).")] = None,
    jobs: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")]
    = None,
    mode: Annotated[Mode | None, typer.Option(
        help="Constraints defining M_stable "
             f"({from_config(ConstraintConfig, 'mode', 'constraints')}).")] = None,
    scheduler: Annotated[str | None, typer.Option(
        metavar="ADDRESS", help="Grow the trees on this Dask cluster (e.g. tcp://host:8786; "
        "docs/cluster.md) instead of local processes; same artefact.")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")] = False,
) -> None:
    """Grow the RRT forest inside M_stable around the gait cycle and write the cache artefact."""
    with reported(out), interrupt_on_signals():  # SIGTERM too, up to the last line
        config = load_config(config_path)
        check_output_file(out, {"config": config_path, "URDF": Path(config.robot.urdf_path),
                                "cycle file": cycle},
                          kind="a hexstab artefact", is_kind=is_artefact)
        with removed_on_failure(out.absolute().parent):
            report = build_cache(config, out, cycle_path=cycle, seeds=seeds,
                                 nodes_per_tree=nodes_per_tree, seed=seed, jobs=jobs,
                                 mode=mode and mode.value,
                                 progress=None if quiet else terminal_progress(),
                                 notice=lambda line: typer.echo(line, err=True),
                                 scheduler=scheduler)
        typer.echo(
            f"built {report.n_points:,} points in {report.n_trees} trees in "
            f"{report.total_seconds:.1f} s (the forest in {report.forest_seconds:.2f} s: "
            f"{report.nodes_per_second:,.0f} nodes/s) -> {report.path} "
            f"({report.file_bytes / 1e6:.1f} MB)")
