"""Kinematics of hexrun.model against pinocchio, finite differences and inline edge-case URDFs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from pin_reference import PinReference, PinResult, pin_evaluate, pin_reference

from hexrun.errors import JointLimitError, ModelError, OutOfReachError
from hexrun.model.kinematics import HexapodModel
from hexrun.model.robot import Robot
from hexrun.model.urdf import parse_urdf

N_RANDOM = 1000
FK_TOL = 1e-9  # [m]


def random_q(model: HexapodModel, n: int, seed: int) -> np.ndarray:
    """(n, nq) uniform within the joint limits."""
    return np.random.default_rng(seed).uniform(model.lower, model.upper, size=(n, model.nq))


@pytest.fixture(scope="session")
def default_pin(default_urdf_path: Path, robot: Robot) -> PinReference:
    return pin_reference(default_urdf_path.read_text(encoding="utf-8"), robot.model.foot_frames)


@pytest.fixture(scope="session")
def random_configs(robot: Robot) -> np.ndarray:
    return random_q(robot.model, N_RANDOM, seed=20240611)


@pytest.fixture(scope="session")
def default_pin_result(
    default_pin: PinReference, robot: Robot, random_configs: np.ndarray
) -> PinResult:
    return pin_evaluate(default_pin, robot.model.joint_names, random_configs)


# --------------------------------------------------------------------------- default vs pinocchio
def test_default_model_shape(robot: Robot, default_pin: PinReference) -> None:
    m = robot.model
    assert (m.n_legs, m.joints_per_leg, m.nq) == (6, 3, 18)
    assert m.joint_names[:3] == ("lf_coxa_joint", "lf_femur_joint", "lf_tibia_joint")
    # every hexrun joint is a pinocchio joint, and pinocchio has no other moving joint
    pin_names = {default_pin.model.names[i] for i in range(2, default_pin.model.njoints)}
    assert set(m.joint_names) == pin_names
    assert m.total_mass == pytest.approx(pin.computeTotalMass(default_pin.model), abs=1e-12)
    ids = [default_pin.model.getJointId(name) for name in m.joint_names]
    np.testing.assert_allclose(m.lower, default_pin.model.lowerPositionLimit[
        [default_pin.model.joints[i].idx_q for i in ids]], atol=1e-12)
    np.testing.assert_allclose(m.upper, default_pin.model.upperPositionLimit[
        [default_pin.model.joints[i].idx_q for i in ids]], atol=1e-12)


def test_tips_match_pinocchio(
    robot: Robot, random_configs: np.ndarray, default_pin_result: PinResult
) -> None:
    tips = robot.model.tips_in_body(random_configs)
    assert tips.shape == (N_RANDOM, 6, 3)
    np.testing.assert_allclose(tips, default_pin_result.tips, rtol=0, atol=FK_TOL)


def test_leg_frames_match_pinocchio(
    robot: Robot, random_configs: np.ndarray, default_pin_result: PinResult
) -> None:
    f = robot.model.leg_frames(random_configs)
    n = N_RANDOM
    np.testing.assert_allclose(f.tips, default_pin_result.tips, rtol=0, atol=FK_TOL)
    np.testing.assert_allclose(f.p.reshape(n, -1, 3), default_pin_result.joint_p, rtol=0,
                               atol=FK_TOL)
    np.testing.assert_allclose(f.R.reshape(n, -1, 3, 3), default_pin_result.joint_rot, rtol=0,
                               atol=1e-12)


def test_com_matches_pinocchio(
    robot: Robot, random_configs: np.ndarray, default_pin_result: PinResult
) -> None:
    m = robot.model
    np.testing.assert_allclose(m.com_in_body(random_configs), default_pin_result.com, rtol=0,
                               atol=FK_TOL)
    # the same with precomputed frames (the path the constraint map takes)
    frames = m.leg_frames(random_configs)
    np.testing.assert_allclose(m.com_in_body(random_configs, frames), default_pin_result.com,
                               rtol=0, atol=FK_TOL)


def test_fast_paths_match_pinocchio(
    robot: Robot, random_configs: np.ndarray, default_pin_result: PinResult
) -> None:
    """tips_and_com (the planner's batch path) and tips_single (the run-time detector's)."""
    m = robot.model
    tips, com = m.tips_and_com(random_configs)
    np.testing.assert_allclose(tips, default_pin_result.tips, rtol=0, atol=FK_TOL)
    np.testing.assert_allclose(com, default_pin_result.com, rtol=0, atol=FK_TOL)
    for k in range(0, N_RANDOM, 10):
        np.testing.assert_allclose(m.tips_single(random_configs[k]), default_pin_result.tips[k],
                                   rtol=0, atol=FK_TOL)


def test_single_configuration_matches_batch(robot: Robot, random_configs: np.ndarray) -> None:
    m = robot.model
    batch = m.tips_in_body(random_configs[:5])
    for k in range(5):
        single = m.tips_in_body(random_configs[k])
        assert single.shape == (6, 3)
        np.testing.assert_allclose(single, batch[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(m.com_in_body(random_configs[k])[0],
                                   m.com_in_body(random_configs[:5])[k], rtol=0, atol=1e-15)


# --------------------------------------------------------------------------- Jacobian
def test_tip_jacobian_matches_finite_differences(robot: Robot) -> None:
    m = robot.model
    Q = random_q(m, 40, seed=7)
    h = 1e-6
    jac = m.tip_jacobians(Q)  # (n, L, 3, J)
    assert jac.shape == (40, 6, 3, 3)
    for k, q in enumerate(Q):
        fd = np.empty((6, 3, m.nq))  # d tip_l / d q_i for every joint i
        for i in range(m.nq):
            dq = np.zeros(m.nq)
            dq[i] = h
            fd[:, :, i] = (m.tips_in_body(q + dq) - m.tips_in_body(q - dq)) / (2 * h)
        for leg in range(6):
            own = m.leg_slice(leg)
            np.testing.assert_allclose(jac[k, leg], fd[leg, :, own], rtol=0, atol=1e-8)
            others = np.delete(fd[leg], np.arange(m.nq)[own], axis=-1)
            np.testing.assert_array_equal(others, 0.0)  # a tip moves only with its own leg


# --------------------------------------------------------------------------- IK
def test_ik_inverts_fk_near_nominal(robot: Robot) -> None:
    m = robot.model
    rng = np.random.default_rng(11)
    Q = robot.q_nominal + rng.uniform(-0.2, 0.2, size=(500, m.nq))
    assert np.all(m.lower < Q) and np.all(m.upper > Q)
    solved = m.solve_ik(m.tips_in_body(Q), robot.q_nominal)
    assert solved.shape == Q.shape
    np.testing.assert_allclose(solved, Q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(m.tips_in_body(solved), m.tips_in_body(Q), rtol=0, atol=1e-9)


def test_ik_single_target_returns_single_configuration(robot: Robot) -> None:
    m = robot.model
    q = robot.q_nominal + np.random.default_rng(12).uniform(-0.1, 0.1, m.nq)
    solved = m.solve_ik(m.tips_in_body(q), robot.q_nominal)
    assert solved.shape == (m.nq,)
    np.testing.assert_allclose(solved, q, rtol=0, atol=1e-8)


def test_nominal_stance_reaches_nominal_tips(robot: Robot) -> None:
    np.testing.assert_allclose(robot.model.tips_in_body(robot.q_nominal),
                               robot.tips_nominal_in_body, rtol=0, atol=1e-9)


def test_ik_out_of_reach(robot: Robot) -> None:
    m = robot.model
    target = np.array(robot.tips_nominal_in_body)
    target[0, 0] += 2.0  # leg "lf", 2 m ahead of its nominal tip
    with pytest.raises(OutOfReachError) as info:
        m.solve_ik(target, robot.q_nominal)
    exc = info.value
    assert exc.leg == "lf"
    np.testing.assert_allclose(exc.target, target[0], atol=1e-6)
    # no solution can be nearer than the fully stretched leg pointing at the target
    hip = m.leg_frames(np.zeros(m.nq)).p[0, 0, 0]
    horizontal = target[0, :2] - hip[:2]
    femur_to_target = np.hypot(np.linalg.norm(horizontal) - 0.052, target[0, 2] - hip[2])
    assert exc.residual >= femur_to_target - (0.082 + 0.405) - 1e-9
    assert "'lf'" in str(exc) and "out of reach" in str(exc)


@pytest.mark.parametrize("leg", range(6))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_ik_joint_limit(robot: Robot, leg: int, sign: float) -> None:
    """A reachable tip that needs the coxa at 80 deg (limit 75 deg)."""
    m = robot.model
    q = np.array(robot.q_nominal)
    coxa = leg * 3
    q[coxa] = sign * np.radians(80.0)
    target = m.tips_in_body(q)
    with pytest.raises(JointLimitError) as info:
        m.solve_ik(target, robot.q_nominal)
    exc = info.value
    assert exc.joint == f"{robot.model.leg_names[leg]}_coxa_joint"
    assert exc.value == pytest.approx(sign * np.radians(80.0), abs=1e-8)
    assert (exc.lower, exc.upper) == pytest.approx((-np.radians(75.0), np.radians(75.0)), abs=1e-8)
    assert exc.joint in str(exc)
    # without the limit check the same target is solved exactly
    unchecked = m.solve_ik(target, robot.q_nominal, check_limits=False)
    np.testing.assert_allclose(unchecked, q, rtol=0, atol=1e-8)


# --------------------------------------------------------------------------- tiny inline robot
# Two legs of two joints. Fixed joints everywhere a real description has them: between the base
# and a hip bracket, inside the leg chain (a rotated spacer between hip and knee), a two-link
# fixed foot chain (with a massive foot), and massive links welded to the base (battery) and to
# a shin (sensor).
# Leg "b" has a continuous hip and an off-axis knee.
TINY_URDF = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="body">
    <inertial><origin xyz="0.01 0 0.02" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="battery_joint" type="fixed">
    <parent link="body"/><child link="battery"/><origin xyz="-0.05 0 0.03" rpy="0.3 0 0.2"/>
  </joint>
  <link name="battery">
    <inertial><origin xyz="0.01 0.02 0" rpy="0.1 0.2 0.3"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>

  <joint name="a_mount" type="fixed">
    <parent link="body"/><child link="a_bracket"/><origin xyz="0.1 0.05 0" rpy="0 0 0.6"/>
  </joint>
  <link name="a_bracket">
    <inertial><origin xyz="0.01 0 0"/><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="a_hip" type="revolute">
    <parent link="a_bracket"/><child link="a_thigh"/><origin xyz="0.02 0 0" rpy="0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1.2" upper="1.0" effort="1" velocity="5"/>
  </joint>
  <link name="a_thigh">
    <inertial><origin xyz="0.05 0 0.01"/><mass value="0.1"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="a_spacer_joint" type="fixed">
    <parent link="a_thigh"/><child link="a_spacer"/><origin xyz="0.1 0 0" rpy="0 0.4 0.2"/>
  </joint>
  <link name="a_spacer">
    <inertial><origin xyz="0 0.01 0"/><mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="a_knee" type="revolute">
    <parent link="a_spacer"/><child link="a_shin"/><origin xyz="0.01 0.01 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/><limit lower="-2.0" upper="2.0" effort="1" velocity="5"/>
  </joint>
  <link name="a_shin">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.08"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="a_sensor_joint" type="fixed">
    <parent link="a_shin"/><child link="a_sensor"/><origin xyz="0.05 0.02 0" rpy="0.5 0 0"/>
  </joint>
  <link name="a_sensor">
    <inertial><origin xyz="0.01 0 0.02"/><mass value="0.4"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="a_ankle" type="fixed">
    <parent link="a_shin"/><child link="a_ankle_link"/><origin xyz="0.2 0 0" rpy="0 0.3 0"/>
  </joint>
  <link name="a_ankle_link"/>
  <joint name="a_foot_joint" type="fixed">
    <parent link="a_ankle_link"/><child link="a_foot"/><origin xyz="0.03 0 -0.01"/>
  </joint>
  <link name="a_foot">
    <inertial><origin xyz="0 0 0.005"/><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>

  <joint name="b_hip" type="continuous">
    <parent link="body"/><child link="b_thigh"/><origin xyz="-0.1 -0.05 0.01" rpy="0 0 -2.0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="b_thigh">
    <inertial><origin xyz="0.04 0 0"/><mass value="0.12"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="b_knee" type="revolute">
    <parent link="b_thigh"/><child link="b_shin"/><origin xyz="0.09 0 0" rpy="0.2 -0.1 0"/>
    <axis xyz="0 0.6 0.8"/><limit lower="-1.5" upper="2.5" effort="1" velocity="5"/>
  </joint>
  <link name="b_shin">
    <inertial><origin xyz="0.1 0.01 0"/><mass value="0.07"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="b_foot_joint" type="fixed">
    <parent link="b_shin"/><child link="b_foot"/><origin xyz="0.22 0 0" rpy="0 0 0"/>
  </joint>
  <link name="b_foot"/>
</robot>
"""
TINY_FEET = ("a_foot", "b_foot")


@pytest.fixture(scope="session")
def tiny_model() -> HexapodModel:
    return HexapodModel(TINY_URDF, "body", ["a", "b"], list(TINY_FEET))


def test_tiny_model_folds_fixed_joints(tiny_model: HexapodModel) -> None:
    m = tiny_model
    assert (m.n_legs, m.joints_per_leg) == (2, 2)
    assert m.joint_names == ("a_hip", "a_knee", "b_hip", "b_knee")
    np.testing.assert_allclose(m.lower, [-1.2, -2.0, -np.pi, -1.5])
    np.testing.assert_allclose(m.upper, [1.0, 2.0, np.pi, 2.5])
    masses = [2.0, 0.5, 0.05, 0.1, 0.03, 0.08, 0.4, 0.02, 0.12, 0.07]  # every link with a mass
    assert m.total_mass == pytest.approx(sum(masses))
    # bracket and battery are welded to the base, the spacer to the thigh, sensor, foot to the shin
    assert m.chains.base_mass == pytest.approx(2.55)
    np.testing.assert_allclose(m.chains.link_mass, [[0.13, 0.50], [0.12, 0.07]])


def test_tiny_model_matches_pinocchio(tiny_model: HexapodModel) -> None:
    ref = pin_reference(TINY_URDF, TINY_FEET)
    assert tiny_model.total_mass == pytest.approx(pin.computeTotalMass(ref.model), abs=1e-12)
    Q = random_q(tiny_model, 300, seed=3)
    expected = pin_evaluate(ref, tiny_model.joint_names, Q)
    np.testing.assert_allclose(tiny_model.tips_in_body(Q), expected.tips, rtol=0, atol=FK_TOL)
    np.testing.assert_allclose(tiny_model.com_in_body(Q), expected.com, rtol=0, atol=FK_TOL)
    frames = tiny_model.leg_frames(Q)
    np.testing.assert_allclose(frames.p.reshape(300, -1, 3), expected.joint_p, rtol=0,
                               atol=FK_TOL)
    np.testing.assert_allclose(frames.R.reshape(300, -1, 3, 3), expected.joint_rot, rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(tiny_model.com_in_body(Q, frames), expected.com, rtol=0,
                               atol=FK_TOL)


def test_tiny_model_jacobian_matches_finite_differences(tiny_model: HexapodModel) -> None:
    m = tiny_model
    h = 1e-6
    for q in random_q(m, 20, seed=5):
        jac = m.tip_jacobians(q)[0]  # (L, 3, J)
        for i in range(m.nq):
            dq = np.zeros(m.nq)
            dq[i] = h
            fd = (m.tips_in_body(q + dq) - m.tips_in_body(q - dq)) / (2 * h)  # (L, 3)
            leg, j = divmod(i, m.joints_per_leg)
            np.testing.assert_allclose(jac[leg, :, j], fd[leg], rtol=0, atol=1e-8)


def test_axis_length_does_not_matter(tiny_model: HexapodModel) -> None:
    scaled = TINY_URDF.replace('<axis xyz="0 0.6 0.8"/>', '<axis xyz="0 3 4"/>')
    assert scaled != TINY_URDF
    other = HexapodModel(scaled, "body", ["a", "b"], list(TINY_FEET))
    Q = random_q(tiny_model, 50, seed=6)
    np.testing.assert_allclose(other.tips_in_body(Q), tiny_model.tips_in_body(Q), rtol=0,
                               atol=1e-12)


def test_ik_needs_three_joint_legs(tiny_model: HexapodModel) -> None:
    with pytest.raises(ModelError, match="3 joints"):
        tiny_model.solve_ik(np.zeros((2, 3)), np.zeros(4))


# --------------------------------------------------------------------------- URDF errors
# A minimal valid two-leg robot; each error case edits it in one place.
MINI_URDF = """<robot name="mini">
  <link name="base"><inertial><mass value="1.0"/></inertial></link>
  <joint name="a_j1" type="revolute">
    <parent link="base"/><child link="a_l1"/><origin xyz="0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="5"/>
  </joint>
  <link name="a_l1"/>
  <joint name="a_j2" type="revolute">
    <parent link="a_l1"/><child link="a_l2"/><origin xyz="0.05 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="5"/>
  </joint>
  <link name="a_l2"/>
  <joint name="a_foot_joint" type="fixed">
    <parent link="a_l2"/><child link="a_foot"/><origin xyz="0.2 0 0"/>
  </joint>
  <link name="a_foot"/>
  <joint name="b_j1" type="revolute">
    <parent link="base"/><child link="b_l1"/><origin xyz="-0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="5"/>
  </joint>
  <link name="b_l1"/>
  <joint name="b_j2" type="revolute">
    <parent link="b_l1"/><child link="b_l2"/><origin xyz="0.05 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="5"/>
  </joint>
  <link name="b_l2"/>
  <joint name="b_foot_joint" type="fixed">
    <parent link="b_l2"/><child link="b_foot"/><origin xyz="0.2 0 0"/>
  </joint>
  <link name="b_foot"/>
</robot>
"""
MINI_FEET = ["a_foot", "b_foot"]


def test_mini_urdf_is_valid() -> None:
    chains = parse_urdf(MINI_URDF, "base", MINI_FEET)
    assert chains.joint_names == ("a_j1", "a_j2", "b_j1", "b_j2")
    np.testing.assert_allclose(chains.tip_xyz, [[0.2, 0, 0], [0.2, 0, 0]])


def _edit(old: str, new: str) -> str:
    assert MINI_URDF.count(old) == 1, old
    return MINI_URDF.replace(old, new)


BAD_ATTRIBUTE_LINE = 1 + MINI_URDF.splitlines().index('  <link name="a_l2"/>')

URDF_ERRORS = {
    "unknown link": (
        _edit('<child link="a_l2"/>', '<child link="a_l9"/>'), MINI_FEET, ["a_j2", "a_l9"]),
    "prismatic joint": (
        _edit('name="b_j2" type="revolute"', 'name="b_j2" type="prismatic"'), MINI_FEET,
        ["b_j2", "prismatic"]),
    "missing foot frame": (MINI_URDF, ["a_foot", "c_foot"], ["c_foot"]),
    "different joint counts": (
        _edit('name="b_j2" type="revolute"', 'name="b_j2" type="fixed"'), MINI_FEET,
        ["a_foot: 2", "b_foot: 1"]),
    "malformed XML": (
        _edit('<link name="a_l2"/>', "<link name=a_l2/>"), MINI_FEET,
        ["XML", f"line {BAD_ATTRIBUTE_LINE}"]),
    "unclosed element": (_edit("</robot>", ""), MINI_FEET, ["XML"]),
    "revolute without limit": (
        _edit('<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="5"/>\n'
              '  </joint>\n  <link name="a_l2"/>',
              '<axis xyz="0 1 0"/>\n  </joint>\n  <link name="a_l2"/>'), MINI_FEET,
        ["a_j2", "limit"]),
    "inverted limits": (
        _edit('<parent link="b_l1"/><child link="b_l2"/><origin xyz="0.05 0 0"/>\n'
              '    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="5"/>',
              '<parent link="b_l1"/><child link="b_l2"/><origin xyz="0.05 0 0"/>\n'
              '    <axis xyz="0 1 0"/><limit lower="1" upper="-1" effort="1" velocity="5"/>'),
        MINI_FEET, ["b_j2"]),
    "zero axis": (
        _edit('<origin xyz="-0.1 0 0"/>\n    <axis xyz="0 0 1"/>',
              '<origin xyz="-0.1 0 0"/>\n    <axis xyz="0 0 0"/>'), MINI_FEET, ["b_j1", "axis"]),
    "bad origin": (
        _edit('<origin xyz="-0.1 0 0"/>', '<origin xyz="-0.1 0"/>'), MINI_FEET,
        ["b_j1", "xyz"]),
    "negative mass": (
        _edit('<mass value="1.0"/>', '<mass value="-1.0"/>'), MINI_FEET, ["base", "-1.0"]),
    "two parents": (
        _edit('<parent link="b_l1"/><child link="b_l2"/>',
              '<parent link="b_l1"/><child link="a_l2"/>'),
        MINI_FEET, ["a_l2"]),
    "foot not connected": (
        _edit('<parent link="b_l2"/><child link="b_foot"/>',
              '<parent link="b_l2"/><child link="b_toe"/>').replace(
            '<link name="b_foot"/>', '<link name="b_foot"/><link name="b_toe"/>'),
        MINI_FEET, ["b_foot", "base"]),
    "no mass": (_edit('<inertial><mass value="1.0"/></inertial>', ""), MINI_FEET, ["mass"]),
    "wrong root": (MINI_URDF.replace("robot", "sdf"), MINI_FEET, ["sdf"]),
}


@pytest.mark.parametrize(("text", "feet", "fragments"), URDF_ERRORS.values(), ids=URDF_ERRORS)
def test_urdf_errors(text: str, feet: list[str], fragments: list[str]) -> None:
    with pytest.raises(ModelError) as info:
        HexapodModel(text, "base", [f.split("_")[0] for f in feet], feet)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_unknown_base_link_lists_the_links() -> None:
    with pytest.raises(ModelError) as info:
        parse_urdf(MINI_URDF, "torso", MINI_FEET)
    assert "'torso'" in str(info.value)
    assert re.search(r"links: .*a_foot.*base", str(info.value))


def test_one_foot_frame_per_leg() -> None:
    with pytest.raises(ModelError):
        HexapodModel(MINI_URDF, "base", ["a", "b", "c"], MINI_FEET)
