"""Stopping a build: SIGTERM raises ``KeyboardInterrupt`` like Ctrl-C inside
:func:`interrupt_on_signals`, so the workers stop and no temporary file is left, and a stop
lost inside a finaliser is raised again at the next :meth:`Interrupt.check`."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any


class Interrupt:
    """Ctrl-C and SIGTERM during a build: ``KeyboardInterrupt`` at once, and again at the
    next :meth:`check` should that one have been lost -- Python runs signal handlers
    between any two bytecodes, also inside a finaliser or a weakref callback, where an
    exception is only printed ("Exception ignored in ...") and the build would go on."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: object) -> None:
        self.signum = signum
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if a stop signal has arrived."""
        if self.signum is not None:
            raise KeyboardInterrupt(f"signal {signal.Signals(self.signum).name}")


@contextlib.contextmanager
def interrupt_on_signals() -> Iterator[Interrupt]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` like Ctrl-C, so that a build
    stopped by ``kill`` or a supervisor also stops its workers and removes its temporary
    file (Python's default SIGTERM ends the process at once, leaving both behind), and
    both are remembered (:class:`Interrupt`).

    Only in the main thread, and only for signals with Python's default handling: handlers
    the application installed itself are left alone, and inside an outer block (the CLI's,
    which also covers the moment after the write) its :class:`Interrupt` is the one used.
    """
    outer = signal.getsignal(signal.SIGINT)
    if isinstance(outer, Interrupt):
        yield outer
        return
    interrupt = Interrupt()
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}
    mine = ([] if threading.current_thread() is not threading.main_thread() else
            [s for s, default in defaults.items() if signal.getsignal(s) is default])
    for signum in mine:
        signal.signal(signum, interrupt)
    previous_hook = sys.unraisablehook

    def quiet(args: Any) -> None:  # our KeyboardInterrupt inside a finaliser: no traceback
        if isinstance(args.exc_value, KeyboardInterrupt) and interrupt.signum is not None:
            return  # remembered: Interrupt.check raises it again
        previous_hook(args)

    if mine:
        sys.unraisablehook = quiet
    try:
        yield interrupt
    finally:
        for signum in mine:
            signal.signal(signum, defaults[signum])
        if mine:
            sys.unraisablehook = previous_hook
