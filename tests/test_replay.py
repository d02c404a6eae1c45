"""The 3-D replay: one self-contained HTML file that headless Chromium loads, whose animated nodes sit at the
logged poses at any slider time."""

import base64
import os
import re

import numpy as np
import pytest

from browser import chromium, probe_replay
from fwemu_drake import cli
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.viz.replay import REPLAY_NODES, write_replay
from fwemu_drake.viz.run_folder import load_logged_poses

BROWSER = chromium()
REQUIRED = bool(os.environ.get("FWEMU_REQUIRE_BROWSER"))


@pytest.fixture(scope="module")
def replay(loop_run_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "loop.html"
    return write_replay(loop_run_folder, out)


def test_the_replay_is_one_offline_file(replay):
    html = replay.read_text()
    assert html.startswith("<!DOCTYPE html>") or html.lstrip().lower().startswith("<html")
    assert "<title>fwemu replay:" in html
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)=", html)  # nothing loaded from elsewhere
    assert "/fwemu/multicopter/pose" not in html  # the scene is packed (msgpack), not readable text
    assert 1e6 < len(html) < 2e7


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None and not REQUIRED,
                    reason="no Chromium on this machine (.ci/run installs Debian's chromium; docs/cameras.md)")
@pytest.mark.parametrize("node", ["multicopter", "aircraft_camera"])
def test_headless_chromium_shows_the_logged_poses_at_two_slider_times(replay, loop_run_folder, tmp_path, node):
    """The node's world pose (under Meshcat's z-up root) at slider times 2.5 s and 9.0 s, both logged samples,
    equals the logged pose to 1e-6 m and 1e-6 (rotation entries)."""
    assert BROWSER is not None, "FWEMU_REQUIRE_BROWSER is set, but no Chromium was found"
    poses = load_logged_poses(loop_run_folder)
    times = [2.5, 9.0]
    found = probe_replay(BROWSER, replay, ["fwemu", node, "pose"], times, tmp_path)
    assert found["actions"] > 0 and found["duration"] == pytest.approx(poses.t[-1], abs=0.02)
    for time_s, result in zip(times, found["poses"]):
        root = np.array(result["root"]).reshape(4, 4).T  # three.js stores column-major
        X = np.linalg.solve(root, np.array(result["node"]).reshape(4, 4).T)
        row = int(poses.rows_at(np.array([time_s]))[0])
        assert poses.t[row] == pytest.approx(time_s, abs=1e-9)
        logged = poses.poses[node][row]
        assert X[:3, 3] == pytest.approx(logged[:3], abs=1e-6)
        assert X[:3, :3] == pytest.approx(rotation_matrix_from_quaternion(logged[3:]), abs=1e-6)


@pytest.mark.skipif(BROWSER is None and not REQUIRED,
                    reason="no Chromium on this machine (.ci/run installs Debian's chromium; docs/cameras.md)")
def test_the_replay_chases_the_aircraft_over_the_renders_world_with_a_readout(replay, loop_run_folder, tmp_path):
    """At two slider times the view's camera sits behind and above the aircraft (6 and 2 wingspans); the page
    holds the ground, the sky and the readout at the slider's time. The times fall on the readout's 25 Hz
    samples, where the view is the aircraft's there."""
    assert BROWSER is not None, "FWEMU_REQUIRE_BROWSER is set, but no Chromium was found"
    poses = load_logged_poses(loop_run_folder)
    times = [2.52, 9.0]
    found = probe_replay(BROWSER, replay, ["Cameras", "default", "rotated", "<object>"], times, tmp_path,
                         settle_ms=100.0)
    for time_s, result in zip(times, found["poses"]):
        root = np.array(result["root"]).reshape(4, 4).T
        camera = np.linalg.solve(root, np.array(result["node"]).reshape(4, 4).T)[:3, 3]
        aircraft = poses.poses["aircraft"][int(poses.rows_at(np.array([time_s]))[0]), :3]
        offset = camera - aircraft
        assert np.hypot(offset[0], offset[1]) == pytest.approx(6.0 * 7.4, rel=1e-3)
        assert offset[2] == pytest.approx(2.0 * 7.4, rel=1e-3)
    assert found["readout"].startswith("t 9.00 s") and "camera error" in found["readout"]  # at the last seek
    html = replay.read_text()
    # Meshcat's messages are inlined as base64: the world's meshes and their textures are among them.
    messages = [base64.b64decode(blob) for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)",
                                                              html)]
    for mesh in (b"usemtl ground", b"usemtl sky"):
        assert any(mesh in message and b"/9j/4" in message for message in messages), mesh  # a JPEG, in base64


def test_replay_command_and_refusals(loop_run_folder, tmp_path, capsys):
    assert len(REPLAY_NODES) == 5
    assert cli.main(["replay", str(tmp_path)]) == 2
    assert "trajectory.csv" in capsys.readouterr().err
    assert cli.main(["replay", str(loop_run_folder), "--out", str(tmp_path / "missing" / "r.html")]) == 2
    assert "--out" in capsys.readouterr().err
    assert cli.main(["replay", str(loop_run_folder), "--out", str(tmp_path)]) == 2
    assert cli.main(["replay", str(loop_run_folder), "--out", str(tmp_path / "r.html")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.html"]
