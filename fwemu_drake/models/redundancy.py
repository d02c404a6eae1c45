"""The three-axis gimbal's redundancy law: the camera roll that keeps the gimbal off its lock (pure equations).

This module owns the law that plans the outer joint of the three-axis gimbal
(roll ``φ_G``, pitch ``θ_G``, then the camera's roll ``γ_G`` about its optical
axis), from the camera reference alone; the Drake system is
:class:`~fwemu_drake.systems.camera_roll_planner.CameraRollPlanner`. The
derivation is in ``docs/model.md`` (*The three-axis gimbal*).

With the camera at ``R_WC = R_WM Rx(φ_G) Ry(θ_G) Rx(γ_G)``, the inner two joints
and the body see the *virtual camera* ``R_WP = R_WA Rx(−γ*)``: the two-axis
law, unchanged, makes ``R_WM Rx(φ_G) Ry(θ_G) = R_WP``, and the outer joint
tracks ``γ*``, so ``R_WC = R_WA`` when ``γ_G = γ*``. The two-axis gimbal's
lock is its roll at ±90°, ``sin φ_G = p2·f̂``: the virtual camera's y axis
``p2`` along the specific force ``f̂ = (p̈ + g e3)/|p̈ + g e3|`` of the camera's
path. In the virtual camera's axes ``σ = R_WPᵀ f̂``, so ``sin φ_G = σ2`` on the
emulation manifold, and the planner descends ``σ2²``:

    γ̇* = k σ2 σ3

(``∂σ2/∂γ = −σ3``), a smooth flow in ``γ*`` and the reference, so ``γ*`` is C²
in time wherever the camera's jerk is continuous (its second derivative reads
the jerk; the body's heading, of relative degree 2, needs no more). It holds
the virtual roll at zero, up to a lag of ``asin(β̇/(k ρ²))/2`` for ``f̂``
turning at ``β̇`` about the optical axis with ``ρ = √(σ2² + σ3²)``.
"""

import math

import numpy as np

from ..layouts import (
    REF_ACCELERATION,
    REF_ANGULAR_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_QUATERNION,
)
from ..numerics.rotation import cross, matTvec, quaternion_about_x, quaternion_product, rotation_matrix_from_quaternion

_E1 = np.array([1.0, 0.0, 0.0])


def _rotate_x(angle_cos: object, angle_sin: object, v: np.ndarray) -> np.ndarray:
    """``Rx(γ) v`` from ``cos γ, sin γ``."""
    return np.array([v[0], angle_cos * v[1] - angle_sin * v[2], angle_sin * v[1] + angle_cos * v[2]])


def specific_force_in_camera(reference: np.ndarray, gravity_m_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """``s = R_WAᵀ f̂`` and ``u = R_WAᵀ j / |f|`` (1/s) from a camera reference (25). Scalar-generic.

    ``f = p̈ + g e3`` is the specific force of the camera's path (m/s², W) and
    ``j`` its jerk; then ``R_WAᵀ (d f̂/dt) = u − s (s·u)`` (rad/s).
    """
    R_WA = rotation_matrix_from_quaternion(reference[REF_QUATERNION])
    a = reference[REF_ACCELERATION]
    f = np.array([a[0], a[1], a[2] + gravity_m_s2])
    inverse_norm = 1.0 / np.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    return matTvec(R_WA, f) * inverse_norm, matTvec(R_WA, reference[REF_JERK]) * inverse_norm


def camera_roll_rate(camera_roll: object, reference: np.ndarray, gravity_m_s2: float, gain: float) -> object:
    """The planner's flow ``γ̇* = k σ2 σ3`` (rad/s). Scalar-generic.

    Args:
        camera_roll: the planned camera roll ``γ*`` (rad).
        reference: the camera reference ``v_MC`` (25).
        gravity_m_s2: ``g`` (m/s²).
        gain: ``k`` (1/s).
    """
    s, _ = specific_force_in_camera(reference, gravity_m_s2)
    sigma = _rotate_x(np.cos(camera_roll), np.sin(camera_roll), s)
    return gain * sigma[1] * sigma[2]


def virtual_reference(camera_roll: object, reference: np.ndarray, gravity_m_s2: float,
                      gain: float) -> tuple[np.ndarray, object]:
    """The two-axis law's reference for the virtual camera ``R_WP = R_WA Rx(−γ*)``, and ``γ̇*``. Scalar-generic.

    The position and its derivatives are the camera's; the attitude is
    ``q_WP = q_WA ⊗ q_x(−γ*)``, with ``ω_P = Rx(γ*) ω_A − γ̇* e1`` and
    ``ω̇_P = Rx(γ*) ω̇_A + γ̇* Rx(γ*)(e1 × ω_A) − γ̈* e1`` (body axes of P), where
    ``γ̈* = k (σ̇2 σ3 + σ2 σ̇3)`` and ``σ̇ = −ω_P × σ + Rx(γ*)(u − s (s·u))``
    (:func:`specific_force_in_camera`).

    Returns:
        ``(v_MP (25), γ̇* (rad/s))``.
    """
    c, s_ = np.cos(camera_roll), np.sin(camera_roll)
    s, u = specific_force_in_camera(reference, gravity_m_s2)
    sigma = _rotate_x(c, s_, s)
    roll_rate = gain * sigma[1] * sigma[2]
    w_A, wdot_A = reference[REF_ANGULAR_VELOCITY], reference[REF_ANGULAR_ACCELERATION]
    w_P = _rotate_x(c, s_, w_A) - _E1 * roll_rate
    s_dot_u = s[0] * u[0] + s[1] * u[1] + s[2] * u[2]
    sigma_rate = -cross(w_P, sigma) + _rotate_x(c, s_, u - s * s_dot_u)
    roll_acceleration = gain * (sigma_rate[1] * sigma[2] + sigma[1] * sigma_rate[2])
    wdot_P = (_rotate_x(c, s_, wdot_A) + _rotate_x(c, s_, cross(_E1, w_A)) * roll_rate
              - _E1 * roll_acceleration)
    virtual = np.array(reference, copy=True)
    virtual[REF_QUATERNION] = quaternion_product(reference[REF_QUATERNION], quaternion_about_x(-camera_roll))
    virtual[REF_ANGULAR_VELOCITY] = w_P
    virtual[REF_ANGULAR_ACCELERATION] = wdot_P
    return virtual, roll_rate


def initial_camera_roll(reference: np.ndarray, gravity_m_s2: float) -> float:
    """The planner's start ``γ*(0) = atan2(s2, s3)`` (rad): the virtual roll zero, the virtual camera's z
    axis on the side of the specific force (0 in upright level flight; 0 where ``f̂`` is along the optical
    axis and any roll would do)."""
    s, _ = specific_force_in_camera(np.asarray(reference, dtype=float), gravity_m_s2)
    return math.atan2(float(s[1]), float(s[2]))
