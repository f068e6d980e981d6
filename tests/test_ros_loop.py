"""The closed loop over ROS 2: a simulated plate slip (MuJoCo) with hexrun's node in its own
process, every sensor sample sent to it over Fast DDS and its decisions executed by the
simulated robot (:mod:`hexsim.ros2.remote`), against the same episode with the stabiliser in
process: the same detections and recoveries; and the live run's bag, written with rosbags,
replays to the node's own decisions. Skipped when rclpy is not installed, except under CI."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from ros2_helpers import require_rclpy

from hexcache.bags.replay import ReplayOptions, replay_bag
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot
from hexsim.experiment import Setup, Trial, run_episode
from hexsim.experiment.scenario.legs import quick_legs
from hexsim.io.bag import bag_name, write_run_bag
from hexsim.ros2.remote import RemoteFactory, WarmedFactory, close_all

require_rclpy()

SEED = 1000
UNCAPPED = 30.0  # [s] a planning cap that never fires: the node plans by its own wall clock
KEEP = ("detected", "attempt", "executed", "still_critical", "resumed", "gave_up")


def _key(events: list[dict]) -> list[tuple[str, float]]:
    return [(e["event"], round(float(e["t"]), 6)) for e in events if e["event"] in KEEP]


@pytest.mark.slow
def test_a_plate_slip_over_ros2_recovers_as_in_process(
        default_config: HexstabConfig, robot: Robot, runtime_artefact: Path,
        default_toml_path: Path, tmp_path: Path) -> None:
    config = replace(default_config, runtime=replace(default_config.runtime,
                                                     plan_budget=UNCAPPED))
    setup = Setup(config, robot, load(runtime_artefact)).with_footholds()
    trial = Trial(quick_legs(robot, default_config.gait)[0], "both", seed=SEED)
    factory = RemoteFactory(runtime_artefact, default_toml_path, tmp_path / "ros2")
    try:
        live = run_episode(setup, trial, record_streams=True, make_stabiliser=factory)
    finally:
        close_all(factory)
    node = factory.made[0]  # stopped by the episode's end (SIGINT; exit code 0 checked)
    assert len(factory.made) == 1 and not node.node.running()
    local = run_episode(setup, trial, make_stabiliser=WarmedFactory(node.warm))

    assert local.recoveries, "no recovery in process: the comparison would prove nothing"
    period = 1.0 / setup.sensors.joint_rate
    assert len(live.recoveries) == len(local.recoveries)
    for a, b in zip(local.recoveries, live.recoveries, strict=True):
        assert abs(a.t_detect - b.t_detect) <= period
        assert (a.executed_paths, a.planning_calls) == (b.executed_paths, b.planning_calls)
        assert b.t_continue == pytest.approx(a.t_continue, abs=period)
    in_process = [e for e in local.events if "legs" in e or e["event"] != "detected"]
    assert _key(node.log.events) == _key(in_process)
    # every sample and path-done report answered, and the warm-up's last sample
    assert len(node.link.latencies) == len(live.streams or []) + 1

    # the live loop's streams as a bag: the replay makes the node's decisions
    bag = write_run_bag(tmp_path / bag_name("live", "mcap"), "mcap", live.streams or [],
                        robot.model.joint_names)
    runtime = replace(config.runtime, seed=SEED)
    report = replay_bag(setup.cache, runtime, bag, tmp_path / "replay",
                        ReplayOptions(plot=False))
    replayed = [json.loads(line) for line in report.files["events"].read_text().splitlines()]
    assert report.summary["path_done"] == "reported"
    assert _key(replayed) == _key(node.log.events)
