"""How the documents' generated figures are written, and how their sources are read: the
formats (degrees, seconds, ratios, the machine a run was made on) and the accessors that the
figure tables of ``bench/doc_figures.py``, ``bench/doc_figures_results.py`` and
``bench/doc_figures_world.py`` share. A source is a committed output keyed by its path: a
benchmark's JSON by its stem (``runtime``), an experiment folder's ``summary.json`` by its
folder (``experiment``, ``experiment/library/ice``), the randomised protocol's
``distributions.json`` as ``experiment/randomised`` and every CSV by its path
(``experiment/runs.csv``)."""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path
from typing import Any

Sources = dict[str, Any]
Row = dict[str, str]


def load_experiment(folder: Path) -> Sources:
    """The experiment outputs under ``folder`` (``docs/experiment``), keyed as above."""
    out: Sources = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder.parent).as_posix()  # experiment/...
        if path.name in ("summary.json", "distributions.json"):
            out[str(Path(rel).parent.as_posix())] = json.loads(path.read_text(encoding="utf-8"))
        elif path.suffix == ".csv":
            with path.open(encoding="utf-8", newline="") as f:
                out[rel] = list(csv.DictReader(f))
    return out


def minutes(seconds: float) -> str:
    """``45 s``, ``4.5 min``, ``14 min``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 600 else f"{seconds / 60:.0f} min"


def ratio(x: float, digits: int = 1) -> str:
    return f"{x:.{digits}f}\N{MULTIPLICATION SIGN}"


def machine(m: dict[str, Any]) -> str:
    return f"a {m['cpus']}-core {m['machine']} VM on {m['date'][:10]}"


def ran_on(s: Sources, stem: str) -> str:
    """``bench/results/STEM.json``, a 2-core x86_64 VM on DATE."""
    return f"`bench/results/{stem}.json`, {machine(s[stem]['machine'])}"


def modelled_costs(s: Sources) -> dict[str, Any]:
    """The committed ``bench/compute_cost.py`` run's costs on the kernel path the reported
    runs' compute model names (``compute_path``; compiled before it was named)."""
    path = s["experiment"]["timing"]["compute"].get("path", "compiled")
    return s["compute_cost"]["paths"][path]


def finite(v: Any) -> bool:
    return v is not None and v != "" and math.isfinite(float(v))


def fmt(v: Any, unit: str = "°", digits: int = 2) -> str:
    """A number with its unit, ``-`` for none."""
    return f"{float(v):.{digits}f}{unit}" if finite(v) else "-"


def pair(a: Any, b: Any, unit: str = "°", digits: int = 2) -> str:
    """``0.30° / 0.32°`` (roll / pitch)."""
    return f"{fmt(a, unit, digits)} / {fmt(b, unit, digits)}"


def span(values: list[float], unit: str = "°", digits: int = 2) -> str:
    """``1.02-1.56°``: the range of ``values``."""
    return f"{min(values):.{digits}f}-{max(values):.{digits}f}{unit}"


def cond(s: Sources, src: str, condition: str) -> dict[str, Any]:
    """The means over legs of one condition in an experiment's summary."""
    return s[src]["conditions"][condition]


def col(s: Sources, src: str, condition: str, key: str, unit: str = "°",
        digits: int = 2) -> str:
    return fmt(cond(s, src, condition).get(key), unit, digits)


def sigma(s: Sources, src: str, condition: str) -> str:
    c = cond(s, src, condition)
    return pair(c["sigma_roll_deg"], c["sigma_pitch_deg"])


def ratios(s: Sources, src: str, condition: str) -> str:
    """``5.1× / 6.2×``: sigma without stabilisation over sigma with ``condition``."""
    c, none = cond(s, src, condition), cond(s, src, "none")
    return (f"{ratio(none['sigma_roll_deg'] / c['sigma_roll_deg'])} / "
            f"{ratio(none['sigma_pitch_deg'] / c['sigma_pitch_deg'])}")


def missed(targets: dict[str, bool]) -> list[str]:
    return [k.replace("_", " ") for k, ok in targets.items() if not ok]


def rows(s: Sources, src: str, **match: str) -> list[Row]:
    """The rows of the CSV ``src`` whose columns equal ``match``."""
    return [r for r in s[src] if all(r[k] == v for k, v in match.items())]


def median(values: list[float]) -> float:
    return statistics.median(values) if values else math.nan


def mean(values: list[float]) -> float:
    return statistics.fmean(values) if values else math.nan
