"""``fwemu vehicle``: the simulated vehicle as a process of its own, speaking MAVLink in real time.

This module owns :func:`fly_vehicle`: the project's continuous multicopter-gimbal plant, its air and its
turbulence (:class:`~fwemu_drake.run.boundary.Vehicle`), paced by the wall clock and speaking the messages
of :mod:`~fwemu_drake.run.mavlink_link`. It stands in for a real vehicle, or a flight stack's SITL build.

The vehicle's clock starts when the software's first command (of ``t = 0``) arrives. It follows the software's,
as the ``TIMESYNC`` sent with each command puts it (their least offset), ``command_margin_s`` behind, so that each
tick's command is there before its time:

- at each tick ``t_j`` it takes the command of ``t_j`` (one that comes later is applied when it comes, and
  counted late);
- it sends its state at the times the software reads (``t_j − r``, with ``controller.latency_s = n h + r``) and at
  the ticks (the truth the software logs);
- without a command for ``command_timeout_s`` it enters its failsafe: it holds hover thrust, levelling the body
  (:func:`failsafe_command`), and logs why.
"""

import collections
import contextlib
import dataclasses
import datetime
import json
import math
import time
import uuid
from pathlib import Path

import numpy as np

from ..layouts import (
    ACTUATOR_CONTROL_THRUST,
    ACTUATOR_CONTROL_TORQUE,
    ACTUATOR_CONTROLS_USED,
    ANGULAR_VELOCITY,
    COMMAND_SIZE,
    COMMAND_TORQUE,
    QUATERNION,
)
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from .boundary import Vehicle
from .folders import RunFolder
from .interrupts import interruptible, interrupt_requested
from .outputs import OUTPUT_FILES, VEHICLE_FILES
from .provenance import RunSource, run_provenance
from .serve import distribution, realtime_scheduling
from ..models.sampled import latency_periods, read_times, thrust_only_command
from .mavlink_link import (
    REJECTIONS,
    CommandScale,
    Heartbeat,
    common,
    connect,
    gimbal_rates_from_fields,
    gimbal_status_quaternion,
    odometry_fields,
    stamp_us,
    waiting_messages,
)

FAILSAFE_ATTITUDE_GAINS = (16.0, 8.0)
"""The failsafe's levelling law ``τ = J (k_R e_R − k_ω ω)``: ``(k_R (1/s²), k_ω (1/s))``, a 4 rad/s, critically
damped tilt response."""
START_STATE_PERIOD_S = 0.02
"""How often (s) the vehicle sends its start state while it waits for the software's first command."""


@dataclasses.dataclass(frozen=True)
class VehicleOptions:
    """How :func:`fly_vehicle` runs.

    Attributes:
        duration_s: the session's length (s) from the first command; the scenario's ``duration_s`` by default.
        command_margin_s: how far (s) the vehicle's clock runs behind the software's (the time each command has
            to arrive); by default :func:`default_command_margin` of ``controller.latency_s`` (the state's
            transport gets the rest).
        command_timeout_s: how long (s) without a command before the failsafe.
        wait_s: how long (s) to wait for the first command before giving up.
        realtime_priority: fly under the OS's real-time scheduling (``SCHED_FIFO``), as ``fwemu serve`` can
            (:func:`~fwemu_drake.run.serve.realtime_priority_refusal`).
    """

    duration_s: float | None = None
    command_margin_s: float | None = None
    command_timeout_s: float = 0.2
    wait_s: float = 60.0
    realtime_priority: bool = False


@dataclasses.dataclass
class VehicleSession:
    """What a vehicle session did: its log at the ticks, its events and counters."""

    t: np.ndarray
    """Tick times (s) of the log."""
    states: np.ndarray
    """The true state ``x_M`` (15, k) at each."""
    commands: np.ndarray
    """The command held from each ``[T, τ (3), gimbal rates (2)]`` (6, k)."""
    metrics: dict
    """Counters (commands taken, late, rejected by name, states sent), events (the failsafe), timing."""


def default_command_margin(latency_s: float) -> float:
    """The vehicle clock's lag behind the software's (s) by default: half of ``latency_s``. The command, sent
    from the caches of a law computed ahead, needs little of it; the state gets the other half, in which the
    software computes the law on it ahead of its tick."""
    return 0.5 * latency_s


def failsafe_command(resolved: ResolvedScenario, state: np.ndarray) -> np.ndarray:
    """The vehicle's failsafe command at ``state``: the weight's thrust over the tilt's cosine (at most twice the
    weight), a torque that levels the body (:data:`FAILSAFE_ATTITUDE_GAINS`) and the gimbal still."""
    params = resolved.multicopter
    R = rotation_matrix_from_quaternion(state[QUATERNION] / np.linalg.norm(state[QUATERNION]))
    b3 = R[:, 2]
    weight = params.mass_kg * params.gravity_m_s2
    k_R, k_w = FAILSAFE_ATTITUDE_GAINS
    tilt_error_body = R.T @ np.cross(b3, np.array([0.0, 0.0, 1.0]))
    torque = np.asarray(params.inertia_diagonal_kg_m2) * (k_R * tilt_error_body - k_w * state[ANGULAR_VELOCITY])
    command = thrust_only_command(weight / max(b3[2], 0.5))
    command[COMMAND_TORQUE] = torque
    return command


def _event_times(period_s: float, offset_s: float, duration_s: float) -> list[tuple[float, bool, bool]]:
    """``(time, is a tick, sends a state)`` in order: the ticks ``t_j`` and, with an offset, ``t_j − r``
    (:func:`~fwemu_drake.models.sampled.read_times`)."""
    ticks = int(math.floor(duration_s / period_s + 1e-9))
    events = []
    for j in range(ticks + 1):
        t, read = read_times(j, period_s, offset_s)
        if offset_s and j > 0:
            events.append((read, False, True))
        events.append((t, True, True))
    return events


def fly_vehicle(resolved: ResolvedScenario, address: str, options: VehicleOptions = VehicleOptions(),
                on_ready=None, on_started=None) -> VehicleSession:
    """Flies the simulated vehicle at ``address`` until the session's end, an interrupt or a non-finite state.

    ``on_ready`` (no arguments) is called once the link is open, before the wait for the first command;
    ``on_started`` once the first command has come.

    Raises:
        TimeoutError: no command came within ``options.wait_s``.
    """
    run = _VehicleRun(resolved, address, options)
    try:
        if on_ready is not None:
            on_ready()
        run.wait_for_first_command()
        if on_started is not None:
            on_started()
        with realtime_scheduling(options.realtime_priority):
            for event_s, is_tick, sends in _event_times(run.period_s, run.offset_s, run.duration_s):
                if not run.event(event_s, is_tick, sends):
                    break
    finally:
        run.connection.close()
    return run.session()


class _VehicleRun:
    """One :func:`fly_vehicle` session's state: the plant, the link, the commands received, what it logged."""

    def __init__(self, resolved: ResolvedScenario, address: str, options: VehicleOptions):
        s = resolved.scenario
        gains = s.controller
        self.resolved, self.options = resolved, options
        self.period_s = 1.0 / gains.rate_hz
        self.offset_s = latency_periods(gains.latency_s, self.period_s)[1]
        self.margin_s = (default_command_margin(gains.latency_s) if options.command_margin_s is None
                         else options.command_margin_s)
        self.duration_s = s.duration_s if options.duration_s is None else options.duration_s
        self.scale = CommandScale.of_vehicle(resolved.multicopter)
        self.vehicle = Vehicle(resolved)
        self.connection = connect(address, common.MAV_COMP_ID_AUTOPILOT1)
        self.heartbeat = Heartbeat(self.connection, common.MAV_TYPE_QUADROTOR)
        self.received: dict[int, np.ndarray] = {}
        self.counters, self.rejected = collections.Counter(), collections.Counter()
        self.gimbal_rates = np.zeros(2)
        self.last_command_wall = None
        self.clock_offset = None  # the wall time (perf_counter, s) of the software's t = 0, as the TIMESYNCs put it
        self.applied_us = -1
        self.failsafe_since = None
        self.events, self.times, self.states, self.commands, self.lateness = [], [], [], [], []
        self.held = thrust_only_command(resolved.start.compensator[0])

    def receive(self) -> None:
        """Takes every message waiting: the clock's ``TIMESYNC``, the gimbal's rates, the commands (checked)."""
        for kind, message in waiting_messages(self.connection):
            if kind == "TIMESYNC" and message.tc1 == 0:  # the software's session time as it sent this
                offset = time.perf_counter() - message.ts1 * 1e-9
                self.clock_offset = offset if self.clock_offset is None else min(self.clock_offset, offset)
            elif kind == "GIMBAL_DEVICE_SET_ATTITUDE":
                self.gimbal_rates = gimbal_rates_from_fields(message.angular_velocity_x, message.angular_velocity_y)
            elif kind == "SET_ACTUATOR_CONTROL_TARGET" and message.group_mlx == 0:
                self._take_command(message)

    def _take_command(self, message) -> None:
        controls = np.asarray(message.controls, dtype=float)[ACTUATOR_CONTROLS_USED]
        if not (np.all(np.isfinite(controls)) and np.all(np.isfinite(self.gimbal_rates))):
            self.rejected["non_finite"] += 1
        elif (np.any(np.abs(controls[ACTUATOR_CONTROL_TORQUE]) > 1.0)
              or not 0.0 <= controls[ACTUATOR_CONTROL_THRUST] <= 1.0):
            self.rejected["out_of_range"] += 1
        elif message.time_usec in self.received or message.time_usec <= self.applied_us or (
                self.received and message.time_usec < max(self.received)):
            self.rejected["stale"] += 1
        else:
            thrust, torque = self.scale.thrust_and_torque(controls)
            self.received[message.time_usec] = np.concatenate([[thrust], torque, self.gimbal_rates])
            self.last_command_wall = time.perf_counter()
            self.counters["commands_received"] += 1

    def send_state(self, stamp_s: float) -> None:
        """Sends the state the vehicle reports at ``stamp_s`` (s; its estimate or measurement with
        ``multicopter.sensing``, else the plant's): the gimbal's status, then ``ODOMETRY``."""
        x = self.vehicle.reported_state()
        stamp = stamp_us(stamp_s)
        self.connection.mav.gimbal_device_attitude_status_send(
            0, 0, int(round(stamp / 1000)), common.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME,
            gimbal_status_quaternion(x), 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0)
        nan = float("nan")
        self.connection.mav.odometry_send(stamp, common.MAV_FRAME_LOCAL_NED, common.MAV_FRAME_BODY_FRD,
                                          *_odometry_arguments(odometry_fields(x)), [nan] * 21, [nan] * 21, 0,
                                          common.MAV_ESTIMATOR_TYPE_NAIVE, 100)
        self.counters["states_sent"] += 1

    def wait_for_first_command(self) -> None:
        """Sends the start state every :data:`START_STATE_PERIOD_S` until the software's first command comes.

        Raises:
            TimeoutError: none came within ``wait_s``, or the process was interrupted.
        """
        given_up = time.perf_counter() + self.options.wait_s
        while 0 not in self.received:
            self.heartbeat.tick(common.MAV_STATE_STANDBY)
            self.send_state(0.0)
            deadline = time.perf_counter() + START_STATE_PERIOD_S
            while time.perf_counter() < deadline and 0 not in self.received:
                self.receive()
                time.sleep(0.001)
            if time.perf_counter() > given_up or interrupt_requested():
                raise TimeoutError(f"no command came within {self.options.wait_s:g} s")

    def epoch(self) -> float:
        """The wall time (``perf_counter``, s) of the vehicle's ``t = 0``: the software's, the margin later."""
        return (self.clock_offset if self.clock_offset is not None else self.last_command_wall) + self.margin_s

    def event(self, event_s: float, is_tick: bool, sends: bool) -> bool:
        """Waits for ``event_s`` on the vehicle's clock, integrates to it, takes the command due, sends the state;
        returns False where the session ends (a non-finite state, an interrupt)."""
        while (left := self.epoch() + event_s - time.perf_counter()) > 0.0:
            if left > 5e-4:
                time.sleep(min(left - 5e-4, 0.002))
            self.receive()
        self.lateness.append(-left)
        self.receive()
        self.heartbeat.tick(common.MAV_STATE_CRITICAL if self.failsafe_since is not None else common.MAV_STATE_ACTIVE)
        self.vehicle.advance_to(event_s)
        x = self.vehicle.state()
        if not np.all(np.isfinite(x)):
            self.events.append({"time_s": event_s, "event": "stopped", "reason": "the vehicle's state is not finite"})
            return False
        self._apply_due(event_s, is_tick)
        if sends:
            self.send_state(event_s)
        if is_tick:
            self.times.append(event_s)
            self.states.append(x)
            self.commands.append(self.held)
        if interrupt_requested():
            self.events.append({"time_s": event_s, "event": "interrupted", "reason": "interrupted (SIGINT)"})
            return False
        return True

    def _apply_due(self, event_s: float, is_tick: bool) -> None:
        """Applies the newest command due by ``event_s`` (counting a tick's that is not there as late), or in the
        failsafe its command; enters the failsafe after ``command_timeout_s`` without a command."""
        now_us = stamp_us(event_s)
        if self.failsafe_since is None:
            due = [stamp for stamp in self.received if self.applied_us < stamp <= now_us]
            if due:  # the tick's command, or one that came late
                self.applied_us = max(due)
                self.held = self.received[self.applied_us]
                self.vehicle.apply(self.held)
                for stamp in due:
                    del self.received[stamp]
            if is_tick and self.applied_us != now_us:
                self.counters["late_commands"] += 1
            timeout = self.options.command_timeout_s
            if time.perf_counter() - self.last_command_wall > timeout:
                self.failsafe_since = event_s
                self.events.append({"time_s": event_s, "event": "failsafe", "reason": (
                    f"no command for {timeout:g} s: holding hover thrust, levelling")})
        if self.failsafe_since is not None:  # it levels on what the vehicle knows of its state
            self.held = failsafe_command(self.resolved, self.vehicle.reported_state())
            self.vehicle.apply(self.held)

    def session(self) -> VehicleSession:
        """What the session did."""
        metrics = {"rate_hz": self.resolved.scenario.controller.rate_hz, "command_margin_s": self.margin_s,
                   "ticks": len(self.times), "commands_received": self.counters["commands_received"],
                   "late_commands": self.counters["late_commands"], "states_sent": self.counters["states_sent"],
                   "rejected": {name: self.rejected[name] for name in REJECTIONS},
                   "event_lateness_s": distribution(self.lateness), "events": self.events,
                   "last_command_time_s": self.applied_us * 1e-6 if self.applied_us >= 0 else None,
                   "failsafe_time_s": self.failsafe_since}
        empty = np.zeros((0, COMMAND_SIZE))
        return VehicleSession(np.array(self.times), np.array(self.states).T if self.states else empty.T,
                              np.array(self.commands).T if self.commands else empty.T, metrics)


def _odometry_arguments(fields: dict) -> list:
    """``ODOMETRY`` 's pose and twist arguments in their order."""
    return [fields[name] for name in ("x", "y", "z", "q", "vx", "vy", "vz", "rollspeed", "pitchspeed", "yawspeed")]


VEHICLE_TRAJECTORY_COLUMNS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz",
                              "gimbal_roll", "gimbal_pitch", "thrust", "torque_x", "torque_y", "torque_z",
                              "gimbal_roll_rate", "gimbal_pitch_rate")
"""``vehicle_trajectory.csv`` 's columns: the tick time (s), the true state ``x_M`` (W, FLU: m, m/s, rad/s,
rad) and the command held from the tick (N, N·m, rad/s)."""


def fly_vehicle_into(resolved: ResolvedScenario, address: str, out_dir: Path,
                     options: VehicleOptions = VehicleOptions(), *, source: RunSource | None = None,
                     folder: RunFolder | None = None, on_ready=None) -> VehicleSession:
    """Flies the vehicle (:func:`fly_vehicle`) and writes its folder: ``vehicle.json`` (the session's metrics,
    events and provenance) and ``vehicle_trajectory.csv`` (:data:`VEHICLE_TRAJECTORY_COLUMNS`), within the held
    ``out_dir``; an interrupt ends the session at its next event and keeps what it logged.

    Raises:
        ParameterError: the folder is refused.
        TimeoutError: no command came (nothing is written).
    """
    started = datetime.datetime.now(datetime.timezone.utc)
    with (contextlib.nullcontext(folder) if folder is not None else RunFolder(out_dir)) as held, interruptible():
        session = fly_vehicle(resolved, address, options, on_ready=on_ready)
        run_id = uuid.uuid4().hex
        part = held.part_folder()
        record = {"scenario": resolved.scenario.name, "address": address, **session.metrics,
                  "provenance": run_provenance(source or RunSource(), run_id, started)}
        (part / VEHICLE_FILES[0]).write_text(json.dumps(record, indent=2) + "\n")
        table = np.vstack([session.t[None, :], session.states, session.commands]).T if len(session.t) else (
            np.zeros((0, len(VEHICLE_TRAJECTORY_COLUMNS))))
        np.savetxt(part / VEHICLE_FILES[1], table, delimiter=",", header=",".join(VEHICLE_TRAJECTORY_COLUMNS),
                   comments="", fmt="%.12g")
        held.publish(list(VEHICLE_FILES), OUTPUT_FILES, new_run={
            "run_id": run_id, "command": "vehicle", "started": started.isoformat(timespec="seconds")})
    return session
