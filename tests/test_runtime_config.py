"""The [runtime] keys of issue 12 (planning work, mismatch policy, ground plane, terminal
bounds): validated with one clear error, converted to SI units."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from hexrun.config import RuntimeConfig, load_runtime_config, scaled_to
from hexrun.errors import ConfigError


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "runtime.toml"
    path.write_text("[runtime]\n" + body + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(("key", "value"), [
    ("plan_iterations", "0"), ("plan_iterations", "1.5"), ("shortcut_steps", "-1"),
    ("on_constraint_mismatch", '"ignore"'), ("estimate_ground", '"yes"'),
    ("ground_time_constant_s", "0"), ("ground_time_constant_s", "nan"),
    ("ground_rate_limit_deg_s", "-2"), ("ground_tilt_max_deg", "50"),
    ("recovery_tilt_paths", "0"), ("recovery_max_plans", "0"), ("recovery_max_paths", "0"),
    ("recovery_max_s", "0"), ("recovery_max_s", "inf"),
])
def test_bad_values_name_the_key(tmp_path: Path, key: str, value: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_runtime_config(_write(tmp_path, f"{key} = {value}"))
    assert info.value.key == f"runtime.{key}"
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("body", "field", "expected"), [
    ("plan_iterations = 40", "plan_iterations", 40),
    ("shortcut_steps = 0", "shortcut_steps", 0),
    ('on_constraint_mismatch = "use_artefact"', "on_constraint_mismatch", "use_artefact"),
    ("estimate_ground = false", "estimate_ground", False),
    ("ground_time_constant_s = 2.5", "ground_time_constant", 2.5),
    ("ground_rate_limit_deg_s = 3.0", "ground_rate_limit", math.radians(3.0)),
    ("ground_tilt_max_deg = 12.0", "ground_tilt_max", math.radians(12.0)),
    ("recovery_tilt_paths = 3", "recovery_tilt_paths", 3),
    ("recovery_max_plans = 7", "recovery_max_plans", 7),
    ("recovery_max_paths = 4", "recovery_max_paths", 4),
    ("recovery_max_s = 2.0", "recovery_max_time", 2.0),
])
def test_good_values_are_converted(tmp_path: Path, body: str, field: str, expected: Any) -> None:
    cfg = load_runtime_config(_write(tmp_path, body))
    assert getattr(cfg, field) == pytest.approx(expected)


def test_the_default_config_states_the_defaults(default_toml_path: Path) -> None:
    """Every default, and for the lengths and speed derived from the robot the values the
    derivation gives the default robot (its reach and its slowest joint's URDF limit)."""
    from hexrun.config import load_config
    from hexrun.model.robot import build_robot

    stated = load_runtime_config(default_toml_path)
    config = load_config(default_toml_path)
    limit = min(build_robot(config).model.velocity_limit)
    derived = scaled_to(RuntimeConfig(), config.stance.foot_reach, limit)
    assert stated == derived


@pytest.mark.parametrize("change", [{"plan_budget": -1.0}, {"radius": 0.0}, {"k": 0},
                                    {"servo_stiffness": -1.0}, {"mode": "bogus"},
                                    {"joint_speed": math.nan}])
def test_a_runtime_config_made_in_code_is_checked_as_a_file_s(change: dict[str, Any]) -> None:
    """The same declarations bound a RuntimeConfig built in code: one clear error, named by
    its attribute, instead of a stabiliser that misbehaves later."""
    (name,) = change
    with pytest.raises(ConfigError, match=f"runtime.{name}"):
        RuntimeConfig(**change)
    assert RuntimeConfig().k >= 1  # the defaults pass
