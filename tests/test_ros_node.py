"""The ROS 2 node as a process over Fast DDS: ``python -m hexrun.ros.node`` started with a YAML
parameter file on a ROS domain of the test's own, fed a simulated slip's sensor streams by a
test node at their real rates (joints 35 Hz, IMU 100 Hz, sensor-data QoS), and what comes back
compared with ``hexcache replay`` of the same streams written to a bag: every status, the one
JointTrajectory, the gait commands. Bad input gives throttled warnings and ``fault``
statuses; SIGINT and SIGTERM stop it with exit code 0; a bad parameter with one line.

The test node sends each message once the node has answered the one before (every sample
gets a status), so the node sees the two topics in stamp order, as the replay does, however
loaded the machine is: nothing here depends on arrival times. Skipped when rclpy is not
installed (``pip install -e '.[ros2]'``), except under CI, which installs it.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bag_helpers import LEVEL, bag_path, closed_loop, stream_records, t_of, write_bag

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import load_runtime_config
from hexrun.ros.feed import StabiliserFeed
from hexrun.ros.gait_command import GaitCommands, parse_gait_command
from hexrun.ros.messages import imu_message, joint_state
from hexrun.ros.types import seconds_to_stamp
from hexrun.stabiliser import Stabiliser

try:
    import rclpy
    with warnings.catch_warnings():  # lark, rosidl's parser, imports the deprecated sre_parse
        warnings.simplefilter("ignore", DeprecationWarning)
        import rosidl_generator_py  # noqa: F401
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, qos_profile_sensor_data
except ImportError:
    if os.environ.get("CI"):
        raise
    pytest.skip("rclpy is not installed (pip install -e '.[ros2]')", allow_module_level=True)

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"
_DOMAINS = itertools.count()
WAIT_S = 30.0  # [s] the most any answer may take (a loaded machine); never a measured time


def domain_id() -> int:
    """A ROS domain of this test's own: five per process, chosen by the pid, so that parallel
    runs (and other helpers' tests) do not hear each other; in 100..224."""
    return 100 + (os.getpid() % 25) * 5 + next(_DOMAINS) % 5


def _yaml(params: dict[str, Any]) -> str:
    """A ROS 2 parameter file for node ``hexstab``: ``runtime.KEY`` nested as ``runtime:``."""
    lines = ["hexstab:", "  ros__parameters:"]
    nested: dict[str, Any] = {}
    for key, value in params.items():
        if key.startswith("runtime."):
            nested[key.removeprefix("runtime.")] = value
        else:
            lines.append(f"    {key}: {json.dumps(value)}")
    if nested:
        lines.append("    runtime:")
        lines += [f"      {k}: {json.dumps(v)}" for k, v in nested.items()]
    return "\n".join(lines) + "\n"


class NodeProcess:
    """``python -m hexrun.ros.node --ros-args --params-file F.yaml`` on domain ``domain``."""

    def __init__(self, folder: Path, params: dict[str, Any] | None, domain: int, *,
                 params_file: Path | None = None, extra: tuple[str, ...] = ()) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.params_file = params_file or folder / "hexstab.yaml"
        if params is not None:  # else the file is missing, or given
            self.params_file.write_text(_yaml(params), encoding="utf-8")
        self.out, self.err = folder / "stdout.txt", folder / "stderr.txt"
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain),
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        with self.out.open("wb") as out, self.err.open("wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "hexrun.ros.node", "--ros-args", "--params-file",
                 str(self.params_file), *extra], env=env, stdout=out, stderr=err,
                stdin=subprocess.DEVNULL, cwd=ROOT)

    def stop(self, sig: int) -> int:
        """Send ``sig`` and wait for the exit code."""
        self.proc.send_signal(sig)
        return self.proc.wait(timeout=WAIT_S)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=WAIT_S)

    def stderr(self) -> str:
        return self.err.read_text(encoding="utf-8", errors="replace")


class DdsPeer:
    """A test node on its own rclpy context: publishes the sensor streams, records
    ``/hexstab/status``, ``/hexstab/joint_trajectory`` and ``/hexstab/gait_command``."""

    def __init__(self, domain: int) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.node import Node
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        from hexrun.ros.node import rclpy_types

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("hexstab_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.types = rclpy_types()
        self.statuses: list[dict[str, Any]] = []
        self.trajectories: list[Any] = []
        self.gait_commands: list[str] = []
        self.joints = self.node.create_publisher(JointState, "/joint_states",
                                                 qos_profile_sensor_data)
        self.imu = self.node.create_publisher(Imu, "/imu/data", qos_profile_sensor_data)
        self.status_sub = self.node.create_subscription(
            DiagnosticStatus, "/hexstab/status", self._on_status, 1000)
        self.node.create_subscription(JointTrajectory, "/hexstab/joint_trajectory",
                                      self.trajectories.append, 10)
        latched = QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, "/hexstab/gait_command",
                                      lambda m: self.gait_commands.append(m.data), latched)

    def _on_status(self, msg: Any) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        self.statuses.append({"level": ord(msg.level), "name": msg.name, "message": msg.message,
                              "hardware_id": msg.hardware_id, **values})

    def spin_until(self, done: Callable[[], bool], what: str, node: NodeProcess) -> None:
        deadline = time.monotonic() + WAIT_S
        while not done():
            if node.proc.poll() is not None:
                pytest.fail(f"the node exited ({node.proc.returncode}) while {what}:\n"
                            f"{node.stderr()}")
            if time.monotonic() > deadline:
                pytest.fail(f"no answer within {WAIT_S} s while {what}")
            self.executor.spin_once(timeout_sec=0.002)

    def wait_for_node(self, node: NodeProcess) -> None:
        """Until the node subscribes to both inputs and its status reaches this node."""
        self.spin_until(lambda: self.joints.get_subscription_count() > 0
                        and self.imu.get_subscription_count() > 0
                        and self.status_sub.get_publisher_count() > 0,
                        "waiting for the node to start", node)

    def warm_up(self, node: NodeProcess, t_first: float) -> list[tuple[float, str, Any]]:
        """Level IMU samples stamped in the second before ``t_first`` [s], one every 50 ms
        of wall time until the node answers one, then one more answered: the ones the node
        took (those answered), to be put before the stream in the reference and the bag.

        Discovery is not symmetric: this node may see the node's subscription before the
        node's reader knows this writer, and best-effort samples sent then are lost."""
        base = round(t_first * 1e9) - 1_000_000_000
        sent: list[tuple[float, str, Any]] = []
        for k in range(390):  # up to 20 s of wall time, stamps 2.5 ms apart
            t = t_of(base + k * 2_500_000)
            sent.append((t, "imu", LEVEL))
            self.imu.publish(imu_message(t, LEVEL, self.types))
            until = time.monotonic() + 0.05
            while time.monotonic() < until and not self.statuses:
                self.executor.spin_once(timeout_sec=0.002)
            if self.statuses:
                break
        t = t_of(base + len(sent) * 2_500_000)
        self.send(node, [(t, "imu", LEVEL)], ())
        sent.append((t, "imu", LEVEL))
        answered = {s["input_t"] for s in self.statuses}
        return [x for x in sent if f"{x[0]:.9f}" in answered]

    def send(self, node: NodeProcess, samples: list[tuple[float, str, Any]],
             names: tuple[str, ...], answered: bool = True) -> None:
        """Publish ``samples`` at their stamps' pace from now; with ``answered``, each once
        the status of the one before has come back."""
        start = time.monotonic() - samples[0][0]
        for k, (t, kind, value) in enumerate(samples):
            while time.monotonic() < start + t:
                self.executor.spin_once(timeout_sec=0.001)
            if answered and k:
                stamp = f"{samples[k - 1][0]:.9f}"
                self.spin_until(lambda s=stamp: bool(self.statuses)
                                and self.statuses[-1]["input_t"] == s,
                                f"waiting for the status of sample {k - 1}", node)
            if kind == "joints":  # a joint vector, or a message made by the test
                self.joints.publish(joint_state(t, names, value, self.types)
                                    if isinstance(value, np.ndarray) else value)
            else:  # a quaternion, or a message
                self.imu.publish(imu_message(t, value, self.types)
                                 if isinstance(value, tuple) else value)
        if answered:
            last = f"{samples[-1][0]:.9f}"
            self.spin_until(lambda: bool(self.statuses)
                            and self.statuses[-1]["input_t"] == last,
                            "waiting for the last status", node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


@pytest.fixture(scope="module")
def slip(cache: StableCache) -> list[tuple[float, str, Any]]:
    """A walk, a front-left slip at 1 s and its recovery: 3 s of samples (closed_loop)."""
    samples, events = closed_loop(cache, load_runtime_config(CONFIG))
    assert [e["event"] for e in events if e["event"] != "fault"][:4] == [
        "detected", "attempt", "executed", "resumed"]
    # a second later, on the same whole nanoseconds: room for the warm-up before it
    return [(t_of(round(t * 1e9) + 1_000_000_000), kind, v) for t, kind, v in samples]


@pytest.fixture
def running(runtime_artefact: Path, tmp_path: Path) -> Iterator[Callable[..., Any]]:
    """Start a node (with ``params`` over artefact and config) and a test node on a domain
    of their own; both are stopped at the end."""
    nodes: list[NodeProcess] = []
    peers: list[DdsPeer] = []

    def start(**params: Any) -> tuple[NodeProcess, DdsPeer]:
        domain = domain_id()
        nodes.append(NodeProcess(tmp_path / f"node{len(nodes)}", {
            "artefact": str(runtime_artefact), "config": str(CONFIG), **params}, domain))
        peers.append(DdsPeer(domain))
        peers[-1].wait_for_node(nodes[-1])
        return nodes[-1], peers[-1]

    yield start
    for node in nodes:
        node.kill()
    for peer in peers:
        peer.close()


def _reference(cache: StableCache, samples: list[tuple[float, str, Any]]) -> list[Any]:
    """The decisions a stabiliser of the same config makes on the samples in stamp order
    (what ``hexcache replay`` does with a bag of them)."""
    feed = StabiliserFeed(Stabiliser(cache, load_runtime_config(CONFIG)), keep=True)
    for t, kind, value in samples:
        (feed.joints if kind == "joints" else feed.imu)(t, value)
    feed.stab.close()
    return feed.decisions


def _no_traceback(node: NodeProcess) -> None:
    text = node.stderr() + node.out.read_text(encoding="utf-8", errors="replace")
    assert "Traceback" not in text and "Exception" not in text, text


def test_a_slip_streamed_over_dds_gets_replays_statuses_and_plan(
        running: Callable[..., Any], slip: list[tuple[float, str, Any]], cache: StableCache,
        runtime_artefact: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from hexcache.cli import app

    node, tester = running()
    warm = tester.warm_up(node, slip[0][0])
    tester.send(node, slip, cache.joint_names)
    slip = warm + slip  # what the node took, in order
    statuses = tester.statuses

    # every status is the one the same stabiliser gives in process
    expected = _reference(cache, slip)
    key = ("message", "t", "reason", "phase", "plan_id")
    got = [tuple(s[k] for k in key) for s in statuses]
    want = [(str(d.kind), f"{d.t:.9f}", d.reason,
             "" if d.phase is None else repr(d.phase), str(d.plan_id)) for d in expected]
    assert got == want
    kinds = [k for k, _ in itertools.groupby(s["message"] for s in statuses)]
    start = kinds.index("continue")
    # walk, recover, wait for fresh samples after the path, resume, walk
    assert kinds[start:] == ["continue", "recover", "hold", "resume", "continue"], kinds
    resume = next(s for s in statuses if s["message"] == "resume")
    assert 0.0 <= float(resume["phase"]) < 1.0 and math.isfinite(float(resume["t_detect"]))
    levels = {"continue": 0, "resume": 0, "recover": 1, "hold": 1, "fault": 2}  # OK WARN ERROR
    assert all(s["level"] == levels[s["message"]] for s in statuses)
    assert {(s["name"], s["hardware_id"]) for s in statuses} == {("hexstab", cache_robot(cache))}

    # one trajectory, equal to the plan hexcache replay writes for a bag of the same streams
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap",
                    stream_records(slip, cache.joint_names, "mcap"))
    out = tmp_path / "replay"
    result = CliRunner().invoke(app, ["replay", str(CONFIG), "--artefact",
                                      str(runtime_artefact), "--bag", str(bag), "--out",
                                      str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    plans = json.loads((out / "plans.json").read_text(encoding="utf-8"))
    assert len(plans) == 1 and len(tester.trajectories) == 1
    msg, plan = tester.trajectories[0], plans[0]
    assert list(msg.joint_names) == plan["joint_names"] == list(cache.joint_names)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    np.testing.assert_array_equal([list(p.positions) for p in msg.points], plan["positions"])
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in msg.points] == [
        seconds_to_stamp(t) for t in plan["times"]]
    assert len(msg.points) > 2

    # the gait commands: hold until the sensors are there, walk, hold, resume at the phase
    tester.spin_until(lambda: len(tester.gait_commands) >= 4, "waiting for gait commands",
                      node)
    gait = GaitCommands("tripod")
    assert tester.gait_commands == [c for c in map(gait, expected) if c is not None]
    assert [c.split()[0] for c in tester.gait_commands] == ["hold", "walk", "hold", "resume"]
    command, fields = parse_gait_command(tester.gait_commands[-1])
    assert (command, fields["gait"]) == ("resume", "tripod")
    assert fields["phase"] == resume["phase"]
    assert fields["t"] == resume["t"]

    assert node.stop(signal.SIGINT) == 0
    _no_traceback(node)


def cache_robot(cache: StableCache) -> str:
    from hexrun.ros.node import robot_name

    return robot_name(cache.urdf_text)


def test_bad_input_gives_throttled_warnings_and_faults_then_sigterm_exits_cleanly(
        running: Callable[..., Any], slip: list[tuple[float, str, Any]],
        cache: StableCache) -> None:
    node, tester = running()
    names = cache.joint_names
    good = [s for s in slip if s[0] < slip[0][0] + 0.5]
    tester.warm_up(node, good[0][0])
    tester.send(node, good, names)
    before = len(tester.statuses)
    t_last = good[-1][0]

    # 40 joint messages lacking a joint and 5 with a NaN, 20 IMU messages without orientation,
    # over about 0.7 s: dropped by the adapters, no status, at most a warning a second each
    q = np.asarray(next(v for _, k, v in reversed(good) if k == "joints"))
    bad = []
    for i in range(45):
        t = t_last + 0.015 * (i + 1)
        if i < 40:
            msg = joint_state(t, names[1:], q[1:], tester.types)
        else:
            msg = joint_state(t, names, np.where(np.arange(q.size) == 0, np.nan, q),
                              tester.types)
        bad.append((t, "joints", msg))
        if i % 2 == 0:
            imu = imu_message(t + 0.001, (1.0, 0.0, 0.0, 0.0), tester.types)
            imu.orientation_covariance[0] = -1.0
            bad.append((t + 0.001, "imu", imu))
    t0 = time.monotonic()
    tester.send(node, bad, names, answered=False)
    # then a joint sample older than the last one the node took: the stabiliser's own check
    old = t_last - 0.2
    tester.send(node, [(old, "joints", joint_state(old, names, q, tester.types))], names,
                answered=True)
    elapsed = time.monotonic() - t0
    new = tester.statuses[before:]
    assert [s["message"] for s in new] == ["fault"], new
    assert "not after the previous sample" in new[0]["reason"] and new[0]["level"] == 2
    assert float(new[0]["t"]) == pytest.approx(old)

    assert node.stop(signal.SIGTERM) == 0
    _no_traceback(node)
    err = node.stderr()
    allowed = 1 + math.floor(elapsed)  # one a second for each problem, the first at once
    for what in ("lacks joints", "NaN or inf", "no orientation"):
        n = sum(what in line and "WARN" in line for line in err.splitlines())
        assert 1 <= n <= allowed, (what, n, err)


@pytest.mark.parametrize("case", ["missing artefact", "bad config", "wrong type",
                                  "bad value", "unknown", "missing params file"])
def test_a_bad_parameter_stops_the_node_with_one_line(case: str, runtime_artefact: Path,
                                                      tmp_path: Path) -> None:
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[runtime]\nk = 0\n", encoding="utf-8")
    params: dict[str, Any] = {"artefact": str(runtime_artefact), "config": str(CONFIG)}
    expect = {"missing artefact": "no such file", "bad config": "runtime.k",
              "wrong type": "runtime.radius_rad", "bad value": "imu_frame",
              "unknown": "'runtime.list_length'", "missing params file": "no such file"}[case]
    if case == "missing artefact":
        params["artefact"] = str(tmp_path / "none.h5")
    elif case == "bad config":
        params["config"] = str(bad_toml)
    elif case == "wrong type":
        params["runtime.radius_rad"] = "wide"
    elif case == "bad value":
        params["imu_frame"] = "nwu"
    elif case == "unknown":
        params["runtime.list_lenght"] = 20
    node = NodeProcess(tmp_path / "node", None if case == "missing params file" else params,
                       domain_id())
    assert node.proc.wait(timeout=WAIT_S) == 1
    lines = node.stderr().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and expect in lines[0], lines
    _no_traceback(node)


def test_the_documented_parameter_file_starts_the_node(runtime_artefact: Path,
                                                       tmp_path: Path) -> None:
    """docs/ros2/hexstab.yaml as it is, the artefact given on the command line after it."""
    domain = domain_id()
    node = NodeProcess(tmp_path / "node", None, domain,
                       params_file=ROOT / "docs" / "ros2" / "hexstab.yaml",
                       extra=("-p", f"artefact:={runtime_artefact}"))
    peer = DdsPeer(domain)
    try:
        peer.wait_for_node(node)
        peer.warm_up(node, 1.0)
        assert {(s["name"], s["message"], s["reason"]) for s in peer.statuses} == {
            ("hexstab", "fault", "waiting for joints")}
        assert node.stop(signal.SIGTERM) == 0
    finally:
        node.kill()
        peer.close()
    _no_traceback(node)
