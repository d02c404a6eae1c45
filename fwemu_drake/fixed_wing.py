"""The fixed-wing aircraft: Beard–McLain aerodynamics, plant, and trim solver.

This module owns the aircraft model of SPEC §2: the scalar-generic equations
(:func:`aerodynamic_force_moment`, :func:`fixed_wing_state_derivative`, which
run unchanged on float, AutoDiffXd, Expression and Taylor jets), the Drake
system :class:`FixedWingPlant`, and :func:`trim_level_flight`.

Aerodynamics are computed in FRD body axes, as in the book, from FLU inputs
mapped with ``diag(1, −1, −1)``; force and moment are mapped back the same
way. The aerodynamic model is singular at zero airspeed.
"""

import dataclasses

import numpy as np
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .layouts import (
    ANGULAR_VELOCITY,
    FIXED_WING_STATE_SIZE,
    QUATERNION,
    VELOCITY,
)
from .params import FixedWingParams, ParameterError, load_fixed_wing_params, validate_fixed_wing_params
from .rotation import cross, matTvec, matvec, quaternion_about_y, quaternion_rate, rotation_matrix_from_quaternion


def air_data(v_rel_A: np.ndarray) -> tuple[object, object, object]:
    """Returns airspeed V (m/s), angle of attack α and sideslip β (rad).

    Args:
        v_rel_A: air-relative velocity of the aircraft in body FLU axes (m/s).
    """
    u, v, w = v_rel_A[0], -v_rel_A[1], -v_rel_A[2]  # FRD components.
    airspeed = np.sqrt(u * u + v * v + w * w)
    alpha = np.arctan2(w, u)
    beta = np.arcsin(v / airspeed)
    return airspeed, alpha, beta


def air_data_of_state(x_A: np.ndarray, wind_W: np.ndarray, R_WA: np.ndarray | None = None) -> np.ndarray:
    """Returns ``[V (m/s), α, β (rad)]`` of an aircraft state (13) in a wind ``wind_W`` (m/s, W).

    :func:`air_data` of ``v_A − R_WAᵀ w``. Scalar-generic; states in columns
    (13, k) give (3, k). ``R_WA``: the state's attitude matrix, if the caller has it already.
    """
    if R_WA is None:
        R_WA = rotation_matrix_from_quaternion(x_A[QUATERNION])
    wind_A = R_WA[0] * wind_W[0] + R_WA[1] * wind_W[1] + R_WA[2] * wind_W[2]  # R_WAᵀ w, row by row
    return np.array(air_data(x_A[VELOCITY] - wind_A))


def aerodynamic_force_moment(
    v_rel_A: np.ndarray, w_A: np.ndarray, control: np.ndarray, params: FixedWingParams
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the aerodynamic force (N) and moment (N·m) in body FLU axes.

    Thrust is not included. Scalar-generic.

    Args:
        v_rel_A: air-relative velocity, body FLU (m/s).
        w_A: body angular velocity ``ω_A``, FLU (rad/s).
        control: ``u_A = [F, δa, δe, δr]`` (N, rad, rad, rad); F is unused here.
        params: the aircraft.
    """
    c = params.aero
    rho, S, b, chord = params.air_density_kg_m3, params.wing_area_m2, params.wingspan_m, params.mean_chord_m
    airspeed, alpha, beta = air_data(v_rel_A)
    p, q, r = w_A[0], -w_A[1], -w_A[2]  # FRD rates.
    aileron, elevator, rudder = control[1], control[2], control[3]
    qbar_S = 0.5 * rho * S * (v_rel_A[0] * v_rel_A[0] + v_rel_A[1] * v_rel_A[1] + v_rel_A[2] * v_rel_A[2])
    half_over_V = 0.5 / airspeed
    p_hat, q_hat, r_hat = p * b * half_over_V, q * chord * half_over_V, r * b * half_over_V
    lift = qbar_S * (c.C_L_0 + c.C_L_alpha * alpha + c.C_L_q * q_hat + c.C_L_delta_e * elevator)
    drag = qbar_S * (
        c.C_D_0 + c.C_D_alpha * alpha + c.C_D_p * p_hat + c.C_D_q * q_hat + c.C_D_delta_e * elevator
    )
    cos_alpha, sin_alpha = np.cos(alpha), np.sin(alpha)
    f_x = -cos_alpha * drag + sin_alpha * lift
    f_y = qbar_S * (
        c.C_Y_0 + c.C_Y_beta * beta + c.C_Y_p * p_hat + c.C_Y_r * r_hat
        + c.C_Y_delta_a * aileron + c.C_Y_delta_r * rudder
    )
    f_z = -sin_alpha * drag - cos_alpha * lift
    roll = qbar_S * b * (
        c.C_ell_0 + c.C_ell_beta * beta + c.C_ell_p * p_hat + c.C_ell_r * r_hat
        + c.C_ell_delta_a * aileron + c.C_ell_delta_r * rudder
    )
    pitch = qbar_S * chord * (c.C_m_0 + c.C_m_alpha * alpha + c.C_m_q * q_hat + c.C_m_delta_e * elevator)
    yaw = qbar_S * b * (
        c.C_n_0 + c.C_n_beta * beta + c.C_n_p * p_hat + c.C_n_r * r_hat
        + c.C_n_delta_a * aileron + c.C_n_delta_r * rudder
    )
    return np.array([f_x, -f_y, -f_z]), np.array([roll, -pitch, -yaw])


@dataclasses.dataclass(frozen=True)
class _RigidBodyConstants:
    """Derived float constants of the aircraft, computed once per system."""

    inertia: np.ndarray
    inverse_inertia: np.ndarray
    gravity_W: np.ndarray


def _rigid_body_constants(params: FixedWingParams) -> _RigidBodyConstants:
    J = params.inertia_matrix_kg_m2()
    return _RigidBodyConstants(J, np.linalg.inv(J), np.array([0.0, 0.0, -params.gravity_m_s2]))


def fixed_wing_state_derivative(
    x: np.ndarray,
    control: np.ndarray,
    wind_W: np.ndarray,
    params: FixedWingParams,
    constants: _RigidBodyConstants | None = None,
) -> np.ndarray:
    """Returns ``ẋ_A = f_A(x_A, u_A)``, the paper's Newton–Euler model (SPEC §2).

    Scalar-generic: runs on float, AutoDiffXd, Expression and Taylor jets.

    Args:
        x: aircraft state (13): ``p_WA`` (m), ``q_WA`` (any norm; its rotation is
            used), ``v_A`` body FLU (m/s), ``ω_A`` body FLU (rad/s).
        control: ``u_A = [F, δa, δe, δr]`` (N, rad).
        wind_W: wind velocity in W (m/s), held constant.
        params: the aircraft.
        constants: derived constants (computed from ``params`` when omitted).

    Returns:
        The 13 state derivatives.
    """
    k = constants or _rigid_body_constants(params)
    q, v, w = x[QUATERNION], x[VELOCITY], x[ANGULAR_VELOCITY]
    R_WA = rotation_matrix_from_quaternion(q)
    v_rel = v - matTvec(R_WA, wind_W)
    force, moment = aerodynamic_force_moment(v_rel, w, control, params)
    force = force + np.array([control[0], 0.0, 0.0])
    pdot = matvec(R_WA, v)
    qdot = quaternion_rate(q, w)
    vdot = -cross(w, v) + force * (1.0 / params.mass_kg) + matTvec(R_WA, k.gravity_W)
    wdot = matvec(k.inverse_inertia, moment - cross(w, matvec(k.inertia, w)))
    return np.concatenate([pdot, qdot, vdot, wdot])


@TemplateSystem.define("FixedWingPlant_")
def FixedWingPlant_(T):
    class Impl(LeafSystem_[T]):
        """The fixed-wing aircraft of SPEC §2 (Zivko Edge 540 by default).

        .. pydrake_system::

            name: FixedWingPlant
            input_ports:
            - control
            - wind_velocity (optional)
            output_ports:
            - state
            - air_data

        - ``control`` (4): ``u_A = [F, δa, δe, δr]``: thrust along body x (N),
          aileron, elevator, rudder (rad). Positive δe is trailing edge down
          (nose down); positive δa rolls right wing down (see README).
        - ``wind_velocity`` (3, optional): wind in W (m/s); zero when unconnected.
        - ``state`` (13): ``p_WA`` (m, W), ``q_WA`` (scalar first, unit norm on
          output), ``v_A`` (m/s, body FLU), ``ω_A`` (rad/s, body FLU).
        - ``air_data`` (3): airspeed V (m/s), angle of attack α, sideslip β (rad).

        ``default_state`` (13) is the state of a default context; by default the
        wings-level trim for δe = −0.05 rad at the origin, heading +x.
        """

        def _construct(self, params: FixedWingParams | None = None, default_state=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self._constants = _rigid_body_constants(self.params)
            if default_state is None:
                default_state = trim_level_flight(self.params, elevator_rad=-0.05).state
            self.default_state = np.array(default_state, dtype=float).reshape(FIXED_WING_STATE_SIZE)
            self._control_port = self.DeclareVectorInputPort("control", 4)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            state_index = self.DeclareContinuousState(BasicVector_[T](self.default_state), 0, 0,
                                                      FIXED_WING_STATE_SIZE)
            self._state_port = self.DeclareStateOutputPort("state", state_index)
            self._air_data_port = self.DeclareVectorOutputPort(
                "air_data", 3, self._calc_air_data, prerequisites_of_calc={self.all_state_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.default_state, converter=converter)

        def get_control_input_port(self):
            """Returns the ``control`` input port."""
            return self._control_port

        def get_wind_velocity_input_port(self):
            """Returns the optional ``wind_velocity`` input port."""
            return self._wind_port

        def get_state_output_port(self):
            """Returns the ``state`` output port."""
            return self._state_port

        def get_air_data_output_port(self):
            """Returns the ``air_data`` output port."""
            return self._air_data_port

        def _wind(self, context) -> np.ndarray:
            if self._wind_port.HasValue(context):
                return self._wind_port.Eval(context)
            return np.zeros(3)

        def _calc_air_data(self, context, output: BasicVector_[T]):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(air_data_of_state(x, self._wind(context)))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            xdot = fixed_wing_state_derivative(
                x, self._control_port.Eval(context), self._wind(context), self.params, self._constants
            )
            derivatives.get_mutable_vector().SetFromVector(xdot)

        def set_state(self, context, x: np.ndarray) -> None:
            """Sets the 13 aircraft states in ``context`` (see the ``state`` port)."""
            context.SetContinuousState(x)

    return Impl


FixedWingPlant = FixedWingPlant_[None]


@dataclasses.dataclass
class TrimPoint:
    """A wings-level, steady, straight and level flight condition."""

    speed_m_s: float
    alpha_rad: float
    thrust_N: float
    elevator_rad: float
    state: np.ndarray
    """Aircraft state (13) at ``p_WA = 0``, heading +x."""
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
    if (elevator_rad is None) == (speed_m_s is None):
        raise ParameterError("trim_level_flight needs exactly one of elevator_rad or speed_m_s")
    c = params.aero
    g, m, S, rho = params.gravity_m_s2, params.mass_kg, params.wing_area_m2, params.air_density_kg_m3
    constants = _rigid_body_constants(params)

    def residual(unknowns: np.ndarray) -> np.ndarray:
        if elevator_rad is not None:
            speed, alpha, thrust = unknowns
            elevator = elevator_rad + 0.0 * speed
        else:
            elevator, alpha, thrust = unknowns
            speed = speed_m_s + 0.0 * alpha
        x = _level_state(speed, alpha)
        control = np.array([thrust, 0.0 * thrust, elevator, 0.0 * thrust])
        xdot = fixed_wing_state_derivative(x, control, np.zeros(3), params, constants)
        return np.array([xdot[7], xdot[9], xdot[11]])

    # Start: pitch moment zero and lift = weight with the linear coefficients.
    if elevator_rad is not None:
        alpha0 = -(c.C_m_0 + c.C_m_delta_e * elevator_rad) / c.C_m_alpha
        C_L = c.C_L_0 + c.C_L_alpha * alpha0 + c.C_L_delta_e * elevator_rad
        if C_L <= 0.0:
            raise ParameterError(f"no level trim for elevator {elevator_rad} rad: lift coefficient {C_L:.4g} ≤ 0")
        z = np.array([np.sqrt(2.0 * m * g / (rho * S * C_L)), alpha0, 0.0])
    else:
        C_L = 2.0 * m * g / (rho * S * speed_m_s**2)
        # Solve C_m = 0 and C_L(α, δe) = C_L for α and δe (linear).
        A = np.array([[c.C_m_alpha, c.C_m_delta_e], [c.C_L_alpha, c.C_L_delta_e]])
        alpha0, elevator0 = np.linalg.solve(A, [-c.C_m_0, C_L - c.C_L_0])
        z = np.array([elevator0, alpha0, 0.0])
    z[2] = 0.5 * rho * S * (z[0] if elevator_rad is not None else speed_m_s) ** 2 * c.C_D_0
    for _ in range(max_iterations):
        r_ad = residual(InitializeAutoDiff(z).flatten())
        r = ExtractValue(r_ad).flatten()
        if np.max(np.abs(r)) < tolerance:
            break
        z = z - np.linalg.solve(ExtractGradient(r_ad), r)
    else:
        raise ParameterError(f"trim did not converge (residual {np.max(np.abs(r)):.3g} m/s²)")
    if elevator_rad is not None:
        speed, alpha, thrust = z
        elevator = elevator_rad
    else:
        elevator, alpha, thrust = z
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
