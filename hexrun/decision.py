"""What the stabiliser tells the control loop after each sensor update: a :class:`Decision`.

The kinds (docs/runtime.md, "Decisions"): ``continue`` walking; ``recover`` by executing a
path; ``hold`` the pose (no plan yet, or sensors awaited); ``resume`` the gait at a phase;
``fault`` (bad or stale sensors, an internal error, or, with ``terminal``, a recovery the
stabiliser has given up on). A decision that followed a planning attempt carries what the
attempt did (:class:`AttemptReport`); the stabiliser's states are :class:`Mode`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class Mode(enum.Enum):
    """The stabiliser's state (docs/runtime.md, "States")."""

    WALKING = "walking"
    """The gait walks: every sample is checked by the detectors; Algorithm 1 runs."""
    RECOVERING = "recovering"
    """A slip was detected: one planning attempt per call until a path is found."""
    EXECUTING = "executing"
    """A path was handed out: its ``recover`` decision repeats until the path is done."""
    SETTLING = "settling"
    """The path is done: fresh samples are awaited, then the state is checked again."""
    GAVE_UP = "gave_up"
    """A bound of the recovery was reached: the terminal ``fault`` repeats until reset."""


class Kind(enum.StrEnum):
    """What the control loop should do."""

    CONTINUE = "continue"
    RECOVER = "recover"
    HOLD = "hold"
    RESUME = "resume"
    FAULT = "fault"


class AttemptReport(NamedTuple):
    """The work one planning attempt did (also in its ``attempt`` event).

    Attributes:
        status: the planner's status (:data:`hexrun.recovery.STATUSES`), or "error".
        states_checked: states the validity rule checked (0 if the planner did not run).
        iterations: RRT-Connect iterations (0 if the planner did not run).
        plan_time_s: the planner's time [s] (wall time: the whole attempt's on "error").
        capped: the time cap fired.
        planning_calls: planning attempts since the detection, this one included.
    """

    status: str
    states_checked: int
    iterations: int
    plan_time_s: float
    capped: bool
    planning_calls: int


@dataclass(frozen=True, eq=False)
class Decision:
    """One answer to the control loop.

    Attributes:
        kind: see :class:`Kind`. t: the time of the call [s].
        path: (m, nq) joint path to execute [rad] (``recover``), starting at c_current: the
            configurations to be *measured* along the way.
        times: (m,) time of each path state from the start of execution [s].
        command: (m, nq) what to command the servos to measure ``path`` (the path less the
            servos' predicted sag, with ``servo_stiffness_nm_rad`` set; else None: command
            ``path``).
        plan_id: increases with every new plan.
        phase: gait phase in [0, 1) to resume from (``resume``).
        reason: why (``hold``, ``fault``) or what (``recover``).
        t_detect: when the slip being recovered from was detected [s] (``resume`` and a
            terminal ``fault``; NaN otherwise). ``t - t_detect`` is the paper's t_rec (eq. 5).
        planning_calls: planning attempts since that detection (``resume``, terminal).
        executed_paths: recovery paths executed since that detection (``resume``, terminal):
            the paper's stabilisation attempts (Table 5).
        terminal: a ``fault`` the stabiliser stays in until :meth:`Stabiliser.reset`: a
            recovery it has given up on (``reason`` says why).
        attempt: the planning attempt this call made (``recover`` and ``hold``), else None
            (also on the repeats of a ``recover`` decision while its path is executed).
        detected: this call detected a slip (its ``t`` is the paper's t_s, the ``t_detect``
            of the recovery that follows).
    """

    kind: Kind
    t: float
    path: np.ndarray | None = None
    times: np.ndarray | None = None
    plan_id: int = 0
    phase: float | None = None
    reason: str = ""
    t_detect: float = math.nan
    planning_calls: int = 0
    executed_paths: int = 0
    terminal: bool = False
    command: np.ndarray | None = None
    attempt: AttemptReport | None = None
    detected: bool = False
