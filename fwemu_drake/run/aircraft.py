"""The aircraft alone, compiled and flown under a scenario's pilot and wind.

This module owns :func:`symbolic_aircraft_system` (the plant's ``ToSymbolic()``
dynamics as a ``SymbolicVectorSystem``), :func:`fly_to_knots` (the flight
fast mode's reference is fitted to, stopping at its knots and at the airspeed
limit), :func:`fly_aircraft` (the aircraft's states at given times, for the
analysis, the command line and tests) and :func:`aircraft_reference_data` (the
camera's reference at many of them, in the scenario's wind).
"""

import dataclasses
import gc
import math
from collections.abc import Callable

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable, Variable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, SymbolicVectorSystem

from ..layouts import (
    ACTUATED_FIXED_WING_STATE_SIZE,
    AIR_DATA_AIRSPEED,
    FIXED_WING_CONTROL_SIZE,
    FIXED_WING_STATE_SIZE,
    FW_QUATERNION,
    FW_VELOCITY,
)
from ..models.aerodynamics import air_data_of_state
from ..models.aircraft_gusts import GUST_DERIVATIVES, SinusoidalGusts, gust_jet
from ..models.camera_reference import FastCameraReference
from ..models.params import FixedWingParams
from ..models.pilot_command import PIECE_PARAMETERS, PIECE_VALUE, piece_value
from ..scenario.resolve import ResolvedScenario
from ..systems import FixedWingPlant
from .limits import STOP_REASONS, airspeed_stop
from .log import SimulationStopped, StopKind


def symbolic_aircraft_system(params: FixedWingParams, wind_W: np.ndarray, actuators: bool = True,
                             command_pieces: bool = False, constant_pieces: bool = False,
                             gusts: SinusoidalGusts | None = None) -> SymbolicVectorSystem:
    """The aircraft plant as a SymbolicVectorSystem; output the state (13, or 21 with ``actuators``).

    Args:
        params: the aircraft.
        wind_W: the aircraft's wind (m/s, world frame), constant (unused with ``gusts``).
        actuators: with the second-order input actuators (21 states).
        command_pieces: the input is one piece of the pilot's command (its
            ``(4, PIECE_PARAMETERS)`` parameters, row-major, see
            :mod:`~fwemu_drake.models.pilot_command`) and the system evaluates
            the command at its own time; otherwise the input is the command
            ``[F (N), δa, δe, δr (rad)]`` itself.
        constant_pieces: with ``command_pieces``, every piece is constant (its value only is read).
        gusts: the aircraft's turbulence: the wind is then :func:`~fwemu_drake.models.aircraft_gusts.gust_jet`'s
            value at the system's own time.
    """
    size = ACTUATED_FIXED_WING_STATE_SIZE if actuators else FIXED_WING_STATE_SIZE
    x = MakeVectorVariable(size, "xA")
    time = Variable("t")
    if command_pieces:
        u = MakeVectorVariable(FIXED_WING_CONTROL_SIZE * PIECE_PARAMETERS, "pieceA")
        piece = np.array([Expression(v) for v in u]).reshape(FIXED_WING_CONTROL_SIZE, PIECE_PARAMETERS)
        with np.errstate(invalid="ignore"):
            control = piece[:, PIECE_VALUE] if constant_pieces else piece_value(piece, Expression(time))
    else:
        u = MakeVectorVariable(FIXED_WING_CONTROL_SIZE, "uA")
        control = np.array([Expression(v) for v in u])
    # Any default state will do (the variables replace it); giving one spares the plant its trim solve.
    level = np.zeros(size)
    level[FW_QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    plant = FixedWingPlant(params, default_state=level, actuators=actuators).ToSymbolic()
    context = plant.CreateDefaultContext()
    context.SetContinuousState(np.array([Expression(v) for v in x]))
    plant.get_control_input_port().FixValue(context, control)
    with np.errstate(invalid="ignore"):  # numpy's ufuncs on Expressions leave the FPU flag set
        wind = np.asarray(wind_W, dtype=float) if gusts is None else gust_jet(gusts, Expression(time), derivatives=0)[0]
        plant.get_wind_velocity_input_port().FixValue(context, wind)
        dynamics = plant.EvalTimeDerivatives(context).CopyToVector()
    return SymbolicVectorSystem(time=time, state=x, input=u, dynamics=dynamics,
                                output=np.array([Expression(v) for v in x]))



@dataclasses.dataclass
class AircraftFlight:
    """The aircraft's states at the knots it was flown to, and why it stopped early (if it did)."""

    knots: np.ndarray
    """The knot times flown (s); the last is where the flight stopped if it stopped early."""
    states: np.ndarray
    """``x_A`` (13 or 21, len(knots)) at the knots."""
    stop: str = ""
    """Why the flight stopped before the run's end (no time); empty if it did not."""
    stop_kind: StopKind | None = None
    """The kind of that stop, or None."""


def fly_to_knots(resolved: ResolvedScenario, knots: np.ndarray, aircraft_accuracy: float,
                 sample_period_s: float | None = None) -> AircraftFlight:
    """:func:`_flight` (see there), then the garbage collector: the flight's compiled Diagram holds
    SymbolicVectorSystems, whose destruction sets the FPU's 'invalid' flag. Destroyed here, outside any numpy
    loop, nothing reports it; collected by chance inside a later numpy loop over objects, numpy would report a
    spurious RuntimeWarning there.

    The automatic collector is paused during the flight, so the Diagram's reference cycles are all in the
    youngest generation when it ends, and collecting that one destroys them (a full collection cost ~40 ms a
    run, most of a short run's overhead)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        flight = _flight(resolved, knots, aircraft_accuracy, sample_period_s)
    finally:
        if enabled:
            gc.enable()
    gc.collect(0)
    return flight


def aircraft_alone_diagram(resolved: ResolvedScenario, sample_period_s: float | None) -> tuple:
    """The aircraft alone as a Diagram: ``(diagram, pilot, aircraft, sampler)``, the sampler a logger of its state
    every ``sample_period_s`` (s), or None.

    The command runs compiled: the pilot source holds the current piece's parameters, replaced at each break (the
    flight stops there), and the aircraft evaluates the piece at its own time.
    """
    command = resolved.pilot
    builder = DiagramBuilder()
    pilot = builder.AddNamedSystem("pilot", ConstantVectorSource(command.parameters[0].reshape(-1)))
    aircraft = builder.AddNamedSystem("fixed_wing", symbolic_aircraft_system(
        resolved.aircraft, resolved.wind_W, resolved.aircraft_constants.actuated, command_pieces=True,
        constant_pieces=command.piecewise_constant, gusts=resolved.aircraft_gusts))
    builder.Connect(pilot.get_output_port(), aircraft.get_input_port())
    sampler = (LogVectorOutput(aircraft.get_output_port(), builder, publish_period=sample_period_s)
               if sample_period_s else None)
    return builder.Build(), pilot, aircraft, sampler


def flight_monitor(resolved: ResolvedScenario, diagram: object, state: object, stop: dict,
                    last_finite: list) -> Callable:
    """The monitor of the aircraft's flight: at every integrator step it fails the step on a non-finite state or an
    airspeed below ``limits.min_airspeed_m_s``, writing the stop's ``reason`` and ``kind`` into ``stop``, and
    keeps the last finite step's ``[time (s), state]`` in ``last_finite``."""
    limits, wind = resolved.scenario.limits, resolved.wind_W  # the gusts' mean with turbulence
    calm = not np.any(wind) and resolved.aircraft_gusts is None

    def monitor(root_context):
        x = state.CopyToVector()
        if not np.isfinite(x).all():
            stop["reason"], stop["kind"] = STOP_REASONS[0], StopKind.NON_FINITE
        else:
            last_finite[:] = [root_context.get_time(), x]
            v = x[FW_VELOCITY]  # in a calm, the airspeed is the speed
            airspeed = math.sqrt(v @ v) if calm else float(air_data_of_state(
                x, resolved.aircraft_wind_at(root_context.get_time()))[AIR_DATA_AIRSPEED])
            stop_reason = airspeed_stop(limits, airspeed)
            if stop_reason is None:
                return EventStatus.Succeeded()
            stop["reason"], stop["kind"] = stop_reason, StopKind.SINGULAR
        return EventStatus.Failed(diagram, stop["reason"])

    return monitor


def _flight(resolved: ResolvedScenario, knots: np.ndarray, aircraft_accuracy: float,
            sample_period_s: float | None = None) -> AircraftFlight:
    """Flies the aircraft alone (compiled) through ``knots`` (s, increasing, the first 0) by error-controlled
    RK5 at ``aircraft_accuracy`` (relative), under the scenario's pilot and wind.

    With ``sample_period_s`` a logger samples the state every period instead (the flight then stops only at
    the pilot's breaks and the last knot; the integrator steps to each sample time), and the flight's
    knots are the sample times.

    A monitor checks every integrator step for a non-finite state or an
    airspeed below ``limits.min_airspeed_m_s`` (where the aerodynamic model is
    singular); the flight then ends at its last finite step.
    """
    command = resolved.pilot
    knot_period = float(np.max(np.diff(knots))) if len(knots) > 1 else resolved.scenario.duration_s
    if sample_period_s:
        knot_period = min(knot_period, sample_period_s)
        knots = np.array([knots[0], knots[-1]])
    diagram, pilot, aircraft, sampler = aircraft_alone_diagram(resolved, sample_period_s)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=aircraft_accuracy,
                                         max_step_size=knot_period), simulator)
    context = aircraft.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    context.SetContinuousState(resolved.aircraft_initial_state)
    stop: dict = {}
    state = context.get_continuous_state_vector()
    last_finite: list = [0.0, resolved.aircraft_initial_state.copy()]  # the last step's time and state
    monitor = flight_monitor(resolved, diagram, state, stop, last_finite)
    simulator.set_monitor(monitor)
    pilot_context = pilot.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    breaks = command.inner_breaks()
    flown, states = [float(knots[0])], [resolved.aircraft_initial_state.copy()]
    for t in knots[1:]:
        try:
            for stop_at in [*breaks[(breaks > flown[-1]) & (breaks < t)], t]:
                now = simulator.get_context().get_time()
                pilot.get_mutable_source_value(pilot_context).set_value(
                    command.parameters[command.piece_index(now)].reshape(-1))
                simulator.AdvanceTo(float(stop_at))
                if stop:
                    break
        except RuntimeError as e:
            if "reason" not in stop:
                stop["reason"], stop["kind"] = f"the integrator failed: {e}", StopKind.INTEGRATOR_FAILED
        if stop:  # the flight ends at its last finite step (the failing one itself, at an airspeed stop)
            if last_finite[0] > flown[-1]:
                flown.append(last_finite[0])
                states.append(last_finite[1])
            break
        flown.append(simulator.get_context().get_time())
        states.append(state.CopyToVector())
    if sampler is not None:
        log = sampler.FindLog(simulator.get_context())
        times, samples = log.sample_times(), log.data()
        if not stop and times[-1] < flown[-1] - 1e-9 * max(1.0, flown[-1]):  # the last knot, if not sampled
            times, samples = np.append(times, flown[-1]), np.column_stack([samples, state.CopyToVector()])
        return AircraftFlight(times.copy(), samples.copy(), stop.get("reason", ""), stop.get("kind"))
    return AircraftFlight(np.array(flown), np.column_stack(states), stop.get("reason", ""), stop.get("kind"))


def aircraft_reference_expander(resolved: ResolvedScenario) -> FastCameraReference:
    """The camera extractor's generated code for the scenario's aircraft, taking the wind's derivatives when its
    air moves (``aircraft.turbulence``)."""
    return FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m,
                               wind_derivatives=0 if resolved.aircraft_gusts is None else GUST_DERIVATIVES)


def aircraft_reference_data(resolved: ResolvedScenario, states: np.ndarray, controls: np.ndarray,
                            times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`~fwemu_drake.models.camera_reference.FastCameraReference.taylor_data` of the aircraft's states
    (columns) at ``times`` (s) with their inputs, in the scenario's wind at those times."""
    return aircraft_reference_expander(resolved).taylor_data(states, controls, *resolved.aircraft_winds(times))


def fly_aircraft(resolved: ResolvedScenario, times: np.ndarray, accuracy: float = 1e-10) -> np.ndarray:
    """The aircraft alone under the scenario's pilot and wind: its states (13 or 21, len(times)) at increasing times (s).

    One :func:`fly_to_knots` flight of error-controlled RK5 at ``accuracy`` (relative), stopping at each of
    ``times``.

    Raises:
        SimulationStopped: the flight stopped (its airspeed limit, a non-finite state) before the last time.
    """
    times = np.atleast_1d(np.asarray(times, dtype=float))
    later = times[times > 0.0]
    flight = fly_to_knots(resolved, np.concatenate([[0.0], later]), accuracy)
    if flight.stop:
        t = float(flight.knots[-1])
        raise SimulationStopped(f"{flight.stop} at t = {t:.4f} s, flying the aircraft alone", t,
                                kind=flight.stop_kind)
    at_start = [resolved.aircraft_initial_state] * (len(times) - len(later))
    return np.column_stack([*at_start, flight.states[:, 1:]])
