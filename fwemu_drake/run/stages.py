"""The optional stages of an emulation, one list that every backend's builder iterates.

This module owns :data:`STAGES`, the :class:`Stage` type and the two wirings
the stages add themselves to: :class:`PythonWiring` (python mode's Diagram of
Python systems, :func:`~fwemu_drake.run.diagram.build_emulation_diagram`) and
:class:`FastWiring` (fast mode's compiled Diagram,
:func:`~fwemu_drake.run.fast.diagram.build_fast_diagram`). Each builder adds
its core (the aircraft's side, the controller, the compensator and the
multicopter), then every stage the scenario asks for, in the list's order,
then closes the loop. A stage replaces a signal of the wiring (the reference
the controller tracks, the state it reads, the commands the multicopter
receives) or adds a block beside the loop, and names what it logs. A backend
runs a scenario when it has a wiring for every stage the scenario asks for
(:func:`unsupported_stage`); a new stage, or a new backend, plugs in here.
"""

import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    Demultiplexer,
    DiscreteTimeDelay,
    Gain,
    Multiplexer,
    ZeroOrderHold,
)

from ..layouts import (
    COMMAND_PORTS,
    COMPENSATOR_STATE_SIZE,
    EXTENDED_STATE_SIZE,
    FAST_MULTICOPTER_OUTPUT_SIZE,
    INPUT_GIMBAL_RATE,
    INPUT_THRUST_ACCEL,
    INPUT_TORQUE,
    MULTICOPTER_STATE_SIZE,
    VELOCITY,
)
from ..models.sampled import latency_periods, thrust_only_command
from ..scenario.resolve import ResolvedScenario
from ..systems import (
    AircraftGusts,
    CameraRollPlanner,
    Clock,
    CommandHold,
    LatencyPredictor,
    LeverArmTarget,
    MulticopterWind,
    RotorActuation,
    WindObserver,
)
from .fast.compiled import (
    DragTermsStage,
    symbolic_input_map,
    symbolic_multicopter_wind,
    symbolic_sensed_side,
    symbolic_wind_observer,
)
from .baseline_stage import add_baseline, baseline_refusal
from .governor_stage import add_governor, governor_refusal
from .sensing import add_sensing
from .weather import add_multicopter_turbulence


class _Builds:
    """What both wirings do with their ``builder``: add a named block, mux ports, split one."""

    def add(self, name: str, system: LeafSystem) -> LeafSystem:
        """Adds ``system`` to the builder under ``name`` and returns it."""
        return self.builder.AddNamedSystem(name, system)

    def mux(self, sources: list[OutputPort]) -> OutputPort:
        """One port carrying ``sources`` end to end (the port itself when there is one)."""
        if len(sources) == 1:
            return sources[0]
        m = self.builder.AddSystem(Multiplexer([source.size() for source in sources]))
        for i, source in enumerate(sources):
            self.builder.Connect(source, m.get_input_port(i))
        return m.get_output_port()

    def split(self, port: OutputPort, sizes: list[int]) -> list[OutputPort]:
        """``port`` cut into consecutive pieces of ``sizes`` (their sum is its size)."""
        parts = self.builder.AddSystem(Demultiplexer(sizes))
        self.builder.Connect(port, parts.get_input_port())
        return [parts.get_output_port(i) for i in range(len(sizes))]


@dataclasses.dataclass
class PythonWiring(_Builds):
    """Python mode's Diagram while it is built: the builder, the blocks by name and the signals stages replace.

    ``blocks`` holds every block a caller reads later, by the name of its
    :class:`~fwemu_drake.run.diagram.EmulationDiagram` field (``pilot``, ``fixed_wing``,
    ``reference_extractor``, ``controller``, ``compensator``, ``multicopter`` and each stage's).
    """

    builder: DiagramBuilder
    resolved: ResolvedScenario
    blocks: dict
    reference: OutputPort
    """The camera reference ``v_MC`` (25) the controller tracks: the extractor's, or a stage's in its place."""
    sensed_state: OutputPort
    """The multicopter state ``x_M`` (15) the controller reads: the plant's, or a measurement or estimate."""
    thrust: OutputPort
    """The thrust ``T`` (N) the multicopter receives: the compensator's, or the rotors' realised one."""
    torque: OutputPort
    """The body torque ``τ`` (N·m) the multicopter receives: the controller's, or the rotors'."""
    gimbal_rate: OutputPort | None = None
    """The gimbal rates the multicopter receives: the controller's (None), or the sampled law's held ones."""
    thrust_second_derivative: OutputPort | None = None
    """The ``T̈`` the compensator integrates: the controller's (None), or the sampled law's held one."""
    aircraft_wind: OutputPort | None = None
    """The air at the aircraft (3, m/s, W): a stage's, else the constant wind the builder adds."""
    observed_state: OutputPort | None = None
    """What the wind observer reads when it is not ``sensed_state``: with the sampled law, the state the
    software had at the last tick, propagated."""
    camera_roll_target: OutputPort | None = None
    """With the three-axis gimbal, the planned camera roll (rad)."""
    aircraft_wind_readers: list = dataclasses.field(default_factory=list)
    """Input ports besides the aircraft's and the extractor's that read the air at the aircraft (the builder
    connects them once it is known)."""
    logged: dict = dataclasses.field(default_factory=dict)
    """Signals a stage adds to the log: name → output port."""

@dataclasses.dataclass
class FastWiring(_Builds):
    """Fast mode's Diagram while it is built: the builder, the signals stages replace and the inputs they add.

    The compiled law reads ``[side, law reference, law_extra…]``, the input map (with sensing)
    ``[side, law output, map_extra…]`` and the extended multicopter ``[commands, plant_extra…]``;
    the builder muxes each list into its system's one input port once every stage is added.
    """

    builder: DiagramBuilder
    resolved: ResolvedScenario
    plant_output: OutputPort
    """The extended multicopter's output ``[x_M, χ, R_WM]`` (26)."""
    side: OutputPort
    """What the law reads in that layout: the plant's output, or with sensing the sensed one."""
    commands: OutputPort
    """What drives the extended multicopter: the law's output, or with sensing the input map's ``û``."""
    blocks: dict = dataclasses.field(default_factory=dict)
    """The stages' blocks a backend reads later, by :class:`~fwemu_drake.run.fast.diagram.FastEmulation` field."""
    law_extra: list = dataclasses.field(default_factory=list)
    map_extra: list = dataclasses.field(default_factory=list)
    plant_extra: list = dataclasses.field(default_factory=list)
    input_map: object = None
    """With sensing, the input map's system (its input is muxed from ``side``, the law and ``map_extra``)."""
    wind_estimate: OutputPort | None = None
    """With the wind observer, its estimate ``[ŵ, ŵ̇, ŵ̈]`` (9, m/s…, W)."""
    logged: list = dataclasses.field(default_factory=list)
    """``(name, port)`` of every logged signal, in log order."""


@dataclasses.dataclass(frozen=True)
class Stage:
    """One optional part of the emulation: when a scenario asks for it, and how each backend wires it.

    ``wirings`` maps a backend's name (``simulation_mode``) to the function that adds the stage to that
    backend's wiring; a backend missing from it cannot run a scenario that asks for the stage, and
    ``refusal`` says why, naming the field to change.
    """

    name: str
    wanted: Callable[[ResolvedScenario], bool]
    wirings: dict
    refusal: Callable[[ResolvedScenario, str], str] | None = None

    def refusal_for(self, resolved: ResolvedScenario, backend: str) -> str | None:
        """Why ``backend`` cannot run this stage of ``resolved`` (None: it can, or the scenario does not ask)."""
        if backend in self.wirings or not self.wanted(resolved):
            return None
        if self.refusal is not None:
            return self.refusal(resolved, backend)
        return f"the {self.name} stage does not run in {backend} mode"


# --- the aircraft's turbulence ---------------------------------------------------------------------------

def _aircraft_turbulence_python(w: PythonWiring) -> None:
    gusts = w.add("wind", AircraftGusts(w.resolved.aircraft_gusts))
    w.aircraft_wind = gusts.get_wind_velocity_output_port()
    w.builder.Connect(gusts.get_wind_derivatives_output_port(),
                      w.blocks["reference_extractor"].get_wind_derivatives_input_port())


def _aircraft_turbulence_fast(w: FastWiring) -> None:
    """The gusts are in the reference polynomials, which fast mode builds from the aircraft's flight."""


AIRCRAFT_TURBULENCE = Stage("aircraft_turbulence", lambda r: r.aircraft_gusts is not None,
                            {"python": _aircraft_turbulence_python, "fast": _aircraft_turbulence_fast})


# --- the three-axis gimbal's camera roll planner ---------------------------------------------------------

def _planner_python(w: PythonWiring) -> None:
    r = w.resolved
    planner = w.blocks["camera_roll_planner"] = w.add("camera_roll_planner", CameraRollPlanner(
        r.multicopter.gravity_m_s2, r.feedback.camera_roll_planner_rate, r.start.planned_camera_roll))
    w.builder.Connect(w.reference, planner.get_reference_input_port())
    w.camera_roll_target = planner.get_camera_roll_target_output_port()
    w.builder.Connect(w.camera_roll_target, w.blocks["controller"].get_camera_roll_target_input_port())
    w.reference = planner.get_virtual_reference_output_port()


CAMERA_ROLL_PLANNER = Stage(
    "camera_roll_planner", lambda r: r.gimbal == "three_axis", {"python": _planner_python},
    lambda r, backend: "'multicopter.gimbal: three_axis' runs in python mode only: set 'simulation_mode: python'")


# --- the lever-arm target ---------------------------------------------------------------------------------

def _lever_arm_target_python(w: PythonWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    fixed_wing, pilot = w.blocks["fixed_wing"], w.blocks["pilot"]
    rate = r.feedback.camera_roll_planner_rate if w.camera_roll_target is not None else 0.0
    target = w.blocks["lever_arm_target"] = w.add("lever_arm_target", LeverArmTarget(
        r.aircraft, r.aircraft_camera_lever_arm_m, r.aircraft_constants.actuated, r.multicopter_camera_lever_arm_m,
        r.multicopter.gravity_m_s2, r.start.heading_sign, rate, r.camera_offset_C,
        r.scenario.multicopter.lever_arm_refinement_passes, r.lever_arm_preview))
    connect(w.reference, target.get_reference_input_port())
    if w.camera_roll_target is not None:
        connect(w.camera_roll_target, target.get_camera_roll_target_input_port())
    connect(fixed_wing.get_state_output_port(), target.get_aircraft_state_input_port())
    connect(pilot.get_aircraft_control_output_port(), target.get_aircraft_control_input_port())
    connect(pilot.get_command_piece_output_port(), target.get_command_piece_input_port())
    w.aircraft_wind_readers.append(target.get_wind_velocity_input_port())
    w.reference = target.get_reference_output_port()
    w.logged["lever_arm_error"] = target.get_lever_arm_error_output_port()


def _lever_arm_target_refusal(r: ResolvedScenario, backend: str) -> str:
    compensation = r.lever_arm_compensation
    if not any(r.multicopter_camera_lever_arm_m):
        return ("'multicopter.camera_offset_in_camera_m' is compensated by a position target only: set "
                "'simulation_mode: python' and 'multicopter.lever_arm_compensation' to preview or feedforward")
    default = " (the default with a lever arm)" if compensation == "preview" else ""
    return (f"'multicopter.lever_arm_compensation: {compensation}'{default} runs in python mode only: set "
            f"'simulation_mode: python', or 'multicopter.lever_arm_compensation: current_attitude' for {backend} "
            "mode")


LEVER_ARM_TARGET = Stage("lever_arm_target", lambda r: r.lever_arm_target, {"python": _lever_arm_target_python},
                         _lever_arm_target_refusal)


# --- the rotors -------------------------------------------------------------------------------------------

def rotors_saturate(resolved: ResolvedScenario) -> bool:
    """Whether the scenario's rotors are wired and can saturate (a finite ``max_thrust_N``): the compensator
    then follows what they realise (its anti-windup)."""
    return ROTORS.wanted(resolved) and bool(np.isfinite(resolved.multicopter.rotors.max_thrust_N))


def rotor_actuation(resolved: ResolvedScenario, lagged: bool = True) -> RotorActuation:
    """The scenario's rotors as a block (defaulting to an equal share of the start's thrust each), with the
    scenario's motor lag, or none (``lagged`` false: the allocation alone)."""
    rotors = resolved.multicopter.rotors
    return RotorActuation(rotors, np.full(rotors.count, resolved.start.compensator[0] / rotors.count),
                          resolved.scenario.multicopter.motor_time_constant_s if lagged else 0.0)


def _rotors_python(w: PythonWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    actuation = w.blocks["rotor_actuation"] = w.add("rotors", rotor_actuation(r))
    connect(w.thrust, actuation.get_thrust_input_port())
    connect(w.torque, actuation.get_torque_input_port())
    w.thrust, w.torque = actuation.get_thrust_output_port(), actuation.get_torque_output_port()
    realised = w.blocks["compensator"].get_realised_thrust_input_port()
    if realised is not None and "command_hold" in w.blocks:
        connect_held_anti_windup(w, actuation.get_allocated_thrust_output_port())
    elif realised is not None:
        connect(actuation.get_allocated_thrust_output_port(), realised)
    w.logged["rotor_thrust"] = actuation.get_rotor_thrust_output_port()
    w.logged["rotor_saturation"] = actuation.get_saturation_output_port()


ROTORS = Stage(
    "rotors", lambda r: r.scenario.multicopter.actuation == "rotors", {"python": _rotors_python},
    lambda r, backend: ("'multicopter.actuation: rotors' runs in python mode only (compiled, the saturating "
                        "allocation runs slower than python mode: docs/feasibility.md): set "
                        "'simulation_mode: python'"))


# --- the air at the multicopter ---------------------------------------------------------------------------

def _multicopter_air_python(w: PythonWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    s, multicopter = r.scenario.multicopter, w.blocks["multicopter"]
    air = w.blocks["multicopter_wind"] = w.add("multicopter_wind", MulticopterWind(
        s.wind_velocity_m_s, s.wind_reference_height_m, s.wind_shear_exponent,
        turbulence=r.multicopter_turbulence is not None, gimbal=r.gimbal))
    connect(multicopter.get_state_output_port(), air.get_multicopter_state_input_port())
    connect(air.get_wind_velocity_output_port(), multicopter.get_wind_velocity_input_port())
    if r.multicopter_turbulence is not None:
        noise, gusts = add_multicopter_turbulence(w.builder, r.multicopter_turbulence, s.turbulence.noise_period_s)
        w.blocks["turbulence_noise"] = noise
        connect(gusts, air.get_turbulence_input_port())
    w.logged["multicopter_wind"] = air.get_wind_velocity_output_port()


def _multicopter_air_fast(w: FastWiring) -> None:
    r = w.resolved
    air = w.blocks["multicopter_wind"] = w.add("multicopter_wind", symbolic_multicopter_wind(r))
    inputs = [w.plant_output]
    if r.multicopter_turbulence is not None:
        noise, gusts = add_multicopter_turbulence(w.builder, r.multicopter_turbulence,
                                                  r.scenario.multicopter.turbulence.noise_period_s)
        w.blocks["turbulence_noise"] = noise
        inputs.append(gusts)
    w.builder.Connect(w.mux(inputs), air.get_input_port())
    w.plant_extra.append(air.get_output_port())
    w.logged.append(("multicopter_wind", air.get_output_port()))


MULTICOPTER_AIR = Stage("multicopter_air", lambda r: r.multicopter_air_moves,
                        {"python": _multicopter_air_python, "fast": _multicopter_air_fast})


# --- sensing ----------------------------------------------------------------------------------------------

def _sensing_python(w: PythonWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    controller, compensator = w.blocks["controller"], w.blocks["compensator"]
    sensing = w.blocks["sensing"] = add_sensing(w.builder, r.scenario.multicopter.sensing, r.multicopter,
                                                w.blocks["multicopter"].get_state_output_port(), r.start.multicopter)
    w.sensed_state = w.logged["sensed_state"] = sensing.state_port
    # It predicts with the thrust and the commanded torque and gimbal rates: with a rate, the held ones, which
    # the sampled law wires.
    if sensing.estimator is not None and r.scenario.controller.rate_hz is None:
        connect(compensator.get_thrust_output_port(), sensing.estimator.get_thrust_input_port())
        connect(controller.get_torque_output_port(), sensing.estimator.get_torque_input_port())
        connect(controller.get_gimbal_rate_output_port(), sensing.estimator.get_gimbal_rate_input_port())


def _sensing_fast(w: FastWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    state, thrust, _ = w.split(w.plant_output, [MULTICOPTER_STATE_SIZE, 1,
                                                FAST_MULTICOPTER_OUTPUT_SIZE - MULTICOPTER_STATE_SIZE - 1])
    sensing = w.blocks["sensing"] = add_sensing(w.builder, r.scenario.multicopter.sensing, r.multicopter, state,
                                                r.start.multicopter)
    sensed_side = w.add("sensed_side", symbolic_sensed_side(r))
    connect(w.mux([sensing.state_port, w.plant_output]), sensed_side.get_input_port())
    w.side = sensed_side.get_output_port()
    w.logged.append(("sensed_side", w.side))
    w.input_map = w.add("input_map", symbolic_input_map(r))
    w.commands = w.input_map.get_output_port()
    if sensing.estimator is not None:  # it predicts with the thrust and the commanded torque and gimbal rates
        _, torque, gimbal_rate = w.split(w.commands, [INPUT_TORQUE.start - INPUT_THRUST_ACCEL,
                                                      INPUT_TORQUE.stop - INPUT_TORQUE.start,
                                                      INPUT_GIMBAL_RATE.stop - INPUT_GIMBAL_RATE.start])
        connect(thrust, sensing.estimator.get_thrust_input_port())
        connect(torque, sensing.estimator.get_torque_input_port())
        connect(gimbal_rate, sensing.estimator.get_gimbal_rate_input_port())


SENSING = Stage("sensing", lambda r: r.sensed, {"python": _sensing_python, "fast": _sensing_fast})


# --- the wind observer ------------------------------------------------------------------------------------

def _wind_observer_python(w: PythonWiring) -> None:
    r, connect = w.resolved, w.builder.Connect
    observer = w.blocks["wind_observer"] = w.add("wind_observer", WindObserver(
        r.multicopter, r.feedback.wind_observer, r.start.multicopter[VELOCITY], r.gimbal))
    connect(w.observed_state or w.sensed_state, observer.get_multicopter_state_input_port())
    connect(w.blocks["compensator"].get_state_output_port(), observer.get_compensator_state_input_port())
    connect(observer.get_wind_estimate_output_port(), w.blocks["controller"].get_wind_estimate_input_port())
    for name in ("latency_predictor", "observer_predictor"):  # the sampled law's propagate in the estimated air
        if name in w.blocks:
            connect(observer.get_wind_estimate_output_port(), w.blocks[name].get_wind_estimate_input_port())
    w.logged["wind_estimate"] = observer.get_wind_estimate_output_port()


def _wind_observer_fast(w: FastWiring) -> None:
    r = w.resolved
    if r.has_body_drag:
        # The body drag's |u| terms make the compiled observer's expressions so large that Drake's
        # feedthrough analysis alone takes tens of seconds: the Python block runs instead.
        observer = w.add("wind_observer", WindObserver(r.multicopter, r.feedback.wind_observer,
                                                       r.start.multicopter[VELOCITY]))
        state, compensator, _ = w.split(w.side, [MULTICOPTER_STATE_SIZE, COMPENSATOR_STATE_SIZE,
                                                 FAST_MULTICOPTER_OUTPUT_SIZE - EXTENDED_STATE_SIZE])
        w.builder.Connect(state, observer.get_multicopter_state_input_port())
        w.builder.Connect(compensator, observer.get_compensator_state_input_port())
        w.wind_estimate = observer.get_wind_estimate_output_port()
    else:
        observer = w.add("wind_observer", symbolic_wind_observer(r))
        w.builder.Connect(w.side, observer.get_input_port())
        w.wind_estimate = observer.get_output_port()
    w.blocks["wind_observer"] = observer
    w.logged.append(("wind_estimate", w.wind_estimate))


WIND_OBSERVER = Stage("wind_observer", lambda r: r.feedback.wind_observer is not None,
                      {"python": _wind_observer_python, "fast": _wind_observer_fast})


# --- drag -------------------------------------------------------------------------------------------------

def _drag_python(w: PythonWiring) -> None:
    """The drag is in the plant's and the controller's models (their blocks read the scenario's drag)."""


def _drag_fast(w: FastWiring) -> None:
    drag = w.blocks["drag_stage"] = w.add("drag_terms", DragTermsStage(w.resolved))
    w.builder.Connect(w.mux([w.side] + ([w.wind_estimate] if w.wind_estimate is not None else [])),
                      drag.get_input_port())
    w.law_extra.append(drag.get_output_port())
    (w.map_extra if w.input_map is not None else w.plant_extra).append(drag.get_output_port())
    w.logged.append(("drag_terms", drag.get_output_port()))


DRAG = Stage("drag", lambda r: r.has_drag, {"python": _drag_python, "fast": _drag_fast})


# --- the sampled law (flight software at a rate) ---------------------------------------------------------

def _latency_python(w: PythonWiring, port: OutputPort, latency_s: float, period_s: float) -> OutputPort:
    """``port`` as the software reads it at its ticks, ``latency_s`` old, with the time it is of: ``[state,
    time]`` (the state itself, stamped, without a latency).

    The state travels with the ``clock`` 's time (:class:`~fwemu_drake.systems.clock.Clock`), so that each
    state read comes stamped with its own time, between the ticks too. The hold reads at a tick before any
    block updates there, so a block that updates at the ticks passes on what it took one tick before.
    ``latency_s = n h + r`` (``0 ≤ r < h``): a ``latency_sampler`` (``ZeroOrderHold``) takes the state ``r``
    before each tick; ``n`` whole periods more are one tick's ``latency_hold`` (``ZeroOrderHold``) for one, or
    a ``latency_delay`` (``DiscreteTimeDelay`` of ``n − 1`` steps, which passes on its input ``n`` ticks old).
    :func:`~fwemu_drake.run.diagram.start_flight_software` fills them with the start, of t = 0."""
    whole, fraction = latency_periods(latency_s, period_s)
    clock = w.add("clock", Clock())
    port = w.mux([port, clock.get_time_output_port()])
    if fraction:
        sampler = w.blocks["latency_sampler"] = w.add("latency_sampler", ZeroOrderHold(
            period_s, port.size(), offset_sec=period_s - fraction))
        w.builder.Connect(port, sampler.get_input_port())
        port = sampler.get_output_port()
    if whole == 1:
        held = w.blocks["latency_hold"] = w.add("latency_hold", ZeroOrderHold(period_s, port.size()))
        w.builder.Connect(port, held.get_input_port())
        port = held.get_output_port()
    elif whole > 1:
        delay = w.blocks["latency_delay"] = w.add("latency_delay", DiscreteTimeDelay(period_s, whole - 1, port.size()))
        w.builder.Connect(port, delay.get_input_port())
        port = delay.get_output_port()
    return port


def _sampled_law_python(w: PythonWiring) -> None:
    add_command_hold(w)


def add_command_hold(w: PythonWiring, clocked: bool = True) -> None:
    """Adds the sampled law's ``command_hold`` between the law and what receives its commands (the rotors, or the
    multicopter), and the compensator's integration of the held ``T̈``. Unless ``clocked`` (the flight software
    on its own, :mod:`~fwemu_drake.run.flight_software`, whose caller ticks its blocks), it ticks every period."""
    r, connect = w.resolved, w.builder.Connect
    gains = r.scenario.controller
    controller, compensator = w.blocks["controller"], w.blocks["compensator"]
    hold = w.blocks["command_hold"] = w.add("command_hold", CommandHold(
        1.0 / gains.rate_hz, gains.hold, r.start.compensator[0], clocked))
    connect(controller.get_thrust_second_derivative_output_port(), hold.get_thrust_second_derivative_input_port())
    connect(compensator.get_state_output_port(), hold.get_compensator_state_input_port())
    connect(w.torque, hold.get_torque_input_port())
    connect(controller.get_gimbal_rate_output_port(), hold.get_gimbal_rate_input_port())
    w.thrust, w.torque = hold.get_thrust_output_port(), hold.get_torque_output_port()
    w.gimbal_rate = hold.get_gimbal_rate_output_port()
    w.thrust_second_derivative = hold.get_thrust_second_derivative_output_port()
    # What the vehicle receives is what the run logs.
    w.logged.update(thrust_second_derivative=w.thrust_second_derivative, torque=w.torque, gimbal_rate=w.gimbal_rate)


def connect_held_anti_windup(w: PythonWiring, allocated_thrust: OutputPort) -> None:
    """With the sampled law and saturating rotors, the compensator's anti-windup reads ``χ_T + (Σ f* − T_held)``:
    its own thrust less what the allocation ``f*`` of the held command took off it. (Its continuous reading,
    ``Σ f*``, would also pull ``χ_T`` towards the held thrust, which departs from it by ``Ṫ h/2`` within the
    rotors' range.) ``allocated_thrust`` is ``Σ f*`` (N) of the hold's command."""
    compensator, hold = w.blocks["compensator"], w.blocks["command_hold"]
    realised = w.add("held_realised_thrust", Adder(3, 1))
    taken = w.add("held_thrust_negated", Gain(-1.0, 1))
    w.builder.Connect(hold.get_thrust_output_port(), taken.get_input_port())
    for i, port in enumerate((compensator.get_thrust_output_port(), allocated_thrust, taken.get_output_port())):
        w.builder.Connect(port, realised.get_input_port(i))
    w.builder.Connect(realised.get_output_port(), compensator.get_realised_thrust_input_port())


def _sampled_state_python(w: PythonWiring) -> None:
    add_sampled_state(w)


def add_sampled_state(w: PythonWiring, state_time: OutputPort | None = None,
                      max_state_age_s: float | None = None) -> None:
    """Adds what the sampled law reads at its ticks: for a latency, the state's delay, stamped with the time each
    state is of, and ``latency_predictor`` (unless ``controller.predict_latency`` is false), which propagates
    each state over its own age; with the estimator, its inputs from the hold (it predicts with the commands the
    vehicle holds).

    With ``state_time`` (the flight software on its own, :mod:`~fwemu_drake.run.flight_software`), the state
    the law reads comes with the time it is of, from outside: no delay blocks, and states up to
    ``max_state_age_s`` old are propagated."""
    r, connect = w.resolved, w.builder.Connect
    gains = r.scenario.controller
    period = 1.0 / gains.rate_hz
    hold = w.blocks["command_hold"]
    held = {name: hold.GetOutputPort(name) for name in COMMAND_PORTS}
    clocked = state_time is None  # on its own, the software ticks its blocks itself
    windy = WIND_OBSERVER.wanted(r)

    def predicted(name: str, state: OutputPort, time: OutputPort, horizon_s: float) -> OutputPort:
        predictor = w.blocks[name] = w.add(name, LatencyPredictor(
            r.multicopter, period, horizon_s, thrust_only_command(r.start.compensator[0]), clocked=clocked,
            windy=windy))
        connect(state, predictor.get_delayed_state_input_port())
        for port_name, port in held.items():
            connect(port, predictor.GetInputPort(port_name))
        connect(time, predictor.get_state_time_input_port())
        return predictor.get_state_output_port()

    if not clocked:  # the observer reads the state between the ticks too, up to a period older
        if gains.predict_latency and max_state_age_s > 0.0:
            w.sensed_state = predicted("latency_predictor", w.sensed_state, state_time,
                                       max_state_age_s + (period if windy else 0.0))
    elif gains.latency_s > 0.0 or windy:
        stamped = _latency_python(w, w.sensed_state, gains.latency_s, period)
        if gains.latency_s > 0.0:
            state, time = w.split(stamped, [MULTICOPTER_STATE_SIZE, 1])
            w.sensed_state = (predicted("latency_predictor", state, time, gains.latency_s)
                              if gains.predict_latency else state)
        if windy:  # it reads, between the ticks, what the software had at the last one, as on its own
            latch = w.blocks["observer_state_latch"] = w.add("observer_state_latch", ZeroOrderHold(
                period, stamped.size()))
            connect(stamped, latch.get_input_port())
            state, time = w.split(latch.get_output_port(), [MULTICOPTER_STATE_SIZE, 1])
            w.observed_state = (predicted("observer_predictor", state, time, gains.latency_s + period)
                                if gains.predict_latency else state)
    sensing = w.blocks.get("sensing")
    if sensing is not None and sensing.estimator is not None:
        for name, port in held.items():
            connect(port, sensing.estimator.GetInputPort(name))


_SAMPLED = lambda r: r.scenario.controller.rate_hz is not None and r.scenario.controller.law == "dfl"  # noqa: E731

SAMPLED_LAW = Stage(
    "sampled_law", _SAMPLED, {"python": _sampled_law_python},
    lambda r, backend: (f"'controller.rate_hz' (the sampled law) runs in python mode only: set "
                        f"'simulation_mode: python', or leave out 'controller.rate_hz' for {backend} mode"))
SAMPLED_STATE = Stage("sampled_state", _SAMPLED, {"python": _sampled_state_python},
                      SAMPLED_LAW.refusal)


REFERENCE_GOVERNOR = Stage("reference_governor", lambda r: r.scenario.governor.enabled, {"python": add_governor},
                           governor_refusal)
BASELINE_LAW = Stage("baseline_law", lambda r: r.scenario.controller.law != "dfl", {"python": add_baseline},
                     baseline_refusal)
STAGES: tuple[Stage, ...] = (AIRCRAFT_TURBULENCE, REFERENCE_GOVERNOR, CAMERA_ROLL_PLANNER, LEVER_ARM_TARGET,
                             BASELINE_LAW, SAMPLED_LAW, ROTORS, SENSING, SAMPLED_STATE, WIND_OBSERVER, DRAG,
                             MULTICOPTER_AIR)
"""Every optional stage, in the order the builders add them. A stage may read what an earlier one set (the
lever-arm target the planner's roll, the wind observer the sensed state, the drag the estimate), and the
compiled systems' inputs follow this order (the extended multicopter reads the drag's terms, then the air).
The sampled law's hold comes before the rotors, which receive the held commands, and the state it reads
after the sensing: it delays what the vehicle reports, and the wind observer, software too, reads it."""


def wanted_stages(resolved: ResolvedScenario) -> list[Stage]:
    """The stages ``resolved`` asks for, in :data:`STAGES` order."""
    return [stage for stage in STAGES if stage.wanted(resolved)]


def unsupported_stage(resolved: ResolvedScenario, backend: str) -> str | None:
    """Why ``backend`` cannot run ``resolved``: the first stage it asks for that the backend has no wiring for,
    as a refusal naming the field; None when it has them all."""
    for stage in STAGES:
        reason = stage.refusal_for(resolved, backend)
        if reason is not None:
            return reason
    return None


def add_stages(wiring: PythonWiring | FastWiring, backend: str) -> None:
    """Adds every stage the wiring's scenario asks for with ``backend`` 's wiring function.

    Raises:
        ValueError: the backend has no wiring for a stage the scenario asks for (:func:`unsupported_stage`).
    """
    for stage in wanted_stages(wiring.resolved):
        if backend not in stage.wirings:
            raise ValueError(stage.refusal_for(wiring.resolved, backend))
        stage.wirings[backend](wiring)


def constant_aircraft_wind(w: PythonWiring) -> OutputPort:
    """The air at the aircraft when no stage set it: a ``wind`` source of the constant ``wind_W``."""
    return w.add("wind", ConstantVectorSource(w.resolved.wind_W)).get_output_port()
