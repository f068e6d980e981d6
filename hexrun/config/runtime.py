"""The ``[runtime]`` table: what the stabiliser on the robot is configured with.

:class:`RuntimeConfig` holds it in SI units; :func:`read_runtime` reads it from a TOML
table (every key optional, units in the key names), :func:`runtime_from_dict` from a dict
(the ROS node's parameters) and :func:`load_runtime_config` from a file's ``[runtime]``
table alone. The keys are documented in docs/config.md and chosen in docs/runtime.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hexrun.config.table import Problems, Table, read_toml, unknown_keys
from hexrun.errors import ConfigError

MODES = ("tips", "orientation", "both")
CANDIDATE_ORDERS = ("paper", "central")
MISMATCH_POLICIES = ("refuse", "use_artefact")
RESUME_PHASES = ("nearest", "step_out")
RUNTIME_KEYS: dict[str, tuple[str, float]] = {
    "mode": ("mode", 1.0), "radius": ("radius_rad", 1.0), "k": ("k", 1.0),
    "list_length": ("list_length", 1.0), "plan_budget": ("plan_budget_s", 1.0),
    "list_pool_scale": ("list_pool_scale", 1.0), "list_pool_leaves": ("list_pool_leaves", 1.0),
    "joint_speed": ("joint_speed_rad_s", 1.0), "path_tip_step": ("path_tip_step_mm", 1000.0),
    "joint_timeout": ("joint_timeout_s", 1.0), "imu_timeout": ("imu_timeout_s", 1.0),
    "seed": ("seed", 1.0), "straight_line_first": ("straight_line_first", 1.0),
    "track_detection": ("track_detection", 1.0),
    "track_travel": ("track_travel_mm", 1000.0),
    "track_speed": ("track_speed_mm_s", 1000.0),
    "track_rate_samples": ("track_rate_samples", 1.0),
    "track_arm_samples": ("track_arm_samples", 1.0),
    "candidate_order": ("candidate_order", 1.0), "resume_phase": ("resume_phase", 1.0),
    "resume_blend": ("resume_blend_s", 1.0),
    "recovery_lift": ("recovery_lift", 1.0),
    "servo_stiffness": ("servo_stiffness_nm_rad", 1.0),
    "plan_iterations": ("plan_iterations", 1.0), "shortcut_steps": ("shortcut_steps", 1.0),
    "on_constraint_mismatch": ("on_constraint_mismatch", 1.0),
    "estimate_ground": ("estimate_ground", 1.0),
    "ground_time_constant": ("ground_time_constant_s", 1.0),
    "ground_rate_limit": ("ground_rate_limit_deg_s", math.degrees(1.0)),
    "ground_tilt_max": ("ground_tilt_max_deg", math.degrees(1.0)),
    "recovery_max_plans": ("recovery_max_plans", 1.0),
    "recovery_max_paths": ("recovery_max_paths", 1.0),
    "recovery_max_time": ("recovery_max_s", 1.0),
    "recovery_tilt_paths": ("recovery_tilt_paths", 1.0),
}
"""RuntimeConfig field -> (its ``[runtime]`` key, the key's units per SI unit): one list
for the table, its schema and the ROS node's parameters."""


@dataclass(frozen=True)
class RuntimeConfig:
    """The stabiliser on the robot (hexrun.Stabiliser).

    Attributes:
        mode: constraints used for detection and recovery: "tips", "orientation" or "both".
        radius: r, the joint-space radius of Algorithm 1's neighbourhood [rad].
        k: stable configurations drawn per set (Algorithm 1's randomSelect).
        list_length: sets kept in the list A (the newest); bounds memory.
        list_pool_scale: the pools of P around each cycle sample reach this many times r
            (> 1), so that Algorithm 1's query costs the same whatever the size of P; 0: no
            pools, the KD-tree answers every query (:mod:`hexrun.stable_list.pools`).
        list_pool_leaves: the most KD-tree leaves a pool holds (a bigger neighbourhood
            keeps a uniform random subset of them).
        plan_budget: time budget of one RRT-Connect call [s].
        joint_speed: joint speed limit for executing recovery paths [rad/s].
        path_tip_step: largest tip displacement between consecutive path states [m].
        joint_timeout: joint readings older than this are stale [s].
        imu_timeout: IMU readings older than this are stale [s].
        seed: random seed (list sampling and OMPL).
        straight_line_first: before growing RRT-Connect trees, accept the straight segment
            c_current -> c_stable when every state on it is valid (a deviation from the
            paper, which always plans; see docs/runtime.md).
        track_detection: also detect a slip by tracking the gait cycle (an extension:
            :mod:`hexrun.detect.tracker`, docs/runtime.md).
        track_travel: the tracking detector's limit on a supporting foot's motion against
            the other supporting feet (a change of distance between them) [m].
        track_speed: ... and on that change's rate [m/s].
        track_rate_samples: joint samples in the rate fit.
        track_arm_samples: calm joint samples before the tracking detector is armed.
        candidate_order: "central" (the candidates ranked by centrality, a deviation:
            :mod:`hexrun.recovery.preference`) or "paper" (Algorithm 2's order).
        resume_phase: "step_out" (resume where the slipped leg lifts off, an extension) or
            "nearest" (the cycle sample nearest c_current).
        resume_blend: how long the gait engine blends back to the cycle on a resume before
            its phase runs on [s] (the robot's gait engine; hexsim's executor takes it).
        servo_stiffness: the servos' position stiffness [N m/rad]; > 0: recovery paths come
            with the commands that make the compliant servos end on them
            (:mod:`hexrun.recovery.deflection`, a deviation); 0: command the path.
        recovery_lift: with ``candidate_order`` "central", how high the slipped foot is
            aimed above its nominal tip, as a fraction of the M_stable cuboid's half
            height d_z / 2 [-].
        plan_iterations: RRT-Connect iterations per attempt: the fixed work that makes
            plans reproducible (``plan_budget`` is only a hard cap).
        shortcut_steps: shortcut attempts on a planned path.
        on_constraint_mismatch: "refuse" an artefact built for other constraints than the
            runtime's, or "use_artefact" (its constraints, its points in the runtime's
            M_stable); see :mod:`hexrun.artefact.compat`.
        estimate_ground: learn the ground plane (L) from the tilt the stance legs explain
            (:mod:`hexrun.detect.ground`); False keeps L level.
        ground_time_constant: time constant of the ground estimate [s].
        ground_rate_limit: fastest turn of the ground estimate [rad/s].
        ground_tilt_max: steepest ground the estimate takes [rad].
        recovery_max_plans: planning attempts without a path (since the detection or the
            last executed path) after which a recovery gives up: a terminal ``fault``.
        recovery_max_paths: executed paths after which a recovery still outside M_constr
            gives up.
        recovery_max_time: time since the detection after which a recovery gives up [s].
        recovery_tilt_paths: executed paths in a row that leave the body tilted beyond
            Theta by more than the legs explain, after which a recovery gives up.
    """

    mode: str = "both"
    radius: float = 0.15
    k: int = 5
    list_length: int = 50
    list_pool_scale: float = 3.0
    list_pool_leaves: int = 256
    plan_budget: float = 0.05
    joint_speed: float = 2.0
    path_tip_step: float = 0.003
    joint_timeout: float = 0.1
    imu_timeout: float = 0.05
    seed: int = 0
    straight_line_first: bool = True
    track_detection: bool = True
    track_travel: float = 0.02
    track_speed: float = 0.25
    track_rate_samples: int = 3
    track_arm_samples: int = 5
    candidate_order: str = "central"
    resume_phase: str = "step_out"
    resume_blend: float = 0.4
    recovery_lift: float = 0.85
    servo_stiffness: float = 0.0
    plan_iterations: int = 300
    shortcut_steps: int = 32
    on_constraint_mismatch: str = "refuse"
    estimate_ground: bool = True
    ground_time_constant: float = 1.0
    ground_rate_limit: float = math.radians(2.0)
    ground_tilt_max: float = math.radians(15.0)
    recovery_max_plans: int = 50
    recovery_max_paths: int = 10
    recovery_max_time: float = 10.0
    recovery_tilt_paths: int = 2


def read_runtime(t: Table) -> RuntimeConfig | None:
    """The ``[runtime]`` table's values (None when one is bad: its problem is recorded)."""
    d = RuntimeConfig()
    values = {
        "mode": t.string("mode", MODES, default=d.mode),
        "radius": t.number("radius_rad", lo=0, lo_open=True, default=d.radius),
        "k": t.integer("k", lo=1, hi=10_000, default=d.k),
        "list_length": t.integer("list_length", lo=1, hi=1_000_000, default=d.list_length),
        "list_pool_scale": t.number("list_pool_scale", lo=0, hi=100,
                                    default=d.list_pool_scale),
        "list_pool_leaves": t.integer("list_pool_leaves", lo=1, hi=10_000_000,
                                      default=d.list_pool_leaves),
        "plan_budget": t.number("plan_budget_s", lo=0, lo_open=True, hi=60.0,
                                default=d.plan_budget),
        "joint_speed": t.number("joint_speed_rad_s", lo=0, lo_open=True,
                                default=d.joint_speed),
        "path_tip_step": t.number("path_tip_step_mm", lo=0, lo_open=True,
                                  default=d.path_tip_step * 1000),
        "joint_timeout": t.number("joint_timeout_s", lo=0, lo_open=True,
                                  default=d.joint_timeout),
        "imu_timeout": t.number("imu_timeout_s", lo=0, lo_open=True, default=d.imu_timeout),
        "seed": t.integer("seed", lo=0, hi=2**31 - 1, default=d.seed),
        "straight_line_first": t.boolean("straight_line_first", default=d.straight_line_first),
        "track_detection": t.boolean("track_detection", default=d.track_detection),
        "track_travel": t.number("track_travel_mm", lo=0, lo_open=True,
                                    default=d.track_travel * 1000),
        "track_speed": t.number("track_speed_mm_s", lo=0, lo_open=True,
                                   default=d.track_speed * 1000),
        "track_rate_samples": t.integer("track_rate_samples", lo=2, hi=1000,
                                        default=d.track_rate_samples),
        "track_arm_samples": t.integer("track_arm_samples", lo=1, hi=100_000,
                                       default=d.track_arm_samples),
        "candidate_order": t.string("candidate_order", CANDIDATE_ORDERS,
                                    default=d.candidate_order),
        "resume_phase": t.string("resume_phase", RESUME_PHASES, default=d.resume_phase),
        "resume_blend": t.number("resume_blend_s", lo=0, hi=5, default=d.resume_blend),
        "recovery_lift": t.number("recovery_lift", lo=0, hi=1, default=d.recovery_lift),
        "servo_stiffness": t.number("servo_stiffness_nm_rad", lo=0,
                                    default=d.servo_stiffness),
        "plan_iterations": t.integer("plan_iterations", lo=1, hi=10_000_000,
                                     default=d.plan_iterations),
        "shortcut_steps": t.integer("shortcut_steps", lo=0, hi=1_000_000,
                                    default=d.shortcut_steps),
        "on_constraint_mismatch": t.string("on_constraint_mismatch", MISMATCH_POLICIES,
                                           default=d.on_constraint_mismatch),
        "estimate_ground": t.boolean("estimate_ground", default=d.estimate_ground),
        "ground_time_constant": t.number("ground_time_constant_s", lo=0, lo_open=True,
                                         hi=3600, default=d.ground_time_constant),
        "ground_rate_limit": t.number("ground_rate_limit_deg_s", lo=0, lo_open=True, hi=360,
                                      default=math.degrees(d.ground_rate_limit)),
        "ground_tilt_max": t.number("ground_tilt_max_deg", lo=0, hi=45,
                                    default=math.degrees(d.ground_tilt_max)),
        "recovery_max_plans": t.integer("recovery_max_plans", lo=1, hi=10_000_000,
                                        default=d.recovery_max_plans),
        "recovery_max_paths": t.integer("recovery_max_paths", lo=1, hi=10_000_000,
                                        default=d.recovery_max_paths),
        "recovery_max_time": t.number("recovery_max_s", lo=0, lo_open=True, hi=1e6,
                                      default=d.recovery_max_time),
        "recovery_tilt_paths": t.integer("recovery_tilt_paths", lo=1, hi=10_000_000,
                                         default=d.recovery_tilt_paths),
    }
    if values["list_pool_scale"] is not None and 0 < values["list_pool_scale"] <= 1:
        t.fail(ConfigError(t.key("list_pool_scale"), values["list_pool_scale"],
                           "0 (no pools) or a number > 1"))
    if t.failed:
        return None
    for name, (_, scale) in RUNTIME_KEYS.items():  # e.g. [mm] -> [m], [deg] -> [rad]
        if scale != 1.0:
            values[name] /= scale  # type: ignore[operator]
    return RuntimeConfig(**values)  # type: ignore[arg-type]


def runtime_from_dict(data: dict[str, Any], source: str = "") -> RuntimeConfig:
    """Validate a ``[runtime]`` table given as a dict (every key optional; defaults in
    RuntimeConfig), e.g. a ROS node's parameters.

    Raises:
        ConfigError: unknown keys or bad values, all of them (named ``runtime.KEY``).
    """
    problems = Problems(source)
    keys = tuple(key for key, _ in RUNTIME_KEYS.values())
    problems.items += unknown_keys({"runtime": data}, {"runtime": keys})
    cfg = read_runtime(Table(data, "runtime", problems))
    problems.raise_if_any()
    return cfg  # type: ignore[return-value]


def load_runtime_config(path: str | Path) -> RuntimeConfig:
    """Read only the ``[runtime]`` table of a TOML file (what the robot needs besides the
    artefact). Raises ConfigError."""
    path = Path(path)
    return runtime_from_dict(read_toml(path).get("runtime", {}), source=str(path))
