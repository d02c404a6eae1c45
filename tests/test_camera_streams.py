"""Both cameras' rendered streams: the exact loop's images agree to the renderer's precision, an initial offset
shows in pixels, and `fwemu render` writes its files (and refuses bad input) as documented."""

import json
import math

import imageio_ffmpeg
import numpy as np
import pytest

from conftest import LOOP, copy_run_files, restamp_run_files, run_files
from fwemu_drake import cli
from fwemu_drake.run.metrics import TIMING_FIELDS
from fwemu_drake.run.simulate import run_scenario
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.viz import camera_outputs
from fwemu_drake.viz.camera_render import RenderingUnavailable
from fwemu_drake.viz.camera_scene import LANDMARK_CLEARANCE_M, CameraIntrinsics, scene_for_flight
from fwemu_drake.viz.camera_streams import FRAME_COLUMNS
from fwemu_drake.viz.run_folder import load_logged_poses

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rendered_loop(loop_run_folder, tmp_path_factory, offscreen_rendering):
    """The shipped loop at 320 × 240, a frame every 60 samples (21 frames over the whole loop)."""
    folder = tmp_path_factory.mktemp("rendered_loop")
    copy_run_files(loop_run_folder, folder, "trajectory.csv", "metrics.json")
    streams, paths = camera_outputs.write_camera_outputs(folder, every=60)
    return folder, streams, paths


def test_the_exact_loop_streams_agree_to_the_renderers_precision(rendered_loop):
    """The paper's claim at ~1e-7 m: ≥ 99.9 % of pixels within one grey level on every frame, PSNR median ≥ 50 dB
    and min ≥ 40 dB, landmark centroids within 0.1 px of the exact projections in both streams."""
    _, streams, _ = rendered_loop
    frames, m = streams.frames, streams.summary
    assert m["camera_image_frames"] == 21
    assert np.max(frames["cam_pos_err_m"]) < 1e-6
    assert np.all(frames["within_one_grey_level"] >= 0.999)
    assert m["camera_image_psnr_median_db"] >= 50.0 and m["camera_image_psnr_min_db"] >= 40.0
    assert m["camera_image_ssim_min"] > 0.9999
    assert m["camera_image_control_render_identical"] is True
    assert np.all(frames["landmarks_compared"] >= 1)  # every frame, even the inverted top, sees landmarks
    assert m["camera_landmark_comparisons"] >= 40
    assert m["camera_landmark_detection_error_max_px"] <= 0.1
    assert m["camera_landmark_pixel_error_max_px"] <= 0.1


def test_render_files_metrics_and_video(rendered_loop):
    folder, streams, paths = rendered_loop
    assert sorted(p.name for p in paths) == ["camera_agreement.png", "camera_frames.csv", "cameras.mp4",
                                             "metrics.json"]
    assert not (folder / ".fwemu-part").exists()
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["camera_position_error_max_m"] < 1e-6  # the run's own metrics stay
    for key in ("camera_image_psnr_min_db", "camera_image_psnr_median_db", "camera_image_ssim_min",
                "camera_landmark_pixel_error_max_px", "camera_render_time_per_frame_s"):
        assert isinstance(metrics[key], float) and math.isfinite(metrics[key]), key
    table = np.genfromtxt(folder / "camera_frames.csv", delimiter=",", names=True)
    assert list(table.dtype.names) == list(FRAME_COLUMNS) and len(table) == 21
    assert table["psnr_db"] == pytest.approx(streams.frames["psnr_db"])
    reader = imageio_ffmpeg.read_frames(str(folder / "cameras.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (960, 240)
    assert sum(1 for _ in reader) == 21


def test_landmarks_keep_clear_of_the_path_and_lie_within_100_m(loop_run_folder):
    poses = load_logged_poses(loop_run_folder)
    scene = scene_for_flight(poses.poses["aircraft_camera"], [poses.poses["multicopter"][:, :3]], CameraIntrinsics())
    path = poses.poses["aircraft_camera"][:, :3]
    assert len(scene.landmarks) == 24
    for landmark in scene.landmarks:
        distance = np.min(np.linalg.norm(path - landmark.position_m, axis=1))
        assert LANDMARK_CLEARANCE_M <= distance <= 100.0
        assert landmark.position_m[2] >= landmark.radius_m + 2.0
    again = scene_for_flight(poses.poses["aircraft_camera"], [poses.poses["multicopter"][:, :3]], CameraIntrinsics())
    assert all(np.array_equal(a.position_m, b.position_m) for a, b in zip(scene.landmarks, again.landmarks))


def test_an_initial_offset_shows_in_the_first_frames(tmp_path, offscreen_rendering):
    """0.5 m off the reference at t = 0, across the optical axis: the first frame's landmarks are ≥ 1 px from where
    the aircraft's camera sees them (0.5 m moves a point at 30–90 m by 1.5–4.6 px) and the PSNR is below 35 dB;
    the error falls as the controller converges."""
    scenario = load_scenario(LOOP, overrides=["{duration_s: 1.5, multicopter: {initial_position_offset_m: [0, 0.5, 0]}}"])
    run_scenario(resolve(scenario), tmp_path, progress=False, figures=False)
    streams, _ = camera_outputs.write_camera_outputs(tmp_path, every=15, video=False)
    frames = streams.frames
    assert frames["cam_pos_err_m"][0] == pytest.approx(0.5, abs=1e-6)
    assert frames["landmark_pixel_error_max_px"][0] >= 1.0
    assert frames["psnr_db"][0] < 35.0
    assert frames["landmark_pixel_error_max_px"][-1] < frames["landmark_pixel_error_max_px"][0]
    assert not (tmp_path / "cameras.mp4").exists()


def test_render_refuses_bad_input_by_name(tmp_path, loop_run_folder, capsys):
    assert cli.main(["render", str(tmp_path / "missing")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert cli.main(["render", str(tmp_path)]) == 2
    assert "trajectory.csv" in capsys.readouterr().err
    copy_run_files(loop_run_folder, tmp_path, "trajectory.csv")
    for argument, value in (("--width", "0"), ("--supersample", "0"), ("--fov", "200"), ("--every", "0")):
        assert cli.main(["render", str(tmp_path), argument, value]) == 2
        assert argument in capsys.readouterr().err
    lines = (tmp_path / "trajectory.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[3].split(",")
    row[header.index("cam_qw")] = "5"
    (tmp_path / "trajectory.csv").write_text("\n".join([lines[0], *lines[1:3], ",".join(row)]) + "\n")
    restamp_run_files(tmp_path)
    assert cli.main(["render", str(tmp_path)]) == 2
    assert "row 4: the gimbal_camera quaternion (cam_qw, cam_qx, cam_qy, cam_qz) has norm" in capsys.readouterr().err
    (tmp_path / "trajectory.csv").write_text(lines[0].replace("ref_qw", "ref_qq") + "\n" + lines[1] + "\n")
    restamp_run_files(tmp_path)
    assert cli.main(["render", str(tmp_path)]) == 2
    assert "ref_qw" in capsys.readouterr().err
    assert run_files(tmp_path) == ["trajectory.csv"]  # nothing written


def test_no_offscreen_rendering_is_a_clear_error(tmp_path, loop_run_folder, monkeypatch, capsys):
    copy_run_files(loop_run_folder, tmp_path, "trajectory.csv")

    def unavailable(*_, **__):
        raise RenderingUnavailable("Drake's RenderEngineVtk cannot render offscreen on this machine (test)")

    monkeypatch.setattr(camera_outputs, "check_offscreen_rendering", unavailable)
    assert cli.main(["render", str(tmp_path)]) == 5
    assert "cannot render offscreen" in capsys.readouterr().err
    assert run_files(tmp_path) == ["trajectory.csv"]


def test_without_imageio_ffmpeg_the_video_is_an_animated_gif(tmp_path, loop_run_folder, monkeypatch,
                                                             offscreen_rendering):
    copy_run_files(loop_run_folder, tmp_path, "trajectory.csv")
    monkeypatch.setattr(camera_outputs, "imageio_ffmpeg", None)
    _, paths = camera_outputs.write_camera_outputs(tmp_path, every=300)
    assert (tmp_path / "cameras.gif").is_file() and not (tmp_path / "cameras.mp4").exists()
    from PIL import Image

    with Image.open(tmp_path / "cameras.gif") as gif:
        assert gif.size == (960, 240) and gif.n_frames == 5


def test_render_and_replay_refuse_a_folder_holding_files_fwemu_did_not_write(tmp_path, loop_run_folder, capsys):
    copy_run_files(loop_run_folder, tmp_path, "trajectory.csv")
    (tmp_path / "notes.txt").write_text("mine\n")
    for command in ("render", "replay"):
        assert cli.main([command, str(tmp_path)]) == 2
        assert "notes.txt" in capsys.readouterr().err
    assert run_files(tmp_path) == ["notes.txt", "trajectory.csv"]


def test_run_with_replay_and_render_then_without(tmp_path, offscreen_rendering, capsys):
    """`fwemu run --replay --render` writes the replay and the streams' files with the run's; running the same
    folder again without them removes them, so the folder never mixes two runs."""
    out = tmp_path / "run"
    base = ["run", str(LOOP), "--out", str(out), "--quiet", "--no-figures", "--set", "{duration_s: 0.5}"]
    assert cli.main([*base, "--replay", "--render", "--every", "25", "--no-video"]) == 0
    assert run_files(out) == ["camera_agreement.png", "camera_frames.csv", "metrics.json", "replay.html",
                              "resolved_scenario.yaml", "run.json", "trajectory.csv"]
    assert json.loads((out / "metrics.json").read_text())["camera_image_frames"] == 3
    assert cli.main([*base, "--render", "--width", "-3"]) == 2
    assert "argument --width" in capsys.readouterr().err
    assert (out / "replay.html").exists()  # refused before the run: nothing changed
    assert cli.main(base) == 0
    assert run_files(out) == ["metrics.json", "resolved_scenario.yaml", "run.json", "trajectory.csv"]
    assert "camera_image_frames" not in json.loads((out / "metrics.json").read_text())


def test_a_render_is_deterministic(tmp_path, loop_run_folder, offscreen_rendering):
    """The same log rendered twice gives the same per-frame table and the same metrics, apart from the timing
    field."""
    tables, summaries = [], []
    for name in ("first", "second"):
        folder = tmp_path / name
        copy_run_files(loop_run_folder, folder, "trajectory.csv")
        streams, _ = camera_outputs.write_camera_outputs(folder, every=200, video=False)
        tables.append((folder / "camera_frames.csv").read_text())
        summaries.append({k: v for k, v in streams.summary.items() if k not in TIMING_FIELDS})
    assert tables[0] == tables[1] and summaries[0] == summaries[1]
