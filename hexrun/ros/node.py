"""The ROS 2 node around the Stabiliser (``hexstab-node``, or ``python -m hexrun.ros.node``): a
thin layer over :mod:`hexrun.ros.messages`, :class:`~hexrun.ros.feed.StabiliserFeed` (the feed
``hexcache replay`` runs on bags), :mod:`hexrun.ros.parameters` and
:mod:`hexrun.ros.gait_command`. rclpy is imported only when the node runs. SIGINT and SIGTERM
stop it with exit code 0; a bad parameter stops it with one line and exit code 1.
docs/ros2.md.

Run: ``hexstab-node --ros-args --params-file hexstab.yaml`` (or ``-p artefact:=cache.h5``).
"""

from __future__ import annotations

import itertools
import math
import signal
import sys
import threading
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hexrun.artefact.reader import load
from hexrun.errors import HexstabError
from hexrun.events import EventLog
from hexrun.ros.feed import StabiliserFeed
from hexrun.ros.gait_command import GaitCommands
from hexrun.ros.messages import (
    JointStateAdapter,
    decision_status,
    imu_orientation,
    joint_trajectory,
    stamp_to_seconds,
)
from hexrun.ros.parameters import (
    NODE_PARAMS,
    RUNTIME_PREFIX,
    node_params,
    parameter_tables,
    ros_value,
    runtime_from_parameters,
    runtime_shown,
    unknown_parameter,
)
from hexrun.ros.types import MessageTypes
from hexrun.stabiliser import Kind, Stabiliser

NODE_NAME = "hexstab"
WARN_EVERY_S = 1.0
"""[s] a refused message's warning is repeated at most this often (for each problem)."""
SPIN_PERIOD_S = 0.1
"""[s] the longest the node waits for a message before it looks at the stop flag (how soon
it stops after SIGINT or SIGTERM)."""
USAGE = """usage: hexstab-node --ros-args --params-file FILE.yaml | -p artefact:=CACHE.h5 ...

The stabiliser as a ROS 2 node: subscribes to sensor_msgs/JointState and sensor_msgs/Imu,
publishes ~/status (diagnostic_msgs/DiagnosticStatus), ~/joint_trajectory
(trajectory_msgs/JointTrajectory) and ~/gait_command (std_msgs/String). docs/ros2.md.
"""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT or SIGTERM (exit code 0), or stop on a bad parameter with
    one line on stderr (exit code 1)."""
    args = list(sys.argv if argv is None else argv)
    mine = args[1:args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if "-h" in mine or "--help" in mine:
        print(USAGE + "\n" + "\n\n".join(parameter_tables().values()))
        return 0
    stop = _stop_on_signals()
    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
    except ImportError as exc:
        print(f"error: the ROS 2 node needs rclpy ({exc.name}): pip install -e '.[ros2]'",
              file=sys.stderr)
        return 1
    missing = _missing_parameter_file(args)
    if missing:
        print(f"error: parameter file {missing}: no such file", file=sys.stderr)
        return 1
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl's own argument errors: a bad --ros-args, a missing file
        print(f"error: ROS 2 arguments: {_one_line(exc)}", file=sys.stderr)
        return 1
    node = None
    try:
        node = _make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except HexstabError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _stop_on_signals() -> threading.Event:
    """A flag SIGINT and SIGTERM set (instead of rclpy's handlers, which raise out of spin)."""
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def _missing_parameter_file(args: list[str]) -> str:
    """The first ``--params-file FILE`` of the ROS arguments that does not exist ("" if
    none; rcl's own message for it takes two lines)."""
    ros = args[args.index("--ros-args"):] if "--ros-args" in args else []
    for flag, value in itertools.pairwise(ros):
        if flag == "--params-file" and not Path(value).is_file():
            return value
    return ""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) < 300 else text[:297] + "..."


def rclpy_types() -> MessageTypes:
    """:class:`~hexrun.ros.types.MessageTypes` of rclpy's generated message modules."""
    from builtin_interfaces.msg import Duration, Time
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Quaternion, Vector3
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    classes = {"Time": Time, "Duration": Duration, "Header": Header, "Quaternion": Quaternion,
               "Vector3": Vector3, "JointState": JointState, "Imu": Imu,
               "JointTrajectory": JointTrajectory, "JointTrajectoryPoint": JointTrajectoryPoint,
               "DiagnosticStatus": DiagnosticStatus, "KeyValue": KeyValue}
    return MessageTypes(classes, byte_as_bytes=True, store="rclpy")


def robot_name(urdf_text: str) -> str:
    """The ``<robot name=...>`` of a URDF ("" when it has none)."""
    try:
        return ET.fromstring(urdf_text).get("name", "")
    except ET.ParseError:
        return ""


def _read_parameters(node: Any) -> tuple[Any, Any]:
    """Declare the node's parameters (read-only: they are read at start-up), then read them
    through :mod:`hexrun.ros.parameters`: the node's values and the runtime config.

    Raises:
        ConfigError: an unknown parameter, a bad or mistyped value, an unreadable config.
    """
    from rcl_interfaces.msg import ParameterDescriptor

    overrides = getattr(node, "_parameter_overrides", None)  # what the user gave
    given = {name: p.value for name, p in (overrides or {}).items()}
    unknown = unknown_parameter(given)
    if unknown is not None:
        raise unknown

    def declare(name: str, default: Any, meaning: str) -> Any:
        descriptor = ParameterDescriptor(description=meaning, read_only=True,
                                         dynamic_typing=True)
        shown = ros_value(default)
        value = node.declare_parameter(name, shown, descriptor).value
        if overrides is None and (type(value) is not type(shown) or value != shown):
            given[name] = value  # an rclpy without the overrides: a changed value was given
        return value

    params = node_params({p.key: declare(p.key, None if p.required else p.default, p.meaning)
                          for p in NODE_PARAMS})
    shown = runtime_shown(runtime_from_parameters(params.config, {}))
    for name, value in shown.items():
        declare(name, value, "the [runtime] key of the same name (docs/config.md)")
    runtime = runtime_from_parameters(
        params.config, {n: v for n, v in given.items() if n.startswith(RUNTIME_PREFIX)})
    return params, runtime


def _make_node() -> Any:
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.node import Node
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header, String
    from trajectory_msgs.msg import JointTrajectory

    class StabiliserNode(Node):  # type: ignore[misc]
        """Subscribes JointState and Imu; publishes ~/status, ~/joint_trajectory and
        ~/gait_command."""

        def __init__(self) -> None:
            super().__init__(NODE_NAME)
            self.stab: Stabiliser | None = None
            p, runtime = _read_parameters(self)
            self.cache = load(p.artefact)
            self.types = rclpy_types()
            self.hardware_id = p.hardware_id or robot_name(self.cache.urdf_text)
            self.stab = Stabiliser(self.cache, runtime, log=EventLog(p.event_log))
            self.feed = StabiliserFeed(self.stab, path_done="reported" if p.path_done_topic
                                       else "planned")
            self.adapt = JointStateAdapter(self.cache.joint_names,
                                           allow_extra=p.allow_extra_joints)
            self.imu_frame = p.imu_frame
            self.gait = GaitCommands(p.gait)
            self.trajectory = self.create_publisher(JointTrajectory, "~/joint_trajectory", 10)
            self.status = self.create_publisher(DiagnosticStatus, "~/status", 100)
            latched = QoSProfile(depth=1, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
            self.gait_command = self.create_publisher(String, "~/gait_command", latched)
            self.create_subscription(JointState, p.joint_topic, self._on_joints,
                                     qos_profile_sensor_data)
            self.create_subscription(Imu, p.imu_topic, self._on_imu, qos_profile_sensor_data)
            if p.path_done_topic:
                self.create_subscription(Header, p.path_done_topic, self._on_path_done, 10)
            self._plan_id = 0
            self._warned: dict[str, float] = {}
            self.get_logger().info(
                f"stabilising {self.hardware_id or 'the robot'} from {p.joint_topic} and "
                f"{p.imu_topic} ({self.cache.n_points:,} stable configurations, mode "
                f"{runtime.mode})")

        def _on_joints(self, msg: Any) -> None:
            try:
                reading = self.adapt(msg)
            except HexstabError as exc:
                self._warn(exc)
                return
            self._publish(self.feed.joints(reading.t, reading.q), "joints", reading.t)

        def _on_imu(self, msg: Any) -> None:
            try:
                reading = imu_orientation(msg, self.imu_frame)
            except HexstabError as exc:
                self._warn(exc)
                return
            self._publish(self.feed.imu(reading.t, reading.quat), "imu", reading.t)

        def _on_path_done(self, msg: Any) -> None:
            try:
                t = stamp_to_seconds(msg.stamp)
            except HexstabError as exc:
                self._warn(exc)
                return
            self._publish([self.feed.path_done(t)], "path_done", t)

        def _warn(self, exc: Exception) -> None:
            """A warning for a refused message, at most every WARN_EVERY_S for each
            problem (rclpy's own throttle is per line of code: one problem would hide
            another)."""
            text, now = str(exc), time.monotonic()
            if now - self._warned.get(text, -math.inf) < WARN_EVERY_S:
                return
            if len(self._warned) > 256:  # a stream of ever new problems: forget the old
                self._warned.clear()
            self._warned[text] = now
            self.get_logger().warning(text)

        def _publish(self, decisions: list[Any], source: str, input_t: float) -> None:
            """Publish what ``decisions`` (caused by a message of ``source``, joints, imu
            or path_done, stamped ``input_t``) say."""
            for i, d in enumerate(decisions):
                status = decision_status(d, self.types, name=self.get_name(),
                                         hardware_id=self.hardware_id, input_t=input_t)
                status.values += [
                    self.types.KeyValue(key="input", value=source),
                    self.types.KeyValue(key="part", value=f"{i + 1}/{len(decisions)}"),
                    self.types.KeyValue(key="mode", value=self.feed.stab.mode.value)]
                self.status.publish(status)
                if d.kind is Kind.RECOVER and d.plan_id != self._plan_id:
                    self._plan_id = d.plan_id
                    msg = joint_trajectory(d, self.cache.joint_names, self.types)
                    msg.header.stamp = self.types.time(0.0)  # zero: the controller starts now
                    self.trajectory.publish(msg)
                line = self.gait(d)
                if line is not None:
                    self.gait_command.publish(String(data=line))

        def close(self) -> None:
            if self.stab is not None:
                self.stab.close()

    return StabiliserNode()


if __name__ == "__main__":
    raise SystemExit(main())
