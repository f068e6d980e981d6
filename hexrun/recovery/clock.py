"""The clock recovery is timed by: wall time on the robot, a modelled board's in a simulator.

Every duration :mod:`hexrun.recovery` measures -- the hard planning cap ``plan_budget_s``,
the learnt cost of a validity call that lets the cap refuse a check before it starts, the
times an attempt reports -- is read from one clock: a callable returning seconds, monotonic
(default :func:`time.perf_counter`). A clock may also have ``charge(states)``: it is then
told, after every validity call and before the call's end is read, how many states the call
checked. That is how a simulator advances a modelled clock by the modelled cost of the
work, so that the cap fires where it would on the modelled board
(``hexsim.control.compute``; docs/runtime.md, "The planning clock").
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol, runtime_checkable

from hexrun.errors import ConfigError

Clock = Callable[[], float]
"""A clock: seconds, monotonic (differences are what count)."""


@runtime_checkable
class ChargedClock(Protocol):
    """A clock that is told the work done (a modelled board's)."""

    def __call__(self) -> float: ...

    def charge(self, states: int) -> None:
        """The validity rule has just checked ``states`` states."""


def clock_or_default(clock: object) -> Clock:
    """``clock`` checked (None: :func:`time.perf_counter`).

    Raises:
        ConfigError: ``clock`` is not callable.
    """
    if clock is None:
        return time.perf_counter
    if not callable(clock):
        raise ConfigError("clock", clock, "a callable returning seconds")
    return clock  # type: ignore[return-value]


def charger(clock: Clock) -> Callable[[int], None] | None:
    """The clock's ``charge`` (None for a wall clock)."""
    return clock.charge if isinstance(clock, ChargedClock) else None
