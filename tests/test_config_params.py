"""Every config key is declared once (hexrun.config.param) and read by one reader: the key as
written and the value and range in the user's unit in each message, every declared key
round-trips to its SI attribute, bounds hold at their edges, all problems come at once, and
checking a config imports no MuJoCo."""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from hexrun.config import TABLE_PARAMS, Param, config_from_dict
from hexrun.config.param import (
    BOOLEAN,
    CUSTOM,
    INTEGER,
    NAMES,
    NUMBER,
    NUMBERS,
    STRING,
    read_params,
)
from hexrun.config.table import Problems, Table
from hexrun.errors import ConfigError, ConfigProblemsError

ROOT = Path(__file__).resolve().parents[1]


def _world(data: dict[str, Any], config_dir: Path) -> Any:
    from hexsim.experiment.settings import world_from_config

    return world_from_config(config_from_dict(data, base_dir=config_dir))


def _declared() -> Iterator[tuple[str, Param, Callable[[Any], Any]]]:
    """(table, parameter, where its value lands in what the table is read into)."""
    from hexsim.experiment.settings import WORLD_TABLES

    for name, params in TABLE_PARAMS.items():
        for p in params:
            yield name, p, lambda cfg, name=name: getattr(cfg, name)
    lands = {"the physics": lambda w: w.sim, "the sensors": lambda w: w.sensors,
             "the clock": lambda w: w.timing, "the robot computer": lambda w: w.timing.compute,
             "the levelling PID": lambda w: w.baseline, "an event": lambda w: w.scenario("plate")}
    for part in WORLD_TABLES:
        for p in part.params:
            yield part.table, p, lands[part.title]


DECLARED = list(_declared())
CROSS_CHECKED = {"joints_per_leg"}
"""Keys that other keys must agree with (the seeds' length): checked in tests/test_config.py."""
IDS = [f"{t}.{p.key}" for t, p, _ in DECLARED]


def _table_of(data: dict[str, Any], table: str) -> dict[str, Any]:
    if table == "scenario.*":
        return data.setdefault("scenario", {}).setdefault("plate", {})
    return data.setdefault(table, {})


def _generic(p: Param) -> Any:
    """A value within ``p``'s bounds, other than its default."""
    if p.kind == BOOLEAN:
        return not p.default if isinstance(p.default, bool) else True
    if p.choices is not None:
        return next((c for c in p.choices if c != p.default), p.choices[0])
    lo, hi = p.lo, p.hi
    v = (lo + hi) / 2 if lo is not None and hi is not None else (
        lo + 1.5 if lo is not None else hi - 1.5 if hi is not None else 1.5)
    if p.kind == INTEGER:
        return math.ceil(v)
    if p.kind == NUMBERS:
        return [v] * (p.n or 2)
    return v


def _value(p: Param, current: Any) -> Any:
    """A value to write: the default config's, changed a little, or a generic one."""
    if p.kind in (NUMBER, NUMBERS) and current is not None:
        v = [x * 1.01 + 0.5 for x in current] if p.kind == NUMBERS else current * 1.01 + 0.5
        if all(p.in_bounds(x) for x in (v if isinstance(v, list) else [v])):
            return v
    return _generic(p)


def _expected(p: Param, v: Any) -> Any:
    if p.kind == NUMBERS:
        return p.unit.convert(tuple(float(x) for x in v))
    if p.kind == NUMBER:
        return p.unit.convert(float(v))
    return v


@pytest.mark.parametrize(("table", "p", "land"), DECLARED, ids=IDS)
def test_every_declared_key_round_trips(default_toml_data: dict[str, Any], config_dir: Path,
                                        table: str, p: Param, land: Callable[[Any], Any]
                                        ) -> None:
    """The value written under the key lands on the declared attribute, in SI, converted with
    the key's own arithmetic (the same bits as the unit's conversion)."""
    if p.kind in (CUSTOM, NAMES) or (p.kind == STRING and p.choices is None) \
            or p.key in CROSS_CHECKED:
        pytest.skip("read by its table's own code (tests/test_config.py)")
    t = _table_of(default_toml_data, table)
    v = _value(p, t.get(p.key))
    t[p.key] = v
    is_world = table.split(".")[0] in ("sim", "experiment", "baseline", "scenario")
    read = _world(default_toml_data, config_dir) if is_world else config_from_dict(
        default_toml_data, base_dir=config_dir)
    got = getattr(land(read), p.field)
    assert got == _expected(p, v) and type(got) is type(_expected(p, v))


def _read_one(p: Param, v: Any) -> list[ConfigError]:
    problems = Problems()
    read_params(Table({p.key: v}, "t", problems), (p,), defaults=False)
    return problems.items


BOUNDED = [(t, p, land) for t, p, land in DECLARED
           if p.kind in (NUMBER, INTEGER) and (p.lo is not None or p.hi is not None)]


@pytest.mark.parametrize(("table", "p", "land"), BOUNDED,
                         ids=[f"{t}.{p.key}" for t, p, _ in BOUNDED])
def test_bounds_are_enforced_at_the_edges(default_toml_data: dict[str, Any], config_dir: Path,
                                          table: str, p: Param, land: Callable[[Any], Any]
                                          ) -> None:
    """A bound is in or out as declared ((0, 20]: 0 out, 20 in); just beyond it is out, with a
    message in the key's unit; a closed edge also passes the settings' own checks."""
    for bound, is_open, outward in ((p.lo, p.lo_open, -math.inf), (p.hi, p.hi_open, math.inf)):
        if bound is None:
            continue
        edge = int(bound) if p.kind == INTEGER else float(bound)
        beyond = edge + (1 if outward > 0 else -1) if p.kind == INTEGER else math.nextafter(
            edge, outward)
        found = _read_one(p, beyond)
        assert len(found) == 1 and found[0].key == f"t.{p.key}" and found[0].value == beyond
        if p.unit.name:
            assert f"[{p.unit.name}]" in str(found[0])
        assert bool(_read_one(p, edge)) == is_open
        if not is_open and p.rule is None and p.key not in CROSS_CHECKED:
            t = _table_of(default_toml_data, table)
            t[p.key] = edge
            is_world = table.split(".")[0] in ("sim", "experiment", "baseline", "scenario")
            read = _world(default_toml_data, config_dir) if is_world else config_from_dict(
                default_toml_data, base_dir=config_dir)
            assert getattr(land(read), p.field) == _expected(p, edge)


def test_a_new_users_errors_name_the_key_and_unit_as_written(
        default_toml_data: dict[str, Any], config_dir: Path) -> None:
    default_toml_data["scenario"].setdefault("plate", {})["thickness_mm"] = 50
    default_toml_data["sim"]["backlash_deg"] = 50
    with pytest.raises(ConfigProblemsError) as info:
        _world(default_toml_data, config_dir)
    assert [str(p) for p in info.value.problems] == [
        "config key 'sim.backlash_deg': 50; expected a value in [0, 11.5] [deg]",
        "config key 'scenario.plate.thickness_mm': 50; expected a value in (0, 20] [mm]"]


def test_every_problem_of_every_table_is_reported_at_once(
        default_toml_data: dict[str, Any], config_dir: Path) -> None:
    d = default_toml_data
    d["sim"].update(timestep_s=0.5, foot_condim=5, cone="round")
    d["sim"]["imu_rate_hz"] = 0
    d["experiment"].update(window_s=0, joint_call_us=-1)
    d["baseline"]["limit_deg"] = 45
    d["scenario"]["ice"] = {"size_mm": [100, 3000], "friction": 0}
    with pytest.raises(ConfigProblemsError) as info:
        _world(d, config_dir)
    assert {p.key for p in info.value.problems} == {
        "sim.timestep_s", "sim.foot_condim", "sim.cone", "sim.imu_rate_hz",
        "experiment.window_s", "experiment.joint_call_us", "baseline.limit_deg",
        "scenario.ice.size_mm", "scenario.ice.friction"}


def test_the_robot_tables_answer_in_the_users_unit(default_toml_data: dict[str, Any],
                                                   config_dir: Path) -> None:
    default_toml_data["constraints"]["roll_limit_deg"] = 90
    default_toml_data["runtime"]["path_tip_step_mm"] = -3
    default_toml_data["runtime"]["ground_tilt_max_deg"] = 50
    with pytest.raises(ConfigProblemsError) as info:
        config_from_dict(default_toml_data, base_dir=config_dir)
    assert [str(p) for p in info.value.problems] == [
        "config key 'constraints.roll_limit_deg': 90; expected a value in (0, 89] [deg]",
        "config key 'runtime.path_tip_step_mm': -3; expected a value > 0 [mm]",
        "config key 'runtime.ground_tilt_max_deg': 50; expected a value in [0, 45] [deg]"]


def test_settings_made_in_code_are_checked_against_the_same_declarations() -> None:
    from hexsim.world.config import SimConfig

    with pytest.raises(ConfigError) as info:
        SimConfig(timestep=0.5)
    assert (info.value.key, info.value.allowed) == ("sim.timestep", "a value in (0, 0.01] [s]")
    with pytest.raises(ConfigError, match=r"sim\.cone"):
        SimConfig(cone="round")


def test_checking_a_config_imports_no_mujoco() -> None:
    """hexcache's config check and the world's settings read without MuJoCo (the plain data
    of hexsim.world: config, terrain, sensors' settings)."""
    code = ("import sys\n"
            "from hexrun.config import load_config\n"
            "import hexcache.cli\n"
            "import hexsim.world.config, hexsim.world.sensors, hexsim.world.terrain\n"
            "import hexsim.control.controller, hexsim.control.pid, hexsim.world\n"
            f"load_config({str(ROOT / 'configs' / 'phantomx_tripod.toml')!r})\n"
            "print('mujoco' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_world_from_config_imports_no_mujoco() -> None:
    code = ("import sys\n"
            "from hexrun.config import load_config\n"
            "from hexsim.experiment.settings import world_from_config\n"
            f"world_from_config(load_config({str(ROOT / 'configs' / 'phantomx_tripod.toml')!r}))\n"
            "print('mujoco' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_an_unknown_world_key_is_named_with_the_closest_known_key(default_toml_data: dict[str, Any],
                                                            config_dir: Path) -> None:
    default_toml_data["scenario"].setdefault("plate", {})["thicknes_mm"] = 2
    with pytest.raises(ConfigError, match="did you mean 'thickness_mm'"):
        _world(default_toml_data, config_dir)
