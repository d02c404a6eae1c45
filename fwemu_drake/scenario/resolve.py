"""The resolved scenario: everything a run needs, computed once from a scenario.

This module owns :class:`ResolvedScenario` and :func:`resolve`: the vehicles'
parameters (each file read and checked once), the aircraft's trim and initial
state, the pilot's schedule, the wind and lever arms as arrays, the feedback
coefficients and the multicopter's start on the camera reference. Both
simulation modes, the diagram builders and the analysis take it; nothing
below it reloads a file or recomputes what it holds.
"""

import dataclasses

import numpy as np

from ..layouts import FW_POSITION, FW_VELOCITY
from ..models.camera_reference import FastCameraReference
from ..models.dfl import FeedbackCoefficients, InitialState, feedback_coefficients_of, initial_state_on_reference
from ..models.fixed_wing import FixedWingConstants, TrimPoint, fixed_wing_constants, trim_level_flight
from ..models.params import FixedWingParams, MulticopterParams, load_fixed_wing_params, load_multicopter_params
from .schema import Scenario

PILOT_FIELDS = ("thrust_N", "aileron_rad", "elevator_rad", "rudder_rad")
"""The fields of a pilot step, in the order of ``u_A``."""


@dataclasses.dataclass(frozen=True)
class ResolvedScenario:
    """A scenario with everything derived from it that a run needs (:func:`resolve`)."""

    scenario: Scenario
    aircraft: FixedWingParams
    aircraft_constants: FixedWingConstants
    """The aircraft's derived constants and coefficient tables."""
    multicopter: MulticopterParams
    trim: TrimPoint
    """Wings-level trim for ``aircraft.trim_elevator_rad`` (at the origin)."""
    aircraft_initial_state: np.ndarray
    """``x_A(0)`` (13): the trim at ``aircraft.initial_position_m``, speed replaced by ``initial_speed_m_s``."""
    pilot_times: np.ndarray
    """Step times (s), the first 0; the last is the end of the run (:func:`pilot_schedule`)."""
    pilot_inputs: np.ndarray
    """``u_A`` (4, k) from each of ``pilot_times`` on."""
    wind_W: np.ndarray
    """Constant wind (3, m/s, W)."""
    aircraft_camera_lever_arm_m: np.ndarray
    """``t_AC`` (3, m, aircraft body)."""
    multicopter_camera_lever_arm_m: np.ndarray
    """``t_G`` (3, m, multicopter body)."""
    feedback: FeedbackCoefficients
    """The controller's feedback coefficients (from ``scenario.controller``)."""
    start: InitialState
    """The extended multicopter's start: on the camera reference at t = 0, plus the initial offset."""

    def pilot_input_at(self, t: float) -> np.ndarray:
        """``u_A`` (4) in force at time ``t`` (s): a step's input from its own time on."""
        return self.pilot_inputs[:, int(np.searchsorted(self.pilot_times[:-1], t, side="right")) - 1].copy()

    def with_initial_offset(self, offset_m: np.ndarray) -> "ResolvedScenario":
        """The same run with the multicopter started at another offset (m, W) from the reference (a sweep's)."""
        offset = np.asarray(offset_m, dtype=float).reshape(3)
        scenario = dataclasses.replace(self.scenario, multicopter=dataclasses.replace(
            self.scenario.multicopter, initial_position_offset_m=offset.tolist()))
        start = start_on_reference(self.aircraft_constants, self.multicopter, self.aircraft_initial_state,
                                   self.pilot_inputs[:, 0], self.wind_W, self.aircraft_camera_lever_arm_m,
                                   self.multicopter_camera_lever_arm_m, offset)
        return dataclasses.replace(self, scenario=scenario, start=start)


def pilot_schedule(scenario: Scenario, trim: TrimPoint) -> tuple[np.ndarray, np.ndarray]:
    """Returns the pilot's piecewise-constant input ``u_A(t)`` as (times (k,), inputs (4, k)).

    Starts from the trim input; each step replaces the inputs it names from its
    ``time_s`` on (steps at the same time merge). The last column, at the end
    of the run, repeats the input before it.
    """
    times, inputs = [0.0], [trim.control.copy()]
    for step in scenario.pilot:
        u = inputs[-1].copy()
        for i, field in enumerate(PILOT_FIELDS):
            value = getattr(step, field)
            if value is not None:
                u[i] = value
        if step.time_s <= times[-1]:
            inputs[-1] = u
        else:
            times.append(step.time_s)
            inputs.append(u)
    times.append(max(scenario.duration_s, times[-1] + 1e-9))
    inputs.append(inputs[-1])
    return np.array(times), np.column_stack(inputs)


def start_on_reference(constants: FixedWingConstants, multicopter: MulticopterParams, x_A: np.ndarray,
                       u_A: np.ndarray, wind_W: np.ndarray, camera_lever_arm_A: np.ndarray,
                       camera_lever_arm_M: np.ndarray, offset_m: np.ndarray) -> InitialState:
    """The extended multicopter state on the aircraft camera's reference at ``(x_A, u_A, wind_W)``, plus
    ``offset_m`` (m, W) on its position (``initial_state_on_reference`` of the exact reference)."""
    reference = FastCameraReference(constants, camera_lever_arm_A)(x_A, u_A, wind_W)
    return initial_state_on_reference(reference, multicopter, camera_lever_arm_M, offset_m)


def resolve(scenario: Scenario) -> ResolvedScenario:
    """Resolves a validated scenario: reads and checks the parameter files, trims, schedules, starts.

    Raises:
        ParameterError: a parameter file is unreadable or non-physical, no trim
            exists, or the reference admits no regular start (free fall, or the
            gimbal at its singularity).
    """
    aircraft = load_fixed_wing_params(scenario.aircraft.params_file or None)
    multicopter = load_multicopter_params(scenario.multicopter.params_file or None)
    trim = trim_level_flight(aircraft, elevator_rad=scenario.aircraft.trim_elevator_rad)
    x_A0 = trim.state.copy()
    x_A0[FW_POSITION] = scenario.aircraft.initial_position_m
    if scenario.aircraft.initial_speed_m_s is not None:
        x_A0[FW_VELOCITY] *= scenario.aircraft.initial_speed_m_s / trim.speed_m_s
    times, inputs = pilot_schedule(scenario, trim)
    constants = fixed_wing_constants(aircraft)
    wind_W = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
    lever_A = np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float)
    lever_M = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    start = start_on_reference(constants, multicopter, x_A0, inputs[:, 0], wind_W, lever_A, lever_M,
                               np.asarray(scenario.multicopter.initial_position_offset_m, dtype=float))
    return ResolvedScenario(
        scenario=scenario, aircraft=aircraft, aircraft_constants=constants, multicopter=multicopter, trim=trim,
        aircraft_initial_state=x_A0, pilot_times=times, pilot_inputs=inputs, wind_W=wind_W,
        aircraft_camera_lever_arm_m=lever_A, multicopter_camera_lever_arm_m=lever_M,
        feedback=feedback_coefficients_of(scenario.controller), start=start)
