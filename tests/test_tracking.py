"""The cycle tracker (early slip detection) and the candidate preference, on the runtime
artefact's own cycle, checked against references computed here from the model."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.cycle import cycle_sample_dt
from hexrun.detect.tracker import CycleTracker
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot
from hexrun.recovery.preference import central_order, centrality, target_tips

DT = 1 / 35  # joint sample period [s]


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def tracker(cache: StableCache, **kw: object) -> CycleTracker:
    args = {"travel_limit": 0.02, "speed_limit": 0.25, "rate_samples": 3, "arm_samples": 5,
            "contact_tol": 0.001,
            "sample_dt": cycle_sample_dt(cache.cycle_time, cache.cycle_period)} | kw
    return CycleTracker(cache.model, cache.cycle_q, **args)  # type: ignore[arg-type]


def at(cache: StableCache, t: float) -> int:
    """The cycle sample the gait is on at ``t`` [s], walking at the cycle's pace."""
    n = len(cache.cycle_q)
    return round(t / cycle_sample_dt(cache.cycle_time, cache.cycle_period)) % n


def moved(cache: StableCache, i: int, shift: np.ndarray, legs: list[int] | None = None,
          yaw: float = 0.0) -> np.ndarray:
    """Cycle sample i with the tips of ``legs`` (default: all) moved by ``shift`` (3,) [m]
    and turned by ``yaw`` [rad] about B's z, in B (IK from the sample): all tips moved
    alike is the body moving over feet that stay put."""
    q = cache.cycle_q[i]
    tips = cache.model.tips_in_body(q)
    c, s = np.cos(yaw), np.sin(yaw)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    sel = list(range(len(tips))) if legs is None else legs
    tips[sel] = tips[sel] @ turn.T + shift
    return cache.model.solve_ik(tips, q)


def supporting_leg(tr: CycleTracker, i: int) -> int:
    """A leg the tracker counts as supporting at sample i, with two others."""
    sup = np.flatnonzero(tr.schedule.supporting[i])
    assert len(sup) >= 3
    return int(sup[0])


def walk(tr: CycleTracker, cache: StableCache, seconds: float, t0: float = 0.0) -> list:
    """Feed the nominal cycle at its pace from t0: the verdicts."""
    return [tr.update(t0 + k * DT, cache.cycle_q[at(cache, t0 + k * DT)])
            for k in range(int(seconds / DT))]


def test_the_nominal_cycle_arms_the_tracker_and_never_slips(cache: StableCache) -> None:
    tr = tracker(cache)
    verdicts = walk(tr, cache, 3.0)
    armed = [v.armed for v in verdicts]
    first = armed.index(True)
    assert 5 <= first <= 12 and all(armed[first:])  # the phase is found, then kept
    assert not any(v.slipping for v in verdicts)
    # the cycle's own feet drift a few mm against each other while all six are down (the
    # swing profile's ends): under half the limit
    assert max(float(v.travel.max()) for v in verdicts) < 0.01
    n = len(cache.cycle_q)
    lag = [abs((v.phase_index - at(cache, k * DT) + n // 2) % n - n // 2)
           for k, v in enumerate(verdicts)]
    assert max(lag[first:]) <= 1  # the estimate is on the sample the gait is on


def test_the_body_moving_over_its_feet_is_no_slip(cache: StableCache) -> None:
    """Sag, a slope or a push move the body against all feet alike: no distance changes
    beyond the nominal cycle's own (a twin tracker fed the unmoved samples)."""
    tr, twin = tracker(cache), tracker(cache)
    walk(tr, cache, 1.9)
    walk(twin, cache, 1.9)
    for k in range(1, 9):  # 5 mm and 0.6 deg more each sample, far over both limits' rates
        t = 1.9 + k * DT
        v = tr.update(t, moved(cache, at(cache, t), np.array([0.005, -0.003, 0.004]) * k,
                               yaw=0.01 * k))
        ref = twin.update(t, cache.cycle_q[at(cache, t)])
        # the moved joints nudge the phase estimate (2 samples per sample at most)
        assert not v.slipping and abs(v.phase_index - ref.phase_index) <= 2 * k
        assert v.travel == pytest.approx(ref.travel, abs=1e-6)


def test_a_sliding_supporting_foot_is_reported_and_blamed(cache: StableCache) -> None:
    tr = tracker(cache)
    walk(tr, cache, 2.0)
    t = 2.0
    leg = supporting_leg(tr, at(cache, t + 6 * DT))
    speed = 0.4  # [m/s] outward along y, like a foot on a slippery plate
    side = np.sign(cache.model.tips_in_body(cache.cycle_q[0])[leg, 1])
    reported = None
    for j in range(1, 6):
        d = np.array([0.0, side, 0.0]) * speed * j * DT
        v = tr.update(t + j * DT, moved(cache, at(cache, t + j * DT), d, [leg]))
        if v.slipping:
            reported = (j, v)
            break
    assert reported is not None
    j, v = reported
    assert v.legs[0] == leg  # the foot whose motion explains the changed distances
    slid = speed * j * DT
    # a distance changes by the slide's component along it: at most the slide, and with
    # two partners in different directions at least a good part of it
    assert j <= 3 and 0.3 * slid < v.travel[leg] <= slid + 1e-9
    assert v.speed[leg] <= speed * 1.01


def test_resets_leave_the_contact_schedule_as_the_cycle_made_it(cache: StableCache) -> None:
    """A reset (every joint sample of a recovery, every resume) forgets the pairs, never the
    cycle's contact schedule: a tracker walked and reset at every sample of a cycle still
    judges the supporting feet at each of them, and catches a slide as a fresh one does."""
    tr = tracker(cache)
    schedule = tr.schedule.supporting.copy()
    n = len(cache.cycle_q)
    dt = cycle_sample_dt(cache.cycle_time, cache.cycle_period)
    for k in range(2 * n):
        tr.update(k * dt, cache.cycle_q[k % n])
        tr.reset(k % n, k * dt)
    assert np.array_equal(tr.schedule.supporting, schedule)
    assert not tr.schedule.supporting.flags.writeable


def test_an_unarmed_tracker_reports_nothing_and_reset_disarms(cache: StableCache) -> None:
    tr = tracker(cache)
    far = moved(cache, 0, np.array([0.0, 0.06, 0.0]), [0])
    assert not any(tr.update(k * DT, far).slipping for k in range(10))  # a robot standing
    assert not tr.armed  # ... is not walking at the cycle's pace
    walk(tr, cache, 1.0, t0=1.0)
    assert tr.armed
    tr.reset()
    assert not tr.armed and not tr.update(3.0, far).slipping


def test_a_resume_seeds_the_phase_and_nothing_is_judged_during_the_blend(
        cache: StableCache) -> None:
    tr = tracker(cache)
    walk(tr, cache, 2.0)
    start, t_blend = 100, 2.4  # the gait goes on from sample 100 once the blend ends
    tr.reset(start, t_blend)
    q_off = moved(cache, start, np.array([0.03, 0.0, 0.0]), [1])  # dragged by the blend
    for k in range(10):
        v = tr.update(2.05 + k * 0.03, q_off if k % 2 else cache.cycle_q[start])
        assert v.phase_index == start and not v.travel.any() and not v.slipping
    for k in range(1, 20):  # then walks on from there at the cycle's pace
        t = t_blend + k * DT
        v = tr.update(t, cache.cycle_q[(start + at(cache, t - t_blend)) % len(cache.cycle_q)])
    assert v.armed and not v.slipping
    assert abs(v.phase_index - (start + at(cache, 19 * DT))) <= 1


def test_the_phase_runs_on_where_the_joints_stand_still(cache: StableCache) -> None:
    """Near a touchdown the nearest sample can stall while the gait runs on: the estimate
    keeps the cycle's pace, nudged by at most a few samples."""
    tr = tracker(cache)
    walk(tr, cache, 2.0)
    i0 = at(cache, 2.0)
    for k in range(1, 6):
        v = tr.update(2.0 + k * DT, cache.cycle_q[i0])  # the joints stall for 5 samples
    n = len(cache.cycle_q)
    behind = (at(cache, 2.0 + 5 * DT) - v.phase_index) % n
    assert 0 < behind <= 5 * 2 + 1  # at most 2 samples per joint sample of pull
    assert tr.armed


def test_rate_is_the_least_squares_slope_of_the_distance_changes(cache: StableCache) -> None:
    tr = tracker(cache, rate_samples=4, speed_limit=10.0, travel_limit=1.0)
    walk(tr, cache, 2.0)
    t0 = 2.0
    leg = supporting_leg(tr, at(cache, t0 + 0.09))
    times = t0 + np.array([0.0, 0.03, 0.05, 0.09])  # uneven sampling
    d = np.array([0.003, -0.004, 0.0])  # per 30 ms [m]
    dists = []
    for t in times:
        q = moved(cache, at(cache, t), d * (t - t0) / 0.03, [leg])
        v = tr.update(float(t), q)
        tips = cache.model.tips_in_body(q)
        dists.append(np.linalg.norm(tips - tips[leg], axis=1))
    sup = tr.schedule.supporting[v.phase_index]
    D = np.array(dists)[:, sup]  # (4, supporting legs): reference slope by numpy
    slope = np.abs(np.polyfit(times, D, 1)[0]).max()
    assert v.speed[leg] == pytest.approx(slope, rel=1e-6)
    assert v.speed[leg] > 0.1


def test_a_foot_landing_early_on_the_support_plane_is_down(cache: StableCache) -> None:
    """A sagging robot's feet land before the cycle's touchdown: a landing foot at the
    plane of the supporting ones is judged from then on."""
    tr = tracker(cache)
    walk(tr, cache, 2.0)
    n = len(cache.cycle_q)
    leg = next(i for i in range(cache.model.n_legs)
               if tr.schedule.landing[at(cache, 2.0 + DT), i]
               or tr.schedule.landing[at(cache, 2.3), i])
    landing = np.flatnonzero(tr.schedule.landing[:, leg])
    i = int(landing[-1])  # the last sample of its swing, just before the cycle's touchdown
    tips = cache.model.tips_in_body(cache.cycle_q[i])
    sup = tr.schedule.supporting[i]
    tips[leg, 2] = tips[sup, 2].mean()  # down already
    q = cache.model.solve_ik(tips, cache.cycle_q[i])
    down = tr.schedule.landed(cache.model.tips_single(q), sup, tr.schedule.landing[i])
    assert down[leg] and not down[sup].any()
    lifted = tips.copy()
    lifted[leg, 2] += 3 * tr.land_tol
    q_up = cache.model.solve_ik(lifted, cache.cycle_q[i])
    assert not tr.schedule.landed(cache.model.tips_single(q_up), sup, tr.schedule.landing[i])[leg]
    assert n and tr.land_tol > 0


def test_the_feet_handing_over_their_load_are_not_judged(cache: StableCache) -> None:
    """In double support the feet that lift off soonest are not judged (an unloading foot
    may slide a little on a slope); the landing ones are, and a slide of one is flagged."""
    tr = tracker(cache)
    contact = tr.in_contact
    fewest = int(tr.schedule.supporting.sum(axis=1).min())
    assert (tr.schedule.supporting.sum(axis=1) == fewest).all()  # never more than the fewest
    double = np.flatnonzero(contact.sum(axis=1) > fewest)
    assert len(double)  # the tripod gait has double support
    i = int(double[len(double) // 2])
    judged = tr.schedule.supporting[i]
    leaving = contact[i] & ~judged
    assert leaving.any() and judged.any()
    # the unjudged feet are the ones that lift off first
    assert tr.schedule.until_lift[i, leaving].max() <= tr.schedule.until_lift[i, judged].min()
    # an early landing adds a foot: the soonest to lift gives way for it
    down = tr.schedule.without_surplus(i, judged | leaving)
    assert (down == judged).all()


def test_lift_off_follows_the_cycles_contact_pattern(cache: StableCache) -> None:
    tr = tracker(cache)
    z = cache.model.tips_in_body(cache.cycle_q)[..., 2]  # (n, L), reference from FK
    for leg in range(cache.model.n_legs):
        i = tr.lift_off_index((leg,))
        assert i is not None
        assert z[i - 1, leg] <= z[i - 1].min() + 0.001  # on the ground, then lifted
        assert z[i, leg] > z[i].min() + 0.001
    tripods = {tr.lift_off_index((leg,)) for leg in range(cache.model.n_legs)}
    assert len(tripods) == 2  # an alternating tripod: two lift-off instants per cycle
    assert tr.lift_off_index(()) is None


def test_bad_tracker_parameters_are_refused(cache: StableCache) -> None:
    with pytest.raises(ConfigError):
        tracker(cache, rate_samples=1)
    with pytest.raises(ConfigError):
        tracker(cache, travel_limit=0.0)


def test_centrality_ranks_the_nominal_stance_first(robot: Robot) -> None:
    cons = robot.cmap.constraints
    q0 = robot.q_nominal
    assert centrality(robot.model, cons, q0)[0] == pytest.approx(0.0, abs=1e-12)
    tips = robot.model.tips_in_body(q0)
    moved = []
    for dz in (0.02, 0.01, 0.03):  # one foot raised by dz: cost (dz / (d_z / 2))^2
        t = tips.copy()
        t[1, 2] += dz
        moved.append(robot.model.solve_ik(t, q0))
    Q = np.array(moved)
    want = [(dz / cons.inner_half[2]) ** 2 for dz in (0.02, 0.01, 0.03)]
    assert centrality(robot.model, cons, Q) == pytest.approx(want, rel=1e-6)
    assert central_order(robot.model, cons, Q).tolist() == [1, 0, 2]
    # aiming leg 1 at 30 mm up ranks the 30 mm configuration first
    aim = target_tips(cons, (1,), 0.03)
    assert np.allclose(aim[1], cons.centres_in_local[1] + (0, 0, 0.03))
    assert np.array_equal(np.delete(aim, 1, axis=0), np.delete(cons.centres_in_local, 1, 0))
    assert central_order(robot.model, cons, Q, aim).tolist() == [2, 0, 1]
