"""The flight software on its own (``run.flight_software``, ``run.boundary``, ``run.serve``): the software and
vehicle Diagrams ticked in lockstep fly the single-process sampled run; the compiled software flies the Python
one; the tick loop's failsafe and refusals."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.cli import main
from fwemu_drake.layouts import CAMERA_POSITION, COMMAND_SIZE, COMMAND_THRUST, POSITION, REF_POSITION
from fwemu_drake.run.folders import RUN_MARKER
from fwemu_drake.run.boundary import FlightSoftware, Vehicle, software_refusal
from fwemu_drake.run.log import SimulationStopped, StopKind
from fwemu_drake.run.serve import ServeOptions, SimulatedVehicleLink, hover_command, serve
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

SAMPLED = ["controller: {rate_hz: 250.0, latency_s: 0.005}", "duration_s: 2.0"]


def _resolved(mode: str, *overrides: str, scenario: str = "loop.yaml"):
    return resolve(load_scenario(SCENARIOS / scenario, overrides=[*SAMPLED, f"simulation_mode: {mode}", *overrides]))


@pytest.fixture(scope="module")
def python_session():
    resolved = _resolved("python")
    return resolved, serve(resolved, SimulatedVehicleLink(resolved), ServeOptions(pace=False))


def _position_error(log) -> np.ndarray:
    return log.camera_position_error_m()


def test_the_software_and_the_vehicle_in_lockstep_fly_the_single_process_sampled_run(python_session):
    """The two Diagrams, ticked one after the other without the wall clock, are the single-process sampled run
    (the same blocks, the state read 5 ms old through the same predictor): at the times both log (every 20 ms)
    the multicopters and the camera errors agree to 1e-7 m, where the errors reach 1.2e-5 m and a hold or a
    latency off by one tick would give 1e-3 m. Only the integrators' steps differ: the software's RK3 at the
    4 ms period and the vehicle's at the ticks and the reads, against the run's steps of at most 5 ms, cut at
    the ticks, the reads and the log times (2.4e-8 m of RK3 error in 2 s)."""
    resolved, served = python_session
    simulated = simulate(resolved)
    common = np.round(np.arange(0.0, 2.0 + 1e-9, 0.02), 6)
    rows_s = np.searchsorted(np.round(served.log.t, 6), common)
    rows_r = np.searchsorted(np.round(simulated.log.t, 6), common)
    assert np.array_equal(np.round(served.log.t[rows_s], 6), common)
    x_s, x_r = served.log["multicopter_state"][:, rows_s], simulated.log["multicopter_state"][:, rows_r]
    assert np.abs(x_s - x_r).max() < 1e-7
    assert np.abs(_position_error(served.log)[rows_s] - _position_error(simulated.log)[rows_r]).max() < 1e-7
    assert served.metrics["camera_position_error_max_m"] < 1e-4


def test_a_served_session_reports_its_tick_timing(python_session):
    """The metrics hold the distribution of every tick's timing, and the per-tick arrays are the result's."""
    _, served = python_session
    realtime = served.metrics["realtime"]
    assert realtime["ticks"] == 501 and realtime["missed_deadlines"] == 0 and not realtime["paced"]
    for name in ("read_s", "compute_s", "busy_s", "lateness_s"):
        values = served.tick_timing[name]
        assert len(values) == 501
        assert realtime[name]["median"] == pytest.approx(np.median(values))
        assert realtime[name]["max"] == pytest.approx(values.max())


def test_the_compiled_software_flies_as_the_python_one(python_session):
    """Fast mode's compiled law, input map and predictor dynamics on the polynomial reference, with the compiled
    vehicle, give the Python blocks' camera error to 1e-7 m (the polynomials' own error)."""
    _, python = python_session
    resolved = _resolved("fast")
    compiled = serve(resolved, SimulatedVehicleLink(resolved), ServeOptions(pace=False))
    assert np.array_equal(compiled.log.t, python.log.t)
    assert np.abs(_position_error(compiled.log) - _position_error(python.log)).max() < 1e-7
    x_c, x_p = compiled.log["multicopter_state"], python.log["multicopter_state"]
    assert np.abs(x_c - x_p).max() < 1e-6


def test_the_compiled_vehicle_is_the_python_plant():
    """Under the same held command, the compiled vehicle and the Python plant integrate to the same state
    (1e-12 m after 0.5 s)."""
    states = []
    for mode in ("python", "fast"):
        vehicle = Vehicle(_resolved(mode))
        command = np.zeros(COMMAND_SIZE)
        command[COMMAND_THRUST] = 120.0
        command[1:] = [0.3, -0.2, 0.1, 0.05, -0.02]
        vehicle.apply(command)
        vehicle.advance_to(0.5)
        states.append(vehicle.state())
    python_state, compiled_state = states
    np.testing.assert_allclose(python_state, compiled_state, atol=1e-12)


@pytest.mark.parametrize("overrides, state_m, least_error_m", [
    pytest.param(["multicopter: {sensing: {mode: estimated, seed: 3}}"], 1e-7, 4e-3, id="estimator"),
    pytest.param(["multicopter: {sensing: {mode: measured, seed: 3, latency_s: 0.01}}"], 1e-7, 0.1, id="measured"),
    pytest.param(["multicopter: {actuation: rotors}"], 2e-7, 0.05, id="rotors"),
    pytest.param(["multicopter: {drag: rotor, wind_velocity_m_s: [5.0, 3.0, 0.0]}",
                  "controller: {wind_observer_poles: [-4, -4, -4, -4]}"], 1e-7, 0.1, id="wind_observer"),
])
def test_with_each_stage_the_pair_in_lockstep_flies_the_single_process_run(overrides, state_m, least_error_m):
    """The loop's first second at 250 Hz with 5 ms, in lockstep, against the single-process sampled run:

    - sensing (seeded alike): the sensors and the estimator, fed the commands the vehicle holds, are the
      vehicle's, and the software reads what it reports. The raw measured samples (5 ms, 10 ms late) fall on
      the reads' instants every 20 ms; a read that took one on the other side of such a tie would move the
      run by 0.1 m;
    - the Alta X's rotors and their lag are the vehicle's; the software keeps its own copy of the allocation
      for the compensator's anti-windup;
    - the wind observer is the software's; between the ticks it integrates on the state the software had at
      the last one, propagated in its estimated air.

    The multicopters agree to ``state_m`` and the camera errors to 1e-7 m, where those reach ``least_error_m``."""
    overrides = ["duration_s: 1.0", *overrides]
    resolved = _resolved("python", *overrides)
    served = serve(resolved, SimulatedVehicleLink(resolved), ServeOptions(pace=False))
    simulated = simulate(_resolved("python", *overrides))
    common = np.round(np.arange(0.0, 1.0 + 1e-9, 0.02), 6)
    rows_s = np.searchsorted(np.round(served.log.t, 6), common)
    rows_r = np.searchsorted(np.round(simulated.log.t, 6), common)
    assert np.abs(served.log["multicopter_state"][:, rows_s] - simulated.log["multicopter_state"][:, rows_r]).max() < state_m
    errors = _position_error(served.log)[rows_s]
    assert np.abs(errors - _position_error(simulated.log)[rows_r]).max() < 1e-7
    assert errors.max() > least_error_m


def test_the_vehicle_reports_the_noisy_estimate_beside_the_plants_state():
    """With sensing the vehicle's reported state is its estimate: the start, then off the plant's state by the
    noise (GNSS 2 cm), the compiled vehicle as the Python one."""
    for mode in ("python", "fast"):
        vehicle = Vehicle(_resolved(mode, "multicopter: {sensing: {mode: estimated, seed: 3}}"))
        np.testing.assert_array_equal(vehicle.reported_state(), vehicle.state())
        vehicle.advance_to(0.5)
        gap = np.abs(vehicle.reported_state()[POSITION] - vehicle.state()[POSITION]).max()
        assert 1e-4 < gap < 0.1


def test_the_software_starts_on_the_start_and_holds_the_start_thrust_before_its_first_tick():
    """Before a tick, the software holds the start's thrust and no torque or rates; its first tick, at the start
    state, sends the predictive hold's mid-period thrust ``T + Ṫ h/2 + T̈ h²/8`` of the start's compensator, and
    its camera reference is where the vehicle's camera starts (1e-12 m)."""
    resolved = _resolved("python")
    software = FlightSoftware(resolved, 0.05)
    before = software.command()
    assert before[COMMAND_THRUST] == pytest.approx(resolved.start.compensator[0])
    assert np.all(before[1:] == 0.0)
    command, signals = software.tick(resolved.start.multicopter, 0.0, log=True)
    (thrust, rate), h = resolved.start.compensator, software.period_s
    expected = thrust + rate * h / 2 + signals["thrust_second_derivative"][0] * h * h / 8
    assert command[COMMAND_THRUST] == pytest.approx(expected, abs=1e-9)
    camera = Vehicle(resolved).camera_pose()[CAMERA_POSITION]
    np.testing.assert_allclose(camera, signals["reference"][REF_POSITION], atol=1e-12)


class _SilentAfter(SimulatedVehicleLink):
    """The in-process vehicle, whose states stop coming after ``quiet_from_s``."""

    def __init__(self, resolved, quiet_from_s: float):
        super().__init__(resolved)
        self.quiet_from_s = quiet_from_s

    def state_at_or_before(self, t_k, wanted_s):
        read = super().state_at_or_before(t_k, wanted_s)
        return read if t_k < self.quiet_from_s else None

    def vehicle_state(self, t_k):
        return super().vehicle_state(t_k) if t_k < self.quiet_from_s else None


def test_without_states_the_software_enters_its_failsafe_and_ends_the_session():
    """States stop after 0.5 s: the failsafe starts at the first tick more than state_timeout_s past the last
    state, sends the weight's thrust and nothing else, and the session stops failsafe_hold_s later as a lost
    link, keeping what it logged."""
    resolved = _resolved("python")
    options = ServeOptions(pace=False, state_timeout_s=0.1, failsafe_hold_s=0.2)
    with pytest.raises(SimulationStopped) as info:
        serve(resolved, _SilentAfter(resolved, 0.5), options)
    stopped = info.value
    assert stopped.kind is StopKind.LINK_LOST
    event = stopped.result.metrics["realtime"]["events"][0]
    last_state = 0.496 - 0.005  # the last tick before 0.5 s read the state of 5 ms before it
    assert event["event"] == "failsafe"
    assert last_state + 0.1 < event["time_s"] <= last_state + 0.1 + 0.004 + 1e-9
    assert stopped.time_s == pytest.approx(event["time_s"] + 0.2, abs=1e-9)
    log = stopped.result.log
    after = log.t > event["time_s"]
    np.testing.assert_allclose(log["torque"][:, after], 0.0)
    hover = hover_command(resolved)
    assert np.all(log["gimbal_rate"][:, after] == 0.0) and hover[COMMAND_THRUST] == pytest.approx(10.6 * 9.81)


def test_what_the_software_alone_cannot_run_is_refused_by_name():
    """No rate: refused naming controller.rate_hz. A compiled software with the lever arm's position target or the
    wind observer: refused naming the field; with the rotors, which are the vehicle's, it runs."""
    continuous = resolve(load_scenario(SCENARIOS / "loop.yaml"))
    assert "'controller.rate_hz'" in software_refusal(continuous)
    lever = _resolved("fast", "multicopter: {camera_lever_arm_m: [0.1, 0.0, -0.15], lever_arm_compensation: "
                              "feedforward}")
    assert "lever_arm_compensation" in software_refusal(lever)
    assert software_refusal(dataclasses.replace(lever, scenario=dataclasses.replace(
        lever.scenario, simulation_mode="python"))) is None
    observed = _resolved("fast", "multicopter: {drag: rotor}", "controller: {wind_observer_poles: [-4, -4, -4, -4]}")
    assert software_refusal(observed).startswith("'controller.wind_observer_poles'")
    assert software_refusal(_resolved("fast", "multicopter: {actuation: rotors}")) is None  # the vehicle's


def test_fwemu_serve_writes_the_sessions_folder(tmp_path, monkeypatch):
    """``fwemu serve --lockstep``: the run's files and the tick timing's figure, the marker naming the command,
    and the metrics' ``realtime`` section for its ticks (0.3 s at 250 Hz: 76)."""
    monkeypatch.chdir(SCENARIOS.parent)
    out = tmp_path / "served"
    assert main(["serve", "scenarios/loop.yaml", "--set", SAMPLED[0], "--lockstep", "--duration", "0.3",
                 "--out", str(out), "--quiet"]) == 0
    names = {path.name for path in out.iterdir()}
    assert {"metrics.json", "trajectory.csv", "run.json", "tick_timing.png", "errors.png"} <= names
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["realtime"]["ticks"] == 76 and metrics["status"] == "completed"
    assert json.loads((out / RUN_MARKER).read_text())["command"] == "serve"
