"""The multicopter's aerodynamic drag and the derivatives the linearising law needs (pure equations).

This module owns the drag model, stated once as its body force (:func:`drag_force_of`), and what is
derived from it on Taylor jets: its Jacobian (:func:`drag_force_jacobian`) and :func:`drag_derivatives`,
the drag's acceleration, its first derivative, the part of its second derivative free of ``ω̇``, and the
matrix by which ``ω̇`` enters it. The plant (:func:`~fwemu_drake.models.multicopter.multicopter_state_derivative`),
the controller (:mod:`~fwemu_drake.models.dfl`), the start on the reference and the feasibility check all
use them, so the model and the plant agree. The derivation is in ``docs/model.md``.

With ``u = R_WMᵀ v_WM`` the body's velocity through still air (m/s, body axes) and ``e(u) = d + c |u|``,
the body force is ``f(u) = −e(u) ∘ u + k_h (u_x² + u_y²) e3`` (N): rotor drag ``d`` (N per m/s, Faessler et
al. 2018) and body drag ``c`` (N per (m/s)², rotorpy's parasitic drag), both diagonal in body axes, and
Faessler et al.'s translational lift ``k_h`` (N per (m/s)²). ``|u| u`` is only C¹ at
``u = 0``: its second derivative is bounded there but jumps, so the law's snap term is discontinuous at
zero airspeed (``docs/model.md``).

Every function is scalar-generic (float, AutoDiffXd, Expression, Taylor jets) and takes (3, k) columns of
samples as well as 3-vectors.
"""

import dataclasses
from typing import NamedTuple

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
from ..numerics.jets import Jet
from ..numerics.rotation import cross, matTvec, matvec
from .params import DragParams, MulticopterParams

SPEED_FLOOR_SQUARED_M2_S2 = 1e-24
"""Added to ``|u|²`` where the law divides by ``|u|`` (m²/s², i.e. 1e-12 m/s): finite at exactly zero
airspeed, and below every float's resolution elsewhere."""


class DragCoefficients(NamedTuple):
    """The coefficients of the drag a vehicle file's ``drag_model`` switches on (body axes, FLU); a kind that is
    off is float zeros. They keep their scalar type (float, or AutoDiffXd and Expression where the plant's
    numeric parameters hold them)."""

    rotor: np.ndarray
    """``d`` (3; N per m/s): rotor drag ``−d ∘ u``."""
    body: np.ndarray
    """``c`` (3; N per (m/s)²): body drag ``−c ∘ u |u|``."""
    lift: np.ndarray
    """``k_h`` (1; N per (m/s)²): translational lift ``k_h (u_x² + u_y²) e3``."""


COEFFICIENT_FIELDS = {"rotor": "rotor_kg_s", "body": "body_kg_m", "lift": "translational_lift_kg_m"}
"""The :class:`~fwemu_drake.models.params.DragParams` field behind each of :class:`DragCoefficients`' kinds."""

DRAG_MODEL_KINDS = {"none": (), "rotor": ("rotor",), "rotor_and_body": ("rotor", "body"),
                    "rotor_and_lift": ("rotor", "lift")}
"""The kinds of drag each ``drag_model`` (:data:`~fwemu_drake.models.params.DRAG_MODELS`) switches on."""


def drag_coefficients(params: MulticopterParams) -> DragCoefficients | None:
    """The coefficients of the drag ``params.drag_model`` switches on (the others float zeros); None without
    drag."""
    kinds, sizes = DRAG_MODEL_KINDS[params.drag_model], DragParams.sizes()
    if not kinds:  # drag_model: none, the plant's most frequent question
        return None
    coefficients = DragCoefficients(*(
        np.array(list(getattr(params.drag, field))) if kind in kinds else np.zeros(sizes[field])
        for kind, field in COEFFICIENT_FIELDS.items()))
    if not any(has_coefficients(kind) for kind in coefficients):
        return None
    return coefficients


def has_coefficients(coefficients: np.ndarray) -> bool:
    """Whether a kind of drag acts: non-float coefficients always do, float ones where one is non-zero."""
    return coefficients.dtype == object or bool(coefficients.any())


def drag_force_of(u: list, k: DragCoefficients) -> list:
    """The drag model: its body force ``f(u)`` (3, N, body) at the body's air velocity ``u`` (3, m/s, body).

    This is the one place the drag's equation is written: its derivatives (:func:`drag_force_jacobian`,
    :func:`drag_derivatives`) come from evaluating it on Taylor jets (:class:`~fwemu_drake.numerics.jets.Jet`),
    so ``u`` may hold floats, columns of samples, AutoDiffXd, Expressions or jets of them.
    """
    # The floor keeps automatic derivatives finite at zero airspeed (|u| u is C¹ there); absorbed elsewhere.
    speed = (np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + SPEED_FLOOR_SQUARED_M2_S2)
             if has_coefficients(k.body) else 0.0)
    f = [-(k.rotor[i] + k.body[i] * speed) * u[i] for i in range(3)]
    if has_coefficients(k.lift):  # the thrust's gain with the speed across the rotor discs
        f[2] = f[2] + k.lift[0] * (u[0] * u[0] + u[1] * u[1])
    return f


def _along(u: np.ndarray, directions: list, k: DragCoefficients, orders: int) -> list:
    """``f(u + x t)`` for several directions ``x`` at once, as jets of ``orders`` coefficients whose entries
    hold one value per direction (``directions[i]`` : component ``i`` of each): per component of ``f``,
    ``[f, J_f x, H_f[x, x]/2]``. Each direction is its own univariate series, so one evaluation gives them all."""
    zero = 0.0 * np.asarray(directions[0])
    jets = [Jet([u[i], np.asarray(directions[i]) + zero] + [zero] * (orders - 2)) for i in range(3)]
    return [component.c for component in drag_force_of(jets, k)]


def _unit_directions(u: np.ndarray, extra: np.ndarray | None = None) -> list:
    """Per component ``i``, the entries ``e_i`` of the three unit directions (then ``extra[i]``), of ``u``'s
    scalar type."""
    zero = 0.0 * u[0]
    return [np.array([zero + (1.0 if i == j else 0.0) for j in range(3)] + ([extra[i]] if extra is not None else []))
            for i in range(3)]


def drag_force_jacobian(u: np.ndarray, k: DragCoefficients) -> list:
    """``J_f = ∂f/∂u`` (3 × 3 nested rows; N per m/s) at ``u`` (3, m/s, body), from one evaluation of
    :func:`drag_force_of` on jets along the three axes."""
    rows = _along(u, _unit_directions(u), k, 2)
    return [[rows[i][1][j] for j in range(3)] for i in range(3)]


def drag_force_body(u: np.ndarray, params: MulticopterParams) -> np.ndarray:
    """The drag force ``f(u)`` (N, body axes) at body air velocity ``u`` (m/s, body axes): :func:`drag_force_of`
    with the drag ``params.drag_model`` switches on (zero without drag)."""
    coefficients = drag_coefficients(params)
    if coefficients is None:
        return 0.0 * np.asarray(u)
    return np.array(drag_force_of(u, coefficients))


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
    k = drag_coefficients(params)
    if k is None:
        return None
    inverse_mass = 1.0 / params.mass_kg
    air = None if air_motion_W is None else np.asarray(air_motion_W)
    u = matTvec(R_WM, v_W if air is None else v_W - air[AIR_VELOCITY])
    f = np.array(drag_force_of(u, k))
    a_d = matvec(R_WM, f) * inverse_mass
    if thrust_acceleration_W is None:
        return DragDerivatives(f, a_d, None, None, None)
    a_relative = thrust_acceleration_W + a_d
    a_body = matTvec(R_WM, a_relative if air is None else a_relative - air[AIR_ACCELERATION])
    u_rate = a_body - cross(w, u)
    # One evaluation of the force on jets along the three axes and along u̇: J_f, J_f u̇ and H_f[u̇, u̇].
    series = _along(u, _unit_directions(u, u_rate), k, 3)
    J = [[series[i][1][j] for j in range(3)] for i in range(3)]

    def jacobian(direction):  # J_f x
        return np.array([J[i][0] * direction[0] + J[i][1] * direction[1] + J[i][2] * direction[2]
                         for i in range(3)])

    w_x_f = cross(w, f)
    J_u_rate = np.array([series[i][1][3] for i in range(3)])
    jerk = matvec(R_WM, w_x_f + J_u_rate) * inverse_mass
    if thrust_jerk_W is None:
        return DragDerivatives(f, a_d, jerk, None, None)
    j_relative = thrust_jerk_W + jerk if air is None else thrust_jerk_W + jerk - air[AIR_JERK]
    u_ddot_0 = matTvec(R_WM, j_relative) - cross(w, a_body) - cross(w, u_rate)
    curvature = np.array([2.0 * series[i][2][3] for i in range(3)])  # H_f[u̇, u̇]
    snap = cross(w, w_x_f) + 2.0 * cross(w, J_u_rate) + jacobian(u_ddot_0) + curvature
    skew_u, skew_f = _skew_product(u), _skew_product(f)
    coupling = [[J[i][0] * skew_u[0][j] + J[i][1] * skew_u[1][j] + J[i][2] * skew_u[2][j] - skew_f[i][j]
                 for j in range(3)] for i in range(3)]  # M = J_f [u]× − [f]×
    return DragDerivatives(f, a_d, jerk, snap, coupling)
