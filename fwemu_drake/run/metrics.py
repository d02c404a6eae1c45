"""A run's metrics, from its log: camera errors, authority, margins, the vehicle's envelope and the cost.

This module owns :func:`compute_metrics` (and its groups), :func:`saturation_metrics`,
:func:`lever_arm_metrics`, :func:`run_cost` and :func:`finish_run`, which turns a backend's log into a
:class:`~fwemu_drake.run.log.RunResult` (or the :class:`~fwemu_drake.run.log.SimulationStopped` holding one).
The metrics' keys are listed in ``docs/architecture.md``.
"""

import math

import numpy as np

from ..layouts import (
    AIR_VELOCITY,
    AIR_DATA_AIRSPEED,
    ANGULAR_VELOCITY,
    COMPENSATOR_THRUST,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    LEVER_ARM_BOUND,
    LEVER_ARM_KAPPA,
    POSITION,
    QUATERNION,
)
from ..numerics.rotation import rotation_angle_between_deg, rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from .feasibility import envelope_section, feasibility_report, requirements_from_states
from .governor_stage import governor_metrics
from .log import LOGGED_SIGNALS, RunLog, RunResult, SimulationStopped, StopKind

TIMING_FIELDS = ("wall_time_s", "realtime_factor", "reference_build_time_s", "camera_render_time_per_frame_s")
"""The metrics that measure the machine rather than the run: identical inputs give identical
metrics apart from these."""


def _max_rms(values: np.ndarray) -> tuple[float, float]:
    if values.size == 0:
        return float("nan"), float("nan")
    return float(np.max(values)), float(np.sqrt(np.mean(values**2)))


def _finite_float(value: float) -> float | None:
    """A metric's value for JSON: None where it is not finite (a run that stopped on a non-finite state)."""
    value = float(value)
    return value if np.isfinite(value) else None


def compute_metrics(resolved: ResolvedScenario, log: RunLog, cost: dict,
                    step_crossings: dict[str, dict] | None = None) -> dict:
    """Returns the run's metrics as a flat dict (units in the key names; see ``docs/architecture.md``).

    Camera position and attitude errors (max and RMS, whole run and after
    ``transient_s``); authority (thrust and thrust-to-weight against the
    published maximum, torque, gimbal rates, tilt, body rate); singularity
    margins; the aircraft's speed range; the lever arm's compensation and
    whether it is causal; ``envelope``, the verdict against the vehicle:
    ``fwemu check``'s report of what the run met at its log samples
    (:func:`~fwemu_drake.run.feasibility.feasibility_report`) with the first
    crossing of each vehicle limit at the integrator's steps
    (``step_crossings``, :class:`~fwemu_drake.run.feasibility.EnvelopeMonitor`;
    :func:`~fwemu_drake.run.feasibility.envelope_section`); the optional
    stages' signals (rotors, wind, sensing, saturation, lever arm, camera roll);
    and the ``cost`` entries. Samples with non-finite values are left out of the
    ranges (a run stopped on a non-finite state keeps its finite samples).
    """
    scenario = resolved.scenario
    metrics = {"scenario": scenario.name, "duration_s": scenario.duration_s,
               "lever_arm_compensation": resolved.lever_arm_compensation,
               "lever_arm_compensation_causal": resolved.lever_arm_compensation != "preview"}
    if len(log.t) == 0:
        return {**metrics, **cost}
    with np.errstate(invalid="ignore", over="ignore"):
        position_error, attitude_error = log.camera_position_error_m(), log.camera_attitude_error_deg()
    finite = np.all([np.isfinite(log[name]).all(axis=0) for name in LOGGED_SIGNALS], axis=0)
    after = finite & (log.t >= scenario.transient_s - 1e-12)
    metrics.update(_camera_error_metrics(position_error, attitude_error, finite, after, scenario.transient_s))
    if not finite.any():
        return {**metrics, **cost}
    met = requirements_from_states(resolved, log.t[finite], log["multicopter_state"][:, finite],
                                   log["compensator_state"][:, finite], log["torque"][:, finite],
                                   log["gimbal_rate"][:, finite])  # fwemu check's figures, from what the run met
    metrics.update(_authority_metrics(resolved, log, finite, met.tilt_deg))
    metrics.update(_optional_signal_metrics(log, finite, after, position_error, scenario.log_period_s))
    metrics["envelope"] = envelope_section(resolved, feasibility_report(resolved, met), step_crossings or {})
    metrics["within_vehicle_envelope"] = metrics["envelope"]["within"]
    if "lever_arm_error" in log.signals:
        metrics.update(lever_arm_metrics(log, finite, position_error))
    if resolved.gimbal == "three_axis":
        camera_roll = np.degrees(log["multicopter_state"][GIMBAL_CAMERA_ROLL, finite])
        metrics["gimbal_camera_roll_range_deg"] = [float(camera_roll.min()), float(camera_roll.max())]
    metrics.update(cost)
    return {key: (_finite_float(value) if isinstance(value, float) else value) for key, value in metrics.items()}


def _camera_error_metrics(position_error: np.ndarray, attitude_error: np.ndarray, finite: np.ndarray,
                          after: np.ndarray, transient_s: float) -> dict:
    """The camera's position (m) and attitude (deg) errors: max and RMS over the finite samples, and after the
    transient (``after``)."""
    metrics = {}
    metrics["camera_position_error_max_m"], metrics["camera_position_error_rms_m"] = _max_rms(position_error[finite])
    metrics["camera_attitude_error_max_deg"], metrics["camera_attitude_error_rms_deg"] = _max_rms(
        attitude_error[finite])
    metrics["transient_s"] = transient_s
    (metrics["camera_position_error_max_after_transient_m"],
     metrics["camera_position_error_rms_after_transient_m"]) = _max_rms(position_error[after])
    (metrics["camera_attitude_error_max_after_transient_deg"],
     metrics["camera_attitude_error_rms_after_transient_deg"]) = _max_rms(attitude_error[after])
    return metrics


def _authority_metrics(resolved: ResolvedScenario, log: RunLog, finite: np.ndarray, tilt_deg: np.ndarray) -> dict:
    """What the law asked of the vehicle at the finite samples: thrust against the published maximum (N), torque
    (N·m), gimbal rates and ranges (deg/s, deg), tilt and body rate, the gimbal lock's and the decoupling's
    margins, and the aircraft's speed range (m/s)."""
    mc = resolved.multicopter
    weight = mc.mass_kg * mc.gravity_m_s2
    x_M = log["multicopter_state"][:, finite]
    thrust = log["compensator_state"][COMPENSATOR_THRUST, finite]
    size = int(round(math.sqrt(log["decoupling_matrix"].shape[0])))  # 6, or 7 with the three-axis gimbal
    decoupling = log["decoupling_matrix"][:, finite].T.reshape(-1, size, size)
    singular_values = np.linalg.svd(decoupling, compute_uv=False)
    gimbal_rate = np.degrees(np.abs(log["gimbal_rate"][:, finite]))
    body_rate = np.degrees(np.linalg.norm(x_M[ANGULAR_VELOCITY], axis=0))
    roll, pitch = np.degrees(x_M[GIMBAL_ROLL]), np.degrees(x_M[GIMBAL_PITCH])
    airspeed = log["air_data"][AIR_DATA_AIRSPEED, finite]
    return {
        "thrust_min_N": float(thrust.min()),
        "thrust_max_N": float(thrust.max()),
        "thrust_to_weight_min": float(thrust.min() / weight),
        "thrust_to_weight_max": float(thrust.max() / weight),
        "published_max_thrust_N": mc.max_thrust_N(),
        "published_max_thrust_to_weight": mc.max_thrust_N() / weight,
        "thrust_exceeds_published_max": bool(thrust.max() > mc.max_thrust_N()),
        "torque_max_Nm": float(np.linalg.norm(log["torque"][:, finite], axis=0).max()),
        "gimbal_rate_max_deg_s": float(gimbal_rate.max()),
        "gimbal_roll_range_deg": [float(roll.min()), float(roll.max())],
        "gimbal_pitch_range_deg": [float(pitch.min()), float(pitch.max())],
        "multicopter_tilt_max_deg": float(tilt_deg.max()),
        "multicopter_body_rate_max_deg_s": float(body_rate.max()),
        "min_abs_cos_gimbal_roll": float(np.abs(np.cos(x_M[GIMBAL_ROLL])).min()),
        "gimbal_lock_margin_min_deg": float(90.0 - np.abs(np.degrees(np.arcsin(np.sin(x_M[GIMBAL_ROLL])))).max()),
        "decoupling_min_singular_value": float(singular_values[:, -1].min()),
        "decoupling_min_abs_determinant": float(np.abs(np.linalg.det(decoupling)).min()),
        "aircraft_speed_range_m_s": [float(airspeed.min()), float(airspeed.max())],
    }


def _optional_signal_metrics(log: RunLog, finite: np.ndarray, after: np.ndarray, position_error: np.ndarray,
                             log_period_s: float) -> dict:
    """The metrics of the signals only some stages log: the rotors' thrust range (N), the wind at the
    multicopter and its estimate's error (m/s), the sensed state's errors (m, deg), the rotors' saturation.
    ``finite`` marks the samples whose signals are all finite, ``after`` those of them after the transient."""
    metrics = {}
    if "rotor_thrust" in log.signals:
        rotor = log["rotor_thrust"][:, finite]
        metrics["rotor_thrust_range_N"] = [float(rotor.min()), float(rotor.max())]
    if "multicopter_wind" in log.signals:
        wind = log["multicopter_wind"][:, finite]
        metrics["multicopter_wind_speed_max_m_s"] = float(np.linalg.norm(wind, axis=0).max())
        if "wind_estimate" in log.signals:
            estimate_error = np.linalg.norm(log["wind_estimate"][AIR_VELOCITY] - log["multicopter_wind"], axis=0)
            (metrics["wind_estimate_error_max_after_transient_m_s"],
             metrics["wind_estimate_error_rms_after_transient_m_s"]) = _max_rms(estimate_error[after])
    if "sensed_state" in log.signals:
        sensed = log["sensed_state"][:, after]
        true = log["multicopter_state"][:, after]
        position = np.linalg.norm(sensed[POSITION] - true[POSITION], axis=0)
        attitude = rotation_angle_between_deg(rotation_matrix_from_quaternion(sensed[QUATERNION]),
                                              rotation_matrix_from_quaternion(true[QUATERNION]))
        (metrics["sensed_position_error_max_after_transient_m"],
         metrics["sensed_position_error_rms_after_transient_m"]) = _max_rms(position)
        (metrics["sensed_attitude_error_max_after_transient_deg"],
         metrics["sensed_attitude_error_rms_after_transient_deg"]) = _max_rms(np.asarray(attitude))
    if "rotor_saturation" in log.signals:
        metrics.update(saturation_metrics(log.t, log["rotor_saturation"][0], position_error, log_period_s))
    return metrics


SATURATION_TOLERANCE_N = 1e-6
"""A log sample counts as saturated where the limits changed a rotor's command by more than this (N)."""
RECOVERY_ERROR_M = 1e-3
"""Recovered: the camera position error stays below this (m) for :data:`RECOVERY_HOLD_S`."""
RECOVERY_HOLD_S = 1.0


def saturation_metrics(t: np.ndarray, saturation_N: np.ndarray, position_error_m: np.ndarray,
                       log_period_s: float) -> dict:
    """The rotors' saturation: its time, the camera error during and after it, and the recovery.

    Args:
        t: the log times (s).
        saturation_N: the rotors' ``saturation`` output at them (the largest change to a rotor's command, N).
        position_error_m: the camera position error at them (m).
        log_period_s: the log's period (s): each saturated sample counts for one period.

    Returns:
        ``rotor_saturation_time_s`` (on the log grid), ``rotor_saturation_first_s`` and ``…_end_s`` (the first
        saturated sample and the sample after the last, null without saturation), ``…_command_change_max_N``,
        ``camera_position_error_max_during_saturation_m``, ``…_after_saturation_m`` (from its end on; null if
        saturated at the end), and ``saturation_recovery_time_s``: from the end until the error stays below
        :data:`RECOVERY_ERROR_M` for :data:`RECOVERY_HOLD_S` (null if it does not within the run).
    """
    saturated = np.nan_to_num(saturation_N, nan=np.inf) > SATURATION_TOLERANCE_N
    result = {"rotor_saturation_time_s": float(saturated.sum() * log_period_s),
              "rotor_saturation_command_change_max_N": float(np.nanmax(saturation_N)) if len(t) else 0.0,
              "rotor_saturation_first_s": None, "rotor_saturation_end_s": None,
              "camera_position_error_max_during_saturation_m": None,
              "camera_position_error_max_after_saturation_m": None, "saturation_recovery_time_s": None}
    if not saturated.any():
        return result
    indices = np.nonzero(saturated)[0]
    result["rotor_saturation_first_s"] = float(t[indices[0]])
    result["camera_position_error_max_during_saturation_m"] = float(np.nanmax(position_error_m[saturated]))
    last = indices[-1]
    if last + 1 >= len(t):
        return result
    end = float(t[last + 1])
    result["rotor_saturation_end_s"] = end
    after = position_error_m[last + 1:]
    result["camera_position_error_max_after_saturation_m"] = float(np.nanmax(after))
    below = np.nan_to_num(after, nan=np.inf) < RECOVERY_ERROR_M
    times = t[last + 1:]
    # The first sample from which no sample within the hold is at or above the error (and the hold fits the run):
    # a sample below it qualifies when the next one that is not comes after the hold.
    above = np.flatnonzero(~below)
    for k in np.flatnonzero(below):
        if times[k] + RECOVERY_HOLD_S > times[-1] + 1e-9:
            break
        following = above[np.searchsorted(above, k):]
        if len(following) == 0 or times[following[0]] > times[k] + RECOVERY_HOLD_S + 1e-9:
            result["saturation_recovery_time_s"] = float(times[k] - end)
            break
    return result


LEVER_ARM_INTEGRATION_ALLOWANCE_M = 1e-5
"""The integrator's share in ``lever_arm_error_within_bound`` (m): the library's fixed-step RK3 at 5 ms
leaves up to ~1e-6 m of camera error with ``t_G = 0``; the allowance is ten times that."""


def lever_arm_metrics(log: RunLog, finite: np.ndarray, position_error: np.ndarray,
                      tolerance_m: float = LEVER_ARM_INTEGRATION_ALLOWANCE_M) -> dict:
    """The lever arm's metrics: ``κ`` (max, and the time at or above 1), the error bound (max, m; the
    feedforward's bound, or the stable inversion's residual), and whether the camera position error stayed within the bound (plus ``tolerance_m``, the
    integration's share) at every sample, with the largest ratio of the two where the bound exceeds 1e-9 m."""
    kappa, bound = log["lever_arm_error"][LEVER_ARM_KAPPA][finite], log["lever_arm_error"][LEVER_ARM_BOUND][finite]
    error = position_error[finite]
    bounded = np.isfinite(bound)
    positive = bounded & (bound > 1e-9)  # the ratio where the bound is not itself at the integrator's level
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 0.0
    return {
        "lever_arm_kappa_max": float(kappa.max()),
        "lever_arm_kappa_at_least_one_s": float(np.count_nonzero(kappa >= 1.0) * period),
        "lever_arm_error_bound_max_m": float(bound[bounded].max()) if bounded.any() else math.inf,
        "lever_arm_error_within_bound": bool(np.all(error[bounded] <= bound[bounded] + tolerance_m)),
        "lever_arm_error_to_bound_max": float(np.max(error[positive] / bound[positive])) if positive.any() else 0.0,
    }


def run_cost(wall_time_s: float, simulated_time_s: float, integrator_steps: int, **extra) -> dict:
    """The cost entries of the metrics: wall time (s), simulated time (s), real-time factor, steps, and ``extra``."""
    return {"wall_time_s": wall_time_s, "simulated_time_s": simulated_time_s,
            "realtime_factor": simulated_time_s / wall_time_s if wall_time_s > 0 else float("inf"),
            "integrator_steps": int(integrator_steps), **extra}


def finish_run(resolved: ResolvedScenario, log: RunLog, cost: dict, stop_reason: str | None, stop_time_s: float,
               emulation: object = None, *, stop_kind: StopKind | None = None,
               step_crossings: dict[str, dict] | None = None) -> RunResult:
    """Computes a run's metrics; returns its result, or raises SimulationStopped holding it if it stopped.

    Args:
        resolved: the resolved scenario.
        log: what was logged.
        cost: from :func:`run_cost`.
        stop_reason: why and when the run stopped (None: it completed).
        stop_time_s: the simulated time of the stop (s).
        emulation: the backend's built Diagram and handles.
        stop_kind: the kind of the stop (required with ``stop_reason``).
        step_crossings: the first crossing of each vehicle limit at the integrator's steps
            (:class:`~fwemu_drake.run.feasibility.EnvelopeMonitor`).
    """
    if stop_reason is not None and stop_kind is None:
        raise ValueError(f"finish_run: a stop needs its kind ({stop_reason!r})")
    metrics = compute_metrics(resolved, log, cost, step_crossings)
    if "governor" in log.signals:
        governor = getattr(emulation, "reference_governor", None)
        metrics["governor"] = governor_metrics(log.t, log["governor"], log.camera_position_error_m(),
                                               governor.solve_times_s if governor is not None else [])
    if stop_reason is None:
        metrics["status"] = "completed"
    elif stop_kind is StopKind.INTERRUPTED:
        metrics["status"], metrics["stop_reason"] = "interrupted", stop_reason
    else:
        metrics["status"] = f"stopped: {stop_reason}"
    metrics["stop_kind"] = None if stop_reason is None else stop_kind.value
    if "envelope" in metrics:
        metrics["summary"] = (f"{'completed' if stop_reason is None else metrics['status'].split(':')[0]}, "
                              f"{metrics['envelope']['verdict']}")
    result = RunResult(resolved, log, metrics, stop_reason, emulation,
                       None if stop_reason is None else float(stop_time_s),
                       None if stop_reason is None else stop_kind)
    if stop_reason is not None:
        raise SimulationStopped(stop_reason, stop_time_s, result, stop_kind)
    return result
