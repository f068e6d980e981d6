"""The experiment's trials: drawn from disjoint seed streams, physically different, placed so
that the event meets only its own foot, and the headline intervals paired by slip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexgait import TripodGait
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError, SimulationError
from hexrun.model.robot import Robot
from hexsim.experiment.analysis.bootstrap import intervals, paired, resampled_means
from hexsim.experiment.analysis.metrics import is_early
from hexsim.experiment.scenario.conflicts import event_conflicts, fit_event
from hexsim.experiment.scenario.draws import (
    MAX_REDRAWS,
    draw_trial,
    plain_seed,
    redrawn,
    stream_rng,
)
from hexsim.experiment.scenario.event import Scenario
from hexsim.experiment.scenario.placement import Event
from hexsim.experiment.scenario.trial import Trial
from hexsim.world.terrain import PlateConfig, Terrain

PLATE = Scenario(name="plate", kind="plate")


def test_the_streams_never_share_a_generator() -> None:
    a = stream_rng("reported", 1, 0, 0).random(4)
    b = stream_rng("tuning", 1, 0, 0).random(4)
    assert not np.allclose(a, b)
    assert np.allclose(a, np.random.default_rng((1, 0, 0)).random(4))  # reported: (seed, ...)
    assert plain_seed("reported", 1) != plain_seed("tuning", 1)
    with pytest.raises(ConfigError, match=r"experiment\.stream"):
        stream_rng("other", 1)  # type: ignore[arg-type]


def test_trials_differ_physically_within_the_stated_distribution() -> None:
    drawn = [draw_trial("reported", 1, 0, k, "lf", "none", 0.2, PLATE) for k in range(200)]
    off = np.array([t.offset for t in drawn])
    assert np.all(np.abs(off) <= 0.02) and off.std(axis=0).min() > 0.008  # +-0.1 stride
    assert {t.touchdown for t in drawn} == {1, 2}
    friction = np.array([t.friction for t in drawn])
    assert friction.min() >= 0.025 and friction.max() <= 0.1
    assert np.median(friction) == pytest.approx(0.05, rel=0.15)  # log-uniform about 0.05
    assert len({t.seed for t in drawn}) == 200
    push = draw_trial("reported", 1, 0, 0, "lf", "none", 0.2, Scenario(name="p", kind="push"))
    assert push.friction is None  # no low-friction surface: nothing drawn


def test_a_refused_draw_is_drawn_again_and_counted() -> None:
    def draw(a: int) -> Trial:
        return draw_trial("reported", 1, 0, 0, "lf", "both", 0.2, PLATE, a)

    t = redrawn(draw, lambda t: "too close" if t.seed != draw(3).seed else None, "x")
    assert t.redraws == 3 and t.seed == draw(3).seed
    assert redrawn(draw, None, "x") == draw(0)
    with pytest.raises(SimulationError, match=f"no placement in {MAX_REDRAWS + 1} draws"):
        redrawn(draw, lambda t: "never", "plate trial 0 of lf")


def _plate_at(xy: tuple[float, float], size: float = 0.1) -> Event:
    return Event(Terrain((PlateConfig(xy, (size, size), 0.002, 0.05),)), (0,), None, 0.0)


def test_the_event_must_meet_only_its_own_foot(robot: Robot,
                                                default_config: HexstabConfig) -> None:
    gait = TripodGait(robot, default_config.gait)
    legs = robot.model.leg_names
    n_legs = len(legs)
    # footholds: leg j's landing m at x = m * 0.2 + j, y = 0 (legs far apart)
    fh = np.array([[(m * 0.2 + j, 0.0) for m in range(4)] for j in range(n_legs)])
    trial = Trial(legs[0], "none", touchdown=1)
    assert event_conflicts(_plate_at((0.2, 0.0)), trial, 1, gait, fh, 0.01) is None
    # off centre by more than half the plate less the radius: the foot is not fully on it
    assert "not land fully" in event_conflicts(_plate_at((0.245, 0.0)), trial, 1, gait, fh, 0.01)
    # the leg's own earlier landing on the plate
    big = _plate_at((0.1, 0.0), size=0.3)
    assert "landing 0 reaches" in event_conflicts(big, trial, 1, gait, fh, 0.01)
    # another leg's foot lands on it first (its foothold moved under the plate)
    other = next(j for j in range(n_legs)
                 if gait.landing_time(legs[j], 0) <= gait.landing_time(legs[0], 1))
    if other != 0:
        fh2 = fh.copy()
        fh2[other, 0] = (0.2 + 0.055, 0.0)  # just outside the plate, within a foot radius
        why = event_conflicts(_plate_at((0.2, 0.0)), trial, 1, gait, fh2, 0.01)
        assert why is not None and legs[other] in why
    # a foot standing on it at the start
    start = np.array([(5.0 + j, 5.0) for j in range(n_legs)])
    start[2] = (0.2, 0.0)
    why = event_conflicts(_plate_at((0.2, 0.0)), trial, 1, gait, fh, 0.01, start)
    assert why is not None and "when the walk starts" in why


def test_an_early_detection_is_a_false_one() -> None:
    assert is_early(-0.051) and not is_early(-0.05) and not is_early(0.3)
    assert not is_early(math.nan)


def _rows(values: dict[str, list[float]]) -> list[dict[str, object]]:
    return [{"leg": "lf", "trial": k, "condition": c, "sigma_roll_deg": v,
             "sigma_pitch_deg": v, "peak_roll_deg": v, "peak_pitch_deg": v, "rms_tilt_deg": v}
            for c, vs in values.items() for k, v in enumerate(vs)]


def test_intervals_are_paired_by_slip() -> None:
    rng = np.random.default_rng(3)
    none = list(rng.uniform(0.5, 3.0, 30))  # slips of very different severity
    both = [v / 4 for v in none]  # every slip exactly 4x better
    pid = [v / 2 for v in none]
    iv = intervals(_rows({"none": none, "both": both, "pid": pid}), ["none", "both", "pid"])
    ratio = iv["conditions"]["both"]["ratio_roll"]
    assert ratio["mean"] == pytest.approx(4.0)
    assert ratio["ci"] == pytest.approx([4.0, 4.0])  # paired: the spread of slips cancels
    lo, hi = iv["conditions"]["both"]["sigma_roll_deg"]["ci"]
    assert lo < np.mean(both) < hi and hi - lo > 0.05  # unpaired, the spread shows
    diff = iv["conditions"]["both"]["rms_tilt_deg_minus_pid"]
    assert diff["ci"][1] < 0  # better than the PID on every resample
    assert iv["slips"] == 30
    again = intervals(_rows({"none": none, "both": both, "pid": pid}), ["none", "both", "pid"])
    assert again == iv  # seeded


def test_paired_values_skip_slips_a_condition_lacks_and_keep_nans() -> None:
    rows = _rows({"none": [1.0, 2.0, 3.0], "both": [0.5, math.nan]})
    v = paired(rows, "sigma_roll_deg", ["none", "both"])
    assert v.shape == (2, 2) and math.isnan(v[1, 1])
    means = resampled_means(v, resamples=50)
    assert np.all(np.isfinite(means[:, 0]))


def test_an_event_is_cut_back_from_the_feet_that_would_meet_it_first(
        robot: Robot, default_config: HexstabConfig) -> None:
    gait = TripodGait(robot, default_config.gait)
    legs = robot.model.leg_names
    fh = np.array([[(m * 0.2 + j, 0.0) for m in range(4)] for j in range(len(legs))])
    trial = Trial(legs[0], "none", touchdown=1)
    start = np.array([(5.0 + j, 5.0) for j in range(len(legs))])
    start[2] = (0.2, 0.09)  # a neighbour stands beside the intended foothold
    wide = Event(Terrain((PlateConfig((0.2, 0.05), (0.1, 0.3), 0.002, 0.05),)), (0,), None, 0.0)
    assert event_conflicts(wide, trial, 1, gait, fh, 0.01, start) is not None
    cut = fit_event(wide, trial, 1, gait, fh, 0.01, start)
    plate = cut.terrain.plates[0]
    assert plate.centre[1] + plate.size[1] / 2 == pytest.approx(0.09 - 0.01, abs=2e-3)  # at it
    assert plate.size[0] == pytest.approx(0.1)  # the other side kept
    assert event_conflicts(cut, trial, 1, gait, fh, 0.01, start) is None
    push = Event(Terrain(), (0,), None, 0.0)
    assert fit_event(push, trial, 1, gait, fh, 0.01, start) is push
