"""The MuJoCo stand-in of the robot: built from the URDF, stands, walks, slips on the plate,
and its sensor streams have the real robot's rates, resolution and frames."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("mujoco")

from hexgait import TripodGait
from hexrun.config import HexstabConfig
from hexrun.errors import ConfigError, SimulationError
from hexrun.geometry import rotation_local_body
from hexrun.model.robot import Robot
from hexsim.world import (
    ImuSample,
    JointSample,
    PlateConfig,
    SensorConfig,
    SensorStreams,
    Sim,
    SimConfig,
    Terrain,
    build_sim,
)

SERVO_HZ = 35.0  # the default config's joint rate ([sim] joint_rate_hz)


@pytest.fixture(scope="module")
def sensors(default_world: Any) -> SensorConfig:
    """The default robot's sensor streams (35 Hz joints at 0.29 deg, 100 Hz IMU)."""
    assert default_world.sensors.joint_rate == SERVO_HZ
    return default_world.sensors


def _on(plate: PlateConfig | None) -> Terrain:
    return Terrain(() if plate is None else (plate,))


@pytest.fixture(scope="module")
def sim(default_config: HexstabConfig, robot: Robot) -> Sim:
    """Plain floor; every test resets it before use."""
    return build_sim(default_config, robot=robot)


@pytest.fixture(scope="module")
def gait(default_config: HexstabConfig, robot: Robot) -> TripodGait:
    return TripodGait(robot, default_config.gait)


def _quat_yzx(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """(w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll), written out independently of hexsim."""
    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
        return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
    qz = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    qy = np.array([math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    qx = np.array([math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0])
    return mul(mul(qz, qy), qx)


def _walk(sim: Sim, gait: TripodGait, seconds: float,
          sensors: SensorConfig) -> dict[str, np.ndarray]:
    """Drive the gait through the 35 Hz servo bus from gait.q(0); log at every bus tick."""
    sim.reset(gait.q(0.0))
    streams = SensorStreams(sim, replace(sensors, seed=1))
    n = round(seconds * SERVO_HZ)
    Q = gait.q(gait.phase_at(np.arange(n) / SERVO_HZ))  # (n, nq), one batch
    log: dict[str, list] = {"base": [], "rp": [], "tips": [], "body": [], "qvel": [],
                            "plate": []}
    for k in range(n):
        streams.command(Q[k])
        streams.advance_to((k + 1) / SERVO_HZ)
        log["base"].append(sim.base_pos())
        log["rp"].append(sim.roll_pitch())
        log["tips"].append(sim.tips_in_world())
        log["body"].append(sim.body_touches_floor())
        log["qvel"].append(sim.qvel())
        log["plate"].append(sim.foot_contacts().plate)
    return {key: np.array(v) for key, v in log.items()}


# --------------------------------------------------------------------------- the model
def test_model_is_the_urdf_robot(sim: Sim, robot: Robot) -> None:
    assert sim.joint_names == robot.model.joint_names
    assert sim.model.nu == len(robot.model.joint_names) == 18
    assert sim.actuated_joint_names == robot.model.joint_names
    assert sim.total_mass == pytest.approx(robot.model.total_mass, rel=0.01)
    assert sim.dt == pytest.approx(0.002)
    np.testing.assert_allclose(sim.foot_radius, 0.012)


def test_tip_kinematics_agree_with_hexrun(sim: Sim, robot: Robot) -> None:
    sim.reset(settle_time=0.0)
    roll, pitch, yaw = 0.04, -0.03, 0.0
    base = np.array([0.1, -0.2, 0.5])
    sim.set_base_pose(base, _quat_yzx(yaw, pitch, roll))
    expected = (rotation_local_body(np.array(roll), np.array(pitch))
                @ robot.model.tips_in_body(robot.q_nominal[None])[0].T).T + base
    np.testing.assert_allclose(sim.tips_in_world(), expected, atol=1e-9)


@pytest.mark.parametrize(("roll", "pitch", "yaw"),
                         [(0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (-0.03, 0.04, 0.0),
                          (0.02, -0.06, 0.7)])
def test_roll_pitch_convention(sim: Sim, roll: float, pitch: float, yaw: float) -> None:
    sim.reset(settle_time=0.0)
    sim.set_base_pose(np.array([0.0, 0.0, 0.4]), _quat_yzx(yaw, pitch, roll))
    assert sim.roll_pitch() == pytest.approx((roll, pitch), abs=1e-12)
    quiet = SensorConfig(joint_noise=0.0, imu_noise=0.0, gyro_noise=0.0)
    imu = next(s for s in SensorStreams(sim, quiet).advance(1) if isinstance(s, ImuSample))
    assert (imu.roll, imu.pitch) == pytest.approx((roll, pitch), abs=1e-9)
    # the physical meaning: positive pitch puts the nose down, positive roll the left side up
    legs = sim.legs
    tips_z = dict(zip(legs, sim.tips_in_world()[:, 2], strict=True))
    front = (tips_z["lf"] + tips_z["rf"]) / 2
    rear = (tips_z["lr"] + tips_z["rr"]) / 2
    left = (tips_z["lf"] + tips_z["lm"] + tips_z["lr"]) / 3
    right = (tips_z["rf"] + tips_z["rm"] + tips_z["rr"]) / 3
    if yaw == 0.0:
        assert np.sign(rear - front) == np.sign(pitch) or pitch == 0.0
        assert np.sign(left - right) == np.sign(roll) or roll == 0.0


# --------------------------------------------------------------------------- standing
def test_stands_at_the_nominal_height(sim: Sim, default_config: HexstabConfig) -> None:
    sim.reset()
    assert sim.time == 0.0
    assert np.all(sim.foot_contacts().floor)
    assert not sim.body_touches_floor()
    nominal = default_config.stance.body_height + float(sim.foot_radius[0])
    assert sim.base_pos()[2] == pytest.approx(nominal, abs=0.005)
    z0 = sim.base_pos()[2]
    tips0 = sim.tips_in_world()
    heights, tilts = [], []
    for _ in range(100):  # 2 s
        sim.step(10)
        heights.append(sim.base_pos()[2])
        tilts.append(max(abs(a) for a in sim.roll_pitch()))
    assert np.max(np.abs(np.array(heights) - z0)) < 0.003
    assert max(tilts) < math.radians(0.5)
    assert not sim.body_touches_floor()
    creep = np.linalg.norm((sim.tips_in_world() - tips0)[:, :2], axis=1) / 2.0  # [m/s]
    assert np.all(creep < 0.5e-3), f"stance-foot creep {creep * 1000} mm/s"


def test_servo_torque_is_limited_to_the_urdf_effort(sim: Sim) -> None:
    sim.reset()
    q = sim.q()
    q[0] += 1.0  # a big coxa jump on a loaded stance leg
    sim.set_targets(q)
    sim.step(5)
    assert abs(sim.joint_torques()[0]) == pytest.approx(1.8, rel=1e-6)


# --------------------------------------------------------------------------- the plate
@pytest.mark.parametrize("friction", [0.05, 0.3])
def test_plate_really_lowers_friction(default_config: HexstabConfig, robot: Robot,
                                      friction: float) -> None:
    """The splayed stance needs mu of about 0.4-0.5 at every foot: a foot on the plate
    slides outward while the robot settles; the same foot on the floor stays put."""
    leg = robot.model.leg_names.index("lf")
    centre = tuple(robot.tips_nominal_in_body[leg, :2])
    moved = {}
    for plate in (None, PlateConfig(centre=centre, friction=friction)):
        s = build_sim(default_config, SimConfig(terrain=_on(plate), settle_time=0.0), robot=robot)
        tips0 = s.tips_in_world()
        s.step(500)  # 1 s
        moved[plate is None] = float(np.linalg.norm((s.tips_in_world() - tips0)[leg, :2]))
        on_plate = s.foot_contacts().plate
        assert list(on_plate) == [plate is not None and i == leg for i in range(len(s.legs))]
    assert moved[True] < 0.5e-3, f"on the floor the foot moved {moved[True] * 1000:.2f} mm"
    assert moved[False] > 5e-3, f"on the plate the foot moved only {moved[False] * 1000:.2f} mm"


def test_walking_foot_slips_on_the_plate(default_config: HexstabConfig, robot: Robot,
                                         gait: TripodGait, sensors: SensorConfig) -> None:
    """The plate placed where lf stood after its first landing on plain floor: lf slides
    during that stance, on the floor not."""
    leg = robot.model.leg_names.index("lf")
    k0 = round(gait.landing_time("lf", 0) * SERVO_HZ) + 1  # lf (tripod 0) lands at t = period
    k1 = k0 + round(gait.period / 2 * SERVO_HZ) - 2  # just before it lifts off

    def walk(plate: PlateConfig | None) -> dict[str, np.ndarray]:
        s = build_sim(default_config, SimConfig(terrain=_on(plate)), robot=robot)
        return _walk(s, gait, 2.0 * gait.period, sensors)

    floor = walk(None)
    foothold = floor["tips"][k0 + round(0.1 * SERVO_HZ), leg, :2]  # 0.1 s after the landing
    plate = PlateConfig(centre=(float(foothold[0]), float(foothold[1])), friction=0.1)
    slip = {}
    for on_plate_run, log in ((False, floor), (True, walk(plate))):
        slip[on_plate_run] = float(np.linalg.norm(log["tips"][k1, leg, :2]
                                                  - log["tips"][k0, leg, :2]))
        on_plate = log["plate"][k0:k1, leg].mean()  # a sliding foot chatters on the plate
        assert (on_plate > 0.5) if on_plate_run else (on_plate == 0.0)
        assert not log["body"].any()
    assert slip[False] < 2e-3, f"on the floor the stance foot moved {slip[False] * 1000:.2f} mm"
    assert slip[True] > 10e-3, f"on the plate it slid only {slip[True] * 1000:.2f} mm"


# --------------------------------------------------------------------------- sensors
def test_sensor_rates_timestamps_and_quantisation(sim: Sim, sensors: SensorConfig) -> None:
    sim.reset()
    cfg = replace(sensors, seed=3)
    samples = SensorStreams(sim, cfg).advance_to(2.0)
    joints = [s for s in samples if isinstance(s, JointSample)]
    imu = [s for s in samples if isinstance(s, ImuSample)]
    assert abs(len(joints) - 70) <= 1
    assert abs(len(imu) - 200) <= 1
    for stream, period in ((joints, 1 / 35), (imu, 1 / 100)):
        t = np.array([s.t for s in stream])
        assert t[0] == 0.0
        assert np.all(np.abs(np.diff(t) - period) <= sim.dt + 1e-12)
        assert all(s.t_arrival == s.t for s in stream)
    assert [s.t_arrival for s in samples] == sorted(s.t_arrival for s in samples)
    q = np.array([s.q for s in joints])
    steps = q / math.radians(0.29)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.unique(q[:, 1]).size >= 2  # the noise does move the reading by whole steps


def test_sensor_noise_is_seeded(sim: Sim, sensors: SensorConfig) -> None:
    def run(seed: int) -> np.ndarray:
        sim.reset()
        out = SensorStreams(sim, replace(sensors, seed=seed)).advance_to(0.2)
        return np.concatenate([s.q if isinstance(s, JointSample) else s.quat for s in out])
    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_imu_latency(sim: Sim, sensors: SensorConfig) -> None:
    sim.reset()
    samples = SensorStreams(sim, replace(sensors, imu_latency=0.02)).advance_to(2.0)
    imu = [s for s in samples if isinstance(s, ImuSample)]
    assert abs(len(imu) - 198) <= 1
    assert all(s.t_arrival - s.t == pytest.approx(0.02, abs=sim.dt) for s in imu)


def test_commands_are_held_between_bus_ticks(sim: Sim, sensors: SensorConfig) -> None:
    sim.reset()
    streams = SensorStreams(sim, sensors)
    streams.advance(3)  # tick 0 done; tick 1 is at step ceil(14.29) = 15
    q = sim.targets() + 0.01
    streams.command(q)
    streams.advance(15 - 3)
    assert not np.allclose(sim.targets(), q)
    streams.advance(1)
    np.testing.assert_array_equal(sim.targets(), q)
    assert streams.next_joint_time == pytest.approx(29 * sim.dt)


# --------------------------------------------------------------------------- walking
def test_walks_forward_steadily(sim: Sim, gait: TripodGait, robot: Robot,
                                sensors: SensorConfig) -> None:
    log = _walk(sim, gait, 3.0, sensors)
    speed = (log["base"][-1, 0] - log["base"][0, 0]) / 3.0
    assert gait.body_speed / 2 < speed < gait.body_speed * 2, f"walked at {speed:.3f} m/s"
    assert abs(log["base"][-1, 1] - log["base"][0, 1]) < 0.02
    assert np.max(np.abs(log["rp"])) < math.radians(3.0)
    assert not log["body"].any()
    assert np.all(np.abs(log["qvel"]) <= robot.model.velocity_limit * 1.05)


# --------------------------------------------------------------------------- misuse
def test_invalid_settings_and_inputs_raise(sim: Sim) -> None:
    with pytest.raises(ConfigError, match=r"sim\.timestep"):
        SimConfig(timestep=0.0)
    with pytest.raises(ConfigError, match=r"sim\.cone"):
        SimConfig(cone="round")
    with pytest.raises(ConfigError, match=r"plate\.friction"):
        PlateConfig(centre=(0.0, 0.0), friction=0.0)
    with pytest.raises(ConfigError, match=r"sensors\.joint_rate"):
        SensorConfig(joint_rate=0.0)
    with pytest.raises(SimulationError, match="18 finite"):
        sim.set_targets(np.zeros(17))
    with pytest.raises(SimulationError):
        SensorStreams(sim).command(np.full(18, np.nan))
