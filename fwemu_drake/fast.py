"""The fast simulation mode: the same blocks evaluated in compiled code (issue 5).

This module owns ``simulation_mode: fast``. The aircraft and the multicopter
side (controller, compensator, plant) are turned into Drake
``SymbolicVectorSystem`` s from the blocks' own scalar-generic code
(``ToSymbolic`` of the plants, :func:`dfl_control` on Expressions), which
Drake evaluates in C++. The reference does not depend on the multicopter, so
it is computed once: the aircraft is simulated alone with the scenario's
integrator, the exact Taylor data of the camera (position to fourth order,
attitude quaternion to fourth order) is taken at knots every
``knot_period_s``, and degree-9 Hermite polynomials through them become Drake
``PiecewisePolynomial`` s that ``TrajectorySource`` s feed to the multicopter
side with their derivatives (:class:`ReferencePolynomials`, shareable across
a sweep). The state layout, metrics and files are those of python mode.
"""

import dataclasses
import math
import time

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput, Multiplexer, SymbolicVectorSystem, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from .dfl_controller import _coefficients
from .diagram import aircraft_initial_state, pilot_schedule
from .fixed_wing import FixedWingPlant, air_data
from .layouts import CAMERA_REFERENCE_SIZE
from .params import FixedWingParams, MulticopterParams
from .reference import FastCameraReference
from .rotation import matTvec, quaternion_product, rotation_matrix_from_quaternion
from .scenario import Scenario, aircraft_params, multicopter_params

HERMITE_ORDER = 4
"""Derivatives matched at both ends of every segment (degree 2·4 + 1 = 9)."""


def _hermite_matrix(h: float) -> np.ndarray:
    """Maps the Taylor coefficients at both ends of a segment of length h to the monomial coefficients.

    Solved in the scaled time ``s/h`` (a well-conditioned 10×10 system), then rescaled.
    """
    n = 2 * (HERMITE_ORDER + 1)
    A = np.zeros((n, n))
    for k in range(HERMITE_ORDER + 1):
        A[k, k] = 1.0  # P⁽ᵏ⁾(0)/k! = c_k
        for j in range(k, n):  # P⁽ᵏ⁾(1)/k! = Σ_j C(j, k) c_j in the scaled time
            A[HERMITE_ORDER + 1 + k, j] = math.comb(j, k)
    # Scaled data: the k-th Taylor coefficient times h^k; scaled result: c_j times h^j.
    powers = h ** np.arange(HERMITE_ORDER + 1)
    data_scale = np.concatenate([powers, powers])
    return np.diag(h ** -np.arange(n)) @ np.linalg.inv(A) @ np.diag(data_scale)


@dataclasses.dataclass
class ReferencePolynomials:
    """The aircraft camera's trajectory as piecewise polynomials (build once, share across a sweep)."""

    position: PiecewisePolynomial
    """``p_AC(t)`` (3), degree 9; its derivatives are exact up to the Hermite error."""
    quaternion: PiecewisePolynomial
    """``q_WA(t)`` (4), degree 9 (normalised by its consumers)."""
    knot_times: np.ndarray
    aircraft_times: np.ndarray
    """Times of the logged aircraft states (the scenario's log period)."""
    aircraft_states: np.ndarray
    """Aircraft states (13, k) from the same simulation."""
    build_time_s: float


def _quaternion_taylor(q: np.ndarray, w_coefficients: np.ndarray) -> np.ndarray:
    """Taylor coefficients (4, 5) of q(t) from q̇ = ½ q ⊗ ω with ω's coefficients (3, 4)."""
    from .jets import jets_from_coefficients

    coefficients = [[value] for value in q]
    for k in range(HERMITE_ORDER):
        jets_q = jets_from_coefficients(coefficients)
        jets_w = jets_from_coefficients(w_coefficients[:, : k + 1])
        rate = quaternion_product(jets_q, np.array([0.0 * jets_w[0], jets_w[0], jets_w[1], jets_w[2]]))
        for i in range(4):
            coefficients[i].append(0.5 * rate[i].c[k] / (k + 1))
    return np.array(coefficients)


def symbolic_aircraft_system(params: FixedWingParams, wind_W: np.ndarray) -> SymbolicVectorSystem:
    """The aircraft plant as a SymbolicVectorSystem (input ``u_A``, output the state)."""
    x = MakeVectorVariable(13, "xA")
    u = MakeVectorVariable(4, "uA")
    plant = FixedWingPlant(params).ToSymbolic()
    context = plant.CreateDefaultContext()
    context.SetContinuousState(np.array([Expression(v) for v in x]))
    plant.get_control_input_port().FixValue(context, np.array([Expression(v) for v in u]))
    plant.get_wind_velocity_input_port().FixValue(context, np.asarray(wind_W, dtype=float))
    with _quiet_symbolic():
        dynamics = plant.EvalTimeDerivatives(context).CopyToVector()
    return SymbolicVectorSystem(state=x, input=u, dynamics=dynamics, output=np.array([Expression(v) for v in x]))


def reference_from_polynomial_outputs(values: np.ndarray) -> np.ndarray:
    """Turns ``[p, ṗ, p̈, p⃛, p⁗, q, q̇, q̈]`` (27) into the reference ``v_MC`` (25). Scalar-generic.

    ``ω_A = 2 Im(q̄ ⊗ q̇)/|q|²`` and ``ω̇_A = 2 Im(q̄ ⊗ q̈)/|q|²`` (body axes).
    """
    q, q_dot, q_ddot = values[15:19], values[19:23], values[23:27]
    norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    conjugate = np.array([q[0], -q[1], -q[2], -q[3]])
    w = quaternion_product(conjugate, q_dot)[1:4] * (2.0 / norm2)
    w_dot = quaternion_product(conjugate, q_ddot)[1:4] * (2.0 / norm2)
    return np.concatenate([values[0:15], q * (1.0 / np.sqrt(norm2)), w, w_dot])


def _stateless(input: np.ndarray, output: np.ndarray) -> SymbolicVectorSystem:
    """A SymbolicVectorSystem y = f(u). Drake's SymbolicVectorSystem demands a state whenever a
    Diagram asks for time derivatives, so this one carries one constant dummy state (ẋ = 0)."""
    dummy = MakeVectorVariable(1, "unused")
    return SymbolicVectorSystem(state=dummy, input=input, dynamics=np.array([0.0 * Expression(dummy[0])]),
                                output=output)


def _variables(n: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    variables = MakeVectorVariable(n, name)
    return variables, np.array([Expression(v) for v in variables])


def _quiet_symbolic():
    """numpy's object ufuncs on Expressions leave the FPU 'invalid' flag set (no value is invalid)."""
    return np.errstate(invalid="ignore")


def symbolic_controller_stages(params: MulticopterParams, scenario: Scenario) -> list[SymbolicVectorSystem]:
    """The controller as three stateless SymbolicVectorSystems (:func:`dfl_rotations`,
    :func:`dfl_intermediates`, :func:`dfl_outputs`), each given only what it reads.

    Inputs: rotations ← ``[q_WM, q_WA]`` (8); intermediates ← ``[x_M, χ, ref, R_WM, R_WA]``
    (60); outputs ← ``[ω_M, χ, R_WM, intermediates]`` (23); the last outputs
    ``[û, v, Δ_n]`` (48). Splitting at the stage boundaries shares their results,
    where one expression tree would repeat them. The rotations take the
    quaternions as unit (the plants keep their norms at one to ~1e-12; the
    reference's is normalised), which removes the ``1/|q|²`` terms.
    """
    from .dfl_controller import DFL_INTERMEDIATE_NAMES, dfl_intermediates, dfl_outputs
    from .rotation import rotation_matrix_from_unit_quaternion

    coefficients = _coefficients(scenario.controller)
    lever = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    quaternions, equaternions = _variables(8, "q")
    x, ex = _variables(15, "x")
    chi, echi = _variables(2, "chi")
    ref, eref = _variables(CAMERA_REFERENCE_SIZE, "ref")
    rot, erot = _variables(18, "R")
    w, ew = _variables(3, "w")
    mid, emid = _variables(len(DFL_INTERMEDIATE_NAMES), "m")
    with _quiet_symbolic():
        # Stage 3 reads only ω_M of the state and R_WM of the rotations: zeros elsewhere.
        x_for_outputs = np.concatenate([np.zeros(10) * ew[0], ew, np.zeros(2) * ew[0]])
        rotations_for_outputs = np.concatenate([erot[0:9], np.zeros(9) * erot[0]])
        rotations = _stateless(quaternions, np.concatenate([
            rotation_matrix_from_unit_quaternion(equaternions[0:4]).reshape(-1),
            rotation_matrix_from_unit_quaternion(equaternions[4:8]).reshape(-1)]))
        intermediates = _stateless(np.concatenate([x, chi, ref, rot]),
                                   dfl_intermediates(ex, echi, eref, erot, params, coefficients, lever))
        outputs = _stateless(np.concatenate([w, chi, rot[0:9], mid]),
                             np.concatenate(dfl_outputs(x_for_outputs, echi, rotations_for_outputs, emid, params)))
    return [rotations, intermediates, outputs]


def symbolic_plant_systems(params: MulticopterParams, scenario: Scenario) -> tuple:
    """The compensator and the multicopter (with its camera pose) as SymbolicVectorSystems.

    Compensator: input ``T̈``, state and output ``χ``. Multicopter: input
    ``[T, τ, φ̇_G, θ̇_G]`` (6), state ``x_M``, output ``[x_M, camera pose]`` (22).
    Both from the blocks' own ``ToSymbolic()`` forms.
    """
    from .compensator import DynamicCompensator
    from .multicopter_gimbal import MulticopterGimbalPlant

    lever = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    chi, echi = _variables(2, "chi")
    u, eu = _variables(1, "Tddot")
    compensator = DynamicCompensator().ToSymbolic()
    context = compensator.CreateDefaultContext()
    context.SetContinuousState(echi)
    compensator.get_thrust_second_derivative_input_port().FixValue(context, eu)
    compensator_system = SymbolicVectorSystem(
        state=chi, input=u, dynamics=compensator.EvalTimeDerivatives(context).CopyToVector(), output=echi)
    x, ex = _variables(15, "x")
    inputs, einputs = _variables(6, "uM")
    plant = MulticopterGimbalPlant(params, camera_lever_arm_m=lever).ToSymbolic()
    context = plant.CreateDefaultContext()
    context.SetContinuousState(ex)
    plant.get_thrust_input_port().FixValue(context, einputs[0:1])
    plant.get_torque_input_port().FixValue(context, einputs[1:4])
    plant.get_gimbal_rate_input_port().FixValue(context, einputs[4:6])
    with _quiet_symbolic():
        multicopter_system = SymbolicVectorSystem(
            state=x, input=inputs, dynamics=plant.EvalTimeDerivatives(context).CopyToVector(),
            output=np.concatenate([ex, plant.get_camera_pose_output_port().Eval(context)]))
    return compensator_system, multicopter_system


def build_reference_polynomials(scenario: Scenario, knot_period_s: float = 0.1,
                                aircraft_accuracy: float = 1e-11) -> ReferencePolynomials:
    """Simulates the aircraft alone (compiled) and fits the camera polynomials.

    The aircraft is integrated by RK5 at ``aircraft_accuracy``, not by the
    scenario's integrator: Hermite data must lie on one smooth trajectory, and
    a fixed-step low-order trajectory's errors, divided by ``h⁴`` in the snap,
    would dominate. Knots every ``knot_period_s`` (a multiple of
    ``log_period_s``) carry the exact Taylor data of ``p_AC`` and ``q_WA`` to
    fourth order (the reference extractor's arithmetic); degree-9 Hermite
    segments join them.
    """
    start = time.perf_counter()
    params = aircraft_params(scenario)
    x_A0, trim = aircraft_initial_state(scenario, params)
    times, inputs = pilot_schedule(scenario, trim)
    wind = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
    builder = DiagramBuilder()
    pilot = builder.AddNamedSystem("pilot", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, inputs)))
    aircraft = builder.AddNamedSystem("fixed_wing", symbolic_aircraft_system(params, wind))
    builder.Connect(pilot.get_output_port(), aircraft.get_input_port())
    logger = LogVectorOutput(aircraft.get_output_port(), builder, publish_period=scenario.log_period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=aircraft_accuracy,
                                         max_step_size=scenario.log_period_s), simulator)
    aircraft.GetMyMutableContextFromRoot(simulator.get_mutable_context()).SetContinuousState(x_A0)
    min_airspeed = scenario.limits.min_airspeed_m_s
    stop: dict = {}

    def monitor(context):
        x = aircraft.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        airspeed = air_data(x[7:10] - matTvec(rotation_matrix_from_quaternion(x[3:7]), wind))[0]
        if not np.all(np.isfinite(x)) or airspeed < min_airspeed:
            stop["reason"] = (f"singular: aircraft airspeed fell to {airspeed:.3g} m/s (< limits.min_airspeed_m_s = "
                              f"{min_airspeed}; the aerodynamic model is singular at V = 0) at t = "
                              f"{context.get_time():.4f} s, while building the fast-mode reference")
            return EventStatus.Failed(diagram, stop["reason"])
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    try:
        simulator.AdvanceTo(scenario.duration_s)
    except RuntimeError as e:
        from .simulation import SimulationStopped

        t = simulator.get_context().get_time()
        raise SimulationStopped(stop.get("reason", f"the aircraft integrator failed at t = {t:.4f} s: {e}"), t) from None
    log = logger.FindLog(simulator.get_context())
    log_times, states = log.sample_times().copy(), log.data().copy()
    stride = max(1, int(round(knot_period_s / scenario.log_period_s)))
    knot_index = np.r_[np.arange(0, len(log_times), stride), len(log_times) - 1]
    knot_index = np.unique(knot_index)
    extractor = FastCameraReference(params, np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float))
    control = PiecewisePolynomial.ZeroOrderHold(times, inputs)
    position_data, quaternion_data = [], []
    for i in knot_index:
        x = states[:, i]
        u = control.value(log_times[i]).ravel()
        reference, w_coefficients = extractor.taylor_data(x, u, wind)
        factorials = np.array([1.0, 1.0, 2.0, 6.0, 24.0])
        position_data.append(reference[0:15].reshape(5, 3).T / factorials)
        quaternion_data.append(_quaternion_taylor(reference[15:19], w_coefficients))
    knots = log_times[knot_index]
    position = _hermite_piecewise(knots, position_data)
    quaternion = _hermite_piecewise(knots, quaternion_data)
    return ReferencePolynomials(position, quaternion, knots, log_times, states, time.perf_counter() - start)


def _hermite_piecewise(knots: np.ndarray, taylor: list[np.ndarray]) -> PiecewisePolynomial:
    """Degree-9 Hermite segments matching the Taylor coefficients (rows × 5) at every knot."""
    segments = []
    cache: dict[float, np.ndarray] = {}
    for k in range(len(knots) - 1):
        h = float(knots[k + 1] - knots[k])
        inverse = cache.setdefault(round(h, 12), _hermite_matrix(h))
        data = np.hstack([taylor[k], taylor[k + 1]])  # rows × 10
        coefficients = data @ inverse.T
        segments.append(np.array([[Polynomial(row)] for row in coefficients]))
    return PiecewisePolynomial(segments, list(knots))


@dataclasses.dataclass
class FastEmulation:
    """The fast-mode Diagram with its parts (what :func:`simulate_fast` needs)."""

    diagram: Diagram
    multicopter: SymbolicVectorSystem
    compensator: SymbolicVectorSystem
    controller_outputs: SymbolicVectorSystem
    reference: SymbolicVectorSystem
    loggers: dict
    scenario: Scenario
    multicopter_params: MulticopterParams
    aircraft_params: FixedWingParams
    polynomials: ReferencePolynomials


def build_fast_diagram(scenario: Scenario, polynomials: ReferencePolynomials | None = None,
                       knot_period_s: float = 0.1) -> FastEmulation:
    """Wires reference sources, controller stages, compensator and multicopter, all compiled.

    Args:
        scenario: the scenario.
        polynomials: the aircraft camera polynomials (built when omitted); pass
            the same object to every run of a sweep over multicopter settings.
    """
    polynomials = polynomials or build_reference_polynomials(scenario, knot_period_s)
    params = multicopter_params(scenario)
    builder = DiagramBuilder()
    position = builder.AddNamedSystem("reference_position", TrajectorySource(polynomials.position, 4))
    attitude = builder.AddNamedSystem("reference_attitude", TrajectorySource(polynomials.quaternion, 2))
    polynomial_mux = builder.AddSystem(Multiplexer([15, 12]))
    builder.Connect(position.get_output_port(), polynomial_mux.get_input_port(0))
    builder.Connect(attitude.get_output_port(), polynomial_mux.get_input_port(1))
    r, er = _variables(27, "r")
    with _quiet_symbolic():
        reference = builder.AddNamedSystem("reference_extractor",
                                           _stateless(r, reference_from_polynomial_outputs(er)))
    builder.Connect(polynomial_mux.get_output_port(), reference.get_input_port())
    rotations, intermediates, outputs = (builder.AddNamedSystem(name, system) for name, system in zip(
        ("controller_rotations", "controller_intermediates", "controller"),
        symbolic_controller_stages(params, scenario)))
    compensator, multicopter = (builder.AddNamedSystem(name, system) for name, system in zip(
        ("compensator", "multicopter"), symbolic_plant_systems(params, scenario)))
    state = builder.AddSystem(_Selector(22, [(0, 15)]))
    builder.Connect(multicopter.get_output_port(), state.get_input_port())

    def mux(sources, sizes, sink):
        m = builder.AddSystem(Multiplexer(sizes))
        for i, source in enumerate(sources):
            builder.Connect(source, m.get_input_port(i))
        builder.Connect(m.get_output_port(), sink)

    body_quaternion = builder.AddSystem(_Selector(22, [(3, 7)]))
    body_rates = builder.AddSystem(_Selector(22, [(10, 13)]))
    aircraft_quaternion = builder.AddSystem(_Selector(CAMERA_REFERENCE_SIZE, [(15, 19)]))
    body_rotation = builder.AddSystem(_Selector(18, [(0, 9)]))
    builder.Connect(multicopter.get_output_port(), body_quaternion.get_input_port())
    builder.Connect(multicopter.get_output_port(), body_rates.get_input_port())
    builder.Connect(reference.get_output_port(), aircraft_quaternion.get_input_port())
    builder.Connect(rotations.get_output_port(), body_rotation.get_input_port())
    mux([body_quaternion.get_output_port(), aircraft_quaternion.get_output_port()], [4, 4],
        rotations.get_input_port())
    mux([state.get_output_port(), compensator.get_output_port(), reference.get_output_port(),
         rotations.get_output_port()], [15, 2, 25, 18], intermediates.get_input_port())
    mux([body_rates.get_output_port(), compensator.get_output_port(), body_rotation.get_output_port(),
         intermediates.get_output_port()], [3, 2, 9, 9], outputs.get_input_port())
    # û = [T̈, τ, φ̇, θ̇]: T̈ to the compensator; [T, τ, φ̇, θ̇] to the multicopter.
    thrust_accel = builder.AddSystem(_Selector(48, [(0, 1)]))
    builder.Connect(outputs.get_output_port(), thrust_accel.get_input_port())
    builder.Connect(thrust_accel.get_output_port(), compensator.get_input_port())
    thrust = builder.AddSystem(_Selector(2, [(0, 1)]))
    builder.Connect(compensator.get_output_port(), thrust.get_input_port())
    body_inputs = builder.AddSystem(_Selector(48, [(1, 6)]))
    builder.Connect(outputs.get_output_port(), body_inputs.get_input_port())
    mux([thrust.get_output_port(), body_inputs.get_output_port()], [1, 5], multicopter.get_input_port())
    period = scenario.log_period_s
    loggers = {name: LogVectorOutput(port, builder, publish_period=period) for name, port in (
        ("multicopter", multicopter.get_output_port()), ("compensator_state", compensator.get_output_port()),
        ("controller", outputs.get_output_port()), ("reference", reference.get_output_port()))}
    diagram = builder.Build()
    diagram.set_name(f"emulation_{scenario.name}_fast")
    return FastEmulation(diagram, multicopter, compensator, outputs, reference, loggers, scenario, params,
                         aircraft_params(scenario), polynomials)


def _Selector(size: int, ranges: list[tuple[int, int]]):
    """A MatrixGain that picks index ranges ``[start, stop)`` of a vector (compiled, no feedthrough cost)."""
    from pydrake.systems.primitives import MatrixGain

    rows = [i for start, stop in ranges for i in range(start, stop)]
    D = np.zeros((len(rows), size))
    D[np.arange(len(rows)), rows] = 1.0
    return MatrixGain(D)


def fast_simulator(scenario: Scenario, polynomials: ReferencePolynomials | None = None):
    """Returns ``(Simulator, FastEmulation)`` for fast mode, started on the reference (SPEC §7).

    For sweeps (e.g. Drake's ``RandomSimulation``): build ``polynomials`` once with
    :func:`build_reference_polynomials` and pass them to every call.
    """
    from .diagram import start_on_reference

    emulation = build_fast_diagram(scenario, polynomials)
    fw_params, mc_params = emulation.aircraft_params, emulation.multicopter_params
    x_A0, trim = aircraft_initial_state(scenario, fw_params)
    _, inputs = pilot_schedule(scenario, trim)
    start = start_on_reference(scenario, fw_params, mc_params, x_A0, inputs[:, 0])
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    emulation.multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(start.multicopter)
    emulation.compensator.GetMyMutableContextFromRoot(context).SetContinuousState(start.compensator)
    return simulator, emulation


def camera_position_error_m(emulation: "FastEmulation", context) -> float:
    """``|p_MC − p_AC|`` (m) at the root ``context``'s time (``p_AC`` from the polynomial)."""
    output = emulation.multicopter.get_output_port().Eval(emulation.multicopter.GetMyContextFromRoot(context))
    return float(np.linalg.norm(output[15:18] - emulation.polynomials.position.value(context.get_time()).ravel()))


def simulate_fast(scenario: Scenario, *, progress: bool = False, polynomials: ReferencePolynomials | None = None):
    """Runs a scenario in fast mode; returns the same :class:`~fwemu_drake.simulation.RunResult` as python mode.

    The cost reported includes building the reference polynomials (unless
    ``polynomials`` is given, as in a sweep that shares them).

    Raises:
        SimulationStopped: as python mode, with the same limits.
    """
    from .diagram import pilot_schedule as schedule
    from .simulation import RunLog, finish_run, stop_reason

    wall_start = time.perf_counter()
    simulator, emulation = fast_simulator(scenario, polynomials)
    polynomials = emulation.polynomials
    fw_params, mc_params = emulation.aircraft_params, emulation.multicopter_params
    times, inputs = schedule(scenario, aircraft_initial_state(scenario, fw_params)[1])
    wind = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
    lever_A = np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float)
    context = simulator.get_mutable_context()
    state: dict = {}
    duration = scenario.duration_s
    next_report = [0.1]

    def monitor(root_context):
        t = root_context.get_time()
        output = emulation.multicopter.get_output_port().Eval(emulation.multicopter.GetMyContextFromRoot(root_context))
        chi = emulation.compensator.GetMyContextFromRoot(root_context).get_continuous_state_vector().CopyToVector()
        p_AC = polynomials.position.value(t).ravel()
        reason = stop_reason(scenario.limits, mc_params, output[:15], chi, output[15:18], p_AC, airspeed=None)
        if reason:
            state["reason"], state["time"] = f"{reason} at t = {t:.4f} s", t
            return EventStatus.Failed(emulation.diagram, state["reason"])
        if progress and t >= next_report[0] * duration:
            print(f"  {scenario.name} (fast): t = {t:6.2f} / {duration:g} s", flush=True)
            while next_report[0] * duration <= t:
                next_report[0] += 0.1
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except RuntimeError as e:
        if "reason" not in state:
            state["reason"], state["time"] = f"the integrator failed: {e}", context.get_time()
    wall = time.perf_counter() - wall_start
    logs = {name: logger.FindLog(context) for name, logger in emulation.loggers.items()}
    t = logs["multicopter"].sample_times().copy()
    k = len(t)
    controller = logs["controller"].data()
    x_A = polynomials.aircraft_states[:, :k]
    reference = logs["reference"].data().copy()
    # The camera error is measured against the aircraft itself, not its polynomial.
    for i in range(k):
        R_WA = rotation_matrix_from_quaternion(x_A[3:7, i])
        reference[0:3, i] = x_A[0:3, i] + R_WA @ lever_A
        reference[15:19, i] = x_A[3:7, i] / np.linalg.norm(x_A[3:7, i])
    control = PiecewisePolynomial.ZeroOrderHold(times, inputs)
    signals = {
        "aircraft_state": x_A,
        "aircraft_control": np.column_stack([control.value(ti).ravel() for ti in t]),
        "air_data": np.column_stack([np.array(air_data(x_A[7:10, i] - matTvec(
            rotation_matrix_from_quaternion(x_A[3:7, i]), wind))) for i in range(k)]),
        "reference": reference,
        "multicopter_state": logs["multicopter"].data()[0:15].copy(),
        "camera_pose": logs["multicopter"].data()[15:22].copy(),
        "compensator_state": logs["compensator_state"].data().copy(),
        "thrust_second_derivative": controller[0:1].copy(),
        "torque": controller[1:4].copy(),
        "gimbal_rate": controller[4:6].copy(),
        "commanded_v": controller[6:12].copy(),
        "decoupling_matrix": controller[12:48].copy(),
    }
    return finish_run(emulation, RunLog(t, signals), simulator, wall, state,
                      {"reference_build_time_s": polynomials.build_time_s, "simulation_mode": "fast"})
