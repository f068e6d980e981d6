"""hexrun: the robot-side runtime of hexstab (kinematics, constraints, artefact, stabiliser)."""

from hexrun.config import HexstabConfig as HexstabConfig
from hexrun.config import load_config as load_config
from hexrun.constraints import ConstraintMap as ConstraintMap
from hexrun.constraints import Constraints as Constraints
from hexrun.constraints import TaskState as TaskState
from hexrun.errors import HexstabError as HexstabError
from hexrun.model.kinematics import HexapodModel as HexapodModel
from hexrun.robot import Robot as Robot
from hexrun.robot import build_robot as build_robot

__version__ = "0.1.0"

__all__ = [
    "ConstraintMap",
    "Constraints",
    "HexapodModel",
    "HexstabConfig",
    "HexstabError",
    "Robot",
    "TaskState",
    "build_robot",
    "load_config",
]
