"""The state of the recovery under way: its slipped legs, its plan, its terminal decision."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexrun.decision import Decision


@dataclass
class RecoveryState:
    """The recovery under way (its counters: :mod:`hexrun.recovery.effort`)."""

    slip_legs: tuple[int, ...] = ()  # legs of the detection being recovered
    recent_slip: tuple[int, ...] = ()  # ... of the last recovery, until the tracker re-arms
    plan: Decision | None = None  # the ``recover`` decision being executed
    gave_up: Decision | None = None  # the terminal decision
    t_done: float = math.nan  # when the last path was reported done [s]
