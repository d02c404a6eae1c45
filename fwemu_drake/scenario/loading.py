"""Loading a scenario: layered YAML (schema defaults, the file, each ``--set``), then validation.

This module owns :func:`load_scenario` and :func:`validate_scenario` (one validator per section,
:data:`SECTION_VALIDATORS`, with :func:`one_of` for the choices). The
layers are merged by Drake's ``yaml_load_typed(..., defaults=...)`` as in its
``hardware_sim`` example: the schema's defaults, then the file, then each
override text, each replacing only the keys it names. Every layer is first
parsed strictly (duplicate keys are errors) and walked against the schema, so
an unknown key or a value of the wrong type is reported with its dotted path;
then every value is checked for physical sense, before any simulation starts.
"""

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import GetIntegrationSchemes

from ..layouts import GIMBALS
from ..models.dfl import HOLDS, LAWS, MAX_SOFTWARE_STEPS_PER_PERIOD, SOFTWARE_INTEGRATORS, feedback_coefficients_of
from ..models.params import DRAG_MODELS
from ..strict_yaml import ParameterError, check_yaml_keys, load_typed, parse_yaml, read_text
from ..models.pilot_command import SHAPES
from ..models.turbulence import TURBULENCE_INTENSITIES
from .resolve import TARGET_COMPENSATIONS, lever_arm_compensation_of
from .schema import (
    ACTUATIONS,
    LEVER_ARM_COMPENSATIONS,
    MAX_DEFLECTION_RAD,
    PILOT_FIELDS,
    SENSING_MODES,
    VEHICLE_LIMITS,
    RunLimits,
    Scenario,
)

def _layer(text: str, source: str, where: str) -> dict:
    raw = parse_yaml(text, source)
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ParameterError(f"{where} must be a YAML mapping of keys to values, got {raw!r}")
    check_yaml_keys(raw, Scenario, "")
    return raw


def _absolute_params_files(scenario: Scenario, raw: dict, base: Path) -> None:
    """Makes the ``params_file`` paths one layer names absolute, taken from ``base``."""
    for vehicle in ("aircraft", "multicopter"):
        if "params_file" in (raw.get(vehicle) or {}):
            setup = getattr(scenario, vehicle)
            if setup.params_file and not Path(setup.params_file).is_absolute():
                setup.params_file = str((base / setup.params_file).resolve())


def load_scenario(filename: str | Path | None = None, *, data: str | None = None,
                  overrides: list[str] | None = None) -> Scenario:
    """Loads, layers overrides over, and validates a scenario.

    Args:
        filename: the scenario YAML, or
        data: its text.
        overrides: YAML mappings merged over it in order (``--set`` text), e.g.
            ``"multicopter: {initial_position_offset_m: [1, 0, 0.5]}"``.

    Returns:
        The scenario, with every ``params_file`` made absolute (a path in the
        file is taken from the file's folder, one in an override from the
        working folder) and ``name`` defaulting to the file's stem.

    Raises:
        ParameterError: unreadable file, malformed YAML, duplicate or unknown
            key, wrong type or a non-physical value, naming the field.
    """
    if filename is not None:
        source, text, base = str(filename), read_text(filename, "scenario"), Path(filename).resolve().parent
    else:
        source, text, base = "<scenario text>", data or "", Path.cwd()
    if filename is not None and all(not line.strip() or line.lstrip().startswith("#") for line in text.splitlines()):
        raise ParameterError(f"scenario {source} is empty: a scenario needs at least 'duration_s'")
    raw = _layer(text, source, f"scenario {source}")
    scenario = load_typed(Scenario, data=text if raw else "{}", defaults=Scenario(), source=source)
    _absolute_params_files(scenario, raw, base)
    if filename is not None and not scenario.name:
        scenario.name = Path(filename).stem
    for i, override in enumerate(overrides or []):
        where = f"--set text #{i + 1} ({override!r})"
        raw = _layer(override, where, where)
        scenario = load_typed(Scenario, data=override if raw else "{}", defaults=scenario, source=where)
        _absolute_params_files(scenario, raw, Path.cwd())
    return validate_scenario(scenario)


def one_of(value: object, choices: tuple, field: str) -> None:
    """Refuses ``value`` unless it is one of ``choices``, naming the scenario ``field`` (dotted) and the choices."""
    if value not in choices:
        raise ParameterError(f"'{field}' must be one of {list(choices)}, got {value!r}")


def _vector(values: list[float], name: str, size: int = 3) -> np.ndarray:
    if len(values) != size or not all(np.isfinite(values)):
        raise ParameterError(f"'{name}' needs {size} finite numbers, got {values}")
    return np.asarray(values, dtype=float)


def _deflection(value: float | None, name: str) -> None:
    if value is not None and not (np.isfinite(value) and abs(value) <= MAX_DEFLECTION_RAD):
        raise ParameterError(f"'{name}' must be a deflection within ±{MAX_DEFLECTION_RAD} rad, got {value}")


def _validate_sensing(scenario: Scenario) -> None:
    """Checks ``multicopter.sensing``: its mode, period, latency, seed, noise and estimator rates."""
    sensing = scenario.multicopter.sensing
    where = "multicopter.sensing"
    one_of(sensing.mode, SENSING_MODES, f"{where}.mode")
    period = sensing.sample_period_s
    if not (math.isfinite(period) and 0.0 < period <= 0.1):
        raise ParameterError(f"'{where}.sample_period_s' must lie in (0, 0.1] s, got {period}")
    latency = sensing.latency_s
    steps = latency / period if math.isfinite(latency) else math.nan
    if not (latency >= 0.0 and abs(steps - round(steps)) <= 1e-9 * max(1.0, steps)):
        raise ParameterError(f"'{where}.latency_s' must be a non-negative whole number of sample periods "
                             f"({period} s), got {latency}")
    seed = sensing.seed
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 32:
        raise ParameterError(f"'{where}.seed' must be an integer in [0, 2³²), got {seed!r}")
    for field in dataclasses.fields(sensing.noise):
        value = getattr(sensing.noise, field.name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ParameterError(f"'{where}.noise.{field.name}' must be a non-negative standard deviation, got {value}")
    for field in dataclasses.fields(sensing.estimator):
        value = getattr(sensing.estimator, field.name)
        if not (math.isfinite(value) and value > 0.0):
            raise ParameterError(f"'{where}.estimator.{field.name}' must be a positive rate (1/s), got {value}")
    if sensing.mode != "ideal":
        if scenario.multicopter.gimbal == "three_axis":
            raise ParameterError(f"'{where}.mode: {sensing.mode}' needs 'multicopter.gimbal: two_axis'")


def _validate_intensity_and_seed(turbulence: object, where: str) -> None:
    """Checks a turbulence's ``intensity`` (one of MIL-F-8785C's) and ``seed``, naming them under ``where``."""
    one_of(turbulence.intensity, TURBULENCE_INTENSITIES, f"{where}.intensity")
    seed = turbulence.seed
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 32:
        raise ParameterError(f"'{where}.seed' must be an integer in [0, 2³²), got {seed!r}")


def _validate_aircraft_turbulence(scenario: Scenario) -> None:
    """Checks the virtual aircraft's turbulence and where it can run."""
    turbulence = scenario.aircraft.turbulence
    _validate_intensity_and_seed(turbulence, "aircraft.turbulence")
    components = turbulence.components
    if isinstance(components, bool) or not isinstance(components, int) or not 1 <= components <= 1000:
        raise ParameterError(f"'aircraft.turbulence.components' must be an integer from 1 to 1000, got {components!r}")
    speed = turbulence.airspeed_m_s
    if speed is not None and not (math.isfinite(speed) and speed > 0.0):
        raise ParameterError(f"'aircraft.turbulence.airspeed_m_s' must be positive (m/s), got {speed}")
    if turbulence.intensity == "none":
        return
    if lever_arm_compensation_of(scenario) in TARGET_COMPENSATIONS:
        raise ParameterError("'aircraft.turbulence' needs 'multicopter.lever_arm_compensation: current_attitude' (or "
                             "no lever arm): the position target's series reads the wind beyond its third derivative")


def _validate_multicopter_air(scenario: Scenario) -> None:
    """Checks the real air at the multicopter (wind, shear, turbulence) and the wind observer's mode."""
    setup = scenario.multicopter
    _vector(setup.wind_velocity_m_s, "multicopter.wind_velocity_m_s")
    exponent = setup.wind_shear_exponent
    if not (isinstance(exponent, (int, float)) and math.isfinite(exponent) and 0.0 <= exponent <= 1.0):
        raise ParameterError(f"'multicopter.wind_shear_exponent' must lie in [0, 1], got {exponent!r}")
    height = setup.wind_reference_height_m
    if not (isinstance(height, (int, float)) and math.isfinite(height) and height > 0.0):
        raise ParameterError(f"'multicopter.wind_reference_height_m' must be a positive height (m), got {height!r}")
    turbulence = setup.turbulence
    _validate_intensity_and_seed(turbulence, "multicopter.turbulence")
    period = turbulence.noise_period_s
    if not (math.isfinite(period) and 0.0 < period <= 0.1):
        raise ParameterError(f"'multicopter.turbulence.noise_period_s' must lie in (0, 0.1] s, got {period}")
    speed = turbulence.airspeed_m_s
    if speed is not None and not (math.isfinite(speed) and speed > 0.0):
        raise ParameterError(f"'multicopter.turbulence.airspeed_m_s' must be positive (m/s), got {speed}")
    mismatch = setup.plant_mismatch
    for name in ("mass_scale", "drag_scale"):
        value = getattr(mismatch, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ParameterError(f"'multicopter.plant_mismatch.{name}' must be a positive factor, got {value}")
    _vector(mismatch.camera_lever_arm_offset_m, "multicopter.plant_mismatch.camera_lever_arm_offset_m")
    inertia = _vector(mismatch.inertia_scale, "multicopter.plant_mismatch.inertia_scale")
    if not np.all(inertia > 0.0):
        raise ParameterError(f"'multicopter.plant_mismatch.inertia_scale' must be positive factors, got "
                             f"{mismatch.inertia_scale}")
    _validate_sensing(scenario)
    _validate_aircraft_turbulence(scenario)


LOG_BYTES_PER_SAMPLE = 8192
"""What one logged sample costs a run in memory, with room to spare (bytes): measured on level flight's log
(``/usr/bin/time -f %M``, 10 s against 80 s simulated), about 4 KB and 2.6 KB in the two backends,
without the figures."""


def available_memory_bytes() -> int | None:
    """The memory this machine has available now (bytes; Linux's ``MemAvailable``, else its physical
    memory), or None where neither is known."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def memory_refusal(scenario: Scenario, extra_items: float = 0.0, bytes_per_item: float = 0.0,
                   items_name: str = "") -> str | None:
    """Why a run could not fit in memory, or None: its log (:data:`LOG_BYTES_PER_SAMPLE` per sample) plus what a
    backend holds besides (``extra_items`` of ``bytes_per_item`` each, called ``items_name``) against 80 % of the
    memory this machine has available now; the refusal names ``duration_s``, ``log_period_s`` and the figures."""
    samples = scenario.duration_s / scenario.log_period_s + 1.0
    needed, available = samples * LOG_BYTES_PER_SAMPLE + extra_items * bytes_per_item, available_memory_bytes()
    if available is None or needed <= 0.8 * available:
        return None
    extra = f" and {extra_items:.3g} {items_name}" if extra_items else ""
    return (f"'duration_s' {scenario.duration_s:g} s at 'log_period_s' {scenario.log_period_s:g} s is "
            f"{samples:.3g} log samples{extra}, an estimated {needed / 2**30:.3g} GiB of memory, more than 80 % of "
            f"the {available / 2**30:.3g} GiB this machine has available: shorten the run or log less often")


def _check_log_fits_in_memory(scenario: Scenario) -> None:
    """Refuses a run whose log could not fit in memory (:func:`memory_refusal`)."""
    refusal = memory_refusal(scenario)
    if refusal is not None:
        raise ParameterError(refusal)


def _validate_run(scenario: Scenario) -> None:
    """Checks the run's name, duration, transient and log period, and that its log fits in memory."""
    if not scenario.name:
        raise ParameterError("'name' is required")
    if scenario.name in (".", "..") or any(c in scenario.name for c in "/\\\0"):
        raise ParameterError(f"'name' must be a plain name (it names the default output folder), got {scenario.name!r}")
    if not (np.isfinite(scenario.duration_s) and scenario.duration_s > 0):
        raise ParameterError(f"'duration_s' must be a positive number of seconds, got {scenario.duration_s}")
    if not (0.0 <= scenario.transient_s < scenario.duration_s):
        raise ParameterError(f"'transient_s' must lie in [0, duration_s), got {scenario.transient_s}")
    if not (np.isfinite(scenario.log_period_s) and 0 < scenario.log_period_s <= scenario.duration_s):
        raise ParameterError(f"'log_period_s' must be positive and at most duration_s, got {scenario.log_period_s}")
    _check_log_fits_in_memory(scenario)


def _validate_aircraft(scenario: Scenario) -> None:
    """Checks the aircraft's vectors, its trim elevator and its initial speed."""
    _vector(scenario.aircraft.camera_lever_arm_m, "aircraft.camera_lever_arm_m")
    _vector(scenario.aircraft.initial_position_m, "aircraft.initial_position_m")
    _vector(scenario.aircraft.wind_velocity_m_s, "aircraft.wind_velocity_m_s")
    _deflection(scenario.aircraft.trim_elevator_rad, "aircraft.trim_elevator_rad")
    speed = scenario.aircraft.initial_speed_m_s
    if speed is not None and not (np.isfinite(speed) and speed > 0):
        raise ParameterError(f"'aircraft.initial_speed_m_s' must be positive, got {speed}")
    turn = scenario.aircraft.steady_turn
    if turn.speed_m_s is None:
        if turn.bank_deg or turn.climb_deg:
            raise ParameterError("'aircraft.steady_turn' needs its 'speed_m_s' (the turn's airspeed)")
        return
    if not (np.isfinite(turn.speed_m_s) and turn.speed_m_s > 0):
        raise ParameterError(f"'aircraft.steady_turn.speed_m_s' must be positive, got {turn.speed_m_s}")
    for name, value, bound in (("bank_deg", turn.bank_deg, 85.0), ("climb_deg", turn.climb_deg, 45.0)):
        if not (np.isfinite(value) and abs(value) <= bound):
            raise ParameterError(f"'aircraft.steady_turn.{name}' must lie within ±{bound:g}°, got {value}")
    if speed is not None:
        raise ParameterError("'aircraft.initial_speed_m_s' and 'aircraft.steady_turn' both set the start's speed: "
                             "give one")


def _validate_multicopter(scenario: Scenario) -> None:
    """Checks the multicopter's vectors, gimbal, lever arm and its compensation, actuation, air, sensing, drag and motors."""
    _vector(scenario.multicopter.camera_lever_arm_m, "multicopter.camera_lever_arm_m")
    _vector(scenario.multicopter.initial_position_offset_m, "multicopter.initial_position_offset_m")
    one_of(scenario.multicopter.gimbal, GIMBALS, "multicopter.gimbal")
    _vector(scenario.multicopter.camera_offset_in_camera_m, "multicopter.camera_offset_in_camera_m")
    compensation = scenario.multicopter.lever_arm_compensation
    if any(scenario.multicopter.camera_offset_in_camera_m) and compensation not in ("preview", "feedforward"):
        raise ParameterError("'multicopter.camera_offset_in_camera_m' is compensated by a position target only: "
                             "set 'multicopter.lever_arm_compensation' to preview or feedforward")
    passes = scenario.multicopter.lever_arm_refinement_passes
    if isinstance(passes, bool) or not isinstance(passes, int) or not 0 <= passes <= 3:
        raise ParameterError(f"'multicopter.lever_arm_refinement_passes' must be an integer from 0 to 3, got {passes!r}")
    one_of(scenario.multicopter.lever_arm_compensation, LEVER_ARM_COMPENSATIONS, "multicopter.lever_arm_compensation")
    one_of(scenario.multicopter.actuation, ACTUATIONS, "multicopter.actuation")
    _validate_multicopter_air(scenario)
    drag = scenario.multicopter.drag
    if drag is not None:
        one_of(drag, DRAG_MODELS, "multicopter.drag")
    if drag not in (None, "none") and (any(scenario.multicopter.camera_lever_arm_m)
                                       or any(scenario.multicopter.camera_offset_in_camera_m)):
        raise ParameterError(f"'multicopter.drag: {drag}' needs the camera at the body's centre: set "
                             "'multicopter.camera_lever_arm_m' and 'camera_offset_in_camera_m' to zero")
    if drag not in (None, "none") and scenario.multicopter.gimbal == "three_axis":
        raise ParameterError(f"'multicopter.drag: {drag}' needs 'multicopter.gimbal: two_axis'")
    tau = scenario.multicopter.motor_time_constant_s
    if tau is not None and not (isinstance(tau, (int, float)) and np.isfinite(tau) and tau >= 0.0):
        raise ParameterError(f"'multicopter.motor_time_constant_s' must be a non-negative number (s), got {tau!r}")


def _validate_pilot(scenario: Scenario) -> None:
    """Checks every pilot entry: its time, order, shape, duration and values."""
    previous = -math.inf
    for i, entry in enumerate(scenario.pilot):
        where = f"pilot[{i}]"
        if not np.isfinite(entry.time_s) or entry.time_s < 0 or entry.time_s > scenario.duration_s:
            raise ParameterError(f"'{where}.time_s' must lie in [0, duration_s], got {entry.time_s}")
        if entry.time_s < previous:
            raise ParameterError(f"'{where}.time_s' ({entry.time_s}) is earlier than the entry before it")
        previous = entry.time_s
        one_of(entry.shape, SHAPES, f"{where}.shape")
        if entry.shape == "step" and entry.duration_s is not None:
            raise ParameterError(f"'{where}.duration_s': a step has no duration (use shape: ramp, raised_cosine "
                                 "or doublet)")
        if entry.shape != "step" and not (entry.duration_s is not None and np.isfinite(entry.duration_s)
                                          and entry.duration_s > 0):
            raise ParameterError(f"'{where}.duration_s' must be a positive time (s) for a {entry.shape}, got "
                                 f"{entry.duration_s}")
        if entry.shape in ("ramp", "raised_cosine") and not scenario.aircraft.actuators:
            raise ParameterError(f"'{where}.shape': a {entry.shape} needs 'aircraft.actuators: true' (an input that "
                                 "acts directly puts its rate into the camera's jerk, and the extractor holds it)")
        if all(getattr(entry, field) is None for field in PILOT_FIELDS):
            raise ParameterError(f"'{where}' names no input (one or more of {', '.join(PILOT_FIELDS)})")
        if entry.shape == "doublet":  # amplitudes: resolve checks the values they reach
            for field in PILOT_FIELDS:
                value = getattr(entry, field)
                if value is not None and not np.isfinite(value):
                    raise ParameterError(f"'{where}.{field}' must be a finite amplitude, got {value}")
            continue
        if entry.thrust_N is not None and not (np.isfinite(entry.thrust_N) and entry.thrust_N >= 0):
            raise ParameterError(f"'{where}.thrust_N' must be a non-negative thrust (N), got {entry.thrust_N}")
        for field in ("aileron_rad", "elevator_rad", "rudder_rad"):
            _deflection(getattr(entry, field), f"{where}.{field}")


MAX_RATE_HZ = 1e5
"""The highest flight-software rate a scenario may ask (Hz): beyond it the ticks alone would stall a run."""
MAX_LATENCY_PERIODS = 1000
"""The longest latency a scenario may ask, in periods of its rate: the delay and the predictor keep them all."""


def _validate_sampling(scenario: Scenario) -> None:
    """Checks the flight software's rate, latency and hold, and refuses the stages it does not sample yet."""
    controller = scenario.controller
    one_of(controller.hold, HOLDS, "controller.hold")
    one_of(controller.software_integrator, SOFTWARE_INTEGRATORS, "controller.software_integrator")
    steps = controller.software_steps_per_period
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_SOFTWARE_STEPS_PER_PERIOD:
        raise ParameterError(f"'controller.software_steps_per_period' must be a whole number from 1 to "
                             f"{MAX_SOFTWARE_STEPS_PER_PERIOD}, got {steps!r}")
    if not (np.isfinite(controller.latency_s) and controller.latency_s >= 0.0):
        raise ParameterError(f"'controller.latency_s' must be a non-negative latency (s), got {controller.latency_s}")
    if controller.rate_hz is None:
        if controller.latency_s:
            raise ParameterError("'controller.latency_s' needs 'controller.rate_hz': a continuous law reads its "
                                 "state without delay (use multicopter.sensing's latency_s for a delayed estimate)")
        return
    if not (np.isfinite(controller.rate_hz) and 0.0 < controller.rate_hz <= MAX_RATE_HZ):
        raise ParameterError(f"'controller.rate_hz' must be a rate in (0, {MAX_RATE_HZ:g}] Hz, got {controller.rate_hz}")
    if controller.rate_hz * scenario.duration_s < 1.0:
        raise ParameterError(f"'controller.rate_hz' {controller.rate_hz} Hz ticks less than once in 'duration_s' "
                             f"{scenario.duration_s} s")
    if controller.latency_s > scenario.duration_s or controller.latency_s * controller.rate_hz > MAX_LATENCY_PERIODS:
        raise ParameterError(f"'controller.latency_s' {controller.latency_s} s must stay within 'duration_s' and "
                             f"{MAX_LATENCY_PERIODS} periods of 'controller.rate_hz'")
    unsampled = [(scenario.multicopter.gimbal == "three_axis", "multicopter.gimbal: three_axis")]
    for asked, field in unsampled:
        if asked:
            raise ParameterError(f"'controller.rate_hz' does not sample '{field}' yet: run it with the continuous "
                                 "law (no rate_hz)")


def _validate_controller_and_simulator(scenario: Scenario) -> None:
    """Checks the controller's poles, the flight software's sampling, Drake's ``SimulatorConfig`` and the
    simulation mode's name."""
    feedback_coefficients_of(scenario.controller)  # raises naming the channel
    one_of(scenario.controller.law, LAWS, "controller.law")
    _validate_sampling(scenario)
    config = scenario.simulator_config
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ParameterError(
            f"'simulator_config.integration_scheme' {config.integration_scheme!r} is not one of {sorted(schemes)}")
    for field in ("accuracy", "max_step_size"):
        value = getattr(config, field)
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"'simulator_config.{field}' must be positive, got {value}")
    if config.start_time != 0.0:
        raise ParameterError(f"'simulator_config.start_time' must be 0 (runs start at t = 0), got {config.start_time}")
    if not scenario.simulation_mode.isidentifier():
        raise ParameterError(f"'simulation_mode' must name a backend, got {scenario.simulation_mode!r}")


def _validate_limits(scenario: Scenario) -> None:
    """Checks the run limits and the vehicle limits that stop a run."""
    for i, name in enumerate(scenario.limits.stop_at_vehicle_limits):
        one_of(name, VEHICLE_LIMITS, f"limits.stop_at_vehicle_limits[{i}]")
    for field in dataclasses.fields(RunLimits):
        value = getattr(scenario.limits, field.name)
        if field.name == "stop_at_vehicle_limits":
            continue
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"'limits.{field.name}' must be positive, got {value}")


def _validate_governor(scenario: Scenario) -> None:
    """Checks the reference governor's rate, horizon, margin, solver and preview."""
    governor = scenario.governor
    if not (np.isfinite(governor.rate_hz) and 0.0 < governor.rate_hz <= 1000.0):
        raise ParameterError(f"'governor.rate_hz' must lie in (0, 1000] Hz, got {governor.rate_hz}")
    steps = governor.horizon_s * governor.rate_hz
    if not (np.isfinite(steps) and steps >= 1.0 - 1e-9 and abs(steps - round(steps)) < 1e-6 and steps <= 200):
        raise ParameterError(f"'governor.horizon_s' must be 1 to 200 of its periods (1/rate_hz), got "
                             f"{governor.horizon_s} s")
    if not (np.isfinite(governor.margin) and 0.0 <= governor.margin < 0.5):
        raise ParameterError(f"'governor.margin' must lie in [0, 0.5), got {governor.margin}")
    one_of(governor.solver, ("clarabel", "osqp"), "governor.solver")
    one_of(governor.preview, ("flight", "taylor"), "governor.preview")


SECTION_VALIDATORS = (_validate_run, _validate_aircraft, _validate_multicopter, _validate_pilot,
                      _validate_controller_and_simulator, _validate_limits, _validate_governor)
"""One validator per section of a scenario, in the order :func:`validate_scenario` applies them."""


def validate_scenario(scenario: Scenario) -> Scenario:
    """Checks every value of a scenario, one section after another (:data:`SECTION_VALIDATORS`); returns it or
    raises ParameterError naming the field.

    The vehicles' parameter files are read and checked by
    :func:`~fwemu_drake.scenario.resolve.resolve`.
    """
    for validate_section in SECTION_VALIDATORS:
        validate_section(scenario)
    return scenario
