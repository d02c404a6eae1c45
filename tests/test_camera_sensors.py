"""Both cameras inside the emulation's Diagram: RgbdSensors posed by the emulation see what the offline renderer
renders at the same pose, and the example tracker agrees between the two streams on the exact loop."""

import json

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

import fwemu_drake
from conftest import ROOT
from fwemu_drake.layouts import CAMERA_POSITION, CAMERA_QUATERNION, REF_POSITION, REF_QUATERNION
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.diagram import build_emulation_diagram, start_random_sources
from fwemu_drake.viz.camera_render import CameraRenderer
from fwemu_drake.viz.camera_scene import CameraIntrinsics
from fwemu_drake.viz.camera_sensors import SENSOR_NAMES, add_camera_sensors, scene_before_the_run
from fwemu_drake.viz.landmark_tracker import TRACK_SIZE, TRACKED_COLOURS, LandmarkTracker, track_landmarks

INTRINSICS = CameraIntrinsics(supersample=1)


@pytest.fixture(scope="module")
def loop_with_cameras(tmp_path_factory, offscreen_rendering):
    """The loop's first 6 s in python mode with both cameras at 10 Hz and a tracker on each, logged."""
    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(ROOT / "scenarios" / "loop.yaml",
                                                             overrides=["duration_s: 6.0"]))
    scene = scene_before_the_run(resolved, INTRINSICS)
    added = {}

    def extend(builder, blocks):
        cameras = add_camera_sensors(builder, scene, INTRINSICS, tmp_path_factory.mktemp("textures"),
                                     blocks["reference_extractor"].get_reference_output_port(),
                                     blocks["multicopter"].get_camera_pose_output_port(), rate_hz=10.0)
        added["cameras"] = cameras
        ports = {}
        for name in SENSOR_NAMES:
            tracker = builder.AddNamedSystem(f"{name}_tracker", LandmarkTracker())
            builder.Connect(cameras.color_image_port(name), tracker.get_color_image_input_port())
            ports[f"{name}_tracks"] = tracker.get_tracks_output_port()
        return ports

    emulation = build_emulation_diagram(resolved, extend=extend)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
    start_random_sources(emulation, simulator.get_mutable_context())
    simulator.AdvanceTo(resolved.scenario.duration_s)
    context = simulator.get_context()
    logs = {name: sink.FindLog(context) for name, sink in emulation.loggers.items()}
    return resolved, scene, emulation, added["cameras"], context, logs


def test_an_in_loop_image_equals_the_offline_render_at_the_same_pose(loop_with_cameras, tmp_path):
    resolved, scene, emulation, cameras, context, logs = loop_with_cameras
    # The sensors hold the image sampled at 5.9 s (the sample at 6.0 s is the next step's).
    sample_s = 5.9
    row = int(np.argmin(np.abs(logs["reference"].sample_times() - sample_s)))
    assert logs["reference"].sample_times()[row] == pytest.approx(sample_s, abs=1e-12)
    renderer = CameraRenderer(scene, INTRINSICS, tmp_path)
    poses = {"aircraft_camera": logs["reference"].data()[:, row][np.r_[REF_POSITION, REF_QUATERNION]],  # as [p, q]
             "gimbal_camera": logs["camera_pose"].data()[:, row][np.r_[CAMERA_POSITION, CAMERA_QUATERNION]]}
    for name in SENSOR_NAMES:
        port = cameras.color_image_port(name)
        in_loop = port.Eval(port.get_system().GetMyContextFromRoot(context)).data[:, :, :3]
        pose = poses[name]
        quaternion = pose[CAMERA_QUATERNION] / np.linalg.norm(pose[CAMERA_QUATERNION])
        offline = renderer.render_colour(pose[CAMERA_POSITION], rotation_matrix_from_quaternion(quaternion))
        assert in_loop.shape == offline.shape == (INTRINSICS.height_px, INTRINSICS.width_px, 3)
        difference = np.abs(in_loop.astype(int) - offline.astype(int))
        assert difference.max() <= 1, (name, difference.max())
        assert np.mean(difference == 0) >= 0.999


def test_the_tracker_agrees_between_the_two_streams_on_the_exact_loop(loop_with_cameras):
    resolved, scene, emulation, cameras, context, logs = loop_with_cameras
    aircraft = logs["aircraft_camera_tracks"].data().reshape(len(TRACKED_COLOURS), TRACK_SIZE, -1)
    gimbal = logs["gimbal_camera_tracks"].data().reshape(len(TRACKED_COLOURS), TRACK_SIZE, -1)
    both = (aircraft[:, 2] > 20) & (gimbal[:, 2] > 20)  # a colour seen by both, on at least 20 pixels
    assert np.count_nonzero(both) >= 50  # the loop shows the landmarks through most of its first 6 s
    agreement = np.abs(aircraft[:, :2] - gimbal[:, :2]).transpose(0, 2, 1)[both]  # (seen, [u, v]) px
    assert agreement.max() <= 0.1, agreement.max()
    assert np.all(np.abs(aircraft[:, 2] - gimbal[:, 2]) <= 0.02 * np.maximum(aircraft[:, 2], 1.0) + 2)


def test_the_tracker_finds_a_drawn_landmark_to_a_tenth_of_a_pixel():
    image = np.zeros((240, 320, 3), dtype=np.uint8)
    image[..., :] = (110, 150, 230)  # the sky's blue, unsaturated enough to be left out
    rows, columns = np.mgrid[0:240, 0:320]
    disc = (columns + 0.5 - 100.25) ** 2 + (rows + 0.5 - 60.75) ** 2 <= 8.0 ** 2
    image[disc] = (229, 26, 26)  # the red landmark
    tracks = track_landmarks(image).reshape(len(TRACKED_COLOURS), TRACK_SIZE)
    red = TRACKED_COLOURS.index((0.9, 0.1, 0.1))
    assert tracks[red, 0] == pytest.approx(100.25, abs=0.1) and tracks[red, 1] == pytest.approx(60.75, abs=0.1)
    assert tracks[red, 2] == np.count_nonzero(disc)
    assert np.all(np.delete(tracks, red, axis=0)[:, 2] == 0)


def test_fwemu_run_with_the_cameras_in_the_loop(tmp_path, offscreen_rendering, capsys):
    from fwemu_drake.cli import main

    out = tmp_path / "run"
    loop = str(ROOT / "scenarios" / "loop.yaml")
    assert main(["run", loop, "--set", "duration_s: 1.5", "--cameras-in-loop", "--out", str(out), "--quiet",
                 "--no-figures"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())["in_loop_cameras"]
    assert metrics["images"] == 16 and metrics["tracks_compared"] > 0 and metrics["tracker_agreement_max_px"] <= 0.1
    table = np.loadtxt(out / "in_loop_tracks.csv", delimiter=",", skiprows=1)
    assert table.shape == (16, 1 + 2 * len(TRACKED_COLOURS) * TRACK_SIZE)
    assert table[:, 0] == pytest.approx(np.arange(16) * 0.1, abs=1e-9)
    for arguments, named in ((["--set", "simulation_mode: fast"], "python mode"), (["--camera-rate", "0"],
                                                                                     "--camera-rate")):
        assert main(["run", loop, "--cameras-in-loop", "--out", str(tmp_path / "refused"), *arguments]) == 2
        assert named in capsys.readouterr().err


def test_a_live_session_carries_the_cameras_and_the_tracker_in_its_diagram(tmp_path, offscreen_rendering):
    from fwemu_drake.live.session import LiveSession, SessionOptions
    from fwemu_drake.viz.camera_sensors import TRACKS, tracker_extension

    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(ROOT / "scenarios" / "live" / "aerosonde.yaml",
                                                             overrides=["duration_s: 1.0"]))
    scene = scene_before_the_run(resolved, INTRINSICS)
    session = LiveSession(resolved, lambda t, x_A: resolved.pilot_input_at(0.0), SessionOptions(realtime_rate=0.0),
                          extend=tracker_extension(scene, INTRINSICS, tmp_path, rate_hz=10.0))
    record = session.run(lambda: [])
    signals = record.flight.result.log.signals
    aircraft, gimbal = (signals[TRACKS[name]].reshape(len(TRACKED_COLOURS), TRACK_SIZE, -1) for name in SENSOR_NAMES)
    both = (aircraft[:, 2] > 20) & (gimbal[:, 2] > 20)
    assert np.any(both)  # the landmarks ahead of the start are in view
    assert np.abs(aircraft[:, :2] - gimbal[:, :2]).transpose(0, 2, 1)[both].max() <= 0.1
