"""The vehicle's frames on the wire against the project's: the one place they are converted.

This module owns the conversions between what a PX4 or ArduPilot vehicle speaks over MAVLink and what the
project uses inside (``docs/flight_software.md``):

- the world: the vehicle's local **NED** (x north, y east, z down) against **W**, z up, which this module takes
  as **ENU** (x east, y north, z up; ROS REP 103) when a vehicle is attached;
- the body: **FRD** (x forward, y right, z down) against **FLU** (x forward, y left, z up);
- the gimbal: a quaternion of the camera in the body's FRD frame against the roll–pitch joints
  ``R_MC = Rx(φ_G) Ry(θ_G)`` in FLU, which is ``Rx(φ_G) Ry(−θ_G)`` in FRD.

Both changes of axes are proper rotations by π, so every function is its own inverse up to the argument's
frame. Quaternions are scalar first ``(w, x, y, z)``, as in the rest of the project. Scalar-generic.
"""

import numpy as np

from ..numerics.rotation import quaternion_product

NED_FROM_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""``R_NED←ENU``: a world vector's NED coordinates from its ENU ones (a rotation by π about (x + y)/√2)."""
FRD_FROM_FLU = np.diag([1.0, -1.0, -1.0])
"""``R_FRD←FLU``: a body vector's FRD coordinates from its FLU ones (a rotation by π about x)."""

_Q_NED_FROM_ENU = np.array([0.0, np.sqrt(0.5), np.sqrt(0.5), 0.0])
_Q_FLU_FROM_FRD = np.array([0.0, 1.0, 0.0, 0.0])


def ned_from_world(vector_W: np.ndarray) -> np.ndarray:
    """A world vector (position, m, or velocity, m/s) in NED from W (ENU); also W from NED."""
    v = np.asarray(vector_W)
    return np.array([v[1], v[0], -v[2]])


def frd_from_flu(vector_body: np.ndarray) -> np.ndarray:
    """A body vector (angular velocity, rad/s, torque, N·m, or force, N) in FRD from FLU; also FLU from FRD."""
    v = np.asarray(vector_body)
    return np.array([v[0], -v[1], -v[2]])


def ned_frd_quaternion(q_W_FLU: np.ndarray) -> np.ndarray:
    """The attitude ``q_NED←FRD`` of a body whose attitude inside is ``q_W←FLU`` (and the converse):
    ``R_NED←FRD = R_NED←ENU R_W←FLU R_FLU←FRD``. The sign is the one with a non-negative scalar part."""
    q = quaternion_product(quaternion_product(_Q_NED_FROM_ENU, np.asarray(q_W_FLU)), _Q_FLU_FROM_FRD)
    return -q if q[0] < 0 else q


def world_flu_quaternion(q_NED_FRD: np.ndarray) -> np.ndarray:
    """``q_W←FLU`` from the vehicle's ``q_NED←FRD`` (the inverse of :func:`ned_frd_quaternion`)."""
    q = quaternion_product(quaternion_product(_Q_NED_FROM_ENU, np.asarray(q_NED_FRD)), _Q_FLU_FROM_FRD)
    return -q if q[0] < 0 else q


def gimbal_frd_rotation(roll_rad: object, pitch_rad: object) -> np.ndarray:
    """``R_FRD←camera FRD`` of the gimbal at joint angles ``φ_G, θ_G`` (rad, the project's): ``Rx(φ) Ry(−θ)``."""
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(-pitch_rad), np.sin(-pitch_rad)
    return np.array([[cp, 0.0, sp], [s * sp, c, -s * cp], [-c * sp, s, c * cp]])


def gimbal_angles_from_frd(R_FRD_camera: np.ndarray) -> tuple[float, float]:
    """The joint angles ``(φ_G, θ_G)`` (rad, the project's) of a gimbal whose camera is at ``R_FRD←camera FRD``
    (a ``GIMBAL_DEVICE_ATTITUDE_STATUS`` quaternion in the vehicle frame, as a matrix); the inverse of
    :func:`gimbal_frd_rotation` for ``|φ_G| < π/2``."""
    R = np.asarray(R_FRD_camera)
    return np.arctan2(R[2, 1], R[1, 1]), -np.arctan2(R[0, 2], R[0, 0])
