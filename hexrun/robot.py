"""Assemble a robot from a config: the model, the nominal stance and the constraint map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexrun.config import ConstraintConfig, HexstabConfig, StanceConfig
from hexrun.constraints import ConstraintMap, Constraints
from hexrun.errors import ConfigError, KinematicsError, ModelError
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


def build_robot(config: HexstabConfig, *, mode: str | None = None) -> Robot:
    """Build the model from the config's URDF and centre the cuboids on the nominal stance.

    Raises:
        ConfigError: the URDF and the config disagree (legs, joints, reachable stance).
    """
    rc = config.robot
    try:
        text = Path(rc.urdf_path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError("robot.urdf", rc.urdf_path, f"a readable file ({exc.strerror})") from exc
    try:
        model = HexapodModel(text, rc.base_link, list(rc.legs), list(rc.foot_frames))
    except ModelError as exc:
        raise ConfigError("robot", rc.urdf_path, f"a URDF matching the config: {exc}") from exc
    if model.joints_per_leg != rc.joints_per_leg:
        raise ConfigError("robot.joints_per_leg", rc.joints_per_leg,
                          f"the URDF's {model.joints_per_leg} moving joints per leg")
    tips = nominal_tips_in_body(model, config.stance)
    seed = np.tile(np.asarray(config.stance.ik_seed), model.n_legs)
    try:
        q_nominal = model.solve_ik(tips, seed)
    except KinematicsError as exc:
        raise ConfigError("stance", {"body_height_m": config.stance.body_height,
                                     "foot_reach_m": config.stance.foot_reach},
                          f"a reachable nominal stance ({exc})") from exc
    q_nominal.setflags(write=False)
    # Cuboids are centred on the nominal tips in L, with the nominal orientation predicted.
    probe = ConstraintMap(model, make_constraints(tips, config.constraints, mode),
                          config.constraints.contact_tol, config.constraints.min_margin)
    tips_local = probe.predict(q_nominal).tips_in_local[0]
    cmap = ConstraintMap(model, make_constraints(tips_local, config.constraints, mode),
                         config.constraints.contact_tol, config.constraints.min_margin)
    tips.setflags(write=False)
    return Robot(model, cmap, q_nominal, tips)
