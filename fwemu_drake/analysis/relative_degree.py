"""Relative degree, decoupling and the rotational input map, from Drake's symbolic engine.

This module owns the symbolic analysis users call from their own tests
(``docs/analysis.md``):

- :func:`relative_degree_analysis` — vector relative degree and decoupling
  matrix from symbolic Lie derivatives of the plants' ``ToSymbolic()`` forms,
  for the static multicopter-gimbal system (:func:`symbolic_static_model`)
  and the extended system (:func:`symbolic_extended_model`);
- :func:`extended_decoupling_determinant` — its closed form;
- :func:`rotational_input_map` — the map ``[φ̇_G, θ̇_G, ω_z] → ω_C`` and its
  determinant, derived symbolically; :func:`camera_output_map`.
"""

import dataclasses

import numpy as np
from pydrake.symbolic import Evaluate, Expression, Jacobian, MakeVectorVariable, Monomial, Polynomial, Variable

from ..layouts import (
    EXTENDED_COMPENSATOR,
    EXTENDED_INPUT_SIZE,
    EXTENDED_MULTICOPTER,
    EXTENDED_STATE_SIZE,
    EXTENDED_THRUST,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    INPUT_GIMBAL_RATE,
    INPUT_THRUST_ACCEL,
    INPUT_TORQUE,
    MULTICOPTER_STATE_SIZE,
    POSITION,
    QUATERNION,
    VELOCITY,
    ANGULAR_VELOCITY,
    THREE_AXIS_EXTENDED_COMPENSATOR,
    THREE_AXIS_EXTENDED_INPUT_SIZE,
    THREE_AXIS_EXTENDED_MULTICOPTER,
    THREE_AXIS_EXTENDED_STATE_SIZE,
    THREE_AXIS_EXTENDED_THRUST,
    THREE_AXIS_INPUT_GIMBAL_RATE,
)
from ..models.drag import drag_coefficients, drag_derivatives
from ..models.params import MulticopterParams
from ..numerics.rotation import gimbal_rotation, rotation_matrix_from_quaternion
from ..systems import DynamicCompensator, MulticopterGimbalPlant


OUTPUT_NAMES = ["p_x", "p_y", "p_z", "heading b1·c2", "gimbal roll", "gimbal pitch"]


# ---------------------------------------------------------------------------
# Symbolic models and Lie derivatives
# ---------------------------------------------------------------------------


@dataclasses.dataclass
class SymbolicModel:
    """An input-affine model ``ẋ = f(x) + g(x) u`` with outputs ``y = h(x)``, all symbolic."""

    x: np.ndarray
    """State variables."""
    u: np.ndarray
    """Input variables."""
    f: np.ndarray
    """Drift vector field (Expressions), ``ẋ`` at ``u = 0``."""
    g: np.ndarray
    """Input matrix (Expressions), ``∂ẋ/∂u``."""
    h: np.ndarray
    """Outputs (Expressions)."""
    parameters: np.ndarray
    """Symbolic constants in ``h``: the aircraft camera's y axis ``c2`` in W."""


def _symbolic_derivatives(system, state: np.ndarray, inputs: dict) -> np.ndarray:
    symbolic = system.ToSymbolic()
    context = symbolic.CreateDefaultContext()
    context.SetContinuousState(state)
    for name, value in inputs.items():
        symbolic.GetInputPort(name).FixValue(context, value)
    with _symbolic_products():
        return symbolic.EvalTimeDerivatives(context).CopyToVector()


def _heading_outputs(x_M: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """The linearising outputs ``[p_WM, b1·c2, φ_G, θ_G]`` with ``c2`` given as a vector (symbolic here)."""
    R = rotation_matrix_from_quaternion(x_M[QUATERNION])
    return np.concatenate([x_M[POSITION], [R[0][0] * c2[0] + R[1][0] * c2[1] + R[2][0] * c2[2],
                                           x_M[GIMBAL_ROLL], x_M[GIMBAL_PITCH]]])


def _symbols(state_size: int, input_size: int = EXTENDED_INPUT_SIZE
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State, input (6, or 7) and ``c2`` (3) variables, and the state's and input's Expressions."""
    x, u = MakeVectorVariable(state_size, "x"), MakeVectorVariable(input_size, "u")
    c2 = MakeVectorVariable(3, "c2")
    return x, u, c2, np.array([Expression(v) for v in x]), np.array([Expression(v) for v in u])


def symbolic_static_model(params: MulticopterParams) -> SymbolicModel:
    """The multicopter-gimbal plant alone: inputs ``[T, τ_φ, τ_θ, τ_ψ, φ̇_G, θ̇_G]``, 15 states."""
    x, u, c2, ex, eu = _symbols(MULTICOPTER_STATE_SIZE)
    xdot = _symbolic_derivatives(MulticopterGimbalPlant(params), ex,
                                 {"thrust": eu[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1], "torque": eu[INPUT_TORQUE],
                                  "gimbal_rate": eu[INPUT_GIMBAL_RATE]})
    return _affine(x, u, xdot, _heading_outputs(ex, c2), c2)


def symbolic_extended_model(params: MulticopterParams) -> SymbolicModel:
    """Plant plus compensator, ``x̂ = [x_M, T, Ṫ]`` (17), inputs ``û = [T̈, τ, φ̇_G, θ̇_G]``."""
    x, u, c2, ex, eu = _symbols(EXTENDED_STATE_SIZE)
    plant_dot = _symbolic_derivatives(MulticopterGimbalPlant(params), ex[EXTENDED_MULTICOPTER],
                                      {"thrust": ex[EXTENDED_THRUST:EXTENDED_THRUST + 1], "torque": eu[INPUT_TORQUE],
                                       "gimbal_rate": eu[INPUT_GIMBAL_RATE]})
    compensator_dot = _symbolic_derivatives(DynamicCompensator(), ex[EXTENDED_COMPENSATOR],
                                            {"thrust_second_derivative": eu[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1]})
    return _affine(x, u, np.concatenate([plant_dot, compensator_dot]), _heading_outputs(ex[EXTENDED_MULTICOPTER], c2),
                   c2)


def symbolic_three_axis_model(params: MulticopterParams) -> SymbolicModel:
    """The extended system with the three-axis gimbal, ``x̂ = [x_M (16), T, Ṫ]`` (18), inputs
    ``û = [T̈, τ, φ̇_G, θ̇_G, γ̇_G]``; outputs ``[p_WM, b1·p2, φ_G, θ_G, γ_G]`` with ``p2`` the virtual
    camera's y axis (the symbolic parameter, ``c2`` of the two-axis model)."""
    x, u, p2, ex, eu = _symbols(THREE_AXIS_EXTENDED_STATE_SIZE, THREE_AXIS_EXTENDED_INPUT_SIZE)
    x_M = ex[THREE_AXIS_EXTENDED_MULTICOPTER]
    plant_dot = _symbolic_derivatives(MulticopterGimbalPlant(params, gimbal="three_axis"), x_M,
                                      {"thrust": ex[THREE_AXIS_EXTENDED_THRUST:THREE_AXIS_EXTENDED_THRUST + 1],
                                       "torque": eu[INPUT_TORQUE], "gimbal_rate": eu[THREE_AXIS_INPUT_GIMBAL_RATE]})
    compensator_dot = _symbolic_derivatives(DynamicCompensator(), ex[THREE_AXIS_EXTENDED_COMPENSATOR],
                                            {"thrust_second_derivative": eu[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1]})
    outputs = np.concatenate([_heading_outputs(x_M, p2), [x_M[GIMBAL_CAMERA_ROLL]]])
    return _affine(x, u, np.concatenate([plant_dot, compensator_dot]), outputs, p2)


def three_axis_state(extended: np.ndarray, camera_roll: float) -> np.ndarray:
    """A three-axis extended state (18) from a two-axis one (17) and the camera roll ``γ_G`` (rad)."""
    return np.concatenate([extended[EXTENDED_MULTICOPTER], [camera_roll], extended[EXTENDED_COMPENSATOR]])


def _affine(x, u, xdot, h, parameters) -> SymbolicModel:
    zero = {v: 0.0 for v in u}
    # ẋ is affine in u; Drake's Jacobian leaves unsimplified terms like u·(0/x), so set u = 0 in g too.
    g = np.array([[e.Substitute(zero) for e in row] for row in Jacobian(xdot, u)])
    f = np.array([e.Substitute(zero) for e in xdot])
    return SymbolicModel(x, u, f, g, h, parameters)


def _symbolic_products():
    """numpy checks the FPU flags after an object-dtype dot; Drake's symbolic arithmetic leaves the
    'invalid' flag set internally though every result is a valid Expression. Silence that flag only."""
    return np.errstate(invalid="ignore")


def lie_derivative_row(model: SymbolicModel, output: Expression, order: int) -> tuple[np.ndarray, Expression]:
    """Returns ``(L_g L_f^order h, L_f^(order+1) h)`` for one output ``h`` given as ``L_f^order h``.

    Call it with ``output = h`` and ``order = 0``, then feed the second result back.
    """
    gradient = Jacobian(np.array([output]), model.x)
    with _symbolic_products():
        return np.dot(gradient, model.g)[0], np.dot(gradient, model.f)[0]


def _environment(model: SymbolicModel, x: np.ndarray, c2: np.ndarray) -> dict[Variable, float]:
    env = {v: float(value) for v, value in zip(model.x, x)}
    env.update({v: float(value) for v, value in zip(model.parameters, c2)})
    return env


@dataclasses.dataclass
class RelativeDegreeResult:
    """Vector relative degree and decoupling matrices of one model."""

    relative_degree: list[int]
    state_dimension: int
    degrees_of_freedom: int
    decoupling_ranks: list[int]
    """Rank of the decoupling matrix at each sampled state."""
    decoupling: list[np.ndarray]
    """The decoupling matrix at each sampled state (outputs × inputs)."""
    states: list[np.ndarray]
    c2: list[np.ndarray]


def random_extended_state(rng: np.random.Generator, params: MulticopterParams) -> tuple[np.ndarray, np.ndarray]:
    """A random non-singular extended state (17) and aircraft camera y axis ``c2`` with ``h = 0``.

    ``c2`` is chosen orthogonal to the body x axis, as on the controller's
    manifold, so that ``b2·c2 = cos φ_G`` is away from zero; ``T > 0``.
    """
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    R = rotation_matrix_from_quaternion(q)
    roll = rng.uniform(-1.2, 1.2)
    c2 = np.cos(roll) * R[:, 1] + np.sin(roll) * R[:, 2]
    x = np.concatenate([rng.normal(size=3) * 10, q, rng.normal(size=3) * 5, rng.normal(size=3),
                        [roll, rng.uniform(-1.3, 1.3)], [params.mass_kg * params.gravity_m_s2 * rng.uniform(0.3, 4),
                                                          rng.normal() * 50]])
    return x, c2


def relative_degree_analysis(model: SymbolicModel, states: list[np.ndarray], c2: list[np.ndarray],
                             max_order: int = 5, tolerance: float = 1e-9) -> RelativeDegreeResult:
    """Computes the vector relative degree and the decoupling matrix at sampled states.

    ``r_i`` is the least ``k`` with ``L_g L_f^{k−1} h_i ≠ 0`` at the sampled
    states (a generic relative degree: zero at every sample means zero as a
    function, with probability one). The decoupling matrix stacks the rows
    ``L_g L_f^{r_i−1} h_i``.
    """
    environments = [_environment(model, x, c) for x, c in zip(states, c2)]
    degrees, rows = [], []
    for h_i in model.h:
        current = h_i
        for k in range(max_order):
            row, current = lie_derivative_row(model, current, k)
            values = np.array([Evaluate(row.reshape(1, -1), env)[0] for env in environments])
            if np.max(np.abs(values)) > tolerance:
                degrees.append(k + 1)
                rows.append(values)
                break
        else:
            raise RuntimeError(f"no input appears in the first {max_order} derivatives of an output")
    decoupling = [np.array([rows[i][j] for i in range(len(degrees))]) for j in range(len(environments))]
    ranks = [int(np.linalg.matrix_rank(D, tol=1e-9 * max(1.0, np.abs(D).max()))) for D in decoupling]
    n = len(model.x)
    return RelativeDegreeResult(degrees, n, n - 1, ranks, decoupling, list(states), list(c2))


def extended_decoupling_determinant(x: np.ndarray, c2: np.ndarray, params: MulticopterParams) -> float:
    """Closed form of ``det Δ̂`` (units of the unscaled inputs).

    Without drag ``T² (b2·c2) / (m³ Jxx Jyy Jzz)``. With drag (``params.drag_model``) ``det A / (m³ Jxx Jyy
    Jzz)``, ``A = [[M₀₀, T + M₀₁, M₀₂], [M₁₀ − T, M₁₁, M₁₂], [0, −b3·c2, b2·c2]]`` with the drag's coupling
    ``M = [E u]× − E [u]×``, ``E = diag(d + c|u|)``, ``u = R_WMᵀ v_WM`` (:mod:`~fwemu_drake.models.drag`);
    where ``e_x = e_y`` it is ``(T + (e_x − e_z) u_z)² (b2·c2) / (m³ Jxx Jyy Jzz)``.

    ``x``: the extended state (17); ``c2``: the aircraft camera's y axis (W)."""
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    J = params.inertia_diagonal_kg_m2
    thrust = x[EXTENDED_THRUST]
    drag = drag_derivatives(R, x[VELOCITY], x[ANGULAR_VELOCITY], np.zeros(3), np.zeros(3), params)
    if drag is None:
        det = thrust**2 * (R[:, 1] @ c2)
    else:
        M = np.array(drag.coupling, dtype=float)
        det = np.linalg.det(np.array([[M[0, 0], thrust + M[0, 1], M[0, 2]], [M[1, 0] - thrust, M[1, 1], M[1, 2]],
                                      [0.0, -(R[:, 2] @ c2), R[:, 1] @ c2]]))
    return det / (params.mass_kg**3 * J[0] * J[1] * J[2])


# ---------------------------------------------------------------------------
# Rotational input map
# ---------------------------------------------------------------------------


@dataclasses.dataclass
class RotationalMapResult:
    """The map from ``[φ̇_G, θ̇_G, ω_z]`` to the camera's angular velocity (camera frame)."""

    matrix: np.ndarray
    """3×3 Expressions in ``phi_G, theta_G``."""
    determinant: Expression
    """Its determinant, simplified with ``sin² + cos² = 1``."""
    determinant_text: str
    paper_matrix_text: str
    paper_determinant_text: str


class _SymbolicAngle:
    """An angle given by the symbols of its cosine and sine, so that ``np.cos(angle)`` is a variable."""

    def __init__(self, name: str):
        self.c, self.s = Variable(f"cos_{name}"), Variable(f"sin_{name}")

    def cos(self) -> Expression:
        return Expression(self.c)

    def sin(self) -> Expression:
        return Expression(self.s)

    def rate_substitution(self, rate: Variable) -> dict:
        """``d/dt cos = −sin·rate``, ``d/dt sin = cos·rate``."""
        return {self.c: -Expression(self.s) * rate, self.s: Expression(self.c) * rate}


def _reduce_unit_circle(expression: Expression, angles: list[_SymbolicAngle]) -> Expression:
    """Expands a polynomial in the angles' cos/sin symbols and reduces it with ``sin² = 1 − cos²``."""
    polynomial = Polynomial(expression.Expand())
    for angle in angles:
        reduced = Polynomial()
        for monomial, coefficient in polynomial.monomial_to_coefficient_map().items():
            k = 0
            rest = Polynomial(coefficient)
            for variable, power in monomial.get_powers().items():
                if variable.EqualTo(angle.s):
                    k = power
                else:
                    rest = rest * Polynomial(Monomial(variable, power))
            one_minus_c2 = Polynomial(1.0 - Expression(angle.c) ** 2)
            term = rest
            for _ in range(k // 2):
                term = term * one_minus_c2
            if k % 2:
                term = term * Polynomial(Expression(angle.s))
            reduced = reduced + term
        polynomial = reduced
    return polynomial.ToExpression().Expand()


def rotational_input_map() -> RotationalMapResult:
    """Derives ``S`` with ``ω_C = S [φ̇_G, θ̇_G, ω_z]`` symbolically for ``R_MC = Rx(φ) Ry(θ)``.

    ``[ω_C]× = R_MCᵀ Ṙ_MC + R_MCᵀ [ω_M]× R_MC`` with ``ω_M = (0, 0, ω_z)``
    (the free yaw rate, which leaves the thrust direction alone). The project's
    own :func:`~fwemu_drake.numerics.rotation.gimbal_rotation` builds ``R_MC`` from
    cosine and sine symbols; the determinant is reduced on the unit circles.
    """
    roll, pitch = _SymbolicAngle("phi_G"), _SymbolicAngle("theta_G")
    roll_rate, pitch_rate, yaw_rate = Variable("phi_G_dot"), Variable("theta_G_dot"), Variable("omega_z")
    R = gimbal_rotation(roll, pitch)
    rates = {**roll.rate_substitution(roll_rate), **pitch.rate_substitution(pitch_rate)}
    R_dot = np.array([[sum(R[i][j].Differentiate(v) * rate for v, rate in rates.items()) for j in range(3)]
                      for i in range(3)])
    w_M = np.array([[0.0, -yaw_rate, 0.0], [yaw_rate, 0.0, 0.0], [0.0, 0.0, 0.0]], dtype=object)
    with _symbolic_products():
        skew = np.dot(R.T, R_dot) + np.dot(np.dot(R.T, w_M), R)
    w_C = np.array([skew[2][1], skew[0][2], skew[1][0]])
    S = Jacobian(w_C, [roll_rate, pitch_rate, yaw_rate])
    S = np.array([[_reduce_unit_circle(e, [roll, pitch]) for e in row] for row in S])
    det = (S[0][0] * (S[1][1] * S[2][2] - S[1][2] * S[2][1]) - S[0][1] * (S[1][0] * S[2][2] - S[1][2] * S[2][0])
           + S[0][2] * (S[1][0] * S[2][1] - S[1][1] * S[2][0]))
    det = _reduce_unit_circle(det, [roll, pitch])
    return RotationalMapResult(
        matrix=S, determinant=det, determinant_text=str(det).replace("cos_phi_G", "cos(phi_G)"),
        paper_matrix_text="[[1, 0, -sin(theta) cos(phi)], [0, 1, -sin(phi)], [0, 0, cos(theta) cos(phi)]]",
        paper_determinant_text="cos(phi_G) * cos(theta_G)")


def camera_output_map(roll: float, pitch: float) -> np.ndarray:
    """The paper's ``J = blockdiag(I₃, S(φ_G, θ_G))`` with the derived ``S`` (float)."""
    c_r, s_r, c_p, s_p = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    S = np.array([[c_p, 0.0, -c_r * s_p], [0.0, 1.0, s_r], [s_p, 0.0, c_r * c_p]])
    J = np.zeros((6, 6))
    J[:3, :3] = np.eye(3)
    J[3:, 3:] = S
    return J


def constructed_singular_states(params: MulticopterParams, rng: np.random.Generator) -> dict:
    """States on the singular set: zero thrust, and gimbal roll at 90° (b2·c2 = 0 on h = 0)."""
    x, c2 = random_extended_state(rng, params)
    zero_thrust = x.copy()
    zero_thrust[EXTENDED_THRUST] = 0.0
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    gimbal_singular = x.copy()
    gimbal_singular[GIMBAL_ROLL] = np.pi / 2
    states = {"T = 0": (zero_thrust, c2), "cos φ_G = 0 (c2 = b3)": (gimbal_singular, R[:, 2])}
    coefficients = drag_coefficients(params)
    if coefficients is not None:  # T + (e_xy − e_z) u_z = 0: the body's velocity along b3 that cancels T
        d, c = coefficients.rotor, coefficients.body
        if d[0] == d[1] and c[0] == c[1]:
            drag_singular = x.copy()
            u = R.T @ x[VELOCITY]
            speed = np.linalg.norm(u)
            delta = (d[0] + c[0] * speed) - (d[2] + c[2] * speed)
            if delta != 0.0:
                drag_singular[EXTENDED_THRUST] = -delta * u[2]
                if drag_singular[EXTENDED_THRUST] <= 0.0:  # keep T > 0: flip the body velocity's z
                    u[2] = -u[2]
                    drag_singular[VELOCITY] = R @ u
                    drag_singular[EXTENDED_THRUST] = -delta * u[2]
                states["T + (e_xy − e_z) u_z = 0 (drag)"] = (drag_singular, c2)
    return states


