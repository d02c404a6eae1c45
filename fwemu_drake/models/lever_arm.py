"""The gimbal lever arm's feedforward target and its error bound (pure equations).

This module owns :func:`lever_arm_target`: with the gimbal's pivot at ``t_G``
from the centre of mass (and the camera at ``t_C`` from the pivot, in camera
axes, which ``p_AC − R_WA t_C`` compensates exactly), the multicopter's
position target is ``p_M* = p_AC − R_WA t_C − R_ref t_G``, where ``R_ref`` is the body attitude of the exact
``t_G = 0`` emulation, computed from the reference alone (so the current
attitude is not fed back into the position target):

    b3 = f̂,  f = p̈_AC + g e3;   b1 = ± (d2 × b3)/|d2 × b3|;   b2 = b3 × b1

with ``d2`` the (virtual) camera's y axis (``c2``, or the three-axis gimbal's
``p2 = cos γ* c2 − sin γ* c3``). The law needs ``p_M*`` to its fourth
derivative, hence ``f̂`` and ``d2`` to their fourth: the camera position to its
sixth derivative and ``R_WA`` (and ``γ*``) to their fourth. They are Taylor
jets (:mod:`fwemu_drake.numerics.jets`) of the reference's series; scalar-generic.

The multicopter then flies ``p_M*`` exactly, and its thrust axis is the
direction of its own specific force ``f − Δa`` with ``Δa = (R_ref t_G)¨``,
not ``f̂``: the attitude differs from ``R_ref`` by the tilt
``θ3 ≤ asin κ``, ``κ = |Δa|/|f|``, and the heading by ``θ1 ≤ θ3/|cos φ|``
(``|d2 × b3| = |cos φ|``, the gimbal roll's cosine). The camera's position
error is therefore at most ``(|t_x| + |t_y|)(θ3 + θ1) + |t_z| θ3``, the bound
reported (``docs/model.md``). Fixed-point refinement (``passes``) takes
``R_ref`` from the path ``p_M*`` of the pass before: each pass contracts the
tilt by ``κ`` and needs two more derivatives of the reference; the bound then
reads the tilt the last pass leaves. It holds while ``κ < 1``.
"""

import math

import numpy as np

from ..layouts import REF_ACCELERATION, REF_QUATERNION
from ..numerics.jets import Jet
from ..numerics.rotation import cross, dot, rotation_matrix_from_quaternion

TARGET_DERIVATIVES = 5
"""``p_M*`` and its first four derivatives."""
SERIES_COEFFICIENTS = 7
"""Taylor coefficients of the camera position the plain target needs (to its sixth derivative; two more
per refinement pass)."""


def _normalised(v):
    inverse = 1.0 / np.sqrt(dot(v, v))
    return np.array([v[0] * inverse, v[1] * inverse, v[2] * inverse])


def planned_camera_roll_jet(roll: object, f_hat: np.ndarray, R_WA: np.ndarray, gain: float) -> Jet:
    """The Taylor jet of the three-axis planner's ``γ*`` from its value, by ``γ̇* = k σ2 σ3``
    (:mod:`~fwemu_drake.models.redundancy`) on the jets of ``f̂`` and ``R_WA`` (3 and 3×3 jets, n coefficients)."""
    n = len(f_hat[0].c)
    s = np.array([R_WA[0][i] * f_hat[0] + R_WA[1][i] * f_hat[1] + R_WA[2][i] * f_hat[2] for i in range(3)])
    gamma = Jet([roll] + [0.0 * roll] * (n - 1))
    for k in range(1, n):
        c, si = np.cos(gamma), np.sin(gamma)
        rate = (c * s[1] - si * s[2]) * (si * s[1] + c * s[2]) * gain
        gamma = Jet(gamma.c[:k] + [rate.c[k - 1] / k] + gamma.c[k + 1:])
    return gamma


def series_order(passes: int) -> int:
    """The body-axes series' order the target needs with ``passes`` refinement passes: ``p_AC`` to its
    derivative ``6 + 2 passes``."""
    return SERIES_COEFFICIENTS - 2 + 2 * passes


def command_derivative_count(passes: int) -> int:
    """How many of the pilot command's derivatives the target reads with ``passes`` refinement passes (with
    second-order actuators the camera's derivative ``k + 4`` reads the command's ``k``-th)."""
    return series_order(passes) + 1 - 4


def _attitude_offset(f: np.ndarray, d2: np.ndarray, heading_sign: float, t: np.ndarray) -> tuple:
    """``(R t_G, |f|, d2 × b3)`` as jets for the attitude with ``b3 = f̂`` and ``b1 = ± unit(d2 × b3)``."""
    f_norm = np.sqrt(dot(f, f))
    b3 = np.array([f[0] / f_norm, f[1] / f_norm, f[2] / f_norm])
    normal = cross(d2, b3)
    b1 = _normalised(normal) * heading_sign
    b2 = cross(b3, b1)
    return b1 * t[0] + b2 * t[1] + b3 * t[2], f_norm, normal


def _reference_offset(position_derivatives: np.ndarray, rotation_coefficients: np.ndarray, lever_arm_M: np.ndarray,
                      gravity_m_s2: float, heading_sign: float, camera_roll: object | None, planner_rate: float,
                      camera_offset_C: np.ndarray | None, n: int) -> tuple:
    """``(P, f, d2, R_ref t_G, |f|, d2 × b3)``: the pivot's derivatives (``p_AC``'s less ``R_WA t_C``'s), and
    as ``n``-coefficient jets its specific force, the (virtual) camera's y axis and the ``t_G = 0`` body's
    offset (see :func:`lever_arm_target`)."""
    P = np.asarray(position_derivatives)
    factorial = [math.factorial(k) for k in range(n + 2)]
    if camera_offset_C is not None and np.any(camera_offset_C):
        offset_C = np.asarray(camera_offset_C, dtype=float)
        P = np.array([[P[k][i] - factorial[k] * dot(rotation_coefficients[k][i], offset_C) for i in range(3)]
                      for k in range(n + 2)])
    f0 = np.array([Jet([P[k + 2][i] * (1.0 / factorial[k]) for k in range(n)]) for i in range(3)])
    f0[2] = f0[2] + gravity_m_s2
    R = np.array([[Jet([rotation_coefficients[k][a][b] for k in range(n)]) for b in range(3)] for a in range(3)])
    d2 = R[:, 1]
    if camera_roll is not None:
        f0_norm = np.sqrt(dot(f0, f0))
        gamma = planned_camera_roll_jet(camera_roll, np.array([f0[i] / f0_norm for i in range(3)]), R, planner_rate)
        cos_gamma, sin_gamma = np.cos(gamma), np.sin(gamma)
        d2 = np.array([R[a][1] * cos_gamma - R[a][2] * sin_gamma for a in range(3)])
    offset, f_norm, normal = _attitude_offset(f0, d2, heading_sign, np.asarray(lever_arm_M, dtype=float))
    return P, f0, d2, offset, f_norm, normal


def lever_arm_kappa(position_derivatives: np.ndarray, rotation_coefficients: np.ndarray, lever_arm_M: np.ndarray,
                    gravity_m_s2: float, heading_sign: float, camera_roll: object | None = None,
                    planner_rate: float = 0.0, camera_offset_C: np.ndarray | None = None) -> object:
    """``κ = |(R_ref t_G)¨|/|f|`` alone (as :func:`lever_arm_target` reports it), from ``p_AC`` to its fourth
    derivative and ``R_WA``'s coefficients to the fourth ((≥ 5, 3), (≥ 5, 3, 3)). Scalar-generic."""
    _, _, _, offset, f_norm, _ = _reference_offset(position_derivatives, rotation_coefficients, lever_arm_M,
                                                   gravity_m_s2, heading_sign, camera_roll, planner_rate,
                                                   camera_offset_C, 3)
    change = [offset[i].c[2] * 2.0 for i in range(3)]
    return np.sqrt(dot(change, change)) / f_norm.c[0]


def lever_arm_target(position_derivatives: np.ndarray, rotation_coefficients: np.ndarray, lever_arm_M: np.ndarray,
                     gravity_m_s2: float, heading_sign: float, camera_roll: object | None = None,
                     planner_rate: float = 0.0, camera_offset_C: np.ndarray | None = None,
                     passes: int = 0) -> tuple[np.ndarray, object, object]:
    """The feedforward target ``p_M*`` with its derivatives, ``κ`` and the camera error bound. Scalar-generic.

    Args:
        position_derivatives: ``p_AC`` and its derivatives to ``6 + 2 passes`` ((7 + 2 passes, 3), W).
        rotation_coefficients: the Taylor coefficients ``R_k`` of ``R_WA(t)``, at least ``5 + 2 passes``
            ((·, 3, 3); to ``6 + 2 passes`` with ``camera_offset_C``).
        lever_arm_M: ``t_G`` (m, body).
        gravity_m_s2: ``g`` (m/s²).
        heading_sign: the branch of ``b1`` (±1): the sign of ``(d2 × b3)·b1`` at the start.
        camera_roll: with the three-axis gimbal, the planner's ``γ*`` now (rad); ``d2`` is then its
            virtual camera's y axis.
        planner_rate: the planner's ``k`` (1/s), with ``camera_roll``.
        camera_offset_C: ``t_C``, the camera's optical centre from the gimbal's pivot in camera axes (m):
            the pivot then follows ``p_AC − R_WA t_C``, exactly (``R_WC = R_WA``).
        passes: fixed-point refinements of ``R_ref``: each takes the attitude of the path ``p_M*`` of
            the pass before, contracts the error by ``κ`` and costs two derivatives.

    Returns:
        ``(derivatives, κ, bound)``: ``p_M*`` and its first four derivatives ((5, 3), W); ``κ =
        |(R_ref t_G)¨|/|f|`` of the first pass; the bound on the camera position error (m; ``inf``
        where ``κ ≥ 1``, where the bound and the refinement fail).
    """
    n = TARGET_DERIVATIVES + 2 * passes
    P, f0, d2, offset, f_norm, normal = _reference_offset(position_derivatives, rotation_coefficients, lever_arm_M,
                                                          gravity_m_s2, heading_sign, camera_roll, planner_rate,
                                                          camera_offset_C, n)
    t = np.asarray(lever_arm_M, dtype=float)
    factorial = [math.factorial(k) for k in range(n + 2)]
    change = [offset[i].c[2] * 2.0 for i in range(3)]  # the acceleration the pass's own offset adds
    kappa = np.sqrt(dot(change, change)) / f_norm.c[0]
    for _ in range(passes):
        acceleration = [offset[i].time_derivative().time_derivative() for i in range(3)]
        m = len(acceleration[0].c)
        f = np.array([f0[i].truncated(m) - acceleration[i] for i in range(3)])
        refined, f_norm, normal = _attitude_offset(f, np.array([d2[i].truncated(m) for i in range(3)]), heading_sign, t)
        change = [(refined[i].c[2] - offset[i].c[2]) * 2.0 for i in range(3)]
        offset = refined
    derivatives = np.array([[P[k][i] - offset[i].c[k] * factorial[k] for i in range(3)]
                            for k in range(TARGET_DERIVATIVES)])
    residual = np.sqrt(dot(change, change)) / f_norm.c[0]  # the tilt the last pass leaves, as a ratio
    cos_roll = np.sqrt(dot([v.c[0] for v in normal], [v.c[0] for v in normal]))
    if not (kappa < 1.0 and residual < 1.0):
        return derivatives, kappa, math.inf
    tilt = np.arcsin(residual)
    heading = tilt / cos_roll
    bound = (abs(t[0]) + abs(t[1])) * (tilt + heading) + abs(t[2]) * tilt
    return derivatives, kappa, bound


def pivot_derivatives(P: np.ndarray, R: np.ndarray, camera_offset_C: np.ndarray | None, count: int = 5) -> np.ndarray:
    """The gimbal pivot's path ``p_P = p_AC − R_WA t_C`` and its first ``count − 1`` derivatives ((count, 3);
    m … m/sᵏ, W) from the camera's derivatives ``P`` and the Taylor coefficients ``R`` of ``R_WA``. Scalar-generic."""
    t_C = np.zeros(3) if camera_offset_C is None else np.asarray(camera_offset_C, dtype=float)
    return np.array([[P[k][i] - math.factorial(k) * (R[k][i][0] * t_C[0] + R[k][i][1] * t_C[1]
                                                     + R[k][i][2] * t_C[2]) for i in range(3)] for k in range(count)])


def pivot_offset_residual(derivatives_P: np.ndarray, R_WA: np.ndarray, offset: np.ndarray, lever_arm_M: np.ndarray,
                          gravity_m_s2: float, heading_sign: float, camera_roll: object | None = None) -> object:
    """``|c − R_WM t_G|`` (m) for a pivot offset ``c`` (its value and first two derivatives, (3, 3)) against the
    attitude the multicopter takes flying ``p_P − c``: ``b3`` along ``p̈_P − c̈ + g e3``, ``b1 = ± unit(d2 ×
    b3)`` with ``d2`` the (virtual) camera's y axis. Where the tracking is exact, this is the camera's position
    error. Scalar-generic.

    Args:
        derivatives_P: the pivot's path and its first two derivatives ((≥ 3, 3); m, m/s, m/s², W).
        R_WA: the camera's attitude (3, 3).
        offset: ``c, ċ, c̈`` ((≥ 3, 3); m …, W).
        lever_arm_M: ``t_G`` (m, body).
        gravity_m_s2: ``g`` (m/s²).
        heading_sign: the branch of ``b1`` (±1).
        camera_roll: with the three-axis gimbal, the planner's ``γ*`` (rad).
    """
    d2 = np.array([R_WA[a][1] for a in range(3)])
    if camera_roll is not None:
        c, s = np.cos(camera_roll), np.sin(camera_roll)
        d2 = np.array([R_WA[a][1] * c - R_WA[a][2] * s for a in range(3)])
    f = np.array([derivatives_P[2][i] - offset[2][i] for i in range(3)])
    f[2] = f[2] + gravity_m_s2
    b3 = _normalised(f)
    b1 = _normalised(cross(d2, b3)) * heading_sign
    b2 = cross(b3, b1)
    t = np.asarray(lever_arm_M, dtype=float)
    error = np.array([offset[0][i] - (b1[i] * t[0] + b2[i] * t[1] + b3[i] * t[2]) for i in range(3)])
    return np.sqrt(dot(error, error))


def heading_sign_at(reference: np.ndarray, gravity_m_s2: float) -> float:
    """The branch of ``b1`` (±1) of the ``t_G = 0`` start on a camera reference (25): the sign of
    ``(c2 × f)·c1``, ``f = p̈_AC + g e3``, which is where
    :func:`~fwemu_drake.models.start.initial_state_on_reference` puts the body's x axis (``b1·c1 ≥ 0``)."""
    R_WA = rotation_matrix_from_quaternion(np.asarray(reference[REF_QUATERNION], dtype=float))
    f = np.asarray(reference[REF_ACCELERATION], dtype=float) + np.array([0.0, 0.0, gravity_m_s2])
    return 1.0 if np.cross(R_WA[:, 1], f) @ R_WA[:, 0] >= 0.0 else -1.0
