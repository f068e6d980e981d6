"""Results across scenarios: the library side by side (``library.md``: every scenario under
every condition, means over legs; each scenario's own folder has its full tables and
figures) and the randomised protocol's distributions (``randomised.md``, a box plot, the
rows and ``distributions.json``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from hexrun.atomic import atomic_path, write_text_atomically
from hexsim.experiment.analysis.bootstrap import intervals
from hexsim.experiment.analysis.metrics import EARLY_DETECTION_S
from hexsim.experiment.report.files import json_safe, write_csv
from hexsim.experiment.report.summary import summary
from hexsim.experiment.report.tables import CONDITION_TITLES, interval_table
from hexsim.experiment.run.protocol import ExperimentResult
from hexsim.experiment.run.randomised import RandomisedResult, distributions


def _f(v: float | None, unit: str = "°", digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}{unit}"


def library_markdown(results: Sequence[ExperimentResult]) -> str:
    """One table of every scenario and condition (means over legs)."""
    lines = ["# Scenario library: results", "",
             "Means over legs of each scenario's runs (its folder has the full tables). "
             "Angles are the simulator's true roll and pitch about the ground over the "
             "metrics window, which starts at the scenario's onset.", "",
             "| scenario | condition | sigma roll / pitch | peak roll / pitch | rms tilt "
             "| topples | t_rec | executed paths / planning calls | tilt at resume "
             "| detection travel | false detections |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    summaries = [summary(result) for result in results]  # one each: summary() is not free
    for result, s in zip(results, summaries, strict=True):
        name = result.protocol.scenario.name
        for c, v in s["conditions"].items():
            fd = s["false_detections"].get(c)
            lines.append(
                f"| {name} | {CONDITION_TITLES[c]} | {_f(v['sigma_roll_deg'])} / "
                f"{_f(v['sigma_pitch_deg'])} | {_f(v['peak_roll_deg'])} / "
                f"{_f(v['peak_pitch_deg'])} | {_f(v['rms_tilt_deg'])} | {v['topples']}/"
                f"{v['runs']} | {_f(v['t_rec_s'], ' s')} | "
                f"{_f(v['executed_per_recovery'], '', 2)} / "
                f"{_f(v['attempts_per_recovery'], '', 2)} | {_f(v['tilt_at_resume_deg'])} | "
                f"{_f(v['detect_travel_mm'], ' mm', 0)} | {'-' if fd is None else fd} |")
    lines += ["", "Targets of the efficacy issue (docs/results.md) per scenario:", "",
              "| scenario | met | missed |", "| --- | ---: | --- |"]
    for result, s in zip(results, summaries, strict=True):
        t = s["targets"]
        missed = [k.replace("_", " ") for k, ok in t.items() if not ok]
        lines.append(f"| {result.protocol.scenario.name} | {len(t) - len(missed)}/{len(t)} "
                     f"| {', '.join(missed) or '-'} |")
    return "\n".join(lines) + "\n"


def write_library(results: Sequence[ExperimentResult], path: Path) -> Path:
    """Write :func:`library_markdown` to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(path, library_markdown(results))
    return path


def randomised_markdown(result: RandomisedResult) -> str:
    """The randomised protocol's distributions per condition as one markdown table."""
    p = result.protocol
    counts: dict[str, int] = {}
    for name in result.scenario_of.values():
        counts[name] = counts.get(name, 0) + 1
    lines = ["# Randomised protocol: results", "",
             f"{p.n} slips (seed {p.seed}) drawn from {', '.join(p.scenarios)} "
             f"({', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}), each under "
             f"{len(p.conditions)} conditions; wall time {result.wall_s:.0f} s on {p.jobs} "
             "process(es). Median [10th-90th percentile] over the slips.", "",
             "| condition | sigma roll | sigma pitch | rms tilt | peak tilt (median / p90) "
             "| topple rate | t_rec (median / p90) | detection travel (median) | unrecovered |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    def band(d: dict[str, float], key: str) -> str:
        return f"{_f(d[f'{key}_p50'])} [{_f(d[f'{key}_p10'], '')}-{_f(d[f'{key}_p90'], '')}]"

    for c, d in distributions(result).items():
        lines.append(
            f"| {CONDITION_TITLES[c]} | {band(d, 'sigma_roll_deg')} | "
            f"{band(d, 'sigma_pitch_deg')} | "
            f"{band(d, 'rms_tilt_deg')} | {_f(d['peak_tilt_deg_p50'])} / "
            f"{_f(d['peak_tilt_deg_p90'])} | {d['topple_rate']:.2f} | "
            f"{_f(d['t_rec_s_p50'], ' s')} / {_f(d['t_rec_s_p90'], ' s')} | "
            f"{_f(d['detect_travel_mm_p50'], ' mm', 0)} | {int(d['unrecovered'])} |")
    rows = result.rows
    early = sum(int(r.get("early_detection", 0)) for r in rows)
    no_onset = sum(1 for r in rows if not math.isfinite(float(r["t_onset_s"])))
    redraws = sum(int(r.get("redraws", 0)) for r in rows if r["condition"] == p.conditions[0])
    lines += ["", "## Means with 95% intervals (paired by slip)", "",
              interval_table(intervals(rows, p.conditions)), "",
              f"Detections more than {EARLY_DETECTION_S * 1e3:.0f} ms before a slip's onset "
              f"(counted as false): {early}. Runs whose event never started: {no_onset}. "
              f"Draws refused by the placement rule: {redraws}."]
    return "\n".join(lines) + "\n"


def plot_randomised(result: RandomisedResult, path: Path) -> Path:
    """Box plots per condition of sigma (roll, pitch), rms tilt and peak tilt."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conds = list(result.protocol.conditions)
    metrics = (("sigma_roll_deg", "sigma roll [deg]"), ("sigma_pitch_deg", "sigma pitch [deg]"),
               ("rms_tilt_deg", "rms tilt [deg]"), ("peak", "peak tilt [deg]"))
    fig, axs = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.4))
    for ax, (key, title) in zip(axs, metrics, strict=True):
        data = []
        for c in conds:
            rows = [o.row for o in result.outcomes if o.trial.condition == c]
            v = [max(float(r["peak_roll_deg"]), float(r["peak_pitch_deg"])) if key == "peak"
                 else float(r[key]) for r in rows]
            data.append([x for x in v if math.isfinite(x)])
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(conds) + 1), conds, rotation=45, fontsize=7)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Randomised protocol: {result.protocol.n} slips under every condition",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return path


def write_randomised(result: RandomisedResult, out: Path) -> dict[str, Path]:
    """``runs.csv``, ``distributions.json``, ``randomised.md`` and ``randomised.png`` in
    ``out`` (created)."""
    import json

    out.mkdir(parents=True, exist_ok=True)
    files = {"runs": write_csv(result.rows, out / "runs.csv")}
    dist = {"protocol": asdict(result.protocol), "wall_s": result.wall_s,
            "scenario_of": {str(k): v for k, v in result.scenario_of.items()},
            "conditions": distributions(result),
            "intervals": intervals(result.rows, result.protocol.conditions)}
    files["distributions"] = write_text_atomically(
        out / "distributions.json", json.dumps(json_safe(dist), indent=2) + "\n")
    files["tables"] = write_text_atomically(out / "randomised.md", randomised_markdown(result))
    files["figure"] = plot_randomised(result, out / "randomised.png")
    return files
