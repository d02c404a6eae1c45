"""Structural analysis of the emulation, computed by Drake (paper §III–IV, issue 4).

This module owns the public analysis API, which users call from their own tests:

- :func:`relative_degree_analysis` — vector relative degree and decoupling
  matrix from symbolic Lie derivatives of the plants' ``ToSymbolic()`` forms,
  for the static multicopter-gimbal system and the extended system;
- :func:`rotational_input_map` — the map ``[φ̇_G, θ̇_G, ω_z] → ω_C`` and its
  determinant, derived symbolically;
- :func:`brunovsky_check` — ``Linearize`` the closed loop with ``v`` as input:
  ``C A^k B`` is zero below each relative degree and the identity at it;
- :func:`controllability_analysis` — ``ControllabilityMatrix`` rank of the
  extended plant in minimal (tangent-space) attitude coordinates, and the rank
  of the camera-pose output map ``J``;
- :func:`analyse` — all of it, as the dict that ``fwemu analyse`` prints.
"""

import dataclasses
import time

import numpy as np
from pydrake.symbolic import Evaluate, Expression, Jacobian, MakeVectorVariable, Variable
from pydrake.systems.framework import BasicVector_, DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import (
    ConstantVectorSource,
    ControllabilityMatrix,
    Demultiplexer,
    Linearize,
    LinearSystem,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from .compensator import DynamicCompensator
from .dfl_controller import DflController, initial_state_on_reference, linearising_outputs
from .diagram import connect_multicopter_side
from .fixed_wing import FixedWingPlant, trim_level_flight
from .layouts import CAMERA_REFERENCE_SIZE, MULTICOPTER_STATE_SIZE
from .multicopter_gimbal import MulticopterGimbalPlant
from .params import FixedWingParams, MulticopterParams, load_fixed_wing_params, load_multicopter_params
from .reference import ReferenceCameraExtractor, camera_reference
from .rotation import gimbal_rotation, rotation_matrix_from_quaternion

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
    return symbolic.EvalTimeDerivatives(context).CopyToVector()


def _heading_outputs(x_M: np.ndarray, c2: np.ndarray) -> np.ndarray:
    R = rotation_matrix_from_quaternion(x_M[3:7])
    return np.concatenate([x_M[0:3], [R[0][0] * c2[0] + R[1][0] * c2[1] + R[2][0] * c2[2], x_M[13], x_M[14]]])


def symbolic_static_model(params: MulticopterParams) -> SymbolicModel:
    """The multicopter-gimbal plant alone: inputs ``[T, τ_φ, τ_θ, τ_ψ, φ̇_G, θ̇_G]``, 15 states."""
    x = MakeVectorVariable(MULTICOPTER_STATE_SIZE, "x")
    u = MakeVectorVariable(6, "u")
    c2 = MakeVectorVariable(3, "c2")
    ex = np.array([Expression(v) for v in x])
    eu = np.array([Expression(v) for v in u])
    xdot = _symbolic_derivatives(MulticopterGimbalPlant(params), ex,
                                 {"thrust": eu[0:1], "torque": eu[1:4], "gimbal_rate": eu[4:6]})
    return _affine(x, u, xdot, _heading_outputs(ex, c2), c2)


def symbolic_extended_model(params: MulticopterParams) -> SymbolicModel:
    """Plant plus compensator, ``x̂ = [x_M, T, Ṫ]`` (17), inputs ``û = [T̈, τ, φ̇_G, θ̇_G]``."""
    x = MakeVectorVariable(MULTICOPTER_STATE_SIZE + 2, "x")
    u = MakeVectorVariable(6, "u")
    c2 = MakeVectorVariable(3, "c2")
    ex = np.array([Expression(v) for v in x])
    eu = np.array([Expression(v) for v in u])
    plant_dot = _symbolic_derivatives(MulticopterGimbalPlant(params), ex[:15],
                                      {"thrust": ex[15:16], "torque": eu[1:4], "gimbal_rate": eu[4:6]})
    compensator_dot = _symbolic_derivatives(DynamicCompensator(), ex[15:17],
                                            {"thrust_second_derivative": eu[0:1]})
    return _affine(x, u, np.concatenate([plant_dot, compensator_dot]), _heading_outputs(ex[:15], c2), c2)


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
    """Closed form ``det Δ̂ = T² (b2·c2) / (m³ Jxx Jyy Jzz)`` (units of the unscaled inputs)."""
    R = rotation_matrix_from_quaternion(x[3:7])
    J = params.inertia_diagonal_kg_m2
    return x[15] ** 2 * (R[:, 1] @ c2) / (params.mass_kg**3 * J[0] * J[1] * J[2])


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
    from pydrake.symbolic import Monomial, Polynomial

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
    own :func:`~fwemu_drake.rotation.gimbal_rotation` builds ``R_MC`` from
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


# ---------------------------------------------------------------------------
# Closed-loop linearisation: the Brunovsky form
# ---------------------------------------------------------------------------


@TemplateSystem.define("LinearisingOutputs_")
def LinearisingOutputs_(T):
    class Impl(LeafSystem_[T]):
        """The controller's linearising outputs, as a system for linearisation.

        .. pydrake_system::

            name: LinearisingOutputs
            input_ports:
            - multicopter_state
            - reference
            output_ports:
            - y

        - ``multicopter_state`` (15), ``reference`` (25): as :class:`DflController`.
        - ``y`` (6): ``[p_WM (m), b1·c2, φ_G, θ_G (rad)]``.
        """

        def _construct(self, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self.DeclareVectorOutputPort("y", 6, self._calc_y)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, converter=converter)

        def _calc_y(self, context, output: BasicVector_[T]):
            output.SetFromVector(linearising_outputs(self._state_port.Eval(context),
                                                     self._reference_port.Eval(context)))

    return Impl


LinearisingOutputs = LinearisingOutputs_[None]


@dataclasses.dataclass
class BrunovskyResult:
    """``C A^k B`` of the closed loop linearised from ``v`` to the linearising outputs."""

    point: str
    markov_parameters: list[np.ndarray]
    """``C A^k B`` for ``k = 0 … 3`` (6×6 each)."""
    max_deviation: float
    """Largest |entry − Brunovsky value| over all required entries."""
    passed: bool


def _closed_loop_for_linearisation(params: MulticopterParams, reference_source: str,
                                   aircraft: FixedWingParams | None, reference_value: np.ndarray | None,
                                   aircraft_control: np.ndarray | None, camera_lever_arm_A: np.ndarray):
    builder = DiagramBuilder()
    controller = builder.AddNamedSystem("controller", DflController(params, external_v=True))
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator())
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(params))
    outputs = builder.AddNamedSystem("linearising_outputs", LinearisingOutputs())
    if reference_source == "aircraft":
        fixed_wing = builder.AddNamedSystem("fixed_wing", FixedWingPlant(aircraft))
        pilot = builder.AddNamedSystem("pilot", ConstantVectorSource(aircraft_control))
        extractor = builder.AddNamedSystem("reference_extractor",
                                           ReferenceCameraExtractor(aircraft, camera_lever_arm_A))
        builder.Connect(pilot.get_output_port(), fixed_wing.get_control_input_port())
        builder.Connect(pilot.get_output_port(), extractor.get_aircraft_control_input_port())
        builder.Connect(fixed_wing.get_state_output_port(), extractor.get_aircraft_state_input_port())
        reference = extractor.get_reference_output_port()
    else:
        fixed_wing = None
        reference = builder.AddNamedSystem("reference", ConstantVectorSource(reference_value)).get_output_port()
    connect_multicopter_side(builder, reference, controller, compensator, multicopter)
    builder.Connect(reference, outputs.GetInputPort("reference"))
    builder.Connect(multicopter.get_state_output_port(), outputs.GetInputPort("multicopter_state"))
    builder.ExportInput(controller.get_v_input_port(), "v")
    builder.ExportOutput(outputs.GetOutputPort("y"), "y")
    diagram = builder.Build()
    return diagram, fixed_wing, multicopter, compensator


def brunovsky_check(point: str = "hover", params: MulticopterParams | None = None,
                    aircraft: FixedWingParams | None = None, loop_time_s: float = 5.0,
                    tolerance: float = 1e-8) -> BrunovskyResult:
    """Linearises the closed loop (controller with ``v`` input, compensator, plant) and checks Brunovsky form.

    Args:
        point: ``"hover"`` — a hovering multicopter under a fixed camera reference
            (an equilibrium); ``"loop"`` — the loop scenario at ``loop_time_s``,
            with the aircraft and the reference extractor inside the linearised
            system, so that the camera axis ``c2`` moves as it does in flight.
        tolerance: on every entry of ``C A^k B`` (AutoDiffXd linearisation: exact
            up to rounding).

    Returns:
        The Markov parameters and whether ``C_i A^k B = 0`` for ``k < r_i − 1`` and
        ``C_i A^{r_i−1} B = e_iᵀ`` for ``r̂ = [4, 4, 4, 2, 1, 1]``.
    """
    params = params or load_multicopter_params()
    aircraft = aircraft or load_fixed_wing_params()
    lever = np.array([1.0, 0.0, 0.3])
    if point == "hover":
        reference = np.zeros(CAMERA_REFERENCE_SIZE)
        reference[0:3] = [0.0, 0.0, 10.0]
        reference[15:19] = [np.cos(0.15), 0.0, np.sin(0.15), 0.0]  # camera pitched down 0.3 rad
        start = initial_state_on_reference(reference, params)
        diagram, fixed_wing, multicopter, compensator = _closed_loop_for_linearisation(
            params, "constant", None, reference, None, lever)
        x_A = None
    elif point == "loop":
        x_A, control = loop_aircraft_state(loop_time_s, aircraft)
        reference = camera_reference(x_A, control, np.zeros(3), aircraft, lever)
        start = initial_state_on_reference(reference, params)
        diagram, fixed_wing, multicopter, compensator = _closed_loop_for_linearisation(
            params, "aircraft", aircraft, None, control, lever)
    else:
        raise ValueError(f"point must be 'hover' or 'loop', got {point!r}")
    context = diagram.CreateDefaultContext()
    multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(start.multicopter)
    compensator.GetMyMutableContextFromRoot(context).SetContinuousState(start.compensator)
    if fixed_wing is not None:
        fixed_wing.GetMyMutableContextFromRoot(context).SetContinuousState(x_A)
    diagram.get_input_port(0).FixValue(context, np.zeros(6))
    linear = Linearize(diagram, context, equilibrium_check_tolerance=np.inf)
    return _markov_check(point, linear, tolerance)


def loop_aircraft_state(t: float, params: FixedWingParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The aircraft state of SPEC §8's loop at time ``t`` (s), and its constant input.

    Trimmed at δe = −0.05 at (0, 0, 200) m, then δe = −0.25 rad and F = 2000 N.
    """
    states, control = loop_aircraft_states([t], params)
    return states[0], control


def loop_aircraft_states(times, params: FixedWingParams | None = None,
                         accuracy: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """The loop's aircraft states (k, 13) at increasing ``times`` (s) of one integration at
    ``accuracy``, and its constant input (see :func:`loop_aircraft_state`)."""
    from pydrake.systems.analysis import Simulator

    params = params or load_fixed_wing_params()
    trim = trim_level_flight(params, elevator_rad=-0.05)
    control = np.array([2000.0, 0.0, -0.25, 0.0])
    plant = FixedWingPlant(params)
    context = plant.CreateDefaultContext()
    x0 = trim.state.copy()
    x0[2] = 200.0
    context.SetContinuousState(x0)
    plant.get_control_input_port().FixValue(context, control)
    simulator = Simulator(plant, context)
    simulator.get_mutable_integrator().set_target_accuracy(accuracy)
    states = []
    for t in times:
        simulator.AdvanceTo(t)
        states.append(context.get_continuous_state_vector().CopyToVector())
    return np.array(states), control


def _markov_check(point: str, linear: LinearSystem, tolerance: float) -> BrunovskyResult:
    A, B, C = linear.A(), linear.B(), linear.C()
    markov = [C @ np.linalg.matrix_power(A, k) @ B for k in range(4)]
    degrees = [4, 4, 4, 2, 1, 1]
    deviation = 0.0
    for i, r in enumerate(degrees):
        for k in range(r):
            target = np.eye(6)[i] if k == r - 1 else np.zeros(6)
            deviation = max(deviation, float(np.max(np.abs(markov[k][i] - target))))
    return BrunovskyResult(point, markov, deviation, deviation < tolerance)


# ---------------------------------------------------------------------------
# Controllability
# ---------------------------------------------------------------------------


def extended_plant_diagram(params: MulticopterParams | None = None):
    """The extended plant ``f̂_M`` as one Diagram with a single input ``û`` (6) and output ``x̂`` (17).

    ``û = [T̈, τ_φ, τ_θ, τ_ψ, φ̇_G, θ̇_G]`` is split by a Demultiplexer; the output
    is ``[x_M (15), T, Ṫ]``. Returns ``(diagram, multicopter, compensator)``.
    """
    from pydrake.systems.primitives import Multiplexer

    params = params or load_multicopter_params()
    builder = DiagramBuilder()
    demux = builder.AddNamedSystem("inputs", Demultiplexer([1, 3, 2]))
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator())
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(params))
    mux = builder.AddNamedSystem("extended_state", Multiplexer([MULTICOPTER_STATE_SIZE, 2]))
    builder.Connect(demux.get_output_port(0), compensator.get_thrust_second_derivative_input_port())
    builder.Connect(demux.get_output_port(1), multicopter.get_torque_input_port())
    builder.Connect(demux.get_output_port(2), multicopter.get_gimbal_rate_input_port())
    builder.Connect(compensator.get_thrust_output_port(), multicopter.get_thrust_input_port())
    builder.Connect(multicopter.get_state_output_port(), mux.get_input_port(0))
    builder.Connect(compensator.get_state_output_port(), mux.get_input_port(1))
    builder.ExportInput(demux.get_input_port(), "u_hat")
    builder.ExportOutput(mux.get_output_port(), "x_hat")
    diagram = builder.Build()
    diagram.set_name("extended_multicopter")
    return diagram, multicopter, compensator


def _state_offset(diagram, subsystem) -> int:
    """Index of ``subsystem``'s first continuous state in ``diagram``'s state vector."""
    offset = 0
    for system in diagram.GetSystems():
        if system is subsystem:
            return offset
        offset += system.num_continuous_states()
    raise ValueError(f"{subsystem.get_name()} is not in {diagram.get_name()}")


def tangent_basis(q: np.ndarray, multicopter_offset: int, size: int) -> np.ndarray:
    """Basis (size × size−1) of the state space with the quaternion's norm direction removed.

    The quaternion block ``δq = ½ q ⊗ (0, δθ)`` is replaced by the rotation
    vector ``δθ`` (3); every other coordinate is kept. The tangent space is
    invariant under the linearised dynamics (right multiplication by a pure
    quaternion is skew), so ``A_m = T⁺ A T``, ``B_m = T⁺ B`` are exact.
    """
    w, x, y, z = q
    # ½ q ⊗ (0, e_i) for i = x, y, z.
    Q = 0.5 * np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
    basis = np.zeros((size, size - 1))
    i = multicopter_offset
    basis[:i + 3, :i + 3] = np.eye(i + 3)
    basis[i + 3:i + 7, i + 3:i + 6] = Q
    basis[i + 7:, i + 6:] = np.eye(size - i - 7)
    return basis


@dataclasses.dataclass
class ControllabilityResult:
    """Controllability of the extended plant linearised at one point, in minimal coordinates."""

    point: str
    state_dimension: int
    minimal_dimension: int
    controllability_rank: int
    pbh_rank_min: int
    """min over the eigenvalues λ of A_m of rank [A_m − λI, B_m] (Hautus test)."""
    full_coordinates_rank: int
    """Rank in the 17 plain coordinates: one short, the quaternion's norm direction."""
    singular_values: np.ndarray


def controllability_analysis(point: str, params: MulticopterParams | None = None,
                             aircraft: FixedWingParams | None = None) -> ControllabilityResult:
    """``Linearize`` the extended plant and rank ``ControllabilityMatrix`` in tangent coordinates.

    Args:
        point: ``"hover"`` (an equilibrium) or ``"level_flight"`` (the state that
            matches the level-flight reference: 52.5 m/s, camera pitched by the
            trim α, gimbal pitch −α; an equilibrium up to the steady translation).
    """
    params = params or load_multicopter_params()
    diagram, multicopter, compensator = extended_plant_diagram(params)
    if point == "hover":
        reference = np.zeros(CAMERA_REFERENCE_SIZE)
        reference[0:3] = [0.0, 0.0, 10.0]
        reference[15] = 1.0
    elif point == "level_flight":
        aircraft = aircraft or load_fixed_wing_params()
        trim = trim_level_flight(aircraft, elevator_rad=-0.05)
        x_A = trim.state.copy()
        x_A[2] = 200.0
        reference = camera_reference(x_A, trim.control, np.zeros(3), aircraft, np.array([1.0, 0.0, 0.3]))
    else:
        raise ValueError(f"point must be 'hover' or 'level_flight', got {point!r}")
    start = initial_state_on_reference(reference, params)
    context = diagram.CreateDefaultContext()
    multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(start.multicopter)
    compensator.GetMyMutableContextFromRoot(context).SetContinuousState(start.compensator)
    diagram.get_input_port(0).FixValue(context, np.zeros(6))
    linear = Linearize(diagram, context, equilibrium_check_tolerance=np.inf)
    x_hat = context.get_continuous_state_vector().CopyToVector()
    offset = _state_offset(diagram, multicopter)
    T = tangent_basis(start.multicopter[3:7] / np.linalg.norm(start.multicopter[3:7]), offset, len(x_hat))
    T_pinv = np.linalg.pinv(T)
    A_m, B_m = T_pinv @ linear.A() @ T, T_pinv @ linear.B()
    # Rank is invariant under a time scaling (A/s) and input scaling: both keep A^k B well scaled.
    n = A_m.shape[0]
    rank, singular_values = _controllability_rank(A_m, B_m)
    full_rank, _ = _controllability_rank(linear.A(), linear.B())
    pbh = min(int(np.linalg.matrix_rank(np.hstack([A_m - lam * np.eye(n), B_m]), tol=1e-9))
              for lam in np.linalg.eigvals(A_m))
    return ControllabilityResult(point, len(x_hat), n, rank, pbh, full_rank, singular_values)


def _controllability_rank(A: np.ndarray, B: np.ndarray) -> tuple[int, np.ndarray]:
    """Rank of Drake's ``ControllabilityMatrix``, with time and input scaled so that ``A^k B`` stays O(1).

    Rank is invariant under both scalings (``A/s``, ``B/b``).
    """
    n, m = A.shape[0], B.shape[1]
    time_scale = max(1.0, np.linalg.norm(A, 2))
    system = LinearSystem(A / time_scale, B / np.linalg.norm(B, 2), np.eye(n), np.zeros((n, m)))
    singular_values = np.linalg.svd(ControllabilityMatrix(system), compute_uv=False)
    return int(np.sum(singular_values > 1e-10 * singular_values[0])), singular_values


# ---------------------------------------------------------------------------
# Everything, for `fwemu analyse`
# ---------------------------------------------------------------------------


def constructed_singular_states(params: MulticopterParams, rng: np.random.Generator) -> dict:
    """States on the singular set: zero thrust, and gimbal roll at 90° (b2·c2 = 0 on h = 0)."""
    x, c2 = random_extended_state(rng, params)
    zero_thrust = x.copy()
    zero_thrust[15] = 0.0
    R = rotation_matrix_from_quaternion(x[3:7])
    gimbal_singular = x.copy()
    gimbal_singular[13] = np.pi / 2
    return {"T = 0": (zero_thrust, c2), "cos φ_G = 0 (c2 = b3)": (gimbal_singular, R[:, 2])}


def analyse(samples: int = 50, seed: int = 0, params: MulticopterParams | None = None) -> dict:
    """Runs every analysis; returns a JSON-ready dict (see ``fwemu analyse``)."""
    start = time.perf_counter()
    params = params or load_multicopter_params()
    rng = np.random.default_rng(seed)
    states = [random_extended_state(rng, params) for _ in range(samples)]
    static = relative_degree_analysis(symbolic_static_model(params), [x[:15] for x, _ in states],
                                      [c for _, c in states])
    extended_model = symbolic_extended_model(params)
    extended = relative_degree_analysis(extended_model, [x for x, _ in states], [c for _, c in states])
    determinant_errors = [abs(np.linalg.det(D) / extended_decoupling_determinant(x, c, params) - 1.0)
                          for D, (x, c) in zip(extended.decoupling, states)]
    singular = constructed_singular_states(params, rng)
    singular_ranks = {name: relative_degree_analysis(extended_model, [x], [c]).decoupling_ranks[0]
                      for name, (x, c) in singular.items()}
    rotational = rotational_input_map()
    roll_samples = [x[13] for x, _ in states]
    camera_ranks = [int(np.linalg.matrix_rank(camera_output_map(x[13], x[14]))) for x, _ in states]
    camera_rank_singular = int(np.linalg.matrix_rank(camera_output_map(np.pi / 2, 0.3)))
    brunovsky = [brunovsky_check("hover", params), brunovsky_check("loop", params)]
    controllability = [controllability_analysis("hover", params), controllability_analysis("level_flight", params)]
    result = {
        "samples": samples,
        "static_relative_degree": static.relative_degree,
        "static_relative_degree_sum": int(sum(static.relative_degree)),
        "static_state_dimension": static.state_dimension,
        "static_degrees_of_freedom": static.degrees_of_freedom,
        "static_decoupling_rank": int(max(static.decoupling_ranks)),
        "static_decoupling_rank_min": int(min(static.decoupling_ranks)),
        "static_decoupling_singular_why": (
            "the position rows L_g L_f p = b3/m [1, 0, 0, 0, 0, 0] all lie in the thrust column: thrust "
            "is the only input in p̈, so the three position rows span one dimension and rank Δ = 4 < 6 "
            "at every state"),
        "paper_static_relative_degree": [2, 2, 2, 1, 1, 1],
        "paper_static_N": 14,
        "extended_relative_degree": extended.relative_degree,
        "extended_relative_degree_sum": int(sum(extended.relative_degree)),
        "extended_state_dimension": extended.state_dimension,
        "extended_degrees_of_freedom": extended.degrees_of_freedom,
        "extended_decoupling_rank": int(min(extended.decoupling_ranks)),
        "extended_decoupling_determinant": "T^2 (b2·c2) / (m^3 Jxx Jyy Jzz); on h = b1·c2 = 0, b2·c2 = cos(phi_G)",
        "extended_decoupling_determinant_max_relative_error": float(max(determinant_errors)),
        "extended_singular_set": "T = 0 or b2·c2 = 0 (cos(phi_G) = 0 on h = 0)",
        "extended_decoupling_rank_on_singular_set": singular_ranks,
        "rotational_map_determinant": rotational.determinant_text,
        "rotational_map": str(np.array([[str(e) for e in row] for row in rotational.matrix]).tolist()),
        "paper_rotational_map": rotational.paper_matrix_text,
        "paper_rotational_map_determinant": rotational.paper_determinant_text,
        "camera_output_map_rank": int(min(camera_ranks)),
        "camera_output_map_rank_at_cos_phi_zero": camera_rank_singular,
        "gimbal_roll_samples_deg": [float(np.degrees(min(roll_samples))), float(np.degrees(max(roll_samples)))],
        "brunovsky_check_passed": bool(all(b.passed for b in brunovsky)),
        "brunovsky": {b.point: {"passed": b.passed, "max_deviation": b.max_deviation} for b in brunovsky},
        "controllability_rank": int(min(c.controllability_rank for c in controllability)),
        "controllability": {c.point: {"state_dimension": c.state_dimension, "minimal_dimension": c.minimal_dimension,
                                      "rank": c.controllability_rank, "pbh_rank_min": c.pbh_rank_min,
                                      "rank_in_17_plain_coordinates": c.full_coordinates_rank,
                                      "smallest_scaled_singular_value": float(c.singular_values[-1])}
                            for c in controllability},
        "controllability_coordinates": "tangent space: the quaternion replaced by a rotation vector (16 of 17)",
    }
    result["analysis_time_s"] = time.perf_counter() - start
    return result


def format_report(result: dict) -> str:
    """Returns the readable table that ``fwemu analyse`` prints."""
    def ok(flag: bool) -> str:
        return "ok" if flag else "FAILED"

    rows = [
        ("static r (plant alone)", f"{result['static_relative_degree']}, Σ = {result['static_relative_degree_sum']} "
                                   f"vs {result['static_degrees_of_freedom']} DOF ({result['static_state_dimension']} states)"),
        ("  paper", f"{result['paper_static_relative_degree']}, N = {result['paper_static_N']}"),
        ("static decoupling rank", f"{result['static_decoupling_rank']} of 6 at all {result['samples']} states "
                                   "(singular everywhere)"),
        ("extended r̂ (with compensator)", f"{result['extended_relative_degree']}, Σ = "
                                          f"{result['extended_relative_degree_sum']} = N̂ = "
                                          f"{result['extended_degrees_of_freedom']} DOF "
                                          f"({result['extended_state_dimension']} states)"),
        ("extended decoupling rank", f"{result['extended_decoupling_rank']} of 6 at all {result['samples']} states"),
        ("det Δ̂", result["extended_decoupling_determinant"]),
        ("  closed form vs numeric", f"max relative error {result['extended_decoupling_determinant_max_relative_error']:.1e}"),
        ("singular set", result["extended_singular_set"]),
        ("  rank there", ", ".join(f"{k}: {v}" for k, v in result["extended_decoupling_rank_on_singular_set"].items())),
        ("rotational map det", f"{result['rotational_map_determinant']} (paper: {result['paper_rotational_map_determinant']})"),
        ("camera output map J rank", f"{result['camera_output_map_rank']} (at cos φ_G = 0: "
                                     f"{result['camera_output_map_rank_at_cos_phi_zero']})"),
        ("Brunovsky form", ", ".join(f"{k}: {ok(v['passed'])} (max dev {v['max_deviation']:.1e})"
                                     for k, v in result["brunovsky"].items())),
        ("controllability rank", ", ".join(f"{k}: {v['rank']} of {v['minimal_dimension']} (PBH {v['pbh_rank_min']};"
                                           f" {v['rank_in_17_plain_coordinates']} of 17 in plain coordinates)"
                                           for k, v in result["controllability"].items())),
        ("analysis time", f"{result['analysis_time_s']:.1f} s"),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
