"""Taylor-jet arithmetic against closed-form derivatives."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from fwemu_drake.numerics.jets import Jet, taylor_coefficients_of_flow

T0 = 0.3
X = Jet([T0, 1.0, 0.0, 0.0, 0.0])  # the jet of t ↦ T0 + t


def _taylor(derivatives):
    return [d / math.factorial(k) for k, d in enumerate(derivatives)]


@pytest.mark.parametrize(
    "f, derivatives",
    [
        (np.sin, [math.sin(T0), math.cos(T0), -math.sin(T0), -math.cos(T0), math.sin(T0)]),
        (np.cos, [math.cos(T0), -math.sin(T0), -math.cos(T0), math.sin(T0), math.cos(T0)]),
        (np.exp, [math.exp(T0)] * 5),
        (np.sqrt, [T0**0.5, 0.5 * T0**-0.5, -0.25 * T0**-1.5, 0.375 * T0**-2.5, -0.9375 * T0**-3.5]),
        (lambda x: 1.0 / (1.0 + x), [(-1) ** k * math.factorial(k) / (1 + T0) ** (k + 1) for k in range(5)]),
        (lambda x: x * x * x - 2.0 * x, [T0**3 - 2 * T0, 3 * T0**2 - 2, 6 * T0, 6, 0]),
        (np.arcsin, [math.asin(T0), (1 - T0**2) ** -0.5, T0 * (1 - T0**2) ** -1.5,
                     (1 + 2 * T0**2) * (1 - T0**2) ** -2.5, (6 * T0**3 + 9 * T0) * (1 - T0**2) ** -3.5]),
    ],
)
def test_elementary_functions_match_closed_form_derivatives(f, derivatives):
    np.testing.assert_allclose(f(X).c, _taylor(derivatives), rtol=1e-13, atol=1e-14)


def test_atan2_is_the_angle_of_a_moving_point():
    # (x, y) = (cos t, sin t) * 2: the angle is t itself.
    angle = np.arctan2(2.0 * np.sin(X), 2.0 * np.cos(X))
    np.testing.assert_allclose(angle.c, X.c, atol=1e-15)
    # atan2(t, 1) = atan(t): derivative 1/(1+t²) at T0.
    assert np.arctan2(X, 1.0).c[1] == pytest.approx(1 / (1 + T0**2), rel=1e-14)


def test_flow_coefficients_of_linear_and_nonlinear_odes():
    # ẋ = −2x: x = e^{−2t}; ẏ = y²: y = 1/(1 − t) for y(0) = 1.
    rows = taylor_coefficients_of_flow(lambda y_: np.array([-2.0 * y_[0], y_[1] * y_[1]]), [1.0, 1.0], 6)
    np.testing.assert_allclose(rows[0], [(-2.0) ** k / math.factorial(k) for k in range(7)], rtol=1e-14)
    np.testing.assert_allclose(rows[1], np.ones(7), rtol=1e-14)


def test_jets_of_autodiff_scalars_carry_gradients():
    a = AutoDiffXd(T0, np.array([1.0]))
    jet = np.sin(Jet([a, 1.0 + 0.0 * a, 0.0 * a]))
    # d/dT0 of the second coefficient cos(T0) is −sin(T0).
    assert jet.c[1].derivatives()[0] == pytest.approx(-math.sin(T0), rel=1e-14)
