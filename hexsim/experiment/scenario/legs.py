"""Where a robot's legs are, from the hip positions of its model: the paper's leg positions
(front/middle/rear x left/right) when the legs map one-to-one onto them, and the legs of the
quick experiment (a front leg of the first tripod and a rear leg of the second)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hexrun.config import GaitConfig
from hexrun.model.robot import Robot

POSITIONS = ("front left", "front right", "middle left", "middle right", "rear left",
             "rear right")
"""The six leg positions of the paper's hexapod (its Tables 1-5 are keyed by them)."""

_SIDE_TOL_M = 1e-6  # a hip closer than this to B's x-z plane is on neither side


def hips_in_body(robot: Robot) -> np.ndarray:
    """(L, 3) position of each leg's first joint in B at q = 0 [m], in leg order."""
    model = robot.model
    return model.leg_frames(np.zeros(model.nq)).p[0, :, 0]


def positions_of(hips: np.ndarray, legs: Sequence[str]) -> dict[str, str]:
    """Leg name -> one of :data:`POSITIONS`, or {} when the legs do not map one-to-one.

    They map when there are six legs, three with their hip left of B's x-z plane (y > 0) and
    three right of it, each side's hips at three distinct x (front: largest x).

    Args:
        hips: (L, 3) hip positions in B [m] (x forward, y left).
        legs: (L,) leg names, the same order.
    """
    hips = np.asarray(hips, dtype=float)
    if len(legs) != 6 or hips.shape != (6, 3):
        return {}
    out: dict[str, str] = {}
    for side, on_side in (("left", hips[:, 1] > _SIDE_TOL_M), ("right", hips[:, 1] < -_SIDE_TOL_M)):
        idx = np.nonzero(on_side)[0]
        if idx.size != 3:
            return {}
        order = idx[np.argsort(-hips[idx, 0], kind="stable")]
        if np.any(np.diff(hips[order, 0]) > -_SIDE_TOL_M):
            return {}
        for rank, i in zip(("front", "middle", "rear"), order, strict=True):
            out[legs[i]] = f"{rank} {side}"
    return {leg: out[leg] for leg in legs}  # in leg order


def leg_positions(robot: Robot) -> dict[str, str]:
    """The paper's position of each of the robot's legs ({} if they do not map; see
    :func:`positions_of`)."""
    return positions_of(hips_in_body(robot), robot.model.leg_names)


def leg_title(leg: str, positions: dict[str, str]) -> str:
    """How tables and figures name a leg: its position ("Front left") or else its name."""
    return positions[leg].capitalize() if leg in positions else leg


def quick_legs(robot: Robot, gait: GaitConfig) -> tuple[str, str]:
    """The two slipping legs of the quick experiment: the most forward hip of the first
    tripod and the most rearward hip of the second (ties: the first in the tripod)."""
    names = robot.model.leg_names
    x = hips_in_body(robot)[:, 0]
    first, second = ([names.index(leg) for leg in group] for group in gait.tripods[:2])
    front = max(first, key=lambda i: (x[i], -first.index(i)))
    rear = min(second, key=lambda i: (x[i], second.index(i)))
    return names[front], names[rear]
