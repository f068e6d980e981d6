"""M_constr and M_stable membership, violations and the constraint map f_C^T."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_helpers import rot_x, rot_y

from hexrun.config import MODES, HexstabConfig
from hexrun.errors import ConfigError
from hexrun.model.constraints import ConstraintMap, Constraints, TaskState
from hexrun.model.robot import Robot, build_robot

DEG = np.pi / 180


@pytest.fixture(scope="session")
def robots(default_config: HexstabConfig) -> dict[str, Robot]:
    """The default robot built once per constraint mode."""
    return {mode: build_robot(default_config, mode=mode) for mode in MODES}


def test_build_robot_mode(robots: dict[str, Robot], robot: Robot) -> None:
    assert robot.cmap.constraints.mode == "both"  # the configured mode
    for mode, r in robots.items():
        c = r.cmap.constraints
        assert c.mode == mode
        np.testing.assert_array_equal(c.centres_in_local, robot.cmap.constraints.centres_in_local)
        with_mode = robot.cmap.constraints.with_mode(mode)
        np.testing.assert_array_equal(with_mode.outer_half, c.outer_half)
        assert with_mode.mode == mode


def test_cuboids_have_the_papers_sizes_and_centres(robot: Robot) -> None:
    c = robot.cmap.constraints
    np.testing.assert_allclose(c.outer_half, [0.060, 0.040, 0.080], atol=1e-15)
    np.testing.assert_allclose(c.inner_half, [0.050, 0.030, 0.070], atol=1e-15)
    assert (c.roll_limit, c.pitch_limit) == pytest.approx((5 * DEG, 6 * DEG), abs=1e-15)
    # centred on the nominal tips in L; the nominal stance is level, so L and B coincide
    np.testing.assert_allclose(c.centres_in_local, robot.tips_nominal_in_body, atol=1e-9)
    assert not c.centres_in_local.flags.writeable


@pytest.mark.parametrize("mode", MODES)
def test_nominal_is_stable(robots: dict[str, Robot], mode: str) -> None:
    r = robots[mode]
    assert r.cmap.in_stable(r.q_nominal).tolist() == [True]
    assert r.cmap.in_constr(r.q_nominal).tolist() == [True]
    state = r.cmap.predict(r.q_nominal)
    assert state.roll[0] == pytest.approx(0.0, abs=1e-12)
    assert state.pitch[0] == pytest.approx(0.0, abs=1e-12)
    v = r.cmap.constraints.violation(state, inner=True)
    np.testing.assert_allclose(v.tips, 0.0, atol=1e-9)
    np.testing.assert_array_equal(v.angles, 0.0)
    assert not v.unsupported.any()


# --------------------------------------------------------------------------- one tip displaced
# displacement in L (= B here) along one axis: between the inner and outer half edge, or beyond
# the outer one. z only upwards: that lifts the leg and leaves the others' plane level.
BETWEEN = {"x+": (0, 0.055), "x-": (0, -0.055), "y+": (1, 0.035), "y-": (1, -0.035),
           "z+": (2, 0.075)}
BEYOND = {"x+": (0, 0.065), "y-": (1, -0.045), "z+": (2, 0.085)}


def displaced(robot: Robot, leg: int, axis: int, amount: float) -> np.ndarray:
    target = np.array(robot.tips_nominal_in_body)
    target[leg, axis] += amount
    return robot.model.solve_ik(target, robot.q_nominal)


@pytest.mark.parametrize("leg", range(6))
@pytest.mark.parametrize(("axis", "amount"), BETWEEN.values(), ids=BETWEEN)
def test_tip_between_inner_and_outer_cuboid(
    robots: dict[str, Robot], leg: int, axis: int, amount: float
) -> None:
    q = displaced(robots["both"], leg, axis, amount)
    expected_stable = {"tips": False, "orientation": True, "both": False}
    for mode, r in robots.items():
        state = r.cmap.predict(q)
        offset = state.tips_in_local[0] - r.cmap.constraints.centres_in_local
        expected = np.zeros((6, 3))
        expected[leg, axis] = amount
        np.testing.assert_allclose(offset, expected, atol=1e-9)
        assert r.cmap.in_stable(q).tolist() == [expected_stable[mode]], mode
        assert r.cmap.in_constr(q).tolist() == [True], mode
        # the measured (level) orientation gives the same answer
        level = r.cmap.measured(q, np.zeros(1), np.zeros(1))
        assert r.cmap.constraints.contains(level, inner=True).tolist() == [expected_stable[mode]]
        assert r.cmap.constraints.contains(level, inner=False).tolist() == [True]


@pytest.mark.parametrize("leg", [0, 3, 5])
@pytest.mark.parametrize(("axis", "amount"), BEYOND.values(), ids=BEYOND)
def test_tip_beyond_outer_cuboid(
    robots: dict[str, Robot], leg: int, axis: int, amount: float
) -> None:
    q = displaced(robots["both"], leg, axis, amount)
    expected = {"tips": False, "orientation": True, "both": False}
    for mode, r in robots.items():
        assert r.cmap.in_stable(q).tolist() == [expected[mode]], mode
        assert r.cmap.in_constr(q).tolist() == [expected[mode]], mode
        v = r.cmap.constraints.violation(r.cmap.predict(q), inner=False)
        assert v.tips[0, leg] == pytest.approx(abs(amount) - r.cmap.constraints.outer_half[axis],
                                               abs=1e-9)
        assert np.delete(v.tips[0], leg).max() == pytest.approx(0.0, abs=1e-12)


# --------------------------------------------------------------------------- measured orientation
def test_measured_rotates_tips_into_local(robot: Robot) -> None:
    roll, pitch = 3 * DEG, -4 * DEG
    state = robot.cmap.measured(robot.q_nominal, np.array([roll]), np.array([pitch]))
    expected = robot.tips_nominal_in_body @ (rot_y(pitch) @ rot_x(roll)).T
    np.testing.assert_allclose(state.tips_in_local[0], expected, atol=1e-9)
    assert state.support is None
    assert state.roll.tolist() == [roll] and state.pitch.tolist() == [pitch]


def test_measured_roll_outside_theta(robots: dict[str, Robot]) -> None:
    """5.5 deg of roll on the nominal joints: outside Theta (5 deg) but every tip still in its
    outer cuboid (the worst, lm/rm, moves about 32 mm sideways)."""
    expected = {"tips": True, "orientation": False, "both": False}
    for sign in (1.0, -1.0):
        for mode, r in robots.items():
            state = r.cmap.measured(r.q_nominal, np.array([sign * 5.5 * DEG]), np.zeros(1))
            assert r.cmap.constraints.contains(state, inner=False).tolist() == [expected[mode]]
            v = r.cmap.constraints.violation(state, inner=False)
            np.testing.assert_allclose(v.angles[0], [0.5 * DEG, 0.0], atol=1e-15)
            np.testing.assert_array_equal(v.tips, 0.0)


@pytest.mark.parametrize(("roll_deg", "pitch_deg", "theta_ok"), [
    (5.5, 0.0, False), (-5.5, 0.0, False), (4.5, 0.0, True), (0.0, 6.5, False),
    (0.0, -6.5, False), (0.0, 5.5, True), (4.9, -5.9, True), (4.0, 6.2, False),
])
def test_body_tilted_with_tips_in_place(
    robots: dict[str, Robot], roll_deg: float, pitch_deg: float, theta_ok: bool
) -> None:
    """The body rolls/pitches while the legs keep the tips at their nominal place in L:
    only the orientation constraint can tell."""
    base = robots["both"]
    R = rot_y(pitch_deg * DEG) @ rot_x(roll_deg * DEG)
    q = base.model.solve_ik(base.cmap.constraints.centres_in_local @ R, base.q_nominal)
    expected = {"tips": True, "orientation": theta_ok, "both": theta_ok}
    for mode, r in robots.items():
        state = r.cmap.measured(q, np.array([roll_deg * DEG]), np.array([pitch_deg * DEG]))
        np.testing.assert_allclose(state.tips_in_local[0], r.cmap.constraints.centres_in_local,
                                   atol=1e-9)
        for inner in (True, False):
            assert r.cmap.constraints.contains(state, inner=inner).tolist() == [expected[mode]]
        # the model predicts the same tilt from the joints alone (the ground is level)
        predicted = r.cmap.predict(q)
        assert predicted.roll[0] == pytest.approx(roll_deg * DEG, abs=1e-9)
        assert predicted.pitch[0] == pytest.approx(pitch_deg * DEG, abs=1e-9)
        assert r.cmap.in_stable(q).tolist() == [expected[mode]]


# --------------------------------------------------------------------------- violation by hand
@pytest.fixture(scope="module")
def two_boxes() -> Constraints:
    return Constraints(
        centres_in_local=np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]]),
        outer_half=np.array([0.06, 0.04, 0.08]), inner_half=np.array([0.05, 0.03, 0.07]),
        roll_limit=5 * DEG, pitch_limit=6 * DEG, mode="both")


def state_of(tips: np.ndarray, roll: np.ndarray, pitch: np.ndarray) -> TaskState:
    return TaskState(np.asarray(tips, float), np.asarray(roll, float), np.asarray(pitch, float),
                     None)


def test_violation_hand_computed(two_boxes: Constraints) -> None:
    tips = two_boxes.centres_in_local + np.array([[0.07, -0.05, 0.0], [0.0, 0.0, -0.09]])
    state = state_of(tips[None], [7 * DEG], [-6 * DEG])
    outer = two_boxes.violation(state, inner=False)
    np.testing.assert_allclose(outer.tips, [[0.01 * np.sqrt(2), 0.01]], atol=1e-12)
    np.testing.assert_allclose(outer.angles, [[2 * DEG, 0.0]], atol=1e-15)
    inner = two_boxes.violation(state, inner=True)
    np.testing.assert_allclose(inner.tips, [[0.02 * np.sqrt(2), 0.02]], atol=1e-12)
    np.testing.assert_allclose(inner.angles, [[2 * DEG, 0.0]], atol=1e-15)
    assert outer.unsupported.tolist() == [False]
    # a corner: excess along all three axes
    corner = state_of((two_boxes.centres_in_local + np.array([0.09, 0.08, -0.10]))[None], [0.0],
                      [0.0])
    np.testing.assert_allclose(two_boxes.violation(corner, inner=False).tips[0, 0],
                               np.sqrt(0.03**2 + 0.04**2 + 0.02**2), atol=1e-12)


def test_cuboids_are_closed(two_boxes: Constraints) -> None:
    """A tip exactly on a face (or corner) is inside; the first representable step out is not."""
    for offset in ([0.06, 0.0, 0.0], [0.0, -0.04, 0.0], [0.06, 0.04, -0.08]):
        tips = two_boxes.centres_in_local.copy()
        tips[0] = offset  # leg 0's cuboid is centred on the origin: the face is exact
        state = state_of(tips[None], [5 * DEG], [-6 * DEG])
        assert two_boxes.contains(state, inner=False).tolist() == [True]
        assert two_boxes.violation(state, inner=False).tips[0, 0] == 0.0
        tips[0] = np.nextafter(np.array(offset), 2 * np.array(offset))  # one ulp outwards
        state = state_of(tips[None], [0.0], [0.0])
        assert two_boxes.contains(state, inner=False).tolist() == [False]
        assert two_boxes.violation(state, inner=False).tips[0, 0] > 0.0


def test_violation_is_zero_inside(two_boxes: Constraints) -> None:
    rng = np.random.default_rng(3)
    offsets = rng.uniform(-1, 1, (500, 2, 3)) * two_boxes.inner_half
    state = state_of(two_boxes.centres_in_local + offsets, rng.uniform(-5, 5, 500) * DEG,
                     rng.uniform(-6, 6, 500) * DEG)
    for inner in (True, False):
        v = two_boxes.violation(state, inner=inner)
        np.testing.assert_array_equal(v.tips, 0.0)
        np.testing.assert_array_equal(v.angles, 0.0)
        assert two_boxes.contains(state, inner=inner).all()


def test_violation_is_distance_to_the_box(two_boxes: Constraints) -> None:
    rng = np.random.default_rng(4)
    tips = two_boxes.centres_in_local + rng.uniform(-0.2, 0.2, (2000, 2, 3))
    roll, pitch = rng.uniform(-10, 10, 2000) * DEG, rng.uniform(-10, 10, 2000) * DEG
    state = state_of(tips, roll, pitch)
    for inner, half in ((True, two_boxes.inner_half), (False, two_boxes.outer_half)):
        c = two_boxes.centres_in_local
        nearest = np.clip(tips, c - half, c + half)
        distance = np.sqrt(((tips - nearest) ** 2).sum(axis=-1))
        v = two_boxes.violation(state, inner=inner)
        np.testing.assert_allclose(v.tips, distance, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(v.angles[:, 0], np.maximum(np.abs(roll) - 5 * DEG, 0), atol=0)
        np.testing.assert_allclose(v.angles[:, 1], np.maximum(np.abs(pitch) - 6 * DEG, 0), atol=0)


# --------------------------------------------------------------------------- contains vs violation
def _agree(c: Constraints, state: TaskState, inner: bool) -> np.ndarray:
    """Membership as the violation says it: zero on the mode's constraints, and supported."""
    v = c.violation(state, inner=inner)
    ok = ~v.unsupported
    if c.mode != "orientation":
        ok &= np.all(v.tips == 0, axis=-1)
    if c.mode != "tips":
        ok &= np.all(v.angles == 0, axis=-1)
    return ok


@pytest.fixture(scope="module")
def random_q(robot: Robot) -> np.ndarray:
    """Configurations inside M_stable, between M_stable and M_constr, and outside, including
    some without a resting support (those are rare: they come from the uniform part)."""
    m = robot.model
    rng = np.random.default_rng(2024)
    scale = np.concatenate([rng.uniform(0.0, 0.12, 2000), rng.uniform(0.12, 0.5, 1000)])[:, None]
    near = robot.q_nominal + scale * rng.uniform(-1, 1, size=(3000, m.nq))
    anywhere = rng.uniform(m.lower, m.upper, size=(1000, m.nq))
    return np.vstack([near, anywhere])


@pytest.mark.parametrize("mode", MODES)
def test_contains_agrees_with_violation(
    robots: dict[str, Robot], random_q: np.ndarray, mode: str
) -> None:
    r = robots[mode]
    rng = np.random.default_rng(5)
    predicted = r.cmap.predict(random_q)
    measured = r.cmap.measured(random_q, rng.uniform(-7, 7, len(random_q)) * DEG,
                               rng.uniform(-8, 8, len(random_q)) * DEG)
    for state in (predicted, measured):
        for inner in (True, False):
            got = r.cmap.constraints.contains(state, inner=inner)
            np.testing.assert_array_equal(got, _agree(r.cmap.constraints, state, inner))
            assert got.any() and (~got).any(), (mode, inner)  # the sample has both outcomes
    assert (~predicted.support.stable).any()  # and some unsupported configurations
    # M_stable is inside M_constr
    assert not np.any(r.cmap.in_stable(random_q) & ~r.cmap.in_constr(random_q))
    np.testing.assert_array_equal(r.cmap.in_stable(random_q),
                                  r.cmap.constraints.contains(predicted, inner=True))


@pytest.mark.parametrize("mode", MODES)
def test_contains_measured_agrees_with_contains(
    robots: dict[str, Robot], random_q: np.ndarray, mode: str
) -> None:
    """The run-time detector's one-configuration fast path against the batched reference."""
    r = robots[mode]
    rng = np.random.default_rng(9)
    Q = random_q[:3000:3]
    roll, pitch = rng.uniform(-7, 7, len(Q)) * DEG, rng.uniform(-8, 8, len(Q)) * DEG
    state = r.cmap.measured(Q, roll, pitch)
    for inner in (True, False):
        expected = r.cmap.constraints.contains(state, inner=inner)
        got = np.array([r.cmap.contains_measured(q, float(a), float(b), inner=inner)
                        for q, a, b in zip(Q, roll, pitch, strict=True)])
        np.testing.assert_array_equal(got, expected)
        assert expected.any() and (~expected).any(), (mode, inner)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(("roll", "pitch"), [(np.nan, 0.0), (0.0, np.nan)])
def test_non_finite_orientation_is_never_inside(
    robots: dict[str, Robot], mode: str, roll: float, pitch: float
) -> None:
    """A NaN from the IMU cannot prove the body is inside Theta: both paths must say outside."""
    r = robots[mode]
    state = r.cmap.measured(r.q_nominal, np.array([roll]), np.array([pitch]))
    for inner in (True, False):
        assert r.cmap.constraints.contains(state, inner=inner).tolist() == [False]
        assert r.cmap.contains_measured(r.q_nominal, roll, pitch, inner=inner) is False


def test_unsupported_is_never_contained(robot: Robot, random_q: np.ndarray) -> None:
    state = robot.cmap.predict(random_q)
    unsupported = ~state.support.stable
    assert unsupported.any()
    for mode in MODES:
        c = robot.cmap.constraints.with_mode(mode)
        assert not c.contains(state, inner=False)[unsupported].any()
        np.testing.assert_array_equal(c.violation(state, inner=False).unsupported, unsupported)


# --------------------------------------------------------------------------- batch vs single
@pytest.mark.parametrize("mode", MODES)
def test_batch_equals_single(robots: dict[str, Robot], random_q: np.ndarray, mode: str) -> None:
    r = robots[mode]
    Q = random_q[::50]
    rng = np.random.default_rng(6)
    roll, pitch = rng.uniform(-7, 7, len(Q)) * DEG, rng.uniform(-8, 8, len(Q)) * DEG
    batch = r.cmap.predict(Q)
    batch_measured = r.cmap.measured(Q, roll, pitch)
    stable, constr = r.cmap.in_stable(Q), r.cmap.in_constr(Q)
    v_batch = r.cmap.constraints.violation(batch, inner=True)
    for k, q in enumerate(Q):
        one = r.cmap.predict(q)
        np.testing.assert_allclose(one.tips_in_local[0], batch.tips_in_local[k], atol=1e-12)
        np.testing.assert_allclose([one.roll[0], one.pitch[0]], [batch.roll[k], batch.pitch[k]],
                                   atol=1e-12)
        assert one.support.stable[0] == batch.support.stable[k]
        np.testing.assert_array_equal(one.support.contact[0], batch.support.contact[k])
        assert r.cmap.in_stable(q)[0] == stable[k]
        assert r.cmap.in_constr(q)[0] == constr[k]
        v_one = r.cmap.constraints.violation(one, inner=True)
        np.testing.assert_allclose(v_one.tips[0], v_batch.tips[k], atol=1e-12)
        np.testing.assert_allclose(v_one.angles[0], v_batch.angles[k], atol=1e-12)
        m_one = r.cmap.measured(q, roll[k], pitch[k])
        np.testing.assert_allclose(m_one.tips_in_local[0], batch_measured.tips_in_local[k],
                                   atol=1e-12)
    assert stable.any() and (~stable).any()


def test_predicted_state_is_the_rotated_tips(robot: Robot, random_q: np.ndarray) -> None:
    """Tips in L are the tips in B rotated by rot_y(pitch) rot_x(roll) (rotations built in
    the tests), and the angles are those of the support's normal: that rotation maps it onto
    L's up; likewise on every facet."""
    Q = random_q[:200]
    state = robot.cmap.predict(Q)
    tips = robot.model.tips_in_body(Q)
    for k in range(len(Q)):
        R = rot_y(state.pitch[k]) @ rot_x(state.roll[k])
        np.testing.assert_allclose(state.tips_in_local[k], tips[k] @ R.T, atol=1e-12)
        np.testing.assert_allclose(R @ state.support.normal_in_body[k], [0, 0, 1], atol=1e-12)
    f = state.facets
    for j in range(0, len(f.row), 5):
        R = rot_y(f.pitch[j]) @ rot_x(f.roll[j])
        np.testing.assert_allclose(f.tips_in_local[j], tips[f.row[j]] @ R.T, atol=1e-12)
        np.testing.assert_allclose(R @ state.support.facet_normal[j], [0, 0, 1], atol=1e-12)


# --------------------------------------------------------------------------- margin requirement
def test_min_margin_tightens_stability(robot: Robot) -> None:
    margin = robot.cmap.predict(robot.q_nominal, with_margin=True).support.margin[0]
    assert 0.2 < margin < 0.4
    c, tol = robot.cmap.constraints, robot.cmap.support.contact_tol
    assert ConstraintMap(robot.model, c, tol, min_margin=margin - 1e-3).in_stable(
        robot.q_nominal).tolist() == [True]
    assert ConstraintMap(robot.model, c, tol, min_margin=margin + 1e-3).in_stable(
        robot.q_nominal).tolist() == [False]


# --------------------------------------------------------------------------- validation
GOOD = {"centres_in_local": np.zeros((6, 3)), "outer_half": np.array([0.06, 0.04, 0.08]),
        "inner_half": np.array([0.05, 0.03, 0.07]), "roll_limit": 5 * DEG,
        "pitch_limit": 6 * DEG, "mode": "both"}
BAD = {
    "mode": {"mode": "tip"},
    "centres_in_local": {"centres_in_local": np.zeros((6, 2))},
    "outer_half": {"outer_half": np.array([0.06, -0.04, 0.08])},
    "inner_half": {"inner_half": np.array([0.07, 0.03, 0.07])},
    "roll_limit/pitch_limit": {"roll_limit": 0.0},
}


@pytest.mark.parametrize(("key", "change"), BAD.items(), ids=BAD)
def test_constraints_validation(key: str, change: dict[str, object]) -> None:
    Constraints(**GOOD)  # type: ignore[arg-type]
    with pytest.raises(ConfigError) as info:
        Constraints(**{**GOOD, **change})  # type: ignore[arg-type]
    assert info.value.key == key


def test_constraint_map_needs_one_cuboid_per_leg(robot: Robot) -> None:
    c = Constraints(**{**GOOD, "centres_in_local": np.zeros((4, 3))})  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        ConstraintMap(robot.model, c, 1e-3)
