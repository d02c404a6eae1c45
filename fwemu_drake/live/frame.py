"""What a live session runs at and shows: its options, its frames, and the hover a frozen multicopter holds.

This module owns :class:`SessionOptions` (the rates), :class:`SessionFrame` (what the session hands its observers
at each frame), :func:`next_read_time` (where the reads fall, as Drake times them), :func:`hover_state` (the
hover a frozen emulation holds) and :func:`frozen_frame` (the frame while frozen: the aircraft flying on, the
multicopter hovering). Both live emulations
(:mod:`~fwemu_drake.live.python_emulation`, :mod:`~fwemu_drake.live.fast_emulation`) give these frames.
"""

import dataclasses
import math

import numpy as np

from ..layouts import COMPENSATOR_THRUST, GIMBAL_PITCH, GIMBAL_ROLL, POSITION, QUATERNION, REF_POSITION, REF_QUATERNION
from ..models.camera_reference import camera_reference
from ..models.multicopter import camera_pose
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario


@dataclasses.dataclass(frozen=True)
class SessionOptions:
    """How a live session runs."""

    read_rate_hz: float = 50.0
    """How often the pilot is read (Hz)."""
    frame_rate_hz: float = 25.0
    """How often the session hands a frame to its observers and answers its controls (Hz of simulated time)."""
    realtime_rate: float = 1.0
    """Simulated seconds per wall-clock second (Drake's target real-time rate; 0: as fast as it can)."""


@dataclasses.dataclass
class SessionFrame:
    """What the session shows at one frame."""

    time_s: float
    aircraft_state: np.ndarray
    """``x_A`` (the aircraft plant's state)."""
    multicopter_state: np.ndarray
    """``x_M`` (15): while frozen, the hover it holds."""
    compensator_state: np.ndarray
    """``χ`` (2; N, N/s)."""
    torque_Nm: np.ndarray
    """The torque the vehicle receives (3; N·m; zero while frozen)."""
    gimbal_rate: np.ndarray
    """The gimbal rates it receives (rad/s; zero while frozen)."""
    command: np.ndarray
    """The pilot's command held, ``[F (N), δa, δe, δr (rad)]``."""
    frozen: str | None
    """Why the emulation is frozen (the limit and its time), or None."""
    paused: bool
    lag_s: float
    """How far simulated time is behind the wall clock's target (s; negative: ahead)."""
    aircraft_camera_pose: np.ndarray
    """The aircraft camera's pose ``[p_AC (m, W), q_WC]`` (7): the reference's."""
    gimbal_camera_pose: np.ndarray
    """The multicopter's camera pose ``[p_MC (m, W), q_WC]`` (7)."""


def next_read_time(period_s: float, after_s: float, every: int = 1) -> float:
    """The first time after ``after_s`` (s) of a read whose number is a multiple of ``every``, the reads falling
    as Drake's periodic event of period and offset ``period_s`` falls: read k at ``period_s + (k − 1)·period_s``,
    to the bit."""

    def read_time(n: int) -> float:  # read n·every
        return period_s + (n * every - 1) * period_s

    n = max(1, math.floor(after_s / (every * period_s)))
    while n > 1 and read_time(n - 1) > after_s:
        n -= 1
    while read_time(n) <= after_s:
        n += 1
    return read_time(n)


def hover_state(multicopter_state: np.ndarray) -> np.ndarray:
    """The hover a frozen multicopter holds: ``multicopter_state``'s position, yaw and gimbal angles, at rest
    and level (15)."""
    x = np.asarray(multicopter_state, dtype=float)
    held = np.zeros_like(x)
    held[POSITION] = x[POSITION]
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    yaw = math.atan2(R[1, 0], R[0, 0])
    held[QUATERNION] = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
    held[GIMBAL_ROLL], held[GIMBAL_PITCH] = x[GIMBAL_ROLL], x[GIMBAL_PITCH]
    return held


def aircraft_camera_pose(resolved: ResolvedScenario, time_s: float, aircraft_state: np.ndarray,
                         command: np.ndarray) -> np.ndarray:
    """The aircraft camera's pose ``[p_AC (m, W), q_WC]`` (7) at ``aircraft_state`` under ``command``, at
    ``time_s`` (s) in the scenario's wind (the camera extractor's reference)."""
    reference = camera_reference(aircraft_state, command, resolved.aircraft_wind_at(time_s),
                                 resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m)
    return np.concatenate([reference[REF_POSITION], reference[REF_QUATERNION]])


def frozen_frame(resolved: ResolvedScenario, time_s: float, aircraft_state: np.ndarray, command: np.ndarray,
                 hover: np.ndarray, gimbal_rates: int, frozen: str, paused: bool, lag_s: float) -> SessionFrame:
    """The frame of a frozen emulation: the aircraft at ``aircraft_state`` under ``command`` at ``time_s`` (s), the
    multicopter holding ``hover`` (:func:`hover_state`) on the weight's thrust with no torque and its
    ``gimbal_rates`` gimbal rates zero; ``frozen`` says why."""
    chi = np.zeros(2)
    chi[COMPENSATOR_THRUST] = resolved.multicopter.mass_kg * resolved.multicopter.gravity_m_s2
    camera = camera_pose(hover, resolved.plant_camera_lever_arm_m, resolved.camera_offset_C)
    return SessionFrame(time_s, aircraft_state, hover.copy(), chi, np.zeros(3), np.zeros(gimbal_rates), command,
                        frozen, paused, lag_s, aircraft_camera_pose(resolved, time_s, aircraft_state, command), camera)
