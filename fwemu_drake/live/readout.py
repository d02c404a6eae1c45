"""What a live session shows of a frame: the bodies' and cameras' poses, and the head-up readout.

This module owns :func:`frame_poses` (the aircraft, its camera, the multicopter, the gimbal's yoke and camera, in
W) and :func:`readout` (time, airspeed, altitude, load factor, the camera error, and every vehicle limit's
margin with its level: ``ok``, ``near`` within :data:`NEAR_FRACTION` of the bound, ``past`` beyond it). The
margins are the ones ``fwemu check`` and the runs use (:func:`~fwemu_drake.run.feasibility.vehicle_limits`),
at the frame's state.
"""

import dataclasses
import math

import numpy as np

from ..layouts import (
    AIR_DATA_AIRSPEED,
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    FW_ACTUATOR_POSITION,
    FW_ANGULAR_VELOCITY,
    FW_POSITION,
    FW_QUATERNION,
    FW_VELOCITY,
    GIMBAL_ROLL,
    POSITION,
    QUATERNION,
)
from ..models.aerodynamics import air_data_of_state
from ..models.fixed_wing import body_axes_rates
from ..numerics.rotation import gimbal_rotation, rotation_matrix_from_quaternion
from ..run.feasibility import VehicleLimit, requirements_from_states
from ..scenario.resolve import ResolvedScenario
from .session import SessionFrame

NEAR_FRACTION = 0.1
"""A margin below this fraction of the limit's span (or of its bound, for a one-sided limit) reads ``near``."""
LEVELS = ("ok", "near", "past")


@dataclasses.dataclass(frozen=True)
class ReadoutLine:
    """One line of the readout."""

    name: str
    """``time``, ``airspeed``, ``altitude``, ``load_factor``, ``camera_error``, or a vehicle limit's name."""
    text: str
    """What it shows, with its unit."""
    level: str
    """One of :data:`LEVELS`."""
    margin: float | None = None
    """A limit's margin as a fraction (:data:`NEAR_FRACTION`; negative beyond it), or None."""


def frame_poses(resolved: ResolvedScenario, frame: SessionFrame) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The poses ``(p_W (m), R_W)`` of ``aircraft``, ``aircraft_camera`` (the reference's), ``multicopter``,
    ``gimbal_yoke`` (the roll ring, at the camera) and ``gimbal_camera`` at ``frame``."""
    x_A, x_M = frame.aircraft_state, frame.multicopter_state
    R_WM = rotation_matrix_from_quaternion(x_M[QUATERNION])
    aircraft_camera, gimbal_camera = frame.aircraft_camera_pose, frame.gimbal_camera_pose
    return {"aircraft": (x_A[FW_POSITION], rotation_matrix_from_quaternion(x_A[FW_QUATERNION])),
            "aircraft_camera": (aircraft_camera[CAMERA_POSITION],
                                rotation_matrix_from_quaternion(aircraft_camera[CAMERA_QUATERNION])),
            "multicopter": (x_M[POSITION], R_WM),
            "gimbal_yoke": (gimbal_camera[CAMERA_POSITION], R_WM @ gimbal_rotation(x_M[GIMBAL_ROLL], 0.0)),
            "gimbal_camera": (gimbal_camera[CAMERA_POSITION],
                              rotation_matrix_from_quaternion(gimbal_camera[CAMERA_QUATERNION]))}


def load_factor(resolved: ResolvedScenario, frame: SessionFrame) -> float:
    """The aircraft's load factor: its specific force across its air velocity over g (1 in level flight,
    ``1/cos φ`` in a level turn at bank φ), negative where it points below the body's x–y plane."""
    x_A, constants = frame.aircraft_state, resolved.aircraft_constants
    R_WA = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
    v, w = x_A[FW_VELOCITY], x_A[FW_ANGULAR_VELOCITY]
    control = x_A[FW_ACTUATOR_POSITION] if constants.actuated else frame.command
    gravity_A = R_WA.T @ constants.gravity_W
    v_dot, _ = body_axes_rates(v, w, gravity_A, R_WA.T @ resolved.aircraft_wind_at(frame.time_s), control, constants)
    specific_force = v_dot + np.cross(w, v) - gravity_A
    air = v - R_WA.T @ resolved.aircraft_wind_at(frame.time_s)
    across = specific_force - (specific_force @ air) / (air @ air) * air
    return float(math.copysign(np.linalg.norm(across), across[2]) / np.linalg.norm(constants.gravity_W))


def limit_margin(limit: VehicleLimit, lowest: float, highest: float) -> float:
    """How far ``[lowest, highest]`` lies inside ``limit``, as a fraction of its span (of its bound's size for a
    one-sided limit; negative beyond it)."""
    finite = [bound for bound in (limit.lower, limit.upper) if math.isfinite(bound)]
    scale = (limit.upper - limit.lower) if len(finite) == 2 else max(abs(finite[0]), 1e-9)
    margins = []
    if math.isfinite(limit.upper):
        margins.append((limit.upper - highest) / scale)
    if math.isfinite(limit.lower):
        margins.append((lowest - limit.lower) / scale)
    return min(margins)


def _bounds(limit: VehicleLimit) -> str:
    if math.isfinite(limit.lower) and math.isfinite(limit.upper):
        return f"{limit.lower:g}…{limit.upper:g}"
    return f"≤ {limit.upper:g}" if math.isfinite(limit.upper) else f"≥ {limit.lower:g}"


def _level(margin: float) -> str:
    return "past" if margin < 0.0 else "near" if margin < NEAR_FRACTION else "ok"


def readout(resolved: ResolvedScenario, limits: list[VehicleLimit], frame: SessionFrame,
            poses: dict | None = None) -> list[ReadoutLine]:
    """The readout of ``frame`` (see the module), ``limits`` the vehicle's; ``poses`` from :func:`frame_poses`."""
    poses = poses or frame_poses(resolved, frame)
    x_A, t = frame.aircraft_state, frame.time_s
    airspeed = float(air_data_of_state(x_A, resolved.aircraft_wind_at(t))[AIR_DATA_AIRSPEED])
    error = float(np.linalg.norm(poses["gimbal_camera"][0] - poses["aircraft_camera"][0]))
    lines = [ReadoutLine("time", f"t {t:8.2f} s{'  PAUSED' if frame.paused else ''}", "ok"),
             ReadoutLine("airspeed", f"airspeed {airspeed:6.2f} m/s", "ok"),
             ReadoutLine("altitude", f"altitude {x_A[FW_POSITION][2]:7.1f} m", "ok"),
             ReadoutLine("load_factor", f"load factor {load_factor(resolved, frame):5.2f}", "ok"),
             ReadoutLine("camera_error", "camera error (frozen)" if frame.frozen else f"camera error {error:.2e} m",
                         "past" if frame.frozen else "ok")]
    requirements = requirements_from_states(
        resolved, np.array([t]), frame.multicopter_state[:, None], frame.compensator_state[:, None],
        np.asarray(frame.torque_Nm)[:, None], np.asarray(frame.gimbal_rate)[:, None])
    for limit in limits:
        values = np.asarray(limit.required(requirements), dtype=float).reshape(-1)
        lowest, highest = float(values.min()), float(values.max())
        margin = limit_margin(limit, lowest, highest)
        shown = highest if abs(highest) >= abs(lowest) else lowest
        lines.append(ReadoutLine(limit.name, f"{limit.name} {shown:.3g} {limit.unit} ({_bounds(limit)}), margin "
                                             f"{100.0 * margin:+.0f} %", _level(margin), margin))
    return lines
