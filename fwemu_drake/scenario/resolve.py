"""The resolved scenario: everything a run needs, computed once from a scenario.

This module owns :class:`ResolvedScenario` and :func:`resolve`: the vehicles'
parameters (each file read and checked once), the aircraft's trim and initial
state, the pilot's command, the wind and lever arms as arrays, the feedback
coefficients and the multicopter's start on the camera reference. Both
simulation modes, the diagram builders and the analysis take it; nothing
below it reloads a file or recomputes what it holds.
"""

import dataclasses
import math

import numpy as np

from ..layouts import CONTROL_THRUST, FW_POSITION, FW_VELOCITY, QUATERNION, REF_POSITION_DERIVATIVES
from ..models.aircraft_gusts import GUST_DERIVATIVES, SinusoidalGusts, gust_jet, sinusoidal_dryden_gusts
from ..models.camera_reference import FastCameraReference
from ..models.drag import drag_coefficients, has_coefficients
from ..models.dfl import FeedbackCoefficients, feedback_coefficients_of
from ..models.start import InitialState, initial_state_on_reference
from ..models.fixed_wing import (
    FixedWingConstants,
    TrimPoint,
    actuated_state,
    fixed_wing_constants,
    trim_level_flight,
    trim_steady_turn,
)
from ..models.params import (
    DRAG_MODELS,
    PILOT_THRUST_FACTOR,
    FixedWingParams,
    MulticopterParams,
    ParameterError,
    load_fixed_wing_params,
    load_multicopter_params,
)
from ..models.governor import GovernorLimits, feasible_start_offset, governor_limits_of, with_offset
from ..models.lever_arm import heading_sign_at, lever_arm_target, pivot_derivatives, series_order
from ..models.lever_arm_preview import LeverArmPreview
from ..models.pilot_command import PilotCommand, PilotCommandError, Transition, pilot_command
from ..models.redundancy import initial_camera_roll, virtual_reference
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..models.turbulence import TURBULENCE_INTENSITIES, DrydenTurbulence, dryden_low_altitude
from .schema import MAX_DEFLECTION_RAD, PILOT_FIELDS, PlantMismatch, Scenario



@dataclasses.dataclass(frozen=True)
class ResolvedScenario:
    """A scenario with everything derived from it that a run needs (:func:`resolve`)."""

    scenario: Scenario
    aircraft: FixedWingParams
    aircraft_constants: FixedWingConstants
    """The aircraft's derived constants and coefficient tables."""
    multicopter: MulticopterParams
    trim: TrimPoint
    """The start's trim (at the origin): wings level for ``aircraft.trim_elevator_rad``, or the steady turn of
    ``aircraft.steady_turn`` (:func:`start_trim`)."""
    aircraft_initial_state: np.ndarray
    """``x_A(0)`` (13, or 21 with actuators): the trim at ``aircraft.initial_position_m``, speed replaced by
    ``initial_speed_m_s``; the actuators at rest on the trim input."""
    pilot: PilotCommand
    """The pilot's command ``[F, δa, δe, δr]`` over the run (:func:`pilot_command_of`): the aircraft's
    input, or with actuators their command."""
    wind_W: np.ndarray
    """The aircraft's constant wind, or its gusts' mean (3, m/s, W)."""
    aircraft_camera_lever_arm_m: np.ndarray
    """``t_AC`` (3, m, aircraft body)."""
    multicopter_camera_lever_arm_m: np.ndarray
    """``t_G`` (3, m, multicopter body)."""
    feedback: FeedbackCoefficients
    """The controller's feedback coefficients (from ``scenario.controller``)."""
    start: InitialState
    """The extended multicopter's start: on the camera reference at t = 0, plus the initial offset."""
    multicopter_turbulence: DrydenTurbulence | None = None
    """With ``multicopter.turbulence``, the Dryden model of the gusts at the multicopter."""
    aircraft_gusts: SinusoidalGusts | None = None
    """With ``aircraft.turbulence``, the aircraft's wind as a sum of sinusoids about ``wind_W``."""
    plant_multicopter: MulticopterParams | None = None
    """The plant's multicopter: ``multicopter`` with ``multicopter.plant_mismatch`` applied (None: the same)."""
    lever_arm_preview: LeverArmPreview | None = None
    """With ``lever_arm_compensation: preview``, the stable inversion over the run
    (:func:`fwemu_drake.run.preview.with_lever_arm_preview` solves it and starts the multicopter on it)."""

    @property
    def plant(self) -> MulticopterParams:
        """The multicopter the plant flies: ``plant_multicopter``, or the nominal ``multicopter``."""
        return self.plant_multicopter or self.multicopter

    @property
    def plant_camera_lever_arm_m(self) -> np.ndarray:
        """The plant's gimbal lever arm (3, m, body): ``t_G`` plus ``plant_mismatch.camera_lever_arm_offset_m``."""
        return self.multicopter_camera_lever_arm_m + np.asarray(
            self.scenario.multicopter.plant_mismatch.camera_lever_arm_offset_m, dtype=float)

    @property
    def gimbal(self) -> str:
        """The multicopter's gimbal, ``two_axis`` or ``three_axis`` (``scenario.multicopter.gimbal``)."""
        return self.scenario.multicopter.gimbal

    @property
    def camera_offset_C(self) -> np.ndarray:
        """``t_C`` (3, m, camera axes): the camera from the gimbal's pivot."""
        return np.asarray(self.scenario.multicopter.camera_offset_in_camera_m, dtype=float)

    @property
    def lever_arm_compensation(self) -> str:
        """How the gimbal's lever arm is compensated: ``multicopter.lever_arm_compensation`` where the
        scenario has a lever arm or a camera offset, else ``none``."""
        return lever_arm_compensation_of(self.scenario)

    @property
    def lever_arm_target(self) -> bool:
        """Whether a :class:`~fwemu_drake.systems.LeverArmTarget` sets the controller's position target
        (``preview`` or ``feedforward``; the controller then has no lever arm of its own)."""
        return self.lever_arm_compensation in TARGET_COMPENSATIONS

    @property
    def multicopter_air_moves(self) -> bool:
        """Whether the real air at the multicopter moves (``multicopter.wind_velocity_m_s`` or ``turbulence``)."""
        return self.multicopter_turbulence is not None or bool(any(self.scenario.multicopter.wind_velocity_m_s))

    @property
    def sensed(self) -> bool:
        """Whether the controller reads a measurement or an estimate (``multicopter.sensing.mode`` not ideal)."""
        return self.scenario.multicopter.sensing.mode != "ideal"

    @property
    def has_drag(self) -> bool:
        """Whether the controller's model has drag (:func:`~fwemu_drake.models.drag.drag_coefficients`)."""
        return drag_coefficients(self.multicopter) is not None

    @property
    def has_body_drag(self) -> bool:
        """Whether that drag has the quadratic body term (``rotor_and_body``)."""
        coefficients = drag_coefficients(self.multicopter)
        return coefficients is not None and has_coefficients(coefficients.body)

    def pilot_input_at(self, t: float) -> np.ndarray:
        """The pilot's command (4) at time ``t`` (s): a step's input from its own time on."""
        return self.pilot.value_at(t)

    def with_initial_offset(self, offset_m: np.ndarray) -> "ResolvedScenario":
        """The same run with the multicopter started at another offset (m, W) from the reference (a sweep's)."""
        offset = np.asarray(offset_m, dtype=float).reshape(3)
        scenario = dataclasses.replace(self.scenario, multicopter=dataclasses.replace(
            self.scenario.multicopter, initial_position_offset_m=offset.tolist()))
        start = start_on_reference(self.aircraft_constants, self.multicopter, self.aircraft_initial_state,
                                   self.pilot_input_at(0.0), self.wind_W, self.aircraft_camera_lever_arm_m,
                                   self.multicopter_camera_lever_arm_m, offset, self.gimbal, self.feedback,
                                   self.lever_arm_target, self.camera_offset_C,
                                   self.scenario.multicopter.lever_arm_refinement_passes, self.lever_arm_preview)
        return dataclasses.replace(self, scenario=scenario, start=start)

    def aircraft_wind_at(self, t: float | np.ndarray) -> np.ndarray:
        """The aircraft's wind at time ``t`` (s; or at k times, then (3, k)): ``wind_W`` (3), or the gusts'
        value (3, m/s, W)."""
        if self.aircraft_gusts is None:
            return self.wind_W
        return gust_jet(self.aircraft_gusts, np.asarray(t, dtype=float), derivatives=0)[0]

    def aircraft_winds(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The aircraft's wind and its derivatives at ``t`` (s; or at k times): ``(w, [ẇ, ẅ, w⃛])``, (3[, k]) and
        (3, 3[, k]), W, from one evaluation of the gusts; for a constant wind ``(wind_W, None)``."""
        if self.aircraft_gusts is None:
            return self.wind_W, None
        jet = gust_jet(self.aircraft_gusts, np.asarray(t, dtype=float))
        return jet[0], jet[1:]


TARGET_COMPENSATIONS = ("preview", "feedforward")
"""The compensations by a position target from the reference (:class:`~fwemu_drake.systems.LeverArmTarget`)."""


def lever_arm_compensation_of(scenario: Scenario) -> str:
    """``scenario.multicopter.lever_arm_compensation`` where it has a gimbal lever arm or a camera offset,
    else ``none``."""
    offsets = any(scenario.multicopter.camera_lever_arm_m) or any(scenario.multicopter.camera_offset_in_camera_m)
    return scenario.multicopter.lever_arm_compensation if offsets else "none"


def _check_pilot_value(value: float, channel: int, where: str, aircraft: FixedWingParams) -> None:
    """Refuses a pilot's command beyond the aircraft file's ranges (its thrust up to
    :data:`~fwemu_drake.models.params.PILOT_THRUST_FACTOR` × ``max_thrust_N``, its surfaces within
    ``max_deflection_rad``), naming the entry and the bound."""
    if channel == CONTROL_THRUST:
        bound = PILOT_THRUST_FACTOR * aircraft.max_thrust_N
        if math.isfinite(bound) and value > bound:
            raise ParameterError(f"'{where}': {value:.6g} N is beyond the {aircraft.name}'s thrust range: at most "
                                 f"{PILOT_THRUST_FACTOR:g} × its max_thrust_N ({aircraft.max_thrust_N:g} N) = "
                                 f"{bound:.6g} N")
        return
    bound = aircraft.max_deflection_rad[channel - 1]
    if abs(value) > bound:
        surface = ("aileron", "elevator", "rudder")[channel - 1]
        raise ParameterError(f"'{where}': {value:.4g} rad is beyond the {aircraft.name}'s {surface} range, "
                             f"±{bound:g} rad (its max_deflection_rad[{channel - 1}])")


def pilot_command_of(scenario: Scenario, trim: TrimPoint, aircraft: FixedWingParams | None = None) -> PilotCommand:
    """Returns the pilot's command over the run: the trim input, changed by each ``pilot`` entry.

    Entries at the same time merge (a later step of the same input replaces an
    earlier one). A transition may not start on an input before that input's
    last transition has finished.

    Raises:
        ParameterError: overlapping transitions, a doublet reaching a negative thrust or a deflection beyond
            ±:data:`MAX_DEFLECTION_RAD`, or (given ``aircraft``) a command beyond its file's ranges, naming the
            entry.
    """
    current = trim.control.astype(float).copy()
    transitions = []
    for i, entry in enumerate(scenario.pilot):
        for channel, field in enumerate(PILOT_FIELDS):
            value = getattr(entry, field)
            if value is None:
                continue
            where = f"pilot[{i}].{field}"
            if entry.shape == "doublet":
                reached = (current[channel] + value, current[channel] - value)
                if channel == CONTROL_THRUST and min(reached) < 0.0:
                    raise ParameterError(f"'{where}': the doublet takes the thrust from {current[channel]:.6g} N to "
                                         f"{min(reached):.6g} N (a thrust is non-negative)")
                if channel != CONTROL_THRUST and max(abs(r) for r in reached) > MAX_DEFLECTION_RAD:
                    raise ParameterError(f"'{where}': the doublet reaches {max(reached, key=abs):.4g} rad, beyond "
                                         f"±{MAX_DEFLECTION_RAD} rad")
                for end in reached if aircraft is not None else ():
                    _check_pilot_value(end, channel, where, aircraft)
            else:
                current[channel] = value
                if aircraft is not None:
                    _check_pilot_value(value, channel, where, aircraft)
            transitions.append(Transition(channel, entry.time_s, entry.shape, value, entry.duration_s or 0.0, where))
    try:
        return pilot_command(trim.control, transitions, scenario.duration_s)
    except PilotCommandError as e:
        raise ParameterError(str(e)) from None


def start_on_reference(constants: FixedWingConstants, multicopter: MulticopterParams, x_A: np.ndarray,
                       u_A: np.ndarray, wind_W: np.ndarray, camera_lever_arm_A: np.ndarray,
                       camera_lever_arm_M: np.ndarray, offset_m: np.ndarray, gimbal: str = "two_axis",
                       feedback: FeedbackCoefficients | None = None, position_target: bool = False,
                       camera_offset_C: np.ndarray | None = None, passes: int = 0,
                       preview: LeverArmPreview | None = None,
                       wind_derivatives_W: np.ndarray | None = None,
                       governor: GovernorLimits | None = None) -> InitialState:
    """The extended multicopter state on the aircraft camera's reference at ``(x_A, u_A, wind_W)``, plus
    ``offset_m`` (m, W) on its position (``initial_state_on_reference`` of the exact reference). With
    ``wind_derivatives_W`` (``[ẇ, ẅ, w⃛]``, (3, 3)) the wind moves (the aircraft's gusts). With ``governor``
    (the reference governor's limits) it starts on the reference plus the governor's feasible start offset
    (:func:`~fwemu_drake.models.governor.feasible_start_offset`, at the plain start's attitude).

    With the three-axis gimbal the body and the inner joints start on the virtual camera at the planner's
    start ``γ*(0)`` (:func:`~fwemu_drake.models.redundancy.initial_camera_roll`; ``feedback`` gives the
    planner's rate), and the camera roll joint at ``γ*(0)``. With ``position_target`` (a lever arm compensated
    by a position target) the body starts on the target ``p_M*`` and its derivatives, with the heading
    branch ``b1·c1 > 0`` of the ``t_G = 0`` start: the target of ``preview`` (the stable inversion) when
    given, else of :func:`~fwemu_drake.models.lever_arm.lever_arm_target`.
    """
    moving = 0 if wind_derivatives_W is None else GUST_DERIVATIVES
    reference = FastCameraReference(constants, camera_lever_arm_A, wind_derivatives=moving)(x_A, u_A, wind_W,
                                                                                            wind_derivatives_W)
    roll = None
    tracked = reference
    if gimbal == "three_axis":
        roll = initial_camera_roll(reference, multicopter.gravity_m_s2)
        tracked, _ = virtual_reference(roll, reference, multicopter.gravity_m_s2, feedback.camera_roll_planner_rate)
    lever = np.asarray(camera_lever_arm_M, dtype=float)
    heading_sign = 1.0
    if position_target:
        heading_sign = heading_sign_at(tracked, multicopter.gravity_m_s2)
        P, R = FastCameraReference(constants, camera_lever_arm_A, order=series_order(passes)).series(x_A, u_A, wind_W)
        if preview is not None:
            derivatives = pivot_derivatives(P, R, camera_offset_C) - preview.derivatives(0.0)
        else:
            derivatives, _, _ = lever_arm_target(P, R, lever, multicopter.gravity_m_s2, heading_sign, roll,
                                                 feedback.camera_roll_planner_rate if roll is not None else 0.0,
                                                 camera_offset_C, passes)
        tracked = np.array(tracked, copy=True)
        tracked[REF_POSITION_DERIVATIVES] = np.asarray(derivatives).reshape(-1)
        lever = np.zeros(3)
    start = initial_state_on_reference(tracked, multicopter, lever, offset_m)
    if governor is not None:
        R_WM = rotation_matrix_from_quaternion(start.multicopter[QUATERNION])
        governor_offset = feasible_start_offset(tracked, governor, drag_coefficients(multicopter), R_WM)
        start = initial_state_on_reference(with_offset(tracked, governor_offset), multicopter, lever, offset_m)
        start = dataclasses.replace(start, governor_offset=governor_offset)
    if roll is None:
        return dataclasses.replace(start, heading_sign=heading_sign)
    return InitialState(np.concatenate([start.multicopter, [roll]]), start.compensator, roll, heading_sign)


def mismatched(params: MulticopterParams, mismatch: PlantMismatch) -> MulticopterParams | None:
    """``params`` with the mismatch's scales applied to mass, inertia and drag; None where they are all 1."""
    inertia = np.asarray(mismatch.inertia_scale, dtype=float)
    if mismatch.mass_scale == 1.0 and mismatch.drag_scale == 1.0 and np.all(inertia == 1.0):
        return None
    return dataclasses.replace(
        params, mass_kg=params.mass_kg * mismatch.mass_scale,
        inertia_diagonal_kg_m2=list(np.asarray(params.inertia_diagonal_kg_m2, dtype=float) * inertia),
        drag=params.drag.scaled(mismatch.drag_scale))


def start_trim(scenario: Scenario, aircraft: FixedWingParams) -> TrimPoint:
    """The trim the aircraft starts in (at the origin, heading +x): wings level at ``aircraft.trim_elevator_rad``,
    or the steady turn of ``aircraft.steady_turn``, whose inputs and state it then carries."""
    start = scenario.aircraft.steady_turn
    if start.speed_m_s is None:
        return trim_level_flight(aircraft, elevator_rad=scenario.aircraft.trim_elevator_rad)
    turn = trim_steady_turn(aircraft, start.speed_m_s, np.radians(start.bank_deg), np.radians(start.climb_deg))
    return TrimPoint(speed_m_s=turn.speed_m_s, alpha_rad=turn.alpha_rad, thrust_N=float(turn.control[0]),
                     elevator_rad=float(turn.control[2]), state=turn.state, control=turn.control)


def resolve(scenario: Scenario) -> ResolvedScenario:
    """Resolves a validated scenario: reads and checks the parameter files, trims, schedules, starts.

    Raises:
        ParameterError: a parameter file is unreadable or non-physical (or lacks the rotors that
            ``actuation: rotors`` needs), no trim exists, or the reference admits no regular start (free
            fall, or the gimbal at its singularity).
    """
    aircraft = load_fixed_wing_params(scenario.aircraft.params_file or None)
    multicopter = load_multicopter_params(scenario.multicopter.params_file or None)
    if scenario.multicopter.drag is not None:
        multicopter = dataclasses.replace(multicopter, drag_model=scenario.multicopter.drag)
    if multicopter.drag_model != "none" and (any(scenario.multicopter.camera_lever_arm_m)
                                              or scenario.multicopter.gimbal == "three_axis"):
        raise ParameterError(f"the vehicle file's 'drag_model: {multicopter.drag_model}' needs the camera at the "
                             "body's centre and the two-axis gimbal: set 'multicopter.drag: none'")
    if scenario.multicopter.actuation == "rotors":
        missing = [f"rotors.{name}" for name in ("arm_length_m", "torque_per_thrust_m")
                   if not np.isfinite(getattr(multicopter.rotors, name))]
        if missing:
            raise ParameterError(f"'multicopter.actuation: rotors' needs {', '.join(repr(m) for m in missing)} in the "
                                 f"vehicle file {scenario.multicopter.params_file or 'alta_x.yaml'}")
    if scenario.controller.wind_observer_poles and multicopter.drag_model == "none":
        raise ParameterError("'controller.wind_observer_poles' needs the multicopter's drag, through which the "
                             f"wind acts: set 'multicopter.drag' to one of {[m for m in DRAG_MODELS if m != 'none']}")
    trim = start_trim(scenario, aircraft)
    turbulence = scenario.multicopter.turbulence
    dryden = None
    if turbulence.intensity != "none":
        altitude = scenario.aircraft.initial_position_m[2] if turbulence.altitude_m is None else turbulence.altitude_m
        dryden = dryden_low_altitude(float(altitude), TURBULENCE_INTENSITIES[turbulence.intensity],
                                     trim.speed_m_s if turbulence.airspeed_m_s is None else turbulence.airspeed_m_s)
    x_A0 = trim.state.copy()
    x_A0[FW_POSITION] = scenario.aircraft.initial_position_m
    if scenario.aircraft.initial_speed_m_s is not None:
        x_A0[FW_VELOCITY] *= scenario.aircraft.initial_speed_m_s / trim.speed_m_s
    pilot = pilot_command_of(scenario, trim, aircraft)
    constants = fixed_wing_constants(aircraft, scenario.aircraft.actuators)
    if constants.actuated:
        x_A0 = actuated_state(x_A0, trim.control)
    wind_W = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
    gusts = None
    aircraft_turbulence = scenario.aircraft.turbulence
    if aircraft_turbulence.intensity != "none":
        altitude = (scenario.aircraft.initial_position_m[2] if aircraft_turbulence.altitude_m is None
                    else aircraft_turbulence.altitude_m)
        speed = trim.speed_m_s if aircraft_turbulence.airspeed_m_s is None else aircraft_turbulence.airspeed_m_s
        try:
            model = dryden_low_altitude(float(altitude), TURBULENCE_INTENSITIES[aircraft_turbulence.intensity],
                                        speed)
        except ParameterError as e:  # the same bounds, named for the aircraft
            raise ParameterError(str(e).replace("multicopter.turbulence", "aircraft.turbulence")) from None
        gusts = sinusoidal_dryden_gusts(model, wind_W, aircraft_turbulence.seed, aircraft_turbulence.components)
    jet_0 = None if gusts is None else gust_jet(gusts, 0.0)  # [w, ẇ, ẅ, w⃛] at the start
    lever_A = np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float)
    lever_M = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    feedback = feedback_coefficients_of(scenario.controller)
    start = start_on_reference(constants, multicopter, x_A0, pilot.value_at(0.0),
                               wind_W if jet_0 is None else jet_0[0], lever_A, lever_M,
                               np.asarray(scenario.multicopter.initial_position_offset_m, dtype=float),
                               scenario.multicopter.gimbal, feedback,
                               lever_arm_compensation_of(scenario) in TARGET_COMPENSATIONS,
                               np.asarray(scenario.multicopter.camera_offset_in_camera_m, dtype=float),
                               scenario.multicopter.lever_arm_refinement_passes,
                               wind_derivatives_W=None if jet_0 is None else jet_0[1:],
                               governor=governor_limits_of(multicopter, scenario.limits.min_thrust_to_weight,
                                                           scenario.limits.max_body_rate_deg_s,
                                                           scenario.governor.margin)
                               if scenario.governor.enabled else None)
    return ResolvedScenario(
        scenario=scenario, aircraft=aircraft, aircraft_constants=constants, multicopter=multicopter, trim=trim,
        aircraft_initial_state=x_A0, pilot=pilot, wind_W=wind_W,
        aircraft_camera_lever_arm_m=lever_A, multicopter_camera_lever_arm_m=lever_M,
        feedback=feedback, start=start, multicopter_turbulence=dryden, aircraft_gusts=gusts,
        plant_multicopter=mismatched(multicopter, scenario.multicopter.plant_mismatch))
