"""The baseline law's stage (``controller.law: se3`` or ``px4_cascade``): a baseline controller in the DFL law's
place in python mode's Diagram.

This module owns :func:`add_baseline` (the block, which takes the commands the multicopter receives and the
signals a run logs and checks in the law's and the compensator's place, and with ``controller.rate_hz`` the
hold of its commands), :func:`check_baseline_supported` and :func:`baseline_refusal`. The blocks are
:class:`~fwemu_drake.systems.Se3Controller` and :class:`~fwemu_drake.systems.Px4CascadeController`;
``docs/envelope.md`` says what they are compared with.
"""

from pydrake.systems.framework import OutputPort
from pydrake.systems.primitives import ZeroOrderHold

from ..models.px4_cascade import px4_gains_for
from ..scenario.resolve import ResolvedScenario
from ..strict_yaml import ParameterError
from ..systems import Px4CascadeController, Se3Controller


def baseline_refusal(resolved: ResolvedScenario, backend: str) -> str:
    """Why a backend other than python mode cannot run the baseline."""
    return f"'controller.law: {resolved.scenario.controller.law}' runs in python mode only: set " \
           f"'simulation_mode: python' (not {backend})"


def check_baseline_supported(resolved: ResolvedScenario) -> None:
    """Refuses, by name, what the baselines do not cover: the three-axis gimbal, a gimbal lever arm, the flight
    software's latency, the wind observer and the state estimator (the DFL law's own stages)."""
    s = resolved.scenario
    law = f"'controller.law: {s.controller.law}'"
    if s.multicopter.gimbal != "two_axis" or any(s.multicopter.camera_lever_arm_m):
        raise ParameterError(f"{law} covers the two-axis gimbal with the camera at the centre of mass: set "
                             "'multicopter.gimbal: two_axis' and 'multicopter.camera_lever_arm_m: [0, 0, 0]'")
    if s.controller.latency_s or s.controller.wind_observer_poles:
        raise ParameterError(f"{law} reads the state without the flight software's latency and without the wind "
                             "observer: leave out 'controller.latency_s' and 'controller.wind_observer_poles'")
    if s.multicopter.sensing.mode == "estimated":
        raise ParameterError(f"{law} reads the state or its measurement, not the estimator's (which predicts with "
                             "the DFL law's commands): set 'multicopter.sensing.mode' to 'ideal' or 'measured'")


BASELINE_COMMANDS = ("thrust", "torque", "gimbal_rate", "thrust_state")
"""The baseline's outputs, in the order ``baseline_command_hold`` holds them end to end."""


def _held(w, ports: dict[str, OutputPort], period_s: float) -> dict[str, OutputPort]:
    """``ports`` held from tick to tick by one zero-order hold, ``baseline_command_hold``, of period ``period_s``
    (s, ticking from t = 0)."""
    joined = w.mux([ports[name] for name in BASELINE_COMMANDS])
    hold = w.blocks["baseline_command_hold"] = w.add("baseline_command_hold", ZeroOrderHold(period_s, joined.size()))
    w.builder.Connect(joined, hold.get_input_port())
    held = w.split(hold.get_output_port(), [ports[name].size() for name in BASELINE_COMMANDS])
    return dict(zip(BASELINE_COMMANDS, held))


def add_baseline(w) -> None:
    """Adds the baseline controller to python mode's wiring (:class:`~fwemu_drake.run.stages.PythonWiring`): its
    thrust, torque and gimbal rates become what the multicopter (or the rotors) receive, and the log's
    ``compensator_state``, ``torque`` and ``gimbal_rate`` are its own. With ``controller.rate_hz`` they are held
    from tick to tick, as flight software at that rate sends them. Its reference and state inputs are connected
    when the loop is closed, to the final reference and the state the law reads."""
    check_baseline_supported(w.resolved)
    r = w.resolved
    controller = r.scenario.controller
    if controller.law == "se3":
        block = Se3Controller(r.multicopter)
    else:
        block = Px4CascadeController(r.multicopter, px4_gains_for(r.multicopter), r.start.heading_sign,
                                     float(r.start.compensator[0]))
    block = w.blocks["baseline_controller"] = w.add("baseline_controller", block)
    ports = {"thrust": block.get_thrust_output_port(), "torque": block.get_torque_output_port(),
             "gimbal_rate": block.get_gimbal_rate_output_port(), "thrust_state": block.get_thrust_state_output_port()}
    if controller.rate_hz is not None:
        ports = _held(w, ports, 1.0 / controller.rate_hz)
    w.thrust, w.torque, w.gimbal_rate = ports["thrust"], ports["torque"], ports["gimbal_rate"]
    w.logged.update({"compensator_state": ports["thrust_state"], "torque": w.torque, "gimbal_rate": w.gimbal_rate})
