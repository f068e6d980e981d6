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

from hexrun.config.runtime import MODES, RUNTIME_KEYS, RuntimeConfig, read_runtime
from hexrun.config.table import Problems, Table, read_toml, unknown_keys
from hexrun.errors import ConfigError

DEFAULT_MIN_MARGIN_MM = 5.0
"""Default ``constraints.min_stability_margin_mm`` (why 5 mm: docs/method.md, section 4)."""


@dataclass(frozen=True)
class RobotConfig:
    """Where the robot description is and how to read it.

    Attributes:
        urdf_path: absolute path of the URDF file.
        base_link: body link (frame B).
        legs: leg names in configuration order; q is leg-major in this order.
        foot_frames: the foot-tip link of each leg.
        joints_per_leg: moving joints per leg, checked against the URDF.
    """

    urdf_path: str
    base_link: str
    legs: tuple[str, ...]
    foot_frames: tuple[str, ...]
    joints_per_leg: int


@dataclass(frozen=True)
class StanceConfig:
    """Nominal standing posture (defines the cuboid centres).

    Attributes:
        body_height: height of B's origin above the tip plane [m].
        foot_reach: horizontal distance of each nominal tip from its first joint [m].
        ik_seed: (joints_per_leg,) joint guess that picks the IK branch of the first leg;
            the other legs' follow it, mirrored where their joint axes are (see
            :func:`hexrun.model.robot.ik_seeds`) [rad].
        ik_seed_by_leg: (leg name, seed) pairs that replace that seed for these legs [rad].
    """

    body_height: float
    foot_reach: float
    ik_seed: tuple[float, ...]
    ik_seed_by_leg: tuple[tuple[str, tuple[float, ...]], ...] = ()


@dataclass(frozen=True)
class ConstraintConfig:
    """T_constr (outer cuboids D) and T_stable (inner cuboids d), and Theta.

    Attributes:
        mode: which constraints apply: "tips", "orientation" or "both".
        outer_size: (3,) full edge lengths D_x, D_y, D_z of the M_constr cuboids [m].
        inner_size: (3,) full edge lengths d_x, d_y, d_z of the M_stable cuboids [m].
        roll_limit: |roll| bound [rad]. pitch_limit: |pitch| bound [rad].
        contact_tol: a tip this close to the support plane is in contact [m].
        min_margin: required static stability margin for the model prediction [m].
    """

    mode: str
    outer_size: tuple[float, float, float]
    inner_size: tuple[float, float, float]
    roll_limit: float
    pitch_limit: float
    contact_tol: float
    min_margin: float


@dataclass(frozen=True)
class GaitConfig:
    """Alternating tripod gait, walking straight along +x of B.

    Attributes:
        tripods: two groups of legs that swing together.
        period: cycle duration [s]. step_length: tip travel per stance along x [m].
        lift_height: swing apex above the ground [m].
        samples: configurations per recorded cycle.
    """

    tripods: tuple[tuple[str, ...], tuple[str, ...]]
    period: float
    step_length: float
    lift_height: float
    samples: int


@dataclass(frozen=True)
class BuildConfig:
    """Offline cache build (hexcache build).

    Attributes:
        seeds: number of seeds (trees) on the cycle. nodes_per_tree: nodes per tree.
        seed: master random seed. range: RRT step length in joint space [rad].
        bounds_margin: margin around the cycle's joint box for the RRT bounds [rad].
        tip_resolution: largest tip displacement between motion-checked states [m].
    """

    seeds: int
    nodes_per_tree: int
    seed: int
    range: float
    bounds_margin: float
    tip_resolution: float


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
    source: str = ""
    world: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as plain JSON-able data (SI units)."""
        return asdict(self)


# --------------------------------------------------------------------------- reading
SCHEMA: dict[str, tuple[str, ...]] = {
    "robot": ("urdf", "base_link", "legs", "foot_frame", "joints_per_leg"),
    "stance": ("body_height_mm", "foot_reach_mm", "ik_seed_deg", "ik_seed_by_leg_deg"),
    "constraints": ("mode", "outer_size_mm", "inner_size_mm", "roll_limit_deg",
                    "pitch_limit_deg", "contact_tol_mm", "min_stability_margin_mm"),
    "gait": ("tripods", "period_s", "step_length_mm", "lift_height_mm", "samples"),
    "build": ("seeds", "nodes_per_tree", "seed", "range_rad", "bounds_margin_rad",
              "tip_resolution_mm"),
    "runtime": tuple(key for key, _ in RUNTIME_KEYS.values()),
}
"""Every table of the config file and its keys: what unknown keys are checked against.
A new table or key is one entry here (and the code that reads it). ``"NAME.*"`` stands for
a table of named sub-tables ([NAME.anything]) with those keys. Documented in
docs/config.md."""

REQUIRED_TABLES = ("robot", "stance", "constraints", "gait", "build")


def _robot(t: Table, base_dir: Path) -> RobotConfig | None:
    urdf, legs, pattern = t.string("urdf"), t.names("legs"), t.string("foot_frame")
    base, joints = t.string("base_link"), t.integer("joints_per_leg", lo=1, hi=12)
    urdf_path = None
    if urdf is not None:
        urdf_path = Path(urdf) if Path(urdf).is_absolute() else base_dir / urdf
        if not urdf_path.is_file():
            t.fail(ConfigError(t.key("urdf"), urdf, f"an existing file (looked at {urdf_path})"))
    if pattern is not None and "{leg}" not in pattern:
        t.fail(ConfigError(t.key("foot_frame"), pattern, "a pattern containing '{leg}'"))
    if t.failed:
        return None
    return RobotConfig(
        urdf_path=str(urdf_path.resolve()), base_link=base, legs=legs,  # type: ignore[union-attr, arg-type]
        foot_frames=tuple(pattern.replace("{leg}", leg) for leg in legs),  # type: ignore[union-attr]
        joints_per_leg=joints)  # type: ignore[arg-type]


def _stance(t: Table, joints_per_leg: int | None,
            legs: tuple[str, ...] | None) -> StanceConfig | None:
    height = t.number("body_height_mm", lo=0, lo_open=True)
    reach = t.number("foot_reach_mm", lo=0, lo_open=True)
    seed = t.numbers("ik_seed_deg", joints_per_leg)
    by_leg: list[tuple[str, tuple[float, ...]]] = []
    per = t.table("ik_seed_by_leg_deg", default={})  # { leg = [deg, ...] }, optional
    for leg in per.data if per is not None else ():
        if legs is not None and leg not in legs:
            t.fail(ConfigError(per.key(leg), per.data[leg],  # type: ignore[union-attr]
                               f"a leg name from robot.legs ({', '.join(legs)})"))
            continue
        values = per.numbers(leg, joints_per_leg)  # type: ignore[union-attr]
        if values is not None:
            by_leg.append((leg, tuple(math.radians(v) for v in values)))
    if t.failed:
        return None
    return StanceConfig(body_height=height / 1000, foot_reach=reach / 1000,  # type: ignore[operator]
                        ik_seed=tuple(math.radians(v) for v in seed),  # type: ignore[union-attr]
                        ik_seed_by_leg=tuple(by_leg))


def _constraints(t: Table) -> ConstraintConfig | None:
    outer = t.numbers("outer_size_mm", 3, positive=True)
    inner = t.numbers("inner_size_mm", 3, positive=True)
    mode = t.string("mode", MODES)
    roll = t.number("roll_limit_deg", lo=0, hi=89, lo_open=True)
    pitch = t.number("pitch_limit_deg", lo=0, hi=89, lo_open=True)
    contact = t.number("contact_tol_mm", lo=0, lo_open=True, default=1.0)
    margin = t.number("min_stability_margin_mm", lo=0, default=DEFAULT_MIN_MARGIN_MM)
    if outer is not None and inner is not None:
        for axis, o, i in zip("xyz", outer, inner, strict=True):
            if not i < o:
                t.fail(ConfigError(t.key("inner_size_mm"), list(inner),
                                   f"each inner edge smaller than the outer one "
                                   f"({axis}: {i} >= {o})"))
                break
    if t.failed:
        return None
    return ConstraintConfig(
        mode=mode,  # type: ignore[arg-type]
        outer_size=tuple(v / 1000 for v in outer),  # type: ignore[arg-type, union-attr]
        inner_size=tuple(v / 1000 for v in inner),  # type: ignore[arg-type, union-attr]
        roll_limit=math.radians(roll), pitch_limit=math.radians(pitch),  # type: ignore[arg-type]
        contact_tol=contact / 1000, min_margin=margin / 1000)  # type: ignore[operator]


def _gait(t: Table, legs: tuple[str, ...] | None) -> GaitConfig | None:
    raw = t.raw("tripods")
    period = t.number("period_s", lo=0, lo_open=True)
    step = t.number("step_length_mm", lo=0)
    lift = t.number("lift_height_mm", lo=0)
    samples = t.integer("samples", lo=8, hi=1_000_000)
    if raw is not None:
        _check_tripods(t, raw, legs)
    if t.failed:
        return None
    return GaitConfig(tripods=(tuple(raw[0]), tuple(raw[1])), period=period,  # type: ignore[arg-type, index]
                      step_length=step / 1000, lift_height=lift / 1000,  # type: ignore[operator]
                      samples=samples)  # type: ignore[arg-type]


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
    values = {
        "seeds": t.integer("seeds", lo=1, hi=100_000),
        "nodes_per_tree": t.integer("nodes_per_tree", lo=1, hi=10_000_000),
        "seed": t.integer("seed", lo=0, hi=2**31 - 1),
        "range": t.number("range_rad", lo=0, lo_open=True),
        "bounds_margin": t.number("bounds_margin_rad", lo=0),
        "tip_resolution": t.number("tip_resolution_mm", lo=0, lo_open=True),
    }
    if t.failed:
        return None
    values["tip_resolution"] /= 1000  # type: ignore[operator]
    return BuildConfig(**values)  # type: ignore[arg-type]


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
    parts = {
        "stance": _stance(tables["stance"], robot and robot.joints_per_leg,
                          robot and robot.legs)
        if tables["stance"] else None,
        "constraints": _constraints(tables["constraints"]) if tables["constraints"] else None,
        "gait": _gait(tables["gait"], robot and robot.legs) if tables["gait"] else None,
        "build": _build(tables["build"]) if tables["build"] else None,
    }
    runtime_table = top.table("runtime", default={})
    runtime = read_runtime(runtime_table) if runtime_table else None
    problems.raise_if_any()
    world = {name: data[name] for name in WORLD_TABLES if name in data}
    return HexstabConfig(robot=robot, runtime=runtime, source=source, world=world,  # type: ignore[arg-type]
                         **parts)


def load_config(path: str | Path) -> HexstabConfig:
    """Read and validate a TOML config file.

    Raises:
        ConfigError: unreadable file, bad TOML, or any invalid entry.
    """
    path = Path(path)
    return config_from_dict(read_toml(path), path.parent, source=str(path.resolve()))
