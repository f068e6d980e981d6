"""The randomised protocol: N slips drawn at random, each run under every condition. Slip
``i`` of seed ``S`` draws, from its own generator (key ``(S, i)`` of its stream,
:mod:`~hexsim.experiment.scenario.draws`, so slip i is the same whatever N), a scenario of
the library, a leg, which landing meets the event, the plate's (or patch's) friction, a
placement offset and a scale of the sensor noise; the stabiliser and the sensors get seed
``S * 100_000 + i`` (reported stream). Every condition runs the same slip. The result is one
row per (slip, condition) and the distributions per condition (:func:`distributions`):
sigma, peak tilt, topple rate and t_rec percentiles."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from hexrun.errors import ConfigError
from hexsim.control.controller import CONDITIONS
from hexsim.experiment.analysis.metrics import mean_finite, percentile_finite
from hexsim.experiment.run.protocol import Outcome, run_trials
from hexsim.experiment.run.runner import Setup
from hexsim.experiment.scenario.draws import STREAMS, Stream, redrawn, run_seed, stream_rng
from hexsim.experiment.scenario.event import KINDS
from hexsim.experiment.scenario.trial import Trial
from hexsim.experiment.settings import World

SLIP_PARAMETERS = {"friction": (0.02, 0.3), "noise": (1.0, 3.0), "offset_strides": 0.1,
                   "touchdown": (1, 2)}
"""What a slip draws from (docs/experiments.md): friction uniform in [0.02, 0.3] (plates,
ice, slope), sensor noise scale uniform in [1, 3], offset uniform within +-0.1 stride along
and across (the previous landing stays off the plate), the first or second landing."""


@dataclass(frozen=True)
class Randomised:
    """A randomised protocol.

    Attributes:
        n: slips. seed: the protocol's seed.
        scenarios: names of the scenarios drawn from (uniformly).
        conditions: every slip runs under each of these.
        jobs: worker processes.
        stream: ``reported`` for results, ``tuning`` for choosing parameters
            (:mod:`~hexsim.experiment.scenario.draws`).
    """

    n: int
    seed: int = 0
    scenarios: tuple[str, ...] = KINDS
    conditions: tuple[str, ...] = CONDITIONS
    jobs: int = 2
    stream: Stream = "reported"

    def __post_init__(self) -> None:
        if not (isinstance(self.n, int) and self.n >= 1):
            raise ConfigError("experiment.randomised", self.n, "an integer >= 1")
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2**31):
            raise ConfigError("experiment.seed", self.seed, "an integer in [0, 2^31)")
        bad = [c for c in self.conditions if c not in CONDITIONS]
        if bad or not self.conditions:
            raise ConfigError("experiment.conditions", list(self.conditions),
                              f"a non-empty list of {', '.join(CONDITIONS)}")
        if self.stream not in STREAMS:
            raise ConfigError("experiment.stream", self.stream, f"one of {', '.join(STREAMS)}")
        if not self.scenarios:
            raise ConfigError("experiment.scenario", [], "at least one scenario")

    def draw(self, i: int, legs: Sequence[str], stride: float,
             accept: Callable[[str, Trial], str | None] | None = None) -> tuple[str, Trial]:
        """Slip ``i`` of a robot with these ``legs`` and ``stride`` [m]: its scenario's name
        and its trial (condition ``none``; the protocol runs it under every condition),
        drawn again (from keys of its own) until ``accept(name, trial)`` passes it."""
        names: dict[int, str] = {}

        def one(attempt: int) -> Trial:
            names[attempt], trial = self._draw(i, attempt, legs, stride)
            return trial

        trial = redrawn(one, None if accept is None else
                        (lambda t: accept(names[t.redraws], t)), f"randomised slip {i}")
        return names[trial.redraws], trial

    def _draw(self, i: int, attempt: int, legs: Sequence[str],
              stride: float) -> tuple[str, Trial]:
        rng = stream_rng(self.stream, self.seed, i, *((attempt,) if attempt else ()))
        p = SLIP_PARAMETERS
        name = self.scenarios[int(rng.integers(len(self.scenarios)))]
        leg = legs[int(rng.integers(len(legs)))]
        touchdown = int(rng.integers(p["touchdown"][0], p["touchdown"][1] + 1))
        friction = float(rng.uniform(*p["friction"]))
        half = p["offset_strides"] * stride
        offset = tuple(float(v) for v in rng.uniform(-half, half, 2))
        noise = float(rng.uniform(*p["noise"]))
        seed = self.seed * 100_000 + i if self.stream == "reported" else run_seed(rng)
        return name, Trial(leg, "none", trial=i, seed=seed, offset=offset, touchdown=touchdown,
                           friction=friction, noise=noise, redraws=attempt)


@dataclass
class RandomisedResult:
    """What a randomised protocol produced: one outcome per (slip, condition), the slips'
    scenario names, and the wall time [s]."""

    protocol: Randomised
    outcomes: list[Outcome]
    scenario_of: dict[int, str]
    wall_s: float

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every run's CSV row, with its slip number."""
        return [{"slip": o.trial.trial, **o.row} for o in self.outcomes]


def run_randomised(setups: dict[str, Setup], protocol: Randomised, *,
                   progress: Callable[[int, int, Outcome], None] | None = None
                   ) -> RandomisedResult:
    """Run ``protocol``; ``setups`` holds a setup (footholds measured up to the last
    landing drawn) for every scenario it draws from."""
    missing = [s for s in protocol.scenarios if s not in setups]
    if missing:
        raise ConfigError("experiment.scenario", missing, "scenarios with a setup")
    names = list(setups)
    first = next(iter(setups.values()))
    legs = first.robot.model.leg_names
    assert first.scale is not None
    runs, scenario_of = [], {}
    for i in range(protocol.n):
        name, trial = protocol.draw(i, legs, first.scale.stride,
                                    lambda n, t: setups[n].placement_problem(t))
        scenario_of[i] = name
        runs += [(names.index(name), replace(trial, condition=c)) for c in protocol.conditions]
    t0 = time.perf_counter()
    outcomes, _ = run_trials([setups[n] for n in names], runs, protocol.jobs, progress=progress)
    return RandomisedResult(protocol, outcomes, scenario_of, time.perf_counter() - t0)


def randomised_setups(setup: Setup, world: World, protocol: Randomised) -> dict[str, Setup]:
    """A setup per scenario of ``protocol`` from ``setup`` (config, robot, cache, physics),
    its footholds measured far enough for the latest landing drawn."""
    landings = SLIP_PARAMETERS["touchdown"][1] + 3
    out: dict[str, Setup] = {}
    measured: dict[Any, Setup] = {}
    for name in protocol.scenarios:
        s = replace(setup, scenario=world.scenario(name))
        key = s.bare  # scenarios on the same ground share their footholds
        if key not in measured:
            measured[key] = s.with_footholds(landings)
        base = measured[key]
        out[name] = replace(s, footholds=base.footholds, scale=base.scale)
    return out


def distributions(result: RandomisedResult) -> dict[str, dict[str, float]]:
    """Per condition: sigma, peak tilt, rms tilt (median, 10th and 90th percentiles), the
    topple rate, t_rec (median, 90th percentile) and the detection travel (median)."""
    out: dict[str, dict[str, float]] = {}
    for c in result.protocol.conditions:
        rows = [o.row for o in result.outcomes if o.trial.condition == c]
        d: dict[str, float] = {"runs": float(len(rows))}
        for key in ("sigma_roll_deg", "sigma_pitch_deg", "rms_tilt_deg"):
            v = [float(r[key]) for r in rows]
            for q in (10, 50, 90):
                d[f"{key}_p{q}"] = percentile_finite(v, q)
        peak = [max(float(r["peak_roll_deg"]), float(r["peak_pitch_deg"])) for r in rows]
        for q in (50, 90):
            d[f"peak_tilt_deg_p{q}"] = percentile_finite(peak, q)
        d["topple_rate"] = mean_finite(float(r["toppled"]) for r in rows)
        trec = [float(r["t_rec_s"]) for r in rows if int(r["recoveries"]) > 0]
        d["t_rec_s_p50"] = percentile_finite(trec, 50)
        d["t_rec_s_p90"] = percentile_finite(trec, 90)
        d["detect_travel_mm_p50"] = percentile_finite(
            [float(r["detect_travel_mm"]) for r in rows], 50)
        d["unrecovered"] = float(sum(int(r["unrecovered"]) for r in rows))
        out[c] = {k: (v if math.isfinite(v) else math.nan) for k, v in d.items()}
    return out
