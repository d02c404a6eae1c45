"""The multicopter's drag: the tilt it asks in level flight, the start on the reference and the exactness of the
emulation with rotor and body drag (python and fast mode), the law's decoupling with drag against its closed
form (the symbolic engine's derivation is tested with ``fwemu analyse``, tests/test_analysis.py), and the
refusals."""

import dataclasses

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.analysis.relative_degree import extended_decoupling_determinant, random_extended_state
from fwemu_drake.models.camera_reference import FastCameraReference
from fwemu_drake.layouts import (
    ANGULAR_VELOCITY,
    CAMERA_REFERENCE_SIZE,
    EXTENDED_COMPENSATOR,
    EXTENDED_MULTICOPTER,
    QUATERNION,
    REF_ACCELERATION,
    REF_JERK,
    REF_QUATERNION,
    REF_VELOCITY,
    VELOCITY,
)
from fwemu_drake.models.dfl import dfl_control
from fwemu_drake.models.start import attitude_for_force, initial_state_on_reference
from fwemu_drake.models.drag import drag_coefficients, drag_derivatives, drag_force_body
from fwemu_drake.models.multicopter import multicopter_state_derivative
from fwemu_drake.models.params import DATA_DIR, DragParams, ParameterError, load_multicopter_params
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

ALTA_X = load_multicopter_params()
LEVEL = SCENARIOS / "level_flight.yaml"


def _tilt(log) -> np.ndarray:
    """The angle of the body's thrust axis from the vertical (rad)."""
    b3 = rotation_matrix_from_quaternion(log["multicopter_state"][QUATERNION])[:, 2]
    return np.arctan2(np.hypot(b3[0], b3[1]), b3[2])


def test_level_flight_with_rotor_drag_tilts_by_atan_D_V_over_m_g_and_stays_exact():
    """With rotor drag ``D = diag(d, d, d_z)`` level flight at ``V`` needs ``b3 ∝ m g e3 + d V e1``, so the
    tilt is ``atan(d V/(m g))`` whatever ``d_z``: 64.1° at the Edge 540's 52.5 m/s with the Alta X's
    d = 4.08 N/(m/s) (the paper's figure shows ~30°)."""
    result = simulate(load_scenario(LEVEL, overrides=["duration_s: 4.0", "multicopter: {drag: rotor}"]))
    assert result.stop_reason is None
    speed = np.linalg.norm(result.log["multicopter_state"][VELOCITY], axis=0)
    d = ALTA_X.drag.rotor_kg_s[0]
    predicted = np.arctan(d * speed / (ALTA_X.mass_kg * ALTA_X.gravity_m_s2))
    assert np.abs(_tilt(result.log) - predicted).max() <= 1e-6
    assert np.degrees(predicted[0]) == pytest.approx(64.09, abs=0.01)
    assert result.metrics["camera_position_error_max_m"] <= 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("drag, mode", [("rotor_and_body", "python"), ("rotor", "fast")])
def test_the_loop_with_drag_is_emulated_exactly(drag, mode):
    """Model and plant with the same drag: the camera error is the integrator's (≤ 1e-6 m, as without drag),
    while the body's tilt differs from the drag-free loop's by tens of degrees."""
    overrides = ["duration_s: 8.0", f"multicopter: {{drag: {drag}}}", f"simulation_mode: {mode}"]
    result = simulate(load_scenario(LOOP, overrides=overrides))
    assert result.stop_reason is None
    assert result.metrics["camera_position_error_max_m"] <= 1e-6
    assert result.metrics["camera_attitude_error_max_deg"] <= 1e-4
    free = simulate(load_scenario(LOOP, overrides=["duration_s: 8.0"]))
    assert np.degrees(np.abs(_tilt(result.log) - _tilt(free.log)).max()) > 20.0


@pytest.mark.parametrize("drag", ["rotor", "rotor_and_body"])
def test_the_start_on_the_reference_meets_its_acceleration_and_jerk_with_drag(drag):
    """The start solves ``T b3 + R f(Rᵀ v) = m (a + g e3)`` and the jerk's 3×3 system: the plant's acceleration,
    and the thrust's and the drag's jerk, equal the reference's to 1e-9 of their scale."""
    resolved = resolve(load_scenario(LOOP, overrides=[f"multicopter: {{drag: {drag}}}"]))
    params = resolved.multicopter
    reference = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m)(
        resolved.aircraft_initial_state, resolved.pilot_input_at(0.0), resolved.wind_W)
    # Tilt the reference: a climbing, accelerating start, so that every drag term matters.
    reference[REF_VELOCITY] += [0.0, 3.0, 8.0]
    reference[REF_ACCELERATION] += [2.0, -1.0, 4.0]
    reference[REF_JERK] += [1.0, 2.0, -3.0]
    start = initial_state_on_reference(reference, params)
    x, (thrust, thrust_rate) = start.multicopter, start.compensator
    xdot = multicopter_state_derivative(x, thrust, np.zeros(3), np.zeros(2), params)
    np.testing.assert_allclose(xdot[VELOCITY], reference[REF_ACCELERATION], atol=1e-9 * 30)
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    w = x[ANGULAR_VELOCITY]
    thrust_acceleration = R[:, 2] * thrust / params.mass_kg - np.array([0.0, 0.0, params.gravity_m_s2])
    thrust_jerk = (R[:, 2] * thrust_rate + R @ np.array([w[1], -w[0], 0.0]) * thrust) / params.mass_kg
    drag = drag_derivatives(R, x[VELOCITY], w, thrust_acceleration, None, params)
    np.testing.assert_allclose(thrust_jerk + drag.jerk_W, reference[REF_JERK], atol=1e-9 * 30)


@pytest.mark.parametrize("speed", [0.0, 12.0, 52.0])
def test_the_starts_attitude_balances_an_asymmetric_drag_at_any_speed(speed):
    """``attitude_for_force`` solves ``T b3 − R (e ∘ Rᵀ v) = force`` with ``e = d + c |v|`` and ``e_x ≠ e_y``
    (no closed form) to 1e-12 of the force, on the heading branch (``b1 ∝ c2 × b3``, ``b1·c1 > 0``), up to
    the loop's top speed."""
    d, c = np.array([3.0, 6.5, 7.95]), np.array([0.1, 0.3, 0.2])
    force = np.array([4.0, -2.0, 110.0])
    v = speed * np.array([0.8, 0.36, 0.48])
    c1, c2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, np.cos(0.3), np.sin(0.3)])
    params = dataclasses.replace(ALTA_X, drag_model="rotor_and_body", drag=DragParams(list(d), list(c)))
    R, thrust = attitude_for_force(force, v, c1, c2, drag_coefficients(params))
    u = R.T @ v
    residual = thrust * R[:, 2] - R @ ((d + c * np.linalg.norm(v)) * u) - force
    assert np.abs(residual).max() <= 1e-12 * np.linalg.norm(force)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert abs(R[:, 0] @ c2) <= 1e-15 and R[:, 0] @ c1 > 0.0


def test_the_drag_force_is_rotor_drag_plus_body_drag_in_body_axes():
    params = dataclasses.replace(ALTA_X, drag_model="rotor_and_body")
    u = np.array([10.0, -2.0, 3.0])
    d, c = np.array(ALTA_X.drag.rotor_kg_s), np.array(ALTA_X.drag.body_kg_m)
    np.testing.assert_allclose(drag_force_body(u, params), -d * u - c * np.linalg.norm(u) * u, rtol=1e-15)
    np.testing.assert_allclose(drag_force_body(u, dataclasses.replace(ALTA_X, drag_model="rotor")), -d * u)
    np.testing.assert_array_equal(drag_force_body(u, ALTA_X), 0.0)  # the vehicle file's default: none


def test_the_laws_drag_derivatives_match_the_plant_along_a_flight():
    """``ȧ_d`` and ``ä_d`` (with its ``ω̇`` part ``M ω̇``) against central differences of the plant's own drag
    acceleration along a closed-loop trajectory (rotor and body drag), to 1e-5 of their scale."""
    result = simulate(load_scenario(LOOP, overrides=["duration_s: 1.6", "multicopter: {drag: rotor_and_body}",
                                                     "log_period_s: 0.001", "simulator_config: {max_step_size: "
                                                                            "0.001}"]))
    params = result.resolved.multicopter
    log = result.log
    x, chi = log["multicopter_state"], log["compensator_state"]
    h = log.t[1] - log.t[0]
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    a_d = np.array([drag_derivatives(R[:, :, k], x[VELOCITY, k], x[ANGULAR_VELOCITY, k], None, None, params).acceleration_W
                    for k in range(len(log.t))]).T
    for k in (300, 900, 1500):
        Rk, v, w = R[:, :, k], x[VELOCITY, k], x[ANGULAR_VELOCITY, k]
        T, Td = chi[:, k]
        thrust_acceleration = Rk[:, 2] * T / params.mass_kg - np.array([0.0, 0.0, params.gravity_m_s2])
        thrust_jerk = (Rk[:, 2] * Td + Rk @ np.array([w[1], -w[0], 0.0]) * T) / params.mass_kg
        terms = drag_derivatives(Rk, v, w, thrust_acceleration, thrust_jerk, params)
        wdot = (x[ANGULAR_VELOCITY, k + 1] - x[ANGULAR_VELOCITY, k - 1]) / (2 * h)
        jerk_fd = (a_d[:, k + 1] - a_d[:, k - 1]) / (2 * h)
        snap_fd = (a_d[:, k + 1] - 2 * a_d[:, k] + a_d[:, k - 1]) / h**2
        snap = Rk @ (terms.snap_body + np.array(terms.coupling) @ wdot) / params.mass_kg
        assert np.abs(terms.jerk_W - jerk_fd).max() <= 1e-5 * max(1.0, np.abs(jerk_fd).max())
        assert np.abs(snap - snap_fd).max() <= 1e-3 * max(1.0, np.abs(snap_fd).max())


def test_the_laws_decoupling_output_has_the_closed_form_determinant_with_drag():
    """The controller's scaled ``Δ_n = Δ̂ diag(m, Jxx/g, Jyy/g, Jzz, 1, 1)``: ``det Δ_n`` is ``det Δ̂`` times that
    scaling, with rotor and body drag."""
    params = dataclasses.replace(ALTA_X, drag_model="rotor_and_body")
    rng = np.random.default_rng(2)
    resolved = resolve(load_scenario(LEVEL))
    x, c2 = random_extended_state(rng, params)
    reference = np.zeros(CAMERA_REFERENCE_SIZE)
    reference[REF_QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    _, _, decoupling = dfl_control(x[EXTENDED_MULTICOPTER], x[EXTENDED_COMPENSATOR], reference, params, resolved.feedback, np.zeros(3))
    J, m, g = params.inertia_diagonal_kg_m2, params.mass_kg, params.gravity_m_s2
    scale = m * J[0] / g * J[1] / g * J[2]
    c2_used = rotation_matrix_from_quaternion(reference[REF_QUATERNION])[:, 1]
    assert np.linalg.det(np.reshape(decoupling, (6, 6))) == pytest.approx(
        extended_decoupling_determinant(x, c2_used, params) * scale, rel=1e-9)


@pytest.mark.parametrize("override, named", [
    ("multicopter: {drag: sideways}", "multicopter.drag"),
    ("multicopter: {drag: rotor, camera_lever_arm_m: [0.1, 0, 0]}", "multicopter.drag"),
    ("multicopter: {drag: rotor, gimbal: three_axis}", "multicopter.drag"),
])
def test_bad_drag_settings_are_refused_by_name(override, named):
    with pytest.raises(ParameterError, match=named):
        load_scenario(LEVEL, overrides=[override])


@pytest.mark.parametrize("text, named", [
    ("drag: {rotor_kg_s: [1.0, -1.0, 0.0]}", "drag.rotor_kg_s[1]"),
    ("drag: {body_kg_m: [0.1, 0.1]}", "drag.body_kg_m"),
    ("drag_model: viscous", "drag_model"),
])
def test_bad_drag_coefficients_are_refused_by_name(text, named, tmp_path):
    vehicle = tmp_path / "vehicle.yaml"
    base = (DATA_DIR / "alta_x.yaml").read_text()
    kept, in_drag = [], False
    for line in base.splitlines():  # the file without its drag keys and the drag block's indented lines
        in_drag = line.startswith("drag") or (in_drag and line.startswith(" "))
        if not in_drag:
            kept.append(line)
    base = "\n".join(kept)
    vehicle.write_text(base + "\n" + text + "\n")
    with pytest.raises(ParameterError, match=named.replace("[", r"\[").replace("]", r"\]")):
        load_multicopter_params(vehicle)


@pytest.mark.parametrize("mode, rtol", [("python", 1e-9), ("fast", 1e-6)])
def test_a_constant_wind_on_the_multicopter_leaves_the_steady_error_the_linear_loop_predicts(mode, rtol):
    """The real air at the multicopter, unknown to the controller, with rotor drag: the plant's drag acts on
    ``Rᵀ(v − w)``, the law's on ``Rᵀ v``, a constant acceleration ``a_w = G w``, ``G = R D Rᵀ/m``. In the steady
    state the law's model also sees the drag's own ``ȧ_d = G a_w`` and ``ä_d = −G² a_w``, so
    ``p − p* = (k2 I − k3 G + G²) a_w / k0``: 0.31 m for ``w = [5, 3, 0]`` m/s in level flight, to 1e-9
    relative in python mode and 1e-6 in fast mode (whose aircraft comes from its polynomials), without the wind
    observer (tests/test_weather.py rejects it)."""
    w = np.array([5.0, 3.0, 0.0])
    result = simulate(load_scenario(LEVEL, overrides=["duration_s: 10.0", "multicopter: {drag: rotor, "
                                                      "wind_velocity_m_s: [5.0, 3.0, 0.0]}", f"simulation_mode: {mode}"]))
    log, params = result.log, result.resolved.multicopter
    error = log["camera_pose"][:3, -1] - log["reference"][:3, -1]
    R = rotation_matrix_from_quaternion(log["multicopter_state"][QUATERNION, -1])
    G = R @ np.diag(params.drag.rotor_kg_s) @ R.T / params.mass_kg
    k = result.resolved.feedback.position[:, 0]
    predicted = (k[2] * np.eye(3) - k[3] * G + G @ G) @ (G @ w) / k[0]
    np.testing.assert_allclose(error, predicted, rtol=rtol, atol=1e-12)
    assert np.linalg.norm(predicted) == pytest.approx(0.3126, abs=1e-3)
    # Without drag the wind has nothing to act through.
    calm = simulate(load_scenario(LEVEL, overrides=["duration_s: 2.0", "multicopter: {wind_velocity_m_s: [5, 3, 0]}",
                                                    f"simulation_mode: {mode}"]))
    assert calm.metrics["camera_position_error_max_m"] <= 1e-9
