"""One run of a protocol: a leg, a condition, a seed, and where the event lies. A :class:`Trial` is
what differs between runs of one scenario: the leg that meets the event (None: a plain-floor
walk), the condition, the seed of the sensor noise and the stabiliser, a small offset of the
event from the measured foothold, the landing, the friction and (randomised protocol) the
sensor noise; :mod:`~hexsim.experiment.scenario.draws` draws them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hexrun.errors import ConfigError
from hexsim.control.controller import CONDITIONS


@dataclass(frozen=True)
class Trial:
    """One run of the protocol.

    Attributes:
        leg: the leg that meets the event, or None for a plain-floor walk.
        condition: one of :data:`~hexsim.control.controller.CONDITIONS`.
        trial: trial number (0, 1, ...): picks the seed and the offset.
        seed: seed of the sensor noise and of the stabiliser (list sampling, OMPL).
        offset: (dx, dy) of the event from its measured foothold [m, world].
        touchdown: which landing of the leg (None: the scenario's).
        friction: plate or patch friction (None: the scenario's) [-].
        noise: scale of the sensor noise (1: the configured noise) [-].
        redraws: how many draws before this one were refused by the placement rule.
        course_from_s: the course scenario: where on the course the run starts walking [s]
            (the robot standing there; None: not a course run or its start).
        record_frames: also record the full simulator state for rendering.
    """

    leg: str | None
    condition: str
    trial: int = 0
    seed: int = 0
    offset: tuple[float, float] = (0.0, 0.0)
    touchdown: int | None = None
    friction: float | None = None
    noise: float = 1.0
    redraws: int = 0
    course_from_s: float | None = None
    record_frames: bool = field(default=False, compare=False)

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS:
            raise ConfigError("experiment.condition", self.condition,
                              f"one of {', '.join(CONDITIONS)}")
        off = tuple(float(v) for v in self.offset)
        if len(off) != 2 or not all(math.isfinite(v) for v in off):
            raise ConfigError("experiment.offset", self.offset, "two finite numbers [m]")
        object.__setattr__(self, "offset", off)
        if self.touchdown is not None and not (isinstance(self.touchdown, int)
                                               and self.touchdown >= 0):
            raise ConfigError("experiment.touchdown", self.touchdown, "an integer >= 0")
        if self.friction is not None and not (math.isfinite(self.friction)
                                              and 0 < self.friction <= 2):
            raise ConfigError("experiment.friction", self.friction, "a value in (0, 2]")
        if not (math.isfinite(self.noise) and 0 <= self.noise <= 100):
            raise ConfigError("experiment.noise", self.noise, "a value in [0, 100]")
        if self.course_from_s is not None and not (math.isfinite(self.course_from_s)
                                                   and self.course_from_s >= 0):
            raise ConfigError("experiment.course_from_s", self.course_from_s,
                              "a course time >= 0 [s]")

    @property
    def label(self) -> str:
        """A short name such as ``lf/both/1`` or ``plain/tips/0``."""
        return f"{self.leg or 'plain'}/{self.condition}/{self.trial}"
