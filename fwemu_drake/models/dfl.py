"""The dynamic feedback linearising control law of the extended multicopter (pure equations).

This module owns the control law (:func:`dfl_control` and its stages), the
controller gains (:class:`ControllerGains`) and the linearising outputs; the
start on the reference is :mod:`~fwemu_drake.models.start` and the Drake system
is :class:`~fwemu_drake.systems.dfl_controller.DflController`. The derivation is
in ``docs/model.md``.

Linearising outputs of the extended system ``f̂_M`` (state ``x̂ = [x_M, χ]``,
inputs ``û = [T̈, τ_φ, τ_θ, τ_ψ, φ̇_G, θ̇_G]``), with vector relative degree
``r̂ = [4, 4, 4, 2, 1, 1]`` and ``Σ r̂ = 16 = N̂``:

- the multicopter position ``p_WM`` (target ``p_AC − R_WM t_G``), order 4;
- the heading output ``h = b1 · c2`` (target 0): the body x axis stays
  orthogonal to the aircraft camera's y axis, which is exactly the condition
  for the relative attitude ``R_WMᵀ R_WA`` to be reachable by a roll–pitch
  gimbal. It is regular through any tilt (a loop passes 180°); its second
  derivative holds ``τ_ψ`` with coefficient ``b2 · c2 = cos φ_G``; order 2;
- the gimbal angles ``φ_G, θ_G`` (targets from ``R_WMᵀ R_WA``), order 1.

``û = α(x̂) + β(x̂) v``, with ``v`` = reference highest derivatives plus linear
error feedback (:class:`ControllerGains`). The decoupling matrix is
``Δ̂ = [[b3/m, −T b2/(m Jxx), T b1/(m Jyy), 0, 0, 0], [0, 0, −b3·c2/Jyy,
b2·c2/Jzz, 0, 0], [0₄ | I₂]]``, ``det Δ̂ = T² (b2·c2)/(m³ Jxx Jyy Jzz)``:
singular where ``T = 0`` or ``cos φ_G = 0`` (on ``h = 0``).
"""

import dataclasses
import math

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    AXES_C2_ACCELERATION,
    AXES_C2_RATE,
    AXES_ROTATION,
    COMPENSATOR_THRUST,
    COMPENSATOR_THRUST_RATE,
    DECOUPLING_MATRIX_SIZE,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    INTERMEDIATE_B2_C2,
    INTERMEDIATE_B3_C2,
    INTERMEDIATE_DRIFT,
    INTERMEDIATE_V,
    POSITION,
    QUATERNION,
    REF_ACCELERATION,
    REF_ANGULAR_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_POSITION,
    REF_QUATERNION,
    REF_SNAP,
    REF_VELOCITY,
    V_GIMBAL_RATES,
    V_HEADING,
    V_SNAP,
    VELOCITY,
)
from ..numerics.rotation import (
    cross,
    dot,
    gimbal_rotation_from_cos_sin,
    matTvec,
    matvec,
    rotation_matrix_from_quaternion,
)
from ..numerics.small_linear import solve3
from .drag import drag_coefficients, drag_derivatives, drag_derivatives_of_terms, drag_terms
from .params import MulticopterParams, ParameterError
from .wind_observer import WindObserverGains, wind_observer_gains

_E2 = np.array([0.0, 1.0, 0.0])


@dataclasses.dataclass
class ControllerGains:
    """Closed-loop poles of each linearised channel (1/s; real, negative).

    Each channel's error obeys ``∏ (s − λ_i) e = 0``. The defaults: −8 (×4) for
    position, −20 (×2, i.e. ``k_d = 40, k_p = 400``) for heading and −30 (``k_g = 30 s⁻¹``)
    for each gimbal angle.
    """

    position_x_poles: list[float] = dataclasses.field(default_factory=lambda: [-8.0] * 4)
    position_y_poles: list[float] = dataclasses.field(default_factory=lambda: [-8.0] * 4)
    position_z_poles: list[float] = dataclasses.field(default_factory=lambda: [-8.0] * 4)
    heading_poles: list[float] = dataclasses.field(default_factory=lambda: [-20.0, -20.0])
    gimbal_roll_pole: float = -30.0
    gimbal_pitch_pole: float = -30.0
    camera_roll_pole: float = -30.0
    """The three-axis gimbal's camera roll joint, tracking the planned ``γ*`` (1/s)."""
    camera_roll_planner_rate: float = 20.0
    """The three-axis gimbal's redundancy flow ``γ̇* = k σ2 σ3``: ``k`` (1/s, positive;
    :mod:`~fwemu_drake.models.redundancy`)."""
    thrust_anti_windup_poles: list[float] = dataclasses.field(default_factory=lambda: [-20.0, -20.0])
    """With saturating rotors, the poles (1/s) at which the compensator's thrust state returns to the
    collective the rotors realise (:class:`~fwemu_drake.systems.compensator.DynamicCompensator`)."""
    wind_observer_poles: list[float] = dataclasses.field(default_factory=list)
    """Empty: no wind observer (the law assumes still air). Four real negative poles (1/s): the observer of
    :mod:`~fwemu_drake.models.wind_observer` estimates the air's velocity at the multicopter inside its drag
    model, and the law uses the estimate and its first two derivatives (needs the multicopter's drag)."""
    rate_hz: float | None = None
    """The flight software's rate ``f_c`` (Hz). None (the default, the paper's): the law runs in continuous
    time, in the plant's integrator. A rate samples it: every ``1/f_c`` the law reads its inputs and its
    commands ``[T, τ, gimbal rates]`` are held into the continuous plant until the next tick
    (:class:`~fwemu_drake.systems.command_hold.CommandHold`, ``docs/flight_software.md``)."""
    latency_s: float = 0.0
    """With ``rate_hz``, the age (s) of the multicopter state the software reads at a tick: the state (or the
    estimate, with sensing) of ``latency_s`` before it."""
    predict_latency: bool = True
    """With a ``latency_s``, propagate the state read over the latency with the nominal model before the law
    runs (:class:`~fwemu_drake.systems.latency_predictor.LatencyPredictor`); ``false`` reads it as it is."""
    law: str = "dfl"
    """The law that flies the multicopter (:data:`LAWS`): ``dfl``, this project's; or a baseline (python mode),
    which then takes the commands the multicopter receives (its thrust straight, without the compensator):
    ``se3``, the geometric controller of Lee, Leok & McClamroch (:mod:`~fwemu_drake.models.baselines`), or
    ``px4_cascade``, PX4's cascaded controller (:mod:`~fwemu_drake.models.px4_cascade`). With ``rate_hz`` a
    baseline's commands are held from tick to tick (zero-order), its own state running on between them."""
    hold: str = "predictive"
    """With ``rate_hz``, what the software holds over a period (:data:`HOLDS`): ``zero_order``, the commands of
    the tick; ``predictive``, each command at the middle of the period (the thrust from the compensator's own
    polynomial, the torque and gimbal rates extrapolated from the last two ticks)."""


    software_integrator: str = "runge_kutta3"
    """With ``rate_hz``, the fixed-step integrator (:data:`SOFTWARE_INTEGRATORS`) with which the flight software
    on its own (``fwemu serve``, :mod:`~fwemu_drake.run.flight_software`) integrates the virtual aircraft and
    its compensator. A simulated run (``fwemu run``) integrates the aircraft with the plant instead: the
    exact aircraft the camera error is measured against."""
    software_steps_per_period: int = 1
    """With ``rate_hz``, the software integrator's steps per period: its step is ``1 / (rate_hz · steps)`` (s)."""


HOLDS = ("zero_order", "predictive")
"""The sampled law's holds (``ControllerGains.hold``)."""
LAWS = ("dfl", "se3", "px4_cascade")
"""The laws ``controller.law`` names."""
SOFTWARE_INTEGRATORS = ("explicit_euler", "runge_kutta2", "runge_kutta3", "runge_kutta5")
"""The flight software's integrators (``ControllerGains.software_integrator``): Drake's explicit schemes, in
fixed-step mode."""
MAX_SOFTWARE_STEPS_PER_PERIOD = 100
"""The most software integrator steps per period (``ControllerGains.software_steps_per_period``)."""


def feedback_coefficients(poles: list[float], order: int, channel: str) -> np.ndarray:
    """Returns ``[k_0, …, k_{n−1}]`` of ``sⁿ + k_{n−1} sⁿ⁻¹ + … + k_0 = ∏ (s − λ_i)``.

    Raises:
        ParameterError: wrong count, or a pole that is not real and negative.
    """
    poles = list(np.atleast_1d(np.asarray(poles, dtype=float)))
    if len(poles) != order:
        raise ParameterError(f"controller '{channel}' needs {order} poles (1/s), got {len(poles)}: {poles}")
    for pole in poles:
        if not np.isfinite(pole) or pole >= 0.0:
            raise ParameterError(
                f"controller '{channel}' pole {pole} is not Hurwitz: poles must be real and negative (1/s)"
            )
    return np.poly(poles)[::-1][:-1].copy()


@dataclasses.dataclass(frozen=True)
class FeedbackCoefficients:
    """The polynomial coefficients of :class:`ControllerGains` (``∏ (s − λ_i) = sⁿ + Σ k_j s^j``)."""

    position: np.ndarray
    """(4, 3): ``k_0 … k_3`` for x, y, z (1/s⁴ … 1/s)."""
    heading: np.ndarray
    """(2,): ``k_p`` (1/s²), ``k_d`` (1/s)."""
    gimbal: np.ndarray
    """(2,): ``k_φ``, ``k_θ`` (1/s)."""
    camera_roll: float = 30.0
    """``k_γ`` (1/s): the three-axis gimbal's camera roll joint."""
    camera_roll_planner_rate: float = 20.0
    """``k`` (1/s) of the three-axis gimbal's redundancy flow."""
    thrust_anti_windup: tuple[float, float] = (40.0, 400.0)
    """``(l₁ (1/s), l₂ (1/s²))`` of the compensator's anti-windup: ``s² + l₁ s + l₂ = ∏ (s − λ_i)``."""
    wind_observer: WindObserverGains | None = None
    """The wind observer's gains, or None without one."""


def feedback_coefficients_of(gains: ControllerGains) -> FeedbackCoefficients:
    """Returns the feedback coefficients of every channel; raises ParameterError naming a bad channel."""
    position = np.column_stack(
        [
            feedback_coefficients(gains.position_x_poles, 4, "position_x_poles"),
            feedback_coefficients(gains.position_y_poles, 4, "position_y_poles"),
            feedback_coefficients(gains.position_z_poles, 4, "position_z_poles"),
        ]
    )
    heading = feedback_coefficients(gains.heading_poles, 2, "heading_poles")
    gimbal = np.concatenate(
        [
            feedback_coefficients([gains.gimbal_roll_pole], 1, "gimbal_roll_pole"),
            feedback_coefficients([gains.gimbal_pitch_pole], 1, "gimbal_pitch_pole"),
        ]
    )
    camera_roll = feedback_coefficients([gains.camera_roll_pole], 1, "camera_roll_pole")
    rate = float(gains.camera_roll_planner_rate)
    if not (math.isfinite(rate) and rate > 0.0):
        raise ParameterError(f"controller 'camera_roll_planner_rate' must be positive (1/s), got {rate}")
    anti_windup = feedback_coefficients(gains.thrust_anti_windup_poles, 2, "thrust_anti_windup_poles")
    observer = wind_observer_gains(gains.wind_observer_poles) if len(gains.wind_observer_poles) else None
    return FeedbackCoefficients(position, heading, gimbal, float(camera_roll[0]), rate,
                                (float(anti_windup[1]), float(anti_windup[0])), observer)


def _angle_error(y: object, x: object, cos_angle: object, sin_angle: object) -> object:
    """Returns ``atan2(y, x) − angle`` wrapped to (−π, π], without branching (rad).

    ``atan2(y cos a − x sin a, x cos a + y sin a)``: the difference of the two
    angles as one atan2, which needs no sine or cosine of the first.
    """
    return np.arctan2(y * cos_angle - x * sin_angle, x * cos_angle + y * sin_angle)


def dfl_control(
    x_M: np.ndarray,
    chi: np.ndarray,
    reference: np.ndarray,
    params: MulticopterParams,
    coefficients: FeedbackCoefficients,
    camera_lever_arm_M: np.ndarray,
    external_v: np.ndarray | None = None,
    wind_estimate: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns ``(û, v, Δ_n)`` of the linearising control law. Scalar-generic.

    Stages, each a function of the previous ones' results, so that the fast
    mode can evaluate them as separate compiled systems (sharing the common
    subexpressions): the body attitude ``R_WM``, the aircraft camera's axes
    (:func:`aircraft_camera_axes`), :func:`dfl_intermediates`, :func:`dfl_outputs`.

    Args:
        x_M: multicopter state (15), see :class:`MulticopterGimbalPlant`.
        chi: compensator state ``[T (N), Ṫ (N/s)]``.
        reference: camera reference ``v_MC`` (25), see ``CameraReference``.
        params: the multicopter.
        coefficients: feedback coefficients (from :class:`ControllerGains`).
        camera_lever_arm_M: gimbal camera lever arm ``t_G`` (m, body).
        external_v: if given, the new input ``v`` (6) used instead of the
            tracking law: ``[p⁽⁴⁾* (m/s⁴, W), ḧ* (1/s²), φ̇_G*, θ̇_G* (rad/s)]``.
        wind_estimate: with drag, the air's estimated motion at the multicopter ``[ŵ, ŵ̇, ŵ̈]`` (9; m/s, m/s²,
            m/s³; W) from the wind observer (:mod:`~fwemu_drake.models.wind_observer`): the drag model then
            acts on ``v − ŵ`` and the law differentiates it with ``ŵ̇, ŵ̈``. None: still air.

    Returns:
        ``û = [T̈ (N/s²), τ (N·m, body), φ̇_G, θ̇_G (rad/s)]``; the commanded
        ``v`` (6, units as ``external_v``); and the decoupling matrix with
        scaled inputs, ``Δ_n = Δ̂ diag(m, Jxx/g, Jyy/g, Jzz, 1, 1)``, 6×6
        flattened row-major (dimensionless at hover: ``det Δ_n =
        (T/(m g))² b2·c2``).
    """
    R_WM = rotation_matrix_from_quaternion(x_M[QUATERNION]).reshape(-1)
    axes = aircraft_camera_axes(reference)
    intermediates = dfl_intermediates(x_M, chi, reference, R_WM, axes, params, coefficients, camera_lever_arm_M,
                                      external_v, wind_estimate)
    return dfl_outputs(x_M, chi, R_WM, intermediates, params, wind_estimate)


def aircraft_camera_axes(reference: np.ndarray) -> np.ndarray:
    """The aircraft camera's axes ``c_i = R_WA e_i`` and the derivatives of ``c2`` the heading needs. Scalar-generic.

    Returns ``[R_WA (row-major), ċ2, c̈2]`` (15, all in W) from ``q_WA``, ``ω_A``
    and ``ω̇_A`` of the reference: ``ċ2 = R_WA (ω_A × e2)``,
    ``c̈2 = R_WA (ω̇_A × e2 + ω_A × (ω_A × e2))``. Fast mode takes the same
    quantities from the derivatives of its ``R_WA`` polynomial instead.
    """
    R_WA = rotation_matrix_from_quaternion(reference[REF_QUATERNION])
    w_A, wdot_A = reference[REF_ANGULAR_VELOCITY], reference[REF_ANGULAR_ACCELERATION]
    w_x_e2 = cross(w_A, _E2)
    c2_dot = matvec(R_WA, w_x_e2)
    c2_ddot = matvec(R_WA, cross(wdot_A, _E2) + cross(w_A, w_x_e2))
    return np.concatenate([R_WA.reshape(-1), c2_dot, c2_ddot])


def dfl_intermediates(
    x_M: np.ndarray,
    chi: np.ndarray,
    reference: np.ndarray,
    R_WM: np.ndarray,
    camera_axes: np.ndarray,
    params: MulticopterParams,
    coefficients: FeedbackCoefficients,
    camera_lever_arm_M: np.ndarray,
    external_v: np.ndarray | None = None,
    wind_estimate: np.ndarray | None = None,
    drag_terms: np.ndarray | None = None,
) -> np.ndarray:
    """The commanded ``v`` and the heading terms (layout :data:`~fwemu_drake.layouts.DflIntermediates`). Scalar-generic.

    Reads the reference's camera position and its derivatives and ``ω_A``;
    the attitude comes as ``R_WM`` (9, row-major) and ``camera_axes``
    (:func:`aircraft_camera_axes`); ``wind_estimate`` as in :func:`dfl_control`.
    ``drag_terms``: with drag, :func:`~fwemu_drake.models.drag.drag_terms` at this state, computed elsewhere
    (fast mode's compiled drag stage); None computes them here.
    """
    p, v_W, w = x_M[POSITION], x_M[VELOCITY], x_M[ANGULAR_VELOCITY]
    roll, pitch = x_M[GIMBAL_ROLL], x_M[GIMBAL_PITCH]
    thrust, thrust_rate = chi[COMPENSATOR_THRUST], chi[COMPENSATOR_THRUST_RATE]
    R, R_WA = R_WM.reshape(3, 3), camera_axes[AXES_ROTATION].reshape(3, 3)
    b1 = R[:, 0]
    acceleration, jerk = _thrust_acceleration_and_jerk(R, w, thrust, thrust_rate, params)
    if drag_terms is not None:
        drag = drag_derivatives_of_terms(drag_terms)
    else:
        drag = drag_derivatives(R, v_W, w, acceleration, None, params, wind_estimate)
    if drag is not None:
        acceleration = acceleration + drag.acceleration_W
        jerk = jerk + drag.jerk_W

    # Position targets with the lever-arm compensation p_M* = p_AC − R t_G, its
    # first two derivatives from the current state (higher ones need ω̈: neglected).
    w_x_lever = cross(w, camera_lever_arm_M)
    p_target = reference[REF_POSITION] - matvec(R, camera_lever_arm_M)
    v_target = reference[REF_VELOCITY] - matvec(R, w_x_lever)
    a_target = reference[REF_ACCELERATION] - matvec(R, cross(w, w_x_lever))

    # Heading output h = b1 · c2 with the aircraft camera axes c_i = R_WA e_i, in body axes:
    # c2_M = Rᵀ c2, ċ2_M = Rᵀ ċ2, and of c̈2 only b1 · c̈2.
    w_A = reference[REF_ANGULAR_VELOCITY]
    c2 = matTvec(R, R_WA[:, 1])
    c2_dot = matTvec(R, camera_axes[AXES_C2_RATE])
    b1_c2_ddot = dot(b1, camera_axes[AXES_C2_ACCELERATION])
    w_x_e1 = np.array([0.0 * w[0], w[2], -w[1]])
    heading = c2[0]
    heading_rate = dot(w_x_e1, c2) + c2_dot[0]
    # ḧ = (ω×(ω×e1))·c2 + 2(ω×e1)·ċ2 + e1·c̈2 + ω̇_z (b2·c2) − ω̇_y (b3·c2), in body axes.
    drift = dot(cross(w, w_x_e1), c2) + 2.0 * dot(w_x_e1, c2_dot) + b1_c2_ddot

    if external_v is not None:
        v_cmd = np.asarray(external_v)
    else:
        # Gimbal targets from the relative attitude R_G* = R_WMᵀ R_WA (with h = 0, R_G* = Rx Ry):
        # its entries [2][1], [1][1] are c2_M[2], c2_M[1]; [0][2], [0][0] are b1·c3, b1·c1.
        cos_roll, sin_roll, cos_pitch, sin_pitch = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        w_relative = w_A - matTvec(gimbal_rotation_from_cos_sin(cos_roll, sin_roll, cos_pitch, sin_pitch), w)
        roll_error = _angle_error(c2[2], c2[1], cos_roll, sin_roll)
        pitch_error = _angle_error(dot(b1, R_WA[:, 2]), dot(b1, R_WA[:, 0]), cos_pitch, sin_pitch)
        k = coefficients.position
        snap_cmd = (
            reference[REF_SNAP]
            + k[3] * (reference[REF_JERK] - jerk)
            + k[2] * (a_target - acceleration)
            + k[1] * (v_target - v_W)
            + k[0] * (p_target - p)
        )
        heading_cmd = -coefficients.heading[1] * heading_rate - coefficients.heading[0] * heading
        roll_rate_cmd = (
            w_relative[0] * cos_pitch + w_relative[2] * sin_pitch
            + coefficients.gimbal[0] * roll_error
        )
        pitch_rate_cmd = w_relative[1] + coefficients.gimbal[1] * pitch_error
        v_cmd = np.concatenate([snap_cmd, [heading_cmd, roll_rate_cmd, pitch_rate_cmd]])
    return np.concatenate([v_cmd, [drift, c2[1], c2[2]]])


def dfl_outputs(
    x_M: np.ndarray, chi: np.ndarray, R_WM: np.ndarray, intermediates: np.ndarray, params: MulticopterParams,
    wind_estimate: np.ndarray | None = None, drag_terms: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(û, v, Δ_n)`` from the state, ``R_WM`` (9) and :func:`dfl_intermediates` (see :func:`dfl_control`, and
    there ``wind_estimate``; ``drag_terms`` as in :func:`dfl_intermediates`).
    Scalar-generic; float arguments may hold k samples in columns (``x_M`` (15, k), ``R_WM`` (9, k), …),
    which fast mode uses on its log."""
    m = params.mass_kg
    w = x_M[ANGULAR_VELOCITY]
    thrust, thrust_rate = chi[COMPENSATOR_THRUST], chi[COMPENSATOR_THRUST_RATE]
    samples = np.shape(thrust)  # () for one state, (k,) for k in columns
    J = np.asarray(params.inertia_diagonal_kg_m2, dtype=float).reshape(3, *(1,) * len(samples))
    R = np.asarray(R_WM).reshape(3, 3, *samples)
    v_cmd = intermediates[INTERMEDIATE_V]
    snap_cmd, heading_cmd = v_cmd[V_SNAP], v_cmd[V_HEADING]
    drift = intermediates[INTERMEDIATE_DRIFT]
    b2_c2, b3_c2 = intermediates[INTERMEDIATE_B2_C2], intermediates[INTERMEDIATE_B3_C2]
    # m Rᵀ s* − 2Ṫ (ω×e3) − T ω×(ω×e3) = (T ω̇_y, −T ω̇_x, T̈).
    w_x_e3 = np.array([w[1], -w[0], 0.0 * w[0]])
    body = matTvec(R, snap_cmd) * m - w_x_e3 * (2.0 * thrust_rate) - cross(w, w_x_e3) * thrust
    heading_rhs = heading_cmd - drift
    drag = None if drag_terms is None else drag_derivatives_of_terms(drag_terms)
    if drag is None and drag_coefficients(params) is not None:
        acceleration, jerk = _thrust_acceleration_and_jerk(R, w, thrust, thrust_rate, params)
        drag = drag_derivatives(R, x_M[VELOCITY], w, acceleration, jerk, params, wind_estimate)
    if drag is None:
        inverse_thrust = 1.0 / thrust
        wdot_y = body[0] * inverse_thrust
        wdot_x = -body[1] * inverse_thrust
        wdot_z = (heading_rhs + wdot_y * b3_c2) / b2_c2
        wdot = np.array([wdot_x, wdot_y, wdot_z])
        thrust_accel = body[2]
    else:
        # With drag, m Rᵀ ä_d = snap_body + M ω̇ couples ω̇ into every snap row: solve the rows x, y and the
        # heading for ω̇ (Cramer's rule), then the row z for T̈.
        body = body - drag.snap_body
        M = drag.coupling
        zero = 0.0 * thrust
        A = [[M[0][0], thrust + M[0][1], M[0][2]], [M[1][0] - thrust, M[1][1], M[1][2]], [zero, -b3_c2, b2_c2]]
        rhs = [body[0], body[1], heading_rhs]
        wdot = np.array(solve3(A, rhs))
        thrust_accel = body[2] - (M[2][0] * wdot[0] + M[2][1] * wdot[1] + M[2][2] * wdot[2])
    torque = wdot * J + cross(w, w * J)
    u_hat = np.concatenate([[thrust_accel], torque, v_cmd[V_GIMBAL_RATES]])
    return u_hat, np.asarray(v_cmd), scaled_decoupling_matrix(R_WM, thrust, b2_c2, b3_c2, params,
                                                              None if drag is None else drag.coupling)


def law_drag_terms(x_M: np.ndarray, chi: np.ndarray, R_WM: np.ndarray, params: MulticopterParams,
                   wind_estimate: np.ndarray | None = None) -> np.ndarray | None:
    """The drag's terms the law reads at the state (18, :func:`~fwemu_drake.models.drag.drag_terms`), as
    :func:`dfl_intermediates` and :func:`dfl_outputs` compute them when not given; None without drag.
    Scalar-generic; ``R_WM`` is 9 (row-major) and ``wind_estimate`` as in :func:`dfl_control`."""
    if drag_coefficients(params) is None:
        return None
    w, R = x_M[ANGULAR_VELOCITY], np.asarray(R_WM).reshape(3, 3)
    acceleration, jerk = _thrust_acceleration_and_jerk(R, w, chi[COMPENSATOR_THRUST], chi[COMPENSATOR_THRUST_RATE],
                                                       params)
    return drag_terms(drag_derivatives(R, x_M[VELOCITY], w, acceleration, jerk, params, wind_estimate))


def _thrust_acceleration_and_jerk(R: np.ndarray, w: np.ndarray, thrust: object, thrust_rate: object,
                                  params: MulticopterParams) -> tuple[np.ndarray, np.ndarray]:
    """The thrust's and gravity's part of ``v̇_WM`` and ``v̈_WM``: ``(T/m) b3 − g e3`` (m/s²) and
    ``(Ṫ b3 + T R (ω×e3))/m`` (m/s³), W. Scalar-generic; ``R`` (3, 3, k) with ``thrust`` (k,) for samples."""
    inverse_mass = 1.0 / params.mass_kg
    b3 = R[:, 2]
    w_x_e3 = np.array([w[1], -w[0], 0.0 * w[0]])
    gravity = np.array([0.0, 0.0, params.gravity_m_s2]).reshape(3, *(1,) * np.ndim(thrust))
    acceleration = b3 * (thrust * inverse_mass) - gravity
    jerk = (b3 * thrust_rate + matvec(R, w_x_e3) * thrust) * inverse_mass
    return acceleration, jerk


def scaled_decoupling_matrix(R_WM: np.ndarray, thrust: object, b2_c2: object, b3_c2: object,
                             params: MulticopterParams, drag_coupling: list | None = None) -> np.ndarray:
    """The decoupling matrix with scaled inputs ``Δ_n`` (36, row-major; see :func:`dfl_control`). Scalar-generic.

    Args:
        R_WM: the body attitude (9, row-major), or k of them in columns (9, k).
        thrust: ``T`` (N), a scalar or (k,).
        b2_c2, b3_c2: ``b2·c2``, ``b3·c2`` (:data:`~fwemu_drake.layouts.DflIntermediates`), scalars or (k,).
        drag_coupling: with drag, ``M`` of :class:`~fwemu_drake.models.drag.DragDerivatives` (N·s²): the
            position rows gain ``R M diag(1/g, 1/g, 1)/m`` in the torque columns.

    Returns:
        (36,), or (36, k) for k samples (fast mode computes it from its log after the run).
    """
    m, g = params.mass_kg, params.gravity_m_s2
    R = np.asarray(R_WM).reshape(3, 3, *np.shape(thrust))
    b1, b2, b3 = R[:, 0], R[:, 1], R[:, 2]
    zero = 0.0 * thrust
    scale = thrust * (1.0 / (m * g))
    torque_columns = [[-scale * b2[i], scale * b1[i], zero] for i in range(3)]
    if drag_coupling is not None:
        column_scale = (1.0 / (m * g), 1.0 / (m * g), 1.0 / m)
        for i in range(3):
            for j in range(3):
                RM = R[i, 0] * drag_coupling[0][j] + R[i, 1] * drag_coupling[1][j] + R[i, 2] * drag_coupling[2][j]
                torque_columns[i][j] = torque_columns[i][j] + RM * column_scale[j]
    decoupling = np.array(
        [[b3[i], *torque_columns[i], zero, zero] for i in range(3)]
        + [
            [zero, zero, -b3_c2 * (1.0 / g), b2_c2, zero, zero],
            [zero, zero, zero, zero, 1.0 + zero, zero],
            [zero, zero, zero, zero, zero, 1.0 + zero],
        ]
    )
    return decoupling.reshape(DECOUPLING_MATRIX_SIZE, *np.shape(thrust))


def linearising_outputs(x_M: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Returns the linearising outputs ``y = [p_WM (m), h = b1·c2, φ_G, θ_G (rad)]``. Scalar-generic.

    Args:
        x_M: multicopter state (15).
        reference: camera reference ``v_MC`` (25); only ``q_WA`` is used.
    """
    R = rotation_matrix_from_quaternion(x_M[QUATERNION])
    c2 = rotation_matrix_from_quaternion(reference[REF_QUATERNION])[:, 1]
    return np.concatenate([x_M[POSITION], [dot(R[:, 0], c2), x_M[GIMBAL_ROLL], x_M[GIMBAL_PITCH]]])
