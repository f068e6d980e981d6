"""The simulated world: its TOML tables, the terrain (plates, hole, slope), pushes, gear play
and payload, the scenario library's placement, and the randomised protocol's draws."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hexrun.config import HexstabConfig, config_from_dict
from hexrun.errors import ConfigError, ConfigProblemsError
from hexrun.geometry import roll_pitch_from_quaternions
from hexrun.model.robot import Robot
from hexsim.experiment import Randomised, Trial, setup_for, world_from_config
from hexsim.experiment.run.randomised import SLIP_PARAMETERS
from hexsim.experiment.scenario.event import KINDS
from hexsim.experiment.scenario.placement import (
    HOLE_DEPTH_LIFTS,
    PLATE_LENGTH_STRIDES,
    PUSH_FROUDE,
    event_onset,
    place_event,
)
from hexsim.world import Hole, PlateConfig, SimConfig, Terrain, build_sim


def _world(data: dict[str, Any], config_dir: Path) -> Any:
    return world_from_config(config_from_dict(data, base_dir=config_dir))


# --------------------------------------------------------------------------- the TOML tables
def test_the_default_world_comes_from_the_toml(default_world: Any) -> None:
    w = default_world
    assert w.sensors.joint_rate == 35.0
    assert w.sensors.joint_resolution == pytest.approx(math.radians(0.29))
    assert w.sim.compliance == pytest.approx(math.radians(18.56))
    assert w.sim.backlash == pytest.approx(math.radians(1.0))
    assert (w.baseline.kp, w.baseline.ki, w.baseline.kd) == (0.25, 16.0, 0.02)  # tuned
    assert list(w.scenarios) == list(KINDS)  # the library, every kind
    assert w.scenario("plate").friction == 0.05
    with pytest.raises(ConfigError, match="one of plate, ice"):
        w.scenario("mud")


def test_world_keys_are_checked_with_the_closest_known_key(default_toml_data: dict[str, Any],
                                                          config_dir: Path) -> None:
    default_toml_data["sim"]["servo_complience_deg"] = 9.0
    with pytest.raises(ConfigError, match="did you mean 'servo_compliance_deg'"):
        _world(default_toml_data, config_dir)


def test_every_world_problem_is_reported_at_once(default_toml_data: dict[str, Any],
                                                 config_dir: Path) -> None:
    default_toml_data["sim"]["timestep_s"] = "fast"
    default_toml_data["scenario"]["plate"]["frictoin"] = 0.1
    default_toml_data["scenario"]["mud"] = {"friction": 0.2}  # not a kind: needs 'kind'
    with pytest.raises(ConfigProblemsError) as info:
        _world(default_toml_data, config_dir)
    keys = {p.key for p in info.value.problems}
    assert {"sim.timestep_s", "scenario.plate.frictoin", "scenario.mud.kind"} <= keys


def test_a_named_scenario_of_a_kind(default_toml_data: dict[str, Any], config_dir: Path) -> None:
    default_toml_data["scenario"]["wet"] = {"kind": "ice", "friction": 0.2, "size_mm": [100, 200]}
    w = _world(default_toml_data, config_dir)
    wet = w.scenario("wet")
    assert (wet.kind, wet.friction, wet.size) == ("ice", 0.2, (0.1, 0.2))
    with pytest.raises(ConfigError, match=r"scenario\.wet\.friction"):
        replace(wet, friction=0.0)


# --------------------------------------------------------------------------- the terrain
def test_terrain_heights_plates_and_holes() -> None:
    hole = Hole((1.0, 0.0), (0.2, 0.1), 0.05)
    plate = PlateConfig((0.0, 0.5), (0.2, 0.2), thickness=0.002, friction=0.1)
    t = Terrain((plate,), hole)
    h = t.height_at(np.array([[1.0, 0.0], [1.0, 0.2], [0.0, 0.5], [5.0, 5.0]]))
    assert h.tolist() == pytest.approx([0.0, 0.05, 0.052, 0.05])  # in, slab, plate, slab
    g = Terrain(slope=math.radians(5)).gravity()
    assert g == pytest.approx((0.0, -9.81 * math.sin(math.radians(5)),
                               -9.81 * math.cos(math.radians(5))))


def test_a_foot_over_the_hole_finds_no_ground(default_config: HexstabConfig,
                                              robot: Robot) -> None:
    leg = 0
    tip = robot.tips_nominal_in_body[leg, :2]
    terrain = Terrain(hole=Hole((float(tip[0]), float(tip[1])), (0.1, 0.1), 0.05))
    sim = build_sim(default_config, SimConfig(terrain=terrain, settle_time=0.0), robot=robot)
    # the robot stands on the slab; the foot over the opening hangs 50 mm above the plane
    assert sim.base_pos()[2] == pytest.approx(0.05 + default_config.stance.body_height
                                              + float(sim.foot_radius[0]), abs=0.003)
    sim.step(250)
    contacts = sim.foot_contacts()
    assert not contacts.floor[leg] and contacts.floor[np.arange(6) != leg].all()


def test_on_a_slope_the_imu_reads_gravity_and_the_truth_the_ground(
        default_config: HexstabConfig, robot: Robot, default_world: Any) -> None:
    slope = math.radians(5)
    sim = build_sim(default_config, replace(default_world.sim, terrain=Terrain(slope=slope)),
                    robot=robot)
    roll_g, _ = roll_pitch_from_quaternions(sim.imu().quat)
    roll_l, pitch_l = sim.roll_pitch()
    assert roll_g == pytest.approx(slope, abs=math.radians(0.5))  # left side uphill
    assert abs(roll_l) < math.radians(0.5) and abs(pitch_l) < math.radians(0.5)


def test_a_push_changes_the_body_speed(default_config: HexstabConfig, robot: Robot) -> None:
    sim = build_sim(default_config, SimConfig(), robot=robot)
    x0 = sim.base_pos()
    impulse = 0.3 * sim.total_mass  # 0.3 m/s sideways
    sim.set_base_force(np.array([0.0, impulse / 0.05, 0.0]))
    sim.step(25)  # 50 ms
    sim.set_base_force(np.zeros(3))
    sim.step(25)
    assert sim.base_pos()[1] - x0[1] > 0.002  # it moved left (the feet resist part of it)


def test_gear_play_and_payload(default_config: HexstabConfig, robot: Robot) -> None:
    stiff = build_sim(default_config, SimConfig(), robot=robot)
    loose = build_sim(default_config, SimConfig(backlash=math.radians(2.0), payload=0.5),
                      robot=robot)
    assert loose.total_mass == pytest.approx(stiff.total_mass + 0.5)
    assert loose.model.njnt == stiff.model.njnt + robot.model.nq  # one play joint per servo
    sag_stiff = np.abs(stiff.q() - robot.q_nominal).max()
    sag_loose = np.abs(loose.q() - robot.q_nominal).max()
    assert sag_loose > sag_stiff + math.radians(0.5)  # the encoder reads the link, play too


# --------------------------------------------------------------------------- the library
@pytest.fixture(scope="module")
def measured(default_config: HexstabConfig, robot: Robot) -> Any:
    return setup_for(default_config, robot, None).with_footholds()


def test_events_are_scaled_to_the_robot(measured: Any, default_world: Any) -> None:
    s, gait = measured, measured.gait
    names = s.robot.model.leg_names
    fh = s.footholds[:, 1]
    for kind in KINDS:
        sc = default_world.scenario(kind)
        ev = place_event(sc, Trial(names[0], "none"), gait, s.footholds, s.scale)
        if kind in ("plate", "slope"):
            (plate,) = ev.terrain.plates
            assert plate.contains(fh[0]) and plate.size[0] == pytest.approx(
                PLATE_LENGTH_STRIDES * s.scale.stride)
            assert ev.terrain.slope == (sc.slope if kind == "slope" else 0.0)
        elif kind == "ice":
            assert len(ev.terrain.plates) == 2 and len(ev.legs) == 2
            partner = names[ev.legs[1]]
            assert gait.tripod_of(partner) == gait.tripod_of(names[0])
            assert all(p.contains(fh[leg]) for p, leg in zip(ev.terrain.plates, ev.legs,
                                                            strict=True))
        elif kind == "hole":
            assert ev.terrain.hole.contains(fh[0])
            assert ev.terrain.hole.depth == pytest.approx(HOLE_DEPTH_LIFTS * s.scale.lift)
        else:
            push = ev.push
            assert push.force[1] * push.duration == pytest.approx(sc.impulse)  # the config's
            derived = place_event(replace(sc, impulse=None), Trial(names[0], "none"), gait,
                                  s.footholds, s.scale).push
            assert derived.force[1] * derived.duration == pytest.approx(
                s.scale.mass * PUSH_FROUDE * math.sqrt(9.81 * s.scale.com_height))
            assert push.t_start == pytest.approx(gait.landing_time(names[0], 1)
                                                 + gait.period / 4)


def test_onset_rules() -> None:
    assert event_onset("plate", True, 0.5, False, 0.0, 0.01, 1.0, None)
    assert not event_onset("plate", False, 0.0, True, 0.0, 0.01, 1.0, None)
    assert event_onset("hole", False, 0.055, True, 0.05, 0.01, 1.0, None)
    assert not event_onset("hole", False, 0.07, True, 0.05, 0.01, 1.0, None)  # still above
    assert not event_onset("hole", False, 0.0, False, 0.05, 0.01, 1.0, None)  # not over it


def test_randomised_draws_are_seeded_per_slip() -> None:
    legs = ("a", "b", "c", "d", "e", "f")
    small, large = Randomised(3, seed=7), Randomised(50, seed=7)
    stride = 0.1
    assert [small.draw(i, legs, stride) for i in range(3)] == [
        large.draw(i, legs, stride) for i in range(3)]
    assert small.draw(0, legs, stride) != Randomised(3, seed=8).draw(0, legs, stride)
    p = SLIP_PARAMETERS
    for i in range(50):
        name, t = large.draw(i, legs, stride)
        assert name in KINDS and t.leg in legs
        assert p["friction"][0] <= t.friction <= p["friction"][1]
        assert p["noise"][0] <= t.noise <= p["noise"][1]
        assert max(abs(v) for v in t.offset) <= p["offset_strides"] * stride
        assert t.touchdown in (1, 2)
    with pytest.raises(ConfigError):
        Randomised(0)
