"""The real air at the multicopter: wind shear and Dryden turbulence (pure equations).

This module owns the power-law shear (:func:`sheared_wind`) and the Dryden turbulence model of
MIL-F-8785C at low altitude: its intensities and scale lengths (:func:`dryden_low_altitude`) and its shaping
filters as one state-space model (:func:`dryden_state_space`). The Drake systems that realise them are
:class:`~fwemu_drake.systems.multicopter_wind.MulticopterWind` and the builder
:func:`~fwemu_drake.run.weather.add_multicopter_turbulence`; ``docs/model.md`` has the derivation.

Dryden's forming filters, driven by unit-intensity white noise ``n`` (``E[n(t) n(t+τ)] = δ(τ)``), at the
airspeed ``V`` through the frozen field (Taylor's hypothesis):

- longitudinal ``H_u(s) = σ_u √(2 L_u/V) / (1 + (L_u/V) s)``;
- lateral and vertical ``H(s) = σ √(L/V) (1 + √3 (L/V) s) / (1 + (L/V) s)²``;

each with variance ``σ²`` and the one-sided spectrum ``Φ(ω) = |H(jω)|²/π`` (``∫₀^∞ Φ dω = σ²``), MIL-F-8785C's
``Φ_u = σ_u² (2 L_u/(π V)) / (1 + (L_u ω/V)²)`` and ``Φ_v = σ_v² (L_v/(π V)) (1 + 3 (L_v ω/V)²)/(1 + (L_v ω/V)²)²``.
The components are taken along W's axes (``u`` along x); the filters' relative degree is one, so the gusts
are continuous but not differentiable: the multicopter's controller never differentiates them (it sees
them only through its velocity), and the wind observer estimates them.
"""

import dataclasses
import math

import numpy as np

from .params import ParameterError
from .rotors import generic_max

FEET_M = 0.3048
KNOT_M_S = 0.514444
TURBULENCE_INTENSITIES = {"none": 0.0, "light": 15.0 * KNOT_M_S, "moderate": 30.0 * KNOT_M_S,
                          "severe": 45.0 * KNOT_M_S}
"""MIL-F-8785C's low-altitude intensities: the wind speed at 20 ft, ``W20`` (m/s), of light, moderate and
severe turbulence (15, 30 and 45 knots)."""
SHEAR_HEIGHT_FLOOR = 0.01
"""The shear law's floor on ``z/z_ref``: finite at and below the ground."""
LOW_ALTITUDE_RANGE_M = (10.0 * FEET_M, 1000.0 * FEET_M)
"""The heights (m) over which MIL-F-8785C's low-altitude model holds: 10 to 1000 ft."""


@dataclasses.dataclass(frozen=True)
class DrydenTurbulence:
    """Intensities (m/s) and scale lengths (m) of the three components, with the airspeed ``V`` (m/s)."""

    sigma_m_s: tuple[float, float, float]
    scale_length_m: tuple[float, float, float]
    airspeed_m_s: float


def dryden_low_altitude(altitude_m: float, wind_speed_20ft_m_s: float, airspeed_m_s: float) -> DrydenTurbulence:
    """MIL-F-8785C's low-altitude Dryden model at height ``h``, with ``W20`` (m/s) and the airspeed ``V`` (m/s).

    In feet: ``L_w = h``, ``L_u = L_v = h/(0.177 + 0.000823 h)^1.2``; ``σ_w = 0.1 W20``,
    ``σ_u = σ_v = σ_w/(0.177 + 0.000823 h)^0.4``.

    Raises:
        ParameterError: ``h`` outside 10–1000 ft, or a non-positive airspeed or negative ``W20``.
    """
    low, high = LOW_ALTITUDE_RANGE_M
    if not (math.isfinite(altitude_m) and low <= altitude_m <= high):
        raise ParameterError(f"'multicopter.turbulence.altitude_m' must lie in [{low:.3f}, {high:.1f}] m (MIL-F-8785C's "
                             f"low-altitude model, 10–1000 ft), got {altitude_m}")
    if not (math.isfinite(airspeed_m_s) and airspeed_m_s > 0.0):
        raise ParameterError(f"'multicopter.turbulence.airspeed_m_s' must be positive (m/s), got {airspeed_m_s}")
    if not (math.isfinite(wind_speed_20ft_m_s) and wind_speed_20ft_m_s >= 0.0):
        raise ParameterError(f"the turbulence's wind speed at 20 ft must be non-negative, got {wind_speed_20ft_m_s}")
    h_ft = altitude_m / FEET_M
    factor = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * wind_speed_20ft_m_s
    sigma_u = sigma_w / factor ** 0.4
    length_u = h_ft / factor ** 1.2 * FEET_M
    return DrydenTurbulence((sigma_u, sigma_u, sigma_w), (length_u, length_u, altitude_m), float(airspeed_m_s))


def dryden_state_space(turbulence: DrydenTurbulence) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of the three forming filters (5 states; input the white noise (3), output the gust (3),
    m/s, W). Per lateral or vertical component, with ``τ = L/V``: ``ẋ1 = x2``, ``ẋ2 = −x1/τ² − 2 x2/τ + n``,
    ``gust = σ √τ (x1 + √3 τ x2)/τ²``."""
    sigma, length, speed = turbulence.sigma_m_s, turbulence.scale_length_m, turbulence.airspeed_m_s
    A, B, C = np.zeros((5, 5)), np.zeros((5, 3)), np.zeros((3, 5))
    tau_u = length[0] / speed
    A[0, 0], B[0, 0], C[0, 0] = -1.0 / tau_u, 1.0, sigma[0] * math.sqrt(2.0 / tau_u)
    for axis, first in ((1, 1), (2, 3)):
        tau = length[axis] / speed
        A[first, first + 1] = 1.0
        A[first + 1, first], A[first + 1, first + 1] = -1.0 / tau ** 2, -2.0 / tau
        B[first + 1, axis] = 1.0
        gain = sigma[axis] * math.sqrt(tau) / tau ** 2
        C[axis, first], C[axis, first + 1] = gain, gain * math.sqrt(3.0) * tau
    return A, B, C, np.zeros((3, 3))


def dryden_spectrum(turbulence: DrydenTurbulence, omega_rad_s: np.ndarray) -> np.ndarray:
    """MIL-F-8785C's one-sided spectra ``Φ_u, Φ_v, Φ_w`` ((3, n), (m/s)²/(rad/s)) at temporal frequencies ω."""
    omega = np.asarray(omega_rad_s, dtype=float)
    speed = turbulence.airspeed_m_s
    rows = []
    for axis, (sigma, length) in enumerate(zip(turbulence.sigma_m_s, turbulence.scale_length_m)):
        x = (length * omega / speed) ** 2
        if axis == 0:
            rows.append(sigma ** 2 * 2.0 * length / (math.pi * speed) / (1.0 + x))
        else:
            rows.append(sigma ** 2 * length / (math.pi * speed) * (1.0 + 3.0 * x) / (1.0 + x) ** 2)
    return np.array(rows)


def sheared_wind(wind_reference_W: np.ndarray, height_m: object, reference_height_m: float,
                 exponent: float) -> np.ndarray:
    """The power-law shear ``w(z) = w_ref (z/z_ref)^α`` (m/s, W) at height ``z`` (m, above the ground at
    ``z = 0``); ``α = 0`` is a constant wind. Scalar-generic in ``height_m``, or a float array of heights (the
    winds then stacked along a new first axis, (3, …)); the height is floored at 1 % of ``z_ref`` so that the law
    stays finite at the ground."""
    wind = np.asarray(wind_reference_W, dtype=float)
    if isinstance(height_m, np.ndarray) and height_m.dtype != object:  # heights along a flight, at once
        factor = np.maximum(height_m * (1.0 / reference_height_m), SHEAR_HEIGHT_FLOOR) ** exponent
        return wind.reshape(3, *(1,) * height_m.ndim) * factor
    if exponent == 0.0:
        return wind + 0.0 * height_m
    factor = generic_max(height_m * (1.0 / reference_height_m), SHEAR_HEIGHT_FLOOR) ** exponent
    # Entry by entry: numpy's vectorised product with a symbolic factor warns (the FPU's 'invalid' flag).
    return np.array([wind[i] * factor for i in range(3)])
