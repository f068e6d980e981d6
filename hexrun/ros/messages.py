"""ROS message adapters: sensor_msgs/JointState and sensor_msgs/Imu in, a ``recover``
decision out as trajectory_msgs/JointTrajectory and any decision as a status message.

Pure functions over message objects read by attribute, so rosbags' classes and rclpy's
alike work; output classes come from a :class:`~hexrun.ros.types.MessageTypes`. A bad
message raises one :class:`~hexrun.errors.MessageError`. Frames and conventions:
docs/frames.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from hexrun.errors import MessageError
from hexrun.ros.types import MessageTypes

IMU_FRAMES = ("flu", "frd")
"""IMU conventions: ``flu`` is ROS REP-103 (body x forward, y left, z up, in a z-up world);
``frd`` is an AHRS that reports its body as x forward, y right, z down in a north-east-down
world."""

_H = math.sqrt(0.5)
_ENU_FROM_NED = (0.0, _H, _H, 0.0)  # (w, x, y, z): 180 deg about (1, 1, 0) / sqrt 2
_FRD_FROM_FLU = (0.0, 1.0, 0.0, 0.0)  # 180 deg about x


def stamp_to_seconds(stamp: Any) -> float:
    """A builtin_interfaces/Time (``sec``, ``nanosec``) in seconds [s]."""
    try:
        return int(stamp.sec) + int(stamp.nanosec) * 1e-9
    except (AttributeError, TypeError, ValueError) as exc:
        raise MessageError(f"header stamp {stamp!r} has no integer sec and nanosec") from exc


class JointReading(NamedTuple):
    """Joint angles from one JointState: ``t`` [s] (header stamp) and ``q`` (nq,) [rad] in
    the artefact's joint order."""

    t: float
    q: np.ndarray


class JointStateAdapter:
    """sensor_msgs/JointState -> the joint vector in the artefact's order, by name.

    Args:
        joint_names: the artefact's joint names (``StableCache.joint_names``).
        allow_extra: ignore joints the robot model does not have (grippers, a head);
            by default a message naming them is refused.

    The name -> column map is computed once per distinct ``name`` list, so a steady stream
    costs one fancy-index per message.
    """

    def __init__(self, joint_names: Sequence[str], *, allow_extra: bool = False) -> None:
        self.joint_names = tuple(joint_names)
        if not self.joint_names or len(set(self.joint_names)) != len(self.joint_names):
            raise MessageError(f"joint names must be distinct and non-empty: "
                               f"{self.joint_names!r}")
        self.allow_extra = allow_extra
        self._order: dict[tuple[str, ...], np.ndarray] = {}

    def __call__(self, msg: Any) -> JointReading:
        """Convert one message.

        Raises:
            MessageError: names missing, extra or repeated; ``position`` empty, of another
                length than ``name``, or not finite.
        """
        try:
            names = tuple(str(n) for n in msg.name)
            position = np.asarray(msg.position, dtype=float).reshape(-1)
            t = stamp_to_seconds(msg.header.stamp)
        except (AttributeError, TypeError, ValueError) as exc:
            raise MessageError(f"not a sensor_msgs/JointState ({exc})") from exc
        order = self._order.get(names)
        if order is None:
            order = self._order[names] = self._map(names)
        if position.size == 0:
            raise MessageError("JointState has an empty position array")
        if position.size != len(names):
            raise MessageError(f"JointState has {len(names)} names but {position.size} "
                               "positions")
        q = position[order]
        if not np.all(np.isfinite(q)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(q))]
            raise MessageError(f"JointState position is NaN or inf for {', '.join(bad)}")
        return JointReading(t, q)

    def _map(self, names: tuple[str, ...]) -> np.ndarray:
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise MessageError(f"JointState names {', '.join(twice)} more than once")
        missing = [n for n in self.joint_names if n not in names]
        if missing:
            raise MessageError(f"JointState lacks joints {', '.join(missing)} "
                               f"(it has {', '.join(names) or 'none'})")
        extra = [n for n in names if n not in self.joint_names]
        if extra and not self.allow_extra:
            raise MessageError(f"JointState has joints the robot model does not: "
                               f"{', '.join(extra)} (allow them with allow_extra / "
                               "--ignore-extra-joints)")
        index = {n: i for i, n in enumerate(names)}
        return np.array([index[n] for n in self.joint_names], dtype=np.intp)


class ImuReading(NamedTuple):
    """Orientation from one Imu: ``t`` [s] (header stamp) and ``quat`` (w, x, y, z) of the
    body (x forward, y left, z up) in a gravity-aligned z-up frame, hexrun's convention."""

    t: float
    quat: tuple[float, float, float, float]


def imu_orientation(msg: Any, frame: str = "flu") -> ImuReading:
    """sensor_msgs/Imu -> (time, quaternion) in hexrun's convention.

    Args:
        msg: the message.
        frame: ``"flu"`` (REP-103, the default) or ``"frd"`` (an NED/FRD AHRS: converted).

    Raises:
        MessageError: no orientation (``orientation_covariance[0] == -1``), an all-zero or
            non-finite quaternion, or an unknown ``frame``.
    """
    if frame not in IMU_FRAMES:
        raise MessageError(f"unknown IMU frame {frame!r}; one of {', '.join(IMU_FRAMES)}")
    try:
        t = stamp_to_seconds(msg.header.stamp)
        cov = np.asarray(msg.orientation_covariance, dtype=float).reshape(-1)
        o = msg.orientation
        quat = (float(o.w), float(o.x), float(o.y), float(o.z))
    except (AttributeError, TypeError, ValueError) as exc:
        raise MessageError(f"not a sensor_msgs/Imu ({exc})") from exc
    if cov.size and cov[0] == -1.0:
        raise MessageError("Imu message has no orientation (orientation_covariance[0] = -1)")
    if not all(math.isfinite(v) for v in quat):
        raise MessageError(f"Imu orientation {quat} is not finite")
    if not any(quat):
        raise MessageError("Imu orientation is all zeros (not set)")
    if frame == "frd":
        quat = _mul(_mul(_ENU_FROM_NED, quat), _FRD_FROM_FLU)
    return ImuReading(t, quat)


def _mul(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product of (w, x, y, z) quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


# --------------------------------------------------------------------------- output
def joint_trajectory(decision: Any, joint_names: Sequence[str], types: MessageTypes,
                     frame_id: str = "") -> Any:
    """A ``recover`` decision as trajectory_msgs/JointTrajectory: one point per path state
    (its ``command`` when the decision has one, else its ``path``), ``time_from_start`` the
    decision's ``times`` [s], header stamped with the decision time.

    Raises:
        MessageError: not a ``recover`` decision, or its path does not fit ``joint_names``.
    """
    path, times = getattr(decision, "path", None), getattr(decision, "times", None)
    if str(getattr(decision, "kind", "")) != "recover" or path is None or times is None:
        raise MessageError("only a recover decision (with a path) becomes a JointTrajectory")
    command = getattr(decision, "command", None)  # the path less the servos' sag, if set
    path = np.asarray(path if command is None else command, dtype=float)
    times = np.asarray(times, dtype=float)
    if path.ndim != 2 or path.shape[1] != len(joint_names) or times.shape != path.shape[:1]:
        raise MessageError(f"path {path.shape} and times {times.shape} do not fit "
                           f"{len(joint_names)} joints")
    empty = np.zeros(0)
    points = [types.JointTrajectoryPoint(positions=row.copy(), velocities=empty,
                                         accelerations=empty, effort=empty,
                                         time_from_start=types.duration(float(ts)))
              for row, ts in zip(path, times, strict=True)]
    return types.JointTrajectory(header=types.header(float(decision.t), frame_id),
                                 joint_names=list(joint_names), points=points)


_LEVELS = {"continue": 0, "resume": 0, "recover": 1, "hold": 1, "fault": 2}
"""diagnostic_msgs/DiagnosticStatus level per decision kind: OK, WARN, ERROR."""


def decision_status(decision: Any, types: MessageTypes, name: str = "hexstab",
                    hardware_id: str = "", input_t: float | None = None) -> Any:
    """Any decision as diagnostic_msgs/DiagnosticStatus: level OK (continue, resume), WARN
    (recover, hold) or ERROR (fault); ``message`` is the kind; ``values`` hold t [s], kind,
    reason, phase (exact, ``repr``; empty unless ``resume``), plan_id, t_detect [s] (empty
    unless known), planning_calls, executed_paths, terminal, detected (this call detected a
    slip), states_checked (by this call's planning attempt; empty if it made none) and, when
    given, input_t: the stamp [s] of the message that caused the decision (a repeated
    ``recover`` keeps its first ``t``)."""
    kind = str(decision.kind)
    phase = "" if decision.phase is None else repr(float(decision.phase))
    t_detect = float(getattr(decision, "t_detect", math.nan))
    attempt = getattr(decision, "attempt", None)
    values = [types.KeyValue(key=k, value=v) for k, v in (
        ("t", f"{float(decision.t):.9f}"), ("kind", kind), ("reason", decision.reason),
        ("phase", phase), ("plan_id", str(decision.plan_id)),
        ("t_detect", f"{t_detect:.9f}" if math.isfinite(t_detect) else ""),
        ("planning_calls", str(getattr(decision, "planning_calls", 0))),
        ("executed_paths", str(getattr(decision, "executed_paths", 0))),
        ("terminal", str(bool(getattr(decision, "terminal", False))).lower()),
        ("detected", str(bool(getattr(decision, "detected", False))).lower()),
        ("states_checked", "" if attempt is None else str(int(attempt.states_checked))),
        *([] if input_t is None else [("input_t", f"{float(input_t):.9f}")]))]
    return types.DiagnosticStatus(level=types.byte(_LEVELS.get(kind, 2)), name=name,
                                  message=kind, hardware_id=hardware_id, values=values)


def joint_state(t: float, joint_names: Sequence[str], q: Any, types: MessageTypes,
                frame_id: str = "") -> Any:
    """sensor_msgs/JointState stamped ``t`` [s] with positions ``q`` (nq,) [rad] (what an
    encoder driver publishes; used to write bags)."""
    position = np.array(q, dtype=float).reshape(-1)
    if position.size != len(joint_names):
        raise MessageError(f"{position.size} positions for {len(joint_names)} joints")
    return types.JointState(header=types.header(t, frame_id), name=list(joint_names),
                            position=position, velocity=np.zeros(0), effort=np.zeros(0))


def imu_message(t: float, quat_wxyz: Any, types: MessageTypes, gyro: Any = None,
                frame_id: str = "imu_link") -> Any:
    """sensor_msgs/Imu stamped ``t`` [s]: orientation (w, x, y, z), the angular velocity
    (3,) [rad/s] when given (else marked unknown), no linear acceleration."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    unknown = np.array([-1.0] + [0.0] * 8)
    rate = np.zeros(3) if gyro is None else np.asarray(gyro, dtype=float)
    return types.Imu(header=types.header(t, frame_id),
                     orientation=types.Quaternion(x=x, y=y, z=z, w=w),
                     orientation_covariance=np.zeros(9),
                     angular_velocity=types.Vector3(x=float(rate[0]), y=float(rate[1]),
                                                    z=float(rate[2])),
                     angular_velocity_covariance=unknown if gyro is None else np.zeros(9),
                     linear_acceleration=types.Vector3(x=0.0, y=0.0, z=0.0),
                     linear_acceleration_covariance=unknown.copy())
