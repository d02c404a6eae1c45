"""The baseline law's stage (``controller.law: se3``): the SE(3) controller in the DFL law's place in python mode's
Diagram.

This module owns :func:`add_baseline` (the block, which takes the commands the multicopter receives and the
signals a run logs and checks in the law's and the compensator's place), :func:`check_baseline_supported` and
:func:`baseline_refusal`. The block is :class:`~fwemu_drake.systems.Se3Controller`; ``docs/envelope.md`` says
what it is compared with.
"""

from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError
from ..systems import Se3Controller


def baseline_refusal(resolved: ResolvedScenario, backend: str) -> str:
    """Why a backend other than python mode cannot run the baseline."""
    return f"'controller.law: {resolved.scenario.controller.law}' runs in python mode only: set " \
           f"'simulation_mode: python' (not {backend})"


def check_baseline_supported(resolved: ResolvedScenario) -> None:
    """Refuses, by name, what the baseline does not cover: the three-axis gimbal, a gimbal lever arm, the
    sampled law and the wind observer (the DFL law's own stages)."""
    s = resolved.scenario
    law = f"'controller.law: {s.controller.law}'"
    if s.multicopter.gimbal != "two_axis" or any(s.multicopter.camera_lever_arm_m):
        raise ParameterError(f"{law} covers the two-axis gimbal with the camera at the centre of mass: set "
                             "'multicopter.gimbal: two_axis' and 'multicopter.camera_lever_arm_m: [0, 0, 0]'")
    if s.controller.rate_hz is not None or s.controller.wind_observer_poles:
        raise ParameterError(f"{law} runs continuously and without the wind observer: leave out "
                             "'controller.rate_hz' and 'controller.wind_observer_poles'")


def add_baseline(w) -> None:
    """Adds the SE(3) controller to python mode's wiring (:class:`~fwemu_drake.run.stages.PythonWiring`): its
    thrust, torque and gimbal rates become what the multicopter (or the rotors) receive, and the log's
    ``compensator_state``, ``torque`` and ``gimbal_rate`` are its own. Its reference and state inputs are
    connected when the loop is closed, to the final reference and the state the law reads."""
    check_baseline_supported(w.resolved)
    block = w.blocks["baseline_controller"] = w.add("baseline_controller", Se3Controller(w.resolved.multicopter))
    w.thrust, w.torque = block.get_thrust_output_port(), block.get_torque_output_port()
    w.gimbal_rate = block.get_gimbal_rate_output_port()
    w.logged.update({"compensator_state": block.get_thrust_state_output_port(), "torque": w.torque,
                     "gimbal_rate": w.gimbal_rate})
