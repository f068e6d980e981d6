"""ROS message adapters, on rosbags' real message classes (serialised and read back)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from hexrun.errors import MessageError
from hexrun.geometry import roll_pitch_from_quaternion
from hexrun.ros.messages import (
    JointStateAdapter,
    decision_status,
    imu_message,
    imu_orientation,
    joint_state,
    joint_trajectory,
)
from hexrun.ros.types import MessageTypes, seconds_to_stamp
from hexrun.stabiliser import Decision, Kind

NAMES = ("a_hip", "a_knee", "b_hip", "b_knee")
STORES = ("ros2_humble", "ros1_noetic")


def _roundtrip(msg: object, store: str) -> object:
    """Serialise with the store's wire format and read it back: what a bag gives."""
    ts = get_typestore(Stores(store))
    if store.startswith("ros1"):
        return ts.deserialize_ros1(ts.serialize_ros1(msg, msg.__msgtype__), msg.__msgtype__)
    return ts.deserialize_cdr(ts.serialize_cdr(msg, msg.__msgtype__), msg.__msgtype__)


@pytest.fixture(params=STORES)
def types(request: pytest.FixtureRequest) -> MessageTypes:
    return MessageTypes.from_rosbags(request.param)


def _state(types: MessageTypes, names: list[str], position: list[float],
           t: float = 12.5) -> object:
    msg = types.JointState(header=types.header(t), name=names,
                           position=np.array(position, dtype=float),
                           velocity=np.zeros(0), effort=np.zeros(0))
    return _roundtrip(msg, types.store)


def test_joint_state_is_mapped_by_name_into_the_artefact_order(types: MessageTypes) -> None:
    adapt = JointStateAdapter(NAMES)
    msg = _state(types, ["b_knee", "a_hip", "b_hip", "a_knee"], [4.0, 1.0, 3.0, 2.0])
    t, q = adapt(msg)
    assert t == pytest.approx(12.5, abs=1e-9)
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0, 4.0])
    msg2 = _state(types, ["b_knee", "a_hip", "b_hip", "a_knee"], [8.0, 5.0, 7.0, 6.0], 12.6)
    np.testing.assert_array_equal(adapt(msg2).q, [5.0, 6.0, 7.0, 8.0])  # the cached map


@pytest.mark.parametrize(("names", "position", "match"), [
    (["a_hip", "a_knee", "b_hip"], [1.0, 2.0, 3.0], "lacks joints b_knee"),
    (["a_hip", "a_knee", "b_hip", "b_knee", "gripper"], [1, 2, 3, 4, 5],
     "joints the robot model does not: gripper"),
    (["a_hip", "a_knee", "b_hip", "a_hip"], [1, 2, 3, 4], "names a_hip more than once"),
    (["a_hip", "a_knee", "b_hip", "b_knee"], [], "empty position array"),
    (["a_hip", "a_knee", "b_hip", "b_knee"], [1.0, 2.0], "4 names but 2 positions"),
    (["a_hip", "a_knee", "b_hip", "b_knee"], [1.0, math.nan, 3.0, 4.0],
     "NaN or inf for a_knee"),
])
def test_bad_joint_states_are_refused_with_a_clear_error(
        types: MessageTypes, names: list[str], position: list[float], match: str) -> None:
    with pytest.raises(MessageError, match=match):
        JointStateAdapter(NAMES)(_state(types, names, position))


def test_extra_joints_can_be_allowed(types: MessageTypes) -> None:
    msg = _state(types, ["gripper", *NAMES], [9.0, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(JointStateAdapter(NAMES, allow_extra=True)(msg).q,
                                  [1.0, 2.0, 3.0, 4.0])


def test_a_message_of_another_type_is_refused(types: MessageTypes) -> None:
    imu = imu_message(1.0, (1, 0, 0, 0), types)
    with pytest.raises(MessageError, match="not a sensor_msgs/JointState"):
        JointStateAdapter(NAMES)(imu)
    with pytest.raises(MessageError, match="not a sensor_msgs/Imu"):
        imu_orientation(_state(types, list(NAMES), [1, 2, 3, 4]))


def _quat(axis: str, angle: float) -> tuple[float, float, float, float]:
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    return {"x": (c, s, 0.0, 0.0), "y": (c, 0.0, s, 0.0), "z": (c, 0.0, 0.0, s)}[axis]


def _mul(a: tuple, b: tuple) -> tuple:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def test_imu_orientation_in_rep103(types: MessageTypes) -> None:
    q = _mul(_quat("z", 0.7), _mul(_quat("y", 0.05), _quat("x", -0.03)))  # yaw, pitch, roll
    t, quat = imu_orientation(_roundtrip(imu_message(3.25, q, types), types.store))
    assert t == pytest.approx(3.25, abs=1e-9)
    roll, pitch = roll_pitch_from_quaternion(*quat)
    assert (roll, pitch) == pytest.approx((-0.03, 0.05), abs=1e-12)


@pytest.mark.parametrize("heading", [0.0, 1.2, -2.5])
def test_an_ned_frd_imu_is_converted_and_naively_flips_the_pitch(
        types: MessageTypes, heading: float) -> None:
    """A robot nose up by 4 deg and left side up by 3 deg. An NED/FRD AHRS reports that as
    yaw about z-down, then pitch +4 deg (FRD: nose up) and roll +3 deg (FRD: right side
    down). hexrun's convention (REP-103): pitch -4 deg (positive is nose down), roll +3 deg
    (positive is left side up)."""
    nose_up, left_up = math.radians(4), math.radians(3)
    q_ned_frd = _mul(_quat("z", heading), _mul(_quat("y", nose_up), _quat("x", left_up)))
    msg = _roundtrip(imu_message(1.0, q_ned_frd, types), types.store)
    _, quat = imu_orientation(msg, frame="frd")
    assert roll_pitch_from_quaternion(*quat) == pytest.approx((left_up, -nose_up), abs=1e-12)
    _, naive = imu_orientation(msg)  # read as if it were REP-103: the pitch sign is wrong
    assert roll_pitch_from_quaternion(*naive) == pytest.approx((left_up, nose_up), abs=1e-12)


def test_imu_without_orientation_is_refused(types: MessageTypes) -> None:
    msg = imu_message(1.0, (1.0, 0.0, 0.0, 0.0), types)
    msg.orientation_covariance[0] = -1.0
    with pytest.raises(MessageError, match="no orientation"):
        imu_orientation(_roundtrip(msg, types.store))
    with pytest.raises(MessageError, match="all zeros"):
        imu_orientation(imu_message(1.0, (0.0, 0.0, 0.0, 0.0), types))
    with pytest.raises(MessageError, match="not finite"):
        imu_orientation(imu_message(1.0, (math.nan, 0.0, 0.0, 0.0), types))
    with pytest.raises(MessageError, match="unknown IMU frame"):
        imu_orientation(msg, frame="ned")


def test_a_recover_decision_becomes_a_joint_trajectory(types: MessageTypes) -> None:
    path = np.arange(12.0).reshape(3, 4) / 10
    times = np.array([0.0, 0.25, 1.5000000004])
    d = Decision(Kind.RECOVER, 101.2, path=path, times=times, plan_id=3, reason="attempt 1")
    msg = _roundtrip(joint_trajectory(d, NAMES, types), types.store)
    assert list(msg.joint_names) == list(NAMES)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == seconds_to_stamp(101.2)
    np.testing.assert_array_equal([p.positions for p in msg.points], path)
    got = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    np.testing.assert_allclose(got, times, atol=1e-9)
    with pytest.raises(MessageError, match="only a recover decision"):
        joint_trajectory(Decision(Kind.HOLD, 1.0), NAMES, types)
    with pytest.raises(MessageError, match="do not fit 3 joints"):
        joint_trajectory(d, NAMES[:3], types)


@pytest.mark.parametrize(("kind", "level"), [(Kind.CONTINUE, 0), (Kind.RESUME, 0),
                                             (Kind.HOLD, 1), (Kind.FAULT, 2)])
def test_every_decision_has_a_status(types: MessageTypes, kind: Kind, level: int) -> None:
    phase = 0.25 if kind is Kind.RESUME else None
    d = Decision(kind, 7.5, phase=phase, reason="why")
    msg = _roundtrip(decision_status(d, types), types.store)
    values = {kv.key: kv.value for kv in msg.values}
    assert (msg.level, msg.message, values["kind"], values["reason"]) == (level, kind.value,
                                                                         kind.value, "why")
    assert values["phase"] == ("0.25" if phase else "")
    assert (values["detected"], values["states_checked"]) == ("false", "")
    assert float(values["t"]) == 7.5


def test_joint_state_builder_round_trips_through_the_adapter(types: MessageTypes) -> None:
    q = np.array([0.1, -0.2, 0.3, -0.4])
    msg = _roundtrip(joint_state(2.0, NAMES, q, types), types.store)
    np.testing.assert_array_equal(JointStateAdapter(NAMES)(msg).q, q)
    with pytest.raises(MessageError, match="3 positions for 4 joints"):
        joint_state(2.0, NAMES, q[:3], types)


def test_stamps_round_to_the_nanosecond() -> None:
    assert seconds_to_stamp(1.5) == (1, 500_000_000)
    assert seconds_to_stamp(2.000000001) == (2, 1)
    assert seconds_to_stamp(-0.25) == (-1, 750_000_000)  # ROS: nanosec in [0, 1e9)
    with pytest.raises(MessageError):
        seconds_to_stamp(math.inf)


def test_unknown_store_is_refused() -> None:
    with pytest.raises(MessageError, match="unknown ROS type store"):
        MessageTypes.from_rosbags("ros3")


def test_hexrun_ros_imports_neither_rosbags_nor_rclpy() -> None:
    code = ("import sys, hexrun.ros, hexrun.ros.node\n"
            "print(','.join(m for m in ('rosbags', 'rclpy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ""
