"""The ``[runtime]`` table: what the stabiliser on the robot is configured with.

:class:`RuntimeConfig` holds it in SI units, each field declared once with its key, unit,
bounds, default and meaning (:func:`~hexrun.config.param.param`); :func:`read_runtime`
reads it from a TOML table (every key optional, units in the key names),
:func:`runtime_from_dict` from a dict (the ROS node's parameters) and
:func:`load_runtime_config` from a file's ``[runtime]`` table alone. The lengths and the
joint speed a table leaves out stay None until :func:`scaled_to` derives them from the
robot's foot reach and its URDF's velocity limits (the config reader derives the lengths,
the stabiliser all of them, each from the robot it has). How to choose the values:
docs/runtime.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hexrun.config.param import (
    BOOLEAN,
    INTEGER,
    STRING,
    check_params,
    divided,
    keys_of,
    param,
    params_of,
    read_params,
    si_unit,
)
from hexrun.config.table import Problems, Table, read_toml, unknown_keys
from hexrun.errors import ConfigError
from hexrun.kernels import KERNEL_CHOICES

MODES = ("tips", "orientation", "both")
CANDIDATE_ORDERS = ("paper", "central")
MISMATCH_POLICIES = ("refuse", "use_artefact")
RESUME_PHASES = ("nearest", "step_out")
TRACK_LIMITS = ("fixed", "learnt")

# the [runtime] readers have always converted by dividing by the key's units per SI unit
_MM = divided("mm", "m", 1000.0)
_MM_S = divided("mm/s", "m/s", 1000.0)
_DEG = divided("deg", "rad", math.degrees(1.0))
_DEG_S = divided("deg/s", "rad/s", math.degrees(1.0))
_S, _RAD, _RAD_S = si_unit("s"), si_unit("rad"), si_unit("rad/s")
_COUNT = {"kind": INTEGER, "unit_text": "count"}

# the length defaults, in parts of the robot's foot reach (``stance.foot_reach_mm``): what the
# noise of a foot's position and a path's resolution scale with (docs/runtime.md)
TRACK_TRAVEL_PER_REACH = 13.5
"""``track_travel_mm`` unset: the foot reach / this (0.074 reach)."""
TRACK_SPEED_PER_REACH = 1.08
"""``track_speed_mm_s`` unset: the foot reach / this many seconds (0.926 reach/s)."""
PATH_TIP_STEP_PER_REACH = 90.0
"""``path_tip_step_mm`` unset: the foot reach / this (0.011 reach)."""
LEARN_FLOOR = 0.5
"""``track_limits = "learnt"``: a learnt limit is at least this fraction of the fixed one (a
robot standing still while it learns, or an encoder reading the same step for a second, sets
no limit near 0)."""
LEARN_CEILING = 2.0
"""... and at most this multiple of it (a slip while learning, or a walk far noisier than the
robot's limits were scaled for, cannot blind the tracker)."""
JOINT_SPEED_PER_VELOCITY_LIMIT = 5.1
"""``joint_speed_rad_s`` unset: the slowest joint's URDF velocity limit / this (about a
fifth of the servos' no-load speed, the headroom to follow a path under load)."""


@dataclass(frozen=True)
class RuntimeConfig:
    """The stabiliser on the robot (hexrun.Stabiliser); each field's key, unit, bounds and
    meaning are declared with it (docs/config.md lists them, docs/runtime.md explains)."""

    mode: str = param("mode", "constraints used for detection and recovery",
                      kind=STRING, choices=MODES, default="both")
    radius: float = param("radius_rad", "r: the joint-space radius of Algorithm 1's "
                          "neighbourhood of c_current", _RAD, lo=0, lo_open=True, default=0.15)
    k: int = param("k", "stable configurations drawn per set (Algorithm 1's randomSelect)",
                   lo=1, hi=10_000, default=5, **_COUNT)
    list_length: int = param("list_length", "sets kept in the list A (the newest); bounds "
                             "memory", lo=1, hi=1_000_000, default=50, **_COUNT)
    list_pool_scale: float = param(
        "list_pool_scale", "Algorithm 1's query searches only the KD-tree leaves within this "
        "many times r of the cycle sample nearest c_current (0: the whole tree every tick; "
        "[runtime.md](runtime.md#the-lists-query))", lo=0, hi=100,
        rule=(lambda v: not 0 < v <= 1, "0 (no pools) or a number > 1"), default=3.0)
    list_pool_leaves: int = param(
        "list_pool_leaves", "the most leaves such a pool holds; a bigger neighbourhood keeps "
        "a uniform random subset of its leaves", lo=1, hi=10_000_000, default=256, **_COUNT)
    plan_budget: float = param("plan_budget_s", "wall-time budget of one planning attempt "
                               "(a hard cap)", _S, lo=0, lo_open=True, hi=60.0, default=0.05)
    joint_speed: float | None = param(
        "joint_speed_rad_s", "joint speed limit of recovery paths", _RAD_S, lo=0,
        lo_open=True, default=None, default_text=f"the slowest joint's URDF velocity limit / "
        f"{JOINT_SPEED_PER_VELOCITY_LIMIT:g}")
    path_tip_step: float | None = param(
        "path_tip_step_mm", "the largest foot motion between two states of a recovery path",
        _MM, lo=0, lo_open=True, default=None,
        default_text=f"foot reach / {PATH_TIP_STEP_PER_REACH:g}")
    joint_timeout: float = param("joint_timeout_s", "joint samples older than this are "
                                 "stale (a fault)", _S, lo=0, lo_open=True, default=0.1)
    imu_timeout: float = param("imu_timeout_s", "IMU samples older than this are stale "
                               "(a fault)", _S, lo=0, lo_open=True, default=0.05)
    seed: int = param("seed", "random seed of the list sampling and OMPL", kind=INTEGER,
                      unit_text="integer", lo=0, hi=2**31 - 1, default=0)
    straight_line_first: bool = param(
        "straight_line_first", "before growing RRT-Connect trees, accept the straight segment "
        "c_current -> c_stable when every state on it is valid (a deviation)", kind=BOOLEAN,
        default=True)
    track_detection: bool = param(
        "track_detection", "also detect a slip by the distances between the supporting feet "
        "(an extension: `hexrun.detect.tracker`)", kind=BOOLEAN, default=True)
    track_travel: float | None = param(
        "track_travel_mm", "the tracker's limit on a supporting foot's motion against the "
        "other supporting feet (a change of the distance between them)", _MM, lo=0,
        lo_open=True, default=None,
        default_text=f"foot reach / {TRACK_TRAVEL_PER_REACH:g}")
    track_speed: float | None = param(
        "track_speed_mm_s", "... or on that change's rate", _MM_S, lo=0, lo_open=True,
        default=None,
        default_text=f"foot reach / ({TRACK_SPEED_PER_REACH:g} s)")
    track_rate_samples: int = param("track_rate_samples", "joint samples in the rate fit",
                                    lo=2, hi=1000, default=3, **_COUNT)
    track_arm_samples: int = param(
        "track_arm_samples", "joint samples with the gait's phase found before the tracker "
        "is armed", lo=1, hi=100_000, default=5, **_COUNT)
    track_limits: str = param(
        "track_limits", "the tracker's limits: `fixed` (`track_travel_mm`, "
        "`track_speed_mm_s`) or `learnt` from the robot's own first walking, within "
        f"[{LEARN_FLOOR:g}, {LEARN_CEILING:g}] x the fixed ones "
        "([runtime.md](runtime.md#learnt-limits))", kind=STRING, choices=TRACK_LIMITS,
        default="fixed")
    track_learn_cycles: float = param(
        "track_learn_cycles", "with `learnt`: gait cycles of armed walking, without a slip, "
        "the limits are learnt from (the tracker reports no slip meanwhile)",
        si_unit("cycles"), lo=0, lo_open=True, hi=100_000, default=40.0)
    track_learn_quantile: float = param(
        "track_learn_quantile", "... the quantile of the judged samples' largest pair change "
        "(and rate) taken", lo=0, lo_open=True, hi=1, default=0.999)
    track_learn_margin: float = param(
        "track_learn_margin", "... times this margin", lo=1, hi=100, default=1.5)
    motion_relative: bool = param(
        "motion_relative", "judge the feet against the motion the supporting feet imply: "
        "M_constr's cuboids widened, while walking, by the sweep the estimated body twist "
        "explains (a turn, sideways walking; [method.md](method.md#8-detection-relative-to-"
        "the-motion)); false: the paper's fixed cuboids", kind=BOOLEAN, default=True)
    candidate_order: str = param(
        "candidate_order", "the order recovery candidates are tried in (`central`: ranked by "
        "centrality, a deviation; `paper`: Algorithm 2's)", kind=STRING,
        choices=CANDIDATE_ORDERS, default="central")
    resume_phase: str = param(
        "resume_phase", "where the gait resumes (`step_out`: where the slipped leg lifts "
        "off, an extension; `nearest`: the cycle sample nearest c_current)", kind=STRING,
        choices=RESUME_PHASES, default="step_out")
    resume_blend: float = param(
        "resume_blend_s", "how long the robot's gait engine blends back to the cycle on a "
        "resume before its phase runs on (hexsim's executor takes it)", _S, lo=0, hi=5,
        default=0.4)
    recovery_lift: float = param(
        "recovery_lift", "with `central`: the slipped foot's aim above its nominal tip, in "
        "units of d_z / 2", lo=0, hi=1, default=0.85)
    servo_stiffness: float = param(
        "servo_stiffness_nm_rad", "the servos' position stiffness; > 0: recovery paths come "
        "with servo commands compensating the predicted sag (a deviation); 0: command the "
        "path", si_unit("N m/rad"), lo=0, default=0.0)
    plan_iterations: int = param(
        "plan_iterations", "RRT-Connect iterations per planning attempt: the fixed work that "
        "makes plans reproducible (`plan_budget_s` is only a hard cap)", lo=1,
        hi=10_000_000, default=300, **_COUNT)
    kernels: str = param(
        "kernels", "the path of the planner's validity checks and the tracker's pair "
        "monitor: `compiled` (numba, the extra `fast`; an error without it), `numpy` (the "
        "reference), or `auto` (compiled when numba imports); the same decisions either way "
        "([runtime.md](runtime.md#two-paths-numpy-and-compiled))", kind=STRING,
        choices=KERNEL_CHOICES, default="auto")
    shortcut_steps: int = param("shortcut_steps", "shortcut attempts on a planned path",
                                lo=0, hi=1_000_000, default=32, **_COUNT)
    on_constraint_mismatch: str = param(
        "on_constraint_mismatch", "an artefact built for other constraints: refused, or used "
        "with its constraints and only its points inside the runtime's M_stable",
        kind=STRING, choices=MISMATCH_POLICIES, default="refuse")
    estimate_ground: bool = param(
        "estimate_ground", "learn L (the ground plane) from the tilt the stance legs "
        "explain; false: L level", kind=BOOLEAN, default=True)
    ground_time_constant: float = param(
        "ground_time_constant_s", "time constant of the ground estimate", _S, lo=0,
        lo_open=True, hi=3600, default=1.0)
    ground_rate_limit: float = param(
        "ground_rate_limit_deg_s", "fastest turn of the ground estimate", _DEG_S, lo=0,
        lo_open=True, hi=360, default=math.radians(2.0))
    ground_tilt_max: float = param("ground_tilt_max_deg", "steepest ground the estimate "
                                   "takes", _DEG, lo=0, hi=45, default=math.radians(15.0))
    recovery_max_plans: int = param(
        "recovery_max_plans", "terminal decision (a `fault`): planning attempts in a row "
        "without a path", lo=1, hi=10_000_000, default=50, **_COUNT)
    recovery_max_paths: int = param(
        "recovery_max_paths", "... executed paths still outside M_constr", lo=1,
        hi=10_000_000, default=10, **_COUNT)
    recovery_max_time: float = param("recovery_max_s", "... time since the detection", _S,
                                     lo=0, lo_open=True, hi=1e6, default=10.0)
    recovery_tilt_paths: int = param(
        "recovery_tilt_paths", "... executed paths in a row leaving the body tilted beyond "
        "Theta by more than the legs explain", lo=1, hi=10_000_000, default=2, **_COUNT)

    def __post_init__(self) -> None:
        check_params("runtime", self, RUNTIME_PARAMS)  # a config made in code, as a file's


def scaled_to(config: RuntimeConfig, foot_reach: float,
              velocity_limit: float | None = None) -> RuntimeConfig:
    """``config`` with its unset lengths (None) derived from the robot's ``foot_reach`` [m]
    (the robot's ``stance.foot_reach``) and, when ``velocity_limit`` is given (the slowest
    joint's URDF velocity limit [rad/s]; the config reader has no URDF), its unset joint
    speed; the values it sets are kept.

    Raises:
        ConfigError: ``foot_reach`` (or a given ``velocity_limit``) is not a positive finite
            number while a value is to be derived from it.
    """
    per_reach = {"track_travel": TRACK_TRAVEL_PER_REACH, "track_speed": TRACK_SPEED_PER_REACH,
                 "path_tip_step": PATH_TIP_STEP_PER_REACH}
    derived = {name: _part_of(foot_reach, "stance.foot_reach_mm", name, per)
               for name, per in per_reach.items() if getattr(config, name) is None}
    if config.joint_speed is None and velocity_limit is not None:
        derived["joint_speed"] = _part_of(velocity_limit, "the URDF's joint velocity limits",
                                          "joint_speed", JOINT_SPEED_PER_VELOCITY_LIMIT)
    return dataclasses.replace(config, **derived) if derived else config


def _part_of(source: Any, key: str, name: str, divisor: float) -> float:
    """``source / divisor``, ``source`` checked to be a positive finite number."""
    if not (isinstance(source, int | float) and math.isfinite(source) and source > 0):
        raise ConfigError(key, source, f"a value > 0 to derive runtime.{name} from")
    return source / divisor


RUNTIME_PARAMS = params_of(RuntimeConfig)
"""The ``[runtime]`` keys, in field order."""
RUNTIME_KEYS: dict[str, tuple[str, float]] = {
    p.field: (p.key, p.unit.per_si) for p in RUNTIME_PARAMS}
"""RuntimeConfig field -> (its ``[runtime]`` key, the key's units per SI unit), for the ROS
node's parameters."""


def read_runtime(t: Table) -> RuntimeConfig | None:
    """The ``[runtime]`` table's values (None when one is bad: its problem is recorded)."""
    values = read_params(t, RUNTIME_PARAMS)
    return None if t.failed else RuntimeConfig(**values)


def runtime_from_dict(data: dict[str, Any], source: str = "") -> RuntimeConfig:
    """Validate a ``[runtime]`` table given as a dict (every key optional; defaults in
    RuntimeConfig), e.g. a ROS node's parameters.

    Raises:
        ConfigError: unknown keys or bad values, all of them (named ``runtime.KEY``).
    """
    problems = Problems(source)
    problems.items += unknown_keys({"runtime": data}, {"runtime": keys_of(RUNTIME_PARAMS)})
    cfg = read_runtime(Table(data, "runtime", problems))
    problems.raise_if_any()
    if cfg is None:  # a problem was recorded and raised above
        raise ConfigError("runtime", data, "a valid [runtime] table")
    return cfg


def load_runtime_config(path: str | Path) -> RuntimeConfig:
    """Read only the ``[runtime]`` table of a TOML file (what the robot needs besides the
    artefact). Raises ConfigError."""
    path = Path(path)
    return runtime_from_dict(read_toml(path).get("runtime", {}), source=str(path))
