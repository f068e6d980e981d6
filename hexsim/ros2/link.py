"""A link to hexrun's ROS 2 node over DDS: a node of its own (its own rclpy context and
domain) that publishes joint and IMU samples (sensor-data QoS) and path-done reports, and
records the node's ``~/status``, ``~/joint_trajectory`` and ``~/gait_command``.

Lockstep: :meth:`StabiliserLink.call` publishes one sample and waits for every status it
caused (the statuses' ``input_t`` and ``part``), so the node takes the samples in the order
sent, whatever the machine's load, and the wall time from publishing to the last status is
the message-to-status latency. :meth:`StabiliserLink.warm_up` sends level IMU samples until
the node answers: DDS discovery is not symmetric, and a best-effort sample sent just after
this node sees the node's subscription can be lost.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hexrun.errors import SimulationError
from hexrun.ros.messages import imu_message, joint_state
from hexrun.ros.types import seconds_to_stamp
from hexsim.ros2.process import NodeProcess

LEVEL = (1.0, 0.0, 0.0, 0.0)
WAIT_S = 30.0
"""[s] the most an answer may take before the link gives up (a loaded machine)."""


def on_the_wire(t: float) -> float:
    """``t`` [s] as the node reads it from a header stamp (whole nanoseconds)."""
    sec, nanosec = seconds_to_stamp(t)
    return int(sec) + int(nanosec) * 1e-9


def stamp_key(t: float) -> str:
    """How a status names the stamp of the message that caused it (``input_t``)."""
    return f"{on_the_wire(t):.9f}"


class StabiliserLink:
    """This side of the DDS link to one node (named ``node_name``) on ``domain``.

    Attributes:
        statuses: every ``~/status`` received, as dicts (level, name, message, hardware_id
            and the key-values).
        trajectories: every ``~/joint_trajectory`` received, in order.
        gait_commands: every ``~/gait_command`` line received.
        latencies: wall time from publishing a sample to its last status [s], per
            :meth:`call`; keys: the ``input_t`` of each.
    """

    def __init__(self, domain: int, joint_names: Sequence[str], *,
                 node_name: str = "hexstab", path_done_topic: str = "") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Header, String
        from trajectory_msgs.msg import JointTrajectory

        from hexrun.ros.node import rclpy_types

        self._rclpy = rclpy
        self.joint_names = tuple(joint_names)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("hexsim_link", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.types = rclpy_types()
        self._header = Header
        self.statuses: list[dict[str, Any]] = []
        self.trajectories: list[Any] = []
        self.gait_commands: list[str] = []
        self.latencies: list[float] = []
        self.keys: list[str] = []
        self.joints = self.node.create_publisher(JointState, "/joint_states",
                                                 qos_profile_sensor_data)
        self.imu = self.node.create_publisher(Imu, "/imu/data", qos_profile_sensor_data)
        self.path_done = self.node.create_publisher(Header, path_done_topic, 10) \
            if path_done_topic else None
        self.status_sub = self.node.create_subscription(
            DiagnosticStatus, f"/{node_name}/status", self._on_status, 1000)
        self.node.create_subscription(JointTrajectory, f"/{node_name}/joint_trajectory",
                                      self.trajectories.append, 10)
        latched = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, f"/{node_name}/gait_command",
                                      lambda m: self.gait_commands.append(m.data), latched)

    def _on_status(self, msg: Any) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        level = msg.level if isinstance(msg.level, int) else ord(msg.level)
        self.statuses.append({"level": level, "name": msg.name, "message": msg.message,
                              "hardware_id": msg.hardware_id, **values})

    def spin_until(self, done: Callable[[], bool], what: str, node: NodeProcess) -> None:
        """Spin until ``done()``.

        Raises:
            SimulationError: the node exited, or nothing came within :data:`WAIT_S`.
        """
        deadline = time.monotonic() + WAIT_S
        while not done():
            if not node.running():
                raise SimulationError(f"the node exited ({node.proc.returncode}) while "
                                      f"{what}:\n{node.stderr()}")
            if time.monotonic() > deadline:
                raise SimulationError(f"no answer from the node within {WAIT_S} s while "
                                      f"{what}")
            self.executor.spin_once(timeout_sec=0.002)

    def wait_for_node(self, node: NodeProcess) -> None:
        """Until the node subscribes to both inputs and its status reaches this side."""
        needs = [self.joints, self.imu] + ([self.path_done] if self.path_done else [])
        self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in needs)
                        and self.status_sub.get_publisher_count() > 0,
                        "waiting for the node to start", node)

    def publish(self, kind: str, t: float, value: Any) -> None:
        """Publish one sample: ``joints`` (q (nq,) [rad] or a JointState), ``imu`` ((w, x,
        y, z) or an Imu) or ``path_done`` (the value is ignored), stamped ``t`` [s]."""
        if kind == "joints":
            self.joints.publish(joint_state(t, self.joint_names, value, self.types)
                                if isinstance(value, np.ndarray) else value)
        elif kind == "imu":
            self.imu.publish(imu_message(t, value, self.types)
                             if isinstance(value, tuple) else value)
        else:
            if self.path_done is None:
                raise SimulationError("this link has no path-done topic")
            self.path_done.publish(self._header(stamp=self.types.time(t)))

    def _answered(self, kind: str, key: str, before: int) -> bool:
        if len(self.statuses) <= before:
            return False
        last = self.statuses[-1]
        part = last["part"].split("/")
        return (last["input"], last["input_t"]) == (kind, key) and part[0] == part[1]

    def call(self, node: NodeProcess, kind: str, t: float, value: Any) -> list[dict[str, Any]]:
        """Publish one sample and wait for all its statuses (and the trajectory of a new
        plan among them): the statuses."""
        before = len(self.statuses)
        key = stamp_key(t)
        t0 = time.perf_counter()
        self.publish(kind, t, value)
        self.spin_until(lambda: self._answered(kind, key, before),
                        f"waiting for the status of {kind} at {key} s", node)
        self.latencies.append(time.perf_counter() - t0)
        self.keys.append(key)
        plans = len({s["plan_id"] for s in self.statuses if s["message"] == "recover"})
        self.spin_until(lambda: len(self.trajectories) >= plans,
                        "waiting for a trajectory", node)
        return self.statuses[before:]

    def warm_up(self, node: NodeProcess, t_first: float) -> list[tuple[float, str, Any]]:
        """Level IMU samples stamped in the second before ``t_first`` [s], one every 50 ms
        of wall time until the node answers one, then one more answered: the ones the node
        took (those answered), in order."""
        base = round(t_first * 1e9) - 1_000_000_000
        sent: list[tuple[float, str, Any]] = []
        for k in range(390):  # up to 20 s of wall time, stamps 2.5 ms apart
            ns = base + k * 2_500_000
            t = ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9
            sent.append((t, "imu", LEVEL))
            self.publish("imu", t, LEVEL)
            until = time.monotonic() + 0.05
            while time.monotonic() < until and not self.statuses:
                self.executor.spin_once(timeout_sec=0.002)
            if self.statuses:
                break
        ns = base + len(sent) * 2_500_000
        t = ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9
        self.call(node, "imu", t, LEVEL)
        sent.append((t, "imu", LEVEL))
        answered = {s["input_t"] for s in self.statuses}
        return [x for x in sent if stamp_key(x[0]) in answered]

    def send(self, node: NodeProcess, samples: list[tuple[float, str, Any]], *,
             answered: bool = True) -> None:
        """Publish ``samples`` at their stamps' pace from now; with ``answered``, each by
        :meth:`call` (lockstep)."""
        start = time.monotonic() - samples[0][0]
        for t, kind, value in samples:
            while time.monotonic() < start + t:
                self.executor.spin_once(timeout_sec=0.001)
            if answered:
                self.call(node, kind, t, value)
            else:
                self.publish(kind, t, value)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
