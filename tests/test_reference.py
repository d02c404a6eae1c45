"""Reference extractor: exact derivatives against high-order finite differences of a fine simulation."""

import numpy as np

from conftest import LEVER
from fwemu_drake.layouts import (
    FW_ANGULAR_VELOCITY,
    FW_POSITION,
    FW_QUATERNION,
    FW_VELOCITY,
    REF_ANGULAR_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_POSITION,
    REF_QUATERNION,
    REF_VELOCITY,
)
from fwemu_drake.models.camera_reference import camera_reference
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.systems import FixedWingPlant, ReferenceCameraExtractor


def fornberg_weights(offsets: np.ndarray, order: int) -> np.ndarray:
    """Finite-difference weights for the ``order``-th derivative at 0 on the given offsets (Taylor system)."""
    n = len(offsets)
    A = np.array([offsets**k / np.prod(np.arange(1, k + 1)) for k in range(n)])
    rhs = np.zeros(n)
    rhs[order] = 1.0
    return np.linalg.solve(A, rhs)


def test_derivatives_match_finite_differences(edge540_constants, fine_loop):
    """Step choice: h = 0.04 s on 13 points gives stencils of order ≥ 9 (h⁹ ≈ 3e-13 truncation); the
    trajectory's integration noise (~1e-11 m) divided by h⁴ ≈ 2.6e-6 s⁴ stays ~1e-5 m/s⁴ for the snap."""
    states, h, c = fine_loop["states"], fine_loop["h"], fine_loop["centre"]
    p_AC = np.array([x[FW_POSITION] + rotation_matrix_from_quaternion(x[FW_QUATERNION]) @ LEVER for x in states])
    offsets = (fine_loop["times"] - fine_loop["times"][c]) / h
    reference = camera_reference(states[c], fine_loop["control"], np.zeros(3), edge540_constants, LEVER)
    np.testing.assert_allclose(reference[REF_POSITION], p_AC[c], rtol=1e-15)
    tolerances = {1: 1e-6, 2: 1e-6, 3: 1e-5, 4: 1e-3}
    for order, tolerance in tolerances.items():
        fd = fornberg_weights(offsets, order) @ p_AC / h**order
        exact = reference[3 * order: 3 * order + 3]
        relative = np.linalg.norm(exact - fd) / np.linalg.norm(exact)
        assert relative < tolerance, (order, exact, fd, relative)
    # Angular velocity and acceleration.
    omega = states[:, FW_ANGULAR_VELOCITY]
    np.testing.assert_allclose(reference[REF_ANGULAR_VELOCITY], omega[c], rtol=1e-15)
    fd_wdot = fornberg_weights(offsets, 1) @ omega / h
    assert np.linalg.norm(reference[REF_ANGULAR_ACCELERATION] - fd_wdot) / np.linalg.norm(fd_wdot) < 1e-6
    np.testing.assert_allclose(reference[REF_QUATERNION], states[c, FW_QUATERNION] / np.linalg.norm(states[c, FW_QUATERNION]), rtol=1e-15)


def test_first_derivatives_in_closed_form(edge540, edge540_constants):
    """ṗ_AC = R (v + ω × t_AC) and ω̇ = J⁻¹(M − ω × J ω) from the plant itself."""
    rng = np.random.default_rng(3)
    plant = FixedWingPlant(edge540, actuators=False)
    for _ in range(5):
        q = rng.normal(size=4)
        x = np.concatenate([rng.normal(size=3) * 50, q / np.linalg.norm(q), [50, 3, -2], rng.normal(size=3) * 0.5])
        u = np.array([800.0, 0.05, -0.1, 0.02])
        wind = rng.normal(size=3)
        reference = camera_reference(x, u, wind, edge540_constants, LEVER)
        R = rotation_matrix_from_quaternion(x[FW_QUATERNION])
        np.testing.assert_allclose(reference[REF_VELOCITY], R @ (x[FW_VELOCITY] + np.cross(x[FW_ANGULAR_VELOCITY], LEVER)), rtol=1e-13)
        context = plant.CreateDefaultContext()
        context.SetContinuousState(x)
        plant.get_control_input_port().FixValue(context, u)
        plant.get_wind_velocity_input_port().FixValue(context, wind)
        np.testing.assert_allclose(reference[REF_ANGULAR_ACCELERATION], plant.EvalTimeDerivatives(context).CopyToVector()[FW_ANGULAR_VELOCITY],
                                   rtol=1e-13)


def test_system_matches_function_and_autodiff_version(edge540, edge540_constants, fine_loop):
    extractor = ReferenceCameraExtractor(edge540, LEVER, actuators=False)
    x = fine_loop["states"][fine_loop["centre"]]
    expected = camera_reference(x, fine_loop["control"], np.zeros(3), edge540_constants, LEVER)
    for system in (extractor, extractor.ToAutoDiffXd()):
        context = system.CreateDefaultContext()
        system.get_aircraft_state_input_port().FixValue(context, x)
        system.get_aircraft_control_input_port().FixValue(context, fine_loop["control"])
        got = system.get_reference_output_port().Eval(context)
        got = np.array([v.value() if hasattr(v, "value") else v for v in got])
        np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)
    assert np.array_equal(extractor.ToAutoDiffXd().camera_lever_arm_m, LEVER)
