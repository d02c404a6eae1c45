"""A pilot in the loop (``run.live``, ``systems.live_pilot``): a Python callable read at a fixed rate and held,
the flight exact through whatever it does, and its reads as a scenario that replays it."""

import numpy as np
import pytest

import fwemu_drake
from conftest import SCENARIOS
from fwemu_drake.layouts import FIXED_WING_CONTROL_SIZE, FW_POSITION, FW_QUATERNION
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.autopilot import UP, AltitudeHeadingHold
from fwemu_drake.run.live import COMMAND_UPPER, fly, recorded_scenario
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.provenance import resolved_scenario_yaml
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError
from fwemu_drake.systems import LivePilot
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import Simulator_
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

ACTUATED = ["duration_s: 3.0", "aircraft: {actuators: true}"]
AILERON, ELEVATOR = 1, 2


def _stick(trim: np.ndarray):
    """A pilot who rolls at 1 s, lets go at 1.5 s and pumps the elevator from 2 s, on the aircraft's state."""
    def pilot(t: float, x_A: np.ndarray) -> np.ndarray:
        assert x_A.shape == (21,) and np.all(np.isfinite(x_A))
        u = trim.copy()
        if 1.0 <= t < 1.5:
            u[AILERON] += 0.05
        if t >= 2.0:
            u[ELEVATOR] -= 0.03 * np.sin(5.0 * t)
        return u
    return pilot


@pytest.fixture(scope="module")
def flight():
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=ACTUATED)
    return fly(scenario, _stick(resolve(scenario).pilot_input_at(0.0)))


def test_the_pilot_is_read_at_its_rate_and_the_camera_stays_exact(flight):
    """50 reads a second from t = 0.02 s to the end (the simulator takes no update at the run's last instant,
    whose command would hold nothing); with the aircraft's actuators the held steps keep the camera within
    1e-8 m (measured 8.7e-9 m) through the roll and the pumping; the aircraft rolled."""
    times = [t for t, _ in flight.reads]
    assert len(times) >= 149 and times[-1] <= 3.0
    np.testing.assert_allclose(times, 0.02 * np.arange(1, len(times) + 1), rtol=0, atol=1e-12)
    assert flight.result.metrics["status"] == "completed" and flight.clipped == flight.rejected == 0
    assert flight.result.metrics["camera_position_error_max_m"] < 1e-8
    assert np.ptp(flight.result.log["aircraft_state"][FW_POSITION][1]) > 0.1


def test_the_recorded_scenario_replays_the_flight_bit_for_bit(flight, tmp_path):
    """Written as YAML and loaded again, the reads are a pilot list whose run (``fwemu run``'s) stops its
    integrator where the flight's did: the aircraft and the camera error are the flight's to the bit."""
    path = tmp_path / "session.yaml"
    path.write_text(resolved_scenario_yaml(flight.scenario))
    replay = simulate(load_scenario(path))
    assert len(flight.scenario.pilot) == len(flight.reads) + 1
    np.testing.assert_array_equal(replay.log["aircraft_state"], flight.result.log["aircraft_state"])
    np.testing.assert_array_equal(replay.log.camera_position_error_m(), flight.result.log.camera_position_error_m())


def test_a_command_past_its_limits_is_clipped_and_one_not_finite_is_not_used():
    """Reads of a surface past ±0.6 rad are clipped and counted; a non-finite read leaves the last command
    held, counted; the package exports ``fly``."""
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=["duration_s: 0.2", *ACTUATED[1:]])
    trim = resolve(scenario).pilot_input_at(0.0)

    def wild(t: float, x_A: np.ndarray) -> np.ndarray:
        u = trim.copy()
        u[AILERON] = 2.0 if t < 0.09 else np.nan
        return u

    flown = fwemu_drake.fly(scenario, wild)
    assert flown.clipped == 4 and flown.rejected == len(flown.reads) - 4 >= 5
    commands = np.array([command for _, command in flown.reads])
    assert np.all(commands[:, AILERON] == 0.6) and np.all(commands <= COMMAND_UPPER)


def test_a_stopped_flight_keeps_its_reads_and_their_replay_stops_alike():
    """A pilot who pushes the stick fully forward: the emulation stops (the multicopter's body rate passes its
    limit at 0.65 s), and the stop holds the flight so far; its recorded scenario stops at the same time, for
    the same reason."""
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=["duration_s: 4.0", *ACTUATED[1:]])
    trim = resolve(scenario).pilot_input_at(0.0)

    def push(t: float, x_A: np.ndarray) -> np.ndarray:
        u = trim.copy()
        u[ELEVATOR] = 0.6 if t > 0.5 else trim[ELEVATOR]
        return u

    with pytest.raises(SimulationStopped) as stopped:
        fly(scenario, push)
    flight = stopped.value.flight
    assert flight.reads and flight.result.metrics["status"].startswith("stopped")
    with pytest.raises(SimulationStopped) as replayed:
        simulate(flight.scenario)
    assert replayed.value.result.stop_time_s == flight.result.stop_time_s
    assert replayed.value.kind is stopped.value.kind


@pytest.mark.parametrize("overrides, read_rate_hz, named", [
    (["simulation_mode: fast"], 50.0, "simulation_mode"),
    (["multicopter: {camera_lever_arm_m: [0.1, 0.0, -0.15]}"], 50.0, "lever_arm_compensation"),
    ([], 0.0, "read rate"),
    ([], float("nan"), "read rate"),
])
def test_what_cannot_be_flown_live_is_refused_by_name(overrides, read_rate_hz, named):
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=["duration_s: 0.2", *overrides])
    with pytest.raises(ParameterError, match=named):
        fly(scenario, lambda t, x_A: np.zeros(FIXED_WING_CONTROL_SIZE), read_rate_hz=read_rate_hz)


def test_the_live_pilot_converts_to_autodiff_and_reads_values():
    """In a Diagram converted with ``ToAutoDiffXd()`` the source is the same and reads float values: after two
    reads the command held is the source's, clipped (the thrust to 10 N); the recorded scenario holds the trim
    at t = 0."""
    seen = []

    def source(t: float, x_A: np.ndarray) -> np.ndarray:
        seen.append((type(t), x_A.dtype))
        return np.array([12.0, 0.1, 0.0, 0.0])

    builder = DiagramBuilder()
    pilot = builder.AddSystem(LivePilot(0.02, [1.0, 0.0, 0.0, 0.0], source, [0.0, -0.6, -0.6, -0.6],
                                        [10.0, 0.6, 0.6, 0.6], 13))
    state = builder.AddSystem(ConstantVectorSource(np.arange(13.0)))
    builder.Connect(state.get_output_port(), pilot.get_aircraft_state_input_port())
    converted = builder.Build().ToAutoDiffXd()
    simulator = Simulator_[AutoDiffXd](converted)
    simulator.AdvanceTo(0.05)
    held = converted.GetSystems()[0].get_aircraft_control_output_port().Eval(
        converted.GetSystems()[0].GetMyContextFromRoot(simulator.get_context()))
    assert [v.value() for v in held] == [10.0, 0.1, 0.0, 0.0]
    assert seen == [(float, np.dtype(float))] * 2 and converted.GetSystems()[0].source is source
    scenario = load_scenario(SCENARIOS / "level_flight.yaml")
    recorded = recorded_scenario(scenario, np.array([5.0, 0.0, -0.05, 0.0]), [(0.02, np.array([6.0, 0.1, 0, 0]))])
    assert recorded.pilot[0].time_s == 0.0 and recorded.pilot[0].thrust_N == 5.0
    assert recorded.pilot[1].time_s == 0.02 and recorded.pilot[1].aileron_rad == 0.1


@pytest.mark.slow
def test_the_example_autopilot_climbs_and_turns_to_what_it_holds():
    """The altitude-and-heading hold asked for 10 m more and 20° to the left of the Edge 540's level flight:
    after 30 s it is within 0.5 m and 0.5° of both (measured 0.05 m, 0.06°), and the emulation stayed exact
    (the camera within 1e-6 m) through its closed loop."""
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=["duration_s: 30.0", *ACTUATED[1:]])
    resolved = resolve(scenario)
    start = resolved.aircraft_initial_state
    flown = fly(scenario, AltitudeHeadingHold(resolved, start[FW_POSITION][UP] + 10.0, np.radians(20.0)))
    end = flown.result.log["aircraft_state"][:, -1]
    R = rotation_matrix_from_quaternion(end[FW_QUATERNION])
    assert abs(end[FW_POSITION][UP] - start[FW_POSITION][UP] - 10.0) < 0.5
    assert abs(np.degrees(np.arctan2(R[1, 0], R[0, 0])) - 20.0) < 0.5
    assert flown.result.metrics["camera_position_error_max_m"] < 1e-6
