"""A kinematic alternating-tripod gait: foot targets in B, joint angles by IK, sampled cycles.

Pure numpy (no MuJoCo): the offline cache build and the simulator share this one engine.

The gait walks straight along +x of B with duty factor 1/2. The cycle phase
``phase = (t / period) mod 1`` is split into two halves; with ``h`` the progress through the
current half (``h = 2 phase`` or ``2 phase - 1``, in [0, 1)):

- tripod 0 is in stance for ``phase`` in [0, 0.5) and swings in [0.5, 1); tripod 1 the opposite;
- a stance tip slides backwards on the ground plane at constant speed:
  ``x = x_nom + s (1/2 - h)``, ``z = z_nom`` (s the step length);
- a swing tip moves forward with a minimum-jerk profile and lifts with a polynomial bump,
  ``x = x_nom + s (m(h) - 1/2)``, ``z = z_nom + H b(h)`` with
  ``m(h) = 10 h^3 - 15 h^4 + 6 h^5`` and ``b(h) = 64 h^3 (1 - h)^3`` (H the lift height).
  Both have zero velocity and acceleration at lift-off and touch-down; ``b`` peaks at
  ``b(1/2) = 1``, so the swing apex is exactly ``H`` above the ground.

At ``phase`` 0 and 0.5 all tips are on the ground (instantaneous double support). A tip's
lateral position y never changes. The horizontal tip velocity jumps between ``-2 s / period``
(stance) and 0 (swing ends) at touch-down and lift-off: the gait is kinematic, not dynamic.
"""

from __future__ import annotations

import numpy as np

from hexgait.ik import solve_tips
from hexgait.profiles import bump, min_jerk
from hexrun.config import GaitConfig
from hexrun.cycle.cycle import MIN_SAMPLES, Cycle
from hexrun.errors import ConfigError, CycleError
from hexrun.model.robot import Robot


class TripodGait:
    """Alternating-tripod gait of one robot (see the module docstring for the trajectories).

    Args:
        robot: the robot; its nominal tips are the centres of the foot trajectories and
            ``q_nominal`` is the IK guess (it picks the IK branch).
        gait: tripods, period [s], step length [m], lift height [m] and default sample count.

    Raises:
        ConfigError: the tripods do not split the robot's legs, or a gait number is invalid.
    """

    def __init__(self, robot: Robot, gait: GaitConfig) -> None:
        legs = robot.model.leg_names
        flat = [leg for group in gait.tripods for leg in group]
        if (len(gait.tripods) != 2 or not all(gait.tripods)
                or sorted(flat) != sorted(legs)):
            raise ConfigError("gait.tripods", [list(g) for g in gait.tripods],
                              f"two non-empty groups using every leg of the robot once "
                              f"({', '.join(legs)})")
        for key, value, positive in (("gait.period_s", gait.period, True),
                                     ("gait.step_length", gait.step_length, False),
                                     ("gait.lift_height", gait.lift_height, False)):
            if not np.isfinite(value) or value < 0 or (positive and value == 0):
                raise ConfigError(key, value, "a finite number " + ("> 0" if positive else ">= 0"))
        self.robot = robot
        self.config = gait
        self.period = float(gait.period)
        self.step_length = float(gait.step_length)
        self.lift_height = float(gait.lift_height)
        self._tripod_of_leg = np.array([0 if leg in gait.tripods[0] else 1
                                        for leg in legs])  # (L,)
        self._tips_nominal = np.array(robot.tips_nominal_in_body, dtype=float)  # (L, 3)

    # ------------------------------------------------------------------ timing
    @property
    def phase_rate(self) -> float:
        """d phase / d t = 1 / period [1/s]."""
        return 1.0 / self.period

    @property
    def body_speed(self) -> float:
        """Speed of B over the ground along +x while the stance feet hold [m/s]: 2 step / period."""
        return 2.0 * self.step_length / self.period

    def phase_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Phase in [0, 1) at time ``t`` [s] since a cycle started: ``(t / period) mod 1``.

        Negative times wrap too. A scalar gives a float, an array an array of its shape.

        Raises:
            CycleError: ``t`` is NaN or infinite.
        """
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise CycleError(f"phase_at needs finite times [s], got {t!r}")
        phase = np.mod(t_arr / self.period, 1.0)
        phase = np.where(phase >= 1.0, 0.0, phase)  # mod of a tiny negative number rounds to 1
        return float(phase) if phase.ndim == 0 else phase

    def tripod_of(self, leg: str) -> int:
        """0 or 1: the tripod ``leg`` belongs to (tripod 0 swings in the second half-cycle).

        Raises:
            ConfigError: ``leg`` is not a leg of the robot.
        """
        return int(self._tripod_of_leg[self._leg_index(leg)])

    def landing_time(self, leg: str, n: int) -> float:
        """Time of ``leg``'s n-th landing (n = 0: its first) after a walk that starts at
        phase 0 [s]: tripod 0 lands at phase 1 (t = period), tripod 1 at phase 0.5.

        Raises:
            ConfigError: ``leg`` is not a leg of the robot, or ``n`` < 0.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise ConfigError("gait.landing", n, "an integer >= 0")
        return self.period * (n + (1.0 if self.tripod_of(leg) == 0 else 0.5))

    def _leg_index(self, leg: str) -> int:
        legs = self.robot.model.leg_names
        if leg not in legs:
            raise ConfigError("robot.legs", leg, f"one of {', '.join(legs)}")
        return legs.index(leg)

    # ------------------------------------------------------------------ trajectories
    def tips_in_body(self, phase: float | np.ndarray) -> np.ndarray:
        """Foot-tip targets in B [m]: phase (n,) in [0, 1) -> (n, L, 3); a scalar gives (L, 3).

        Raises:
            CycleError: a phase is not finite or outside [0, 1).
        """
        if np.ndim(phase) > 1:
            raise CycleError(f"phase must be a scalar or a 1-D array, got shape {np.shape(phase)}")
        ph = np.asarray(phase, dtype=float)
        single = ph.ndim == 0
        h, stance = self._split(ph.reshape(-1))
        s, H = self.step_length, self.lift_height
        dx = np.where(stance, s * (0.5 - h), s * (min_jerk(h) - 0.5))  # (n, L)
        dz = np.where(stance, 0.0, H * bump(h))  # (n, L)
        tips = np.broadcast_to(self._tips_nominal, (h.shape[0], *self._tips_nominal.shape)).copy()
        tips[:, :, 0] += dx
        tips[:, :, 2] += dz
        return tips[0] if single else tips

    def in_stance(self, phase: float | np.ndarray) -> np.ndarray:
        """(n, L) True where a leg's tip is on the ground (all of them at phase 0 and 0.5)."""
        h, stance = self._split(np.reshape(np.asarray(phase, dtype=float), -1))
        return stance | (h == 0.0)

    def _split(self, ph: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Progress h (n, 1) through the current half-cycle and the (n, L) stance mask."""
        if not np.all(np.isfinite(ph) & (ph >= 0.0) & (ph < 1.0)):
            raise CycleError("every phase must be a finite number in [0, 1) "
                             "(use phase_at(t) to map a time onto the cycle)")
        first_half = ph < 0.5  # (n,)
        # both branches are exact in floating point
        h = np.where(first_half, 2.0 * ph, 2.0 * ph - 1.0)[:, None]  # (n, 1)
        stance = first_half[:, None] == (self._tripod_of_leg == 0)[None, :]  # (n, L)
        return h, stance

    def q(self, phase: float | np.ndarray, q_guess: np.ndarray | None = None) -> np.ndarray:
        """Joint configurations [rad] that put the tips on their targets: (n,) -> (n, nq).

        All phases are solved in one batch from ``q_guess`` ((nq,) or (n, nq); default
        ``robot.q_nominal``): the targets stay within a step of the nominal stance, so Newton
        converges to the nominal's IK branch (tests check this against a solve warm-started
        from the previous phase). A scalar phase gives (nq,).

        Raises:
            CycleError: a phase is invalid, or a target is out of reach or needs a joint
                outside its limits (the message names the first such phase).
        """
        tips = self.tips_in_body(phase)
        single = tips.ndim == 2
        tips = tips.reshape(-1, *self._tips_nominal.shape)  # (n, L, 3)
        model = self.robot.model
        guess = self.robot.q_nominal if q_guess is None else np.asarray(q_guess, dtype=float)
        if guess.shape not in ((model.nq,), (tips.shape[0], model.nq)):
            raise CycleError(f"q_guess must have shape ({model.nq},) or ({tips.shape[0]}, "
                             f"{model.nq}), got {guess.shape}")
        ph = np.reshape(np.asarray(phase, dtype=float), -1)
        q = solve_tips(model, tips, guess, lambda k: f"phase {ph[k]:.6f}")
        return q[0] if single else q

    def cycle(self, samples: int | None = None) -> Cycle:
        """The cycle sampled at phases k / n, k = 0..n-1 (n defaults to the config's samples).

        Raises:
            CycleError: fewer than MIN_SAMPLES samples, or an inadmissible target.
        """
        n = self.config.samples if samples is None else samples
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < MIN_SAMPLES:
            raise CycleError(f"a cycle needs an integer number of at least {MIN_SAMPLES} "
                             f"samples, got {n!r}")
        phase = np.arange(n) / n  # (n,)
        return Cycle(phase=phase, time=phase * self.period, q=self.q(phase),
                     joint_names=tuple(self.robot.model.joint_names), period=self.period)
