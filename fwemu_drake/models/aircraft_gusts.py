"""The virtual aircraft's turbulence: a seeded sum of sinusoids with the Dryden spectra (pure equations).

This module owns :class:`SinusoidalGusts` (the realisation and its exact time derivatives,
:func:`gust_jet`) and :func:`sinusoidal_dryden_gusts`, which draws one from MIL-F-8785C's spectra
(:func:`~fwemu_drake.models.turbulence.dryden_spectrum`). The Drake system that plays it is
:class:`~fwemu_drake.systems.aircraft_gusts.AircraftGusts`; ``docs/model.md`` has the derivation.

The camera extractor differentiates the aircraft's dynamics four times, so the aircraft's wind must be
smooth: Dryden's forming filters driven by white noise give a gust that is continuous but not
differentiable. A sum of sinusoids is C^∞, and its derivatives are exact:

    ``w(t) = w̄ + Σ_k a_k cos(Ω_k t + φ_k)``,  ``w⁽ⁿ⁾(t) = Σ_k a_k Ω_kⁿ cos(Ω_k t + φ_k + n π/2)``,

per component of W (``u`` along x, as for the multicopter's gusts). Each component's band
``[ω_low, ω_high] = [0.01, 50] V/L`` is cut into ``N`` equal bins in ``log ω``; each bin gets one
frequency drawn uniformly inside it, a phase drawn uniformly in ``[0, 2π)``, and the amplitude
``a = √(2 Φ(Ω) Δω)`` of its share of the one-sided spectrum ``Φ``. The band holds 98 % of the
longitudinal variance (``(2/π)(atan 50 − atan 0.01)``) and the 50 bins 96–99 % of each component's, so the
realised σ is within 2 % of the model's, and the autocorrelation follows ``exp(−V τ/L)``.
"""

import dataclasses
import math

import numpy as np

from .turbulence import DrydenTurbulence, dryden_spectrum

GUST_DERIVATIVES = 3
"""How many derivatives of the wind the extractor reads: ``ẇ, ẅ, w⃛`` (its Taylor series is exact to the
third order, which gives the camera's snap)."""
GUST_BAND = (0.01, 50.0)
"""Each component's frequency band, in units of ``V/L`` (rad/s)."""
GUST_COMPONENTS = 50
"""Sinusoids per component by default."""


@dataclasses.dataclass(frozen=True)
class SinusoidalGusts:
    """A wind ``w̄ + Σ a cos(Ω t + φ)`` per component of W; each array (3, N)."""

    mean_W: np.ndarray
    """``w̄`` (3, m/s, W)."""
    amplitudes_m_s: np.ndarray
    frequencies_rad_s: np.ndarray
    phases_rad: np.ndarray


def gust_jet(gusts: SinusoidalGusts, t: object, derivatives: int = GUST_DERIVATIVES) -> np.ndarray:
    """``[w, ẇ, ẅ, w⃛]`` ((4, 3); m/s, m/s², m/s³, m/s⁴; W) at time ``t`` (s): float, or a Drake scalar (the
    system's scalar types), or a numpy array of times (then (4, 3, k)). ``derivatives``: how many of the
    derivatives to compute (``0``: the wind alone, (1, 3)); the first rows do not depend on it."""
    a, omega, phase = gusts.amplitudes_m_s, gusts.frequencies_rad_s, gusts.phases_rad
    times = np.asarray(t)
    if times.dtype == object:  # a Drake scalar: term by term
        rows = []
        with np.errstate(invalid="ignore"):  # numpy's ufuncs on Expressions leave the FPU 'invalid' flag set
            angle = [[omega[i, k] * t + phase[i, k] for k in range(omega.shape[1])] for i in range(3)]
            for n in range(derivatives + 1):
                shift = n * math.pi / 2.0
                rows.append([sum(a[i, k] * omega[i, k] ** n * np.cos(angle[i][k] + shift)
                                 for k in range(omega.shape[1])) + (gusts.mean_W[i] if n == 0 else 0.0) + 0.0 * t
                             for i in range(3)])
        return np.array(rows, dtype=object)
    angle = omega[..., None] * times.reshape(-1)[None, None, :] + phase[..., None]  # (3, N, k)
    rows = []
    for n in range(derivatives + 1):
        value = np.einsum("ik,ikm->im", a * omega ** n, np.cos(angle + n * math.pi / 2.0))
        rows.append(value + (gusts.mean_W[:, None] if n == 0 else 0.0))
    jet = np.array(rows)  # (derivatives + 1, 3, k)
    return jet[..., 0] if times.ndim == 0 else jet.reshape(derivatives + 1, 3, *times.shape)


def sinusoidal_dryden_gusts(turbulence: DrydenTurbulence, mean_W: np.ndarray, seed: int,
                            components: int = GUST_COMPONENTS) -> SinusoidalGusts:
    """Draws a realisation of MIL-F-8785C's Dryden spectra as ``components`` sinusoids per axis (see the module).

    Args:
        turbulence: the intensities, scale lengths and airspeed
            (:func:`~fwemu_drake.models.turbulence.dryden_low_altitude`).
        mean_W: the mean wind ``w̄`` (3, m/s, W).
        seed: the draws' seed (a non-negative integer): the same seed, the same gusts.
        components: sinusoids per component (≥ 1).
    """
    rng = np.random.default_rng([int(seed), components])
    amplitudes, frequencies = np.zeros((3, components)), np.zeros((3, components))
    speed = turbulence.airspeed_m_s
    for axis in range(3):
        scale = speed / turbulence.scale_length_m[axis]
        edges = np.geomspace(GUST_BAND[0] * scale, GUST_BAND[1] * scale, components + 1)
        omega = np.exp(rng.uniform(np.log(edges[:-1]), np.log(edges[1:])))
        spectrum = dryden_spectrum(turbulence, omega)[axis]
        amplitudes[axis] = np.sqrt(2.0 * spectrum * np.diff(edges))
        frequencies[axis] = omega
    phases = rng.uniform(0.0, 2.0 * math.pi, (3, components))
    return SinusoidalGusts(np.asarray(mean_W, dtype=float).reshape(3).copy(), amplitudes, frequencies, phases)
