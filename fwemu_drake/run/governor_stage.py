"""The reference governor's stage (``governor.enabled``): its limits from the vehicle file, its wiring into python
mode's Diagram, and its metrics.

This module owns :func:`governor_limits` (the vehicle's limits, less ``governor.margin`` of each span),
:func:`flight_preview` (the reference ahead, for ``governor.preview: flight``), :func:`add_governor` (the block
between the reference and the controller) and :func:`governor_metrics`.
The block is :class:`~fwemu_drake.systems.ReferenceGovernor`; ``docs/envelope.md`` says what it does.
"""

import numpy as np

from ..layouts import GOVERNOR_ACTIVE, GOVERNOR_OFFSET_NORM
from ..models.drag import drag_coefficients
from ..models.governor import GovernorLimits, governor_limits_of
from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError
from ..systems import LivePilot, ReferenceGovernor
from .aircraft import aircraft_reference_data, fly_aircraft

RECOVERED_ERROR_M = 1e-3
"""The offset below which the governed flight counts as back on the reference (m)."""


def governor_limits(resolved: ResolvedScenario) -> GovernorLimits:
    """The limits the scenario's governor keeps (:func:`~fwemu_drake.models.governor.governor_limits_of` of its
    vehicle, its thrust floor and body-rate limit, and ``governor.margin``)."""
    s = resolved.scenario
    return governor_limits_of(resolved.multicopter, s.limits.min_thrust_to_weight, s.limits.max_body_rate_deg_s,
                              s.governor.margin)


def governor_refusal(resolved: ResolvedScenario, backend: str) -> str:
    """Why the governor cannot run: python mode only."""
    return f"'governor.enabled' runs in python mode only: set 'simulation_mode: python' (not {backend})"


def check_governor_supported(resolved: ResolvedScenario) -> None:
    """Refuses, by name, what the governor does not cover: the three-axis gimbal and a gimbal lever arm."""
    multicopter = resolved.scenario.multicopter
    if multicopter.gimbal != "two_axis" or any(multicopter.camera_lever_arm_m):
        raise ParameterError("'governor.enabled' covers the two-axis gimbal with the camera at the centre of mass: "
                             "set 'multicopter.gimbal: two_axis' and 'multicopter.camera_lever_arm_m: [0, 0, 0]'")


def flight_preview(resolved: ResolvedScenario, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The aircraft camera's reference every ``period_s`` from 0 to the run's end (times (M,) in s, (25, M)):
    the aircraft flown alone, ahead of the run (what ``governor.preview: flight`` reads)."""
    times = np.arange(0.0, resolved.scenario.duration_s + 0.5 * period_s, period_s)
    states = fly_aircraft(resolved, times)
    return times, aircraft_reference_data(resolved, states, resolved.pilot.values(times), times)[0]


def add_governor(w) -> None:
    """Puts the governor between the reference (``w.reference``) and the controller in python mode's wiring
    (:class:`~fwemu_drake.run.stages.PythonWiring`); logs its status as ``governor``.

    Raises:
        ParameterError: a case :func:`check_governor_supported` refuses, or the flight's preview with a live
            pilot, whose flight is not known ahead.
    """
    r = w.resolved
    check_governor_supported(r)
    setup = r.scenario.governor
    period = 1.0 / setup.rate_hz
    if setup.preview == "flight" and isinstance(w.blocks["pilot"], LivePilot):
        raise ParameterError("'governor.preview: flight' reads the flight ahead, which a live pilot's is not: set "
                             "'governor.preview: taylor'")
    preview = flight_preview(r, period) if setup.preview == "flight" else None
    governor = w.blocks["reference_governor"] = w.add("reference_governor", ReferenceGovernor(
        governor_limits(r), drag_coefficients(r.multicopter), period, int(round(setup.horizon_s / period)),
        setup.solver, r.start.governor_offset, preview))
    w.builder.Connect(w.reference, governor.get_reference_input_port())
    w.builder.Connect(w.blocks["multicopter"].get_state_output_port(), governor.get_multicopter_state_input_port())
    w.reference = governor.get_governed_reference_output_port()
    w.logged["governor"] = governor.get_governor_status_output_port()


def governor_metrics(t: np.ndarray, status: np.ndarray, position_error_m: np.ndarray,
                     solve_times_s: list[float]) -> dict:
    """The governor's figures from the log: how long it was in use (while its offset is not exactly zero), the
    camera position error then, when the offset fell below :data:`RECOVERED_ERROR_M` for the last time and how
    long after its largest value, and the programs' solve times (s).

    Args:
        t: the log's times (s).
        status: the logged ``governor`` status (4, N).
        position_error_m: the camera position error at those times (m).
        solve_times_s: every program's solve time (s).
    """
    active = status[GOVERNOR_ACTIVE] > 0.5
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    result = {"active_time_s": float(active.sum() * period), "first_active_s": None, "last_active_s": None,
              "position_error_max_while_active_m": None, "recovered_at_s": None, "recovery_time_s": None,
              "programs": len(solve_times_s),
              "solve_time_median_s": float(np.median(solve_times_s)) if solve_times_s else None,
              "solve_time_max_s": float(np.max(solve_times_s)) if solve_times_s else None}
    if not active.any():
        return result
    indices = np.flatnonzero(active)
    result["first_active_s"], result["last_active_s"] = float(t[indices[0]]), float(t[indices[-1]])
    result["position_error_max_while_active_m"] = float(np.nanmax(position_error_m[active]))
    above = np.flatnonzero(status[GOVERNOR_OFFSET_NORM] > RECOVERED_ERROR_M)
    if len(above) and above[-1] + 1 < len(t):
        result["recovered_at_s"] = float(t[above[-1] + 1])
        peak_s = float(t[int(np.argmax(status[GOVERNOR_OFFSET_NORM]))])
        result["recovery_time_s"] = result["recovered_at_s"] - peak_s
    return result
