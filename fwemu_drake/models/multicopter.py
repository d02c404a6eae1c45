"""The multicopter with its camera gimbal, two-axis (roll–pitch) or three-axis (roll–pitch–camera roll)
(pure equations, no Drake system).

This module owns the multicopter's scalar-generic equations,
:func:`multicopter_state_derivative` and :func:`camera_pose`; the system is
:class:`~fwemu_drake.systems.multicopter_gimbal.MulticopterGimbalPlant`.

Departure from the paper (``docs/model.md``): the linear velocity is the
world-frame ``v_WM`` (the paper uses body axes), which makes ``p̈ = (T/m) b3 − g e3``
and keeps the position chain of the linearising controller free of Coriolis
terms. With ``params.drag_model`` the drag of :mod:`~fwemu_drake.models.drag` adds ``R_WM f(u)/m``. The gimbal integrates its joint angles (two, or three with the camera's roll ``γ_G`` about its
optical axis after the pitch).
"""

import dataclasses

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    PARAMETER_DRAG,
    PARAMETER_INERTIA,
    PARAMETER_MASS,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    POSITION,
    QUATERNION,
    THREE_AXIS_MULTICOPTER_STATE_SIZE,
    VELOCITY,
)
from ..numerics.rotation import (
    cross,
    quaternion_about_x,
    gimbal_quaternion,
    quaternion_product,
    quaternion_rate,
    rotation_matrix_from_quaternion,
)
from .drag import drag_derivatives
from .params import DragParams, MulticopterParams


def physical_parameters(params: MulticopterParams) -> np.ndarray:
    """The plant's numeric parameter of ``params`` (``PHYSICAL_PARAMETER_BASE_SIZE`` + the drag's coefficients,
    :data:`~fwemu_drake.layouts.PARAMETER_DRAG`): mass (kg), inertia diagonal (kg·m²), then
    ``params.drag.flat()`` (rotor drag, N per m/s; body drag, N per (m/s)²; …)."""
    return np.array([params.mass_kg, *params.inertia_diagonal_kg_m2, *params.drag.flat()], dtype=float)


def params_with_physical_parameters(params: MulticopterParams, values: np.ndarray) -> MulticopterParams:
    """``params`` with its mass, inertia and drag taken from a numeric parameter (:func:`physical_parameters`'
    layout, any scalar type)."""
    return dataclasses.replace(
        params, mass_kg=values[PARAMETER_MASS], inertia_diagonal_kg_m2=list(values[PARAMETER_INERTIA]),
        drag=DragParams.from_flat(values[PARAMETER_DRAG]))


def multicopter_state_derivative(
    x: np.ndarray,
    thrust: object,
    torque_M: np.ndarray,
    gimbal_rate: np.ndarray,
    params: MulticopterParams,
    wind_W: np.ndarray | None = None,
) -> np.ndarray:
    """Returns ``ẋ_M = f_M(x_M, u_M, u_G)`` . Scalar-generic.

    Args:
        x: multicopter state (15): ``p_WM`` (m), ``q_WM``, ``v_WM`` (m/s, in W),
            ``ω_M`` (rad/s, body FLU), ``φ_G, θ_G`` (rad); with the three-axis
            gimbal (16), then ``γ_G`` (rad).
        thrust: total thrust ``T`` along body z (N).
        torque_M: body torques ``[τ_φ, τ_θ, τ_ψ]`` (N·m).
        gimbal_rate: joint rates ``[φ̇_G, θ̇_G]`` (rad/s), and ``γ̇_G`` with the three-axis gimbal.
        params: the multicopter (with its ``drag_model``).
        wind_W: the air's velocity at the multicopter (m/s, W; None: still air): the drag acts on the body's
            velocity through the air, ``u = R_WMᵀ (v_WM − w)``.
    """
    q, v, w = x[QUATERNION], x[VELOCITY], x[ANGULAR_VELOCITY]
    vdot = translational_acceleration(rotation_matrix_from_quaternion(q), v, thrust, params, wind_W)
    wdot = angular_acceleration(w, torque_M, params)
    return np.concatenate([v, quaternion_rate(q, w), vdot, wdot, np.array(list(gimbal_rate))])


def translational_acceleration(R_WM: np.ndarray, v_W: np.ndarray, thrust: object, params: MulticopterParams,
                               wind_W: np.ndarray | None = None) -> np.ndarray:
    """``v̇_WM = (T/m) b3 − g e3 + R f(Rᵀ(v − w))/m`` (m/s², W), with the drag of ``params.drag_model``.
    Scalar-generic. The plant, the wind observer and the state estimator share it, so that a model equal to
    the plant predicts its velocity to the last bit.

    Args:
        R_WM: the body attitude (3, 3).
        v_W: ``v_WM`` (m/s, W).
        thrust: ``T`` (N).
        params: the multicopter (its mass, gravity and drag).
        wind_W: the air's velocity (m/s, W); None: still air.
    """
    specific_thrust = thrust * (1.0 / params.mass_kg)
    vdot = np.array(
        [
            specific_thrust * R_WM[0][2],
            specific_thrust * R_WM[1][2],
            specific_thrust * R_WM[2][2] - params.gravity_m_s2,
        ]
    )
    air_relative = v_W if wind_W is None else v_W - np.asarray(wind_W)
    drag = drag_derivatives(R_WM, air_relative, 0.0 * air_relative, None, None, params)  # ω: unused here
    return vdot if drag is None else vdot + drag.acceleration_W


def angular_acceleration(w_M: np.ndarray, torque_M: np.ndarray, params: MulticopterParams) -> np.ndarray:
    """``ω̇_M = J⁻¹ (τ − ω × J ω)`` (rad/s², body) with the diagonal inertia of ``params`` (floats, or the
    plant's numeric parameters of any scalar type). Scalar-generic."""
    J = list(params.inertia_diagonal_kg_m2)
    gyroscopic = cross(w_M, np.array([J[i] * w_M[i] for i in range(3)]))
    return np.array([(1.0 / J[i]) * (torque_M[i] - gyroscopic[i]) for i in range(3)])


def camera_pose(x: np.ndarray, lever_arm_M: np.ndarray, camera_offset_C: np.ndarray | None = None) -> np.ndarray:
    """Returns the gimbal camera pose ``[p_MC (3), q_WC (4)]``. Scalar-generic.

    ``p_MC = p_WM + R_WM t_G`` (m, W; ``+ R_WC t_C`` with the camera at ``t_C`` from the gimbal's pivot, in
    camera axes) and ``q_WC = q̂_WM ⊗ q_x(φ_G) ⊗ q_y(θ_G)``
    (``⊗ q_x(γ_G)`` for a three-axis state, 16) with ``q̂_WM`` the normalised
    body quaternion. ``x`` may also hold samples in its columns (15 or 16, k):
    the result is then (7, k).
    """
    q = x[QUATERNION]
    R_WM = rotation_matrix_from_quaternion(q)
    inverse_norm = 1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q_WC = quaternion_product(q * inverse_norm, gimbal_quaternion(x[GIMBAL_ROLL], x[GIMBAL_PITCH]))
    if len(x) == THREE_AXIS_MULTICOPTER_STATE_SIZE:
        q_WC = quaternion_product(q_WC, quaternion_about_x(x[GIMBAL_CAMERA_ROLL]))
    lever = np.asarray(lever_arm_M)  # floats, or the plant's numeric parameter (any scalar type)
    position = x[POSITION] + R_WM[:, 0] * lever[0] + R_WM[:, 1] * lever[1] + R_WM[:, 2] * lever[2]
    if camera_offset_C is not None and np.any(camera_offset_C):
        R_WC = rotation_matrix_from_quaternion(q_WC)
        offset = np.asarray(camera_offset_C, dtype=float)
        position = position + R_WC[:, 0] * offset[0] + R_WC[:, 1] * offset[1] + R_WC[:, 2] * offset[2]
    return np.concatenate([position, q_WC])
