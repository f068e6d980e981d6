"""How much one recovery has tried, and when it must stop: the bounds of the terminal decision.

A recovery counts its planning attempts, those in a row without a path, its executed paths,
and the executed paths in a row that left the body tilted beyond Theta by more than the legs
explain (the orientation offset of :mod:`hexrun.recovery.problem`: measured about the ground
minus the prediction of the nearest resting facet). It gives up on the first bound reached
(docs/runtime.md, "Terminal decision").
"""

from __future__ import annotations

import math

import numpy as np

from hexrun.config import RuntimeConfig
from hexrun.model.constraints import ConstraintMap
from hexrun.recovery.problem import build_recovery_problem


class RecoveryEffort:
    """The counters and bounds of the recovery from one detection.

    Args:
        config: the bounds (``recovery_max_plans``, ``recovery_max_paths``,
            ``recovery_max_time``, ``recovery_tilt_paths``).
        cmap: the runtime's constraint map (Theta, the support prediction).
        check_step: the edge-check step of recovery problems [rad].
    """

    def __init__(self, config: RuntimeConfig, cmap: ConstraintMap, check_step: float) -> None:
        self.config, self.cmap, self.check_step = config, cmap, check_step
        self.start(math.nan)

    def start(self, t_detect: float) -> None:
        """A new recovery, from a detection at ``t_detect`` [s]."""
        self.t_detect = t_detect
        self.attempts = 0  # planning attempts
        self.paths = 0  # executed paths
        self.failed = 0  # planning attempts without a path since the last path
        self.tilt_paths = 0  # executed paths in a row that left an unexplained tilt
        self.offset = (0.0, 0.0)  # the latest unexplained tilt [rad]

    def attempt(self, orientation_offset: np.ndarray) -> None:
        """A planning attempt begins, with its problem's orientation offset (2,) [rad]."""
        self.attempts += 1
        self.failed += 1
        self.offset = (float(orientation_offset[0]), float(orientation_offset[1]))

    def planned(self) -> None:
        """The attempt gave a path."""
        self.failed = 0

    def executed(self) -> None:
        """A path was executed."""
        self.paths += 1
        self.failed = 0

    def still_critical(self, q: np.ndarray, roll: float, pitch: float) -> tuple[float, float]:
        """After a path, the state (q, measured roll and pitch about the ground [rad]) is
        still outside M_constr: the tilt the legs do not explain [rad] is measured again."""
        p = build_recovery_problem(self.cmap, q, roll, pitch, q, check_step=self.check_step)
        self.offset = (float(p.orientation_offset[0]), float(p.orientation_offset[1]))
        c = self.cmap.constraints
        tilted = abs(self.offset[0]) > c.roll_limit or abs(self.offset[1]) > c.pitch_limit
        self.tilt_paths = self.tilt_paths + 1 if tilted else 0
        return self.offset

    def exhausted(self, t: float) -> str:
        """Why the recovery must stop at ``t`` [s] ("" while it may go on)."""
        cfg = self.config
        if self.tilt_paths >= cfg.recovery_tilt_paths:
            return (f"{self.tilt_paths} executed paths left the body tilted beyond Theta by "
                    "more than the legs explain")
        if self.failed >= cfg.recovery_max_plans:
            return f"{self.failed} planning attempts in a row found no path"
        if self.paths >= cfg.recovery_max_paths:
            return f"{self.paths} executed paths did not bring the state back into M_constr"
        if t - self.t_detect >= cfg.recovery_max_time:
            return f"no recovery within {cfg.recovery_max_time:g} s of the detection"
        return ""

    def reason(self, t: float, why: str) -> str:
        """The terminal decision's reason at ``t`` [s]."""
        tilt = np.degrees(self.offset)
        return (f"terminal: {why} ({self.attempts} planning attempts, {self.paths} paths, "
                f"{t - self.t_detect:.2f} s since the detection); the IMU's tilt about the "
                f"ground is roll {tilt[0]:+.1f} deg, pitch {tilt[1]:+.1f} deg beyond what the "
                "legs explain")
