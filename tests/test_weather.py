"""The real air at the multicopter and its rejection: the wind observer's poles, a constant wind rejected in
level flight and in the loop, the exact case kept, the shear law, the Dryden filters' variance, spectrum and
scale length against MIL-F-8785C, seeded gusts, and the refusals."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RealContinuousLyapunovEquation
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from conftest import LOOP, SCENARIOS
from fwemu_drake.layouts import AIR_VELOCITY, POSITION, QUATERNION, VELOCITY, WIND_OBSERVER_STATE_SIZE
from fwemu_drake.models.multicopter import multicopter_state_derivative
from fwemu_drake.models.params import ParameterError, load_multicopter_params
from fwemu_drake.models.turbulence import (
    TURBULENCE_INTENSITIES,
    DrydenTurbulence,
    dryden_low_altitude,
    dryden_spectrum,
    dryden_state_space,
    sheared_wind,
)
from fwemu_drake.models.wind_observer import wind_observer_gains, wind_observer_rates
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.simulate import simulate
from fwemu_drake.run.weather import add_multicopter_turbulence, seed_random_source
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import MulticopterWind, MulticopterWind_

LEVEL = SCENARIOS / "level_flight.yaml"
WIND = np.array([5.0, 3.0, 0.0])
OBSERVED = ["multicopter: {drag: rotor, wind_velocity_m_s: [5.0, 3.0, 0.0]}",
            "controller: {wind_observer_poles: [-4, -4, -4, -4]}"]
ROTOR_DRAG = dataclasses.replace(load_multicopter_params(), drag_model="rotor")


def _error_after(result, time_s: float) -> float:
    """The camera position error's largest norm from ``time_s`` on (m)."""
    log = result.log
    error = np.linalg.norm(log["camera_pose"][:3] - log["reference"][:3], axis=0)
    return float(error[log.t >= time_s].max())


PLANT_VELOCITY = slice(0, 3)
"""In the observer test's joint state ``z``: the plant's velocity (m/s, W), then the observer's state."""
OBSERVER_STATE = slice(3, 3 + WIND_OBSERVER_STATE_SIZE)


@pytest.mark.parametrize("poles", [[-2.0, -3.0, -5.0, -7.0], [-1.5, -4.0, -4.5, -9.0]])
def test_the_observer_error_has_the_poles_it_was_given_on_each_axis(poles):
    """The Jacobian of plant velocity and observer together, at a frozen tilted attitude and thrust with a constant
    wind and the observer converged (``v̂ = v``, ``ŵ = w``), is block triangular: the plant's own drag modes
    ``−eig(R D Rᵀ/m)`` and the observer's four poles on each of the three axes (1e-6 relative)."""
    gains = wind_observer_gains(poles)
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x_M = np.concatenate([np.zeros(3), q, [20.0, -5.0, 2.0], np.zeros(3), np.zeros(2)])
    thrust = 180.0

    def rates(z: np.ndarray) -> np.ndarray:  # z = [the plant's velocity, the observer's state]
        x = x_M.astype(object).copy()
        x[VELOCITY] = z[PLANT_VELOCITY]
        plant = multicopter_state_derivative(x, thrust, np.zeros(3), np.zeros(2), ROTOR_DRAG, WIND)[VELOCITY]
        observer, _ = wind_observer_rates(x, thrust, z[OBSERVER_STATE], ROTOR_DRAG, gains)
        return np.concatenate([plant, observer])

    converged = np.zeros(3 + WIND_OBSERVER_STATE_SIZE)
    converged[:3] = converged[3:6] = x_M[VELOCITY]
    converged[6:9] = WIND / gains.numerator  # ŵ = n0 z1 with z2 = z3 = 0
    derivatives = [AutoDiffXd(value, np.eye(len(converged))[i]) for i, value in enumerate(converged)]
    evaluated = rates(np.array(derivatives, dtype=object))
    J = np.array([entry.derivatives() for entry in evaluated])
    values = np.array([entry.value() for entry in evaluated])
    np.testing.assert_allclose(values[3:6], values[:3], rtol=1e-14)  # the prediction is the plant's velocity rate
    np.testing.assert_allclose(values[6:], np.zeros(9), atol=1e-12)  # and the filter is at rest
    R = rotation_matrix_from_quaternion(q)
    drag_modes = -np.linalg.eigvalsh(R @ np.diag(ROTOR_DRAG.drag.rotor_kg_s) @ R.T / ROTOR_DRAG.mass_kg)
    expected = np.sort(np.concatenate([drag_modes, np.repeat(poles, 3)]))
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(J).real), expected, rtol=1e-6)
    assert np.abs(np.linalg.eigvals(J).imag).max() <= 1e-6


def test_a_constant_wind_is_rejected_in_level_flight_and_the_estimate_converges_to_it():
    """``w = [5, 3, 0]`` m/s, rotor drag, observer poles −4 (×4): without the observer the steady error is
    0.31 m (tests/test_drag.py); with it the camera error after 5 s is ≤ 1e-3 m (measured 7e-6 m) and the
    estimate ends within 1e-6 m/s of the wind."""
    result = simulate(load_scenario(LEVEL, overrides=["duration_s: 8.0", *OBSERVED]))
    assert result.stop_reason is None
    assert _error_after(result, 5.0) <= 1e-3
    np.testing.assert_allclose(result.log["wind_estimate"][AIR_VELOCITY, -1], WIND, atol=1e-6)
    np.testing.assert_allclose(result.log["multicopter_wind"][:, -1], WIND, atol=0.0)


@pytest.mark.slow
def test_the_sampled_law_with_the_observer_rejects_a_constant_wind():
    """250 Hz with 5 ms of latency, the observer in the software on the state it reads at the ticks, propagated
    in the estimated air: in level flight the camera error after 5 s is ≤ 1e-4 m (measured 4.4e-6 m, against
    the continuous law's 6.9e-6 m) and the estimate ends within 1e-4 m/s of the wind. The predictor's still air
    would leave a bias; without the predictor the latency leaves 0.26 m."""
    result = simulate(load_scenario(LEVEL, overrides=["duration_s: 6.0", *OBSERVED, "controller: {rate_hz: 250.0, "
                                                      "latency_s: 0.005}"]))
    assert _error_after(result, 5.0) <= 1e-4
    np.testing.assert_allclose(result.log["wind_estimate"][AIR_VELOCITY, -1], WIND, atol=1e-4)


@pytest.mark.parametrize("mode", [pytest.param("python", marks=pytest.mark.slow), "fast"])
def test_a_constant_wind_is_rejected_in_the_loop(mode):
    """The loop, where the wind's force ``R D Rᵀ w`` turns with the body: ≤ 1e-3 m after 5 s (measured 9e-6 m),
    in both modes."""
    result = simulate(load_scenario(LOOP, overrides=[*OBSERVED, f"simulation_mode: {mode}"]))
    assert result.stop_reason is None
    assert _error_after(result, 5.0) <= 1e-3
    np.testing.assert_allclose(result.log["wind_estimate"][AIR_VELOCITY, -1], WIND, atol=1e-3)


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_the_observer_keeps_the_exact_case_exact(mode):
    """No wind, model = plant, the observer on: its estimate stays exactly zero in python mode, and below 1e-12 m/s
    in fast mode (whose compiled plant and Python observer, with the body drag, round differently); the camera
    error is the integrator's (≤ 1e-6 m), in both modes."""
    result = simulate(load_scenario(LEVEL, overrides=[
        "duration_s: 3.0", "multicopter: {drag: rotor_and_body}", "controller: {wind_observer_poles: [-4, -4, -4, -4]}",
        f"simulation_mode: {mode}"]))
    assert result.stop_reason is None
    assert result.metrics["camera_position_error_max_m"] <= 1e-6
    assert np.abs(result.log["wind_estimate"]).max() <= (0.0 if mode == "python" else 1e-12)


def test_fast_mode_flies_the_whole_weather_as_python_mode_does():
    """Sheared wind, moderate gusts, the observer and a perturbed plant: fast mode (the compiled stages, the same
    seeded gusts) logs the camera poses, the air and its estimate of python mode, to 1e-6 m and 1e-6 m/s (the
    two modes integrate the aircraft differently)."""
    overrides = ["duration_s: 3.0", "controller: {wind_observer_poles: [-4, -4, -4, -4]}",
                 "multicopter: {drag: rotor, wind_velocity_m_s: [5.0, 3.0, 0.0], wind_shear_exponent: 0.14, "
                 "turbulence: {intensity: moderate, seed: 7}, plant_mismatch: {mass_scale: 1.05, drag_scale: 1.3}}"]
    python = simulate(load_scenario(LEVEL, overrides=overrides))
    fast = simulate(load_scenario(LEVEL, overrides=[*overrides, "simulation_mode: fast"]))
    assert python.stop_reason is None and fast.stop_reason is None
    np.testing.assert_array_equal(python.log.t, fast.log.t)
    np.testing.assert_allclose(fast.log["camera_pose"][:3], python.log["camera_pose"][:3], rtol=0, atol=1e-6)
    for name in ("multicopter_wind", "wind_estimate"):
        np.testing.assert_allclose(fast.log[name], python.log[name], rtol=0, atol=1e-6)
    assert np.abs(python.log["multicopter_wind"] - WIND[:, None]).max() > 0.1  # the gusts acted
    for name in ("camera_position_error_max_after_transient_m", "wind_estimate_error_max_after_transient_m_s",
                 "torque_max_Nm"):
        assert fast.metrics[name] == pytest.approx(python.metrics[name], rel=1e-4)


def test_the_shear_follows_the_power_law_and_the_block_converts_scalars():
    """``w(z) = w_ref (z/z_ref)^α`` at 5, 10 and 200 m with α = 1/7 and z_ref = 10 m, from the block as from the
    law; the block also runs with AutoDiffXd."""
    block = MulticopterWind(WIND, 10.0, 1.0 / 7.0)
    context = block.CreateDefaultContext()
    for height in (5.0, 10.0, 200.0):
        x = np.zeros(15)
        x[POSITION] = [3.0, -2.0, height]
        x[QUATERNION] = [1.0, 0.0, 0.0, 0.0]
        block.get_multicopter_state_input_port().FixValue(context, x)
        expected = WIND * (height / 10.0) ** (1.0 / 7.0)
        np.testing.assert_allclose(block.get_wind_velocity_output_port().Eval(context), expected, rtol=1e-15)
        np.testing.assert_allclose(sheared_wind(WIND, height, 10.0, 1.0 / 7.0), expected, rtol=1e-15)
    converted = block.ToAutoDiffXd()
    assert isinstance(converted, MulticopterWind_[AutoDiffXd])
    ad_context = converted.CreateDefaultContext()
    converted.get_multicopter_state_input_port().FixValue(ad_context, np.array([AutoDiffXd(v) for v in x]))
    wind = converted.get_wind_velocity_output_port().Eval(ad_context)
    assert wind[0].value() == pytest.approx(expected[0])


def test_the_dryden_intensities_and_scale_lengths_are_mil_f_8785c_low_altitude():
    """At h = 200 m (656 ft), moderate (W20 = 30 kt): ``σ_w = 0.1 W20``, ``σ_u = σ_w/(0.177 + 0.000823 h)^0.4``,
    ``L_u = h/(0.177 + 0.000823 h)^1.2`` in feet, ``L_w = h``."""
    model = dryden_low_altitude(200.0, TURBULENCE_INTENSITIES["moderate"], 50.0)
    h_ft = 200.0 / 0.3048
    factor = 0.177 + 0.000823 * h_ft
    assert model.sigma_m_s[2] == pytest.approx(0.1 * 30 * 0.514444, rel=1e-12)
    assert model.sigma_m_s[0] == model.sigma_m_s[1] == pytest.approx(model.sigma_m_s[2] / factor ** 0.4, rel=1e-12)
    assert model.scale_length_m[0] == pytest.approx(h_ft / factor ** 1.2 * 0.3048, rel=1e-12)
    assert model.scale_length_m[2] == 200.0
    assert model.sigma_m_s[0] == pytest.approx(1.763, abs=1e-3) and model.scale_length_m[0] == pytest.approx(298.1, abs=0.1)


def test_the_dryden_filters_have_the_mil_spectra_and_variance():
    """The filters' ``|H(jω)|²/π`` equals MIL-F-8785C's one-sided spectra at 0.01–100 rad/s (1e-12 relative), and
    their stationary covariance (the Lyapunov equation ``A P + P Aᵀ + B Bᵀ = 0``) gives the variances ``σ²``."""
    model = dryden_low_altitude(100.0, TURBULENCE_INTENSITIES["severe"], 30.0)
    A, B, C, _ = dryden_state_space(model)
    omega = np.logspace(-2, 2, 41)
    response = np.array([C @ np.linalg.solve(1j * w * np.eye(5) - A, B) for w in omega])  # (n, 3, 3)
    spectra = np.array([(np.abs(response[:, axis, axis]) ** 2) / math.pi for axis in range(3)])
    np.testing.assert_allclose(spectra, dryden_spectrum(model, omega), rtol=1e-12)
    assert np.abs(response[:, 0, 1:]).max() == 0.0 and np.abs(response[:, 1, 2]).max() == 0.0
    covariance = RealContinuousLyapunovEquation(A.T, B @ B.T)  # A P + P Aᵀ + B Bᵀ = 0
    np.testing.assert_allclose(np.diag(C @ covariance @ C.T), np.square(model.sigma_m_s), rtol=1e-9)


def _sample_gusts(model: DrydenTurbulence, seed: int, duration_s: float, period_s: float = 0.01) -> np.ndarray:
    """The gust samples (3, n) of the Drake noise and filters, at the noise's period."""
    builder = DiagramBuilder()
    noise, gusts = add_multicopter_turbulence(builder, model, period_s)
    logger = LogVectorOutput(gusts, builder, publish_period=period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    seed_random_source(noise, simulator.get_mutable_context(), seed)
    simulator.AdvanceTo(duration_s)
    return logger.FindLog(simulator.get_context()).data()


def test_seeded_gusts_have_the_models_sigma_and_scale_length_within_ten_percent():
    """4000 s of gusts with ``L/V`` of 0.125–0.25 s (16,000 correlation times; the estimators' spread is about
    2 %): each component's sample σ within 10 % of the model's, and the longitudinal scale length, from the
    exponential ``ρ(τ) = exp(−V τ/L)`` fitted where ``ρ > 1/e``, within 10 %. The same seed gives the same
    gusts bit for bit, another seed others."""
    model = DrydenTurbulence((2.0, 1.5, 1.0), (5.0, 5.0, 2.5), 20.0)
    samples = _sample_gusts(model, seed=7, duration_s=4000.0)
    np.testing.assert_allclose(samples.std(axis=1), model.sigma_m_s, rtol=0.10)
    u = samples[0] - samples[0].mean()
    lags = np.arange(0, 100)
    rho = np.array([np.dot(u[: len(u) - k], u[k:]) / np.dot(u, u) for k in lags])
    kept = rho > math.exp(-1.0)
    decay_rate = -np.polyfit(lags[kept] * 0.01, np.log(rho[kept]), 1)[0]
    assert model.airspeed_m_s / decay_rate == pytest.approx(model.scale_length_m[0], rel=0.10)
    again = _sample_gusts(model, seed=7, duration_s=2.0)
    np.testing.assert_array_equal(again, samples[:, : again.shape[1]])
    assert np.abs(_sample_gusts(model, seed=8, duration_s=2.0) - again).max() > 0.1


def test_a_turbulent_run_is_reproducible_from_its_seed_and_the_observer_reduces_its_error():
    """Moderate turbulence on a 5 m/s mean wind in level flight: the same seed gives the same camera errors bit for
    bit, another seed other ones, and the observer (poles −4) at least halves the error after the transient."""
    base = ["duration_s: 4.0", "transient_s: 2.0"]
    air = "multicopter: {drag: rotor, wind_velocity_m_s: [5.0, 3.0, 0.0], turbulence: {intensity: moderate, seed: %d}}"
    observed = "controller: {wind_observer_poles: [-4, -4, -4, -4]}"
    first = simulate(load_scenario(LEVEL, overrides=[*base, air % 1, observed]))
    again = simulate(load_scenario(LEVEL, overrides=[*base, air % 1, observed]))
    other = simulate(load_scenario(LEVEL, overrides=[*base, air % 2, observed]))
    blind = simulate(load_scenario(LEVEL, overrides=[*base, air % 1]))
    np.testing.assert_array_equal(first.log["camera_pose"], again.log["camera_pose"])
    assert np.abs(first.log["multicopter_wind"] - other.log["multicopter_wind"]).max() > 0.1
    observed_error = first.metrics["camera_position_error_max_after_transient_m"]
    assert 0.0 < observed_error <= 0.5 * blind.metrics["camera_position_error_max_after_transient_m"]


@pytest.mark.parametrize("override, named", [
    ("controller: {wind_observer_poles: [-4, -4, -4, -4]}", "multicopter's drag"),
    ("{controller: {wind_observer_poles: [-4, -4, -4]}, multicopter: {drag: rotor}}", "wind_observer_poles"),
    ("{controller: {wind_observer_poles: [-4, -4, 1, -4]}, multicopter: {drag: rotor}}", "wind_observer_poles"),
    ("multicopter: {turbulence: {intensity: stormy}}", "multicopter.turbulence.intensity"),
    ("multicopter: {turbulence: {intensity: light, seed: -1}}", "multicopter.turbulence.seed"),
    ("multicopter: {turbulence: {intensity: light, noise_period_s: 0.5}}", "multicopter.turbulence.noise_period_s"),
    ("multicopter: {turbulence: {intensity: light, altitude_m: 900}}", "multicopter.turbulence.altitude_m"),
    ("multicopter: {turbulence: {intensity: light, airspeed_m_s: 0}}", "multicopter.turbulence.airspeed_m_s"),
    ("multicopter: {wind_shear_exponent: 2}", "multicopter.wind_shear_exponent"),
    ("multicopter: {wind_reference_height_m: 0}", "multicopter.wind_reference_height_m"),
    ("multicopter: {turbulence: {intensty: light}}", "intensty"),
])
def test_bad_weather_and_observer_settings_are_refused_by_name(override, named):
    """Refused before any simulation, naming the field (resolve reads the vehicle file's drag)."""
    with pytest.raises(ParameterError, match=named):
        resolve(load_scenario(LEVEL, overrides=[override]))
