"""Reading and checking the TOML config: the robot, stance, constraints, gait and build tables
(:mod:`hexrun.config.hexstab`), the runtime table (:mod:`hexrun.config.runtime`), the
declaration of a key and the one reader of declared tables (:mod:`hexrun.config.param`), the
TOML table they read (:mod:`hexrun.config.table`) and the docs' tables
(:mod:`hexrun.config.docs`)."""

from hexrun.config.hexstab import DEFAULT_MIN_MARGIN_MM as DEFAULT_MIN_MARGIN_MM
from hexrun.config.hexstab import GAIT_NAMES as GAIT_NAMES
from hexrun.config.hexstab import REQUIRED_TABLES as REQUIRED_TABLES
from hexrun.config.hexstab import SCHEMA as SCHEMA
from hexrun.config.hexstab import TABLE_PARAMS as TABLE_PARAMS
from hexrun.config.hexstab import WORLD_TABLES as WORLD_TABLES
from hexrun.config.hexstab import BuildConfig as BuildConfig
from hexrun.config.hexstab import ConstraintConfig as ConstraintConfig
from hexrun.config.hexstab import GaitConfig as GaitConfig
from hexrun.config.hexstab import HexstabConfig as HexstabConfig
from hexrun.config.hexstab import RobotConfig as RobotConfig
from hexrun.config.hexstab import StanceConfig as StanceConfig
from hexrun.config.hexstab import WalkConfig as WalkConfig
from hexrun.config.hexstab import config_from_dict as config_from_dict
from hexrun.config.hexstab import load_config as load_config
from hexrun.config.param import REQUIRED as REQUIRED
from hexrun.config.param import Param as Param
from hexrun.config.param import Unit as Unit
from hexrun.config.param import check_params as check_params
from hexrun.config.param import param as param
from hexrun.config.param import params_of as params_of
from hexrun.config.param import read_params as read_params
from hexrun.config.runtime import CANDIDATE_ORDERS as CANDIDATE_ORDERS
from hexrun.config.runtime import MISMATCH_POLICIES as MISMATCH_POLICIES
from hexrun.config.runtime import MODES as MODES
from hexrun.config.runtime import RESUME_PHASES as RESUME_PHASES
from hexrun.config.runtime import RUNTIME_KEYS as RUNTIME_KEYS
from hexrun.config.runtime import RUNTIME_PARAMS as RUNTIME_PARAMS
from hexrun.config.runtime import RuntimeConfig as RuntimeConfig
from hexrun.config.runtime import load_runtime_config as load_runtime_config
from hexrun.config.runtime import runtime_from_dict as runtime_from_dict
from hexrun.config.runtime import scaled_to as scaled_to
from hexrun.config.table import check_fields as check_fields
