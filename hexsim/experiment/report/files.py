"""Write an experiment's files into its output folder, and read them back. :func:`write_report`
writes ``runs.csv`` (one row per slip run), ``plain.csv`` (one row per plain-floor walk),
``tables.md`` (:mod:`hexsim.experiment.report.tables`), ``summary.json``
(:mod:`hexsim.experiment.report.summary`) and the figures
(:mod:`hexsim.experiment.report.figures`: Figs. 8 and 9, ``fig9_{leg}.png`` per slipping leg,
``fig_sigma.png``); :func:`write_traces` the traces; :func:`load_result` reads a folder back so
tables and figures can be redrawn."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.atomic import atomic_path, write_text_atomically
from hexsim.experiment.report import figures
from hexsim.experiment.report.summary import summary
from hexsim.experiment.report.tables import tables_markdown
from hexsim.experiment.run.protocol import ExperimentResult, Outcome, Protocol
from hexsim.experiment.scenario.event import Scenario, Timing
from hexsim.experiment.scenario.trial import Trial


def json_safe(value: Any) -> Any:
    """NaN and inf become None (JSON null); numpy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Rows (dicts with the same keys) as a CSV file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return path


def write_report(result: ExperimentResult, out: Path) -> dict[str, Path]:
    """Write every output file into ``out`` (created); returns name -> path."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"runs": write_csv(result.slip_rows, out / "runs.csv"),
             "plain": write_csv(result.plain_rows, out / "plain.csv")}
    files["tables"] = write_text_atomically(out / "tables.md", tables_markdown(result))
    files["summary"] = write_text_atomically(
        out / "summary.json", json.dumps(json_safe(summary(result)), indent=2) + "\n")
    for name, fn in (("fig8", figures.plot_fig8), ("fig9", figures.plot_fig9)):
        p = fn(result, out / f"{name}.png")
        if p is not None:
            files[name] = p
    for leg in result.protocol.legs:  # Fig. 9 for every slipping leg
        p = figures.plot_fig9(result, out / f"fig9_{leg}.png", leg=leg)
        if p is not None:
            files[f"fig9_{leg}"] = p
    files["fig_sigma"] = figures.plot_sigma(result, out / "fig_sigma.png")
    return files


def write_traces(result: ExperimentResult, path: Path) -> Path:
    """All runs' traces in one ``.npz`` (keys ``{label}/{name}``, e.g. ``lf/both/0/truth``)."""
    arrays = {f"{o.trial.label}/{k}": v for o in result.outcomes for k, v in o.traces.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:  # its name ends in .npz, so numpy adds nothing
        np.savez_compressed(tmp, **arrays)
    return path


def load_result(folder: Path) -> ExperimentResult:
    """An experiment read back from the folder :func:`write_report` wrote (CSV, summary,
    traces), so tables and figures can be redrawn without simulating again."""
    s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    sc = dict(s["scenario"])
    if sc.get("size") is not None:
        sc["size"] = tuple(sc["size"])
    protocol = Protocol(legs=tuple(s["legs"]), trials=int(s["trials"]),
                        conditions=tuple(s["conditions_run"]), jobs=int(s["jobs"]),
                        scenario=Scenario(**sc), timing=Timing(**s["timing"]),
                        stream=s.get("stream", "reported"), seed=int(s.get("seed", 1)))
    traces = np.load(folder / "traces.npz")

    def typed(row: dict[str, str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in row.items():
            try:
                out[k] = int(v)
            except ValueError:
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = v
        return out

    outcomes = []
    for name, is_slip in (("runs.csv", True), ("plain.csv", False)):
        with (folder / name).open(encoding="utf-8") as f:
            for row in map(typed, csv.DictReader(f)):
                trial = Trial(str(row["leg"]) if is_slip else None, str(row["condition"]),
                              trial=int(row.get("trial", 0)), seed=int(row["seed"]))
                prefix = f"{trial.label}/"
                arrays = {k[len(prefix):]: traces[k] for k in traces.files
                          if k.startswith(prefix)}
                outcomes.append(Outcome(trial, row, arrays))
    return ExperimentResult(protocol, outcomes, np.zeros((0, 0, 2)), float(s["wall_s"]),
                            tuple(s["legs"]), leg_positions=dict(s.get("leg_positions", {})))
