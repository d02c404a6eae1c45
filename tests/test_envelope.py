"""Every run's verdict against the vehicle: the vehicle's limits checked at every integrator step in both modes,
the first crossing of each on record, the ``envelope`` metrics and summary, and ``--strict``."""

import json

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.cli import main
from fwemu_drake.layouts import GIMBAL_ROLL, QUATERNION, VELOCITY
from fwemu_drake.run.feasibility import EnvelopeMonitor, requirements_from_states, vehicle_limits
from fwemu_drake.run.limits import crossed_limits
from fwemu_drake.run.log import SimulationStopped, StopKind
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

KNIFE_EDGE = SCENARIOS / "manoeuvres" / "knife_edge.yaml"
ROLL_LIMIT_DEG = 80.0
"""The Alta X's gimbal roll range, ±80° (its vehicle file)."""


def _stopped(scenario):
    with pytest.raises(SimulationStopped) as info:
        simulate(scenario)
    return info.value


@pytest.fixture(scope="module")
def knife_edge_runs():
    """The two-axis knife edge in both modes without --strict: each ends at the gimbal's lock (2.33 s)."""
    return {mode: _stopped(load_scenario(KNIFE_EDGE, overrides=[f"simulation_mode: {mode}"]))
            for mode in ("python", "fast")}


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_the_knife_edge_records_its_crossing_of_the_gimbal_roll_range_before_its_singular_stop(knife_edge_runs, mode):
    """The gimbal passes its ±80° stop at 2.21 s, 0.12 s before the lock stops the run as singular (2.33 s): the
    envelope records that first crossing at the integrator's step, with its value and margin, and the first log
    sample beyond 80° is at most one log period later."""
    stop = knife_edge_runs[mode]
    assert stop.kind is StopKind.SINGULAR and stop.time_s == pytest.approx(2.33, abs=0.006)
    envelope = stop.result.metrics["envelope"]
    crossing = envelope["step_crossings"]["gimbal_roll"]
    assert crossing["time_s"] == pytest.approx(2.21, abs=0.006)
    assert crossing["bound"] == ROLL_LIMIT_DEG and crossing["value"] > ROLL_LIMIT_DEG
    assert crossing["margin"] == pytest.approx(ROLL_LIMIT_DEG - crossing["value"], abs=1e-12)
    log = stop.result.log
    beyond = np.flatnonzero(np.degrees(np.abs(log["multicopter_state"][GIMBAL_ROLL])) > ROLL_LIMIT_DEG)
    assert crossing["time_s"] <= log.t[beyond[0]] <= crossing["time_s"] + 0.01 + 1e-9
    roll_entry = next(e for e in envelope["limits"] if e["limit"] == "gimbal_roll")
    assert roll_entry["first_violation_s"] == pytest.approx(log.t[beyond[0]], abs=1e-12)
    assert envelope["within"] is False
    assert "gimbal_roll" in envelope["verdict"] and "speed 88.4 m/s > 34.4 m/s" in envelope["verdict"]
    assert stop.result.metrics["summary"].startswith("stopped, outside the alta_x's envelope: ")


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_strict_on_the_gimbal_roll_stops_the_knife_edge_by_name_at_its_crossing(knife_edge_runs, mode):
    """``limits.stop_at_vehicle_limits: [gimbal_roll]`` (``--strict gimbal_roll``) stops the run at the step that
    crosses ±80°, at or before the first log sample beyond it, with a stop of its own kind."""
    stop = _stopped(load_scenario(KNIFE_EDGE, overrides=[f"simulation_mode: {mode}",
                                                         "limits: {stop_at_vehicle_limits: [gimbal_roll]}"]))
    assert stop.kind is StopKind.ENVELOPE
    assert str(stop).startswith("outside the vehicle's envelope: gimbal_roll 80.")
    assert "> 80 deg (gimbal_limits.roll_range_deg)" in str(stop)
    free = knife_edge_runs[mode]
    assert stop.time_s == pytest.approx(free.result.metrics["envelope"]["step_crossings"]["gimbal_roll"]["time_s"],
                                        abs=1e-12)
    log = free.result.log
    first_sample_beyond = log.t[np.argmax(np.degrees(np.abs(log["multicopter_state"][GIMBAL_ROLL])) > ROLL_LIMIT_DEG)]
    assert stop.time_s <= first_sample_beyond
    assert stop.result.metrics["stop_kind"] == "outside_envelope"
    crossings = stop.result.metrics["envelope"]["step_crossings"]
    assert all(c["time_s"] <= stop.time_s for c in crossings.values())  # none recorded after the stop
    assert "rotor_thrust" not in crossings  # its first crossing, at 2.27 s, comes after


def test_strict_exits_4_on_the_loop_and_0_on_the_feasible_loop(tmp_path, capsys):
    """The Edge 540's loop enters at 52 m/s against the Alta X's 34.4 m/s: --strict stops it at t = 0 by name,
    exit 4, with what was logged written. The Aerosonde's loop stays within every limit: exit 0."""
    assert main(["run", str(LOOP), "--out", str(tmp_path / "loop"), "--quiet", "--no-figures", "--strict"]) == 4
    err = capsys.readouterr().err
    assert "outside the vehicle's envelope: speed 52.5 m/s > 34.4 m/s (max_speed_m_s) at t = 0.0000 s" in err
    assert json.loads((tmp_path / "loop" / "metrics.json").read_text())["stop_kind"] == "outside_envelope"
    assert main(["run", str(SCENARIOS / "loop_feasible.yaml"), "--out", str(tmp_path / "feasible"), "--quiet",
                 "--no-figures", "--strict"]) == 0
    metrics = json.loads((tmp_path / "feasible" / "metrics.json").read_text())
    assert metrics["envelope"]["within"] is True and metrics["envelope"]["step_crossings"] == {}
    assert metrics["summary"] == "completed, within the alta_x's envelope"
    assert "completed, within the alta_x's envelope" in capsys.readouterr().out


def test_a_run_beyond_the_vehicle_completes_and_says_so(tmp_path, capsys):
    """Without --strict the loop completes as the idealised model, exit 0, and its summary line and metrics say
    where it leaves the vehicle: speed from the start, the rotors' thrust the law asks for (also without
    ``actuation: rotors``) and T/W at the top of the loop."""
    assert main(["run", str(LOOP), "--out", str(tmp_path), "--quiet", "--no-figures",
                 "--set", "simulation_mode: fast"]) == 0
    out = capsys.readouterr().out
    assert "loop: completed, outside the alta_x's envelope: speed 75.8 m/s > 34.4 m/s, rotor_thrust 168 N > 122 N, " \
           "thrust_to_weight 6.48 > 4.693" in out
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["envelope"]["within"] is False
    crossings = metrics["envelope"]["step_crossings"]
    assert set(crossings) == {"speed", "rotor_thrust", "thrust_to_weight"}
    assert crossings["speed"]["time_s"] == 0.0
    assert crossings["rotor_thrust"]["time_s"] == pytest.approx(10.435, abs=0.01)
    assert crossings["rotor_thrust"]["bound"] == 122.0 and crossings["rotor_thrust"]["margin"] < 0.0


def test_the_envelope_monitor_finds_the_first_crossing_of_each_limit_and_keeps_it():
    """On hand-made requirements: each limit's first crossing is the first column beyond it, later batches do
    not replace it, and only the named limits stop."""
    resolved = resolve(load_scenario(LOOP))
    monitor = EnvelopeMonitor(resolved)
    x = np.zeros((15, 3))
    x[QUATERNION][0] = 1.0  # unit quaternions, level
    x[VELOCITY, :] = [[10.0, 40.0, 50.0], [0, 0, 0], [0, 0, 0]]  # speeds 10, 40, 50 m/s
    chi, torque, rates = np.array([[150.0] * 3, [0.0] * 3]), np.zeros((3, 3)), np.zeros((2, 3))
    requirements = requirements_from_states(resolved, np.array([0.0, 0.5, 1.0]), x, chi, torque, rates)
    assert monitor.observe(requirements, ["gimbal_roll"]) is None  # speed crossed, but only gimbal_roll stops
    assert monitor.crossings["speed"]["time_s"] == 0.5 and monitor.crossings["speed"]["value"] == 40.0
    assert monitor.crossings["speed"]["margin"] == pytest.approx(34.4 - 40.0, abs=1e-12)
    later = requirements_from_states(resolved, np.array([2.0]), x[:, 2:], chi[:, 2:], torque[:, 2:], rates[:, 2:])
    limit, crossing = monitor.observe(later, ["speed"]) or (None, None)
    assert limit is None and monitor.crossings["speed"]["time_s"] == 0.5  # the first crossing stays
    stopping = EnvelopeMonitor(resolved)  # a stopping crossing at 0.5 s: the speed's later crossing is not kept
    x_fast_then_rate = x.copy()
    x_fast_then_rate[7] = [10.0, 10.0, 40.0]  # speed beyond 34.4 m/s from 1.0 s
    x_fast_then_rate[10, 1:] = 5.0  # body rate 286 deg/s > 220 from 0.5 s
    limit, crossing = stopping.observe(requirements_from_states(
        resolved, np.array([0.0, 0.5, 1.0]), x_fast_then_rate, chi, torque, rates), ["body_rate"])
    assert limit.name == "body_rate" and crossing["time_s"] == 0.5
    assert set(stopping.crossings) == {"body_rate"}
    names = [limit.name for limit in vehicle_limits(resolved)[0]]
    assert names == ["thrust_to_weight", "rotor_thrust", "body_rate", "gimbal_roll", "gimbal_pitch", "gimbal_rate",
                     "speed"]  # tilt: the Alta X's file states none


def test_strict_names_only_vehicle_limits(tmp_path, capsys):
    assert main(["run", str(LOOP), "--out", str(tmp_path / "x"), "--strict", "gimbal_rol"]) == 2
    assert "argument --strict: 'gimbal_rol' is not a vehicle limit" in capsys.readouterr().err
    assert main(["run", str(LOOP), "--set", "limits: {stop_at_vehicle_limits: [speeed]}"]) == 2
    assert "'limits.stop_at_vehicle_limits[0]' must be one of" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_run_limits_checker_finds_the_first_failing_sample_and_its_first_check():
    """``crossed_limits`` on a chunk: the first sample that fails any check, and there the first check in its
    order, with its kind; one sample (python mode's monitor) is a chunk of one."""
    limits = load_scenario(LOOP).limits
    weight = 100.0
    thrust = np.array([150.0, 150.0, 1.0, 1.0])  # T/W 0.01 < 0.02 from the third sample
    roll = np.array([0.0, 0.0, 0.0, np.radians(89.5)])  # the lock at the fourth, after the thrust
    error = np.array([0.0, 0.0, 200.0, 0.0])  # the error limit too at the third: the thrust comes first
    index, kind, reason = crossed_limits(limits, weight, True, thrust, roll, error)
    assert (index, kind) == (2, StopKind.SINGULAR) and reason.startswith("singular: thrust fell to 1 N")
    assert crossed_limits(limits, weight, True, 150.0, 0.0, 0.0) is None
    index, kind, reason = crossed_limits(limits, weight, [True, False], [150.0, 150.0], [0.0, 0.0], [0.0, 0.0])
    assert (index, kind, reason) == (1, StopKind.NON_FINITE, "diverged: a state became non-finite")
    index, kind, _ = crossed_limits(limits, weight, True, 150.0, 0.0, 0.0, airspeed_m_s=np.nan)
    assert kind is StopKind.NON_FINITE
    assert crossed_limits(limits, weight, True, 150.0, 0.0, 0.0, airspeed_m_s=np.inf) is None  # checked elsewhere
    _, kind, reason = crossed_limits(limits, weight, True, 150.0, 0.0, 200.0)
    assert kind is StopKind.DIVERGED and reason.startswith("diverged: camera position error 200 m")
    _, kind, _ = crossed_limits(limits, weight, True, 150.0, 0.0, 0.0, body_rate_rad_s=100.0)
    assert kind is StopKind.INFEASIBLE
