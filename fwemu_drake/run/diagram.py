"""Builders that wire the blocks into python mode's closed-loop Diagram.

This module owns :func:`build_emulation_diagram` (the closed-loop emulation
of a scenario, every subsystem named, one logger per signal), its pieces
for users who wire their own (:func:`connect_multicopter_side`), the start
on the reference in a context (:func:`set_initial_conditions`). The aircraft
alone is :mod:`fwemu_drake.run.aircraft`.
"""

import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import DiscreteTimeDelay, LogVectorOutput, RandomSource, VectorLogSink, ZeroOrderHold

from ..models.start import InitialState
from ..scenario.resolve import ResolvedScenario, resolve
from ..scenario.schema import Scenario
from ..systems import (
    CameraRollPlanner,
    CommandHold,
    DflController,
    DynamicCompensator,
    FixedWingPlant,
    LatencyPredictor,
    LivePilot,
    LeverArmTarget,
    LinearisingOutputs,
    MulticopterGimbalPlant,
    MulticopterWind,
    PilotSchedule,
    ReferenceCameraExtractor,
    ReferenceGovernor,
    RotorActuation,
    Px4CascadeController,
    Se3Controller,
    WindObserver,
)
from .preview import with_lever_arm_preview
from .log import LOGGED_SIGNALS
from .sensing import SensingBlocks, start_sensing
from .stages import PythonWiring, add_stages, constant_aircraft_wind, rotors_saturate
from .weather import seed_random_source


@dataclasses.dataclass
class EmulationDiagram:
    """A built emulation: the Diagram, its named blocks and loggers, and the resolved scenario."""

    diagram: Diagram
    pilot: PilotSchedule | LivePilot
    fixed_wing: FixedWingPlant
    reference_extractor: ReferenceCameraExtractor
    controller: DflController
    compensator: DynamicCompensator
    multicopter: MulticopterGimbalPlant
    loggers: dict[str, VectorLogSink]
    """Named loggers, one per :data:`~fwemu_drake.run.log.LOGGED_SIGNALS` (sampled every
    ``log_period_s``); empty when built without them."""
    resolved: ResolvedScenario
    baseline_controller: Se3Controller | Px4CascadeController | None = None
    """With ``controller.law: se3`` or ``px4_cascade``, the baseline that flies the multicopter in the DFL law's
    place."""
    reference_governor: ReferenceGovernor | None = None
    """With ``governor.enabled``, the governor between the extractor and the controller."""
    camera_roll_planner: CameraRollPlanner | None = None
    """With the three-axis gimbal, the redundancy planner between the extractor and the controller."""
    lever_arm_target: LeverArmTarget | None = None
    """With a lever arm compensated by a position target (``preview``, ``feedforward``), the target block
    before the controller."""
    rotor_actuation: RotorActuation | None = None
    """With ``multicopter.actuation: rotors``, the rotors before the multicopter."""
    multicopter_wind: MulticopterWind | None = None
    """With moving air at the multicopter (``multicopter.wind_velocity_m_s``, ``turbulence``), its block."""
    turbulence_noise: RandomSource | None = None
    """With ``multicopter.turbulence``, the white noise behind the gusts (seeded by
    :func:`set_initial_conditions` and the backends)."""
    wind_observer: WindObserver | None = None
    """With ``controller.wind_observer_poles``, the observer feeding the controller's ``wind_estimate``."""
    sensing: SensingBlocks | None = None
    """With ``multicopter.sensing.mode`` other than ``ideal``, the measurement, delay and estimator between the
    plant's state and the controller."""
    command_hold: CommandHold | None = None
    """With ``controller.rate_hz``, the sampled law's hold between the controller and the multicopter."""
    baseline_command_hold: ZeroOrderHold | None = None
    """With a baseline law and ``controller.rate_hz``, the hold of its commands and thrust state, end to end
    (:data:`~fwemu_drake.run.baseline_stage.BASELINE_COMMANDS`)."""
    latency_sampler: ZeroOrderHold | None = None
    """With ``controller.latency_s`` not a whole number of periods, the sampler that takes the state that
    fraction of a period before each tick."""
    latency_hold: ZeroOrderHold | None = None
    """With ``controller.latency_s`` of one whole period (and a fraction), the hold of that period."""
    latency_delay: DiscreteTimeDelay | None = None
    """With ``controller.latency_s`` of two whole periods or more, the delay of them."""
    latency_predictor: LatencyPredictor | None = None
    """With ``controller.predict_latency``, the propagation of the state read over the latency."""
    observer_state_latch: ZeroOrderHold | None = None
    """With the sampled law and the wind observer, the stamped state read at the last tick, which the observer
    integrates on between the ticks."""
    observer_predictor: LatencyPredictor | None = None
    """With the sampled law and the wind observer, the latched state propagated to the present."""


def connect_multicopter_side(builder: DiagramBuilder, reference_port: OutputPort, controller: DflController,
                             compensator: DynamicCompensator, multicopter: MulticopterGimbalPlant, *,
                             sensed_state_port: OutputPort | None = None, thrust_port: OutputPort | None = None,
                             torque_port: OutputPort | None = None, gimbal_rate_port: OutputPort | None = None,
                             thrust_second_derivative_port: OutputPort | None = None) -> None:
    """Wires the closed loop: reference → controller → compensator and multicopter, states back.

    Args:
        builder: the builder holding the systems.
        reference_port: an output port carrying the camera reference ``v_MC`` (25) the controller tracks.
        sensed_state_port: what the controller reads instead of the plant's state ``x_M`` (15; a measurement or
            an estimate, :func:`~fwemu_drake.run.sensing.add_sensing`).
        thrust_port: what the multicopter's thrust input reads instead of the compensator's ``T`` (N; the
            rotors', :class:`~fwemu_drake.systems.RotorActuation`).
        torque_port: what its torque input reads instead of the controller's ``τ`` (N·m).
        gimbal_rate_port: what its gimbal-rate input reads instead of the controller's (rad/s; a held command,
            :class:`~fwemu_drake.systems.CommandHold`).
        thrust_second_derivative_port: what the compensator integrates instead of the controller's ``T̈``
            (N/s²; the held one).
    """
    builder.Connect(reference_port, controller.get_reference_input_port())
    builder.Connect(sensed_state_port or multicopter.get_state_output_port(),
                    controller.get_multicopter_state_input_port())
    builder.Connect(compensator.get_state_output_port(), controller.get_compensator_state_input_port())
    builder.Connect(thrust_second_derivative_port or controller.get_thrust_second_derivative_output_port(),
                    compensator.get_thrust_second_derivative_input_port())
    builder.Connect(thrust_port or compensator.get_thrust_output_port(), multicopter.get_thrust_input_port())
    builder.Connect(torque_port or controller.get_torque_output_port(), multicopter.get_torque_input_port())
    builder.Connect(gimbal_rate_port or controller.get_gimbal_rate_output_port(),
                    multicopter.get_gimbal_rate_input_port())


def build_emulation_diagram(scenario: Scenario | ResolvedScenario, *, loggers: bool = True,
                            external_v: bool = False, pilot: LeafSystem | None = None,
                            extend: Callable[[DiagramBuilder, dict], dict[str, OutputPort]] | None = None
                            ) -> EmulationDiagram:
    """Builds the closed-loop emulation Diagram of a scenario: its core, then every stage it asks for.

    Subsystems (by name): ``pilot`` (``u_A`` schedule), ``wind`` (the virtual aircraft's air, constant or its
    gusts), ``fixed_wing``, ``reference_extractor``, ``controller``, ``compensator``, ``multicopter``, each
    stage's blocks (:data:`~fwemu_drake.run.stages.STAGES`: ``camera_roll_planner``, ``lever_arm_target``,
    ``rotors``, ``multicopter_wind``, the sensing chain, ``wind_observer``), and one ``VectorLogSink`` per
    logged signal (named ``<signal>_log``). The blocks' default states are the scenario's start (the
    aircraft at ``x_A(0)``, the multicopter and compensator on the reference plus the initial offset), so a
    default context is ready to run. Every subsystem is scalar-convertible: ``diagram.ToAutoDiffXd()`` works.

    Args:
        scenario: a scenario (resolved here) or a resolved one.
        loggers: add the loggers.
        external_v: the controller takes the linearised system's new input
            ``v`` (6) from an exported input port ``v`` instead of its
            tracking law, and a ``linearising_outputs`` subsystem gives the
            linearising outputs on an exported output port ``y`` (6): the
            closed loop from ``v`` to ``y`` (Brunovsky-form analysis).
        pilot: a block in the pilot schedule's place (:func:`core_wiring`; a live pilot,
            :func:`~fwemu_drake.run.live.fly`).
        extend: called as ``extend(builder, blocks)`` (``blocks``: the named subsystems) once the loop is
            closed, to add systems of one's own (the in-loop cameras, a perception system,
            :func:`~fwemu_drake.viz.camera_sensors.add_camera_sensors`); the ports it returns by name are logged
            with the others.
    """
    resolved = with_lever_arm_preview(scenario if isinstance(scenario, ResolvedScenario) else resolve(scenario))
    wiring = core_wiring(DiagramBuilder(), resolved, external_v, pilot=pilot)
    add_stages(wiring, "python")
    _close_loop(wiring)
    blocks, builder = wiring.blocks, wiring.builder
    if external_v:
        builder.ExportInput(blocks["controller"].get_v_input_port(), "v")
        outputs = builder.AddNamedSystem("linearising_outputs", LinearisingOutputs())
        builder.Connect(blocks["multicopter"].get_state_output_port(), outputs.get_multicopter_state_input_port())
        builder.Connect(blocks["reference_extractor"].get_reference_output_port(), outputs.get_reference_input_port())
        builder.ExportOutput(outputs.get_y_output_port(), "y")
    extra = extend(builder, blocks) if extend is not None else {}
    sinks = {}
    if loggers:
        for name, port in {**core_logged_ports(blocks), **wiring.logged, **extra}.items():
            sinks[name] = LogVectorOutput(port, builder, publish_period=resolved.scenario.log_period_s)
            sinks[name].set_name(f"{name}_log")
    diagram = builder.Build()
    diagram.set_name(f"emulation_{resolved.scenario.name}")
    return EmulationDiagram(diagram=diagram, loggers=sinks, resolved=resolved, **blocks)


def core_wiring(builder: DiagramBuilder, resolved: ResolvedScenario, external_v: bool = False,
                multicopter: bool = True, pilot: LeafSystem | None = None) -> PythonWiring:
    """Adds the core blocks (the pilot, the aircraft, the extractor, the controller, the compensator and, unless
    ``multicopter`` is false, the multicopter) and returns the wiring the stages continue, its signals the
    core's own (without the multicopter, ``sensed_state`` is None until the caller sets it). ``pilot``: a block
    in the schedule's place (:class:`~fwemu_drake.systems.live_pilot.LivePilot`, whose ``aircraft_state`` input
    reads the aircraft), else the scenario's :class:`~fwemu_drake.systems.pilot.PilotSchedule`."""
    s, actuators = resolved.scenario, resolved.aircraft_constants.actuated
    blocks = {"pilot": builder.AddNamedSystem("pilot", pilot or PilotSchedule(resolved.pilot))}
    blocks["fixed_wing"] = builder.AddNamedSystem("fixed_wing", FixedWingPlant(
        resolved.aircraft, default_state=resolved.aircraft_initial_state, actuators=actuators))
    if blocks["pilot"].HasInputPort("aircraft_state"):
        builder.Connect(blocks["fixed_wing"].get_state_output_port(), blocks["pilot"].GetInputPort("aircraft_state"))
    blocks["reference_extractor"] = builder.AddNamedSystem("reference_extractor", ReferenceCameraExtractor(
        resolved.aircraft, resolved.aircraft_camera_lever_arm_m, actuators=actuators,
        moving_wind=resolved.aircraft_gusts is not None))
    lever_arm = np.zeros(3) if resolved.lever_arm_target else resolved.multicopter_camera_lever_arm_m
    controller = blocks["controller"] = builder.AddNamedSystem("controller", DflController(
        resolved.multicopter, s.controller, lever_arm, external_v=external_v, gimbal=resolved.gimbal,
        wind_observer=resolved.feedback.wind_observer is not None))
    compensator = blocks["compensator"] = builder.AddNamedSystem("compensator", DynamicCompensator(
        *resolved.start.compensator,
        anti_windup_gains=resolved.feedback.thrust_anti_windup if rotors_saturate(resolved) else None))
    if multicopter:
        blocks["multicopter"] = builder.AddNamedSystem("multicopter", multicopter_plant(resolved))
    return PythonWiring(builder, resolved, blocks, blocks["reference_extractor"].get_reference_output_port(),
                        blocks["multicopter"].get_state_output_port() if multicopter else None,
                        compensator.get_thrust_output_port(), controller.get_torque_output_port())


def multicopter_plant(resolved: ResolvedScenario) -> MulticopterGimbalPlant:
    """The scenario's multicopter-gimbal plant, started on the reference (the controller keeps the nominal
    model; the plant is ``resolved.plant``)."""
    return MulticopterGimbalPlant(resolved.plant, resolved.plant_camera_lever_arm_m,
                                  default_state=resolved.start.multicopter, gimbal=resolved.gimbal,
                                  camera_offset_m=resolved.camera_offset_C)


def _close_loop(w: PythonWiring) -> None:
    """Connects the aircraft's side (its control and air) and the multicopter's loop on the wiring's signals."""
    blocks = w.blocks
    connect_aircraft_side(w)
    baseline = blocks.get("baseline_controller")
    if baseline is not None:  # the baseline law reads the final reference and the state the law reads
        w.builder.Connect(w.reference, baseline.get_reference_input_port())
        w.builder.Connect(w.sensed_state, baseline.get_multicopter_state_input_port())
    connect_multicopter_side(w.builder, w.reference, blocks["controller"], blocks["compensator"],
                             blocks["multicopter"], sensed_state_port=w.sensed_state, thrust_port=w.thrust,
                             torque_port=w.torque, gimbal_rate_port=w.gimbal_rate,
                             thrust_second_derivative_port=w.thrust_second_derivative)


def connect_aircraft_side(w: PythonWiring) -> None:
    """Connects the pilot's control and the air at the aircraft (a stage's, or a constant ``wind``) to the
    aircraft, the extractor and the stages that read them, and the aircraft's state to the extractor."""
    blocks, connect = w.blocks, w.builder.Connect
    fixed_wing, extractor = blocks["fixed_wing"], blocks["reference_extractor"]
    control = blocks["pilot"].get_aircraft_control_output_port()
    wind = w.aircraft_wind or constant_aircraft_wind(w)
    for port in (fixed_wing.get_control_input_port(), extractor.get_aircraft_control_input_port()):
        connect(control, port)
    for port in (fixed_wing.get_wind_velocity_input_port(), extractor.get_wind_velocity_input_port(),
                 *w.aircraft_wind_readers):
        connect(wind, port)
    connect(fixed_wing.get_state_output_port(), extractor.get_aircraft_state_input_port())


def core_logged_ports(blocks: dict) -> dict[str, OutputPort]:
    """The core's logged signals (:data:`~fwemu_drake.run.log.LOGGED_SIGNALS`) by name; without a
    ``multicopter`` block (the flight software alone), all but its ``multicopter_state`` and ``camera_pose``."""
    fixed_wing, multicopter, controller = blocks["fixed_wing"], blocks.get("multicopter"), blocks["controller"]
    ports = {
        "aircraft_state": fixed_wing.get_state_output_port(),
        "aircraft_control": blocks["pilot"].get_aircraft_control_output_port(),
        "air_data": fixed_wing.get_air_data_output_port(),
        "reference": blocks["reference_extractor"].get_reference_output_port(),
        "multicopter_state": multicopter.get_state_output_port() if multicopter else None,
        "camera_pose": multicopter.get_camera_pose_output_port() if multicopter else None,
        "compensator_state": blocks["compensator"].get_state_output_port(),
        "thrust_second_derivative": controller.get_thrust_second_derivative_output_port(),
        "torque": controller.get_torque_output_port(),
        "gimbal_rate": controller.get_gimbal_rate_output_port(),
        "commanded_v": controller.get_commanded_v_output_port(),
        "decoupling_matrix": controller.get_decoupling_matrix_output_port(),
    }
    assert tuple(ports) == LOGGED_SIGNALS
    return {name: port for name, port in ports.items() if port is not None}


def set_initial_conditions(emulation: EmulationDiagram, context: Context,
                           aircraft_state: np.ndarray | None = None,
                           start: InitialState | None = None) -> None:
    """Puts the scenario's start into a context (the blocks' default states already are it).

    Args:
        emulation: the built emulation.
        context: a context of ``emulation.diagram``.
        aircraft_state: ``x_A`` (13, or 21 with actuators) to set instead of the scenario's ``x_A(0)``.
        start: the extended multicopter state to set instead of the resolved start.
    """
    resolved = emulation.resolved
    start = start or resolved.start
    x_A = resolved.aircraft_initial_state if aircraft_state is None else aircraft_state
    emulation.fixed_wing.GetMyMutableContextFromRoot(context).SetContinuousState(x_A)
    emulation.multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(start.multicopter)
    emulation.compensator.GetMyMutableContextFromRoot(context).SetContinuousState(start.compensator)
    if emulation.camera_roll_planner is not None:
        emulation.camera_roll_planner.GetMyMutableContextFromRoot(context).SetContinuousState(
            [start.planned_camera_roll])
    if emulation.reference_governor is not None:
        emulation.reference_governor.GetMyMutableContextFromRoot(context).SetContinuousState(
            start.governor_offset)
    if emulation.wind_observer is not None:
        emulation.wind_observer.GetMyMutableContextFromRoot(context).SetContinuousState(
            emulation.wind_observer.initial_state(start.multicopter))
    start_random_sources(emulation, context, start)
    start_commands(emulation, context)


def start_random_sources(emulation: EmulationDiagram, context: Context, start: InitialState | None = None) -> None:
    """Gives the context's noise sources their scenario seeds (turbulence, sensors) and puts the start (default:
    the resolved one) into the sensing chain, its delay included; a default context needs this before it runs
    (the backends call it)."""
    if emulation.turbulence_noise is not None:
        seed_random_source(emulation.turbulence_noise, context, emulation.resolved.scenario.multicopter.turbulence.seed)
    if emulation.sensing is not None:
        start_sensing(emulation.sensing, context, (start or emulation.resolved.start).multicopter)
    start_flight_software(emulation, context, start)


def start_flight_software(emulation: EmulationDiagram, context: Context, start: InitialState | None = None) -> None:
    """With a latency, puts the start's ``x_M`` (default: the resolved one), stamped t = 0, into the sampled
    law's sampler and delay, as the state the software read before t = 0; otherwise does nothing."""
    stamped = np.concatenate([(start or emulation.resolved.start).multicopter, [0.0]])
    for hold in (emulation.latency_sampler, emulation.latency_hold, emulation.observer_state_latch):
        if hold is not None:
            hold.SetVectorState(hold.GetMyMutableContextFromRoot(context), stamped)
    if emulation.latency_delay is not None:
        delay = emulation.latency_delay.GetMyMutableContextFromRoot(context)
        delay.SetDiscreteState(np.tile(stamped, delay.get_discrete_state_vector().size() // len(stamped)))


def start_commands(emulation: EmulationDiagram, context: Context) -> None:
    """Puts what carries the start's command into ``context`` before the simulator initializes: a baseline law on
    its start (:func:`start_baseline`), then lagged rotors on the command ``B⁺ [T, τ]`` (the law's torque at the
    context's state), so that the lag starts without a step. Without either it does nothing."""
    start_baseline(emulation, context)
    put_rotors_on_command(emulation.rotor_actuation, context)


def start_baseline(emulation: EmulationDiagram, context: Context) -> None:
    """With a baseline law, puts its start into ``context`` before the simulator initializes: the PX4
    cascade's own state settled, and with ``controller.rate_hz`` the hold of its commands on the command at
    t = 0 (its first tick is at t = 0, after what reads it then); otherwise does nothing."""
    baseline, hold = emulation.baseline_controller, emulation.baseline_command_hold
    if isinstance(baseline, Px4CascadeController):
        baseline.set_start(baseline.GetMyMutableContextFromRoot(context))
    if hold is not None:
        commands = hold.get_input_port().Eval(hold.GetMyContextFromRoot(context))
        hold.SetVectorState(hold.GetMyMutableContextFromRoot(context), commands)


def put_rotors_on_command(rotors: RotorActuation | None, root_context: Context) -> None:
    """With lagged ``rotors``, sets their thrusts in ``root_context`` to the command their inputs hold there,
    ``B⁺ [T, τ]`` (within their range), so that the lag starts without a step; otherwise does nothing."""
    if rotors is None or not rotors.lagged:
        return
    rotors.GetMyMutableContextFromRoot(root_context).SetContinuousState(
        rotors.commanded_rotor_thrusts(rotors.GetMyContextFromRoot(root_context)))
