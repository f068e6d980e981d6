"""``hexcache inspect``: an artefact's summary and, on request, its verification and a
picture of it (:mod:`hexcache.build.inspect`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from hexcache.cli.base import reported
from hexcache.output import check_output_file, is_png, prepare_file, removed_on_failure


def inspect(
    artefact: Annotated[Path, typer.Argument(metavar="FILE", help="Cache artefact (HDF5).",
                                             show_default=False)],
    verify: Annotated[bool, typer.Option(
        "--verify", help="Re-check every point, the forest, the edges and the index.")] = False,
    plot: Annotated[Path | None, typer.Option(
        metavar="OUT.png", help="Write a picture of the cloud and the tip clouds (an "
                                "existing file there must be a PNG).")] = None,
) -> None:
    """Summarise an artefact; with --verify exit 1 and print one line per problem found."""
    from hexcache.build import inspect as inspection
    from hexrun.artefact.reader import load

    with reported():
        if plot is not None:
            check_output_file(plot, {"artefact": artefact}, kind="a PNG image", is_kind=is_png,
                              option="--plot")
        with removed_on_failure((plot or artefact).absolute().parent):
            if plot is not None:
                prepare_file(plot)
            cache = load(artefact)
            typer.echo(inspection.format_summary(inspection.summarise(cache)))
            problems = inspection.verify(artefact) if verify else []
            for line in problems:
                typer.echo(line, err=True)
            if verify and not problems:
                rule = "every resting facet" if cache.cmap.every_facet else "the least tilted facet"
                typer.echo(f"verify: OK (points in M_stable on {rule}, forest rooted at the "
                           "seeds, edges valid, checksums, index = brute force)")
            if plot is not None:
                typer.echo(f"plot -> {inspection.plot(cache, plot)}")
    if problems:
        raise typer.Exit(code=1)
