"""The detector protocol: one method that judges a sample, and the one rule that combines.

A detector (:class:`Detector`) judges the latest sample of a walking robot and says whether it
sees a slip and which legs slipped (:class:`Verdict`). The stabiliser runs the detectors the
config switches on, in order, and :func:`combine` turns their verdicts into one
:class:`Detection` (docs/runtime.md, "Detectors").
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class Sample(NamedTuple):
    """What a detector judges: the latest joints with the latest IMU sample.

    Attributes:
        t: the time of the call [s].
        q: (nq,) the latest joint sample [rad].
        tips_in_body: (L, 3) its foot tips in B [m].
        roll, pitch: B's roll and pitch about the ground L [rad].
    """

    t: float
    q: np.ndarray
    tips_in_body: np.ndarray
    roll: float
    pitch: float


class Verdict(NamedTuple):
    """One detector's judgement of one sample.

    Attributes:
        slipping: the detector sees a slip.
        legs: the legs it judges to have slipped, the likeliest first.
        pinpoints: its legs name the feet that slipped (rather than the feet beyond a bound):
            they take precedence in a detection.
    """

    slipping: bool
    legs: tuple[int, ...] = ()
    pinpoints: bool = False


class Detector(Protocol):
    """A slip detector: a name (the ``detected`` event's ``by``) and one check."""

    name: str

    def check(self, sample: Sample) -> Verdict:
        """Judge ``sample`` (a walking robot's, once per stabiliser call)."""
        ...


class Detection(NamedTuple):
    """The combined verdicts of one sample.

    Attributes:
        by: the names of the detectors that saw a slip, in the detectors' order.
        legs: the slipped legs, the likeliest first: those of the first slipping verdict that
            pinpoints its legs, else those of the first slipping verdict.
        verdicts: every detector's verdict, by name.
    """

    by: tuple[str, ...]
    legs: tuple[int, ...]
    verdicts: dict[str, Verdict]


def combine(verdicts: dict[str, Verdict]) -> Detection | None:
    """The one rule: a slip when any detector sees one (None: no detector does)."""
    slipping = [(name, v) for name, v in verdicts.items() if v.slipping]
    if not slipping:
        return None
    first = next((v for _, v in slipping if v.pinpoints), slipping[0][1])
    return Detection(tuple(name for name, _ in slipping), first.legs, verdicts)
