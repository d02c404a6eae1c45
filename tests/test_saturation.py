"""Saturation that degrades gracefully: the prioritised allocation, the compensator's anti-windup, the
saturation metrics and the full-power loop on the Alta X's rotors."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from conftest import LOOP
from fwemu_drake.models.params import load_multicopter_params
from fwemu_drake.models.rotors import allocation_matrix, prioritised_rotor_thrusts
from fwemu_drake.run.metrics import RECOVERY_ERROR_M, saturation_metrics
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario
from fwemu_drake.systems import DynamicCompensator, RotorActuation
from fwemu_drake.viz.plotting import plot_rotors

ROTORS = load_multicopter_params().rotors
B = allocation_matrix(ROTORS)
B_INVERSE = np.linalg.pinv(B)
F_MIN, F_MAX = ROTORS.min_thrust_N, ROTORS.max_thrust_N


def _allocate(wrench):
    return prioritised_rotor_thrusts(np.asarray(wrench, dtype=float), B_INVERSE, F_MIN, F_MAX)


def test_within_the_limits_the_command_passes_unchanged():
    wrench = np.array([150.0, 5.0, -8.0, 1.0])
    np.testing.assert_allclose(_allocate(wrench), B_INVERSE @ wrench, atol=1e-12)


def _yaw_room(wrench):
    """The yaw torques (N·m) every rotor allows on top of the allocation's roll–pitch and collective parts:
    derived here from the rotors' bounds, independently of the allocation's own yaw step."""
    f_without_yaw = _allocate([*wrench[:3], 0.0])
    column = B_INVERSE[:, 3]
    ends = np.array([(F_MIN - f_without_yaw) / column, (F_MAX - f_without_yaw) / column])
    return ends.min(axis=0).max(), ends.max(axis=0).min()


@pytest.mark.parametrize("yaw_Nm, yaw_fits", [(2.0, True), (10.0, False)])
def test_too_much_collective_gives_way_before_roll_and_pitch(yaw_Nm, yaw_fits):
    """T = 600 N (above 4 × 122 N) with roll and pitch torques: the rotors stay in range, roll and pitch are
    met exactly, the collective drops to what the range allows with them, and yaw comes last: met where it
    fits in the rotors' room that remains (2 N·m: 10 N a rotor at k_Q = 0.05 m), clamped to that room where
    it does not (10 N·m)."""
    wrench = np.array([600.0, 20.0, -15.0, yaw_Nm])
    f = _allocate(wrench)
    assert f.min() >= F_MIN - 1e-12 and f.max() <= F_MAX + 1e-12
    realised = B @ f
    np.testing.assert_allclose(realised[1:3], wrench[1:3], atol=1e-9)
    roll_pitch = B_INVERSE[:, 1:3] @ wrench[1:3]
    assert realised[0] == pytest.approx(4 * (F_MAX - roll_pitch.max()), abs=1e-9)
    low, high = _yaw_room(wrench)
    assert (low <= yaw_Nm <= high) == yaw_fits
    # Met to rounding where it fits; otherwise the room's end, at least 1 N·m short of the command.
    assert realised[3] == pytest.approx(min(yaw_Nm, high), abs=1e-9)
    assert yaw_fits or realised[3] < yaw_Nm - 1.0


def test_roll_and_pitch_beyond_the_range_keep_their_direction():
    """A roll–pitch command whose spread across the rotors exceeds max − min is scaled, its direction kept,
    so that the rotors span exactly [min, max]."""
    wrench = np.array([200.0, 200.0, 100.0, 0.0])
    f = _allocate(wrench)
    assert f.min() == pytest.approx(F_MIN, abs=1e-9) and f.max() == pytest.approx(F_MAX, abs=1e-9)
    realised = B @ f
    assert realised[1] / realised[2] == pytest.approx(2.0, rel=1e-12)
    assert realised[1] < wrench[1]


def test_yaw_gives_way_alone_when_it_is_what_exceeds():
    """A yaw torque beyond the rotors' room: collective, roll and pitch are met; yaw is clamped where a rotor
    reaches its bound."""
    wrench = np.array([200.0, 3.0, 2.0, 40.0])
    f = _allocate(wrench)
    realised = B @ f
    np.testing.assert_allclose(realised[:3], wrench[:3], atol=1e-9)
    assert 0.0 < realised[3] < wrench[3]
    assert min(abs(f.max() - F_MAX), abs(f.min() - F_MIN)) < 1e-9


def test_the_rotor_block_reports_saturation_and_converts_scalars():
    block = RotorActuation(ROTORS, motor_time_constant_s=0.0)
    context = block.CreateDefaultContext()
    for wrench, saturated in ((np.array([150.0, 5.0, -8.0, 1.0]), False), (np.array([600.0, 20.0, -15.0, 2.0]), True)):
        block.get_thrust_input_port().FixValue(context, wrench[:1])
        block.get_torque_input_port().FixValue(context, wrench[1:])
        change = block.get_saturation_output_port().Eval(context).item()
        allocated = block.get_allocated_thrust_output_port().Eval(context).item()
        assert (change > 1e-6) == saturated
        assert allocated == pytest.approx((B @ _allocate(wrench))[0], abs=1e-9)
        if not saturated:
            assert allocated == pytest.approx(wrench[0], abs=1e-12)
    for converted, value in ((block.ToAutoDiffXd(), AutoDiffXd(600.0, np.array([1.0]))),
                             (block.ToSymbolic(), Expression(Variable("T")))):
        c = converted.CreateDefaultContext()
        converted.get_thrust_input_port().FixValue(c, np.array([value]))
        converted.get_torque_input_port().FixValue(c, np.array([20.0, -15.0, 2.0]))
        converted.get_rotor_thrust_output_port().Eval(c)


def test_the_anti_windup_pulls_the_thrust_state_to_the_realised_thrust():
    """``χ̇ = [χ₂ + l₁ (T_r − χ₁), u + l₂ (T_r − χ₁)]``; with ``T_r = χ₁`` it is the plain double integrator."""
    compensator = DynamicCompensator(300.0, 10.0, anti_windup_gains=(40.0, 400.0))
    context = compensator.CreateDefaultContext()
    compensator.get_thrust_second_derivative_input_port().FixValue(context, [5.0])
    compensator.get_realised_thrust_input_port().FixValue(context, [300.0])
    np.testing.assert_allclose(compensator.EvalTimeDerivatives(context).CopyToVector(), [10.0, 5.0])
    compensator.get_realised_thrust_input_port().FixValue(context, [250.0])
    np.testing.assert_allclose(compensator.EvalTimeDerivatives(context).CopyToVector(),
                               [10.0 - 40.0 * 50.0, 5.0 - 400.0 * 50.0])
    assert DynamicCompensator(300.0).get_realised_thrust_input_port() is None


def test_the_saturation_metrics_time_the_saturation_and_the_recovery():
    """Saturated on [2, 3) s with 1 m of error, then ``e = 10 mm · exp(−(t − 3 s)/1 s)``: below 1 mm from
    3 + ln 10 = 5.303 s on, so the recovery takes 2.31 s on the 10 ms grid."""
    t = np.round(np.arange(0.0, 10.0 + 1e-9, 0.01), 10)
    saturation = np.where((t >= 2.0) & (t < 3.0), 5.0, 0.0)
    error = np.where(t < 2.0, 1e-7, np.where(t < 3.0, 1.0, 1e-2 * np.exp(-(t - 3.0))))
    metrics = saturation_metrics(t, saturation, error, 0.01)
    assert metrics["rotor_saturation_time_s"] == pytest.approx(1.0, abs=1e-9)
    assert metrics["rotor_saturation_first_s"] == 2.0 and metrics["rotor_saturation_end_s"] == 3.0
    assert metrics["camera_position_error_max_during_saturation_m"] == 1.0
    assert metrics["camera_position_error_max_after_saturation_m"] == pytest.approx(1e-2)
    assert metrics["saturation_recovery_time_s"] == pytest.approx(np.ceil(np.log(10.0) * 100) / 100, abs=1e-9)
    assert error[np.searchsorted(t, 3.0 + metrics["saturation_recovery_time_s"])] < RECOVERY_ERROR_M
    # Saturated to the end: nothing after it, no recovery; never saturated: no times at all.
    ends = saturation_metrics(t, np.where(t >= 8.0, 1.0, 0.0), error, 0.01)
    assert ends["rotor_saturation_end_s"] is None and ends["saturation_recovery_time_s"] is None
    assert saturation_metrics(t, np.zeros_like(t), error, 0.01)["rotor_saturation_time_s"] == 0.0


@pytest.mark.slow
def test_the_full_power_loop_on_the_rotors_saturates_and_completes():
    """The shipped loop on the Alta X's rotors without motor lag: exact until the rotors first saturate (at the
    loop's bottom, where it asks 168 N a rotor against 122 N), within the rotors' range always, and it
    completes with its saturation in the metrics."""
    result = simulate(load_scenario(LOOP, overrides=["multicopter: {actuation: rotors, motor_time_constant_s: 0}"]))
    assert result.stop_reason is None
    m = result.metrics
    first = m["rotor_saturation_first_s"]
    assert 10.0 < first < 11.0 and 0.5 < m["rotor_saturation_time_s"] <= 12.0 - first + 0.01
    before = result.log.t < first
    assert result.log.camera_position_error_m()[before].max() <= 1e-6
    low, high = m["rotor_thrust_range_N"]
    assert low >= -1e-9 and high <= ROTORS.max_thrust_N + 1e-9
    assert m["camera_position_error_max_during_saturation_m"] == m["camera_position_error_max_m"] > 1e-3
    figure = plot_rotors(result.log, result.resolved.multicopter)
    assert len(figure.axes[0].lines) == ROTORS.count + 2  # the rotors, and the two limits
    plt.close(figure)
