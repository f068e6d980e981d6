"""The figures README.md and the docs state, filled in from the committed outputs.

Run: ``python bench/doc_figures.py [--out FOLDER] [--only DOC ...]``: rewrites, in each
document (or only those named), every span ``<!-- fig NAME -->...<!-- /fig -->`` with the
figure NAME computed from its source (the benchmarks' JSON in ``bench/results/``, the
committed experiment outputs under ``docs/experiment/``), and writes the documents into
``--out`` (default: in place). Each figure is declared once, here (README.md, the tutorial)
or in ``bench/doc_figures_results.py`` (docs/results.md) and ``bench/doc_figures_world.py``
(the other docs), with its source; a test checks that the committed documents are what this
script makes of the committed sources, so a stated time, speed or count cannot drift from
the run that measured it.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import doc_figures_results
import doc_figures_world
import typer
from _common import REPO, RESULTS, bench_app, write_text
from doc_figure_format import Sources, load_experiment
from doc_figure_format import machine as _machine
from doc_figure_format import minutes as _minutes
from doc_figure_format import ratio as _ratio

app = bench_app(__doc__)

DOCUMENTS = ("README.md", "docs/tutorial.md", "docs/results.md", "docs/experiments.md",
             "docs/reliability.md", "docs/cluster.md", "docs/bags.md", "docs/world.md",
             "docs/frames.md", "docs/artefact-format.md")
EXPERIMENT = REPO / "docs" / "experiment"
_SPAN = re.compile(r"(<!-- fig ([\w.]+) -->)(.*?)(<!-- /fig -->)", re.DOTALL)


def _command(s: Sources, k: int) -> dict[str, Any]:
    return next(r for r in s["setup"]["commands"] if r["command"] == k)


def _tests(s: Sources) -> dict[str, Any]:
    return _command(s, 2)["tests"]


def _cluster_skips(s: Sources) -> int:
    """Tests skipped for want of a Dask scheduler (``SKIPPED [N] file: reason``)."""
    n = 0
    for line in _tests(s)["skip_reasons"]:
        if "scheduler" in line.lower():
            found = re.match(r"SKIPPED \[(\d+)\]", line)
            n += int(found.group(1)) if found else 1
    return n


def _build_row(s: Sources, checks: str, jobs: int, cold: bool = False) -> dict[str, Any]:
    return next(r for r in s["build"]["rows"] if r["checks"] == checks and r["jobs"] == jobs
                and r["cold_compile"] == cold)


def _plate_table(s: Sources) -> str:
    labels = {"none": "no stabilisation", "orientation": "orientation constraints only",
              "tips": "tip constraints only", "both": "tip and orientation constraints",
              "pid": "IMU levelling PID", "both+pid": "both + PID"}
    e = s["experiment"]
    lines = ["| condition | sigma roll / pitch | peak roll / pitch | rms tilt | t_rec (executed "
             "paths) | detection: foot travel | topples |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name in e["conditions_run"]:
        c = e["conditions"][name]
        rec = "-" if c["t_rec_s"] is None else \
            f"{c['t_rec_s']:.2f} s ({c['executed_per_recovery']:.1f})"
        travel = "-" if c["detect_travel_mm"] is None else f"{c['detect_travel_mm']:.0f} mm"
        lines.append(f"| {labels.get(name, name)} | {c['sigma_roll_deg']:.2f}° / "
                     f"{c['sigma_pitch_deg']:.2f}° | {c['peak_roll_deg']:.2f}° / "
                     f"{c['peak_pitch_deg']:.2f}° | {c['rms_tilt_deg']:.2f}° | {rec} | {travel} | "
                     f"{c['topples']}/{c['runs']} |")
    lines.append("| paper: none → both | 4.97° → 1.45° / 5.67° → 2.06° | | | 0.52-1.49 s "
                 "(1.0-1.6) | 30-60 mm (its cuboids) | |")  # the paper's Tables 1-5
    return "\n\n" + "\n".join(lines) + "\n\n"  # blank lines: the table is its own block


def _plate_runs(s: Sources) -> str:
    e = s["experiment"]
    return str(len(e["conditions_run"]) * len(e["legs"]) * e["trials"]
               + len(e["plain_walk_s"]))


_METRICS = {"sigma_roll_deg": "sigma in roll", "sigma_pitch_deg": "sigma in pitch",
            "peak_roll_deg": "peak roll", "peak_pitch_deg": "peak pitch",
            "rms_tilt_deg": "rms tilt"}


def _vs_pid(s: Sources) -> str:
    """Where ``both`` beats the PID and where not, in words."""
    c = s["experiment"]["conditions"]
    won = [w for k, w in _METRICS.items() if c["both"][k] < c["pid"][k]]
    lost = [w for k, w in _METRICS.items() if w not in won]
    if not lost:
        return "hexstab beats the PID on sigma, peak tilt and rms tilt on each axis"
    return (f"hexstab beats the PID on {', '.join(won) or 'nothing'} but not on "
            f"{', '.join(lost)}")


def _false(s: Sources) -> str:
    """The plain walks' false detections and the slip runs' early ones, in words."""
    e = s["experiment"]
    n = sum(e["false_detections"].values())
    early = sum(v.get("early_detections", 0) for v in e["conditions"].values())
    walk = f"{max(e['plain_walk_s'].values()):.0f} s"
    head = "no false detection" if n == 0 else f"{n} false detections"
    tail = "" if not early else f", and {early} detections before a slip's onset"
    return f"{head} in {walk} of plain walking per condition{tail}"


def _combo(s: Sources) -> str:
    c = s["experiment"]["conditions"]
    if c["both+pid"]["rms_tilt_deg"] <= min(v["rms_tilt_deg"] for v in c.values()):
        return "both + PID is the best condition on rms tilt"
    return "both + PID is no better than both alone on rms tilt"


def _ratio_ci(s: Sources, axis: str) -> str:
    """The ratio of none's sigma to both's with its paired 95% interval, if the run has it."""
    c = s["experiment"]["conditions"]["both"]
    iv = s["experiment"].get("intervals", {}).get("conditions", {}).get("both", {})
    ci = iv.get(f"ratio_{axis}", {}).get("ci")
    text = _ratio(c[f"ratio_{axis}"])
    return text if not ci else f"{text} (95% interval {ci[0]:.1f}-{ci[1]:.1f})"


FIGURES: dict[str, Callable[[Sources], str]] = {
    # set-up (bench/setup_time.py -> bench/results/setup.json)
    "setup.command1": lambda s: _minutes(_command(s, 1)["wall_s"]),
    "setup.command2": lambda s: _minutes(_command(s, 2)["wall_s"]),
    "setup.machine": lambda s: _machine(s["setup"]["machine"]),
    "setup.passed": lambda s: f"{_tests(s)['counts'].get('passed', 0):,}",
    "setup.skipped": lambda s: str(_tests(s)["counts"].get("skipped", 0)),
    "setup.deselected": lambda s: str(_tests(s)["counts"].get("deselected", 0)),
    "setup.cluster_skips": lambda s: str(_cluster_skips(s)),
    "setup.other_skips": lambda s: str(_tests(s)["counts"].get("skipped", 0) - _cluster_skips(s)),
    # the build (bench/build.py -> bench/results/build.json)
    "build.numpy_slowdown": lambda s: _ratio(_build_row(s, "numpy", 1)["total_s"]
                                             / _build_row(s, "numba", 1)["total_s"], 0),
    "build.cold_s": lambda s: f"{_build_row(s, 'numba', 2, cold=True)['process_wall_s']:.0f} s",
    "build.warm_s": lambda s: f"{_build_row(s, 'numba', 2)['process_wall_s']:.0f} s",
    "build.machine": lambda s: _machine(s["build"]["machine"]),
    # the plate protocol (hexcache experiment -> docs/experiment/summary.json)
    "plate.table": _plate_table,
    "plate.runs": _plate_runs,
    "plate.wall": lambda s: _minutes(s["experiment"]["wall_s"]),
    "plate.jobs": lambda s: str(s["experiment"]["jobs"]),
    "plate.ratio_roll": lambda s: _ratio_ci(s, "roll"),
    "plate.ratio_pitch": lambda s: _ratio_ci(s, "pitch"),
    "plate.vs_pid": _vs_pid,
    "plate.false": _false,
    "plate.combo": _combo,
    "plate.plain_walk_s": lambda s: f"{max(s['experiment']['plain_walk_s'].values()):.0f} s",
    "plate.t_rec": lambda s: f"{s['experiment']['conditions']['both']['t_rec_s']:.2f} s",
    "plate.travel": lambda s: f"{s['experiment']['conditions']['both']['detect_travel_mm']:.0f} mm",
}
for _table in (doc_figures_results.FIGURES, doc_figures_world.FIGURES):
    assert not FIGURES.keys() & _table.keys(), "a figure is declared twice"
    FIGURES.update(_table)


def load_sources(results: Path) -> Sources:
    """Every JSON of ``results`` by its stem, and the experiment outputs as
    :func:`doc_figure_format.load_experiment` keys them (the plate protocol as ``experiment``)."""
    sources: Sources = {p.stem: json.loads(p.read_text(encoding="utf-8"))
                        for p in sorted(results.glob("*.json"))}
    sources.update(load_experiment(EXPERIMENT))
    return sources


def fill(text: str, sources: Sources) -> str:
    """``text`` with every figure span rewritten (an unknown name is an error)."""
    def one(m: re.Match[str]) -> str:
        name = m.group(2)
        if name not in FIGURES:
            raise KeyError(f"unknown figure {name!r}: declare it in bench/doc_figures.py")
        return m.group(1) + FIGURES[name](sources) + m.group(4)
    return _SPAN.sub(one, text)


@app.command()
def main(results: Annotated[Path, typer.Argument(help="The benchmarks' JSON folder.",
                                                 file_okay=False)] = RESULTS,
         out: Annotated[Path | None, typer.Option(
             "--out", help="Folder to write the documents into (default: in place).",
             file_okay=False)] = None,
         only: Annotated[list[str] | None, typer.Option(
             "--only", metavar="DOC",
             help="Only this document (repeatable), e.g. docs/results.md.")] = None
         ) -> None:
    unknown = sorted(set(only or ()) - set(DOCUMENTS))
    if unknown:
        raise typer.BadParameter(f"not a document with figures: {', '.join(unknown)}",
                                 param_hint="--only")
    sources = load_sources(results)
    for doc in only or DOCUMENTS:
        text = fill((REPO / doc).read_text(encoding="utf-8"), sources)
        target = REPO / doc if out is None else Path(out) / doc
        write_text(target.parent, target.name, text)
        typer.echo(f"-> {target}")


if __name__ == "__main__":
    app()
