"""Scenario files and the closed loop: accuracy bars, convergence, stops, bad input, output folders."""

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import SCENARIOS, run_files
from fwemu_drake.cli import main
from fwemu_drake.models.params import DATA_DIR, ParameterError
from fwemu_drake.run.outputs import TRAJECTORY_COLUMNS
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import run_scenario, simulate
from fwemu_drake.scenario import load_scenario, resolve
REQUIRED_METRICS = [
    "camera_position_error_max_m", "camera_position_error_rms_m", "camera_attitude_error_max_deg",
    "camera_attitude_error_rms_deg", "thrust_to_weight_min", "thrust_to_weight_max", "multicopter_tilt_max_deg",
    "gimbal_rate_max_deg_s", "min_abs_cos_gimbal_roll", "decoupling_min_singular_value", "wall_time_s",
    "realtime_factor", "integrator_steps",
]


def test_scenario_files_are_the_papers_scenarios():
    level = load_scenario(SCENARIOS / "level_flight.yaml")
    perturbed = load_scenario(SCENARIOS / "level_flight_perturbed.yaml")
    loop = load_scenario(SCENARIOS / "loop.yaml")
    for s in (level, perturbed, loop):
        assert s.aircraft.initial_position_m == [0.0, 0.0, 200.0]
        assert s.aircraft.trim_elevator_rad == -0.05
        assert s.aircraft.camera_lever_arm_m == [1.0, 0.0, 0.3]
        assert s.multicopter.camera_lever_arm_m == [0.0, 0.0, 0.0]
        assert s.multicopter.initial_position_offset_m == [0.0, 0.0, 0.0]
    assert (level.duration_s, perturbed.duration_s, loop.duration_s) == (20.0, 20.0, 12.0)
    assert level.pilot == [] and perturbed.pilot == [] and perturbed.aircraft.initial_speed_m_s == 45.0
    assert len(loop.pilot) == 1 and loop.pilot[0].time_s == 0.0
    assert (loop.pilot[0].elevator_rad, loop.pilot[0].thrust_N) == (-0.25, 2000.0)


@pytest.mark.parametrize(
    "override, message",
    [
        ("controler: {}", "unknown key 'controler' (did you mean 'controller'?)"),
        ("aircraft: {camera_lever_arm: [1, 0, 0]}", "unknown key 'aircraft.camera_lever_arm'"),
        ("pilot: [{time_s: 1.0, elevatr_rad: 0.1}]", "unknown key 'pilot[0].elevatr_rad'"),
        ("duration_s: -1", "'duration_s' must be a positive"),
        ("duration_s: twelve", "'duration_s' must be a number"),
        ("name: a\nname: b", "duplicate key 'name'"),
        ("simulator_config: {acuracy: 1e-6}", "unknown key 'simulator_config.acuracy' (did you mean 'accuracy'?)"),
        ("simulator_config: {max_step_size: -1}", "'simulator_config.max_step_size' must be positive"),
        ("limits: {min_airspeed_m_s: 0}", "'limits.min_airspeed_m_s' must be positive"),
        ("pilot: [{time_s: 0.0, aileron_rad: 2.0}]", "'pilot[0].aileron_rad' must be a deflection"),
        ("controller: {position_z_poles: [-1, -2, 3, -4]}", "'position_z_poles' pole 3.0 is not Hurwitz"),
        ("pilot: [{time_s: 0.0, thrust_N: -5}]", "'pilot[0].thrust_N' must be a non-negative"),
        ("pilot: [{time_s: 2.0, elevator_rad: 0.0}, {time_s: 1.0, elevator_rad: 0.1}]",
         "'pilot[1].time_s' (1.0) is earlier"),
        ("pilot: [{time_s: 2.0}]", "'pilot[0]' names no input"),
        ("pilot: [{time_s: 2.0, shape: sine, aileron_rad: 0.1}]", "'pilot[0].shape' must be one of"),
        ("pilot: [{time_s: 2.0, shape: doublet, aileron_rad: 0.1}]", "'pilot[0].duration_s' must be a positive"),
        ("pilot: [{time_s: 2.0, duration_s: 1.0, aileron_rad: 0.1}]", "'pilot[0].duration_s': a step has no"),
        ("pilot: [{time_s: 2.0, shape: ramp, duration_s: 1.0, aileron_rad: 0.1}]",
         "'pilot[0].shape': a ramp needs 'aircraft.actuators: true'"),
        ("pilot: [{time_s: 2.0, shape: doublet, duration_s: 1.0, thrust_N: 5000.0}]",
         "'pilot[0].thrust_N': the doublet takes the thrust from"),
        ("pilot: [{time_s: 2.0, shape: doublet, duration_s: 1.0, elevator_rad: 0.7}]",
         "'pilot[0].elevator_rad': the doublet reaches"),
        ("aircraft: {initial_speed_m_s: 0}", "'aircraft.initial_speed_m_s' must be positive"),
        ("multicopter: {camera_lever_arm_m: [1, 0]}", "'multicopter.camera_lever_arm_m' needs 3"),
        ("simulator_config: {integration_scheme: rk45}", "'simulator_config.integration_scheme'"),
        ("simulation_mode: 'turbo mode'", "'simulation_mode' must name a backend"),
        ("[1, 2", "is not valid YAML"),
    ],
)
def test_bad_scenarios_are_refused_naming_the_field(override, message):
    """Refused by loading, or at the latest by resolving (what needs the trim: a doublet's extremes)."""
    with pytest.raises(ParameterError) as info:
        resolve(load_scenario(SCENARIOS / "loop.yaml", overrides=[override]))
    assert message in str(info.value)


def test_overlapping_transitions_on_one_input_are_refused_naming_both():
    overrides = ["aircraft: {actuators: true}", "pilot: [{time_s: 1.0, shape: ramp, duration_s: 2.0, aileron_rad: 0.2}, "
                 "{time_s: 2.0, elevator_rad: -0.1}, {time_s: 2.5, aileron_rad: 0.0}]"]
    with pytest.raises(ParameterError, match=r"'pilot\[2\].aileron_rad' starts at 2.5 s, while 'pilot\[0\].aileron_rad' "
                                             r"changes the same input until 3.0 s"):
        resolve(load_scenario(SCENARIOS / "loop.yaml", overrides=overrides))


def test_bad_parameter_files_are_refused_when_resolving():
    scenario = load_scenario(SCENARIOS / "loop.yaml", overrides=["multicopter: {params_file: /nonexistent.yaml}"])
    with pytest.raises(ParameterError, match="cannot read file /nonexistent.yaml"):
        resolve(scenario)


def test_overrides_layer_key_by_key_over_the_file():
    """``--set`` replaces only the keys it names, nested ones included (Drake's yaml_load_typed defaults)."""
    scenario = load_scenario(SCENARIOS / "loop.yaml", overrides=["simulator_config: {max_step_size: 0.002}",
                                                                 "aircraft: {wind_velocity_m_s: [1, 2, 3]}"])
    assert scenario.simulator_config.max_step_size == 0.002
    assert scenario.simulator_config.integration_scheme == "runge_kutta3"  # from the file
    assert scenario.simulator_config.use_error_control is False  # from the file
    assert scenario.aircraft.wind_velocity_m_s == [1, 2, 3]
    assert scenario.aircraft.camera_lever_arm_m == [1.0, 0.0, 0.3]  # from the file


def test_a_relative_params_file_is_taken_from_the_scenario_folder(tmp_path):
    """A params_file in a scenario file is relative to that file's folder, wherever the run starts."""
    (tmp_path / "vehicles").mkdir()
    heavy = (DATA_DIR / "alta_x.yaml").read_text().replace("mass_kg: 10.6", "mass_kg: 12.0")
    (tmp_path / "vehicles" / "heavy.yaml").write_text(heavy)
    scenario_file = tmp_path / "heavy.yaml"
    scenario_file.write_text((SCENARIOS / "level_flight.yaml").read_text()
                             + "\nmulticopter: {params_file: vehicles/heavy.yaml}\n"
                             if "multicopter:" not in (SCENARIOS / "level_flight.yaml").read_text()
                             else (SCENARIOS / "level_flight.yaml").read_text().replace(
                                 "multicopter:\n", "multicopter:\n  params_file: vehicles/heavy.yaml\n"))
    resolved = resolve(load_scenario(scenario_file))
    assert resolved.multicopter.mass_kg == 12.0
    assert resolved.start.compensator[0] == pytest.approx(12.0 * 9.81, rel=1e-9)  # hover thrust in level flight


def test_bad_scenario_stops_the_cli_before_simulation(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SCENARIOS / "loop.yaml").read_text().replace("duration_s: 12.0", "duration_s: 12.0\nspeed: 3"))
    run = subprocess.run([sys.executable, "-m", "fwemu_drake.cli", "run", str(bad), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True)
    assert run.returncode == 2
    assert "unknown key 'speed'" in run.stderr
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "o").exists()


def test_singular_start_stops_with_named_reason_and_writes_what_it_has(tmp_path):
    scenario = load_scenario(SCENARIOS / "level_flight.yaml",
                             overrides=["duration_s: 1.0", "limits: {min_thrust_to_weight: 1.5}"])
    with pytest.raises(SimulationStopped, match=r"singular: thrust fell to 104 N \(T/W = 1.0000") as info:
        run_scenario(resolve(scenario), tmp_path, progress=False)
    assert info.value.time_s == 0.0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"].startswith("stopped: singular: thrust fell")


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_a_diverging_camera_stops_the_run_by_name(tmp_path, mode):
    """A multicopter started 5 m off its reference is beyond a divergence limit of 1 m: both modes stop at the
    start (checked, as after every step, before the first one), name the error, and write what they logged."""
    scenario = load_scenario(SCENARIOS / "loop.yaml", overrides=[
        "duration_s: 1.0", f"simulation_mode: {mode}", "multicopter: {initial_position_offset_m: [3.0, 0.0, 4.0]}",
        "limits: {max_camera_position_error_m: 1.0}"])
    with pytest.raises(SimulationStopped, match=r"diverged: camera position error 5 m > "
                                                r"limits.max_camera_position_error_m = 1.0 at t = 0.0000 s") as info:
        run_scenario(resolve(scenario), tmp_path, progress=False, figures=False)
    assert info.value.time_s == 0.0
    assert json.loads((tmp_path / "metrics.json").read_text())["camera_position_error_max_m"] == pytest.approx(5.0)


def test_cli_run_writes_metrics_csv_and_figures(tmp_path):
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "fwemu_drake.cli", "run", str(SCENARIOS / "loop.yaml"), "--out", str(out),
         "--set", "duration_s: 0.5", "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in REQUIRED_METRICS:
        assert key in metrics and np.isfinite(metrics[key]), key
    assert metrics["camera_position_error_max_m"] < 1e-6
    table = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    assert list(table.dtype.names) == TRAJECTORY_COLUMNS
    np.testing.assert_allclose(np.diff(table["t"]), 0.01, atol=1e-9)  # 100 Hz
    assert table["t"][-1] == pytest.approx(0.5)
    assert run_files(out) == sorted(["metrics.json", "trajectory.csv", "run.json", "resolved_scenario.yaml",
                                     "trajectory_3d.png", "tracking.png", "errors.png", "actuation.png"])
    # A second run without figures replaces the first run's files and leaves none of its figures behind.
    again = subprocess.run(
        [sys.executable, "-m", "fwemu_drake.cli", "run", str(SCENARIOS / "loop.yaml"), "--out", str(out),
         "--set", "duration_s: 0.3", "--quiet", "--no-figures"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert run_files(out) == ["metrics.json", "resolved_scenario.yaml", "run.json", "trajectory.csv"]
    assert json.loads((out / "metrics.json").read_text())["duration_s"] == 0.3
    assert "replacing the earlier run" in again.stderr


@pytest.mark.parametrize("args, message", [
    (["run", "scenarios/loop.yaml", "--out", "{file}"], "exists and is not a folder"),
    (["run", "scenarios/loop.yaml", "--out", "{foreign}"], "holds files that fwemu did not write (notes.txt)"),
    (["run", "nope.yaml"], "cannot read scenario nope.yaml"),
    (["analyse", "--samples", "0"], "argument --samples: must be at least 1"),
    (["analyse", "--json", "{missing}/a.json"], "argument --json: the folder of"),
    (["trim", "--duration", "-1"], "argument --duration: must be a non-negative"),
    (["run", "scenarios/loop.yaml", "--set", "duration_s: [1"], "is not valid YAML"),
    (["run", "scenarios/loop.yaml", "--set", "simulation_mode: turbo"], "'simulation_mode' must be one of ['fast', 'python']"),
    (["run", "scenarios/loop.yaml", "--set", "name: ../elsewhere"], "'name' must be a plain name"),
    (["run", "scenarios/loop.yaml", "--set", "aircraft: null"], "'aircraft' is empty"),
    (["run", "scenarios/loop.yaml", "--out", "{file}/sub"], "is not a folder"),
    (["run", "scenarios/loop.yaml", "--out", "{odd}"], "holds files that fwemu did not write (metrics.json)"),
    (["trim", "--altitude", "nan"], "argument --altitude: must be a finite number"),
    (["run", "scenarios/loop.yaml", "--out", "/proc/x"], "--out /proc/x: cannot be created"),
    (["check", "scenarios/loop.yaml", "--json", "/proc/x.json"], "argument --json: /proc/x.json cannot be written"),
    (["analyse", "--json", "/proc/x.json"], "argument --json: /proc/x.json cannot be written"),
    (["run", "scenarios/loop.yaml", "--out", "/proc/x/y"], "--out /proc/x/y: cannot be created"),
    (["diagrams", "--out", "/proc/x"], "--out /proc/x: cannot be created"),
    (["run", "scenarios/loop.yaml", "--out", "{missing}/run", "--set", "{{simulation_mode: fast, duration_s: 1.0e9}}"],
     "'duration_s' 1e+09 s at 'log_period_s' 0.01 s is 1e+11 log samples, an estimated 7.63e+05 GiB of memory"),
    (["run", "scenarios/loop.yaml", "--out", "{missing}/run", "--set",
      "{{simulation_mode: fast, duration_s: 1.0e7, log_period_s: 1000}}"], "and 5e+08 reference knots"),
    (["run", "scenarios/loop.yaml", "--out", "{missing}/run", "--set",
      "{{simulation_mode: fast, multicopter: {{gimbal: three_axis}}}}"],
     "'multicopter.gimbal: three_axis' runs in python mode only"),
    (["run", "scenarios/loop.yaml", "--out", "{missing}/run", "--set", "pilot: [{{time_s: 0.0, thrust_N: 1.0e7}}]"],
     "'pilot[0].thrust_N': 1e+07 N is beyond the edge540's thrust range: at most 1.5 × its max_thrust_N (5500 N)"),
    (["run", "scenarios/loop.yaml", "--out", "{missing}/run", "--set", "aircraft: {{params_file: {stiff}}}",
      "--set", "pilot: [{{time_s: 1.0, shape: doublet, duration_s: 0.5, elevator_rad: 0.3}}]"],
     "'pilot[0].elevator_rad': 0.25 rad is beyond the stiff's elevator range, ±0.2 rad (its max_deflection_rad[1])"),
    (["serve", "scenarios/loop.yaml", "--out", "{missing}/run"], "'controller.rate_hz' is not set"),
    (["vehicle", "scenarios/loop.yaml", "--out", "{missing}/run"], "'controller.rate_hz' is not set"),
    (["serve", "scenarios/loop.yaml", "--mavlink", "tcp:127.0.0.1:5760"], "argument --mavlink: 'tcp:127.0.0.1:5760'"),
    (["vehicle", "scenarios/loop.yaml", "--mavlink", "udpin:127.0.0.1:99999"], "argument --mavlink"),
    (["serve", "scenarios/loop.yaml", "--out", "{missing}/run", "--set", "controller: {{rate_hz: 250.0}}",
      "--mavlink", "udpout:127.0.0.1:14599"], "'controller.latency_s' must be positive over a link"),
    (["serve", "scenarios/loop.yaml", "--lockstep", "--mavlink", "udpout:127.0.0.1:14599"], "argument --lockstep"),
    (["serve", "scenarios/loop.yaml", "--duration", "-1"], "argument --duration: must be a positive number"),
    (["vehicle", "scenarios/loop.yaml", "--command-timeout", "nan"], "argument --command-timeout: must be a positive"),
    (["serve", "scenarios/loop.yaml", "--out", "{missing}/run", "--set",
      "{{simulation_mode: fast, controller: {{rate_hz: 250.0}}, multicopter: {{camera_lever_arm_m: [0.1, 0, 0], "
      "lever_arm_compensation: feedforward}}}}"], "'multicopter.lever_arm_compensation: feedforward' runs in python"),
    (["run", "scenarios/loop.yaml", "--set", "controller: {{rate_hz: 250.0, software_integrator: rk4}}"],
     "'controller.software_integrator'"),
    (["run", "scenarios/loop.yaml", "--set", "controller: {{rate_hz: 250.0, software_steps_per_period: 0}}"],
     "'controller.software_steps_per_period' must be a whole number from 1 to 100"),
    (["run", "{bad_yaml}"], "bad.yaml is not valid YAML (line 3, column 1): did not find expected ',' or ']'"),
    (["run", "{empty}"], "empty.yaml is empty"),
    (["run", "{comments}"], "comments.yaml is empty"),
])
def test_bad_command_lines_are_refused_by_name_before_any_simulation(tmp_path, monkeypatch, capsys, args, message):
    (tmp_path / "file").write_text("x")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    (tmp_path / "odd" / "metrics.json").mkdir(parents=True)  # a folder where a run writes a file
    (tmp_path / "bad.yaml").write_text("name: x\nduration_s: [1\n")
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "comments.yaml").write_text("# only a comment\n\n")
    (tmp_path / "stiff.yaml").write_text((DATA_DIR / "edge540.yaml").read_text().replace(
        "name: edge540", "name: stiff").replace("max_deflection_rad: [0.6, 0.6, 0.6]", "max_deflection_rad: [0.2, 0.2, 0.2]"))
    args = [a.format(file=tmp_path / "file", foreign=tmp_path / "foreign", missing=tmp_path / "missing",
                     odd=tmp_path / "odd", bad_yaml=tmp_path / "bad.yaml", empty=tmp_path / "empty.yaml",
                     comments=tmp_path / "comments.yaml", stiff=tmp_path / "stiff.yaml") for a in args]
    monkeypatch.chdir(SCENARIOS.parent)
    assert main(args) == 2
    stderr = capsys.readouterr().err
    assert message in stderr
    assert "Traceback" not in stderr
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in (tmp_path / "foreign").iterdir()) == ["notes.txt"]
    assert not (tmp_path / "missing").exists()  # nothing was written for a refused command


@pytest.fixture(scope="module")
def loop_result():
    return simulate(load_scenario(SCENARIOS / "loop.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["level_flight", "level_flight_perturbed"])
def test_level_scenarios_meet_the_bars(name):
    metrics = simulate(load_scenario(SCENARIOS / f"{name}.yaml")).metrics
    assert metrics["status"] == "completed"
    assert metrics["camera_position_error_max_m"] <= 1e-3
    assert metrics["camera_attitude_error_max_deg"] <= 1e-2


@pytest.mark.slow
def test_loop_meets_the_bars_and_flies_the_papers_loop(loop_result):
    m, log = loop_result.metrics, loop_result.log
    assert m["camera_position_error_max_m"] <= 1e-3
    assert m["camera_attitude_error_max_deg"] <= 1e-2
    # Measured with an independent implementation of the aircraft: speed 31…76 m/s, T/W 0.86…6.5,
    # the full loop near 11.8 s (docs/model.md).
    assert m["aircraft_speed_range_m_s"][0] == pytest.approx(31, abs=1.0)
    assert m["aircraft_speed_range_m_s"][1] == pytest.approx(76, abs=1.0)
    assert m["thrust_to_weight_min"] == pytest.approx(0.86, abs=0.02)
    assert m["thrust_to_weight_max"] == pytest.approx(6.5, abs=0.1)
    assert m["thrust_exceeds_published_max"] is True
    assert m["multicopter_tilt_max_deg"] > 170.0  # inverted at the top
    R_x = log["aircraft_state"]
    nose = np.array([1 - 2 * (R_x[5] ** 2 + R_x[6] ** 2), 2 * (R_x[4] * R_x[6] - R_x[3] * R_x[5])])  # x, z of b1
    loop_angle = np.unwrap(np.arctan2(nose[1], nose[0]))
    t = log.t
    assert np.interp(np.pi / 2, loop_angle, t) == pytest.approx(3.6, abs=0.15)
    assert np.interp(np.pi, loop_angle, t) == pytest.approx(6.8, abs=0.15)
    assert np.interp(2 * np.pi, loop_angle, t) == pytest.approx(11.8, abs=0.15)


@pytest.mark.slow
def test_loop_from_an_offset_converges_within_three_seconds():
    """The transient metrics: over the whole run they hold the initial offset; after transient_s = 3 s
    the error is below the bar."""
    scenario = load_scenario(SCENARIOS / "loop.yaml",
                             overrides=["multicopter: {initial_position_offset_m: [1.0, 0.0, 0.5]}",
                                        "transient_s: 3.0"])
    result = simulate(scenario)
    error = result.log.camera_position_error_m()
    assert error[0] == pytest.approx(np.hypot(1.0, 0.5), rel=1e-9)
    assert error[result.log.t >= 3.0].max() < 1e-3
    m = result.metrics
    assert m["transient_s"] == 3.0
    assert m["camera_position_error_max_m"] == pytest.approx(np.hypot(1.0, 0.5), rel=1e-9)
    assert m["camera_position_error_max_after_transient_m"] == pytest.approx(error[result.log.t >= 3.0].max(),
                                                                              rel=1e-12)
    assert m["camera_position_error_max_after_transient_m"] < 1e-3
    assert m["camera_attitude_error_max_after_transient_deg"] < 1e-2
    assert m["camera_position_error_rms_after_transient_m"] <= m["camera_position_error_max_after_transient_m"]


@pytest.mark.slow
def test_loop_at_trim_thrust_stops_at_the_thrust_singularity(tmp_path):
    """The stress case of docs/model.md: at trim thrust the loop's specific force passes near zero."""
    scenario = load_scenario(SCENARIOS / "loop.yaml", overrides=["pilot: [{time_s: 0.0, elevator_rad: -0.25}]"])
    with pytest.raises(SimulationStopped, match=r"singular: thrust fell to .* N \(T/W = 0.01") as info:
        run_scenario(resolve(scenario), tmp_path, progress=False, figures=False)
    assert 8.0 < info.value.time_s < 11.0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"].startswith("stopped: singular: thrust fell")
    assert metrics["camera_position_error_max_m"] < 1e-3  # tracked exactly until the stop
    table = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    assert table["t"][-1] == pytest.approx(info.value.time_s, abs=0.011)


@pytest.mark.slow
def test_loop_in_a_wind_is_tracked_to_the_bars():
    """A steady 10 m/s crosswind with a 3 m/s updraft changes the aircraft's flight (the extractor
    differentiates the aircraft in its wind), and the camera still tracks it to the bars."""
    calm = simulate(load_scenario(SCENARIOS / "loop.yaml", overrides=["duration_s: 4.0"]))
    windy = simulate(load_scenario(SCENARIOS / "loop.yaml",
                                   overrides=["duration_s: 4.0", "aircraft: {wind_velocity_m_s: [0.0, 10.0, 3.0]}"]))
    drift = np.abs(windy.log["aircraft_state"][1] - calm.log["aircraft_state"][1]).max()
    assert drift > 10.0  # the wind moved the aircraft sideways by metres
    assert windy.metrics["camera_position_error_max_m"] <= 1e-3
    assert windy.metrics["camera_attitude_error_max_deg"] <= 1e-2


def test_version_and_defaults_that_do_not_depend_on_the_working_folder(tmp_path, monkeypatch, capsys):
    """``fwemu --version`` names the installed version; ``fwemu diagrams`` run from elsewhere finds the
    checkout's loop and writes the checkout's ``results/diagrams/``, never the committed ``diagrams/`` and
    nothing in the working folder."""
    from importlib.metadata import version

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"fwemu {version('fwemu-drake')}"
    committed = {p.name: p.stat().st_mtime_ns for p in (SCENARIOS.parent / "diagrams").iterdir()}
    monkeypatch.chdir(tmp_path)
    assert main(["diagrams"]) == 0
    written = SCENARIOS.parent / "results" / "diagrams"
    assert {"emulation.dot", "emulation_fast.dot"} <= {p.name for p in written.glob("*.dot")}
    assert {p.name: p.stat().st_mtime_ns for p in (SCENARIOS.parent / "diagrams").iterdir()} == committed
    assert list(tmp_path.iterdir()) == []


def test_quiet_silences_drakes_info_lines(loop_run_folder, tmp_path):
    """Meshcat's INFO line ("Meshcat listening …") goes to stderr without --quiet, not with it."""
    for quiet in (False, True):
        replay = subprocess.run([sys.executable, "-m", "fwemu_drake.cli", "replay", str(loop_run_folder), "--out",
                                 str(tmp_path / f"{quiet}.html"), *(["--quiet"] if quiet else [])],
                                capture_output=True, text=True)
        assert replay.returncode == 0, replay.stderr
        assert ("Meshcat listening" in replay.stderr) is not quiet
