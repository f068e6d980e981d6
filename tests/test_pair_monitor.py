"""The supporting feet's pair distances (:class:`hexrun.detect.pairs.PairMonitor`) on a
six-foot stance written inline: which pairs are referenced, the travel and speed they
report, and which legs the blame picks, checked against distances computed here."""

from __future__ import annotations

import numpy as np
import pytest

from hexrun.detect.pairs import PairMonitor, PairStep

L = 6
DT = 1 / 35  # joint sample period [s]
TRAVEL, SPEED, RATE = 0.02, 0.25, 3  # [m], [m/s], samples in the rate fit
ALL = np.ones(L, dtype=bool)


def stance(radius: float = 0.3) -> np.ndarray:
    """(L, 3) tips in B on a regular hexagon (leg k at 60 k degrees) [m]."""
    a = np.arange(L) * np.pi / 3
    return np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(L, -0.1)])


def outward(leg: int) -> np.ndarray:
    """(3,) the unit vector from B's centre out to ``leg``'s tip."""
    a = leg * np.pi / 3
    return np.array([np.cos(a), np.sin(a), 0.0])


def dist(tips: np.ndarray, i: int, j: int) -> float:
    return float(np.linalg.norm(tips[i] - tips[j]))


class Feed:
    """A monitor fed one joint sample at a time, at the joint sample period."""

    def __init__(self, **kw: float) -> None:
        args = {"rate_samples": RATE, "travel_limit": TRAVEL, "speed_limit": SPEED} | kw
        self.monitor = PairMonitor(L, **args)  # type: ignore[arg-type]
        self.k = 0

    def __call__(self, tips: np.ndarray, down: np.ndarray = ALL,
                 cycle_tips: np.ndarray | None = None, locked: bool = True) -> PairStep:
        cycle = stance() if cycle_tips is None else cycle_tips
        step = self.monitor.update(self.k * DT, tips, down.copy(), cycle, locked)
        self.k += 1
        return step

    def lock_and_touch_down(self, leg: int, tips: np.ndarray) -> None:
        """All feet down from the lock, then ``leg`` lifted for a sample and put down again
        at its ``tips`` row: the pairs of ``leg`` are referenced at that touchdown."""
        up = ALL.copy()
        up[leg] = False
        for _ in range(4):
            assert self(tips).legs == ()
        assert self(tips, up).legs == ()
        step = self(tips)
        assert step.legs == () and not step.travel.any()


@pytest.mark.parametrize("leg", range(L))
def test_a_foot_slid_after_its_touchdown_is_blamed_alone(leg: int) -> None:
    """A foot slid outward by 30 mm a sample after its touchdown changes its distance to
    every other foot by what the geometry says, the others' among themselves not at all:
    that foot alone explains the over pairs. Its pairs are not yet down for a whole rate fit,
    so this is the travel alone (no speed), and each foot's travel is its change to it."""
    feed, tips = Feed(), stance()
    feed.lock_and_touch_down(leg, tips)
    slid = tips.copy()
    slid[leg] += 0.03 * outward(leg)
    step = feed(slid)
    assert step.legs == (leg,)
    want = np.array([0.0 if j == leg else abs(dist(slid, leg, j) - dist(tips, leg, j))
                     for j in range(L)])
    want[leg] = want.max()
    np.testing.assert_allclose(step.travel, want, atol=1e-12)
    assert step.travel[leg] == pytest.approx(0.03)  # to the opposite foot, in line
    assert not step.speed.any()


def test_feet_down_at_the_lock_are_judged_only_from_their_next_touchdown() -> None:
    """The pairs down together at the lock (and after a reset) were not referenced at a
    touchdown: a foot slid then is not judged, until it has been lifted and put down."""
    feed, tips = Feed(), stance()
    feed.lock_and_touch_down(2, tips)  # a first session, then the robot left its cycle
    feed.monitor.reset()
    slid = tips.copy()
    slid[0] += 0.05 * outward(0)
    for k in range(8):
        step = feed(tips if k < 4 else slid)
        assert step.legs == () and not step.travel.any() and not step.speed.any()
    feed.lock_and_touch_down(0, slid)  # now referenced where it stands
    back = slid.copy()
    back[0] -= 0.03 * outward(0)
    step = feed(back)
    assert step.legs == (0,) and step.travel[0] == pytest.approx(0.03)


def test_a_fast_slide_under_the_travel_limit_is_blamed_by_its_speed() -> None:
    """A foot sliding outward at 0.5 m/s, twice the speed limit, while its travel stays
    well under a 1 m travel limit: the rate fit (least squares over the last samples) gives
    its distance to the opposite foot changing at exactly that speed, and it is blamed."""
    feed, tips = Feed(travel_limit=1.0), stance()
    feed.lock_and_touch_down(0, tips)
    for _ in range(RATE):  # down for a whole rate fit first
        assert feed(tips).legs == ()
    steps = []
    for k in range(1, 6):
        slid = tips.copy()
        slid[0] += 0.5 * k * DT * outward(0)
        steps.append(feed(slid))
    assert steps[-1].speed[0] == pytest.approx(0.5, rel=1e-9)
    assert steps[-1].speed[3] == pytest.approx(0.5, rel=1e-9)  # the same pair
    assert steps[-1].travel.max() < 0.1
    assert all(s.legs == (0,) for s in steps[RATE - 1:])


@pytest.mark.parametrize("late", [0, 2])
def test_with_three_feet_down_the_foot_that_drifted_from_its_cycle_tip_leads(
        late: int) -> None:
    """Tripod 0, 2, 4 down, the body 12 cm behind the stance's centre and moving over the
    feet (all tips and the cycle's tips moving alike in B); foot ``late`` put down after
    the lock, the other two down at it. Foot 0 stands 30 mm off its cycle tip from its
    touchdown (or the lock) on; then foot 2 slips round foot 4, which changes only the
    distance 0-2, explained by either of its feet: foot 2, which drifted from its cycle tip
    since its touchdown, leads; foot 0's error at its touchdown or at the lock is not a
    drift (it is larger than foot 2's slip), nor is where the cycle puts a foot (foot 0's
    cycle tip is the farther out)."""
    feed, base = Feed(), stance()
    tripod = np.zeros(L, dtype=bool)
    tripod[[0, 2, 4]] = True
    at_lock = tripod.copy()
    at_lock[late] = False
    error = np.array([0.0, 0.03, 0.0])

    def body(k: int) -> np.ndarray:
        return base + np.array([0.12 - 0.1 * k * DT, 0.0, 0.0])  # walking on at 0.1 m/s

    for k in range(6):
        tips = body(k)
        tips[0] += error
        assert feed(tips, at_lock if k < 3 else tripod, body(k)).legs == ()
    theta = -0.052  # foot 2 turned about foot 4 by -3 degrees in B's xy-plane
    c, s = np.cos(theta), np.sin(theta)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    tips = body(6)
    tips[0] += error
    before = tips.copy()
    tips[2] = (tips[2] - tips[4]) @ turn.T + tips[4]
    slip = float(np.linalg.norm(tips[2] - before[2]))
    assert slip < np.linalg.norm(error)
    assert dist(tips, 2, 4) == pytest.approx(dist(before, 2, 4), abs=1e-12)
    assert dist(tips, 0, 4) == pytest.approx(dist(before, 0, 4), abs=1e-12)
    assert abs(dist(tips, 0, 2) - dist(before, 0, 2)) > TRAVEL
    step = feed(tips, tripod, body(6))
    assert step.legs == (2, 0)


def test_blame_weighs_travel_and_speed_relative_to_their_limits() -> None:
    """Foot 0's distances changing at 1.5 times the speed limit, and an older change of
    0.6 times the travel limit between feet 4 and 5 (under it): measured against the limits
    the rest (0.6) is under half of foot 0's own (1.5 / 2), so foot 0 explains alone."""
    mon = PairMonitor(L, RATE, TRAVEL, SPEED)
    change, speed_pair = np.zeros((L, L)), np.zeros((L, L))
    speed_pair[0, 1:4] = speed_pair[1:4, 0] = 1.5 * SPEED
    change[4, 5] = change[5, 4] = 0.6 * TRAVEL
    travel, speed = np.abs(change).max(axis=1), np.abs(speed_pair).max(axis=1)
    assert mon.blame(change, speed_pair, travel, speed, np.zeros(L)) == (0,)
    change[4, 5] = change[5, 4] = 0.75 * TRAVEL  # exactly half: not under it
    assert mon.blame(change, speed_pair, travel, speed, np.zeros(L)) == (0, 1, 2, 3)
    change[4, 5] = change[5, 4] = 0.8 * TRAVEL
    assert mon.blame(change, speed_pair, travel, speed, np.zeros(L)) == (0, 1, 2, 3)


@pytest.mark.parametrize("at_limit", ["travel", "speed"])
def test_a_foot_at_a_limit_is_not_over(at_limit: str) -> None:
    """Foot 0's distances changing at twice the speed limit, and the pair 4-5 changed by
    exactly the travel limit, or changing at exactly the speed limit: feet 4 and 5 are not
    over (a limit is to be exceeded), so neither is blamed when nothing explains alone."""
    mon = PairMonitor(L, RATE, TRAVEL, SPEED)
    change, speed_pair = np.zeros((L, L)), np.zeros((L, L))
    speed_pair[0, 1:4] = speed_pair[1:4, 0] = 2.0 * SPEED
    if at_limit == "travel":
        change[4, 5] = change[5, 4] = TRAVEL
    else:
        speed_pair[4, 5] = speed_pair[5, 4] = SPEED
    travel, speed = np.abs(change).max(axis=1), np.abs(speed_pair).max(axis=1)
    assert mon.blame(change, speed_pair, travel, speed, np.zeros(L)) == (0, 1, 2, 3)


def test_samples_at_one_time_give_no_speed() -> None:
    """Joint samples stamped with the same time (a stalled clock) leave the rate fit without
    a slope: no speed (not a division by zero), while a slide is still caught by its
    travel."""
    mon, tips = PairMonitor(L, RATE, TRAVEL, SPEED), stance()
    up = ALL.copy()
    up[0] = False
    for down in [ALL, ALL, up, ALL, ALL, ALL, ALL]:
        step = mon.update(1.0, tips, down, tips, True)
        assert step.legs == () and not step.speed.any()
    slid = tips.copy()
    slid[0] += 0.03 * outward(0)
    step = mon.update(1.0, slid, ALL.copy(), tips, True)
    assert step.legs == (0,) and not step.speed.any()


def test_two_feet_slipping_are_all_returned() -> None:
    """Neighbouring feet 0 and 1 both slid outward after their touchdowns, by 30 and 40 mm:
    each changes the pairs the other is not in, so no leg explains the rest alone and every
    over leg is returned."""
    feed, tips = Feed(), stance()
    feed.lock_and_touch_down(0, tips)
    feed.lock_and_touch_down(1, tips)
    slid = tips.copy()
    slid[0] += 0.03 * outward(0)
    slid[1] += 0.04 * outward(1)
    step = feed(slid)
    over = set(np.flatnonzero(step.travel > TRAVEL).tolist())
    assert {0, 1} <= over and sorted(step.legs) == sorted(over)
    assert step.travel[1] == pytest.approx(0.04)  # to the opposite foot 4, in line
