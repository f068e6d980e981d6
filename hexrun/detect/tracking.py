"""The supporting-feet tracker (:mod:`hexrun.detect.tracker`) as a detector."""

from __future__ import annotations

import numpy as np

from hexrun.detect.detector import Sample, Verdict
from hexrun.detect.tracker import CycleTracker, TrackVerdict


class TrackingDetector:
    """A slip when the tracker, armed, saw a supporting foot move against the others on the
    latest joint sample. The tracker runs on every joint sample (:meth:`observe`: its phase
    also serves Algorithm 1's pools); a check judges the slip of the joint samples since the
    last check once.

    Args:
        tracker: the cycle tracker.
    """

    name = "tracking"

    def __init__(self, tracker: CycleTracker) -> None:
        self.tracker = tracker
        self._legs: tuple[int, ...] = ()  # the latest joint sample's slip, not yet judged

    def observe(self, t: float, q: np.ndarray, tips_in_body: np.ndarray) -> TrackVerdict:
        """Track a joint sample ``q`` (nq,) [rad] at ``t`` [s] (its tips (L, 3) in B [m])."""
        verdict = self.tracker.update(t, q, tips_in_body)
        self._legs = verdict.legs if verdict.slipping else ()
        return verdict

    def forget(self) -> None:
        """Drop the slip not yet judged (the robot left its cycle)."""
        self._legs = ()

    def check(self, sample: Sample) -> Verdict:
        """The latest joint sample's slip, once."""
        legs, self._legs = self._legs, ()
        return Verdict(bool(legs), legs, pinpoints=True)
