"""Any hexapod (issue 10, section 4): a generated second robot, unlike the default PhantomX
(other link, joint and leg names, legs every 60 deg, shorter links, less mass, other servos
and sensor rates), gets a cache, verifies, and walks the quick experiment through the CLI;
the tests assert what the simulator measured: the slipping foot first touches the plate at
the intended landing, the slip is detected and recovered, and plain floor gives no false
detection."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from typer.testing import CliRunner

from hexcache.build import build_cache
from hexcache.build.inspect import verify
from hexcache.cli import app
from hexgait import TripodGait
from hexrun.config import load_config
from hexrun.cycle import check_cycle_stable
from hexrun.model.kinematics import HexapodModel
from hexrun.model.robot import build_robot
from hexsim.experiment import Protocol, run_episode
from hexsim.experiment.run.protocol import make_setup
from hexsim.experiment.scenario.legs import hips_in_body, leg_positions, quick_legs
from hexsim.experiment.settings import world_from_config
from hexsim.synthetic.robots import NUMBERED_LEGS, HexapodSpec

SPEC = HexapodSpec()
"""The second robot: legs ``leg_a`` .. ``leg_f`` mounted at 30, 90, .. 330 deg on a 90 mm
hip circle, links 40 / 70 / 250 mm, 1.62 kg, 50 Hz joints, 200 Hz IMU (synthetic.robots)."""
PHANTOMX_LEGS = {"lf", "rf", "lm", "rm", "lr", "rr"}
ONSET_TOL_S = 0.1  # the foot meets the plate this close to its landing time (a step: 1.2 s)


def _rows(path: Path) -> list[dict[str, Any]]:
    with path.open(encoding="utf-8") as f:
        return [{k: (v if k in ("leg", "condition", "scenario") else float(v))
                 for k, v in row.items()} for row in csv.DictReader(f)]


def _build(toml: Path) -> Path:
    out = toml.with_suffix(".h5")
    build_cache(load_config(toml), out, seeds=6, nodes_per_tree=120, jobs=2)
    return out


def _quick_experiment(toml: Path, artefact: Path, out: Path) -> None:
    result = CliRunner().invoke(app, [
        "experiment", str(toml), "--artefact", str(artefact), "--out", str(out), "--quick",
        "--conditions", "none,both", "--jobs", "2"])
    assert result.exit_code == 0, result.output


@pytest.fixture(scope="module")
def second_toml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return SPEC.write(tmp_path_factory.mktemp("hexa60"))


@pytest.fixture(scope="module")
def second_artefact(second_toml: Path) -> Path:
    """6 trees x 120 nodes of the second robot (about 2 s)."""
    return _build(second_toml)


@pytest.fixture(scope="module")
def quick_run(second_toml: Path, second_artefact: Path,
              tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``hexcache experiment CONFIG --quick --conditions none,both`` on the second robot."""
    out = tmp_path_factory.mktemp("hexa60_quick")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MUJOCO_GL", "egl")  # the command sets it when there is no display
        _quick_experiment(second_toml, second_artefact, out)
    return out


# --------------------------------------------------------------------------- the robot
def test_the_second_robot_is_not_the_phantomx(second_toml: Path) -> None:
    config = load_config(second_toml)
    robot = build_robot(config)
    model = robot.model
    assert set(model.leg_names).isdisjoint(PHANTOMX_LEGS)
    assert not any(name.endswith(("_coxa_joint", "_femur_joint", "_tibia_joint"))
                   for name in model.joint_names)
    hips = hips_in_body(robot)
    yaw = np.degrees(np.arctan2(hips[:, 1], hips[:, 0])) % 360
    np.testing.assert_allclose(yaw, [30, 90, 150, 210, 270, 330], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(hips[:, :2], axis=1), SPEC.hip_radius)
    assert model.total_mass == pytest.approx(SPEC.total_mass)
    # its legs by position and the quick experiment's legs come from its model and gait
    positions = leg_positions(robot)
    assert positions["leg_a"] == "front left" and positions["leg_d"] == "rear right"
    assert positions["leg_b"] == "middle left" and positions["leg_e"] == "middle right"
    assert quick_legs(robot, config.gait) == ("leg_a", "leg_d")
    check_cycle_stable(robot.cmap, TripodGait(robot, config.gait).cycle())
    world = world_from_config(config)
    assert world.sensors.joint_rate == 50.0 and world.sensors.imu_rate == 200.0


def test_mirrored_axes_give_the_mirror_image_kinematics() -> None:
    """The generator's mirrored-axis robot (right femur and tibia axes (0, 1, 0)) puts its
    feet where the plain one does with those joints' angles negated."""
    mirrored = SPEC.mirrored()
    assert mirrored.axis_signs == (1, 1, 1, -1, -1, -1)  # leg_d, leg_e, leg_f are right
    feet = [SPEC.foot_frame.replace("{leg}", leg) for leg in SPEC.legs]
    plain = HexapodModel(SPEC.urdf(), SPEC.base_link, list(SPEC.legs), feet)
    other = HexapodModel(mirrored.urdf(), SPEC.base_link, list(SPEC.legs), feet)
    q = np.random.default_rng(0).uniform(-0.6, 0.6, size=(50, plain.nq))
    flip = np.ones(plain.nq)
    for leg, sign in enumerate(mirrored.axis_signs):  # type: ignore[arg-type]
        flip[3 * leg + 1: 3 * leg + 3] = sign
    np.testing.assert_allclose(other.tips_in_body(q * flip), plain.tips_in_body(q), atol=1e-12)
    assert not np.allclose(other.tips_in_body(q), plain.tips_in_body(q))


def test_the_second_robots_cache_verifies(second_artefact: Path) -> None:
    assert verify(second_artefact) == []


# --------------------------------------------------------------------------- the experiment
def test_quick_experiment_slip_lands_on_time_is_detected_and_recovered(
        second_toml: Path, quick_run: Path) -> None:
    config = load_config(second_toml)
    robot = build_robot(config)
    gait = TripodGait(robot, config.gait)
    scenario = world_from_config(config).scenario("plate")
    rows = _rows(quick_run / "runs.csv")
    assert {(r["leg"], r["condition"]) for r in rows} == {
        (leg, c) for leg in ("leg_a", "leg_d") for c in ("none", "both")}
    traces = np.load(quick_run / "traces.npz")
    for r in rows:
        leg = str(r["leg"])
        # the first contact with the plate is the intended landing, not one step early
        t_land = gait.landing_time(leg, scenario.touchdown)
        assert abs(r["t_onset_s"] - t_land) < ONSET_TOL_S, (leg, r["t_onset_s"], t_land)
        assert r["touchdown"] == scenario.touchdown
        assert r["toppled"] == 0
        if r["condition"] == "none":  # the foot really slides on the plate
            assert r["slip_m"] > 0.02 and r["detections"] == 0
            continue
        # both: the slip is detected soon after the onset, recovered, and the gait resumed
        assert r["detections"] >= 1 and r["recoveries"] >= 1 and r["unrecovered"] == 0
        assert 0.0 <= r["t_detect_s"] < 1.0
        assert 0.0 < r["t_rec_s"] < 2.0
        rec = traces[f"{leg}/both/0/recoveries"]  # (n, 3): t_detect, t_continue, calls
        assert len(rec) >= 1 and np.all(np.isfinite(rec[:, 1]))
        assert np.all(rec[:, 1] > rec[:, 0])
    summary = json.loads((quick_run / "summary.json").read_text(encoding="utf-8"))
    assert summary["legs"] == ["leg_a", "leg_d"]
    assert summary["conditions"]["both"]["topples"] == 0
    # plain floor (20 s with --quick), stabilised: no false detection
    (plain,) = _rows(quick_run / "plain.csv")
    assert plain["condition"] == "both" and plain["walk_s"] >= 19.9
    assert plain["false_detections"] == 0 and plain["toppled"] == 0
    assert math.isnan(plain["t_violation_s"])  # never left M_constr while walking
    for name in ("tables.md", "fig9_leg_a.png", "fig9_leg_d.png"):
        assert (quick_run / name).stat().st_size > 0


def test_every_trial_offset_keeps_the_previous_landing_off_the_plate(
        second_toml: Path, second_artefact: Path) -> None:
    """The protocol's trials move the plate along and across (within a tenth of this
    robot's stride) and pick the landing; the placement rule keeps every other foot off
    it, so the foot first touches it at the intended landing."""
    setup = make_setup(second_toml, second_artefact)
    gait = setup.gait
    protocol = Protocol(legs=("leg_a",), trials=3, conditions=("none",), plain_walk=False)
    trials = protocol.runs(setup.scale.stride, setup.robot.model.leg_names,  # type: ignore
                           setup.placement_problem)
    assert len({t.offset for t in trials}) == 3  # three different slips
    for trial in trials:
        assert max(map(abs, trial.offset)) <= 0.1 * setup.scale.stride + 1e-12  # type: ignore
        ep = run_episode(setup, trial)
        t_onset = ep.t_onset - ep.t_walk
        assert trial.touchdown is not None
        assert abs(t_onset - gait.landing_time("leg_a", trial.touchdown)) < ONSET_TOL_S, trial


@pytest.mark.slow
def test_quick_experiment_on_a_robot_with_a_leg_straight_ahead(tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch
                                                               ) -> None:
    """Mounts at 0, 60, .. 300 deg (a leg straight ahead, one straight back), legs L1 ..
    R1 and other joint names: no leg maps onto the paper's positions, so its tables carry
    no paper column; the slip is still met on time, detected and recovered."""
    spec = HexapodSpec(name="hexa0", first_mount_deg=0.0, legs=NUMBERED_LEGS,
                       joint_names=("{leg}_j1", "{leg}_j2", "{leg}_j3"))
    toml = spec.write(tmp_path / "robot")
    config = load_config(toml)
    robot = build_robot(config)
    assert leg_positions(robot) == {}
    legs = quick_legs(robot, config.gait)
    assert legs == ("L1", "R3")  # straight ahead (first tripod), straight back (second)
    monkeypatch.setenv("MUJOCO_GL", "egl")
    out = tmp_path / "exp"
    _quick_experiment(toml, _build(toml), out)
    gait = TripodGait(robot, config.gait)
    touchdown = world_from_config(config).scenario("plate").touchdown
    for r in _rows(out / "runs.csv"):
        assert abs(r["t_onset_s"] - gait.landing_time(str(r["leg"]), touchdown)) < ONSET_TOL_S
        assert r["toppled"] == 0
        if r["condition"] == "both":
            assert r["recoveries"] >= 1 and r["unrecovered"] == 0
    (plain,) = _rows(out / "plain.csv")
    assert plain["false_detections"] == 0
    assert "(paper)" not in (out / "tables.md").read_text(encoding="utf-8")
