"""A sweep's specification: its YAML, checked strictly, and the seeded draw of every run's parameters.

This module owns :class:`SweepSpec` (:func:`load_sweep`), the distributions a parameter may follow
(:data:`DISTRIBUTIONS`) and :func:`sweep_cases`, which turns a spec into one :class:`SweepCase` per run. A
run's values come from its own generator, seeded by ``(seed, run, parameter)``: they do not depend on the
number of workers, on the order the runs finish in, or on the other parameters. Every run's scenario is
loaded and validated here, before any simulation starts. The file format is in ``docs/sweeps.md``.
"""

import dataclasses
import hashlib
import math
import re
from pathlib import Path

import numpy as np
import yaml

from ..strict_yaml import ParameterError, parse_yaml, read_text
from ..run.simulate import BACKENDS
from ..scenario import load_scenario, resolve
from ..scenario.schema import Scenario

DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "integers", "choice")
"""``uniform: [low, high]``, ``log_uniform: [low, high]`` (both > 0), ``normal: [mean, std]`` (each a number,
or lists of one length for a vector field), ``integers: [low, high]`` (``low ≤ k < high``), ``choice: [v₁, …]``
(any YAML values, equally likely)."""
SIMULATION_MODES = ("auto", "python", "fast")
"""``auto``: each run in the first backend of :data:`AUTO_PREFERENCE` that can run its scenario
(``docs/sweeps.md``)."""

AUTO_PREFERENCE = ("fast", "python")
"""The backends ``auto`` mode tries, fastest first."""
DEFAULT_METRICS = (
    "camera_position_error_max_m", "camera_position_error_rms_m",
    "camera_position_error_max_after_transient_m", "camera_position_error_rms_after_transient_m",
    "camera_attitude_error_max_deg", "camera_attitude_error_rms_deg",
    "camera_attitude_error_max_after_transient_deg", "camera_attitude_error_rms_after_transient_deg",
    "thrust_to_weight_min", "thrust_to_weight_max", "multicopter_tilt_max_deg", "multicopter_body_rate_max_deg_s",
    "simulated_time_s", "integrator_steps", "within_vehicle_envelope",
)
"""The metrics of ``metrics.json`` every sweep table holds (``metrics:`` adds more)."""
_FIELD = re.compile(r"^[a-z_][a-z0-9_]*(\.[a-z_][a-z0-9_]*)*(\[[0-9]+\])?$")
_SPEC_KEYS = {"name", "description", "scenario", "runs", "seed", "set", "simulation_mode", "parameters", "metrics"}


@dataclasses.dataclass(frozen=True)
class SweepParameter:
    """One varied scenario field: ``field`` (dotted, with an optional ``[i]`` entry of a list), its distribution
    and that distribution's arguments."""

    field: str
    distribution: str
    arguments: object


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file."""

    name: str
    description: str
    scenario_file: Path
    """The base scenario (absolute)."""
    runs: int
    seed: int
    overrides: tuple[str, ...]
    """``--set`` texts applied to every run before its parameters."""
    simulation_mode: str
    parameters: tuple[SweepParameter, ...]
    metrics: tuple[str, ...]
    """The metrics recorded: :data:`DEFAULT_METRICS` and the file's ``metrics``."""
    fingerprint: str
    """SHA-256 of what decides each run's results (the sweep's settings but its number of runs, and the base
    scenario's text): a folder holding a sweep of another fingerprint is never resumed into; one of the same
    fingerprint is resumed with any number of runs."""


@dataclasses.dataclass(frozen=True)
class SweepCase:
    """One run of a sweep, all a worker needs: picklable, and complete without the spec."""

    run: int
    scenario_file: str
    overrides: tuple[str, ...]
    """The spec's overrides, then the run's parameters as one YAML mapping (and its simulation mode)."""
    values: dict
    """The drawn value of each parameter, by field (floats, ints, or lists of them)."""
    simulation_mode: str
    metrics: tuple[str, ...]
    shared_key: str | None = None
    """The run's backend's :meth:`~fwemu_drake.run.backend.Backend.shared_key` (fast mode: its aircraft flight):
    the sweep runs cases of one key one after another, so a worker reuses what they share."""


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ParameterError(message)


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_distribution(where: str, raw: object) -> tuple[str, object]:
    _require(isinstance(raw, dict) and len(raw) == 1,
             f"{where} must be a mapping with one distribution ({', '.join(DISTRIBUTIONS)}), got {raw!r}")
    (kind, arguments), = raw.items()
    _require(kind in DISTRIBUTIONS, f"{where}: unknown distribution {kind!r} (one of {list(DISTRIBUTIONS)})")
    where = f"{where}.{kind}"
    if kind == "choice":
        _require(isinstance(arguments, list) and len(arguments) >= 1, f"{where} must list one or more values")
        return kind, arguments
    _require(isinstance(arguments, list) and len(arguments) == 2, f"{where} must be [a, b], got {arguments!r}")
    first, second = arguments
    if kind == "integers":
        _require(all(isinstance(v, int) and not isinstance(v, bool) for v in arguments) and first < second,
                 f"{where} must be two integers [low, high) with low < high, got {arguments!r}")
        return kind, arguments
    vector = isinstance(first, list)
    if vector:
        _require(isinstance(second, list) and len(first) == len(second) and len(first) > 0
                 and all(_number(v) for v in first + second),
                 f"{where} must be two lists of finite numbers of one length, got {arguments!r}")
    else:
        _require(_number(first) and _number(second), f"{where} must be two finite numbers, got {arguments!r}")
    low, high = (np.asarray(first, dtype=float), np.asarray(second, dtype=float))
    if kind == "normal":
        _require(bool(np.all(high >= 0.0)), f"{where}: the standard deviation must be non-negative, got {second!r}")
    else:
        _require(bool(np.all(low < high)), f"{where}: low must be below high, got {arguments!r}")
        if kind == "log_uniform":
            _require(bool(np.all(low > 0.0)), f"{where}: log_uniform needs positive bounds, got {arguments!r}")
    return kind, arguments


def fingerprint_of(settings: dict, scenario_text: str) -> str:
    """SHA-256 (hex) of a sweep's canonical settings and its base scenario's text."""
    canonical = yaml.safe_dump(settings, sort_keys=True) + "\n---\n" + scenario_text
    return hashlib.sha256(canonical.encode()).hexdigest()


def load_sweep(filename: str | Path) -> SweepSpec:
    """Reads and checks a sweep file; raises ParameterError naming the file and the key.

    Every run's parameters are then drawn and its scenario validated by :func:`sweep_cases`.
    """
    source = str(filename)
    raw = parse_yaml(read_text(filename, "sweep"), source)
    _require(isinstance(raw, dict), f"sweep {source} must be a YAML mapping of keys to values")
    unknown = sorted(set(raw) - _SPEC_KEYS)
    if unknown:
        raise ParameterError(f"sweep {source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_SPEC_KEYS))})")
    _require(isinstance(raw.get("scenario"), str) and raw["scenario"],
             f"sweep {source}: 'scenario' (the base scenario file) is required")
    base = Path(filename).resolve().parent
    scenario_file = (base / raw["scenario"]).resolve()
    runs, seed = raw.get("runs"), raw.get("seed", 0)
    _require(isinstance(runs, int) and not isinstance(runs, bool) and runs >= 1,
             f"sweep {source}: 'runs' must be a positive integer, got {runs!r}")
    _require(isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0,
             f"sweep {source}: 'seed' must be a non-negative integer, got {seed!r}")
    overrides = raw.get("set", [])
    _require(isinstance(overrides, list) and all(isinstance(o, str) for o in overrides),
             f"sweep {source}: 'set' must be a list of YAML texts (as fwemu run --set), got {overrides!r}")
    mode = raw.get("simulation_mode", "auto")
    _require(mode in SIMULATION_MODES, f"sweep {source}: 'simulation_mode' must be one of {list(SIMULATION_MODES)}, "
                                       f"got {mode!r}")
    parameters_raw = raw.get("parameters", {})
    _require(isinstance(parameters_raw, dict), f"sweep {source}: 'parameters' must map scenario fields to "
                                                "distributions")
    parameters = []
    for field, distribution in parameters_raw.items():
        _require(isinstance(field, str) and bool(_FIELD.match(field)),
                 f"sweep {source}: parameter {field!r} is not a dotted scenario field (e.g. "
                 "multicopter.wind_velocity_m_s[0])")
        kind, arguments = _check_distribution(f"sweep {source}: parameters.{field}", distribution)
        parameters.append(SweepParameter(field, kind, arguments))
    metrics = raw.get("metrics", [])
    _require(isinstance(metrics, list) and all(isinstance(m, str) for m in metrics),
             f"sweep {source}: 'metrics' must be a list of metric names, got {metrics!r}")
    name = raw.get("name", Path(filename).stem)
    _require(isinstance(name, str) and bool(re.match(r"^[A-Za-z0-9_.-]+$", name)) and name not in (".", ".."),
             f"sweep {source}: 'name' must be a plain name (it names the default output folder), got {name!r}")
    # Not the number of runs: each run's draw depends on the seed and its own index only, so a sweep resumed
    # with more runs adds runs to the same sweep.
    settings = {key: raw.get(key) for key in sorted(_SPEC_KEYS - {"description", "scenario", "runs"})}
    settings["scenario"] = raw["scenario"]
    scenario_text = read_text(scenario_file, f"scenario of sweep {source}")
    return SweepSpec(name, str(raw.get("description", "")), scenario_file, runs, seed, tuple(overrides), mode,
                     tuple(parameters), tuple(dict.fromkeys([*DEFAULT_METRICS, *metrics])),
                     fingerprint_of(settings, scenario_text))


def draw(parameter: SweepParameter, generator: np.random.Generator) -> object:
    """One value of ``parameter`` from ``generator``: a float, an int, a list of floats, or a choice's value."""
    kind, arguments = parameter.distribution, parameter.arguments
    if kind == "choice":
        return arguments[int(generator.integers(len(arguments)))]
    if kind == "integers":
        return int(generator.integers(arguments[0], arguments[1]))
    first, second = (np.asarray(a, dtype=float) for a in arguments)
    if kind == "uniform":
        value = generator.uniform(first, second)
    elif kind == "log_uniform":
        value = np.exp(generator.uniform(np.log(first), np.log(second)))
    else:
        value = generator.normal(first, second)
    return [float(v) for v in value] if np.ndim(value) else float(value)


def _field_path(field: str) -> tuple[list[str], int | None]:
    path, _, index = field.partition("[")
    return path.split("."), (int(index.rstrip("]")) if index else None)


def _current_value(scenario: Scenario, path: list[str], field: str) -> object:
    value = scenario
    for name in path:
        _require(dataclasses.is_dataclass(value) and hasattr(value, name), f"sweep parameter {field!r}: the scenario "
                                                                           f"has no field {'.'.join(path)!r}")
        value = getattr(value, name)
    return value


def run_overrides(base: Scenario, values: dict) -> str:
    """The run's parameters as one YAML mapping over ``base`` (flow style); a ``[i]`` field replaces that entry
    of the base's list."""
    tree: dict = {}
    for field, value in values.items():
        path, index = _field_path(field)
        current = _current_value(base, path, field)  # raises for a field the scenario lacks
        node = tree
        for name in path[:-1]:
            node = node.setdefault(name, {})
        if index is not None:
            entries = node.get(path[-1], current)
            _require(isinstance(entries, list) and index < len(entries),
                     f"sweep parameter {field!r}: {'.'.join(path)} has no entry {index}")
            value = [value if i == index else entry for i, entry in enumerate(entries)]
        node[path[-1]] = value
    return yaml.safe_dump(tree, default_flow_style=True, width=10 ** 6).strip()


def _run_mode(spec: SweepSpec, run: int, scenario: Scenario) -> tuple[str, str | None]:
    """The backend a run uses, once it says it can run the run's resolved scenario
    (:meth:`~fwemu_drake.run.backend.Backend.supports`): in ``auto`` mode the first of :data:`AUTO_PREFERENCE`
    that can, otherwise the sweep's mode; and that backend's
    :meth:`~fwemu_drake.run.backend.Backend.shared_key` for the run.

    Raises:
        ParameterError: the run's scenario does not resolve, or the backend cannot run it (naming the run and
            the field).
    """
    try:
        resolved = resolve(scenario)
    except ParameterError as e:
        raise ParameterError(f"sweep {spec.name}, run {run}: {e}") from None
    candidates = AUTO_PREFERENCE if spec.simulation_mode == "auto" else (spec.simulation_mode,)
    for name in candidates:
        refusal = BACKENDS[name].supports(resolved)
        if refusal is None:
            return name, BACKENDS[name].shared_key(resolved)
    raise ParameterError(f"sweep {spec.name}, run {run}: 'simulation_mode: {name}': {refusal}")


def sweep_cases(spec: SweepSpec) -> list[SweepCase]:
    """Every run of the sweep, its parameters drawn and its scenario validated (before any simulation).

    Raises:
        ParameterError: a run's scenario is refused (naming the run, its values and the field), or a
            parameter names no scenario field.
    """
    base = load_scenario(spec.scenario_file, overrides=list(spec.overrides))
    cases = []
    for run in range(spec.runs):
        values = {parameter.field: draw(parameter, np.random.default_rng([spec.seed, run, i]))
                  for i, parameter in enumerate(spec.parameters)}
        overrides = list(spec.overrides)
        if values:
            overrides.append(run_overrides(base, values))
        mode = spec.simulation_mode
        try:
            scenario = load_scenario(spec.scenario_file, overrides=overrides)
        except ParameterError as e:
            raise ParameterError(f"sweep {spec.name}, run {run} ({overrides[-1] if values else 'no parameters'}): "
                                 f"{e}") from None
        mode, shared_key = _run_mode(spec, run, scenario)
        cases.append(SweepCase(run, str(spec.scenario_file), (*overrides, f"simulation_mode: {mode}"), values, mode,
                               spec.metrics, shared_key))
    return cases
