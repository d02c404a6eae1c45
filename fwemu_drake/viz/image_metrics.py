"""How alike two rendered images are, and where a sphere appears in one.

This module owns the image comparisons of the camera streams:

- :func:`luminance`: BT.601 luma ``Y = 0.299 R + 0.587 G + 0.114 B`` of an
  8-bit RGB image, rounded to integer grey levels 0–255;
- :func:`psnr_db`: PSNR on that luma, peak 255, capped at
  :data:`PSNR_CAP_DB` for identical images (a finite, defined value);
- :func:`ssim`: the structural similarity of Wang et al. (2004) on the luma:
  an 11-tap Gaussian window of σ 1.5 px, ``K1 = 0.01``, ``K2 = 0.03``,
  ``L = 255``, averaged over the positions where the window fits. It is a
  separable filter in a few lines of numpy, so the project does not add
  scikit-image and its dependency tree for one function;
- :func:`sphere_image_ellipse`: the exact image of a sphere under a pinhole
  camera (an ellipse; its centre is *not* the projection of the sphere's
  centre off the optical axis);
- :func:`coverage_centroids`: the landmarks' centroids detected in a
  supersampled label image, from each output pixel's coverage.
"""

import math

import numpy as np

PSNR_CAP_DB = 120.0
"""The PSNR (dB) given to identical images: above that of any two 8-bit images up to 4K that differ in one grey
level of one pixel (``10 log10(255² · 3840 · 2160)`` = 117.3 dB)."""
SSIM_WINDOW_SIGMA_PX, SSIM_WINDOW_RADIUS_PX = 1.5, 5
SSIM_K1, SSIM_K2, SSIM_PEAK = 0.01, 0.03, 255.0


def luminance(rgb: np.ndarray) -> np.ndarray:
    """BT.601 luma (grey levels, integers 0–255 as float) of an 8-bit RGB(A) image ``(h, w, ≥3)``."""
    rgb = np.asarray(rgb, dtype=float)
    return np.round(0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2])


def psnr_db(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR (dB) of two luma images (peak 255); :data:`PSNR_CAP_DB` when they are identical."""
    mse = float(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2))
    return PSNR_CAP_DB if mse == 0.0 else min(PSNR_CAP_DB, 10.0 * math.log10(255.0 ** 2 / mse))


def _gaussian_filter_valid(image: np.ndarray) -> np.ndarray:
    """The image filtered by the SSIM window, at the positions where the whole window fits."""
    offsets = np.arange(-SSIM_WINDOW_RADIUS_PX, SSIM_WINDOW_RADIUS_PX + 1)
    taps = np.exp(-0.5 * (offsets / SSIM_WINDOW_SIGMA_PX) ** 2)
    taps /= taps.sum()
    n = len(taps)
    rows = sum(taps[k] * image[k:image.shape[0] - n + 1 + k, :] for k in range(n))
    return sum(taps[k] * rows[:, k:rows.shape[1] - n + 1 + k] for k in range(n))


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    """Mean SSIM of two luma images of the same shape (each side at least 11 px); 1 for identical images."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or min(a.shape) < 2 * SSIM_WINDOW_RADIUS_PX + 1:
        raise ValueError(f"ssim needs two images of one shape, each side ≥ 11 px; got {a.shape} and {b.shape}")
    c1, c2 = (SSIM_K1 * SSIM_PEAK) ** 2, (SSIM_K2 * SSIM_PEAK) ** 2
    mu_a, mu_b = _gaussian_filter_valid(a), _gaussian_filter_valid(b)
    var_a = _gaussian_filter_valid(a * a) - mu_a ** 2
    var_b = _gaussian_filter_valid(b * b) - mu_b ** 2
    cov = _gaussian_filter_valid(a * b) - mu_a * mu_b
    index = ((2 * mu_a * mu_b + c1) * (2 * cov + c2)) / ((mu_a ** 2 + mu_b ** 2 + c1) * (var_a + var_b + c2))
    return float(np.mean(index))


def sphere_image_ellipse(centre_D: np.ndarray, radius_m: float, focal_px: float,
                         principal_point_px: tuple[float, float]) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The image of a sphere: its ellipse's centre (px), area (px²) and half-extents (px).

    The rays tangent to a sphere of radius ``r`` with centre ``c`` (in the
    render-camera frame D: z forward, x right, y down) form the cone
    ``(x·ĉ)² = cos²α |x|²``, ``sin α = r/|c|``. On the normalised image plane
    ``x = (u, v, 1)`` that is the conic ``[u v 1] M [u v 1]ᵀ = 0`` with
    ``M = cos²α I − ĉĉᵀ``. With ``M = [[A, b], [bᵀ, c]]`` its centre is
    ``−A⁻¹b`` and its area ``π (bᵀA⁻¹b − c) / √det A``; both scale by the
    focal length into pixels.

    Returns:
        ``(centre (2,), area, half_extents (2,))`` in pixels, or None when the
        sphere is not wholly in front of the camera (its image is not an ellipse).
    """
    c = np.asarray(centre_D, dtype=float)
    distance = float(np.linalg.norm(c))
    if distance <= radius_m:
        return None
    c_hat = c / distance
    cos2 = 1.0 - (radius_m / distance) ** 2
    if c_hat[2] ** 2 <= 1.0 - cos2 or c_hat[2] <= 0.0:
        return None
    M = cos2 * np.eye(3) - np.outer(c_hat, c_hat)
    A, b, c0 = M[:2, :2], M[:2, 2], M[2, 2]
    A_inv_b = np.linalg.solve(A, b)
    k = float(b @ A_inv_b - c0)
    centre = -A_inv_b
    area = math.pi * k / math.sqrt(float(np.linalg.det(A)))
    half_extents = np.sqrt(k * np.diag(np.linalg.inv(A)))
    principal = np.asarray(principal_point_px)
    return principal + focal_px * centre, focal_px ** 2 * area, focal_px * half_extents


def coverage_centroids(labels: np.ndarray, supersample: int, wanted: list[int]) -> dict[int, tuple[np.ndarray, float]]:
    """Detects labelled blobs: their coverage-weighted centroids (px) and areas (px²) at the output size.

    ``labels`` is a label image rendered at ``supersample`` times the output
    size. Each output pixel's coverage of a label is the fraction of its
    ``supersample²`` sub-pixels with that label; the centroid is the
    coverage-weighted mean of the output pixels' centres ``(i + ½, j + ½)``
    (computed as the mean, over the label's sub-pixels, of their output pixel's centre).

    Returns:
        label → ``(centroid (2,) as (u, v), area)`` for the labels in ``wanted`` that appear.
    """
    s = supersample
    height, width = labels.shape[0] // s, labels.shape[1] // s
    cropped = labels[:height * s, :width * s]
    found = {}
    for label in wanted:
        rows, cols = np.nonzero(cropped == label)
        if rows.size == 0:
            continue
        u = float(np.mean(cols // s)) + 0.5
        v = float(np.mean(rows // s)) + 0.5
        found[label] = (np.array([u, v]), rows.size / (s * s))
    return found
