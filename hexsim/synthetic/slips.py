"""Synthetic slips: one stance foot tip displaced along the ground, the joints re-solved.

A gait-cycle configuration ``q_pre`` with one stance leg's tip moved by ``shift`` (2,) [m]
along the ground in L, IK re-solved for that leg; the body orientation the model predicts for
the result is taken as the measurement. A slip is *detected* when the result is outside
M_constr (the run-time detector fires). Used by the benchmarks, :mod:`.sensor_streams` and
the recovery tests (the one copy of this generator).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from hexrun.errors import KinematicsError
from hexrun.geometry import rotation_local_body


class Slip(NamedTuple):
    """A detected slip.

    Attributes:
        q_pre: (nq,) the gait-cycle configuration before the slip [rad].
        q: (nq,) after the slip: c_current [rad].
        roll, pitch: the orientation the model predicts for ``q`` ("measured") [rad].
        leg: the slipping leg. shift: (2,) its tip's displacement along the ground in L [m].
    """

    q_pre: np.ndarray
    q: np.ndarray
    roll: float
    pitch: float
    leg: int
    shift: np.ndarray


def displace_tip(cache: Any, q_pre: np.ndarray, leg: int, shift: np.ndarray) -> np.ndarray:
    """``q_pre`` with leg ``leg``'s tip moved by ``shift`` (2,) [m] along the ground in L.

    Raises:
        KinematicsError: the displaced tip is out of reach or past a joint limit.
    """
    st = cache.cmap.predict(q_pre[None])
    target = st.tips_in_local[0].copy()
    target[leg, :2] += shift
    R = rotation_local_body(st.roll, st.pitch)[0]
    return cache.model.solve_ik(target @ R, q_pre)  # tips_in_body = R^T tips_in_local


def detected_slip(cache: Any, q_pre: np.ndarray, rng: np.random.Generator, *, lo: float,
                  hi: float, tries: int = 1) -> Slip | None:
    """A slip of a random stance leg of ``q_pre`` by lo..hi [m] in a random direction, outside
    M_constr; None when ``tries`` draws give none (unreachable or not detected)."""
    cmap = cache.cmap
    stance = np.flatnonzero(cmap.predict(q_pre[None]).support.contact[0])
    for _ in range(tries):
        leg = int(rng.choice(stance))
        angle, dist = rng.uniform(0.0, 2 * np.pi), rng.uniform(lo, hi)
        shift = dist * np.array([np.cos(angle), np.sin(angle)])
        try:
            q = displace_tip(cache, q_pre, leg, shift)
        except KinematicsError:
            continue
        if cmap.in_constr(q[None])[0]:
            continue  # not detected: no recovery
        st = cmap.predict(q[None])
        return Slip(q_pre, q, float(st.roll[0]), float(st.pitch[0]), leg, shift)
    return None


def synthetic_slips(cache: Any, n: int, *, seed: int = 0, lo: float = 0.020,
                    hi: float = 0.080, max_draws: int = 100) -> list[Slip]:
    """``n`` detected slips from random cycle samples (at most ``max_draws`` * n draws)."""
    rng = np.random.default_rng(seed)
    out: list[Slip] = []
    for _ in range(max_draws * n):
        if len(out) == n:
            break
        q_pre = cache.cycle_q[rng.integers(len(cache.cycle_q))]
        s = detected_slip(cache, q_pre, rng, lo=lo, hi=hi)
        if s is not None:
            out.append(s)
    return out
