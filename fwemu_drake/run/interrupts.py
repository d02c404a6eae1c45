"""Interrupting a run: SIGINT (Ctrl-C) as a request that every backend's monitor answers at its next step.

This module owns :func:`interruptible` and :func:`interrupt_requested`. It imports nothing heavy, so that
``fwemu run`` installs its handler before it loads Drake's systems.
"""

import contextlib
import signal
import threading
from collections.abc import Iterator

INTERRUPT_REASON = "interrupted (SIGINT)"
"""The stop reason of a run the user interrupted."""
_interrupt = threading.Event()


def interrupt_requested() -> bool:
    """Whether SIGINT arrived inside :func:`interruptible` (every backend's monitor asks at each step)."""
    return _interrupt.is_set()


_depth = 0


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Within it, SIGINT (Ctrl-C) asks the running simulation to stop at its next step, as a stop of kind
    :attr:`~fwemu_drake.run.log.StopKind.INTERRUPTED` that keeps what was logged, instead of raising
    KeyboardInterrupt; a SIGINT before the simulation starts stops it at its first step. Nested uses share
    the outermost one's handler and flag. Outside the main thread it changes nothing."""
    global _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _depth == 0:
        _interrupt.clear()
        previous = signal.signal(signal.SIGINT, lambda signum, frame: _interrupt.set())
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0:
            signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
            _interrupt.clear()

