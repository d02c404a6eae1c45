"""The PX4 cascade baseline (``models.px4_cascade``, ``controller.law: px4_cascade``): its loops against
derived values, its start, its block, and flown in the DFL law's place, continuous and sampled."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from conftest import SCENARIOS
from fwemu_drake.layouts import (
    COMPENSATOR_THRUST,
    COMPENSATOR_THRUST_RATE,
    PX4_CASCADE_STATE_SIZE,
    PX4_RATE_INTEGRAL,
    PX4_VELOCITY_INTEGRAL,
    PX4_YAW_TORQUE,
    AXES_ROTATION,
    REF_ACCELERATION,
)
from fwemu_drake.models.dfl import aircraft_camera_axes
from fwemu_drake.models.px4_cascade import (
    X500_ANGULAR_ACCELERATION_PER_UNIT_TORQUE,
    Px4Gains,
    _thrust_axis_and_collective,
    attitude_setpoint,
    px4_cascade,
    px4_cascade_start,
    px4_gains_for,
    rate_setpoint,
    yaw_setpoint,
)
from fwemu_drake.numerics.rotation import quaternion_about_x, rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import aircraft_reference_data, fly_aircraft
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError
from fwemu_drake.systems import Px4CascadeController

TURN = SCENARIOS / "reachable" / "coordinated_turn.yaml"
LEVEL = SCENARIOS / "reachable" / "level_flight.yaml"


def _references(path, times):
    resolved = resolve(load_scenario(path))
    states = fly_aircraft(resolved, np.asarray(times))
    references, _, _ = aircraft_reference_data(resolved, states, resolved.pilot.values(np.asarray(times)),
                                               np.asarray(times))
    return resolved, references


def test_a_unit_of_normalised_torque_is_the_x500s_angular_acceleration():
    """PX4's x500 (2 kg, rotors of 8.55 N at (±0.174, ±0.174) m, k_Q 0.016 m, J 0.0217/0.0217/0.04 kg·m²):
    ``4 √½ f_max d / J`` in roll and pitch, ``4 f_max k_Q / J_z`` in yaw, to 1e-12."""
    f_max = 8.54858e-6 * 1000.0 ** 2
    roll = 4.0 * math.sqrt(0.5) * f_max * 0.174 / 0.02166666666666667
    assert X500_ANGULAR_ACCELERATION_PER_UNIT_TORQUE == pytest.approx((roll, roll, 4.0 * f_max * 0.016 / 0.04),
                                                                      rel=1e-12)
    assert roll == pytest.approx(194.1, abs=0.1)


def test_the_attitude_law_is_pxs_p_on_the_reduced_attitude_with_the_yaw_weighted():
    """From level, a setpoint rolled 0.02 rad asks ``MC_ROLL_P · 2 sin(0.01)`` about x; one yawed 0.02 rad asks
    ``(MC_YAW_P / w) · 2 sin(w · 0.01)`` about z (w = MC_YAW_WEIGHT, 0.4); the yaw rate's feedforward adds
    along W's z in the body; each axis is held to its rate limit. To 1e-12."""
    gains, level = Px4Gains(), np.array([1.0, 0.0, 0.0, 0.0])
    rolled = rate_setpoint(level, quaternion_about_x(0.02), 0.0, gains)
    np.testing.assert_allclose(rolled, [6.5 * 2.0 * math.sin(0.01), 0.0, 0.0], atol=1e-12)
    yawed = np.array([math.cos(0.01), 0.0, 0.0, math.sin(0.01)])
    np.testing.assert_allclose(rate_setpoint(level, yawed, 0.0, gains),
                               [0.0, 0.0, 2.8 / 0.4 * 2.0 * math.sin(0.4 * 0.01)], atol=1e-12)
    tilted = quaternion_about_x(0.3)
    feedforward = rate_setpoint(tilted, tilted, 0.5, gains)
    np.testing.assert_allclose(feedforward, rotation_matrix_from_quaternion(tilted).T @ [0.0, 0.0, 0.5], atol=1e-12)
    far = rate_setpoint(level, quaternion_about_x(1.5), 0.0, gains)
    assert far[0] == pytest.approx(math.radians(220.0), rel=1e-12)


def test_the_thrust_is_the_decoupled_mapping_within_the_tilt_and_thrust_limits():
    """``a_sp = (a_x, 0, a_z)``: the thrust axis ``normalize(a_x, 0, g)`` and the collective
    ``m (g + a_z) √(a_x² + g²) / g``; past the tilt limit the axis sits on it and the collective is
    ``m (g + a_z) / cos θ_max``; below ``MPC_THR_MIN`` of the rotors' total it is held there. To 1e-12."""
    params = resolve(load_scenario(LEVEL)).multicopter
    m, g = params.mass_kg, params.gravity_m_s2
    gains = Px4Gains()
    axis, collective, _ = _thrust_axis_and_collective(np.array([3.0, 0.0, 1.0]), params, gains)
    np.testing.assert_allclose(axis, np.array([3.0, 0.0, g]) / math.hypot(3.0, g), atol=1e-15)
    assert collective == pytest.approx(m * (g + 1.0) * math.hypot(3.0, g) / g, rel=1e-12)
    axis, collective, _ = _thrust_axis_and_collective(np.array([30.0, 0.0, 1.0]), params, gains)
    assert math.degrees(math.acos(axis[2])) == pytest.approx(45.0, rel=1e-12)
    assert collective == pytest.approx(m * (g + 1.0) / math.cos(math.radians(45.0)), rel=1e-12)
    _, collective, gradient = _thrust_axis_and_collective(np.array([0.0, 0.0, -g]), params, gains)
    total = params.rotors.count * params.rotors.max_thrust_N
    assert collective == pytest.approx(0.12 * total, rel=1e-12) and not gradient.any()
    configured = px4_gains_for(params)
    assert configured.tilt_max_deg == 89.0 and configured.rate_max_deg_s == (220.0, 220.0, 200.0)


def test_the_yaw_setpoint_puts_the_cameras_y_axis_where_the_two_axis_gimbal_holds_it():
    """At 5 times of the X8's turn, PX4's attitude setpoint from the reference's thrust axis and the yaw
    setpoint has its x axis normal to the camera's y axis (1e-12), on the start's branch; the yaw rate is the
    yaw's derivative (central differences over ±1 ms, to 1e-5 rad/s)."""
    times = np.array([0.5, 2.0, 4.0, 6.0, 9.0])
    h = 1e-3
    resolved, references = _references(TURN, np.sort(np.concatenate([times - h, times, times + h])))
    g = resolved.multicopter.gravity_m_s2
    for k in range(len(times)):
        before, now, after = references[:, 3 * k], references[:, 3 * k + 1], references[:, 3 * k + 2]
        c2 = np.asarray(aircraft_camera_axes(now)[AXES_ROTATION], dtype=float).reshape(3, 3)[:, 1]
        a = now[REF_ACCELERATION]
        axis = np.array([a[0], a[1], g]) / np.linalg.norm([a[0], a[1], g])
        yaw, yaw_rate = yaw_setpoint(now, g)
        R_sp = attitude_setpoint(axis, yaw)
        assert abs(R_sp[:, 0] @ c2) < 1e-12
        assert R_sp[:, 0] @ np.cross(c2, axis) > 0.0
        difference = (np.unwrap([yaw_setpoint(before, g)[0], yaw_setpoint(after, g)[0]]) @ [-1.0, 1.0]) / (2 * h)
        assert yaw_rate == pytest.approx(difference, abs=1e-5)


def test_its_start_settles_its_integrals_in_the_starts_steady_flight():
    """On the X8's level flight with the Alta X's drag, started settled (``thrust_N`` the start's): the velocity
    integral holds the drag's acceleration, the thrust is the start's to 1e-12 relative, the state's rate and
    the torque are zero (1e-9); without ``thrust_N`` the integrals are zero."""
    resolved, references = _references(LEVEL, [0.0])
    start, params = resolved.start, resolved.multicopter
    settled = px4_cascade_start(start.multicopter, references[:, 0], params, px4_gains_for(params),
                                start.heading_sign, float(start.compensator[0]))
    thrust, torque, _, _, rate = px4_cascade(start.multicopter, references[:, 0], settled, params,
                                              px4_gains_for(params), start.heading_sign)
    assert thrust == pytest.approx(start.compensator[0], rel=1e-12)
    assert np.linalg.norm(settled[PX4_VELOCITY_INTEGRAL]) > 1.0  # the drag: m/s² it does not model
    np.testing.assert_allclose(rate, np.zeros(PX4_CASCADE_STATE_SIZE), atol=1e-9)
    np.testing.assert_allclose(torque, np.zeros(3), atol=1e-9)
    fresh = px4_cascade_start(start.multicopter, references[:, 0], params)
    assert not fresh[PX4_VELOCITY_INTEGRAL].any() and not fresh[PX4_RATE_INTEGRAL].any()
    assert fresh[PX4_YAW_TORQUE] == pytest.approx(0.0, abs=1e-9)


def test_the_block_gives_the_laws_commands_and_state_rate():
    """``Px4CascadeController`` fed the turn's reference and start: its outputs and derivatives are
    :func:`px4_cascade` 's at the state its start sets, bit for bit."""
    resolved, references = _references(TURN, [0.0])
    start = resolved.start
    builder = DiagramBuilder()
    block = builder.AddSystem(Px4CascadeController(resolved.multicopter, None, start.heading_sign,
                                                   float(start.compensator[0])))
    for value, port in ((references[:, 0], block.get_reference_input_port()),
                        (start.multicopter, block.get_multicopter_state_input_port())):
        builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), port)
    diagram = builder.Build()
    context = block.GetMyMutableContextFromRoot(diagram.CreateDefaultContext())
    block.set_start(context)
    x_c = context.get_continuous_state_vector().CopyToVector()
    thrust, torque, gimbal_rate, thrust_rate, rate = px4_cascade(
        start.multicopter, references[:, 0], x_c, resolved.multicopter, Px4Gains(), start.heading_sign)
    assert np.array_equal(block.get_thrust_state_output_port().Eval(context), [thrust, thrust_rate])
    assert np.array_equal(block.get_torque_output_port().Eval(context), torque)
    assert np.array_equal(block.get_gimbal_rate_output_port().Eval(context), gimbal_rate)
    assert np.array_equal(block.EvalTimeDerivatives(context).CopyToVector(), rate)


def test_flown_settled_in_steady_flight_it_holds_the_reference_with_the_drag_it_does_not_model():
    """``controller.law: px4_cascade`` on the X8's level flight (Alta X, drag, rotors with their 50 ms lag),
    2 s: its settled integral holds the drag, so it stays on the reference to the integrator's error (1e-9 m);
    in the turn that follows the entry, the drag turns with the heading and its integral lags: more than 1 m
    in 3 s."""
    level = simulate(load_scenario(LEVEL, overrides=["duration_s: 2.0", "controller: {law: px4_cascade}"]))
    assert level.metrics["camera_position_error_max_m"] < 1e-9
    turn = simulate(load_scenario(TURN, overrides=["duration_s: 3.0", "controller: {law: px4_cascade}"]))
    assert turn.metrics["camera_position_error_max_m"] > 1.0


def test_its_logged_thrust_rate_is_the_thrusts_derivative_without_drag():
    """Without drag and with ideal actuation its model's ``ḟ`` is the plant's: the logged thrust rate matches
    the logged thrust's central differences to 1 % of its range over the X8's turn entry."""
    run = simulate(load_scenario(TURN, overrides=["duration_s: 2.5", "log_period_s: 0.002",
                                                  "controller: {law: px4_cascade}",
                                                  "multicopter: {drag: none, actuation: ideal}"]))
    t, chi = run.log.t, run.log["compensator_state"]
    difference = np.gradient(chi[COMPENSATOR_THRUST], t)
    scale = np.ptp(chi[COMPENSATOR_THRUST_RATE])
    assert scale > 1.0
    np.testing.assert_allclose(chi[COMPENSATOR_THRUST_RATE, 5:-5], difference[5:-5], atol=0.01 * scale)


def test_sampled_at_250_hz_its_commands_are_held_from_tick_to_tick():
    """With ``controller.rate_hz: 250`` the torque the vehicle receives (the log's, at 1 ms) changes only at
    the 4 ms ticks, and the run stays within 5 cm of the continuous one; a latency is refused by name."""
    overrides = ["duration_s: 1.0", "log_period_s: 0.001", "multicopter: {drag: none, actuation: ideal}"]
    continuous = simulate(load_scenario(TURN, overrides=overrides + ["controller: {law: px4_cascade}"]))
    sampled = simulate(load_scenario(TURN, overrides=overrides + ["controller: {law: px4_cascade, rate_hz: 250}"]))
    torque, t = sampled.log["torque"], sampled.log.t
    changes = t[1:][np.any(np.diff(torque, axis=1) != 0.0, axis=0)]
    # A log sample at a tick's time is taken before the tick's update: each change shows 1 ms after its tick.
    ticks = np.round((changes - 0.001) / 0.004)
    np.testing.assert_allclose(changes - 0.001, ticks * 0.004, atol=1e-9)
    assert len(changes) > 100
    gap = np.linalg.norm(sampled.log["camera_pose"][0:3] - continuous.log["camera_pose"][0:3], axis=0)
    assert gap.max() < 0.05
    with pytest.raises(ParameterError, match="'controller.law: px4_cascade' reads the state without"):
        simulate(load_scenario(TURN, overrides=["controller: {law: px4_cascade, rate_hz: 250, latency_s: 0.004}"]))


def test_what_the_baselines_do_not_cover_is_refused_by_name():
    """The three-axis gimbal, the estimator and fast mode are refused before any simulation, naming the field."""
    for override, field in (("multicopter: {gimbal: three_axis}", "multicopter.gimbal"),
                            ("multicopter: {sensing: {mode: estimated}}", "multicopter.sensing.mode"),
                            ("simulation_mode: fast", "simulation_mode")):
        with pytest.raises((ParameterError, SimulationStopped, ValueError), match=field):
            simulate(load_scenario(TURN, overrides=["controller: {law: px4_cascade}", override]))
