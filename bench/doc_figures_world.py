"""The figures docs/world.md, docs/experiments.md, docs/reliability.md and docs/cluster.md
state, each declared once with its source (``bench/results/severity.json``,
``compute_cost.json``, ``reliability.json``, ``build.json``, the plate protocol's
``docs/experiment/summary.json``). ``bench/doc_figures.py`` merges :data:`FIGURES` into its
own table."""

from __future__ import annotations

from collections.abc import Callable

from doc_figure_format import Sources

FIGURES: dict[str, Callable[[Sources], str]] = {}
