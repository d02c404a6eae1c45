"""The sampled law (``controller.rate_hz``): the hold's equations, the latency's delay and its predictor, the
measured order of each hold against the derived one, and the refusals by name."""

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.layouts import COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE, POSITION, QUATERNION
from fwemu_drake.models.multicopter import multicopter_state_derivative
from fwemu_drake.models.sampled import held_commands, predicted_state
from fwemu_drake.run.diagram import build_emulation_diagram, start_random_sources
from fwemu_drake.run.simulate import check_supported, simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, Simulator_


def test_the_zero_order_hold_sends_the_ticks_commands():
    chi = np.array([120.0, 30.0])
    accel, thrust, torque, rate = held_commands("zero_order", 0.004, 50.0, chi, [1.0, 2.0, 3.0], [0.1, 0.2],
                                                10.0, [0.0, 0.0, 0.0], [0.0, 0.0])
    assert (accel, thrust) == (50.0, 120.0)
    np.testing.assert_array_equal(torque, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(rate, [0.1, 0.2])


def test_the_predictive_hold_sends_each_command_at_the_middle_of_the_period():
    """Commands linear in time (``c(t) = a + b t``, ticks at 0 and h) are extrapolated to ``c(h + h/2)`` exactly;
    the thrust is the compensator's own ``T + Ṫ h/2 + T̈ h²/8`` under that ``T̈``."""
    h = 0.004

    def command(t):
        return 2.0 + 300.0 * t

    chi = np.array([120.0, 30.0])
    accel, thrust, torque, rate = held_commands(
        "predictive", h, command(h), chi, np.full(3, command(h)), np.full(2, command(h)),
        command(0.0), np.full(3, command(0.0)), np.full(2, command(0.0)))
    middle = command(1.5 * h)
    assert accel == pytest.approx(middle, rel=1e-15)
    np.testing.assert_allclose(torque, middle, rtol=1e-15)
    np.testing.assert_allclose(rate, middle, rtol=1e-15)
    expected = chi[COMPENSATOR_THRUST] + chi[COMPENSATOR_THRUST_RATE] * h / 2 + middle * h**2 / 8
    assert thrust == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("tick", [0.02, 0.1])
@pytest.mark.parametrize("rate_hz, latency_s", [(250.0, 0.002), (500.0, 0.002), (250.0, 0.005), (250.0, 0.008),
                                               (100.0, 0.025)])
def test_at_each_tick_the_law_reads_the_state_of_the_latency_before(rate_hz, latency_s, tick):
    """At a tick, before the blocks update there (what the hold reads), the controller's state input is the
    plant's state ``latency_s`` before, as logged every millisecond: a fraction of a period, one period, one
    and a quarter, two, and two and a half (without the predictor); at 0.02 s with 25 ms of latency that is the
    start's, of t = 0."""
    resolved = resolve(load_scenario(LOOP, overrides=["duration_s: 0.2", "log_period_s: 0.001", (
        f"controller: {{rate_hz: {rate_hz}, latency_s: {latency_s}, predict_latency: false}}")]))
    emulation = build_emulation_diagram(resolved)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    start_random_sources(emulation, context)
    simulator.AdvanceTo(tick)  # the events at the tick run at the next step
    read = emulation.controller.get_multicopter_state_input_port().Eval(
        emulation.controller.GetMyContextFromRoot(context))
    log = emulation.loggers["multicopter_state"].FindLog(context)
    then = max(tick - latency_s, 0.0)
    k = int(np.argmin(np.abs(log.sample_times() - then)))
    assert log.sample_times()[k] == pytest.approx(then, abs=1e-12)
    np.testing.assert_allclose(read, log.data()[:, k], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("latency_s", [0.002, 0.005, 0.0125])
def test_with_the_predictor_the_law_reads_the_state_of_the_tick(latency_s):
    """The model is the plant's (no drag, still air), so propagating the state read over the latency under the
    held commands gives the plant's state at the tick, to the integrators' agreement (1e-9 of its scale)."""
    resolved = resolve(load_scenario(LOOP, overrides=["duration_s: 0.2", "log_period_s: 0.001",
                                                      f"controller: {{rate_hz: 250.0, latency_s: {latency_s}}}"]))
    emulation = build_emulation_diagram(resolved)
    assert emulation.latency_predictor is not None
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    start_random_sources(emulation, context)
    tick = 0.1
    simulator.AdvanceTo(tick)
    read = emulation.controller.get_multicopter_state_input_port().Eval(
        emulation.controller.GetMyContextFromRoot(context))
    now = emulation.multicopter.get_state_output_port().Eval(emulation.multicopter.GetMyContextFromRoot(context))
    np.testing.assert_allclose(read, now, rtol=0, atol=1e-9 * np.abs(now).max())


def test_the_predicted_state_of_a_hover_stays_at_the_hover():
    """At hover (``T = m g``, no torque, no gimbal rate) the propagation over any latency returns the state."""
    params = resolve(load_scenario(LOOP)).multicopter
    x = np.zeros(15)
    x[POSITION] = [1.0, 2.0, 30.0]
    x[QUATERNION] = [1.0, 0.0, 0.0, 0.0]
    hover = np.concatenate([[params.mass_kg * params.gravity_m_s2], np.zeros(5)])
    predicted = predicted_state(x, [(0.004, hover), (0.0, hover), (-0.004, hover)], 0.0067, 0.006, params)
    np.testing.assert_allclose(predicted, x, rtol=0, atol=1e-12)


def test_the_predicted_state_follows_each_command_over_its_own_span():
    """Three different commands, newest first, over a latency that starts inside the oldest: the propagation
    equals a fine RK4 integration (0.01 ms steps) of the same segments, to 1e-11 of the state's scale; with the
    commands' order swapped it does not."""
    params = resolve(load_scenario(LOOP)).multicopter
    x = np.zeros(15)
    x[POSITION] = [1.0, 2.0, 30.0]
    x[QUATERNION] = [0.98, 0.1, -0.1, 0.12] / np.linalg.norm([0.98, 0.1, -0.1, 0.12])
    weight = params.mass_kg * params.gravity_m_s2
    newest, middle, oldest = ([1.3 * weight, 2.0, -1.0, 0.5, 0.3, -0.2], [0.8 * weight, -1.5, 0.5, 0.0, -0.4, 0.1],
                              [1.1 * weight, 0.5, 1.0, -0.8, 0.0, 0.5])
    commands = [(0.008, np.array(newest)), (0.004, np.array(middle)), (0.0, np.array(oldest))]
    now, latency = 0.011, 0.0095  # from 0.0015 s: 2.5 ms of the oldest, 4 ms of the middle, 3 ms of the newest

    def fine(x0, spans):
        state = np.array(x0)
        for (start, end), command in spans:
            steps = int(round((end - start) / 1e-5))
            h = (end - start) / steps
            for _ in range(steps):
                def f(y):
                    return multicopter_state_derivative(y, command[0], command[1:4], command[4:], params)
                k1 = f(state)
                k2 = f(state + k1 * h / 2)
                k3 = f(state + k2 * h / 2)
                k4 = f(state + k3 * h)
                state = state + (k1 + 2 * k2 + 2 * k3 + k4) * h / 6
        return state

    expected = fine(x, [((0.0015, 0.004), oldest), ((0.004, 0.008), middle), ((0.008, 0.011), newest)])
    got = predicted_state(x, commands, latency, now, params)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * np.abs(expected).max())
    swapped = predicted_state(x, [(0.008, np.array(oldest)), (0.004, np.array(middle)), (0.0, np.array(newest))],
                              latency, now, params)
    assert np.abs(swapped - expected).max() > 1e-6


@pytest.mark.slow
def test_the_predictor_removes_the_latencys_error():
    """Without the predictor 5 ms of latency leaves ``v τ`` (over 0.1 m on the loop's first 2 s); with it the
    camera error is the latency-free one's, within 10 % (the model is the plant's)."""
    free = _camera_error(250.0, "predictive")
    late = simulate(load_scenario(LOOP, overrides=["duration_s: 2.0", "controller: {rate_hz: 250.0, latency_s: 0.005, "
                                                   "predict_latency: false}"])).metrics["camera_position_error_max_m"]
    predicted = simulate(load_scenario(LOOP, overrides=["duration_s: 2.0", "controller: {rate_hz: 250.0, "
                                                        "latency_s: 0.005}"])).metrics["camera_position_error_max_m"]
    assert late > 0.1
    assert predicted == pytest.approx(free, rel=0.1)


def _camera_error(rate_hz: float, hold: str, duration_s: float = 2.0) -> float:
    return simulate(load_scenario(LOOP, overrides=[f"duration_s: {duration_s}", f"controller: {{rate_hz: {rate_hz}, "
                                                   f"hold: {hold}}}"])).metrics["camera_position_error_max_m"]


@pytest.mark.slow
@pytest.mark.parametrize("hold, order", [("zero_order", 1), ("predictive", 2)])
def test_each_holds_error_falls_with_the_rate_at_its_derived_order(hold, order):
    """Doubling the rate from 250 to 500 Hz divides the loop's camera error by ``2^order`` (within 10 %): the
    zero-order hold's mean lag of half a period makes it first order, the predictive hold second
    (``docs/flight_software.md``). The predictive hold keeps the camera within 1e-4 m at 250 Hz."""
    slow, fast = _camera_error(250.0, hold), _camera_error(500.0, hold)
    assert slow / fast == pytest.approx(2.0**order, rel=0.1)
    if hold == "predictive":
        assert slow < 1e-4


@pytest.mark.slow
def test_the_whole_loop_at_1000_hz_stays_within_1e_4_m():
    metrics = simulate(load_scenario(LOOP, overrides=["controller: {rate_hz: 1000.0}"])).metrics
    assert metrics["status"] == "completed"
    assert metrics["camera_position_error_max_m"] <= 1e-4


@pytest.mark.parametrize("override, named", [
    ("controller: {rate_hz: 0.0}", "controller.rate_hz"),
    ("controller: {rate_hz: .nan}", "controller.rate_hz"),
    ("controller: {latency_s: 0.005}", "controller.latency_s"),
    ("controller: {rate_hz: 250.0, latency_s: -0.001}", "controller.latency_s"),
    ("controller: {rate_hz: 250.0, hold: first_order}", "controller.hold"),
    ("{controller: {rate_hz: 250.0}, multicopter: {gimbal: three_axis}}", "multicopter.gimbal"),
    ("controller: {rate_hz: 1.0e9}", "controller.rate_hz"),
    ("{duration_s: 1.0, controller: {rate_hz: 0.5}}", "controller.rate_hz"),
    ("controller: {rate_hz: 1000.0, latency_s: 2.0}", "controller.latency_s"),
    ("{duration_s: 1.0, controller: {rate_hz: 250.0, latency_s: 1.5}}", "controller.latency_s"),
])
def test_bad_sampling_is_refused_by_name(override, named):
    with pytest.raises(ParameterError, match=named.replace(".", r"\.")):
        load_scenario(LOOP, overrides=[override])


def test_fast_mode_refuses_the_sampled_law_by_name():
    resolved = resolve(load_scenario(LOOP, overrides=["simulation_mode: fast", "controller: {rate_hz: 250.0}"]))
    with pytest.raises(ParameterError, match=r"'controller\.rate_hz'"):
        check_supported(resolved)


SILENT_SENSORS = "noise: {position_m: 0, velocity_m_s: 0, attitude_deg: 0, angular_velocity_deg_s: 0, gimbal_angle_deg: 0}"


def test_with_a_rate_the_estimator_predicts_with_the_commands_the_vehicle_holds():
    """The estimator's thrust, torque and gimbal-rate inputs come from the hold, not from the law."""
    emulation = build_emulation_diagram(resolve(load_scenario(LOOP, overrides=[
        "duration_s: 0.1", "controller: {rate_hz: 250.0, latency_s: 0.005}",
        "multicopter: {sensing: {mode: estimated}}"])))
    estimator, hold = emulation.sensing.estimator, emulation.command_hold
    sources = emulation.diagram.connection_map()
    for name in ("thrust", "torque", "gimbal_rate"):
        assert sources[(estimator, estimator.GetInputPort(name).get_index())] == (
            hold, hold.GetOutputPort(name).get_index())


@pytest.mark.slow
def test_the_sampled_law_on_the_estimate_flies_as_the_continuous_law_on_it():
    """With noise-free sensors and the estimator, the loop's first 2 s: the estimate's own error (its
    first-order carry-forward of each 5 ms sample, 1.1e-4 m) bounds the camera's, continuous (7.8e-5 m) or at
    250 Hz with 5 ms of latency and the predictor (8.2e-5 m), within 10 % of each other."""
    sensing = f"multicopter: {{sensing: {{mode: estimated, {SILENT_SENSORS}}}}}"
    errors = [simulate(load_scenario(LOOP, overrides=["duration_s: 2.0", sensing, controller])).metrics
              for controller in ("controller: {}", "controller: {rate_hz: 250.0, latency_s: 0.005}")]
    continuous, sampled = (m["camera_position_error_max_m"] for m in errors)
    assert sampled == pytest.approx(continuous, rel=0.1)
    assert sampled < errors[1]["sensed_position_error_max_after_transient_m"] < 2e-4


def test_on_the_rotors_within_their_range_the_sampled_law_flies_as_on_ideal_actuation():
    """The hold's commands go to the rotors, and within their range (38–98 N of 122 N on the Aerosonde's loop,
    2 s) rotors without lag are the ideal actuation to 1e-12 m at 250 Hz with 5 ms. The compensator's
    anti-windup reads its thrust less what the allocation took off the held command: reading the allocation
    alone would pull it towards the held thrust (by ``Ṫ h/2``) and move the camera by 1e-4 m."""
    base = ["duration_s: 2.0", "controller: {rate_hz: 250.0, latency_s: 0.005}"]
    ideal, rotors = (simulate(load_scenario(SCENARIOS / "loop_feasible.yaml", overrides=[*base, actuation]))
                     for actuation in ("multicopter: {actuation: ideal}",
                                       "multicopter: {actuation: rotors, motor_time_constant_s: 0}"))
    assert rotors.metrics["rotor_saturation_time_s"] == 0.0
    assert np.abs(ideal.log["camera_pose"] - rotors.log["camera_pose"]).max() < 1e-12
    assert ideal.metrics["camera_position_error_max_m"] > 1e-5


def test_without_a_rate_the_law_is_continuous_and_adds_no_hold():
    emulation = build_emulation_diagram(resolve(load_scenario(LOOP, overrides=["duration_s: 0.1"])))
    assert emulation.command_hold is None and emulation.latency_sampler is None


def test_the_sampled_diagram_converts_to_autodiff_and_its_blocks_compute_as_on_floats():
    """``diagram.ToAutoDiffXd()`` of a sampled run with a latency; after one tick the held commands and the
    predicted state are the float Diagram's values."""
    resolved = resolve(load_scenario(LOOP, overrides=["duration_s: 0.1", "controller: {rate_hz: 250.0, "
                                                      "latency_s: 0.005}"]))
    emulation = build_emulation_diagram(resolved, loggers=False)
    converted = emulation.diagram.ToAutoDiffXd()
    values = []
    for diagram, scalar, make in ((emulation.diagram, float, Simulator),
                                  (converted, AutoDiffXd, Simulator_[AutoDiffXd])):
        simulator = make(diagram)
        context = simulator.get_mutable_context()
        hold = diagram.GetSubsystemByName("command_hold")
        predictor = diagram.GetSubsystemByName("latency_predictor")
        stamped = [*resolved.start.multicopter, 0.0]  # the start, of t = 0
        start = np.array([scalar(v) for v in stamped], dtype=object if scalar is AutoDiffXd else float)
        for name in ("latency_sampler", "latency_hold"):
            system = diagram.GetSubsystemByName(name)
            system.SetVectorState(system.GetMyMutableContextFromRoot(context), start)
        simulator.AdvanceTo(0.006)
        torque = hold.get_torque_output_port().Eval(hold.GetMyContextFromRoot(context))
        state = predictor.get_state_output_port().Eval(predictor.GetMyContextFromRoot(context))
        values.append(np.array([getattr(v, "value", lambda v=v: v)() for v in np.concatenate([torque, state])]))
    np.testing.assert_allclose(values[1], values[0], rtol=1e-12, atol=1e-12)
