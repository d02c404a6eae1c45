"""The fixed-wing aircraft's rigid-body model and its trim (pure equations, no Drake system).

This module owns the aircraft's Newton–Euler dynamics around the loads of
:mod:`fwemu_drake.models.aerodynamics`: :func:`body_axes_rates` (the
accelerations in body axes, the one place where the loads meet the rigid
body), the second-order input actuators (:func:`actuator_accelerations`),
:func:`fixed_wing_state_derivative` (``ẋ_A = f_A(x_A, u_cmd)``, the plant's
dynamics), :func:`body_axes_flow` (the closed body-axes subsystem the camera
extractor expands in Taylor series) and :func:`trim_level_flight`. All are
scalar-generic. The model is documented in ``docs/model.md``.
"""

import dataclasses

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from ..layouts import (
    ACTUATED_BODY_AXES_STATE_SIZE,
    ACTUATED_FIXED_WING_STATE_SIZE,
    BODY_ACTUATOR_POSITION,
    BODY_ACTUATOR_RATE,
    BODY_ANGULAR_VELOCITY,
    BODY_AXES_STATE_SIZE,
    BODY_GRAVITY,
    BODY_VELOCITY,
    BODY_WIND,
    CONTROL_THRUST,
    FIXED_WING_STATE_SIZE,
    FW_ACTUATOR_POSITION,
    FW_ACTUATOR_RATE,
    FW_ANGULAR_VELOCITY,
    FW_QUATERNION,
    FW_VELOCITY,
    FixedWingState,
)
from ..numerics.rotation import (
    cross,
    matTvec,
    matvec,
    quaternion_about_x,
    quaternion_about_y,
    quaternion_product,
    quaternion_rate,
    rotation_matrix_from_quaternion,
)
from .aerodynamics import AeroTables, aero_tables, aerodynamic_force_moment
from .params import FixedWingParams, ParameterError, load_fixed_wing_params, validate_fixed_wing_params


@dataclasses.dataclass(frozen=True)
class FixedWingConstants:
    """An aircraft's parameters with the float constants derived from them (computed once per user)."""

    params: FixedWingParams
    tables: AeroTables
    """The aerodynamic coefficient tables (:func:`~fwemu_drake.models.aerodynamics.aero_tables`)."""
    inertia: np.ndarray
    """``J_A`` (3×3, kg·m², FLU)."""
    inverse_inertia: np.ndarray
    """``J_A⁻¹`` (1/(kg·m²))."""
    inverse_mass: float
    """``1/m`` (1/kg)."""
    gravity_W: np.ndarray
    """``g_W = (0, 0, −g)`` (m/s²)."""
    actuator_stiffness: np.ndarray | None = None
    """``ω_n²`` (4, 1/s²) of the input actuators, or None when the inputs act directly."""
    actuator_damping: np.ndarray | None = None
    """``2 ζ ω_n`` (4, 1/s) of the input actuators, or None."""

    @property
    def actuated(self) -> bool:
        """Whether the aircraft's inputs pass through its actuators (then its state has 21 entries)."""
        return self.actuator_stiffness is not None

    @property
    def state_size(self) -> int:
        """The aircraft's state size: 13, or 21 with the actuators' outputs and rates."""
        return ACTUATED_FIXED_WING_STATE_SIZE if self.actuated else FIXED_WING_STATE_SIZE

    @property
    def body_axes_size(self) -> int:
        """The size of the body-axes subsystem :func:`body_axes_flow` expands: 12, or 20 with actuators."""
        return ACTUATED_BODY_AXES_STATE_SIZE if self.actuated else BODY_AXES_STATE_SIZE


def fixed_wing_constants(params: FixedWingParams, actuators: bool = True) -> FixedWingConstants:
    """Returns the derived constants of an aircraft, with its input actuators (``params.actuators``) or,
    with ``actuators=False``, with inputs that act directly (the paper's model)."""
    J = params.inertia_matrix_kg_m2()
    stiffness = damping = None
    if actuators:
        frequency = np.asarray(params.actuators.natural_frequency_rad_s, dtype=float)
        stiffness = frequency**2
        damping = 2.0 * np.asarray(params.actuators.damping_ratio, dtype=float) * frequency
    return FixedWingConstants(params, aero_tables(params), J, np.linalg.inv(J), 1.0 / params.mass_kg,
                              np.array([0.0, 0.0, -params.gravity_m_s2]), stiffness, damping)


def actuator_accelerations(position: np.ndarray, rate: np.ndarray, command: np.ndarray,
                           constants: FixedWingConstants) -> np.ndarray:
    """Returns ``ü = ω_n² (u_cmd − u) − 2 ζ ω_n u̇`` of the four input actuators. Scalar-generic.

    Args:
        position: the actuators' outputs ``u_A = [F, δa, δe, δr]`` (N, rad).
        rate: their rates (N/s, rad/s).
        command: the pilot's command ``u_cmd`` (N, rad).
        constants: the aircraft, with actuators (:func:`fixed_wing_constants`).
    """
    return constants.actuator_stiffness * (command - position) - constants.actuator_damping * rate


def actuated_state(x_A: np.ndarray, control: np.ndarray) -> np.ndarray:
    """The actuated aircraft's state (21) at rest: the 13 rigid-body states, the actuators at ``control``
    (N, rad) and their rates zero."""
    return np.concatenate([x_A, control, 0.0 * np.asarray(control)])


def body_axes_rates(v_A: np.ndarray, w_A: np.ndarray, gravity_A: np.ndarray, wind_A: np.ndarray,
                    control: np.ndarray, constants: FixedWingConstants) -> tuple[np.ndarray, np.ndarray]:
    """Returns ``(v̇_A, ω̇_A)``: the aircraft's body-axes accelerations. Scalar-generic.

    ``v̇ = −ω × v + (F_aero + F e1)/m + g_A`` and ``ω̇ = J⁻¹(M_aero − ω × J ω)``,
    with the loads of :func:`~fwemu_drake.models.aerodynamics.aerodynamic_force_moment`
    at the air-relative velocity ``v − w_A``.

    Args:
        v_A: velocity, body FLU (m/s).
        w_A: angular velocity ``ω_A``, body FLU (rad/s).
        gravity_A: gravity ``R_WAᵀ g_W`` in body axes (m/s²).
        wind_A: wind ``R_WAᵀ w_W`` in body axes (m/s).
        control: ``u_A = [F, δa, δe, δr]`` (N, rad).
        constants: the aircraft (:func:`fixed_wing_constants`).
    """
    force, moment = aerodynamic_force_moment(v_A - wind_A, w_A, control, constants.tables)
    thrust = np.array([control[CONTROL_THRUST], 0.0, 0.0])
    vdot = (force + thrust) * constants.inverse_mass + gravity_A - cross(w_A, v_A)
    wdot = matvec(constants.inverse_inertia, moment - cross(w_A, matvec(constants.inertia, w_A)))
    return vdot, wdot


def fixed_wing_state_derivative(x: np.ndarray, command: np.ndarray, wind_W: np.ndarray,
                                constants: FixedWingConstants) -> np.ndarray:
    """Returns ``ẋ_A = f_A(x_A, u_cmd)``: Newton–Euler with quaternion kinematics. Scalar-generic.

    Args:
        x: aircraft state (13): ``p_WA`` (m), ``q_WA`` (any norm; its rotation is
            used), ``v_A`` body FLU (m/s), ``ω_A`` body FLU (rad/s); with actuators
            (21) then the actuators' outputs ``u_A`` (N, rad) and rates (N/s, rad/s).
        command: the pilot's ``[F, δa, δe, δr]`` (N, rad): the input ``u_A`` itself
            without actuators, the actuators' command with them.
        wind_W: wind velocity in W (m/s), held constant.
        constants: the aircraft (:func:`fixed_wing_constants`).

    Returns:
        The state derivatives (13 or 21).
    """
    q, v, w = x[FW_QUATERNION], x[FW_VELOCITY], x[FW_ANGULAR_VELOCITY]
    R_WA = rotation_matrix_from_quaternion(q)
    control = x[FW_ACTUATOR_POSITION] if constants.actuated else command
    vdot, wdot = body_axes_rates(v, w, matTvec(R_WA, constants.gravity_W), matTvec(R_WA, wind_W), control,
                                 constants)
    rigid = [matvec(R_WA, v), quaternion_rate(q, w), vdot, wdot]
    if not constants.actuated:
        return np.concatenate(rigid)
    rate = x[FW_ACTUATOR_RATE]
    return np.concatenate([*rigid, rate, actuator_accelerations(control, rate, command, constants)])


def body_axes_flow(z: np.ndarray, command: np.ndarray, constants: FixedWingConstants) -> np.ndarray:
    """Returns ``ż`` of the closed body-axes subsystem ``z = (v_A, ω_A, g_A, w_A)`` (12; with actuators 20:
    then their outputs ``u_A`` and rates). Scalar-generic.

    Gravity and a constant wind are fixed in W, so in body axes they turn with
    ``ġ_A = −ω × g_A`` and ``ẇ_A = −ω × w_A``; with :func:`body_axes_rates`
    (and the actuators, driven by the held ``command``) they close on
    themselves, and the attitude never enters. The camera extractor expands
    this flow (``docs/model.md``).
    """
    w = z[BODY_ANGULAR_VELOCITY]
    control = z[BODY_ACTUATOR_POSITION] if constants.actuated else command
    vdot, wdot = body_axes_rates(z[BODY_VELOCITY], w, z[BODY_GRAVITY], z[BODY_WIND], control, constants)
    rigid = [vdot, wdot, -cross(w, z[BODY_GRAVITY]), -cross(w, z[BODY_WIND])]
    if not constants.actuated:
        return np.concatenate(rigid)
    rate = z[BODY_ACTUATOR_RATE]
    return np.concatenate([*rigid, rate, actuator_accelerations(control, rate, command, constants)])


def _newton(residual, unknowns: np.ndarray, tolerance: float, max_iterations: int) -> tuple[np.ndarray, float]:
    """Newton's method on ``residual(unknowns) = 0`` with AutoDiffXd Jacobians; returns the last iterate
    and its largest residual (at or above ``tolerance`` if it did not converge)."""
    for _ in range(max_iterations):
        r_ad = residual(InitializeAutoDiff(unknowns).flatten())
        r = ExtractValue(r_ad).flatten()
        if np.max(np.abs(r)) < tolerance:
            return unknowns, float(np.max(np.abs(r)))
        unknowns = unknowns - np.linalg.solve(ExtractGradient(r_ad), r)
    return unknowns, float(np.max(np.abs(r)))


@dataclasses.dataclass
class TrimPoint:
    """A wings-level, steady, straight and level flight condition."""

    speed_m_s: float
    alpha_rad: float
    thrust_N: float
    elevator_rad: float
    state: np.ndarray
    """Aircraft state (13) at ``p_WA = 0``, heading +x (with actuators, :func:`actuated_state` of it and
    :attr:`control`)."""
    control: np.ndarray
    """``u_A = [F, 0, δe, 0]``."""


def _level_state(speed: object, alpha: object) -> np.ndarray:
    """Wings level, heading +x, flight path angle zero: pitch θ = α (FLU nose-up is −y)."""
    q = quaternion_about_y(-alpha)
    v = np.array([speed * np.cos(alpha), 0.0 * speed, -speed * np.sin(alpha)])
    return np.concatenate([np.zeros(3) * speed, q, v, np.zeros(3) * speed])


def trim_level_flight(
    params: FixedWingParams | None = None,
    *,
    elevator_rad: float | None = None,
    speed_m_s: float | None = None,
    tolerance: float = 1e-12,
    max_iterations: int = 50,
) -> TrimPoint:
    """Solves for wings-level steady straight and level flight.

    Give exactly one of ``elevator_rad`` (then speed, α, thrust are solved)
    or ``speed_m_s`` (then elevator, α, thrust are solved). Newton's method on
    the plant's own body accelerations ``(u̇, ẇ, q̇)``, with AutoDiffXd
    Jacobians; the start point comes from the linear pitch-moment balance.

    Returns:
        The trim point.

    Raises:
        ParameterError: both or neither given, or no trim exists (e.g. a
            pitch-moment balance that needs a negative lift or speed).
    """
    params = validate_fixed_wing_params(params or load_fixed_wing_params())
    constants = fixed_wing_constants(params, actuators=False)  # at rest, the actuators give their command
    if (elevator_rad is None) == (speed_m_s is None):
        raise ParameterError("trim_level_flight needs exactly one of elevator_rad or speed_m_s")
    c = params.aero
    g, m, S, rho = params.gravity_m_s2, params.mass_kg, params.wing_area_m2, params.air_density_kg_m3

    def residual(unknowns: np.ndarray) -> np.ndarray:
        if elevator_rad is not None:
            speed, alpha, thrust = unknowns
            elevator = elevator_rad + 0.0 * speed
        else:
            elevator, alpha, thrust = unknowns
            speed = speed_m_s + 0.0 * alpha
        x = _level_state(speed, alpha)
        control = np.array([thrust, 0.0 * thrust, elevator, 0.0 * thrust])
        xdot = fixed_wing_state_derivative(x, control, np.zeros(3), constants)
        rates = FixedWingState(xdot)  # the body accelerations u̇, ẇ and the pitch acceleration
        return np.array([rates.vx, rates.vz, rates.wy])

    # Start: pitch moment zero and lift = weight with the linear coefficients; thrust = parasite drag.
    if elevator_rad is not None:
        alpha0 = -(c.C_m_0 + c.C_m_delta_e * elevator_rad) / c.C_m_alpha
        C_L = c.C_L_0 + c.C_L_alpha * alpha0 + c.C_L_delta_e * elevator_rad
        if C_L <= 0.0:
            raise ParameterError(f"no level trim for elevator {elevator_rad} rad: lift coefficient {C_L:.4g} ≤ 0")
        speed0 = np.sqrt(2.0 * m * g / (rho * S * C_L))
        unknowns = np.array([speed0, alpha0, 0.5 * rho * S * speed0**2 * c.C_D_0])
    else:
        C_L = 2.0 * m * g / (rho * S * speed_m_s**2)
        # Solve C_m = 0 and C_L(α, δe) = C_L for α and δe (linear).
        A = np.array([[c.C_m_alpha, c.C_m_delta_e], [c.C_L_alpha, c.C_L_delta_e]])
        alpha0, elevator0 = np.linalg.solve(A, [-c.C_m_0, C_L - c.C_L_0])
        unknowns = np.array([elevator0, alpha0, 0.5 * rho * S * speed_m_s**2 * c.C_D_0])
    unknowns, remaining = _newton(residual, unknowns, tolerance, max_iterations)
    if remaining >= tolerance:
        raise ParameterError(f"trim did not converge (residual {remaining:.3g} m/s²)")
    if elevator_rad is not None:
        speed, alpha, thrust = unknowns
        elevator = elevator_rad
    else:
        elevator, alpha, thrust = unknowns
        speed = speed_m_s
    if speed <= 0.0 or thrust < 0.0:
        raise ParameterError(f"trim found a non-physical point: speed {speed:.4g} m/s, thrust {thrust:.4g} N")
    return TrimPoint(
        speed_m_s=float(speed),
        alpha_rad=float(alpha),
        thrust_N=float(thrust),
        elevator_rad=float(elevator),
        state=_level_state(float(speed), float(alpha)),
        control=np.array([thrust, 0.0, elevator, 0.0]),
    )


@dataclasses.dataclass
class TurnTrim:
    """A steady turn at constant speed, bank and flight-path angle: coordinated (no sideslip) where the rudder
    acts, else at the sideslip that balances the yaw moment with the rudder at 0."""

    speed_m_s: float
    bank_rad: float
    climb_angle_rad: float
    turn_rate_rad_s: float
    """``Ω`` about world z (positive: to the left, counterclockwise seen from above)."""
    alpha_rad: float
    pitch_rad: float
    """Nose-up pitch θ (rad; the attitude is ``Rz(ψ) Ry(−θ) Rx(φ)`` in FLU)."""
    state: np.ndarray
    """Aircraft state (13) at ``p_WA = 0``, heading +x, at the start of the turn."""
    control: np.ndarray
    """``u_A = [F, δa, δe, δr]`` (N, rad) that holds it."""
    sideslip_rad: float = 0.0
    """β (rad): 0 in a coordinated turn; solved for an aircraft without a rudder."""


def trim_steady_turn(params: FixedWingParams, speed_m_s: float, bank_rad: float, climb_angle_rad: float = 0.0,
                     tolerance: float = 1e-10, max_iterations: int = 50) -> TurnTrim:
    """Solves for a steady coordinated turn: speed, bank (positive: right wing down, a right turn) and
    flight-path angle given; α, pitch, turn rate and the four inputs solved, with no sideslip. An aircraft
    whose rudder has no effect (every ``δr`` coefficient 0, as a flying wing's) holds the rudder at 0 and
    turns at the sideslip β that is solved in its place.

    Newton's method with AutoDiffXd Jacobians on the plant's own body accelerations ``(v̇_A, ω̇_A) = 0``
    at the body rates of a turn about world z, ``ω_A = Ω R_WAᵀ e_z``, and the flight-path condition
    ``(R_WA v_A)_z = V sin γ``; from the coordinated-turn estimate ``Ω = −g tan φ / V``.

    Raises:
        ParameterError: no steady turn found (the residual did not converge).
    """
    params = validate_fixed_wing_params(params)
    constants = fixed_wing_constants(params, actuators=False)
    level = trim_level_flight(params, speed_m_s=speed_m_s)
    c = params.aero
    rudderless = c.C_Y_delta_r == 0.0 and c.C_ell_delta_r == 0.0 and c.C_n_delta_r == 0.0

    def pose(unknowns):
        alpha, pitch, rate = unknowns[0], unknowns[1], unknowns[2]
        beta = unknowns[6] if rudderless else 0.0 * alpha
        q = quaternion_product(quaternion_about_y(-pitch), quaternion_about_x(bank_rad + 0.0 * alpha))
        v = speed_m_s * np.array([np.cos(alpha) * np.cos(beta), -np.sin(beta), -np.sin(alpha) * np.cos(beta)])
        R = rotation_matrix_from_quaternion(q)
        w = matTvec(R, np.array([0.0 * rate, 0.0 * rate, rate]))
        return q, v, w, R

    def inputs(unknowns):
        return np.concatenate([unknowns[3:6], [0.0 * unknowns[6]]]) if rudderless else unknowns[3:]

    def residual(unknowns):
        q, v, w, R = pose(unknowns)
        control = inputs(unknowns)
        vdot, wdot = body_axes_rates(v, w, matTvec(R, constants.gravity_W), 0.0 * v, control, constants)
        climb = matvec(R, v)[2] - speed_m_s * np.sin(climb_angle_rad)
        return np.concatenate([vdot, wdot, [climb]])

    g = params.gravity_m_s2
    unknowns = np.array([level.alpha_rad / np.cos(bank_rad), level.alpha_rad + climb_angle_rad,
                         -g * np.tan(bank_rad) / speed_m_s, level.thrust_N / np.cos(bank_rad), 0.0,
                         level.elevator_rad, 0.0])
    unknowns, remaining = _newton(residual, unknowns, tolerance, max_iterations)
    if remaining >= tolerance:
        raise ParameterError(f"no steady turn at {speed_m_s} m/s and {bank_rad} rad of bank "
                             f"(residual {remaining:.3g})")
    q, v, w, _ = pose(unknowns)
    return TurnTrim(speed_m_s=float(speed_m_s), bank_rad=float(bank_rad), climb_angle_rad=float(climb_angle_rad),
                    turn_rate_rad_s=float(unknowns[2]), alpha_rad=float(unknowns[0]), pitch_rad=float(unknowns[1]),
                    state=np.concatenate([np.zeros(3), q, v, w]), control=np.asarray(inputs(unknowns), float),
                    sideslip_rad=float(unknowns[6]) if rudderless else 0.0)
