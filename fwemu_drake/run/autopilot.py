"""An example autopilot for a pilot in the loop: :class:`AltitudeHeadingHold`.

This module owns the class, a callable :func:`~fwemu_drake.run.live.fly` reads as its pilot. It holds a
commanded altitude, heading and airspeed with the aircraft's four inputs, in cascaded loops around the
scenario's trim: the heading error commands a bank, which the ailerons fly; the altitude error and the climb
rate command a pitch attitude, which the elevator flies; the thrust holds the speed. Its gains suit the
shipped aircraft near their trim speeds; it is an example of a stack in the loop, not a flight control law.
"""

import dataclasses

import numpy as np

from ..layouts import FW_ANGULAR_VELOCITY, FW_POSITION, FW_QUATERNION, FW_VELOCITY
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario

UP = 2
"""The vertical axis of the world frame W (z up)."""


@dataclasses.dataclass
class HoldGains:
    """The autopilot's gains (SI, angles in rad)."""

    heading: float = 1.0
    """Bank commanded per rad of heading error."""
    max_bank: float = 0.5
    """The largest bank it commands (rad)."""
    bank: float = 0.5
    """Aileron per rad of bank error."""
    roll_rate: float = 0.1
    """Aileron per rad/s of roll rate (damping)."""
    altitude: float = 0.01
    """Pitch commanded per m of altitude error (rad/m)."""
    altitude_integral: float = 0.002
    """Pitch commanded per m·s of accumulated altitude error (rad/(m·s))."""
    climb_rate: float = 0.02
    """Pitch taken off per m/s of climb (rad/(m/s))."""
    max_pitch_change: float = 0.15
    """The largest pitch it commands away from the trim's (rad)."""
    pitch: float = 1.0
    """Elevator per rad of pitch error."""
    pitch_rate: float = 0.2
    """Elevator per rad/s of nose-up rate (damping)."""
    speed: float = 5.0
    """Thrust per m/s of airspeed error (N/(m/s))."""


class AltitudeHeadingHold:
    """A pilot (``(t, x_A) → [F, δa, δe, δr]``) that holds ``altitude_m`` (W's z, m), ``heading_rad`` (the
    nose's azimuth from W's x towards y, rad) and the trim's speed, from the scenario's trim command.

    The ground speed stands for the airspeed (still air). The rudder stays at its trim. It keeps the integral of
    the altitude error between its reads, so one instance flies one flight.
    """

    def __init__(self, resolved: ResolvedScenario, altitude_m: float, heading_rad: float,
                 gains: HoldGains | None = None) -> None:
        """Takes the trim command, pitch and speed from ``resolved`` 's start; ``gains``: :class:`HoldGains`
        (the defaults when None)."""
        gains = gains if gains is not None else HoldGains()
        self.trim = np.asarray(resolved.pilot_input_at(0.0), dtype=float)
        x0 = resolved.aircraft_initial_state
        self.trim_pitch = _pitch(rotation_matrix_from_quaternion(x0[FW_QUATERNION]))
        self.speed_m_s = float(np.linalg.norm(x0[FW_VELOCITY]))
        self.altitude_m, self.heading_rad, self.gains = float(altitude_m), float(heading_rad), gains
        self._integral, self._last_t = 0.0, None

    def __call__(self, t: float, x_A: np.ndarray) -> np.ndarray:
        """The command ``[F (N), δa, δe, δr (rad)]`` at time ``t`` (s) for the aircraft's state ``x_A``."""
        g = self.gains
        R = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
        v, w = x_A[FW_VELOCITY], x_A[FW_ANGULAR_VELOCITY]
        heading = np.arctan2(R[1, 0], R[0, 0])
        bank = np.arctan2(R[2, 1], R[2, 2])  # positive: the right wing down
        error = self.altitude_m - x_A[FW_POSITION][UP]
        if self._last_t is not None:
            self._integral += error * (t - self._last_t)
        self._last_t = t
        # Turning towards a heading on the left (positive error) wants the left wing down: a negative bank.
        wanted_bank = np.clip(-g.heading * _wrapped(self.heading_rad - heading), -g.max_bank, g.max_bank)
        wanted_pitch = self.trim_pitch + np.clip(g.altitude * error + g.altitude_integral * self._integral
                                                 - g.climb_rate * v[UP], -g.max_pitch_change, g.max_pitch_change)
        command = self.trim.copy()
        command[0] += g.speed * (self.speed_m_s - np.linalg.norm(v))
        command[1] += g.bank * (wanted_bank - bank) - g.roll_rate * w[0]
        # A negative elevator pitches the nose up; the nose-up rate is −ω_y in the body's FLU axes.
        command[2] += -g.pitch * (wanted_pitch - _pitch(R)) - g.pitch_rate * w[1]
        return command


def _pitch(R_WA: np.ndarray) -> float:
    """The nose's elevation above W's horizontal (rad)."""
    return float(np.arcsin(np.clip(R_WA[UP, 0], -1.0, 1.0)))


def _wrapped(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)
