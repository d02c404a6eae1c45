"""The emulation envelope (``fwemu envelope``): which steady turns the vehicle can emulate, and the manoeuvres'
paths through speed and load factor.

This module owns the steady-turn family and its margins (:func:`turn_margins`: an aircraft's steady turn at a
speed and bank, :func:`~fwemu_drake.models.fixed_wing.trim_steady_turn`, through ``fwemu check``'s own
inverse dynamics, :func:`~fwemu_drake.run.check.inverse_dynamics`, against the vehicle's limits,
:func:`~fwemu_drake.run.feasibility.vehicle_limits`), the boundary in speed and load factor
(:func:`turn_boundary`), a scenario's path (:func:`manoeuvre_path`) and the whole figure's data
(:func:`compute_envelope`). The figure is drawn by :mod:`fwemu_drake.viz.envelope_figure`.

The load factor is the camera's: ``n = |p̈_AC + g e3| / g``, the specific force its camera feels, which a
steady level turn at bank φ makes ``1/cos φ``. In wind, every turn passes through every heading, so a speed
and bank are within reach where they are at each of :data:`WIND_HEADINGS` headings of the wind.
"""

import dataclasses
import json
import math

import numpy as np

from ..layouts import FW_POSITION, INPUT_GIMBAL_RATE, INPUT_TORQUE, REF_ACCELERATION, REF_VELOCITY
from ..models.fixed_wing import trim_steady_turn
from ..models.params import DATA_DIR
from ..scenario import load_scenario, resolve
from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError
from .aircraft import aircraft_reference_data, aircraft_reference_expander, fly_aircraft
from .check import check_supported, inverse_dynamics
from .feasibility import requirements_from_states, vehicle_limits

WIND_HEADINGS = 8
"""The wind's directions, relative to the aircraft's heading, at which a turn in wind is checked (every 45°)."""

BANK_GRID_DEG = np.arange(0.0, 85.0, 5.0)
"""The banks (deg) at which each speed's margins are first evaluated; the boundary is then bisected."""

BISECTION_STEPS = 14
"""Bisection steps on the bank between the last feasible and the first infeasible grid bank (5°/2¹⁴ ≈ 3e-4°)."""

STALL_LIFT_COEFFICIENT = 1.0
"""The largest lift coefficient the envelope lets the aircraft fly at (an assumption: no aircraft file has a
stall model, and its linear lift is not valid beyond), so its largest load factor ``½ ρ V² S C_L,max / (m g)``
(:func:`stall_load_factor`): the ``aircraft_lift`` margin."""


@dataclasses.dataclass(frozen=True)
class TurnMargins:
    """A steady turn's margins against each limit: the worst over the wind's headings."""

    speed_m_s: float
    bank_deg: float
    load_factor: float
    """The camera's ``n`` (calm air: the reference's; the same at every heading)."""
    required: dict[str, float]
    """Limit name → the required peak (the limit's unit; the end of the required range nearer a bound)."""
    relative_margins: dict[str, float]
    """Limit name → the smallest margin as a fraction of the limit's span (negative: beyond it;
    ``regular_emulation`` −inf where the turn admits none), and the aircraft's own, ``aircraft_lift``:
    ``1 − n / n_stall`` (:func:`stall_load_factor`)."""

    @property
    def margin(self) -> float:
        """The smallest relative margin over every limit."""
        return min(self.relative_margins.values())

    @property
    def binding(self) -> str:
        """The limit with the smallest margin."""
        return min(self.relative_margins, key=self.relative_margins.get)


def envelope_scenario_data(vehicle_file: str = "", aircraft_file: str = "", drag: str | None = "rotor_and_body",
                           duration_s: float = 1.0) -> dict:
    """The scenario fields the envelope evaluates its turns in (and a check that agrees with it starts from): the
    vehicle file (empty: the Alta X) with the drag model ``drag`` (None: the file's own), the aircraft file
    (empty: the Skywalker X8) with its camera at its centre of mass and its inputs acting directly (a steady turn
    holds them), and the default controller."""
    multicopter = {"params_file": vehicle_file} | ({} if drag is None else {"drag": drag})
    return {"name": "envelope", "duration_s": duration_s, "multicopter": multicopter,
            "aircraft": {"params_file": aircraft_file or str(DATA_DIR / "skywalker_x8.yaml"), "actuators": False,
                         "camera_lever_arm_m": [0.0, 0.0, 0.0]}}


def envelope_scenario(vehicle_file: str = "", aircraft_file: str = "",
                      drag: str | None = "rotor_and_body") -> ResolvedScenario:
    """:func:`envelope_scenario_data`, resolved.

    Raises:
        ParameterError: a file is unreadable or non-physical, or a case the check does not cover.
    """
    resolved = resolve(load_scenario(data=json.dumps(envelope_scenario_data(vehicle_file, aircraft_file, drag))))
    check_supported(resolved)
    return resolved


def camera_load_factor(references: np.ndarray, gravity_m_s2: float) -> np.ndarray:
    """``n = |p̈_AC + g e3| / g`` at each reference column (25, N): the camera's specific force in g."""
    acceleration = np.asarray(references, dtype=float)[REF_ACCELERATION].copy()
    acceleration[2] += gravity_m_s2
    return np.linalg.norm(acceleration, axis=0) / gravity_m_s2


def _wind_columns(wind_speed_m_s: float) -> np.ndarray | None:
    """The air's motion ``[w, ẇ, ẅ]`` (9, k) of a steady wind of this speed from each of :data:`WIND_HEADINGS`
    directions (W; the turn starts heading +x), or None in calm air."""
    if wind_speed_m_s == 0.0:
        return None
    angles = 2.0 * math.pi * np.arange(WIND_HEADINGS) / WIND_HEADINGS
    return np.vstack([wind_speed_m_s * np.cos(angles), wind_speed_m_s * np.sin(angles), np.zeros((7, WIND_HEADINGS))])


def turn_margins(resolved: ResolvedScenario, speed_m_s: float, bank_deg: float, wind_speed_m_s: float = 0.0,
                 climb_deg: float = 0.0) -> TurnMargins:
    """The margins of the aircraft's steady turn at this airspeed (m/s), bank and climb (deg) against every
    limit of the vehicle, in a steady wind of ``wind_speed_m_s`` (m/s) from each of :data:`WIND_HEADINGS`
    directions: the worst; with the aircraft's ``aircraft_lift``. A turn the aircraft has no trim for has the
    single margin ``no_steady_turn`` −inf."""
    try:
        turn = trim_steady_turn(resolved.aircraft, speed_m_s, math.radians(bank_deg), math.radians(climb_deg))
    except ParameterError:
        return TurnMargins(float(speed_m_s), float(bank_deg), math.nan, {}, {"no_steady_turn": -math.inf})
    state = turn.state.copy()
    state[FW_POSITION] = resolved.aircraft_initial_state[FW_POSITION]
    air = _wind_columns(wind_speed_m_s)
    columns = 1 if air is None else air.shape[1]
    references = aircraft_reference_expander(resolved).taylor_data(
        np.repeat(state[:, None], columns, axis=1), np.repeat(turn.control[:, None], columns, axis=1),
        *resolved.aircraft_winds(np.zeros(columns)))[0]
    load_factor = float(camera_load_factor(references[:, :1], resolved.multicopter.gravity_m_s2)[0])
    times = np.zeros(columns)
    try:
        times, x, chi, inputs, singular = inverse_dynamics(references, times, resolved.multicopter,
                                                           resolved.feedback, air)
    except ParameterError:
        singular = "at the start"
    if singular:
        return TurnMargins(float(speed_m_s), float(bank_deg), load_factor, {}, {"regular_emulation": -math.inf})
    requirements = requirements_from_states(resolved, times, x, chi, inputs[INPUT_TORQUE], inputs[INPUT_GIMBAL_RATE])
    entries = [limit.entry(requirements) for limit in vehicle_limits(resolved)[0]]
    margins = {entry["limit"]: entry["relative_margin"] for entry in entries}
    margins["aircraft_lift"] = float(1.0 - load_factor / stall_load_factor(resolved, speed_m_s))
    return TurnMargins(float(speed_m_s), float(bank_deg), load_factor,
                       {entry["limit"]: entry["required_peak"] for entry in entries}, margins)


def turn_boundary(resolved: ResolvedScenario, speed_m_s: float, wind_speed_m_s: float = 0.0,
                  climb_deg: float = 0.0, required_margin: float = 0.0) -> dict:
    """The steepest steady turn at this speed whose every margin is at least ``required_margin`` (a fraction of
    each limit's span): the banks of :data:`BANK_GRID_DEG` up to the first that falls short, then
    :data:`BISECTION_STEPS` of bisection.

    Returns:
        ``{"speed_m_s", "bank_deg", "load_factor", "binding", "capped", "required", "relative_margins"}``: the
        boundary turn, the limit that bounds it (at the first bank beyond it), whether the grid's last bank was
        still within (then the boundary is at least that bank), and the boundary turn's requirements and
        margins (:class:`TurnMargins`). ``bank_deg`` None where even wings-level flight falls short, with
        ``binding`` the limit that fails there.
    """
    inside, outside = None, None
    for bank in BANK_GRID_DEG:
        margins = turn_margins(resolved, speed_m_s, float(bank), wind_speed_m_s, climb_deg)
        if margins.margin < required_margin:
            outside = margins
            break
        inside = margins
    if inside is None:
        return {"speed_m_s": float(speed_m_s), "bank_deg": None, "load_factor": None, "binding": outside.binding,
                "capped": False, "required": outside.required, "relative_margins": outside.relative_margins}
    if outside is not None:
        for _ in range(BISECTION_STEPS):
            margins = turn_margins(resolved, speed_m_s, 0.5 * (inside.bank_deg + outside.bank_deg), wind_speed_m_s,
                                   climb_deg)
            inside, outside = (margins, outside) if margins.margin >= required_margin else (inside, margins)
    return {"speed_m_s": float(speed_m_s), "bank_deg": inside.bank_deg, "load_factor": inside.load_factor,
            "binding": None if outside is None else outside.binding, "capped": outside is None,
            "required": inside.required, "relative_margins": inside.relative_margins}


def manoeuvre_path(resolved: ResolvedScenario, sample_period_s: float = 0.05) -> dict:
    """A scenario's path through speed and load factor: the aircraft flown alone, its camera's speed
    ``|ṗ_AC|`` (m/s) and load factor (:func:`camera_load_factor`) every ``sample_period_s``."""
    times = np.arange(0.0, resolved.scenario.duration_s + 1e-9, sample_period_s)
    states = fly_aircraft(resolved, times)
    references, _, _ = aircraft_reference_data(resolved, states, resolved.pilot.values(times), times)
    return {"scenario": resolved.scenario.name, "aircraft": resolved.aircraft.name,
            "speed_m_s": np.linalg.norm(references[REF_VELOCITY], axis=0).tolist(),
            "load_factor": camera_load_factor(references, resolved.multicopter.gravity_m_s2).tolist()}


def stall_load_factor(resolved: ResolvedScenario, speeds_m_s: np.ndarray) -> np.ndarray:
    """The aircraft's largest load factor at each speed if its lift coefficient reaches
    :data:`STALL_LIFT_COEFFICIENT` (an assumption; ``½ ρ V² S C_L,max / (m g)``)."""
    a = resolved.aircraft
    dynamic = 0.5 * a.air_density_kg_m3 * np.asarray(speeds_m_s, dtype=float) ** 2 * a.wing_area_m2
    return dynamic * STALL_LIFT_COEFFICIENT / (a.mass_kg * a.gravity_m_s2)


def _body_rate_limit(resolved: ResolvedScenario) -> float:
    """The body-rate limit (deg/s) the check applies (:func:`~fwemu_drake.run.feasibility.vehicle_limits`)."""
    return next(limit.upper for limit in vehicle_limits(resolved)[0] if limit.name == "body_rate")


def level_turn_rate_load_factor(resolved: ResolvedScenario, speeds_m_s: np.ndarray) -> np.ndarray:
    """The load factor at which a level turn's rate reaches the body-rate limit ``ω_max`` at each speed: the body
    turns with the camera at ``Ω = g √(n² − 1) / V`` in a steady level turn, so
    ``n = √(1 + (ω_max V / g)²)``."""
    g = resolved.multicopter.gravity_m_s2
    rate = math.radians(_body_rate_limit(resolved))
    return np.sqrt(1.0 + (rate * np.asarray(speeds_m_s, dtype=float) / g) ** 2)


def compute_envelope(resolved: ResolvedScenario, speeds_m_s: np.ndarray, winds_m_s: list[float],
                     climb_deg: float = 0.0, margin_line: float = 0.1, paths: list[dict] = ()) -> dict:
    """The envelope's data: per wind speed the boundary of :func:`turn_boundary` at each speed, in calm air also
    the boundary with ``margin_line`` of every limit's span to spare,
    the aircraft's lift line, the level turns' body-rate line (:func:`level_turn_rate_load_factor`), and the
    manoeuvres' ``paths``."""
    winds = [{"wind_m_s": float(w), "boundary": [turn_boundary(resolved, v, w, climb_deg) for v in speeds_m_s]}
             for w in winds_m_s]
    return {"vehicle": resolved.multicopter.name, "aircraft": resolved.aircraft.name,
            "drag_model": resolved.multicopter.drag_model, "climb_deg": float(climb_deg),
            "wind_headings": WIND_HEADINGS, "winds": winds,
            "margin_line": {"relative_margin": margin_line,
                            "boundary": [turn_boundary(resolved, v, 0.0, climb_deg, margin_line) for v in speeds_m_s]},
            "body_rate_line": {"limit_deg_s": _body_rate_limit(resolved),
                               "load_factor": level_turn_rate_load_factor(resolved, speeds_m_s).tolist()},
            "stall": {"lift_coefficient": STALL_LIFT_COEFFICIENT,
                      "load_factor": stall_load_factor(resolved, speeds_m_s).tolist()},
            "speeds_m_s": [float(v) for v in speeds_m_s], "paths": list(paths)}
