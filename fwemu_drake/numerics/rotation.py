"""Scalar-generic rotation and quaternion helpers shared by every block.

This module owns the project's attitude conventions (``docs/model.md``): quaternions
are scalar first ``(w, x, y, z)`` and ``q_WB`` maps vectors from frame B to
frame W. Every function works element-wise on ``float``, ``AutoDiffXd``,
``Expression`` and :class:`fwemu_drake.numerics.jets.Jet` scalars (no Python branching
on values, no ``math.*`` calls), so the same code serves simulation,
linearisation, symbolic analysis and Taylor-series reference extraction.
"""

import numpy as np
from pydrake.math import RotationMatrix


def _components(v: np.ndarray, n: int):
    """The first ``n`` entries of ``v``. A 1-D float ndarray (the integrator's hot path) gives Python
    floats, several times faster in arithmetic than numpy scalars; anything else (object arrays of
    AutoDiffXd, Expression or jets, or columns of samples) gives its entries as they are."""
    if isinstance(v, np.ndarray) and v.dtype == float and v.ndim == 1:
        values = v.tolist()
        return values if len(values) == n else values[:n]
    return [v[i] for i in range(n)]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Returns the cross product ``a × b`` of two 3-vectors of any scalar type."""
    a0, a1, a2 = _components(a, 3)
    b0, b1, b2 = _components(b, 3)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def dot(a: np.ndarray, b: np.ndarray) -> object:
    """Returns the dot product of two 3-vectors of any scalar type."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


# The float branches below are the integrator's hot path; the generic branches serve
# AutoDiffXd, Expression and Taylor jets (object arrays) with the same arithmetic.


def matvec(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Returns ``R v`` for a 3×3 matrix and a 3-vector of any scalar type (or k of each: (3, 3, k), (3, k))."""
    R, v = np.asarray(R), np.asarray(v)
    if R.dtype == float and v.dtype == float and R.ndim == 2 and v.ndim == 1:
        return R @ v
    return np.array([dot(R[i], v) for i in range(3)])


def matTvec(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Returns ``Rᵀ v`` for a 3×3 matrix and a 3-vector of any scalar type (or k of each: (3, 3, k), (3, k))."""
    R, v = np.asarray(R), np.asarray(v)
    if R.dtype == float and v.dtype == float and R.ndim == 2 and v.ndim == 1:
        return v @ R
    return np.array(
        [R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2] for i in range(3)]
    )


def rotation_matrix_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Returns the rotation matrix of a quaternion, normalising it on the way.

    Args:
        q: quaternion ``(w, x, y, z)``, any non-zero norm, or k of them in
            columns (4, k). The result is the rotation of ``q / |q|``:
            dividing the quadratic form by ``|q|²`` makes it exact without a
            square root.

    Returns:
        3×3 array ``R`` such that ``R v`` maps a vector from the quaternion's
        body frame to its parent frame; (3, 3, k) for k quaternions.
    """
    w, x, y, z = _components(q, 4)
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array(
        [
            [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
            [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
            [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
        ]
    )


def rotation_matrix_from_unit_quaternion(q: np.ndarray) -> np.ndarray:
    """Returns the rotation matrix of a quaternion taken to be of unit norm (no normalisation).

    Equal to :func:`rotation_matrix_from_quaternion` on the unit sphere; about a
    third of its arithmetic, for compiled evaluation where the state's norm is
    held at one.
    """
    w, x, y, z = _components(q, 4)
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Returns the Hamilton product ``a ⊗ b`` of two scalar-first quaternions."""
    aw, ax, ay, az = _components(a, 4)
    bw, bx, by, bz = _components(b, 4)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quaternion_rate(q: np.ndarray, w_B: np.ndarray, stabilisation_rate: float = 1.0) -> np.ndarray:
    """Returns ``q̇ = ½ q ⊗ (0, ω_B) + k (1 − |q|²) q``.

    Args:
        q: quaternion ``q_WB`` (scalar first).
        w_B: angular velocity of B in W, expressed in B (rad/s).
        stabilisation_rate: ``k`` (1/s). The term vanishes on the unit sphere
            (so trajectories are unchanged) and pulls integration drift of the
            norm back to one instead of letting it accumulate silently.

    Returns:
        The quaternion time derivative (1/s), 4 entries.
    """
    half = 0.5
    qdot = quaternion_product(q, np.array([0.0 * w_B[0], w_B[0], w_B[1], w_B[2]]))
    norm_error = 1.0 - (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return np.array(
        [half * qdot[i] + stabilisation_rate * norm_error * q[i] for i in range(4)]
    )


def quaternion_about_x(angle: object) -> np.ndarray:
    """Returns ``q_x(angle)``, a rotation by ``angle`` (rad) about x."""
    return np.array([np.cos(0.5 * angle), np.sin(0.5 * angle), 0.0 * angle, 0.0 * angle])


def quaternion_about_y(angle: object) -> np.ndarray:
    """Returns ``q_y(angle)``, a rotation by ``angle`` (rad) about y."""
    return np.array([np.cos(0.5 * angle), 0.0 * angle, np.sin(0.5 * angle), 0.0 * angle])


def gimbal_rotation(roll: object, pitch: object) -> np.ndarray:
    """Returns ``R_MC = Rx(φ_G) Ry(θ_G)``, the camera-to-body rotation."""
    return gimbal_rotation_from_cos_sin(np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch))


def gimbal_rotation_from_cos_sin(cr: object, sr: object, cp: object, sp: object) -> np.ndarray:
    """Returns ``Rx(φ) Ry(θ)`` from ``cos φ, sin φ, cos θ, sin θ``."""
    zero = 0.0 * cr
    return np.array(
        [[cp, zero, sp], [sr * sp, cr, -sr * cp], [-cr * sp, sr, cr * cp]]
    )


def gimbal_quaternion(roll: object, pitch: object) -> np.ndarray:
    """Returns ``q_MC = q_x(φ_G) ⊗ q_y(θ_G)``."""
    return quaternion_product(quaternion_about_x(roll), quaternion_about_y(pitch))


def quaternion_from_rotation_matrix(R: np.ndarray) -> np.ndarray:
    """Returns the unit quaternion (w ≥ 0) of a float rotation matrix.

    Float only (it branches), for initial conditions and post-processing.
    """
    q = RotationMatrix(np.asarray(R, dtype=float)).ToQuaternion()
    out = np.array([q.w(), q.x(), q.y(), q.z()])
    return out if out[0] >= 0 else -out


def rotation_angle_between_deg(R_a: np.ndarray, R_b: np.ndarray) -> float | np.ndarray:
    """Returns the geodesic angle ``∠(R_aᵀ R_b)`` in degrees (float only).

    ``R_a``, ``R_b``: 3×3, or (3, 3, k) for k pairs at once (then an array of k angles).
    """
    R_a, R_b = np.asarray(R_a, dtype=float), np.asarray(R_b, dtype=float)

    def entry(i: int, j: int) -> np.ndarray:  # (R_aᵀ R_b)[i, j]
        return (R_a[:, i] * R_b[:, j]).sum(axis=0)

    # atan2 of (|sin|, cos) stays accurate near zero, where acos loses digits.
    skew = np.array([entry(2, 1) - entry(1, 2), entry(0, 2) - entry(2, 0), entry(1, 0) - entry(0, 1)])
    trace = entry(0, 0) + entry(1, 1) + entry(2, 2)
    angle = np.degrees(np.arctan2(0.5 * np.sqrt((skew * skew).sum(axis=0)), 0.5 * (trace - 1.0)))
    return float(angle) if angle.ndim == 0 else angle
