"""Named state and port layouts shared by the blocks (``namedview`` s and slices).

This module owns the order of every vector the blocks exchange, so that the
dynamics, the controller, the loggers and the CSV writer agree on one layout.
Vector groups are read with the slices (``FW_QUATERNION`` …) and single
entries by name through the namedviews.
"""

from pydrake.common.containers import namedview

FixedWingState = namedview(
    "FixedWingState",
    ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"],
)
"""Aircraft state (13): ``p_WA`` (m, W), ``q_WA``, ``v_A`` (m/s, body FLU), ``ω_A`` (rad/s, body)."""

FixedWingControl = namedview("FixedWingControl", ["thrust", "aileron", "elevator", "rudder"])
"""Aircraft input ``u_A`` (4): thrust F (N), aileron δa, elevator δe, rudder δr (rad)."""

AirData = namedview("AirData", ["airspeed", "alpha", "beta"])
"""Air data (3): airspeed V (m/s), angle of attack α (rad), sideslip β (rad)."""

MulticopterState = namedview(
    "MulticopterState",
    ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz", "gimbal_roll", "gimbal_pitch"],
)
"""Multicopter state (15): ``p_WM`` (m), ``q_WM``, ``v_WM`` (m/s, expressed in W),
``ω_M`` (rad/s, body), gimbal roll φ_G and pitch θ_G (rad)."""

CompensatorState = namedview("CompensatorState", ["thrust", "thrust_rate"])
"""Compensator state χ (2): thrust T (N) and its rate Ṫ (N/s)."""

POSITION = slice(0, 3)
QUATERNION = slice(3, 7)
VELOCITY = slice(7, 10)
ANGULAR_VELOCITY = slice(10, 13)
GIMBAL_ANGLES = slice(13, 15)

FIXED_WING_STATE_SIZE = 13
MULTICOPTER_STATE_SIZE = 15
COMPENSATOR_STATE_SIZE = 2
CAMERA_POSE_SIZE = 7

CameraReference = namedview(
    "CameraReference",
    [f"{name}_{axis}" for name in ("p", "v", "a", "j", "s") for axis in "xyz"]
    + ["qw", "qx", "qy", "qz", "wx", "wy", "wz", "dwx", "dwy", "dwz"],
)
"""The reference ``v_MC`` (25): camera position ``p_AC`` (m, W) and its first four
time derivatives (m/s … m/s⁴, W), the camera attitude ``q_WA``, its angular
velocity ``ω_A`` (rad/s, body) and angular acceleration ``ω̇_A`` (rad/s², body)."""

REF_POSITION = slice(0, 3)
REF_VELOCITY = slice(3, 6)
REF_ACCELERATION = slice(6, 9)
REF_JERK = slice(9, 12)
REF_SNAP = slice(12, 15)
REF_QUATERNION = slice(15, 19)
REF_ANGULAR_VELOCITY = slice(19, 22)
REF_ANGULAR_ACCELERATION = slice(22, 25)
CAMERA_REFERENCE_SIZE = 25
