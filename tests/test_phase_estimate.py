"""The gait phase estimate (:class:`hexrun.detect.phase.PhaseEstimator`) on small cycles
written here: a ring in joint space (the nearest sample is the one at the nearest angle) and
a loop that laps the same joints twice at two heights (the windowed search must keep to its
window). Without a pace the estimate follows the joints; with one it acquires over the whole
cycle, then runs on at the pace."""

from __future__ import annotations

import numpy as np
import pytest

from hexrun.cycle.search import WINDOW
from hexrun.detect.phase import AGREE, LOST, NUDGE, PULL, PhaseEstimator, PhaseState

N = 120  # cycle samples (more than a window's 2 WINDOW + 1)
DT = 0.03  # [s] between cycle samples at the gait's pace


def ring(n: int = N) -> np.ndarray:
    """(n, 2) a cycle on a circle [rad]: sample i at angle 2 pi i / n."""
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.cos(a), np.sin(a)])


def two_laps(n: int = N) -> np.ndarray:
    """(n, 3) a cycle that laps the same circle twice, the second lap 0.04 rad off in the
    third joint near samples n/4 and 3n/4: sample i + n/2 is close to sample i (closer
    than i's neighbours), yet a different sample."""
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([np.cos(2 * a), np.sin(2 * a), 0.02 * np.sin(a)])


def feed(est: PhaseEstimator, cycle: np.ndarray, samples: list[int], t0: float = 0.0,
         ) -> list[tuple[int, PhaseState, bool, bool]]:
    """Feed cycle samples (wrapped) one per DT from t0: (index, state, steady, armed) after
    each."""
    out = []
    for k, i in enumerate(samples):
        idx = est.update(t0 + k * DT, cycle[i % len(cycle)])
        out.append((idx, est.state, est.steady, est.armed))
    return out


def test_without_a_pace_the_estimate_follows_the_joints_across_the_wrap() -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, None, arm_samples=3)
    samples = list(range(110, 135))  # over sample 0
    got = feed(est, cycle, samples)
    assert [g[0] for g in got] == [i % N for i in samples]
    # the first sample is matched over the whole cycle, nothing to agree with yet
    assert got[0][1:] == (PhaseState.ACQUIRING, False, False)
    assert not PhaseEstimator(cycle, None, 3).locked
    # then the joints advancing a sample at a time: locked and steady throughout, armed
    # from the third steady sample, the wrap through sample 0 included
    assert all(g[1] is PhaseState.LOCKED and g[2] for g in got[1:])
    assert [g[3] for g in got] == [False, False, False] + [True] * (len(samples) - 3)


@pytest.mark.parametrize("step", [WINDOW, WINDOW + 1, 40, -1, -WINDOW - 1, -30])
def test_without_a_pace_a_step_beyond_the_window_is_found_but_not_steady(step: int) -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, None, arm_samples=1)
    feed(est, cycle, [10, 11])
    assert est.steady and est.armed
    idx = est.update(1.0, cycle[11 + step])
    assert idx == (11 + step) % N  # past the window's edge: found over the whole cycle
    assert est.state is PhaseState.LOCKED and est.locked
    # a step forwards of up to a window agrees with the joints; further, or backwards, not
    assert est.steady is (0 <= step <= WINDOW)
    assert est.armed  # still locked: the arming stands


def test_without_a_pace_the_search_keeps_to_the_window_of_the_previous_sample() -> None:
    cycle = two_laps()
    est = PhaseEstimator(cycle, None, arm_samples=1)
    feed(est, cycle, [30, 31])
    q = cycle[92]  # the other lap, where sample 32 is: 32 is the nearest in the window
    assert est.nearest(q) == 32
    assert est.nearest(q, everywhere=True) == 92
    assert est.nearest(q, around=90) == 92  # a window about sample 90 holds it
    assert est.update(1.0, q) == 32 and est.steady and est.state is PhaseState.LOCKED


def test_a_fresh_estimate_is_matched_over_the_whole_cycle() -> None:
    cycle = two_laps()
    est = PhaseEstimator(cycle, None, arm_samples=1)
    assert est.nearest(cycle[92]) == 92  # fresh: no window yet
    assert est.update(0.0, cycle[92]) == 92


@pytest.mark.parametrize("sample_dt", [None, 0.0, -DT])
def test_a_pace_that_is_not_positive_is_no_pace(sample_dt: float | None) -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, sample_dt, arm_samples=2)
    assert est.sample_dt is None
    got = feed(est, cycle, [10, 11, 12, 60, 61])
    assert [g[0] for g in got] == [10, 11, 12, 60, 61]
    assert [g[1] for g in got] == [PhaseState.ACQUIRING] + [PhaseState.LOCKED] * 4
    assert [g[2] for g in got] == [False, True, True, False, True]
    assert [g[3] for g in got] == [False, False, True, True, True]


def test_with_a_pace_acquiring_matches_over_the_whole_cycle_then_locks() -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=2)
    assert est.sample_dt == DT
    assert est.update(0.0, cycle[10]) == 10 and est.state is PhaseState.ACQUIRING
    # the robot is elsewhere on its cycle (the first sample was off): found over the whole
    # cycle, not within a window of sample 10
    samples = list(range(70, 80))
    got = feed(est, cycle, samples, t0=DT)
    assert [g[0] for g in got] == samples
    # the nearest sample advancing at the pace AGREE times in a row locks the phase
    lock = AGREE
    assert [g[1] for g in got[:lock]] == [PhaseState.ACQUIRING] * lock
    assert all(g[1] is PhaseState.LOCKED for g in got[lock:])
    assert [g[2] for g in got] == [False] * lock + [True] * (len(samples) - lock)
    assert [g[3] for g in got] == [False] * (lock + 1) + [True] * (len(samples) - lock - 1)


@pytest.mark.parametrize("arm_samples", [1, 7, 300])
def test_the_estimate_arms_after_arm_samples_steady_samples(arm_samples: int) -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=arm_samples)
    got = feed(est, cycle, list(range(arm_samples + 20)))
    steady = np.array([g[2] for g in got])
    assert not steady[:AGREE].any() and steady[AGREE:].all()  # locked after acquiring
    armed = [g[3] for g in got]
    assert armed == list(np.cumsum(steady) >= arm_samples)
    assert armed.index(True) == AGREE + arm_samples - 1


def test_a_reset_forgets_that_the_estimate_agreed_with_the_joints() -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=1)
    assert not est.steady and not est.armed and est.state is PhaseState.FRESH
    feed(est, cycle, list(range(10)))
    assert est.steady and est.armed and est.locked
    est.reset()
    assert (est.index, est.state, est.steady, est.armed) == (-1, PhaseState.FRESH, False,
                                                             False)
    feed(est, cycle, list(range(10)))
    est.reset(start=40, t_start=5.0)
    assert (est.index, est.state, est.steady, est.armed) == (40, PhaseState.BLENDING, False,
                                                             False)
    assert est.locked
    # the blend back: the estimate stands at the resumed sample, not steady
    assert est.update(4.9, cycle[40]) == 40 and not est.steady


@pytest.mark.parametrize("good", [0, 1, 5])
def test_a_resumed_phase_is_lost_after_lost_samples_at_the_window_s_edge(good: int) -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=1)
    est.reset(start=40, t_start=0.0)
    # ``good`` samples where the gait goes on, then the joints half a cycle off at the pace
    samples = [40 + k for k in range(good)] + [100 + k for k in range(good, good + 12)]
    got = feed(est, cycle, samples)
    states = [g[1] for g in got]
    assert all(g[2] and g[3] for g in got[:good])  # on the cycle: steady, armed
    off = states[good:]
    # the first LOST samples at the window's edge keep the lock (the joints may lag), the
    # next loses the phase: disarmed, the estimate acquires it again
    assert off[:LOST] == [PhaseState.LOCKED] * LOST
    assert off[LOST] is PhaseState.ACQUIRING
    assert not any(g[2] for g in got[good:])
    assert [g[3] for g in got[good:]] == [good > 0] * LOST + [False] * (12 - LOST)


def test_a_phase_locked_by_acquiring_is_lost_after_lost_samples_at_the_window_s_edge() -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=1)
    got = feed(est, cycle, list(range(10)) + [70 + k for k in range(10, 22)])
    states = [g[1] for g in got]
    assert states[AGREE:10] == [PhaseState.LOCKED] * (10 - AGREE)
    assert states[10:10 + LOST] == [PhaseState.LOCKED] * LOST
    assert states[10 + LOST] is PhaseState.ACQUIRING and not got[10 + LOST][3]


def locked_at_ten(arm_samples: int = 1) -> PhaseEstimator:
    """An estimate locked on the ring at the pace, fed samples 0..9 at 0..9 DT."""
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=arm_samples)
    feed(est, cycle, list(range(10)))
    assert est.state is PhaseState.LOCKED and est.index == 9
    return est


@pytest.mark.parametrize(("sample", "steady"), [(18, True), (19, False), (3, True),
                                                (2, False)])
def test_a_locked_estimate_agrees_with_joints_within_nudge_samples(sample: int,
                                                                   steady: bool) -> None:
    est = locked_at_ten()
    # at 10.25 DT the pace puts the phase at 10.25: sample 18 is 7.75 ahead, 19 is 8.75
    est.update(10.25 * DT, ring()[sample])
    assert est.steady is steady and est.state is PhaseState.LOCKED and est.armed


def test_joints_far_ahead_nudge_a_locked_estimate_by_at_most_pull_nudge_a_sample() -> None:
    est = locked_at_ten()
    cycle = ring()
    got = [est.update((9.25 + j) * DT, cycle[29 + j]) for j in range(1, 7)]  # ~20 ahead
    # the pace's sample a sample and the clipped pull's PULL * NUDGE = 2 more
    assert PULL * NUDGE == 2
    assert got == [round(9.25 + 3 * j) for j in range(1, 7)] == [12, 15, 18, 21, 24, 27]
    assert not est.steady and est.state is PhaseState.LOCKED


def test_after_a_resume_s_blend_the_phase_runs_on_from_the_blend_s_end() -> None:
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=1)
    feed(est, cycle, list(range(10)))
    est.reset(start=40, t_start=1.0)
    # the first joint sample 5 DT after the blend's end: the gait has run on 5 samples
    got = feed(est, cycle, [45 + k for k in range(5)], t0=1.0 + 5 * DT)
    assert [g[0] for g in got] == [45, 46, 47, 48, 49]
    assert all(g[1] is PhaseState.LOCKED and g[2] and g[3] for g in got)


@pytest.mark.parametrize("n", [120, 121])
def test_without_a_pace_joints_standing_still_agree_on_even_and_odd_cycles(n: int) -> None:
    cycle = ring(n)
    est = PhaseEstimator(cycle, None, arm_samples=2)
    got = feed(est, cycle, [n - 2, n - 2, n - 1, n - 1, 0, 0, 1])  # still, on, still, ...
    assert [g[0] for g in got] == [n - 2, n - 2, n - 1, n - 1, 0, 0, 1]
    assert [g[2] for g in got] == [False] + [True] * 6
    assert [g[3] for g in got] == [False, False] + [True] * 5


def test_a_resume_without_a_time_runs_on_from_the_next_sample() -> None:
    """``reset(start)`` with no ``t_start`` (a direct caller's resume): the phase starts at the
    resumed sample and runs on from the first joint sample, instead of an infinite step."""
    cycle = ring()
    est = PhaseEstimator(cycle, DT, arm_samples=1)
    est.reset(30)
    assert est.update(5.0, cycle[30]) == 30
    assert est.update(5.0 + 4 * DT, cycle[34]) == 34 and est.steady
