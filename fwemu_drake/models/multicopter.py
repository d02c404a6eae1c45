"""The multicopter with a two-axis roll–pitch camera gimbal (pure equations, no Drake system).

This module owns the multicopter's scalar-generic equations,
:func:`multicopter_state_derivative` and :func:`camera_pose`; the system is
:class:`~fwemu_drake.systems.multicopter_gimbal.MulticopterGimbalPlant`.

Departure from the paper (``docs/model.md``): the linear velocity is the
world-frame ``v_WM`` (the paper uses body axes), which makes ``p̈ = (T/m) b3 − g e3``
and keeps the position chain of the linearising controller free of Coriolis
terms. The gimbal integrates its two joint angles.
"""

import numpy as np

from ..layouts import ANGULAR_VELOCITY, GIMBAL_PITCH, GIMBAL_ROLL, POSITION, QUATERNION, VELOCITY
from ..numerics.rotation import (
    cross,
    gimbal_quaternion,
    matvec,
    quaternion_product,
    quaternion_rate,
    rotation_matrix_from_quaternion,
)
from .params import MulticopterParams


def multicopter_state_derivative(
    x: np.ndarray,
    thrust: object,
    torque_M: np.ndarray,
    gimbal_rate: np.ndarray,
    params: MulticopterParams,
) -> np.ndarray:
    """Returns ``ẋ_M = f_M(x_M, u_M, u_G)`` . Scalar-generic.

    Args:
        x: multicopter state (15): ``p_WM`` (m), ``q_WM``, ``v_WM`` (m/s, in W),
            ``ω_M`` (rad/s, body FLU), ``φ_G, θ_G`` (rad).
        thrust: total thrust ``T`` along body z (N).
        torque_M: body torques ``[τ_φ, τ_θ, τ_ψ]`` (N·m).
        gimbal_rate: joint rates ``[φ̇_G, θ̇_G]`` (rad/s).
        params: the multicopter.
    """
    q, v, w = x[QUATERNION], x[VELOCITY], x[ANGULAR_VELOCITY]
    R_WM = rotation_matrix_from_quaternion(q)
    J = params.inertia_matrix_kg_m2()
    J_inv = 1.0 / np.asarray(params.inertia_diagonal_kg_m2, dtype=float)
    specific_thrust = thrust * (1.0 / params.mass_kg)
    vdot = np.array(
        [
            specific_thrust * R_WM[0][2],
            specific_thrust * R_WM[1][2],
            specific_thrust * R_WM[2][2] - params.gravity_m_s2,
        ]
    )
    gyroscopic = cross(w, matvec(J, w))
    wdot = np.array([J_inv[i] * (torque_M[i] - gyroscopic[i]) for i in range(3)])
    return np.concatenate([v, quaternion_rate(q, w), vdot, wdot, np.array([gimbal_rate[0], gimbal_rate[1]])])


def camera_pose(x: np.ndarray, lever_arm_M: np.ndarray) -> np.ndarray:
    """Returns the gimbal camera pose ``[p_MC (3), q_WC (4)]``. Scalar-generic.

    ``p_MC = p_WM + R_WM t_G`` (m, W) and ``q_WC = q̂_WM ⊗ q_x(φ_G) ⊗ q_y(θ_G)``
    with ``q̂_WM`` the normalised body quaternion. ``x`` may also hold samples
    in its columns (15, k): the result is then (7, k).
    """
    q = x[QUATERNION]
    R_WM = rotation_matrix_from_quaternion(q)
    inverse_norm = 1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q_WC = quaternion_product(q * inverse_norm, gimbal_quaternion(x[GIMBAL_ROLL], x[GIMBAL_PITCH]))
    lever = np.asarray(lever_arm_M, dtype=float)
    position = x[POSITION] + R_WM[:, 0] * lever[0] + R_WM[:, 1] * lever[1] + R_WM[:, 2] * lever[2]
    return np.concatenate([position, q_WC])
