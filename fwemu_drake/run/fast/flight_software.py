"""The flight software compiled: fast mode's systems behind the same hold and predictor.

This module owns :func:`build_compiled_flight_software_diagram`, the flight software of a ``simulation_mode:
fast`` scenario as one Diagram with the exported ports of
:func:`~fwemu_drake.run.flight_software.build_flight_software_diagram`:

- the law's reference from fast mode's polynomials (:mod:`~fwemu_drake.run.fast.reference`: the aircraft's
  flight, integrated before the session, which the pilot's schedule fixes);
- the compiled law and its input map (:func:`~fwemu_drake.run.fast.compiled.symbolic_controller_law`,
  :func:`~fwemu_drake.run.fast.compiled.symbolic_input_map`) on ``[x_M, χ, R_WM]``;
- the compensator, :class:`~fwemu_drake.systems.command_hold.CommandHold` and
  :class:`~fwemu_drake.systems.latency_predictor.LatencyPredictor`, the predictor propagating with the
  multicopter's compiled dynamics.

Nothing is retyped: every expression is the model's. Its logged signals are the ones the compiled loop carries;
:func:`compiled_software_signals` completes them into the run's (the aircraft's from its polynomials).
"""

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, Multiplexer, PassThrough, SymbolicVectorSystem, TrajectorySource
from pydrake.trajectories import CompositeTrajectory

from ...layouts import (
    COMMAND_GIMBAL_RATE,
    COMMAND_PORTS,
    COMMAND_SIZE,
    COMMAND_THRUST,
    COMMAND_TORQUE,
    COMPENSATOR_STATE_SIZE,
    EXTENDED_INPUT_SIZE,
    FAST_MULTICOPTER_EXTENDED,
    FAST_MULTICOPTER_ROTATION,
    EXTENDED_COMPENSATOR,
    EXTENDED_MULTICOPTER,
    INTERMEDIATE_V,
    LAW_OUTPUT_INTERMEDIATES,
    MULTICOPTER_STATE_SIZE,
    QUATERNION,
)
from ...models.dfl import dfl_outputs
from ...models.sampled import thrust_only_command
from ...numerics.rotation import rotation_matrix_from_quaternion
from ...scenario.resolve import ResolvedScenario
from ...systems import CommandHold, DynamicCompensator, LatencyPredictor
from ..flight_software import FlightSoftwareDiagram, add_software_allocation
from ..stages import PythonWiring, rotors_saturate
from .compiled import (
    DragTermsStage,
    expression_variables,
    quiet_symbolic,
    stateless_system,
    symbolic_controller_law,
    symbolic_input_map,
    symbolic_plant_rates,
)
from .mode import aircraft_signals
from .reference import ReferencePolynomials, build_reference_polynomials, law_reference


def symbolic_software_side() -> SymbolicVectorSystem:
    """What the compiled law reads from the software: input the state read ``x_M`` (15) and the compensator's
    ``χ`` (2); output ``[x_M, χ, R(q)]`` (26, the extended multicopter's output layout; ``R(q)`` normalises the
    quaternion, as python mode's controller does)."""
    state, estate = expression_variables(MULTICOPTER_STATE_SIZE, "x")
    chi, echi = expression_variables(COMPENSATOR_STATE_SIZE, "c")
    with quiet_symbolic():
        rotation = rotation_matrix_from_quaternion(estate[QUATERNION]).reshape(-1)
        return stateless_system(np.concatenate([state, chi]), np.concatenate([estate, echi, rotation]))


class CompiledMulticopterDynamics:
    """A multicopter's ``ẋ_M(x_M, [T, τ, gimbal rates])`` in still air, compiled: the plant's ``ToSymbolic()``
    dynamics as one SymbolicVectorSystem (its output the state). The latency predictor calls it on floats
    with the nominal model; the compiled vehicle integrates it with the real one (``resolved.plant``)."""

    def __init__(self, resolved: ResolvedScenario, params=None):
        state, estate = expression_variables(MULTICOPTER_STATE_SIZE, "x")
        command, ecommand = expression_variables(COMMAND_SIZE, "u")
        with quiet_symbolic():
            dynamics = symbolic_plant_rates(params or resolved.multicopter, estate,
                                            ecommand[COMMAND_THRUST:COMMAND_THRUST + 1], ecommand[COMMAND_TORQUE],
                                            ecommand[COMMAND_GIMBAL_RATE])
            self.system = SymbolicVectorSystem(state=state, input=command, dynamics=dynamics, output=estate)
        self._context = self.system.CreateDefaultContext()
        self._input = self.system.get_input_port()

    def __call__(self, x_M: np.ndarray, command: np.ndarray) -> np.ndarray:
        self._context.SetContinuousState(x_M)
        self._input.FixValue(self._context, command)
        return self.system.EvalTimeDerivatives(self._context).CopyToVector()


def build_compiled_flight_software_diagram(resolved: ResolvedScenario, max_state_age_s: float,
                                           polynomials: ReferencePolynomials | None = None) -> FlightSoftwareDiagram:
    """Builds the compiled flight software of a sampled fast-mode scenario (see the module).

    Args:
        resolved: the resolved scenario (``controller.rate_hz`` set).
        max_state_age_s: the oldest state (s) the software takes (the predictor's longest horizon).
        polynomials: the aircraft's reference polynomials (built here when omitted).
    """
    gains = resolved.scenario.controller
    period = 1.0 / gains.rate_hz
    polynomials = polynomials or build_reference_polynomials(resolved)
    builder = DiagramBuilder()
    add, connect = builder.AddNamedSystem, builder.Connect
    source = add("reference", TrajectorySource(CompositeTrajectory(
        law_reference(polynomials.values, resolved.feedback).bezier_curves())))
    state_in = add("measured_state", PassThrough(MULTICOPTER_STATE_SIZE))
    time_in = add("state_time", PassThrough(1))
    builder.ExportInput(state_in.get_input_port(), "measured_state")
    builder.ExportInput(time_in.get_input_port(), "state_time")
    compensator = add("compensator", DynamicCompensator(
        *resolved.start.compensator,
        anti_windup_gains=resolved.feedback.thrust_anti_windup if rotors_saturate(resolved) else None))
    hold = add("command_hold", CommandHold(period, gains.hold, resolved.start.compensator[0], clocked=False))
    sensed = state_in.get_output_port()
    blocks = {"compensator": compensator, "command_hold": hold}
    if rotors_saturate(resolved):
        add_software_allocation(PythonWiring(builder, resolved, blocks, None, None, hold.get_thrust_output_port(),
                                             hold.get_torque_output_port()))
    if gains.predict_latency and max_state_age_s > 0.0:
        predictor = blocks["latency_predictor"] = add("latency_predictor", LatencyPredictor(
            resolved.multicopter, period, max_state_age_s,
            thrust_only_command(resolved.start.compensator[0]), clocked=False,
            derivative=CompiledMulticopterDynamics(resolved)))
        connect(sensed, predictor.get_delayed_state_input_port())
        connect(time_in.get_output_port(), predictor.get_state_time_input_port())
        for name in COMMAND_PORTS:
            connect(hold.GetOutputPort(name), predictor.GetInputPort(name))
        sensed = predictor.get_state_output_port()
    side = add("side", symbolic_software_side())
    side_in = builder.AddSystem(Multiplexer([MULTICOPTER_STATE_SIZE, COMPENSATOR_STATE_SIZE]))
    connect(sensed, side_in.get_input_port(0))
    connect(compensator.get_state_output_port(), side_in.get_input_port(1))
    connect(side_in.get_output_port(), side.get_input_port())
    extra = []
    logged = {"side": side.get_output_port()}
    if resolved.has_drag:
        drag = blocks["drag_stage"] = add("drag_terms", DragTermsStage(resolved))
        connect(side.get_output_port(), drag.get_input_port())
        extra.append(drag.get_output_port())
        logged["drag_terms"] = drag.get_output_port()
    law = add("controller", symbolic_controller_law(resolved))
    input_map = add("input_map", symbolic_input_map(resolved))
    for system, first in ((law, source.get_output_port()), (input_map, law.get_output_port())):
        ports = [side.get_output_port(), first, *extra]
        mux = builder.AddSystem(Multiplexer([port.size() for port in ports]))
        for i, port in enumerate(ports):
            connect(port, mux.get_input_port(i))
        connect(mux.get_output_port(), system.get_input_port())
    commands = builder.AddSystem(Demultiplexer([1, 3, EXTENDED_INPUT_SIZE - 4]))  # [T̈, τ, gimbal rates]
    connect(input_map.get_output_port(), commands.get_input_port())
    for i, name in enumerate(("thrust_second_derivative", "torque", "gimbal_rate")):
        connect(commands.get_output_port(i), hold.GetInputPort(name))
    connect(compensator.get_state_output_port(), hold.get_compensator_state_input_port())
    connect(hold.get_thrust_second_derivative_output_port(), compensator.get_thrust_second_derivative_input_port())
    for name in COMMAND_PORTS:
        builder.ExportOutput(hold.GetOutputPort(name), name)
    logged.update({"controller": law.get_output_port(), "compensator_state": compensator.get_state_output_port(),
                   **{name: hold.GetOutputPort(name) for name in ("thrust_second_derivative", "torque",
                                                                 "gimbal_rate")}})
    diagram = builder.Build()
    diagram.set_name(f"flight_software_{resolved.scenario.name}_compiled")
    blocks.update(controller=law, input_map=input_map, reference=source)

    def complete(t: np.ndarray, rows: dict) -> dict:
        return compiled_software_signals(resolved, polynomials, t, rows)

    return FlightSoftwareDiagram(diagram, blocks, logged, resolved, complete, polynomials)


def compiled_software_signals(resolved: ResolvedScenario, polynomials: ReferencePolynomials, t: np.ndarray,
                              rows: dict) -> dict:
    """The run's logged signals (all but the vehicle's) from the compiled software's (``rows``: name → (size,
    k) at the times ``t``): the aircraft's from its polynomials, ``commanded_v`` from the law's output and
    ``decoupling_matrix`` by the input map's function at what the law read."""
    side = rows["side"]
    law = rows["controller"][LAW_OUTPUT_INTERMEDIATES]
    extended = side[FAST_MULTICOPTER_EXTENDED]
    with np.errstate(all="ignore"):
        _, _, decoupling = dfl_outputs(extended[EXTENDED_MULTICOPTER], extended[EXTENDED_COMPENSATOR],
                                       side[FAST_MULTICOPTER_ROTATION], law, resolved.multicopter,
                                       drag_terms=rows.get("drag_terms"))
    signals = {**aircraft_signals(resolved, polynomials, t), "compensator_state": rows["compensator_state"],
               "thrust_second_derivative": rows["thrust_second_derivative"], "torque": rows["torque"],
               "gimbal_rate": rows["gimbal_rate"], "commanded_v": law[INTERMEDIATE_V].copy(),
               "decoupling_matrix": decoupling}
    return signals
