"""The experiment's figures (matplotlib, Agg backend): paper Figs. 8 and 9, and sigma bars. Each
function takes an :class:`~hexsim.experiment.run.protocol.ExperimentResult` and a PNG path, and
returns the path (None when the runs it needs are not in the result). The figure runs are trial
0 of the first leg of the protocol unless a leg is given."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hexrun.atomic import atomic_path
from hexsim.control.controller import CONDITIONS
from hexsim.experiment.analysis.paper import PAPER_SIGMA
from hexsim.experiment.report.summary import per_leg
from hexsim.experiment.report.tables import CONDITION_TITLES
from hexsim.experiment.run.protocol import ExperimentResult, Outcome
from hexsim.experiment.scenario.legs import leg_title

COLOURS = {"none": "black", "orientation": "tab:blue", "tips": "tab:orange",
           "both": "tab:green", "pid": "tab:purple", "both+pid": "tab:brown"}
STYLES = {"none": ("-", 2.4), "orientation": ("--", 1.3), "tips": ("-", 2.4),
          "both": ("--", 1.3), "pid": ("-", 1.3), "both+pid": (":", 1.6)}
"""(line style, width): curves that coincide (orientation = none, both = tips when the
orientation limits never bind) stay visible."""


def _pick(result: ExperimentResult, leg: str | None = None) -> dict[str, Outcome]:
    """The runs of one leg and trial 0 by condition (the figure runs)."""
    legs = result.protocol.legs
    leg = leg or (legs[0] if legs else "")
    return {o.trial.condition: o for o in result.outcomes
            if o.trial.leg == leg and o.trial.trial == 0}


def plot_fig8(result: ExperimentResult, path: Path, leg: str | None = None) -> Path | None:
    """Roll and pitch during a slip without stabilisation (paper Fig. 8)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = _pick(result, leg).get("none")
    if run is None:
        return None
    tr = run.traces["truth"]
    window = result.protocol.timing.window_s
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(tr[:, 0], np.degrees(tr[:, 1]), color="red", label="roll")
    ax.plot(tr[:, 0], np.degrees(tr[:, 2]), color="green", label="pitch")
    ax.axvspan(0, window, color="0.9", label="metrics window")
    tv = float(run.traces["t_violation"])
    if math.isfinite(tv):
        ax.axvline(tv, color="0.4", ls="--", lw=1, label="leaves M_constr (would be detected)")
    ax.set(xlabel=f"time from the onset ({result.protocol.scenario.onset}) [s]",
           ylabel="angle [deg]",
           title=f"{leg_title(run.trial.leg or '', result.leg_positions)} leg slips, "
                 "no stabilisation")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def plot_fig9(result: ExperimentResult, path: Path, leg: str | None = None) -> Path | None:
    """(a) roll and (b) pitch without stabilisation and with each constraint set (Fig. 9)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = _pick(result, leg)
    if not runs:
        return None
    window = result.protocol.timing.window_s
    fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for j, (ax, name) in enumerate(zip(axs, ("(a) roll", "(b) pitch"), strict=True)):
        for c in CONDITIONS:
            if c in runs:
                tr = runs[c].traces["truth"]
                ls, lw = STYLES[c]
                ax.plot(tr[:, 0], np.degrees(tr[:, 1 + j]), color=COLOURS[c], ls=ls, lw=lw,
                        label=CONDITION_TITLES[c])
        if "both" in runs:  # recoveries of the "both" run
            for a, b, _ in runs["both"].traces["recoveries"]:
                ax.axvspan(a, b if math.isfinite(b) else a + 0.05, color="tab:green",
                           alpha=0.12)
        ax.axvline(0, color="0.5", lw=0.8)
        ax.axvline(window, color="0.5", lw=0.8)
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    leg_name = next(iter(runs.values())).trial.leg or ""
    axs[0].set_title(f"{leg_title(leg_name, result.leg_positions)} leg slips (window: grey lines; "
                     "green bands: recoveries with both constraints)", fontsize=9)
    axs[1].set_xlabel(f"time from the onset ({result.protocol.scenario.onset}) [s]")
    axs[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def plot_sigma(result: ExperimentResult, path: Path) -> Path:
    """Bars of sigma per leg and condition (ours, with the paper's as markers when the legs
    have the paper's positions)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, legs = result.slip_rows, list(result.protocol.legs)
    positions = result.leg_positions
    conds = list(result.protocol.conditions)
    fig, axs = plt.subplots(1, 2, figsize=(11, 3.6), sharey=True)
    width = 0.8 / max(1, len(conds))
    x = np.arange(len(legs))
    for ax, (axis, k) in zip(axs, (("roll", 0), ("pitch", 1)), strict=True):
        for i, c in enumerate(conds):
            ours = per_leg(rows, c, f"sigma_{axis}_deg")
            ax.bar(x + (i - (len(conds) - 1) / 2) * width, [ours.get(leg, np.nan) for leg in legs],
                   width, color=COLOURS[c], label=CONDITION_TITLES[c])
            paper = PAPER_SIGMA.get(c) if positions and result.paper else None
            if paper:
                ax.plot(x + (i - (len(conds) - 1) / 2) * width,
                        [paper.get(positions.get(leg, ""), (np.nan, np.nan))[k] for leg in legs],
                        "_", color=COLOURS[c], ms=12, mew=2)
        ax.set_xticks(x, [leg_title(leg, positions) for leg in legs], rotation=20, fontsize=8)
        ax.set_title(f"sigma {axis} (bars: ours"
                     + ("; dashes: paper)" if positions and result.paper else ")"),
                     fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axs[0].set_ylabel("[deg]")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
