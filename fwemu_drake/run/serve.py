"""The flight software against the wall clock: ``fwemu serve``.

This module owns :func:`serve` (the tick loop at ``controller.rate_hz``, paced by the wall clock), the link it
flies through (:class:`VehicleLink`; :class:`SimulatedVehicleLink` is the vehicle simulated in this process,
:class:`~fwemu_drake.run.mavlink_link.MavlinkVehicleLink` a vehicle over MAVLink), the software's failsafe,
and the tick timing's metrics and figure. Each tick reads the newest state the link has, runs the software
(:class:`~fwemu_drake.run.boundary.FlightSoftware`), sends its command, and then integrates the
software's aircraft to the next tick.
"""

import collections
import contextlib
import datetime
import gc
import dataclasses
import math
import os
import time
from pathlib import Path
from typing import Protocol

import numpy as np

from ..layouts import (
    CAMERA_POSITION,
    COMMAND_GIMBAL_RATE,
    COMMAND_TORQUE,
    MULTICOPTER_STATE_SIZE,
)
from ..models.multicopter import camera_pose
from ..models.sampled import latency_periods, read_times, thrust_only_command
from ..scenario.resolve import ResolvedScenario
from ..viz.tick_timing import TICK_TIMING_FILE, plot_tick_timing
from .boundary import FlightSoftware, Vehicle
from .flight_software import VEHICLE_SIGNALS
from .folders import RunFolder
from .interrupts import INTERRUPT_REASON, interrupt_requested
from .log import RunLog, RunResult, SimulationStopped, StopKind
from .mavlink_link import CommandScale, command_through_the_wire, state_through_the_wire
from .metrics import finish_run, run_cost
from .outputs import run_into_folder, write_outputs
from .provenance import RunSource

class VehicleUnavailable(RuntimeError):
    """No state came from the vehicle before the session's first tick."""


STAMP_TOLERANCE_S = 1e-9
"""How far (s) a state's time may pass the one a tick asks for and still be taken as it."""


class VehicleLink(Protocol):
    """What the flight software flies through: the newest states in, its commands out."""

    def state_at_or_before(self, t_k: float, wanted_s: float) -> tuple[float, np.ndarray] | None:
        """At tick ``t_k`` (s), the newest state ``(time (s), x_M (15))`` of at most ``wanted_s`` (s), or None."""

    def send(self, t_k: float, command: np.ndarray) -> None:
        """Sends tick ``t_k`` 's held command ``[T (N), τ (3, N·m), gimbal rates (2, rad/s)]``."""

    def idle(self, t_k: float) -> None:
        """Work the link does after tick ``t_k`` 's send (the simulated vehicle's plant), off the tick's path."""

    def vehicle_state(self, t_k: float) -> np.ndarray | None:
        """The vehicle's state at ``t_k`` (s) as far as the link knows it (for the log; None if unknown yet)."""

    def wait_for_vehicle(self, timeout_s: float) -> bool:
        """Waits for the vehicle's first state (True), at most ``timeout_s`` (s; False: none came)."""

    def begin(self, epoch_s: float) -> None:
        """The first tick is at ``time.perf_counter() == epoch_s`` (s)."""

    def close(self) -> dict:
        """Ends the link; returns its counters for the metrics."""


class SimulatedVehicleLink:
    """The vehicle simulated in this process (:class:`~fwemu_drake.run.boundary.Vehicle`): after each tick's
    send, the plant under that command to the next tick, its state sampled where the software's latency asks.

    With ``controller.latency_s = n h + r`` (``0 ≤ r < h``), the states are taken at ``t_j − r``, so that the
    state ``latency_s`` before each tick is one of them, as in the simulated run's sampler and delay.
    """

    def __init__(self, resolved: ResolvedScenario, wire: bool = False):
        """With ``wire``, every state and command passes through its MAVLink form and back, in the wire's single
        precision (:func:`~fwemu_drake.run.mavlink_link.state_through_the_wire`): the link's rounding without its
        timing."""
        gains = resolved.scenario.controller
        self.vehicle = Vehicle(resolved)
        self.wire = CommandScale.of_vehicle(resolved.multicopter) if wire else None
        self.period_s = 1.0 / gains.rate_hz
        whole, self.offset_s = latency_periods(gains.latency_s, self.period_s)
        kept = whole + 4  # the states of the latency, and a few more
        self._states: collections.deque = collections.deque(maxlen=kept)
        self._truth: dict[float, np.ndarray] = {}
        self.step_times_s: list[float] = []

    def state_at_or_before(self, t_k: float, wanted_s: float) -> tuple[float, np.ndarray] | None:
        self._step_to(t_k)
        return _newest_at_or_before(self._states, wanted_s)

    def idle(self, t_k: float) -> None:
        """After tick ``t_k`` 's send: the plant, under the command just sent, to what the next tick reads."""
        self._step_to(t_k + self.period_s)

    def _step_to(self, t_s: float) -> None:
        """Integrates the plant to the tick ``t_s``, taking its state at ``t_s − r`` and at ``t_s`` on the way.

        The times are the simulated run's (:func:`~fwemu_drake.models.sampled.read_times`)."""
        if self.vehicle.time_s >= t_s - 1e-12 and self._truth:
            return
        started = time.perf_counter()
        t_s, read_s = read_times(round(t_s / self.period_s), self.period_s, self.offset_s)
        if self.offset_s and read_s > self.vehicle.time_s:
            self.vehicle.advance_to(read_s)
            self._states.append((read_s, self._read()))
        self.vehicle.advance_to(t_s)
        self._truth[round(t_s, 9)] = self.vehicle.state()
        if len(self._truth) > 4:
            del self._truth[min(self._truth)]
        if not self.offset_s:
            self._states.append((t_s, self._read()))
        self.step_times_s.append(time.perf_counter() - started)

    def wait_for_vehicle(self, timeout_s: float) -> bool:
        return True

    def begin(self, epoch_s: float) -> None:
        pass

    def _read(self) -> np.ndarray:
        state = self.vehicle.reported_state()
        return state if self.wire is None else state_through_the_wire(state)

    def send(self, t_k: float, command: np.ndarray) -> None:
        if self.wire is not None:
            command = command_through_the_wire(command, self.wire)
        self.vehicle.apply(command)

    def vehicle_state(self, t_k: float) -> np.ndarray | None:
        return self._truth.get(round(t_k, 9))

    def close(self) -> dict:
        return {"vehicle_step_s": distribution(self.step_times_s)}


def _newest_at_or_before(states, wanted_s: float) -> tuple[float, np.ndarray] | None:
    """The newest ``(time, state)`` of ``states`` (oldest first) at or before ``wanted_s``."""
    for stamp, state in reversed(states):
        if stamp <= wanted_s + STAMP_TOLERANCE_S:
            return stamp, state
    return None


@dataclasses.dataclass(frozen=True)
class ServeOptions:
    """How :func:`serve` runs.

    Attributes:
        duration_s: the session's length (s); the scenario's ``duration_s`` by default.
        pace: wait for the wall clock at each tick (False runs the ticks back to back: a lockstep simulation).
        max_state_age_s: the oldest state (s) a tick takes; an older newest state is a stale one, not used.
        state_timeout_s: how long (s) without a usable state before the failsafe.
        failsafe_hold_s: how long (s) the software commands the failsafe before it ends the session.
        vehicle_wait_s: how long (s) to wait for the vehicle's first state before the first tick.
        realtime_priority: run the session under the OS's real-time scheduling (``SCHED_FIFO`` at
            :data:`REALTIME_PRIORITY`; :func:`realtime_priority_refusal` says whether the OS allows it), as flight
            software on a companion computer does, so that other processes do not delay its ticks.
    """

    duration_s: float | None = None
    pace: bool = True
    max_state_age_s: float = 0.05
    state_timeout_s: float = 0.2
    failsafe_hold_s: float = 1.0
    vehicle_wait_s: float = 30.0
    realtime_priority: bool = False


MISSED_TIMES_KEPT = 1000
"""How many missed deadlines' tick times (s) a session's metrics list, the first ones."""

REALTIME_PRIORITY = 50
"""The ``SCHED_FIFO`` priority (1–99) of a session with ``realtime_priority``."""


def realtime_priority_refusal() -> str | None:
    """Why this process cannot take ``SCHED_FIFO`` scheduling (it needs root or ``CAP_SYS_NICE`` on Linux), or
    None; it tries, and puts the process's scheduling back."""
    if not hasattr(os, "sched_setscheduler"):
        return "this OS has no real-time scheduling (os.sched_setscheduler)"
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
    except PermissionError:
        return "the OS refused SCHED_FIFO scheduling (it needs root or CAP_SYS_NICE)"
    os.sched_setscheduler(0, policy, param)
    return None


@contextlib.contextmanager
def realtime_scheduling(realtime: bool):
    """Within, the process runs under ``SCHED_FIFO`` if ``realtime``; its scheduling is put back after."""
    if not realtime:
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
    try:
        yield
    finally:
        os.sched_setscheduler(0, policy, param)


def distribution(values) -> dict:
    """``{"median", "p99", "max"}`` of ``values`` (None where there are none)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"median": None, "p99": None, "max": None}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)), "max": float(values.max())}


def hover_command(resolved: ResolvedScenario) -> np.ndarray:
    """The software's failsafe command: the weight's thrust, no torque, the gimbal still."""
    return thrust_only_command(resolved.multicopter.mass_kg * resolved.multicopter.gravity_m_s2)


SPIN_S = 5e-4
"""The last stretch (s) of a wait for a tick that :func:`_sleep_until` spins instead of sleeping."""
POLL_S = 2e-4
"""How often (s) a wait for a tick looks for the state it will read, sleeping in between (a poll that spun
would take its core from the vehicle's process)."""


def _sleep_until(deadline: float) -> None:
    """Waits for ``time.perf_counter()`` to reach ``deadline``: sleeps, then spins its last :data:`SPIN_S` (a
    sleep's wake-up is late by up to about that)."""
    while True:
        left = deadline - time.perf_counter()
        if left <= 0.0:
            return
        if left > SPIN_S:
            time.sleep(left - SPIN_S)


def serve(resolved: ResolvedScenario, link: VehicleLink, options: ServeOptions = ServeOptions(),
          on_tick=None) -> RunResult:
    """Runs the flight software of a sampled scenario through ``link``, one tick every ``1/rate_hz`` of wall
    time, and returns the session as a run (its log at the ticks, its metrics with ``realtime``).

    Each tick ``k``: wait for ``t_k`` on the wall clock; take the link's newest state of at most
    ``t_k − latency_s`` (the start's, before ``t = latency_s``); refuse one older than
    ``options.max_state_age_s``; run the software and send its command; log; integrate the software to
    ``t_{k+1}``. A tick whose command goes out after the next tick's time is a missed deadline (the work
    after the send may run into the next period; the next tick's lateness shows it). The log takes the
    ticks at or past each multiple of ``log_period_s`` (and the last), and checks the camera error there.

    Without a usable state for ``options.state_timeout_s`` the software enters its failsafe: it sends
    :func:`hover_command`, logs why, and ends the session ``options.failsafe_hold_s`` later as a stop.

    Raises:
        VehicleUnavailable: no state came from the vehicle within ``options.vehicle_wait_s``.
        SimulationStopped: the session stopped (failsafe, a non-finite or diverged state, an interrupt), holding
            what it logged.
    """
    session = _Session(resolved, link, options)
    if not link.wait_for_vehicle(options.vehicle_wait_s):
        raise VehicleUnavailable(f"no state came from the vehicle within {options.vehicle_wait_s:g} s")
    collecting = gc.isenabled()
    gc.disable()  # no collector pauses inside a tick: it runs between ticks with time to spare
    wall_started = time.perf_counter()
    session.epoch = wall_started + 0.05  # the first tick, once the loop has settled
    link.begin(session.epoch)
    try:
        with realtime_scheduling(options.realtime_priority):
            for k in range(session.ticks):
                began = session.tick(k)
                if on_tick is not None:
                    on_tick(k, k * session.period_s)
                last = session.stop is not None or k == session.ticks - 1
                if not last:
                    session.software.advance()
                    if options.pace:
                        session.prepare(k + 1)
                busy = time.perf_counter() - began
                session.timing["busy_s"].append(busy)
                if last:
                    break
                if collecting and busy < 0.5 * session.period_s:
                    gc.collect(0)
    finally:
        if collecting:
            gc.enable()
    return session.finish(time.perf_counter() - wall_started)


class _Session:
    """One :func:`serve` session's state: the software, what it logged and counted, and why it stopped."""

    def __init__(self, resolved: ResolvedScenario, link: VehicleLink, options: ServeOptions):
        s = resolved.scenario
        self.resolved, self.link, self.options = resolved, link, options
        self.latency_s = s.controller.latency_s
        self.max_age_s = max(options.max_state_age_s, self.latency_s)
        self.software = FlightSoftware(resolved, self.max_age_s)
        self.period_s = self.software.period_s
        duration = s.duration_s if options.duration_s is None else options.duration_s
        self.ticks = int(math.floor(duration / self.period_s + 1e-9)) + 1
        self.rows: dict[str, list] = {name: [] for name in (*self.software.built.logged, *VEHICLE_SIGNALS)}
        self.times: list[float] = []
        self.timing = {"lateness_s": [], "read_s": [], "prepare_s": [], "compute_s": [], "busy_s": []}
        self.prepared_for = None
        self.counters = collections.Counter()
        self.missed_at: list[float] = []
        self.events: list[dict] = []
        self.last_good = (0.0, resolved.start.multicopter)
        self.failsafe_since = None
        self.stop = None
        self.next_log_s = 0.0
        self.epoch = time.perf_counter()

    def tick(self, k: int) -> float:
        """Runs tick ``k`` up to its log and checks; returns when it began (``time.perf_counter()``, s), from which
        :func:`serve` takes the whole tick's time once it has integrated to the next."""
        h, t_k = self.period_s, k * self.period_s
        scheduled = self.epoch + t_k
        if self.options.pace:
            self._wait(k, scheduled)
        if self.prepared_for != k:
            self.prepare(k)  # without the wall clock (and for the first tick) right before the tick
        began = time.perf_counter()
        self.timing["lateness_s"].append(max(0.0, began - scheduled) if self.options.pace else 0.0)
        self._read(t_k)
        computing = time.perf_counter()
        self.timing["read_s"].append(computing - began)
        logging = t_k >= self.next_log_s - STAMP_TOLERANCE_S or k == self.ticks - 1
        command, signals = self.software.tick(self.last_good[1], self.last_good[0], log=logging)
        if self.failsafe_since is not None:
            command = hover_command(self.resolved)
            if signals is not None:  # the log holds what the vehicle is sent
                signals.update(thrust_second_derivative=np.zeros(1), torque=command[COMMAND_TORQUE],
                               gimbal_rate=command[COMMAND_GIMBAL_RATE])
        self.link.send(t_k, command)
        sent = time.perf_counter()
        self.timing["compute_s"].append(sent - computing)
        if self.options.pace and sent > scheduled + h:
            self.counters["missed_deadlines"] += 1
            if len(self.missed_at) < MISSED_TIMES_KEPT:
                self.missed_at.append(t_k)
        self.link.idle(t_k)
        truth = self._log(t_k, signals) if logging else None
        self._check(t_k, truth, signals)
        return began

    def prepare(self, k: int) -> None:
        """Computes tick ``k`` 's law ahead of it (:meth:`~fwemu_drake.run.boundary.FlightSoftware.prepare`) once
        the state it reads is there; the time it takes is the tick's ``prepare_s``."""
        t_k = k * self.period_s
        wanted = t_k - self.latency_s
        started = time.perf_counter()
        read = self._state_for(t_k)
        if read is None or (wanted >= -STAMP_TOLERANCE_S and abs(read[0] - wanted) > STAMP_TOLERANCE_S
                            ) or not np.all(np.isfinite(read[1])):
            return  # not there yet: the tick computes when it comes
        self.software.prepare(read[1], read[0])
        self.prepared_for = k
        self.timing["prepare_s"].append(time.perf_counter() - started)

    def _wait(self, k: int, scheduled: float) -> None:
        """Waits for tick ``k`` 's time, preparing it as soon as its state is there (:meth:`prepare`)."""
        while time.perf_counter() < scheduled:
            if self.prepared_for == k:
                _sleep_until(scheduled)
                return
            self.prepare(k)
            if self.prepared_for != k and scheduled - time.perf_counter() > POLL_S + SPIN_S:
                time.sleep(POLL_S)  # the link has not brought the state yet: look again shortly, sleeping
            elif self.prepared_for != k:
                _sleep_until(scheduled)
                return

    def _state_for(self, t_k: float) -> tuple[float, np.ndarray] | None:
        """The link's newest state of at most ``t_k − latency_s``; before ``t = latency_s``, the start's, of
        ``t = 0`` (the link is asked all the same: the in-process vehicle steps to the tick)."""
        wanted = t_k - self.latency_s
        read = self.link.state_at_or_before(t_k, wanted)
        return (0.0, self.resolved.start.multicopter) if wanted < -STAMP_TOLERANCE_S else read

    def _read(self, t_k: float) -> None:
        """Takes the link's state for tick ``t_k`` into ``last_good`` (the start's before ``t = latency_s``);
        counts a stale one; enters the failsafe after ``state_timeout_s`` without one."""
        read = self._state_for(t_k)
        if read is not None and t_k - read[0] > self.max_age_s + STAMP_TOLERANCE_S:
            self.counters["stale_states"] += 1
            read = None
        if read is not None and not np.all(np.isfinite(read[1])):
            self.stop = (f"the state read at t = {t_k:.4f} s is not finite", t_k, StopKind.NON_FINITE)
            read = None
        if read is not None:
            self.last_good = read
        timeout = self.options.state_timeout_s
        if self.failsafe_since is None and t_k - self.last_good[0] > timeout:
            self.failsafe_since = t_k
            self.events.append({"time_s": t_k, "event": "failsafe", "reason": (
                f"no state newer than t = {self.last_good[0]:.4f} s for {timeout:g} s: hover thrust")})

    def _log(self, t_k: float, signals: dict) -> np.ndarray | None:
        """Logs tick ``t_k``; returns the vehicle's state there, where the link knows it already."""
        while self.next_log_s <= t_k + STAMP_TOLERANCE_S:
            self.next_log_s += self.resolved.scenario.log_period_s
        self.times.append(t_k)
        for name, value in signals.items():
            self.rows[name].append(value)
        truth = self.link.vehicle_state(t_k)
        self.rows["multicopter_state"].append(truth if truth is not None
                                              else np.full(MULTICOPTER_STATE_SIZE, np.nan))
        return truth

    def _check(self, t_k: float, truth: np.ndarray | None, signals: dict | None) -> None:
        """Sets ``stop``: the failsafe held its time, an interrupt, or the camera error past its limit."""
        r, since = self.resolved, self.failsafe_since
        if self.stop is None and since is not None and t_k - since >= self.options.failsafe_hold_s:
            self.stop = (self.events[-1]["reason"] + f" from t = {since:.4f} s", t_k, StopKind.LINK_LOST)
        if self.stop is None and interrupt_requested():
            self.stop = (f"{INTERRUPT_REASON} at t = {t_k:.4f} s", t_k, StopKind.INTERRUPTED)
        if self.stop is None and truth is not None:
            camera = camera_pose(truth, r.plant_camera_lever_arm_m, r.camera_offset_C)[CAMERA_POSITION]
            error = float(np.linalg.norm(camera - self.software.camera_reference_position(t_k, signals)))
            if not error <= r.scenario.limits.max_camera_position_error_m:
                self.stop = (f"the camera position error {error:.3g} m passed "
                             f"limits.max_camera_position_error_m at t = {t_k:.4f} s", t_k, StopKind.DIVERGED)

    def finish(self, wall_s: float) -> RunResult:
        """The session as a run: the vehicle's states the link learned late, the log, the metrics."""
        r, rows, times, link = self.resolved, self.rows, self.times, self.link
        if times:
            time.sleep(min(0.05, 10 * self.period_s))  # the vehicle's states of the last ticks are on their way
        for k, t_k in enumerate(times):
            if np.isnan(rows["multicopter_state"][k]).any():
                late = link.vehicle_state(t_k)
                if late is not None:
                    rows["multicopter_state"][k] = late
        link_counters = link.close()
        states = np.array(rows["multicopter_state"]).T
        rows["camera_pose"] = [camera_pose(x, r.plant_camera_lever_arm_m, r.camera_offset_C) for x in states.T]
        signals = {name: np.array(values).T for name, values in rows.items()}
        if self.software.built.complete_log is not None and times:
            vehicle = {name: signals.pop(name) for name in VEHICLE_SIGNALS}
            signals = {**self.software.built.complete_log(np.array(times), signals), **vehicle}
        realtime = {
            "rate_hz": r.scenario.controller.rate_hz, "paced": self.options.pace,
            "ticks": len(self.timing["busy_s"]), "missed_deadlines": self.counters["missed_deadlines"],
            "missed_deadline_times_s": self.missed_at, "wall_clock_epoch_s": self.epoch,
            "stale_states": self.counters["stale_states"],
            "vehicle_states_missing": int(np.isnan(states).any(axis=0).sum()),
            **{name: distribution(values) for name, values in self.timing.items()},
            "events": self.events, **link_counters,
        }
        cost = run_cost(wall_s, times[-1] if times else 0.0, len(self.timing["busy_s"]), realtime=realtime)
        stop_reason, stop_time, stop_kind = self.stop if self.stop is not None else (None, 0.0, None)
        tick_timing = {name: np.array(values) for name, values in self.timing.items()}
        try:
            result = finish_run(r, RunLog(np.array(times), signals), cost, stop_reason, stop_time, self.software,
                                stop_kind=stop_kind)
        except SimulationStopped as stopped:
            stopped.result.tick_timing = tick_timing
            raise
        result.tick_timing = tick_timing
        return result


def serve_scenario(resolved: ResolvedScenario, link: VehicleLink, out_dir: Path, options: ServeOptions = ServeOptions(),
                   *, figures: bool = True, source: RunSource | None = None,
                   folder: RunFolder | None = None) -> RunResult:
    """Serves a scenario (:func:`serve`) and writes the session's folder as ``fwemu run`` does, with the tick
    timing's figure (``tick_timing.png``); SIGINT ends the session at its next tick, keeping what it logged.

    Raises:
        ParameterError: the folder is refused.
        VehicleUnavailable: no state came from the vehicle.
        SimulationStopped: after writing what was logged up to the stop.
    """
    started = datetime.datetime.now(datetime.timezone.utc)
    return run_into_folder(out_dir, lambda: serve(resolved, link, options),
                           lambda result, held: _write(result, held, figures, source, started), folder)


def _write(result: RunResult, folder: RunFolder, figures: bool, source: RunSource | None,
           started: datetime.datetime) -> None:
    realtime = result.metrics["realtime"]
    extra = {TICK_TIMING_FILE: plot_tick_timing(result.tick_timing, 1.0 / realtime["rate_hz"],
                                                realtime["missed_deadlines"])} if figures else None
    write_outputs(result, folder, figures=figures, source=source, started=started, command="serve",
                  extra_figures=extra)
