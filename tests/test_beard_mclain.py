"""The fixed-wing model against an independent FRD/NED implementation of Beard & McLain (2012).

The reference below is written from the book's equations (ch. 3–4, linear coefficients, no stall
blending, no propeller model: the thrust F acts along body x), in its own frames: body FRD (x forward,
y right, z down) and inertial NED with ZYX Euler angles. The project works in body FLU and a z-up world
W (``docs/model.md``). With ``P = diag(1, −1, −1)``, FLU = P·FRD for body vectors and we take W = P·NED
(x north, y west, z up), so ``R_WA = P R_NB P`` and every body or world vector maps by ``P``, forces,
moments, velocities, rates and their derivatives alike. Only the project's side calls project code.
"""

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from fwemu_drake.layouts import FW_ANGULAR_VELOCITY, FW_POSITION, FW_VELOCITY
from fwemu_drake.models.aerodynamics import aerodynamic_force_moment
from fwemu_drake.models.fixed_wing import fixed_wing_constants, fixed_wing_state_derivative
from fwemu_drake.models.params import DATA_DIR, load_fixed_wing_params
from fwemu_drake.numerics.rotation import cross, rotation_matrix_from_quaternion

P = np.diag([1.0, -1.0, -1.0])
"""FRD → FLU (and NED → W): flips y and z; its own inverse."""
RTOL = 1e-10
"""Allowed discrepancy relative to the largest component of the compared vector."""
EULER = np.array([0.3, 0.2, 1.1])
"""Roll φ, pitch θ, yaw ψ (rad), the book's ZYX angles of FRD in NED."""
RATES_FRD = np.array([0.6, -0.4, 0.8])
"""(p, q, r) (rad/s)."""
WIND_NED = np.array([3.0, -2.0, 1.0])
"""Constant wind (m/s, NED)."""
SURFACES = np.array([0.05, -0.08, 0.04])
"""(δa, δe, δr) (rad)."""
AIRCRAFT = [("edge540", 50.0), ("aerosonde", 25.0)]
"""Each packaged aircraft with a ground speed (m/s) at which to compare."""


def _euler_to_R_NB(phi, theta, psi):
    """The book's R_b^v: body FRD → NED, ``Rz(ψ) Ry(θ) Rx(φ)``."""
    c, s = np.cos, np.sin
    Rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    Ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    Rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _book_loads(p, uvw_air, pqr, surfaces):
    """Beard & McLain's aerodynamic force (N) and moment ``(ℓ, m, n)`` (N·m), both FRD."""
    a, (u, v, w) = p.aero, uvw_air
    Va = np.sqrt(u * u + v * v + w * w)
    alpha, beta = np.arctan2(w, u), np.arcsin(v / Va)
    p_r, q_r, r_r = pqr
    da, de, dr = surfaces
    b, c, qbarS = p.wingspan_m, p.mean_chord_m, 0.5 * p.air_density_kg_m3 * Va**2 * p.wing_area_m2
    # The linear model: C_L, C_D linear in α, q̂, δe. (The book's C_D_p is the polar's parasitic drag,
    # unused in the linear model; both packaged files give 0, asserted in the test.)
    C_L = a.C_L_0 + a.C_L_alpha * alpha + a.C_L_q * c * q_r / (2 * Va) + a.C_L_delta_e * de
    C_D = a.C_D_0 + a.C_D_alpha * alpha + a.C_D_q * c * q_r / (2 * Va) + a.C_D_delta_e * de
    pb, rb = b * p_r / (2 * Va), b * r_r / (2 * Va)
    C_Y = a.C_Y_0 + a.C_Y_beta * beta + a.C_Y_p * pb + a.C_Y_r * rb + a.C_Y_delta_a * da + a.C_Y_delta_r * dr
    C_l = (a.C_ell_0 + a.C_ell_beta * beta + a.C_ell_p * pb + a.C_ell_r * rb + a.C_ell_delta_a * da
           + a.C_ell_delta_r * dr)
    C_m = a.C_m_0 + a.C_m_alpha * alpha + a.C_m_q * c * q_r / (2 * Va) + a.C_m_delta_e * de
    C_n = a.C_n_0 + a.C_n_beta * beta + a.C_n_p * pb + a.C_n_r * rb + a.C_n_delta_a * da + a.C_n_delta_r * dr
    ca, sa = np.cos(alpha), np.sin(alpha)
    force = qbarS * np.array([-C_D * ca + C_L * sa, C_Y, -C_D * sa - C_L * ca])
    return force, qbarS * np.array([b * C_l, c * C_m, b * C_n])


def _book_rates(p, uvw, pqr, euler, moment, force_aero, thrust):
    """The book's ``(u̇, v̇, ẇ)`` (m/s², FRD, gravity +g down in NED) and ``(ṗ, q̇, ṙ)`` (rad/s², Γ form)."""
    Jx, Jy, Jz = p.inertia_diagonal_kg_m2
    Jxz, m, g = p.inertia_xz_kg_m2, p.mass_kg, p.gravity_m_s2
    G = Jx * Jz - Jxz**2
    G1, G2, G3, G4 = Jxz * (Jx - Jy + Jz) / G, (Jz * (Jz - Jy) + Jxz**2) / G, Jz / G, Jxz / G
    G5, G6, G7, G8 = (Jz - Jx) / Jy, Jxz / Jy, ((Jx - Jy) * Jx + Jxz**2) / G, Jx / G
    (u, v, w), (pr, qr, rr), (phi, theta, _) = uvw, pqr, euler
    ell, mm, n = moment
    fx, fy, fz = force_aero + np.array([thrust, 0.0, 0.0]) + m * g * np.array(
        [-np.sin(theta), np.cos(theta) * np.sin(phi), np.cos(theta) * np.cos(phi)])
    vdot = np.array([rr * v - qr * w + fx / m, pr * w - rr * u + fy / m, qr * u - pr * v + fz / m])
    wdot = np.array([G1 * pr * qr - G2 * qr * rr + G3 * ell + G4 * n,
                     G5 * pr * rr - G6 * (pr**2 - rr**2) + mm / Jy,
                     G7 * pr * qr - G1 * qr * rr + G4 * ell + G8 * n])
    return vdot, wdot


def _case(name, speed):
    """Both sides at one flight condition: a dict of the project's values mapped to FRD/NED and the book's."""
    p = load_fixed_wing_params(DATA_DIR / f"{name}.yaml")
    uvw = speed * np.array([0.97, 0.08, 0.12])  # ground velocity, FRD (m/s)
    R_NB = _euler_to_R_NB(*EULER)
    uvw_air = uvw - R_NB.T @ WIND_NED
    thrust = 0.3 * p.mass_kg * p.gravity_m_s2
    control = np.array([thrust, *SURFACES])
    # The project's side, in FLU and W (z up).
    q_WA = RotationMatrix(P @ R_NB @ P).ToQuaternion().wxyz()
    x = np.concatenate([[1.0, 2.0, 3.0], q_WA, P @ uvw, P @ RATES_FRD])
    constants = fixed_wing_constants(p, actuators=False)
    xdot = fixed_wing_state_derivative(x, control, P @ WIND_NED, constants)
    R_WA = rotation_matrix_from_quaternion(q_WA)
    f_flu, tau_flu = aerodynamic_force_moment(P @ uvw_air, P @ RATES_FRD, control, constants.tables)
    # The book's side, in FRD and NED.
    f_book, m_book = _book_loads(p, uvw_air, RATES_FRD, SURFACES)
    vdot_book, wdot_book = _book_rates(p, uvw, RATES_FRD, EULER, m_book, f_book, thrust)
    return dict(params=p, constants=constants, x=x, tau_flu=tau_flu, R_WA=R_WA, R_NB=R_NB, uvw=uvw,
                project=dict(force=P @ f_flu, moment=P @ tau_flu, vdot=P @ xdot[FW_VELOCITY],
                             wdot=P @ xdot[FW_ANGULAR_VELOCITY], pdot=P @ xdot[FW_POSITION]),
                book=dict(force=f_book, moment=m_book, vdot=vdot_book, wdot=wdot_book, pdot=R_NB @ uvw))


def _relative_error(a, b):
    """``max|a − b| / max|b|``."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("name,speed", AIRCRAFT)
def test_project_matches_beard_mclain_in_frd(name, speed):
    """Loads, ṗ, v̇ and ω̇ of the project, mapped by diag(1, −1, −1), equal the book's within RTOL."""
    case = _case(name, speed)
    assert case["params"].aero.C_D_p == 0.0  # the book's parasitic drag, outside the linear model
    assert np.allclose(case["R_WA"], P @ case["R_NB"] @ P, atol=1e-14)  # the attitude went in as meant
    for quantity in ("force", "moment", "pdot", "vdot", "wdot"):
        error = _relative_error(case["project"][quantity], case["book"][quantity])
        assert error < RTOL, f"{name} {quantity}: {error:.3g} relative"


def test_wrong_product_of_inertia_sign_is_detected():
    """With the old FLU xz entry −J_xz, the Aerosonde's ω̇ misses the book by far more than RTOL."""
    case = _case("aerosonde", 25.0)
    J_wrong = case["constants"].inertia.copy()
    J_wrong[0, 2] = J_wrong[2, 0] = -case["params"].inertia_xz_kg_m2
    w_flu = case["x"][FW_ANGULAR_VELOCITY]
    wdot_wrong = P @ np.linalg.solve(J_wrong, case["tau_flu"] - cross(w_flu, J_wrong @ w_flu))
    assert _relative_error(wdot_wrong, case["book"]["wdot"]) > 1e3 * RTOL
    assert _relative_error(case["project"]["wdot"], case["book"]["wdot"]) < RTOL
