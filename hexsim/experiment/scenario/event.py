"""The scenario library: which event the robot meets, and the experiment's timing. A
:class:`Scenario` is one kind of event, the same for every condition: ``plate`` (the paper's:
one foot lands on a low-friction plate), ``ice`` (a low-friction patch under two feet of the
same tripod), ``hole`` (a missing foothold: the ground lower under one landing foot), ``push``
(a lateral impulse on the body while a tripod supports it) and ``slope`` (the plate on an
incline walked across). Sizes left unset are derived from the robot's own footholds, stride,
stance and mass (:mod:`hexsim.experiment.scenario.placement`), so a scenario fits any hexapod.
:class:`Timing` is the experiment's clock (standing, the metrics window, how long to wait for a
recovery). Both are read from the robot's TOML (``[scenario.NAME]``, ``[experiment]``;
:mod:`hexsim.experiment.settings`) and documented in docs/experiments.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hexrun.config import check_fields
from hexrun.errors import ConfigError
from hexsim.control.controller import ComputeModel

KINDS = ("plate", "ice", "hole", "push", "slope")
FRICTION_KINDS = ("plate", "ice", "slope")
"""The kinds whose event is a low-friction surface (its ``friction`` matters)."""
"""The kinds of event (docs/experiments.md, "The scenario library")."""
ONSETS = {"plate": "the slipping foot first touches its plate",
          "ice": "either foot first touches its patch",
          "hole": "the foot over the hole reaches the level it would have landed on",
          "push": "the push starts",
          "slope": "the slipping foot first touches its plate"}
"""What starts each kind's metrics window."""


def _optional_pair(value: object, key: str) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        v = tuple(float(x) for x in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        v = ()
    if len(v) != 2 or not all(math.isfinite(x) and 0 < x <= 2 for x in v):
        raise ConfigError(key, value, "two edges in (0, 2] [m]")
    return v  # type: ignore[return-value]


@dataclass(frozen=True)
class Scenario:
    """One event of the library; None fields are derived from the robot.

    Attributes:
        name: the scenario's name (``[scenario.NAME]``). kind: one of :data:`KINDS`.
        friction: sliding friction of the plate or patches (plate, ice, slope) [-].
        size: (x along the walk, y across) edges of a plate, patch or hole [m].
        outward: how far a plate's or patch's centre lies outward of the foothold, away
            from the robot [m] (a foot on a slippery plate slides outward).
        thickness: plate or patch thickness [m].
        depth: how much lower the ground is in a hole [m].
        impulse: the push's impulse [N s]. push_s: how long it lasts [s].
        slope: the incline walked across [rad] (kind slope; its left side uphill).
        touchdown: which landing of the leg the event is placed at (0: its first landing).
    """

    name: str = "plate"
    kind: str = "plate"
    friction: float = 0.05
    size: tuple[float, float] | None = None
    outward: float | None = None
    thickness: float = 0.002
    depth: float | None = None
    impulse: float | None = None
    push_s: float = 0.1
    slope: float = math.radians(5.0)
    touchdown: int = 1

    def __post_init__(self) -> None:
        key = f"scenario.{self.name}"
        if self.kind not in KINDS:
            raise ConfigError(f"{key}.kind", self.kind, f"one of {', '.join(KINDS)}")
        object.__setattr__(self, "size", _optional_pair(self.size, f"{key}.size_mm"))
        check_fields(key, self, (
            ("friction", 0 < self.friction <= 2, "a value in (0, 2]"),
            ("thickness", 0 < self.thickness <= 0.02, "a value in (0, 0.02] [m]"),
            ("push_s", 0 < self.push_s <= 2, "a value in (0, 2] [s]"),
            ("slope", abs(self.slope) <= math.radians(30), "an angle within +-30 deg")))
        for name, lo, hi in (("outward", -1.0, 1.0), ("depth", 1e-3, 0.5),
                             ("impulse", 0.0, 1e3)):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and lo <= v <= hi):
                raise ConfigError(f"{key}.{name}", v, f"a value in [{lo:g}, {hi:g}] (SI)")
        if not (isinstance(self.touchdown, int) and self.touchdown >= 0):
            raise ConfigError(f"{key}.touchdown", self.touchdown, "an integer >= 0")

    @property
    def onset(self) -> str:
        """What starts this scenario's metrics window, in words."""
        return ONSETS[self.kind]

    @property
    def terrain_slope(self) -> float:
        """The ground's incline in this scenario [rad] (0 but for kind slope)."""
        return self.slope if self.kind == "slope" else 0.0


DEFAULT_SCENARIOS = tuple(Scenario(name=k, kind=k) for k in KINDS)
"""The library with every size derived from the robot (what ``[scenario.NAME]`` overrides)."""


@dataclass(frozen=True)
class Timing:
    """The experiment's clock (the same for every scenario and condition).

    Attributes:
        stand_s: standing time before walking, with the controller already running on the
            sensor streams [s].
        window_s: length of the metrics window, which starts at the scenario's onset [s].
        tail_s: simulated time after the metrics window [s].
        max_recovery_s: longest wait for a recovery to finish after the window [s].
        topple_deg: |roll| or |pitch| beyond this counts as a topple [deg].
        compute: how long the robot's computer takes for each stabiliser call
            (:class:`~hexsim.control.controller.ComputeModel`: a deterministic cost of the
            work done, times a robot computer's factor); a decision takes effect that much
            later.
        plain_walk_s: duration of the plain-floor walks that count false detections [s].
        paper_tables: this is the paper's robot: show the paper's numbers beside ours.
    """

    stand_s: float = 0.5
    window_s: float = 2.0
    tail_s: float = 1.0
    max_recovery_s: float = 6.0
    topple_deg: float = 30.0
    compute: ComputeModel = field(default_factory=ComputeModel)
    plain_walk_s: float = 60.0
    paper_tables: bool = False

    def __post_init__(self) -> None:
        check_fields("experiment", self, (
            ("stand_s", self.stand_s >= 0.1, "a value >= 0.1 [s]"),
            ("window_s", self.window_s > 0, "a value > 0 [s]"),
            ("tail_s", self.tail_s >= 0, "a value >= 0 [s]"),
            ("max_recovery_s", self.max_recovery_s >= 0, "a value >= 0 [s]"),
            ("topple_deg", 0 < self.topple_deg < 90, "a value in (0, 90) [deg]"),
            ("plain_walk_s", self.plain_walk_s > 0, "a value > 0 [s]")))
