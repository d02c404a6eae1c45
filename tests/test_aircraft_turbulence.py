"""The virtual aircraft in turbulence: the sum of sinusoids against MIL-F-8785C's σ and scale length, its exact
derivatives, the extractor's exactness in a moving wind, the loop in moderate turbulence tracked at the
integrator's error in both modes, and the refusals."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from conftest import LOOP
from fwemu_drake.layouts import REF_ANGULAR_ACCELERATION, REF_ANGULAR_VELOCITY, REF_JERK, REF_SNAP
from fwemu_drake.models.aircraft_gusts import GUST_DERIVATIVES, gust_jet, sinusoidal_dryden_gusts
from fwemu_drake.models.camera_reference import FastCameraReference, camera_reference
from fwemu_drake.models.fixed_wing import fixed_wing_state_derivative
from fwemu_drake.models.params import ParameterError
from fwemu_drake.models.turbulence import TURBULENCE_INTENSITIES, DrydenTurbulence, dryden_low_altitude
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import AircraftGusts, AircraftGusts_

MODERATE = dryden_low_altitude(200.0, TURBULENCE_INTENSITIES["moderate"], 52.5)
TURBULENT = "aircraft: {turbulence: {intensity: moderate, seed: 3}}"


def test_the_sinusoids_have_the_models_sigma_and_scale_length_within_ten_percent():
    """4000 s of MIL-F-8785C moderate gusts at 200 m (``L/V`` ≈ 4–6 s): each component's sample σ within 10 % of
    the model's, and the longitudinal scale length, from the exponential ``ρ(τ) = exp(−V τ/L)`` fitted where
    ``ρ > 1/e`` (the estimator of the multicopter's gusts, tests/test_weather.py), within 10 %. The band's
    sinusoids hold 96–99 % of the variance; the same seed gives the same gusts bit for bit, another seed others."""
    gusts = sinusoidal_dryden_gusts(MODERATE, np.zeros(3), seed=5)
    period = 0.1
    t = np.arange(0.0, 4000.0, period)
    w = np.concatenate([gust_jet(gusts, chunk)[0] for chunk in np.array_split(t, 20)], axis=1)
    np.testing.assert_allclose(w.std(axis=1), MODERATE.sigma_m_s, rtol=0.10)
    u = w[0] - w[0].mean()
    lags = np.arange(0, 200)
    rho = np.array([np.dot(u[: len(u) - k], u[k:]) / np.dot(u, u) for k in lags])
    kept = rho > math.exp(-1.0)
    decay_rate = -np.polyfit(lags[kept] * period, np.log(rho[kept]), 1)[0]
    assert MODERATE.airspeed_m_s / decay_rate == pytest.approx(MODERATE.scale_length_m[0], rel=0.10)
    # The variance the band holds, from the amplitudes: Σ a²/2 against σ², within 5 % (measured 96–99 %).
    np.testing.assert_allclose((gusts.amplitudes_m_s ** 2 / 2).sum(axis=1), np.square(MODERATE.sigma_m_s), rtol=0.05)
    again = sinusoidal_dryden_gusts(MODERATE, np.zeros(3), seed=5)
    np.testing.assert_array_equal(gust_jet(again, t[:50]), gust_jet(gusts, t[:50]))
    other = sinusoidal_dryden_gusts(MODERATE, np.zeros(3), seed=6)
    assert np.abs(gust_jet(other, t[:50])[0] - w[:, :50]).max() > 0.1


def test_the_gusts_derivatives_are_exact_and_the_block_converts_scalars():
    """``gust_jet``'s ``ẇ, ẅ, w⃛`` equal the automatic derivatives of its own lower orders to 1e-12 (relative), at
    float, AutoDiffXd and Expression times; the Drake block gives the same in its three scalar types."""
    gusts = sinusoidal_dryden_gusts(MODERATE, np.array([3.0, -1.0, 0.5]), seed=2)
    t0 = 1.7
    jet = gust_jet(gusts, t0)
    auto = gust_jet(gusts, AutoDiffXd(t0, [1.0]))
    for n in range(GUST_DERIVATIVES):
        derivative = np.array([entry.derivatives()[0] for entry in auto[n]])
        np.testing.assert_allclose(derivative, jet[n + 1], rtol=1e-12, atol=1e-12 * np.abs(jet[n + 1]).max())
    np.testing.assert_allclose(jet[0], gusts.mean_W + (gusts.amplitudes_m_s * np.cos(
        gusts.frequencies_rad_s * t0 + gusts.phases_rad)).sum(axis=1), rtol=1e-14)
    time = Variable("t")
    symbolic = gust_jet(gusts, Expression(time))
    np.testing.assert_allclose([e.Evaluate({time: t0}) for e in symbolic.reshape(-1)], jet.reshape(-1), rtol=1e-12)
    block = AircraftGusts(gusts)
    for system in (block, block.ToAutoDiffXd(), block.ToSymbolic()):
        context = system.CreateDefaultContext()
        context.SetTime(t0)
        values = np.concatenate([system.get_wind_velocity_output_port().Eval(context),
                                 system.get_wind_derivatives_output_port().Eval(context)])
        if system is not block:
            values = np.array([v.value() if hasattr(v, "value") else v.Evaluate() for v in values])
        np.testing.assert_allclose(values, jet.reshape(-1), rtol=1e-12)
    assert AircraftGusts_[float] is type(block)


def test_the_extractor_is_exact_in_a_moving_wind():
    """In severe gusts, the generated code with the wind's derivatives equals the generic Taylor-jet reference to
    1e-12, and both equal central differences of the reference along the aircraft's own flow in the moving wind
    (RK4 at 0.05 ms over ±1 ms; the differences' own error is ~1e-6 relative); the constant-wind reference
    differs from them by orders more."""
    resolved = resolve(load_scenario(LOOP))
    constants, lever = resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m
    severe = dryden_low_altitude(200.0, TURBULENCE_INTENSITIES["severe"], 52.5)
    gusts = sinusoidal_dryden_gusts(severe, np.array([3.0, 1.0, 0.0]), seed=1)
    x0, u, t0 = resolved.aircraft_initial_state, resolved.pilot.value_at(0.0), 0.7
    jet = gust_jet(gusts, t0)
    fast = FastCameraReference(constants, lever, wind_derivatives=GUST_DERIVATIVES)
    reference = fast(x0, u, jet[0], jet[1:])
    np.testing.assert_allclose(reference, camera_reference(x0, u, jet[0], constants, lever, jet[1:]), rtol=0,
                               atol=1e-12 * np.abs(reference).max())
    data, _, _ = fast.taylor_data(x0[:, None], u[:, None], jet[0][:, None], jet[1:][:, :, None])
    np.testing.assert_allclose(data[:, 0], reference, rtol=0, atol=1e-12 * np.abs(reference).max())

    def flown(dt: float) -> np.ndarray:
        def f(t, x):
            return fixed_wing_state_derivative(x, u, gust_jet(gusts, t)[0], constants)
        x, t, steps = x0.copy(), t0, 20
        h = dt / steps
        for _ in range(steps):
            k1 = f(t, x)
            k2 = f(t + h / 2, x + h / 2 * k1)
            k3 = f(t + h / 2, x + h / 2 * k2)
            k4 = f(t + h, x + h * k3)
            x, t = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
        moved = gust_jet(gusts, t)
        return fast(x, u, moved[0], moved[1:])

    h = 1e-3
    ahead, behind = flown(h), flown(-h)
    snap = (ahead[REF_JERK] - behind[REF_JERK]) / (2 * h)  # the jerk's difference
    angular_acceleration = (ahead[REF_ANGULAR_VELOCITY] - behind[REF_ANGULAR_VELOCITY]) / (2 * h)
    np.testing.assert_allclose(reference[REF_SNAP], snap, rtol=0, atol=2e-5 * np.abs(snap).max())
    np.testing.assert_allclose(reference[REF_ANGULAR_ACCELERATION], angular_acceleration, rtol=0,
                               atol=2e-5 * np.abs(angular_acceleration).max())
    constant = fast(x0, u, jet[0])
    assert np.abs(constant[REF_SNAP] - reference[REF_SNAP]).max() > 1e3 * np.abs(snap - reference[REF_SNAP]).max()


@pytest.mark.parametrize("mode", [pytest.param("python", marks=pytest.mark.slow), "fast"])
def test_the_loop_in_moderate_turbulence_is_emulated_at_the_integrators_error(mode):
    """The loop in MIL-F-8785C moderate turbulence (the aircraft's own, seed 3): the camera error is ≤ 1e-5 m
    at its RK3 5 ms integrator (measured ~3e-7 m in python mode, ~7e-7 m in fast mode), while the gusts move
    the aircraft's camera by metres from the still-air loop's."""
    turbulent = simulate(load_scenario(LOOP, overrides=[TURBULENT, f"simulation_mode: {mode}"]))
    assert turbulent.stop_reason is None
    assert turbulent.metrics["camera_position_error_max_m"] <= 1e-5
    assert turbulent.metrics["camera_attitude_error_max_deg"] <= 1e-4
    calm = simulate(load_scenario(LOOP, overrides=["duration_s: 6.0", f"simulation_mode: {mode}"]))
    kept = turbulent.log.t <= 6.0 + 1e-9
    moved = np.linalg.norm(turbulent.log["reference"][:3, kept] - calm.log["reference"][:3], axis=0).max()
    assert moved > 1.0


@pytest.mark.parametrize("override, named", [
    ("aircraft: {turbulence: {intensity: stormy}}", "aircraft.turbulence.intensity"),
    ("aircraft: {turbulence: {intensity: light, seed: -2}}", "aircraft.turbulence.seed"),
    ("aircraft: {turbulence: {intensity: light, components: 0}}", "aircraft.turbulence.components"),
    ("aircraft: {turbulence: {intensity: light, airspeed_m_s: -1}}", "aircraft.turbulence.airspeed_m_s"),
    ("aircraft: {turbulence: {intensity: light, altitude_m: 5000}}", "aircraft.turbulence.altitude_m"),
    ("aircraft: {turbulence: {intensity: light, seeed: 1}}", "seeed"),
    ("{aircraft: {turbulence: {intensity: light}}, multicopter: {camera_lever_arm_m: [0.1, 0, 0]}}",
     "aircraft.turbulence"),
])
def test_bad_aircraft_turbulence_is_refused_by_name(override, named):
    """Refused before any simulation, naming the field; a position target's lever-arm compensation reads the
    wind beyond its third derivative, so it is refused with gusts."""
    with pytest.raises(ParameterError, match=named):
        resolve(load_scenario(LOOP, overrides=[override]))


def test_the_model_gives_the_same_gusts_from_dryden_parameters():
    """``sinusoidal_dryden_gusts`` reads the model's own scale lengths: doubling ``L`` halves every frequency
    band's edges (``[0.01, 50] V/L``)."""
    model = DrydenTurbulence((1.0, 1.0, 1.0), (100.0, 100.0, 50.0), 50.0)
    longer = DrydenTurbulence((1.0, 1.0, 1.0), (200.0, 200.0, 100.0), 50.0)
    short, long = (sinusoidal_dryden_gusts(m, np.zeros(3), seed=1).frequencies_rad_s for m in (model, longer))
    np.testing.assert_allclose(long, short / 2.0, rtol=1e-12)
    assert short[0].min() >= 0.01 * 50.0 / 100.0 and short[0].max() <= 50.0 * 50.0 / 100.0


def test_the_aircraft_and_the_multicopter_meet_their_own_gusts():
    """Both turbulences at once: the aircraft's sinusoids (its own block, ``wind``) and the multicopter's Dryden
    gusts (``multicopter_wind``) are different air, and the run completes in both modes alike (1e-6 m)."""
    overrides = ["duration_s: 1.5", "aircraft: {turbulence: {intensity: light, seed: 1}}",
                 "multicopter: {drag: rotor, turbulence: {intensity: light, seed: 2}}"]
    python = simulate(load_scenario(LOOP, overrides=overrides))
    fast = simulate(load_scenario(LOOP, overrides=[*overrides, "simulation_mode: fast"]))
    gusts = resolve(load_scenario(LOOP, overrides=overrides)).aircraft_gusts
    aircraft_air = gust_jet(gusts, python.log.t)[0]
    assert np.abs(python.log["multicopter_wind"] - aircraft_air).max() > 0.1
    np.testing.assert_allclose(fast.log["camera_pose"][:3], python.log["camera_pose"][:3], rtol=0, atol=1e-6)
    np.testing.assert_allclose(fast.log["multicopter_wind"], python.log["multicopter_wind"], rtol=0, atol=1e-9)
