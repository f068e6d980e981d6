"""Round trip through a bag: a simulated slip, written by hexsim as a bag in each format
and replayed by ``hexcache replay``, gives the closed-loop run's detections."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from bag_helpers import FORMATS

from hexcache.bags.replay import ReplayOptions, replay_bag
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig
from hexrun.model.robot import Robot
from hexsim.experiment import Episode, Setup, Trial, run_episode
from hexsim.experiment.scenario.legs import quick_legs
from hexsim.io.bag import bag_name, write_run_bag

SEED = 1000
UNCAPPED = 30.0  # [s] a planning cap that never fires: the replay plans by wall time


@pytest.fixture(scope="module")
def slip(default_config: HexstabConfig, robot: Robot, runtime_artefact: Path
         ) -> tuple[Setup, Episode]:
    """One closed-loop slip (the quick experiment's first leg, condition both), with the
    streams the controller received."""
    setup = Setup(default_config, robot, load(runtime_artefact)).with_footholds()
    leg = quick_legs(robot, default_config.gait)[0]
    return setup, run_episode(setup, Trial(leg, "both", seed=SEED), record_streams=True)


@pytest.mark.parametrize("fmt", FORMATS)
def test_replaying_a_simulated_slip_gives_the_closed_loop_detections(
        fmt: str, slip: tuple[Setup, Episode], tmp_path: Path) -> None:
    setup, ep = slip
    live = [(e["t"], e["legs"], e["angles"]) for e in ep.events if e["event"] == "detected"]
    assert live, "the simulated slip was not detected: the round trip would prove nothing"
    assert ep.streams is not None
    bag = write_run_bag(tmp_path / bag_name("slip", fmt), fmt, ep.streams,
                        setup.robot.model.joint_names)
    # the controller planned by the modelled board's clock (its cap did not fire: asserted
    # below); the replay plans by wall time, so its cap is lifted, not to depend on the load
    runtime = replace(setup.config.runtime, mode="both", seed=SEED, plan_budget=UNCAPPED)
    report = replay_bag(setup.cache, runtime, bag, tmp_path / "replay",
                        ReplayOptions(plot=False))
    s = report.summary
    events = [json.loads(line) for line in report.files["events"].read_text().splitlines()]
    assert not any(e.get("capped") for e in events + ep.events if e["event"] == "attempt")
    assert s["path_done"] == "reported"  # the executor's reports, from the bag
    replayed = [(d["t"], d["legs"], d["angles"]) for d in s["detections"]]
    assert [(legs, angles) for _, legs, angles in replayed] == \
        [(legs, angles) for _, legs, angles in live]
    assert [t for t, _, _ in replayed] == pytest.approx([t for t, _, _ in live], abs=1e-6)
    live_resumed = [e["t"] for e in ep.events if e["event"] == "resumed"]
    assert [r["t_resumed"] for r in s["recoveries"] if r["t_resumed"] is not None] == \
        pytest.approx(live_resumed, abs=1e-6)


def test_a_bad_bag_format_is_one_line(runtime_artefact: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from hexcache.cli import app

    config = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"
    result = CliRunner().invoke(app, ["experiment", str(config), "--artefact",
                                      str(runtime_artefact), "--out", str(tmp_path / "x"),
                                      "--bag", "bag2"])
    assert result.exit_code == 2  # a usage mistake
    assert result.stderr == "error: --bag: 'bag2' is not one of rosbag1, sqlite3, mcap\n"


@pytest.mark.slow
def test_the_experiment_writes_a_bag_per_run(runtime_artefact: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from hexcache.cli import app

    config = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"
    out = tmp_path / "exp"
    result = CliRunner().invoke(app, ["experiment", str(config), "--artefact",
                                      str(runtime_artefact), "--out", str(out), "--quick",
                                      "--conditions", "both", "--bag", "mcap"])
    assert result.exit_code == 0, result.output
    bags = sorted(p.name for p in (out / "bags").iterdir())
    assert len(bags) == 3 and all(name.endswith("_both_0") for name in bags), bags
    replay = CliRunner().invoke(app, ["replay", str(config), "--artefact",
                                      str(runtime_artefact), "--bag",
                                      str(out / "bags" / bags[0]), "--out", str(out / "r")])
    assert replay.exit_code == 0, replay.output
    assert "paths done as reported" in replay.stdout
