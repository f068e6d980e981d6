"""A ROS 2 node around the Stabiliser: a thin layer over :mod:`hexrun.ros.messages` and
:class:`~hexrun.ros.feed.StabiliserFeed`. rclpy is imported only inside :func:`main`, and
this node is untested on these machines (no ROS 2 here): docs/ros2.md.

Run: ``python3 -m hexrun.ros.node --ros-args -p artefact:=/path/cache.h5``.
"""

from __future__ import annotations

from typing import Any

from hexrun.artefact.reader import load
from hexrun.config import RUNTIME_KEYS, RuntimeConfig, load_runtime_config, runtime_from_dict
from hexrun.errors import HexstabError
from hexrun.events import EventLog
from hexrun.ros.feed import StabiliserFeed
from hexrun.ros.messages import (
    JointStateAdapter,
    decision_status,
    imu_orientation,
    joint_trajectory,
)
from hexrun.stabiliser import Kind, Stabiliser

NODE_PARAMETERS = {"artefact": "", "config": "", "joint_topic": "/joint_states",
                   "imu_topic": "/imu/data", "imu_frame": "flu", "allow_extra_joints": False,
                   "event_log": ""}
"""The node's own parameters and their defaults (``config``: a TOML whose ``[runtime]``
table gives the defaults of the runtime parameters; ``event_log``: a JSON-lines file)."""


def runtime_parameters(config: RuntimeConfig | None = None) -> dict[str, Any]:
    """The ``[runtime]`` keys with the values of ``config`` (default: RuntimeConfig()), in
    the TOML's units: what the node declares as ROS parameters."""
    cfg = config or RuntimeConfig()
    return {key: getattr(cfg, name) * scale if scale != 1.0 else getattr(cfg, name)
            for name, (key, scale) in RUNTIME_KEYS.items()}


def runtime_from_parameters(values: dict[str, Any]) -> RuntimeConfig:
    """Validate ROS parameter values exactly as the config's ``[runtime]`` table.

    Raises:
        ConfigError: an unknown key or a bad value (named as ``runtime.KEY``).
    """
    return runtime_from_dict(dict(values), source="ROS parameters")


def main(args: list[str] | None = None) -> None:  # pragma: no cover - needs ROS 2
    """Spin the node until shutdown."""
    import rclpy

    rclpy.init(args=args)
    node = _make_node()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


def rclpy_types() -> Any:  # pragma: no cover - needs ROS 2
    """:class:`~hexrun.ros.types.MessageTypes` of rclpy's generated message modules."""
    from builtin_interfaces.msg import Duration, Time
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Quaternion, Vector3
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from hexrun.ros.types import MessageTypes

    classes = {"Time": Time, "Duration": Duration, "Header": Header, "Quaternion": Quaternion,
               "Vector3": Vector3, "JointState": JointState, "Imu": Imu,
               "JointTrajectory": JointTrajectory, "JointTrajectoryPoint": JointTrajectoryPoint,
               "DiagnosticStatus": DiagnosticStatus, "KeyValue": KeyValue}
    return MessageTypes(classes, byte_as_bytes=True, store="rclpy")


def _parameters(node: Any) -> tuple[dict[str, Any], RuntimeConfig]:  # pragma: no cover
    """Declare and read the node's own parameters, then the runtime's (their defaults from
    the ``config`` TOML when given): the node's values and the validated runtime config."""
    for name, default in NODE_PARAMETERS.items():
        node.declare_parameter(name, default)
    p = {n: node.get_parameter(n).value for n in NODE_PARAMETERS}
    defaults = load_runtime_config(p["config"]) if p["config"] else None
    for key, value in runtime_parameters(defaults).items():
        node.declare_parameter(key, value)
    runtime = runtime_from_parameters(
        {key: node.get_parameter(key).value for key, _ in RUNTIME_KEYS.values()})
    return p, runtime


def _make_node() -> Any:  # pragma: no cover - needs ROS 2
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from trajectory_msgs.msg import JointTrajectory

    class StabiliserNode(Node):  # type: ignore[misc]
        """Subscribes JointState and Imu, publishes ~/joint_trajectory and ~/status."""

        def __init__(self) -> None:
            super().__init__("hexstab")
            p, runtime = _parameters(self)
            self.cache = load(p["artefact"])
            self.types = rclpy_types()
            self.stab = Stabiliser(self.cache, runtime,
                                   log=EventLog(p["event_log"] or None))
            self.feed = StabiliserFeed(self.stab)
            self.adapt = JointStateAdapter(self.cache.joint_names,
                                           allow_extra=p["allow_extra_joints"])
            self.imu_frame = p["imu_frame"]
            self.trajectory = self.create_publisher(JointTrajectory, "~/joint_trajectory", 10)
            self.status = self.create_publisher(DiagnosticStatus, "~/status", 10)
            self.create_subscription(JointState, p["joint_topic"], self._on_joints,
                                     qos_profile_sensor_data)
            self.create_subscription(Imu, p["imu_topic"], self._on_imu,
                                     qos_profile_sensor_data)
            self._plan_id = 0

        def _on_joints(self, msg: Any) -> None:
            try:
                reading = self.adapt(msg)
            except HexstabError as exc:
                self.get_logger().warning(str(exc), throttle_duration_sec=1.0)
                return
            self._publish(self.feed.joints(reading.t, reading.q))

        def _on_imu(self, msg: Any) -> None:
            try:
                reading = imu_orientation(msg, self.imu_frame)
            except HexstabError as exc:
                self.get_logger().warning(str(exc), throttle_duration_sec=1.0)
                return
            self._publish(self.feed.imu(reading.t, reading.quat))

        def _publish(self, decisions: list[Any]) -> None:
            for d in decisions:
                self.status.publish(decision_status(d, self.types))
                if d.kind is Kind.RECOVER and d.plan_id != self._plan_id:
                    self._plan_id = d.plan_id
                    msg = joint_trajectory(d, self.cache.joint_names, self.types)
                    msg.header.stamp = self.types.time(0.0)  # zero: the controller starts now
                    self.trajectory.publish(msg)

        def close(self) -> None:
            self.stab.close()

    return StabiliserNode()


if __name__ == "__main__":  # pragma: no cover
    main()
