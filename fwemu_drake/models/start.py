"""The start on the reference: the extended multicopter state whose camera matches the reference.

This module owns :func:`initial_state_on_reference` (:class:`InitialState`) and the attitude that balances a
force against the thrust and any drag model (:func:`attitude_for_force`), which the feasibility check also
reads. The law these states feed is :mod:`~fwemu_drake.models.dfl`; the derivation is in ``docs/model.md``.
"""

import dataclasses

import numpy as np

from ..layouts import (
    AIR_VELOCITY,
    REF_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_POSITION,
    REF_QUATERNION,
    REF_VELOCITY,
)
from ..numerics.rotation import cross, quaternion_from_rotation_matrix, rotation_matrix_from_quaternion
from .drag import DragCoefficients, drag_coefficients, drag_derivatives, drag_force_of
from .params import MulticopterParams, ParameterError

_E2 = np.array([0.0, 1.0, 0.0])

START_FORCE_TOLERANCE = 1e-13
"""Newton's method for the start's attitude stops when ``|T b3 + R f − force|`` is below this fraction of
``max(1 N, |force|)``."""

START_NEWTON_ITERATIONS = 30
"""The most Newton steps :func:`attitude_for_force` takes before it refuses the start."""


@dataclasses.dataclass
class InitialState:
    """The extended multicopter state that starts exactly on the reference."""

    multicopter: np.ndarray
    """``x_M`` (15)."""
    compensator: np.ndarray
    """``χ = [T, Ṫ]`` (N, N/s)."""
    planned_camera_roll: float = 0.0
    """With the three-axis gimbal, the redundancy planner's start ``γ*(0)`` (rad; ``x_M`` then ends with
    ``γ_G = γ*(0)``)."""
    heading_sign: float = 1.0
    """The branch of the body's x axis, the sign of ``(d2 × f̂)·b1`` (``d2`` the tracked camera's y axis),
    which the lever arm's feedforward target keeps (:func:`~fwemu_drake.models.lever_arm.lever_arm_target`)."""
    governor_offset: np.ndarray | None = None
    """With the reference governor, its offset's start ``ξ(0)`` (12): the state starts on the reference with it
    added (:func:`~fwemu_drake.models.governor.feasible_start_offset`)."""


def initial_state_on_reference(
    reference: np.ndarray,
    params: MulticopterParams,
    camera_lever_arm_M: np.ndarray = np.zeros(3),
    position_offset_W: np.ndarray = np.zeros(3),
    air_motion_W: np.ndarray | None = None,
) -> InitialState:
    """Returns the multicopter state whose camera matches the reference.

    Camera pose, velocity, acceleration and jerk equal the reference's at t₀
    (exactly for ``t_G = 0``; with a lever arm the acceleration and jerk
    ignore its rotation terms): ``T = m|a + g e3|``, ``b3`` along ``a + g e3``,
    ``b1 ∝ c2 × b3`` with ``b1·c1 > 0``; ``m Rᵀ j = (T ω_y, −T ω_x, Ṫ)``;
    ``ω_z`` from ``ḣ = 0``; gimbal angles from ``R_WMᵀ R_WA``.

    Args:
        reference: the camera reference ``v_MC`` (25) at t₀.
        params: the multicopter.
        camera_lever_arm_M: ``t_G`` (m, body).
        position_offset_W: added to the multicopter position (m, W).
        air_motion_W: with drag, the air's motion at the multicopter ``[w, ẇ, ẅ]`` (9; m/s, m/s², m/s³; W): the
            drag acts on ``v − w``, as in the law's ``wind_estimate``. None: still air.

    Raises:
        ParameterError: the reference needs zero thrust (free fall) or puts the
            gimbal at its singularity, so no regular start exists.
    """
    ref = np.asarray(reference, dtype=float)
    m, g = params.mass_kg, params.gravity_m_s2
    lever = np.asarray(camera_lever_arm_M, dtype=float)
    R_WA = rotation_matrix_from_quaternion(ref[REF_QUATERNION])
    c1, c2 = R_WA[:, 0], R_WA[:, 1]
    w_A = ref[REF_ANGULAR_VELOCITY]
    c2_dot = R_WA @ cross(w_A, _E2)
    force = m * (ref[REF_ACCELERATION] + np.array([0.0, 0.0, g]))  # T b3 + R f(u), with drag
    coefficients = drag_coefficients(params)
    if coefficients is not None and lever.any():
        raise ParameterError("the start with drag needs the camera at the body's centre (camera_lever_arm_m = 0)")
    air = None if air_motion_W is None else np.asarray(air_motion_W, dtype=float)
    air_velocity = ref[REF_VELOCITY] if air is None else ref[REF_VELOCITY] - air[AIR_VELOCITY]
    R, thrust = attitude_for_force(force, air_velocity, c1, c2, coefficients)
    b1, b2, b3 = R[:, 0], R[:, 1], R[:, 2]
    drag = drag_derivatives(R, ref[REF_VELOCITY], np.zeros(3), thrust * b3 / m - np.array([0.0, 0.0, g]),
                            np.zeros(3), params, air)
    # m Rᵀ j = (T ω_y, −T ω_x, Ṫ) + J_f Rᵀ a + M ω (the drag's jerk is linear in ω), and ḣ = 0 on the heading:
    # the same 3×3 system in ω as the law's in ω̇.
    body_jerk = m * R.T @ ref[REF_JERK]
    if drag is None:
        w_y, w_x, thrust_rate = body_jerk[0] / thrust, -body_jerk[1] / thrust, body_jerk[2]
        w_z = (w_y * (b3 @ c2) - b1 @ c2_dot) / (b2 @ c2)
        w = np.array([w_x, w_y, w_z])
    else:
        # At ω = 0, drag.jerk_W is R J_f Rᵀ a / m, and the coupling M depends on u and f alone.
        body_jerk = body_jerk - m * R.T @ drag.jerk_W
        M = np.array(drag.coupling, dtype=float)
        A = np.array([[M[0, 0], thrust + M[0, 1], M[0, 2]], [M[1, 0] - thrust, M[1, 1], M[1, 2]],
                      [0.0, -(b3 @ c2), b2 @ c2]])
        w = np.linalg.solve(A, [body_jerk[0], body_jerk[1], -(b1 @ c2_dot)])
        thrust_rate = body_jerk[2] - M[2] @ w
    roll, pitch = gimbal_angles_between(R, R_WA)
    x = np.concatenate([
        ref[REF_POSITION] - R @ lever + np.asarray(position_offset_W, dtype=float),
        quaternion_from_rotation_matrix(R),
        ref[REF_VELOCITY] - R @ cross(w, lever),
        w,
        [roll, pitch],
    ])
    return InitialState(x, np.array([thrust, thrust_rate]))




def gimbal_angles_between(R_WM: np.ndarray, R_WA: np.ndarray) -> tuple[object, object]:
    """The two-axis gimbal's joint angles ``(φ_G, θ_G)`` (rad) that put the camera at ``R_WA`` on the body at
    ``R_WM``: ``R_MC = R_WMᵀ R_WA = Rx(φ_G) Ry(θ_G)``."""
    R_G = R_WM.T @ R_WA
    return np.arctan2(R_G[2, 1], R_G[1, 1]), np.arctan2(R_G[0, 2], R_G[0, 0])


def _heading_frame(b3: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """``R_WM`` with thrust axis ``b3`` and ``b1 ∝ c2 × b3``, ``b1·c1 > 0`` (the heading output's branch)."""
    b1 = cross(c2, b3)
    if np.linalg.norm(b1) < 1e-9:
        raise ParameterError("the reference puts the gimbal at its singularity (camera y axis along thrust)")
    b1 /= np.linalg.norm(b1)
    if b1 @ c1 < 0:
        b1 = -b1
    return np.column_stack([b1, cross(b3, b1), b3])


def attitude_for_force(force: np.ndarray, v_W: np.ndarray, c1: np.ndarray, c2: np.ndarray,
                       coefficients: DragCoefficients | None) -> tuple[np.ndarray, float]:
    """``(R_WM, T)`` with ``T b3 + R f(Rᵀ v) = force`` (N, W) on the heading branch, for any drag model.

    Without drag ``b3 = force/|force|`` and ``T = b3·force``. With drag, Newton's method on ``z = T b3``
    solves ``z + R(z) f(R(z)ᵀ v) = force``, where ``R(z)`` is the heading frame of ``z/|z|`` and ``f`` the
    drag model's one force (:func:`~fwemu_drake.models.drag.drag_force_of`). It starts from the force
    without drag; the Jacobian ``I + ∂(R f)/∂z`` is taken by central differences, and the iteration stops
    when the residual is below :data:`START_FORCE_TOLERANCE` of the force.

    Args:
        force: ``m (a + g e3)`` (N, W), the thrust and the drag's sum.
        v_W: the body's velocity through the air (m/s, W).
        c1, c2: the tracked camera's x and y axes (W), which fix the heading branch.
        coefficients: the drag's (:func:`~fwemu_drake.models.drag.drag_coefficients`), or ``None``.

    Raises:
        ParameterError: the force (less the drag) vanishes, so the multicopter would need zero thrust, or
            the heading frame is singular, or Newton's method finds no attitude.
    """
    force = np.asarray(force, dtype=float)
    scale = max(1.0, float(np.linalg.norm(force)))

    def frame(z: np.ndarray) -> np.ndarray:
        norm = np.linalg.norm(z)
        if norm <= 1e-9 * scale:
            raise ParameterError("the reference starts in free fall: the multicopter would need zero thrust")
        return _heading_frame(z / norm, c1, c2)

    def drag_W(z: np.ndarray) -> np.ndarray:
        R = frame(z)
        return R @ np.array(drag_force_of(list(R.T @ v_W), coefficients), dtype=float)

    z = force.copy()
    if coefficients is not None:
        for _ in range(START_NEWTON_ITERATIONS):
            residual = z + drag_W(z) - force
            if np.linalg.norm(residual) <= START_FORCE_TOLERANCE * scale:
                break
            step = 1e-6 * np.linalg.norm(z)
            jacobian = np.eye(3) + np.column_stack(
                [(drag_W(z + step * axis) - drag_W(z - step * axis)) / (2.0 * step) for axis in np.eye(3)])
            z = z - np.linalg.solve(jacobian, residual)
        else:
            raise ParameterError(f"the start with drag found no attitude: Newton's method did not reach "
                                 f"{START_FORCE_TOLERANCE:g} of the force in {START_NEWTON_ITERATIONS} steps")
    R = frame(z)
    drag = np.zeros(3) if coefficients is None else drag_W(z)
    return R, float(R[:, 2] @ (force - drag))  # T = b3·(force − R f), |z| to the solve's tolerance
