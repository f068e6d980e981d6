"""The paper's detector: the measured state against M_constr (section 2.2), its cuboids
widened by what the robot's own motion explains (:mod:`hexrun.detect.motion`)."""

from __future__ import annotations

import numpy as np

from hexrun.detect.detector import Sample, Verdict
from hexrun.detect.motion import MotionEstimate
from hexrun.model.constraints import ConstraintMap, Violation


class ConstraintsDetector:
    """A slip when the latest joints, with the IMU's tilt about the ground, are outside
    M_constr in the map's mode (the fast single-call test,
    :meth:`~hexrun.model.constraints.ConstraintMap.contains_measured`). With a motion
    estimate, each leg's cuboid is widened along x and y by the allowance the estimated body
    twist explains (a turn or sideways walking puts the feet where the recorded cycle never
    did). Its legs are those outside their (widened) outer cuboids whatever the mode
    constrains, the farthest first.

    Args:
        cmap: the runtime's constraint map.
        motion: the motion estimate, or None (the paper's fixed cuboids).
    """

    name = "constraints"

    def __init__(self, cmap: ConstraintMap, motion: MotionEstimate | None = None) -> None:
        self.cmap = cmap
        self.motion = motion
        self._version = -1  # the motion's update the cached scales are of
        self._inverse_half: np.ndarray | None = None

    def _widening(self) -> np.ndarray | None:
        m = self.motion
        if m is None or not m.known:
            return None
        if m.version != self._version:  # once per fitted joint sample, not per call
            self._inverse_half = self.cmap.inverse_half_widened(m.widening())
            self._version = m.version
        return m.widening()

    def check(self, sample: Sample) -> Verdict:
        """Outside M_constr (widened by the motion)?"""
        widening = self._widening()
        if self.cmap.contains_measured(
                sample.q, sample.roll, sample.pitch, tips_in_body=sample.tips_in_body,
                inverse_half=self._inverse_half if widening is not None else None):
            return Verdict(False)
        if widening is None:
            tips = self.violation(sample).tips[0]  # the slipped legs, whatever the mode
        else:
            excess = self.cmap.tip_excess(sample.tips_in_body, sample.roll, sample.pitch,
                                          widening)
            tips = np.sqrt((np.maximum(excess, 0.0) ** 2).sum(axis=1))
        return Verdict(True, tuple(int(i) for i in np.argsort(-tips) if tips[i] > 0))

    def violation(self, sample: Sample) -> Violation:
        """How far the sample is outside each of M_constr's constraints (all of them; the
        paper's cuboids, not widened)."""
        state = self.cmap.measured(sample.q, sample.roll, sample.pitch)
        return self.cmap.constraints.violation(state, inner=False)
