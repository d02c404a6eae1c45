"""The aircraft's second-order input actuators and the pilot's shaped commands: the actuators' response,
the extractor's exactness through them (finite differences of a flight under a ramp), the command's shapes,
and the camera tracked exactly through mid-flight inputs in both modes."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from conftest import LEVER, SCENARIOS
from fwemu_drake.layouts import CONTROL_THRUST, FW_ACTUATOR_POSITION, FW_ACTUATOR_RATE, FIXED_WING_CONTROL_SIZE
from fwemu_drake.models.camera_reference import FastCameraReference, camera_reference
from fwemu_drake.models.pilot_command import PilotCommand, Transition, pilot_command
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.diagram import build_emulation_diagram
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.systems import PilotSchedule

LEVEL = SCENARIOS / "level_flight.yaml"
ACTUATED = ["aircraft: {actuators: true}"]


def _second_order_step(t: np.ndarray, frequency: float, damping: float) -> np.ndarray:
    """The unit step response of ü = ω²(1 − u) − 2ζω u̇ from rest at 0."""
    if damping == 1.0:
        return 1.0 - (1.0 + frequency * t) * np.exp(-frequency * t)
    damped = frequency * math.sqrt(1.0 - damping**2)
    return 1.0 - np.exp(-damping * frequency * t) * (np.cos(damped * t)
                                                     + damping / math.sqrt(1.0 - damping**2) * np.sin(damped * t))


def test_each_actuator_follows_its_second_order_step_response(edge540):
    """Steps on all four commands at t = 0.5 s: each actuator output equals the closed-form response of its
    own ω_n and ζ (the packaged file's) to 1e-8 of the step."""
    deltas = np.array([800.0, 0.1, -0.08, 0.05])
    trim = resolve(load_scenario(LEVEL, overrides=ACTUATED)).trim.control
    overrides = [*ACTUATED, "duration_s: 2.0",
                 f"pilot: [{{time_s: 0.5, thrust_N: {trim[0] + deltas[0]}, aileron_rad: {deltas[1]}, "
                 f"elevator_rad: {trim[2] + deltas[2]}, rudder_rad: {deltas[3]}}}]"]
    resolved = resolve(load_scenario(LEVEL, overrides=overrides))
    times = np.linspace(0.0, 2.0, 41)
    states = fly_aircraft(resolved, times, accuracy=1e-12)
    frequency, damping = edge540.actuators.natural_frequency_rad_s, edge540.actuators.damping_ratio
    for channel in range(FIXED_WING_CONTROL_SIZE):
        response = _second_order_step(np.maximum(times - 0.5, 0.0), frequency[channel], damping[channel])
        expected = trim[channel] + deltas[channel] * response
        np.testing.assert_allclose(states[FW_ACTUATOR_POSITION][channel], expected, rtol=0,
                                   atol=1e-8 * abs(deltas[channel]), err_msg=f"channel {channel}")
    assert np.abs(states[FW_ACTUATOR_RATE][:, times <= 0.5]).max() == 0.0  # at rest before the step


def test_command_shapes_take_their_closed_form_values():
    """A ramp, a raised cosine, a doublet and a step on different inputs, overlapping in time."""
    initial = np.array([500.0, 0.0, -0.05, 0.0])
    command = pilot_command(initial, [Transition(1, 1.0, "ramp", 0.2, 1.0), Transition(2, 1.5, "doublet", 0.1, 1.0),
                                      Transition(CONTROL_THRUST, 2.0, "raised_cosine", 1500.0, 2.0),
                                      Transition(3, 3.0, "step", 0.1)], 6.0)
    np.testing.assert_array_equal(command.breaks, [0.0, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0])
    t = np.array([0.5, 1.25, 1.75, 2.25, 2.5, 3.0, 3.5, 5.0])
    expected = np.array([
        [500.0, 500.0, 500.0, 500.0 + 1000.0 * (1 - math.cos(math.pi / 8)) / 2, 500.0 + 1000.0 * (1 - math.cos(math.pi / 4)) / 2,
         1000.0, 500.0 + 1000.0 * (1 - math.cos(3 * math.pi / 4)) / 2, 1500.0],
        [0.0, 0.05, 0.15, 0.2, 0.2, 0.2, 0.2, 0.2],
        [-0.05, -0.05, 0.05, -0.15, -0.05, -0.05, -0.05, -0.05],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.1, 0.1]])
    np.testing.assert_allclose(command.values(t), expected, rtol=1e-14, atol=1e-14)
    # On a break, from the left: the piece before it (the doublet's halves, the step's old value).
    np.testing.assert_allclose(command.values(np.array([2.0, 2.5, 3.0]), from_left=True)[2:, :],
                               [[0.05, -0.15, -0.05], [0.0, 0.0, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(command.jumps(), [1.5, 2.0, 2.5, 3.0])


def test_a_transition_ending_at_the_next_entrys_time_but_for_rounding_shares_its_break():
    """7.1 + 0.3 is 7.3999999999999995: the ramp's end is the next entry's 7.4, not a piece of zero length
    (whose Hermite segment in fast mode would be non-finite)."""
    command = pilot_command(np.zeros(4), [Transition(1, 7.1, "raised_cosine", -0.3, 0.3),
                                          Transition(1, 7.4, "raised_cosine", 0.0, 0.3),
                                          Transition(2, 7.2, "doublet", 0.1, 0.4),
                                          Transition(3, 7.3, "ramp", 0.1, 0.3)], 8.5)
    # 7.2 + 0.4 and 7.3 + 0.3 (7.6000000000000005 and 7.6) are one break, not two.
    np.testing.assert_allclose(command.breaks, [0.0, 7.1, 7.2, 7.3, 7.4, 7.6, 7.7, 8.5], rtol=0, atol=1e-12)
    assert command.breaks[4] == 7.4  # exactly the entry's time
    np.testing.assert_allclose(command.value_at(7.4), [0.0, -0.3, -0.1, 1.0 / 30.0], atol=1e-15)


def test_the_pilot_block_gives_the_command_and_stops_the_integrator_at_every_break():
    """PilotSchedule's output equals the command in all three scalar types, and a simulation through it
    ends an integrator step exactly at each break (where the piece changes)."""
    command = pilot_command(np.array([500.0, 0.0, -0.05, 0.0]),
                            [Transition(1, 0.3, "raised_cosine", 0.2, 0.4), Transition(2, 0.45, "doublet", 0.1, 0.2)],
                            1.0)
    block = PilotSchedule(command)
    simulator = Simulator(block)
    ends = []
    simulator.set_monitor(lambda context: ends.append(context.get_time()) or EventStatus.Succeeded())
    for t in (0.4, 0.5, 1.0):  # inside the raised cosine, inside the doublet's second half, the end
        simulator.AdvanceTo(t)
        context = simulator.get_context()
        np.testing.assert_allclose(block.get_aircraft_control_output_port().Eval(context), command.value_at(t),
                                   rtol=1e-14, atol=1e-15)
    for b in command.inner_breaks():
        assert min(abs(np.array(ends) - b)) < 1e-12, b
    for converted in (block.ToAutoDiffXd(), block.ToSymbolic()):
        context = converted.CreateDefaultContext()
        context.SetTime(0.2)
        value = converted.get_aircraft_control_output_port().Eval(context)
        floats = [float(v.Evaluate()) if hasattr(v, "Evaluate") else float(v.value()) for v in value]
        np.testing.assert_allclose(floats, command.value_at(0.2), rtol=1e-14)
    steps = PilotCommand.steps(np.array([0.0, 0.5, 1.0]), np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0],
                                                                    [5.0, 6.0, 7.0, 8.0]]).T)
    np.testing.assert_array_equal(steps.values(np.array([0.25, 0.5, 0.75])), [[1, 5, 5], [2, 6, 6], [3, 7, 7], [4, 8, 8]])


def test_the_compiled_flight_evaluates_the_command_as_the_pilot_block_does():
    """``fly_aircraft`` (the command compiled into the aircraft, stopping at every break) against the
    Python blocks (``PilotSchedule`` driving ``FixedWingPlant``) through a ramp, a raised cosine and a
    doublet, both by RK5 at 1e-10, at times that skip the breaks: the states agree to 1e-7 (relative)."""
    overrides = [*ACTUATED, "duration_s: 1.8",
                 "pilot: [{time_s: 0.3, shape: ramp, duration_s: 0.5, aileron_rad: 0.1}, "
                 "{time_s: 0.6, shape: raised_cosine, duration_s: 0.8, thrust_N: 900.0}, "
                 "{time_s: 1.1, shape: doublet, duration_s: 0.6, elevator_rad: 0.05}]"]
    resolved = resolve(load_scenario(LEVEL, overrides=overrides))
    times = np.array([0.7, 1.25, 1.8])
    compiled = fly_aircraft(resolved, times, accuracy=1e-10)
    emulation = build_emulation_diagram(resolved, loggers=False)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-10), simulator)
    aircraft_context = emulation.fixed_wing.GetMyContextFromRoot(simulator.get_context())
    for k, t in enumerate(times):
        simulator.AdvanceTo(t)
        x = aircraft_context.get_continuous_state_vector().CopyToVector()
        np.testing.assert_allclose(compiled[:, k], x, rtol=1e-7, atol=1e-7 * np.abs(x).max())


def test_extractor_is_exact_through_actuators_under_a_ramp(edge540_actuated_constants):
    """The aircraft flown (RK5, accuracy 1e-13) through a 1 s aileron ramp and an elevator raised cosine;
    at a time inside both, the camera position's derivatives by central differences of the flight equal the
    extractor's (held-command) values: the fourth to 2e-4 of its size, the lower ones closer. Both
    extractors agree to 1e-12."""
    overrides = [*ACTUATED, "duration_s: 3.0",
                 "pilot: [{time_s: 0.5, shape: ramp, duration_s: 1.0, aileron_rad: 0.15}, "
                 "{time_s: 0.6, shape: raised_cosine, duration_s: 1.5, elevator_rad: -0.2}]"]
    resolved = resolve(load_scenario(LEVEL, overrides=overrides))
    t0, h = 1.2, 0.02
    times = t0 + h * np.arange(-3, 4)
    states = fly_aircraft(resolved, times, accuracy=1e-13)
    constants = edge540_actuated_constants
    camera = np.column_stack([camera_reference(x, resolved.pilot_input_at(t), np.zeros(3), constants, LEVER)[:3]
                              for x, t in zip(states.T, times)])
    reference = camera_reference(states[:, 3], resolved.pilot_input_at(t0), np.zeros(3), constants, LEVER)
    fast = FastCameraReference(constants, LEVER)(states[:, 3], resolved.pilot_input_at(t0), np.zeros(3))
    np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    # Sixth-order central differences of the camera position (7 points) for the 1st…4th derivatives.
    stencils = {1: [-1 / 60, 3 / 20, -3 / 4, 0, 3 / 4, -3 / 20, 1 / 60],
                2: [1 / 90, -3 / 20, 3 / 2, -49 / 18, 3 / 2, -3 / 20, 1 / 90],
                3: [1 / 8, -1, 13 / 8, 0, -13 / 8, 1, -1 / 8],
                4: [-1 / 6, 2, -13 / 2, 28 / 3, -13 / 2, 2, -1 / 6]}
    tolerances = {1: 1e-9, 2: 1e-7, 3: 1e-5, 4: 2e-4}
    for order, weights in stencils.items():
        difference = camera @ np.array(weights) / h**order
        exact = reference[3 * order:3 * order + 3]
        assert np.abs(difference - exact).max() <= tolerances[order] * np.abs(exact).max(), (
            order, difference, exact)


MANOEUVRE_INPUTS = {"thrust": ("thrust_N", 1000.0), "aileron": ("aileron_rad", 0.1),
                    "elevator": ("elevator_rad", -0.1), "rudder": ("rudder_rad", 0.1)}
"""The mid-flight inputs from trim: ΔF = +1000 N, δa = 0.1, δe = −0.1, δr = 0.1 rad."""


def _mid_flight_pilot(field: str, delta: float, trim: np.ndarray, channel: int, doublet: bool) -> str:
    """The pilot entry: the input stepped by ``delta`` at t = 2 s, or a 1 s doublet of it (the thrust's
    second half is −400 N: −1000 N would pass below zero from the trim thrust of ~480 N)."""
    if not doublet:
        return f"pilot: [{{time_s: 2.0, {field}: {trim[channel] + delta}}}]"
    if field == "thrust_N":
        return (f"pilot: [{{time_s: 2.0, thrust_N: {trim[0] + delta}}}, {{time_s: 2.5, thrust_N: {trim[0] - 400.0}}}, "
                f"{{time_s: 3.0, thrust_N: {trim[0]}}}]")
    return f"pilot: [{{time_s: 2.0, shape: doublet, duration_s: 1.0, {field}: {delta}}}]"


MID_FLIGHT_CASES = [*((name, doublet, "fast") for name in MANOEUVRE_INPUTS for doublet in (False, True)),
                    ("elevator", False, "python"), ("aileron", True, "python")]
"""Every input, stepped and as a doublet, in fast mode; two of them in python mode, which integrates the same
model (tests/test_fast_mode.py holds the modes together)."""


@pytest.mark.slow
@pytest.mark.parametrize("name, doublet, mode", MID_FLIGHT_CASES)
def test_mid_flight_inputs_are_tracked_exactly_with_actuators(name, doublet, mode):
    """From trim, each input stepped (or a 1 s doublet) at t = 2 s of an 8 s run, RK3 at 5 ms: the camera
    stays within 1e-6 m and 1e-5° of the aircraft's (the multicopter started on the reference)."""
    field, delta = MANOEUVRE_INPUTS[name]
    trim = resolve(load_scenario(LEVEL, overrides=ACTUATED)).trim.control
    overrides = [*ACTUATED, "duration_s: 8.0", f"simulation_mode: {mode}",
                 _mid_flight_pilot(field, delta, trim, list(MANOEUVRE_INPUTS).index(name), doublet),
                 "simulator_config: {integration_scheme: runge_kutta3, use_error_control: false, max_step_size: 0.005}"]
    metrics = simulate(load_scenario(LEVEL, overrides=overrides)).metrics
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-5


def test_without_actuators_a_mid_flight_step_costs_centimetres():
    """The paper's aircraft (inputs acting directly): the same elevator step leaves centimetres, not
    nanometres — the reason the actuators are on by default."""
    trim = resolve(load_scenario(LEVEL)).trim.control
    overrides = ["duration_s: 4.0", f"pilot: [{{time_s: 2.0, elevator_rad: {trim[2] - 0.1}}}]",
                 "simulator_config: {integration_scheme: runge_kutta3, use_error_control: false, max_step_size: 0.005}"]
    assert simulate(load_scenario(LEVEL, overrides=overrides)).metrics["camera_position_error_max_m"] > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["python", "fast"])
def test_ramps_and_raised_cosines_are_tracked_exactly_with_actuators(mode):
    """A 1 s aileron ramp out and back and a 2 s thrust raised cosine, overlapping, from trim: the camera
    stays within 1e-6 m and 1e-5° (RK3 at 5 ms), as through steps."""
    trim = resolve(load_scenario(LEVEL, overrides=ACTUATED)).trim.control
    overrides = [*ACTUATED, "duration_s: 8.0", f"simulation_mode: {mode}",
                 f"pilot: [{{time_s: 1.0, shape: ramp, duration_s: 1.0, aileron_rad: 0.1}}, "
                 f"{{time_s: 1.5, shape: raised_cosine, duration_s: 2.0, thrust_N: {trim[0] + 800.0}}}, "
                 f"{{time_s: 2.0, shape: ramp, duration_s: 1.0, aileron_rad: 0.0}}]",
                 "simulator_config: {integration_scheme: runge_kutta3, use_error_control: false, max_step_size: 0.005}"]
    metrics = simulate(load_scenario(LEVEL, overrides=overrides)).metrics
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-5
