"""Both sides of the vehicle boundary, one step at a time: the flight software's ticks and the vehicle's plant.

This module owns :class:`FlightSoftware` (the software's Diagram, python mode's or the compiled one, ticked by
its caller and integrated between ticks with ``controller.software_integrator``), :func:`build_vehicle_diagram`
and :class:`Vehicle` (the multicopter-gimbal plant, its air and its sensors under held commands, integrated with the
scenario's ``simulator_config``). :mod:`~fwemu_drake.run.serve` runs them against the wall clock, in one process
or across a MAVLink link.
"""

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Multiplexer, PassThrough

from ..layouts import (
    COMMAND_GIMBAL_RATE,
    COMMAND_PORTS,
    COMMAND_THRUST,
    COMMAND_TORQUE,
    FW_POSITION,
    FW_QUATERNION,
    REF_POSITION,
)
from ..models.multicopter import camera_pose
from ..models.sampled import thrust_only_command
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from .diagram import multicopter_plant, put_rotors_on_command
from .fast.flight_software import CompiledMulticopterDynamics, build_compiled_flight_software_diagram
from .flight_software import build_flight_software_diagram
from .sensing import add_sensing, start_sensing
from .stages import (
    MULTICOPTER_AIR,
    ROTORS,
    SAMPLED_LAW,
    SAMPLED_STATE,
    STAGES,
    WIND_OBSERVER,
    PythonWiring,
    rotor_actuation,
)
from .weather import seed_random_source


def software_refusal(resolved: ResolvedScenario) -> str | None:
    """Why the flight software on its own cannot run ``resolved`` (naming the field to change), or None."""
    gains = resolved.scenario.controller
    if gains.rate_hz is None:
        return "'controller.rate_hz' is not set: the flight software runs at a rate (e.g. 'controller: {rate_hz: 250}')"
    mode = resolved.scenario.simulation_mode
    if mode == "fast" and WIND_OBSERVER.wanted(resolved):
        return ("'controller.wind_observer_poles' with the flight software on its own runs in python mode only: "
                "set 'simulation_mode: python'")
    for stage in STAGES:
        if stage in (SAMPLED_LAW, SAMPLED_STATE, ROTORS) or not stage.wanted(resolved):  # the rotors are the vehicle's
            continue
        if mode not in stage.wirings:
            return stage.refusal_for(resolved, mode)
    return None


class FlightSoftware:
    """The flight software, run one tick at a time: read a state, send held commands, integrate to the next tick.

    A ``simulation_mode: python`` scenario runs the Python blocks (:func:`build_flight_software_diagram`); a
    ``fast`` one the compiled systems
    (:func:`~fwemu_drake.run.fast.flight_software.build_compiled_flight_software_diagram`).

    Each tick ``k`` (at ``t_k = k / rate_hz``) is :meth:`tick` (the law and the hold, on the state given) then
    :meth:`advance` (the aircraft and the compensator integrated to ``t_{k+1}``, which the next tick needs and
    which can run while the software waits for it). Its integrator is ``controller.software_integrator`` in
    fixed steps of ``1 / (rate_hz · software_steps_per_period)``.
    """

    def __init__(self, resolved: ResolvedScenario, max_state_age_s: float):
        """Builds the software's Diagram (:func:`build_flight_software_diagram`) and starts it at ``t = 0``."""
        gains = resolved.scenario.controller
        if resolved.scenario.simulation_mode == "fast":
            self.built = build_compiled_flight_software_diagram(resolved, max_state_age_s)
        else:
            self.built = build_flight_software_diagram(resolved, max_state_age_s)
        self.period_s = 1.0 / gains.rate_hz
        self.tick_index = 0
        diagram = self.built.diagram
        self._simulator = Simulator(diagram)
        step = self.period_s / gains.software_steps_per_period
        integrator = ResetIntegratorFromFlags(self._simulator, gains.software_integrator, step)
        integrator.set_fixed_step_mode(True)
        self._context = self._simulator.get_mutable_context()
        self._state_in = diagram.GetInputPort("measured_state")
        self._time_in = diagram.GetInputPort("state_time")
        self._state_in.FixValue(self._context, resolved.start.multicopter)
        self._time_in.FixValue(self._context, [0.0])
        self._outputs = [diagram.GetOutputPort(name) for name in COMMAND_PORTS]
        self._updated = diagram.AllocateDiscreteVariables()
        hold = self.built.blocks["command_hold"]
        self._hold_context = hold.GetMyContextFromRoot(self._context)
        self._hold_inputs = [hold.get_input_port(i) for i in range(hold.num_input_ports())]
        self._prepared = None
        self._held_signals = {name: port for name, port in self.built.logged.items() if port.get_system() is hold}
        self._law_signals = {name: port for name, port in self.built.logged.items() if name not in self._held_signals}
        self._simulator.Initialize()

    @property
    def time_s(self) -> float:
        """The software's time (s): ``t_k`` of the tick it is at."""
        return self._context.get_time()

    def tick(self, state: np.ndarray, state_time_s: float, log: bool = False) -> tuple[np.ndarray, dict | None]:
        """Runs tick ``k`` on ``state`` (15, the multicopter state of ``state_time_s``, s).

        Returns its held command ``[T (N), τ (3, N·m), gimbal rates (2, rad/s)]`` for ``[t_k, t_{k+1})`` and,
        with ``log``, the software's logged signals at the tick (every
        :data:`~fwemu_drake.run.log.LOGGED_SIGNALS` but :data:`VEHICLE_SIGNALS`, and the stages' own, by name;
        the law's as the hold read them, the commands as held), else None."""
        if self._prepared != float(state_time_s):
            self._take(state, state_time_s)
        self._prepared = None
        signals = self._signals(self._law_signals) if log else None  # the update reads them from the cache
        self.built.diagram.CalcForcedDiscreteVariableUpdate(self._context, self._updated)
        self._context.SetDiscreteState(self._updated)
        if log:
            signals.update(self._signals(self._held_signals))
        return self.command(), signals

    def prepare(self, state: np.ndarray, state_time_s: float) -> None:
        """Computes the next tick's law on ``state`` (of ``state_time_s``, s) ahead of it, between ticks: the tick
        that then reads a state of the same time sends it from Drake's caches (call after :meth:`advance`)."""
        self._take(state, state_time_s)
        for port in self._hold_inputs:
            port.Eval(self._hold_context)
        self._prepared = float(state_time_s)

    def _take(self, state: np.ndarray, state_time_s: float) -> None:
        self._state_in.FixValue(self._context, np.asarray(state, dtype=float))
        self._time_in.FixValue(self._context, [float(state_time_s)])

    def command(self) -> np.ndarray:
        """The command held now (before the first tick, the start's thrust and zero torque and rates)."""
        return np.concatenate([port.Eval(self._context) for port in self._outputs])

    def advance(self) -> None:
        """Integrates the aircraft and the compensator to the next tick, ``t_{k+1}``."""
        self.tick_index += 1
        self._prepared = None
        self._simulator.AdvanceTo(self.tick_index * self.period_s)

    def camera_reference_position(self, t_s: float, signals: dict) -> np.ndarray:
        """The aircraft camera's position ``p_AC`` (3, m, W) at ``t_s`` (s): from a tick's logged ``signals``, or
        the compiled software's polynomials where it does not log the reference."""
        if "reference" in signals:
            return signals["reference"][REF_POSITION]
        x_A = self.built.polynomials.aircraft_states_at(np.array([t_s]))[:, 0]
        R_WA = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
        return x_A[FW_POSITION] + R_WA @ self.built.resolved.aircraft_camera_lever_arm_m

    def _signals(self, ports: dict) -> dict[str, np.ndarray]:
        return {name: np.array(port.Eval(port.get_system().GetMyContextFromRoot(self._context)))
                for name, port in ports.items()}


def build_vehicle_diagram(resolved: ResolvedScenario) -> tuple[Diagram, dict]:
    """Builds the vehicle's side: with ``multicopter.actuation: rotors`` its rotors (``rotors``, the allocation
    and the motors' lag between the commands and the plant), the multicopter-gimbal plant (``resolved.plant``),
    the air at it when it moves
    (``multicopter_wind``, its turbulence) and, with ``multicopter.sensing``, its sensors and estimator
    (:func:`~fwemu_drake.run.sensing.add_sensing`; the estimator predicts with the commands the vehicle holds),
    as a flight stack's estimator runs on the vehicle. Returns the Diagram and its blocks by name (the sensing
    chain's :class:`~fwemu_drake.run.sensing.SensingBlocks` under ``sensing``). In still air and on ideal
    actuation a ``simulation_mode: fast`` scenario's plant is compiled (the plant's ``ToSymbolic()`` dynamics).

    Its exported inputs are ``thrust`` (1, N), ``torque`` (3, N·m) and ``gimbal_rate`` (2, rad/s); its exported
    outputs ``state`` (15, the plant's) and ``reported_state`` (15, what the vehicle reports: the measurement or
    estimate with sensing, else the plant's state).
    """
    builder = DiagramBuilder()
    commands = {}
    for name, size in zip(COMMAND_PORTS, (1, 3, 2)):
        received = builder.AddNamedSystem(name, PassThrough(size))
        builder.ExportInput(received.get_input_port(), name)
        commands[name] = received.get_output_port()
    compiled = (resolved.scenario.simulation_mode == "fast" and not MULTICOPTER_AIR.wanted(resolved)
                and not ROTORS.wanted(resolved))
    if compiled:
        plant = builder.AddNamedSystem("multicopter", CompiledMulticopterDynamics(resolved, resolved.plant).system)
        mux = builder.AddSystem(Multiplexer([1, 3, 2]))
        builder.Connect(mux.get_output_port(), plant.get_input_port())
        for i, port in enumerate(commands.values()):
            builder.Connect(port, mux.get_input_port(i))
        state = plant.get_output_port()
        blocks = {"multicopter": plant}
    else:
        plant = builder.AddNamedSystem("multicopter", multicopter_plant(resolved))
        wiring = PythonWiring(builder, resolved, {"multicopter": plant}, None, plant.get_state_output_port(), None,
                              None)
        if MULTICOPTER_AIR.wanted(resolved):
            MULTICOPTER_AIR.wirings["python"](wiring)
        received = dict(commands)
        if ROTORS.wanted(resolved):
            actuation = builder.AddNamedSystem("rotors", rotor_actuation(resolved))
            for name in ("thrust", "torque"):
                builder.Connect(commands[name], actuation.GetInputPort(name))
                received[name] = actuation.GetOutputPort(name)
            wiring.blocks["rotor_actuation"] = actuation
        for name, port in received.items():
            builder.Connect(port, plant.GetInputPort(name))
        state = plant.get_state_output_port()
        blocks = wiring.blocks
    reported = state
    if resolved.sensed:
        sensing = blocks["sensing"] = add_sensing(builder, resolved.scenario.multicopter.sensing, resolved.multicopter,
                                                  state, resolved.start.multicopter)
        if sensing.estimator is not None:
            for name, port in commands.items():
                builder.Connect(port, sensing.estimator.GetInputPort(name))
        reported = sensing.state_port
    builder.ExportOutput(state, "state")
    builder.ExportOutput(reported, "reported_state")
    diagram = builder.Build()
    diagram.set_name(f"vehicle_{resolved.scenario.name}" + ("_compiled" if compiled else ""))
    return diagram, blocks


class Vehicle:
    """The vehicle's side, simulated: held commands in, the plant (and its sensors) integrated with the
    scenario's ``simulator_config``; its state, what it reports and its camera pose out."""

    def __init__(self, resolved: ResolvedScenario):
        """Builds the vehicle (:func:`build_vehicle_diagram`) at the start, holding the start's thrust."""
        self.diagram, self.blocks = build_vehicle_diagram(resolved)
        self._simulator = Simulator(self.diagram)
        ApplySimulatorConfig(resolved.scenario.simulator_config, self._simulator)
        self._context = self._simulator.get_mutable_context()
        noise = self.blocks.get("turbulence_noise")
        if noise is not None:
            seed_random_source(noise, self._context, resolved.scenario.multicopter.turbulence.seed)
        if "sensing" in self.blocks:
            start_sensing(self.blocks["sensing"], self._context, resolved.start.multicopter)
        self._inputs = [self.diagram.GetInputPort(name) for name in COMMAND_PORTS]
        self.apply(thrust_only_command(resolved.start.compensator[0]))
        self._state_out = self.diagram.GetOutputPort("state")
        self._reported_out = self.diagram.GetOutputPort("reported_state")
        plant = self.blocks["multicopter"]
        plant.GetMyMutableContextFromRoot(self._context).SetContinuousState(resolved.start.multicopter)
        put_rotors_on_command(self.blocks.get("rotor_actuation"), self._context)  # as the simulated run's
        self._camera = (resolved.plant_camera_lever_arm_m, resolved.camera_offset_C)
        self._simulator.Initialize()

    @property
    def time_s(self) -> float:
        """The vehicle's simulated time (s)."""
        return self._context.get_time()

    def apply(self, command: np.ndarray) -> None:
        """Holds ``command`` ``[T (N), τ (3, N·m), gimbal rates (2, rad/s)]`` from now on."""
        command = np.asarray(command, dtype=float)
        self._inputs[0].FixValue(self._context, command[COMMAND_THRUST:COMMAND_THRUST + 1])
        self._inputs[1].FixValue(self._context, command[COMMAND_TORQUE])
        self._inputs[2].FixValue(self._context, command[COMMAND_GIMBAL_RATE])

    def advance_to(self, t_s: float) -> None:
        """Integrates the plant to ``t_s`` (s) under the command held."""
        if t_s > self._context.get_time():
            self._simulator.AdvanceTo(t_s)

    def state(self) -> np.ndarray:
        """The multicopter state ``x_M`` (15) now."""
        return np.array(self._state_out.Eval(self._context))

    def reported_state(self) -> np.ndarray:
        """What the vehicle reports of its state now (15): with ``multicopter.sensing`` the measurement or the
        estimate, else :meth:`state`."""
        return np.array(self._reported_out.Eval(self._context))

    def camera_pose(self) -> np.ndarray:
        """The camera pose ``[p_WC (3, m), q_WC (4)]`` now."""
        return camera_pose(self.state(), *self._camera)

