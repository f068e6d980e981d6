"""The ground plane at run time and the terminal decision under a tilt the legs cannot fix
(issue 12, item 2), on synthetic sensor streams: the gait cycle's joints with an IMU that
sees the body on a slope (the slope's rotation times the body's predicted tilt)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from geometry_helpers import rot_x, rot_y
from scipy.spatial.transform import Rotation

import hexsim.synthetic.slope_streams as sl
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig
from hexrun.detect.ground import GroundPlane
from hexrun.stabiliser import Kind, Stabiliser

DEG = math.pi / 180
UNCAPPED = 30.0  # [s] a planning cap that never fires here: the planner reports it


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


Stream, gait, on = sl.Stream, sl.gait, sl.on


SLOPES = {"roll 10": rot_x(10 * DEG), "pitch 10": rot_y(10 * DEG),
          "diagonal 10": Rotation.from_rotvec(10 * DEG * np.array([1.0, 1.0, 0.0])
                                              / math.sqrt(2)).as_matrix()}


# --------------------------------------------------------------------------- the estimate
def test_the_estimate_inverts_a_slope_and_follows_it_slowly() -> None:
    g = GroundPlane(time_constant=1.0, rate_limit=2 * DEG)
    level_facet = np.array([[0.0, 0.0, 1.0]])
    g.learn(0.0, 10 * DEG, 0.0, level_facet)  # first sample: the ground is where B stands
    assert g.ground_roll_pitch() == pytest.approx((10 * DEG, 0.0), abs=1e-12)
    assert g.about_ground(10 * DEG, 0.0) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert g.about_ground(13 * DEG, 2 * DEG)[0] == pytest.approx(3 * DEG, abs=0.05 * DEG)
    # a sudden 8 deg the legs do not explain: absorbed at most at the rate limit
    for k in range(1, 31):
        g.learn(0.01 * k, 18 * DEG, 0.0, level_facet)
    assert g.ground_roll_pitch()[0] == pytest.approx(10 * DEG + 0.3 * 2 * DEG, abs=1e-9)
    steep = GroundPlane(max_tilt=15 * DEG)
    steep.learn(0.0, 30 * DEG, 0.0, level_facet)
    assert steep.ground_roll_pitch()[0] == pytest.approx(15 * DEG, abs=1e-12)
    assert GroundPlane(enabled=False).about_ground(0.1, 0.2) == (0.1, 0.2)


# --------------------------------------------------------------------------- slopes
@pytest.mark.parametrize("name", sorted(SLOPES))
def test_walking_on_a_10_deg_slope_gives_no_false_detection(cache: StableCache,
                                                            name: str) -> None:
    stab = Stabiliser(cache, RuntimeConfig())
    Stream(stab, cache).run(12.0, gait(cache), on(cache, lambda t: SLOPES[name]))
    assert stab.log.counts["detected"] == 0
    roll, pitch = stab.ground.ground_roll_pitch()
    assert math.hypot(roll, pitch) == pytest.approx(10 * DEG, abs=0.05 * DEG)
    stab.close()
    level_l = Stabiliser(cache, RuntimeConfig(estimate_ground=False))  # the paper's level L
    Stream(level_l, cache).run(2.0, gait(cache), on(cache, lambda t: SLOPES[name]))
    assert level_l.log.counts["detected"] >= 1
    level_l.close()


def test_walking_onto_a_slope_gives_no_false_detection(cache: StableCache) -> None:
    """From level ground onto 10 deg of roll in 10 s, then on it."""
    stab = Stabiliser(cache, RuntimeConfig())
    Stream(stab, cache).run(16.0, gait(cache),
                            on(cache, lambda t: rot_x(min(max(t - 2.0, 0.0), 10.0) * DEG)))
    assert stab.log.counts["detected"] == 0
    assert stab.ground.ground_roll_pitch()[0] == pytest.approx(10 * DEG, abs=0.1 * DEG)
    stab.close()


def test_a_slip_on_a_slope_is_detected_and_recovered(cache: StableCache) -> None:
    slope = SLOPES["diagonal 10"]
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=UNCAPPED))  # not the machine's load
    stream = Stream(stab, cache)
    stream.run(3.0, gait(cache), on(cache, lambda t: slope))
    q = stream.q
    tips = cache.model.tips_in_body(q)
    stance = np.flatnonzero(cache.cmap.predict(q[None]).support.contact[0])
    tips[stance[0]] += (0.045, 0.045, 0.0)  # a stance foot slides 64 mm outwards
    stream.held = cache.model.solve_ik(tips, q)
    decisions = stream.run(3.0, gait(cache), on(cache, lambda t: slope))
    assert stab.log.counts["detected"] == 1
    kinds = [d.kind for d in decisions]
    assert Kind.RECOVER in kinds and Kind.RESUME in kinds
    assert not any(a["capped"] for a in stab.log.of("attempt"))
    resumed = next(d for d in decisions if d.kind is Kind.RESUME)
    assert resumed.executed_paths >= 1 and resumed.t_detect == stab.log.last["detected"]["t"]
    stab.close()


# --------------------------------------------------------------------------- persistent tilt
@pytest.mark.parametrize("executes", [True, False], ids=["paths executed", "joints still"])
def test_a_tilt_the_legs_cannot_fix_reaches_a_terminal_decision(cache: StableCache,
                                                                executes: bool) -> None:
    """After a second of walking the IMU holds 7 deg of roll that no leg motion changes
    (the paths are executed, or the joints stand still): a terminal fault within the
    configured bounds, with a reason, that stays until reset(); then the tilt is the ground."""
    cfg = RuntimeConfig(recovery_max_time=3.0)
    stab = Stabiliser(cache, cfg)
    stream = Stream(stab, cache)
    stream.run(1.0, gait(cache), on(cache, lambda t: np.eye(3)))
    stream.held = stream.q
    stream.execute = executes  # False: an executor that never moves
    later = stream.run(4.0, gait(cache), lambda t, q: rot_x(7 * DEG))
    (event,) = stab.log.of("detected")
    terminal = [d for d in later if d.terminal]
    assert terminal, sorted({d.reason for d in later})
    first = terminal[0]
    assert first.kind is Kind.FAULT and first.reason.startswith("terminal: ")
    roll = float(re.search(r"roll ([-+0-9.]+) deg", first.reason).group(1))  # type: ignore[union-attr]
    assert roll > math.degrees(stab.cmap.constraints.roll_limit), first.reason  # unexplained
    # bounded: at most recovery_max_plans failures in a row before each executed path
    assert first.planning_calls <= cfg.recovery_max_plans * (cfg.recovery_tilt_paths + 1)
    assert first.executed_paths <= cfg.recovery_tilt_paths
    assert first.t - event["t"] <= cfg.recovery_max_time + 0.011  # the next call after it
    assert first.t_detect == event["t"]
    after = later[later.index(first):]
    assert all(d.terminal for d in after if d.kind is not Kind.HOLD)
    assert stab.log.counts["gave_up"] == 1
    assert stab.log.counts["attempt"] == first.planning_calls  # no planning after giving up
    stab.reset()
    stream.plan = None
    again = stream.run(1.0, gait(cache), lambda t, q: rot_x(7 * DEG))
    assert {d.kind for d in again[1:]} == {Kind.CONTINUE}
    stab.close()
