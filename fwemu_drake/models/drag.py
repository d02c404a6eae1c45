"""The multicopter's aerodynamic drag and the derivatives the linearising law needs (pure equations).

This module owns the drag force (:func:`drag_force_body`) and :func:`drag_derivatives`: the drag's
acceleration, its first derivative, the part of its second derivative free of ``ω̇``, and the matrix by
which ``ω̇`` enters it. The plant (:func:`~fwemu_drake.models.multicopter.multicopter_state_derivative`),
the controller (:mod:`~fwemu_drake.models.dfl`), the start on the reference and the feasibility check all
use them, so the model and the plant agree. The derivation is in ``docs/model.md``.

With ``u = R_WMᵀ v_WM`` the body's velocity through still air (m/s, body axes) and ``e(u) = d + c |u|``,
the body force is ``f(u) = −e(u) ∘ u`` (N): rotor drag ``d`` (N per m/s, Faessler et al. 2018) and body
drag ``c`` (N per (m/s)², rotorpy's parasitic drag), both diagonal in body axes. ``|u| u`` is only C¹ at
``u = 0``: its second derivative is bounded there but jumps, so the law's snap term is discontinuous at
zero airspeed (``docs/model.md``).

Every function is scalar-generic (float, AutoDiffXd, Expression, Taylor jets) and takes (3, k) columns of
samples as well as 3-vectors.
"""

import dataclasses

import numpy as np

from ..layouts import (
    AIR_ACCELERATION,
    AIR_JERK,
    AIR_VELOCITY,
    DRAG_ACCELERATION,
    DRAG_COUPLING,
    DRAG_JERK,
    DRAG_SNAP_BODY,
)
from ..numerics.rotation import cross, dot, matTvec, matvec
from .params import MulticopterParams

SPEED_FLOOR_SQUARED_M2_S2 = 1e-24
"""Added to ``|u|²`` where the law divides by ``|u|`` (m²/s², i.e. 1e-12 m/s): finite at exactly zero
airspeed, and below every float's resolution elsewhere."""


def drag_coefficients(params: MulticopterParams) -> tuple[np.ndarray, np.ndarray] | None:
    """``(d, c)`` (each 3, body axes) of the drag ``params.drag_model`` switches on; None without drag.

    The coefficients keep their scalar type (float, or AutoDiffXd and Expression where the plant's numeric
    parameters hold them); a switched-off kind is float zeros.
    """
    model = params.drag_model
    if model == "none":
        return None
    d = np.array(list(params.drag.rotor_kg_s)) if model in ("rotor", "rotor_and_body") else np.zeros(3)
    c = np.array(list(params.drag.body_kg_m)) if model == "rotor_and_body" else np.zeros(3)
    if not (has_coefficients(d) or has_coefficients(c)):
        return None
    return d, c


def has_coefficients(coefficients: np.ndarray) -> bool:
    """Whether a kind of drag acts: non-float coefficients always do, float ones where one is non-zero."""
    return coefficients.dtype == object or bool(coefficients.any())


def _gains_and_force(u: np.ndarray, d: np.ndarray, c: np.ndarray) -> tuple[list, np.ndarray]:
    """``e = d + c|u|`` (3, as a list) and ``f = −e ∘ u`` (N, body) at body air velocity ``u``."""
    # The floor keeps automatic derivatives finite at zero airspeed (|u| u is C¹ there); absorbed elsewhere.
    speed = np.sqrt(dot(u, u) + SPEED_FLOOR_SQUARED_M2_S2) if has_coefficients(c) else 0.0
    e = [d[i] + c[i] * speed for i in range(3)]
    return e, np.array([-e[i] * u[i] for i in range(3)])


def drag_force_body(u: np.ndarray, params: MulticopterParams) -> np.ndarray:
    """The drag force ``f(u) = −(d + c|u|) ∘ u`` (N, body axes) at body air velocity ``u`` (m/s, body axes)."""
    coefficients = drag_coefficients(params)
    if coefficients is None:
        return 0.0 * np.asarray(u)
    return _gains_and_force(u, *coefficients)[1]


@dataclasses.dataclass
class DragDerivatives:
    """The drag's acceleration and its derivatives along the flight (:func:`drag_derivatives`)."""

    force_body: np.ndarray
    """``f`` (N, body)."""
    acceleration_W: np.ndarray
    """``a_d = R f / m`` (m/s², W)."""
    jerk_W: np.ndarray
    """``ȧ_d = R (ω×f + J_f u̇) / m`` (m/s³, W)."""
    snap_body: np.ndarray
    """``m Rᵀ ä_d`` at ``ω̇ = 0`` (N/s², body): ``ω×(ω×f) + 2 ω×(J_f u̇) + J_f ü₀ + H_f[u̇, u̇]`` with
    ``ü₀ = Rᵀ j − ω×(Rᵀ a) − ω×u̇``."""
    coupling: np.ndarray
    """``M`` (3, 3, row-major nested; N·s²): ``m Rᵀ ä_d = snap_body + M ω̇``, ``M = J_f [u]× − [f]×``."""


def drag_terms(drag: DragDerivatives) -> np.ndarray:
    """The terms the law reads as one vector ``[a_d, ȧ_d, snap_body, M]`` (18, :data:`~fwemu_drake.layouts.DragTerms`),
    from :func:`drag_derivatives` with both thrust arguments given."""
    return np.concatenate([drag.acceleration_W, drag.jerk_W, drag.snap_body,
                           [drag.coupling[i][j] for i in range(3) for j in range(3)]])


def drag_derivatives_of_terms(terms: np.ndarray) -> DragDerivatives:
    """The :class:`DragDerivatives` that :func:`drag_terms` packed (``force_body`` is not among them: None)."""
    coupling = terms[DRAG_COUPLING]
    return DragDerivatives(None, terms[DRAG_ACCELERATION], terms[DRAG_JERK], terms[DRAG_SNAP_BODY],
                           [[coupling[3 * i + j] for j in range(3)] for i in range(3)])


def _skew_product(a: np.ndarray) -> list:
    """``[a]×`` as nested rows (any scalar type, or columns)."""
    zero = 0.0 * a[0]
    return [[zero, -a[2], a[1]], [a[2], zero, -a[0]], [-a[1], a[0], zero]]


def drag_derivatives(R_WM: np.ndarray, v_W: np.ndarray, w: np.ndarray, thrust_acceleration_W: np.ndarray | None,
                     thrust_jerk_W: np.ndarray | None, params: MulticopterParams,
                     air_motion_W: np.ndarray | None = None) -> DragDerivatives | None:
    """The drag terms at the state, for the law; None without drag.

    The drag acts on the velocity through the air, ``u = Rᵀ (v − w_air)``; with ``air_motion_W`` the air's
    velocity and its first two derivatives enter ``u``, ``u̇`` and ``ü`` (still air without it).

    Args:
        R_WM: ``R_WM`` (3, 3) or (3, 3, k).
        v_W: ``v_WM`` (m/s, W).
        w: ``ω_M`` (rad/s, body).
        thrust_acceleration_W: ``v̇_WM`` without the drag, ``(T/m) b3 − g e3`` (m/s², W); None computes only
            ``force_body`` and ``acceleration_W``.
        thrust_jerk_W: ``v̈_WM`` without the drag, ``(Ṫ b3 + T R (ω×e3))/m`` (m/s³, W); None computes no
            ``snap_body`` or ``coupling``.
        params: the multicopter (its ``drag_model`` and ``drag``).
        air_motion_W: ``[w_air (m/s), ẇ_air (m/s²), ẅ_air (m/s³)]`` (9, W), e.g. the wind observer's estimate
            (:mod:`~fwemu_drake.models.wind_observer`); None for still air.
    """
    coefficients = drag_coefficients(params)
    if coefficients is None:
        return None
    d, c = coefficients
    quadratic = has_coefficients(c)
    inverse_mass = 1.0 / params.mass_kg
    air = None if air_motion_W is None else np.asarray(air_motion_W)
    u = matTvec(R_WM, v_W if air is None else v_W - air[AIR_VELOCITY])
    e, f = _gains_and_force(u, d, c)
    a_d = matvec(R_WM, f) * inverse_mass
    if thrust_acceleration_W is None:
        return DragDerivatives(f, a_d, None, None, None)
    inverse_speed = 1.0 / np.sqrt(dot(u, u) + SPEED_FLOOR_SQUARED_M2_S2) if quadratic else 0.0

    def jacobian(x):  # J_f x = −e ∘ x − c ∘ u (u·x)/|u|
        projection = dot(u, x) * inverse_speed if quadratic else 0.0
        return np.array([-e[i] * x[i] - c[i] * u[i] * projection for i in range(3)])

    a_relative = thrust_acceleration_W + a_d
    a_body = matTvec(R_WM, a_relative if air is None else a_relative - air[AIR_ACCELERATION])
    u_rate = a_body - cross(w, u)
    w_x_f = cross(w, f)
    J_u_rate = jacobian(u_rate)
    jerk = matvec(R_WM, w_x_f + J_u_rate) * inverse_mass
    if thrust_jerk_W is None:
        return DragDerivatives(f, a_d, jerk, None, None)
    j_relative = thrust_jerk_W + jerk if air is None else thrust_jerk_W + jerk - air[AIR_JERK]
    u_ddot_0 = matTvec(R_WM, j_relative) - cross(w, a_body) - cross(w, u_rate)
    snap = cross(w, w_x_f) + 2.0 * cross(w, J_u_rate) + jacobian(u_ddot_0)
    if quadratic:  # H_f[x, x] = −c ∘ (2 x (u·x)/|u| + u (|x|²/|u| − (u·x)²/|u|³))
        projection = dot(u, u_rate) * inverse_speed
        transverse = (dot(u_rate, u_rate) - projection * projection) * inverse_speed
        snap = snap - np.array([c[i] * (2.0 * u_rate[i] * projection + u[i] * transverse) for i in range(3)])
    skew_u, skew_f = _skew_product(u), _skew_product(f)
    coupling = []
    for i in range(3):  # (J_f [u]×)_ij = −e_i [u]×_ij − c_i u_i (u·[u]× e_j)/|u|, and u·([u]× e_j) = 0
        coupling.append([-e[i] * skew_u[i][j] - skew_f[i][j] for j in range(3)])
    return DragDerivatives(f, a_d, jerk, snap, coupling)

