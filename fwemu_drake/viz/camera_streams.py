"""Both cameras' image streams, rendered from a run's log and compared frame by frame.

This module owns :func:`render_camera_streams` (the per-frame comparison
table and its summaries), :data:`FRAME_COLUMNS` (the columns of
``camera_frames.csv``) and the side-by-side video. Each frame renders the
scene (:mod:`~fwemu_drake.viz.camera_scene`) from the aircraft's camera and
from the gimbal camera at identical intrinsics, and compares:

- the images: PSNR and SSIM on BT.601 luma, the fraction of pixels whose
  luma differs by at most one grey level, and the largest difference;
- the landmarks: each stream's detected centroids against the exact
  projection from that stream's own pose (the detection error), and the
  gimbal stream's against the aircraft camera's projection (the emulation's
  pixel error: where the multicopter's camera sees a landmark, against
  where the aircraft's camera sees it).

A landmark counts in a frame when its exact image lies wholly inside both
images, at least :data:`LANDMARK_MARGIN_PX` from the border, and no nearer
landmark's image box overlaps it. Rendering runs after the simulation,
from the logged poses.
"""

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from .camera_render import CameraRenderer
from .camera_scene import R_CD, CameraIntrinsics, CameraScene, camera_pose_matrices
from .image_metrics import coverage_centroids, luminance, psnr_db, sphere_image_ellipse, ssim
from .run_folder import LoggedPoses

LANDMARK_MARGIN_PX = 2.0
DIFFERENCE_GAIN = 8
"""The video's difference panel shows ``DIFFERENCE_GAIN · |ΔY|`` (grey levels, clipped at 255)."""
FRAME_COLUMNS = ("t", "cam_pos_err_m", "cam_att_err_deg", "psnr_db", "ssim", "within_one_grey_level",
                 "grey_level_difference_max", "landmarks_compared", "landmark_pixel_error_max_px",
                 "landmark_detection_error_aircraft_max_px", "landmark_detection_error_gimbal_max_px")
"""Columns of ``camera_frames.csv``: time (s), the cameras' pose errors (m, deg), PSNR (dB, luma, capped),
SSIM, the fraction of pixels within one grey level, the largest luma difference (grey levels), the landmarks
compared, and the landmark errors (px; NaN when no landmark was compared)."""


@dataclasses.dataclass
class CameraStreams:
    """The comparison of both streams.

    Attributes:
        frames: :data:`FRAME_COLUMNS` → per-frame values, shape (n,).
        summary: the ``camera_image_*``, ``camera_landmark_*`` and ``camera_render_*`` metrics.
    """

    frames: dict[str, np.ndarray]
    summary: dict


def _landmark_images(scene: CameraScene, position: np.ndarray, R_WC: np.ndarray,
                     intrinsics: CameraIntrinsics) -> dict[int, tuple[np.ndarray, float, np.ndarray, float]]:
    """The exact images of the landmarks wholly in front of the camera at one pose: label → (centre (px),
    area (px²), half-extents (px), distance (m))."""
    R_WD = R_WC @ R_CD
    images = {}
    for landmark in scene.landmarks:
        centre_D = R_WD.T @ (landmark.position_m - position)
        ellipse = sphere_image_ellipse(centre_D, landmark.radius_m, intrinsics.focal_px,
                                       intrinsics.principal_point_px)
        if ellipse is not None:
            images[landmark.label] = (*ellipse, float(np.linalg.norm(centre_D)))
    return images


def _compared_landmarks(scene: CameraScene, position: np.ndarray, R_WC: np.ndarray,
                        intrinsics: CameraIntrinsics) -> dict:
    """The landmarks to compare from one pose: their whole image in the frame, inside
    :data:`LANDMARK_MARGIN_PX`, and no nearer landmark's image box (in the frame or not) overlapping theirs."""
    in_front = _landmark_images(scene, position, R_WC, intrinsics)
    size = np.array([intrinsics.width_px, intrinsics.height_px], dtype=float)
    return {label: image for label, image in in_front.items()
            if np.all(image[0] - image[2] >= LANDMARK_MARGIN_PX)
            and np.all(image[0] + image[2] <= size - LANDMARK_MARGIN_PX)
            and not any(other != label and other_image[3] < image[3]
                        and np.all(np.abs(other_image[0] - image[0]) <= other_image[2] + image[2] + 1.0)
                        for other, other_image in in_front.items())}


def render_camera_streams(poses: LoggedPoses, scene: CameraScene, renderer: CameraRenderer, *, every: int = 3,
                          on_frame: Callable[[int, int, np.ndarray, np.ndarray], None] | None = None) -> CameraStreams:
    """Renders both cameras at every ``every``-th logged sample and compares them (see the module).

    Args:
        poses: the run's logged poses.
        scene: the scene ``renderer`` holds.
        renderer: the renderer (its intrinsics serve both cameras).
        every: the frame stride in logged samples (3: 33 frames a second from the 100 Hz log).
        on_frame: called as ``on_frame(i, n, aircraft_rgb, gimbal_rgb)`` after frame i of n.
    """
    intrinsics = renderer.intrinsics
    rows = np.arange(0, len(poses.t), every)
    aircraft_p, aircraft_R = camera_pose_matrices(poses.poses["aircraft_camera"])
    gimbal_p, gimbal_R = camera_pose_matrices(poses.poses["gimbal_camera"])
    frames = {name: np.full(len(rows), np.nan) for name in FRAME_COLUMNS}
    control_first, _ = renderer.render(aircraft_p[0], aircraft_R[0])
    started = time.perf_counter()
    for i, row in enumerate(rows):
        rgb_a, labels_a = renderer.render(aircraft_p[row], aircraft_R[row])
        rgb_g, labels_g = renderer.render(gimbal_p[row], gimbal_R[row])
        luma_a, luma_g = luminance(rgb_a), luminance(rgb_g)
        difference = np.abs(luma_a - luma_g)
        exact_a = _compared_landmarks(scene, aircraft_p[row], aircraft_R[row], intrinsics)
        exact_g = _compared_landmarks(scene, gimbal_p[row], gimbal_R[row], intrinsics)
        kept = exact_a.keys() & exact_g.keys()
        found_a = coverage_centroids(labels_a, intrinsics.label_supersample, sorted(kept))
        found_g = coverage_centroids(labels_g, intrinsics.label_supersample, sorted(kept))
        compared = sorted(kept & found_a.keys() & found_g.keys())
        frames["t"][i] = poses.t[row]
        frames["cam_pos_err_m"][i] = poses.camera_position_error_m[row]
        frames["cam_att_err_deg"][i] = poses.camera_attitude_error_deg[row]
        frames["psnr_db"][i] = psnr_db(luma_a, luma_g)
        frames["ssim"][i] = ssim(luma_a, luma_g)
        frames["within_one_grey_level"][i] = float(np.mean(difference <= 1.0))
        frames["grey_level_difference_max"][i] = float(difference.max())
        frames["landmarks_compared"][i] = len(compared)
        if compared:
            frames["landmark_pixel_error_max_px"][i] = max(
                np.linalg.norm(found_g[k][0] - exact_a[k][0]) for k in compared)
            frames["landmark_detection_error_aircraft_max_px"][i] = max(
                np.linalg.norm(found_a[k][0] - exact_a[k][0]) for k in compared)
            frames["landmark_detection_error_gimbal_max_px"][i] = max(
                np.linalg.norm(found_g[k][0] - exact_g[k][0]) for k in compared)
        if on_frame is not None:
            on_frame(i, len(rows), rgb_a, rgb_g)
    elapsed = time.perf_counter() - started
    control_again, _ = renderer.render(aircraft_p[0], aircraft_R[0])
    return CameraStreams(frames=frames, summary=_summary(frames, intrinsics, every, elapsed,
                                                         bool(np.array_equal(control_first, control_again)),
                                                         len(scene.landmarks)))


def _nan_max(values: np.ndarray) -> float | None:
    return None if np.all(np.isnan(values)) else float(np.nanmax(values))


def _summary(frames: dict, intrinsics: CameraIntrinsics, every: int, elapsed_s: float, control_identical: bool,
             landmark_count: int) -> dict:
    """The streams' summary metrics (JSON-ready: None where nothing was compared)."""
    n = len(frames["t"])
    detection = np.fmax(frames["landmark_detection_error_aircraft_max_px"],
                        frames["landmark_detection_error_gimbal_max_px"])
    return {
        "camera_image_frames": n,
        "camera_image_frame_stride_samples": every,
        "camera_image_width_px": intrinsics.width_px,
        "camera_image_height_px": intrinsics.height_px,
        "camera_image_horizontal_fov_deg": intrinsics.horizontal_fov_deg,
        "camera_image_supersample": intrinsics.supersample,
        "camera_image_label_supersample": intrinsics.label_supersample,
        "camera_image_pixel_angle_deg": intrinsics.pixel_angle_deg(),
        "camera_image_psnr_min_db": float(np.min(frames["psnr_db"])),
        "camera_image_psnr_median_db": float(np.median(frames["psnr_db"])),
        "camera_image_ssim_min": float(np.min(frames["ssim"])),
        "camera_image_within_one_grey_level_min": float(np.min(frames["within_one_grey_level"])),
        "camera_image_grey_level_difference_max": float(np.max(frames["grey_level_difference_max"])),
        "camera_image_control_render_identical": control_identical,
        "camera_landmarks": landmark_count,
        "camera_landmark_comparisons": int(np.sum(frames["landmarks_compared"])),
        "camera_landmark_pixel_error_max_px": _nan_max(frames["landmark_pixel_error_max_px"]),
        "camera_landmark_detection_error_max_px": _nan_max(detection),
        "camera_render_time_per_frame_s": elapsed_s / max(n, 1),
    }


def comparison_panel(rgb_aircraft: np.ndarray, rgb_gimbal: np.ndarray) -> np.ndarray:
    """One video frame: the aircraft's image, the gimbal camera's, and ``DIFFERENCE_GAIN · |ΔY|`` in grey, side by
    side (uint8, ``(h, 3w, 3)``)."""
    difference = np.clip(DIFFERENCE_GAIN * np.abs(luminance(rgb_aircraft) - luminance(rgb_gimbal)), 0, 255)
    grey = np.repeat(difference.astype(np.uint8)[:, :, None], 3, axis=2)
    return np.concatenate([rgb_aircraft, rgb_gimbal, grey], axis=1)
