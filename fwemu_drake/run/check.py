"""Feasibility before flight (``fwemu check``): what a scenario asks of the multicopter, from the reference alone.

This module owns :func:`requirements_of`, the inverse dynamics on the emulation
manifold: at each log time the multicopter state that puts its camera on the
reference (:func:`~fwemu_drake.models.start.initial_state_on_reference`) and the
control law's own inputs there with no tracking error
(:func:`~fwemu_drake.models.dfl.dfl_control`), and :func:`check_report`, their
:func:`~fwemu_drake.run.feasibility.feasibility_report`. No closed loop is
simulated: the aircraft alone is flown once. Where the scenario's multicopter flies in a steady wind
(``multicopter.wind_velocity_m_s``, with its shear), the drag acts on the velocity through that air; its
turbulence is left out.
"""

import numpy as np

from ..layouts import INPUT_GIMBAL_RATE, INPUT_TORQUE, REF_ACCELERATION, REF_POSITION, REF_VELOCITY
from ..models.dfl import FeedbackCoefficients, dfl_control
from ..models.params import MulticopterParams
from ..models.start import initial_state_on_reference
from ..models.turbulence import SHEAR_HEIGHT_FLOOR, sheared_wind
from ..scenario.schema import MulticopterSetup
from ..strict_yaml import ParameterError
from ..scenario.resolve import ResolvedScenario
from .aircraft import aircraft_reference_data, fly_aircraft
from .feasibility import Requirements, feasibility_report, requirements_from_states

EXIT_INFEASIBLE = 4
"""``fwemu check``'s exit status when a limit is violated."""


def check_supported(resolved: ResolvedScenario) -> None:
    """Refuses, by name, what the check does not cover: the three-axis gimbal and a gimbal lever arm or camera
    offset (their manifolds need the planner's and the stable inversion's states)."""
    multicopter = resolved.scenario.multicopter
    if multicopter.gimbal != "two_axis":
        raise ParameterError("'multicopter.gimbal: three_axis': fwemu check covers the two-axis gimbal only")
    if any(multicopter.camera_lever_arm_m) or any(multicopter.camera_offset_in_camera_m):
        raise ParameterError("'multicopter.camera_lever_arm_m' / 'camera_offset_in_camera_m': fwemu check covers "
                             "the camera at the centre of mass only")


def steady_air_motion(setup: MulticopterSetup, references: np.ndarray) -> np.ndarray | None:
    """The scenario's steady wind along the reference ``[w, ẇ, ẅ]`` (9, N; m/s, m/s², m/s³; W), or None in still
    air: the shear ``w(z) = w_ref (z/z_ref)^α`` at the camera's height ``z``, differentiated along its climb
    (``ẇ = w' ż``, ``ẅ = w'' ż² + w' z̈``; constant below the shear's height floor)."""
    wind = np.asarray(setup.wind_velocity_m_s, dtype=float)
    if not wind.any():
        return None
    z = references[REF_POSITION][2]
    z_rate, z_acceleration = references[REF_VELOCITY][2], references[REF_ACCELERATION][2]
    alpha, reference = setup.wind_shear_exponent, setup.wind_reference_height_m
    above = z > SHEAR_HEIGHT_FLOOR * reference
    height = np.where(above, z, SHEAR_HEIGHT_FLOOR * reference)
    w = sheared_wind(wind, z, reference, alpha)
    slope, curvature = above * alpha * w / height, above * alpha * (alpha - 1.0) * w / height**2
    return np.vstack([w, slope * z_rate, curvature * z_rate**2 + slope * z_acceleration])


def inverse_dynamics(references: np.ndarray, times: np.ndarray, params: MulticopterParams,
                     feedback: FeedbackCoefficients, air_motion_W: np.ndarray | None = None):
    """The multicopter states and the law's inputs that fly the references (25, N) exactly, at ``times`` (s):
    :func:`~fwemu_drake.models.start.initial_state_on_reference` and
    :func:`~fwemu_drake.models.dfl.dfl_control` at each column, in the air ``air_motion_W`` (9, N) or still air.

    Returns:
        ``(times, x_M (15, K), χ (2, K), law inputs (6, K), singular)``: the columns up to the first with no
        regular emulation (free fall or the gimbal's lock), which ``singular`` then describes (else "").

    Raises:
        ParameterError: no regular emulation at the first column.
    """
    zero = np.zeros(3)
    states, compensators, law_inputs, singular = [], [], [], ""
    for k, t in enumerate(times):
        air = None if air_motion_W is None else air_motion_W[:, k]
        try:
            start = initial_state_on_reference(references[:, k], params, air_motion_W=air)
        except ParameterError as e:  # free fall or the gimbal's lock: no emulation from here on
            singular = f"at t = {t:.4f} s {e}"
            times = times[:k]
            break
        inputs, _, _ = dfl_control(start.multicopter, start.compensator, references[:, k], params, feedback, zero,
                                   wind_estimate=air)
        states.append(start.multicopter)
        compensators.append(start.compensator)
        law_inputs.append(inputs)
    if not states:
        raise ParameterError(f"the reference admits no regular emulation from its start: {singular}")
    return times, np.array(states).T, np.array(compensators).T, np.array(law_inputs).T, singular


def requirements_of(resolved: ResolvedScenario) -> Requirements:
    """The inverse dynamics along the scenario's reference at its log times (see the module).

    Raises:
        ParameterError: a case :func:`check_supported` refuses, or a reference with no regular emulation at
            its start (later, the requirements end there: :attr:`Requirements.singular`).
        SimulationStopped: the aircraft's own flight stops (its airspeed limit).
    """
    check_supported(resolved)
    s = resolved.scenario
    times = np.arange(0.0, s.duration_s + 0.5 * s.log_period_s, s.log_period_s)
    times = times[times <= s.duration_s + 1e-9]
    states = fly_aircraft(resolved, times)
    references, _, _ = aircraft_reference_data(resolved, states, resolved.pilot.values(times), times)
    air = steady_air_motion(s.multicopter, references) if resolved.multicopter.drag_model != "none" else None
    times, states, compensators, inputs, singular = inverse_dynamics(references, times, resolved.multicopter,
                                                                     resolved.feedback, air)
    return requirements_from_states(resolved, times, states, compensators, inputs[INPUT_TORQUE],
                                    inputs[INPUT_GIMBAL_RATE], singular)


def check_report(resolved: ResolvedScenario) -> dict:
    """``fwemu check``'s report: :func:`~fwemu_drake.run.feasibility.feasibility_report` of
    :func:`requirements_of`."""
    return feasibility_report(resolved, requirements_of(resolved))
