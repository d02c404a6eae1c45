"""The drag's derivatives, derived from its force on Taylor jets, against the closed forms derived by hand for
rotor and body drag (``docs/model.md``), on the states of a flight, to 1e-12 relative."""

import numpy as np
import pytest

from conftest import LOOP
from fwemu_drake.layouts import ANGULAR_VELOCITY, QUATERNION, VELOCITY
from fwemu_drake.models.drag import (
    COEFFICIENT_FIELDS,
    DRAG_MODEL_KINDS,
    SPEED_FLOOR_SQUARED_M2_S2,
    DragCoefficients,
    drag_coefficients,
    drag_derivatives,
    drag_force_jacobian,
)
from fwemu_drake.models.params import DRAG_MODELS, DragParams
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

RTOL = 1e-12


def _closed_forms(R, v, w, a_thrust, j_thrust, params, air):
    """The drag ``f = −(d + c|u|) ∘ u`` and its terms by their hand-derived formulas: ``J_f x = −e ∘ x − c ∘ u
    (u·x)/|u|``, ``H_f[x, x] = −c ∘ (2 x (u·x)/|u| + u (|x|²/|u| − (u·x)²/|u|³))``, ``M = J_f [u]× − [f]×``."""
    coefficients = drag_coefficients(params)
    d, c = coefficients.rotor, coefficients.body
    m = params.mass_kg
    u = R.T @ (v - air[0:3])
    speed = np.sqrt(u @ u + SPEED_FLOOR_SQUARED_M2_S2)
    e = d + c * speed
    f = -e * u

    def jacobian(x):
        return -e * x - c * u * (u @ x) / speed

    a_d = R @ f / m
    a_body = R.T @ (a_thrust + a_d - air[3:6])
    u_rate = a_body - np.cross(w, u)
    J_u_rate = jacobian(u_rate)
    jerk = R @ (np.cross(w, f) + J_u_rate) / m
    u_ddot = R.T @ (j_thrust + jerk - air[6:9]) - np.cross(w, a_body) - np.cross(w, u_rate)
    projection = u @ u_rate / speed
    hessian = -c * (2.0 * u_rate * projection + u * (u_rate @ u_rate - projection**2) / speed)
    snap = np.cross(w, np.cross(w, f)) + 2.0 * np.cross(w, J_u_rate) + jacobian(u_ddot) + hessian

    def skew(a):
        return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])

    full_jacobian = -np.diag(e) - np.outer(c * u, u) / speed
    return u, f, a_d, jerk, snap, full_jacobian @ skew(u) - skew(f), full_jacobian


@pytest.fixture(scope="module")
def flight():
    """States of the loop's first 2 s with rotor and body drag, and an air motion beside them."""
    result = simulate(load_scenario(LOOP, overrides=["duration_s: 2.0", "multicopter: {drag: rotor_and_body}"]))
    return result.resolved.multicopter, result.log


def test_the_derived_drag_terms_equal_the_closed_forms_along_a_flight(flight):
    params, log = flight
    x, chi = log["multicopter_state"], log["compensator_state"]
    rng = np.random.default_rng(7)
    for k in range(0, len(log.t), 10):
        R = rotation_matrix_from_quaternion(x[QUATERNION, k])
        v, w = x[VELOCITY, k], x[ANGULAR_VELOCITY, k]
        T, T_rate = chi[:, k]
        a_thrust = R[:, 2] * T / params.mass_kg - np.array([0.0, 0.0, params.gravity_m_s2])
        j_thrust = (R[:, 2] * T_rate + R @ np.array([w[1], -w[0], 0.0]) * T) / params.mass_kg
        air = rng.normal(0.0, [3.0] * 3 + [1.0] * 3 + [0.5] * 3)
        u, f, a_d, jerk, snap, coupling, jacobian = _closed_forms(R, v, w, a_thrust, j_thrust, params, air)
        derived = drag_derivatives(R, v, w, a_thrust, j_thrust, params, air)
        pairs = [(derived.force_body, f), (derived.acceleration_W, a_d), (derived.jerk_W, jerk),
                 (derived.snap_body, snap), (np.array(derived.coupling), coupling),
                 (np.array(drag_force_jacobian(u, drag_coefficients(params))), jacobian)]
        for got, want in pairs:
            assert np.abs(got - want).max() <= RTOL * np.abs(want).max()


def test_the_derived_terms_take_columns_of_samples(flight):
    """The jets carry (k,) columns: the terms of k states at once equal the terms of each."""
    params, log = flight
    x = log["multicopter_state"][:, :40]
    R = rotation_matrix_from_quaternion(x[QUATERNION])
    a_thrust = np.zeros((3, x.shape[1]))
    many = drag_derivatives(R, x[VELOCITY], x[ANGULAR_VELOCITY], a_thrust, a_thrust, params)
    for k in (0, 17, 39):
        one = drag_derivatives(R[:, :, k], x[VELOCITY, k], x[ANGULAR_VELOCITY, k], a_thrust[:, k], a_thrust[:, k],
                               params)
        np.testing.assert_allclose(many.snap_body[:, k], one.snap_body, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(np.array(many.coupling)[:, :, k], np.array(one.coupling), rtol=1e-14, atol=1e-14)


def test_every_drag_model_names_its_kinds_and_every_kind_its_coefficients():
    assert set(DRAG_MODEL_KINDS) == set(DRAG_MODELS)
    assert set(COEFFICIENT_FIELDS) == set(DragCoefficients._fields)
    assert set(COEFFICIENT_FIELDS.values()) == set(DragParams.sizes())
    drag = DragParams.from_flat(np.arange(len(DragParams().flat()), dtype=float))
    assert DragParams.from_flat(drag.flat()) == drag and drag.scaled(2.0).flat() == [2.0 * v for v in drag.flat()]
