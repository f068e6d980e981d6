"""The robot-side tables of the config: one TOML file (plus the URDF it names) describes a
robot and its use.

Human-facing values carry their unit in the key (``_mm``, ``_deg``, ``_s``); the frozen
dataclasses hold SI values ([m], [rad], [s]). Every problem is found before any is
reported: one :class:`~hexrun.errors.ConfigError` (or a ``ConfigProblemsError`` listing them)
naming the key, the value and what is allowed; unknown keys name the closest known one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from hexrun.config.param import (
    CUSTOM,
    DEG,
    INTEGER,
    MM,
    NAMES,
    NUMBERS,
    STRING,
    Param,
    Unit,
    divided,
    keys_of,
    param,
    params_of,
    read_params,
    si_unit,
)
from hexrun.config.runtime import MODES, RUNTIME_PARAMS, RuntimeConfig, read_runtime, scaled_to
from hexrun.config.table import Problems, Table, read_toml, unknown_keys
from hexrun.errors import ConfigError

DEFAULT_MIN_MARGIN_MM = 5.0
"""Default ``constraints.min_stability_margin_mm`` (why 5 mm: docs/method.md, section 4)."""


_COUNT = {"kind": INTEGER, "unit_text": "count"}
_RAD = si_unit("rad")


@dataclass(frozen=True)
class RobotConfig:
    """Where the robot description is and how to read it (``[robot]``).

    Attributes:
        urdf_path: absolute path of the URDF file.
        foot_frames: the foot-tip link of each leg, in ``legs``' order.
    """

    urdf_path: str = param(
        "urdf", "the URDF, relative to this file (or absolute)", kind=CUSTOM, unit_text="path",
        port="yours")
    base_link: str = param(
        "base_link", "the URDF link of the body frame B: x forward, y left, z up "
        "([frames.md](frames.md))", kind=STRING, unit_text="name",
        port="the link at the centre of your hip plane; re-orient it in the URDF if your base "
        "is not x forward, z up")
    legs: tuple[str, ...] = param(
        "legs", "leg names in configuration order; q is leg-major in this order", kind=NAMES,
        unit_text="names",
        port="your legs, any names; the order fixes the joint order of every q")
    foot_frames: tuple[str, ...] = param(
        "foot_frame", "the foot-tip link of each leg, `{leg}` replaced by the leg name",
        kind=CUSTOM, unit_text="pattern",
        port="a link at the centre of the foot's contact (add a fixed link to the URDF if "
        "needed)")
    joints_per_leg: int = param(
        "joints_per_leg", "moving joints from the body to each foot, checked against the URDF",
        lo=1, hi=12, port="3 for coxa-femur-tibia legs", **_COUNT)


@dataclass(frozen=True)
class StanceConfig:
    """Nominal standing posture (defines the cuboid centres; ``[stance]``).

    Attributes:
        ik_seed: (joints_per_leg,) joint guess that picks the IK branch of the first leg;
            the other legs' follow it, mirrored where their joint axes are (see
            :func:`hexrun.model.robot.ik_seeds`) [rad].
        ik_seed_by_leg: (leg name, seed) pairs that replace that seed for these legs [rad].
    """

    body_height: float = param(
        "body_height_mm", "height of B's origin above the plane of the feet", MM, lo=0,
        lo_open=True, port="your standing height")
    foot_reach: float = param(
        "foot_reach_mm", "horizontal distance of each nominal foot from its first joint, along "
        "the leg's direction at q = 0", MM, lo=0, lo_open=True,
        port="a comfortable reach, well inside the leg's workspace")
    ik_seed: tuple[float, ...] = param(
        "ik_seed_deg", "the first leg's joint guess that picks the IK branch (knee up); every "
        "other leg takes it negated where its joint axis, in its own leg frame, turns the other "
        "way (mirrored URDFs)", DEG, kind=CUSTOM, unit_text="deg, `joints_per_leg` values",
        port="angles near your standing posture")
    ik_seed_by_leg: tuple[tuple[str, tuple[float, ...]], ...] = param(
        "ik_seed_by_leg_deg", "seeds for named legs, replacing the automatic mirror", DEG,
        kind=CUSTOM, unit_text="inline table: leg name -> deg, `joints_per_leg` values",
        default=(), default_text="`{}`", port="only if that picks the wrong branch for a leg")


@dataclass(frozen=True)
class ConstraintConfig:
    """T_constr (outer cuboids D) and T_stable (inner cuboids d), and Theta
    (``[constraints]``)."""

    mode: str = param("mode", "which constraints define M_stable for the build", kind=STRING,
                      choices=MODES, port="`both` (the paper's best)")
    outer_size: tuple[float, float, float] = param(
        "outer_size_mm", "D: full edge lengths x, y, z of each foot's outer cuboid; leaving "
        "it is a detection", MM, kind=NUMBERS, n=3, lo=0, lo_open=True,
        unit_text="mm, 3 values",
        port="a little more than your gait moves a foot (stance stroke + margin in x; lift + "
        "margin in z)")
    inner_size: tuple[float, float, float] = param(
        "inner_size_mm", "d: the inner cuboid, every edge smaller than D's; the cache lies "
        "inside", MM, kind=NUMBERS, n=3, lo=0, lo_open=True, unit_text="mm, 3 values",
        port="the gait must stay inside (record-cycle checks it)")
    roll_limit: float = param("roll_limit_deg", "Θ: the largest |roll|", DEG, lo=0,
                              lo_open=True, hi=89, port="what your robot tolerates while walking")
    pitch_limit: float = param("pitch_limit_deg", "Θ: the largest |pitch|", DEG, lo=0,
                               lo_open=True, hi=89, port="likewise")
    contact_tol: float = param(
        "contact_tol_mm", "a foot this close to the support plane counts as in contact", MM,
        lo=0, lo_open=True, default=0.001, port="about the foot's compliance")
    min_margin: float = param(
        "min_stability_margin_mm", "required static stability margin of predicted "
        "configurations, on every resting facet ([method.md](method.md), section 4)", MM, lo=0,
        default=DEFAULT_MIN_MARGIN_MM / 1000,
        port="about the tip error of a servo count or two, plus your CoM's uncertainty")


@dataclass(frozen=True)
class GaitConfig:
    """Alternating tripod gait, walking straight along +x of B (``[gait]``)."""

    tripods: tuple[tuple[str, ...], tuple[str, ...]] = param(
        "tripods", "the legs that swing together; phase 0 is where `tripods[0]` touches down",
        kind=CUSTOM, unit_text="two lists of leg names", port="alternate left/right, front to "
        "back")
    period: float = param("period_s", "one cycle", si_unit("s"), lo=0, lo_open=True,
                          port="your gait's period (`record-cycle --from-bag` measures it)")
    step_length: float = param("step_length_mm", "foot travel per stance along x", MM, lo=0)
    lift_height: float = param("lift_height_mm", "swing apex above the ground", MM, lo=0,
                               port="below d_z / 2, or the swing leaves M_stable")
    samples: int = param("samples", "configurations per recorded cycle", lo=8, hi=1_000_000,
                         port="400 is plenty", **_COUNT)


GAIT_NAMES = ("tripod", "ripple", "wave")
"""The gaits of the gait engine (hexgait.gaits: duty factors and leg order as OpenSHC's)."""
_MM_S, _MM_S2 = divided("mm/s", "m/s", 1000), divided("mm/s^2", "m/s^2", 1000)
_DEG_S = Unit("deg/s", "rad/s", math.radians, math.degrees(1.0))
_DEG_S2 = Unit("deg/s^2", "rad/s^2", math.radians, math.degrees(1.0))


@dataclass(frozen=True)
class WalkConfig:
    """The walking the robot does beyond the recorded cycle: the body-velocity command
    envelope and the gaits (``[walk]``; hexgait's engine), in SI ([m/s], [rad/s], [s]).
    None: derived from ``[gait]`` (docs/gaits.md)."""

    gaits: tuple[str, ...] = param(
        "gaits", "the gaits the robot walks (switchable while walking)", kind=NAMES,
        unit_text="names", default=GAIT_NAMES,
        rule=(lambda v: all(g in GAIT_NAMES for g in v), f"names from {', '.join(GAIT_NAMES)}"),
        port="those your gait generator offers")
    forward_speed: float | None = param(
        "forward_speed_mm_s", "the largest forward body speed", _MM_S, lo=0, lo_open=True,
        default=None, default_text="1.5 x the cycle's (2 step / period)",
        port="your robot's top speed")
    backward_speed: float | None = param(
        "backward_speed_mm_s", "the largest backward body speed", _MM_S, lo=0, lo_open=True,
        default=None, default_text="1.5 x the cycle's")
    sideways_speed: float | None = param(
        "sideways_speed_mm_s", "the largest sideways body speed (either way)", _MM_S, lo=0,
        lo_open=True, default=None, default_text="the cycle's speed")
    yaw_rate: float = param(
        "yaw_rate_deg_s", "the largest yaw rate (either way), on the spot too", _DEG_S, lo=0,
        lo_open=True, default=math.radians(30.0))
    linear_accel: float | None = param(
        "linear_accel_mm_s2", "rate limit of the commanded linear velocity (its norm)",
        _MM_S2, lo=0, lo_open=True, default=None,
        default_text="the cycle's speed per period")
    yaw_accel: float | None = param(
        "yaw_accel_deg_s2", "rate limit of the commanded yaw rate", _DEG_S2, lo=0,
        lo_open=True, default=None, default_text="`yaw_rate_deg_s` per period")
    stance_s: float | None = param(
        "stance_s", "every gait's stance time (a gait's period is this over its duty factor)",
        si_unit("s"), lo=0, lo_open=True, default=None,
        default_text="the cycle's (period / 2)",
        port="longer stances make longer strides at the same speed")


@dataclass(frozen=True)
class BuildConfig:
    """Offline cache build (``[build]``, hexcache build)."""

    seeds: int = param("seeds", "trees, seeded evenly along the cycle", lo=1, hi=100_000,
                       port="48", **_COUNT)
    nodes_per_tree: int = param("nodes_per_tree", "nodes per tree; P has seeds x nodes points",
                                lo=1, hi=10_000_000, port="500", **_COUNT)
    seed: int = param("seed", "master random seed (the build is bit-identical for any "
                      "`--jobs`)", kind=INTEGER, unit_text="integer", lo=0, hi=2**31 - 1)
    range: float = param("range_rad", "RRT step in joint space (18-D Euclidean)", _RAD, lo=0,
                         lo_open=True, port="0.05")
    bounds_margin: float = param(
        "bounds_margin_rad", "sampling box: the cycle's joint range widened by this, clipped to "
        "the limits", _RAD, lo=0, port="0.25")
    tip_resolution: float = param(
        "tip_resolution_mm", "the largest foot motion between two checked states of an edge",
        MM, lo=0, lo_open=True, port="3.0")


WORLD_TABLES = ("sim", "experiment", "baseline", "scenario")
"""Top-level tables that describe the robot's simulated world and experiment: kept as read
(``HexstabConfig.world``) and checked by the workstation's simulator (hexsim) against its
own schema, never used on the robot."""


@dataclass(frozen=True)
class HexstabConfig:
    """Everything one config file says (``world``: the raw :data:`WORLD_TABLES`)."""

    robot: RobotConfig
    stance: StanceConfig
    constraints: ConstraintConfig
    gait: GaitConfig
    build: BuildConfig
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)
    walk: WalkConfig = field(default_factory=WalkConfig)
    source: str = ""
    world: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON-able data (SI units)."""
        return asdict(self)


# --------------------------------------------------------------------------- reading
TABLE_PARAMS: dict[str, tuple[Param, ...]] = {
    "robot": params_of(RobotConfig), "stance": params_of(StanceConfig),
    "constraints": params_of(ConstraintConfig), "gait": params_of(GaitConfig),
    "build": params_of(BuildConfig), "runtime": RUNTIME_PARAMS, "walk": params_of(WalkConfig)}
"""Every robot-side table and its declared keys (docs/config.md's tables)."""
SCHEMA: dict[str, tuple[str, ...]] = {
    name: keys_of(params) for name, params in TABLE_PARAMS.items()}
"""Every table of the config file and its keys: what unknown keys are checked against.
``"NAME.*"`` stands for a table of named sub-tables ([NAME.anything]) with those keys."""

REQUIRED_TABLES = ("robot", "stance", "constraints", "gait", "build")


def _robot(t: Table, base_dir: Path) -> RobotConfig | None:
    values = read_params(t, TABLE_PARAMS["robot"])
    urdf, pattern = t.string("urdf"), t.string("foot_frame")
    urdf_path = None
    if urdf is not None:
        urdf_path = Path(urdf) if Path(urdf).is_absolute() else base_dir / urdf
        if not urdf_path.is_file():
            t.fail(ConfigError(t.key("urdf"), urdf, f"an existing file (looked at {urdf_path})"))
    if pattern is not None and "{leg}" not in pattern:
        t.fail(ConfigError(t.key("foot_frame"), pattern, "a pattern containing '{leg}'"))
    if t.failed or urdf_path is None or pattern is None:
        return None
    return RobotConfig(
        urdf_path=str(urdf_path.resolve()),
        foot_frames=tuple(pattern.replace("{leg}", leg) for leg in values["legs"]), **values)


def _stance(t: Table, joints_per_leg: int | None,
            legs: tuple[str, ...] | None) -> StanceConfig | None:
    values = read_params(t, TABLE_PARAMS["stance"])
    seed = t.numbers("ik_seed_deg", joints_per_leg)
    by_leg: list[tuple[str, tuple[float, ...]]] = []
    per = t.table("ik_seed_by_leg_deg", default={})  # { leg = [deg, ...] }, optional
    for leg in per.data if per is not None else ():
        if legs is not None and leg not in legs:
            t.fail(ConfigError(per.key(leg), per.data[leg],
                               f"a leg name from robot.legs ({', '.join(legs)})"))
            continue
        leg_seed = per.numbers(leg, joints_per_leg)
        if leg_seed is not None:
            by_leg.append((leg, tuple(math.radians(v) for v in leg_seed)))
    if t.failed or seed is None:
        return None
    return StanceConfig(ik_seed=tuple(math.radians(v) for v in seed),
                        ik_seed_by_leg=tuple(by_leg), **values)


def _constraints(t: Table) -> ConstraintConfig | None:
    values = read_params(t, TABLE_PARAMS["constraints"])
    outer, inner = values.get("outer_size"), values.get("inner_size")
    if outer is not None and inner is not None:
        for axis, o, i in zip("xyz", t.data["outer_size_mm"], t.data["inner_size_mm"],
                              strict=True):
            if not i < o:
                t.fail(ConfigError(t.key("inner_size_mm"), t.data["inner_size_mm"],
                                   f"each inner edge smaller than the outer one "
                                   f"({axis}: {float(i)} >= {float(o)})"))
                break
    return None if t.failed else ConstraintConfig(**values)


def _gait(t: Table, legs: tuple[str, ...] | None) -> GaitConfig | None:
    raw = t.raw("tripods")
    values = read_params(t, TABLE_PARAMS["gait"])
    if raw is not None:
        _check_tripods(t, raw, legs)
    if t.failed:
        return None
    return GaitConfig(tripods=(tuple(raw[0]), tuple(raw[1])), **values)


def _check_tripods(t: Table, raw: Any, legs: tuple[str, ...] | None) -> None:
    if not (isinstance(raw, list) and len(raw) == 2
            and all(isinstance(g, list) and g for g in raw)):
        t.fail(ConfigError(t.key("tripods"), raw, "two non-empty lists of leg names"))
        return
    if legs is None:  # robot.legs is bad: reported there
        return
    flat = [leg for g in raw for leg in g]
    unknown = [leg for leg in flat if leg not in legs]
    if unknown:
        t.fail(ConfigError(t.key("tripods"), unknown[0],
                           f"a leg name from robot.legs ({', '.join(legs)})"))
    elif sorted(flat) != sorted(legs):
        t.fail(ConfigError(t.key("tripods"), raw, "every leg of robot.legs exactly once"))


def _build(t: Table) -> BuildConfig | None:
    values = read_params(t, TABLE_PARAMS["build"])
    return None if t.failed else BuildConfig(**values)


def _walk(t: Table) -> WalkConfig | None:
    values = read_params(t, TABLE_PARAMS["walk"])
    rule = params_of(WalkConfig)[0].rule
    gaits = values.get("gaits")
    if gaits is not None and rule is not None and not rule[0](gaits):
        t.fail(ConfigError(t.key("gaits"), list(gaits), rule[1]))
    return None if t.failed else WalkConfig(**values)


def config_from_dict(data: dict[str, Any], base_dir: Path, source: str = "") -> HexstabConfig:
    """Validate parsed TOML data; relative paths are resolved against ``base_dir``.

    Raises:
        ConfigError: the one problem found, or :class:`~hexrun.errors.ConfigProblemsError`
            listing every problem (unknown keys with the closest known key first).
    """
    problems = Problems(source)
    problems.items += unknown_keys(data, SCHEMA, passthrough=WORLD_TABLES)
    top = Table(data, "", problems)
    tables = {name: top.table(name) for name in REQUIRED_TABLES}
    robot = _robot(tables["robot"], base_dir) if tables["robot"] else None
    t = tables
    stance = (_stance(t["stance"], robot and robot.joints_per_leg, robot and robot.legs)
              if t["stance"] else None)
    constraints = _constraints(t["constraints"]) if t["constraints"] else None
    gait = _gait(t["gait"], robot and robot.legs) if t["gait"] else None
    build = _build(t["build"]) if t["build"] else None
    runtime_table = top.table("runtime", default={})
    runtime = read_runtime(runtime_table) if runtime_table else None
    walk_table = top.table("walk", default={})
    walk = _walk(walk_table) if walk_table else None
    problems.raise_if_any()
    if (robot is None or stance is None or constraints is None or gait is None or build is None
            or runtime is None or walk is None):  # unreachable: their problems were raised above
        raise ConfigError("", None, "every table valid")
    world = {name: data[name] for name in WORLD_TABLES if name in data}
    runtime = scaled_to(runtime, stance.foot_reach)  # the lengths it leaves out: the robot's
    return HexstabConfig(robot=robot, stance=stance, constraints=constraints, gait=gait,
                         build=build, runtime=runtime, walk=walk, source=source, world=world)


def load_config(path: str | Path) -> HexstabConfig:
    """Read and validate a TOML config file.

    Raises:
        ConfigError: unreadable file, bad TOML, or any invalid entry.
    """
    path = Path(path)
    return config_from_dict(read_toml(path), path.parent, source=str(path.resolve()))
