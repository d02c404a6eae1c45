"""Feasibility figures: what an emulation asks of the multicopter, against the vehicle's and the scenario's
limits (pure; no simulation).

This module owns :func:`drag_limited_speed_m_s` (the speed limit the vehicle's drag and thrust set),
:class:`Requirements` (the thrust, torque, rates, joint angles, speed and rotor thrusts at
each time, from ``fwemu check``'s inverse dynamics, :mod:`fwemu_drake.run.check`, or from a simulated run's
log; both through :func:`requirements_from_states`), the vehicle's limits (:class:`VehicleLimit`,
:func:`vehicle_limits`: the one place each limit is stated and checked), :func:`feasibility_report` (each
requirement's peak against its limit, with the margin and the first violation's time and place), the
per-step first crossings (:class:`EnvelopeMonitor`), a run's ``envelope`` metrics (:func:`envelope_section`)
and :func:`format_report`.
"""

import dataclasses
import functools
import math
from collections.abc import Callable

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    COMPENSATOR_THRUST,
    GIMBAL_PITCH,
    GIMBAL_RATE_TWO_AXIS,
    GIMBAL_ROLL,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from ..models.start import attitude_for_force
from ..models.drag import drag_coefficients
from ..models.params import MulticopterParams
from ..models.rotors import rotor_thrusts
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario


@dataclasses.dataclass(frozen=True)
class Requirements:
    """What the exact emulation asks of the multicopter at each time (columns)."""

    times_s: np.ndarray
    position_m: np.ndarray
    """``p_WM`` (3, N; m, W): where each requirement arises."""
    thrust_N: np.ndarray
    torque_Nm: np.ndarray
    """(3, N; N·m, body)."""
    body_rate_deg_s: np.ndarray
    """``|ω_M|`` (N)."""
    gimbal_angles_deg: np.ndarray
    """``[φ_G, θ_G]`` (2, N)."""
    gimbal_rates_deg_s: np.ndarray
    """``[φ̇_G, θ̇_G]`` (2, N)."""
    speed_m_s: np.ndarray
    """``|v_WM|`` (N)."""
    quaternion: np.ndarray
    """``q_WM`` (4, N), whence :attr:`tilt_deg`."""
    rotor_thrusts_N: np.ndarray | None
    """(rotors, N), where the vehicle file gives its rotors."""
    singular: str = ""
    """Where the reference first admits no regular emulation (free fall, the gimbal's lock): the
    requirements end there. Empty if they cover the run."""

    @functools.cached_property
    def tilt_deg(self) -> np.ndarray:
        """The body z axis's angle from W's z (N; deg), computed where a limit or a metric reads it."""
        with np.errstate(invalid="ignore"):
            R_WM = rotation_matrix_from_quaternion(self.quaternion)
            return np.degrees(np.arctan2(np.hypot(R_WM[0, 2], R_WM[1, 2]), R_WM[2, 2]))


def requirements_from_states(resolved: ResolvedScenario, times_s: np.ndarray, multicopter_state: np.ndarray,
                             compensator_state: np.ndarray, torque_Nm: np.ndarray, gimbal_rate: np.ndarray,
                             singular: str = "") -> Requirements:
    """The requirements along multicopter and compensator states with the law's torque and gimbal rates
    (columns at ``times_s``; a simulated run's log, or the check's inverse dynamics; the two-axis joints of a
    three-axis gimbal), ``singular`` as :attr:`Requirements.singular`."""
    x = np.asarray(multicopter_state, dtype=float)
    thrust = np.asarray(compensator_state, dtype=float)[COMPENSATOR_THRUST]
    torque = np.asarray(torque_Nm, dtype=float)
    rotors = resolved.multicopter.rotors
    given = all(np.isfinite([rotors.arm_length_m, rotors.torque_per_thrust_m]))
    return Requirements(
        times_s=np.asarray(times_s, dtype=float), position_m=x[POSITION], thrust_N=thrust, torque_Nm=torque,
        body_rate_deg_s=np.degrees(np.linalg.norm(x[ANGULAR_VELOCITY], axis=0)),
        gimbal_angles_deg=np.degrees(x[[GIMBAL_ROLL, GIMBAL_PITCH]]),
        gimbal_rates_deg_s=np.degrees(np.asarray(gimbal_rate, dtype=float)[GIMBAL_RATE_TWO_AXIS]),
        speed_m_s=np.linalg.norm(x[VELOCITY], axis=0),
        quaternion=x[QUATERNION],
        rotor_thrusts_N=rotor_thrusts(thrust, torque, rotors) if given else None, singular=singular)


@dataclasses.dataclass(frozen=True)
class VehicleLimit:
    """One limit of the vehicle (or of the scenario) on a requirement: ``lower ≤ required ≤ upper``."""

    name: str
    """``thrust_to_weight``, ``rotor_thrust``, ``body_rate``, ``tilt``, ``gimbal_roll``, ``gimbal_pitch``,
    ``gimbal_rate`` or ``speed``."""
    unit: str
    lower: float
    """(the unit; −inf: unbounded below)"""
    upper: float
    """(the unit; inf: unbounded above)"""
    source: str
    """The fields of the vehicle file or the scenario that state it."""
    required: Callable[[Requirements], np.ndarray]
    """The requirement it bounds: (N,) or (k, N) values at the requirements' times."""

    @property
    def span(self) -> float:
        """The scale of a relative margin (the unit): the range ``upper − lower`` where both bounds are finite,
        else the magnitude of the finite one (1 where that is 0)."""
        if math.isfinite(self.lower) and math.isfinite(self.upper):
            return self.upper - self.lower
        bound = self.upper if math.isfinite(self.upper) else self.lower
        return abs(bound) or 1.0

    def _extremes(self, requirements: Requirements) -> tuple[np.ndarray, np.ndarray]:
        """The requirement's lowest and highest value at each time (N each; a (k, N) requirement's over k)."""
        values = np.asarray(self.required(requirements), dtype=float)
        return (values.min(axis=0), values.max(axis=0)) if values.ndim > 1 else (values, values)

    def crossing(self, requirements: Requirements, extremes: tuple | None = None) -> dict | None:
        """The first time the requirement leaves ``[lower, upper]``: ``{"time_s", "value", "bound", "margin",
        "position_m"}`` (``margin`` negative, in the unit), or None if it stays within. ``extremes``: the
        requirement's, where the caller has them."""
        lowest, highest = extremes or self._extremes(requirements)
        with np.errstate(invalid="ignore"):  # a non-finite step is the run's divergence, stopped as such
            below, above = lowest < self.lower, highest > self.upper
        violated = (below | above) & np.isfinite(lowest) & np.isfinite(highest)
        if not violated.any():
            return None
        k = int(np.argmax(violated))
        value, bound = (float(highest[k]), self.upper) if not below[k] else (float(lowest[k]), self.lower)
        return {"time_s": float(requirements.times_s[k]), "value": value, "bound": float(bound),
                "margin": -abs(value - bound), "position_m": requirements.position_m[:, k].tolist()}

    def entry(self, requirements: Requirements) -> dict:
        """The limit's report entry: the required range (its peak is the end nearer a bound), the bounds, the
        margin (the smaller distance inside the bounds; negative when violated), that margin as a fraction of the
        limit's :attr:`span` and the first violation."""
        lowest, highest = self._extremes(requirements)
        below, above = float(np.min(lowest)) - self.lower, self.upper - float(np.max(highest))  # inf: unbounded
        crossing = self.crossing(requirements, (lowest, highest))
        return {
            "limit": self.name, "unit": self.unit, "source": self.source,
            "required_min": float(np.min(lowest)), "required_max": float(np.max(highest)),
            "required_peak": float(np.max(highest)) if above <= below else float(np.min(lowest)),
            "lower": None if not np.isfinite(self.lower) else float(self.lower),
            "upper": None if not np.isfinite(self.upper) else float(self.upper),
            "margin": min(below, above),
            "relative_margin": min(below, above) / self.span,
            "first_violation_s": None if crossing is None else crossing["time_s"],
            "first_violation_position_m": None if crossing is None else crossing["position_m"],
        }

    def describe(self, value: float) -> str:
        """``"speed 67 m/s > 34.4 m/s"``: a value beyond this limit, in words."""
        unit = f" {self.unit}" if self.unit else ""
        if value < self.lower:
            return f"{self.name} {value:.3g}{unit} < {self.lower:.4g}{unit}"
        return f"{self.name} {value:.3g}{unit} > {self.upper:.4g}{unit}"


def vehicle_limits(resolved: ResolvedScenario) -> tuple[list[VehicleLimit], list[str]]:
    """The limits the vehicle file (and the scenario's thrust floor) state, and the names of those it does not
    give (unchecked).

    The body-rate limit is the vehicle's ``max_body_rate_deg_s`` where it gives one, else the scenario's
    ``limits.max_body_rate_deg_s``; the tilt limit is checked only where the vehicle file states one.
    """
    params, rotors, gimbal = resolved.multicopter, resolved.multicopter.rotors, resolved.multicopter.gimbal_limits
    scenario_limits = resolved.scenario.limits
    weight = params.mass_kg * params.gravity_m_s2
    given_rate = math.isfinite(params.max_body_rate_deg_s)
    candidates = [
        VehicleLimit("thrust_to_weight", "", scenario_limits.min_thrust_to_weight,
                     (rotors.max_thrust_N * rotors.count / weight) if np.isfinite(rotors.max_thrust_N) else math.inf,
                     "limits.min_thrust_to_weight; rotors.max_thrust_N × rotors.count",
                     lambda r: r.thrust_N / weight),
        VehicleLimit("rotor_thrust", "N", rotors.min_thrust_N, rotors.max_thrust_N,
                     "rotors.min_thrust_N, rotors.max_thrust_N", lambda r: r.rotor_thrusts_N),
        VehicleLimit("body_rate", "deg/s", -math.inf,
                     params.max_body_rate_deg_s if given_rate else scenario_limits.max_body_rate_deg_s,
                     "max_body_rate_deg_s" if given_rate else "limits.max_body_rate_deg_s",
                     lambda r: r.body_rate_deg_s),
        VehicleLimit("tilt", "deg", -math.inf, params.max_tilt_deg, "max_tilt_deg", lambda r: r.tilt_deg),
        VehicleLimit("gimbal_roll", "deg", *gimbal.roll_range_deg, "gimbal_limits.roll_range_deg",
                     lambda r: r.gimbal_angles_deg[0]),
        VehicleLimit("gimbal_pitch", "deg", *gimbal.pitch_range_deg, "gimbal_limits.pitch_range_deg",
                     lambda r: r.gimbal_angles_deg[1]),
        VehicleLimit("gimbal_rate", "deg/s", -math.inf, gimbal.max_rate_deg_s, "gimbal_limits.max_rate_deg_s",
                     lambda r: np.abs(r.gimbal_rates_deg_s)),
        VehicleLimit("speed", "m/s", -math.inf, params.max_speed_m_s, "max_speed_m_s", lambda r: r.speed_m_s),
    ]
    rotors_given = all(np.isfinite([rotors.arm_length_m, rotors.torque_per_thrust_m]))
    limits, unchecked = [], []
    for limit in candidates:
        stated = (np.isfinite(limit.lower) or np.isfinite(limit.upper)) and (limit.name != "rotor_thrust"
                                                                            or rotors_given)
        (limits if stated else unchecked).append(limit if stated else limit.name)
    return limits, unchecked


def feasibility_report(resolved: ResolvedScenario, requirements: Requirements) -> dict:
    """Each requirement of the exact emulation against the vehicle's and the scenario's limits
    (:func:`vehicle_limits`).

    Returns:
        ``{"scenario", "vehicle", "feasible", "limits": [...], "unchecked": [...], "torque_max_Nm"}``: one entry
        per limit with the required range and peak, the bounds, the margin (in the limit's unit; negative when
        violated), the first violation's time (s) and the multicopter's position then (m, W), or null;
        ``unchecked`` names the limits the vehicle file does not give.
    """
    req = requirements
    limits, unchecked = vehicle_limits(resolved)
    entries = [limit.entry(req) for limit in limits]
    if req.singular:
        end = float(req.times_s[-1]) + resolved.scenario.log_period_s
        entries.append({"limit": "regular_emulation", "unit": "", "source": req.singular, "required_min": None,
                        "required_max": None, "required_peak": None, "lower": None, "upper": None, "margin": None,
                        "relative_margin": None,
                        "first_violation_s": end, "first_violation_position_m": req.position_m[:, -1].tolist()})
    return {"scenario": resolved.scenario.name, "vehicle": resolved.multicopter.name,
            "feasible": all(entry["first_violation_s"] is None for entry in entries),
            "limits": entries, "unchecked": unchecked,
            "torque_max_Nm": float(np.linalg.norm(req.torque_Nm, axis=0).max())}


class EnvelopeMonitor:
    """The first crossing of each vehicle limit (:func:`vehicle_limits`) over a run's integrator steps.

    Every backend feeds it the requirements of each batch of steps it took
    (:meth:`observe`), in time order; it keeps, per limit, the first step whose
    requirement lies beyond it, with the value, the bound and the margin.
    """

    def __init__(self, resolved: ResolvedScenario):
        self.limits, _ = vehicle_limits(resolved)
        self.crossings: dict[str, dict] = {}
        """Limit name → ``{"time_s", "value", "bound", "margin", "position_m", "source"}`` of its first crossing."""

    def observe(self, requirements: Requirements, stopping: list[str] = ()) -> tuple[VehicleLimit, dict] | None:
        """Records the first crossings among these steps; returns the earliest new one of the limits named in
        ``stopping``, or None. The run stops there, so crossings of these steps after it are not recorded."""
        earliest, new = None, {}
        for limit in self.limits:
            if limit.name in self.crossings:
                continue
            crossing = limit.crossing(requirements)
            if crossing is not None:
                new[limit.name] = {**crossing, "source": limit.source}
                if limit.name in stopping and (earliest is None or crossing["time_s"] < earliest[1]["time_s"]):
                    earliest = (limit, crossing)
        stop_s = earliest[1]["time_s"] if earliest else math.inf
        self.crossings.update({name: crossing for name, crossing in new.items() if crossing["time_s"] <= stop_s})
        return earliest


def envelope_section(resolved: ResolvedScenario, report: dict, step_crossings: dict[str, dict]) -> dict:
    """A run's ``envelope`` metrics: the vehicle, whether the run stayed within its limits at every step and at
    every log sample, the log's :func:`feasibility_report` entries, the per-step first crossings, and a one-line
    verdict (``"within the alta_x's envelope"`` or ``"outside the alta_x's envelope: speed 67 m/s > 34.4 m/s"``)."""
    limits = {limit.name: limit for limit in vehicle_limits(resolved)[0]}
    crossed = []
    for entry in report["limits"]:
        if entry["first_violation_s"] is None:
            continue
        if entry["limit"] == "regular_emulation":
            crossed.append((entry["first_violation_s"], "no regular emulation"))
            continue
        peak = entry["required_peak"]
        crossed.append((entry["first_violation_s"], limits[entry["limit"]].describe(peak)))
    in_log = {entry["limit"] for entry in report["limits"] if entry["first_violation_s"] is not None}
    crossed += [(crossing["time_s"], limits[name].describe(crossing["value"]))  # seen between log samples only
                for name, crossing in step_crossings.items() if name not in in_log]
    crossed.sort()
    vehicle = resolved.multicopter.name
    verdict = (f"within the {vehicle}'s envelope" if not crossed else
               f"outside the {vehicle}'s envelope: {', '.join(words for _, words in crossed)}")
    return {"vehicle": vehicle, "within": not crossed, "verdict": verdict, "limits": report["limits"],
            "unchecked": report["unchecked"], "step_crossings": step_crossings}


def level_flight_thrust_N(params: MulticopterParams, speed_m_s: float) -> float:
    """The thrust (N) that holds the multicopter in level flight at ``speed_m_s`` against its weight and its
    rotor and body drag (the vehicle file's coefficients, whatever ``drag_model`` says)."""
    coefficients = drag_coefficients(dataclasses.replace(params, drag_model="rotor_and_body"))
    weight = params.mass_kg * params.gravity_m_s2
    _, thrust = attitude_for_force(np.array([0.0, 0.0, weight]), np.array([speed_m_s, 0.0, 0.0]),
                                   np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), coefficients)
    return thrust


def drag_limited_speed_m_s(params: MulticopterParams) -> float:
    """The level-flight speed (m/s) at which weight and drag take the rotors' whole thrust (``count ×
    max_thrust_N``): no speed above it can be held (bisection to 1e-9 m/s)."""
    total = params.rotors.count * params.rotors.max_thrust_N
    low, high = 0.0, 1.0
    while level_flight_thrust_N(params, high) < total:
        low, high = high, 2.0 * high
    while high - low > 1e-9:
        middle = 0.5 * (low + high)
        low, high = (middle, high) if level_flight_thrust_N(params, middle) < total else (low, middle)
    return 0.5 * (low + high)


def format_report(report: dict) -> str:
    """The report as terminal lines."""
    lines = [f"{report['scenario']}: {'feasible' if report['feasible'] else 'INFEASIBLE'}"]
    for entry in report["limits"]:
        if entry["limit"] == "regular_emulation":
            lines.append(f"  no regular emulation: {entry['source']}")
            continue
        bounds = (f"[{'−∞' if entry['lower'] is None else format(entry['lower'], '.4g')}, "
                  f"{'∞' if entry['upper'] is None else format(entry['upper'], '.4g')}]")
        violation = ("" if entry["first_violation_s"] is None else
                     f"; first violated at t = {entry['first_violation_s']:.3f} s at "
                     f"{np.round(entry['first_violation_position_m'], 1).tolist()} m")
        lines.append(f"  {entry['limit']:<17} required {entry['required_min']:.4g}…{entry['required_max']:.4g} "
                     f"{entry['unit']} against {bounds}: margin {entry['margin']:.4g}{violation}")
    if report["unchecked"]:
        lines.append(f"  not checked (the vehicle file gives no limit): {', '.join(report['unchecked'])}")
    return "\n".join(lines)
