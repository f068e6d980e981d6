"""A hexapod whose right knees and ankles turn the other way (issue 12, item 4): generated
here from the default URDF (right femur and tibia axes (0, 1, 0) instead of (0, -1, 0), legs
renamed), it is configured with the default seed, built, verified and recovers a slip."""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hexcache.build import build_cache
from hexcache.build import inspect as inspection
from hexrun.artefact.reader import load
from hexrun.config import HexstabConfig, RuntimeConfig, config_from_dict
from hexrun.errors import ConfigError
from hexrun.model.robot import Robot, build_robot
from hexrun.stabiliser import Kind, Stabiliser

NAMES = {"lf": "leg0", "rf": "leg1", "lm": "leg2", "rm": "leg3", "lr": "leg4", "rr": "leg5"}
MIRRORED = ("leg1", "leg3", "leg5")  # the right legs
UNCAPPED = 30.0  # [s] a planning cap that never fires here: the planner reports it


def mirrored_urdf(text: str) -> str:
    """The default robot with legs renamed and the right legs' pitch axes reversed."""
    for old, new in NAMES.items():
        text = text.replace(f'"{old}_', f'"{new}_')
    root = ET.fromstring(text)
    for joint in root.iter("joint"):
        name = joint.get("name", "")
        if name.startswith(MIRRORED) and name.endswith(("_femur_joint", "_tibia_joint")):
            axis = joint.find("axis")
            assert axis is not None and axis.get("xyz") == "0 -1 0"
            axis.set("xyz", "0 1 0")
    return ET.tostring(root, encoding="unicode")


@pytest.fixture(scope="module")
def mirrored(tmp_path_factory: pytest.TempPathFactory, default_urdf_path: Path,
             default_toml_text: str) -> tuple[HexstabConfig, Path]:
    folder = tmp_path_factory.mktemp("mirrored")
    urdf = folder / "mirrored.urdf"
    urdf.write_text(mirrored_urdf(default_urdf_path.read_text(encoding="utf-8")),
                    encoding="utf-8")
    data = tomllib.loads(default_toml_text)
    data["robot"].update(urdf=str(urdf), legs=list(NAMES.values()))
    data["gait"]["tripods"] = [[NAMES[leg] for leg in tripod] for tripod in
                               data["gait"]["tripods"]]
    return config_from_dict(data, folder), folder


def _data(config: HexstabConfig, **stance: Any) -> dict[str, Any]:
    """The mirrored config as TOML data, with stance keys replaced."""
    d = config.to_dict()
    return {"robot": {"urdf": d["robot"]["urdf_path"], "base_link": "base_link",
                      "legs": list(NAMES.values()), "foot_frame": "{leg}_foot_tip",
                      "joints_per_leg": 3},
            "stance": {"body_height_mm": 350.0, "foot_reach_mm": 270.0,
                       "ik_seed_deg": [0.0, 20.0, -90.0], **stance},
            "constraints": {"mode": "both", "outer_size_mm": [120.0, 80.0, 160.0],
                            "inner_size_mm": [100.0, 60.0, 140.0], "roll_limit_deg": 5.0,
                            "pitch_limit_deg": 6.0},
            "gait": {"tripods": [list(t) for t in d["gait"]["tripods"]], "period_s": 1.5,
                     "step_length_mm": 60.0, "lift_height_mm": 60.0, "samples": 400},
            "build": {"seeds": 48, "nodes_per_tree": 500, "seed": 1, "range_rad": 0.05,
                      "bounds_margin_rad": 0.25, "tip_resolution_mm": 3.0}}


def test_the_default_seed_gives_the_same_stance_mirrored(mirrored: tuple[HexstabConfig, Path],
                                                         robot: Robot) -> None:
    config, _ = mirrored
    m = build_robot(config)
    np.testing.assert_allclose(m.model.tips_in_body(m.q_nominal),
                               robot.model.tips_in_body(robot.q_nominal), atol=1e-9)
    q, q0 = m.q_nominal.reshape(6, 3), robot.q_nominal.reshape(6, 3)
    right = [list(NAMES.values()).index(leg) for leg in MIRRORED]
    np.testing.assert_allclose(q[right, 1:], -q0[right, 1:], atol=1e-9)  # knee up, mirrored
    np.testing.assert_allclose(np.delete(q, right, axis=0), np.delete(q0, right, axis=0),
                               atol=1e-9)
    np.testing.assert_allclose(m.cmap.constraints.centres_in_local,
                               robot.cmap.constraints.centres_in_local, atol=1e-9)


def test_a_seed_on_the_wrong_branch_is_named_with_its_leg(mirrored: tuple[HexstabConfig, Path]
                                                          ) -> None:
    """What every leg used to get: the unmirrored seed on a mirrored leg."""
    config, folder = mirrored
    data = _data(config, ik_seed_by_leg_deg={"leg3": [0.0, 20.0, -90.0]})
    with pytest.raises(ConfigError) as info:
        build_robot(config_from_dict(data, folder))
    message = str(info.value)
    assert "leg 'leg3' from its IK seed [0.0, 20.0, -90.0] deg" in message
    assert "from stance.ik_seed_by_leg_deg" in message and "leg3_" in message
    assert "ik_seed_by_leg_deg.leg3" in message and "\n" not in message
    # and a per-leg seed that is right is taken
    data = _data(config, ik_seed_by_leg_deg={"leg3": [0.0, -20.0, 90.0]})
    assert build_robot(config_from_dict(data, folder)).q_nominal[10] == pytest.approx(
        math.radians(-21.07), abs=1e-3)


def test_a_seed_for_an_unknown_leg_is_refused(mirrored: tuple[HexstabConfig, Path]) -> None:
    config, folder = mirrored
    with pytest.raises(ConfigError, match=r"stance.ik_seed_by_leg_deg.lf.*leg0, leg1"):
        config_from_dict(_data(config, ik_seed_by_leg_deg={"lf": [0.0, 20.0, -90.0]}), folder)


def test_build_verify_and_recover_a_slip(mirrored: tuple[HexstabConfig, Path]) -> None:
    config, folder = mirrored
    out = folder / "mirrored.h5"
    build_cache(config, out, seeds=8, nodes_per_tree=80, jobs=2)
    assert inspection.verify(out) == []
    cache = load(out, check_points="all")
    stab = Stabiliser(cache, RuntimeConfig(plan_budget=UNCAPPED),  # not the machine's load
                      constraints=build_robot(config).cmap)
    n, period = len(cache.cycle_q), cache.cycle_period
    level = (1.0, 0.0, 0.0, 0.0)
    t = 0.0
    for i in range(35):  # a second of walking
        t = (i + 1) / 35
        stab.on_imu(t - 0.002, level)
        assert stab.on_joints(t, cache.cycle_q[int(t / period * n) % n]).kind is Kind.CONTINUE
    q = cache.cycle_q[int(t / period * n) % n]
    stance = np.flatnonzero(cache.cmap.predict(q[None]).support.contact[0])
    leg = int(stance[stance % 2 == 1][0])  # a mirrored (right) leg in stance
    tips = cache.model.tips_in_body(q)
    tips[leg] += (0.04, -0.05, 0.0)  # its foot slides 64 mm outwards
    q_slip = cache.model.solve_ik(tips, q)
    t += 1 / 35
    stab.on_imu(t - 0.002, level)
    d = stab.on_joints(t, q_slip)
    for _ in range(40):
        if d.kind is Kind.RECOVER:
            break
        t += 0.01
        d = stab.on_imu(t, level)
    assert d.kind is Kind.RECOVER, stab.log.of("attempt")[-3:]
    assert not any(a["capped"] for a in stab.log.of("attempt"))
    assert stab.log.of("detected")[0]["legs"] == [cache.model.leg_names[leg]]
    t_end = t + float(d.times[-1])
    stab.on_path_done(t_end)
    stab.on_imu(t_end + 0.005, level)
    resumed = stab.on_joints(t_end + 0.01, d.path[-1])
    assert resumed.kind is Kind.RESUME and resumed.executed_paths == 1
    stab.close()
