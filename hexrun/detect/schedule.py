"""The gait cycle's contact schedule: which feet touch, support, land and lift off at each sample.

Pure data from the cycle the artefact was built around (its foot tips in B and the contact
tolerance), read by the cycle tracker (:mod:`hexrun.detect.tracker`) and by the resume
(where a slipped leg lifts off).
"""

from __future__ import annotations

import numpy as np

from hexrun.model.kinematics import HexapodModel

LAND = 0.1
"""[-] a landing foot this close to the supporting feet's plane, as a fraction of the
cycle's step height, is down (the land tolerance, at least twice the contact tolerance)."""

SETTLE = 2
"""[samples] a foot counts as supporting from this many cycle samples after its touchdown
to this many before its lift-off (the cycle's contact instants are not the robot's)."""


class ContactSchedule:
    """The contact pattern of a gait cycle ``cycle_q`` (n, nq) [rad].

    Args:
        model: the kinematic model.
        cycle_q: (n, nq) the gait cycle [rad].
        contact_tol: a cycle tip this close to the lowest tip of its sample is on the
            ground [m].

    Attributes:
        cycle_tips: (n, L, 3) the cycle's foot tips in B [m].
        in_contact: (n, L) the foot is on the ground at the sample.
        supporting: (n, L) the foot is judged as supporting: in contact :data:`SETTLE`
            samples either side, without the surplus over the fewest supporting feet.
        until_lift: (n, L) samples from each contact sample to the foot's next lifted one
            (n: in swing, or never lifted).
        landing: (n, L) the second half of each swing (a sagging robot's feet land early).
        fewest: the fewest feet that ever support the robot (at least three, or L).
        land_tol: a landing foot this close to the supporting feet's plane is down [m].
    """

    def __init__(self, model: HexapodModel, cycle_q: np.ndarray, contact_tol: float) -> None:
        self.cycle_tips = model.tips_in_body(cycle_q)  # (n, L, 3) in B
        z = self.cycle_tips[..., 2]  # (n, L)
        self.in_contact = z <= z.min(axis=1, keepdims=True) + contact_tol  # (n, L)
        self.in_contact.setflags(write=False)
        sup = self.in_contact.copy()  # supporting: in contact SETTLE samples either side
        for k in range(1, SETTLE + 1):
            sup &= np.roll(self.in_contact, k, axis=0) & np.roll(self.in_contact, -k, axis=0)
        # unloading: where more feet support than the fewest that ever do (a tripod's double
        # support), the surplus feet that lift off soonest hand their load over and may
        # slide a little while they do; they are not judged
        n = len(sup)
        self.until_lift = self._until_lift(model.n_legs, n)
        self.fewest = max(int(sup.sum(axis=1).min()) if n else 0, min(3, model.n_legs))
        for i in range(n):
            sup[i] = self.without_surplus(i, sup[i])
        self.supporting = sup
        self.supporting.setflags(write=False)  # the cycle's, for every run: nobody writes it
        self.landing = self._landing(model.n_legs, sup)
        lift = float(np.ptp(z, axis=0).max()) if len(z) else 0.0
        self.land_tol = max(LAND * lift, 2 * contact_tol)  # [m]
        self._landed_none = np.zeros(model.n_legs, dtype=bool)
        self._landed_none.setflags(write=False)

    def _until_lift(self, n_legs: int, n: int) -> np.ndarray:
        until = np.full((n, n_legs), n, dtype=np.int64)  # (n, L); n: in swing
        for leg in range(n_legs):
            c = self.in_contact[:, leg]
            if not c.all():  # samples from each contact sample to the next lifted one
                lifted = np.flatnonzero(~c)
                ahead = np.concatenate([lifted, lifted + n])
                on = np.flatnonzero(c)
                until[on, leg] = ahead[np.searchsorted(ahead, on)] - on
        return until

    def _landing(self, n_legs: int, sup: np.ndarray) -> np.ndarray:
        landing = np.zeros_like(sup)
        for leg in range(n_legs):
            c = self.in_contact[:, leg]
            for s0 in np.flatnonzero(np.roll(c, 1) & ~c):  # each lift-off
                length = int(np.argmax(np.roll(c, -s0)))  # samples until it is down again
                rows = (s0 + np.arange(length // 2, length)) % len(c)
                landing[rows, leg] = True
        return landing

    def without_surplus(self, idx: int, down: np.ndarray) -> np.ndarray:
        """``down`` (L,) without its surplus over the fewest supporting feet: the feet that
        lift off soonest after cycle sample ``idx``."""
        surplus = int(down.sum()) - self.fewest
        if surplus <= 0:
            return down
        feet = np.flatnonzero(down)
        out = down.copy()
        out[feet[np.argsort(self.until_lift[idx, feet], kind="stable")[:surplus]]] = False
        return out

    def landed(self, tips: np.ndarray, down: np.ndarray, landing: np.ndarray) -> np.ndarray:
        """(L,) the ``landing`` legs whose tips (L, 3) in B are within ``land_tol`` of the
        plane through the supporting (``down``) tips (all False without three of them)."""
        p = tips[down]
        if len(p) < 3:
            return self._landed_none
        centre = p.sum(axis=0) / len(p)  # as p.mean(axis=0)
        normal = np.linalg.svd(p - centre)[2][2]  # the support plane's normal in B
        if abs(normal[2]) < 0.5:  # a degenerate (edge-on) support: no plane
            return self._landed_none
        normal = normal if normal[2] > 0 else -normal
        height = (tips - centre) @ normal  # (L,) above the plane [m]
        return landing & (height < self.land_tol)

    def down(self, idx: int, tips: np.ndarray) -> np.ndarray:
        """(L,) the feet judged as supporting at cycle sample ``idx`` with the measured tips
        (L, 3) in B [m]: the schedule's, with early landings handing the load over."""
        down = self.supporting[idx]
        if down.any() and self.landing[idx].any():  # early landings hand over the load
            down = self.without_surplus(idx, down | self.landed(tips, down, self.landing[idx]))
        return down

    def lift_off_index(self, legs: tuple[int, ...] | list[int]) -> int | None:
        """The cycle sample at which the first of ``legs`` lifts off (in contact at the
        previous sample, lifted at this one), or None if it never does (a leg that is
        always on the ground, or no leg given)."""
        if not legs:
            return None
        c = self.in_contact[:, legs[0]]
        starts = np.flatnonzero(np.roll(c, 1) & ~c)
        return int(starts[0]) if starts.size else None
