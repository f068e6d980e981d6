"""The paper's detector: the measured state against M_constr (section 2.2)."""

from __future__ import annotations

import numpy as np

from hexrun.detect.detector import Sample, Verdict
from hexrun.model.constraints import ConstraintMap, Violation


class ConstraintsDetector:
    """A slip when the latest joints, with the IMU's tilt about the ground, are outside
    M_constr in the map's mode (the fast single-call test,
    :meth:`~hexrun.model.constraints.ConstraintMap.contains_measured`). Its legs are those
    outside their outer cuboids whatever the mode constrains, the farthest first.

    Args:
        cmap: the runtime's constraint map.
    """

    name = "constraints"

    def __init__(self, cmap: ConstraintMap) -> None:
        self.cmap = cmap

    def check(self, sample: Sample) -> Verdict:
        """Outside M_constr?"""
        if self.cmap.contains_measured(sample.q, sample.roll, sample.pitch,
                                       tips_in_body=sample.tips_in_body):
            return Verdict(False)
        tips = self.violation(sample).tips[0]  # the slipped legs, whatever the mode constrains
        return Verdict(True, tuple(int(i) for i in np.argsort(-tips) if tips[i] > 0))

    def violation(self, sample: Sample) -> Violation:
        """How far the sample is outside each of M_constr's constraints (all of them)."""
        state = self.cmap.measured(sample.q, sample.roll, sample.pitch)
        return self.cmap.constraints.violation(state, inner=False)
