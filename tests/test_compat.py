"""The runtime refuses an artefact built for other constraints (issue 12, item 3)."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hexcache.build import build_cache
from hexrun.artefact.cache import StableCache
from hexrun.artefact.reader import load
from hexrun.config import RuntimeConfig, config_from_dict
from hexrun.errors import ConstraintMismatchError, HexstabError
from hexrun.model.robot import build_robot
from hexrun.stabiliser import Stabiliser

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "phantomx_tripod.toml"


@pytest.fixture(scope="module")
def tips_cache(tmp_path_factory: pytest.TempPathFactory) -> StableCache:
    """A small cache built with ``--mode tips`` (M_stable without Theta) and no stability
    margin: a few of its points tilt beyond Theta."""
    data = tomllib.loads(CONFIG.read_text(encoding="utf-8"))
    data["constraints"]["min_stability_margin_mm"] = 0.0
    out = tmp_path_factory.mktemp("tips") / "tips.h5"
    build_cache(config_from_dict(data, CONFIG.parent), out, seeds=16, nodes_per_tree=100,
                jobs=2, mode="tips")
    return load(out)


@pytest.fixture(scope="module")
def cache(runtime_artefact: Path) -> StableCache:
    return load(runtime_artefact)


def test_a_tips_cache_is_refused_by_a_runtime_in_mode_both(tips_cache: StableCache) -> None:
    # its points need not meet Theta: a mode-both runtime could recover to any of them
    with pytest.raises(HexstabError) as info:
        Stabiliser(tips_cache, RuntimeConfig(mode="both"))
    assert isinstance(info.value, ConstraintMismatchError)
    message = str(info.value)
    assert "mode 'tips' (artefact) does not cover mode 'both' (runtime)" in message
    assert str(tips_cache.path) in message and "on_constraint_mismatch" in message
    assert "\n" not in message


def test_the_explicit_override_drops_the_points_outside(tips_cache: StableCache) -> None:
    outside = ~tips_cache.cmap.with_mode("both").in_stable(tips_cache.points)
    assert outside.any()  # the danger: points a mode-both runtime would recover to
    stab = Stabiliser(tips_cache, RuntimeConfig(mode="both",
                                                on_constraint_mismatch="use_artefact"))
    assert len(stab.points) == tips_cache.n_points - int(outside.sum())
    assert stab.cmap.in_stable(stab.points).all()
    assert not stab.points.flags.writeable  # like the artefact's own arrays
    assert any("mode 'tips'" in n for n in stab.notes)
    assert any(f"{int(outside.sum())} of the {tips_cache.n_points} points" in n
               for n in stab.notes)
    stab.close()


@pytest.mark.parametrize("mode", ["tips", "orientation", "both"])
def test_a_cache_of_mode_both_serves_every_mode(cache: StableCache, mode: str) -> None:
    stab = Stabiliser(cache, RuntimeConfig(mode=mode))
    assert stab.points is cache.points and stab.notes == ()
    stab.close()


def _robot_with(default_toml_data: dict[str, Any], config_dir: Path, **constraints: Any
                ) -> Any:
    default_toml_data["constraints"].update(constraints)
    return build_robot(config_from_dict(default_toml_data, config_dir))


@pytest.mark.parametrize(("change", "phrase"), [
    ({"outer_size_mm": [120.0, 80.0, 150.0]},
     "outer cuboids D 120 x 80 x 160 mm (artefact) vs 120 x 80 x 150 mm (runtime)"),
    ({"inner_size_mm": [90.0, 60.0, 140.0]}, "inner cuboids d 100 x 60 x 140 mm (artefact)"),
    ({"roll_limit_deg": 4.0}, "roll limit 5 deg (artefact) vs 4 deg (runtime)"),
    ({"pitch_limit_deg": 7.0}, "pitch limit 6 deg (artefact) vs 7 deg (runtime)"),
    ({"min_stability_margin_mm": 0.0}, "stability margin 5 mm (artefact) vs 0 mm (runtime)"),
    ({"contact_tol_mm": 2.0}, "contact tolerance 1 mm (artefact) vs 2 mm (runtime)"),
])
def test_other_configured_constraints_are_refused(
        cache: StableCache, default_toml_data: dict[str, Any], config_dir: Path,
        change: dict[str, Any], phrase: str) -> None:
    robot = _robot_with(default_toml_data, config_dir, **change)
    with pytest.raises(ConstraintMismatchError, match="other constraints") as info:
        Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)
    assert phrase in str(info.value), str(info.value)


def test_the_nominal_stance_is_compared_too(cache: StableCache,
                                            default_toml_data: dict[str, Any],
                                            config_dir: Path) -> None:
    default_toml_data["stance"]["foot_reach_mm"] = 260.0
    robot = build_robot(config_from_dict(default_toml_data, config_dir))
    with pytest.raises(ConstraintMismatchError, match="cuboid centres"):
        Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)


def test_the_same_constraints_are_accepted(cache: StableCache, robot: Any) -> None:
    stab = Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)
    assert stab.notes == ()
    stab.close()


def test_a_legacy_cache_under_the_override_keeps_only_points_of_the_rule() -> None:
    golden = Path(__file__).resolve().parent / "data" / "golden_v1.1.h5"
    old = load(golden)
    stab = Stabiliser(old, RuntimeConfig())
    assert np.all(stab.cmap.in_stable(stab.points))
    stab.close()


def test_a_urdf_differing_in_one_joint_limit_is_refused(
        cache: StableCache, default_toml_data: dict[str, Any], config_dir: Path,
        tmp_path: Path) -> None:
    """The same stance and constraints on a robot whose URDF differs in one joint's upper
    limit (the model's M_constr differs there): refused, naming the URDF."""
    urdf = (config_dir / default_toml_data["robot"]["urdf"]).read_text(encoding="utf-8")
    changed = urdf.replace('upper="1.308996939"', 'upper="1.4"', 1)  # sorts after
    assert changed != urdf
    (tmp_path / "robot.urdf").write_text(changed, encoding="utf-8")
    default_toml_data["robot"]["urdf"] = "robot.urdf"
    robot = build_robot(config_from_dict(default_toml_data, tmp_path))
    with pytest.raises(ConstraintMismatchError, match="the robot's URDF differs"):
        Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)


@pytest.mark.parametrize(("table", "key"), [("stance", "foot_reach_mm"),
                                            ("constraints", "outer_size_mm"),
                                            ("constraints", "inner_size_mm")])
def test_a_difference_below_the_tolerance_is_the_same_constraints(
        cache: StableCache, default_toml_data: dict[str, Any], config_dir: Path, table: str,
        key: str) -> None:
    """A nominal stance or a cuboid 1e-7 mm off (the artefact's values rounded differently,
    say): accepted; 1e-9 m is the comparison's tolerance, and beyond it they are refused."""
    value = default_toml_data[table][key]
    for shift, accepted in ((1e-7, True), (1e-3, False)):
        changed = [v + shift for v in value] if isinstance(value, list) else value + shift
        default_toml_data[table][key] = changed
        robot = build_robot(config_from_dict(default_toml_data, config_dir))
        if accepted:
            stab = Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)
            assert stab.notes == ()
            stab.close()
        else:
            with pytest.raises(ConstraintMismatchError):
                Stabiliser(cache, RuntimeConfig(), constraints=robot.cmap)
