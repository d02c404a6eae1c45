"""The interface every simulation backend implements, and the per-step pieces they share.

This module owns :class:`Backend`, the progress lines (:class:`ProgressReporter`), a
monitor's step status (:func:`step_status`) and the vehicle-limit stop
(:func:`envelope_stop`). A backend turns a
:class:`~fwemu_drake.scenario.resolve.ResolvedScenario` into a
:class:`~fwemu_drake.run.log.RunResult` (or raises
:class:`~fwemu_drake.run.log.SimulationStopped` holding one), checking the
scenario's limits at every integrator step. Python mode
(:mod:`fwemu_drake.run.python_mode`) and fast mode
(:mod:`fwemu_drake.run.fast.mode`) implement it; a batched or distributed
backend plugs in the same way (:mod:`fwemu_drake.run.simulate` holds the registry).
"""

import sys
import time
from typing import Protocol

from pydrake.systems.framework import Diagram, EventStatus

from ..scenario.resolve import ResolvedScenario
from .feasibility import EnvelopeMonitor, Requirements
from .log import RunResult, StopKind


class Backend(Protocol):
    """A simulation backend."""

    name: str
    """The ``simulation_mode`` that selects it."""

    def supports(self, resolved: ResolvedScenario) -> str | None:
        """Why this backend cannot run ``resolved`` (a refusal naming the field to change), or None when it can:
        it has a wiring for every stage the scenario asks for (:func:`~fwemu_drake.run.stages.unsupported_stage`)
        and the run fits in memory. :func:`~fwemu_drake.run.simulate.simulate` asks before it runs."""
        ...

    def shared_key(self, resolved: ResolvedScenario) -> str | None:
        """What runs may share, as a key: runs with equal keys can reuse one another's :meth:`shared_part`
        (fast mode: the aircraft's reference polynomials, keyed by the aircraft's flight); None where this
        backend builds nothing worth sharing. A sweep orders its runs by it and reuses within a worker."""
        ...

    def shared_part(self, result: RunResult) -> object | None:
        """The part of a finished run that a later run with the same :meth:`shared_key` may reuse (passed to
        :meth:`simulate` as ``shared``), or None."""
        ...

    def simulate(self, resolved: ResolvedScenario, *, progress: bool = False, shared: object | None = None) -> RunResult:
        """Runs the scenario from its resolved start to ``duration_s``.

        Args:
            resolved: the resolved scenario.
            progress: print a progress line to stderr every 10 % of the run.
            shared: another run's :meth:`shared_part` of the same :meth:`shared_key`, reused instead of built.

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
                progress: ProgressReporter, kind: StopKind | None = None) -> EventStatus:
    """What a backend's per-step monitor returns: a failure recording ``stop["reason"]`` (with the time),
    ``stop["time"]`` and ``stop["kind"]`` when a check gave a reason (:func:`~fwemu_drake.run.limits.crossed_limits`,
    :func:`envelope_stop`, :data:`~fwemu_drake.run.interrupts.INTERRUPT_REASON`), else success after
    reporting progress."""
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


_SUCCEEDED = EventStatus.Succeeded()
