"""A live session: the emulation flown by a pilot against the wall clock, paused, reset, frozen at a limit.

This module owns :class:`LiveSession` (the loop ``fwemu fly`` runs), its options (:class:`SessionOptions`), what
it shows at each frame (:class:`SessionFrame`), what it keeps (:class:`SessionRecord`) and the aircraft flying on
alone while the emulation is frozen (:class:`FrozenFlight`).

- **The loop.** The session advances its Simulator a frame at a time (``1/frame_rate_hz`` of simulated time),
  paced to the wall clock by Drake (``Simulator.set_target_realtime_rate``). Between frames it answers the
  controls (pause, reset, quit) and hands the frame to its observers (the 3-D scene, the page).
- **The pilot** is a :class:`~fwemu_drake.systems.live_pilot.LivePilot` in the pilot schedule's place, read
  every ``1/read_rate_hz``, as :func:`~fwemu_drake.run.live.fly` flies it. Each read's wall-clock time is kept,
  so the session can say how late its reads came.
- **A limit crossed** (one of the vehicle's limits named in ``freeze_limits``, or a run limit) freezes the
  emulation instead of ending the session. The multicopter hovers at the last step within its limits:
  there, at rest, level, with its yaw and gimbal angles. The aircraft flies on alone (:class:`FrozenFlight`),
  under the same pilot. The pilot can reset.
- **A reset** starts a new segment from the scenario's start. The session's record is its last segment: its
  log, its metrics, and the scenario that replays it
  (:func:`~fwemu_drake.run.live.recorded_scenario`, with the segment's end as its duration). Every pause,
  resume, freeze and reset is kept as an event with its simulated and wall-clock times.
"""

import dataclasses
import gc
import math
import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus

from ..layouts import COMPENSATOR_THRUST, GIMBAL_PITCH, GIMBAL_ROLL, POSITION, QUATERNION, REF_POSITION, REF_QUATERNION
from ..models.camera_reference import camera_reference
from ..models.multicopter import camera_pose
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..run.aircraft import symbolic_aircraft_system
from ..run.backend import ProgressReporter
from ..run.diagram import EmulationDiagram, build_emulation_diagram, start_random_sources, start_rotors_on_command
from ..run.feasibility import EnvelopeMonitor
from ..run.interrupts import INTERRUPT_REASON, interrupt_requested
from ..run.live import COMMAND_LOWER, COMMAND_UPPER, LiveFlight, live_pilot_refusal, recorded_scenario
from ..run.log import RunResult, SimulationStopped, StopKind
from ..run.metrics import finish_run, run_cost
from ..run.python_mode import collect_log, limits_monitor
from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError
from ..systems import LivePilot
from ..systems.live_pilot import PilotSource

CONTROLS = ("pause", "reset", "quit")
"""The session's controls: pause (or resume), reset to the start, end the session."""


@dataclasses.dataclass(frozen=True)
class SessionOptions:
    """How a live session runs."""

    read_rate_hz: float = 50.0
    """How often the pilot is read (Hz)."""
    frame_rate_hz: float = 25.0
    """How often the session hands a frame to its observers and answers its controls (Hz of simulated time)."""
    realtime_rate: float = 1.0
    """Simulated seconds per wall-clock second (Drake's target real-time rate; 0: as fast as it can)."""


@dataclasses.dataclass
class SessionFrame:
    """What the session shows at one frame."""

    time_s: float
    aircraft_state: np.ndarray
    """``x_A`` (the aircraft plant's state)."""
    multicopter_state: np.ndarray
    """``x_M`` (15): while frozen, the hover it holds."""
    compensator_state: np.ndarray
    """``χ`` (2; N, N/s)."""
    torque_Nm: np.ndarray
    """The torque the vehicle receives (3; N·m; zero while frozen)."""
    gimbal_rate: np.ndarray
    """The gimbal rates it receives (rad/s; zero while frozen)."""
    command: np.ndarray
    """The pilot's command held, ``[F (N), δa, δe, δr (rad)]``."""
    frozen: str | None
    """Why the emulation is frozen (the limit and its time), or None."""
    paused: bool
    lag_s: float
    """How far simulated time is behind the wall clock's target (s; negative: ahead)."""
    aircraft_camera_pose: np.ndarray
    """The aircraft camera's pose ``[p_AC (m, W), q_WC]`` (7): the reference's."""
    gimbal_camera_pose: np.ndarray
    """The multicopter's camera pose ``[p_MC (m, W), q_WC]`` (7)."""


@dataclasses.dataclass
class SessionRecord:
    """What a session keeps: its last segment as a flight, and the whole session's timing and events."""

    flight: LiveFlight
    """The last segment: its run, reads, and the scenario that replays it."""
    events: list[dict]
    """``{"event", "time_s", "wall_s", "reason"}`` for every pause, resume, freeze, reset and the end (``wall_s``
    since the session began)."""
    timing: dict
    """The real-time figures (:meth:`LiveSession.timing`)."""


class ReadClock:
    """A pilot source that keeps, for each read, how late it came against the wall clock's target (s)."""

    def __init__(self, source: PilotSource, session: "LiveSession"):
        self.source, self.session = source, session
        self.lateness_s: list[float] = []

    def __call__(self, t: float, x_A: np.ndarray) -> np.ndarray:
        """The source's command at ``t`` (s), its lateness recorded."""
        self.lateness_s.append(self.session.lag_at(t))
        return self.source(t, x_A)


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


def hover_state(multicopter_state: np.ndarray) -> np.ndarray:
    """The hover a frozen multicopter holds: ``multicopter_state``'s position, yaw and gimbal angles, at rest
    and level (15)."""
    x = np.asarray(multicopter_state, dtype=float)
    held = np.zeros_like(x)
    held[POSITION] = x[POSITION]
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    yaw = math.atan2(R[1, 0], R[0, 0])
    held[QUATERNION] = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
    held[GIMBAL_ROLL], held[GIMBAL_PITCH] = x[GIMBAL_ROLL], x[GIMBAL_PITCH]
    return held


class LiveSession:
    """The emulation of ``resolved`` flown live by ``source`` (see the module).

    Args:
        resolved: the scenario. Its ``limits.stop_at_vehicle_limits`` are the limits that freeze the emulation
            (``fwemu fly`` names all of the vehicle's); its ``duration_s`` is the longest a segment may last.
        source: the pilot (:data:`~fwemu_drake.systems.live_pilot.PilotSource`).
        options: the rates.
        extend: systems of one's own added to the emulation's Diagram (``build_emulation_diagram(…, extend=…)``:
            the in-loop cameras and a perception system reading them, :mod:`~fwemu_drake.viz.camera_sensors`).

    Raises:
        ParameterError: the scenario cannot be flown live (:func:`~fwemu_drake.run.live.live_pilot_refusal`).
    """

    def __init__(self, resolved: ResolvedScenario, source: PilotSource, options: SessionOptions = SessionOptions(),
                 extend: Callable | None = None):
        refusal = live_pilot_refusal(resolved, options.read_rate_hz)
        if refusal is None and not (math.isfinite(options.frame_rate_hz) and options.frame_rate_hz > 0.0):
            refusal = f"the frame rate must be positive, got {options.frame_rate_hz}"
        if refusal is None and not (math.isfinite(options.realtime_rate) and options.realtime_rate >= 0.0):
            refusal = f"the real-time rate must be 0 (as fast as it can) or positive, got {options.realtime_rate}"
        if refusal is not None:
            raise ParameterError(refusal)
        self.resolved, self.options = resolved, options
        self.reads = ReadClock(source, self)
        self.initial_command = resolved.pilot_input_at(0.0)
        self.pilot = LivePilot(1.0 / options.read_rate_hz, self.initial_command, self.reads, COMMAND_LOWER,
                               COMMAND_UPPER, resolved.aircraft_initial_state.size)
        self.emulation: EmulationDiagram = build_emulation_diagram(resolved, pilot=self.pilot, extend=extend)
        self.simulator = Simulator(self.emulation.diagram)
        ApplySimulatorConfig(resolved.scenario.simulator_config, self.simulator)
        self.simulator.set_target_realtime_rate(options.realtime_rate)
        self.events: list[dict] = []
        self.lag_samples: list[float] = []
        self.paused = False
        self.frozen: str | None = None
        self._wall_start = time.perf_counter()
        self._new_segment()

    # --- the clock -------------------------------------------------------------------------------------------
    def lag_at(self, time_s: float) -> float:
        """How far simulated ``time_s`` (s) comes behind the wall clock's target now (s; negative: ahead)."""
        rate = self.options.realtime_rate
        if rate <= 0.0:
            return 0.0
        return (time.perf_counter() - self._wall_origin) * rate - (time_s - self._sim_origin)

    def _restart_clock(self, time_s: float) -> None:
        self._wall_origin, self._sim_origin = time.perf_counter(), time_s
        self.simulator.ResetStatistics()  # Drake paces from here too
        if self._frozen_flight is not None:
            self._frozen_flight.simulator.ResetStatistics()

    def _event(self, event: str, reason: str = "") -> None:
        self.events.append({"event": event, "time_s": self.time_s, "wall_s": time.perf_counter() - self._wall_start,
                            "reason": reason})

    # --- segments --------------------------------------------------------------------------------------------
    def _new_segment(self) -> None:
        """Starts the emulation from the scenario's start: a fresh context, the pilot's reads emptied."""
        context = self.emulation.diagram.CreateDefaultContext()
        self.simulator.reset_context(context)
        start_random_sources(self.emulation, context)
        start_rotors_on_command(self.emulation, context)
        self.pilot.reads.clear()
        self.pilot.clipped = self.pilot.rejected = 0
        self.stop: dict = {}
        self.envelope = EnvelopeMonitor(self.resolved)
        self._last_feasible: np.ndarray | None = None  # x_M at the last step within the limits
        self._frozen_flight: FrozenFlight | None = None
        self._hover: np.ndarray | None = None
        self.frozen = None
        self._segment_wall = time.perf_counter()
        self.simulator.set_monitor(self._monitor(limits_monitor(
            self.emulation, ProgressReporter(self.resolved.scenario.name, self.resolved.scenario.duration_s, False),
            self.stop, self.envelope)))
        self._restart_clock(0.0)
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
        """The session's simulated time now (s): the frozen aircraft's while frozen."""
        if self._frozen_flight is not None:
            return self._frozen_flight.simulator.get_context().get_time()
        return self.simulator.get_context().get_time()

    def _freeze(self) -> None:
        """Freezes the emulation at its last feasible step; the aircraft flies on from where it is."""
        reason = self.stop.get("reason") or "the integrator failed"
        context = self.simulator.get_context()
        x_A = self.emulation.fixed_wing.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        command = self.pilot.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector()
        last = self._last_feasible
        self._hover = hover_state(last if last is not None else self.resolved.start.multicopter)
        self.frozen = reason
        self._event("freeze", reason)
        self._frozen_flight = FrozenFlight(self.resolved, self.reads, 1.0 / self.options.read_rate_hz,
                                           context.get_time(), x_A, command, self.options.realtime_rate)
        self._restart_clock(context.get_time())

    def step(self, time_s: float) -> None:
        """Advances the session to simulated ``time_s`` (s): the emulation, or while frozen the aircraft alone. A
        limit crossed on the way freezes the emulation; an interrupt (Ctrl-C) raises KeyboardInterrupt."""
        if self._frozen_flight is not None:
            self._frozen_flight.advance_to(time_s)
        else:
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
        self.lag_samples.append(self.lag_at(self.time_s))

    def control(self, action: str) -> None:
        """Answers one of :data:`CONTROLS`: ``pause`` toggles the pause, ``reset`` starts a new segment."""
        if action == "pause":
            self.paused = not self.paused
            self._event("pause" if self.paused else "resume")
            if not self.paused:
                self._restart_clock(self.time_s)
        elif action == "reset":
            self._event("reset")
            self.paused = False
            self._new_segment()
        elif action != "quit":
            raise ValueError(f"unknown control {action!r}; the controls are {', '.join(CONTROLS)}")

    # --- frames ----------------------------------------------------------------------------------------------
    def frame(self) -> SessionFrame:
        """What the session shows now."""
        if self._frozen_flight is not None:
            x_A, command = self._frozen_flight.state()
            weight = self.resolved.multicopter.mass_kg * self.resolved.multicopter.gravity_m_s2
            chi = np.zeros(2)
            chi[COMPENSATOR_THRUST] = weight
            gimbal_rates = np.zeros(self.emulation.controller.get_gimbal_rate_output_port().size())
            reference = camera_reference(x_A, command, self.resolved.aircraft_wind_at(self.time_s),
                                         self.resolved.aircraft_constants, self.resolved.aircraft_camera_lever_arm_m)
            camera = camera_pose(self._hover, self.resolved.plant_camera_lever_arm_m, self.resolved.camera_offset_C)
            return SessionFrame(self.time_s, x_A, self._hover.copy(), chi, np.zeros(3), gimbal_rates, command,
                                self.frozen, self.paused, self.lag_at(self.time_s),
                                np.concatenate([reference[REF_POSITION], reference[REF_QUATERNION]]), camera)
        emulation, context = self.emulation, self.simulator.get_context()

        def state(block) -> np.ndarray:
            return block.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()

        def port(block, output) -> np.ndarray:  # cached where the step's logging evaluated it
            return output.Eval(block.GetMyContextFromRoot(context))

        commands = emulation.command_hold if emulation.command_hold is not None else emulation.controller
        reference = port(emulation.reference_extractor, emulation.reference_extractor.get_reference_output_port())
        return SessionFrame(
            self.time_s, state(emulation.fixed_wing), state(emulation.multicopter), state(emulation.compensator),
            port(commands, commands.get_torque_output_port()), port(commands, commands.get_gimbal_rate_output_port()),
            self.pilot.GetMyContextFromRoot(context).get_discrete_state_vector().CopyToVector(), None, self.paused,
            self.lag_at(self.time_s), np.concatenate([reference[REF_POSITION], reference[REF_QUATERNION]]),
            port(emulation.multicopter, emulation.multicopter.get_camera_pose_output_port()))

    def frame_times(self, after_s: float) -> float:
        """The first frame time after ``after_s`` (s): a read time (Drake's, to the bit), every
        ``read_rate_hz / frame_rate_hz`` reads, so that the frames never shorten the integrator's steps more
        than the reads do and the recorded scenario replays the same steps."""
        period = 1.0 / self.options.read_rate_hz
        every = max(1, round(self.options.read_rate_hz / self.options.frame_rate_hz))

        def read_time(n: int) -> float:  # Drake's time of read n·every (its periodic event's offset + k·period)
            return period + (n * every - 1) * period

        n = max(1, math.floor(after_s / (every * period)))
        while n > 1 and read_time(n - 1) > after_s:
            n -= 1
        while read_time(n) <= after_s:
            n += 1
        return read_time(n)

    def run(self, poll: Callable[[], list[str]], observers: list[Callable[[SessionFrame], None]] = ()) -> SessionRecord:
        """Runs the session until ``poll`` returns ``quit``, Ctrl-C, or a segment's ``duration_s``: between frames
        ``poll()`` gives the controls pressed since its last call (:data:`CONTROLS`), and each frame goes to every
        observer. Returns the record (:meth:`record`)."""
        ended_by, duration = "the pilot quit", self.resolved.scenario.duration_s
        # The objects built so far (the Diagram's) are moved out of the collector's reach: a full collection over
        # them takes tens of milliseconds, which made reads late.
        gc.collect()
        gc.freeze()
        self._restart_clock(self.time_s)  # the wall clock starts with the loop, not with the build
        try:
            while True:
                actions = poll()
                if "quit" in actions:
                    break
                if interrupt_requested():  # while paused or frozen, where no monitor asks
                    raise KeyboardInterrupt
                for action in actions:
                    self.control(action)
                if self.paused:
                    time.sleep(1.0 / self.options.frame_rate_hz)
                else:
                    if self.time_s >= duration:
                        ended_by = f"the segment reached duration_s = {duration:g} s"
                        break
                    self.step(self.frame_times(self.time_s))
                frame = self.frame()
                for observer in observers:
                    observer(frame)
        except KeyboardInterrupt:
            ended_by = INTERRUPT_REASON
        finally:
            gc.unfreeze()
        self._event("end", ended_by)
        return self.record(ended_by)

    def timing(self) -> dict:
        """The real-time figures: how far simulated time came behind the wall clock (at the end and at worst, at
        the frames), and how late the pilot's reads came (their largest lateness, and how many came more than
        a read period late), over the whole session (pauses excluded)."""
        period = 1.0 / self.options.read_rate_hz
        late = np.asarray(self.reads.lateness_s, dtype=float)
        lag = np.asarray(self.lag_samples, dtype=float)
        return {"realtime_rate": self.options.realtime_rate, "read_rate_hz": self.options.read_rate_hz,
                "frame_rate_hz": self.options.frame_rate_hz, "frames": int(lag.size),
                "lag_end_s": float(lag[-1]) if lag.size else 0.0, "lag_max_s": float(lag.max()) if lag.size else 0.0,
                "reads": int(late.size), "read_lateness_max_s": float(late.max()) if late.size else 0.0,
                "reads_late_by_more_than_a_period": int(np.sum(late > period)),
                "wall_time_s": time.perf_counter() - self._wall_start}

    def record(self, ended_by: str) -> SessionRecord:
        """The session's record: its last segment's run (stopped where it froze) with the session's ``live``
        metrics, its reads and the scenario that replays the segment."""
        context = self.simulator.get_context()
        end_s = context.get_time()
        log = collect_log(self.emulation, context)
        cost = run_cost(time.perf_counter() - self._segment_wall, end_s, self.simulator.get_num_steps_taken(),
                        simulation_mode="python")
        reason = self.stop.get("reason") if self.frozen else None
        try:
            result: RunResult = finish_run(self.resolved, log, cost, reason, self.stop.get("time", end_s),
                                           self.emulation, stop_kind=self.stop.get("kind") if reason else None,
                                           step_crossings=self.envelope.crossings)
        except SimulationStopped as stopped:
            result = stopped.result
        result.metrics["live"] = {"ended_by": ended_by, "frozen": self.frozen, "segment_end_s": end_s,
                                  "clipped_reads": self.pilot.clipped, "rejected_reads": self.pilot.rejected,
                                  **self.timing(), "events": self.events}
        scenario = dataclasses.replace(self.resolved.scenario, duration_s=end_s)
        reads = [(t, command.copy()) for t, command in self.pilot.reads]
        flight = LiveFlight(result, reads, self.pilot.clipped, self.pilot.rejected,
                            recorded_scenario(scenario, self.initial_command, reads))
        return SessionRecord(flight, list(self.events), self.timing())
