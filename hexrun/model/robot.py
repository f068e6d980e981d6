"""Assemble a robot from a config: the model, the nominal stance and the constraint map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexrun.config import ConstraintConfig, HexstabConfig, StanceConfig
from hexrun.errors import (
    ConfigError,
    JointLimitError,
    KinematicsError,
    ModelError,
    OutOfReachError,
)
from hexrun.model.constraints import ConstraintMap, Constraints
from hexrun.model.kinematics import HexapodModel


@dataclass(frozen=True)
class Robot:
    """A robot ready for kinematics and constraint checks.

    Attributes:
        model: kinematics and masses from the URDF.
        cmap: f_C^T with the configured constraints.
        q_nominal: (nq,) the nominal standing configuration [rad].
        tips_nominal_in_body: (L, 3) its foot tips in B [m].
    """

    model: HexapodModel
    cmap: ConstraintMap
    q_nominal: np.ndarray
    tips_nominal_in_body: np.ndarray


def nominal_tips_in_body(model: HexapodModel, stance: StanceConfig) -> np.ndarray:
    """Nominal tips in B [m]: each at ``foot_reach`` from its leg's first joint, horizontally
    along the direction the leg points at q = 0, and ``body_height`` below B's origin."""
    frames = model.leg_frames(np.zeros(model.nq))
    hips = frames.p[0, :, 0]  # (L, 3)
    out = frames.tips[0] - hips
    out[:, 2] = 0.0
    length = np.linalg.norm(out, axis=-1, keepdims=True)
    if np.any(length < 1e-9):
        raise ModelError("a leg points straight down at q = 0: cannot infer its mount direction")
    tips = hips + stance.foot_reach * out / length
    tips[:, 2] = -stance.body_height
    return tips


def leg_axes(model: HexapodModel) -> np.ndarray:
    """(L, J, 3) every joint's axis at q = 0 in its leg's own frame: x along the direction
    the leg points (horizontally, hip to tip), z up (B's z), y = z x x."""
    frames = model.leg_frames(np.zeros(model.nq))
    axes_in_body = (frames.R[0] @ model.chains.axis[..., None])[..., 0]  # (L, J, 3)
    out = frames.tips[0] - frames.p[0, :, 0]
    out[:, 2] = 0.0
    x = out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-12)
    z = np.broadcast_to([0.0, 0.0, 1.0], x.shape)
    y = np.cross(z, x)
    return np.einsum("lkc,ljc->ljk", np.stack([x, y, z], axis=1), axes_in_body)


def ik_seeds(model: HexapodModel, stance: StanceConfig) -> tuple[np.ndarray, list[str]]:
    """The IK seed of every leg (L, J) [rad], and how each was chosen (for messages).

    ``stance.ik_seed`` is the first leg's. Another leg takes it joint by joint, negated where
    its joint axis (in its own leg frame, :func:`leg_axes`) points opposite to the first
    leg's: the same knee-up posture for a leg whose knee turns the other way (mirrored
    URDFs). ``stance.ik_seed_by_leg`` overrides legs by name.
    """
    axes = leg_axes(model)
    base = np.asarray(stance.ik_seed, dtype=float)
    sign = np.where(np.einsum("ljk,jk->lj", axes, axes[0]) < 0, -1.0, 1.0)  # (L, J)
    seeds = sign * base
    how = ["as configured" if np.all(row > 0) else
           "mirrored where its joint axes turn the other way" for row in sign]
    given = dict(stance.ik_seed_by_leg)
    for i, leg in enumerate(model.leg_names):
        if leg in given:
            seeds[i], how[i] = given[leg], "from stance.ik_seed_by_leg_deg"
    return seeds, how


def make_constraints(tips_nominal_in_local: np.ndarray, cfg: ConstraintConfig,
                     mode: str | None = None) -> Constraints:
    """Constraints centred on the nominal tips (in L) with the configured sizes."""
    return Constraints(
        centres_in_local=tips_nominal_in_local,
        outer_half=np.asarray(cfg.outer_size) / 2,
        inner_half=np.asarray(cfg.inner_size) / 2,
        roll_limit=cfg.roll_limit,
        pitch_limit=cfg.pitch_limit,
        mode=mode or cfg.mode,
    )


def _check_leg_limits(model: HexapodModel, leg: int, q: np.ndarray) -> None:
    """JointLimitError for the first joint of ``leg`` outside its limits in q (nq,)."""
    one = model.leg_slice(leg)
    lo, hi = model.lower[one], model.upper[one]
    bad = np.flatnonzero((q[one] < lo) | (q[one] > hi))
    if bad.size:
        j = one.start + int(bad[0])
        raise JointLimitError(model.joint_names[j], float(q[j]), float(model.lower[j]),
                              float(model.upper[j]))


def build_robot(config: HexstabConfig, *, mode: str | None = None) -> Robot:
    """Build the model from the config's URDF and centre the cuboids on the nominal stance.

    Raises:
        ConfigError: the URDF and the config disagree (legs, joints, reachable stance).
    """
    rc = config.robot
    try:
        text = Path(rc.urdf_path).read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError("robot.urdf", rc.urdf_path, f"a readable file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:  # a binary file, or another encoding
        raise ConfigError("robot.urdf", rc.urdf_path, "a URDF, which is UTF-8 text (byte "
                          f"{exc.start} is not: a binary file?)") from exc
    if not text.strip():
        raise ConfigError("robot.urdf", rc.urdf_path, "a URDF (the file is empty)")
    try:
        model = HexapodModel(text, rc.base_link, list(rc.legs), list(rc.foot_frames))
    except ModelError as exc:
        raise ConfigError("robot", rc.urdf_path, f"a URDF matching the config: {exc}") from exc
    if model.joints_per_leg != rc.joints_per_leg:
        raise ConfigError("robot.joints_per_leg", rc.joints_per_leg,
                          f"the URDF's {model.joints_per_leg} moving joints per leg")
    tips = nominal_tips_in_body(model, config.stance)
    seeds, how = ik_seeds(model, config.stance)
    try:
        q_nominal = model.solve_ik(tips, seeds.reshape(-1), check_limits=False)
        for leg in range(model.n_legs):
            _check_leg_limits(model, leg, q_nominal)
    except KinematicsError as exc:  # name the leg and the seed it started from
        name = exc.leg if isinstance(exc, OutOfReachError) else \
            model.leg_names[model.joint_names.index(exc.joint) // model.joints_per_leg]  # type: ignore[attr-defined]
        leg = model.leg_names.index(name)
        raise ConfigError(
            "stance", {"body_height_m": config.stance.body_height,
                       "foot_reach_m": config.stance.foot_reach},
            f"a reachable nominal stance for leg {name!r} from its IK seed "
            f"{np.degrees(seeds[leg]).round(2).tolist()} deg ({how[leg]}; set "
            f"stance.ik_seed_by_leg_deg.{name} to choose another branch): {exc}") from exc
    q_nominal.setflags(write=False)
    # Cuboids are centred on the nominal tips in L, with the nominal orientation predicted.
    probe = ConstraintMap(model, make_constraints(tips, config.constraints, mode),
                          config.constraints.contact_tol, config.constraints.min_margin)
    tips_local = probe.predict(q_nominal).tips_in_local[0]
    cmap = ConstraintMap(model, make_constraints(tips_local, config.constraints, mode),
                         config.constraints.contact_tol, config.constraints.min_margin)
    tips.setflags(write=False)
    return Robot(model, cmap, q_nominal, tips)
