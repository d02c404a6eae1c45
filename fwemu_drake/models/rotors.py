"""The multicopter's rotors: the allocation from collective thrust and body torque to rotor thrusts (pure
equations).

This module owns :func:`allocation_matrix`, :func:`rotor_thrusts` and the saturating allocation
:func:`prioritised_rotor_thrusts`. Rotor ``k``
sits at ``r_k = L (cos α_k, sin α_k, 0)`` in the body (FLU), ``α_k = α_0 + k ·
360°/n``, pushes ``f_k`` along body z and, turning with spin ``s_k = ±1``
(alternating; +1 counter-clockwise seen from above), loads the body with its drag
torque ``−s_k k_Q f_k`` about body z:

    T = Σ f_k,   τ_x = Σ L sin α_k f_k,   τ_y = −Σ L cos α_k f_k,   τ_z = −Σ s_k k_Q f_k

i.e. ``[T, τ] = B f``. With four rotors ``B`` is square and ``f = B⁻¹ [T, τ]``; with
more, the least-norm solution ``f = B⁺ [T, τ]``.
"""

import functools

import numpy as np
from pydrake.symbolic import Expression
from pydrake.symbolic import max as symbolic_max
from pydrake.symbolic import min as symbolic_min

from .params import RotorParams


def allocation_matrix(rotors: RotorParams) -> np.ndarray:
    """``B`` (4, n): rotor thrusts (N) to ``[T (N), τ_x, τ_y, τ_z (N·m, body FLU)]``."""
    n = rotors.count
    azimuth = np.radians(rotors.first_rotor_azimuth_deg) + 2.0 * np.pi * np.arange(n) / n
    spin = rotors.first_rotor_spin * (-1.0) ** np.arange(n)
    L = rotors.arm_length_m
    return np.vstack([np.ones(n), L * np.sin(azimuth), -L * np.cos(azimuth), -spin * rotors.torque_per_thrust_m])


@functools.lru_cache(maxsize=16)
def _allocation_inverse(count: int, arm_length_m: float, first_rotor_azimuth_deg: float, first_rotor_spin: int,
                        torque_per_thrust_m: float) -> np.ndarray:
    rotors = RotorParams(count=count, arm_length_m=arm_length_m, first_rotor_azimuth_deg=first_rotor_azimuth_deg,
                         first_rotor_spin=first_rotor_spin, torque_per_thrust_m=torque_per_thrust_m)
    inverse = np.linalg.pinv(allocation_matrix(rotors))
    inverse.flags.writeable = False  # shared between callers
    return inverse


def allocation_inverse(rotors: RotorParams) -> np.ndarray:
    """``B⁺`` (n, 4) of :func:`allocation_matrix`, computed once per rotor geometry (read-only)."""
    return _allocation_inverse(rotors.count, rotors.arm_length_m, rotors.first_rotor_azimuth_deg,
                               rotors.first_rotor_spin, rotors.torque_per_thrust_m)


def rotor_thrusts(thrust_N: np.ndarray, torque_Nm: np.ndarray, rotors: RotorParams) -> np.ndarray:
    """The rotor thrusts (n, …; N) that give collective ``thrust_N`` (…) and body ``torque_Nm`` (3, …)."""
    wrench = np.concatenate([np.asarray(thrust_N, dtype=float)[None], np.asarray(torque_Nm, dtype=float)])
    return np.tensordot(allocation_inverse(rotors), wrench, axes=1)


def generic_min(a: object, b: object) -> object:
    """``min(a, b)`` for float, AutoDiffXd (which compare) and Expression (``pydrake.symbolic.min``)."""
    if isinstance(a, Expression) or isinstance(b, Expression):
        return symbolic_min(a, b)
    return a if a <= b else b


def generic_max(a: object, b: object) -> object:
    """``max(a, b)`` for float, AutoDiffXd and Expression, as :func:`generic_min`."""
    if isinstance(a, Expression) or isinstance(b, Expression):
        return symbolic_max(a, b)
    return a if a >= b else b


def _extreme(values, pick):
    result = values[0]
    for value in values[1:]:
        result = pick(result, value)
    return result


def prioritised_rotor_thrusts(wrench: np.ndarray, B_inverse: np.ndarray, min_thrust_N: float,
                              max_thrust_N: float) -> np.ndarray:
    """The rotor thrusts (n; N) nearest the command ``wrench = [T (N), τ (N·m)]`` within ``[min, max]`` per rotor,
    by priority. Scalar-generic (float, AutoDiffXd, Expression).

    With ``f = B⁺ [T, τ]`` split into the collective's, roll–pitch's and yaw's parts (the columns of ``B⁺``):

    1. **Roll and pitch** (the thrust direction): their part keeps its direction and is scaled down only if its
       spread across the rotors exceeds ``max − min``.
    2. **Collective**: the per-rotor share ``T/n`` moves as little as puts every rotor in range with that
       roll–pitch part.
    3. **Yaw** last: ``τ_z`` is clamped to the interval every rotor allows on top of 1 and 2 (it always
       contains 0).

    Within the limits the command passes unchanged. Assumes the collective column of ``B⁺`` is uniform
    (``1/n``: rotors evenly on a circle, :func:`allocation_matrix`).
    """
    n = B_inverse.shape[0]
    collective_share = wrench[0] * (1.0 / n)
    roll_pitch = [B_inverse[i, 1] * wrench[1] + B_inverse[i, 2] * wrench[2] for i in range(n)]
    spread = _extreme(roll_pitch, generic_max) - _extreme(roll_pitch, generic_min)
    span = max_thrust_N - min_thrust_N
    # 1. Scale roll–pitch into the span (spread ≥ 0; the floor keeps 0/0 out).
    scale = generic_min(1.0 + 0.0 * spread, span / generic_max(spread, 1e-12 + 0.0 * spread))
    roll_pitch = [value * scale for value in roll_pitch]
    # 2. The collective share into [min − min(rp), max − max(rp)].
    low = min_thrust_N - _extreme(roll_pitch, generic_min)
    high = max_thrust_N - _extreme(roll_pitch, generic_max)
    collective_share = generic_min(generic_max(collective_share, low), high)
    base = [collective_share + value for value in roll_pitch]
    # 3. Yaw within every rotor's room: base_i + B⁺_i3 τ_z ∈ [min, max].
    yaw_low, yaw_high = [], []
    for i in range(n):
        column = float(B_inverse[i, 3])
        ends = ((min_thrust_N - base[i]) * (1.0 / column), (max_thrust_N - base[i]) * (1.0 / column))
        yaw_low.append(ends[0] if column > 0 else ends[1])
        yaw_high.append(ends[1] if column > 0 else ends[0])
    yaw = generic_min(generic_max(wrench[3], _extreme(yaw_low, generic_max)), _extreme(yaw_high, generic_min))
    return np.array([base[i] + B_inverse[i, 3] * yaw for i in range(n)])
