"""Scenario files: one dataclass schema, YAML loading with overrides, validation.

This module owns what a scenario may say (SPEC §8): the aircraft's start and
trim, the pilot's input steps, both lever arms, the multicopter's initial
offset, the controller poles, Drake's ``SimulatorConfig`` for the integrator,
the duration, and the run's limits for singularity and divergence detection.
:func:`load_scenario` reads a file, applies ``--set`` override text (YAML
merged over the file, key by key) and validates every value before any
simulation starts.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml
from pydrake.systems.analysis import SimulatorConfig

from .dfl_controller import ControllerGains, _coefficients
from .params import (
    FixedWingParams,
    MulticopterParams,
    ParameterError,
    check_yaml_keys,
    load_fixed_wing_params,
    load_multicopter_params,
    load_typed,
)


@dataclasses.dataclass
class PilotStep:
    """From ``time_s`` on, the given inputs replace the previous ones (others are kept)."""

    time_s: float = math.nan
    thrust_N: float | None = None
    aileron_rad: float | None = None
    elevator_rad: float | None = None
    rudder_rad: float | None = None


@dataclasses.dataclass
class AircraftSetup:
    """The aircraft: parameters, camera, and its trimmed start."""

    params_file: str = ""
    """Parameter YAML; empty for the packaged Edge 540. Relative to the scenario file."""
    camera_lever_arm_m: list[float] = dataclasses.field(default_factory=lambda: [1.0, 0.0, 0.3])
    """``t_AC``: camera position in the aircraft body (m, FLU)."""
    initial_position_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 200.0])
    trim_elevator_rad: float = -0.05
    """Trimmed for wings-level level flight at this elevator, heading +x."""
    initial_speed_m_s: float | None = None
    """If set, the trimmed attitude is kept but the speed replaced (a phugoid start)."""
    wind_velocity_m_s: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Constant wind in W (m/s)."""


@dataclasses.dataclass
class MulticopterSetup:
    """The multicopter: parameters, gimbal camera, and its start relative to the reference."""

    params_file: str = ""
    """Parameter YAML; empty for the packaged Alta X. Relative to the scenario file."""
    camera_lever_arm_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """``t_G``: gimbal camera position in the multicopter body (m, FLU)."""
    initial_position_offset_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Added to the on-reference start position (m, W)."""


@dataclasses.dataclass
class RunLimits:
    """When a run stops as singular or divergent (checked at every integrator step)."""

    min_thrust_to_weight: float = 0.02
    """Stop when ``T/(m g)`` falls below this: the decoupling divides by ``T``."""
    min_abs_cos_gimbal_roll: float = 0.02
    """Stop when ``|cos φ_G|`` falls below this: the heading decoupling divides by it."""
    max_camera_position_error_m: float = 100.0
    """Stop as divergent beyond this camera position error."""
    min_airspeed_m_s: float = 5.0
    """Stop when the aircraft's airspeed falls below this (its model is singular at 0)."""


@dataclasses.dataclass
class Scenario:
    """One emulation run (see ``scenarios/*.yaml``)."""

    name: str = ""
    description: str = ""
    duration_s: float = math.nan
    transient_s: float = 0.0
    """Metrics are also reported from this time on ("after the transient")."""
    log_period_s: float = 0.01
    aircraft: AircraftSetup = dataclasses.field(default_factory=AircraftSetup)
    multicopter: MulticopterSetup = dataclasses.field(default_factory=MulticopterSetup)
    pilot: list[PilotStep] = dataclasses.field(default_factory=list)
    controller: ControllerGains = dataclasses.field(default_factory=ControllerGains)
    simulator_config: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-8,
                                                max_step_size=0.1)
    )
    limits: RunLimits = dataclasses.field(default_factory=RunLimits)
    simulation_mode: str = "python"
    """``python``: the five blocks as Python systems; ``fast``: the same model compiled
    (SymbolicVectorSystems, the reference as polynomials: see :mod:`fwemu_drake.fast`)."""


_INTEGRATORS = {"runge_kutta2", "runge_kutta3", "runge_kutta5", "bogacki_shampine3", "radau1", "radau3",
                "implicit_euler", "semi_explicit_euler", "explicit_euler", "velocity_implicit_euler"}


def _merge(base: dict, override: dict) -> dict:
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def load_scenario(filename: str | Path | None = None, *, data: str | None = None,
                  overrides: list[str] | None = None) -> Scenario:
    """Loads, merges overrides into, and validates a scenario.

    Args:
        filename: the scenario YAML, or
        data: its text.
        overrides: YAML mappings merged over it in order (``--set`` text), e.g.
            ``"multicopter: {initial_position_offset_m: [1, 0, 0.5]}"``.

    Raises:
        ParameterError: malformed YAML, unknown key, wrong type or a
            non-physical value, naming the field.
    """
    source = str(filename) if filename is not None else "<scenario text>"
    try:
        text = Path(filename).read_text() if filename is not None else data
    except OSError as e:
        raise ParameterError(f"cannot read scenario {source}: {e.strerror}") from None
    try:
        raw = yaml.safe_load(text) or {}
        for override in overrides or []:
            extra = yaml.safe_load(override)
            if not isinstance(extra, dict):
                raise ParameterError(f"--set text must be a YAML mapping, got {override!r}")
            raw = _merge(raw, extra)
    except yaml.YAMLError as e:
        raise ParameterError(f"{source} is not valid YAML: {e}") from None
    if not isinstance(raw, dict):
        raise ParameterError(f"{source}: a scenario must be a YAML mapping")
    check_yaml_keys(raw, Scenario, "")
    scenario = load_typed(Scenario, data=yaml.safe_dump(raw))
    if filename is not None:
        # Not a schema field (a file cannot set it): where relative params files are found.
        scenario.source_dir = str(Path(filename).resolve().parent)
        if not scenario.name:
            scenario.name = Path(filename).stem
    validate_scenario(scenario)
    return scenario


def _vector(values: list[float], name: str, size: int = 3) -> np.ndarray:
    if len(values) != size or not all(np.isfinite(values)):
        raise ParameterError(f"'{name}' needs {size} finite numbers, got {values}")
    return np.asarray(values, dtype=float)


def validate_scenario(scenario: Scenario) -> Scenario:
    """Checks every value of a scenario; returns it or raises ParameterError naming the field."""
    if not scenario.name:
        raise ParameterError("'name' is required")
    if not (np.isfinite(scenario.duration_s) and scenario.duration_s > 0):
        raise ParameterError(f"'duration_s' must be a positive number of seconds, got {scenario.duration_s}")
    if not (0.0 <= scenario.transient_s < scenario.duration_s):
        raise ParameterError(f"'transient_s' must lie in [0, duration_s), got {scenario.transient_s}")
    if not (np.isfinite(scenario.log_period_s) and 0 < scenario.log_period_s <= scenario.duration_s):
        raise ParameterError(f"'log_period_s' must be positive and at most duration_s, got {scenario.log_period_s}")
    _vector(scenario.aircraft.camera_lever_arm_m, "aircraft.camera_lever_arm_m")
    _vector(scenario.aircraft.initial_position_m, "aircraft.initial_position_m")
    _vector(scenario.aircraft.wind_velocity_m_s, "aircraft.wind_velocity_m_s")
    _vector(scenario.multicopter.camera_lever_arm_m, "multicopter.camera_lever_arm_m")
    _vector(scenario.multicopter.initial_position_offset_m, "multicopter.initial_position_offset_m")
    if not np.isfinite(scenario.aircraft.trim_elevator_rad) or abs(scenario.aircraft.trim_elevator_rad) > 0.6:
        raise ParameterError(
            f"'aircraft.trim_elevator_rad' must be a deflection within ±0.6 rad, got {scenario.aircraft.trim_elevator_rad}")
    speed = scenario.aircraft.initial_speed_m_s
    if speed is not None and not (np.isfinite(speed) and speed > 0):
        raise ParameterError(f"'aircraft.initial_speed_m_s' must be positive, got {speed}")
    previous = -math.inf
    for i, step in enumerate(scenario.pilot):
        where = f"pilot[{i}]"
        if not np.isfinite(step.time_s) or step.time_s < 0 or step.time_s > scenario.duration_s:
            raise ParameterError(f"'{where}.time_s' must lie in [0, duration_s], got {step.time_s}")
        if step.time_s < previous:
            raise ParameterError(f"'{where}.time_s' ({step.time_s}) is earlier than the step before it")
        previous = step.time_s
        if step.thrust_N is not None and not (np.isfinite(step.thrust_N) and step.thrust_N >= 0):
            raise ParameterError(f"'{where}.thrust_N' must be a non-negative thrust (N), got {step.thrust_N}")
        for field in ("aileron_rad", "elevator_rad", "rudder_rad"):
            value = getattr(step, field)
            if value is not None and not (np.isfinite(value) and abs(value) <= 0.6):
                raise ParameterError(f"'{where}.{field}' must be a deflection within ±0.6 rad, got {value}")
    _coefficients(scenario.controller)  # raises naming the channel
    config = scenario.simulator_config
    if config.integration_scheme not in _INTEGRATORS:
        raise ParameterError(
            f"'simulator_config.integration_scheme' {config.integration_scheme!r} is not one of {sorted(_INTEGRATORS)}")
    if not (config.accuracy > 0 and config.max_step_size > 0):
        raise ParameterError("'simulator_config.accuracy' and 'max_step_size' must be positive")
    if scenario.simulation_mode not in ("python", "fast"):
        raise ParameterError(f"'simulation_mode' must be 'python' or 'fast', got {scenario.simulation_mode!r}")
    limits = scenario.limits
    for field in dataclasses.fields(RunLimits):
        value = getattr(limits, field.name)
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"'limits.{field.name}' must be positive, got {value}")
    aircraft_params(scenario)
    multicopter_params(scenario)
    return scenario


def _resolve(scenario: Scenario, path: str) -> Path:
    candidate = Path(path)
    source_dir = getattr(scenario, "source_dir", "")
    if not candidate.is_absolute() and source_dir:
        candidate = Path(source_dir) / candidate
    return candidate


def aircraft_params(scenario: Scenario) -> FixedWingParams:
    """Returns the scenario's validated aircraft parameters."""
    file = scenario.aircraft.params_file
    return load_fixed_wing_params(_resolve(scenario, file) if file else None)


def multicopter_params(scenario: Scenario) -> MulticopterParams:
    """Returns the scenario's validated multicopter parameters."""
    file = scenario.multicopter.params_file
    return load_multicopter_params(_resolve(scenario, file) if file else None)
