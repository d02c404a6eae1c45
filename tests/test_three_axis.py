"""The three-axis gimbal: the third joint's kinematics, the redundancy planner's flow and the derivatives of
its virtual camera, and exact emulation with it (the loop, and the knife edge the two-axis gimbal cannot fly)."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from conftest import LOOP, SCENARIOS, random_aircraft_control, random_aircraft_state
from fwemu_drake.layouts import (
    CAMERA_QUATERNION,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    QUATERNION,
    REF_ANGULAR_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_POSITION_DERIVATIVES,
    REF_QUATERNION,
    TWO_AXIS_STATE,
)
from fwemu_drake.models.camera_reference import camera_reference
from fwemu_drake.models.multicopter import camera_pose
from fwemu_drake.models.params import ParameterError
from fwemu_drake.models.redundancy import (
    camera_roll_rate,
    initial_camera_roll,
    specific_force_in_camera,
    virtual_reference,
)
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.simulate import check_supported, simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import CameraRollPlanner, FixedWingPlant, PilotSchedule, ReferenceCameraExtractor

THREE_AXIS = ["multicopter: {gimbal: three_axis}"]
G = 9.81


def _rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_the_camera_rolls_about_its_optical_axis_after_the_pitch():
    """``camera_pose`` of a 16-state: ``R_WC = R_WM Rx(φ_G) Ry(θ_G) Rx(γ_G)`` (to 1e-14); of a 15-state the
    two-axis pose."""
    rng = np.random.default_rng(5)
    x = rng.normal(size=16)
    x[QUATERNION] /= np.linalg.norm(x[QUATERNION])
    expected = (rotation_matrix_from_quaternion(x[QUATERNION]) @ _rx(x[GIMBAL_ROLL]) @ _ry(x[GIMBAL_PITCH])
                @ _rx(x[GIMBAL_CAMERA_ROLL]))
    got = rotation_matrix_from_quaternion(camera_pose(x, np.zeros(3))[CAMERA_QUATERNION])
    np.testing.assert_allclose(got, expected, atol=1e-14)
    two_axis = rotation_matrix_from_quaternion(camera_pose(x[TWO_AXIS_STATE], np.zeros(3))[CAMERA_QUATERNION])
    np.testing.assert_allclose(two_axis, expected @ _rx(-x[GIMBAL_CAMERA_ROLL]), atol=1e-14)


def test_the_planner_starts_at_zero_virtual_roll_and_descends_toward_it(edge540_constants):
    """At ``γ*(0)`` the virtual camera's y axis is orthogonal to the specific force (``σ2 = 0``) and the flow
    is zero; a small offset ``δ`` decays at ``k σ3²`` (the flow's linearisation, to 1e-4 relative)."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        reference = camera_reference(random_aircraft_state(rng), random_aircraft_control(rng), rng.normal(size=3),
                                     edge540_constants, np.array([1.0, 0.0, 0.3]))
        roll = initial_camera_roll(reference, G)
        s, _ = specific_force_in_camera(reference, G)
        sigma2 = np.cos(roll) * s[1] - np.sin(roll) * s[2]
        sigma3 = np.sin(roll) * s[1] + np.cos(roll) * s[2]
        assert abs(sigma2) < 1e-12 and sigma3 >= 0.0
        assert abs(camera_roll_rate(roll, reference, G, 20.0)) < 1e-12
        delta = 1e-6
        np.testing.assert_allclose(camera_roll_rate(roll + delta, reference, G, 20.0), -20.0 * sigma3**2 * delta,
                                   rtol=1e-4, atol=1e-15)


def test_the_virtual_cameras_rates_are_the_derivatives_of_its_attitude():
    """Along a flight through a raised-cosine aileron input (the planner's ``γ*`` turning), fourth-order
    central differences of the logged virtual camera give its ``ω_P`` and ``ω̇_P``, and of ``γ*`` its ``γ̇*``
    (RK5 at 1e-12, 1 ms log; to 1e-6 rad/s and 1e-5 rad/s², against rates of ~1 rad/s and ~5 rad/s²)."""
    resolved = resolve(load_scenario(SCENARIOS / "manoeuvres" / "knife_edge.yaml", overrides=THREE_AXIS))
    builder = DiagramBuilder()
    pilot = builder.AddSystem(PilotSchedule(resolved.pilot))
    wind = builder.AddSystem(ConstantVectorSource(resolved.wind_W))
    aircraft = builder.AddSystem(FixedWingPlant(resolved.aircraft, default_state=resolved.aircraft_initial_state))
    extractor = builder.AddSystem(ReferenceCameraExtractor(resolved.aircraft, resolved.aircraft_camera_lever_arm_m))
    planner = builder.AddSystem(CameraRollPlanner(G, 20.0, resolved.start.planned_camera_roll))
    builder.Connect(pilot.get_aircraft_control_output_port(), aircraft.get_control_input_port())
    builder.Connect(pilot.get_aircraft_control_output_port(), extractor.get_aircraft_control_input_port())
    builder.Connect(wind.get_output_port(), aircraft.get_wind_velocity_input_port())
    builder.Connect(wind.get_output_port(), extractor.get_wind_velocity_input_port())
    builder.Connect(aircraft.get_state_output_port(), extractor.get_aircraft_state_input_port())
    builder.Connect(extractor.get_reference_output_port(), planner.get_reference_input_port())
    h = 1e-3
    virtual_log = LogVectorOutput(planner.get_virtual_reference_output_port(), builder, h)
    target_log = LogVectorOutput(planner.get_camera_roll_target_output_port(), builder, h)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-12, max_step_size=h),
                         simulator)
    simulator.AdvanceTo(2.5)  # the roll into the knife edge
    context = simulator.get_context()
    virtual, target = virtual_log.FindLog(context).data(), target_log.FindLog(context).data()
    R = rotation_matrix_from_quaternion(virtual[REF_QUATERNION])  # (3, 3, k)
    k = np.arange(1140, 2430)  # between the pilot's breaks at 1.12 s and 2.45 s

    def rate(values):  # the fourth-order central difference at the samples k, along the last axis
        return (values[..., k - 2] - 8 * values[..., k - 1] + 8 * values[..., k + 1] - values[..., k + 2]) / (12 * h)

    R_dot = rate(R)
    omega_hat = np.einsum("jik,jlk->ilk", R[:, :, k], R_dot)  # R_WPᵀ Ṙ_WP
    omega = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
    np.testing.assert_allclose(omega, virtual[REF_ANGULAR_VELOCITY][:, k], atol=1e-6)
    np.testing.assert_allclose(rate(virtual[REF_ANGULAR_VELOCITY]), virtual[REF_ANGULAR_ACCELERATION][:, k], atol=1e-5)
    np.testing.assert_allclose(rate(target[0]), target[1, k], atol=1e-6)
    assert np.ptp(target[0, k]) > 1.0  # the planner turned γ* by more than 1 rad here


def test_the_virtual_reference_keeps_the_position_and_turns_the_attitude_by_the_planned_roll(edge540_constants):
    """``v_MP``: the position derivatives unchanged, ``R_WP = R_WA Rx(−γ*)`` (to 1e-14)."""
    rng = np.random.default_rng(3)
    reference = camera_reference(random_aircraft_state(rng), random_aircraft_control(rng), rng.normal(size=3),
                                 edge540_constants, np.array([1.0, 0.0, 0.3]))
    virtual, _ = virtual_reference(0.7, reference, G, 20.0)
    np.testing.assert_array_equal(virtual[REF_POSITION_DERIVATIVES], reference[REF_POSITION_DERIVATIVES])
    np.testing.assert_allclose(rotation_matrix_from_quaternion(virtual[REF_QUATERNION]),
                               rotation_matrix_from_quaternion(reference[REF_QUATERNION]) @ _rx(-0.7), atol=1e-14)


@pytest.mark.slow
def test_the_loop_is_emulated_exactly_with_the_three_axis_gimbal():
    """The paper's loop (RK3 at 5 ms): camera errors within 1e-6 m and 1e-5°, as with the two-axis gimbal."""
    metrics = simulate(load_scenario(LOOP, overrides=THREE_AXIS)).metrics
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-5
    assert len(metrics["gimbal_camera_roll_range_deg"]) == 2


def test_fast_mode_refuses_the_three_axis_gimbal_by_name():
    with pytest.raises(ParameterError, match="'multicopter.gimbal: three_axis' runs in python mode only"):
        check_supported(resolve(load_scenario(LOOP, overrides=[*THREE_AXIS, "simulation_mode: fast"])))
    with pytest.raises(ParameterError, match="'multicopter.gimbal' must be one of"):
        load_scenario(LOOP, overrides=["multicopter: {gimbal: four_axis}"])
