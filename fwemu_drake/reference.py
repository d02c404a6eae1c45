"""The reference camera extractor: exact camera derivatives of the aircraft (SPEC §5).

This module owns :func:`camera_reference` and :class:`ReferenceCameraExtractor`.
From the aircraft state and its (piecewise constant) input it produces the
paper's ``v_MC``: the camera position ``p_AC = p_A + R_WA t_AC`` with its
velocity, acceleration, jerk and snap, and the camera attitude ``q_WA`` with
``ω_A`` and ``ω̇_A``. These are Lie derivatives along the aircraft's own model
``f_A`` at the current state, with ``u_A`` and the wind held constant.

Route: truncated Taylor arithmetic (:mod:`fwemu_drake.jets`) run through the
plant's own scalar-generic :func:`~fwemu_drake.fixed_wing.fixed_wing_state_derivative`,
four passes of the recurrence ``x_{k+1} = [f_A(x)]_k/(k+1)``. No finite
differences, no symbolic expansion, and one model shared with the plant, so
the reference cannot drift from the dynamics it differentiates.
"""

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .fixed_wing import _rigid_body_constants, fixed_wing_state_derivative
from .jets import jets_from_coefficients, taylor_coefficients_of_flow
from .layouts import CAMERA_REFERENCE_SIZE, FIXED_WING_STATE_SIZE, QUATERNION
from .params import FixedWingParams, load_fixed_wing_params, validate_fixed_wing_params
from .rotation import matvec, rotation_matrix_from_quaternion

_FACTORIALS = (1.0, 1.0, 2.0, 6.0, 24.0)
_NEXT, _PREVIOUS = np.array([1, 2, 0]), np.array([2, 0, 1])  # (a × b)_i = a_{i+1} b_{i+2} − a_{i+2} b_{i+1}


def _cauchy(a: list, b: list, k: int) -> float:
    """The k-th coefficient of the product of two series of Python floats."""
    if k == 0:
        return a[0] * b[0]
    if k == 1:
        return a[0] * b[1] + a[1] * b[0]
    if k == 2:
        return a[0] * b[2] + a[1] * b[1] + a[2] * b[0]
    return sum(a[i] * b[k - i] for i in range(k + 1))


def _cross_coefficient(w: tuple, a: tuple, k: int) -> tuple[float, float, float]:
    """The k-th coefficient of ``w × a`` for 3-vector series given as three coefficient lists each."""
    return (_cauchy(w[1], a[2], k) - _cauchy(w[2], a[1], k), _cauchy(w[2], a[0], k) - _cauchy(w[0], a[2], k),
            _cauchy(w[0], a[1], k) - _cauchy(w[1], a[0], k))


def camera_reference(
    x_A: np.ndarray,
    control: np.ndarray,
    wind_W: np.ndarray,
    params: FixedWingParams,
    camera_lever_arm_A: np.ndarray,
    constants=None,
) -> np.ndarray:
    """Returns the camera reference ``v_MC`` (25 entries, see ``CameraReference``).

    Scalar-generic (float, AutoDiffXd, Expression).

    Args:
        x_A: aircraft state (13); its quaternion is normalised first.
        control: ``u_A = [F, δa, δe, δr]`` (N, rad), held constant.
        wind_W: wind velocity in W (m/s), held constant.
        params: the aircraft.
        camera_lever_arm_A: ``t_AC``, camera position in the aircraft body (m).
        constants: derived rigid-body constants (computed when omitted).
    """
    constants = constants or _rigid_body_constants(params)
    x = np.array(x_A, copy=True)
    q = x[QUATERNION]
    x[QUATERNION] = q * (1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))

    def flow(jets: np.ndarray) -> np.ndarray:
        return fixed_wing_state_derivative(jets, control, wind_W, params, constants)

    rows = taylor_coefficients_of_flow(flow, x, 4)
    jets = jets_from_coefficients(rows)
    R_WA = rotation_matrix_from_quaternion(jets[QUATERNION])
    p_AC = jets[0:3] + matvec(R_WA, camera_lever_arm_A)
    position_derivatives = [p_AC[i].c[k] * _FACTORIALS[k] for k in range(5) for i in range(3)]
    attitude = [x[3 + i] for i in range(4)]
    rates = [rows[10 + i][0] for i in range(3)]
    accelerations = [rows[10 + i][1] for i in range(3)]
    return np.array(position_derivatives + attitude + rates + accelerations)


class FastCameraReference:
    """Float-only :func:`camera_reference`, ~15× faster: the integrator's hot path.

    The same model written once more in jets, on the closed body-axes
    subsystem ``z = (v_A, ω_A, g_A, w_A)`` (gravity and wind in body axes obey
    ``ġ = −ω × g``), so the quaternion never enters the series: three Taylor
    passes give ``v, ω`` to third order, and ``ṗ_AC = R_WA (v + ω × t_AC)``
    gives the camera's derivatives. The aerodynamic coefficients are linear in
    ``(1, α, β, p̂, q̂, r̂)`` and the controls. Two forms of the same
    recurrences: :meth:`__call__` on Python floats for one point (python mode,
    once per integrator stage), and :meth:`taylor_data` on numpy arrays, which
    also expands many points at once and gives the series of ``R_WA(t)``
    (fast mode's knots). Tests hold both to the generic
    :func:`camera_reference` at 1e-12.
    """

    def __init__(self, params: FixedWingParams, camera_lever_arm_A: np.ndarray):
        """Precomputes the model's constants.

        Args:
            params: the aircraft.
            camera_lever_arm_A: ``t_AC``, camera position in the aircraft body (m).
        """
        c = params.aero
        self.params = params
        self.lever = np.asarray(camera_lever_arm_A, dtype=float)
        self.inertia = params.inertia_matrix_kg_m2()
        self.inverse_inertia = np.linalg.inv(self.inertia)
        b, chord = params.wingspan_m, params.mean_chord_m
        # Rows: C_L, C_D, C_Y, C_ℓ·b, C_m·c, C_n·b; columns: 1, α, β, p̂, q̂, r̂.
        self.coefficients = np.array([
            [c.C_L_0, c.C_L_alpha, 0.0, 0.0, c.C_L_q, 0.0],
            [c.C_D_0, c.C_D_alpha, 0.0, c.C_D_p, c.C_D_q, 0.0],
            [c.C_Y_0, 0.0, c.C_Y_beta, c.C_Y_p, 0.0, c.C_Y_r],
            [b * c.C_ell_0, 0.0, b * c.C_ell_beta, b * c.C_ell_p, 0.0, b * c.C_ell_r],
            [chord * c.C_m_0, chord * c.C_m_alpha, 0.0, 0.0, chord * c.C_m_q, 0.0],
            [b * c.C_n_0, 0.0, b * c.C_n_beta, b * c.C_n_p, 0.0, b * c.C_n_r],
        ])
        # Control columns: δa, δe, δr.
        self.control_coefficients = np.array([
            [0.0, c.C_L_delta_e, 0.0],
            [0.0, c.C_D_delta_e, 0.0],
            [c.C_Y_delta_a, 0.0, c.C_Y_delta_r],
            [b * c.C_ell_delta_a, 0.0, b * c.C_ell_delta_r],
            [0.0, chord * c.C_m_delta_e, 0.0],
            [b * c.C_n_delta_a, 0.0, b * c.C_n_delta_r],
        ])
        # FRD rates (p, q, r) = (ω_x, −ω_y, −ω_z), scaled by b, c, b for p̂, q̂, r̂ (times 1/(2V)).
        self.rate_signs = np.array([b, -chord, -b])[:, None]
        self.half_rho_S = 0.5 * params.air_density_kg_m3 * params.wing_area_m2
        self.inverse_mass = 1.0 / params.mass_kg
        self.gravity_W = np.array([0.0, 0.0, -params.gravity_m_s2])
        # The same constants as Python floats, for the one-point path (:meth:`__call__`): each load
        # coefficient as its non-zero terms (feature index, value), the control loads' matrix, the inertia.
        self._load_terms = tuple(tuple((j, value) for j, value in enumerate(row) if value != 0.0)
                                 for row in self.coefficients.tolist())
        self._control_rows = self.control_coefficients.tolist()
        self._inertia_rows, self._inverse_inertia_rows = self.inertia.tolist(), self.inverse_inertia.tolist()
        self._rate_scales = self.rate_signs[:, 0].tolist()

    def _expand(self, z0: np.ndarray, control: np.ndarray, order: int = 3) -> np.ndarray:
        """Taylor coefficients (12, order + 1) of ``z = (v, ω, g, w)`` from ``z0`` (12) (body FLU axes).

        Incremental Taylor arithmetic: pass k computes only the k-th coefficient
        of every intermediate from the stored lower ones (each product is one
        dot over the coefficients), so every pass costs about the same. With
        ``z0`` (12, B) and ``control`` (4, B), a trailing axis holds B
        independent expansions (12, order + 1, B), which cost about as much as one.
        """
        n, tail = order + 1, z0.shape[1:]
        ones = (1,) * len(tail)
        if tail:
            def dot(a, b):  # over the coefficient axis, per expansion
                return (a * b).sum(axis=0)
        else:
            dot = np.dot
        Z = np.zeros((12, n, *tail))
        Z[:, 0] = z0
        # Intermediates, filled one coefficient per pass.
        v_rel, squares = np.zeros((3, n, *tail)), np.zeros((3, n, *tail))
        squared_radii = np.zeros((2, n, *tail))  # V², u² + w²
        V2 = squared_radii[0]
        radii = np.zeros((2, n, *tail))  # V, √(u² + w²)
        # α = atan2(w, u), β = atan2(v, √(u²+w²)) in FRD (w = −v_z, v = −v_y): the two as rows.
        ys, xs = np.zeros((2, n, *tail)), np.zeros((2, n, *tail))
        angle_radii2 = squared_radii[::-1]  # x² + y² of each: u² + w², V²
        angles = np.zeros((2, n, *tail))  # α, β
        angle_rates = np.zeros((2, n, *tail))  # α', β' (coefficients of the time derivatives)
        sin_alpha, cos_alpha = np.zeros((n, *tail)), np.zeros((n, *tail))
        half_over_V = np.zeros((n, *tail))
        features = np.zeros((6, n, *tail))
        features[0, 0] = 1.0
        loads = np.zeros((6, n, *tail))
        blocks = Z.reshape(4, 3, n, *tail)  # a view: v, ω, g, w
        crossed = np.zeros((4, 3, n, *tail))
        crosses = np.zeros((4, 3, n, *tail))
        C = np.zeros((6, n, *tail))
        qbar_S = np.zeros((n, *tail))
        control_loads = self.control_coefficients @ control[1:4]
        ramp = np.arange(1, n + 1, dtype=float).reshape(n, *ones)  # 1, 2, … (derivative weights)
        rate_signs = self.rate_signs.reshape(3, 1, *ones)
        moment_signs = np.array([1.0, -1.0, -1.0]).reshape(3, *ones)
        for k in range(order):
            r = slice(k, None, -1) if k else slice(0, 1)  # reversed lower coefficients k … 0
            v, w, gravity, wind = Z[0:3], Z[3:6], Z[6:9], Z[9:12]
            v_rel[:, k] = v[:, k] - wind[:, k]
            squares[:, k] = (v_rel[:, : k + 1] * v_rel[:, r]).sum(axis=1)
            squared_radii[0, k] = squares[:, k].sum(axis=0)
            squared_radii[1, k] = squares[0, k] + squares[2, k]
            if k == 0:
                radii[:, 0] = np.sqrt(squared_radii[:, 0])
            else:
                radii[:, k] = (squared_radii[:, k] - (radii[:, 1:k] * radii[:, k - 1:0:-1]).sum(axis=1)) / (
                    2.0 * radii[:, 0])
            ys[0, k], ys[1, k] = -v_rel[2, k], -v_rel[1, k]
            xs[0, k], xs[1, k] = v_rel[0, k], radii[1, k]
            if k == 0:
                angles[:, 0] = np.arctan2(ys[:, 0], xs[:, 0])
            else:  # θ' = (x y' − y x') / (x² + y²), one coefficient behind
                m = k - 1  # coefficient of the rate to complete
                y_rate = ys[:, 1: m + 2] * ramp[: m + 1]
                x_rate = xs[:, 1: m + 2] * ramp[: m + 1]
                numerator = (xs[:, : m + 1] * y_rate[:, ::-1]).sum(axis=1) - (ys[:, : m + 1] * x_rate[:, ::-1]).sum(axis=1)
                if m:
                    numerator -= (angle_radii2[:, 1: m + 1] * angle_rates[:, m - 1::-1][:, :m]).sum(axis=1)
                angle_rates[:, m] = numerator / angle_radii2[:, 0]
                angles[:, k] = angle_rates[:, m] / k
            alpha = angles[0]
            if k == 0:
                sin_alpha[0], cos_alpha[0] = np.sin(alpha[0]), np.cos(alpha[0])
                half_over_V[0] = 0.5 / radii[0, 0]
            else:
                weighted = alpha[1: k + 1] * ramp[:k]
                sin_alpha[k] = dot(weighted, cos_alpha[k - 1::-1][:k]) / k
                cos_alpha[k] = -dot(weighted, sin_alpha[k - 1::-1][:k]) / k
                half_over_V[k] = -dot(radii[0, 1: k + 1], half_over_V[k - 1::-1][:k]) / radii[0, 0]
            features[1:3, k] = angles[:, k]
            features[3:6, k] = ((w[:, : k + 1] * rate_signs) * half_over_V[r]).sum(axis=1)
            C[:, k] = self.coefficients @ features[:, k]
            if k == 0:
                C[:, 0] += control_loads
            qbar_S[k] = self.half_rho_S * V2[k]
            loads[:, k] = (C[:, : k + 1] * qbar_S[r]).sum(axis=1)
            lift, drag = loads[0, : k + 1], loads[1, : k + 1]
            s_a, c_a = sin_alpha[r], cos_alpha[r]
            force = np.array([dot(lift, s_a) - dot(drag, c_a), -loads[2, k], dot(drag, s_a) + dot(lift, c_a)])
            if k == 0:
                force[0] += control[0]
            moment = loads[3:6, k] * moment_signs
            # The series crossed with ω: v, Jω, g and w, stored side by side as they are filled.
            crossed[:, :, k] = blocks[:, :, k]
            crossed[1, :, k] = self.inertia @ w[:, k]
            lower = crossed[:, :, : k + 1]
            w_lower = w[:, r]
            crosses[:, :, k] = (w_lower[_NEXT] * lower[:, _PREVIOUS] - w_lower[_PREVIOUS] * lower[:, _NEXT]).sum(axis=2)
            scale = 1.0 / (k + 1)
            Z[0:3, k + 1] = (force * self.inverse_mass + gravity[:, k] - crosses[0, :, k]) * scale
            Z[3:6, k + 1] = self.inverse_inertia @ (moment - crosses[1, :, k]) * scale
            Z[6:12, k + 1] = crosses[2:4, :, k].reshape(6, *tail) * -scale
        return Z

    def __call__(self, x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray) -> np.ndarray:
        """Returns the reference ``v_MC`` (25) at one point, as :func:`camera_reference`.

        The python mode's hot path: the recurrences of :meth:`_expand` on Python floats (numpy's
        per-call cost dominates arrays of a few entries), and the camera's derivatives in body axes,
        ``p⁽ⁿ⁺¹⁾ = R_WA Y_n`` with ``Y_0 = v + ω × t_AC`` and ``Y_{n+1} = Ẏ_n + ω × Y_n``, which needs no
        series of ``R_WA``. Tests hold it to :meth:`taylor_data` and :func:`camera_reference`.

        Args:
            x_A: aircraft state (13); its quaternion is normalised first.
            control: ``u_A = [F, δa, δe, δr]`` (N, rad), held constant.
            wind_W: wind velocity in W (m/s), held constant.
        """
        x = np.asarray(x_A, dtype=float).tolist()
        thrust, *surfaces = np.asarray(control, dtype=float).tolist()
        wind_W = np.asarray(wind_W, dtype=float).tolist()
        qw, qx, qy, qz = x[3:7]
        scale = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * scale, qx * scale, qy * scale, qz * scale
        R = rotation_matrix_from_quaternion(np.array([qw, qx, qy, qz])).tolist()
        gravity = -self.params.gravity_m_s2
        # Series of the body-axes state z = (v, ω, g, w): each component a list of Taylor coefficients.
        v = tuple([x[7 + i]] for i in range(3))
        w = tuple([x[10 + i]] for i in range(3))
        g = tuple([R[2][i] * gravity] for i in range(3))
        a = tuple([R[0][i] * wind_W[0] + R[1][i] * wind_W[1] + R[2][i] * wind_W[2]] for i in range(3))
        order = 3
        u_rel, v_rel, w_rel = [], [], []
        V2, P2, V, P = [], [], [], []  # V², u² + w², V, √(u² + w²)
        alpha, beta, alpha_rate, beta_rate = [], [], [], []
        sin_alpha, cos_alpha, half_over_V = [], [], []
        C = tuple([] for _ in range(6))
        qbar_S, loads = [], tuple([] for _ in range(6))
        Jw = ([], [], [])
        control_loads = [sum(row[j] * surfaces[j] for j in range(3)) for row in self._control_rows]
        J, J_inverse, (scale_p, scale_q, scale_r) = self._inertia_rows, self._inverse_inertia_rows, self._rate_scales
        for k in range(order):
            u_rel.append(v[0][k] - a[0][k])
            v_rel.append(v[1][k] - a[1][k])
            w_rel.append(v[2][k] - a[2][k])
            squares_u, squares_w = _cauchy(u_rel, u_rel, k), _cauchy(w_rel, w_rel, k)
            P2.append(squares_u + squares_w)
            V2.append(P2[k] + _cauchy(v_rel, v_rel, k))
            if k == 0:
                V.append(math.sqrt(V2[0]))
                P.append(math.sqrt(P2[0]))
                alpha.append(math.atan2(-w_rel[0], u_rel[0]))
                beta.append(math.atan2(-v_rel[0], P[0]))
                sin_alpha.append(math.sin(alpha[0]))
                cos_alpha.append(math.cos(alpha[0]))
                half_over_V.append(0.5 / V[0])
            else:  # √: r_k = (s_k − Σ_{0<j<k} r_j r_{k−j}) / 2r_0; atan2: θ' = (x y' − y x') / (x² + y²)
                V.append((V2[k] - sum(V[j] * V[k - j] for j in range(1, k))) / (2.0 * V[0]))
                P.append((P2[k] - sum(P[j] * P[k - j] for j in range(1, k))) / (2.0 * P[0]))
                m = k - 1
                numerator_alpha = sum((m - i + 1) * (w_rel[i] * u_rel[m - i + 1] - u_rel[i] * w_rel[m - i + 1])
                                      for i in range(m + 1))
                numerator_beta = sum((m - i + 1) * (v_rel[i] * P[m - i + 1] - P[i] * v_rel[m - i + 1])
                                     for i in range(m + 1))
                alpha_rate.append((numerator_alpha - sum(P2[i] * alpha_rate[m - i] for i in range(1, m + 1))) / P2[0])
                beta_rate.append((numerator_beta - sum(V2[i] * beta_rate[m - i] for i in range(1, m + 1))) / V2[0])
                alpha.append(alpha_rate[m] / k)
                beta.append(beta_rate[m] / k)
                sin_alpha.append(sum(j * alpha[j] * cos_alpha[k - j] for j in range(1, k + 1)) / k)
                cos_alpha.append(-sum(j * alpha[j] * sin_alpha[k - j] for j in range(1, k + 1)) / k)
                half_over_V.append(-sum(V[j] * half_over_V[k - j] for j in range(1, k + 1)) / V[0])
            features = (1.0 if k == 0 else 0.0, alpha[k], beta[k], scale_p * _cauchy(w[0], half_over_V, k),
                        scale_q * _cauchy(w[1], half_over_V, k), scale_r * _cauchy(w[2], half_over_V, k))
            for row, terms in enumerate(self._load_terms):
                C[row].append(sum(value * features[j] for j, value in terms) + (control_loads[row] if k == 0 else 0.0))
            qbar_S.append(self.half_rho_S * V2[k])
            for row in range(6):
                loads[row].append(_cauchy(C[row], qbar_S, k))
            lift, drag = loads[0], loads[1]
            force = (_cauchy(lift, sin_alpha, k) - _cauchy(drag, cos_alpha, k) + (thrust if k == 0 else 0.0),
                     -loads[2][k], _cauchy(drag, sin_alpha, k) + _cauchy(lift, cos_alpha, k))
            moment = (loads[3][k], -loads[4][k], -loads[5][k])
            for i in range(3):
                Jw[i].append(J[i][0] * w[0][k] + J[i][1] * w[1][k] + J[i][2] * w[2][k])
            w_cross_v, w_cross_Jw = _cross_coefficient(w, v, k), _cross_coefficient(w, Jw, k)
            w_cross_g, w_cross_a = _cross_coefficient(w, g, k), _cross_coefficient(w, a, k)
            step = 1.0 / (k + 1)
            net = [moment[i] - w_cross_Jw[i] for i in range(3)]
            for i in range(3):
                v[i].append((force[i] * self.inverse_mass + g[i][k] - w_cross_v[i]) * step)
                w[i].append((J_inverse[i][0] * net[0] + J_inverse[i][1] * net[1] + J_inverse[i][2] * net[2]) * step)
                g[i].append(-w_cross_g[i] * step)
                a[i].append(-w_cross_a[i] * step)
        # The camera: Y_0 = v + ω × t_AC as a series, then Y_{n+1} = Ẏ_n + ω × Y_n (one coefficient fewer each).
        tx, ty, tz = self.lever.tolist()
        Y = ([v[0][j] + w[1][j] * tz - w[2][j] * ty for j in range(order + 1)],
             [v[1][j] + w[2][j] * tx - w[0][j] * tz for j in range(order + 1)],
             [v[2][j] + w[0][j] * ty - w[1][j] * tx for j in range(order + 1)])
        camera = [x[i] + R[i][0] * tx + R[i][1] * ty + R[i][2] * tz for i in range(3)]
        for n in range(order + 1):
            camera += [R[i][0] * Y[0][0] + R[i][1] * Y[1][0] + R[i][2] * Y[2][0] for i in range(3)]
            if n < order:
                crossed = [_cross_coefficient(w, Y, j) for j in range(order - n)]
                Y = tuple([(j + 1) * Y[i][j + 1] + crossed[j][i] for j in range(order - n)] for i in range(3))
        return np.array(camera + [qw, qx, qy, qz, w[0][0], w[1][0], w[2][0], w[0][1], w[1][1], w[2][1]])

    def taylor_data(self, x_A: np.ndarray, control: np.ndarray,
                    wind_W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns the reference with the Taylor coefficients of the attitude.

        ``x_A`` (13) and ``control`` (4) give one expansion; with samples in
        columns, (13, B) and (4, B), every result gets a trailing axis B and
        the B expansions run together (fast mode's knots).

        Returns:
            ``(reference, body_coefficients, rotation_coefficients)``: ``v_MC`` (25)
            as :meth:`__call__`; the Taylor coefficients (12, 4) of ``z = (v_A,
            ω_A, g_A, w_A)`` (body axes: m/s, rad/s, m/s², m/s); and those
            ``R_k`` (4, 3, 3) of ``R_WA(t)``, so that ``R_WA(t₀ + s) = Σ_k R_k s^k + O(s⁴)``.
        """
        x_A, control = np.asarray(x_A, dtype=float), np.asarray(control, dtype=float)
        wind_W = np.asarray(wind_W, dtype=float)
        if x_A.ndim == 1:
            q = x_A[3:7] / np.linalg.norm(x_A[3:7])
            R = rotation_matrix_from_quaternion(q)
            body = np.concatenate([x_A[7:10], x_A[10:13], R.T @ self.gravity_W, R.T @ wind_W])
            return self._camera_series(x_A, q, R, self._expand(body, control))
        # Many points: the series expansion runs on all at once (its cost is per pass, not per point), and
        # so does the camera's series (on leading batch axes).
        q = x_A[3:7] / np.linalg.norm(x_A[3:7], axis=0)
        R = rotation_matrix_from_quaternion(q)  # (3, 3, B)
        body = np.concatenate([x_A[7:10], x_A[10:13], np.einsum("abn,a->bn", R, self.gravity_W),
                               np.einsum("abn,a->bn", R, wind_W)])
        Z = self._expand(body, control)
        reference, _, rotations = self._camera_series(x_A.T, q.T, R.transpose(2, 0, 1), Z.transpose(2, 0, 1))
        return reference.T, Z, rotations.transpose(1, 2, 3, 0)

    def _camera_series(self, x_A: np.ndarray, q: np.ndarray, R: np.ndarray,
                       z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The camera's series from the body-axes series ``z`` (12, 4) at one point (see
        :meth:`taylor_data`), or at many on leading axes: ``x_A`` (…, 13), ``q`` (…, 4), ``R`` (…, 3, 3),
        ``z`` (…, 12, 4) give (…, 25), ``z`` and (…, 4, 3, 3)."""
        w = z[..., 3:6, :]
        # Taylor coefficients of R_WA(t) from Ṙ = R [ω]×, and of the camera's body velocity
        # y = v + ω × t_AC; the camera's world velocity ṗ_AC = R y has coefficients Σ R_i y_{k−i}.
        skews = np.zeros((*z.shape[:-2], 4, 3, 3))
        skews[..., 0, 1], skews[..., 0, 2], skews[..., 1, 2] = -w[..., 2, :], w[..., 1, :], -w[..., 0, :]
        skews[..., 1, 0], skews[..., 2, 0], skews[..., 2, 1] = w[..., 2, :], -w[..., 1, :], w[..., 0, :]
        rotations = np.empty((*z.shape[:-2], 4, 3, 3))
        rotations[..., 0, :, :] = R
        for k in range(3):
            rotations[..., k + 1, :, :] = sum(rotations[..., i, :, :] @ skews[..., k - i, :, :]
                                              for i in range(k + 1)) / (k + 1)
        lever = self.lever
        wx, wy, wz = w[..., 0, :], w[..., 1, :], w[..., 2, :]
        y = z[..., 0:3, :] + np.stack([wy * lever[2] - wz * lever[1], wz * lever[0] - wx * lever[2],
                                       wx * lever[1] - wy * lever[0]], axis=-2)
        products = rotations @ y[..., None, :, :]  # products[…, i, :, j] = R_i y_j
        factorials = (1.0, 1.0, 2.0, 6.0)
        derivatives = [factorials[k] * sum(products[..., i, :, k - i] for i in range(k + 1)) for k in range(4)]
        position = x_A[..., 0:3] + R @ lever
        return np.concatenate([position, *derivatives, q, w[..., :, 0], w[..., :, 1]], axis=-1), z, rotations


@TemplateSystem.define("ReferenceCameraExtractor_", T_list=(float, AutoDiffXd))
def ReferenceCameraExtractor_(T):
    class Impl(LeafSystem_[T]):
        """Exact camera-pose derivatives of the aircraft along its own dynamics.

        .. pydrake_system::

            name: ReferenceCameraExtractor
            input_ports:
            - aircraft_state
            - aircraft_control
            - wind_velocity (optional)
            output_ports:
            - reference

        - ``aircraft_state`` (13): the ``state`` of :class:`FixedWingPlant`.
        - ``aircraft_control`` (4): ``u_A = [F, δa, δe, δr]`` (N, rad).
        - ``wind_velocity`` (3, optional): wind in W (m/s); zero when unconnected.
        - ``reference`` (25): ``v_MC`` — camera position ``p_AC`` and its first
          four time derivatives (m, m/s, m/s², m/s³, m/s⁴; all in W), then
          ``q_WA`` (unit), ``ω_A`` (rad/s, body), ``ω̇_A`` (rad/s², body).
          Direct feedthrough from all three inputs.

        Scalar types: float and AutoDiffXd. :func:`camera_reference` itself runs
        on symbolic scalars too (the Taylor arithmetic is generic), but the
        system offers no Expression version on purpose: with symbolic inputs
        the fourth-order Lie derivatives of the full aerodynamic model are
        expression trees of impractical size (SPEC §5), and Drake's
        direct-feedthrough analysis in ``DiagramBuilder.Build`` would build them
        (minutes). Without it Drake takes the outputs as feedthrough, which
        they are.
        """

        def _construct(self, params: FixedWingParams | None = None,
                       camera_lever_arm_m=(1.0, 0.0, 0.3), converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self._constants = _rigid_body_constants(self.params)
            self._fast = FastCameraReference(self.params, self.camera_lever_arm_m) if T is float else None
            self._state_port = self.DeclareVectorInputPort("aircraft_state", FIXED_WING_STATE_SIZE)
            self._control_port = self.DeclareVectorInputPort("aircraft_control", 4)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            self._reference_port = self.DeclareVectorOutputPort(
                "reference", CAMERA_REFERENCE_SIZE, self._calc_reference
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, converter=converter)

        def get_aircraft_state_input_port(self):
            """Returns the ``aircraft_state`` input port."""
            return self._state_port

        def get_aircraft_control_input_port(self):
            """Returns the ``aircraft_control`` input port."""
            return self._control_port

        def get_wind_velocity_input_port(self):
            """Returns the optional ``wind_velocity`` input port."""
            return self._wind_port

        def get_reference_output_port(self):
            """Returns the ``reference`` output port."""
            return self._reference_port

        def _calc_reference(self, context, output: BasicVector_[T]):
            wind = self._wind_port.Eval(context) if self._wind_port.HasValue(context) else np.zeros(3)
            if self._fast is not None:
                output.SetFromVector(self._fast(self._state_port.Eval(context), self._control_port.Eval(context), wind))
                return
            output.SetFromVector(
                camera_reference(
                    self._state_port.Eval(context),
                    self._control_port.Eval(context),
                    wind,
                    self.params,
                    self.camera_lever_arm_m,
                    self._constants,
                )
            )

    return Impl


ReferenceCameraExtractor = ReferenceCameraExtractor_[None]
