"""Shared helpers for the benchmark scripts: the command line, timing, machine facts, output.

Every script is a typer app made by :func:`bench_app` with the common arguments below
(``CONFIG``, ``ARTEFACT``, ``--out FOLDER``) and writes its JSON through :func:`write_json`.
A run on the default config writes to ``artifacts/bench/`` (ignored by git) unless ``--out``
says otherwise; a run on another config needs ``--out`` (its results are the user's robot's:
they go where the user says, never into the project's tree by default; :func:`out_rule`).
``bench/results/`` holds the reference run's outputs, which docs/measurements.md tabulates.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import platform
import statistics
import time
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from hexrun.atomic import write_text_atomically

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "bench" / "results"  # the reference run's outputs (committed)
OUT = REPO / "artifacts" / "bench"  # where a run writes by default (ignored by git)
CONFIG = REPO / "configs" / "phantomx_tripod.toml"
ARTEFACT = REPO / "artifacts" / "phantomx_tripod.h5"
NO_WALL_CAP_S = 60.0
"""[s] ``plan_budget_s`` of a run whose planning must not depend on the machine's load (a
cap that never fires; each attempt is bounded by its ``plan_iterations``)."""

ConfigArg = Annotated[Path, typer.Argument(
    metavar="CONFIG", help="The robot's config (default configs/phantomx_tripod.toml).",
    exists=True, dir_okay=False, show_default=False)]
ArtefactArg = Annotated[Path, typer.Argument(
    metavar="ARTEFACT", help="The artefact (default artifacts/phantomx_tripod.h5).",
    dir_okay=False, show_default=False)]
OutOption = Annotated[Path, typer.Option(
    "--out", help="Folder the JSON is written to (default artifacts/bench/ for the default "
    "config; needed with another config).", file_okay=False, show_default=False)]


def out_rule(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` (a script's command) refusing, in one line, a run on a config other than the
    default without ``--out`` (a parameter typed :data:`OutOption` left at :data:`OUT`); a
    command without both a :data:`ConfigArg` and an :data:`OutOption` is returned as is."""
    hints = typing.get_type_hints(fn, include_extras=True)
    config = next((n for n, h in hints.items() if h == ConfigArg), None)
    out = next((n for n, h in hints.items() if h == OutOption), None)
    if config is None or out is None:
        return fn

    @functools.wraps(fn)
    def guarded(*args: Any, **kwargs: Any) -> Any:
        given = Path(kwargs.get(config, CONFIG)).resolve()
        if given != CONFIG.resolve() and Path(kwargs.get(out, OUT)).resolve() == OUT:
            raise typer.BadParameter(
                f"needed with a config other than the default ({given.name}): the folder "
                "this run's results go to, e.g. --out " + given.stem + "-bench",
                param_hint="--out")
        return fn(*args, **kwargs)

    return guarded


class _BenchApp(typer.Typer):
    """A typer app whose command's help is the app's (the script's docstring), and whose
    command follows :func:`out_rule`."""

    def command(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("help", self.info.help)
        register = super().command(*args, **kwargs)
        return lambda fn: register(out_rule(fn))


def bench_app(doc: str | None) -> typer.Typer:
    """The typer app of a benchmark script, its help the module docstring's first paragraph.

    A script declares its one command with ``@app.command()`` taking the common arguments
    (``config_path: ConfigArg = CONFIG``, ``artefact: ArtefactArg = ARTEFACT``,
    ``out: OutOption = OUT``) as it needs them, and ends with ``app()``.
    """
    return _BenchApp(help=(doc or "").split("\n\n")[0], add_completion=False,
                     pretty_exceptions_enable=False, rich_markup_mode=None)


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    import numpy as np

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1_5_15_min": list(os.getloadavg()),  # other work on the shared VM
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def per_call_us(fn: Callable[[], object], calls: int, repeats: int = 5) -> dict[str, float]:
    """Median and spread of the mean time per call [us] over ``repeats`` runs of ``calls``."""
    fn()  # warm caches and lazy imports
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return {"median_us": statistics.median(runs), "min_us": min(runs), "max_us": max(runs)}


def write_json(out: Path, name: str, payload: dict[str, Any], *, merge: bool = False) -> Path:
    """Write ``out/name`` atomically: a temporary file in the same folder, then
    ``os.replace``. Every benchmark writes its results through this.

    Args:
        out: the run's output folder (``--out``), made if missing.
        merge: update the sections already in the file instead of replacing it (a run of
            some sections keeps the others).
    """
    path = Path(out) / name
    if merge and path.exists():
        with contextlib.suppress(ValueError):  # a damaged file is replaced whole
            payload = {**json.loads(path.read_text(encoding="utf-8")), **payload}
    return write_text(out, name, json.dumps(payload, indent=2, default=str) + "\n")


def write_text(out: Path, name: str, text: str) -> Path:
    """Write ``out/name`` atomically (a temporary file in the same folder, then
    ``os.replace``), making ``out`` if missing."""
    path = Path(out) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomically(path, text)
