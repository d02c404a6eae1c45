"""The aircraft's aerodynamic loads: air data, the coefficient tables, force and moment.

This module owns the one aerodynamic model of the project (Beard & McLain's
linear stability-derivative model, with a quadratic drag polar's terms in α, β
and δe; see ``docs/model.md``). Everything that
needs the loads derives from it:

- :func:`aerodynamic_force_moment` is scalar-generic (float, AutoDiffXd,
  Expression, Taylor jets and the Taylor tape's tracers), so the plant, its
  ``ToAutoDiffXd``/``ToSymbolic`` forms, fast mode's compiled aircraft and the
  camera extractor's generated Taylor code all evaluate this function;
- :class:`AeroTables` is the coefficient table it reads: every coefficient is
  one entry ``(load row, feature column)`` of :data:`COEFFICIENT_LAYOUT`.

The book works in FRD body axes (x forward, y right, z down): velocities and
rates are mapped from FLU with ``diag(1, −1, −1)``, the loads computed, and
mapped back the same way. The model is singular at zero airspeed.
"""

import dataclasses

import numpy as np

from ..layouts import CONTROL_AILERON, CONTROL_ELEVATOR, CONTROL_RUDDER, FW_QUATERNION, FW_VELOCITY
from ..numerics.rotation import rotation_matrix_from_quaternion
from .params import AeroCoefficients, FixedWingParams

LOAD_ROWS = ("lift", "drag", "side", "roll", "pitch", "yaw")
"""Rows of the tables: lift, drag, side force coefficients; rolling, pitching and yawing moment
coefficients times their reference length (b, c, b; m)."""

FEATURES = ("one", "alpha", "beta", "p_hat", "q_hat", "r_hat", "alpha_squared", "beta_squared")
"""Columns of :attr:`AeroTables.features`: 1, α, β (rad), the non-dimensional FRD rates
``p̂ = p b/(2V)``, ``q̂ = q c/(2V)``, ``r̂ = r b/(2V)``, and α², β² (rad², a drag polar's terms)."""

SURFACES = ("aileron", "elevator", "rudder", "elevator_squared")
"""Columns of :attr:`AeroTables.surfaces`: δa, δe, δr (rad) and δe² (rad², the elevator's drag)."""

COEFFICIENT_LAYOUT: dict[str, tuple[str, str]] = {
    "C_L_0": ("lift", "one"), "C_L_alpha": ("lift", "alpha"), "C_L_q": ("lift", "q_hat"),
    "C_L_delta_e": ("lift", "elevator"),
    "C_D_0": ("drag", "one"), "C_D_alpha": ("drag", "alpha"), "C_D_p": ("drag", "p_hat"),
    "C_D_q": ("drag", "q_hat"), "C_D_delta_e": ("drag", "elevator"), "C_D_beta": ("drag", "beta"),
    "C_D_alpha_squared": ("drag", "alpha_squared"), "C_D_beta_squared": ("drag", "beta_squared"),
    "C_D_delta_e_squared": ("drag", "elevator_squared"),
    "C_m_0": ("pitch", "one"), "C_m_alpha": ("pitch", "alpha"), "C_m_q": ("pitch", "q_hat"),
    "C_m_delta_e": ("pitch", "elevator"),
    "C_Y_0": ("side", "one"), "C_Y_beta": ("side", "beta"), "C_Y_p": ("side", "p_hat"),
    "C_Y_r": ("side", "r_hat"), "C_Y_delta_a": ("side", "aileron"), "C_Y_delta_r": ("side", "rudder"),
    "C_ell_0": ("roll", "one"), "C_ell_beta": ("roll", "beta"), "C_ell_p": ("roll", "p_hat"),
    "C_ell_r": ("roll", "r_hat"), "C_ell_delta_a": ("roll", "aileron"), "C_ell_delta_r": ("roll", "rudder"),
    "C_n_0": ("yaw", "one"), "C_n_beta": ("yaw", "beta"), "C_n_p": ("yaw", "p_hat"),
    "C_n_r": ("yaw", "r_hat"), "C_n_delta_a": ("yaw", "aileron"), "C_n_delta_r": ("yaw", "rudder"),
}
"""Where each field of :class:`~fwemu_drake.models.params.AeroCoefficients` sits in the tables."""


@dataclasses.dataclass(frozen=True)
class AeroTables:
    """The aircraft's coefficient tables and reference quantities, as the load function reads them."""

    features: np.ndarray
    """(6, 8): load row (:data:`LOAD_ROWS`) × feature (:data:`FEATURES`); moment rows times b, c, b (m)."""
    surfaces: np.ndarray
    """(6, 4): load row × control surface term (:data:`SURFACES`), per rad or rad²; moment rows times b, c, b
    (m)."""
    rate_lengths_m: tuple[float, float, float]
    """``(b, c, b)``: the lengths that make the FRD rates ``p, q, r`` non-dimensional (times ``1/(2V)``)."""
    half_rho_S: float
    """``½ ρ S`` (kg/m): the dynamic pressure times the wing area is ``half_rho_S · V²`` (N)."""

    def feature_terms(self, row: int) -> tuple[tuple[int, float], ...]:
        """The non-zero ``(feature column, coefficient)`` pairs of one load row."""
        return tuple((j, float(value)) for j, value in enumerate(self.features[row]) if value != 0.0)

    def surface_terms(self, row: int) -> tuple[tuple[int, float], ...]:
        """The non-zero ``(surface column, coefficient)`` pairs of one load row."""
        return tuple((j, float(value)) for j, value in enumerate(self.surfaces[row]) if value != 0.0)


def aero_tables(params: FixedWingParams) -> AeroTables:
    """Returns the coefficient tables of an aircraft (:data:`COEFFICIENT_LAYOUT` filled from ``params.aero``)."""
    lengths = {"lift": 1.0, "drag": 1.0, "side": 1.0, "roll": params.wingspan_m, "pitch": params.mean_chord_m,
               "yaw": params.wingspan_m}
    features, surfaces = np.zeros((len(LOAD_ROWS), len(FEATURES))), np.zeros((len(LOAD_ROWS), len(SURFACES)))
    for field in dataclasses.fields(AeroCoefficients):
        row, column = COEFFICIENT_LAYOUT[field.name]
        value = getattr(params.aero, field.name) * lengths[row]
        if column in FEATURES:
            features[LOAD_ROWS.index(row), FEATURES.index(column)] = value
        else:
            surfaces[LOAD_ROWS.index(row), SURFACES.index(column)] = value
    b, c = params.wingspan_m, params.mean_chord_m
    return AeroTables(features, surfaces, (b, c, b), 0.5 * params.air_density_kg_m3 * params.wing_area_m2)


def air_data(v_rel_A: np.ndarray) -> tuple[object, object, object]:
    """Returns airspeed V (m/s), angle of attack α and sideslip β (rad). Scalar-generic.

    Args:
        v_rel_A: air-relative velocity of the aircraft in body FLU axes (m/s).
    """
    u, v, w = v_rel_A[0], -v_rel_A[1], -v_rel_A[2]  # FRD components.
    airspeed = np.sqrt(u * u + v * v + w * w)
    alpha = np.arctan2(w, u)
    beta = np.arcsin(v / airspeed)
    return airspeed, alpha, beta


def air_data_of_state(x_A: np.ndarray, wind_W: np.ndarray, R_WA: np.ndarray | None = None) -> np.ndarray:
    """Returns ``[V (m/s), α, β (rad)]`` of an aircraft state in a wind ``wind_W`` (m/s, W).

    :func:`air_data` of ``v_A − R_WAᵀ w``; the state is 13 entries, or 21 with actuators (their
    outputs and rates are not read). Scalar-generic; states in columns (13 or 21, k) give (3, k). ``R_WA``: the state's attitude matrix, if the caller has it already.
    """
    if R_WA is None:
        R_WA = rotation_matrix_from_quaternion(x_A[FW_QUATERNION])
    wind_A = R_WA[0] * wind_W[0] + R_WA[1] * wind_W[1] + R_WA[2] * wind_W[2]  # R_WAᵀ w, row by row
    return np.array(air_data(x_A[FW_VELOCITY] - wind_A))


def aerodynamic_force_moment(
    v_rel_A: np.ndarray, w_A: np.ndarray, control: np.ndarray, tables: AeroTables
) -> tuple[np.ndarray, np.ndarray]:
    """Returns the aerodynamic force (N) and moment (N·m) in body FLU axes. Scalar-generic.

    Each load coefficient is linear in the features ``(1, α, β, p̂, q̂, r̂, α², β²)``
    and the surface terms ``(δa, δe, δr, δe²)`` (:class:`AeroTables`); the force is
    ``q̄S (−cos α C_D + sin α C_L, C_Y, −sin α C_D − cos α C_L)`` and the
    moment ``q̄S (b C_ℓ, c C_m, b C_n)`` in FRD, with ``q̄S = ½ ρ S V²``.
    Thrust is not included.

    Args:
        v_rel_A: air-relative velocity, body FLU (m/s).
        w_A: body angular velocity ``ω_A``, FLU (rad/s).
        control: ``u_A = [F, δa, δe, δr]`` (N, rad, rad, rad); F is unused here.
        tables: the aircraft's coefficient tables (:func:`aero_tables`).
    """
    airspeed, alpha, beta = air_data(v_rel_A)
    half_over_V = 0.5 / airspeed
    b, c, b_yaw = tables.rate_lengths_m
    # FRD rates (p, q, r) = (ω_x, −ω_y, −ω_z), made non-dimensional.
    features = (None, alpha, beta, w_A[0] * (b * half_over_V), w_A[1] * (-c * half_over_V),
                w_A[2] * (-b_yaw * half_over_V), alpha * alpha, beta * beta)
    elevator = control[CONTROL_ELEVATOR]
    surfaces = (control[CONTROL_AILERON], elevator, control[CONTROL_RUDDER], elevator * elevator)
    qbar_S = tables.half_rho_S * (v_rel_A[0] * v_rel_A[0] + v_rel_A[1] * v_rel_A[1] + v_rel_A[2] * v_rel_A[2])
    loads = []
    for row in range(len(LOAD_ROWS)):
        coefficient = 0.0
        for j, value in tables.feature_terms(row):
            coefficient = coefficient + (value if j == 0 else value * features[j])
        for j, value in tables.surface_terms(row):
            coefficient = coefficient + value * surfaces[j]
        loads.append(qbar_S * coefficient)
    lift, drag, side, roll, pitch, yaw = loads
    cos_alpha, sin_alpha = np.cos(alpha), np.sin(alpha)
    f_x = sin_alpha * lift - cos_alpha * drag
    f_z = -sin_alpha * drag - cos_alpha * lift
    return np.array([f_x, -side, -f_z]), np.array([roll, -pitch, -yaw])
