"""The image comparisons against derived values: PSNR, SSIM, the exact sphere image, sub-pixel centroids, and
the camera frame's convention in a real render."""

import math

import numpy as np
import pytest

from fwemu_drake.models.params import ParameterError
from fwemu_drake.viz.camera_render import CameraRenderer
from fwemu_drake.viz.camera_scene import CameraIntrinsics, CameraScene, Landmark
from fwemu_drake.viz.image_metrics import (
    PSNR_CAP_DB,
    coverage_centroids,
    luminance,
    psnr_db,
    sphere_image_ellipse,
    ssim,
)


def test_luminance_is_bt601_in_grey_levels():
    rgb = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]], dtype=np.uint8)
    assert luminance(rgb).tolist() == [[76.0, 150.0, 29.0, 255.0]]


def test_psnr_of_a_known_error_and_the_cap_for_identical_images():
    a = np.full((10, 10), 100.0)
    b = a.copy()
    b[0, 0] += 10.0  # MSE = 100 / 100 = 1
    assert psnr_db(a, b) == pytest.approx(20 * math.log10(255.0), abs=1e-12)
    assert psnr_db(a, a) == PSNR_CAP_DB
    # One grey level on one pixel of a 4K frame stays below the cap.
    assert 10 * math.log10(255.0 ** 2 * 3840 * 2160) < PSNR_CAP_DB


def test_ssim_of_identical_images_and_of_a_brightness_offset():
    rng = np.random.default_rng(3)
    a = rng.uniform(50, 200, (40, 50))
    assert ssim(a, a) == pytest.approx(1.0, abs=1e-12)
    # A constant offset c leaves variances and covariance unchanged: only the luminance term remains,
    # (2 μ (μ + c) + C1) / (μ² + (μ + c)² + C1), with μ the windowed mean.
    constant = np.full((30, 30), 100.0)
    c1 = (0.01 * 255) ** 2
    expected = (2 * 100 * 120 + c1) / (100 ** 2 + 120 ** 2 + c1)
    assert ssim(constant, constant + 20.0) == pytest.approx(expected, rel=1e-12)
    # Negating the structure about the mean: with equal means and variances the index is
    # (σ² (−2) + C2) / (2σ² + C2) per window, which is negative for any noticeable contrast.
    assert ssim(a, 2 * a.mean() - a) < 0
    with pytest.raises(ValueError, match="11 px"):
        ssim(np.zeros((5, 5)), np.zeros((5, 5)))


def test_sphere_image_is_the_exact_cone_section():
    """The ellipse's centre, area and extents against a dense sampling of the rays that hit the sphere."""
    focal, principal = 300.0, (160.0, 120.0)
    centre_D, radius = np.array([6.0, -3.0, 20.0]), 2.5
    centre, area, half = sphere_image_ellipse(centre_D, radius, focal, principal)
    guess = np.array(principal) + focal * centre_D[:2] / centre_D[2]
    u, v = np.meshgrid(np.arange(guess[0] - 60, guess[0] + 60, 0.05) + 0.025,
                       np.arange(guess[1] - 60, guess[1] + 60, 0.05) + 0.025)
    rays = np.stack([(u - principal[0]) / focal, (v - principal[1]) / focal, np.ones_like(u)], axis=-1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    along = rays @ centre_D
    hit = along ** 2 - (centre_D @ centre_D - radius ** 2) >= 0
    assert area == pytest.approx(hit.sum() * 0.05 ** 2, rel=2e-3)
    assert centre == pytest.approx([u[hit].mean(), v[hit].mean()], abs=5e-3)
    assert half == pytest.approx([np.ptp(u[hit]) / 2, np.ptp(v[hit]) / 2], abs=0.05)
    assert not hit[0].any() and not hit[-1].any() and not hit[:, 0].any() and not hit[:, -1].any()
    assert np.linalg.norm(centre - guess) > 0.1  # off the axis, the sphere's centre does not project to it
    assert sphere_image_ellipse(np.array([0.0, 0.0, -20.0]), 1.0, focal, principal) is None
    assert sphere_image_ellipse(np.array([0.0, 0.0, 0.5]), 1.0, focal, principal) is None


def test_coverage_centroid_of_a_supersampled_disc():
    s, radius, centre = 8, 6.3, np.array([20.37, 15.81])
    yy, xx = np.mgrid[0:32 * s, 0:40 * s]
    labels = np.where(np.hypot((xx + 0.5) / s - centre[0], (yy + 0.5) / s - centre[1]) <= radius, 7, 0)
    (found, area), = coverage_centroids(labels, s, [7, 9]).values()
    assert found == pytest.approx(centre, abs=5e-3)
    assert area == pytest.approx(math.pi * radius ** 2, rel=5e-3)


def test_intrinsics_refuse_bad_values_by_name():
    assert CameraIntrinsics().pixel_angle_deg() == pytest.approx(math.degrees(math.atan(math.tan(math.pi / 6) / 160)))
    assert CameraIntrinsics().pixel_footprint_m(20.0) == pytest.approx(20.0 * math.tan(math.pi / 6) / 160)
    for field, value in (("width_px", 0), ("height_px", 2.5), ("supersample", True), ("horizontal_fov_deg", 180.0),
                         ("horizontal_fov_deg", float("nan")), ("label_supersample", -1)):
        with pytest.raises(ParameterError, match=field):
            CameraIntrinsics(**{field: value})
    with pytest.raises(ParameterError, match="8192"):
        CameraIntrinsics(width_px=4000, supersample=4)


@pytest.fixture(scope="module")
def three_landmarks(tmp_path_factory, offscreen_rendering):
    """Spheres ahead of, left of and above a camera at 100 m looking along +x, rendered."""
    landmarks = (Landmark(np.array([30.0, 0.0, 100.0]), 1.0, (1, 0, 0), 100),
                 Landmark(np.array([30.0, 8.0, 100.0]), 1.0, (0, 1, 0), 101),
                 Landmark(np.array([30.0, 0.0, 106.0]), 1.0, (0, 0, 1), 102))
    scene = CameraScene(centre_m=np.zeros(3), landmarks=landmarks, seed=0)
    intrinsics = CameraIntrinsics()
    renderer = CameraRenderer(scene, intrinsics, tmp_path_factory.mktemp("textures"))
    return renderer, intrinsics


def test_the_render_camera_looks_along_the_camera_frames_x(three_landmarks):
    """C is FLU with the optical axis +x: ahead lands at the image centre, +y (left) left of it, +z (up) above it,
    each where the exact sphere image says, to 0.05 px."""
    renderer, intrinsics = three_landmarks
    rgb, labels = renderer.render(np.array([0.0, 0.0, 100.0]), np.eye(3))
    found = coverage_centroids(labels, intrinsics.label_supersample, [100, 101, 102])
    cx, cy = intrinsics.principal_point_px
    assert found[100][0] == pytest.approx([cx, cy], abs=0.05)
    assert found[101][0][0] < cx - 50 and found[101][0][1] == pytest.approx(cy, abs=0.05)
    assert found[102][0][1] < cy - 50 and found[102][0][0] == pytest.approx(cx, abs=0.05)
    f = intrinsics.focal_px
    for label, centre_D in ((101, [-8.0, 0.0, 30.0]), (102, [0.0, -6.0, 30.0])):
        exact, area, _ = sphere_image_ellipse(np.array(centre_D), 1.0, f, (cx, cy))
        assert found[label][0] == pytest.approx(exact, abs=0.05)
        assert found[label][1] == pytest.approx(area, rel=0.01)  # the tessellated sphere is a little smaller
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
    assert rgb[int(cy), int(cx), 0] > 100 and rgb[int(cy), int(cx), 1] < 60  # the red sphere, lit


def test_a_pose_rendered_twice_is_identical(three_landmarks):
    renderer, _ = three_landmarks
    R = np.array([[0.8, -0.6, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    first, first_labels = renderer.render(np.array([1.0, -2.0, 101.0]), R)
    again, again_labels = renderer.render(np.array([1.0, -2.0, 101.0]), R)
    assert np.array_equal(first, again) and np.array_equal(first_labels, again_labels)
