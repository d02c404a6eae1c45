"""The translational-lift drag model (``drag: rotor_and_lift``): its force, its derived terms against their
closed forms, and the loop emulated exactly with it in both backends."""

import numpy as np
import pytest

from conftest import LOOP
from fwemu_drake.models.drag import drag_derivatives, drag_force_body, drag_force_jacobian, drag_coefficients
from fwemu_drake.models.params import DATA_DIR, load_multicopter_params
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

K_H = 0.05
"""A translational-lift coefficient (N per (m/s)²) for the tests: 5 N of extra thrust at 10 m/s across the discs."""


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    """The Alta X's file with ``drag_model: rotor_and_lift`` and ``k_h = K_H``."""
    text = (DATA_DIR / "alta_x.yaml").read_text()
    text = text.replace("drag_model: none", "drag_model: rotor_and_lift")
    text = text.replace("translational_lift_kg_m: [0.0]", f"translational_lift_kg_m: [{K_H}]")
    path = tmp_path_factory.mktemp("lift") / "alta_x_lift.yaml"
    path.write_text(text)
    return path


def test_the_force_is_rotor_drag_plus_the_lift_along_b3(vehicle):
    params = load_multicopter_params(vehicle)
    d = np.array(params.drag.rotor_kg_s)
    u = np.array([6.0, -2.0, 1.5])
    expected = -d * u + np.array([0.0, 0.0, K_H * (u[0] ** 2 + u[1] ** 2)])
    np.testing.assert_allclose(drag_force_body(u, params), expected, rtol=1e-15)


def test_the_derived_terms_equal_the_closed_forms(vehicle):
    """``J_f = −D + 2 k_h e3 [u_x, u_y, 0]``, ``H_f[x, x] = 2 k_h (x_x² + x_y²) e3`` in the law's formulas
    (``docs/model.md``), at random states, to 1e-12 relative."""
    params = load_multicopter_params(vehicle)
    d, m = np.array(params.drag.rotor_kg_s), params.mass_kg
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=4)
        R = rotation_matrix_from_quaternion(q / np.linalg.norm(q))
        v, w, a, j = (rng.normal(0.0, scale, 3) for scale in (8.0, 1.0, 3.0, 5.0))
        u = R.T @ v
        f = -d * u + np.array([0.0, 0.0, K_H * (u[0] ** 2 + u[1] ** 2)])
        J = -np.diag(d) + 2.0 * K_H * np.outer([0.0, 0.0, 1.0], [u[0], u[1], 0.0])
        a_body = R.T @ (a + R @ f / m)
        u_rate = a_body - np.cross(w, u)
        jerk = R @ (np.cross(w, f) + J @ u_rate) / m
        u_ddot = R.T @ (j + jerk) - np.cross(w, a_body) - np.cross(w, u_rate)
        hessian = np.array([0.0, 0.0, 2.0 * K_H * (u_rate[0] ** 2 + u_rate[1] ** 2)])
        snap = np.cross(w, np.cross(w, f)) + 2.0 * np.cross(w, J @ u_rate) + J @ u_ddot + hessian

        def skew(a):
            return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])

        derived = drag_derivatives(R, v, w, a, j, params)
        for got, want in [(derived.jerk_W, jerk), (derived.snap_body, snap),
                          (np.array(derived.coupling), J @ skew(u) - skew(f)),
                          (np.array(drag_force_jacobian(u, drag_coefficients(params))), J)]:
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_the_loop_with_translational_lift_is_emulated_exactly(vehicle, mode):
    """The first 3 s of the loop: the law's model equals the plant's, so the camera stays on the reference to
    the integrator's tolerance (≤ 1e-6 m, ≤ 1e-5°), as with the other drag models."""
    metrics = simulate(load_scenario(LOOP, overrides=[
        "duration_s: 3.0", f"simulation_mode: {mode}", f"multicopter: {{params_file: {vehicle}}}"])).metrics
    assert metrics["status"] == "completed"
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-5
