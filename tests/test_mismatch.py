"""Model mismatch: the plant's mass, inertia and drag as a Drake numeric parameter (scalar-convertible), the
scenario's ``plant_mismatch`` against the nominal controller in both modes, and ``RandomSimulation`` with
drawn plants (two seeds differ, one seed repeats)."""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common import RandomGenerator
from pydrake.common.schema import Uniform
from pydrake.symbolic import Expression
from pydrake.systems.analysis import RandomSimulation

from conftest import SCENARIOS
from fwemu_drake.layouts import PARAMETER_MASS, QUATERNION, VELOCITY
from fwemu_drake.models.multicopter import multicopter_state_derivative, physical_parameters
from fwemu_drake.models.params import ParameterError, load_multicopter_params
from fwemu_drake.run.mismatch import PlantDistribution, camera_position_error_m, make_random_plant_simulator
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import MulticopterGimbalPlant

LEVEL = SCENARIOS / "level_flight.yaml"
ALTA_X = dataclasses.replace(load_multicopter_params(), drag_model="rotor_and_body")


def _fixed_inputs(plant, context, thrust: float) -> None:
    plant.get_thrust_input_port().FixValue(context, [thrust])
    plant.get_torque_input_port().FixValue(context, [0.1, -0.2, 0.05])
    plant.get_gimbal_rate_input_port().FixValue(context, [0.0, 0.0])


def test_the_plant_flies_with_its_context_parameters_and_converts_them_to_every_scalar_type():
    """Doubling the mass parameter in a context halves the thrust's acceleration and leaves the controller's
    ``params`` alone; the parameter becomes AutoDiffXd and Expression with the plant, and its derivative with
    respect to the mass is ``−(T/m²) b3`` (at level attitude and rest, with drag acting on zero airspeed)."""
    plant = MulticopterGimbalPlant(ALTA_X)
    context = plant.CreateDefaultContext()
    np.testing.assert_array_equal(plant.get_physical_parameters(context), physical_parameters(ALTA_X))
    _fixed_inputs(plant, context, 150.0)
    nominal = plant.EvalTimeDerivatives(context).CopyToVector()[VELOCITY]
    values = physical_parameters(ALTA_X)
    values[PARAMETER_MASS] *= 2.0
    plant.set_physical_parameters(context, values)
    heavy = plant.EvalTimeDerivatives(context).CopyToVector()[VELOCITY]
    g = ALTA_X.gravity_m_s2
    assert heavy[2] + g == pytest.approx((nominal[2] + g) / 2.0, rel=1e-14)
    assert plant.params.mass_kg == ALTA_X.mass_kg

    ad_plant = plant.ToAutoDiffXd()
    ad_context = ad_plant.CreateDefaultContext()
    seeded = [AutoDiffXd(v, [1.0] if i == PARAMETER_MASS else [0.0]) for i, v in enumerate(physical_parameters(ALTA_X))]
    ad_plant.set_physical_parameters(ad_context, seeded)
    ad_plant.get_thrust_input_port().FixValue(ad_context, [AutoDiffXd(150.0)])
    ad_plant.get_torque_input_port().FixValue(ad_context, [AutoDiffXd(0.1), AutoDiffXd(-0.2), AutoDiffXd(0.05)])
    ad_plant.get_gimbal_rate_input_port().FixValue(ad_context, [AutoDiffXd(0.0), AutoDiffXd(0.0)])
    vz = ad_plant.EvalTimeDerivatives(ad_context).CopyToVector()[VELOCITY][2]
    assert vz.derivatives()[0] == pytest.approx(-150.0 / ALTA_X.mass_kg ** 2, rel=1e-14)
    symbolic = plant.ToSymbolic()
    sym_context = symbolic.CreateDefaultContext()
    assert isinstance(symbolic.get_physical_parameters(sym_context)[PARAMETER_MASS], Expression)


def test_multicopter_state_derivative_takes_the_parameters_scalar_type():
    """With the inertia as AutoDiffXd, ``∂ω̇_x/∂J_xx = −ω̇_x/J_xx`` (no gyroscopic term at ω = 0)."""
    x = np.zeros(15)
    x[QUATERNION][0] = 1.0
    inertia = [AutoDiffXd(ALTA_X.inertia_diagonal_kg_m2[0], [1.0]), *ALTA_X.inertia_diagonal_kg_m2[1:]]
    params = dataclasses.replace(ALTA_X, inertia_diagonal_kg_m2=inertia)
    wdot_x = multicopter_state_derivative(x, 100.0, np.array([0.3, 0.0, 0.0]), np.zeros(2), params)[10]
    assert wdot_x.value() == pytest.approx(0.3 / ALTA_X.inertia_diagonal_kg_m2[0], rel=1e-15)
    assert wdot_x.derivatives()[0] == pytest.approx(-wdot_x.value() / ALTA_X.inertia_diagonal_kg_m2[0], rel=1e-14)


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_a_heavier_plant_sags_by_the_thrust_deficit_through_the_position_loop(mode):
    """Level flight, the plant 10 % heavier than the controller's model. Steady, the plant's acceleration is zero,
    so ``T b3 = 1.1 m g e3`` and the law's model sees ``a = T b3/m − g e3 = 0.1 g e3``; its feedback
    ``k2 (a* − a) + k0 (p* − p) = 0`` puts the position ``0.1 g k2/k0`` below the reference (9.2 cm with the
    default poles; the same in both modes, 1e-6 relative). The exact case (scale 1) keeps ≤ 1e-6 m."""
    overrides = ["duration_s: 6.0", f"simulation_mode: {mode}"]
    heavy = simulate(load_scenario(LEVEL, overrides=[*overrides, "multicopter: {plant_mismatch: {mass_scale: 1.1}}"]))
    assert heavy.resolved.plant.mass_kg == pytest.approx(1.1 * heavy.resolved.multicopter.mass_kg)
    error = heavy.log["camera_pose"][:3, -1] - heavy.log["reference"][:3, -1]
    k = heavy.resolved.feedback.position[:, 2]
    g = heavy.resolved.multicopter.gravity_m_s2
    assert error[2] == pytest.approx(-0.1 * g * k[2] / k[0], rel=1e-6)
    assert np.abs(error[:2]).max() <= 1e-6
    exact = simulate(load_scenario(LEVEL, overrides=[*overrides, "duration_s: 2.0"]))
    assert exact.metrics["camera_position_error_max_m"] <= 1e-6


@pytest.mark.parametrize("override, named", [
    ("multicopter: {plant_mismatch: {mass_scale: 0}}", "multicopter.plant_mismatch.mass_scale"),
    ("multicopter: {plant_mismatch: {drag_scale: -1}}", "multicopter.plant_mismatch.drag_scale"),
    ("multicopter: {plant_mismatch: {inertia_scale: [1, 0, 1]}}", "multicopter.plant_mismatch.inertia_scale"),
    ("multicopter: {plant_mismatch: {inertia_scale: [1, 1]}}", "multicopter.plant_mismatch.inertia_scale"),
    ("multicopter: {plant_mismatch: {mas_scale: 1.1}}", "mas_scale"),
    ("multicopter: {plant_mismatch: {camera_lever_arm_offset_m: [0.1, 0]}}",
     "multicopter.plant_mismatch.camera_lever_arm_offset_m"),
])
def test_bad_mismatch_is_refused_by_name(override, named):
    with pytest.raises(ParameterError, match=named):
        load_scenario(LEVEL, overrides=[override])


def test_random_simulation_draws_the_plant_from_its_generator():
    """``RandomSimulation`` with the factory: seeds 1 and 2 give different masses and camera errors, seed 1
    again the same mass and the same error to the last bit."""
    resolved = resolve(load_scenario(LEVEL, overrides=["duration_s: 1.0", "simulation_mode: python"]))
    distribution = PlantDistribution(mass_scale=Uniform(0.9, 1.1), drag_scale=Uniform(0.5, 1.5))
    factory = make_random_plant_simulator(resolved, distribution)
    drawn = []

    def recording(generator):
        simulator = factory(generator)
        plant = simulator.get_system().GetSubsystemByName("multicopter")
        drawn.append(plant.params.mass_kg)
        return simulator

    errors = [RandomSimulation(recording, camera_position_error_m, 1.0, RandomGenerator(seed)) for seed in (1, 2, 1)]
    assert drawn[0] != drawn[1] and drawn[0] == drawn[2]
    assert all(0.9 <= m / resolved.multicopter.mass_kg <= 1.1 for m in drawn)
    assert errors[0] != errors[1] and errors[0] == errors[2]
    assert errors[0] > 1e-4  # the mismatch shows


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_a_plant_lever_arm_apart_from_the_controllers_moves_the_camera_by_exactly_that_offset(mode):
    """The plant's camera 0.1 m forward of where its controller puts it (``camera_lever_arm_offset_m``): the body
    flies as if the camera sat at its centre, so the camera error is ``|R_WM δ|`` = 0.1 m throughout (1e-6),
    in both modes; the plant's numeric parameter holds the offset."""
    result = simulate(load_scenario(LEVEL, overrides=[
        "duration_s: 1.0", f"simulation_mode: {mode}",
        "multicopter: {plant_mismatch: {camera_lever_arm_offset_m: [0.1, 0.0, 0.0]}}"]))
    error = np.linalg.norm(result.log["camera_pose"][:3] - result.log["reference"][:3], axis=0)
    np.testing.assert_allclose(error, 0.1, rtol=1e-6)
    np.testing.assert_array_equal(result.resolved.plant_camera_lever_arm_m, [0.1, 0.0, 0.0])
