"""What a run produces, whatever backend ran it: logs, stop reasons, metrics.

This module owns :class:`RunLog`, :class:`RunResult`, :class:`SimulationStopped`
and its :class:`StopKind`, the run limits' checks (:func:`crossed_limits`, shared by
every backend's per-step monitor) and :func:`compute_metrics`. No backend owns it; every backend
returns these types.
"""

import dataclasses
import enum
import math

import numpy as np

from ..layouts import (
    AIR_VELOCITY,
    AIR_DATA_AIRSPEED,
    ANGULAR_VELOCITY,
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    COMPENSATOR_THRUST,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    LEVER_ARM_BOUND,
    LEVER_ARM_KAPPA,
    POSITION,
    QUATERNION,
    REF_POSITION,
    REF_QUATERNION,
)
from ..numerics.rotation import rotation_angle_between_deg, rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from ..scenario.schema import RunLimits, Scenario
from .feasibility import envelope_section, feasibility_report, requirements_from_states

LOGGED_SIGNALS = ("aircraft_state", "aircraft_control", "air_data", "reference", "multicopter_state",
                  "camera_pose", "compensator_state", "thrust_second_derivative", "torque", "gimbal_rate",
                  "commanded_v", "decoupling_matrix")
"""The signals every backend logs (the ports of the same names, see ``docs/architecture.md``)."""

TIMING_FIELDS = ("wall_time_s", "realtime_factor", "reference_build_time_s", "camera_render_time_per_frame_s")
"""The metrics that measure the machine rather than the run: identical inputs give identical
metrics apart from these."""


class StopKind(enum.Enum):
    """Why a run ended before its duration. Code branches on the kind, never on the message; the CLI's exit
    status follows it (4 for ``ENVELOPE``, 130 for ``INTERRUPTED``, 3 for the others)."""

    NON_FINITE = "non_finite"
    """A state became non-finite."""
    SINGULAR = "singular"
    """The model's singularities, by the scenario's ``limits``: the thrust's floor, the gimbal's lock, the
    aircraft's airspeed, the end of the lever arm's stable inversion."""
    INFEASIBLE = "infeasible"
    """The scenario's ``limits`` on what the law may ask: the body rate, the lever arm's ``κ``."""
    DIVERGED = "diverged"
    """The camera position error beyond ``limits.max_camera_position_error_m``."""
    INTEGRATOR_FAILED = "integrator_failed"
    """Drake's integrator raised (its message is the reason)."""
    ENVELOPE = "outside_envelope"
    """With ``limits.stop_at_vehicle_limits`` (``--strict``), the first crossing of a vehicle limit."""
    INTERRUPTED = "interrupted"
    """The user interrupted it (SIGINT, Ctrl-C)."""


class SimulationStopped(RuntimeError):
    """The run ended early; the message says why and when, ``kind`` which kind of end it was.

    Attributes:
        time_s: the simulated time of the stop (s).
        result: what was logged up to the stop (None if nothing was).
        kind: :class:`StopKind`.
    """

    def __init__(self, message: str, time_s: float, result: "RunResult | None" = None,
                 kind: StopKind | None = None):
        super().__init__(message)
        self.time_s = time_s
        self.result = result
        self.kind = kind if kind is not None else (result.stop_kind if result is not None else None)


@dataclasses.dataclass
class RunLog:
    """Logged signals of one run, sampled every ``log_period_s``.

    Attributes:
        t: sample times (s), shape (k,).
        signals: name (:data:`LOGGED_SIGNALS`) → array of shape (size, k).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def camera_position_error_m(self) -> np.ndarray:
        """``|p_MC − p_AC|`` (m) per sample."""
        return np.linalg.norm(self["camera_pose"][CAMERA_POSITION] - self["reference"][REF_POSITION], axis=0)

    def camera_attitude_error_deg(self) -> np.ndarray:
        """Geodesic ``∠(R_WCᵀ R_WA)`` (deg) per sample."""
        cam, ref = self["camera_pose"][CAMERA_QUATERNION], self["reference"][REF_QUATERNION]
        return np.asarray(rotation_angle_between_deg(rotation_matrix_from_quaternion(cam),
                                                     rotation_matrix_from_quaternion(ref))).reshape(len(self.t))


@dataclasses.dataclass
class RunResult:
    """What a run produced."""

    resolved: ResolvedScenario
    log: RunLog
    metrics: dict
    stop_reason: str | None = None
    """None for a complete run; otherwise why and when it stopped."""
    emulation: object = None
    """The backend's built Diagram and handles (python mode: ``EmulationDiagram``; fast mode:
    ``FastEmulation``), for inspection."""
    stop_time_s: float | None = None
    """The simulated time of the stop (s), or None for a complete run."""
    stop_kind: StopKind | None = None
    """Which kind of stop it was, or None for a complete run."""

    @property
    def stop(self) -> tuple[str, float] | None:
        """``(stop_reason, stop_time_s)`` of a stopped run, or None (what the figures mark)."""
        return None if self.stop_reason is None else (self.stop_reason, self.stop_time_s)

    @property
    def scenario(self) -> Scenario:
        """The scenario that was run."""
        return self.resolved.scenario


STOP_REASONS = ("diverged: a state became non-finite", "singular: thrust", "singular: gimbal roll",
                "singular: aircraft airspeed", "infeasible: multicopter body rate", "diverged: camera position error",
                "infeasible: lever arm κ", "singular: lever arm preview")
"""The stop checks' messages, in the order :func:`crossed_limits` applies them (each message starts so); the last
is :func:`preview_stop`'s."""
STOP_KINDS = (StopKind.NON_FINITE, StopKind.SINGULAR, StopKind.SINGULAR, StopKind.SINGULAR, StopKind.INFEASIBLE,
              StopKind.DIVERGED, StopKind.INFEASIBLE, StopKind.SINGULAR)
"""The kind of each of :data:`STOP_REASONS`."""


def crossed_limits(limits: RunLimits, weight_N: float, finite: object, thrust_N: object, gimbal_roll_rad: object,
                   camera_error_m: object, airspeed_m_s: object = math.inf, body_rate_rad_s: object = 0.0,
                   lever_arm_kappa: object = 0.0) -> tuple[int, StopKind, str] | None:
    """The first sample at which a run must stop, as ``(index, kind, reason)``, or None: the one checker every
    backend applies, on one step (python mode's monitor) or on a chunk of steps (fast mode).

    The checks, in order (:data:`STOP_REASONS`, :data:`STOP_KINDS`): a non-finite state; ``T/(m g)`` below
    ``limits.min_thrust_to_weight``; ``|cos φ_G|`` below ``limits.min_abs_cos_gimbal_roll``; the aircraft's
    airspeed below ``limits.min_airspeed_m_s``; the multicopter's body rate beyond
    ``limits.max_body_rate_deg_s``; the camera position error beyond ``limits.max_camera_position_error_m``;
    the lever arm's ``κ`` at or beyond ``limits.max_lever_arm_kappa``. At the first sample that fails one,
    the reason is the first that fails there, worded with its values.

    Args:
        limits: the scenario's limits.
        weight_N: the multicopter's weight ``m g`` (N).
        finite: whether each sample's states are all finite (bool, or an array of them).
        thrust_N: the compensator's thrust ``T`` (N), a number or an array of the samples.
        gimbal_roll_rad: ``φ_G`` (rad).
        camera_error_m: ``|p_MC − p_AC|`` (m).
        airspeed_m_s: the aircraft's airspeed (m/s); ``inf`` where it is checked elsewhere, NaN where it is
            not finite.
        body_rate_rad_s: the multicopter's ``|ω_M|`` (rad/s).
        lever_arm_kappa: the lever arm feedforward's ``κ`` (0 without one).
    """
    finite, thrust, roll, error, airspeed, rate, kappa = np.broadcast_arrays(
        np.atleast_1d(np.asarray(finite, dtype=bool)),
        *(np.atleast_1d(np.asarray(value, dtype=float))
          for value in (thrust_N, gimbal_roll_rad, camera_error_m, airspeed_m_s, body_rate_rad_s, lever_arm_kappa)))
    with np.errstate(all="ignore"):  # a diverged step is what this finds
        thrust_to_weight, cos_roll = thrust / weight_N, np.abs(np.cos(roll))
        checks = np.array([~finite | ~np.isfinite(error) | np.isnan(airspeed),
                           thrust_to_weight < limits.min_thrust_to_weight,
                           cos_roll < limits.min_abs_cos_gimbal_roll,
                           airspeed < limits.min_airspeed_m_s,
                           ~(rate <= math.radians(limits.max_body_rate_deg_s)),
                           error > limits.max_camera_position_error_m,
                           ~(kappa < limits.max_lever_arm_kappa)])
    failed = checks.any(axis=0)
    if not failed.any():
        return None
    k = int(np.argmax(failed))
    check = int(np.argmax(checks[:, k]))
    values = (float(thrust[k]), float(thrust_to_weight[k]), float(roll[k]), float(cos_roll[k]), float(airspeed[k]),
              float(rate[k]), float(error[k]), float(kappa[k]))
    return k, STOP_KINDS[check], _stop_reason(check, limits, *values)


def _stop_reason(check: int, limits: RunLimits, thrust_N: float, thrust_to_weight: float, roll_rad: float,
                 cos_roll: float, airspeed_m_s: float, body_rate_rad_s: float, camera_error_m: float,
                 kappa: float) -> str:
    """The words of :func:`crossed_limits`' check ``check`` at one sample's values."""
    if check == 0:
        return STOP_REASONS[0]
    if check == 1:
        return (f"{STOP_REASONS[1]} fell to {thrust_N:.4g} N (T/W = {thrust_to_weight:.4f} < "
                f"limits.min_thrust_to_weight = {limits.min_thrust_to_weight}; the decoupling divides by T)")
    if check == 2:
        return (f"{STOP_REASONS[2]} reached {math.degrees(roll_rad):.2f}° (|cos φ_G| = {cos_roll:.4g} "
                f"< limits.min_abs_cos_gimbal_roll = {limits.min_abs_cos_gimbal_roll})")
    if check == 3:
        return airspeed_stop(limits, airspeed_m_s)
    if check == 4:
        return (f"{STOP_REASONS[4]} reached {math.degrees(body_rate_rad_s):.4g} deg/s (> "
                f"limits.max_body_rate_deg_s = {limits.max_body_rate_deg_s}; there T/W = {thrust_to_weight:.3g} and "
                f"the gimbal roll {math.degrees(roll_rad):.1f}°, |cos φ_G| = {cos_roll:.3g}: the rate grows "
                "without bound as either nears zero)")
    if check == 5:
        return (f"{STOP_REASONS[5]} {camera_error_m:.4g} m > limits.max_camera_position_error_m = "
                f"{limits.max_camera_position_error_m}")
    return (f"{STOP_REASONS[6]} reached {kappa:.4g} (≥ limits.max_lever_arm_kappa = {limits.max_lever_arm_kappa}: "
            "the pivot's offset turns the body's thrust axis as much as its path does; the feedforward's bound "
            "needs κ < 1)")


def preview_stop(time_s: float, preview_end_s: float, end_reason: str) -> str | None:
    """Returns why a run must stop past the end of its lever arm's stable inversion (which ends early, before
    ``end_reason``, where it has no regular solution), or None."""
    if not end_reason or time_s <= preview_end_s + 1e-9 * max(1.0, preview_end_s):
        return None
    return (f"{STOP_REASONS[7]} ends at {preview_end_s:.4f} s, before {end_reason} on the reference's path "
            "(the stable inversion has no regular solution beyond)")


def airspeed_stop(limits: RunLimits, airspeed_m_s: float) -> str | None:
    """The airspeed part of :func:`crossed_limits`: why a run must stop at this aircraft airspeed (m/s), or None.
    Fast mode applies it at every step of the aircraft's own flight."""
    if airspeed_m_s >= limits.min_airspeed_m_s:
        return None
    return (f"{STOP_REASONS[3]} fell to {airspeed_m_s:.3g} m/s (< limits.min_airspeed_m_s = "
            f"{limits.min_airspeed_m_s}; the aerodynamic model is singular at V = 0)")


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
    :func:`~fwemu_drake.run.feasibility.envelope_section`); and the ``cost`` entries. Samples
    with non-finite values are left out of the ranges (a run stopped on a
    non-finite state keeps its finite samples).
    """
    scenario, mc = resolved.scenario, resolved.multicopter
    metrics = {"scenario": scenario.name, "duration_s": scenario.duration_s,
               "lever_arm_compensation": resolved.lever_arm_compensation,
               "lever_arm_compensation_causal": resolved.lever_arm_compensation != "preview"}
    if len(log.t) == 0:
        return {**metrics, **cost}
    weight = mc.mass_kg * mc.gravity_m_s2
    with np.errstate(invalid="ignore", over="ignore"):
        position_error, attitude_error = log.camera_position_error_m(), log.camera_attitude_error_deg()
    finite = np.all([np.isfinite(log[name]).all(axis=0) for name in LOGGED_SIGNALS], axis=0)
    after = finite & (log.t >= scenario.transient_s - 1e-12)

    def values(signal: str) -> np.ndarray:
        return log[signal][:, finite]

    metrics["camera_position_error_max_m"], metrics["camera_position_error_rms_m"] = _max_rms(position_error[finite])
    metrics["camera_attitude_error_max_deg"], metrics["camera_attitude_error_rms_deg"] = _max_rms(
        attitude_error[finite])
    metrics["transient_s"] = scenario.transient_s
    (metrics["camera_position_error_max_after_transient_m"],
     metrics["camera_position_error_rms_after_transient_m"]) = _max_rms(position_error[after])
    (metrics["camera_attitude_error_max_after_transient_deg"],
     metrics["camera_attitude_error_rms_after_transient_deg"]) = _max_rms(attitude_error[after])
    x_M = values("multicopter_state")
    if x_M.shape[1] == 0:
        return {**metrics, **cost}
    thrust = values("compensator_state")[COMPENSATOR_THRUST]
    met = requirements_from_states(resolved, log.t[finite], x_M, values("compensator_state"), values("torque"),
                                   values("gimbal_rate"))  # fwemu check's figures, from what the run met
    size = int(round(math.sqrt(log["decoupling_matrix"].shape[0])))  # 6, or 7 with the three-axis gimbal
    decoupling = values("decoupling_matrix").T.reshape(-1, size, size)
    singular_values = np.linalg.svd(decoupling, compute_uv=False)
    gimbal_rate = np.degrees(np.abs(values("gimbal_rate")))
    body_rate = np.degrees(np.linalg.norm(x_M[ANGULAR_VELOCITY], axis=0))
    roll, pitch = np.degrees(x_M[GIMBAL_ROLL]), np.degrees(x_M[GIMBAL_PITCH])
    airspeed = values("air_data")[AIR_DATA_AIRSPEED]
    metrics.update({
        "thrust_min_N": float(thrust.min()),
        "thrust_max_N": float(thrust.max()),
        "thrust_to_weight_min": float(thrust.min() / weight),
        "thrust_to_weight_max": float(thrust.max() / weight),
        "published_max_thrust_N": mc.max_thrust_N(),
        "published_max_thrust_to_weight": mc.max_thrust_N() / weight,
        "thrust_exceeds_published_max": bool(thrust.max() > mc.max_thrust_N()),
        "torque_max_Nm": float(np.linalg.norm(values("torque"), axis=0).max()),
        "gimbal_rate_max_deg_s": float(gimbal_rate.max()),
        "gimbal_roll_range_deg": [float(roll.min()), float(roll.max())],
        "gimbal_pitch_range_deg": [float(pitch.min()), float(pitch.max())],
        "multicopter_tilt_max_deg": float(met.tilt_deg.max()),
        "multicopter_body_rate_max_deg_s": float(body_rate.max()),
        "min_abs_cos_gimbal_roll": float(np.abs(np.cos(x_M[GIMBAL_ROLL])).min()),
        "gimbal_lock_margin_min_deg": float(90.0 - np.abs(np.degrees(np.arcsin(np.sin(x_M[GIMBAL_ROLL])))).max()),
        "decoupling_min_singular_value": float(singular_values[:, -1].min()),
        "decoupling_min_abs_determinant": float(np.abs(np.linalg.det(decoupling)).min()),
        "aircraft_speed_range_m_s": [float(airspeed.min()), float(airspeed.max())],
    })
    if "rotor_thrust" in log.signals:
        rotor = values("rotor_thrust")
        metrics["rotor_thrust_range_N"] = [float(rotor.min()), float(rotor.max())]
    if "multicopter_wind" in log.signals:
        metrics["multicopter_wind_speed_max_m_s"] = float(np.linalg.norm(values("multicopter_wind"), axis=0).max())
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
        metrics.update(saturation_metrics(log.t, log["rotor_saturation"][0], position_error, scenario.log_period_s))
    # fwemu check's figures, from what the run met (docs/feasibility.md).
    metrics["envelope"] = envelope_section(resolved, feasibility_report(resolved, met), step_crossings or {})
    metrics["within_vehicle_envelope"] = metrics["envelope"]["within"]
    if "lever_arm_error" in log.signals:
        metrics.update(lever_arm_metrics(log, finite, position_error))
    if resolved.gimbal == "three_axis":
        camera_roll = np.degrees(x_M[GIMBAL_CAMERA_ROLL])
        metrics["gimbal_camera_roll_range_deg"] = [float(camera_roll.min()), float(camera_roll.max())]
    metrics.update(cost)
    return {key: (_finite_float(value) if isinstance(value, float) else value) for key, value in metrics.items()}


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
