"""The detectors' combine rule (hexrun.detect.combine) and the protocol's implementations."""

from __future__ import annotations

import numpy as np

from hexrun.decision import Mode
from hexrun.detect import Sample, TrackingDetector, Verdict, combine
from hexrun.detect.tracker import TrackVerdict


def test_no_slipping_verdict_is_no_detection() -> None:
    assert combine({"constraints": Verdict(False), "tracking": Verdict(False)}) is None
    assert combine({}) is None


def test_by_names_the_slipping_detectors_in_order() -> None:
    both = combine({"constraints": Verdict(True, (2, 0)), "tracking": Verdict(True, (4,), True)})
    assert both is not None and both.by == ("constraints", "tracking")
    alone = combine({"constraints": Verdict(False), "tracking": Verdict(True, (4,), True)})
    assert alone is not None and alone.by == ("tracking",)


def test_pinpointed_legs_take_precedence_else_the_first_slipping_verdict() -> None:
    d = combine({"constraints": Verdict(True, (2, 0)), "tracking": Verdict(True, (4,), True)})
    assert d is not None and d.legs == (4,)
    d = combine({"constraints": Verdict(True, (2, 0)), "tracking": Verdict(False)})
    assert d is not None and d.legs == (2, 0)
    d = combine({"constraints": Verdict(True), "other": Verdict(True, (1,))})
    assert d is not None and d.legs == ()  # the first slipping verdict's (none outside)


class _Tracker:
    """A stand-in tracker: slipping legs (4,) on every sample."""

    def update(self, t: float, q: np.ndarray, tips: np.ndarray) -> TrackVerdict:
        return TrackVerdict(True, (4,), 0, np.zeros(6), np.zeros(6), True)


def test_the_tracking_detector_judges_a_joint_sample_once() -> None:
    det = TrackingDetector(_Tracker())  # type: ignore[arg-type]
    sample = Sample(0.0, np.zeros(18), np.zeros((6, 3)), 0.0, 0.0)
    assert det.check(sample) == Verdict(False, (), True)  # no joint sample yet
    det.observe(0.0, np.zeros(18), np.zeros((6, 3)))
    assert det.check(sample) == Verdict(True, (4,), True)
    assert not det.check(sample).slipping  # judged: the next IMU call sees no slip
    det.observe(0.03, np.zeros(18), np.zeros((6, 3)))
    det.forget()  # the robot left its cycle
    assert not det.check(sample).slipping


def test_the_modes_are_the_documented_five() -> None:
    assert [m.name for m in Mode] == ["WALKING", "RECOVERING", "EXECUTING", "SETTLING",
                                      "GAVE_UP"]
