"""The wind observer: the air's velocity at the multicopter, estimated inside the drag model (pure equations).

This module owns the observer's gains (:class:`WindObserverGains`, from four poles) and its equations
(:func:`wind_observer_rates`); the Drake system is :class:`~fwemu_drake.systems.wind_observer.WindObserver`.
The derivation is in ``docs/model.md``.

The multicopter's velocity obeys ``v̇ = a(x, T, w) = (T/m) b3 − g e3 + R f(Rᵀ(v − w))/m`` with the drag
``f`` of :mod:`~fwemu_drake.models.drag`. The observer predicts it with the estimate ``ŵ``,

    ``v̂̇ = a(x, T, ŵ) + l₁ e``,  ``e = v − v̂``,

and draws ``ŵ`` from a filter of relative degree two driven by the innovation mapped through the drag's
inverse sensitivity ``G⁻¹ = m R (−J_f)⁻¹ Rᵀ`` (``G = ∂a/∂w``), per axis

    ``ż1 = z2``,  ``ż2 = z3``,  ``ż3 = −b₁ z2 − b₂ z3 + G⁻¹ e``,  ``ŵ = n₀ z1 + n₁ z2``.

So ``ŵ̇ = n₀ z2 + n₁ z3`` is a function of the observer's state and ``ŵ̈ = n₀ z3 + n₁ ż3`` one of the extended
state: the order-4 law gets the estimate's first two derivatives exactly, as part of the extended system.
Frozen ``G``, the error ``(e, w − ŵ)`` has the characteristic polynomial ``(s + l₁) s (s² + b₂ s + b₁) + n₁ s
+ n₀`` on each axis, the four poles given; the integrator in the filter makes a constant wind's ``e``
and ``w − ŵ`` vanish. With no wind and the observer started at ``v̂ = v, z = 0`` the estimate stays zero
exactly, so the exact emulation is unchanged.

Scalar-generic (float, AutoDiffXd, Expression).
"""

import dataclasses

import numpy as np

from ..layouts import (
    OBSERVER_VELOCITY,
    OBSERVER_Z1,
    OBSERVER_Z2,
    OBSERVER_Z3,
    QUATERNION,
    VELOCITY,
    WIND_OBSERVER_STATE_SIZE,
)
from ..numerics.rotation import matTvec, matvec, rotation_matrix_from_quaternion
from ..numerics.small_linear import solve3
from .drag import drag_coefficients, drag_force_jacobian
from .multicopter import translational_acceleration
from .params import DRAG_MODELS, MulticopterParams, ParameterError

OBSERVER_POLE_COUNT = 4


@dataclasses.dataclass(frozen=True)
class WindObserverGains:
    """The observer's coefficients (see the module): ``l₁, b₂`` (1/s), ``b₁`` (1/s²), ``n₁`` (1/s³), ``n₀`` (1/s⁴).

    :func:`wind_observer_gains` places the four poles; ``l₁`` takes half of ``Σ(−λ)``, the rest follows.
    """

    velocity: float
    filter_damping: float
    filter_stiffness: float
    rate_numerator: float
    numerator: float


def wind_observer_gains(poles: list[float]) -> WindObserverGains:
    """The gains whose error polynomial is ``∏ (s − λ_i)`` over the four ``poles`` (1/s, real and negative).

    Matching ``s⁴ + a₃ s³ + a₂ s² + a₁ s + a₀`` with ``l₁ = a₃/2``: ``b₂ = a₃ − l₁``, ``b₁ = a₂ − b₂ l₁``,
    ``n₁ = a₁ − b₁ l₁``, ``n₀ = a₀`` (a quadruple pole ``λ`` gives ``l₁ = b₂ = 2|λ|``, ``b₁ = 2λ²``, ``n₁ = 0``).

    Raises:
        ParameterError: not four poles, or one not real and negative, naming ``controller.wind_observer_poles``.
    """
    values = [float(p) for p in np.atleast_1d(np.asarray(poles, dtype=float))]
    if len(values) != OBSERVER_POLE_COUNT:
        raise ParameterError(f"controller 'wind_observer_poles' needs {OBSERVER_POLE_COUNT} poles (1/s), "
                             f"got {len(values)}: {values}")
    for pole in values:
        if not np.isfinite(pole) or pole >= 0.0:
            raise ParameterError(f"controller 'wind_observer_poles' pole {pole} is not Hurwitz: poles must be real "
                                 "and negative (1/s)")
    _, a3, a2, a1, a0 = np.poly(values)
    velocity = 0.5 * a3
    damping = a3 - velocity
    stiffness = a2 - damping * velocity
    return WindObserverGains(float(velocity), float(damping), float(stiffness), float(a1 - stiffness * velocity),
                             float(a0))


def wind_observer_start(velocity_m_s: np.ndarray) -> np.ndarray:
    """The observer's state at a start with velocity ``v`` (m/s, W): ``v̂ = v``, no wind estimated (12)."""
    state = np.zeros(WIND_OBSERVER_STATE_SIZE)
    state[OBSERVER_VELOCITY] = velocity_m_s
    return state


def wind_observer_rates(x_M: np.ndarray, chi_thrust: object, observer_state: np.ndarray, params: MulticopterParams,
                        gains: WindObserverGains) -> tuple[np.ndarray, np.ndarray]:
    """The observer's state derivative (12) and its estimate ``[ŵ, ŵ̇, ŵ̈]`` (9; m/s, m/s², m/s³; W).

    Args:
        x_M: the multicopter's state (15 or 16; only ``q_WM`` and ``v_WM`` are read).
        chi_thrust: the compensator's thrust ``T`` (N), the collective the law commands.
        observer_state: ``[v̂, z1, z2, z3]`` (12, :data:`~fwemu_drake.layouts.WindObserverState`).
        params: the multicopter; its drag model must be on.
        gains: from :func:`wind_observer_gains`.
    """
    coefficients = drag_coefficients(params)
    if coefficients is None:
        raise ParameterError(f"the wind observer needs the multicopter's drag (multicopter.drag: one of "
                             f"{[model for model in DRAG_MODELS if model != 'none']}): without it the wind does not "
                             "act on the vehicle")
    R = rotation_matrix_from_quaternion(x_M[QUATERNION])
    v = x_M[VELOCITY]
    z1, z2, z3 = observer_state[OBSERVER_Z1], observer_state[OBSERVER_Z2], observer_state[OBSERVER_Z3]
    wind = z1 * gains.numerator + z2 * gains.rate_numerator
    wind_rate = z2 * gains.numerator + z3 * gains.rate_numerator
    acceleration = translational_acceleration(R, v, chi_thrust, params, wind)
    innovation = v - observer_state[OBSERVER_VELOCITY]
    # G⁻¹ e = m R (−J_f)⁻¹ Rᵀ e, with the drag's Jacobian J_f at u = Rᵀ(v − ŵ).
    jacobian = drag_force_jacobian(matTvec(R, v - wind), coefficients)
    sensitivity = [[-jacobian[i][j] for j in range(3)] for i in range(3)]
    body_innovation = matTvec(R, innovation)
    scaled = matvec(R, np.array(solve3(sensitivity, list(body_innovation)))) * params.mass_kg
    z3_rate = scaled - z2 * gains.filter_stiffness - z3 * gains.filter_damping
    wind_acceleration = z3 * gains.numerator + z3_rate * gains.rate_numerator
    rates = np.concatenate([acceleration + innovation * gains.velocity, z2, z3, z3_rate])
    return rates, np.concatenate([wind, wind_rate, wind_acceleration])
