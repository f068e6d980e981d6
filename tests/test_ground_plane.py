"""GroundPlane's filter on its own, on seeded synthetic samples: the defaults the docs state
(docs/runtime.md, "Ground plane"), the first sample, the step towards each later sample along
the great circle (any tilt direction, not roll only), and samples that are not newer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexrun.detect.ground import GroundPlane
from hexrun.geometry import rotate_vector_to_body

DEG = math.pi / 180
LEVEL = np.array([[0.0, 0.0, 1.0]])  # the resting facet of a body level on its ground


def _angle(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """The angle between two unit vectors [rad], accurate for small angles too."""
    cross = np.cross(a, b)
    return math.atan2(float(np.linalg.norm(cross)), float(np.dot(a, b)))


# --------------------------------------------------------------------------- defaults
def test_a_fresh_estimate_is_level_and_unknown() -> None:
    g = GroundPlane()
    assert g.normal_in_h == (0.0, 0.0, 1.0)
    assert g.ground_roll_pitch() == (0.0, 0.0)
    assert g.about_ground(0.1, -0.2) == pytest.approx((0.1, -0.2), abs=1e-12)
    assert not g.known and g.updates == 0
    # the nearest facet to a level estimate is the level one, whichever comes first
    tilted = np.array([[-math.sin(40 * DEG), 0.0, math.cos(40 * DEG)], [0.0, 0.0, 1.0]])
    g.learn(0.0, 0.0, 0.0, tilted)
    assert g.ground_roll_pitch() == pytest.approx((0.0, 0.0), abs=1e-12)


def test_the_default_rate_limit_is_2_deg_per_s() -> None:
    g = GroundPlane()
    g.learn(0.0, 0.0, 0.0, LEVEL)
    for k in range(1, 11):  # 5 deg away: the low-pass step (0.05 deg) exceeds the limit
        g.learn(0.01 * k, 5 * DEG, 0.0, LEVEL)
    assert g.ground_roll_pitch() == pytest.approx((0.1 * 2 * DEG, 0.0), abs=1e-9)


@pytest.mark.parametrize(("tilt_deg", "learnt_deg"), [(14.5, 14.5), (20.0, 15.0)])
def test_the_default_tilt_limit_is_15_deg(tilt_deg: float, learnt_deg: float) -> None:
    g = GroundPlane()
    g.learn(0.0, tilt_deg * DEG, 0.0, LEVEL)
    assert g.ground_roll_pitch()[0] == pytest.approx(learnt_deg * DEG, abs=1e-12)


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 35.0, -120.0])
def test_a_steeper_ground_is_clamped_to_max_tilt_in_its_own_direction(
        direction_deg: float) -> None:
    """A first sample 25 deg from level, tilted towards any azimuth (0: along x, a pitch;
    90: along y, a roll) is taken as max_tilt (12 deg) in the same azimuth, a unit normal."""
    az = direction_deg * DEG
    facet = np.array([[math.sin(25 * DEG) * math.cos(az), math.sin(25 * DEG) * math.sin(az),
                       math.cos(25 * DEG)]])
    g = GroundPlane(max_tilt=12 * DEG)
    g.learn(0.0, 0.0, 0.0, facet)
    x, y, z = g.normal_in_h
    assert (x, y, z) == pytest.approx((math.sin(12 * DEG) * math.cos(az),
                                       math.sin(12 * DEG) * math.sin(az),
                                       math.cos(12 * DEG)), abs=1e-12)


# --------------------------------------------------------------------------- first sample
def test_the_first_sample_sets_the_estimate_and_later_ones_are_filtered() -> None:
    """Even a level first sample (no turn at all) makes the estimate known; the next
    sample, 10 deg away, is then absorbed at the rate limit, not at once."""
    g = GroundPlane(time_constant=1.0, rate_limit=2 * DEG)
    g.learn(0.0, 0.0, 0.0, LEVEL)
    assert g.known and g.updates == 1
    assert g.ground_roll_pitch() == (0.0, 0.0)
    g.learn(0.01, 10 * DEG, 0.0, LEVEL)
    assert g.updates == 2
    assert g.ground_roll_pitch() == pytest.approx((0.01 * 2 * DEG, 0.0), abs=1e-12)
    g.reset()  # forgotten: the next sample sets it again, whatever its time
    assert not g.known
    g.learn(0.005, 10 * DEG, 0.0, LEVEL)
    assert g.known and g.updates == 3
    assert g.ground_roll_pitch() == pytest.approx((10 * DEG, 0.0), abs=1e-12)


def test_reset_forgets_a_slope_back_to_level() -> None:
    """After reset() the estimate is level again until the next sample: B's tilt about L is
    the IMU's, and the next sample's facet is the one nearest level."""
    g = GroundPlane()
    g.learn(0.0, 10 * DEG, -5 * DEG, LEVEL)
    assert g.ground_roll_pitch() == pytest.approx((10 * DEG, -5 * DEG), abs=1e-12)
    g.reset()
    assert g.normal_in_h == (0.0, 0.0, 1.0) and not g.known
    assert g.ground_roll_pitch() == (0.0, 0.0)
    assert g.about_ground(0.1, -0.2) == pytest.approx((0.1, -0.2), abs=1e-12)
    tilted = np.array([[-math.sin(40 * DEG), 0.0, math.cos(40 * DEG)], [0.0, 0.0, 1.0]])
    g.learn(1.0, 0.0, 0.0, tilted)
    assert g.ground_roll_pitch() == pytest.approx((0.0, 0.0), abs=1e-12)


# --------------------------------------------------------------------------- the filter step
@pytest.mark.parametrize("seed", range(4))
def test_each_step_turns_along_the_great_circle_by_the_filtered_angle(seed: int) -> None:
    """From a random ground (up to 10 deg in any direction), one sample up to 12 deg from
    level, dt from 10 ms to 2 s: the estimate turns towards the sample, in the plane of
    both, by min(angle (1 - exp(-dt / tau)), rate_limit dt)."""
    rng = np.random.default_rng(seed)
    tau, rate = 0.7, 3 * DEG
    for dt in (0.01, 0.1, 0.5, 2.0):
        g = GroundPlane(time_constant=tau, rate_limit=rate, max_tilt=15 * DEG)
        r0, p0 = rng.uniform(-7, 7, 2) * DEG
        g.learn(1.0, r0, p0, LEVEL)
        before = g.normal_in_h
        assert g.ground_roll_pitch() == pytest.approx((r0, p0), abs=1e-12)
        r1, p1 = rng.uniform(-8.5, 8.5, 2) * DEG
        g.learn(1.0 + dt, r1, p1, LEVEL)
        after = g.normal_in_h
        sample = (math.sin(p1) * math.cos(r1), -math.sin(r1), math.cos(p1) * math.cos(r1))
        angle = _angle(before, sample)
        step = min(angle * (1.0 - math.exp(-dt / tau)), rate * dt)
        assert _angle(before, after) == pytest.approx(step, abs=1e-12), dt
        assert _angle(after, sample) == pytest.approx(angle - step, abs=1e-12), dt
        assert float(np.linalg.norm(after)) == pytest.approx(1.0, abs=1e-12)
        assert g.updates == 2


def test_a_pitch_slope_is_followed_like_a_roll_slope() -> None:
    g = GroundPlane(time_constant=1.0, rate_limit=2 * DEG)
    g.learn(0.0, 0.0, 10 * DEG, LEVEL)
    assert g.ground_roll_pitch() == pytest.approx((0.0, 10 * DEG), abs=1e-12)
    for k in range(1, 31):
        g.learn(0.01 * k, 0.0, 14 * DEG, LEVEL)
    assert g.ground_roll_pitch() == pytest.approx((0.0, 10 * DEG + 0.3 * 2 * DEG), abs=1e-9)
    assert g.updates == 31


@pytest.mark.parametrize(("roll_deg", "pitch_deg"), [(100.0, 0.0), (0.0, -130.0),
                                                    (95.0, 60.0)])
def test_a_sample_more_than_90_deg_away_is_turned_to_along_the_great_circle(
        roll_deg: float, pitch_deg: float) -> None:
    """An IMU sample far past level (the body rolled over, say) from a level estimate: the
    estimate turns towards it in the plane of both, by the rate limit (10 ms) or by the
    low-pass share of the whole angle (2 s); no tilt limit here."""
    r, p = roll_deg * DEG, pitch_deg * DEG
    sample = (math.sin(p) * math.cos(r), -math.sin(r), math.cos(p) * math.cos(r))
    angle = _angle((0.0, 0.0, 1.0), sample)
    assert angle > 90 * DEG
    for dt, low_pass in ((0.01, False), (2.0, True)):
        g = GroundPlane(time_constant=1.0, rate_limit=60 * DEG, max_tilt=math.pi)
        g.learn(1.0, 0.0, 0.0, LEVEL)
        g.learn(1.0 + dt, r, p, LEVEL)
        step = min(angle * (1.0 - math.exp(-dt)), 60 * DEG * dt)
        assert (step < 60 * DEG * dt) is low_pass
        assert _angle((0.0, 0.0, 1.0), g.normal_in_h) == pytest.approx(step, abs=1e-12), dt
        assert _angle(g.normal_in_h, sample) == pytest.approx(angle - step, abs=1e-12), dt


# --------------------------------------------------------------------------- sample times
def test_samples_not_newer_than_the_last_are_ignored() -> None:
    """A sample at the last sample's time, or earlier (a reordered stream), changes
    nothing: neither the estimate nor the time the next step is measured from."""
    g = GroundPlane(time_constant=1.0, rate_limit=2 * DEG)
    g.learn(1.0, 5 * DEG, 0.0, LEVEL)
    g.learn(1.1, 8 * DEG, 0.0, LEVEL)
    learnt, updates = g.normal_in_h, g.updates
    assert g.ground_roll_pitch()[0] == pytest.approx(5 * DEG + 0.2 * DEG, abs=1e-12)
    for t in (1.1, 1.05, 0.5, -3.0):
        g.learn(t, 0.0, 0.0, LEVEL)
        assert g.normal_in_h == learnt and g.updates == updates, t
    g.learn(1.11, 8 * DEG, 0.0, LEVEL)  # 10 ms after the last newer sample
    assert g.ground_roll_pitch()[0] == pytest.approx(5 * DEG + 0.22 * DEG, abs=1e-12)
    assert g.updates == updates + 1


# --------------------------------------------------------------------------- long streams
@pytest.mark.parametrize("axis", ["roll", "pitch"])
@pytest.mark.parametrize("slope_deg", [10.0, 60.0])
def test_a_long_noisy_stream_learns_the_slope_with_a_unit_estimate(axis: str,
                                                                   slope_deg: float) -> None:
    """20 s at 100 Hz of 0.5 deg IMU noise on a slope (the class takes any max_tilt, here
    80 deg): the estimate stays a unit vector and ends on the slope."""
    rng = np.random.default_rng(7)
    g = GroundPlane(time_constant=1.0, rate_limit=2 * DEG, max_tilt=80 * DEG)
    roll, pitch = (slope_deg * DEG, 0.0) if axis == "roll" else (0.0, slope_deg * DEG)
    g.learn(0.0, roll, pitch, LEVEL)
    for k in range(1, 2001):
        noise = rng.normal(0.0, 0.5 * DEG, 2)
        g.learn(0.01 * k, roll + noise[0], pitch + noise[1], LEVEL)
        assert math.fsum(c * c for c in g.normal_in_h) == pytest.approx(1.0, abs=1e-12), k
    learnt = g.ground_roll_pitch()[0 if axis == "roll" else 1]
    assert learnt == pytest.approx(slope_deg * DEG, abs=0.2 * DEG)


# --------------------------------------------------------------------------- rounding
# slopes [rad] whose repeated sample has a dot product with the estimate that rounds to just
# above 1 (measured; ~18 % of random slopes) and that miss the division by zero below
ROUNDED_ABOVE_1 = [(0.1094, 0.1441), (0.0152, 0.1519), (0.1103, -0.1736), (0.1736, 0.1678),
                   (-0.1274, 0.0773), (0.1314, -0.1541)]


@pytest.mark.parametrize(("roll", "pitch"), ROUNDED_ABOVE_1)
def test_a_steady_slope_leaves_the_estimate_where_it_is(roll: float, pitch: float) -> None:
    """The same sample again (a robot standing still on a slope): a dot product of the two
    unit vectors just above 1 must read as no turn at all."""
    g = GroundPlane()
    g.learn(0.0, roll, pitch, LEVEL)
    learnt = g.normal_in_h
    g.learn(0.01, roll, pitch, LEVEL)
    assert g.normal_in_h == pytest.approx(learnt, abs=1e-12)


def test_a_repeated_sample_on_a_slope_leaves_the_estimate_as_it_is() -> None:
    """The same tilt twice on a slope: the dot product may round just below 1 (an angle of
    ~1.5e-8 rad) with nothing left across the estimate; learn() once divided by that zero
    (~7 % of random slopes). Now the estimate stays, and so on every slope of a sweep."""
    g = GroundPlane()
    g.learn(0.0, -0.01176240312400003, -0.1301307311322465, LEVEL)
    first = g.normal_in_h
    g.learn(0.01, -0.01176240312400003, -0.1301307311322465, LEVEL)
    assert g.normal_in_h == pytest.approx(first, abs=1e-12)
    rng = np.random.default_rng(8)
    for roll, pitch in rng.uniform(-0.2, 0.2, (2000, 2)):
        g = GroundPlane()
        g.learn(0.0, float(roll), float(pitch), LEVEL)
        g.learn(0.01, float(roll), float(pitch), LEVEL)
        assert all(math.isfinite(v) for v in g.normal_in_h)


def test_a_sample_opposite_the_estimate_is_turned_to_at_the_rate_limit() -> None:
    """A facet normal pointing almost exactly away from the estimate (1e-9 rad off; the
    dot product may round just below -1): the estimate turns by the rate limit towards it."""
    rng = np.random.default_rng(12)
    for _ in range(50):
        g = GroundPlane(rate_limit=2 * DEG, max_tilt=math.pi)
        first = np.array([*rng.uniform(-0.1, 0.1, 2), 1.0])
        g.learn(0.0, 0.0, 0.0, (first / np.linalg.norm(first))[None])
        before = g.normal_in_h
        roll, pitch = rng.uniform(-10, 10, 2) * DEG
        up = np.array(rotate_vector_to_body(roll, pitch, before))  # the estimate seen from B
        side = np.cross(up, (1.0, 0.0, 0.0))
        facet = -up + 1e-9 * side / np.linalg.norm(side)
        g.learn(0.01, roll, pitch, (facet / np.linalg.norm(facet))[None])
        assert _angle(before, g.normal_in_h) == pytest.approx(0.02 * DEG, abs=1e-12)
        assert float(np.linalg.norm(g.normal_in_h)) == pytest.approx(1.0, abs=1e-12)


def test_the_parameters_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        GroundPlane(False)  # type: ignore[misc]
