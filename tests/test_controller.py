"""DFL controller: linearisation exactness, start on the reference, decoupling, gains."""

import numpy as np
import pytest

from conftest import LEVER as LEVER_A
from conftest import to_floats
from fwemu_drake.layouts import (
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    COMPENSATOR_THRUST,
    COMPENSATOR_THRUST_RATE,
    INPUT_GIMBAL_RATE,
    INPUT_THRUST_ACCEL,
    INPUT_TORQUE,
    QUATERNION,
    REF_ACCELERATION,
    REF_POSITION,
    REF_QUATERNION,
    REF_SNAP,
    V_SNAP,
)
from fwemu_drake.models.camera_reference import camera_reference
from fwemu_drake.models.dfl import (
    ControllerGains,
    aircraft_camera_axes,
    dfl_control,
    dfl_intermediates,
    dfl_outputs,
    feedback_coefficients,
    feedback_coefficients_of,
)
from fwemu_drake.models.start import initial_state_on_reference
from fwemu_drake.models.fixed_wing import fixed_wing_state_derivative
from fwemu_drake.models.multicopter import camera_pose, multicopter_state_derivative
from fwemu_drake.models.params import ParameterError
from fwemu_drake.numerics.jets import jets_from_coefficients, taylor_coefficients_of_flow
from fwemu_drake.numerics.rotation import (
    gimbal_rotation,
    matTvec,
    matvec,
    rotation_angle_between_deg,
    rotation_matrix_from_quaternion,
)
from fwemu_drake.systems import DflController


def _random_unit(rng, n=4):
    q = rng.normal(size=n)
    return q / np.linalg.norm(q)


def _random_aircraft(rng):
    x = np.concatenate([rng.normal(size=3) * 100, _random_unit(rng), [45 + 10 * rng.random(), rng.normal(), rng.normal()],
                        rng.normal(size=3) * 0.5])
    u = np.array([500 + 1500 * rng.random(), 0.1 * rng.normal(), -0.1 - 0.1 * rng.random(), 0.05 * rng.normal()])
    return x, u


def _random_multicopter(rng):
    x = np.concatenate([rng.normal(size=3) * 10, _random_unit(rng), rng.normal(size=3) * 5, rng.normal(size=3),
                        rng.uniform(-1.0, 1.0, size=2)])
    chi = np.array([50 + 300 * rng.random(), 100 * rng.normal()])
    return x, chi


def _extended_flow(u_hat, params):
    """Vector field of the extended system [x_M, χ] with û held constant."""

    def flow(X):
        x_M, chi = X[:15], X[15:17]
        xdot = multicopter_state_derivative(x_M, chi[COMPENSATOR_THRUST], u_hat[INPUT_TORQUE], u_hat[INPUT_GIMBAL_RATE], params)
        return np.concatenate([xdot, [chi[COMPENSATOR_THRUST_RATE], u_hat[INPUT_THRUST_ACCEL] + 0.0 * chi[COMPENSATOR_THRUST]]])

    return flow


def test_output_derivatives_of_order_r_equal_the_commanded_v(edge540_constants, alta_x):
    """Relative degrees [4, 4, 4, 2, 1, 1]: p⁽⁴⁾, ḧ, φ̇, θ̇ of the extended plant under û equal v (≤ 1e-8 rel)."""
    rng = np.random.default_rng(7)
    coefficients = feedback_coefficients_of(ControllerGains())
    for _ in range(50):
        x_A, u_A = _random_aircraft(rng)
        reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
        x_M, chi = _random_multicopter(rng)
        u_hat, v, _ = dfl_control(x_M, chi, reference, alta_x, coefficients, np.zeros(3))
        rows = taylor_coefficients_of_flow(_extended_flow(u_hat, alta_x), np.concatenate([x_M, chi]), 4)
        multicopter = jets_from_coefficients(rows)
        aircraft = jets_from_coefficients(taylor_coefficients_of_flow(
            lambda x: fixed_wing_state_derivative(x, u_A, np.zeros(3), edge540_constants), x_A, 2))
        snap = np.array([24.0 * multicopter[i].c[4] for i in range(3)])
        b1 = rotation_matrix_from_quaternion(jets_from_coefficients([row[:3] for row in rows[3:7]]))[:, 0]
        c2 = rotation_matrix_from_quaternion(aircraft[3:7])[:, 1]
        heading = b1[0] * c2[0] + b1[1] * c2[1] + b1[2] * c2[2]
        heading_ddot = 2.0 * heading.c[2]
        realised = np.concatenate([snap, [heading_ddot, multicopter[13].c[1], multicopter[14].c[1]]])
        np.testing.assert_allclose(realised, v, rtol=1e-8, atol=1e-8 * np.abs(v).max())


def test_decoupling_matrix_determinant_in_closed_form(edge540_constants, alta_x):
    """det Δ_n = (T/(m g))² (b2·c2), the scaled form of det Δ̂ = T² (b2·c2)/(m³ Jxx Jyy Jzz)."""
    rng = np.random.default_rng(8)
    coefficients = feedback_coefficients_of(ControllerGains())
    weight = alta_x.mass_kg * alta_x.gravity_m_s2
    for _ in range(20):
        x_A, u_A = _random_aircraft(rng)
        reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
        x_M, chi = _random_multicopter(rng)
        _, _, decoupling = dfl_control(x_M, chi, reference, alta_x, coefficients, np.zeros(3))
        R, R_WA = rotation_matrix_from_quaternion(x_M[QUATERNION]), rotation_matrix_from_quaternion(reference[REF_QUATERNION])
        expected = (chi[COMPENSATOR_THRUST] / weight) ** 2 * (R[:, 1] @ R_WA[:, 1])
        assert np.linalg.det(decoupling.reshape(6, 6)) == pytest.approx(expected, rel=1e-10)


def test_start_on_reference_matches_camera_pose_and_derivatives(edge540_constants, alta_x):
    rng = np.random.default_rng(9)
    coefficients = feedback_coefficients_of(ControllerGains())
    for _ in range(10):
        x_A, u_A = _random_aircraft(rng)
        reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
        start = initial_state_on_reference(reference, alta_x)
        pose = camera_pose(start.multicopter, np.zeros(3))
        np.testing.assert_allclose(pose[CAMERA_POSITION], reference[REF_POSITION], rtol=1e-14)
        R_WC = rotation_matrix_from_quaternion(pose[CAMERA_QUATERNION])
        np.testing.assert_allclose(R_WC, rotation_matrix_from_quaternion(reference[REF_QUATERNION]), atol=1e-12)
        # On the reference the controller commands exactly the reference's snap, and h = ḣ = 0.
        u_hat, v, _ = dfl_control(start.multicopter, start.compensator, reference, alta_x, coefficients, np.zeros(3))
        np.testing.assert_allclose(v[V_SNAP], reference[REF_SNAP], rtol=1e-9, atol=1e-9)
        assert abs(v[3]) < 1e-9
        # Velocity, acceleration and jerk of the multicopter equal the reference's.
        rows = taylor_coefficients_of_flow(_extended_flow(u_hat, alta_x),
                                           np.concatenate([start.multicopter, start.compensator]), 3)
        for order, factorial in ((1, 1.0), (2, 2.0), (3, 6.0)):
            got = np.array([rows[i][order] * factorial for i in range(3)])
            np.testing.assert_allclose(got, reference[3 * order:3 * order + 3], rtol=1e-10, atol=1e-9)
        # Gimbal angles reproduce the relative attitude.
        R = rotation_matrix_from_quaternion(start.multicopter[3:7])
        np.testing.assert_allclose(gimbal_rotation(*start.multicopter[13:15]),
                                   R.T @ rotation_matrix_from_quaternion(reference[REF_QUATERNION]), atol=1e-12)


def test_start_on_reference_refuses_free_fall(alta_x):
    reference = np.zeros(25)
    reference[REF_ACCELERATION] = [0.0, 0.0, -alta_x.gravity_m_s2]
    reference[REF_QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match="free fall"):
        initial_state_on_reference(reference, alta_x)


def test_feedback_coefficients_and_validation():
    np.testing.assert_allclose(feedback_coefficients([-8] * 4, 4, "p"), [4096, 2048, 384, 32])
    np.testing.assert_allclose(feedback_coefficients([-20, -20], 2, "h"), [400, 40])
    with pytest.raises(ParameterError, match="'position_x_poles' needs 4 poles"):
        feedback_coefficients_of(ControllerGains(position_x_poles=[-1, -2]))
    with pytest.raises(ParameterError, match="'heading_poles' pole 1.0 is not Hurwitz"):
        feedback_coefficients_of(ControllerGains(heading_poles=[-1, 1]))
    with pytest.raises(ParameterError, match="'gimbal_pitch_pole' pole 0.0 is not Hurwitz"):
        feedback_coefficients_of(ControllerGains(gimbal_pitch_pole=0.0))


def test_system_outputs_and_scalar_conversion(edge540_constants, alta_x):
    rng = np.random.default_rng(10)
    gains = ControllerGains(position_z_poles=[-3, -4, -5, -6], heading_poles=[-10, -12], gimbal_roll_pole=-7)
    controller = DflController(alta_x, gains, camera_lever_arm_m=[0.05, 0.0, -0.1])
    x_A, u_A = _random_aircraft(rng)
    reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
    x_M, chi = _random_multicopter(rng)
    u_hat, v, decoupling = dfl_control(x_M, chi, reference, alta_x, feedback_coefficients_of(gains), np.array([0.05, 0, -0.1]))
    for system in (controller, controller.ToAutoDiffXd(), controller.ToSymbolic()):
        context = system.CreateDefaultContext()
        system.get_reference_input_port().FixValue(context, reference)
        system.get_multicopter_state_input_port().FixValue(context, x_M)
        system.get_compensator_state_input_port().FixValue(context, chi)
        got = np.concatenate([to_floats(system.GetOutputPort(name).Eval(context)) for name in
                              ("thrust_second_derivative", "torque", "gimbal_rate", "commanded_v",
                               "decoupling_matrix")])
        np.testing.assert_allclose(got, np.concatenate([u_hat, v, decoupling]), rtol=1e-12, atol=1e-12)


def test_external_v_input_realises_v(edge540_constants, alta_x):
    rng = np.random.default_rng(11)
    controller = DflController(alta_x, external_v=True)
    x_A, u_A = _random_aircraft(rng)
    reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
    x_M, chi = _random_multicopter(rng)
    v = rng.normal(size=6)
    context = controller.CreateDefaultContext()
    controller.get_reference_input_port().FixValue(context, reference)
    controller.get_multicopter_state_input_port().FixValue(context, x_M)
    controller.get_compensator_state_input_port().FixValue(context, chi)
    controller.get_v_input_port().FixValue(context, v)
    np.testing.assert_array_equal(controller.get_commanded_v_output_port().Eval(context), v)
    np.testing.assert_allclose(controller.get_gimbal_rate_output_port().Eval(context), v[4:6])


def test_input_map_and_rotation_helpers_on_samples_in_columns_equal_one_sample_calls(edge540_constants, alta_x):
    """Fast mode computes û and Δ_n from its log with samples in columns: ``dfl_outputs`` (and the rotation
    helpers under it) on (n, k) arrays give the one-sample results, for k = 1 and 3 (3 also being
    a matrix size, where a shape slip would go unnoticed), to 1e-13 of each result's largest entry
    (numpy's batched and single-sample kernels may round differently)."""
    rng = np.random.default_rng(11)
    coefficients = feedback_coefficients_of(ControllerGains())
    for k in (1, 3):
        samples = []
        for _ in range(k):
            x_A, u_A = _random_aircraft(rng)
            reference = camera_reference(x_A, u_A, np.zeros(3), edge540_constants, LEVER_A)
            x_M, chi = _random_multicopter(rng)
            R_WM = rotation_matrix_from_quaternion(x_M[QUATERNION]).reshape(-1)
            law = dfl_intermediates(x_M, chi, reference, R_WM, aircraft_camera_axes(reference), alta_x,
                                    coefficients, np.zeros(3))
            samples.append((x_M, chi, R_WM, law))
        columns = [np.column_stack(parts) for parts in zip(*samples)]
        batched = dfl_outputs(*columns, alta_x)
        for i, sample in enumerate(samples):
            for many, one in zip(batched, dfl_outputs(*sample, alta_x)):
                np.testing.assert_allclose(many[:, i], one, rtol=0, atol=1e-13 * np.abs(one).max())
        q = columns[0][3:7]
        R = rotation_matrix_from_quaternion(q)  # (3, 3, k)
        v = rng.normal(size=(3, k))
        angles = rotation_angle_between_deg(R, np.roll(R, 1, axis=2))
        for i in range(k):
            R_i = rotation_matrix_from_quaternion(q[:, i])
            np.testing.assert_allclose(R[:, :, i], R_i, rtol=0, atol=1e-15)
            np.testing.assert_allclose(matTvec(R, v)[:, i], R_i.T @ v[:, i], rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(matvec(R, v)[:, i], R_i @ v[:, i], rtol=1e-14, atol=1e-14)
            assert angles[i] == pytest.approx(rotation_angle_between_deg(R_i, R[:, :, i - 1]), abs=1e-12)
