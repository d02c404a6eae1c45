"""The sampled law's hold: what the flight software sends the vehicle for one period (pure equations).

This module owns :func:`held_commands`. At a tick the software has the law's commands ``û`` at the state it
read, and its own compensator ``χ = [T, Ṫ]``, a double integrator it advances exactly over the period under
the held ``T̈``. It sends one command for the whole period (the vehicle holds it); ``docs/flight_software.md``
derives the error each hold leaves:

- ``zero_order``: the tick's commands, ``T = χ₁``. Over the period the held command lags the continuous law's
  by ``h/2`` on average, so the camera error is first order in the period ``h``;
- ``predictive``: each command at the middle of the period: ``T̈``, the torque and the gimbal rates
  extrapolated from this tick and the last by half a period, and the thrust from the compensator's own
  polynomial under that ``T̈``, ``T + Ṫ h/2 + T̈ h²/8``. The mean lag cancels, and the error is second order
  in ``h``.
"""

import numpy as np

from ..layouts import COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE


def held_commands(hold: str, period_s: float, thrust_accel: object, chi: np.ndarray, torque: np.ndarray,
                  gimbal_rate: np.ndarray, previous_thrust_accel: object, previous_torque: np.ndarray,
                  previous_gimbal_rate: np.ndarray) -> tuple[object, object, np.ndarray, np.ndarray]:
    """What to hold for one period: ``(T̈ (N/s²) for the compensator, thrust (N), body torque (3, N·m), gimbal
    rates (rad/s))``. Scalar-generic.

    Args:
        hold: ``zero_order`` or ``predictive`` (:data:`~fwemu_drake.models.dfl.HOLDS`).
        period_s: the software's period ``h = 1/f_c`` (s).
        thrust_accel: the law's ``T̈`` at the tick (N/s²).
        chi: the compensator's ``[T (N), Ṫ (N/s)]`` at the tick.
        torque: the law's torque at the tick.
        gimbal_rate: the law's gimbal rates at the tick.
        previous_thrust_accel, previous_torque, previous_gimbal_rate: the law's commands at the tick before
            (the same as this tick's at the first).
    """
    torque, gimbal_rate = np.asarray(torque), np.asarray(gimbal_rate)
    if hold == "zero_order":
        return thrust_accel, chi[COMPENSATOR_THRUST], torque, gimbal_rate
    # Each command at the middle of the period: extrapolated from this tick and the last by half a period.
    thrust_accel = thrust_accel + (thrust_accel - previous_thrust_accel) * 0.5
    half = 0.5 * period_s
    thrust = chi[COMPENSATOR_THRUST] + chi[COMPENSATOR_THRUST_RATE] * half + thrust_accel * (0.5 * half * half)
    return (thrust_accel, thrust, torque + (torque - np.asarray(previous_torque)) * 0.5,
            gimbal_rate + (gimbal_rate - np.asarray(previous_gimbal_rate)) * 0.5)
