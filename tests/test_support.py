"""Support-plane prediction on hand-made tip sets and invariants on random configurations."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_helpers import rot_x, rot_y

from hexrun.errors import HexstabError
from hexrun.geometry import roll_pitch_from_normal, rotation_local_body
from hexrun.model.robot import Robot
from hexrun.model.support import Support, SupportPredictor

H = 0.35  # [m] body height above the ground in the hand-made stances
CONTACT_TOL = 1e-3  # [m]
TRIPOD_A = [0, 3, 4]  # lf, rm, lr in the default leg order (lf, rf, lm, rm, lr, rr)
TRIPOD_B = [1, 2, 5]


def cross2(a: np.ndarray, b: np.ndarray) -> float:
    """z of the cross product of two plane vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def hexagon(z: float = -H) -> np.ndarray:
    """(6, 3) tips like the default stance (lf, rf, lm, rm, lr, rr), all at height z."""
    return np.array([[0.31, 0.25, z], [0.31, -0.25, z], [0.0, 0.37, z],
                     [0.0, -0.37, z], [-0.31, 0.25, z], [-0.31, -0.25, z]])


@pytest.fixture(scope="module")
def predictor() -> SupportPredictor:
    return SupportPredictor(6, CONTACT_TOL)


def predict1(predictor: SupportPredictor, tips: np.ndarray, com: np.ndarray,
             with_margin: bool = False) -> Support:
    """Predict for one configuration and return the batch of one."""
    return predictor.predict(tips[None], np.asarray(com, dtype=float)[None],
                             with_margin=with_margin)


# --------------------------------------------------------------------------- conventions
@pytest.mark.parametrize("roll", [-0.3, -0.05, 0.0, 0.04, 0.2])
@pytest.mark.parametrize("pitch", [-0.25, 0.0, 0.07, 0.3])
def test_rotation_local_body_convention(roll: float, pitch: float) -> None:
    R = rotation_local_body(np.array(roll), np.array(pitch))
    np.testing.assert_allclose(R, rot_y(pitch) @ rot_x(roll), atol=1e-15)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    # the ground normal seen in B, mapped to L, is L's up
    normal_in_body = np.array([-np.sin(pitch), np.sin(roll) * np.cos(pitch),
                               np.cos(roll) * np.cos(pitch)])
    np.testing.assert_allclose(R @ normal_in_body, [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(roll_pitch_from_normal(normal_in_body), (roll, pitch), atol=1e-15)
    # positive pitch: nose (B's x) points down; positive roll: left side (B's y) up
    nose_z, left_z = R[2, 0], R[2, 1]
    assert np.sign(nose_z) == -np.sign(pitch)
    assert np.sign(left_z) == np.sign(roll)


def test_rotation_local_body_batched() -> None:
    rng = np.random.default_rng(0)
    roll, pitch = rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50)
    R = rotation_local_body(roll, pitch)
    assert R.shape == (50, 3, 3)
    for k in range(50):
        np.testing.assert_allclose(R[k], rot_y(pitch[k]) @ rot_x(roll[k]), atol=1e-15)


def test_roll_pitch_from_normal_inverts_rotation() -> None:
    rng = np.random.default_rng(1)
    roll, pitch = rng.uniform(-1.4, 1.4, 200), rng.uniform(-1.4, 1.4, 200)
    normal_in_body = np.einsum("nab,a->nb", rotation_local_body(roll, pitch), [0.0, 0.0, 1.0])
    r, p = roll_pitch_from_normal(normal_in_body)
    np.testing.assert_allclose(r, roll, atol=1e-12)
    np.testing.assert_allclose(p, pitch, atol=1e-12)


# --------------------------------------------------------------------------- hand-made tip sets
def test_level_ground(predictor: SupportPredictor) -> None:
    s = predict1(predictor, hexagon(), [0.01, -0.02, -0.05])
    np.testing.assert_allclose(s.normal_in_body[0], [0, 0, 1], atol=1e-15)
    assert s.roll[0] == pytest.approx(0.0, abs=1e-15)
    assert s.pitch[0] == pytest.approx(0.0, abs=1e-15)
    assert s.height[0] == pytest.approx(H, abs=1e-15)
    assert s.contact[0].all()
    assert s.stable[0]
    assert np.isnan(s.margin[0])  # not requested


def test_front_feet_higher_means_nose_down(predictor: SupportPredictor) -> None:
    """Physical check of the sign without the rotation helper: ground rising towards the front
    in B (front tips 0.1 m higher) means the body is pitched nose down, pitch > 0."""
    tips = hexagon()
    tips[:, 2] += 0.1 * (tips[:, 0] + 0.31) / 0.62  # z rises linearly with x
    s = predict1(predictor, tips, [0, 0, -0.05])
    assert s.pitch[0] == pytest.approx(np.arctan2(0.1, 0.62), abs=1e-12)
    assert s.roll[0] == pytest.approx(0.0, abs=1e-12)
    assert s.contact[0].all() and s.stable[0]


def test_right_feet_higher_means_left_side_up(predictor: SupportPredictor) -> None:
    """Left tips further below B than the right ones: the left side is up, roll > 0."""
    tips = hexagon()
    tips[:, 2] -= 0.08 * (tips[:, 1] + 0.37) / 0.74  # z falls towards +y
    s = predict1(predictor, tips, [0, 0, -0.05])
    assert s.roll[0] == pytest.approx(np.arctan2(0.08, 0.74), abs=1e-12)
    assert s.pitch[0] == pytest.approx(0.0, abs=1e-12)
    assert s.contact[0].all() and s.stable[0]


@pytest.mark.parametrize(("roll", "pitch"),
                         [(0.1, 0.0), (0.0, 0.1), (-0.07, 0.05), (0.12, -0.09), (-0.2, -0.15)])
def test_tilted_ground(predictor: SupportPredictor, roll: float, pitch: float) -> None:
    """Tips level in L, seen from a body rolled and pitched about L."""
    R = rot_y(pitch) @ rot_x(roll)  # R_local_body
    tips_in_body = hexagon() @ R  # rows: R.T @ tip
    com_in_body = np.array([0.02, 0.01, -0.05]) @ R
    s = predict1(predictor, tips_in_body, com_in_body)
    assert s.roll[0] == pytest.approx(roll, abs=1e-12)
    assert s.pitch[0] == pytest.approx(pitch, abs=1e-12)
    assert s.height[0] == pytest.approx(H, abs=1e-12)
    np.testing.assert_allclose(rotation_local_body(s.roll, s.pitch)[0] @ s.normal_in_body[0],
                               [0, 0, 1], atol=1e-12)
    assert s.contact[0].all() and s.stable[0]


@pytest.mark.parametrize(("down", "up"), [(TRIPOD_A, TRIPOD_B), (TRIPOD_B, TRIPOD_A)])
def test_tripod_stance(predictor: SupportPredictor, down: list[int], up: list[int]) -> None:
    tips = hexagon()
    tips[up, 2] += 0.04  # swing tripod lifted 40 mm
    s = predict1(predictor, tips, [0, 0, -0.05], with_margin=True)
    expected = np.zeros(6, bool)
    expected[down] = True
    np.testing.assert_array_equal(s.contact[0], expected)
    np.testing.assert_allclose(s.normal_in_body[0], [0, 0, 1], atol=1e-12)
    assert s.height[0] == pytest.approx(H, abs=1e-12)
    assert s.stable[0]
    # margin over the stance triangle only: the CoM (origin in plan) to its nearest edge
    P = tips[down, :2]
    edges = [(P[i], P[(i + 1) % 3]) for i in range(3)]
    dist = [abs(cross2(b - a, -a)) / np.linalg.norm(b - a) for a, b in edges]
    assert s.margin[0] == pytest.approx(min(dist), abs=1e-12)


def test_lifted_tip_within_contact_tolerance_counts(predictor: SupportPredictor) -> None:
    tips = hexagon()
    tips[1, 2] += 0.5 * CONTACT_TOL
    tips[5, 2] += 2.0 * CONTACT_TOL
    s = predict1(predictor, tips, [0, 0, -0.05])
    np.testing.assert_array_equal(s.contact[0], [True, True, True, True, True, False])


def test_tips_onto_a_swing_leg(predictor: SupportPredictor) -> None:
    """CoM outside the stance triangle but inside the hexagon: the robot rests on a tilted
    facet that includes a lifted tip."""
    tips = hexagon()
    tips[TRIPOD_B, 2] += 0.04
    com = np.array([0.15, -0.2, -0.05])  # front right, past the lf-rm edge (x = 0.085 there)
    s = predict1(predictor, tips, com)
    assert s.stable[0]
    # it falls forward-right onto the lifted rf: lf, rf, rm carry it, nose down and left side up
    np.testing.assert_array_equal(s.contact[0], [True, True, False, True, False, False])
    assert s.pitch[0] > 0.05 and s.roll[0] > 0.02
    gap = tips @ s.normal_in_body[0] + s.height[0]
    assert np.all(gap >= -1e-12)


def test_legs_in_the_air_prefer_the_ground_under_the_body(predictor: SupportPredictor) -> None:
    """Two tips raised high above the body make the hull's sloping side faces hold the CoM too;
    the body stands upright on the four-tip square below it."""
    tips = np.array([[0.3, 0.3, -H], [0.3, -0.3, -H], [-0.3, 0.3, -H], [-0.3, -0.3, -H],
                     [0.0, 0.1, 0.5], [0.0, -0.1, 0.5]])
    s = predict1(predictor, tips, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(s.contact[0], [True, True, True, True, False, False])
    np.testing.assert_allclose(s.normal_in_body[0], [0, 0, 1], atol=1e-12)
    assert s.height[0] == pytest.approx(H, abs=1e-12)
    assert s.stable[0]


@pytest.mark.parametrize("com", [[1.0, 0.0, -0.05], [0.0, -0.6, 0.0], [-0.5, 0.5, -0.1]])
def test_com_outside_every_facet(predictor: SupportPredictor, com: list[float]) -> None:
    s = predict1(predictor, hexagon(), com, with_margin=True)
    assert not s.stable[0]
    assert s.margin[0] < 0


def test_com_outside_lifted_tripod_and_hexagon(predictor: SupportPredictor) -> None:
    tips = hexagon()
    tips[TRIPOD_B, 2] += 0.04
    s = predict1(predictor, tips, [0.8, 0.3, -0.05])
    assert not s.stable[0]


# --------------------------------------------------------------------------- margin by hand
@pytest.mark.parametrize(("cx", "cy"), [(0.0, 0.0), (0.03, 0.0), (-0.02, 0.05), (0.07, -0.07)])
def test_margin_of_a_square(cx: float, cy: float) -> None:
    a = 0.1
    tips = np.array([[a, a, -H], [a, -a, -H], [-a, -a, -H], [-a, a, -H]])
    s = SupportPredictor(4, CONTACT_TOL).predict(tips[None], np.array([[cx, cy, -0.1]]),
                                                 with_margin=True)
    assert s.margin[0] == pytest.approx(a - max(abs(cx), abs(cy)), abs=1e-12)
    assert s.stable[0]


def test_margin_outside_ignores_a_lifted_tip() -> None:
    """CoM outside the square of contacts. A lifted tip on the line x - y = -0.2 through a
    corner would make a separating line 0.283 m from the CoM; the margin must come from the
    contact polygon alone: -0.2 (edges x = -0.1 and y = 0.1)."""
    a = 0.1
    tips = np.array([[a, a, -H], [a, -a, -H], [-a, -a, -H], [-a, a, -H], [0.3, 0.5, -H + 0.05]])
    s = SupportPredictor(5, CONTACT_TOL).predict(tips[None], np.array([[-0.3, 0.3, -0.1]]),
                                                 with_margin=True)
    np.testing.assert_array_equal(s.contact[0], [True, True, True, True, False])
    assert not s.stable[0]
    assert s.margin[0] == pytest.approx(-0.2, abs=1e-12)


@pytest.mark.parametrize(("com", "margin"), [
    ((0.05, 0.1), 0.05),  # nearest edge: x = 0
    ((0.1, 0.1), (0.3 - 0.2) / np.sqrt(2)),  # nearest edge: the hypotenuse x + y = 0.3
    ((0.1, 0.02), 0.02),  # nearest edge: y = 0
    ((-0.02, 0.1), -0.02),  # 2 cm outside, beyond x = 0
])
def test_margin_of_a_triangle(com: tuple[float, float], margin: float) -> None:
    tips = np.array([[0.0, 0.0, -H], [0.3, 0.0, -H], [0.0, 0.3, -H]])
    s = SupportPredictor(3, CONTACT_TOL).predict(
        tips[None], np.array([[com[0], com[1], -0.1]]), with_margin=True)
    assert s.margin[0] == pytest.approx(margin, abs=1e-12)
    assert s.stable[0] == (margin > 0)


def test_margin_of_a_regular_hexagon_ignores_lifted_tips(predictor: SupportPredictor) -> None:
    rho, delta = 0.3, 0.05
    angles = np.radians([0, 60, 120, 180, 240, 300])
    tips = np.stack([rho * np.cos(angles), rho * np.sin(angles), np.full(6, -H)], axis=1)
    s = predict1(predictor, tips, [delta, 0, -0.05], with_margin=True)
    assert s.margin[0] == pytest.approx(np.sqrt(3) / 2 * (rho - delta), abs=1e-12)
    # lift the two tips at 60 and 300 deg: the polygon is a trapezoid-like pentagon minus two
    tips[[1, 5], 2] += 0.03
    s = predict1(predictor, tips, [delta, 0, -0.05], with_margin=True)
    np.testing.assert_array_equal(s.contact[0], [True, False, True, True, True, False])
    # nearest edge now joins the tips at 0 and 120 deg (and 0 and 240 deg)
    a, b = tips[0, :2], tips[2, :2]
    d = abs(cross2(b - a, np.array([delta, 0.0]) - a)) / np.linalg.norm(b - a)
    assert s.margin[0] == pytest.approx(d, abs=1e-12)


def test_needs_three_legs() -> None:
    with pytest.raises(HexstabError, match="three legs"):
        SupportPredictor(2, CONTACT_TOL)


# --------------------------------------------------------------------------- random configurations
@pytest.fixture(scope="module")
def random_support(robot: Robot) -> tuple[np.ndarray, np.ndarray, Support]:
    m = robot.model
    rng = np.random.default_rng(42)
    near = robot.q_nominal + rng.uniform(-0.35, 0.35, size=(1500, m.nq))
    anywhere = rng.uniform(m.lower, m.upper, size=(500, m.nq))
    Q = np.vstack([near, anywhere])
    tips, com = m.tips_in_body(Q), m.com_in_body(Q)
    sp = SupportPredictor(m.n_legs, robot.cmap.support.contact_tol)
    return tips, com, sp.predict(tips, com, with_margin=True)


def test_random_plane_has_every_tip_on_or_above(
    random_support: tuple[np.ndarray, np.ndarray, Support],
) -> None:
    tips, _, s = random_support
    assert s.stable.any() and (~s.stable).any()  # both kinds occur in the sample
    np.testing.assert_allclose(np.linalg.norm(s.normal_in_body, axis=-1), 1.0, atol=1e-12)
    gap = np.einsum("nk,nlk->nl", s.normal_in_body, tips) + s.height[:, None]  # (n, L)
    assert np.all(gap >= -1e-9)
    # the plane passes through at least three tips
    assert np.all(np.sum(np.abs(gap) <= 1e-9, axis=-1) >= 3)
    np.testing.assert_array_equal(s.contact, gap <= CONTACT_TOL)


def test_random_stable_rests_on_three_tips_around_the_com(
    random_support: tuple[np.ndarray, np.ndarray, Support],
) -> None:
    _, com, s = random_support
    st = s.stable
    assert np.all(s.contact[st].sum(axis=-1) >= 3)
    assert np.all(s.margin[st] >= -1e-9)  # CoM projection inside the contact polygon
    # the CoM is on the body's side of the plane
    assert np.all(np.einsum("nk,nk->n", s.normal_in_body[st], com[st]) + s.height[st] > 0)


def test_random_angles_match_normal(
    random_support: tuple[np.ndarray, np.ndarray, Support],
) -> None:
    """The reported angles rotate the reported normal onto L's up, checked with rotations built
    in the tests (not hexrun's), on the primary facet and on every facet."""
    tips, _, s = random_support
    for k in range(0, len(s.roll), 7):
        R = rot_y(s.pitch[k]) @ rot_x(s.roll[k])
        np.testing.assert_allclose(R @ s.normal_in_body[k], [0.0, 0.0, 1.0], atol=1e-12)
        assert abs(s.roll[k]) <= np.pi and abs(s.pitch[k]) <= np.pi / 2
    for f in range(0, len(s.facet_row), 11):
        R = rot_y(s.facet_pitch[f]) @ rot_x(s.facet_roll[f])
        np.testing.assert_allclose(R @ s.facet_normal[f], [0.0, 0.0, 1.0], atol=1e-12)
    # the normal itself: perpendicular to the plane of the tips in contact
    for k in np.flatnonzero(s.stable)[::13]:
        on = tips[k][s.contact[k]]
        edges = on[1:] - on[0]
        np.testing.assert_allclose(edges @ s.normal_in_body[k], 0.0, atol=2 * CONTACT_TOL)


def test_random_batch_equals_single(
    random_support: tuple[np.ndarray, np.ndarray, Support], robot: Robot,
) -> None:
    tips, com, s = random_support
    sp = SupportPredictor(6, robot.cmap.support.contact_tol)
    for k in range(0, len(tips), 97):
        one = sp.predict(tips[k : k + 1], com[k : k + 1], with_margin=True)
        for field in ("normal_in_body", "roll", "pitch", "height", "contact", "margin",
                      "stable"):
            np.testing.assert_allclose(getattr(one, field)[0], getattr(s, field)[k], rtol=0,
                                       atol=1e-12, err_msg=field)
        mine = s.facet_row == k
        assert np.all(one.facet_row == 0) and len(one.facet_row) == mine.sum()
        for field in ("facet_normal", "facet_roll", "facet_pitch", "facet_margin"):
            np.testing.assert_allclose(getattr(one, field), getattr(s, field)[mine], rtol=0,
                                       atol=1e-12, err_msg=field)
        assert one.primary[0] == s.primary[k] - np.flatnonzero(mine)[0]


@pytest.mark.parametrize("min_margin", [0.0, 0.02])
def test_random_batches_of_any_split_give_the_same_bits(
    random_support: tuple[np.ndarray, np.ndarray, Support], robot: Robot, min_margin: float,
) -> None:
    """The prediction of a configuration does not depend on its batch: passes of several
    hundred, the one-facet and one-configuration shortcuts, the contact polygon's batch."""
    tips, com, _ = random_support
    sp = SupportPredictor(6, robot.cmap.support.contact_tol, min_margin)
    whole = sp.predict(tips[:700], com[:700], with_margin=True)
    parts = [sp.predict(tips[i:i + k], com[i:i + k], with_margin=True)
             for i, k in zip(range(0, 700, 35), [1, 2, 3, 32] * 5, strict=True)]
    picked = np.concatenate([np.arange(i, i + k) for i, k in
                             zip(range(0, 700, 35), [1, 2, 3, 32] * 5, strict=True)])
    rows = np.isin(whole.facet_row, picked)
    for name in Support._fields:
        got = np.concatenate([getattr(p, name) for p in parts])
        if name in ("facet_row", "primary"):
            continue
        want = getattr(whole, name)[rows if name.startswith("facet_") else picked]
        assert got.tobytes() == want.tobytes(), name


def test_support_is_invariant_to_heading(predictor: SupportPredictor) -> None:
    """Yawing the whole tip set and CoM about B's z changes nothing but the normal's heading."""
    rng = np.random.default_rng(8)
    tips = hexagon() + rng.uniform(-0.03, 0.03, (6, 3))
    com = np.array([0.02, -0.01, -0.05])
    base = predict1(predictor, tips, com, with_margin=True)
    c, s_ = np.cos(0.7), np.sin(0.7)
    Rz = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    turned = predict1(predictor, tips @ Rz.T, com @ Rz.T, with_margin=True)
    np.testing.assert_allclose(turned.normal_in_body[0], Rz @ base.normal_in_body[0], atol=1e-12)
    np.testing.assert_array_equal(turned.contact, base.contact)
    for field in ("height", "margin", "stable"):
        np.testing.assert_allclose(getattr(turned, field), getattr(base, field), atol=1e-12)
