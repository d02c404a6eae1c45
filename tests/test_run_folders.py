"""Output folders that never mix and never forget: the folder's lock, its run marker, the run's provenance and
the resolved scenario that reproduces it, and an interrupted run's log."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import LOOP, copy_run_files, run_files
from fwemu_drake.cli import main
from fwemu_drake.run.folders import LOCK_FILE, RUN_MARKER, FolderLock
from fwemu_drake.run.log import SimulationStopped, StopKind
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

FAST_SHORT = ["--set", "{simulation_mode: fast, duration_s: 1.0}"]


def _fwemu(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fwemu_drake.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_for(predicate, what: str, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"gave up waiting for {what}")
        time.sleep(0.05)


def test_a_second_run_on_a_held_folder_is_refused_and_the_first_completes_intact(tmp_path):
    """While a run holds its folder, a second run on it is refused with exit 2, naming the holder; the first
    run then completes, and its folder holds its files alone."""
    out = tmp_path / "out"
    first = _fwemu("run", str(LOOP), "--out", str(out), "--quiet", "--no-figures")  # 12 s in python mode
    try:
        _wait_for(lambda: (out / LOCK_FILE).is_file() and f"pid {first.pid}" in (out / LOCK_FILE).read_text(),
                  "the first run's lock")
        second = subprocess.run([sys.executable, "-m", "fwemu_drake.cli", "run", str(LOOP), "--out", str(out),
                                 *FAST_SHORT], capture_output=True, text=True)
        assert first.poll() is None  # the refusal came while the first ran
        assert second.returncode == 2, second.stderr
        assert f"in use by another fwemu command (pid {first.pid}" in second.stderr
        assert "Traceback" not in second.stderr
    finally:
        stdout, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert run_files(out) == ["metrics.json", "resolved_scenario.yaml", "run.json", "trajectory.csv"]
    marker = json.loads((out / RUN_MARKER).read_text())
    assert sorted(marker["files"]) == run_files(out)
    assert json.loads((out / "run.json").read_text())["run_id"] == marker["run_id"]
    assert json.loads((out / "metrics.json").read_text())["duration_s"] == 12.0


def test_render_replay_and_sweep_refuse_a_held_folder(tmp_path, loop_run_folder, capsys):
    """Every command that writes a folder takes its lock: with it held, each is refused by name (exit 2)."""
    folder = tmp_path / "run"
    copy_run_files(loop_run_folder, folder, "trajectory.csv", "metrics.json")
    for command in ("render", "replay"):
        with FolderLock(folder, "--out", holder="another command"):
            assert main([command, str(folder)]) == 2
            assert "in use by another fwemu command" in capsys.readouterr().err
    assert run_files(folder) == ["metrics.json", "trajectory.csv"]
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    with FolderLock(sweep, "--out", holder="another command"):
        assert main(["sweep", str(LOOP.parent / "sweeps" / "loop_offsets.yaml"), "--out", str(sweep), "--quiet"]) == 2
        assert "in use by another fwemu command" in capsys.readouterr().err


def test_a_held_lock_is_refused_in_process_and_released(tmp_path):
    with FolderLock(tmp_path, "--out", holder="test holder"):
        assert "test holder" in (tmp_path / LOCK_FILE).read_text()
        with pytest.raises(Exception, match=r"--out .*: in use by another fwemu command \(pid \d+ .*test holder"):
            with FolderLock(tmp_path, "--out"):
                pass
    with FolderLock(tmp_path, "--out"):  # released on exit
        pass


def test_sigint_stops_a_run_with_exit_130_and_keeps_its_log(tmp_path):
    """SIGINT during the simulation: exit 130, one line and no traceback, the status ``interrupted`` and the
    log up to the interruption."""
    out = tmp_path / "out"
    run = _fwemu("run", str(LOOP), "--out", str(out), "--no-figures")  # python mode, progress lines on stderr
    line = ""
    while "t = " not in line:  # the first progress line: the simulation runs
        line = run.stderr.readline()
        assert line, "the run ended before its first progress line"
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=300)
    assert run.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    assert "loop interrupted at t = " in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["stop_kind"] == "interrupted"
    rows = (out / "trajectory.csv").read_text().splitlines()[1:]
    last = float(rows[-1].split(",")[0])
    assert 1.0 <= last < 12.0 and len(rows) >= 100


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_an_interrupt_stops_either_backend_at_its_next_step(mode, monkeypatch):
    """The interrupt flag set before the run: both backends stop at once, as ``interrupted``, with the start
    logged."""
    import fwemu_drake.run.fast.mode as fast_mode
    import fwemu_drake.run.python_mode as python_mode

    monkeypatch.setattr(python_mode, "interrupt_requested", lambda: True)
    monkeypatch.setattr(fast_mode, "interrupt_requested", lambda: True)
    with pytest.raises(SimulationStopped) as info:
        simulate(load_scenario(LOOP, overrides=[f"simulation_mode: {mode}"]))
    assert info.value.kind is StopKind.INTERRUPTED and info.value.time_s == 0.0
    assert info.value.result.metrics["status"] == "interrupted"
    assert len(info.value.result.log.t) >= 1


def test_the_resolved_scenario_reproduces_the_run_and_the_provenance_says_what_made_it(tmp_path, monkeypatch):
    """``fwemu run`` on a run folder's ``resolved_scenario.yaml`` flies the same run (camera error to 1e-12 m);
    ``run.json`` holds the scenario file, its text, every --set, the versions and the machine."""
    monkeypatch.chdir(tmp_path)
    overrides = ["--set", "{simulation_mode: fast, duration_s: 3.0}", "--set",
                 "multicopter: {initial_position_offset_m: [0.3, -0.2, 0.1]}"]
    assert main(["run", str(LOOP), "--out", "first", "--quiet", "--no-figures", *overrides]) == 0
    provenance = json.loads((tmp_path / "first" / "run.json").read_text())
    assert provenance["scenario_file"] == str(LOOP.resolve())
    assert provenance["scenario_text"] == LOOP.read_text()
    assert provenance["overrides"] == [overrides[1], overrides[3]]
    for key in ("fwemu_version", "python", "drake", "numpy", "machine", "command_line", "started", "run_id"):
        assert provenance[key], key
    head = subprocess.run(["git", "-C", str(LOOP.parent), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:  # the tests run in a checkout: the commit is on record (dirty or not)
        assert provenance["fwemu_git_commit"].split("-")[0] == head.stdout.strip()
    assert main(["run", "first/resolved_scenario.yaml", "--out", "second", "--quiet", "--no-figures"]) == 0
    first, second = (json.loads((tmp_path / name / "metrics.json").read_text()) for name in ("first", "second"))
    assert first["camera_position_error_max_m"] > 0.3  # the offset is in it
    assert abs(first["camera_position_error_max_m"] - second["camera_position_error_max_m"]) <= 1e-12
    assert abs(first["camera_position_error_rms_m"] - second["camera_position_error_rms_m"]) <= 1e-12
    assert (tmp_path / "first" / "resolved_scenario.yaml").read_text().splitlines()[2:] == \
        (tmp_path / "second" / "resolved_scenario.yaml").read_text().splitlines()[2:]


def test_a_folder_is_judged_by_its_marker_not_by_file_names(tmp_path, capsys):
    """A folder holding a ``metrics.json`` fwemu did not write (no marker) is refused and kept; in a run
    folder, a file its marker does not list is refused, whatever its name."""
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "metrics.json").write_text("{\"mine\": 1}\n")
    assert main(["run", str(LOOP), "--out", str(foreign), *FAST_SHORT]) == 2
    assert "holds files that fwemu did not write (metrics.json); it has no run marker" in capsys.readouterr().err
    assert (foreign / "metrics.json").read_text() == "{\"mine\": 1}\n"
    assert sorted(os.listdir(foreign)) == ["metrics.json"]
    out = tmp_path / "run"
    assert main(["run", str(LOOP), "--out", str(out), "--quiet", "--no-figures", *FAST_SHORT]) == 0
    (out / "tracking.png").write_text("not fwemu's")  # a name fwemu uses, but not a file this run wrote
    assert main(["run", str(LOOP), "--out", str(out), "--quiet", *FAST_SHORT]) == 2
    assert "holds files that fwemu did not write (tracking.png)" in capsys.readouterr().err
    assert (out / "tracking.png").read_text() == "not fwemu's"
    (out / "tracking.png").unlink()
    with (out / "trajectory.csv").open("a") as table:  # a file fwemu wrote, changed since
        table.write("# my note\n")
    assert main(["run", str(LOOP), "--out", str(out), "--quiet", *FAST_SHORT]) == 2
    assert "(trajectory.csv, changed since fwemu wrote it)" in capsys.readouterr().err
    (out / "trajectory.csv").unlink()
    (out / ".fwemu-part").symlink_to(tmp_path)  # fwemu's own name, but not what fwemu makes
    assert main(["run", str(LOOP), "--out", str(out), "--quiet", *FAST_SHORT]) == 2
    assert "holds files that fwemu did not write (.fwemu-part)" in capsys.readouterr().err
    assert (tmp_path / "run").is_dir()


def test_a_refused_command_leaves_no_folder_behind(tmp_path, capsys):
    """An --out that does not exist yet, refused after it was taken (a pilot entry beyond the aircraft's
    thrust, found when the scenario resolves): neither it nor the parents it needed remain."""
    out = tmp_path / "new" / "deeper"
    assert main(["run", str(LOOP), "--out", str(out), "--set", "pilot: [{time_s: 0.0, thrust_N: 1.0e7}]"]) == 2
    assert "'pilot[0].thrust_N': 1e+07 N is beyond the edge540's thrust range" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()
