"""The run limits' checks: when a run must stop, of which kind, and in what words.

This module owns :func:`crossed_limits`, the one checker every backend applies (python mode's monitor on one
step, fast mode on a chunk of steps), its messages (:data:`STOP_REASONS`) and kinds (:data:`STOP_KINDS`), and
the aircraft's and the lever arm preview's own stops (:func:`airspeed_stop`, :func:`preview_stop`).
"""

import math

import numpy as np

from ..scenario.schema import RunLimits
from .log import StopKind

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
