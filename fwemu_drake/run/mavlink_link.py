"""The vehicle boundary over MAVLink: the messages, their frames and normalisation, and both ends of the link.

This module owns the wire (``docs/flight_software.md`` has the table):

- the state in: ``ODOMETRY`` (``MAV_FRAME_LOCAL_NED`` pose, ``MAV_FRAME_BODY_FRD`` twist), or
  ``ATTITUDE_QUATERNION`` with ``LOCAL_POSITION_NED``, and the gimbal's joint angles from
  ``GIMBAL_DEVICE_ATTITUDE_STATUS`` (the camera's attitude in the vehicle's FRD frame);
- the commands out: ``SET_ACTUATOR_CONTROL_TARGET`` (group 0: roll, pitch and yaw torque in FRD, each over the
  largest the rotors make about that axis, then the thrust over the rotors' total) and the gimbal's joint rates
  through ``GIMBAL_DEVICE_SET_ATTITUDE`` (roll and pitch rates, FRD sense; the attitude NaN, ignored);
- every frame change through :mod:`~fwemu_drake.models.frames`, the one place they are made;
- the checks every message passes before it is used (:data:`REJECTIONS`, counted by name).

:class:`MavlinkVehicleLink` is the flight software's end (a :class:`~fwemu_drake.run.serve.VehicleLink`);
:func:`fly_vehicle` is the vehicle's (``fwemu vehicle``). Times on the wire are the session's: ``time_usec`` is
microseconds since the software's first tick. Each command comes with a ``TIMESYNC`` (``tc1 = 0``, ``ts1`` the
session's time in nanoseconds as it is sent), from which the vehicle keeps its clock on the software's.
"""

import collections
import dataclasses
import math
import os
import time

import numpy as np

from ..layouts import (
    ACTUATOR_CONTROL_THRUST,
    ACTUATOR_CONTROL_TORQUE,
    ANGULAR_VELOCITY,
    COMMAND_GIMBAL_RATE,
    COMMAND_THRUST,
    COMMAND_TORQUE,
    GIMBAL_ANGLES,
    GIMBAL_RATE_TWO_AXIS,
    MULTICOPTER_STATE_SIZE,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from ..models.frames import (
    frd_from_flu,
    gimbal_angles_from_frd,
    gimbal_frd_rotation,
    ned_frd_quaternion,
    ned_from_world,
    world_flu_quaternion,
)
from ..models.params import MulticopterParams
from ..models.rotors import allocation_matrix
from ..numerics.rotation import quaternion_from_rotation_matrix, rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError

os.environ.setdefault("MAVLINK20", "1")  # the messages below are MAVLink 2's: set before pymavlink loads
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common  # noqa: E402


SCHEMES = ("udpin", "udpout")
"""The link's address kinds: ``udpin:HOST:PORT`` listens there (the vehicle's end), ``udpout:HOST:PORT`` sends
there and hears the replies (the software's)."""
REJECTIONS = ("non_finite", "out_of_range", "wrong_frame", "stale", "no_gimbal_status")
"""Why a message on the wire is not used: a non-finite field; a field beyond :data:`WIRE_BOUNDS`; a frame
other than the mapping's; older than the newest one used; a state without its gimbal's status."""
WIRE_BOUNDS = {"position_m": 1e5, "velocity_m_s": 200.0, "body_rate_rad_s": 50.0, "quaternion_norm_error": 1e-3,
               "gimbal_roll_rad": 0.5 * math.pi}
"""What a state on the wire may hold: ``|p|``, ``|v|``, ``|ω|`` at most these; a quaternion's norm within this
of 1; the gimbal's roll short of its lock at 90°."""
HEARTBEAT_PERIOD_S = 1.0
"""How often each end sends its ``HEARTBEAT`` (s)."""


def mavlink_address(text: str, argument: str = "--mavlink") -> tuple[str, str, int]:
    """``(scheme, host, port)`` of ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``; refused by ``argument``'s name
    otherwise (a :class:`~fwemu_drake.strict_yaml.ParameterError`)."""
    parts = text.split(":")
    if len(parts) != 3 or parts[0] not in SCHEMES or not parts[1]:
        raise ParameterError(f"argument {argument}: {text!r} is not udpin:HOST:PORT or udpout:HOST:PORT")
    try:
        port = int(parts[2])
    except ValueError:
        port = -1
    if not 0 < port < 65536:
        raise ParameterError(f"argument {argument}: {text!r}: the port must be a whole number from 1 to 65535")
    return parts[0], parts[1], port


@dataclasses.dataclass(frozen=True)
class CommandScale:
    """The normalisation of ``SET_ACTUATOR_CONTROL_TARGET``: what a control of 1 is.

    Attributes:
        thrust_N: the rotors' total thrust at their maximum (N): ``count · rotors.max_thrust_N``.
        torque_N_m: per body axis, the largest torque the rotors make about it alone (3, N·m): the maximum thrust
            on every rotor that turns the body that way, none on the others.
    """

    thrust_N: float
    torque_N_m: np.ndarray

    @classmethod
    def of_vehicle(cls, params: MulticopterParams) -> "CommandScale":
        """The scale of a vehicle file's rotors; refused by field name where they have no finite maximum."""
        rotors = params.rotors
        if not (np.isfinite(rotors.max_thrust_N) and rotors.max_thrust_N > 0.0):
            raise ParameterError(f"the MAVLink commands are normalised by the vehicle's 'rotors.max_thrust_N', "
                                 f"which {params.name!r} does not give (got {rotors.max_thrust_N})")
        B = allocation_matrix(rotors)
        torque = rotors.max_thrust_N * np.clip(B[1:], 0.0, None).sum(axis=1)
        return cls(rotors.count * rotors.max_thrust_N, torque)

    def controls(self, command: np.ndarray) -> tuple[list[float], bool]:
        """``SET_ACTUATOR_CONTROL_TARGET.controls`` (8) of a command ``[T (N), τ (3, N·m, FLU), rates…]``:
        ``[τ_FRD / torque_N_m (3), T / thrust_N, 0, 0, 0, 0]``, each clipped to the message's range (the torques
        to [−1, 1], the thrust to [0, 1]), and whether any was clipped (a command beyond the rotors)."""
        torque = frd_from_flu(np.asarray(command[COMMAND_TORQUE], dtype=float)) / self.torque_N_m
        thrust = float(command[COMMAND_THRUST] / self.thrust_N)
        clipped_torque, clipped_thrust = np.clip(torque, -1.0, 1.0), min(max(thrust, 0.0), 1.0)
        saturated = bool(np.any(clipped_torque != torque) or clipped_thrust != thrust)
        return [*map(float, clipped_torque), clipped_thrust, 0.0, 0.0, 0.0, 0.0], saturated

    def thrust_and_torque(self, controls) -> tuple[float, np.ndarray]:
        """The thrust (N) and the torque (3, N·m, FLU) of ``controls`` (the inverse of :meth:`controls`)."""
        controls = np.asarray(controls, dtype=float)
        return (float(controls[ACTUATOR_CONTROL_THRUST] * self.thrust_N),
                frd_from_flu(controls[ACTUATOR_CONTROL_TORQUE] * self.torque_N_m))


def odometry_fields(state: np.ndarray) -> dict:
    """``ODOMETRY`` 's pose and twist of a multicopter state ``x_M`` (W/FLU inside, NED/FRD on the wire)."""
    x = np.asarray(state, dtype=float)
    R_WM = rotation_matrix_from_quaternion(x[QUATERNION] / np.linalg.norm(x[QUATERNION]))
    p, v = ned_from_world(x[POSITION]), frd_from_flu(R_WM.T @ x[VELOCITY])
    w = frd_from_flu(x[ANGULAR_VELOCITY])
    return {"x": p[0], "y": p[1], "z": p[2], "q": list(ned_frd_quaternion(x[QUATERNION])), "vx": v[0], "vy": v[1],
            "vz": v[2], "rollspeed": w[0], "pitchspeed": w[1], "yawspeed": w[2]}


def gimbal_status_quaternion(state: np.ndarray) -> list[float]:
    """``GIMBAL_DEVICE_ATTITUDE_STATUS.q`` of a state's gimbal: the camera's attitude in the vehicle's FRD frame."""
    roll, pitch = np.asarray(state, dtype=float)[GIMBAL_ANGLES]
    return list(quaternion_from_rotation_matrix(gimbal_frd_rotation(roll, pitch)))


def state_from_wire(position_ned, q_ned_frd, velocity, velocity_in_body: bool, body_rate_frd,
                    gimbal_q) -> np.ndarray:
    """The multicopter state ``x_M`` (15, W/FLU) of a state on the wire (NED/FRD; the velocity in the body's FRD
    axes, or NED), with the gimbal's joint angles from its status quaternion. Unchecked (:func:`wire_problem`)."""
    x = np.zeros(MULTICOPTER_STATE_SIZE)
    x[POSITION] = ned_from_world(np.asarray(position_ned, dtype=float))
    q = world_flu_quaternion(np.asarray(q_ned_frd, dtype=float))
    x[QUATERNION] = q
    velocity = np.asarray(velocity, dtype=float)
    R_WM = rotation_matrix_from_quaternion(q / np.linalg.norm(q))
    x[VELOCITY] = R_WM @ frd_from_flu(velocity) if velocity_in_body else ned_from_world(velocity)
    x[ANGULAR_VELOCITY] = frd_from_flu(np.asarray(body_rate_frd, dtype=float))
    x[GIMBAL_ANGLES] = gimbal_angles_from_frd(rotation_matrix_from_quaternion(np.asarray(gimbal_q, dtype=float)))
    return x


def gimbal_rate_fields(gimbal_rate: np.ndarray) -> tuple[float, float]:
    """``GIMBAL_DEVICE_SET_ATTITUDE.angular_velocity_x, _y`` of the gimbal's joint rates ``[φ̇_G, θ̇_G]`` (rad/s):
    the roll and pitch joints' rates in the FRD sense."""
    x, y, _ = frd_from_flu(np.append(gimbal_rate, 0.0))
    return float(x), float(y)


def gimbal_rates_from_fields(angular_velocity_x: float, angular_velocity_y: float) -> np.ndarray:
    """The gimbal's joint rates ``[φ̇_G, θ̇_G]`` (rad/s) of ``GIMBAL_DEVICE_SET_ATTITUDE`` 's fields (the inverse of
    :func:`gimbal_rate_fields`)."""
    return frd_from_flu(np.array([angular_velocity_x, angular_velocity_y, 0.0]))[GIMBAL_RATE_TWO_AXIS]


def state_through_the_wire(state: np.ndarray) -> np.ndarray:
    """``state`` as the software gets it from ``ODOMETRY`` and ``GIMBAL_DEVICE_ATTITUDE_STATUS``: converted to
    NED/FRD, rounded to their single-precision fields, and converted back."""
    fields = odometry_fields(state)
    single = {name: np.float32(value) if np.isscalar(value) else np.asarray(value, dtype=np.float32)
              for name, value in fields.items()}
    return state_from_wire([single["x"], single["y"], single["z"]], single["q"],
                           [single["vx"], single["vy"], single["vz"]], True,
                           [single["rollspeed"], single["pitchspeed"], single["yawspeed"]],
                           np.asarray(gimbal_status_quaternion(state), dtype=np.float32))


def command_through_the_wire(command: np.ndarray, scale: "CommandScale") -> np.ndarray:
    """``command`` as the vehicle gets it from ``SET_ACTUATOR_CONTROL_TARGET`` and ``GIMBAL_DEVICE_SET_ATTITUDE``:
    normalised and clipped (:meth:`CommandScale.controls`), rounded to single precision, and back."""
    controls, _ = scale.controls(command)
    thrust, torque = scale.thrust_and_torque(np.asarray(controls, dtype=np.float32))
    rates = gimbal_rates_from_fields(*np.float32(gimbal_rate_fields(command[COMMAND_GIMBAL_RATE])))
    return np.concatenate([[thrust], torque, rates])


def wire_problem(raw: list[float], state: np.ndarray | None = None) -> str | None:
    """Why a state on the wire is not used (one of :data:`REJECTIONS`), or None: ``raw`` are its fields as
    received (position, quaternions, velocity, rates), ``state`` the converted one."""
    values = np.asarray(raw, dtype=float)
    if not np.all(np.isfinite(values)):
        return "non_finite"
    if state is None:
        return None
    b = WIRE_BOUNDS
    if (np.linalg.norm(state[POSITION]) > b["position_m"] or np.linalg.norm(state[VELOCITY]) > b["velocity_m_s"]
            or np.linalg.norm(state[ANGULAR_VELOCITY]) > b["body_rate_rad_s"]
            or abs(np.linalg.norm(state[QUATERNION]) - 1.0) > b["quaternion_norm_error"]
            or abs(state[GIMBAL_ANGLES][0]) >= b["gimbal_roll_rad"]):
        return "out_of_range"
    return None


def connect(address: str, source_component: int):
    """A pymavlink connection to ``address`` (``udpin:…`` or ``udpout:…``), MAVLink 2, the common dialect."""
    return mavutil.mavlink_connection(address, source_system=1, source_component=source_component, dialect="common")


def waiting_messages(connection):
    """Every message waiting on a pymavlink ``connection``, as ``(its type's name, it)``, until none is."""
    while (message := connection.recv_msg()) is not None:
        yield message.get_type(), message


def stamp_us(t_s: float) -> int:
    """A time (s) as the wire's whole microseconds."""
    return int(round(t_s * 1e6))


class Heartbeat:
    """Sends a ``HEARTBEAT`` every :data:`HEARTBEAT_PERIOD_S`, and notes the other end's."""

    def __init__(self, connection, mav_type: int):
        self.connection, self.mav_type = connection, mav_type
        self.last_sent = -math.inf

    def tick(self, status: int) -> None:
        """Sends a heartbeat with ``status`` (``MAV_STATE``) if one is due."""
        now = time.monotonic()
        if now - self.last_sent >= HEARTBEAT_PERIOD_S:
            self.connection.mav.heartbeat_send(self.mav_type, 0, 0, 0, status)  # MAV_AUTOPILOT_GENERIC
            self.last_sent = now


class MavlinkVehicleLink:
    """The flight software's end of the link (:class:`~fwemu_drake.run.serve.VehicleLink`): states in, commands out.

    Every message is checked before it is used; a refused one is counted by its :data:`REJECTIONS` name.
    """

    def __init__(self, resolved: ResolvedScenario, address: str, kept_s: float = 1.0):
        self.common = common
        self.scale = CommandScale.of_vehicle(resolved.multicopter)
        self.address = address
        self.connection = connect(address, common.MAV_COMP_ID_ONBOARD_COMPUTER)
        self.heartbeat = Heartbeat(self.connection, common.MAV_TYPE_ONBOARD_CONTROLLER)
        self._states: collections.deque = collections.deque()
        self._by_stamp: dict[int, np.ndarray] = {}  # the states of the last kept_s, by stamp (µs)
        self._logged: dict[int, np.ndarray] = {}  # the states the log asked for, kept to the end
        self._wanted: set[int] = set()  # the stamps the log asked for before their states came
        self._kept_us = stamp_us(kept_s)
        self._gimbal = None
        self._attitude = None
        self.rejected = collections.Counter()
        self.received = 0
        self.saturated = 0
        self.epoch_s = time.perf_counter()

    def wait_for_vehicle(self, timeout_s: float) -> bool:
        """Sends heartbeats until the vehicle's start state arrives (True), or ``timeout_s`` passes (False)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.heartbeat.tick(self.common.MAV_STATE_STANDBY)
            self._receive()
            if self._states:
                return True
            time.sleep(0.005)
        return False

    def _receive(self) -> None:
        for kind, message in waiting_messages(self.connection):
            if kind == "GIMBAL_DEVICE_ATTITUDE_STATUS":
                self._gimbal = message
            elif kind == "ATTITUDE_QUATERNION":
                self._attitude = message
            elif kind == "ODOMETRY":
                self._take_odometry(message)
            elif kind == "LOCAL_POSITION_NED":
                self._take_position(message)

    def _gimbal_q(self, stamp_ms: float):
        g = self._gimbal
        if g is None or abs(g.time_boot_ms - stamp_ms) > 1.0:
            return None
        return g.q

    def _take_odometry(self, m) -> None:
        c = self.common
        if m.frame_id != c.MAV_FRAME_LOCAL_NED or m.child_frame_id not in (c.MAV_FRAME_BODY_FRD,
                                                                          c.MAV_FRAME_LOCAL_NED):
            self.rejected["wrong_frame"] += 1
            return
        self._take(m.time_usec, (m.x, m.y, m.z), m.q, (m.vx, m.vy, m.vz), m.child_frame_id == c.MAV_FRAME_BODY_FRD,
                   (m.rollspeed, m.pitchspeed, m.yawspeed))

    def _take_position(self, m) -> None:
        a = self._attitude
        if a is None or a.time_boot_ms != m.time_boot_ms:
            return  # the attitude of the same time comes first; without it the position alone is not a state
        self._take(m.time_boot_ms * 1000, (m.x, m.y, m.z), (a.q1, a.q2, a.q3, a.q4), (m.vx, m.vy, m.vz), False,
                   (a.rollspeed, a.pitchspeed, a.yawspeed))

    def _take(self, stamp, position, q, velocity, in_body, rates) -> None:
        self.received += 1
        gimbal_q = self._gimbal_q(stamp / 1000.0)
        raw = [*position, *q, *velocity, *rates, *(gimbal_q or [])]
        problem = wire_problem(raw)
        if problem is None and gimbal_q is None:
            problem = "no_gimbal_status"
        state = None
        if problem is None:
            state = state_from_wire(position, q, velocity, in_body, rates, gimbal_q)
            problem = wire_problem(raw, state)
        if problem is None and self._states and stamp <= self._states[-1][0]:
            problem = "stale"
        if problem is not None:
            self.rejected[problem] += 1
            return
        self._states.append((stamp, state))
        self._by_stamp[stamp] = state
        if stamp in self._wanted:
            self._wanted.discard(stamp)
            self._logged[stamp] = state
        while self._states and self._states[0][0] < stamp - self._kept_us:
            del self._by_stamp[self._states.popleft()[0]]

    def state_at_or_before(self, t_k: float, wanted_s: float) -> tuple[float, np.ndarray] | None:
        self._receive()
        self.heartbeat.tick(self.common.MAV_STATE_ACTIVE)
        wanted_us = stamp_us(wanted_s)
        for stamp, state in reversed(self._states):
            if stamp <= wanted_us:
                return stamp * 1e-6, state
        return None

    def begin(self, epoch_s: float) -> None:
        """The session's first tick is at ``time.perf_counter() == epoch_s``: each command goes with a
        ``TIMESYNC`` of the session's time, from which the vehicle keeps its clock on the software's."""
        self.epoch_s = epoch_s

    def send(self, t_k: float, command: np.ndarray) -> None:
        session_ns = int((time.perf_counter() - self.epoch_s) * 1e9)
        self.connection.mav.timesync_send(0, session_ns)
        nan = float("nan")
        self.connection.mav.gimbal_device_set_attitude_send(1, self.common.MAV_COMP_ID_GIMBAL, 0, [nan] * 4,
                                                            *gimbal_rate_fields(command[COMMAND_GIMBAL_RATE]), nan)
        controls, saturated = self.scale.controls(command)
        self.saturated += saturated
        self.connection.mav.set_actuator_control_target_send(stamp_us(t_k), 0, 1, 1, controls)

    def idle(self, t_k: float) -> None:
        self._receive()

    def vehicle_state(self, t_k: float) -> np.ndarray | None:
        """The state of the tick ``t_k`` if it has come; otherwise None, and it is kept when it comes (the log
        asks again at the session's end). Only the states the log asks for are kept past ``kept_s``."""
        self._receive()
        stamp = stamp_us(t_k)
        state = self._logged.get(stamp)
        if state is None:
            state = self._by_stamp.get(stamp)
        if state is None:
            self._wanted.add(stamp)
        else:
            self._logged[stamp] = state
        return state

    def close(self) -> dict:
        self._receive()
        self.connection.close()
        return {"link": {"address": self.address, "states_received": self.received,
                         "commands_clipped_to_the_rotors": self.saturated,
                         "rejected": {name: self.rejected[name] for name in REJECTIONS}}}
