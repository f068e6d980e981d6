"""The contact schedule the tracker reads from the gait cycle (hexrun.detect.schedule), checked
against plain loops over the cycle: who supports, for how long, who lands, who lifts off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexrun import load
from hexrun.artefact.cache import StableCache
from hexrun.detect.schedule import SETTLE, ContactSchedule


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


@pytest.fixture(scope="module")
def schedule(cache: StableCache) -> ContactSchedule:
    return ContactSchedule(cache.model, cache.cycle_q, cache.cmap.support.contact_tol)


def test_a_supporting_foot_is_in_contact_settle_samples_either_side(
        schedule: ContactSchedule) -> None:
    c = schedule.in_contact
    n = len(c)
    assert schedule.supporting.any()
    for i, leg in zip(*np.nonzero(schedule.supporting), strict=True):
        assert all(c[(i + k) % n, leg] for k in range(-SETTLE, SETTLE + 1)), (i, leg)
    # and a foot in contact that long is supporting unless it is a surplus one
    settled = np.ones_like(c)
    for k in range(-SETTLE, SETTLE + 1):
        settled &= np.roll(c, k, axis=0)
    assert np.all(schedule.supporting <= settled)
    dropped = settled & ~schedule.supporting
    assert np.all(settled.sum(axis=1)[dropped.any(axis=1)] > schedule.fewest)


def test_samples_until_lift_off_match_a_walk_along_the_cycle(schedule: ContactSchedule) -> None:
    c = schedule.in_contact
    n, legs = c.shape
    for leg in range(legs):
        for i in range(n):
            if not c[i, leg] or c[:, leg].all():
                assert schedule.until_lift[i, leg] == n  # in swing, or never lifts
                continue
            steps = next(s for s in range(1, n + 1) if not c[(i + s) % n, leg])
            assert schedule.until_lift[i, leg] == steps, (i, leg)


def test_the_first_named_leg_decides_the_lift_off(schedule: ContactSchedule) -> None:
    c = schedule.in_contact
    firsts = {}
    for leg in range(c.shape[1]):
        starts = np.flatnonzero(np.roll(c[:, leg], 1) & ~c[:, leg])
        firsts[leg] = int(starts[0])
        assert schedule.lift_off_index([leg]) == firsts[leg]
    a, b = next((a, b) for a in firsts for b in firsts if firsts[a] != firsts[b])
    assert schedule.lift_off_index([a, b]) == firsts[a]
    assert schedule.lift_off_index([b, a]) == firsts[b]
    assert schedule.lift_off_index([]) is None


def test_a_landing_foot_on_the_plane_of_four_supporting_feet_is_down(
        schedule: ContactSchedule) -> None:
    """The support plane is fitted through however many feet support (three or more)."""
    legs = schedule.in_contact.shape[1]
    rng = np.random.default_rng(6)
    xy = rng.uniform(-0.2, 0.2, (legs, 2))
    tips = np.column_stack([xy, np.full(legs, -0.12)])
    for n_down in range(3, legs):
        down = np.zeros(legs, dtype=bool)
        down[:n_down] = True
        landing = ~down
        near = tips.copy()
        near[~down, 2] += 0.5 * schedule.land_tol  # just above the plane: landed
        far = tips.copy()
        far[~down, 2] += 2.0 * schedule.land_tol  # still in the air
        assert np.array_equal(schedule.landed(near, down, landing), landing), n_down
        assert not schedule.landed(far, down, landing).any(), n_down
    two = np.zeros(legs, dtype=bool)
    two[:2] = True
    assert not schedule.landed(tips, two, ~two).any()  # no plane through two feet


def test_a_foot_is_landing_in_the_second_half_of_each_swing(schedule: ContactSchedule) -> None:
    c = schedule.in_contact
    n, legs = c.shape
    want = np.zeros_like(c)
    for leg in range(legs):
        for s0 in range(n):
            if c[s0 - 1, leg] and not c[s0, leg]:  # a lift-off
                length = next(k for k in range(1, n + 1) if c[(s0 + k) % n, leg])
                for k in range(length // 2, length):
                    want[(s0 + k) % n, leg] = True
    assert want.any() and np.array_equal(schedule.landing, want)
