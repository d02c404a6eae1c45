"""Analysis API: relative degrees, decoupling, rotational map, Brunovsky form, controllability, diagrams."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.symbolic import Evaluate

from conftest import ROOT
from fwemu_drake.layouts import EXTENDED_MULTICOPTER, POSITION, QUATERNION, REF_POSITION
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.analysis import linearisation
from fwemu_drake.analysis import relative_degree as analysis
from fwemu_drake.numerics.rotation import gimbal_rotation, rotation_matrix_from_quaternion
from fwemu_drake.viz.graphviz import DIAGRAM_FILES, emulation_graphviz


@pytest.fixture(scope="module")
def samples(alta_x):
    rng = np.random.default_rng(2024)
    return [analysis.random_extended_state(rng, alta_x) for _ in range(50)]


def test_static_system_decoupling_is_singular_everywhere(alta_x, samples):
    result = analysis.relative_degree_analysis(analysis.symbolic_static_model(alta_x),
                                               [x[EXTENDED_MULTICOPTER] for x, _ in samples], [c for _, c in samples])
    assert result.relative_degree == [2, 2, 2, 2, 1, 1]
    assert result.state_dimension == 15 and result.degrees_of_freedom == 14
    assert result.decoupling_ranks == [4] * 50
    for D, (x, c2) in zip(result.decoupling, samples):
        # The position rows are (1/m) b3 in the thrust column only: rank one among them.
        R = rotation_matrix_from_quaternion(x[QUATERNION])
        np.testing.assert_allclose(D[0:3, 0], R[:, 2] / alta_x.mass_kg, rtol=1e-12)
        np.testing.assert_allclose(D[0:3, 1:], 0.0, atol=1e-12)


def test_extended_system_relative_degree_and_decoupling(alta_x, samples):
    model = analysis.symbolic_extended_model(alta_x)
    result = analysis.relative_degree_analysis(model, [x for x, _ in samples], [c for _, c in samples])
    assert result.relative_degree == [4, 4, 4, 2, 1, 1]
    assert sum(result.relative_degree) == 16 == result.degrees_of_freedom
    assert result.state_dimension == 17
    assert result.decoupling_ranks == [6] * 50
    for D, (x, c2) in zip(result.decoupling, samples):
        assert np.linalg.det(D) == pytest.approx(analysis.extended_decoupling_determinant(x, c2, alta_x), rel=1e-10)


def test_three_axis_relative_degree_and_decoupling(alta_x, samples):
    """With the camera roll joint: r̂ = [4, 4, 4, 2, 1, 1, 1], Σ = 17 = N̂, full rank, and det Δ̂ the two-axis
    closed form with the virtual camera's y axis for c2 (to 1e-10); on p2 = b3 (the virtual roll at 90°)
    the rank drops to 6."""
    model = analysis.symbolic_three_axis_model(alta_x)
    rng = np.random.default_rng(8)
    three_axis_states = [analysis.three_axis_state(x, rng.uniform(-np.pi, np.pi)) for x, _ in samples]
    result = analysis.relative_degree_analysis(model, three_axis_states, [c for _, c in samples])
    assert result.relative_degree == [4, 4, 4, 2, 1, 1, 1]
    assert sum(result.relative_degree) == 17 == result.degrees_of_freedom and result.state_dimension == 18
    assert result.decoupling_ranks == [7] * 50
    for D, (x, p2) in zip(result.decoupling, samples):
        assert np.linalg.det(D) == pytest.approx(analysis.extended_decoupling_determinant(x, p2, alta_x), rel=1e-10)
    x, _ = samples[0]
    locked = rotation_matrix_from_quaternion(x[QUATERNION])[:, 2]
    assert analysis.relative_degree_analysis(model, [three_axis_states[0]], [locked]).decoupling_ranks == [6]


def test_decoupling_rank_drops_on_the_singular_set(alta_x):
    model = analysis.symbolic_extended_model(alta_x)
    states = analysis.constructed_singular_states(alta_x, np.random.default_rng(5))
    ranks = {name: analysis.relative_degree_analysis(model, [x], [c]).decoupling_ranks[0]
             for name, (x, c) in states.items()}
    assert ranks == {"T = 0": 4, "cos φ_G = 0 (c2 = b3)": 5}


def test_rotational_map_and_its_determinant():
    result = analysis.rotational_input_map()
    assert str(result.determinant) == "cos_phi_G"
    assert result.determinant_text == "cos(phi_G)"
    # Against the hand derivation ω_C = R_Gᵀ (0, 0, ω_z) + (φ̇ cos θ, θ̇, φ̇ sin θ), at random angles.
    rng = np.random.default_rng(6)
    variables = {str(v): v for row in result.matrix for e in row for v in e.GetVariables()}
    for _ in range(10):
        roll, pitch = rng.uniform(-1.5, 1.5, size=2)
        env = {variables[name]: value for name, value in
               (("cos_phi_G", np.cos(roll)), ("sin_phi_G", np.sin(roll)),
                ("cos_theta_G", np.cos(pitch)), ("sin_theta_G", np.sin(pitch))) if name in variables}
        S = Evaluate(result.matrix, env)
        R_G = gimbal_rotation(roll, pitch)
        expected = np.column_stack([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], R_G.T @ [0, 0, 1]])
        np.testing.assert_allclose(S, expected, atol=1e-14)
        assert np.linalg.det(S) == pytest.approx(np.cos(roll), rel=1e-12)
        assert np.linalg.matrix_rank(analysis.camera_output_map(roll, pitch)) == 6
    assert np.linalg.matrix_rank(analysis.camera_output_map(np.pi / 2, 0.4)) == 5
    assert np.linalg.matrix_rank(analysis.camera_output_map(0.2, np.pi / 2)) == 6  # pitch is never singular here


def _assert_brunovsky(result):
    assert result.passed, result.max_deviation
    markov = result.markov_parameters
    np.testing.assert_allclose(markov[3][0:3], np.eye(6)[0:3], atol=1e-8)   # p⁽⁴⁾ = v_p
    np.testing.assert_allclose(markov[1][3], np.eye(6)[3], atol=1e-8)       # ḧ = v_h
    np.testing.assert_allclose(markov[0][4:6], np.eye(6)[4:6], atol=1e-12)  # φ̇, θ̇ = v_g
    np.testing.assert_allclose(markov[0][0:4], 0.0, atol=1e-12)
    np.testing.assert_allclose(markov[1][0:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(markov[2][0:3], 0.0, atol=1e-10)


def test_closed_loop_linearisation_at_hover_is_brunovsky(loop):
    _assert_brunovsky(linearisation.brunovsky_check_at_reference(loop, linearisation.hover_reference()))


def test_brunovsky_form_holds_with_the_scenarios_gimbal_lever_arm_and_gains():
    """The check takes the multicopter side from the scenario: a lever arm and other poles keep the form."""
    resolved = resolve(load_scenario(ROOT / "scenarios" / "loop.yaml", overrides=[
        "multicopter: {camera_lever_arm_m: [0.1, 0.0, -0.2]}", "controller: {heading_poles: [-10, -15]}"]))
    _assert_brunovsky(linearisation.brunovsky_check_at_reference(resolved, linearisation.hover_reference()))
    _assert_brunovsky(linearisation.brunovsky_check(resolved, 3.0))


@pytest.mark.parametrize("time_s", [2.0, 5.0])
def test_scenario_closed_loop_linearisation_is_brunovsky(loop, time_s):
    """The loop's own Diagram (aircraft and extractor inside it) linearised at two times of its flight."""
    result = linearisation.brunovsky_check(loop, time_s)
    assert result.point == f"loop at t = {time_s:g} s"
    _assert_brunovsky(result)


def test_a_frozen_scenario_holds_the_flight_at_that_time(loop):
    """Freezing the loop at 3 s: the aircraft state is its flight's then, the input the pilot's then, and the
    multicopter starts on the camera reference there."""
    frozen = linearisation.frozen_at(loop, 3.0)
    np.testing.assert_allclose(frozen.aircraft_initial_state, fly_aircraft(loop, [3.0])[:, 0], rtol=1e-12)
    np.testing.assert_array_equal(frozen.pilot_input_at(0.0), loop.pilot_input_at(3.0))
    reference = linearisation.scenario_reference(loop, 3.0)
    assert np.linalg.norm(frozen.start.multicopter[POSITION] - reference[REF_POSITION]) < 1e-9


@pytest.mark.parametrize("point", ["hover", "scenario"])
def test_extended_plant_controllability(loop, point):
    reference = linearisation.hover_reference() if point == "hover" else linearisation.scenario_reference(loop, 0.0)
    result = linearisation.controllability_analysis(loop, reference, point)
    assert result.state_dimension == 17 and result.minimal_dimension == 16
    assert result.controllability_rank == 16
    assert result.pbh_rank_min == 16
    if point == "hover":
        assert result.full_coordinates_rank == 16  # at rest the quaternion's norm direction is not reached
    assert result.singular_values[-1] > 1e-6 * result.singular_values[0]


def test_fwemu_analyse_command(tmp_path):
    out = tmp_path / "analysis.json"
    run = subprocess.run([sys.executable, "-m", "fwemu_drake.cli", "analyse", str(ROOT / "scenarios" / "loop.yaml"),
                          "--samples", "10", "--drag-samples", "1", "--json", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "Brunovsky form" in run.stdout and "controllability rank" in run.stdout
    result = json.loads(out.read_text())
    assert result["scenario"] == "loop" and result["linearised_at_s"] == 6.0
    assert result["static_relative_degree"] == [2, 2, 2, 2, 1, 1]
    assert result["extended_relative_degree"] == [4, 4, 4, 2, 1, 1]
    assert result["extended_state_dimension"] == 17
    assert result["static_decoupling_rank"] == 4
    assert result["extended_decoupling_rank"] == 6
    assert result["controllability_rank"] == 16
    assert result["brunovsky_check_passed"] is True
    assert result["rotational_map_determinant"] == "cos(phi_G)"
    assert result["three_axis_relative_degree"] == [4, 4, 4, 2, 1, 1, 1]
    assert result["three_axis_decoupling_rank"] == 7
    assert result["three_axis_decoupling_determinant_max_relative_error"] < 1e-10
    assert result["paper_three_axis_remark"].startswith("refuted as stated")
    assert result["linearised_gimbal"] == "two_axis"
    # With the vehicle's rotor drag (docs/analysis.md): r̂ unchanged, det Δ̂ the closed form, T = 0 regular,
    # T + (e_x − e_z) u_z = 0 singular (a double root: rank 4), at 104 N / 3.87 N/(m/s) = 26.9 m/s at hover.
    assert result["drag_relative_degree"] == [4, 4, 4, 2, 1, 1] and result["drag_decoupling_rank"] == 6
    assert result["drag_decoupling_determinant_max_relative_error"] < 1e-10
    assert result["drag_decoupling_rank_on_singular_set"] == {
        "T = 0": 6, "cos φ_G = 0 (c2 = b3)": 5, "T + (e_xy − e_z) u_z = 0 (drag)": 4}
    assert result["drag_singular_body_velocity_at_hover_m_s"] == pytest.approx(10.6 * 9.81 / (7.95 - 4.08), rel=1e-12)


def test_fwemu_analyse_a_three_axis_scenario(tmp_path):
    """A three-axis scenario is analysed (its linearisations of the two-axis closed loop, said so)."""
    out = tmp_path / "analysis.json"
    run = subprocess.run([sys.executable, "-m", "fwemu_drake.cli", "analyse", "--set", "multicopter: {gimbal: three_axis}",
                          "--drag-samples", "0", "--json", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    result = json.loads(out.read_text())
    assert result["linearised_gimbal"] == "two_axis" and "not linearised" in result["linearised_gimbal_why"]
    assert result["three_axis_relative_degree"] == [4, 4, 4, 2, 1, 1, 1]


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_committed_diagram_matches_the_builder(loop, mode):
    name = DIAGRAM_FILES[mode] + ".dot"
    committed = (ROOT / "diagrams" / name).read_text()
    assert committed == emulation_graphviz(loop, mode), f"diagrams/{name} is stale: run `fwemu diagrams --out diagrams`"
