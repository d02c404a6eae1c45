"""The flight software's Diagram: the software side of the emulation, cut at the vehicle's boundary.

On the real system only the multicopter and its gimbal are physical. This module owns
:func:`build_flight_software_diagram`: the pilot, the virtual aircraft and its air, the reference extractor,
the lever-arm target, the law, the compensator, the hold and the latency predictor as one Diagram, built from
the same blocks and stages as the closed loop (:func:`~fwemu_drake.run.diagram.build_emulation_diagram`). It
reads a state (and the time it is of) and sends held commands; :class:`~fwemu_drake.run.boundary.FlightSoftware`
runs it one tick at a time. Its compiled form is :mod:`~fwemu_drake.run.fast.flight_software`.
"""


import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import PassThrough

from ..layouts import MULTICOPTER_STATE_SIZE
from ..scenario.resolve import ResolvedScenario
from .diagram import connect_aircraft_side, core_logged_ports, core_wiring
from .stages import (
    AIRCRAFT_TURBULENCE,
    DRAG,
    LEVER_ARM_TARGET,
    MULTICOPTER_AIR,
    ROTORS,
    SAMPLED_LAW,
    SAMPLED_STATE,
    SENSING,
    WIND_OBSERVER,
    PythonWiring,
    add_command_hold,
    add_sampled_state,
    connect_held_anti_windup,
    rotor_actuation,
    rotors_saturate,
    wanted_stages,
)

VEHICLE_SIGNALS = ("multicopter_state", "camera_pose")
"""The logged signals (:data:`~fwemu_drake.run.log.LOGGED_SIGNALS`) the vehicle's side gives; the software
gives the others."""
_SOFTWARE_STAGES = (AIRCRAFT_TURBULENCE, LEVER_ARM_TARGET, WIND_OBSERVER, DRAG)
"""The stages whose blocks are software (the wind observer reads the state the software reads; the drag is in
the law's model; the sampled law is added apart)."""
_VEHICLE_STAGES = (ROTORS, MULTICOPTER_AIR, SENSING)
"""The stages whose blocks are the vehicle's (:func:`~fwemu_drake.run.boundary.build_vehicle_diagram`): the
rotors, the air at the multicopter, and its sensors and estimator (the software reads the state the vehicle
reports)."""


@dataclasses.dataclass
class FlightSoftwareDiagram:
    """The flight software's Diagram, with its blocks and the ports of the signals it logs.

    Its exported inputs are ``measured_state`` (15, the multicopter state the software read) and
    ``state_time`` (1, s, the time that state is of); its exported outputs ``thrust`` (1, N), ``torque``
    (3, N·m) and ``gimbal_rate`` (2, rad/s), the held commands.
    """

    diagram: Diagram
    blocks: dict
    logged: dict[str, OutputPort]
    """The signals the software logs at its ticks, by name: the ports of the diagram's blocks (python mode's:
    every logged signal but :data:`VEHICLE_SIGNALS`)."""
    resolved: ResolvedScenario
    complete_log: Callable[[np.ndarray, dict], dict] | None = None
    """For a software that logs other signals than the run's (the compiled one), ``(t, rows) → signals``: the
    run's logged signals but :data:`VEHICLE_SIGNALS` from what it logged (name → (size, k)) at the times ``t``."""
    polynomials: object = None
    """The compiled software's reference polynomials (:class:`~fwemu_drake.run.fast.reference.ReferencePolynomials`)."""


def add_software_allocation(w: PythonWiring) -> None:
    """Saturating rotors: the software's own copy of their allocation (``software_allocation``, a
    :class:`~fwemu_drake.systems.rotor_actuation.RotorActuation` without lag) of the held command, whose
    ``Σ f*`` the compensator's anti-windup reads, as a flight stack's allocator knows its saturation on board."""
    allocation = w.blocks["software_allocation"] = w.add("software_allocation",
                                                         rotor_actuation(w.resolved, lagged=False))
    w.builder.Connect(w.thrust, allocation.get_thrust_input_port())
    w.builder.Connect(w.torque, allocation.get_torque_input_port())
    connect_held_anti_windup(w, allocation.get_allocated_thrust_output_port())


def build_flight_software_diagram(resolved: ResolvedScenario, max_state_age_s: float) -> FlightSoftwareDiagram:
    """Builds the flight software of a sampled scenario (``controller.rate_hz``) as one Diagram.

    Args:
        resolved: the resolved scenario (with a rate).
        max_state_age_s: the oldest state (s) the software takes; the predictor (unless
            ``controller.predict_latency`` is false) propagates each state over its age, up to this.

    Raises:
        ValueError: the scenario has no rate, or asks for a stage whose blocks are not software alone.
    """
    if resolved.scenario.controller.rate_hz is None:
        raise ValueError("the flight software needs 'controller.rate_hz'")
    builder = DiagramBuilder()
    wiring = core_wiring(builder, resolved, multicopter=False)
    state_in = builder.AddNamedSystem("measured_state", PassThrough(MULTICOPTER_STATE_SIZE))
    time_in = builder.AddNamedSystem("state_time", PassThrough(1))
    builder.ExportInput(state_in.get_input_port(), "measured_state")
    builder.ExportInput(time_in.get_input_port(), "state_time")
    wiring.sensed_state = state_in.get_output_port()
    for stage in wanted_stages(resolved):
        if stage in _SOFTWARE_STAGES:
            stage.wirings["python"](wiring)
        elif stage is SAMPLED_LAW:
            add_command_hold(wiring, clocked=False)
        elif stage is SAMPLED_STATE:
            add_sampled_state(wiring, time_in.get_output_port(), max_state_age_s)
        elif stage is ROTORS and rotors_saturate(resolved):
            add_software_allocation(wiring)
        elif stage not in _VEHICLE_STAGES:
            raise ValueError(f"the flight software on its own does not run the {stage.name} stage")
    connect_aircraft_side(wiring)
    blocks, connect = wiring.blocks, builder.Connect
    controller, compensator = blocks["controller"], blocks["compensator"]
    connect(wiring.reference, controller.get_reference_input_port())
    connect(wiring.sensed_state, controller.get_multicopter_state_input_port())
    connect(compensator.get_state_output_port(), controller.get_compensator_state_input_port())
    connect(wiring.thrust_second_derivative, compensator.get_thrust_second_derivative_input_port())
    for name, port in (("thrust", wiring.thrust), ("torque", wiring.torque), ("gimbal_rate", wiring.gimbal_rate)):
        builder.ExportOutput(port, name)
    diagram = builder.Build()
    diagram.set_name(f"flight_software_{resolved.scenario.name}")
    return FlightSoftwareDiagram(diagram, blocks, {**core_logged_ports(blocks), **wiring.logged}, resolved)
