"""Multicopter-gimbal plant and compensator: equilibria, hand computations, Drake cross-check."""

import dataclasses

import numpy as np
import pytest
from pydrake.examples import QuadrotorPlant
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Linearize

from conftest import to_floats
from fwemu_drake.layouts import (
    ANGULAR_VELOCITY,
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    GIMBAL_ANGLES,
    HEIGHT,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from fwemu_drake.numerics.rotation import gimbal_rotation, quaternion_from_rotation_matrix, rotation_matrix_from_quaternion
from fwemu_drake.systems import DynamicCompensator, MulticopterGimbalPlant


def _hover_state(z=5.0):
    x = np.zeros(15)
    x[HEIGHT], x[QUATERNION][0] = z, 1.0
    return x


def _derivatives(plant, x, thrust, torque, gimbal_rate):
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x)
    plant.get_thrust_input_port().FixValue(context, [thrust])
    plant.get_torque_input_port().FixValue(context, torque)
    plant.get_gimbal_rate_input_port().FixValue(context, gimbal_rate)
    return plant.EvalTimeDerivatives(context).CopyToVector()


def test_hover_is_an_equilibrium(alta_x):
    plant = MulticopterGimbalPlant(alta_x)
    xdot = _derivatives(plant, _hover_state(), alta_x.mass_kg * alta_x.gravity_m_s2, np.zeros(3), np.zeros(2))
    np.testing.assert_allclose(xdot, 0.0, atol=1e-14)


def test_free_fall_and_pure_torque(alta_x):
    plant = MulticopterGimbalPlant(alta_x)
    q = np.array([0.9, 0.1, -0.3, 0.2])
    x = _hover_state()
    x[QUATERNION] = q / np.linalg.norm(q)
    xdot = _derivatives(plant, x, 0.0, np.zeros(3), np.zeros(2))
    np.testing.assert_allclose(xdot[VELOCITY], [0, 0, -9.81], atol=1e-14)
    torque = np.array([1.2, -0.7, 0.3])
    xdot = _derivatives(plant, _hover_state(), 0.0, torque, np.zeros(2))
    np.testing.assert_allclose(xdot[ANGULAR_VELOCITY], torque / np.array([0.48, 0.48, 0.41]), rtol=1e-14)


def test_gimbal_angles_integrate_their_rates(alta_x):
    plant = MulticopterGimbalPlant(alta_x)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(_hover_state())
    plant.get_thrust_input_port().FixValue(context, [alta_x.mass_kg * alta_x.gravity_m_s2])
    plant.get_torque_input_port().FixValue(context, np.zeros(3))
    plant.get_gimbal_rate_input_port().FixValue(context, [0.2, -0.1])
    Simulator(plant, context).AdvanceTo(1.5)
    np.testing.assert_allclose(context.get_continuous_state_vector().CopyToVector()[GIMBAL_ANGLES], [0.3, -0.15], rtol=1e-12)


def test_camera_pose_by_hand(alta_x):
    lever_arm = np.array([0.2, -0.1, -0.15])
    plant = MulticopterGimbalPlant(alta_x, camera_lever_arm_m=lever_arm)
    R_WM = RotationMatrix(RollPitchYaw(0.1, -0.2, 0.7))
    x = _hover_state()
    x[POSITION] = [1.0, 2.0, 3.0]
    x[QUATERNION] = quaternion_from_rotation_matrix(R_WM.matrix())
    x[GIMBAL_ANGLES] = [0.3, -0.4]
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x)
    pose = plant.get_camera_pose_output_port().Eval(context)
    # By hand: p = p_M + R_WM t_G; R_WC = R_WM Rx(φ) Ry(θ).
    c, s = np.cos, np.sin
    Rx = np.array([[1, 0, 0], [0, c(0.3), -s(0.3)], [0, s(0.3), c(0.3)]])
    Ry = np.array([[c(-0.4), 0, s(-0.4)], [0, 1, 0], [-s(-0.4), 0, c(-0.4)]])
    np.testing.assert_allclose(pose[CAMERA_POSITION], x[POSITION] + R_WM.matrix() @ lever_arm, rtol=1e-14)
    np.testing.assert_allclose(rotation_matrix_from_quaternion(pose[CAMERA_QUATERNION]), R_WM.matrix() @ Rx @ Ry, atol=1e-14)
    np.testing.assert_allclose(gimbal_rotation(0.3, -0.4), Rx @ Ry, atol=1e-15)
    assert np.linalg.norm(pose[CAMERA_QUATERNION]) == pytest.approx(1.0, abs=1e-15)


def test_scalar_conversion_gives_the_same_derivatives(alta_x):
    params = dataclasses.replace(alta_x, mass_kg=12.0, inertia_diagonal_kg_m2=[0.5, 0.6, 0.7])
    plant = MulticopterGimbalPlant(params, camera_lever_arm_m=[0.1, 0.0, -0.2])
    rng = np.random.default_rng(1)
    for converted in (plant.ToAutoDiffXd(), plant.ToSymbolic()):
        assert np.array_equal(converted.camera_lever_arm_m, plant.camera_lever_arm_m)
        for _ in range(5):
            x = rng.normal(size=15)
            inputs = (abs(rng.normal()) * 100, rng.normal(size=3), rng.normal(size=2))
            expected = _derivatives(plant, x, *inputs)
            got = _derivatives(converted, x, *inputs)
            np.testing.assert_allclose(to_floats(got), expected, rtol=1e-12, atol=1e-12)
            context = converted.CreateDefaultContext()
            context.SetContinuousState(x)
            pose = converted.get_camera_pose_output_port().Eval(context)
            context_f = plant.CreateDefaultContext()
            context_f.SetContinuousState(x)
            np.testing.assert_allclose(to_floats(pose), plant.get_camera_pose_output_port().Eval(context_f),
                                       atol=1e-12)


def test_linearize_at_hover(alta_x):
    plant = MulticopterGimbalPlant(alta_x)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(_hover_state())
    m, g = alta_x.mass_kg, alta_x.gravity_m_s2
    plant.get_thrust_input_port().FixValue(context, [m * g])
    plant.get_torque_input_port().FixValue(context, np.zeros(3))
    plant.get_gimbal_rate_input_port().FixValue(context, np.zeros(2))
    by_port = {}
    for port in (plant.get_thrust_input_port(), plant.get_torque_input_port(), plant.get_gimbal_rate_input_port()):
        by_port[port.get_name()] = Linearize(plant, context, input_port_index=port.get_index(),
                                             output_port_index=plant.get_state_output_port().get_index())
    A = by_port["thrust"].A()
    # v̇ = (T/m) R e3 − g e3; ∂(R e3)_x/∂q_y = 2 w = 2 at identity, so ∂v̇_x/∂q_y = 2g; ∂v̇_y/∂q_x = −2g.
    assert A[7, 5] == pytest.approx(2 * g, rel=1e-12)
    assert A[8, 4] == pytest.approx(-2 * g, rel=1e-12)
    np.testing.assert_allclose(A[0:3, 7:10], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(A[4:7, 10:13], 0.5 * np.eye(3), atol=1e-15)  # q̇ = ½ q ⊗ ω
    assert by_port["thrust"].B()[9, 0] == pytest.approx(1 / m, rel=1e-14)
    np.testing.assert_allclose(by_port["torque"].B()[10:13], np.diag(1 / np.array([0.48, 0.48, 0.41])), rtol=1e-14)
    np.testing.assert_allclose(by_port["gimbal_rate"].B()[13:15], np.eye(2), atol=1e-15)


def test_compensator_double_integrates():
    compensator = DynamicCompensator(initial_thrust_N=100.0)
    context = compensator.CreateDefaultContext()
    np.testing.assert_array_equal(context.get_continuous_state_vector().CopyToVector(), [100.0, 0.0])
    compensator.get_thrust_second_derivative_input_port().FixValue(context, [4.0])
    Simulator(compensator, context).AdvanceTo(2.0)
    np.testing.assert_allclose(compensator.get_state_output_port().Eval(context), [108.0, 8.0], rtol=1e-12)
    assert compensator.get_thrust_output_port().Eval(context).item() == pytest.approx(108.0, rel=1e-12)
    linear = Linearize(compensator, context, equilibrium_check_tolerance=np.inf)
    np.testing.assert_array_equal(linear.A(), [[0, 1], [0, 0]])
    np.testing.assert_array_equal(linear.B(), [[0], [1]])
    np.testing.assert_array_equal(linear.C(), [[1, 0]])
    for converted in (compensator.ToAutoDiffXd(), compensator.ToSymbolic()):
        assert converted.initial_thrust_N == 100.0


def _drake_mixer(quadrotor_params):
    """Thrust and body torques of Drake's QuadrotorPlant from its four propeller inputs u.

    quadrotor_plant.cc: F_i = kF u_i, M_i = kM u_i; τ_x = L (F_1 − F_3), τ_y = L (F_2 − F_0),
    τ_z = M_0 − M_1 + M_2 − M_3 (checked against the plant's own derivatives below).
    """
    L, kF, kM = quadrotor_params
    return np.array([[kF, kF, kF, kF], [0, L * kF, 0, -L * kF], [-L * kF, 0, L * kF, 0], [kM, -kM, kM, -kM]])


class Source(LeafSystem):
    """A vector source y = f(t), for a smooth, known input history."""

    def __init__(self, f, size):
        super().__init__()
        self.DeclareVectorOutputPort("y", size, lambda c, out: out.SetFromVector(f(c.get_time())))


DRAKE_QUADROTOR_VELOCITY = slice(6, 9)
"""Drake's ``QuadrotorPlant`` state is ``[x, y, z, roll, pitch, yaw]`` and their rates: the velocity's rows."""
DRAKE_QUADROTOR_RPY_RATES = slice(9, 12)
"""The roll, pitch and yaw rates' rows of that state (at rest, their derivatives are the angular accelerations)."""


def test_agrees_with_drakes_quadrotor_plant(alta_x):
    m, J = alta_x.mass_kg, alta_x.inertia_matrix_kg_m2()
    L, kF, kM = 0.7, 1.0, 0.02
    quad = QuadrotorPlant(m, L, J, kF, kM)
    mixer = _drake_mixer((L, kF, kM))
    # The mixer is what the plant does: check it on its own derivatives at rest.
    context = quad.CreateDefaultContext()
    for i in range(4):
        u = np.zeros(4)
        u[i] = 1.0
        quad.get_input_port(0).FixValue(context, u)
        xdot = quad.EvalTimeDerivatives(context).CopyToVector()
        np.testing.assert_allclose(J @ xdot[DRAKE_QUADROTOR_RPY_RATES], mixer[1:, i], atol=1e-14)
        assert xdot[DRAKE_QUADROTOR_VELOCITY][2] == pytest.approx(mixer[0, i] / m - 9.81, abs=1e-14)

    # One input history: hover plus a smooth, varying pattern over 2 s.
    hover = m * 9.81 / (4 * kF)

    def propeller_inputs(t):
        return hover * (1 + np.array([0.05 * np.sin(3 * t), 0.04 * np.cos(2 * t), -0.03 * np.sin(5 * t), 0.02 * t]))

    rpy0 = np.array([0.1, -0.05, 0.3])
    p0, v0 = np.array([1.0, -2.0, 10.0]), np.array([0.5, 0.2, -0.1])
    w0 = np.array([0.2, -0.1, 0.05])
    R0 = RotationMatrix(RollPitchYaw(rpy0))
    # Drake's state: rpy and rpy rates; ours: quaternion and body rates.
    rpy_dot0 = RollPitchYaw(rpy0).CalcRpyDtFromAngularVelocityInChild(w0)

    quad_context = quad.CreateDefaultContext()
    quad_context.SetContinuousState(np.concatenate([p0, rpy0, v0, rpy_dot0]))
    quad_builder = DiagramBuilder()
    quad_sys = quad_builder.AddSystem(QuadrotorPlant(m, L, J, kF, kM))
    src = quad_builder.AddSystem(Source(propeller_inputs, 4))
    quad_builder.Connect(src.get_output_port(0), quad_sys.get_input_port(0))
    quad_diagram = quad_builder.Build()

    ours_builder = DiagramBuilder()
    ours = ours_builder.AddSystem(MulticopterGimbalPlant(alta_x))
    thrust_src = ours_builder.AddSystem(Source(lambda t: (mixer @ propeller_inputs(t))[:1], 1))
    torque_src = ours_builder.AddSystem(Source(lambda t: (mixer @ propeller_inputs(t))[1:], 3))
    gimbal_src = ours_builder.AddSystem(Source(lambda t: np.zeros(2), 2))
    ours_builder.Connect(thrust_src.get_output_port(0), ours.get_thrust_input_port())
    ours_builder.Connect(torque_src.get_output_port(0), ours.get_torque_input_port())
    ours_builder.Connect(gimbal_src.get_output_port(0), ours.get_gimbal_rate_input_port())
    ours_diagram = ours_builder.Build()

    results = []
    for diagram, x0 in (
        (quad_diagram, np.concatenate([p0, rpy0, v0, rpy_dot0])),
        (ours_diagram, np.concatenate([p0, quaternion_from_rotation_matrix(R0.matrix()), v0, w0, [0, 0]])),
    ):
        simulator = Simulator(diagram)
        simulator.get_mutable_context().SetContinuousState(x0)
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-12), simulator)
        simulator.AdvanceTo(2.0)
        results.append(simulator.get_context().get_continuous_state_vector().CopyToVector())
    theirs, mine = results
    np.testing.assert_allclose(mine[0:3], theirs[0:3], atol=1e-6)
    R_theirs = RotationMatrix(RollPitchYaw(theirs[3:6])).matrix()
    np.testing.assert_allclose(rotation_matrix_from_quaternion(mine[3:7]), R_theirs, atol=1e-6)
    assert np.linalg.norm(mine[0:3] - p0) > 0.5  # it did move
