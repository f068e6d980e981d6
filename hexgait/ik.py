"""Joint angles for foot-tip targets, the gait engines' one IK: the model's batched Newton
solve (:meth:`hexrun.model.kinematics.HexapodModel.solve_ik`) with a failure re-raised as a
:class:`~hexrun.errors.CycleError` that names the first inadmissible target."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hexrun.errors import CycleError, KinematicsError
from hexrun.model.kinematics import HexapodModel


def solve_tips(model: HexapodModel, tips: np.ndarray, guess: np.ndarray,
               where: Callable[[int], str]) -> np.ndarray:
    """(n, nq) joint angles [rad] that put the tips (n, L, 3) [m, in B] on their targets.

    Args:
        guess: (nq,) or (n, nq) IK guess (it picks the branch).
        where: target index -> words naming it in an error ("phase 0.250000").

    Raises:
        CycleError: a target is out of reach or needs a joint outside its limits (the
            message names the first such target, the cause chained).
    """
    try:
        return model.solve_ik(tips, guess)
    except KinematicsError as batch_exc:
        # slow path, only to say which target fails
        guesses = np.broadcast_to(guess.reshape(-1, model.nq), (len(tips), model.nq))
        for k in range(len(tips)):
            try:
                model.solve_ik(tips[k], guesses[k])
            except KinematicsError as exc:
                raise CycleError(f"gait target at {where(k)} is not admissible: "
                                 f"{exc}") from exc
        raise CycleError(f"gait targets are not admissible: {batch_exc}") from batch_exc
