"""Loading and validating configs: the default's numbers, and one clear ConfigError per problem."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest

from hexrun.config import SCHEMA, HexstabConfig, RuntimeConfig, config_from_dict, load_config
from hexrun.errors import ConfigError, ConfigFileError, ConfigProblemsError
from hexrun.model.robot import build_robot


def test_default_config_has_the_papers_numbers(default_config: HexstabConfig) -> None:
    c = default_config.constraints
    # paper, section 3.3: D = 120 x 80 x 160 mm, d = 100 x 60 x 140 mm, roll +-5 deg, pitch +-6 deg
    assert c.outer_size == pytest.approx((0.120, 0.080, 0.160), abs=1e-15)
    assert c.inner_size == pytest.approx((0.100, 0.060, 0.140), abs=1e-15)
    assert c.roll_limit == pytest.approx(math.radians(5.0), abs=1e-15)
    assert c.pitch_limit == pytest.approx(math.radians(6.0), abs=1e-15)
    assert c.mode == "both"
    assert c.contact_tol == pytest.approx(0.001)
    assert c.min_margin == pytest.approx(0.005)  # issue 12: 5 mm on every facet


def test_default_config_robot_and_gait(
    default_config: HexstabConfig, default_urdf_path: Path, default_toml_path: Path
) -> None:
    r = default_config.robot
    assert Path(r.urdf_path) == default_urdf_path
    assert Path(r.urdf_path).is_absolute()
    assert r.base_link == "base_link"
    assert r.legs == ("lf", "rf", "lm", "rm", "lr", "rr")
    assert r.foot_frames == tuple(f"{leg}_foot_tip" for leg in r.legs)
    assert r.joints_per_leg == 3
    s = default_config.stance
    assert (s.body_height, s.foot_reach) == pytest.approx((0.350, 0.270))
    assert s.ik_seed == pytest.approx((0.0, math.radians(20.0), math.radians(-90.0)))
    g = default_config.gait
    assert g.tripods == (("lf", "rm", "lr"), ("rf", "lm", "rr"))
    assert (g.period, g.step_length, g.lift_height, g.samples) == pytest.approx(
        (1.5, 0.060, 0.060, 400))
    assert default_config.source == str(default_toml_path.resolve())
    # to_dict is plain data holding the same SI values
    d = default_config.to_dict()
    assert d["constraints"]["outer_size"] == pytest.approx([0.12, 0.08, 0.16])
    assert tuple(d["robot"]["legs"]) == r.legs
    assert json.loads(json.dumps(d))["stance"]["body_height"] == pytest.approx(0.350)


def test_config_from_dict_equals_load_config(
    default_toml_data: dict[str, Any], config_dir: Path, default_config: HexstabConfig
) -> None:
    cfg = config_from_dict(default_toml_data, base_dir=config_dir, source=default_config.source)
    assert cfg == default_config


# --------------------------------------------------------------------------- one error per case
def _delete(table: str, key: str) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        del data[table][key]
    return edit


def _set(table: str, key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        data[table][key] = value
    return edit


def _del_table(table: str) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        del data[table]
    return edit


def _add_top(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        data[key] = value
    return edit


def _joints_per_leg_4(data: dict[str, Any]) -> None:
    data["robot"]["joints_per_leg"] = 4
    data["stance"]["ik_seed_deg"] = [0.0, 20.0, -90.0, 0.0]


MISSING = None  # ConfigError's value for a key that is absent

# (edit, key named, the offending value)
CONFIG_ERRORS: dict[str, tuple[Callable[[dict[str, Any]], None], str, Any]] = {
    "missing key": (_delete("constraints", "roll_limit_deg"), "constraints.roll_limit_deg",
                    MISSING),
    "missing table": (_del_table("gait"), "gait", MISSING),
    "missing robot key": (_delete("robot", "base_link"), "robot.base_link", MISSING),
    "wrong type: string for number": (_set("constraints", "roll_limit_deg", "5"),
                                      "constraints.roll_limit_deg", "5"),
    "wrong type: bool for integer": (_set("gait", "samples", True), "gait.samples", True),
    "wrong type: float for integer": (_set("build", "seeds", 4.5), "build.seeds", 4.5),
    "wrong type: table for string": (_set("robot", "urdf", {"path": "x"}), "robot.urdf",
                                     {"path": "x"}),
    "wrong type: scalar for table": (_add_top("stance", 3), "stance", 3),
    "wrong length": (_set("constraints", "outer_size_mm", [120.0, 80.0]),
                     "constraints.outer_size_mm", [120.0, 80.0]),
    "inner larger than outer": (_set("constraints", "inner_size_mm", [130.0, 60.0, 140.0]),
                                "constraints.inner_size_mm", [130.0, 60.0, 140.0]),
    "inner equal to outer": (_set("constraints", "inner_size_mm", [100.0, 80.0, 140.0]),
                             "constraints.inner_size_mm", [100.0, 80.0, 140.0]),
    "negative size": (_set("constraints", "outer_size_mm", [-120.0, 80.0, 160.0]),
                      "constraints.outer_size_mm", [-120.0, 80.0, 160.0]),
    "zero size": (_set("constraints", "inner_size_mm", [100.0, 0.0, 140.0]),
                  "constraints.inner_size_mm", [100.0, 0.0, 140.0]),
    "negative height": (_set("stance", "body_height_mm", -350.0), "stance.body_height_mm",
                        -350.0),
    "zero roll limit": (_set("constraints", "roll_limit_deg", 0.0), "constraints.roll_limit_deg",
                        0.0),
    "pitch limit too large": (_set("constraints", "pitch_limit_deg", 95.0),
                              "constraints.pitch_limit_deg", 95.0),
    "not finite": (_set("gait", "period_s", math.inf), "gait.period_s", math.inf),
    "unknown mode": (_set("constraints", "mode", "tip"), "constraints.mode", "tip"),
    "unknown leg in tripods": (_set("gait", "tripods", [["lf", "rm", "lx"], ["rf", "lm", "rr"]]),
                               "gait.tripods", "lx"),
    "leg missing from tripods": (_set("gait", "tripods", [["lf", "rm"], ["rf", "lm", "rr"]]),
                                 "gait.tripods", [["lf", "rm"], ["rf", "lm", "rr"]]),
    "repeated leg name": (_set("robot", "legs", ["lf", "lf", "lm", "rm", "lr", "rr"]),
                          "robot.legs", ["lf", "lf", "lm", "rm", "lr", "rr"]),
    "foot pattern without leg": (_set("robot", "foot_frame", "foot_tip"), "robot.foot_frame",
                                 "foot_tip"),
    "ik seed of wrong length": (_set("stance", "ik_seed_deg", [0.0, 20.0]), "stance.ik_seed_deg",
                                [0.0, 20.0]),
    "unknown key (typo)": (_set("constraints", "roll_limt_deg", 5.0),
                           "constraints.roll_limt_deg", 5.0),
    "unknown key in robot": (_set("robot", "foot_frames", ["x"]), "robot.foot_frames", ["x"]),
    "unknown top-level table": (_add_top("constraint", {"mode": "tips"}), "constraint",
                                {"mode": "tips"}),
    "URDF path missing": (_set("robot", "urdf", "no_such_robot.urdf"), "robot.urdf",
                          "no_such_robot.urdf"),
}


@pytest.mark.parametrize(("edit", "key", "value"), CONFIG_ERRORS.values(), ids=CONFIG_ERRORS)
def test_config_errors(
    default_toml_data: dict[str, Any],
    config_dir: Path,
    edit: Callable[[dict[str, Any]], None],
    key: str,
    value: Any,
) -> None:
    edit(default_toml_data)
    with pytest.raises(ConfigError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    exc = info.value
    assert (exc.key, exc.value) == (key, value)
    message = str(exc)
    assert f"'{key}'" in message
    assert ("missing" if value is MISSING else repr(value)) in message
    assert exc.allowed and exc.allowed in message


def test_unknown_key_lists_the_allowed_keys(
    default_toml_data: dict[str, Any], config_dir: Path
) -> None:
    default_toml_data["constraints"]["roll_limt_deg"] = 5.0
    with pytest.raises(ConfigError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    assert "roll_limit_deg" in info.value.allowed


def test_mode_error_lists_the_modes(default_toml_data: dict[str, Any], config_dir: Path) -> None:
    default_toml_data["constraints"]["mode"] = "tip"
    with pytest.raises(ConfigError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    for mode in ("tips", "orientation", "both"):
        assert mode in info.value.allowed


def test_optional_keys_take_their_defaults(
    default_toml_data: dict[str, Any], config_dir: Path
) -> None:
    del default_toml_data["constraints"]["contact_tol_mm"]
    del default_toml_data["constraints"]["min_stability_margin_mm"]
    cfg = config_from_dict(default_toml_data, base_dir=config_dir)
    assert cfg.constraints.contact_tol == pytest.approx(0.001)
    assert cfg.constraints.min_margin == pytest.approx(0.005)


def test_absolute_urdf_path(
    default_toml_data: dict[str, Any], default_urdf_path: Path, tmp_path: Path
) -> None:
    default_toml_data["robot"]["urdf"] = str(default_urdf_path)
    cfg = config_from_dict(default_toml_data, base_dir=tmp_path)
    assert Path(cfg.robot.urdf_path) == default_urdf_path


# --------------------------------------------------------------------------- URDF vs config
def test_joints_per_leg_disagreeing_with_urdf(
    default_toml_data: dict[str, Any], config_dir: Path
) -> None:
    _joints_per_leg_4(default_toml_data)
    cfg = config_from_dict(default_toml_data, base_dir=config_dir)  # consistent on its own
    with pytest.raises(ConfigError) as info:
        build_robot(cfg)
    exc = info.value
    assert exc.key == "robot.joints_per_leg"
    assert exc.value == 4
    assert "'robot.joints_per_leg'" in str(exc) and "4" in str(exc)
    assert "3" in exc.allowed  # what the URDF has


def test_urdf_with_a_leg_joint_missing(
    default_toml_data: dict[str, Any], default_urdf_path: Path, tmp_path: Path
) -> None:
    text = default_urdf_path.read_text(encoding="utf-8")
    old = '<joint name="rm_tibia_joint" type="revolute">'
    assert text.count(old) == 1
    broken = tmp_path / "one_leg_short.urdf"
    broken.write_text(text.replace(old, '<joint name="rm_tibia_joint" type="fixed">'),
                      encoding="utf-8")
    default_toml_data["robot"]["urdf"] = broken.name
    cfg = config_from_dict(default_toml_data, base_dir=tmp_path)
    with pytest.raises(ConfigError) as info:
        build_robot(cfg)
    exc = info.value
    assert exc.key == "robot"
    assert exc.value == str(broken.resolve())
    message = str(exc)
    assert "'robot'" in message and str(broken.resolve()) in message
    assert "rm_foot_tip: 2" in message  # the leg that is short


def test_urdf_deleted_after_loading(
    default_toml_data: dict[str, Any], default_urdf_path: Path, tmp_path: Path
) -> None:
    copy = tmp_path / "robot.urdf"
    copy.write_text(default_urdf_path.read_text(encoding="utf-8"), encoding="utf-8")
    default_toml_data["robot"]["urdf"] = copy.name
    cfg = config_from_dict(default_toml_data, base_dir=tmp_path)
    copy.unlink()
    with pytest.raises(ConfigError) as info:
        build_robot(cfg)
    assert info.value.key == "robot.urdf"
    assert str(copy.resolve()) in str(info.value)


def test_unreachable_stance(default_toml_data: dict[str, Any], config_dir: Path) -> None:
    default_toml_data["stance"]["body_height_mm"] = 900.0
    cfg = config_from_dict(default_toml_data, base_dir=config_dir)
    with pytest.raises(ConfigError) as info:
        build_robot(cfg)
    assert info.value.key == "stance"
    assert "0.9" in str(info.value)


# --------------------------------------------------------------------------- files
def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(path) in str(info.value)


def test_malformed_toml(tmp_path: Path, default_toml_text: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(default_toml_text.replace("[gait]", "[gait"), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(path) in str(info.value) and "TOML" in str(info.value)


def test_relative_urdf_resolves_against_the_toml_folder(
    tmp_path: Path, default_toml_text: str
) -> None:
    path = tmp_path / "elsewhere.toml"
    path.write_text(default_toml_text, encoding="utf-8")  # the URDF is not next to this copy
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.key == "robot.urdf"
    assert str(tmp_path) in str(info.value)


# --------------------------------------------------------------------------- every problem at once
def test_a_typo_is_named_unknown_with_the_closest_key_and_the_key_it_hid(
    default_toml_data: dict[str, Any], config_dir: Path
) -> None:
    stance = default_toml_data["stance"]
    stance["body_hieght_mm"] = stance.pop("body_height_mm")
    with pytest.raises(ConfigProblemsError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir, source="robot.toml")
    lines = str(info.value).splitlines()
    assert lines[0] == "2 problems in robot.toml:"
    assert lines[1].startswith("  config key 'stance.body_hieght_mm' (350.0) is unknown; "
                               "expected a known key (did you mean 'body_height_mm'?")
    assert lines[2] == ("  config key 'stance.body_height_mm': missing; expected this key to "
                        "be present")
    assert [p.unknown for p in info.value.problems] == [True, False]


def test_every_problem_is_reported_at_once(default_toml_data: dict[str, Any],
                                           config_dir: Path) -> None:
    default_toml_data["gait"]["period_s"] = -1.0
    default_toml_data["build"]["seeds"] = "many"
    default_toml_data["runtime"]["radius_rad"] = 0.0
    default_toml_data["runtime"]["kk"] = 5
    default_toml_data["constrains"] = {}
    with pytest.raises(ConfigProblemsError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    keys = [p.key for p in info.value.problems]
    assert keys == ["runtime.kk", "constrains", "gait.period_s", "build.seeds",
                    "runtime.radius_rad"]
    assert "did you mean 'k'?" in str(info.value.problems[0])
    assert "did you mean 'constraints'?" in str(info.value.problems[1])


def test_the_schema_names_every_key_of_the_default_config(default_toml_data: dict[str, Any]
                                                          ) -> None:
    """The schema (what unknown keys are checked against) and the readers agree: the
    default config uses every key, and every key the schema lists is read."""
    for table, keys in SCHEMA.items():
        assert set(default_toml_data[table]) == set(keys), table


def test_a_table_of_named_tables_is_one_schema_entry(monkeypatch: pytest.MonkeyPatch,
                                                     default_toml_data: dict[str, Any],
                                                     config_dir: Path) -> None:
    """How a new table is added: one SCHEMA entry (here a table of named tables, as the
    simulated world's [scenario.NAME] uses in hexsim's schema)."""
    monkeypatch.setitem(SCHEMA, "extra.*", ("friction", "size_mm"))
    default_toml_data["extra"] = {"ice": {"friction": 0.1}, "plate": {"frictoin": 0.2}}
    with pytest.raises(ConfigError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    assert info.value.key == "extra.plate.frictoin"
    assert "did you mean 'friction'?" in str(info.value)


def test_the_world_tables_are_kept_for_the_simulator(default_toml_data: dict[str, Any],
                                                      config_dir: Path) -> None:
    """[sim], [experiment], [baseline] and [scenario.NAME] are the simulator's (hexsim
    checks them against its own schema): hexrun keeps them as read and checks nothing in
    them; a misspelt world table is still an unknown table."""
    default_toml_data["scenario"] = {"odd": {"anything": 1}}
    config = config_from_dict(default_toml_data, base_dir=config_dir)
    assert config.world["scenario"] == {"odd": {"anything": 1}}
    assert set(config.world) == {"sim", "experiment", "baseline", "scenario"}
    default_toml_data["scenarios"] = {}
    with pytest.raises(ConfigError, match="did you mean 'scenario'"):
        config_from_dict(default_toml_data, base_dir=config_dir)


def test_a_missing_config_file_is_not_a_config_key(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(ConfigFileError) as info:
        load_config(path)
    assert str(info.value) == f"cannot read config file {path}: no such file"
    with pytest.raises(ConfigFileError, match="it is a folder"):
        load_config(tmp_path)


def test_runtime_parameters_are_checked_like_the_table(tmp_path: Path) -> None:
    """The ROS 2 node's ``runtime.KEY`` parameters: every [runtime] key, read by the table's
    reader, put over the config's [runtime] values (hexrun.ros.parameters)."""
    from hexrun.config import RUNTIME_KEYS
    from hexrun.ros.parameters import runtime_from_parameters, runtime_shown

    assert set(RUNTIME_KEYS) == {f.name for f in fields(RuntimeConfig)}
    assert {n.removeprefix("runtime.") for n in runtime_shown()} == set(SCHEMA["runtime"])
    assert runtime_from_parameters(None, {}) == RuntimeConfig()
    given = {"runtime.mode": "tips", "runtime.path_tip_step_mm": 2.0, "runtime.k": 7}
    custom = RuntimeConfig(mode="tips", path_tip_step=0.002, k=7)
    assert runtime_from_parameters(None, given) == custom
    toml = tmp_path / "robot.toml"
    toml.write_text("[runtime]\nk = 9\nseed = 3\n", encoding="utf-8")
    assert runtime_from_parameters(str(toml), {"runtime.k": 7}) == RuntimeConfig(k=7, seed=3)
    with pytest.raises(ConfigProblemsError) as info:
        runtime_from_parameters(None, {"runtime.radius_rad": -1.0, "runtime.plan_budget": 0.1})
    assert [p.key for p in info.value.problems] == ["runtime.plan_budget",
                                                    "runtime.radius_rad"]
