"""Vehicle parameter schemas and their physical validation.

This module owns every physical parameter of the two vehicles: plain
dataclasses with units in the field names, loaded from YAML by the strict loader
(:func:`~fwemu_drake.strict_yaml.load_typed`: Drake's ``yaml_load_typed`` after
a strict parse and a walk against the schema, so that a duplicate or misspelt
key is reported with its full dotted path); then every value is checked for
physical sense (:func:`validate_fixed_wing_params`,
:func:`validate_multicopter_params`). A required value left out stays ``nan``
and is reported as missing.

The packaged files are ``data/edge540.yaml`` (Zivko Edge 540, the paper's
table) and ``data/alta_x.yaml`` (Freefly Alta X).
"""

import dataclasses
import functools
import math
import types
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..strict_yaml import ParameterError, load_typed

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
"""The packaged parameter files."""

_NAN = math.nan


@dataclasses.dataclass
class AeroCoefficients:
    """Beard–McLain stability and control derivatives (FRD body axes, per rad).

    Rates enter non-dimensionally: ``p̂ = p b / (2V)``, ``q̂ = q c / (2V)``,
    ``r̂ = r b / (2V)``. Signs follow the book: positive ``δe`` is trailing
    edge down (``C_m_delta_e < 0`` pitches the nose down).
    """

    C_L_0: float = _NAN
    C_L_alpha: float = _NAN
    C_L_q: float = _NAN
    C_L_delta_e: float = _NAN
    C_D_0: float = _NAN
    C_D_alpha: float = _NAN
    C_D_p: float = _NAN
    C_D_q: float = _NAN
    C_D_delta_e: float = _NAN
    C_D_beta: float = 0.0
    """Drag per rad of sideslip (a polar's odd term; 0 for a symmetric aircraft's linear model)."""
    C_D_alpha_squared: float = 0.0
    """Drag per rad² of angle of attack (a quadratic drag polar's term)."""
    C_D_beta_squared: float = 0.0
    """Drag per rad² of sideslip."""
    C_D_delta_e_squared: float = 0.0
    """Drag per rad² of elevator."""
    C_m_0: float = _NAN
    C_m_alpha: float = _NAN
    C_m_q: float = _NAN
    C_m_delta_e: float = _NAN
    C_Y_0: float = 0.0
    C_Y_beta: float = _NAN
    C_Y_p: float = _NAN
    C_Y_r: float = _NAN
    C_Y_delta_a: float = _NAN
    C_Y_delta_r: float = _NAN
    C_ell_0: float = 0.0
    C_ell_beta: float = _NAN
    C_ell_p: float = _NAN
    C_ell_r: float = _NAN
    C_ell_delta_a: float = _NAN
    C_ell_delta_r: float = _NAN
    C_n_0: float = 0.0
    C_n_beta: float = _NAN
    C_n_p: float = _NAN
    C_n_r: float = _NAN
    C_n_delta_a: float = _NAN
    C_n_delta_r: float = _NAN


@dataclasses.dataclass
class ActuatorParams:
    """Second-order actuators on the aircraft's four inputs, in the order ``[F, δa, δe, δr]``.

    Each channel follows ``ü = ω_n² (u_cmd − u) − 2 ζ ω_n u̇``: unit static gain, natural frequency
    ``ω_n`` and damping ratio ``ζ``. The defaults are those of the packaged Edge 540 (its file
    gives their sources)."""

    natural_frequency_rad_s: list[float] = dataclasses.field(default_factory=lambda: [5.0, 20.0, 20.0, 20.0])
    """``ω_n`` of the engine's thrust and of the three control surfaces (rad/s)."""
    damping_ratio: list[float] = dataclasses.field(default_factory=lambda: [1.0, 0.7, 0.7, 0.7])
    """``ζ`` of the same four channels (dimensionless)."""


PILOT_THRUST_FACTOR = 1.5
"""A pilot's thrust may reach this many times the aircraft's ``max_thrust_N``: the model takes the thrust as
an input, without a propeller's loss with speed, and a scenario may ask a little beyond the rated figure;
an order of magnitude beyond it is a mistake."""
MAX_MODEL_DEFLECTION_RAD = 0.6
"""The largest surface deflection the linear aerodynamic model (no stall) serves (rad, about 34°)."""


@dataclasses.dataclass
class FixedWingParams:
    """Rigid-body and aerodynamic parameters of the fixed-wing aircraft (SI units in the names)."""

    name: str = "fixed_wing"
    mass_kg: float = _NAN
    inertia_diagonal_kg_m2: list[float] = dataclasses.field(default_factory=list)
    inertia_xz_kg_m2: float = 0.0
    wingspan_m: float = _NAN
    wing_area_m2: float = _NAN
    mean_chord_m: float = _NAN
    max_speed_m_s: float = _NAN
    max_thrust_N: float = _NAN
    """The largest thrust the aircraft's engine gives (N; NaN: not given): a pilot's thrust may reach
    :data:`PILOT_THRUST_FACTOR` times it."""
    max_deflection_rad: list[float] = dataclasses.field(default_factory=lambda: [0.6, 0.6, 0.6])
    """The largest deflection of the aileron, elevator and rudder either way (rad): a pilot's command stays
    within it."""
    air_density_kg_m3: float = 1.225
    gravity_m_s2: float = 9.81
    aero: AeroCoefficients = dataclasses.field(default_factory=AeroCoefficients)
    actuators: ActuatorParams = dataclasses.field(default_factory=ActuatorParams)
    """The input actuators (used when a scenario or block switches them on)."""

    def inertia_matrix_kg_m2(self) -> np.ndarray:
        """Returns the 3×3 body inertia ``J_A`` (FLU axes, kg·m²)."""
        Jxx, Jyy, Jzz = self.inertia_diagonal_kg_m2
        # The file's J_xz is Beard & McLain's, in FRD, where the tensor's xz entry is −J_xz. FLU = diag(1, −1, −1)
        # FRD flips y and z, so the xz entry changes sign: +J_xz in FLU.
        Jxz = self.inertia_xz_kg_m2
        return np.array([[Jxx, 0.0, Jxz], [0.0, Jyy, 0.0], [Jxz, 0.0, Jzz]])


@dataclasses.dataclass
class RotorParams:
    """The multicopter's rotors (SI units in the names): ``count`` rotors evenly on a circle of radius
    ``arm_length_m`` in the body's x–y plane (FLU), rotor ``k`` at azimuth ``first_rotor_azimuth_deg + k ·
    360°/count`` from body x towards body y, spins alternating. NaN: not given (the feasibility check then
    refuses by name)."""

    count: int = 4
    arm_length_m: float = _NAN
    first_rotor_azimuth_deg: float = 45.0
    first_rotor_spin: int = 1
    """+1: the first rotor turns counter-clockwise seen from above, so its drag torque on the body is
    ``−k_Q f`` about body z; −1 the reverse."""
    torque_per_thrust_m: float = _NAN
    """``k_Q``: a rotor's drag torque per newton of its thrust (m)."""
    min_thrust_N: float = 0.0
    """Per rotor (N): a fixed-pitch rotor pushes only one way."""
    max_thrust_N: float = _NAN
    """Per rotor (N)."""
    motor_time_constant_s: float = _NAN
    """The first-order lag from commanded to produced thrust (s)."""


DRAG_MODELS = ("none", "rotor", "rotor_and_body", "rotor_and_lift")
"""Which of the multicopter's drag forces act (:class:`DragParams`, ``MulticopterParams.drag_model``)."""


@dataclasses.dataclass
class DragParams:
    """The multicopter's aerodynamic drag coefficients, in body axes (FLU), with ``u = R_WMᵀ (v_WM − w)`` the
    body's velocity through the air:

    - rotor drag ``−D u`` (Faessler et al., RA-L 2018), ``D = diag(rotor_kg_s)`` (N per m/s);
    - body drag ``−|u| C u`` (rotorpy's parasitic drag), ``C = diag(body_kg_m)`` (N per (m/s)²);
    - translational lift ``k_h (u_x² + u_y²) e3`` (Faessler et al.'s thrust model), ``k_h =
      translational_lift_kg_m[0]`` (N per (m/s)²).
    """

    rotor_kg_s: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    body_kg_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    translational_lift_kg_m: list[float] = dataclasses.field(default_factory=lambda: [0.0])

    @classmethod
    @functools.cache
    def sizes(cls) -> Mapping[str, int]:
        """Each coefficient field's number of coefficients (its default's), in field order (computed once: the
        plant and the law read it at every evaluation; read-only)."""
        return types.MappingProxyType({field.name: len(field.default_factory()) for field in dataclasses.fields(cls)})

    def flat(self) -> list:
        """Every coefficient, field after field (:meth:`sizes`), of any scalar type."""
        return [value for name in self.sizes() for value in getattr(self, name)]

    @classmethod
    def from_flat(cls, values) -> "DragParams":
        """The coefficients :meth:`flat` lists, back into their fields."""
        fields, start = {}, 0
        for name, size in cls.sizes().items():
            fields[name], start = list(values[start:start + size]), start + size
        return cls(**fields)

    def scaled(self, factor: float) -> "DragParams":
        """Every coefficient times ``factor`` (a plant's ``drag_scale``)."""
        return DragParams.from_flat([factor * value for value in self.flat()])


@dataclasses.dataclass
class GimbalLimits:
    """The gimbal's joint ranges and rate limit (deg, deg/s). NaN: not given."""

    roll_range_deg: list[float] = dataclasses.field(default_factory=lambda: [_NAN, _NAN])
    pitch_range_deg: list[float] = dataclasses.field(default_factory=lambda: [_NAN, _NAN])
    max_rate_deg_s: float = _NAN


@dataclasses.dataclass
class MulticopterParams:
    """Rigid-body parameters of the multicopter with its gimbal (SI units in the names)."""

    name: str = "multicopter"
    mass_kg: float = _NAN
    inertia_diagonal_kg_m2: list[float] = dataclasses.field(default_factory=list)
    gravity_m_s2: float = 9.81
    max_takeoff_mass_kg: float = _NAN
    """Published maximum take-off mass; reported against, never enforced."""
    max_speed_m_s: float = _NAN
    """The largest speed the vehicle may fly (m/s; NaN: not given)."""
    max_body_rate_deg_s: float = _NAN
    """The largest body rate ``|ω_M|`` its flight controller allows (deg/s; NaN: not given)."""
    max_tilt_deg: float = _NAN
    """The largest tilt of its thrust axis from the vertical (deg; NaN: not given)."""
    rotors: RotorParams = dataclasses.field(default_factory=RotorParams)
    gimbal_limits: GimbalLimits = dataclasses.field(default_factory=GimbalLimits)
    drag: DragParams = dataclasses.field(default_factory=DragParams)
    """The drag coefficients the vehicle has; ``drag_model`` says which act."""
    drag_model: str = "none"
    """One of :data:`DRAG_MODELS`: ``none`` (the paper's model) or the drag forces that act (:class:`DragParams`,
    :data:`~fwemu_drake.models.drag.DRAG_MODEL_KINDS`). The plant and the controller both use it, so the
    emulation stays exact."""

    def inertia_matrix_kg_m2(self) -> np.ndarray:
        """Returns the 3×3 body inertia ``J_M`` (FLU axes, kg·m²)."""
        return np.diag(np.asarray(self.inertia_diagonal_kg_m2, dtype=float))

    def max_thrust_N(self) -> float:
        """Returns the thrust that lifts the published maximum take-off mass (N)."""
        return self.max_takeoff_mass_kg * self.gravity_m_s2


def _require_finite(value: float, name: str) -> None:
    if value is None or not np.isfinite(value):
        raise ParameterError(f"missing or non-finite required value '{name}' (got {value})")


def _require_positive(value: float, name: str) -> None:
    _require_finite(value, name)
    if value <= 0.0:
        raise ParameterError(f"'{name}' must be positive, got {value}")


def _validate_inertia(params: FixedWingParams | MulticopterParams, name: str) -> None:
    diagonal = params.inertia_diagonal_kg_m2
    if len(diagonal) != 3:
        raise ParameterError(f"'{name}' needs 3 values (Jxx, Jyy, Jzz) in kg·m², got {list(diagonal)}")
    for i, value in enumerate(diagonal):
        _require_positive(value, f"{name}[{i}]")
    eigenvalues = np.linalg.eigvalsh(params.inertia_matrix_kg_m2())
    if eigenvalues.min() <= 0.0:
        raise ParameterError(f"'{name}': the inertia matrix is not positive definite (eigenvalues {eigenvalues})")
    a, b, c = sorted(eigenvalues)
    if c > a + b + 1e-12 * c:
        raise ParameterError(
            f"'{name}': principal moments {eigenvalues} violate the triangle inequality "
            "(no rigid body has them)"
        )


def validate_fixed_wing_params(params: FixedWingParams) -> FixedWingParams:
    """Checks every value for physical sense; returns ``params`` or raises ParameterError."""
    _require_positive(params.mass_kg, "mass_kg")
    _require_finite(params.inertia_xz_kg_m2, "inertia_xz_kg_m2")
    _validate_inertia(params, "inertia_diagonal_kg_m2")
    _require_positive(params.wingspan_m, "wingspan_m")
    _require_positive(params.wing_area_m2, "wing_area_m2")
    _require_positive(params.mean_chord_m, "mean_chord_m")
    _require_positive(params.max_speed_m_s, "max_speed_m_s")
    _validate_given_positive(params.max_thrust_N, "max_thrust_N")
    deflections = params.max_deflection_rad
    if len(deflections) != 3:
        raise ParameterError(f"'max_deflection_rad' needs 3 values (aileron, elevator, rudder), got {list(deflections)}")
    for i, value in enumerate(deflections):
        _require_positive(value, f"max_deflection_rad[{i}]")
        if value > MAX_MODEL_DEFLECTION_RAD:
            raise ParameterError(f"'max_deflection_rad[{i}]' must be at most {MAX_MODEL_DEFLECTION_RAD} rad (the "
                                 f"linear aerodynamic model's range), got {value}")
    _require_positive(params.air_density_kg_m3, "air_density_kg_m3")
    _require_positive(params.gravity_m_s2, "gravity_m_s2")
    for field in dataclasses.fields(AeroCoefficients):
        _require_finite(getattr(params.aero, field.name), f"aero.{field.name}")
    for name in ("natural_frequency_rad_s", "damping_ratio"):
        values = getattr(params.actuators, name)
        if len(values) != 4:
            raise ParameterError(f"'actuators.{name}' needs 4 values (thrust, aileron, elevator, rudder), "
                                 f"got {list(values)}")
        for i, value in enumerate(values):
            _require_positive(value, f"actuators.{name}[{i}]")
    return params


def validate_multicopter_params(params: MulticopterParams) -> MulticopterParams:
    """Checks every value for physical sense; returns ``params`` or raises ParameterError."""
    _require_positive(params.mass_kg, "mass_kg")
    _validate_inertia(params, "inertia_diagonal_kg_m2")
    _require_positive(params.gravity_m_s2, "gravity_m_s2")
    _require_positive(params.max_takeoff_mass_kg, "max_takeoff_mass_kg")
    if params.max_takeoff_mass_kg < params.mass_kg:
        raise ParameterError(
            f"'max_takeoff_mass_kg' ({params.max_takeoff_mass_kg}) is below 'mass_kg' ({params.mass_kg})"
        )
    _validate_given_positive(params.max_speed_m_s, "max_speed_m_s")
    _validate_given_positive(params.max_body_rate_deg_s, "max_body_rate_deg_s")
    _validate_given_positive(params.max_tilt_deg, "max_tilt_deg")
    if np.isfinite(params.max_tilt_deg) and params.max_tilt_deg > 180.0:
        raise ParameterError(f"'max_tilt_deg' must be at most 180 (deg), got {params.max_tilt_deg}")
    rotors = params.rotors
    if isinstance(rotors.count, bool) or not isinstance(rotors.count, int) or rotors.count < 4 or rotors.count % 2:
        raise ParameterError(f"'rotors.count' must be an even integer of at least 4, got {rotors.count!r}")
    if rotors.first_rotor_spin not in (1, -1):
        raise ParameterError(f"'rotors.first_rotor_spin' must be 1 or -1, got {rotors.first_rotor_spin!r}")
    _require_finite(rotors.first_rotor_azimuth_deg, "rotors.first_rotor_azimuth_deg")
    for name in ("arm_length_m", "torque_per_thrust_m", "max_thrust_N"):
        _validate_given_positive(getattr(rotors, name), f"rotors.{name}")
    _validate_given_positive(rotors.motor_time_constant_s, "rotors.motor_time_constant_s", allow_zero=True)
    _require_finite(rotors.min_thrust_N, "rotors.min_thrust_N")
    if rotors.min_thrust_N < 0.0 or (np.isfinite(rotors.max_thrust_N) and rotors.min_thrust_N >= rotors.max_thrust_N):
        raise ParameterError(f"'rotors.min_thrust_N' must be non-negative and below 'rotors.max_thrust_N', got "
                             f"{rotors.min_thrust_N}")
    limits = params.gimbal_limits
    for name in ("roll_range_deg", "pitch_range_deg"):
        values = getattr(limits, name)
        if len(values) != 2:
            raise ParameterError(f"'gimbal_limits.{name}' needs [min, max] (deg), got {list(values)}")
        if all(np.isfinite(values)) and not values[0] < values[1]:
            raise ParameterError(f"'gimbal_limits.{name}' must be [min, max] with min < max, got {list(values)}")
        if np.isfinite(values).sum() == 1 or any(np.isinf(values)):
            raise ParameterError(f"'gimbal_limits.{name}' must give both ends as finite numbers, got {list(values)}")
    _validate_given_positive(limits.max_rate_deg_s, "gimbal_limits.max_rate_deg_s")
    if params.drag_model not in DRAG_MODELS:
        raise ParameterError(f"'drag_model' must be one of {list(DRAG_MODELS)}, got {params.drag_model!r}")
    for name, size in DragParams.sizes().items():
        values = getattr(params.drag, name)
        if len(values) != size:
            axes = " (body x, y, z)" if size == 3 else ""
            raise ParameterError(f"'drag.{name}' needs {size} coefficient{'s' if size > 1 else ''}{axes}, got "
                                 f"{list(values)}")
        for i, value in enumerate(values):
            _require_finite(value, f"drag.{name}[{i}]")
            if value < 0.0:
                raise ParameterError(f"'drag.{name}[{i}]' must be non-negative (the drag models' signs are fixed: "
                                     f"docs/model.md), got {value}")
    return params


def _validate_given_positive(value: float, name: str, allow_zero: bool = False) -> None:
    """A value that may be left out (NaN) but, where given, is finite and positive (or zero)."""
    if value is not None and np.isnan(value):
        return
    _require_finite(value, name)
    if value < 0.0 or (value == 0.0 and not allow_zero):
        raise ParameterError(f"'{name}' must be {'non-negative' if allow_zero else 'positive'}, got {value}")


def load_fixed_wing_params(filename: str | Path | None = None, *, data: str | None = None) -> FixedWingParams:
    """Loads and validates aircraft parameters (default: the packaged Edge 540)."""
    if filename is None and data is None:
        filename = DATA_DIR / "edge540.yaml"
    return validate_fixed_wing_params(load_typed(FixedWingParams, filename=filename, data=data))


def load_multicopter_params(filename: str | Path | None = None, *, data: str | None = None) -> MulticopterParams:
    """Loads and validates multicopter parameters (default: the packaged Alta X)."""
    if filename is None and data is None:
        filename = DATA_DIR / "alta_x.yaml"
    return validate_multicopter_params(load_typed(MulticopterParams, filename=filename, data=data))
