"""The baselines: the controllers a practitioner would fly the camera multicopter with instead of the DFL law.

This module owns the geometric tracking controller on SE(3) of Lee, Leok and McClamroch ("Geometric tracking
control of a quadrotor UAV on SE(3)", CDC 2010; :func:`se3_control`, :class:`Se3Gains`), written for this
project's z-up world and FLU body. It tracks the camera's position with the body's thrust and attitude, and
the camera's attitude with the gimbal and the body's heading:

- the force ``F = −k_x e_x − k_v e_v + m g e3 + m p̈_d``, the thrust ``f = F·R e3``;
- the desired attitude ``R_d = [b2d × b3d, b2d, b3d]`` with ``b3d = F/|F|`` and ``b2d`` the camera's y axis ``c2``
  made normal to ``b3d``, so that the two-axis gimbal (roll about body x, then pitch) can hold the camera;
- ``Ω_d = (R_dᵀ Ṙ_d)^∨`` and ``Ω̇_d = (R_dᵀ R̈_d − Ω̂_d²)^∨`` exactly, from the reference's jerk and snap and
  the camera axis's derivatives (Taylor jets, :mod:`fwemu_drake.numerics.jets`), as Lee's own group computes them
  analytically;
- the moment ``M = −k_R e_R − k_Ω e_Ω + Ω × JΩ − J (Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d)``;
- the gimbal's rates: its joint angles' feedforward from the camera's rate relative to the body, plus
  ``k_g`` times their error to the angles that put the camera on its reference.

It knows no drag: a plant with drag sees it as a disturbance, as it would a practitioner's controller.
"""

import dataclasses

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    AXES_C2_ACCELERATION,
    AXES_C2_RATE,
    AXES_ROTATION,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    POSITION,
    QUATERNION,
    REF_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_POSITION,
    REF_SNAP,
    REF_VELOCITY,
    VELOCITY,
)
from ..numerics.jets import Jet
from ..numerics.rotation import cross, dot, rotation_matrix_from_quaternion
from .dfl import aircraft_camera_axes
from .params import MulticopterParams
from .start import gimbal_angles_between

LEE_INERTIA_KG_M2 = (0.0820, 0.0845, 0.1377)
"""The inertia of Lee, Leok & McClamroch's numerical example (4.34 kg), to which their gains belong."""
_E3 = np.array([0.0, 0.0, 1.0])


@dataclasses.dataclass(frozen=True)
class Se3Gains:
    """The SE(3) controller's gains, as Lee, Leok & McClamroch's example gives them, scaled to the vehicle:
    ``k_x = 16 m``, ``k_v = 5.6 m`` and ``k_R = 8.81``, ``k_Ω = 2.54`` per axis scaled by ``J / J_Lee``
    (:data:`LEE_INERTIA_KG_M2`), so that every loop keeps their closed-loop rates."""

    position_per_mass: float = 16.0
    """``k_x / m`` (1/s²)."""
    velocity_per_mass: float = 5.6
    """``k_v / m`` (1/s)."""
    attitude_at_lee_inertia: float = 8.81
    """``k_R`` at Lee's inertia (N·m/rad)."""
    rate_at_lee_inertia: float = 2.54
    """``k_Ω`` at Lee's inertia (N·m·s/rad)."""
    gimbal: float = 30.0
    """``k_g``, the gimbal angles' error gain (1/s; the DFL law's default gimbal pole)."""


def _vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def _unit(v: np.ndarray) -> np.ndarray:
    """``v/|v|`` entry by entry (numpy would hand a whole array to a jet's own division)."""
    norm = np.sqrt(dot(v, v))
    return np.array([entry / norm for entry in v], dtype=object)


def desired_attitude_jets(force: list[np.ndarray], c2: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """``(R_d, Ṙ_d, R̈_d)`` from the force's and the camera axis's value and first two derivatives (each a list
    of three (3,) arrays, W): ``b3d = F/|F|``, ``b2d = unit(c2 − (c2·b3d) b3d)``, ``b1d = b2d × b3d``."""
    jets = [np.array([Jet([x[i], dx[i], ddx[i] / 2.0]) for i in range(3)], dtype=object)
            for x, dx, ddx in (force, c2)]
    F, c = jets
    b3 = _unit(F)
    along = dot(c, b3)
    b2 = _unit(np.array([c[i] - along * b3[i] for i in range(3)], dtype=object))
    b1 = cross(b2, b3)
    R = np.column_stack([b1, b2, b3])
    coefficient = np.vectorize(lambda jet, k: float(jet.c[k]))
    return coefficient(R, 0), coefficient(R, 1), 2.0 * coefficient(R, 2)


def gimbal_angles_and_rates(R_WM: np.ndarray, w_M: np.ndarray, R_WA: np.ndarray, w_A: np.ndarray):
    """The joint angles ``(φ, θ)`` that put the camera at ``R_WA`` on the body at ``R_WM`` (``R_MC = Rx(φ)
    Ry(θ)``, as the start's), and their rates when the camera turns at ``w_A`` and the body at ``w_M`` (body
    rates, rad/s): from the camera's rate relative to the body in its own axes, ``Ry(θ)ᵀ e1 φ̇ + e2 θ̇``."""
    roll, pitch = gimbal_angles_between(R_WM, R_WA)
    relative = w_A - R_WA.T @ R_WM @ w_M
    roll_axis = np.array([np.cos(pitch), 0.0, np.sin(pitch)])
    return np.array([roll, pitch]), np.array([roll_axis @ relative, relative[1]])


def se3_control(x_M: np.ndarray, reference: np.ndarray, params: MulticopterParams,
                gains: Se3Gains = Se3Gains()) -> tuple[float, np.ndarray, np.ndarray, float]:
    """The SE(3) controller's commands (float): the collective thrust ``f`` (N), the body torque ``M`` (N·m, FLU)
    and the gimbal's rates ``[φ̇_G, θ̇_G]`` (rad/s), tracking the camera reference ``v_MC`` (25) with the camera at
    the body's centre (see the module), and the thrust's rate ``ḟ`` (N/s) its model gives.

    Args:
        x_M: the multicopter state (15).
        reference: the camera reference ``v_MC`` (25).
        params: the multicopter (mass, inertia, gravity).
        gains: the gains.
    """
    m, g = params.mass_kg, params.gravity_m_s2
    J = np.diag(params.inertia_diagonal_kg_m2)
    k_x, k_v = gains.position_per_mass * m, gains.velocity_per_mass * m
    scale = np.asarray(params.inertia_diagonal_kg_m2) / np.asarray(LEE_INERTIA_KG_M2)
    k_R, k_w = gains.attitude_at_lee_inertia * scale, gains.rate_at_lee_inertia * scale
    R = rotation_matrix_from_quaternion(x_M[QUATERNION])
    w = x_M[ANGULAR_VELOCITY]
    a_d, j_d, s_d = reference[REF_ACCELERATION], reference[REF_JERK], reference[REF_SNAP]
    e_x, e_v = x_M[POSITION] - reference[REF_POSITION], x_M[VELOCITY] - reference[REF_VELOCITY]
    F = -k_x * e_x - k_v * e_v + m * g * _E3 + m * a_d
    b3, b3_dot = R @ _E3, R @ np.cross(w, _E3)
    f = F @ b3
    e_a = f / m * b3 - g * _E3 - a_d  # the model's acceleration, without the drag it does not know
    F_dot = -k_x * e_v - k_v * e_a + m * j_d
    f_dot = F_dot @ b3 + F @ b3_dot
    e_j = (f_dot * b3 + f * b3_dot) / m - j_d
    F_ddot = -k_x * e_a - k_v * e_j + m * s_d
    axes = aircraft_camera_axes(reference)  # R_WA, ċ2, c̈2 as the DFL law reads them
    R_WA = np.asarray(axes[AXES_ROTATION], dtype=float).reshape(3, 3)
    c2_dot, c2_ddot = axes[AXES_C2_RATE], axes[AXES_C2_ACCELERATION]
    w_A = reference[REF_ANGULAR_VELOCITY]
    R_d, R_d_dot, R_d_ddot = desired_attitude_jets([F, F_dot, F_ddot], [R_WA[:, 1], c2_dot, c2_ddot])
    w_d = _vee(R_d.T @ R_d_dot)
    w_d_dot = _vee(R_d.T @ R_d_ddot - np.outer(w_d, w_d) + (w_d @ w_d) * np.eye(3))
    e_R = 0.5 * _vee(R_d.T @ R - R.T @ R_d)
    carried = R.T @ R_d
    e_w = w - carried @ w_d
    M = -k_R * e_R - k_w * e_w + np.cross(w, J @ w) - J @ (np.cross(w, carried @ w_d) - carried @ w_d_dot)
    angles, rates = gimbal_angles_and_rates(R, w, R_WA, w_A)
    current = np.array([x_M[GIMBAL_ROLL], x_M[GIMBAL_PITCH]])
    return float(f), M, rates + gains.gimbal * (angles - current), float(f_dot)
