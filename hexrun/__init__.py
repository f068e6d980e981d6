"""hexrun: the robot-side runtime of hexstab (kinematics, constraints, artefact, stabiliser)."""

from hexrun.artefact.cache import StableCache as StableCache
from hexrun.artefact.reader import load as load
from hexrun.config import HexstabConfig as HexstabConfig
from hexrun.config import RuntimeConfig as RuntimeConfig
from hexrun.config import load_config as load_config
from hexrun.config import load_runtime_config as load_runtime_config
from hexrun.decision import AttemptReport as AttemptReport
from hexrun.decision import Mode as Mode
from hexrun.errors import HexstabError as HexstabError
from hexrun.events import EventLog as EventLog
from hexrun.model.constraints import ConstraintMap as ConstraintMap
from hexrun.model.constraints import Constraints as Constraints
from hexrun.model.constraints import TaskState as TaskState
from hexrun.model.kinematics import HexapodModel as HexapodModel
from hexrun.model.robot import Robot as Robot
from hexrun.model.robot import build_robot as build_robot
from hexrun.stabiliser import Decision as Decision
from hexrun.stabiliser import Kind as Kind
from hexrun.stabiliser import Stabiliser as Stabiliser

__version__ = "0.1.0"

__all__ = [
    "AttemptReport",
    "ConstraintMap",
    "Constraints",
    "Decision",
    "EventLog",
    "HexapodModel",
    "HexstabConfig",
    "HexstabError",
    "Kind",
    "Mode",
    "Robot",
    "RuntimeConfig",
    "Stabiliser",
    "StableCache",
    "TaskState",
    "build_robot",
    "load",
    "load_config",
    "load_runtime_config",
]
