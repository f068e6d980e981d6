"""A structured event log: JSON lines on disk (optional) and a bounded list in memory."""

from __future__ import annotations

import contextlib
import json
import math
from collections import Counter, deque
from pathlib import Path
from typing import Any, TextIO


def _plain(value: Any) -> Any:
    """Make numpy scalars/arrays and non-finite floats JSON-safe."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


class EventLog:
    """Events as dicts with at least ``t`` [s] and ``event``.

    Args:
        path: JSON-lines file to append to (None: memory only). Opened line-buffered.
        keep: events kept in memory (the newest).

    Attributes:
        events: the newest ``keep`` events.
        counts: how many events of each kind were ever emitted (not bounded by ``keep``).
        last: the newest event of each kind.
    """

    def __init__(self, path: str | Path | None = None, keep: int = 10_000) -> None:
        self.events: deque[dict[str, Any]] = deque(maxlen=keep)
        self.counts: Counter[str] = Counter()
        self.last: dict[str, dict[str, Any]] = {}
        self._file: TextIO | None = (  # a long-lived log: closed by close()
            Path(path).open("a", encoding="utf-8", buffering=1)  # noqa: SIM115
            if path is not None else None)

    def emit(self, t: float, event: str, **fields: Any) -> dict[str, Any]:
        """Record one event; never raises (a failing disk write is dropped, kept in memory)."""
        record = {"t": _plain(float(t)), "event": event,
                  **{k: _plain(v) for k, v in fields.items()}}
        self.events.append(record)
        self.counts[event] += 1
        self.last[event] = record
        if self._file is not None:
            with contextlib.suppress(OSError, ValueError):
                self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
        return record

    def of(self, event: str) -> list[dict[str, Any]]:
        """The in-memory events of one kind."""
        return [e for e in self.events if e["event"] == event]

    def close(self) -> None:
        """Close the file, if any."""
        if self._file is not None:
            self._file.close()
            self._file = None
