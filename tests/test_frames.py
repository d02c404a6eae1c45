"""The vehicle's frames (``models/frames.py``): NED/FRD on the wire against W (ENU)/FLU inside, checked on
rotation matrices and on attitudes whose meaning is known."""

import numpy as np
import pytest

from fwemu_drake.models.frames import (
    FRD_FROM_FLU,
    NED_FROM_ENU,
    frd_from_flu,
    gimbal_angles_from_frd,
    gimbal_frd_rotation,
    ned_frd_quaternion,
    ned_from_world,
    world_flu_quaternion,
)
from fwemu_drake.numerics.rotation import gimbal_rotation, quaternion_from_rotation_matrix, rotation_matrix_from_quaternion


def _random_quaternion(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_the_axis_changes_are_proper_rotations_and_their_own_inverses():
    for R in (NED_FROM_ENU, FRD_FROM_FLU):
        np.testing.assert_allclose(R @ R, np.eye(3), atol=0)
        assert np.linalg.det(R) == pytest.approx(1.0)
    rng = np.random.default_rng(4)
    v = rng.normal(size=3)
    np.testing.assert_array_equal(ned_from_world(v), NED_FROM_ENU @ v)
    np.testing.assert_array_equal(frd_from_flu(v), FRD_FROM_FLU @ v)
    np.testing.assert_array_equal(ned_from_world(ned_from_world(v)), v)


def test_the_attitude_on_the_wire_is_the_same_rotation_in_the_other_axes():
    """``R(q_NED←FRD) = R_NED←ENU R(q_W←FLU) R_FLU←FRD`` at random attitudes, and back, to 1e-15."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = _random_quaternion(rng)
        wire = ned_frd_quaternion(q)
        np.testing.assert_allclose(rotation_matrix_from_quaternion(wire),
                                   NED_FROM_ENU @ rotation_matrix_from_quaternion(q) @ FRD_FROM_FLU, atol=1e-15)
        back = world_flu_quaternion(wire)
        assert wire[0] >= 0.0
        np.testing.assert_allclose(back * np.sign(back @ q), q, atol=1e-15)


def test_known_attitudes_read_as_a_flight_stack_reads_them():
    """Level and nose east inside is yaw 90° in NED (x north, y east); a nose-up pitch, negative about the FLU
    y axis, is positive about FRD's; a body rate about FLU z (yaw left) is negative about FRD z."""
    level_east = ned_frd_quaternion([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(rotation_matrix_from_quaternion(level_east),
                               [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-15)
    pitch = 0.3
    nose_up = quaternion_from_rotation_matrix(np.array([[np.cos(-pitch), 0.0, np.sin(-pitch)], [0.0, 1.0, 0.0],
                                                        [-np.sin(-pitch), 0.0, np.cos(-pitch)]]))
    R = rotation_matrix_from_quaternion(ned_frd_quaternion(nose_up))
    forward_ned = R[:, 0]
    assert forward_ned[2] < 0.0  # the nose points up: negative down
    assert np.arcsin(-forward_ned[2]) == pytest.approx(pitch, abs=1e-15)
    np.testing.assert_array_equal(frd_from_flu([0.0, 0.0, 0.5]), [0.0, 0.0, -0.5])


def test_the_gimbal_angles_go_through_the_frd_camera_rotation_and_back():
    """``R_FRD←camera = R_FRD←FLU Rx(φ) Ry(θ) R_FLU←FRD`` is ``Rx(φ) Ry(−θ)``, and the angles come back, over the
    joints' range."""
    for roll in np.linspace(-1.4, 1.4, 7):
        for pitch in np.linspace(-2.5, 2.5, 9):
            R = gimbal_frd_rotation(roll, pitch)
            np.testing.assert_allclose(R, FRD_FROM_FLU @ gimbal_rotation(roll, pitch) @ FRD_FROM_FLU, atol=1e-15)
            back = gimbal_angles_from_frd(R)
            np.testing.assert_allclose(back, [roll, pitch], atol=1e-14)
