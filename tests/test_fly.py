"""Live sessions without a browser: the record replays, reset starts again, a crossed limit freezes the emulation,
the frames fall on the reads, and the readout's margins are the check's."""

import json
import math
import threading
from types import SimpleNamespace

import numpy as np
import pytest

import fwemu_drake
from conftest import ROOT
from fwemu_drake.cli import main
from fwemu_drake.layouts import FW_ANGULAR_VELOCITY, POSITION, VELOCITY
from fwemu_drake.live.cockpit import Cockpit
from fwemu_drake.live.cockpit_process import software_webgl
from fwemu_drake.live.readout import NEAR_FRACTION, frame_poses, limit_margin, load_factor, readout
from fwemu_drake.live.session import LiveSession, SessionOptions, hover_state
from fwemu_drake.run.feasibility import VehicleLimit, vehicle_limits
from fwemu_drake.run.python_mode import simulate_python
from fwemu_drake.scenario.schema import VEHICLE_LIMITS
from fwemu_drake.strict_yaml import ParameterError

LIVE = ROOT / "scenarios" / "live" / "aerosonde.yaml"
FREEZING = json.dumps({"limits": {"stop_at_vehicle_limits": list(VEHICLE_LIMITS)}})


def live_scenario(duration_s: float):
    return fwemu_drake.resolve(fwemu_drake.load_scenario(LIVE, overrides=[f"duration_s: {duration_s}", FREEZING]))


def gentle_pilot(trim):
    """Small, smooth-enough inputs that stay within the Alta X's limits: a slow roll and pitch wobble."""
    def pilot(t, x_A):
        u = trim.copy()
        u[1] += 0.004 * math.sin(1.3 * t)
        u[2] += 0.003 * math.sin(0.7 * t)
        return u
    return pilot


def scripted(presses: dict[int, list[str]]):
    """A poll that gives ``presses[k]`` at its k-th call."""
    calls = [0]

    def poll():
        calls[0] += 1
        return presses.get(calls[0], [])
    return poll


def test_the_recorded_segment_replays_the_aircraft_to_1e_9_m_and_the_camera_error_to_the_integrator():
    resolved = live_scenario(4.0)
    session = LiveSession(resolved, gentle_pilot(resolved.pilot_input_at(0.0)), SessionOptions(realtime_rate=0.0))
    record = session.run(scripted({}))
    flight = record.flight
    assert flight.result.metrics["status"] == "completed" and record.flight.result.metrics["live"]["frozen"] is None
    assert len(flight.reads) == 199  # every 20 ms from 20 ms, the read at the end not yet taken
    replay = simulate_python(fwemu_drake.resolve(flight.scenario))
    flown, again = flight.result.log.signals["aircraft_state"], replay.log.signals["aircraft_state"]
    assert flown.shape == again.shape
    assert np.abs(flown[POSITION] - again[POSITION]).max() <= 1e-9
    assert abs(replay.metrics["camera_position_error_max_m"]
               - flight.result.metrics["camera_position_error_max_m"]) <= 1e-9
    assert flight.result.metrics["camera_position_error_max_m"] < 1e-6  # the emulation stays exact


def test_frames_fall_on_read_times_as_drake_computes_them():
    resolved = live_scenario(1.0)
    session = LiveSession(resolved, lambda t, x: resolved.pilot_input_at(0.0),
                          SessionOptions(read_rate_hz=50.0, frame_rate_hz=25.0, realtime_rate=0.0))
    period = 1.0 / 50.0
    reads = [period + k * period for k in range(60)]  # a periodic event's times: offset + k·period
    frames, t = [], 0.0
    for _ in range(20):
        t = session.frame_times(t)
        frames.append(t)
    assert frames == reads[1:40:2]  # every second read, to the bit


def test_reset_starts_a_new_segment_from_the_start_and_pause_holds_the_time():
    resolved = live_scenario(3.0)
    session = LiveSession(resolved, gentle_pilot(resolved.pilot_input_at(0.0)), SessionOptions(realtime_rate=0.0))
    times = []
    record = session.run(scripted({10: ["pause"], 12: ["pause"], 30: ["reset"]}),
                         [lambda frame: times.append((frame.time_s, frame.paused))])
    paused = [t for t, p in times if p]
    assert paused == [pytest.approx(0.36)] * 2  # the frames drawn at polls 10 and 11, paused: the time held
    restart = next(i for i in range(1, len(times)) if times[i][0] < times[i - 1][0])
    assert times[restart][0] == pytest.approx(0.04)  # the first frame after the reset
    assert [event["event"] for event in record.events] == ["pause", "resume", "reset", "end"]
    # The record is the segment after the reset: from the start, to the segment's end.
    log = record.flight.result.log
    assert log.t[0] == 0.0 and log.t[-1] == pytest.approx(3.0)
    assert np.array_equal(log.signals["aircraft_state"][:, 0], resolved.aircraft_initial_state)


def test_a_crossed_limit_freezes_the_multicopter_on_its_last_feasible_state_and_reset_resumes():
    resolved = live_scenario(3.0)
    trim = resolved.pilot_input_at(0.0)
    kick = [True]

    def pilot(t, x_A):  # an aileron step: the rotors cannot give the torque its jerk asks
        u = trim.copy()
        u[1] += 0.3 if kick[0] and t >= 0.5 else 0.0
        return u

    session = LiveSession(resolved, pilot, SessionOptions(realtime_rate=0.0))
    frames = []

    def observe(frame):
        frames.append(frame)
        if frame.frozen and len([f for f in frames if f.frozen]) == 20:
            kick[0] = False  # the pilot lets go before the reset

    record = session.run(scripted({40: ["reset"]}), [observe])
    frozen = [frame for frame in frames if frame.frozen]
    assert frozen and "rotor_thrust" in frozen[0].frozen
    freeze = next(event for event in record.events if event["event"] == "freeze")
    assert freeze["time_s"] == pytest.approx(0.52)  # the end of the first 20 ms step after the kick at 0.5 s
    # The multicopter holds hover on the last step within the limits, while the aircraft flies on.
    held = frozen[0].multicopter_state
    assert all(np.array_equal(frame.multicopter_state, held) for frame in frozen)
    assert np.all(held[VELOCITY] == 0.0) and held[POSITION][2] > 190.0
    assert np.array_equal(held, hover_state(held))
    assert frozen[-1].time_s > frozen[0].time_s + 0.5
    assert np.abs(frozen[-1].aircraft_state[FW_ANGULAR_VELOCITY]).max() > 0.1  # still rolling
    assert next(line for line in readout(resolved, vehicle_limits(resolved)[0], frozen[0])
                if line.name == "camera_error").level == "past"
    # Reset: the emulation again, from the start, exact.
    after = frames[frames.index(frozen[-1]) + 1:]
    assert after and not any(frame.frozen for frame in after) and after[0].time_s == pytest.approx(0.04)
    assert record.flight.result.metrics["live"]["frozen"] is None
    assert record.flight.result.metrics["camera_position_error_max_m"] < 1e-6


def test_a_frozen_segment_records_its_stop_and_its_replay_stops_at_the_same_step():
    resolved = live_scenario(2.0)
    trim = resolved.pilot_input_at(0.0)
    session = LiveSession(resolved, lambda t, x: trim + np.array([0.0, 0.3 if t >= 0.5 else 0.0, 0.0, 0.0]),
                          SessionOptions(realtime_rate=0.0))
    record = session.run(scripted({}))
    live = record.flight.result.metrics["live"]
    assert "rotor_thrust" in live["frozen"] and live["segment_end_s"] == pytest.approx(0.52)
    assert record.flight.scenario.duration_s == live["segment_end_s"]
    with pytest.raises(fwemu_drake.SimulationStopped) as stopped:
        simulate_python(fwemu_drake.resolve(record.flight.scenario))
    assert stopped.value.time_s == record.flight.result.stop_time_s


def test_live_sessions_refuse_what_they_cannot_fly_by_name():
    resolved = live_scenario(1.0)
    pilot = lambda t, x: resolved.pilot_input_at(0.0)  # noqa: E731
    with pytest.raises(ParameterError, match="frame rate"):
        LiveSession(resolved, pilot, SessionOptions(frame_rate_hz=0.0))
    with pytest.raises(ParameterError, match="real-time rate"):
        LiveSession(resolved, pilot, SessionOptions(realtime_rate=-1.0))
    with pytest.raises(ParameterError, match="read rate"):
        LiveSession(resolved, pilot, SessionOptions(read_rate_hz=5000.0))
    preview = fwemu_drake.resolve(fwemu_drake.load_scenario(LIVE, overrides=[
        "multicopter: {camera_lever_arm_m: [0.0, 0.0, -0.2], lever_arm_compensation: preview}"]))
    with pytest.raises(ParameterError, match="non-causal"):
        LiveSession(preview, pilot)


@pytest.mark.parametrize("arguments, named", [
    (["--read-rate", "0"], "--read-rate"), (["--frame-rate", "60", "--read-rate", "50"], "--frame-rate"),
    (["--camera-rate", "nan"], "--camera-rate"), (["--page-port", "70000"], "--page-port"),
    (["--set", "simulation_mode: fast", "--set", "controller: {rate_hz: 250.0}"], "controller.rate_hz"),
    (["--set", "duration_s: -1"], "duration_s")])
def test_fwemu_fly_refuses_bad_arguments_before_it_starts(arguments, named, tmp_path, capsys):
    assert main(["fly", str(LIVE), "--out", str(tmp_path / "out"), "--no-cameras", *arguments]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_readout_shows_the_checks_margins_and_levels():
    resolved = live_scenario(1.0)
    session = LiveSession(resolved, lambda t, x: resolved.pilot_input_at(0.0), SessionOptions(realtime_rate=0.0))
    frame = session.frame()
    limits = vehicle_limits(resolved)[0]
    lines = {line.name: line for line in readout(resolved, limits, frame)}
    assert set(lines) >= {"time", "airspeed", "altitude", "load_factor", "camera_error", "speed", "thrust_to_weight"}
    assert load_factor(resolved, frame) == pytest.approx(1.0, abs=1e-6)  # trimmed level flight
    speed = next(limit for limit in limits if limit.name == "speed")
    assert lines["speed"].margin == pytest.approx((speed.upper - np.linalg.norm(frame.multicopter_state[VELOCITY]))
                                                  / speed.upper)
    assert lines["speed"].level == ("ok" if lines["speed"].margin >= NEAR_FRACTION else "near")
    poses = frame_poses(resolved, frame)
    assert np.linalg.norm(poses["gimbal_camera"][0] - poses["aircraft_camera"][0]) < 1e-9
    two_sided = VehicleLimit("gimbal_roll", "deg", -60.0, 60.0, "", lambda r: r)
    assert limit_margin(two_sided, -50.0, 10.0) == pytest.approx(10.0 / 120.0)
    assert limit_margin(two_sided, 0.0, 70.0) == pytest.approx(-10.0 / 120.0)


def test_ctrl_c_ends_fwemu_fly_and_writes_the_folder_that_replays(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "session"
    process = subprocess.Popen([sys.executable, "-m", "fwemu_drake.cli", "fly", str(LIVE), "--out", str(out),
                                "--no-cameras", "--no-figures", "--quiet"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120.0
    announced = ""
    while "open http" not in announced and time.monotonic() < deadline:
        announced += process.stderr.readline()
    assert "open http" in announced, announced
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 0, stderr
    assert "interrupted (SIGINT)" in stdout and "flown_scenario.yaml" in stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["live"]["ended_by"] == "interrupted (SIGINT)"
    assert metrics["live"]["segment_end_s"] > 1.0
    assert main(["run", str(out / "flown_scenario.yaml"), "--out", str(tmp_path / "replay"), "--quiet",
                 "--no-figures"]) == 0
    replayed = json.loads((tmp_path / "replay" / "metrics.json").read_text())
    assert replayed["camera_position_error_max_m"] == pytest.approx(metrics["camera_position_error_max_m"],
                                                                   abs=1e-9)


def test_a_session_with_the_flight_software_at_its_rate_replays_too():
    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(LIVE, overrides=[
        "duration_s: 2.0", FREEZING, "controller: {rate_hz: 250.0, latency_s: 0.004}"]))
    session = LiveSession(resolved, gentle_pilot(resolved.pilot_input_at(0.0)), SessionOptions(realtime_rate=0.0))
    record = session.run(scripted({}))
    assert record.flight.result.metrics["status"] == "completed"
    assert record.flight.result.emulation.command_hold is not None  # the sampled law flew
    replay = simulate_python(fwemu_drake.resolve(record.flight.scenario))
    flown, again = record.flight.result.log.signals["aircraft_state"], replay.log.signals["aircraft_state"]
    assert np.abs(flown[POSITION] - again[POSITION]).max() <= 1e-9
    assert abs(replay.metrics["camera_position_error_max_m"]
               - record.flight.result.metrics["camera_position_error_max_m"]) <= 1e-9


def test_the_page_reports_keep_the_image_rates_percentiles_and_whether_webgl_is_drawn_in_software():
    """The cockpit's figures from the page's reports: a report before both streams run is left out; the median,
    tenth percentile (numpy's linear interpolation) and lowest of the rest; the last WebGL renderer named."""
    reports = [{"fps": {"aircraft_camera": 0.0, "gimbal_camera": 3.0}, "webgl": None}]
    reports += [{"fps": {"aircraft_camera": float(k), "gimbal_camera": 15.0}, "webgl": "llvmpipe (LLVM 15.0.6)"}
                for k in range(1, 12)]
    cockpit = SimpleNamespace(_lock=threading.Lock(), page_reports=reports)
    fps = Cockpit.page_fps(cockpit)
    # 1 … 11: the median 6, the tenth percentile 1 + 0.1 × 10 = 2.
    assert fps["aircraft_camera"] == {"median": 6.0, "tenth_percentile": 2.0, "lowest": 1.0, "reports": 11}
    assert fps["gimbal_camera"]["tenth_percentile"] == 15.0
    assert Cockpit.page_webgl(cockpit) == {"renderer": "llvmpipe (LLVM 15.0.6)", "software": True}
    assert Cockpit.page_webgl(SimpleNamespace(_lock=threading.Lock(), page_reports=[])) == {"renderer": None,
                                                                                         "software": None}
    assert software_webgl("ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero) (0x0000C0DE)), "
                          "SwiftShader driver)")
    assert not software_webgl("ANGLE (NVIDIA, NVIDIA GeForce RTX 3080 Direct3D11 vs_5_0 ps_5_0, D3D11)")
