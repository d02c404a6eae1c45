"""The real vehicle: the rotor allocation, feasibility before flight (the inverse dynamics against a simulated
run, ``fwemu check``'s report and exit codes, the run's own report) and rotor-level actuation with motor lag."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.cli import main
from fwemu_drake.layouts import ANGULAR_VELOCITY, COMPENSATOR_THRUST, GIMBAL_PITCH, GIMBAL_ROLL, VELOCITY
from fwemu_drake.models.params import DATA_DIR, ParameterError, load_multicopter_params
from fwemu_drake.models.rotors import allocation_matrix, rotor_thrusts
from fwemu_drake.run.check import check_report, requirements_of
from fwemu_drake.run.feasibility import drag_limited_speed_m_s, level_flight_thrust_N
from fwemu_drake.run.simulate import check_supported, simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import RotorActuation

LEVEL_TURN = SCENARIOS / "manoeuvres" / "level_turn.yaml"


def test_the_allocation_reproduces_the_wrench_and_shares_a_hover_equally():
    rotors = load_multicopter_params().rotors
    B = allocation_matrix(rotors)
    rng = np.random.default_rng(3)
    thrust, torque = rng.uniform(50.0, 300.0, 5), rng.normal(size=(3, 5))
    f = rotor_thrusts(thrust, torque, rotors)
    np.testing.assert_allclose(B @ f, np.vstack([thrust, torque]), atol=1e-12)
    np.testing.assert_allclose(rotor_thrusts(np.array([104.0]), np.zeros((3, 1)), rotors), 26.0, atol=1e-12)
    # A pure yaw torque τ_z: the counter-clockwise rotors (spin +1, drag torque −k_Q f) give way by τ_z/(4 k_Q).
    yaw = rotor_thrusts(np.array([0.0]), np.array([[0.0], [0.0], [1.0]]), rotors)[:, 0]
    np.testing.assert_allclose(yaw, np.array([-1.0, 1.0, -1.0, 1.0]) / (4.0 * rotors.torque_per_thrust_m), atol=1e-12)


def test_the_inverse_dynamics_is_what_the_closed_loop_asks():
    """The level turn's first 4 s: at every log sample the check's thrust, torque, body rate, gimbal angles
    and rates and speed match the simulated run's to 1e-4 of each signal's scale (the run is exact to its
    integrator, and its law sees no tracking error)."""
    scenario = load_scenario(LEVEL_TURN, overrides=["duration_s: 4.0"])
    required = requirements_of(resolve(scenario))
    log = simulate(scenario).log
    assert np.allclose(log.t, required.times_s)
    x = log["multicopter_state"]
    pairs = {
        "thrust": (log["compensator_state"][COMPENSATOR_THRUST], required.thrust_N),
        "torque": (log["torque"], required.torque_Nm),
        "body rate": (np.degrees(np.linalg.norm(x[ANGULAR_VELOCITY], axis=0)), required.body_rate_deg_s),
        "gimbal angles": (np.degrees(x[[GIMBAL_ROLL, GIMBAL_PITCH]]), required.gimbal_angles_deg),
        "gimbal rates": (np.degrees(log["gimbal_rate"]), required.gimbal_rates_deg_s),
        "speed": (np.linalg.norm(x[VELOCITY], axis=0), required.speed_m_s),
    }
    for name, (simulated, predicted) in pairs.items():
        scale = np.abs(predicted).max()
        assert np.abs(simulated - predicted).max() <= 1e-4 * scale, name


def test_the_report_names_each_limit_and_its_first_violation():
    """The level turn flies at the aircraft's 52–53 m/s, beyond the Alta X's 34.4 m/s from the start;
    every other limit holds, with its margin."""
    report = check_report(resolve(load_scenario(LEVEL_TURN)))
    entries = {entry["limit"]: entry for entry in report["limits"]}
    assert set(entries) == {"thrust_to_weight", "rotor_thrust", "body_rate", "gimbal_roll", "gimbal_pitch",
                            "gimbal_rate", "speed"}
    assert report["feasible"] is False and report["unchecked"] == ["tilt"]  # the Alta X's file states no tilt limit
    assert entries["speed"]["first_violation_s"] == 0.0 and entries["speed"]["margin"] < -15.0
    for name in set(entries) - {"speed"}:
        assert entries[name]["first_violation_s"] is None and entries[name]["margin"] > 0.0, name
    rotor = entries["rotor_thrust"]
    assert rotor["upper"] == 122.0 and 0.0 < rotor["required_min"] < rotor["required_max"] < 122.0


def test_fwemu_check_exits_by_outcome(tmp_path):
    faster = tmp_path / "fast_alta_x.yaml"
    faster.write_text((DATA_DIR / "alta_x.yaml").read_text().replace("max_speed_m_s: 34.4", "max_speed_m_s: 60.0"))
    report = tmp_path / "check.json"
    assert main(["check", str(LEVEL_TURN), "--json", str(report)]) == 4
    assert json.loads(report.read_text())["feasible"] is False
    assert main(["check", str(LEVEL_TURN), "--set", f"multicopter: {{params_file: {faster}}}"]) == 0
    assert main(["check", str(LOOP), "--set", "multicopter: {gimbal: three_axis}"]) == 2
    assert main(["check", str(LOOP), "--json", str(tmp_path / "missing" / "check.json")]) == 2


def test_the_vehicle_files_rotor_data_are_checked_by_name():
    base = (DATA_DIR / "alta_x.yaml").read_text()
    for bad, match in (("count: 4", "count: 3"), ("max_thrust_N: 122.0", "max_thrust_N: -1.0"),
                       ("first_rotor_spin: 1", "first_rotor_spin: 2")):
        with pytest.raises(ParameterError, match=r"'rotors\."):
            load_multicopter_params(data=base.replace(bad, match))
    with pytest.raises(ParameterError, match="'gimbal_limits.roll_range_deg'"):
        load_multicopter_params(data=base.replace("roll_range_deg: [-80.0, 80.0]", "roll_range_deg: [80.0, -80.0]"))


def test_the_run_reports_the_figures_the_check_predicts():
    """``fwemu run``'s ``envelope`` entry, from what the run met, against ``fwemu check``'s prediction: the
    same limits, the same verdicts, each required range within 1e-4 of its scale (the level turn's 4 s)."""
    scenario = load_scenario(LEVEL_TURN, overrides=["duration_s: 4.0"])
    predicted = check_report(resolve(scenario))
    met = simulate(scenario).metrics["envelope"]
    assert [e["limit"] for e in met["limits"]] == [e["limit"] for e in predicted["limits"]]
    assert met["within"] == predicted["feasible"]
    for ran, check in zip(met["limits"], predicted["limits"]):
        scale = max(abs(check["required_min"]), abs(check["required_max"]))
        for key in ("required_min", "required_max"):
            assert abs(ran[key] - check[key]) <= 1e-4 * scale, (check["limit"], key)
        assert (ran["first_violation_s"] is None) == (check["first_violation_s"] is None), check["limit"]


def test_the_rotor_block_gives_what_its_rotors_push_and_lags_its_command():
    """Without lag the block passes the command through (four rotors: ``B B⁺ = I``); with it, the rotors'
    thrusts are the state and ``ḟ = (B⁺[T, τ] − f)/τ_m``."""
    rotors = load_multicopter_params().rotors
    command = (np.array([150.0]), np.array([2.0, -1.0, 0.5]))
    instant = RotorActuation(rotors, motor_time_constant_s=0.0)
    context = instant.CreateDefaultContext()
    instant.get_thrust_input_port().FixValue(context, command[0])
    instant.get_torque_input_port().FixValue(context, command[1])
    np.testing.assert_allclose(instant.get_thrust_output_port().Eval(context), command[0], atol=1e-12)
    np.testing.assert_allclose(instant.get_torque_output_port().Eval(context), command[1], atol=1e-12)
    lagged = RotorActuation(rotors, np.full(4, 30.0), 0.05)
    context = lagged.CreateDefaultContext()
    lagged.get_thrust_input_port().FixValue(context, command[0])
    lagged.get_torque_input_port().FixValue(context, command[1])
    np.testing.assert_allclose(lagged.get_thrust_output_port().Eval(context), [120.0], atol=1e-12)
    derivative = lagged.EvalTimeDerivatives(context).CopyToVector()
    expected = rotor_thrusts(command[0], command[1][:, None], rotors)[:, 0]
    np.testing.assert_allclose(derivative, (expected - 30.0) / 0.05, atol=1e-9)
    lagged.ToAutoDiffXd(), lagged.ToSymbolic()


def test_instant_rotors_leave_the_emulation_exact_and_lagging_ones_cost_centimetres():
    """The loop's first 2 s: rotors with no lag give the ideal run's camera error to 1e-12 m; a 20 ms lag,
    which the controller does not model, leaves centimetres (the attitude, on the gimbal, stays exact)."""
    runs = {label: simulate(load_scenario(LOOP, overrides=["duration_s: 2.0", *over])).metrics
            for label, over in (("ideal", []),
                                ("instant", ["multicopter: {actuation: rotors, motor_time_constant_s: 0.0}"]),
                                ("lagged", ["multicopter: {actuation: rotors, motor_time_constant_s: 0.02}"]))}
    assert abs(runs["instant"]["camera_position_error_max_m"] - runs["ideal"]["camera_position_error_max_m"]) <= 1e-12
    assert 1e-3 < runs["lagged"]["camera_position_error_max_m"] < 1e-1
    assert runs["lagged"]["camera_attitude_error_max_deg"] <= 1e-5


def test_rotor_actuation_is_refused_by_name_where_it_cannot_run(tmp_path):
    with pytest.raises(ParameterError, match="'multicopter.actuation: rotors' runs in python mode only"):
        check_supported(resolve(load_scenario(LOOP, overrides=["simulation_mode: fast", "multicopter: {actuation: rotors}"])))
    with pytest.raises(ParameterError, match="'multicopter.actuation' must be one of"):
        load_scenario(LOOP, overrides=["multicopter: {actuation: turbines}"])
    with pytest.raises(ParameterError, match="'multicopter.motor_time_constant_s' must be a non-negative"):
        load_scenario(LOOP, overrides=["multicopter: {actuation: rotors, motor_time_constant_s: -0.01}"])
    bare = tmp_path / "bare.yaml"
    bare.write_text("mass_kg: 10.6\ninertia_diagonal_kg_m2: [0.48, 0.48, 0.41]\nmax_takeoff_mass_kg: 34.9\n")
    with pytest.raises(ParameterError, match="'multicopter.actuation: rotors' needs 'rotors.arm_length_m'"):
        resolve(load_scenario(LOOP, overrides=[f"multicopter: {{actuation: rotors, params_file: {bare}}}"]))


def test_the_vehicle_files_speed_limit_is_where_drag_takes_all_the_thrust():
    """``max_speed_m_s`` is the level-flight speed at which weight and rotor and body drag need the four
    rotors' 488 N: the file's 34.4 m/s is that speed to 0.05 m/s, and there the thrust is the total."""
    params = load_multicopter_params()
    speed = drag_limited_speed_m_s(params)
    assert params.max_speed_m_s == pytest.approx(speed, abs=0.05)
    assert level_flight_thrust_N(params, speed) == pytest.approx(4 * params.rotors.max_thrust_N, rel=1e-9)
    # Rotor drag alone at 34.4 m/s: T = |m g e3 + d v| − (d − d_z)(b3·v), b3 along m g e3 + d v.
    d, dz = params.drag.rotor_kg_s[0], params.drag.rotor_kg_s[2]
    weight = params.mass_kg * params.gravity_m_s2
    force = np.array([d * 20.0, 0.0, weight])
    b3 = force / np.linalg.norm(force)
    rotor_only = dataclasses.replace(params, drag=dataclasses.replace(params.drag, body_kg_m=[0.0, 0.0, 0.0]))
    assert level_flight_thrust_N(rotor_only, 20.0) == pytest.approx(
        np.linalg.norm(force) - (d - dz) * b3[0] * 20.0, rel=1e-12)


def test_the_check_includes_the_scenarios_drag():
    """Level flight with rotor drag: the check's thrust is the drag's ``|m g e3 + d v| − (d − d_z)(b3·v)`` at
    every sample: 4.04 times the weight at the Edge 540's 52.5 m/s (the body's velocity along its tilted b3 meets
    d_z = 7.95 N/(m/s))."""
    required = requirements_of(resolve(load_scenario(SCENARIOS / "level_flight.yaml", overrides=[
        "duration_s: 1.0", "multicopter: {drag: rotor}"])))
    params = load_multicopter_params()
    d, dz = params.drag.rotor_kg_s[0], params.drag.rotor_kg_s[2]
    weight = params.mass_kg * params.gravity_m_s2
    speed = required.speed_m_s
    norm = np.hypot(weight, d * speed)
    predicted = norm - (d - dz) * (d * speed / norm) * speed
    np.testing.assert_allclose(required.thrust_N, predicted, rtol=1e-9)
    assert predicted[0] / weight == pytest.approx(4.04, abs=0.01)


FEASIBLE_LOOP = SCENARIOS / "loop_feasible.yaml"


def test_the_shipped_loop_fails_on_thrust_at_its_bottom_and_the_feasible_loop_passes(tmp_path):
    """``fwemu check``: the shipped loop asks T/W 6.48 against 4.69 (and 168 N of a rotor) from 10.44 s, and
    exits 4; the Aerosonde's feasible loop keeps every limit (T/W 4.66, 34.3 m/s against 34.4) and exits 0."""
    report = check_report(resolve(load_scenario(LOOP)))
    thrust = {entry["limit"]: entry for entry in report["limits"]}["thrust_to_weight"]
    assert thrust["required_peak"] == pytest.approx(6.48, abs=0.01) and thrust["upper"] == pytest.approx(4.69, abs=0.01)
    assert thrust["first_violation_s"] == pytest.approx(10.44, abs=0.01)
    assert main(["check", str(LOOP)]) == 4
    out = tmp_path / "feasible.json"
    assert main(["check", str(FEASIBLE_LOOP), "--json", str(out)]) == 0
    limits = {entry["limit"]: entry for entry in json.loads(out.read_text())["limits"]}
    assert all(entry["first_violation_s"] is None for entry in limits.values())
    assert limits["thrust_to_weight"]["required_max"] == pytest.approx(4.66, abs=0.01)


@pytest.mark.slow
def test_the_feasible_loop_is_tracked_on_the_rotors():
    """On the rotors without lag: ≤ 1e-3 m and ≤ 1e-2° (it is exact to its integrator), never saturated; with
    the vehicle file's 50 ms lag, unmodelled, it completes with ~0.1 m."""
    result = simulate(load_scenario(FEASIBLE_LOOP))
    m = result.metrics
    assert result.stop_reason is None and m["rotor_saturation_time_s"] == 0.0
    assert m["camera_position_error_max_m"] <= 1e-3 and m["camera_attitude_error_max_deg"] <= 1e-2
    lagged = simulate(load_scenario(FEASIBLE_LOOP, overrides=["multicopter: {motor_time_constant_s: 0.05}"]))
    assert lagged.stop_reason is None
    assert 1e-3 < lagged.metrics["camera_position_error_max_m"] < 0.2
