"""The experiment protocol of the paper (section 3.5), run in parallel processes.

For each chosen leg, ``trials`` trials (seed and plate offset per trial, see
:mod:`hexsim.scenario`), under each chosen condition: one slip run (:func:`run_episode`).
Then one plain-floor walk of ``Scenario.plain_walk_s`` per stabiliser condition, counting
false detections. Runs are independent; they are spread over ``jobs`` forked worker
processes (one fresh process per run, so OMPL is seeded per run as hexrun expects).

The result is one row per run (:func:`slip_row`, :func:`plain_row`) plus the traces needed
for the figures; :mod:`hexsim.report` writes the CSV, the tables and the figures.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hexrun.artefact.reader import load
from hexrun.config import load_config
from hexrun.errors import ConfigError, HexstabError, SimulationError
from hexrun.robot import build_robot
from hexsim.metrics import angle_stats, count_events, recovery_stats
from hexsim.runner import Episode, Setup, run_episode
from hexsim.scenario import (
    CONDITIONS,
    STABILISER_CONDITIONS,
    Scenario,
    Trial,
    trial_offset,
    trial_seed,
)

FRAME_LEG = "lf"
"""The leg whose trial-0 runs record frames for rendering (if it is in the protocol)."""
FRAME_CONDITIONS = ("none", "both")
"""... under these conditions."""


@dataclass(frozen=True)
class Protocol:
    """Which runs make up an experiment.

    Attributes:
        legs: slipping legs, in table order.
        trials: trials per leg and condition.
        conditions: conditions (subset of :data:`~hexsim.scenario.CONDITIONS`).
        plain_walk: also walk on plain floor per stabiliser condition (false detections).
        jobs: worker processes.
        scenario: the world.
    """

    legs: tuple[str, ...]
    trials: int = 3
    conditions: tuple[str, ...] = CONDITIONS
    plain_walk: bool = True
    jobs: int = 2
    scenario: Scenario = field(default_factory=Scenario)

    def __post_init__(self) -> None:
        bad = [c for c in self.conditions if c not in CONDITIONS]
        if bad or not self.conditions:
            raise ConfigError("experiment.conditions", list(self.conditions),
                              f"a non-empty list of {', '.join(CONDITIONS)}")
        if not (isinstance(self.trials, int) and self.trials >= 1):
            raise ConfigError("experiment.trials", self.trials, "an integer >= 1")
        if not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise ConfigError("experiment.jobs", self.jobs, "an integer >= 1")

    def runs(self) -> list[Trial]:
        """Every run: slip runs (leg-major) then the plain-floor walks."""
        out = [Trial(leg, cond, trial=k, seed=trial_seed(k), offset=trial_offset(k),
                     record_frames=(leg == FRAME_LEG and k == 0
                                    and cond in FRAME_CONDITIONS))
               for leg in self.legs for k in range(self.trials) for cond in self.conditions]
        if self.plain_walk:
            out += [Trial(None, cond, seed=trial_seed(0)) for cond in self.conditions
                    if cond in STABILISER_CONDITIONS]
        return out


@dataclass
class Outcome:
    """What one run returns to the parent: its CSV row and its traces."""

    trial: Trial
    row: dict[str, Any]
    traces: dict[str, np.ndarray]


@dataclass
class ExperimentResult:
    """Everything an experiment produced.

    Attributes:
        protocol: what was run. outcomes: one per run, in :meth:`Protocol.runs` order.
        footholds: (L, k, 2) measured plain-floor footholds [m, world].
        wall_s: total wall time [s]. leg_names: the robot's legs.
        frames: {trial label: (n, nqpos) qpos frames} for the rendered runs.
    """

    protocol: Protocol
    outcomes: list[Outcome]
    footholds: np.ndarray
    wall_s: float
    leg_names: tuple[str, ...]
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def slip_rows(self) -> list[dict[str, Any]]:
        """CSV rows of the slip runs."""
        return [o.row for o in self.outcomes if o.trial.leg is not None]

    @property
    def plain_rows(self) -> list[dict[str, Any]]:
        """CSV rows of the plain-floor walks."""
        return [o.row for o in self.outcomes if o.trial.leg is None]


# --------------------------------------------------------------------------- rows
def slip_row(setup: Setup, ep: Episode) -> dict[str, Any]:
    """The CSV row of one slip run (times relative to the plate contact, angles [deg])."""
    sc = setup.scenario
    tr = ep.trial
    stats = angle_stats(ep.truth, ep.t_plate, sc.window_s)
    end = ep.t_plate + sc.window_s if math.isfinite(ep.t_plate) else ep.t_expected
    rec = recovery_stats(ep.recoveries, ep.t_walk, end)
    detections = [e for e in ep.events if e["event"] == "detected"]
    attempts = [e for e in ep.events if e["event"] == "attempt"]
    plan_times = [float(e["plan_time_s"]) for e in attempts if "plan_time_s" in e]
    t0 = ep.t_plate
    assert ep.plate is not None
    return {
        "leg": tr.leg, "condition": tr.condition, "trial": tr.trial, "seed": tr.seed,
        "offset_x_m": tr.offset[0], "offset_y_m": tr.offset[1],
        "plate_x_m": ep.plate.centre[0], "plate_y_m": ep.plate.centre[1],
        "t_plate_s": ep.t_plate - ep.t_walk,
        "sigma_roll_deg": stats.sigma_roll, "sigma_pitch_deg": stats.sigma_pitch,
        "peak_roll_deg": stats.peak_roll, "peak_pitch_deg": stats.peak_pitch,
        "rms_tilt_deg": stats.rms_tilt, "window_samples": stats.n,
        "t_rec_s": rec.t_rec, "t_rec_total_s": rec.t_rec_total,
        "attempts_per_recovery": rec.attempts_mean, "attempts": rec.attempts,
        "recoveries": rec.recoveries,
        "unrecovered": rec.unrecovered, "detections": len(detections),
        "t_detect_s": (float(detections[0]["t"]) - t0) if detections else math.nan,
        "t_violation_s": ep.monitor_t - t0,
        "slip_m": _slip_distance(ep),
        "toppled": int(ep.toppled), "t_topple_s": ep.t_topple - t0,
        "plan_time_mean_s": float(np.mean(plan_times)) if plan_times else math.nan,
        "plan_time_max_s": float(np.max(plan_times)) if plan_times else math.nan,
        "compute_s": ep.compute_s, "pid_ik_failures": ep.pid_ik_failures,
        "sim_s": float(ep.tick_t[-1]) if len(ep.tick_t) else 0.0, "wall_s": ep.wall_s,
    }


def plain_row(ep: Episode) -> dict[str, Any]:
    """The CSV row of a plain-floor walk (false detections)."""
    walk = ep.truth[:, 0] >= ep.t_walk
    deg = np.degrees(ep.truth[walk, 1:])
    return {
        "condition": ep.trial.condition, "seed": ep.trial.seed,
        "walk_s": float(ep.tick_t[-1] - ep.t_walk) if len(ep.tick_t) else 0.0,
        "false_detections": count_events(ep.events, "detected"),
        "faults": count_events([e for e in ep.events if e["t"] >= ep.t_walk], "fault"),
        "t_violation_s": ep.monitor_t - ep.t_walk,
        "constraint_usage": ep.monitor_peak,
        "sigma_roll_deg": float(deg[:, 0].std()), "sigma_pitch_deg": float(deg[:, 1].std()),
        "toppled": int(ep.toppled), "wall_s": ep.wall_s,
    }


def _slip_distance(ep: Episode) -> float:
    """How far the slipping foot moved over the ground while touching the plate [m]."""
    if not np.any(ep.on_plate):
        return 0.0
    xy = ep.tips_xy[ep.on_plate]
    return float(np.max(np.linalg.norm(xy - xy[0], axis=1)))


def traces_of(ep: Episode) -> dict[str, np.ndarray]:
    """The arrays the figures need (times relative to the plate contact, or the walk)."""
    t0 = ep.t_plate if math.isfinite(ep.t_plate) else ep.t_walk
    truth = ep.truth.copy()
    truth[:, 0] -= t0
    rec = np.array([(a - t0, b - t0, n) for a, b, n in ep.recoveries],
                   dtype=float).reshape(-1, 3)
    return {"truth": truth.astype(np.float32), "recoveries": rec,
            "tick_t": (ep.tick_t - t0).astype(np.float32), "tick_mode": ep.tick_mode,
            "on_plate": ep.on_plate, "t_violation": np.array(ep.monitor_t - t0)}


# --------------------------------------------------------------------------- parallel runs
_JOB: dict[str, Any] = {}  # set in the parent before forking; read by the workers


def _work(index: int) -> tuple[int, Outcome | str, np.ndarray | None]:
    setup: Setup = _JOB["setup"]
    trial: Trial = _JOB["runs"][index]
    try:
        ep = run_episode(setup, trial)
        row = slip_row(setup, ep) if trial.leg is not None else plain_row(ep)
        return index, Outcome(trial, row, traces_of(ep)), ep.frames
    except HexstabError as exc:  # reported in the parent, with the run's name
        return index, f"{trial.label}: {exc}", None


def make_setup(config_path: str | Path, artefact_path: str | Path | None,
               scenario: Scenario) -> Setup:
    """Load the config, the robot and (if given) the artefact; measure the footholds."""
    config = load_config(config_path)
    robot = build_robot(config)
    cache = load(artefact_path) if artefact_path is not None else None
    return Setup(config, robot, cache, scenario=scenario).with_footholds()


def run_protocol(setup: Setup, protocol: Protocol, *,
                 progress: Callable[[int, int, Outcome], None] | None = None
                 ) -> ExperimentResult:
    """Run every run of ``protocol`` on ``jobs`` forked processes.

    Raises:
        ConfigError: a leg is not the robot's, or a stabiliser condition without a cache.
        SimulationError: a run failed (the message names it).
    """
    legs = setup.robot.model.leg_names
    bad = [leg for leg in protocol.legs if leg not in legs]
    if bad or not protocol.legs:
        raise ConfigError("experiment.legs", list(protocol.legs),
                          f"a non-empty list of {', '.join(legs)}")
    if setup.cache is None and any(c in STABILISER_CONDITIONS for c in protocol.conditions):
        raise ConfigError("experiment.artefact", None,
                          "a cache artefact for the conditions orientation, tips, both")
    setup = replace(setup, scenario=protocol.scenario)
    runs = protocol.runs()
    t0 = time.perf_counter()
    outcomes: list[Outcome | None] = [None] * len(runs)
    frames: dict[str, np.ndarray] = {}
    _JOB.update(setup=setup, runs=runs)
    jobs = max(1, min(protocol.jobs, len(runs), os.cpu_count() or 1))
    # longest runs (plain-floor walks) first, so they do not finish last
    order = sorted(range(len(runs)), key=lambda i: runs[i].leg is not None)
    try:
        with mp.get_context("fork").Pool(processes=jobs, maxtasksperchild=1) as pool:
            for done, (i, out, fr) in enumerate(pool.imap_unordered(_work, order), 1):
                if isinstance(out, str):
                    raise SimulationError(f"run {out}")
                outcomes[i] = out
                if fr is not None:
                    frames[out.trial.label] = fr
                if progress is not None:
                    progress(done, len(runs), out)
    finally:
        _JOB.clear()
    return ExperimentResult(protocol, [o for o in outcomes if o is not None],
                            np.asarray(setup.footholds), time.perf_counter() - t0, legs, frames)


def write_traces(result: ExperimentResult, path: Path) -> Path:
    """All runs' traces in one ``.npz`` (keys ``{label}/{name}``, e.g. ``lf/both/0/truth``)."""
    arrays = {f"{o.trial.label}/{k}": v for o in result.outcomes for k, v in o.traces.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    return path


def run_experiment(config_path: str | Path, artefact_path: str | Path | None, out: Path,
                   protocol: Protocol, *,
                   progress: Callable[[int, int, Outcome], None] | None = None
                   ) -> tuple[ExperimentResult, dict[str, Path], list[str]]:
    """The whole experiment: set up, run the protocol, write the report, traces and frames.

    Returns:
        The result, the files written (name -> path) and notes (e.g. why frames were skipped).
    """
    from hexsim.render import frame_strip
    from hexsim.report import write_report

    setup = make_setup(config_path, artefact_path, protocol.scenario)
    result = run_protocol(setup, protocol, progress=progress)
    files = write_report(result, out)
    files["traces"] = write_traces(result, out / "traces.npz")
    notes: list[str] = []
    sc = protocol.scenario
    for label, frames in sorted(result.frames.items()):
        outcome = next(o for o in result.outcomes if o.trial.label == label)
        trial = outcome.trial
        t_plate = outcome.row["t_plate_s"] + sc.stand_s
        name = f"frames_{trial.leg}_{trial.condition}"
        try:
            files[name] = frame_strip(
                setup, setup.plate_for(trial), frames, out / f"{name}.png",
                t_from=t_plate - 0.2, t_to=t_plate + sc.window_s, count=8,
                title=f"{trial.leg} steps on the plate, condition {trial.condition} "
                      f"(t from the first contact with the plate)")
        except SimulationError as exc:
            notes.append(f"frames skipped: {exc}")
            break
    return result, files, notes
