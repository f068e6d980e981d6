"""The bounds of one recovery (hexrun.recovery.effort): each bound gives up when it is reached
and stays reached beyond it, a new recovery starts from nothing, a path counts as tilted when
either angle the legs do not explain is beyond Theta (in either sign), an untilted path ends
the run of tilted ones, and the terminal reason states the counts, the time since the
detection and both unexplained angles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexrun import RuntimeConfig, Stabiliser, load
from hexrun.artefact.cache import StableCache
from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.effort import RecoveryEffort
from hexrun.recovery.problem import build_recovery_problem

T_DETECT = 100.0  # [s] the detection of every recovery here


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


@pytest.fixture(scope="module")
def cmap(cache: StableCache) -> ConstraintMap:
    """The constraint map the stabiliser gives its recovery effort (no margin)."""
    stab = Stabiliser(cache)
    try:
        return stab.cmap.with_margin(0.0)
    finally:
        stab.close()


def _effort(cache: StableCache, cmap: ConstraintMap, **bounds: float) -> RecoveryEffort:
    e = RecoveryEffort(RuntimeConfig(**bounds), cmap, cache.check_step)  # type: ignore[arg-type]
    e.start(T_DETECT)
    return e


def _after_a_path(e: RecoveryEffort, cache: StableCache, roll_off: float,
                  pitch_off: float) -> tuple[float, float]:
    """A path left the body at the first cycle sample with an IMU tilt about the ground that
    the legs miss by (roll_off, pitch_off) [rad]; the effort's measure of that offset."""
    q = cache.cycle_q[0]
    level = build_recovery_problem(e.cmap, q, 0.0, 0.0, q, check_step=e.check_step)
    predicted = -level.orientation_offset  # (2,) the legs' prediction [rad]
    off = e.still_critical(q, float(predicted[0]) + roll_off, float(predicted[1]) + pitch_off)
    assert off == pytest.approx((roll_off, pitch_off), abs=1e-9)
    return off


# (roll, pitch) offsets as fractions of Theta's (roll_limit, pitch_limit)
BEYOND = [(1.3, 0.0), (-1.3, 0.0), (0.0, 1.3), (0.0, -1.3), (1.3, -1.3), (-0.2, 1.3)]
WITHIN = [(0.0, 0.0), (0.7, 0.7), (-0.7, -0.7), (0.7, -0.95), (-0.95, 0.7)]


def _scaled(cmap: ConstraintMap, frac: tuple[float, float]) -> tuple[float, float]:
    c = cmap.constraints
    return frac[0] * c.roll_limit, frac[1] * c.pitch_limit


def test_a_new_recovery_starts_from_nothing(cache: StableCache, cmap: ConstraintMap) -> None:
    """Every count at zero, no tilt: a first attempt, a first path, a first tilted path
    each stay below a bound of two, and the reason reports a level body."""
    e = _effort(cache, cmap, recovery_max_plans=2, recovery_max_paths=2,
                recovery_tilt_paths=2)
    assert (e.attempts, e.paths, e.failed, e.tilt_paths, e.offset) == (0, 0, 0, 0, (0.0, 0.0))
    assert e.exhausted(T_DETECT) == ""
    assert e.reason(T_DETECT + 0.5, "why") == (
        "terminal: why (0 planning attempts, 0 paths, 0.50 s since the detection); the IMU's "
        "tilt about the ground is roll +0.0 deg, pitch +0.0 deg beyond what the legs explain")
    e.attempt(np.zeros(2))
    assert e.exhausted(T_DETECT) == ""
    e = _effort(cache, cmap, recovery_tilt_paths=2)
    _after_a_path(e, cache, *_scaled(cmap, (1.3, 1.3)))
    assert e.exhausted(T_DETECT) == ""


def test_a_restart_forgets_the_last_recovery(cache: StableCache, cmap: ConstraintMap) -> None:
    e = _effort(cache, cmap, recovery_max_plans=2, recovery_tilt_paths=2)
    e.attempt(np.array([0.3, -0.4]))
    e.executed()
    _after_a_path(e, cache, *_scaled(cmap, (1.3, 0.0)))
    e.attempt(np.array([0.3, -0.4]))
    e.start(T_DETECT + 7.0)
    assert (e.attempts, e.paths, e.failed, e.tilt_paths, e.offset) == (0, 0, 0, 0, (0.0, 0.0))
    e.attempt(np.zeros(2))
    _after_a_path(e, cache, *_scaled(cmap, (1.3, 0.0)))
    assert e.exhausted(T_DETECT + 7.0) == ""


@pytest.mark.parametrize("bound", [1, 3, 300])
def test_attempts_in_a_row_without_a_path_give_up_at_the_bound(
        cache: StableCache, cmap: ConstraintMap, bound: int) -> None:
    e = _effort(cache, cmap, recovery_max_plans=bound)
    for _ in range(bound - 1):
        e.attempt(np.zeros(2))
        assert e.exhausted(T_DETECT) == ""
    e.attempt(np.zeros(2))
    assert e.exhausted(T_DETECT) == f"{bound} planning attempts in a row found no path"
    e.attempt(np.zeros(2))  # beyond the bound: still exhausted
    assert e.exhausted(T_DETECT) == f"{bound + 1} planning attempts in a row found no path"


def test_a_path_planned_or_executed_restarts_the_run_of_failed_attempts(
        cache: StableCache, cmap: ConstraintMap) -> None:
    e = _effort(cache, cmap, recovery_max_plans=2)
    for end_the_run in (e.planned, e.executed):
        e.attempt(np.zeros(2))
        end_the_run()
        e.attempt(np.zeros(2))
        assert e.exhausted(T_DETECT) == ""
        e.attempt(np.zeros(2))
        assert e.exhausted(T_DETECT) == "2 planning attempts in a row found no path"
        e.planned()
    assert e.attempts == 6


@pytest.mark.parametrize("bound", [1, 3])
def test_executed_paths_give_up_at_the_bound_and_beyond(
        cache: StableCache, cmap: ConstraintMap, bound: int) -> None:
    e = _effort(cache, cmap, recovery_max_paths=bound)
    for _ in range(bound - 1):
        e.executed()
        assert e.exhausted(T_DETECT) == ""
    for n in (bound, bound + 1, bound + 2):  # a caller that goes on is told to stop each time
        e.executed()
        assert e.exhausted(T_DETECT) == \
            f"{n} executed paths did not bring the state back into M_constr"


def test_the_time_bound_holds_from_its_instant_on(cache: StableCache,
                                                  cmap: ConstraintMap) -> None:
    e = _effort(cache, cmap, recovery_max_time=2.0)
    for t in (T_DETECT, T_DETECT + 1.0, T_DETECT + 1.999):
        assert e.exhausted(t) == ""
    for t in (T_DETECT + 2.0, T_DETECT + 2.001, T_DETECT + 2.5, T_DETECT + 1e4):
        assert e.exhausted(t) == "no recovery within 2 s of the detection"


@pytest.mark.parametrize("frac", BEYOND)
def test_a_tilt_beyond_theta_in_either_angle_counts_the_path(
        cache: StableCache, cmap: ConstraintMap, frac: tuple[float, float]) -> None:
    e = _effort(cache, cmap, recovery_tilt_paths=2)
    _after_a_path(e, cache, *_scaled(cmap, frac))
    assert (e.tilt_paths, e.exhausted(T_DETECT)) == (1, "")
    _after_a_path(e, cache, *_scaled(cmap, frac))
    assert e.tilt_paths == 2
    assert e.exhausted(T_DETECT) == \
        "2 executed paths left the body tilted beyond Theta by more than the legs explain"


@pytest.mark.parametrize("frac", WITHIN)
def test_a_tilt_within_theta_ends_the_run_of_tilted_paths(
        cache: StableCache, cmap: ConstraintMap, frac: tuple[float, float]) -> None:
    e = _effort(cache, cmap, recovery_tilt_paths=2)
    _after_a_path(e, cache, *_scaled(cmap, frac))  # untilted from the start
    assert (e.tilt_paths, e.exhausted(T_DETECT)) == (0, "")
    _after_a_path(e, cache, *_scaled(cmap, (1.3, 0.0)))
    _after_a_path(e, cache, *_scaled(cmap, frac))  # tilted, untilted, tilted: no run of two
    _after_a_path(e, cache, *_scaled(cmap, (0.0, -1.3)))
    assert (e.tilt_paths, e.exhausted(T_DETECT)) == (1, "")
    _after_a_path(e, cache, *_scaled(cmap, (0.0, -1.3)))
    assert e.exhausted(T_DETECT).startswith("2 executed paths left the body tilted")


@pytest.mark.parametrize("bound", [1, 3, 300])
def test_tilted_paths_in_a_row_give_up_at_the_bound_and_beyond(
        cache: StableCache, cmap: ConstraintMap, bound: int) -> None:
    e = _effort(cache, cmap, recovery_tilt_paths=bound)
    tilt = _scaled(cmap, (-1.3, 1.3))
    for _ in range(bound - 1):
        _after_a_path(e, cache, *tilt)
        assert e.exhausted(T_DETECT) == ""
    for n in (bound, bound + 1):
        _after_a_path(e, cache, *tilt)
        assert e.exhausted(T_DETECT) == (f"{n} executed paths left the body tilted beyond "
                                         "Theta by more than the legs explain")


def test_the_reason_states_the_counts_the_time_and_both_unexplained_angles(
        cache: StableCache, cmap: ConstraintMap) -> None:
    e = _effort(cache, cmap)
    e.attempt(np.array([0.1, -0.2]))
    e.executed()
    e.attempt(np.array([np.radians(-3.04), np.radians(12.0)]))
    assert e.reason(T_DETECT + 1.25, "bound") == (
        "terminal: bound (2 planning attempts, 1 paths, 1.25 s since the detection); the "
        "IMU's tilt about the ground is roll -3.0 deg, pitch +12.0 deg beyond what the legs "
        "explain")
    off = _after_a_path(e, cache, 0.1, -0.2)
    assert e.offset == off
    assert e.reason(T_DETECT + 3.0, "x").endswith(
        "3.00 s since the detection); the IMU's tilt about the ground is roll +5.7 deg, "
        "pitch -11.5 deg beyond what the legs explain")
