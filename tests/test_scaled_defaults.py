"""The ``[runtime]`` lengths a config leaves out are derived from the robot's foot reach
(:func:`hexrun.config.scaled_to`): by the config reader from ``stance.foot_reach_mm``, and by
the stabiliser from the reach stored with the artefact."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest

from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig, config_from_dict, load_config, scaled_to
from hexrun.config.runtime import (
    JOINT_SPEED_PER_VELOCITY_LIMIT,
    PATH_TIP_STEP_PER_REACH,
    TRACK_SPEED_PER_REACH,
    TRACK_TRAVEL_PER_REACH,
)
from hexrun.errors import ArtefactValueError, ConfigError
from hexrun.stabiliser import Stabiliser
from hexsim.synthetic.robots import HexapodSpec

LENGTHS = {"track_travel": "track_travel_mm", "track_speed": "track_speed_mm_s",
           "path_tip_step": "path_tip_step_mm"}


def _lengths(cfg: RuntimeConfig) -> dict[str, float]:
    return {name: getattr(cfg, name) for name in LENGTHS}


def test_the_default_config_derives_the_values_it_states(
        default_toml_data: dict[str, Any], config_dir: Path, default_config: Any) -> None:
    stated = _lengths(default_config.runtime)
    assert stated == {"track_travel": 0.02, "track_speed": 0.25, "path_tip_step": 0.003}
    for key in LENGTHS.values():
        del default_toml_data["runtime"][key]
    derived = config_from_dict(default_toml_data, config_dir).runtime
    for name, value in stated.items():
        assert getattr(derived, name) == pytest.approx(value, rel=1e-12), name


def test_a_robot_with_another_reach_gets_lengths_that_scale_with_it(tmp_path: Path) -> None:
    big, small = HexapodSpec(foot_reach=0.16), HexapodSpec(name="small", tibia=0.15,
                                                           body_height=0.11, foot_reach=0.12)
    a = load_config(big.write(tmp_path / "big")).runtime
    b = load_config(small.write(tmp_path / "small")).runtime
    assert a.track_travel == pytest.approx(0.16 / TRACK_TRAVEL_PER_REACH)
    assert a.track_speed == pytest.approx(0.16 / TRACK_SPEED_PER_REACH)
    assert a.path_tip_step == pytest.approx(0.16 / PATH_TIP_STEP_PER_REACH)
    for name in LENGTHS:
        assert getattr(b, name) / getattr(a, name) == pytest.approx(0.12 / 0.16), name


def test_a_length_the_toml_sets_is_kept(tmp_path: Path) -> None:
    spec = HexapodSpec(extra_toml={"runtime": {"track_travel_mm": 7.5}})
    cfg = load_config(spec.write(tmp_path)).runtime
    assert cfg.track_travel == 0.0075  # as written, not derived
    assert cfg.track_speed == pytest.approx(spec.foot_reach / TRACK_SPEED_PER_REACH)


def test_a_bad_reach_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"stance\.foot_reach_mm"):
        scaled_to(RuntimeConfig(), math.nan)
    given = RuntimeConfig(track_travel=0.01, track_speed=0.1, path_tip_step=0.002)
    assert scaled_to(given, math.nan) is given  # nothing to derive: the reach is not asked


def test_the_stabiliser_derives_them_from_the_artefact_s_reach(runtime_artefact: Path) -> None:
    cache = load(runtime_artefact)
    reach = cache.config["stance"]["foot_reach"]
    stab = Stabiliser(cache, RuntimeConfig())
    assert stab.config.track_travel == pytest.approx(reach / TRACK_TRAVEL_PER_REACH)
    assert stab._tracker.travel_limit == stab.config.track_travel
    assert stab._tracker.speed_limit == pytest.approx(reach / TRACK_SPEED_PER_REACH)
    half = dataclasses.replace(
        cache, config={**cache.config, "stance": {**cache.config["stance"],
                                                  "foot_reach": reach / 2}})
    assert Stabiliser(half, RuntimeConfig()).config.path_tip_step == pytest.approx(
        reach / 2 / PATH_TIP_STEP_PER_REACH)
    bare = dataclasses.replace(cache, config={})
    with pytest.raises(ArtefactValueError, match="track_travel_mm"):
        Stabiliser(bare, RuntimeConfig())
    kept = RuntimeConfig(track_travel=0.01, track_speed=0.1, path_tip_step=0.002)
    assert Stabiliser(bare, kept).config.track_travel == 0.01


def test_the_joint_speed_is_a_part_of_the_urdf_s_velocity_limit(runtime_artefact: Path,
                                                                default_config: Any) -> None:
    cache = load(runtime_artefact)
    slowest = float(cache.model.velocity_limit.min())
    assert default_config.runtime.joint_speed == 2.0  # the default config states it
    assert default_config.runtime.joint_speed == pytest.approx(
        slowest / JOINT_SPEED_PER_VELOCITY_LIMIT, rel=1e-12)  # ... as derived
    stab = Stabiliser(cache, RuntimeConfig())
    assert stab.config.joint_speed == slowest / JOINT_SPEED_PER_VELOCITY_LIMIT
    assert scaled_to(RuntimeConfig(), 0.2, 6.0).joint_speed == 6.0 / 5.1
    assert scaled_to(RuntimeConfig(), 0.2).joint_speed is None  # no URDF: left to the robot
    with pytest.raises(ConfigError, match="velocity limits"):
        scaled_to(RuntimeConfig(), 0.2, math.inf)  # a URDF without velocity limits


def test_the_push_is_a_change_of_speed_in_units_of_the_robot_s_tipping_speed(
        tmp_path: Path, default_config: Any) -> None:
    """impulse = m x PUSH_FROUDE x sqrt(g h): the default robot's derived push is its stated
    m x 1 m/s to 0.1 %, and a lower robot gets a smaller change of speed."""
    import numpy as np

    from hexgait import TripodGait
    from hexrun.model.robot import build_robot
    from hexsim.experiment import world_from_config
    from hexsim.experiment.scenario.placement import PUSH_FROUDE, robot_scale

    def scale(config: Any) -> Any:
        robot = build_robot(config)
        return robot_scale(robot, TripodGait(robot, config.gait), np.zeros((6, 1, 2)))

    phantom = scale(default_config)
    assert world_from_config(default_config).scenario("push").impulse == phantom.mass * 1.0
    assert phantom.push_impulse / phantom.mass == pytest.approx(1.0, rel=1e-3)
    low = scale(load_config(HexapodSpec(body_height=0.11, tibia=0.15, foot_reach=0.15)
                            .write(tmp_path)))
    assert 0.09 < low.com_height < 0.12  # the CoM a little below B's origin, 110 mm up
    assert low.push_impulse / low.mass == pytest.approx(PUSH_FROUDE * math.sqrt(
        9.81 * low.com_height))
    assert low.push_impulse / low.mass < 0.6  # m/s: the same push would tip it further
