"""The sampled law's hold: what the flight software sends the vehicle for one period (pure equations).

This module owns :func:`held_commands`, :func:`thrust_only_command` and, for a latency, :func:`latency_periods`
and :func:`predicted_state`. At a tick the software has the law's commands ``û`` at the state it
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

from ..layouts import COMMAND_SIZE, COMMAND_THRUST, COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE
from .multicopter import multicopter_state_derivative
from .params import MulticopterParams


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


def thrust_only_command(thrust_N: object) -> np.ndarray:
    """A command ``[T, τ, gimbal rates]`` (:data:`~fwemu_drake.layouts.COMMAND_SIZE`) of ``thrust_N`` (N) alone: no
    torque, the gimbal still. The one held before the first tick (the start's thrust), or a hover."""
    command = np.zeros(COMMAND_SIZE)
    command[COMMAND_THRUST] = thrust_N
    return command


def latency_periods(latency_s: float, period_s: float) -> tuple[int, float]:
    """``latency_s = n h + r`` in periods ``h = period_s``: ``(n, r)`` with ``0 ≤ r < h`` (s), a whole number of
    periods to within 1e-9 of one giving ``r = 0``."""
    periods = latency_s / period_s
    whole = int(np.floor(periods + 1e-9))
    fraction = (periods - whole) * period_s
    return whole, (fraction if fraction > 1e-9 * period_s else 0.0)


def read_times(tick: int, period_s: float, fraction_s: float) -> tuple[float, float]:
    """Tick ``k`` 's time ``k h`` and the time ``t_k − r`` of the state read before it (``r`` is
    :func:`latency_periods`' fraction, ``fraction_s``; the read is the tick with none), both in s and to the bit
    as Drake's periodic events compute them (``offset + k h``: the run's ticks, and its ``latency_sampler`` at
    ``offset = h − r``). A vehicle that reads at these times sees a sensor's sample taken at the same instant
    exactly where the simulated run does."""
    tick_s = tick * period_s
    return tick_s, ((period_s - fraction_s) + (tick - 1) * period_s if fraction_s else tick_s)


PREDICTOR_STEP_S = 5e-3
"""The longest RK4 step (s) of :func:`predicted_state`'s propagation."""


def predicted_state(x_M: np.ndarray, commands: list[tuple[float, np.ndarray]], latency_s: float, now_s: float,
                    params: MulticopterParams, derivative=None, wind_W: np.ndarray | None = None) -> np.ndarray:
    """The multicopter state at ``now_s`` (s) from the one read ``latency_s`` before, propagated with the
    nominal model (in still air, or in the constant air ``wind_W``) under the commands the vehicle held
    meanwhile. Scalar-generic.

    Args:
        x_M: the state read, of ``now_s − latency_s`` (15).
        commands: ``(start_s, [T, τ (3), gimbal rates (2)])``, newest first: each held from its start to the
            next newer one's (the newest to ``now_s``); the oldest must start at or before ``now_s − latency_s``.
        latency_s: the state's age (s).
        now_s: the time to propagate to (s).
        params: the controller's nominal multicopter.
        derivative: ``ẋ_M(x_M, command)`` to propagate with (a compiled form of the same model, in still air);
            None: :func:`~fwemu_drake.models.multicopter.multicopter_state_derivative` with ``params``.
        wind_W: the air's velocity (3, m/s, W) the drag acts in over the horizon (the wind observer's
            estimate); None: still air. Not with ``derivative``.
    """
    if derivative is not None and wind_W is not None:
        raise ValueError("predicted_state: a compiled derivative propagates in still air only")
    x = np.asarray(x_M)
    t = now_s - latency_s
    ends = [now_s] + [start for start, _ in commands[:-1]]
    for (start, command), end in reversed(list(zip(commands, ends))):
        start = max(start, t)
        if end <= start:
            continue
        steps = max(1, int(np.ceil((end - start) / PREDICTOR_STEP_S - 1e-9)))
        h = (end - start) / steps
        thrust, torque, rate = command[0], command[1:4], command[4:]

        def f(state):
            if derivative is not None:
                return derivative(state, command)
            return multicopter_state_derivative(state, thrust, torque, rate, params, wind_W)

        for _ in range(steps):
            k1 = f(x)
            k2 = f(x + k1 * (h / 2))
            k3 = f(x + k2 * (h / 2))
            k4 = f(x + k3 * h)
            x = x + (k1 + 2 * k2 + 2 * k3 + k4) * (h / 6)
        t = end
    return x
