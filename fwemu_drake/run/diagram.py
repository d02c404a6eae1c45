"""Builders that wire the blocks into python mode's closed-loop Diagram.

This module owns :func:`build_emulation_diagram` (the closed-loop emulation
of a scenario, every subsystem named, one logger per signal), its pieces
for users who wire their own (:func:`connect_multicopter_side`), the start
on the reference in a context (:func:`set_initial_conditions`). The aircraft
alone is :mod:`fwemu_drake.run.aircraft`.
"""

import dataclasses

import numpy as np
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, RandomSource, VectorLogSink

from ..layouts import VELOCITY
from ..models.dfl import InitialState
from ..scenario.resolve import ResolvedScenario, resolve
from ..scenario.schema import Scenario
from ..systems import (
    AircraftGusts,
    CameraRollPlanner,
    DflController,
    DynamicCompensator,
    FixedWingPlant,
    LeverArmTarget,
    LinearisingOutputs,
    MulticopterGimbalPlant,
    PilotSchedule,
    MulticopterWind,
    ReferenceCameraExtractor,
    RotorActuation,
    WindObserver,
)
from .preview import with_lever_arm_preview
from .results import LOGGED_SIGNALS
from .sensing import SensingBlocks, add_sensing, start_sensing
from .weather import add_multicopter_turbulence, seed_random_source


@dataclasses.dataclass
class EmulationDiagram:
    """A built emulation: the Diagram, its named blocks and loggers, and the resolved scenario."""

    diagram: Diagram
    pilot: PilotSchedule
    fixed_wing: FixedWingPlant
    reference_extractor: ReferenceCameraExtractor
    controller: DflController
    compensator: DynamicCompensator
    multicopter: MulticopterGimbalPlant
    loggers: dict[str, VectorLogSink]
    """Named loggers, one per :data:`~fwemu_drake.run.results.LOGGED_SIGNALS` (sampled every
    ``log_period_s``); empty when built without them."""
    resolved: ResolvedScenario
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


def connect_multicopter_side(builder: DiagramBuilder, reference_port, controller: DflController,
                             compensator: DynamicCompensator, multicopter: MulticopterGimbalPlant,
                             camera_roll_planner: CameraRollPlanner | None = None,
                             lever_arm_target: LeverArmTarget | None = None,
                             rotor_actuation: RotorActuation | None = None,
                             sensed_state_port=None) -> None:
    """Wires the closed loop: reference → controller → compensator and multicopter, states back.

    Args:
        builder: the builder holding the systems.
        reference_port: an output port carrying the camera reference ``v_MC`` (25).
        camera_roll_planner: with the three-axis gimbal, the planner: the reference goes to it, and its
            virtual camera and camera roll target to the controller.
        rotor_actuation: with ``actuation: rotors``, the rotors between the compensator's thrust and the
            controller's torque and the multicopter.
        lever_arm_target: with a lever arm compensated by a position target, the target block (its aircraft inputs wired by the
            caller): the (virtual) reference goes through it to the controller, built with no lever arm.
        sensed_state_port: what the controller reads instead of the plant's state (a measurement or an
            estimate, :func:`~fwemu_drake.run.sensing.add_sensing`).
    """
    if camera_roll_planner is not None:
        builder.Connect(reference_port, camera_roll_planner.get_reference_input_port())
        builder.Connect(camera_roll_planner.get_camera_roll_target_output_port(),
                        controller.get_camera_roll_target_input_port())
        reference_port = camera_roll_planner.get_virtual_reference_output_port()
    if lever_arm_target is not None:
        builder.Connect(reference_port, lever_arm_target.get_reference_input_port())
        if camera_roll_planner is not None:
            builder.Connect(camera_roll_planner.get_camera_roll_target_output_port(),
                            lever_arm_target.get_camera_roll_target_input_port())
        reference_port = lever_arm_target.get_reference_output_port()
    builder.Connect(reference_port, controller.get_reference_input_port())
    builder.Connect(sensed_state_port or multicopter.get_state_output_port(),
                    controller.get_multicopter_state_input_port())
    builder.Connect(compensator.get_state_output_port(), controller.get_compensator_state_input_port())
    builder.Connect(controller.get_thrust_second_derivative_output_port(),
                    compensator.get_thrust_second_derivative_input_port())
    if rotor_actuation is None:
        builder.Connect(compensator.get_thrust_output_port(), multicopter.get_thrust_input_port())
        builder.Connect(controller.get_torque_output_port(), multicopter.get_torque_input_port())
    else:
        builder.Connect(compensator.get_thrust_output_port(), rotor_actuation.get_thrust_input_port())
        builder.Connect(controller.get_torque_output_port(), rotor_actuation.get_torque_input_port())
        builder.Connect(rotor_actuation.get_thrust_output_port(), multicopter.get_thrust_input_port())
        builder.Connect(rotor_actuation.get_torque_output_port(), multicopter.get_torque_input_port())
        if compensator.get_realised_thrust_input_port() is not None:
            builder.Connect(rotor_actuation.get_allocated_thrust_output_port(),
                            compensator.get_realised_thrust_input_port())
    builder.Connect(controller.get_gimbal_rate_output_port(), multicopter.get_gimbal_rate_input_port())


def build_emulation_diagram(scenario: Scenario | ResolvedScenario, *, loggers: bool = True,
                            external_v: bool = False) -> EmulationDiagram:
    """Builds the closed-loop emulation Diagram of a scenario.

    Subsystems (by name): ``pilot`` (``u_A`` schedule), ``wind`` (the virtual aircraft's, constant or its gusts; with
    ``multicopter.wind_velocity_m_s``, ``multicopter_wind`` the real air's at the multicopter),
    ``fixed_wing``, ``reference_extractor``, ``controller``, ``compensator``,
    ``multicopter``, and one ``VectorLogSink`` per logged signal (named
    ``<signal>_log``). The blocks' default states are the scenario's start
    (the aircraft at ``x_A(0)``, the multicopter and compensator on the
    reference plus the initial offset), so a default context is ready to run.
    Every subsystem is scalar-convertible: ``diagram.ToAutoDiffXd()`` works.

    Args:
        scenario: a scenario (resolved here) or a resolved one.
        loggers: add the loggers.
        external_v: the controller takes the linearised system's new input
            ``v`` (6) from an exported input port ``v`` instead of its
            tracking law, and a ``linearising_outputs`` subsystem gives the
            linearising outputs on an exported output port ``y`` (6): the
            closed loop from ``v`` to ``y`` (Brunovsky-form analysis).
    """
    resolved = with_lever_arm_preview(scenario if isinstance(scenario, ResolvedScenario) else resolve(scenario))
    s = resolved.scenario
    builder = DiagramBuilder()
    pilot = builder.AddNamedSystem("pilot", PilotSchedule(resolved.pilot))
    aircraft_gusts = resolved.aircraft_gusts
    if aircraft_gusts is None:
        wind = builder.AddNamedSystem("wind", ConstantVectorSource(resolved.wind_W))
        wind_port = wind.get_output_port()
    else:  # the aircraft's turbulence, a sum of sinusoids with its exact derivatives
        wind = builder.AddNamedSystem("wind", AircraftGusts(aircraft_gusts))
        wind_port = wind.get_wind_velocity_output_port()
    actuators = resolved.aircraft_constants.actuated
    fixed_wing = builder.AddNamedSystem("fixed_wing", FixedWingPlant(
        resolved.aircraft, default_state=resolved.aircraft_initial_state, actuators=actuators))
    extractor = builder.AddNamedSystem("reference_extractor", ReferenceCameraExtractor(
        resolved.aircraft, resolved.aircraft_camera_lever_arm_m, actuators=actuators,
        moving_wind=aircraft_gusts is not None))
    gimbal, position_target = resolved.gimbal, resolved.lever_arm_target
    controller = builder.AddNamedSystem("controller", DflController(
        resolved.multicopter, s.controller, np.zeros(3) if position_target else resolved.multicopter_camera_lever_arm_m,
        external_v=external_v, gimbal=gimbal, wind_observer=resolved.feedback.wind_observer is not None))
    rotors = None
    if s.multicopter.actuation == "rotors":
        rotors = builder.AddNamedSystem("rotors", RotorActuation(
            resolved.multicopter.rotors, np.full(resolved.multicopter.rotors.count,
                                                 resolved.start.compensator[0] / resolved.multicopter.rotors.count),
            s.multicopter.motor_time_constant_s))
    saturating = rotors is not None and rotors.saturates  # the anti-windup follows what the rotors realise
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator(
        *resolved.start.compensator, anti_windup_gains=resolved.feedback.thrust_anti_windup if saturating else None))
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(  # the controller keeps the nominal
        resolved.plant, resolved.plant_camera_lever_arm_m, default_state=resolved.start.multicopter,
        gimbal=gimbal, camera_offset_m=resolved.camera_offset_C))
    planner = None
    if gimbal == "three_axis":
        planner = builder.AddNamedSystem("camera_roll_planner", CameraRollPlanner(
            resolved.multicopter.gravity_m_s2, resolved.feedback.camera_roll_planner_rate,
            resolved.start.planned_camera_roll))
    target = None
    if position_target:
        target = builder.AddNamedSystem("lever_arm_target", LeverArmTarget(
            resolved.aircraft, resolved.aircraft_camera_lever_arm_m, actuators, resolved.multicopter_camera_lever_arm_m,
            resolved.multicopter.gravity_m_s2, resolved.start.heading_sign,
            resolved.feedback.camera_roll_planner_rate if planner is not None else 0.0, resolved.camera_offset_C,
            s.multicopter.lever_arm_refinement_passes, resolved.lever_arm_preview))
    control = pilot.get_aircraft_control_output_port()
    builder.Connect(control, fixed_wing.get_control_input_port())
    builder.Connect(wind_port, fixed_wing.get_wind_velocity_input_port())
    air, noise = None, None
    if any(s.multicopter.wind_velocity_m_s) or resolved.multicopter_turbulence is not None:
        # The real air at the multicopter, unknown to the controller (its observer estimates it).
        air = builder.AddNamedSystem("multicopter_wind", MulticopterWind(
            s.multicopter.wind_velocity_m_s, s.multicopter.wind_reference_height_m, s.multicopter.wind_shear_exponent,
            turbulence=resolved.multicopter_turbulence is not None, gimbal=gimbal))
        builder.Connect(multicopter.get_state_output_port(), air.get_multicopter_state_input_port())
        builder.Connect(air.get_wind_velocity_output_port(), multicopter.get_wind_velocity_input_port())
        if resolved.multicopter_turbulence is not None:
            noise, gusts = add_multicopter_turbulence(builder, resolved.multicopter_turbulence,
                                                      s.multicopter.turbulence.noise_period_s)
            builder.Connect(gusts, air.get_turbulence_input_port())
    sensing = None
    if s.multicopter.sensing.mode != "ideal":
        sensing = add_sensing(builder, s.multicopter.sensing, resolved.multicopter, multicopter.get_state_output_port(),
                              resolved.start.multicopter)
    sensed = multicopter.get_state_output_port() if sensing is None else sensing.state_port
    observer = None
    if resolved.feedback.wind_observer is not None:
        observer = builder.AddNamedSystem("wind_observer", WindObserver(
            resolved.multicopter, resolved.feedback.wind_observer, resolved.start.multicopter[VELOCITY], gimbal))
        builder.Connect(sensed, observer.get_multicopter_state_input_port())
        builder.Connect(compensator.get_state_output_port(), observer.get_compensator_state_input_port())
        builder.Connect(observer.get_wind_estimate_output_port(), controller.get_wind_estimate_input_port())
    builder.Connect(fixed_wing.get_state_output_port(), extractor.get_aircraft_state_input_port())
    builder.Connect(control, extractor.get_aircraft_control_input_port())
    builder.Connect(wind_port, extractor.get_wind_velocity_input_port())
    if aircraft_gusts is not None:
        builder.Connect(wind.get_wind_derivatives_output_port(), extractor.get_wind_derivatives_input_port())
    if target is not None:
        builder.Connect(fixed_wing.get_state_output_port(), target.get_aircraft_state_input_port())
        builder.Connect(control, target.get_aircraft_control_input_port())
        builder.Connect(pilot.get_command_piece_output_port(), target.get_command_piece_input_port())
        builder.Connect(wind_port, target.get_wind_velocity_input_port())
    connect_multicopter_side(builder, extractor.get_reference_output_port(), controller, compensator, multicopter,
                             planner, target, rotors, None if sensing is None else sensed)
    if sensing is not None and sensing.estimator is not None:
        builder.Connect(compensator.get_thrust_output_port(), sensing.estimator.get_thrust_input_port())
        builder.Connect(controller.get_torque_output_port(), sensing.estimator.get_torque_input_port())
        builder.Connect(controller.get_gimbal_rate_output_port(), sensing.estimator.get_gimbal_rate_input_port())
    if external_v:
        builder.ExportInput(controller.get_v_input_port(), "v")
        outputs = builder.AddNamedSystem("linearising_outputs", LinearisingOutputs())
        builder.Connect(multicopter.get_state_output_port(), outputs.get_multicopter_state_input_port())
        builder.Connect(extractor.get_reference_output_port(), outputs.get_reference_input_port())
        builder.ExportOutput(outputs.get_y_output_port(), "y")
    ports = {
        "aircraft_state": fixed_wing.get_state_output_port(),
        "aircraft_control": control,
        "air_data": fixed_wing.get_air_data_output_port(),
        "reference": extractor.get_reference_output_port(),
        "multicopter_state": multicopter.get_state_output_port(),
        "camera_pose": multicopter.get_camera_pose_output_port(),
        "compensator_state": compensator.get_state_output_port(),
        "thrust_second_derivative": controller.get_thrust_second_derivative_output_port(),
        "torque": controller.get_torque_output_port(),
        "gimbal_rate": controller.get_gimbal_rate_output_port(),
        "commanded_v": controller.get_commanded_v_output_port(),
        "decoupling_matrix": controller.get_decoupling_matrix_output_port(),
    }
    assert tuple(ports) == LOGGED_SIGNALS
    if target is not None:
        ports["lever_arm_error"] = target.get_lever_arm_error_output_port()
    if rotors is not None:
        ports["rotor_thrust"] = rotors.get_rotor_thrust_output_port()
        ports["rotor_saturation"] = rotors.get_saturation_output_port()
    if air is not None:
        ports["multicopter_wind"] = air.get_wind_velocity_output_port()
    if observer is not None:
        ports["wind_estimate"] = observer.get_wind_estimate_output_port()
    if sensing is not None:
        ports["sensed_state"] = sensed
    sinks = {}
    if loggers:
        for name, port in ports.items():
            sink = LogVectorOutput(port, builder, publish_period=s.log_period_s)
            sink.set_name(f"{name}_log")
            sinks[name] = sink
    diagram = builder.Build()
    diagram.set_name(f"emulation_{s.name}")
    return EmulationDiagram(diagram, pilot, fixed_wing, extractor, controller, compensator, multicopter, sinks,
                            resolved, planner, target, rotors, air, noise, observer, sensing)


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
    if emulation.wind_observer is not None:
        emulation.wind_observer.GetMyMutableContextFromRoot(context).SetContinuousState(
            emulation.wind_observer.initial_state(start.multicopter))
    start_random_sources(emulation, context, start)
    start_rotors_on_command(emulation, context)


def start_random_sources(emulation: EmulationDiagram, context: Context, start: InitialState | None = None) -> None:
    """Gives the context's noise sources their scenario seeds (turbulence, sensors) and puts the start (default:
    the resolved one) into the sensing chain, its delay included; a default context needs this before it runs
    (the backends call it)."""
    if emulation.turbulence_noise is not None:
        seed_random_source(emulation.turbulence_noise, context, emulation.resolved.scenario.multicopter.turbulence.seed)
    if emulation.sensing is not None:
        start_sensing(emulation.sensing, context, (start or emulation.resolved.start).multicopter)


def start_rotors_on_command(emulation: EmulationDiagram, context: Context) -> None:
    """With lagged rotors, puts their thrusts on the start's command ``B⁺ [T, τ]`` (the controller's torque at
    the context's state), so that the lag starts without a step; otherwise does nothing."""
    rotors = emulation.rotor_actuation
    if rotors is None or not rotors.lagged:
        return
    rotors.GetMyMutableContextFromRoot(context).SetContinuousState(
        rotors.commanded_rotor_thrusts(rotors.GetMyContextFromRoot(context)))
