"""Vehicle parameter schemas, their YAML loading and their physical validation.

This module owns every physical parameter of the two vehicles (SPEC §2, §3):
plain dataclasses with units in the field names, loaded from YAML through
``pydrake.common.yaml.yaml_load_typed``. Before that, the raw YAML is walked
against the schema so that a misspelt key is reported with its full dotted
path and a suggestion, and after it every value is checked for physical sense
(:func:`validate_fixed_wing_params`, :func:`validate_multicopter_params`). A
required value left out stays ``nan`` and is reported as missing.

The packaged files are ``data/edge540.yaml`` (Zivko Edge 540, the paper's
table) and ``data/alta_x.yaml`` (Freefly Alta X).
"""

import copy
import dataclasses
import difflib
import math
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed

DATA_DIR = Path(__file__).resolve().parent / "data"

_NAN = math.nan


class ParameterError(ValueError):
    """A parameter or scenario value is missing, unknown or non-physical."""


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
class FixedWingParams:
    """Rigid-body and aerodynamic parameters of the fixed-wing aircraft (SPEC §2)."""

    name: str = "fixed_wing"
    mass_kg: float = _NAN
    inertia_diagonal_kg_m2: list[float] = dataclasses.field(default_factory=list)
    inertia_xz_kg_m2: float = 0.0
    wingspan_m: float = _NAN
    wing_area_m2: float = _NAN
    mean_chord_m: float = _NAN
    max_speed_m_s: float = _NAN
    air_density_kg_m3: float = 1.225
    gravity_m_s2: float = 9.81
    aero: AeroCoefficients = dataclasses.field(default_factory=AeroCoefficients)

    def inertia_matrix_kg_m2(self) -> np.ndarray:
        """Returns the 3×3 body inertia ``J_A`` (FLU axes, kg·m²)."""
        Jxx, Jyy, Jzz = self.inertia_diagonal_kg_m2
        # J_xz keeps its sign under FRD→FLU (y and z both flip).
        return np.array(
            [[Jxx, 0.0, -self.inertia_xz_kg_m2], [0.0, Jyy, 0.0], [-self.inertia_xz_kg_m2, 0.0, Jzz]]
        )


@dataclasses.dataclass
class MulticopterParams:
    """Rigid-body parameters of the multicopter with its gimbal (SPEC §3)."""

    name: str = "multicopter"
    mass_kg: float = _NAN
    inertia_diagonal_kg_m2: list[float] = dataclasses.field(default_factory=list)
    gravity_m_s2: float = 9.81
    max_takeoff_mass_kg: float = _NAN
    """Published maximum take-off mass; reported against, never enforced."""

    def inertia_matrix_kg_m2(self) -> np.ndarray:
        """Returns the 3×3 body inertia ``J_M`` (FLU axes, kg·m²)."""
        return np.diag(np.asarray(self.inertia_diagonal_kg_m2, dtype=float))

    def max_thrust_N(self) -> float:
        """Returns the thrust that lifts the published maximum take-off mass (N)."""
        return self.max_takeoff_mass_kg * self.gravity_m_s2


def check_yaml_keys(raw: object, schema: type, where: str) -> None:
    """Raises :class:`ParameterError` for any key of ``raw`` unknown to ``schema``.

    Args:
        raw: the parsed YAML mapping (nested dicts and lists).
        schema: the dataclass that the mapping must fit.
        where: dotted path of ``raw`` for the error message ("" at the top).
    """
    if not dataclasses.is_dataclass(schema):
        return
    if raw is None:
        return
    if not isinstance(raw, dict):
        raise ParameterError(
            f"'{where or schema.__name__}' must be a mapping of keys to values, got {raw!r}"
        )
    hints = typing.get_type_hints(schema)
    names = [f.name for f in dataclasses.fields(schema)]
    for key, value in raw.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in names:
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ParameterError(f"unknown key '{path}'{hint}; known keys: {', '.join(names)}")
        field_type = hints[key]
        if dataclasses.is_dataclass(field_type):
            check_yaml_keys(value, field_type, path)
        elif typing.get_origin(field_type) is list and isinstance(value, list):
            (item_type,) = typing.get_args(field_type)
            for i, item in enumerate(value):
                check_yaml_keys(item, item_type, f"{path}[{i}]")


def load_typed(schema: type, *, filename: str | Path | None = None, data: str | None = None):
    """Loads YAML into a dataclass with strict keys and errors that name the field.

    Args:
        schema: the dataclass type.
        filename: a YAML file to read, or
        data: YAML text.

    Returns:
        A ``schema`` instance.

    Raises:
        ParameterError: malformed YAML, unknown key, or a value of the wrong type.
    """
    source = str(filename) if filename is not None else "<yaml text>"
    try:
        text = Path(filename).read_text() if filename is not None else data
    except OSError as e:
        raise ParameterError(f"cannot read {source}: {e.strerror}") from None
    # Parsing costs ~5 ms a file and every run reads the same few files several times:
    # results are kept per (schema, text) and handed out as copies.
    key = (schema, text)
    if key not in _LOADED:
        _LOADED[key] = _parse_typed(schema, source, text)
    return copy.deepcopy(_LOADED[key])


_LOADED: dict = {}


def clear_load_cache() -> None:
    """Forgets the parsed files (:func:`load_typed` keeps them), e.g. to time a cold start."""
    _LOADED.clear()


def _parse_typed(schema: type, source: str, text: str):
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ParameterError(f"{source} is not valid YAML: {e}") from None
    check_yaml_keys(raw, schema, "")
    try:
        return yaml_load_typed(schema=schema, data=text)
    except Exception as e:  # yaml_load_typed reports type errors without a path.
        raise ParameterError(f"{source}: {e}") from None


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
    _require_positive(params.air_density_kg_m3, "air_density_kg_m3")
    _require_positive(params.gravity_m_s2, "gravity_m_s2")
    for field in dataclasses.fields(AeroCoefficients):
        _require_finite(getattr(params.aero, field.name), f"aero.{field.name}")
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
    return params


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
