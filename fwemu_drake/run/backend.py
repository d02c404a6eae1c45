"""The interface every simulation backend implements, and the progress lines they share.

This module owns :class:`Backend`: a backend turns a
:class:`~fwemu_drake.scenario.resolve.ResolvedScenario` into a
:class:`~fwemu_drake.run.results.RunResult` (or raises
:class:`~fwemu_drake.run.results.SimulationStopped` holding one), checking the
scenario's limits at every integrator step. Python mode
(:mod:`fwemu_drake.run.python_mode`) and fast mode
(:mod:`fwemu_drake.run.fast.mode`) implement it; a batched or distributed
backend plugs in the same way (:mod:`fwemu_drake.run.simulate` holds the registry).
"""

import contextlib
import signal
import sys
import threading
import time
from collections.abc import Iterator
from typing import Protocol

from pydrake.systems.framework import Diagram, EventStatus

from ..scenario.resolve import ResolvedScenario
from .feasibility import EnvelopeMonitor, Requirements
from .results import RunResult, StopKind


class Backend(Protocol):
    """A simulation backend."""

    name: str
    """The ``simulation_mode`` that selects it."""

    def simulate(self, resolved: ResolvedScenario, *, progress: bool = False) -> RunResult:
        """Runs the scenario from its resolved start to ``duration_s``.

        Args:
            resolved: the resolved scenario.
            progress: print a progress line to stderr every 10 % of the run.

        Raises:
            SimulationStopped: a limit was crossed at an integrator step; its
                ``result`` holds what was logged up to the stop.
        """
        ...


class ProgressReporter:
    """Prints ``<name>: t = … / … s (… %), wall … s`` to stderr every 10 % of a run."""

    def __init__(self, name: str, duration_s: float, enabled: bool):
        self.name, self.duration_s, self.enabled = name, duration_s, enabled
        self._next = 0.1
        self._start = time.perf_counter()

    def __call__(self, t: float) -> None:
        """Reports the simulated time ``t`` (s) if it passed the next 10 % mark."""
        if not self.enabled or t < self._next * self.duration_s:
            return
        wall = time.perf_counter() - self._start
        print(f"  {self.name}: t = {t:6.2f} / {self.duration_s:g} s ({100 * t / self.duration_s:3.0f} %), "
              f"wall {wall:6.1f} s", file=sys.stderr, flush=True)
        while self._next * self.duration_s <= t:
            self._next += 0.1


def step_status(diagram: Diagram, stop: dict, t: float, failed: str | None,
                progress: ProgressReporter, kind: StopKind = StopKind.LIMIT) -> EventStatus:
    """What a backend's per-step monitor returns: a failure recording ``stop["reason"]`` (with the time),
    ``stop["time"]`` and ``stop["kind"]`` when a check gave a reason (:func:`~fwemu_drake.run.results.crossed_limit`,
    :func:`envelope_stop`, :data:`INTERRUPT_REASON`), else success after reporting progress."""
    if failed:
        stop["reason"], stop["time"], stop["kind"] = f"{failed} at t = {t:.4f} s", t, kind
        return EventStatus.Failed(diagram, stop["reason"])
    if progress.enabled:
        progress(t)
    return _SUCCEEDED


def envelope_stop(monitor: EnvelopeMonitor, requirements: Requirements,
                  stopping: list[str]) -> tuple[str, float] | None:
    """Records the steps' first crossings of the vehicle's limits in ``monitor``; returns the earliest new
    crossing of a limit named in ``stopping`` (``limits.stop_at_vehicle_limits``) as ``(reason, time)``, or
    None."""
    crossed = monitor.observe(requirements, stopping)
    if crossed is None:
        return None
    limit, crossing = crossed
    return (f"outside the vehicle's envelope: {limit.describe(crossing['value'])} ({limit.source})",
            crossing["time_s"])


INTERRUPT_REASON = "interrupted (SIGINT)"
"""The stop reason of a run the user interrupted."""
_interrupt = threading.Event()


def interrupt_requested() -> bool:
    """Whether SIGINT arrived inside :func:`interruptible` (every backend's monitor asks at each step)."""
    return _interrupt.is_set()


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Within it, SIGINT (Ctrl-C) asks the running simulation to stop at its next step, as a stop of kind
    :attr:`~fwemu_drake.run.results.StopKind.INTERRUPTED` that keeps what was logged, instead of raising
    KeyboardInterrupt. Outside the main thread it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _interrupt.clear()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: _interrupt.set())
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
        _interrupt.clear()


_SUCCEEDED = EventStatus.Succeeded()
