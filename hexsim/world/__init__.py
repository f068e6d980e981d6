"""The simulated world (MuJoCo): the robot's URDF compiled into a model, the running simulator,
the servo bus and sensor streams, and the terrain (low-friction plates, a hole, a slope).

The names are loaded on first use, so that the plain data (:mod:`hexsim.world.config`,
:mod:`hexsim.world.terrain`, :mod:`hexsim.world.sensors`' settings) can be read and checked
without importing MuJoCo."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hexsim.world.config import SimConfig as SimConfig
    from hexsim.world.model import build_sim as build_sim
    from hexsim.world.model import build_spec as build_spec
    from hexsim.world.sensors import ImuSample as ImuSample
    from hexsim.world.sensors import JointSample as JointSample
    from hexsim.world.sensors import Sample as Sample
    from hexsim.world.sensors import SensorConfig as SensorConfig
    from hexsim.world.sensors import SensorStreams as SensorStreams
    from hexsim.world.sim import FLOOR_GEOM as FLOOR_GEOM
    from hexsim.world.sim import FootContacts as FootContacts
    from hexsim.world.sim import ImuReading as ImuReading
    from hexsim.world.sim import Sim as Sim
    from hexsim.world.terrain import PLATE_GEOM as PLATE_GEOM
    from hexsim.world.terrain import Hole as Hole
    from hexsim.world.terrain import PlateConfig as PlateConfig
    from hexsim.world.terrain import Terrain as Terrain

_MODULES = {
    "config": ("SimConfig",),
    "model": ("build_sim", "build_spec"),
    "sensors": ("ImuSample", "JointSample", "Sample", "SensorConfig", "SensorStreams"),
    "sim": ("FLOOR_GEOM", "FootContacts", "ImuReading", "Sim"),
    "terrain": ("PLATE_GEOM", "Hole", "PlateConfig", "Terrain"),
}
_HOME = {name: module for module, names in _MODULES.items() for name in names}
__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'hexsim.world' has no attribute '{name}'")
    return getattr(importlib.import_module(f"hexsim.world.{_HOME[name]}"), name)
