"""Shared session fixtures: the default config, its raw TOML data and the default robot."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest

from hexrun.config import HexstabConfig, load_config
from hexrun.model.robot import Robot, build_robot

CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"
DEFAULT_TOML = CONFIG_DIR / "phantomx_tripod.toml"
DEFAULT_URDF = CONFIG_DIR / "phantomx_long_tibia.urdf"


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """The folder holding the default config and URDF."""
    return CONFIG_DIR


@pytest.fixture(scope="session")
def default_toml_path() -> Path:
    return DEFAULT_TOML


@pytest.fixture(scope="session")
def default_urdf_path() -> Path:
    return DEFAULT_URDF


@pytest.fixture(scope="session")
def default_toml_text() -> str:
    return DEFAULT_TOML.read_text(encoding="utf-8")


@pytest.fixture
def default_toml_data(default_toml_text: str) -> dict[str, Any]:
    """A fresh parse of the default TOML for every test, so tests may modify it."""
    return tomllib.loads(default_toml_text)


@pytest.fixture(scope="session")
def default_config() -> HexstabConfig:
    return load_config(DEFAULT_TOML)


@pytest.fixture(scope="session")
def default_world(default_config: HexstabConfig) -> Any:
    """The default config's simulated world ([sim], [experiment], [baseline], [scenario])."""
    from hexsim.experiment.settings import world_from_config

    return world_from_config(default_config)


@pytest.fixture(scope="session")
def robot(default_config: HexstabConfig) -> Robot:
    """The default robot (mode "both", as configured)."""
    return build_robot(default_config)


@pytest.fixture(scope="session")
def runtime_artefact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real artefact for the runtime tests, built once per session (a few seconds):
    24 seeds x 150 nodes of the default config. HEXSTAB_TEST_ARTEFACT names another file
    (e.g. the full default artefact) to use instead."""
    import os

    from hexcache.build import build_cache

    given = os.environ.get("HEXSTAB_TEST_ARTEFACT")
    if given:
        return Path(given)
    out = tmp_path_factory.mktemp("runtime_artefact") / "cache.h5"
    build_cache(load_config(DEFAULT_TOML), out, seeds=24, nodes_per_tree=150, jobs=2)
    return out
