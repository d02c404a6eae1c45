"""Fast mode: the same model compiled, checked at every integrator step like python mode.

This module owns :class:`FastBackend` (``simulation_mode: fast``): the
reference polynomials (:mod:`fwemu_drake.run.fast.reference`), the compiled
Diagram (:mod:`fwemu_drake.run.fast.diagram`), a per-step monitor that
applies :func:`~fwemu_drake.run.results.crossed_limit` to the extended
multicopter's state and the polynomial reference, and the post-processing
that gives the logs python mode gives (the signals the compiled loop does not
carry as ports, ``û`` and ``Δ_n``, from the controller's own functions).
Everything runs on one thread: identical inputs give identical results.
"""

import math
import time
from collections.abc import Callable

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, EventStatus

from ...layouts import (
    AIR_DATA_AIRSPEED,
    EXTENDED_COMPENSATOR,
    EXTENDED_MULTICOPTER,
    EXTENDED_THRUST,
    FAST_MULTICOPTER_EXTENDED,
    FAST_MULTICOPTER_ROTATION,
    FW_POSITION,
    FW_QUATERNION,
    GIMBAL_ROLL,
    INPUT_GIMBAL_RATE,
    INPUT_THRUST_ACCEL,
    INPUT_TORQUE,
    INTERMEDIATE_V,
    LAW_OUTPUT_INTERMEDIATES,
    POSITION,
    QUATERNION,
    REF_POSITION,
    REFERENCE_ANGULAR_VELOCITY,
    ref_position_derivative,
)
from ...models.aerodynamics import air_data_of_state
from ...models.dfl import dfl_outputs
from ...models.multicopter import camera_pose
from ...numerics.rotation import rotation_matrix_from_quaternion
from ...scenario.resolve import ResolvedScenario
from ..backend import ProgressReporter, step_status
from ..results import RunLog, RunResult, finish_run, crossed_limit, run_cost
from .diagram import FastEmulation, advance_fast, fast_simulator
from .reference import ReferencePolynomials, build_reference_polynomials


AIRSPEED_MARGIN = 1.5
"""Segments whose sampled airspeed comes below this factor times ``limits.min_airspeed_m_s`` get the
airspeed checked at every multicopter step (:func:`fast_limits_monitor`)."""


def fast_limits_monitor(emulation: FastEmulation, simulator: Simulator, progress: ProgressReporter,
                        stop: dict) -> Callable[[Context], EventStatus]:
    """Returns fast mode's per-step monitor: python mode's checks (:func:`crossed_limit`) and progress.

    The multicopter's state is read from the compiled system's state vector in
    ``simulator``'s context, the aircraft camera's position from the
    polynomials: precomputed on the step grid of a fixed-step integrator,
    by Horner's rule on floats at any other time. The aircraft's airspeed was
    checked at every step of its own flight; the multicopter's steps check it
    again, from the state polynomial, on every segment where it comes within
    :data:`AIRSPEED_MARGIN` of ``limits.min_airspeed_m_s`` (sampled at the log
    period) and on the segment where the flight stopped, so that a dip below
    the limit between two of the flight's steps stops the run where python
    mode stops it. On a crossed limit it records ``stop["reason"]`` and
    ``stop["time"]`` and fails the step.
    """
    resolved, diagram, polynomials = emulation.resolved, emulation.diagram, emulation.polynomials
    limits, params = resolved.scenario.limits, resolved.multicopter
    weight = params.mass_kg * params.gravity_m_s2
    lever = resolved.multicopter_camera_lever_arm_m
    has_lever = bool(np.any(lever != 0.0))
    camera_position_at = polynomials.values.point_evaluator(REF_POSITION)
    aircraft_state_at = polynomials.state_segments.point_evaluator(slice(None))
    knots = polynomials.knot_times
    samples = np.arange(0.0, polynomials.end_s, resolved.scenario.log_period_s)
    with np.errstate(invalid="ignore"):
        sampled = air_data_of_state(polynomials.aircraft_states_at(samples), resolved.wind_W)[AIR_DATA_AIRSPEED]
    near = np.zeros(len(knots) - 1, dtype=bool)
    near[np.searchsorted(knots, samples[~(sampled >= AIRSPEED_MARGIN * limits.min_airspeed_m_s)], "right") - 1] = True
    near[-1] |= bool(polynomials.flight_stop)
    check_airspeed, segment_at = near.tolist(), polynomials.values.segment_finder()
    vector = emulation.multicopter.GetMyContextFromRoot(simulator.get_context()).get_continuous_state_vector()
    config = resolved.scenario.simulator_config
    step = config.max_step_size if not config.use_error_control else math.nan
    on_grid = []
    if math.isfinite(step):
        grid = np.arange(0, int(polynomials.end_s / step) + 2) * step
        targets = polynomials.values.rows(REF_POSITION).values(np.minimum(grid, polynomials.end_s))
        on_grid = [tuple(target) for target in targets.T.tolist()]
    isfinite, position, thrust, roll = math.isfinite, POSITION, EXTENDED_THRUST, GIMBAL_ROLL

    def camera_target(t: float) -> tuple:
        if on_grid:
            k = int(t / step + 0.5)
            if k < len(on_grid) and abs(t - k * step) <= 1e-9 * max(1.0, t):
                return on_grid[k]
        return camera_position_at(t)

    def monitor(root_context):
        t = root_context.get_time()
        x = vector.CopyToVector()
        values = x.tolist()
        finite = all(map(isfinite, values))
        error = math.nan
        if finite:
            px, py, pz = values[position]
            if has_lever:
                px, py, pz = (np.array([px, py, pz]) + rotation_matrix_from_quaternion(x[QUATERNION]) @ lever).tolist()
            tx, ty, tz = camera_target(t)
            error = math.sqrt((px - tx) ** 2 + (py - ty) ** 2 + (pz - tz) ** 2)
        airspeed = None
        if check_airspeed[segment_at(t)]:
            with np.errstate(invalid="ignore"):
                airspeed = float(air_data_of_state(np.array(aircraft_state_at(t)), resolved.wind_W)[
                    AIR_DATA_AIRSPEED])
        failed = crossed_limit(limits, weight, finite, values[thrust], values[roll], error, airspeed)
        return step_status(diagram, stop, t, failed, progress)

    return monitor


def fast_run_log(emulation: FastEmulation, t: np.ndarray, data: np.ndarray) -> RunLog:
    """Python mode's log from fast mode's: its samples ``data`` at the times ``t`` (s) and the polynomials.

    The aircraft's state and pose come from its polynomial; the reference's
    derivatives as the controller read them (a sample on a pilot step from the
    piece before it, which the source held); ``û`` and ``Δ_n`` from the logged
    states and law outputs by the controller's own functions (vectorised).
    """
    resolved, polynomials = emulation.resolved, emulation.polynomials
    logs = {name: data[rows] for name, rows in emulation.log_rows.items()}
    extended = logs["multicopter"][FAST_MULTICOPTER_EXTENDED]
    x_M, chi = extended[EXTENDED_MULTICOPTER].copy(), extended[EXTENDED_COMPENSATOR].copy()
    x_A = polynomials.aircraft_states_at(t)
    R_WA = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
    lever_A = resolved.aircraft_camera_lever_arm_m
    derivatives = polynomials.values.rows(slice(ref_position_derivative(1).start, REFERENCE_ANGULAR_VELOCITY.stop))
    values = derivatives.values(t, from_left=True)  # ṗ … p⁗, ω_A
    angular = polynomials.values.rows(REFERENCE_ANGULAR_VELOCITY).values(t, 1, from_left=True)  # ω̇_A
    reference = np.concatenate([
        x_A[FW_POSITION] + (R_WA * lever_A[None, :, None]).sum(axis=1), values[:-3],
        x_A[FW_QUATERNION] / np.linalg.norm(x_A[FW_QUATERNION], axis=0), values[-3:], angular])
    with np.errstate(all="ignore"):  # a run that went non-finite logged it; the metrics skip such samples
        camera = camera_pose(x_M, resolved.multicopter_camera_lever_arm_m)
        R_WM = logs["multicopter"][FAST_MULTICOPTER_ROTATION]
        law = logs["controller"][LAW_OUTPUT_INTERMEDIATES]
        control, _, decoupling = dfl_outputs(x_M, chi, R_WM, law, resolved.multicopter)
        air_data = air_data_of_state(x_A, resolved.wind_W)
    times, inputs = resolved.pilot_times, resolved.pilot_inputs
    signals = {
        "aircraft_state": x_A,
        # At a step's own time the log holds the input before it, as python mode's held pilot input.
        "aircraft_control": inputs[:, np.maximum(np.searchsorted(times, t, side="left") - 1, 0)],
        "air_data": air_data,
        "reference": reference,
        "multicopter_state": x_M,
        "camera_pose": camera,
        "compensator_state": chi,
        "thrust_second_derivative": control[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1].copy(),
        "torque": control[INPUT_TORQUE].copy(),
        "gimbal_rate": control[INPUT_GIMBAL_RATE].copy(),
        "commanded_v": law[INTERMEDIATE_V].copy(),
        "decoupling_matrix": decoupling,
    }
    return RunLog(t.copy(), signals)


class FastBackend:
    """``simulation_mode: fast``: the compiled loop on polynomial references (see the module).

    Args:
        knot_period_s: knot spacing (s) of the reference polynomials.
        aircraft_accuracy: the aircraft's RK5 target accuracy (relative) when building them.
    """

    name = "fast"

    def __init__(self, knot_period_s: float = 0.2, aircraft_accuracy: float = 1e-8):
        self.knot_period_s, self.aircraft_accuracy = knot_period_s, aircraft_accuracy

    def simulate(self, resolved: ResolvedScenario, *, progress: bool = False,
                 polynomials: ReferencePolynomials | None = None) -> RunResult:
        """Runs a scenario in fast mode (:class:`~fwemu_drake.run.backend.Backend`).

        Args:
            resolved: the resolved scenario.
            progress: progress lines on stderr.
            polynomials: a prebuilt reference of the same aircraft flight (a sweep's); built here
                when omitted, and then its cost is part of the run's.
        """
        wall_start = time.perf_counter()
        polynomials = polynomials or build_reference_polynomials(resolved, self.knot_period_s,
                                                                 self.aircraft_accuracy)
        simulator, emulation = fast_simulator(resolved, polynomials)
        stop: dict = {}
        reporter = ProgressReporter(f"{resolved.scenario.name} (fast)", resolved.scenario.duration_s, progress)
        monitor = fast_limits_monitor(emulation, simulator, reporter, stop)
        simulator.set_monitor(monitor)
        context = simulator.get_mutable_context()
        end = min(resolved.scenario.duration_s, polynomials.end_s)
        monitor(context)  # the start, which python mode's Simulator.Initialize checks too
        try:
            if "reason" not in stop:
                advance_fast(simulator, emulation, end)
        except RuntimeError as e:
            if "reason" not in stop:
                stop["reason"], stop["time"] = f"the integrator failed: {e}", context.get_time()
        if "reason" not in stop and polynomials.flight_stop:
            stop["reason"], stop["time"] = f"{polynomials.flight_stop} at t = {end:.4f} s", end
        log = emulation.logger.FindLog(context)
        run_log = fast_run_log(emulation, log.sample_times(), log.data())
        cost = run_cost(time.perf_counter() - wall_start, context.get_time(), simulator.get_num_steps_taken(),
                        reference_build_time_s=polynomials.build_time_s, simulation_mode=self.name)
        return finish_run(resolved, run_log, cost, stop.get("reason"), stop.get("time", context.get_time()),
                          emulation)
