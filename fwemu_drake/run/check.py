"""Feasibility before flight (``fwemu check``): what a scenario asks of the multicopter, from the reference alone.

This module owns :func:`requirements_of`, the inverse dynamics on the emulation
manifold: at each log time the multicopter state that puts its camera on the
reference (:func:`~fwemu_drake.models.start.initial_state_on_reference`) and the
control law's own inputs there with no tracking error
(:func:`~fwemu_drake.models.dfl.dfl_control`), and :func:`check_report`, their
:func:`~fwemu_drake.run.feasibility.feasibility_report`. No closed loop is
simulated: the aircraft alone is flown once.
"""

import numpy as np

from ..layouts import INPUT_GIMBAL_RATE, INPUT_TORQUE
from ..models.dfl import dfl_control
from ..models.start import initial_state_on_reference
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
    params, zero = resolved.multicopter, np.zeros(3)
    states, compensators, law_inputs, singular = [], [], [], ""
    for k, t in enumerate(times):
        try:
            start = initial_state_on_reference(references[:, k], params)
        except ParameterError as e:  # free fall or the gimbal's lock: no emulation from here on
            singular = f"at t = {t:.4f} s {e}"
            times = times[:k]
            break
        inputs, _, _ = dfl_control(start.multicopter, start.compensator, references[:, k], params,
                                   resolved.feedback, zero)
        states.append(start.multicopter)
        compensators.append(start.compensator)
        law_inputs.append(inputs)
    if not states:
        raise ParameterError(f"the reference admits no regular emulation from its start: {singular}")
    inputs = np.array(law_inputs).T
    return requirements_from_states(resolved, times, np.array(states).T, np.array(compensators).T,
                                    inputs[INPUT_TORQUE], inputs[INPUT_GIMBAL_RATE], singular)


def check_report(resolved: ResolvedScenario) -> dict:
    """``fwemu check``'s report: :func:`~fwemu_drake.run.feasibility.feasibility_report` of
    :func:`requirements_of`."""
    return feasibility_report(resolved, requirements_of(resolved))
