"""The reference governor (``governor.enabled``): its model's pieces against derived values, its limits against
``fwemu check``'s, its inactivity within the envelope (the run unchanged to the bit), and the Edge 540 loop
on an Alta X with drag flown within every limit, the camera's attitude exact."""

import json
import math

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.layouts import GOVERNOR_ACTIVE, GOVERNOR_OFFSET_NORM, REF_ACCELERATION, REF_JERK, REF_SNAP, REF_VELOCITY, VELOCITY
from fwemu_drake.models.drag import drag_coefficients
from fwemu_drake.models.governor import (
    camera_axes_ahead,
    gimbal_rows,
    offset_chain,
    predicted_reference,
    thrust_force_model,
)
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.feasibility import vehicle_limits
from fwemu_drake.run.governor_stage import governor_limits, governor_metrics
from fwemu_drake.run.simulate import check_supported, simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError
from fwemu_drake.systems import ReferenceGovernor

TURN = SCENARIOS / "reachable" / "coordinated_turn.yaml"
GOVERNED_LOOP = ["multicopter: {drag: rotor_and_body, actuation: rotors}", "governor: {enabled: true}"]


def test_the_governors_limits_are_the_checks_less_the_margin():
    """With no margin the governor keeps exactly the vehicle limits ``fwemu check`` reads: the thrust range
    (T/W × m g), the speed, the body rate and the gimbal's ranges. With 10 %, each bound moves inward by a
    tenth of its span: the thrust's range keeps 0.8 of its width, the speed 0.9 of its bound, the roll ±64°."""
    resolved = resolve(load_scenario(TURN, overrides=["governor: {margin: 0.0}"]))
    limits = {limit.name: limit for limit in vehicle_limits(resolved)[0]}
    kept = governor_limits(resolved)
    weight = resolved.multicopter.mass_kg * resolved.multicopter.gravity_m_s2
    assert kept.thrust_min_N == pytest.approx(limits["thrust_to_weight"].lower * weight, rel=1e-15)
    assert kept.thrust_max_N == pytest.approx(limits["thrust_to_weight"].upper * weight, rel=1e-15)
    assert kept.speed_max_m_s == limits["speed"].upper
    assert kept.body_rate_max_rad_s == pytest.approx(math.radians(limits["body_rate"].upper), rel=1e-15)
    assert kept.gimbal_roll_max_rad == pytest.approx(math.radians(limits["gimbal_roll"].upper), rel=1e-15)
    assert kept.gimbal_pitch_range_rad == pytest.approx(
        (math.radians(limits["gimbal_pitch"].lower), math.radians(limits["gimbal_pitch"].upper)), rel=1e-15)
    tenth = governor_limits(resolve(load_scenario(TURN)))
    assert tenth.thrust_max_N - tenth.thrust_min_N == pytest.approx(0.8 * (kept.thrust_max_N - kept.thrust_min_N))
    assert tenth.speed_max_m_s == pytest.approx(0.9 * kept.speed_max_m_s)
    assert math.degrees(tenth.gimbal_roll_max_rad) == pytest.approx(80.0 - 16.0)


def test_the_offset_chain_is_the_exact_quartic_of_a_held_snap():
    """``ξ(h) = Φ ξ(0) + Γ u``: each axis is ``e + ė t + ë t²/2 + e⃛ t³/6 + u t⁴/24`` and its derivatives at
    ``t = h`` (to 1e-12)."""
    rng = np.random.default_rng(3)
    xi, u, h = rng.normal(size=12), rng.normal(size=3), 0.037
    phi, gamma = offset_chain(h)
    e, ed, edd, eddd = xi[0:3], xi[3:6], xi[6:9], xi[9:12]
    expected = np.concatenate([e + ed * h + edd * h**2 / 2 + eddd * h**3 / 6 + u * h**4 / 24,
                               ed + edd * h + eddd * h**2 / 2 + u * h**3 / 6, edd + eddd * h + u * h**2 / 2,
                               eddd + u * h])
    np.testing.assert_allclose(phi @ xi + gamma @ u, expected, rtol=1e-12, atol=1e-14)


def test_the_prediction_is_the_references_own_taylor_polynomial():
    rng = np.random.default_rng(4)
    reference = rng.normal(size=25)
    tau = np.array([0.0, 0.1, 0.3])
    ahead = predicted_reference(reference, tau)
    v, a, j, s = (reference[part] for part in (REF_VELOCITY, REF_ACCELERATION, REF_JERK, REF_SNAP))
    np.testing.assert_allclose(ahead["velocity"][:, 2], v + a * 0.3 + j * 0.045 + s * 0.0045, rtol=1e-12)
    np.testing.assert_allclose(ahead["acceleration"][:, 0], a, rtol=0)
    np.testing.assert_allclose(ahead["jerk"][:, 1], j + 0.1 * s, rtol=1e-12)


def test_the_camera_axes_turn_at_their_rate_and_stay_a_rotation():
    rng = np.random.default_rng(5)
    q = rng.normal(size=4)
    R, w = rotation_matrix_from_quaternion(q / np.linalg.norm(q)), rng.normal(size=3)
    ahead = camera_axes_ahead(R, w, np.array([1e-6, 0.4]))
    np.testing.assert_allclose(ahead[1].T @ ahead[1], np.eye(3), atol=1e-12)
    skew = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    np.testing.assert_allclose((ahead[0] - R) / 1e-6, R @ skew, atol=1e-5)


@pytest.mark.parametrize("pitch_deg, inside", [(-104.9, True), (-105.1, False), (14.9, True), (15.1, False),
                                               (0.0, True)])
def test_the_gimbal_pitch_wedge_keeps_the_range_less_its_margin(pitch_deg, inside):
    """A force at gimbal pitch θ (zero roll) in the camera's x–z plane, ``F ∝ −sin θ c1 + cos θ c3``, passes the
    rows exactly where θ lies in the Alta X's −120…30° less 10 % of its span, −105…15°."""
    limits = governor_limits(resolve(load_scenario(TURN)))
    R = np.eye(3)
    theta = math.radians(pitch_deg)
    force = 200.0 * (-math.sin(theta) * R[:, 0] + math.cos(theta) * R[:, 2])
    passes = all(row @ force <= 0.0 for row in gimbal_rows(R, limits, force / np.linalg.norm(force)))
    assert passes is inside


def test_the_feasible_start_puts_the_loops_start_on_the_limits_and_leaves_a_reachable_one_alone():
    """The Edge 540 loop starts at 52.5 m/s and T/W 9.06: the start offset brings the speed to the governor's
    limit along the velocity (to 1e-9) and the thrust within its range, 4 % below its ceiling (the drag's body
    axes are taken at the plain start's attitude, which the offset tilts back); the X8's turn starts within,
    and its offset is exactly zero."""
    resolved = resolve(load_scenario(LOOP, overrides=GOVERNED_LOOP))
    limits = governor_limits(resolved)
    xi = resolved.start.governor_offset
    start = resolved.start.multicopter
    assert np.linalg.norm(start[VELOCITY]) == pytest.approx(limits.speed_max_m_s, rel=1e-9)
    assert 0.95 * limits.thrust_max_N < resolved.start.compensator[0] <= limits.thrust_max_N
    assert not xi[0:3].any()
    turn = resolve(load_scenario(TURN, overrides=["governor: {enabled: true}"]))
    assert not turn.start.governor_offset.any()


def test_within_the_envelope_the_governor_never_acts_and_the_run_is_unchanged():
    """The X8's steady turn, 3 s, with and without the governor: no program is solved, and the state, the
    thrust, the camera pose and the torque are the same to the bit (the issue's bar is 1e-9 m)."""
    overrides = ["duration_s: 3.0"]
    plain = simulate(load_scenario(TURN, overrides=overrides))
    governed = simulate(load_scenario(TURN, overrides=overrides + ["governor: {enabled: true}"]))
    assert governed.metrics["governor"]["programs"] == 0 and governed.metrics["governor"]["active_time_s"] == 0.0
    for name in ("multicopter_state", "compensator_state", "camera_pose", "torque"):
        assert np.array_equal(plain.log[name], governed.log[name]), name


def test_the_governed_edge_540_loop_keeps_every_limit_and_the_camera_attitude():
    """The shipped loop with the vehicle file's drag and rotors (50 ms lag), its first 2 s: no limit of the
    Alta X crossed at any integrator step, the camera attitude within 1e-4°, the position error the offset the
    limits force (the Edge enters at 52.5 m/s, the governed multicopter flies at 31 m/s at most)."""
    result = simulate(load_scenario(LOOP, overrides=GOVERNED_LOOP + ["duration_s: 2.0"]))
    m = result.metrics
    assert m["envelope"]["within"], m["envelope"]["verdict"]
    assert m["camera_attitude_error_max_deg"] <= 1e-4
    assert 20.0 < m["camera_position_error_max_m"] < 60.0
    assert m["governor"]["programs"] == 100 and m["governor"]["solve_time_max_s"] > 0.0
    status = result.log["governor"]
    np.testing.assert_allclose(status[GOVERNOR_OFFSET_NORM], result.log.camera_position_error_m(), atol=0.5)


@pytest.mark.parametrize("governor, message", [
    ({"rate_hz": 0.0}, "'governor.rate_hz' must lie in (0, 1000] Hz"),
    ({"horizon_s": 0.51}, "'governor.horizon_s' must be 1 to 200 of its periods"),
    ({"margin": 0.6}, "'governor.margin' must lie in [0, 0.5)"),
    ({"solver": "gurobi"}, "'governor.solver'"),
])
def test_bad_governor_fields_are_refused_by_name(governor, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        load_scenario(TURN, overrides=[json.dumps({"governor": governor})])


def test_the_governor_is_refused_in_fast_mode_and_with_the_three_axis_gimbal():
    fast = resolve(load_scenario(TURN, overrides=["governor: {enabled: true}", "simulation_mode: fast",
                                                  "multicopter: {actuation: ideal}"]))
    with pytest.raises(ParameterError, match="'governor.enabled' runs in python mode only"):
        check_supported(fast)
    three_axis = load_scenario(TURN, overrides=["governor: {enabled: true}",
                                                "multicopter: {gimbal: three_axis, drag: none}"])
    with pytest.raises(ParameterError, match="covers the two-axis gimbal"):
        simulate(three_axis)


def test_the_governor_metrics_time_its_use_and_the_recovery():
    """Active from 1 s to 2 s, its offset largest (2 m) at 1.5 s and falling below 1 mm at 3.5 s: recovered at
    3.5 s, 2 s after its peak; the error while active is the log's."""
    t = np.arange(0.0, 5.0, 0.5)
    status = np.zeros((4, t.size))
    status[GOVERNOR_ACTIVE, 2:5] = 1.0
    status[GOVERNOR_OFFSET_NORM] = [0.0, 0.0, 0.5, 2.0, 1.0, 0.1, 0.01, 0.0005, 0.0, 0.0]
    error = status[GOVERNOR_OFFSET_NORM] + 1e-7
    metrics = governor_metrics(t, status, error, [0.01, 0.03])
    assert (metrics["first_active_s"], metrics["last_active_s"]) == (1.0, 2.0)
    assert metrics["active_time_s"] == pytest.approx(1.5)
    assert metrics["recovered_at_s"] == 3.5 and metrics["recovery_time_s"] == pytest.approx(2.0)
    assert metrics["position_error_max_while_active_m"] == pytest.approx(2.0 + 1e-7)
    assert metrics["solve_time_median_s"] == pytest.approx(0.02) and metrics["programs"] == 2


def test_the_force_model_is_thrust_against_weight_and_drag():
    """``F = m (a + g e3) − R f(Rᵀ v)``: at rest it is the weight; at 20 m/s level it has the drag's forward part,
    and its change with the velocity is the drag's (central differences against a 1e-3 m/s step, 1e-6)."""
    resolved = resolve(load_scenario(TURN))
    limits, k = governor_limits(resolved), drag_coefficients(resolved.multicopter)
    R = np.eye(3)
    force, _ = thrust_force_model(np.zeros(3), np.zeros(3), limits, k, R)
    np.testing.assert_allclose(force, [0.0, 0.0, limits.mass_kg * limits.gravity_m_s2], atol=1e-12)
    v = np.array([20.0, 0.0, 0.0])
    force, jacobian = thrust_force_model(np.zeros(3), v, limits, k, R)
    assert force[0] > 80.0  # rotor drag 4.08 N/(m/s) and body drag 0.09 N/(m/s)² at 20 m/s: 117.6 N
    assert force[0] == pytest.approx(4.08 * 20.0 + 0.09 * 400.0, rel=1e-9)
    step = np.array([1e-3, 0.0, 0.0])
    ahead, _ = thrust_force_model(np.zeros(3), v + step, limits, k, R)
    np.testing.assert_allclose((ahead - force) / 1e-3, jacobian[:, 0], rtol=1e-4)


def test_where_no_limit_binds_the_offset_decays_with_a_stable_linear_feedback():
    """The program's first snap without binding limits is ``u = −K ξ``; the closed loop ``Φ − Γ K`` of the
    default governor (50 Hz, 0.5 s) has every pole inside the unit circle, the slowest at −0.64 s⁻¹."""
    resolved = resolve(load_scenario(TURN))
    governor = ReferenceGovernor(governor_limits(resolved), None, 0.02, 25)
    phi, gamma = offset_chain(0.02)
    rates = np.log(np.abs(np.linalg.eigvals(phi - gamma @ governor.recovery_gain()))) / 0.02
    assert rates.max() == pytest.approx(-0.643, abs=0.005)
