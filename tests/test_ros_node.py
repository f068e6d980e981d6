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
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bag_helpers import bag_path, closed_loop, stream_records, t_of, write_bag
from ros2_helpers import require_rclpy

from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import load_runtime_config
from hexrun.ros.feed import StabiliserFeed
from hexrun.ros.gait_command import GaitCommands, parse_gait_command
from hexrun.ros.messages import imu_message, joint_state
from hexrun.ros.types import seconds_to_stamp
from hexrun.stabiliser import Stabiliser
from hexsim.ros2.link import WAIT_S, StabiliserLink
from hexsim.ros2.process import NodeProcess, domain_id

require_rclpy()

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "phantomx_tripod.toml"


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
def running(runtime_artefact: Path, cache: StableCache,
            tmp_path: Path) -> Iterator[Callable[..., Any]]:
    """Start a node (with ``params`` over artefact and config) and a test node on a domain
    of their own; both are stopped at the end."""
    nodes: list[NodeProcess] = []
    peers: list[StabiliserLink] = []

    def start(**params: Any) -> tuple[NodeProcess, StabiliserLink]:
        domain = domain_id()
        nodes.append(NodeProcess(tmp_path / f"node{len(nodes)}", {
            "artefact": str(runtime_artefact), "config": str(CONFIG), **params}, domain))
        peers.append(StabiliserLink(domain, cache.joint_names))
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
    tester.send(node, slip)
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
    tester.send(node, good)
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
    tester.send(node, bad, answered=False)
    # then a joint sample older than the last one the node took: the stabiliser's own check
    old = t_last - 0.2
    tester.send(node, [(old, "joints", joint_state(old, names, q, tester.types))])
    elapsed = time.monotonic() - t0
    new = tester.statuses[before:]
    assert [s["message"] for s in new] == ["fault"], new
    assert "not after the previous sample" in new[0]["reason"] and new[0]["level"] == 2
    assert float(new[0]["t"]) == pytest.approx(old)

    assert node.stop(signal.SIGTERM) == 0
    _no_traceback(node)
    err = node.stderr()
    # one a second for each problem, the first at once (the node's span of them is the
    # test's give or take the last IMU messages' processing: ceil, not floor)
    allowed = 1 + math.ceil(elapsed)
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
                                                       cache: StableCache,
                                                       tmp_path: Path) -> None:
    """docs/ros2/hexstab.yaml as it is, the artefact given on the command line after it."""
    domain = domain_id()
    node = NodeProcess(tmp_path / "node", None, domain,
                       params_file=ROOT / "docs" / "ros2" / "hexstab.yaml",
                       extra=("-p", f"artefact:={runtime_artefact}"))
    peer = StabiliserLink(domain, cache.joint_names)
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
