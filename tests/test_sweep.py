"""``fwemu sweep``: seeded draws, refusals by name, stopped and failed runs recorded, identical tables for 1 and 2
local workers and a Dask LocalCluster, and a sweep killed mid-run (SIGKILL) that resumes to the uninterrupted
table."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from fwemu_drake.cli import main
from fwemu_drake.models.params import ParameterError
from fwemu_drake.sweep import load_sweep, run_sweep, sweep_cases
from fwemu_drake.sweep.runner import TIMING_COLUMNS, SweepProgress, prepare_folder

LOOP = ROOT / "scenarios" / "loop.yaml"
LEVEL = ROOT / "scenarios" / "level_flight.yaml"


def _sweep_file(folder: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


MIXED = f"""
name: mixed
scenario: {LOOP}
runs: 5
seed: 11
set: ["duration_s: 1.0"]
parameters:
  multicopter.initial_position_offset_m: {{normal: [[0, 0, 0], [0.05, 0.05, 0.05]]}}
  controller.position_z_poles[0]: {{uniform: [-9, -6]}}
  multicopter.actuation: {{choice: [ideal, rotors]}}
  multicopter.sensing.seed: {{integers: [0, 1000]}}
"""
"""Fast-mode runs (ideal actuation) and python-mode runs (the rotors) in one sweep."""


def _rows_without_timing(table: Path) -> list[dict]:
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    for row in rows:
        for column in TIMING_COLUMNS:
            row.pop(column)
    return rows


def test_the_draws_are_seeded_per_run_and_parameter_and_every_scenario_is_validated(tmp_path):
    """The same spec draws the same values; adding a parameter leaves the others' values as they were; the modes
    follow the scenario (fast where it allows it)."""
    spec = load_sweep(_sweep_file(tmp_path, MIXED))
    cases = sweep_cases(spec)
    assert [c.values for c in cases] == [c.values for c in sweep_cases(load_sweep(_sweep_file(tmp_path, MIXED)))]
    more = MIXED + "  multicopter.wind_velocity_m_s[1]: {uniform: [-1, 1]}\n"
    extended = sweep_cases(load_sweep(_sweep_file(tmp_path, more, "more.yaml")))
    for case, other in zip(cases, extended):
        assert {k: other.values[k] for k in case.values} == case.values
    assert {c.simulation_mode for c in cases} == {"fast", "python"}
    for case in cases:
        assert case.simulation_mode == ("python" if case.values["multicopter.actuation"] == "rotors" else "fast")
        assert -9 <= case.values["controller.position_z_poles[0]"] < -6
        assert 0 <= case.values["multicopter.sensing.seed"] < 1000
    # Drag, wind, gusts, the observer and sensing run compiled too.
    weather = MIXED.replace('set: ["duration_s: 1.0"]', 'set: ["duration_s: 1.0", "multicopter: {drag: rotor, '
                            'turbulence: {intensity: light}, sensing: {mode: estimated}}", '
                            '"controller: {wind_observer_poles: [-4, -4, -4, -4]}"]')
    assert {c.simulation_mode for c in sweep_cases(load_sweep(_sweep_file(tmp_path, weather, "weather.yaml")))
            if c.values["multicopter.actuation"] == "ideal"} == {"fast"}


@pytest.mark.parametrize("text, named", [
    ("scenario: {loop}\nruns: 2\nrunz: 3\n", "unknown key 'runz'"),
    ("scenario: {loop}\nruns: 0\n", "'runs'"),
    ("scenario: {loop}\nruns: 2\nruns: 3\n", "duplicate"),
    ("scenario: {loop}\nruns: 2\nparameters: {{duration_s: {{gaussian: [1, 2]}}}}\n", "unknown distribution"),
    ("scenario: {loop}\nruns: 2\nparameters: {{duration_s: {{uniform: [3, 1]}}}}\n", "low must be below high"),
    ("scenario: {loop}\nruns: 2\nparameters: {{Duration: {{uniform: [1, 3]}}}}\n", "not a dotted scenario field"),
    ("scenario: {loop}\nruns: 2\nparameters: {{multicopter.mass_kg: {{uniform: [1, 3]}}}}\n", "no field"),
    ("scenario: {loop}\nruns: 3\nparameters: {{duration_s: {{uniform: [-3, 1]}}}}\n", "run 0"),
    ("scenario: {loop}\nruns: 2\nsimulation_mode: fast\nset: ['multicopter: {{actuation: rotors}}']\n",
     "simulation_mode: fast"),
    ("scenario: {loop}\nruns: 2\nsimulation_mode: fast\nset: ['simulation_mode: fast', 'multicopter: {{gimbal: "
     "three_axis}}']\n", "'multicopter.gimbal: three_axis' runs in python mode only"),
    ("scenario: missing.yaml\nruns: 2\n", "cannot read"),
])
def test_a_bad_sweep_is_refused_by_name_before_any_run(tmp_path, text, named, capsys):
    """Exit 2 with the key, the file or the run in the message; nothing is written."""
    path = _sweep_file(tmp_path, text.format(loop=LOOP))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_bad_arguments_and_folders_are_refused_by_name(tmp_path, capsys):
    """``--workers 0``; a scheduler that cannot be reached (nothing written); ``--out`` a file, a folder of other
    files, or one holding another sweep."""
    path = _sweep_file(tmp_path, f"scenario: {LOOP}\nruns: 1\nset: ['duration_s: 0.2', 'simulation_mode: fast']\n")
    assert main(["sweep", str(path), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(tmp_path / "dask"), "--scheduler", "nonsense://x"]) == 2
    assert "--scheduler nonsense://x" in capsys.readouterr().err and not (tmp_path / "dask").exists()
    (tmp_path / "file").write_text("x")
    assert main(["sweep", str(path), "--out", str(tmp_path / "file")]) == 2
    assert "not a folder" in capsys.readouterr().err
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    assert main(["sweep", str(path), "--out", str(tmp_path / "mine")]) == 2
    assert "did not write (notes.txt)" in capsys.readouterr().err
    assert main(["sweep", str(path), "--out", str(tmp_path / "done"), "--quiet", "--no-figures"]) == 0
    other = _sweep_file(tmp_path, f"scenario: {LOOP}\nruns: 1\nseed: 5\nset: ['duration_s: 0.2']\n", "other.yaml")
    before = (tmp_path / "done" / "runs.csv").read_text()
    assert main(["sweep", str(other), "--out", str(tmp_path / "done"), "--quiet"]) == 2
    assert "holds another sweep" in capsys.readouterr().err
    assert (tmp_path / "done" / "runs.csv").read_text() == before


def _in_process(cases):
    from fwemu_drake.sweep.runner import run_case

    for case in cases:
        yield run_case(case)


def test_stopped_and_failed_runs_are_recorded_with_their_reasons(tmp_path):
    """A run that crosses its error limit is ``stopped`` with the reason, the time and the metrics of what it
    logged; every run has its row."""
    text = f"""
scenario: {LEVEL}
runs: 4
seed: 2
set: ["duration_s: 1.0", "simulation_mode: fast", "multicopter: {{initial_position_offset_m: [0.5, 0, 0]}}"]
parameters:
  limits.max_camera_position_error_m: {{choice: [100.0, 0.1]}}
"""
    spec = load_sweep(_sweep_file(tmp_path, text))
    outcome = run_sweep(spec, tmp_path / "out", progress=False, executor=_in_process)
    rows = list(csv.DictReader(io.StringIO(outcome.table.read_text())))
    assert [int(r["run"]) for r in rows] == [0, 1, 2, 3]
    for row in rows:
        tight = float(row["limits.max_camera_position_error_m"]) == 0.1
        assert row["status"] == ("stopped" if tight else "completed")
        if tight:
            assert row["stop_kind"] == "diverged" and 0.0 <= float(row["stop_time_s"]) < 1.0
            assert row["reason"].startswith("diverged: camera position error")
            assert float(row["camera_position_error_max_m"]) > 0.1
        else:
            assert row["reason"] == "" and float(row["camera_position_error_max_m"]) == pytest.approx(0.5, rel=1e-6)
    assert {p.name for p in (tmp_path / "out" / "figures").iterdir()} == {
        "error_cdf.png", "error_vs_limits.max_camera_position_error_m.png"}


@pytest.mark.slow
def test_one_and_two_workers_and_a_dask_cluster_give_the_same_table(tmp_path):
    """The mixed sweep on 1 and 2 local processes and on a Dask ``LocalCluster`` (2 workers, one thread each):
    every row identical apart from the timing columns, floats to the last bit."""
    distributed = pytest.importorskip("distributed")
    spec = load_sweep(_sweep_file(tmp_path, MIXED))
    one = run_sweep(spec, tmp_path / "one", workers=1, progress=False, figures=False)
    two = run_sweep(spec, tmp_path / "two", workers=2, progress=False, figures=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        cluster_run = main(["sweep", str(_sweep_file(tmp_path, MIXED)), "--out", str(tmp_path / "dask"),
                            "--scheduler", cluster.scheduler_address, "--quiet", "--no-figures"])
    assert cluster_run == 0
    reference = _rows_without_timing(one.table)
    assert len(reference) == spec.runs and all(r["status"] == "completed" for r in reference)
    assert _rows_without_timing(two.table) == reference
    assert _rows_without_timing(tmp_path / "dask" / "runs.csv") == reference
    workers = {row["worker"] for row in csv.DictReader(io.StringIO(two.table.read_text()))}
    assert len(workers) == 2


@pytest.mark.slow
def test_a_sweep_killed_mid_run_resumes_to_the_uninterrupted_table(tmp_path):
    """``fwemu sweep`` killed with SIGKILL once two records exist, with a torn temporary record and a corrupt
    record planted as a kill mid-write would leave them; run again, it keeps the whole records, reruns the rest
    and ends with the table of a sweep never interrupted."""
    text = f"""
name: resumed
scenario: {LEVEL}
runs: 8
seed: 4
set: ["duration_s: 1.0"]
parameters:
  multicopter.initial_position_offset_m[0]: {{uniform: [-0.2, 0.2]}}
"""
    path = _sweep_file(tmp_path, text)
    whole = run_sweep(load_sweep(path), tmp_path / "whole", progress=False, figures=False, executor=_in_process)
    out = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-m", "fwemu_drake.cli", "sweep", str(path), "--out", str(out),
                                "--quiet", "--no-figures"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               env={**os.environ, "MPLBACKEND": "Agg"})
    deadline = time.monotonic() + 240.0
    while time.monotonic() < deadline and len(list((out / "records").glob("run_*.json"))) < 2:
        assert process.poll() is None, "the sweep ended before it was killed"
        time.sleep(0.05)
    workers = subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True, text=True).stdout.split()
    process.send_signal(signal.SIGKILL)
    process.wait()
    deadline = time.monotonic() + 30.0  # its workers end with it
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert workers and not any(_alive(pid) for pid in workers)
    kept = sorted(p.name for p in (out / "records").glob("run_*.json"))
    assert 2 <= len(kept) < 8 and not (out / "runs.csv").exists()
    missing = next(run for run in range(8) if f"run_{run:06d}.json" not in kept)
    (out / "records" / f"run_{missing:06d}.json.tmp-99999").write_text('{"run": 3, "status": "compl')
    corrupt = out / "records" / kept[0]
    corrupt.write_text(corrupt.read_text()[:20])
    assert main(["sweep", str(path), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert not list((out / "records").glob("*.tmp-*"))
    assert _rows_without_timing(out / "runs.csv") == _rows_without_timing(whole.table)


def _alive(pid: str) -> bool:
    """Whether a process runs (a zombie awaiting its reaper does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def test_a_finished_sweep_run_again_runs_nothing_and_keeps_its_table(tmp_path):
    """Resuming a complete sweep runs no case and rewrites the same table."""
    path = _sweep_file(tmp_path, f"scenario: {LEVEL}\nruns: 2\nset: ['duration_s: 0.3', 'simulation_mode: fast']\n")
    first = run_sweep(load_sweep(path), tmp_path / "out", progress=False, figures=False, executor=_in_process)
    records = prepare_folder(tmp_path / "out", load_sweep(path))
    assert sorted(records) == [0, 1]
    again = run_sweep(load_sweep(path), tmp_path / "out", progress=False, figures=False,
                      executor=lambda cases: pytest.fail(f"ran {len(cases)} cases"))
    assert again.ran == 0
    assert _rows_without_timing(again.table) == _rows_without_timing(first.table)
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["runs"] == 2


def test_the_progress_bar_counts_runs_and_estimates_the_time_left():
    """After 3 of 10 runs (one stopped) at a steady rate the bar shows the counts and an ETA of about 7/3 of the
    elapsed time."""
    stream = io.StringIO()
    bar = SweepProgress(10, 0, True, stream)
    bar.start -= 30.0  # 30 s ago
    for status in ("completed", "stopped", "completed"):
        bar.update({"status": status})
    line = bar.line()
    assert "3/10 runs (1 stopped, 0 failed)" in line and "6.0 runs/min" in line
    eta = line.rsplit("ETA ", 1)[1]
    minutes, seconds = int(eta.split("m")[0]), int(eta.split("m")[1].rstrip("s"))
    assert 60 * minutes + seconds == pytest.approx(70, abs=2)
    assert np.isclose(bar.done / bar.total, 0.3)
    assert "fwemu sweep: [" in stream.getvalue()


def test_run_sweep_refuses_a_scenario_refused_for_one_run(tmp_path):
    """A draw that makes one run's scenario non-physical is refused before any run, naming that run."""
    text = f"scenario: {LEVEL}\nruns: 50\nparameters:\n  aircraft.initial_speed_m_s: {{normal: [20, 15]}}\n"
    with pytest.raises(ParameterError, match=r"run \d+ .*initial_speed_m_s"):
        run_sweep(load_sweep(_sweep_file(tmp_path, text)), tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_a_sweep_resumed_with_more_runs_runs_only_the_new_ones_and_draws_them_as_one_sweep(tmp_path):
    """``runs`` is not in the fingerprint: raising it on a resume runs the added runs alone, and the table is
    the one a sweep of that many runs from the start gives (each run's draw is its own)."""
    text = f"scenario: {LEVEL}\nruns: RUNS\nseed: 4\nset: ['duration_s: 0.3', 'simulation_mode: fast']\n" \
           "parameters:\n  multicopter.initial_position_offset_m: {normal: [[0, 0, 0], [0.1, 0.1, 0.1]]}\n"
    two = _sweep_file(tmp_path, text.replace("RUNS", "2"), "two.yaml")
    run_sweep(load_sweep(two), tmp_path / "out", progress=False, figures=False, executor=_in_process)
    three = _sweep_file(tmp_path, text.replace("RUNS", "3"), "two.yaml")  # the same file, edited
    ran = []
    resumed = run_sweep(load_sweep(three), tmp_path / "out", progress=False, figures=False,
                        executor=lambda cases: (ran.extend(case.run for case in cases), _in_process(cases))[1])
    assert ran == [2] and resumed.ran == 1
    whole = run_sweep(load_sweep(three), tmp_path / "whole", progress=False, figures=False, executor=_in_process)
    assert _rows_without_timing(resumed.table) == _rows_without_timing(whole.table)
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["runs"] == 3


def test_the_shipped_sweeps_load_and_the_docs_show_the_one_they_name():
    """``scenarios/sweeps/``: every run of both sweeps is drawn and validated; docs/sweeps.md's example is
    ``loop_wind.yaml`` as it ships, and the small one is the one the docs run."""
    shipped = ROOT / "scenarios" / "sweeps"
    assert len(sweep_cases(load_sweep(shipped / "loop_wind.yaml"))) == 200
    assert len(sweep_cases(load_sweep(shipped / "loop_offsets.yaml"))) == 20
    docs = (ROOT / "docs" / "sweeps.md").read_text()
    example = docs.split("```yaml\n", 1)[1].split("```", 1)[0]
    assert example.strip() in (shipped / "loop_wind.yaml").read_text()
    assert "fwemu sweep scenarios/sweeps/loop_offsets.yaml --workers 2" in docs


SHARED = f"""
name: shared
scenario: {LEVEL}
runs: 3
seed: 8
set: ["duration_s: 1.0", "simulation_mode: fast"]
parameters:
  multicopter.initial_position_offset_m[0]: {{uniform: [-0.2, 0.2]}}
  {{aircraft_field}}
metrics: [camera_position_error_max_m, thrust_max_N, reference_build_time_s]
"""
"""Three fast runs over the multicopter's start; ``{aircraft_field}`` adds a parameter of the aircraft's or none."""


@pytest.mark.parametrize("aircraft_field, flights", [("", 1), ("aircraft.wind_velocity_m_s[0]: {uniform: [-2, 2]}", 3)])
def test_runs_of_one_aircraft_flight_share_its_reference_and_match_their_runs_alone(tmp_path, aircraft_field,
                                                                                   flights):
    """Runs that differ only in the multicopter have one ``shared_key`` and, in one process, build one reference
    (the others' ``reference_build_time_s`` is 0); runs whose aircraft's wind differs build their own. Every
    run's metrics equal those of the run alone, to the last bit, timing fields aside."""
    from fwemu_drake.run.metrics import TIMING_FIELDS
    from fwemu_drake.run.simulate import simulate
    from fwemu_drake.scenario import load_scenario
    from fwemu_drake.sweep.runner import forget_shared_parts, run_case, simulate_sharing

    spec = load_sweep(_sweep_file(tmp_path, SHARED.replace("{aircraft_field}", aircraft_field)))
    cases = sweep_cases(spec)
    assert len({case.shared_key for case in cases}) == flights and None not in {case.shared_key for case in cases}
    scenarios = [load_scenario(case.scenario_file, overrides=list(case.overrides)) for case in cases]
    forget_shared_parts()
    shared = [simulate_sharing(scenario).metrics for scenario in scenarios]
    forget_shared_parts()
    assert [metrics["reference_build_time_s"] > 0.0 for metrics in shared] == [True, *([flights > 1] * 2)]
    for scenario, metrics in zip(scenarios, shared):
        alone = simulate(scenario).metrics
        assert metrics["status"] == "completed"
        assert {name: value for name, value in metrics.items() if name not in TIMING_FIELDS} == {
            name: value for name, value in alone.items() if name not in TIMING_FIELDS}
    records = [run_case(case) for case in cases]  # a sweep's records: the same figures by name
    forget_shared_parts()
    assert [record["metrics"]["thrust_max_N"] for record in records] == [metrics["thrust_max_N"] for metrics in shared]
