"""Fixed-wing plant: trim, signs, long simulations, scalar conversion, linearisation."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.primitives import Linearize

from conftest import random_aircraft_state, to_float
from fwemu_drake.layouts import FW_POSITION, FW_QUATERNION, FW_VELOCITY, FixedWingState
from fwemu_drake.models.aerodynamics import air_data
from fwemu_drake.models.fixed_wing import fixed_wing_constants, fixed_wing_state_derivative, trim_level_flight
from fwemu_drake.models.params import ParameterError
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.systems import FixedWingPlant


def _hand_trim(p, elevator):
    """Closed-form trim: C_m = 0 gives α; wind-axis balance gives q̄ and F."""
    c = p.aero
    alpha = -(c.C_m_0 + c.C_m_delta_e * elevator) / c.C_m_alpha
    C_L = c.C_L_0 + c.C_L_alpha * alpha + c.C_L_delta_e * elevator
    C_D = c.C_D_0 + c.C_D_alpha * alpha + c.C_D_delta_e * elevator
    qbar = p.mass_kg * p.gravity_m_s2 / (p.wing_area_m2 * (C_L + C_D * np.tan(alpha)))
    speed = np.sqrt(2 * qbar / p.air_density_kg_m3)
    thrust = qbar * p.wing_area_m2 * C_D / np.cos(alpha)
    return alpha, speed, thrust


def test_trim_matches_hand_calculation(edge540):
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    alpha, speed, thrust = _hand_trim(edge540, -0.05)
    assert trim.alpha_rad == pytest.approx(0.0300, abs=1e-12)
    assert alpha == pytest.approx(0.0300, abs=1e-15)
    assert trim.speed_m_s == pytest.approx(speed, rel=1e-10)
    assert trim.thrust_N == pytest.approx(thrust, rel=1e-10)
    # The rounded values of docs/model.md.
    assert trim.speed_m_s == pytest.approx(52.5, abs=0.05)
    assert trim.thrust_N == pytest.approx(479.0, abs=0.5)
    # It is an equilibrium of the plant (apart from the steady translation).
    xdot = fixed_wing_state_derivative(trim.state, trim.control, np.zeros(3), fixed_wing_constants(edge540, actuators=False))
    np.testing.assert_allclose(xdot[FW_POSITION.stop:], 0.0, atol=1e-11)
    np.testing.assert_allclose(xdot[FW_POSITION], [trim.speed_m_s, 0, 0], rtol=1e-12, atol=1e-11)


def test_trim_by_speed_inverts_trim_by_elevator(edge540):
    by_elevator = trim_level_flight(edge540, elevator_rad=-0.05)
    by_speed = trim_level_flight(edge540, speed_m_s=by_elevator.speed_m_s)
    assert by_speed.elevator_rad == pytest.approx(-0.05, abs=1e-12)
    assert by_speed.thrust_N == pytest.approx(by_elevator.thrust_N, rel=1e-10)


def test_trim_rejects_bad_requests(edge540):
    with pytest.raises(ParameterError, match="exactly one"):
        trim_level_flight(edge540)
    with pytest.raises(ParameterError, match="lift coefficient"):
        trim_level_flight(edge540, elevator_rad=2.0)


def _simulate(plant, x0, control, duration, accuracy=1e-10):
    context = plant.CreateDefaultContext()
    plant.get_control_input_port().FixValue(context, control)
    context.SetContinuousState(x0)
    simulator = Simulator(plant, context)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=accuracy), simulator)
    simulator.AdvanceTo(duration)
    return context.get_continuous_state_vector().CopyToVector()


def test_twenty_seconds_from_trim_stay_trimmed(edge540):
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    plant = FixedWingPlant(edge540, actuators=False)
    x0 = trim.state.copy()
    x0[FW_POSITION][2] = 200.0  # altitude (m)
    x = _simulate(plant, x0, trim.control, 20.0)
    s = FixedWingState(x)
    assert s.z == pytest.approx(200.0, rel=1e-6)
    assert np.linalg.norm(x[FW_VELOCITY]) == pytest.approx(trim.speed_m_s, rel=1e-6)
    assert s.x == pytest.approx(20.0 * trim.speed_m_s, rel=1e-6)
    # Quaternion norm: within 1e-9 of one over the whole run.
    assert abs(np.linalg.norm(x[FW_QUATERNION]) - 1.0) < 1e-9


def _pitch_and_left_wing_height(x):
    R = rotation_matrix_from_quaternion(x[FW_QUATERNION])
    return np.arcsin(R[2, 0]), R[2, 1]  # nose-up angle; z of the body y (left) axis


def test_control_signs(edge540):
    """δe < 0 pitches the nose up; δa > 0 rolls right wing down (C_lδa > 0 in FRD); F accelerates."""
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    plant = FixedWingPlant(edge540, actuators=False)
    pitch0, _ = _pitch_and_left_wing_height(trim.state)
    nose_up = trim.control + [0, 0, -0.05, 0]
    pitch, _ = _pitch_and_left_wing_height(_simulate(plant, trim.state, nose_up, 0.5))
    assert pitch > pitch0 + np.radians(0.5)
    right_aileron = trim.control + [0, 0.05, 0, 0]
    _, left_wing_up = _pitch_and_left_wing_height(_simulate(plant, trim.state, right_aileron, 0.5))
    assert left_wing_up > 0.01  # left wing up = right wing down
    more_thrust = trim.control + [530.0, 0, 0, 0]
    xdot0 = fixed_wing_state_derivative(trim.state, trim.control, np.zeros(3), fixed_wing_constants(edge540, actuators=False))
    xdot1 = fixed_wing_state_derivative(trim.state, more_thrust, np.zeros(3), fixed_wing_constants(edge540, actuators=False))
    np.testing.assert_allclose(xdot1[7:10] - xdot0[7:10], [1.0, 0.0, 0.0], atol=1e-12)


def test_scalar_conversion_gives_the_same_derivatives(edge540):
    """Non-default parameters, so a _construct_copy that fell back to defaults would fail."""
    rng = np.random.default_rng(0)
    params = dataclasses.replace(edge540, mass_kg=600.0, inertia_diagonal_kg_m2=[2500.0, 2200.0, 4600.0],
                                 inertia_xz_kg_m2=40.0,
                                 aero=dataclasses.replace(edge540.aero, C_m_q=-5.0, C_ell_p=-0.4))
    plant = FixedWingPlant(params, actuators=False)
    for converted in (plant.ToAutoDiffXd(), plant.ToSymbolic()):
        for _ in range(5):
            x, u, wind = random_aircraft_state(rng), rng.normal(size=4) * [300, 0.1, 0.1, 0.1], rng.normal(size=3)
            values = []
            for system in (plant, converted):
                context = system.CreateDefaultContext()
                context.SetContinuousState(x)
                system.get_control_input_port().FixValue(context, u)
                system.get_wind_velocity_input_port().FixValue(context, wind)
                xdot = system.EvalTimeDerivatives(context).CopyToVector()
                values.append(np.array([to_float(v) for v in xdot]))
            np.testing.assert_allclose(values[1], values[0], rtol=1e-12, atol=1e-12)


def test_air_data_and_wind(edge540):
    V, alpha, beta = air_data(np.array([50.0, -5.0, -3.0]))  # FLU: FRD (50, 5, 3)
    assert V == pytest.approx(np.sqrt(2534.0))
    assert alpha == pytest.approx(np.arctan2(3.0, 50.0))
    assert beta == pytest.approx(np.arcsin(5.0 / V))
    # A head wind equal to the ground speed leaves no airspeed change: same forces as airspeed doubled.
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    x_slow = trim.state.copy()
    x_slow[7:10] *= 0.5
    wind = -0.5 * rotation_matrix_from_quaternion(trim.state[3:7]) @ trim.state[7:10]
    with_wind = fixed_wing_state_derivative(x_slow, trim.control, wind, fixed_wing_constants(edge540, actuators=False))
    np.testing.assert_allclose(with_wind[7:13], 0.0, atol=1e-10)


def test_linearize_at_trim_matches_derived_longitudinal_derivatives(edge540):
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    plant = FixedWingPlant(edge540, actuators=False)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(trim.state)
    plant.get_control_input_port().FixValue(context, trim.control)
    linear = Linearize(plant, context, input_port_index=plant.get_control_input_port().get_index(),
                       output_port_index=plant.get_state_output_port().get_index(),
                       equilibrium_check_tolerance=np.inf)  # translating steadily
    A, B = linear.A(), linear.B()
    assert np.all(np.isfinite(A)) and np.all(np.isfinite(B))
    p, c = edge540, edge540.aero
    V, a = trim.speed_m_s, trim.alpha_rad
    qbar = 0.5 * p.air_density_kg_m3 * V**2
    S, chord, Jyy = p.wing_area_m2, p.mean_chord_m, p.inertia_diagonal_kg_m2[1]
    u_body = V * np.cos(a)
    # ω̇_y (FLU) = −m_FRD/Jyy; α = atan2(w_FRD, u), w_FRD = −v_z: ∂α/∂v_z = −u/V². C_m = 0 at trim.
    assert A[11, 9] == pytest.approx(qbar * S * chord * c.C_m_alpha * u_body / (Jyy * V**2), rel=1e-9)
    # Pitch damping: ∂ω̇_y/∂ω_y = q̄ S c² C_mq / (2 V Jyy).
    assert A[11, 11] == pytest.approx(qbar * S * chord**2 * c.C_m_q / (2 * V * Jyy), rel=1e-9)
    # Elevator effectiveness: ∂ω̇_y/∂δe = −q̄ S c C_mδe / Jyy (> 0: nose down in FLU).
    assert B[11, 2] == pytest.approx(-qbar * S * chord * c.C_m_delta_e / Jyy, rel=1e-9)
    # Thrust: ∂u̇/∂F = 1/m.
    assert B[7, 0] == pytest.approx(1.0 / p.mass_kg, rel=1e-12)


def test_air_data_follows_the_wind_input(edge540):
    """The air_data output depends on the wind port: a 20 m/s headwind on a trimmed aircraft raises the
    airspeed by 20 m/s exactly, and Drake sees the direct feedthrough."""
    trim = trim_level_flight(edge540, elevator_rad=-0.05)
    plant = FixedWingPlant(edge540, actuators=False)
    context = plant.CreateDefaultContext()
    context.SetContinuousState(trim.state)
    plant.get_control_input_port().FixValue(context, trim.control)
    calm = plant.get_air_data_output_port().Eval(context).copy()
    heading = rotation_matrix_from_quaternion(trim.state[3:7]) @ trim.state[7:10]
    plant.get_wind_velocity_input_port().FixValue(context, -20.0 * heading / np.linalg.norm(heading))
    windy = plant.get_air_data_output_port().Eval(context)
    assert calm[0] == pytest.approx(trim.speed_m_s, rel=1e-12)
    assert windy[0] == pytest.approx(trim.speed_m_s + 20.0, rel=1e-12)
    assert windy[1] == pytest.approx(calm[1], abs=1e-12)  # a headwind along the velocity keeps α
    assert plant.HasDirectFeedthrough(plant.get_wind_velocity_input_port().get_index(),
                                      plant.get_air_data_output_port().get_index())
