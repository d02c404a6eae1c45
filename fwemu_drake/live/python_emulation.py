"""Python mode flown live: the emulation's Diagram with a live pilot, advanced a frame at a time, frozen at a limit.

This module owns :class:`PythonLiveEmulation` (what :class:`~fwemu_drake.live.session.LiveSession` advances for a
scenario in python mode) and :class:`FrozenFlight` (the aircraft alone, flown on while the emulation is frozen).

- **The pilot** is a :class:`~fwemu_drake.systems.live_pilot.LivePilot` in the pilot schedule's place, read
  every ``1/read_rate_hz`` at Drake's periodic event times.
- **The checks** are python mode's, at every integrator step (:func:`~fwemu_drake.run.python_mode.limits_monitor`);
  the last step they passed is kept, for the hover a freeze holds.
- **Pacing** is Drake's: ``Simulator.set_target_realtime_rate``.
"""

import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus

from ..layouts import REF_POSITION, REF_QUATERNION
from ..run.aircraft import symbolic_aircraft_system
from ..run.backend import ProgressReporter
from ..run.diagram import EmulationDiagram, build_emulation_diagram, start_random_sources, start_commands
from ..run.feasibility import EnvelopeMonitor
from ..run.live import COMMAND_LOWER, COMMAND_UPPER
from ..run.log import RunResult, SimulationStopped, StopKind
from ..run.metrics import finish_run, run_cost
from ..run.python_mode import collect_log, limits_monitor
from ..scenario.resolve import ResolvedScenario
from ..systems import LivePilot
from ..systems.live_pilot import PilotSource
from .frame import SessionFrame, SessionOptions, frozen_frame, hover_state


class FrozenFlight:
    """The aircraft alone (compiled), flown on from a state under the session's pilot while the emulation is
    frozen; paced to the wall clock as the session is."""

    def __init__(self, resolved: ResolvedScenario, source: PilotSource, read_period_s: float, time_s: float,
                 aircraft_state: np.ndarray, command: np.ndarray, realtime_rate: float):
        builder = DiagramBuilder()
        self.pilot = builder.AddNamedSystem("pilot", LivePilot(
            read_period_s, command, source, COMMAND_LOWER, COMMAND_UPPER, aircraft_state.size))
        aircraft = builder.AddNamedSystem("fixed_wing", symbolic_aircraft_system(
            resolved.aircraft, resolved.wind_W, resolved.aircraft_constants.actuated, gusts=resolved.aircraft_gusts))
        builder.Connect(self.pilot.get_aircraft_control_output_port(), aircraft.get_input_port())
        builder.Connect(aircraft.get_output_port(), self.pilot.GetInputPort("aircraft_state"))
        self.diagram, self._aircraft = builder.Build(), aircraft
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(resolved.scenario.simulator_config, self.simulator)
        context = self.simulator.get_mutable_context()
        context.SetTime(time_s)
        self._aircraft.GetMyMutableContextFromRoot(context).SetContinuousState(aircraft_state)
        self.pilot.GetMyMutableContextFromRoot(context).SetDiscreteState(np.asarray(command, dtype=float))
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.simulator.Initialize()

    def advance_to(self, time_s: float) -> None:
        """Flies on to ``time_s`` (s)."""
        self.simulator.AdvanceTo(time_s)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The aircraft's state and the pilot's held command now."""
        context = self.simulator.get_context()
        return (self._aircraft.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector(),
                self.pilot.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector())


class PythonLiveEmulation:
    """The emulation of ``resolved`` in python mode with ``source`` as its pilot, for a live session (see the module).

    Args:
        resolved: the scenario (python mode). Its ``limits.stop_at_vehicle_limits`` are the limits that freeze it.
        source: the pilot (:data:`~fwemu_drake.systems.live_pilot.PilotSource`).
        options: the session's rates.
        extend: systems of one's own added to the Diagram (``build_emulation_diagram(…, extend=…)``).
    """

    def __init__(self, resolved: ResolvedScenario, source: PilotSource, options: SessionOptions,
                 extend: Callable | None = None):
        self.resolved, self.options, self.source = resolved, options, source
        self.initial_command = resolved.pilot_input_at(0.0)
        self.pilot = LivePilot(1.0 / options.read_rate_hz, self.initial_command, source, COMMAND_LOWER,
                               COMMAND_UPPER, resolved.aircraft_initial_state.size)
        self.emulation: EmulationDiagram = build_emulation_diagram(resolved, pilot=self.pilot, extend=extend)
        self.simulator = Simulator(self.emulation.diagram)
        ApplySimulatorConfig(resolved.scenario.simulator_config, self.simulator)
        self.simulator.set_target_realtime_rate(options.realtime_rate)
        self.frozen: str | None = None
        self.stop: dict = {}
        self._frozen_flight: FrozenFlight | None = None

    def new_segment(self) -> None:
        """Starts again from the scenario's start: a fresh context, the pilot's reads emptied. A start beyond a
        limit freezes at once (:attr:`frozen`)."""
        context = self.emulation.diagram.CreateDefaultContext()
        self.simulator.reset_context(context)
        start_random_sources(self.emulation, context)
        start_commands(self.emulation, context)
        self.pilot.reads.clear()
        self.pilot.clipped = self.pilot.rejected = 0
        self.stop = {}
        self.envelope = EnvelopeMonitor(self.resolved)
        self._last_feasible: np.ndarray | None = None  # x_M at the last step within the limits
        self._frozen_flight, self._hover, self.frozen = None, None, None
        self._segment_wall = time.perf_counter()
        self.simulator.set_monitor(self._monitor(limits_monitor(
            self.emulation, ProgressReporter(self.resolved.scenario.name, self.resolved.scenario.duration_s, False),
            self.stop, self.envelope)))
        try:
            self.simulator.Initialize()
        except RuntimeError:  # the start itself lies beyond a limit: frozen from the start
            self._freeze()

    def _monitor(self, checks: Callable) -> Callable:
        """The run's per-step checks, keeping the last step they passed (the state a freeze holds)."""
        multicopter = self.emulation.multicopter

        def monitor(context):
            status = checks(context)
            if status.severity() != EventStatus.Severity.kFailed:
                self._last_feasible = multicopter.GetMyContextFromRoot(
                    context).get_continuous_state_vector().CopyToVector()
            return status

        return monitor

    @property
    def time_s(self) -> float:
        """Simulated time now (s): the frozen aircraft's while frozen."""
        if self._frozen_flight is not None:
            return self._frozen_flight.simulator.get_context().get_time()
        return self.simulator.get_context().get_time()

    def reset_pacing(self) -> None:
        """Drake's pacing starts again from now (after a pause, a reset or a freeze)."""
        self.simulator.ResetStatistics()
        if self._frozen_flight is not None:
            self._frozen_flight.simulator.ResetStatistics()

    def _freeze(self) -> None:
        """Freezes the emulation at its last feasible step; the aircraft flies on from where it is."""
        context = self.simulator.get_context()
        x_A = self.emulation.fixed_wing.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        command = self.pilot.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector()
        last = self._last_feasible
        self._hover = hover_state(last if last is not None else self.resolved.start.multicopter)
        self.frozen = self.stop.get("reason") or "the integrator failed"
        self._frozen_flight = FrozenFlight(self.resolved, self.source, 1.0 / self.options.read_rate_hz,
                                           context.get_time(), x_A, command, self.options.realtime_rate)

    def advance_to(self, time_s: float) -> bool:
        """Advances to simulated ``time_s`` (s): the emulation, or while frozen the aircraft alone. Returns whether
        a limit crossed on the way froze the emulation; an interrupt (Ctrl-C) raises KeyboardInterrupt."""
        if self._frozen_flight is not None:
            self._frozen_flight.advance_to(time_s)
            return False
        try:
            self.simulator.AdvanceTo(min(time_s, self.resolved.scenario.duration_s))
        except RuntimeError as error:
            if "reason" not in self.stop:
                self.stop.update(reason=f"the integrator failed: {error}", time=self.time_s,
                                 kind=StopKind.INTEGRATOR_FAILED)
        if self.stop.get("kind") is StopKind.INTERRUPTED:
            raise KeyboardInterrupt
        if "reason" in self.stop:
            self._freeze()
            return True
        return False

    def frame(self, paused: bool, lag_s: float) -> SessionFrame:
        """What the session shows now."""
        emulation = self.emulation
        gimbal_rates = emulation.controller.get_gimbal_rate_output_port().size()
        if self._frozen_flight is not None:
            x_A, command = self._frozen_flight.state()
            return frozen_frame(self.resolved, self.time_s, x_A, command, self._hover, gimbal_rates, self.frozen,
                                paused, lag_s)
        context = self.simulator.get_context()

        def state(block) -> np.ndarray:
            return block.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()

        def port(block, output) -> np.ndarray:  # cached where the step's logging evaluated it
            return output.Eval(block.GetMyContextFromRoot(context))

        commands = emulation.command_hold if emulation.command_hold is not None else emulation.controller
        reference = port(emulation.reference_extractor, emulation.reference_extractor.get_reference_output_port())
        return SessionFrame(
            self.time_s, state(emulation.fixed_wing), state(emulation.multicopter), state(emulation.compensator),
            port(commands, commands.get_torque_output_port()), port(commands, commands.get_gimbal_rate_output_port()),
            self.pilot.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector(), None, paused, lag_s,
            np.concatenate([reference[REF_POSITION], reference[REF_QUATERNION]]), port(emulation.multicopter, emulation.multicopter.get_camera_pose_output_port()))

    @property
    def segment_end_s(self) -> float:
        """Where the segment ends (s): the emulation's time, where it froze or now."""
        return self.simulator.get_context().get_time()

    def segment_run(self) -> tuple[RunResult, list, int, int]:
        """The segment's run (stopped where it froze), its reads ``(t, command)``, and how many reads were clipped
        and rejected."""
        context = self.simulator.get_context()
        end_s = self.segment_end_s
        log = collect_log(self.emulation, context)
        cost = run_cost(time.perf_counter() - self._segment_wall, end_s, self.simulator.get_num_steps_taken(),
                        simulation_mode="python")
        reason = self.stop.get("reason") if self.frozen else None
        try:
            result = finish_run(self.resolved, log, cost, reason, self.stop.get("time", end_s), self.emulation,
                                stop_kind=self.stop.get("kind") if reason else None,
                                step_crossings=self.envelope.crossings)
        except SimulationStopped as stopped:
            result = stopped.result
        reads = [(t, command.copy()) for t, command in self.pilot.reads]
        return result, reads, self.pilot.clipped, self.pilot.rejected
