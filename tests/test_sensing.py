"""Sensing: the sensors' noise statistics, the estimator's error poles, the latency's timing, exactness of the
estimator on noise-free data, seeded noise, the errors with and without noise, and the refusals."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from conftest import SCENARIOS
from fwemu_drake.layouts import (
    ANGULAR_VELOCITY,
    GIMBAL_ANGLES,
    NOISE_ATTITUDE,
    POSITION,
    QUATERNION,
    SENSOR_NOISE_SIZE,
    VELOCITY,
)
from fwemu_drake.models.params import ParameterError, load_multicopter_params
from fwemu_drake.models.sensing import EstimatorRates, estimator_rates, measured_state, standard_deviations
from fwemu_drake.numerics.rotation import quaternion_product
from fwemu_drake.run.diagram import build_emulation_diagram, set_initial_conditions
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

LEVEL = SCENARIOS / "level_flight.yaml"
SILENT = "noise: {position_m: 0, velocity_m_s: 0, attitude_deg: 0, angular_velocity_deg_s: 0, gimbal_angle_deg: 0}"


def _state(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return np.concatenate([rng.normal(size=3) * 10, q / np.linalg.norm(q), rng.normal(size=3) * 20,
                           np.zeros(3), rng.normal(size=2) * 0.3])


def test_the_measurement_noise_has_the_named_standard_deviations():
    """20,000 draws: each position, velocity, rate and encoder channel's sample σ within 3 % of its σ; the
    attitude's noise, a body rotation of angle ``|n_θ|``, has ``E|n_θ|² = 3 σ²`` (3 %)."""
    rng = np.random.default_rng(5)
    x = _state(rng)
    sigma = standard_deviations(0.02, 0.05, 0.2, 0.1, 0.02)
    draws = np.array([measured_state(x, rng.normal(size=SENSOR_NOISE_SIZE), sigma) for _ in range(20_000)])
    deviation = draws - x
    np.testing.assert_allclose(deviation[:, POSITION].std(axis=0), 0.02, rtol=0.03)
    np.testing.assert_allclose(deviation[:, VELOCITY].std(axis=0), 0.05, rtol=0.03)
    np.testing.assert_allclose(deviation[:, ANGULAR_VELOCITY].std(axis=0), math.radians(0.1), rtol=0.03)
    np.testing.assert_allclose(deviation[:, GIMBAL_ANGLES].std(axis=0), math.radians(0.02), rtol=0.03)
    conjugate = x[QUATERNION] * np.array([1.0, -1.0, -1.0, -1.0])
    angles = np.array([2.0 * np.linalg.norm(quaternion_product(conjugate, d[QUATERNION])[1:]) for d in draws])
    assert np.mean(angles ** 2) == pytest.approx(3.0 * math.radians(0.2) ** 2, rel=0.03)
    assert sigma[NOISE_ATTITUDE][0] == pytest.approx(math.radians(0.2))


def test_the_estimators_error_decays_at_its_correction_rates():
    """At rest in rotation (ω = 0), the Jacobian of the estimate's rate with the measurement equal to the state
    has the eigenvalues ``−l`` of each channel (three each; two for the gimbal) and the quaternion norm's −2:
    the error dynamics are those of the named rates, whatever the attitude and the velocity (1e-6)."""
    rng = np.random.default_rng(2)
    x = _state(rng)
    rates = EstimatorRates(position=3.0, velocity=7.0, attitude=11.0, angular_velocity=29.0, gimbal=37.0)
    params = load_multicopter_params()

    def f(estimate):
        return estimator_rates(estimate, x, 130.0, np.array([0.2, -0.1, 0.3]), np.array([0.1, -0.2]), params, rates)

    step = 1e-6
    J = np.column_stack([(f(x + step * e) - f(x - step * e)) / (2 * step) for e in np.eye(15)])
    expected = sorted([-3.0] * 3 + [-7.0] * 3 + [-11.0] * 3 + [-2.0] + [-29.0] * 3 + [-37.0] * 2)
    eigenvalues = np.linalg.eigvals(J)
    np.testing.assert_allclose(np.sort(eigenvalues.real), expected, rtol=1e-6, atol=1e-6)
    assert np.abs(eigenvalues.imag).max() <= 1e-6


@pytest.mark.parametrize("latency_s", [0.005, 0.02])
def test_a_measurement_reaches_the_estimator_latency_s_after_it_was_taken(latency_s):
    """Noise-free: each sample is the plant's state at its timestamp; the delayed sample's age lies in
    ``[latency, latency + period)`` at any time, and it is the plant's state at its own timestamp."""
    period = 0.005
    scenario = load_scenario(LEVEL, overrides=["duration_s: 1", f"multicopter: {{sensing: {{mode: estimated, "
                                                                 f"latency_s: {latency_s}, {SILENT}}}}}"])
    emulation = build_emulation_diagram(scenario, loggers=False)
    simulator = Simulator(emulation.diagram)
    context = simulator.get_mutable_context()
    set_initial_conditions(emulation, context)
    sensing, plant = emulation.sensing, emulation.multicopter

    def value(system, port):
        return port.Eval(system.GetMyContextFromRoot(context))

    truth = {}
    for k in range(80):
        simulator.AdvanceTo(k * period)  # the sample due now is taken at the start of the next step
        truth[k] = value(plant, plant.get_state_output_port()).copy()
        t = k * period + 0.0013
        simulator.AdvanceTo(t)
        assert value(sensing.measurement, sensing.measurement.get_sample_time_output_port())[0] == pytest.approx(
            k * period, abs=1e-12)
        np.testing.assert_array_equal(value(sensing.measurement, sensing.measurement.get_measured_state_output_port()),
                                      truth[k])
        stamp = value(sensing.time_delay, sensing.time_delay.get_output_port())[0]
        if t >= latency_s:  # before, the delay holds the start (taken at t = 0)
            assert latency_s - 1e-12 <= t - stamp < latency_s + period
        delayed = value(sensing.delay, sensing.delay.get_output_port())
        np.testing.assert_array_equal(delayed, truth[round(stamp / period)] if stamp > 0.0 else truth[0])


def test_the_estimator_on_noise_free_samples_is_exact_in_level_flight_with_and_without_latency():
    """At constant velocity and attitude the first-order carry-forward of each measurement by its age is exact,
    so the noise-free estimate equals the state and the camera error stays ≤ 1e-9 m, with 0 and 20 ms of
    latency (a held sample uncarried would lag 52 m/s × 2.5 ms = 0.13 m on average)."""
    for latency in (0.0, 0.02):
        result = simulate(load_scenario(LEVEL, overrides=[
            "duration_s: 2.0", f"multicopter: {{sensing: {{mode: estimated, latency_s: {latency}, {SILENT}}}}}"]))
        assert result.metrics["camera_position_error_max_m"] <= 1e-9
        assert result.metrics["sensed_position_error_max_after_transient_m"] <= 1e-9


def test_noise_is_seeded_and_the_estimator_filters_it():
    """Default noise (2 cm GNSS, 0.2° AHRS…) in level flight, 3 s: the same seed gives the same run bit for bit,
    another seed another; the estimate's position error (RMS after 1.5 s) is below half the GNSS's
    ``√3 · 2 cm`` and the camera's follows it; the measured mode (no estimator) has the larger camera error."""
    base = ["duration_s: 3.0", "transient_s: 1.5"]
    first = simulate(load_scenario(LEVEL, overrides=[*base, "multicopter: {sensing: {mode: estimated, seed: 1}}"]))
    again = simulate(load_scenario(LEVEL, overrides=[*base, "multicopter: {sensing: {mode: estimated, seed: 1}}"]))
    other = simulate(load_scenario(LEVEL, overrides=[*base, "multicopter: {sensing: {mode: estimated, seed: 2}}"]))
    raw = simulate(load_scenario(LEVEL, overrides=[*base, "multicopter: {sensing: {mode: measured, seed: 1}}"]))
    np.testing.assert_array_equal(first.log["camera_pose"], again.log["camera_pose"])
    assert np.abs(first.log["camera_pose"] - other.log["camera_pose"]).max() > 1e-4
    m = first.metrics
    assert m["sensed_position_error_rms_after_transient_m"] <= 0.5 * math.sqrt(3.0) * 0.02
    assert m["camera_position_error_rms_after_transient_m"] <= 0.5 * math.sqrt(3.0) * 0.02
    assert raw.metrics["camera_position_error_rms_after_transient_m"] > m["camera_position_error_rms_after_transient_m"]


@pytest.mark.parametrize("override, named", [
    ("multicopter: {sensing: {mode: kalman}}", "multicopter.sensing.mode"),
    ("multicopter: {sensing: {mode: estimated, latency_s: 0.012}}", "multicopter.sensing.latency_s"),
    ("multicopter: {sensing: {mode: estimated, sample_period_s: 0}}", "multicopter.sensing.sample_period_s"),
    ("multicopter: {sensing: {mode: estimated, seed: -3}}", "multicopter.sensing.seed"),
    ("multicopter: {sensing: {mode: estimated, noise: {position_m: -0.1}}}", "multicopter.sensing.noise.position_m"),
    ("multicopter: {sensing: {mode: estimated, estimator: {attitude: 0}}}",
     "multicopter.sensing.estimator.attitude"),
    ("{multicopter: {sensing: {mode: estimated}, gimbal: three_axis}}", "multicopter.sensing.mode"),
    ("multicopter: {sensing: {mode: estimated, noise: {gps_m: 1}}}", "gps_m"),
])
def test_bad_sensing_is_refused_by_name(override, named):
    with pytest.raises(ParameterError, match=named):
        load_scenario(LEVEL, overrides=[override])


@pytest.mark.parametrize("sensing", ["{mode: measured, latency_s: 0.01, seed: 4}",
                                     "{mode: estimated, latency_s: 0.02, seed: 5}"])
def test_fast_mode_senses_and_estimates_as_python_mode_does(sensing):
    """The same seeded noise, delay and estimator, compiled around them: fast mode's camera poses, sensed states and
    commands equal python mode's to 1e-6 m and 1e-5 (relative) in level flight with rotor drag and the wind
    observer in a wind (the two modes integrate the aircraft differently)."""
    overrides = ["duration_s: 2.0", f"multicopter: {{sensing: {sensing}, drag: rotor, wind_velocity_m_s: [3, 1, 0]}}",
                 "controller: {wind_observer_poles: [-4, -4, -4, -4]}"]
    python = simulate(load_scenario(LEVEL, overrides=overrides))
    fast = simulate(load_scenario(LEVEL, overrides=[*overrides, "simulation_mode: fast"]))
    assert python.stop_reason is None and fast.stop_reason is None
    np.testing.assert_allclose(fast.log["camera_pose"][:3], python.log["camera_pose"][:3], rtol=0, atol=1e-6)
    np.testing.assert_allclose(fast.log["sensed_state"], python.log["sensed_state"], rtol=0, atol=1e-6)
    for name in ("torque", "thrust_second_derivative"):
        scale = np.abs(python.log[name]).max()
        np.testing.assert_allclose(fast.log[name], python.log[name], rtol=0, atol=1e-5 * scale)
    assert python.metrics["camera_position_error_max_after_transient_m"] > 1e-4  # the noise acted


def test_set_initial_conditions_puts_another_start_into_the_whole_sensing_chain():
    """A start 1 m off the resolved one: the held measurement, every delayed sample and the estimate begin there
    (not at the resolved start), so the controller reads the start it was given."""
    scenario = load_scenario(LEVEL, overrides=["duration_s: 1", "multicopter: {sensing: {mode: estimated, "
                                                                "latency_s: 0.02}}"])
    emulation = build_emulation_diagram(scenario, loggers=False)
    context = emulation.diagram.CreateDefaultContext()
    start = emulation.resolved.start
    moved = start.multicopter.copy()
    moved[POSITION] += [1.0, 0.0, 0.0]
    set_initial_conditions(emulation, context, start=dataclasses.replace(start, multicopter=moved))
    sensing = emulation.sensing

    def value(system, port):
        return port.Eval(system.GetMyContextFromRoot(context))

    np.testing.assert_array_equal(value(sensing.measurement, sensing.measurement.get_measured_state_output_port()),
                                  moved)
    np.testing.assert_array_equal(value(sensing.delay, sensing.delay.get_output_port()), moved)
    np.testing.assert_array_equal(value(sensing.estimator, sensing.estimator.get_estimated_state_output_port()),
                                  moved)
