"""How severe a scenario's event is on this robot without stabilisation: a few runs of the
condition ``none`` (no stabiliser, no PID), each a slip of the tuning stream (never a reported
one), and what they did: how far the event's foot travelled on its plate, patch or hole, the
peak and sigma of the true roll and pitch over the metrics window, and topples; beside them
the robot's own limits (Θ and the tracker's travel limit), so that a user sees whether the
scenario tests anything before running the experiment (``hexcache experiment --severity``,
docs/experiments.md)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot
from hexsim.experiment.run.protocol import Protocol, run_protocol, setup_for
from hexsim.experiment.scenario.event import Scenario, Timing

SEVERITY_STREAM = "tuning"
"""The seed stream the severity runs draw their slips from: sizing an event on them never
looks at a reported slip."""


@dataclass(frozen=True)
class Severity:
    """What the unstabilised event did in the runs of one scenario (angles [deg], lengths [mm]).

    Attributes:
        scenario: its name. kind: its kind.
        runs: runs made. no_onset: runs whose event never started (the foot missed it).
        travel_mm: the median and the largest travel of the event's foot on its plate, patch
            or hole (0 for a push: no foot is on anything).
        peak_roll_deg, peak_pitch_deg: the largest |roll|, |pitch| over every run's window.
        sigma_roll_deg, sigma_pitch_deg: the runs' mean standard deviation over the window.
        topples: runs that toppled. wall_s: how long the runs took [s].
    """

    scenario: str
    kind: str
    runs: int
    no_onset: int
    travel_mm: tuple[float, float]
    peak_roll_deg: float
    peak_pitch_deg: float
    sigma_roll_deg: float
    sigma_pitch_deg: float
    topples: int
    wall_s: float


@dataclass(frozen=True)
class RobotLimits:
    """The robot's own thresholds the severity is read against.

    Attributes:
        roll_limit_deg, pitch_limit_deg: Θ (a tilt beyond is a detection).
        track_travel_mm: the tracker's travel limit (a foot moving more is a detection).
    """

    roll_limit_deg: float
    pitch_limit_deg: float
    track_travel_mm: float

    @classmethod
    def of(cls, config: HexstabConfig) -> RobotLimits:
        travel = config.runtime.track_travel
        return cls(math.degrees(config.constraints.roll_limit),
                   math.degrees(config.constraints.pitch_limit),
                   math.nan if travel is None else 1000 * travel)


def _finite(values: Sequence[float]) -> list[float]:
    return [v for v in values if math.isfinite(v)]


def summarise(scenario: Scenario, rows: Sequence[dict[str, Any]], wall_s: float) -> Severity:
    """The severity of ``scenario`` from its runs' rows (:func:`~hexsim.experiment.run.rows.
    slip_row`); runs without an onset count in ``no_onset`` only."""
    met = [r for r in rows if math.isfinite(r["t_onset_s"])]
    travel = [1000 * r["slip_m"] for r in met]

    def peak(key: str) -> float:
        found = _finite([abs(r[key]) for r in met])
        return max(found) if found else math.nan

    def mean(key: str) -> float:
        found = _finite([r[key] for r in met])
        return float(np.mean(found)) if found else math.nan

    return Severity(
        scenario.name, scenario.kind, len(rows), len(rows) - len(met),
        (float(np.median(travel)), max(travel)) if travel else (math.nan, math.nan),
        peak("peak_roll_deg"), peak("peak_pitch_deg"), mean("sigma_roll_deg"),
        mean("sigma_pitch_deg"), sum(int(r["toppled"]) for r in met), wall_s)


def measure_severity(config: HexstabConfig, robot: Robot, scenarios: Sequence[Scenario],
                     legs: Sequence[str], *, trials: int = 1, jobs: int = 2,
                     timing: Timing | None = None) -> list[Severity]:
    """Run each scenario's event unstabilised (condition ``none``) on ``legs`` x ``trials``
    slips of :data:`SEVERITY_STREAM` and summarise what it did.

    Raises:
        ConfigError: a leg that is not the robot's.
        SimulationError: a run failed.
    """
    out: list[Severity] = []
    if not scenarios:
        return out
    t0 = time.perf_counter()
    setup = setup_for(config, robot, None, scenario=scenarios[0], timing=timing).with_footholds()
    for scenario in scenarios:
        protocol = Protocol(legs=tuple(legs), trials=trials, conditions=("none",),
                            plain_walk=False, jobs=jobs, scenario=scenario,
                            timing=timing or setup.timing, stream=SEVERITY_STREAM)
        result = run_protocol(setup, protocol)
        out.append(summarise(scenario, result.slip_rows, time.perf_counter() - t0))
        t0 = time.perf_counter()
    return out


def severity_lines(found: Sequence[Severity], limits: RobotLimits) -> list[str]:
    """What :func:`measure_severity` found, in words: one line per scenario, then the
    robot's limits."""
    lines = []
    for s in found:
        if s.runs == s.no_onset:
            lines.append(f"{s.scenario}: the event never started in {s.runs} runs (no foot "
                         f"met it): it tests nothing on this robot ({s.wall_s:.0f} s)")
            continue
        travel = ("no foot on it (a push)" if s.kind == "push" else
                  f"foot travel {s.travel_mm[0]:.1f} mm (median; max {s.travel_mm[1]:.1f})")
        beyond = [what for what, hit in (
            ("the tracker's travel limit", s.kind != "push"
             and s.travel_mm[1] > limits.track_travel_mm),
            ("Θ", s.peak_roll_deg > limits.roll_limit_deg
             or s.peak_pitch_deg > limits.pitch_limit_deg)) if hit]
        verdict = ("beyond " + " and ".join(beyond)) if beyond else \
            "within the robot's limits: the detectors may not see it"
        missed = f", {s.no_onset} without onset" if s.no_onset else ""
        lines.append(
            f"{s.scenario}: {travel}; peak tilt roll {s.peak_roll_deg:.2f} / pitch "
            f"{s.peak_pitch_deg:.2f} deg, sigma {s.sigma_roll_deg:.2f} / "
            f"{s.sigma_pitch_deg:.2f} deg; topples {s.topples} of {s.runs - s.no_onset}"
            f"{missed}; {verdict} ({s.runs} runs, {s.wall_s:.0f} s)")
    lines.append(f"limits of this robot: Θ roll {limits.roll_limit_deg:g} / pitch "
                 f"{limits.pitch_limit_deg:g} deg, tracker travel "
                 f"{limits.track_travel_mm:.1f} mm")
    return lines
