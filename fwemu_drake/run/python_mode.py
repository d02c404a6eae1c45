"""Python mode: the five blocks as Python systems in one Diagram, checked at every integrator step.

This module owns :class:`PythonBackend` (``simulation_mode: python``): it
builds :func:`~fwemu_drake.run.diagram.build_emulation_diagram`, integrates
it with the scenario's ``SimulatorConfig`` under a monitor that applies
:func:`~fwemu_drake.run.limits.crossed_limits` after every step, and collects
the loggers.
"""

import math
import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from ..layouts import (
    AIR_DATA_AIRSPEED,
    ANGULAR_VELOCITY,
    CAMERA_POSITION,
    COMPENSATOR_THRUST,
    FW_POSITION,
    FW_QUATERNION,
    GIMBAL_ROLL,
    LEVER_ARM_KAPPA,
)
from ..models.aerodynamics import air_data_of_state
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from .backend import ProgressReporter, envelope_stop, step_status
from .baseline_stage import BASELINE_COMMANDS
from .interrupts import INTERRUPT_REASON, interrupt_requested
from .diagram import EmulationDiagram, build_emulation_diagram, start_random_sources, start_commands
from .feasibility import EnvelopeMonitor, requirements_from_states
from .stages import unsupported_stage
from .limits import crossed_limits, preview_stop
from .log import RunLog, RunResult, StopKind
from .metrics import finish_run, run_cost


def vehicle_commands(emulation: EmulationDiagram) -> tuple[Callable[[Context], np.ndarray],
                                                            Callable[[Context], tuple[np.ndarray, np.ndarray]]]:
    """Readers, in a root context, of what the vehicle receives: the thrust state ``[T, Ṫ]`` (N, N/s; the
    compensator's, or a baseline's), and the torque (N·m) with the gimbal rates (rad/s): the law's, the sampled
    law's held ones, or a baseline's (held with ``controller.rate_hz``)."""
    held, baseline = emulation.baseline_command_hold, emulation.baseline_controller
    if held is not None:  # the hold's output is the baseline's BASELINE_COMMANDS, end to end
        sizes = [baseline.GetOutputPort(name).size() for name in BASELINE_COMMANDS]

        def held_commands(context) -> dict[str, np.ndarray]:
            values = held.get_output_port().Eval(held.GetMyContextFromRoot(context))
            return dict(zip(BASELINE_COMMANDS, np.split(values, np.cumsum(sizes)[:-1])))

        def held_torque_and_gimbal_rate(context):
            commands = held_commands(context)
            return commands["torque"], commands["gimbal_rate"]

        return (lambda context: held_commands(context)["thrust_state"]), held_torque_and_gimbal_rate
    commands = next(block for block in (emulation.command_hold, baseline, emulation.controller) if block is not None)

    def torque_and_gimbal_rate(context):
        commands_context = commands.GetMyContextFromRoot(context)
        return (commands.get_torque_output_port().Eval(commands_context),
                commands.get_gimbal_rate_output_port().Eval(commands_context))

    if baseline is not None:
        return (lambda context: baseline.get_thrust_state_output_port().Eval(baseline.GetMyContextFromRoot(context)),
                torque_and_gimbal_rate)
    compensator = emulation.compensator
    return (lambda context: compensator.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector(),
            torque_and_gimbal_rate)


def limits_monitor(emulation: EmulationDiagram, progress: ProgressReporter, stop: dict,
                   envelope: EnvelopeMonitor) -> Callable[[Context], EventStatus]:
    """Returns the per-step monitor of python mode: an interrupt, the run limits (:func:`crossed_limits`), the
    vehicle's limits (recorded in ``envelope``; a stop with ``limits.stop_at_vehicle_limits``) and progress.

    On a stop it records ``stop["reason"]`` (with the time), ``stop["time"]``
    and ``stop["kind"]`` and fails the step, which ends ``AdvanceTo``.
    """
    resolved, diagram = emulation.resolved, emulation.diagram
    limits, lever_A = resolved.scenario.limits, resolved.aircraft_camera_lever_arm_m
    weight = resolved.multicopter.mass_kg * resolved.multicopter.gravity_m_s2
    aircraft, multicopter = emulation.fixed_wing, emulation.multicopter
    camera_port = multicopter.get_camera_pose_output_port()
    target = emulation.lever_arm_target
    kappa_port = target.get_lever_arm_error_output_port() if target is not None else None
    preview = resolved.lever_arm_preview
    thrust_state, torque_and_gimbal_rate = vehicle_commands(emulation)
    stopping = limits.stop_at_vehicle_limits

    def monitor(context):
        t = context.get_time()
        if interrupt_requested():
            return step_status(diagram, stop, t, INTERRUPT_REASON, progress, StopKind.INTERRUPTED)
        x_A = aircraft.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        multicopter_context = multicopter.GetMyContextFromRoot(context)
        x_M = multicopter_context.get_continuous_state_vector().CopyToVector()
        chi = thrust_state(context)
        with np.errstate(invalid="ignore", over="ignore"):
            R_WA = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
            airspeed = float(air_data_of_state(x_A, resolved.aircraft_wind_at(t), R_WA)[AIR_DATA_AIRSPEED])
            p_AC = x_A[FW_POSITION] + R_WA @ lever_A
            camera = camera_port.Eval(multicopter_context)[CAMERA_POSITION]
            error = float(np.linalg.norm(camera - p_AC))
        finite = bool(np.isfinite(x_A).all() and np.isfinite(x_M).all() and np.isfinite(chi).all())
        body_rate = math.sqrt(float(x_M[ANGULAR_VELOCITY] @ x_M[ANGULAR_VELOCITY])) if finite else math.nan
        kappa = (float(kappa_port.Eval(target.GetMyContextFromRoot(context))[LEVER_ARM_KAPPA])
                 if finite and target is not None else 0.0)
        crossed_run_limit = crossed_limits(limits, weight, finite, float(chi[COMPENSATOR_THRUST]),
                                           float(x_M[GIMBAL_ROLL]), error, airspeed, body_rate, kappa)
        _, kind, failed = crossed_run_limit if crossed_run_limit else (None, None, None)
        if failed is None and preview is not None:
            failed, kind = preview_stop(t, float(preview.times[-1]), preview.end_reason), StopKind.SINGULAR
        if finite:  # the vehicle's limits at every finite step; a run limit at the same step wins
            torque, gimbal_rate = torque_and_gimbal_rate(context)
            with np.errstate(invalid="ignore", over="ignore"):
                requirements = requirements_from_states(
                    resolved, np.array([t]), x_M[:, None], chi[:, None], torque[:, None], gimbal_rate[:, None])
            crossed = envelope_stop(envelope, requirements, stopping)
            if crossed is not None and failed is None:
                return step_status(diagram, stop, t, crossed[0], progress, StopKind.ENVELOPE)
        return step_status(diagram, stop, t, failed, progress, kind)

    return monitor


def collect_log(emulation: EmulationDiagram, context) -> RunLog:
    """The loggers' samples in a context of ``emulation.diagram``."""
    loggers = emulation.loggers
    return RunLog(t=next(iter(loggers.values())).FindLog(context).sample_times().copy(),
                  signals={name: logger.FindLog(context).data().copy() for name, logger in loggers.items()})


class PythonBackend:
    """``simulation_mode: python``: the Python blocks in one Diagram (see the module)."""

    name = "python"

    def supports(self, resolved: ResolvedScenario) -> str | None:
        """Why python mode cannot run ``resolved``, or None (:meth:`~fwemu_drake.run.backend.Backend.supports`):
        it wires every stage, and the loader checked that the log fits in memory."""
        return unsupported_stage(resolved, self.name)

    def shared_key(self, resolved: ResolvedScenario) -> None:
        """Python mode shares nothing between runs (:meth:`~fwemu_drake.run.backend.Backend.shared_key`)."""
        return None

    def shared_part(self, result: RunResult) -> None:
        """Nothing (:meth:`~fwemu_drake.run.backend.Backend.shared_part`)."""
        return None

    def simulate(self, resolved: ResolvedScenario, *, progress: bool = False, shared: None = None) -> RunResult:
        """Builds, integrates and logs the scenario (:class:`~fwemu_drake.run.backend.Backend`; ``shared`` is
        always None: :meth:`shared_key`)."""
        return simulate_python(resolved, progress=progress)


def simulate_python(resolved: ResolvedScenario, *, progress: bool = False, pilot: LeafSystem | None = None,
                    extend: Callable | None = None) -> RunResult:
    """Builds, integrates and logs ``resolved`` in python mode, with ``pilot`` in the pilot schedule's place and
    ``extend`` 's systems added (:func:`~fwemu_drake.run.diagram.build_emulation_diagram`) where given."""
    wall_start = time.perf_counter()  # both modes time the whole run: build, simulate, collect the logs
    emulation = build_emulation_diagram(resolved, pilot=pilot, extend=extend)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()  # its default state is the start
    start_random_sources(emulation, context)
    start_commands(emulation, context)
    stop: dict = {}
    envelope = EnvelopeMonitor(resolved)
    simulator.set_monitor(limits_monitor(emulation, ProgressReporter(resolved.scenario.name,
                                                                     resolved.scenario.duration_s, progress),
                                         stop, envelope))
    try:
        simulator.Initialize()
        simulator.AdvanceTo(resolved.scenario.duration_s)
    except RuntimeError as e:
        if "reason" not in stop:
            stop["reason"], stop["time"] = f"the integrator failed: {e}", context.get_time()
            stop["kind"] = StopKind.INTEGRATOR_FAILED
    log = collect_log(emulation, context)
    cost = run_cost(time.perf_counter() - wall_start, context.get_time(), simulator.get_num_steps_taken(),
                    simulation_mode="python")
    return finish_run(resolved, log, cost, stop.get("reason"), stop.get("time", context.get_time()), emulation,
                      stop_kind=stop.get("kind"), step_crossings=envelope.crossings)
