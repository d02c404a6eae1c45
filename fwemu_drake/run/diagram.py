"""Builders that wire the five blocks into Drake Diagrams (SPEC §6–§8).

This module owns :func:`build_emulation_diagram`, the pilot's input schedule
(:func:`pilot_schedule`), the aircraft's start (:func:`aircraft_initial_state`)
and the start on the reference (:func:`set_initial_conditions`). Users who
build their own diagrams can reuse the last three with their own wiring.
"""

import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, VectorLogSink

from .compensator import DynamicCompensator
from .dfl_controller import DflController, InitialState, initial_state_on_reference
from .fixed_wing import FixedWingPlant, TrimPoint, trim_level_flight
from .multicopter_gimbal import MulticopterGimbalPlant
from .params import FixedWingParams, MulticopterParams
from .reference import FastCameraReference, ReferenceCameraExtractor
from .scenario import Scenario, aircraft_params, multicopter_params


def aircraft_initial_state(scenario: Scenario, params: FixedWingParams) -> tuple[np.ndarray, TrimPoint]:
    """Returns the aircraft's initial state (13) and the trim it comes from (SPEC §8).

    Trimmed wings level for ``aircraft.trim_elevator_rad``, heading +x, at
    ``aircraft.initial_position_m``; ``initial_speed_m_s`` (if set) rescales
    the velocity and keeps the attitude.
    """
    trim = trim_level_flight(params, elevator_rad=scenario.aircraft.trim_elevator_rad)
    x = trim.state.copy()
    x[0:3] = scenario.aircraft.initial_position_m
    if scenario.aircraft.initial_speed_m_s is not None:
        x[7:10] *= scenario.aircraft.initial_speed_m_s / trim.speed_m_s
    return x, trim


def pilot_schedule(scenario: Scenario, trim: TrimPoint) -> tuple[np.ndarray, np.ndarray]:
    """Returns the pilot's piecewise-constant input ``u_A(t)`` as (times (k,), inputs (4, k)).

    Starts from the trim input; each step replaces the inputs it names from its
    ``time_s`` on. The last column holds until ``duration_s``.
    """
    times, inputs = [0.0], [trim.control.copy()]
    for step in scenario.pilot:
        u = inputs[-1].copy()
        for i, field in enumerate(("thrust_N", "aileron_rad", "elevator_rad", "rudder_rad")):
            value = getattr(step, field)
            if value is not None:
                u[i] = value
        if step.time_s <= times[-1]:
            inputs[-1] = u
        else:
            times.append(step.time_s)
            inputs.append(u)
    times.append(max(scenario.duration_s, times[-1] + 1e-9))
    inputs.append(inputs[-1])
    return np.array(times), np.column_stack(inputs)


class PilotSchedule(LeafSystem):
    """The pilot's piecewise-constant input ``u_A(t)`` as a held discrete state, changed exactly at its steps.

    .. pydrake_system::

        name: PilotSchedule
        output_ports:
        - aircraft_control

    ``aircraft_control`` (4): ``[F (N), δa, δe, δr (rad)]``. Unlike a
    ``TrajectorySource`` of a zero-order-hold trajectory, whose value at a
    step's own time is already the new one, the held state makes the
    simulator stop at every step and gives every integrator stage up to it
    the old input, so the flight is integrated to the integrator's order
    across the step (a source read at a stage on the step would cost the
    whole step a first-order error). One timed update per step time.

    Args:
        times: step times (s), first 0 (from :func:`pilot_schedule`; a last
            entry at or beyond the end of the run is ignored as a step).
        inputs: the inputs (4, k) from each time on.
    """

    def __init__(self, times: np.ndarray, inputs: np.ndarray):
        LeafSystem.__init__(self)
        self.times, self.inputs = np.asarray(times, dtype=float), np.asarray(inputs, dtype=float)
        state = self.DeclareDiscreteState(self.inputs[:, 0])
        self.DeclareStateOutputPort("aircraft_control", state)
        for k in range(1, len(self.times) - 1):  # each step fires once: offset at its time, period beyond the run
            self.DeclarePeriodicDiscreteUpdateEvent(1e12, float(self.times[k]), self._updater(k))

    def _updater(self, k: int):
        def update(context, discrete_state):
            discrete_state.set_value(self.inputs[:, k])
        return update


@dataclasses.dataclass
class EmulationDiagram:
    """A built emulation: the Diagram, its named blocks and loggers, and what it was built from."""

    diagram: Diagram
    fixed_wing: FixedWingPlant
    reference_extractor: ReferenceCameraExtractor
    controller: DflController
    compensator: DynamicCompensator
    multicopter: MulticopterGimbalPlant
    loggers: dict[str, VectorLogSink]
    """Named loggers: ``aircraft_state``, ``aircraft_control``, ``air_data``,
    ``reference``, ``multicopter_state``, ``camera_pose``, ``compensator_state``,
    ``thrust_second_derivative``, ``torque``, ``gimbal_rate``, ``commanded_v``,
    ``decoupling_matrix`` (all sampled every ``log_period_s``)."""
    scenario: Scenario
    aircraft_params: FixedWingParams
    multicopter_params: MulticopterParams
    trim: TrimPoint
    aircraft_initial_state: np.ndarray


def connect_multicopter_side(builder: DiagramBuilder, reference_port, controller: DflController,
                             compensator: DynamicCompensator, multicopter: MulticopterGimbalPlant) -> None:
    """Wires the closed loop: reference → controller → compensator and multicopter, states back.

    Args:
        builder: the builder holding the three systems.
        reference_port: an output port carrying the camera reference ``v_MC`` (25).
    """
    builder.Connect(reference_port, controller.get_reference_input_port())
    builder.Connect(multicopter.get_state_output_port(), controller.get_multicopter_state_input_port())
    builder.Connect(compensator.get_state_output_port(), controller.get_compensator_state_input_port())
    builder.Connect(controller.get_thrust_second_derivative_output_port(),
                    compensator.get_thrust_second_derivative_input_port())
    builder.Connect(compensator.get_thrust_output_port(), multicopter.get_thrust_input_port())
    builder.Connect(controller.get_torque_output_port(), multicopter.get_torque_input_port())
    builder.Connect(controller.get_gimbal_rate_output_port(), multicopter.get_gimbal_rate_input_port())


def build_emulation_diagram(scenario: Scenario) -> EmulationDiagram:
    """Builds the closed-loop emulation Diagram of a scenario.

    Subsystems (by name): ``pilot`` (u_A schedule), ``wind``, ``fixed_wing``,
    ``reference_extractor``, ``controller``, ``compensator``, ``multicopter``,
    and one ``VectorLogSink`` per entry of :attr:`EmulationDiagram.loggers`
    (named ``<signal>_log``).
    """
    fw_params, mc_params = aircraft_params(scenario), multicopter_params(scenario)
    x_A0, trim = aircraft_initial_state(scenario, fw_params)
    times, inputs = pilot_schedule(scenario, trim)
    start = start_on_reference(scenario, fw_params, mc_params, x_A0, inputs[:, 0])

    builder = DiagramBuilder()
    pilot = builder.AddNamedSystem("pilot", PilotSchedule(times, inputs))
    wind = builder.AddNamedSystem("wind", ConstantVectorSource(np.asarray(scenario.aircraft.wind_velocity_m_s)))
    fixed_wing = builder.AddNamedSystem("fixed_wing", FixedWingPlant(fw_params, default_state=x_A0))
    extractor = builder.AddNamedSystem(
        "reference_extractor", ReferenceCameraExtractor(fw_params, scenario.aircraft.camera_lever_arm_m))
    controller = builder.AddNamedSystem(
        "controller", DflController(mc_params, scenario.controller, scenario.multicopter.camera_lever_arm_m))
    compensator = builder.AddNamedSystem("compensator", DynamicCompensator(*start.compensator))
    multicopter = builder.AddNamedSystem("multicopter", MulticopterGimbalPlant(
        mc_params, scenario.multicopter.camera_lever_arm_m, default_state=start.multicopter))

    builder.Connect(pilot.get_output_port(), fixed_wing.get_control_input_port())
    builder.Connect(wind.get_output_port(), fixed_wing.get_wind_velocity_input_port())
    builder.Connect(fixed_wing.get_state_output_port(), extractor.get_aircraft_state_input_port())
    builder.Connect(pilot.get_output_port(), extractor.get_aircraft_control_input_port())
    builder.Connect(wind.get_output_port(), extractor.get_wind_velocity_input_port())
    connect_multicopter_side(builder, extractor.get_reference_output_port(), controller, compensator, multicopter)

    signals = {
        "aircraft_state": fixed_wing.get_state_output_port(),
        "aircraft_control": pilot.get_output_port(),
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
    loggers = {}
    for name, port in signals.items():
        logger = LogVectorOutput(port, builder, publish_period=scenario.log_period_s)
        logger.set_name(f"{name}_log")
        loggers[name] = logger
    diagram = builder.Build()
    diagram.set_name(f"emulation_{scenario.name}")
    return EmulationDiagram(diagram, fixed_wing, extractor, controller, compensator, multicopter, loggers,
                            scenario, fw_params, mc_params, trim, x_A0)


def start_on_reference(scenario: Scenario, fw_params: FixedWingParams, mc_params: MulticopterParams,
                       x_A0: np.ndarray, control0: np.ndarray) -> InitialState:
    """The extended multicopter state on the aircraft camera's reference at t = 0, plus the scenario's offset."""
    extractor = FastCameraReference(fw_params, np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float))
    reference = extractor(np.asarray(x_A0, dtype=float), np.asarray(control0, dtype=float),
                          np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float))
    return initial_state_on_reference(reference, mc_params, np.asarray(scenario.multicopter.camera_lever_arm_m),
                                      np.asarray(scenario.multicopter.initial_position_offset_m))


def set_initial_conditions(emulation: EmulationDiagram, context: Context) -> InitialState:
    """Starts the aircraft trimmed and the multicopter on its camera reference (SPEC §7).

    The blocks' default states already are this start, so a default context
    needs no call; use it on a context whose state was changed. The
    multicopter's position gets the scenario's ``initial_position_offset_m``.

    Returns:
        The extended multicopter state that was set.
    """
    scenario = emulation.scenario
    _, inputs = pilot_schedule(scenario, emulation.trim)
    x_A0 = emulation.aircraft_initial_state
    start = start_on_reference(scenario, emulation.aircraft_params, emulation.multicopter_params, x_A0, inputs[:, 0])
    diagram = emulation.diagram
    diagram.GetMutableSubsystemContext(emulation.fixed_wing, context).SetContinuousState(x_A0)
    diagram.GetMutableSubsystemContext(emulation.multicopter, context).SetContinuousState(start.multicopter)
    diagram.GetMutableSubsystemContext(emulation.compensator, context).SetContinuousState(start.compensator)
    return start


def canonical_graphviz(text: str) -> str:
    """Returns Graphviz text with Drake's per-process system ids renumbered in order of appearance.

    ``GetGraphvizString`` names nodes by system id (``s12``, ``cluster7diagram``),
    which depend on how many systems the process built before; renumbering
    makes the text a stable description of the diagram's structure. Edges come
    out in an order that varies between processes, so each run of edge lines is
    sorted.
    """
    numbers: dict[str, str] = {}

    def renumber(match: re.Match) -> str:
        number = numbers.setdefault(match.group(2), str(len(numbers)))
        return match.group(1) + number

    lines = re.sub(r"(?<![A-Za-z0-9])(s|_|cluster)(\d+)", renumber, text).split("\n")
    out: list[str] = []
    edges: list[str] = []
    for line in lines + [""]:
        if " -> " in line:
            edges.append(line)
            continue
        out += sorted(edges)
        edges = []
        out.append(line)
    return "\n".join(out[:-1])


def emulation_graphviz(scenario: Scenario | None = None, mode: str = "python") -> str:
    """The closed-loop emulation Diagram of ``scenario`` (default: SPEC §8's loop) as canonical Graphviz.

    ``mode``: ``"python"`` (:func:`build_emulation_diagram`) or ``"fast"``
    (:func:`~fwemu_drake.fast.build_fast_diagram`, which builds the reference on the way).
    """
    if scenario is None:
        from .scenario import PilotStep

        scenario = Scenario(name="loop", duration_s=12.0,
                            pilot=[PilotStep(time_s=0.0, thrust_N=2000.0, elevator_rad=-0.25)])
    if mode == "fast":
        from .fast import build_fast_diagram

        diagram = build_fast_diagram(scenario).diagram
    elif mode == "python":
        diagram = build_emulation_diagram(scenario).diagram
    else:
        raise ValueError(f"mode must be 'python' or 'fast', got {mode!r}")
    return canonical_graphviz(diagram.GetGraphvizString(max_depth=1))


DIAGRAM_FILES = {"python": "emulation", "fast": "emulation_fast"}
"""File stem of each mode's rendered Diagram in ``diagrams/``."""


def write_diagram_files(out_dir: str | Path = "diagrams") -> list[Path]:
    """Writes each mode's Diagram as ``.dot`` (:data:`DIAGRAM_FILES`) and, where Graphviz's ``dot`` is
    installed, as ``.svg`` and ``.png``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    dot = shutil.which("dot")
    for mode, stem in DIAGRAM_FILES.items():
        dot_path = out_dir / f"{stem}.dot"
        dot_path.write_text(emulation_graphviz(mode=mode))
        written.append(dot_path)
        if dot:
            for fmt in ("svg", "png"):
                path = out_dir / f"{stem}.{fmt}"
                subprocess.run([dot, f"-T{fmt}", str(dot_path), "-o", str(path)], check=True)
                written.append(path)
    return written
