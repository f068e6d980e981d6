"""Where the reliability checks take their random choices from (``bench/reliability.py``).

A :class:`Draw` gives integers and bytes. :class:`RngDraw` takes them from numpy's
generator seeded by ``(seed, case)``, so any case can be replayed on its own; the tests give
them from Hypothesis instead, which then shrinks a failing case.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeVar

import numpy as np

T = TypeVar("T")


class Draw(Protocol):
    """A source of choices."""

    def integer(self, lo: int, hi: int) -> int:
        """An integer in [lo, hi]."""
        ...

    def raw(self, n: int) -> bytes:
        """n bytes."""
        ...


class RngDraw:
    """Choices from numpy's generator seeded by ``(seed, case)``."""

    def __init__(self, seed: int, case: int) -> None:
        self._rng = np.random.default_rng([seed, case])

    def integer(self, lo: int, hi: int) -> int:
        if hi - lo >= 2**62:  # beyond numpy's int64 arithmetic
            return lo + int.from_bytes(self._rng.bytes(16), "little") % (hi - lo + 1)
        return int(self._rng.integers(lo, hi, endpoint=True))

    def raw(self, n: int) -> bytes:
        return self._rng.bytes(n)


def pick(draw: Draw, options: Sequence[T]) -> T:
    """One of ``options``."""
    return options[draw.integer(0, len(options) - 1)]


def uniform(draw: Draw, lo: float, hi: float, steps: int = 10**6) -> float:
    """A number in [lo, hi] on a grid of ``steps`` (so that Hypothesis can shrink it)."""
    return lo + (hi - lo) * draw.integer(0, steps) / steps
