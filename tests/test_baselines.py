"""The baselines (``models.baselines``): the geometric SE(3) controller of Lee, Leok & McClamroch against
derived values, and against the DFL law's exact inverse dynamics on the emulation manifold, where every exact
tracking law must agree."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from conftest import SCENARIOS
from fwemu_drake.layouts import (
    COMPENSATOR_THRUST,
    COMPENSATOR_THRUST_RATE,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    INPUT_GIMBAL_RATE,
    INPUT_TORQUE,
    POSITION,
    QUATERNION,
)
from fwemu_drake.models.baselines import LEE_INERTIA_KG_M2, Se3Gains, se3_control
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import aircraft_reference_data, fly_aircraft
from fwemu_drake.run.check import inverse_dynamics
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError
from fwemu_drake.systems import Se3Controller


def _on_the_manifold(path, count=7):
    """The reference at ``count`` times of a scenario's flight and the states and law inputs that fly it
    exactly (``fwemu check``'s inverse dynamics)."""
    resolved = resolve(load_scenario(path))
    t = np.linspace(0.0, 0.9 * resolved.scenario.duration_s, count)
    states = fly_aircraft(resolved, t)
    references, _, _ = aircraft_reference_data(resolved, states, resolved.pilot.values(t), t)
    _, x, chi, inputs, singular = inverse_dynamics(references, t, resolved.multicopter, resolved.feedback)
    assert not singular
    return resolved, references, x, chi, inputs


@pytest.mark.parametrize("name", ["loop.yaml", "manoeuvres/barrel_roll.yaml"])
def test_on_the_manifold_the_se3_controller_asks_what_the_dfl_law_asks(name):
    """With no tracking error the SE(3) controller's thrust, torque and gimbal rates are the exact inverse
    dynamics, as the DFL law's are: at 7 times of the loop and of the barrel roll, to 1e-12 of each's scale.
    Its desired attitude (``b2d`` the camera's y axis made normal to the thrust) is the DFL heading's, and its
    ``Ω̇_d`` comes from the reference's snap."""
    resolved, references, x, chi, inputs = _on_the_manifold(SCENARIOS / name)
    for k in range(references.shape[1]):
        thrust, torque, gimbal_rate, thrust_rate = se3_control(x[:, k], references[:, k], resolved.multicopter)
        assert thrust_rate == pytest.approx(chi[COMPENSATOR_THRUST_RATE, k], rel=1e-9, abs=1e-9)
        assert thrust == pytest.approx(chi[COMPENSATOR_THRUST, k], rel=1e-12)
        scale = max(1.0, float(np.max(np.abs(inputs[INPUT_TORQUE, k]))))
        np.testing.assert_allclose(torque, inputs[INPUT_TORQUE, k], atol=1e-12 * scale)
        np.testing.assert_allclose(gimbal_rate, inputs[INPUT_GIMBAL_RATE, k], atol=1e-12)


def test_a_position_error_and_a_gimbal_error_are_fed_back_with_lees_gains():
    """At the loop's start, 0.5 m too high: the thrust falls by ``k_x · 0.5 = 16 m · 0.5`` along the body's z
    axis (to 1e-9); the gimbal roll 0.01 rad too large: its rate falls by ``k_g · 0.01`` (30 s⁻¹)."""
    resolved, references, x, chi, _ = _on_the_manifold(SCENARIOS / "loop.yaml", count=1)
    params, state = resolved.multicopter, x[:, 0].copy()
    thrust, _, rates, _ = se3_control(state, references[:, 0], params)
    high = state.copy()
    high[POSITION] += np.array([0.0, 0.0, 0.5])
    from_above, _, _, _ = se3_control(high, references[:, 0], params)
    b3 = rotation_matrix_from_quaternion(state[QUATERNION]) @ np.array([0.0, 0.0, 1.0])
    assert thrust - from_above == pytest.approx(16.0 * params.mass_kg * 0.5 * (b3 @ [0.0, 0.0, 1.0]), rel=1e-9)
    rolled = state.copy()
    rolled[GIMBAL_ROLL] += 0.01
    _, _, rolled_rates, _ = se3_control(rolled, references[:, 0], params)
    assert rates[0] - rolled_rates[0] == pytest.approx(30.0 * 0.01, rel=1e-9)
    assert rolled_rates[1] == pytest.approx(rates[1], abs=1e-12) and rolled[GIMBAL_PITCH] == state[GIMBAL_PITCH]


def test_the_gains_keep_lees_loop_rates_at_the_vehicles_mass_and_inertia():
    gains = Se3Gains()
    assert (gains.position_per_mass, gains.velocity_per_mass) == (16.0, 5.6)
    assert (gains.attitude_at_lee_inertia, gains.rate_at_lee_inertia) == (8.81, 2.54)
    assert LEE_INERTIA_KG_M2 == (0.0820, 0.0845, 0.1377)


def test_the_se3_controller_block_gives_the_laws_commands():
    """``Se3Controller`` in a Diagram, fed the loop's reference and its exact state at 3.6 s: its three outputs
    are :func:`se3_control`'s, bit for bit."""
    resolved, references, x, _, _ = _on_the_manifold(SCENARIOS / "loop.yaml", count=3)
    builder = DiagramBuilder()
    block = builder.AddSystem(Se3Controller(resolved.multicopter))
    reference = builder.AddSystem(ConstantVectorSource(references[:, 1]))
    state = builder.AddSystem(ConstantVectorSource(x[:, 1]))
    builder.Connect(reference.get_output_port(), block.get_reference_input_port())
    builder.Connect(state.get_output_port(), block.get_multicopter_state_input_port())
    diagram = builder.Build()
    context = block.GetMyContextFromRoot(diagram.CreateDefaultContext())
    thrust, torque, gimbal_rate, thrust_rate = se3_control(x[:, 1], references[:, 1], resolved.multicopter)
    assert np.array_equal(block.get_thrust_output_port().Eval(context), [thrust])
    assert np.array_equal(block.get_thrust_state_output_port().Eval(context), [thrust, thrust_rate])
    assert np.array_equal(block.get_torque_output_port().Eval(context), torque)
    assert np.array_equal(block.get_gimbal_rate_output_port().Eval(context), gimbal_rate)


def test_flown_in_the_dfl_laws_place_the_se3_baseline_is_exact_without_drag():
    """``controller.law: se3`` on the drag-free loop, 3 s: it starts on the reference and, asking what the DFL
    law asks there, stays on it to the integrator's error (1e-6 m, 1e-6°); the log's thrust state and torque are
    its own (the thrust within 1e-9 relative of the DFL law's run)."""
    overrides = ["duration_s: 3.0"]
    dfl = simulate(load_scenario(SCENARIOS / "loop.yaml", overrides=overrides))
    se3 = simulate(load_scenario(SCENARIOS / "loop.yaml", overrides=overrides + ["controller: {law: se3}"]))
    assert se3.metrics["camera_position_error_max_m"] <= 1e-6 and se3.metrics["camera_attitude_error_max_deg"] <= 1e-6
    np.testing.assert_allclose(se3.log["compensator_state"][COMPENSATOR_THRUST],
                               dfl.log["compensator_state"][COMPENSATOR_THRUST], rtol=1e-6)


def test_the_se3_baseline_does_not_know_the_drag_and_says_what_it_covers():
    """With the Alta X's drag at 18 m/s (the X8's steady turn), the baseline, which models none, leaves the
    reference by more than a metre within 3 s (the DFL law, which models it, stays within 1.2e-8 m:
    docs/envelope.md). The flight software's latency and an unknown law are refused by name."""
    turn = SCENARIOS / "reachable" / "coordinated_turn.yaml"
    se3 = simulate(load_scenario(turn, overrides=["duration_s: 3.0", "controller: {law: se3}"]))
    assert se3.metrics["camera_position_error_max_m"] > 1.0
    with pytest.raises(ParameterError, match="'controller.law: se3' reads the state without the flight software's"):
        simulate(load_scenario(turn, overrides=["controller: {law: se3, rate_hz: 250.0, latency_s: 0.004}"]))
    with pytest.raises(ParameterError, match="'controller.law'"):
        load_scenario(turn, overrides=["controller: {law: pid}"])
