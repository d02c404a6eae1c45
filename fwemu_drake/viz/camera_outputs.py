"""The camera streams' files in a run's output folder, and their figure.

This module owns :func:`write_camera_outputs` (``fwemu render``), which
renders both streams from the run's ``trajectory.csv`` and writes:

- ``camera_frames.csv``: one row per frame (:data:`~fwemu_drake.viz.camera_streams.FRAME_COLUMNS`);
- ``cameras.mp4``: the aircraft's image, the gimbal camera's and their
  amplified luma difference side by side (H.264 through imageio-ffmpeg; an
  animated ``cameras.gif`` where imageio-ffmpeg is not installed);
- ``camera_agreement.png``: the least alike frame, and PSNR, landmark pixel
  error and pose errors against time;
- the streams' summaries, added to ``metrics.json``.

Like a run's own outputs, the files are written into a part folder inside
the output folder, then each replaces its predecessor; the textures the
renderer reads live there only while it is built. An earlier render's
files are replaced together, never mixed with this one's.
"""

import contextlib
import json
import math
import shutil
from collections.abc import Callable
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from PIL import Image  # Pillow comes with matplotlib

try:
    import imageio_ffmpeg
except ImportError:  # the video falls back to an animated GIF
    imageio_ffmpeg = None

from ..strict_yaml import ParameterError
from ..run.folders import RunFolder
from ..run.outputs import CAMERA_OUTPUT_FILES
from .camera_render import CameraRenderer, check_offscreen_rendering
from .camera_scene import CameraIntrinsics, camera_pose_matrices, scene_for_flight
from .camera_streams import DIFFERENCE_GAIN, FRAME_COLUMNS, CameraStreams, comparison_panel, render_camera_streams
from .image_metrics import PSNR_CAP_DB
from .run_folder import LoggedPoses, load_logged_poses

CAMERA_METRIC_PREFIXES = ("camera_image_", "camera_landmark", "camera_render_")
"""The ``metrics.json`` keys a render writes (and replaces): those starting with these."""


class _VideoWriter:
    """Writes the comparison panels as H.264 MP4 (imageio-ffmpeg), or as an animated GIF without it."""

    def __init__(self, folder: Path, fps: float, size: tuple[int, int]):
        self.fps, self.frames = fps, []
        if imageio_ffmpeg is not None:
            self.path = folder / "cameras.mp4"
            self._writer = imageio_ffmpeg.write_frames(str(self.path), size, fps=fps, codec="libx264",
                                                       pix_fmt_out="yuv420p", quality=8, macro_block_size=1,
                                                       ffmpeg_log_level="error")
            self._writer.send(None)
        else:
            self.path, self._writer = folder / "cameras.gif", None

    def add(self, panel: np.ndarray) -> None:
        if self._writer is not None:
            self._writer.send(np.ascontiguousarray(panel))
        else:
            self.frames.append(panel)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            return
        images = [Image.fromarray(frame) for frame in self.frames]
        images[0].save(self.path, save_all=True, append_images=images[1:], duration=round(1000.0 / self.fps), loop=0)


def camera_agreement_figure(streams: CameraStreams, worst_images: tuple[np.ndarray, np.ndarray]) -> Figure:
    """The least alike frame (aircraft, gimbal camera, ``DIFFERENCE_GAIN · |ΔY|``) over PSNR, landmark pixel error
    and the cameras' pose errors against time."""
    frames = streams.frames
    worst = int(np.argmin(frames["psnr_db"]))
    fig = plt.figure(figsize=(11, 7.2), layout="constrained")
    grid = fig.add_gridspec(2, 3, height_ratios=[1.0, 1.1], width_ratios=[1.0, 1.0, 1.0])
    panel = comparison_panel(*worst_images)
    width = worst_images[0].shape[1]
    titles = ("aircraft camera", "gimbal camera", f"|ΔY| × {DIFFERENCE_GAIN}")
    for k, title in enumerate(titles):
        axis = fig.add_subplot(grid[0, k])
        axis.imshow(panel[:, k * width:(k + 1) * width])
        axis.set_title(f"{title}, t = {frames['t'][worst]:.2f} s", fontsize=9)
        axis.set_axis_off()
    psnr = fig.add_subplot(grid[1, :2])
    psnr.plot(frames["t"], frames["psnr_db"], color="tab:blue", label="PSNR, luma (dB)")
    psnr.axhline(PSNR_CAP_DB, color="tab:blue", lw=0.6, ls=":", label=f"identical frames ({PSNR_CAP_DB:g} dB cap)")
    psnr.set_xlabel("t (s)")
    psnr.set_ylabel("PSNR (dB)")
    psnr.set_ylim(0.0, PSNR_CAP_DB + 5.0)
    landmarks = psnr.twinx()
    landmarks.semilogy(frames["t"], frames["landmark_pixel_error_max_px"], color="tab:red", marker=".", ms=3, lw=0.8,
                       label="landmark pixel error, max (px)")
    landmarks.axhline(1.0, color="tab:red", lw=0.6, ls="--", label="one pixel")
    landmarks.set_ylabel("landmark pixel error (px)")
    landmarks.set_ylim(1e-3, max(10.0, 2.0 * np.nanmax(np.append(frames["landmark_pixel_error_max_px"], 1.0))))
    handles = psnr.get_legend_handles_labels()[0] + landmarks.get_legend_handles_labels()[0]
    psnr.legend(handles, [h.get_label() for h in handles], fontsize=8, loc="lower right")
    pose = fig.add_subplot(grid[1, 2])
    pose.semilogy(frames["t"], np.maximum(frames["cam_pos_err_m"], 1e-12), label="position (m)")
    pose.semilogy(frames["t"], np.maximum(frames["cam_att_err_deg"], 1e-12), label="attitude (deg)")
    pose.set_xlabel("t (s)")
    pose.set_title("camera pose error", fontsize=9)
    pose.legend(fontsize=8)
    summary = streams.summary
    fig.suptitle(f"Both cameras' images, {summary['camera_image_width_px']}×{summary['camera_image_height_px']} px, "
                 f"{summary['camera_image_horizontal_fov_deg']:g}° field of view: one pixel is "
                 f"{summary['camera_image_pixel_angle_deg']:.3f}°", fontsize=10)
    return fig


def _json_ready(value):
    """``value`` with non-finite floats as None (JSON has no NaN or infinity)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_camera_outputs(results_dir: Path, intrinsics: CameraIntrinsics | None = None, *, every: int = 3,
                         seed: int = 0, video: bool = True, progress: Callable[[int, int], None] | None = None,
                         check_rendering: bool = True,
                         folder: RunFolder | None = None) -> tuple[CameraStreams, list[Path]]:
    """Renders both cameras of the run in ``results_dir`` and writes the files of the module.

    Args:
        results_dir: a run's output folder (it holds ``trajectory.csv``).
        intrinsics: both cameras' intrinsics (default: 320 × 240 px, 60°).
        every: the frame stride in logged samples.
        seed: the landmarks' and textures' seed.
        video: also write the side-by-side video.
        progress: called as ``progress(i, n)`` after each frame.
        check_rendering: first try a render in a child process (:func:`check_offscreen_rendering`); off for a
            caller that has just done so.
        folder: ``results_dir`` already held by the caller (``fwemu run --render``); held here otherwise.

    Raises:
        ParameterError: ``results_dir`` is not a run's folder (or holds files fwemu did not write), or
            ``every`` is not a positive integer.
        RenderingUnavailable: this machine cannot render offscreen.
    """
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ParameterError(f"argument --every: must be a positive number of samples, got {every!r}")
    results_dir = Path(results_dir)
    intrinsics = intrinsics or CameraIntrinsics()
    held = contextlib.nullcontext(folder) if folder is not None else RunFolder(
        results_dir, argument="the run folder", create=False)
    with held as folder:
        poses: LoggedPoses = load_logged_poses(results_dir)
        metrics_path = results_dir / "metrics.json"
        try:
            metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        except json.JSONDecodeError as error:
            raise ParameterError(f"{metrics_path}: not JSON ({error})") from None
        if check_rendering:
            check_offscreen_rendering()
        part = folder.part_folder()
        scene = scene_for_flight(poses.poses["aircraft_camera"],
                                 [poses.poses["gimbal_camera"][:, :3], poses.poses["multicopter"][:, :3]],
                                 intrinsics, seed=seed)
        textures = part / "textures"
        textures.mkdir()
        renderer = CameraRenderer(scene, intrinsics, textures)
        shutil.rmtree(textures)
        sample_period = float(np.median(np.diff(poses.t)))
        writer = _VideoWriter(part, 1.0 / (every * sample_period),
                              (3 * intrinsics.width_px, intrinsics.height_px)) if video else None

        def on_frame(i: int, n: int, rgb_aircraft: np.ndarray, rgb_gimbal: np.ndarray) -> None:
            if writer is not None:
                writer.add(comparison_panel(rgb_aircraft, rgb_gimbal))
            if progress is not None:
                progress(i, n)

        streams = render_camera_streams(poses, scene, renderer, every=every, on_frame=on_frame)
        if writer is not None:
            writer.close()
        worst_row = every * int(np.argmin(streams.frames["psnr_db"]))  # frame i is logged sample every · i
        worst_images = tuple(renderer.render(*_pose(poses, name, worst_row))[0]
                             for name in ("aircraft_camera", "gimbal_camera"))
        names = ["camera_frames.csv", "camera_agreement.png", "metrics.json"]
        table = np.column_stack([streams.frames[c] for c in FRAME_COLUMNS])
        np.savetxt(part / "camera_frames.csv", table, delimiter=",", header=",".join(FRAME_COLUMNS), comments="",
                   fmt="%.10g")
        figure = camera_agreement_figure(streams, worst_images)
        figure.savefig(part / "camera_agreement.png", dpi=110)
        plt.close(figure)
        kept = {k: v for k, v in metrics.items() if not k.startswith(CAMERA_METRIC_PREFIXES)}
        kept.update({k: _json_ready(v) for k, v in streams.summary.items()})
        (part / "metrics.json").write_text(json.dumps(kept, indent=2) + "\n")
        if writer is not None:
            names.append(writer.path.name)
        return streams, folder.publish(names, CAMERA_OUTPUT_FILES)


def _pose(poses: LoggedPoses, name: str, row: int) -> tuple[np.ndarray, np.ndarray]:
    """One logged camera pose: position (m, W) and ``R_WC``."""
    positions, rotations = camera_pose_matrices(poses.poses[name][row:row + 1])
    return positions[0], rotations[0]
