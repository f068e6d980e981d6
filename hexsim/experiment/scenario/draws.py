"""Where the runs of an experiment differ physically, and the seed streams they are drawn from.

Every trial of a protocol is a slip of its own: from a generator of its own it draws which
landing of the leg meets the event, where the event lies along and across the foot's path,
and the event's friction (:data:`TRIAL_DISTRIBUTION`), plus the seed of the sensor noise and
the stabiliser. Generators come from named streams, ``reported`` (every committed result)
and ``tuning`` (every choice of a stabiliser or baseline parameter), whose keys cannot
coincide: a ``reported`` key is ``(seed, ...)`` and a ``tuning`` key is
``(TUNING_TAG, seed, ...)``, so no tuning run can draw a reported slip whatever the seeds
(docs/experiments.md, "Protocols").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from hexrun.errors import ConfigError, SimulationError
from hexsim.experiment.scenario.event import FRICTION_KINDS, Scenario
from hexsim.experiment.scenario.trial import Trial

Stream = Literal["reported", "tuning"]
STREAMS: tuple[Stream, ...] = ("reported", "tuning")
TUNING_TAG = 0x74756E65  # "tune": the first key word of every tuning-stream generator

TRIAL_DISTRIBUTION = {"later_landings": (0, 1), "offset_strides": 0.1,
                      "friction_factor": (0.5, 2.0)}
"""What a protocol's trial draws, each independently and uniformly: the scenario's landing
of the leg or the next one (the landing time, one gait period apart); an offset of the
event within +-0.1 stride along and across the foot's path (the previous landing stays off
a plate); and the event's friction, the scenario's times a factor log-uniform in [0.5, 2]
(the plate's 0.05 becomes 0.025-0.1, inside the range over which unstabilised severity
barely changes, docs/world.md). The slip's direction is not drawn: it follows from where
the foot lands on the plate and how its leg is loaded."""

PLAIN_TRIAL = 10**6
"""The trial number whose generator gives the plain-floor walks' seed (no slip uses it)."""


def stream_rng(stream: Stream, seed: int, *key: int) -> np.random.Generator:
    """The generator of ``key`` in ``stream`` for a protocol seeded ``seed``."""
    if stream not in STREAMS:
        raise ConfigError("experiment.stream", stream, f"one of {', '.join(STREAMS)}")
    words = (seed, *key) if stream == "reported" else (TUNING_TAG, seed, *key)
    return np.random.default_rng(words)


def run_seed(rng: np.random.Generator) -> int:
    """A run's seed for the sensor noise and the stabiliser, from its generator."""
    return int(rng.integers(2**31))


MAX_REDRAWS = 50
"""Draws a trial may take before its placement is given up as impossible."""

Accept = Callable[[Trial], "str | None"]
"""Why a drawn trial's event is not a clean test (None: it is): the placement rule
(:meth:`hexsim.experiment.run.runner.Setup.placement_problem`)."""


def redrawn(draw: Callable[[int], Trial], accept: Accept | None, what: str) -> Trial:
    """``draw(0)``, or the first of ``draw(1)``, ``draw(2)``, ... that ``accept`` passes,
    with its count of refused draws.

    Raises:
        SimulationError: no draw passed in :data:`MAX_REDRAWS`.
    """
    why = None
    for a in range(MAX_REDRAWS + 1):
        t = draw(a)
        why = None if accept is None else accept(t)
        if why is None:
            return replace(t, redraws=a)
    raise SimulationError(f"{what}: no placement in {MAX_REDRAWS + 1} draws keeps the event "
                          f"to its own foot (the last: {why})")


def draw_trial(stream: Stream, seed: int, leg_index: int, trial: int, leg: str,
               condition: str, stride: float, scenario: Scenario, attempt: int = 0) -> Trial:
    """Trial ``trial`` of leg ``leg`` (number ``leg_index`` in the robot's order) under
    ``condition``: the same slip for every condition, drawn from :data:`TRIAL_DISTRIBUTION`
    for a robot whose landings are ``stride`` [m] apart, on ``scenario`` (its friction is
    drawn only for a low-friction event). ``attempt`` > 0: a redraw, from a key of its own."""
    rng = stream_rng(stream, seed, leg_index, trial, *((attempt,) if attempt else ()))
    d = TRIAL_DISTRIBUTION
    lo, hi = d["later_landings"]
    touchdown = scenario.touchdown + int(rng.integers(lo, hi + 1))
    offset, drawn = offset_and_friction(rng, stride, scenario)
    return Trial(leg, condition, trial=trial, seed=run_seed(rng), offset=offset,
                 touchdown=touchdown, friction=drawn)


def offset_and_friction(rng: np.random.Generator, stride: float, scenario: Scenario
                        ) -> tuple[tuple[float, float], float | None]:
    """A trial's event offset (dx, dy) [m] and friction (None: not a low-friction event),
    drawn from ``rng`` by :data:`TRIAL_DISTRIBUTION`."""
    d = TRIAL_DISTRIBUTION
    half = d["offset_strides"] * stride
    offset = (float(rng.uniform(-half, half)), float(rng.uniform(-half, half)))
    f_lo, f_hi = d["friction_factor"]
    factor = math.exp(float(rng.uniform(math.log(f_lo), math.log(f_hi))))
    drawn = min(2.0, scenario.friction * factor) if scenario.kind in FRICTION_KINDS else None
    return offset, drawn


def plain_seed(stream: Stream, seed: int) -> int:
    """The seed of a protocol's plain-floor walks (the same for every condition)."""
    return run_seed(stream_rng(stream, seed, PLAIN_TRIAL))


def protocol_trials(stream: Stream, seed: int, legs: Sequence[str], all_legs: Sequence[str],
                    trials: int, conditions: Sequence[str], stride: float,
                    scenario: Scenario, accept: Accept | None = None) -> list[Trial]:
    """Every slip run of a protocol, leg-major, each trial under every condition (a leg's
    slips depend on its place in ``all_legs``, not on which other legs run), each drawn
    again until ``accept`` passes it."""
    out = []
    for leg in legs:
        i = list(all_legs).index(leg)
        for k in range(trials):
            slip = redrawn(lambda a, i=i, k=k, leg=leg: draw_trial(
                stream, seed, i, k, leg, conditions[0], stride, scenario, a), accept,
                f"{scenario.name} trial {k} of {leg}")
            out += [replace(slip, condition=c) for c in conditions]
    return out
