"""The closed loop and the extended plant linearised by Drake: Brunovsky form and controllability.

This module owns the linear analysis users call from their own tests
(``docs/analysis.md``). Every point comes from a scenario or a given camera
reference; nothing of a particular manoeuvre is written here.

- :func:`brunovsky_check` — ``Linearize`` the closed loop of a scenario (the
  python-mode Diagram with ``v`` as input and the linearising outputs as
  output) at a time of its own flight: ``C A^k B`` is zero below each
  relative degree and the identity at it; :func:`brunovsky_check_at_reference`
  does the same under a constant camera reference (e.g. :func:`hover_reference`);
- :func:`controllability_analysis` — ``ControllabilityMatrix`` rank of the
  extended plant in minimal (tangent-space) attitude coordinates, at the
  multicopter's start on a camera reference.
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    ControllabilityMatrix,
    Demultiplexer,
    Linearize,
    LinearSystem,
    Multiplexer,
)

from ..layouts import (
    CAMERA_REFERENCE_SIZE,
    COMPENSATOR_STATE_SIZE,
    EXTENDED_INPUT_SIZE,
    MULTICOPTER_STATE_SIZE,
    QUATERNION,
    REF_POSITION,
    REF_QUATERNION,
    V_SIZE,
)
from ..models.camera_reference import camera_reference
from ..models.start import initial_state_on_reference
from ..models.params import MulticopterParams
from ..models.pilot_command import PilotCommand
from ..numerics.rotation import quaternion_about_y
from ..run.aircraft import fly_aircraft
from ..run.diagram import build_emulation_diagram, connect_multicopter_side
from ..scenario.resolve import ResolvedScenario
from ..systems import DflController, DynamicCompensator, LinearisingOutputs, MulticopterGimbalPlant

RELATIVE_DEGREE = (4, 4, 4, 2, 1, 1)
"""The extended system's vector relative degree ``r̂`` (position ×3, heading, gimbal roll, pitch)."""


@dataclasses.dataclass
class BrunovskyResult:
    """``C A^k B`` of the closed loop linearised from ``v`` to the linearising outputs."""

    point: str
    markov_parameters: list[np.ndarray]
    """``C A^k B`` for ``k = 0 … 3`` (6×6 each)."""
    max_deviation: float
    """Largest |entry − Brunovsky value| over all required entries."""
    passed: bool


def hover_reference(altitude_m: float = 10.0, camera_pitch_rad: float = 0.3) -> np.ndarray:
    """A camera reference ``v_MC`` (25) at rest: at ``(0, 0, altitude_m)``, pitched down by ``camera_pitch_rad``."""
    reference = np.zeros(CAMERA_REFERENCE_SIZE)
    reference[REF_POSITION] = [0.0, 0.0, altitude_m]
    reference[REF_QUATERNION] = quaternion_about_y(camera_pitch_rad)
    return reference


def _flight_at(resolved: ResolvedScenario, time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x_A, u_A, v_MC)`` of a scenario's aircraft at ``time_s`` (s) of its flight (flown by
    :func:`~fwemu_drake.run.aircraft.fly_aircraft` at accuracy 1e-10)."""
    x_A = fly_aircraft(resolved, [time_s])[:, 0]
    u_A = resolved.pilot_input_at(time_s)
    wind, wind_derivatives = resolved.aircraft_winds(time_s)
    reference = camera_reference(x_A, u_A, wind, resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m,
                                 wind_derivatives)
    return x_A, u_A, reference


def frozen_at(resolved: ResolvedScenario, time_s: float) -> ResolvedScenario:
    """The scenario frozen at ``time_s`` of its own flight, for linearisation.

    The aircraft at its state then (flown by :func:`~fwemu_drake.run.aircraft.fly_aircraft`
    at accuracy 1e-10), the pilot's input held at its value then, the
    multicopter started on the camera reference there (no offset).
    """
    x_A, u_A, reference = _flight_at(resolved, time_s)
    start = initial_state_on_reference(reference, resolved.multicopter, resolved.multicopter_camera_lever_arm_m)
    end = resolved.scenario.duration_s
    return dataclasses.replace(resolved, aircraft_initial_state=x_A,
                               pilot=PilotCommand.steps(np.array([0.0, end]), np.column_stack([u_A, u_A])), start=start)


def scenario_reference(resolved: ResolvedScenario, time_s: float) -> np.ndarray:
    """The camera reference ``v_MC`` (25) of a scenario's aircraft at ``time_s`` (s) of its flight."""
    return _flight_at(resolved, time_s)[2]


def _markov_check(point: str, linear: LinearSystem, tolerance: float) -> BrunovskyResult:
    A, B, C = linear.A(), linear.B(), linear.C()
    markov = [C @ np.linalg.matrix_power(A, k) @ B for k in range(max(RELATIVE_DEGREE))]
    deviation = 0.0
    for i, r in enumerate(RELATIVE_DEGREE):
        for k in range(r):
            target = np.eye(V_SIZE)[i] if k == r - 1 else np.zeros(V_SIZE)
            deviation = max(deviation, float(np.max(np.abs(markov[k][i] - target))))
    return BrunovskyResult(point, markov, deviation, deviation < tolerance)


def brunovsky_check(resolved: ResolvedScenario, time_s: float, tolerance: float = 1e-8) -> BrunovskyResult:
    """Linearises a scenario's closed loop from ``v`` to the linearising outputs and checks Brunovsky form.

    The python-mode Diagram (:func:`~fwemu_drake.run.diagram.build_emulation_diagram`
    with ``external_v=True``), the aircraft and its camera extractor inside it,
    at the scenario frozen at ``time_s`` (:func:`frozen_at`), so that the
    camera axis ``c2`` moves as it does in flight. ``tolerance``: on every
    entry of ``C A^k B`` (AutoDiffXd linearisation: exact up to rounding).

    Returns:
        The Markov parameters and whether ``C_i A^k B = 0`` for ``k < r_i − 1``
        and ``C_i A^{r_i−1} B = e_iᵀ`` for ``r̂ = [4, 4, 4, 2, 1, 1]``.
    """
    emulation = build_emulation_diagram(frozen_at(resolved, time_s), loggers=False, external_v=True)
    context = emulation.diagram.CreateDefaultContext()
    emulation.diagram.GetInputPort("v").FixValue(context, np.zeros(V_SIZE))
    linear = Linearize(emulation.diagram, context, equilibrium_check_tolerance=np.inf)
    return _markov_check(f"{resolved.scenario.name} at t = {time_s:g} s", linear, tolerance)


def brunovsky_check_at_reference(resolved: ResolvedScenario, reference: np.ndarray, point: str = "hover",
                                 tolerance: float = 1e-8) -> BrunovskyResult:
    """:func:`brunovsky_check` of a scenario's multicopter side (its vehicle, gains and gimbal lever arm) under
    a constant camera reference ``v_MC`` (25), the multicopter started on it.

    With :func:`hover_reference` the point is an equilibrium.
    """
    params, lever = resolved.multicopter, resolved.multicopter_camera_lever_arm_m
    builder = DiagramBuilder()
    controller = builder.AddNamedSystem("controller", DflController(params, resolved.scenario.controller, lever,
                                                                    external_v=True))
    start = initial_state_on_reference(reference, params, lever)
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator(*start.compensator))
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(params, lever,
                                                                               default_state=start.multicopter))
    outputs = builder.AddNamedSystem("linearising_outputs", LinearisingOutputs())
    source = builder.AddNamedSystem("reference", ConstantVectorSource(reference)).get_output_port()
    connect_multicopter_side(builder, source, controller, compensator, multicopter)
    builder.Connect(source, outputs.get_reference_input_port())
    builder.Connect(multicopter.get_state_output_port(), outputs.get_multicopter_state_input_port())
    builder.ExportInput(controller.get_v_input_port(), "v")
    builder.ExportOutput(outputs.get_y_output_port(), "y")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("v").FixValue(context, np.zeros(V_SIZE))
    return _markov_check(point, Linearize(diagram, context, equilibrium_check_tolerance=np.inf), tolerance)


def extended_plant_diagram(params: MulticopterParams) -> tuple[Diagram, MulticopterGimbalPlant, DynamicCompensator]:
    """The extended plant ``f̂_M`` as one Diagram with a single input ``û`` (6) and output ``x̂`` (17).

    ``û = [T̈, τ_φ, τ_θ, τ_ψ, φ̇_G, θ̇_G]`` is split by a Demultiplexer; the output
    is ``[x_M (15), T, Ṫ]``. Returns ``(diagram, multicopter, compensator)``.
    """
    builder = DiagramBuilder()
    demux = builder.AddNamedSystem("inputs", Demultiplexer([1, 3, 2]))
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator())
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(params))
    mux = builder.AddNamedSystem("extended_state", Multiplexer([MULTICOPTER_STATE_SIZE, COMPENSATOR_STATE_SIZE]))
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
    quaternion = slice(multicopter_offset + QUATERNION.start, multicopter_offset + QUATERNION.stop)
    basis = np.zeros((size, size - 1))
    basis[:quaternion.start, :quaternion.start] = np.eye(quaternion.start)
    basis[quaternion, quaternion.start:quaternion.start + 3] = Q
    basis[quaternion.stop:, quaternion.start + 3:] = np.eye(size - quaternion.stop)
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


def controllability_analysis(resolved: ResolvedScenario, reference: np.ndarray,
                             point: str = "hover") -> ControllabilityResult:
    """``Linearize`` a scenario's extended plant and rank ``ControllabilityMatrix`` in tangent coordinates.

    The point is the multicopter's start (with the scenario's vehicle and gimbal
    lever arm) on the camera reference ``reference`` (``v_MC``, 25: e.g.
    :func:`hover_reference`, an equilibrium, or :func:`scenario_reference` of
    the scenario at some time), with ``û = 0``.
    """
    params = resolved.multicopter
    diagram, multicopter, compensator = extended_plant_diagram(params)
    start = initial_state_on_reference(reference, params, resolved.multicopter_camera_lever_arm_m)
    context = diagram.CreateDefaultContext()
    multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(start.multicopter)
    compensator.GetMyMutableContextFromRoot(context).SetContinuousState(start.compensator)
    diagram.get_input_port(0).FixValue(context, np.zeros(EXTENDED_INPUT_SIZE))
    linear = Linearize(diagram, context, equilibrium_check_tolerance=np.inf)
    x_hat = context.get_continuous_state_vector().CopyToVector()
    offset = _state_offset(diagram, multicopter)
    q = start.multicopter[QUATERNION]
    T = tangent_basis(q / np.linalg.norm(q), offset, len(x_hat))
    T_pinv = np.linalg.pinv(T)
    A_m, B_m = T_pinv @ linear.A() @ T, T_pinv @ linear.B()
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
