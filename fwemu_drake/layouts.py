"""Named state and port layouts shared by the whole package (``namedview`` s, slices and indices).

This module owns the order of every vector the blocks exchange, so that the
dynamics, the controller, the loggers, fast mode and the CSV writer agree on
one layout. Nothing else in the package indexes a state, derivative or port
vector with a bare number (``tests/test_architecture.py`` enforces it). Vector
groups are read with the slices and single entries with the indices; the
namedviews name every entry for users.
"""

from pydrake.common.containers import namedview

# --- The aircraft ---------------------------------------------------------------------------

FixedWingState = namedview(
    "FixedWingState",
    ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"],
)
"""Aircraft state (13): ``p_WA`` (m, W), ``q_WA``, ``v_A`` (m/s, body FLU), ``ω_A`` (rad/s, body)."""

FW_POSITION = slice(0, 3)
FW_QUATERNION = slice(3, 7)
FW_VELOCITY = slice(7, 10)
FW_ANGULAR_VELOCITY = slice(10, 13)
FIXED_WING_STATE_SIZE = 13


FixedWingControl = namedview("FixedWingControl", ["thrust", "aileron", "elevator", "rudder"])
"""Aircraft input ``u_A`` (4): thrust F (N), aileron δa, elevator δe, rudder δr (rad)."""

CONTROL_THRUST = 0
CONTROL_SURFACES = slice(1, 4)
CONTROL_AILERON, CONTROL_ELEVATOR, CONTROL_RUDDER = 1, 2, 3
FIXED_WING_CONTROL_SIZE = 4

ActuatedFixedWingState = namedview(
    "ActuatedFixedWingState",
    [*FixedWingState.get_fields(), *FixedWingControl.get_fields(),
     *(f"{name}_rate" for name in FixedWingControl.get_fields())],
)
"""Aircraft state with its actuators (21): the 13 of :data:`FixedWingState`, then the actuators'
outputs ``u_A = [F (N), δa, δe, δr (rad)]`` and their rates (N/s, rad/s)."""

FW_ACTUATOR_POSITION = slice(13, 17)
FW_ACTUATOR_RATE = slice(17, 21)
ACTUATED_FIXED_WING_STATE_SIZE = 21

AirData = namedview("AirData", ["airspeed", "alpha", "beta"])
"""Air data (3): airspeed V (m/s), angle of attack α (rad), sideslip β (rad)."""

AIR_DATA_AIRSPEED = 0
AIR_DATA_SIZE = 3

BodyAxesState = namedview(
    "BodyAxesState",
    ["vx", "vy", "vz", "wx", "wy", "wz", "gx", "gy", "gz", "windx", "windy", "windz"],
)
"""The aircraft's closed body-axes subsystem (12) that the camera extractor expands: ``v_A`` (m/s),
``ω_A`` (rad/s), gravity ``g_A = R_WAᵀ g_W`` (m/s²) and wind ``w_A = R_WAᵀ w_W`` (m/s), all in body FLU."""

BODY_VELOCITY = slice(0, 3)
BODY_ANGULAR_VELOCITY = slice(3, 6)
BODY_GRAVITY = slice(6, 9)
BODY_WIND = slice(9, 12)
BODY_AXES_STATE_SIZE = 12
BODY_ACTUATOR_POSITION = slice(12, 16)
BODY_ACTUATOR_RATE = slice(16, 20)
ACTUATED_BODY_AXES_STATE_SIZE = 20
"""With actuators, the body-axes subsystem carries their outputs ``u_A`` and rates after its 12."""

# --- The multicopter, its gimbal and the compensator -----------------------------------------

MulticopterState = namedview(
    "MulticopterState",
    ["x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz", "gimbal_roll", "gimbal_pitch"],
)
"""Multicopter state (15): ``p_WM`` (m), ``q_WM``, ``v_WM`` (m/s, expressed in W),
``ω_M`` (rad/s, body), gimbal roll φ_G and pitch θ_G (rad)."""

POSITION = slice(0, 3)
HEIGHT = 2
"""The height ``z`` of ``p_WM`` (m; W's z axis is up), entry 2 of the state."""
QUATERNION = slice(3, 7)
VELOCITY = slice(7, 10)
ANGULAR_VELOCITY = slice(10, 13)
GIMBAL_ANGLES = slice(13, 15)
GIMBAL_ROLL, GIMBAL_PITCH = 13, 14
MULTICOPTER_STATE_SIZE = 15

ThreeAxisMulticopterState = namedview(
    "ThreeAxisMulticopterState", [*MulticopterState.get_fields(), "camera_roll"])
"""Multicopter state with the three-axis gimbal (16): the 15 of :data:`MulticopterState`, then the
outer joint, the camera's roll ``γ_G`` about its optical axis (rad)."""

GIMBAL_CAMERA_ROLL = 15
THREE_AXIS_MULTICOPTER_STATE_SIZE = 16
TWO_AXIS_STATE = slice(0, MULTICOPTER_STATE_SIZE)
"""The entries of a three-axis state that form a two-axis one (all but the camera roll)."""

GIMBALS = ("two_axis", "three_axis")
"""The gimbals a multicopter may carry: roll–pitch, or roll–pitch–camera roll."""


def multicopter_state_size(gimbal: str) -> int:
    """The multicopter state's size with ``gimbal`` (:data:`GIMBALS`): 15 or 16."""
    return THREE_AXIS_MULTICOPTER_STATE_SIZE if gimbal == "three_axis" else MULTICOPTER_STATE_SIZE


def gimbal_joint_count(gimbal: str) -> int:
    """The gimbal's joints (:data:`GIMBALS`): 2 or 3."""
    return 3 if gimbal == "three_axis" else 2


def gimbal_joints(gimbal: str) -> slice:
    """The joint angles in the multicopter state with ``gimbal`` (:data:`GIMBALS`): ``φ_G, θ_G`` (and ``γ_G``)."""
    return slice(GIMBAL_ANGLES.start, GIMBAL_ANGLES.start + gimbal_joint_count(gimbal))


def linearised_input_size(gimbal: str) -> int:
    """The linearised system's new input ``v`` with ``gimbal``: 6, or 7 with the camera roll's rate."""
    return V_SIZE + gimbal_joint_count(gimbal) - 2


CompensatorState = namedview("CompensatorState", ["thrust", "thrust_rate"])
"""Compensator state χ (2): thrust T (N) and its rate Ṫ (N/s)."""

COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE = 0, 1
COMPENSATOR_STATE_SIZE = 2

EXTENDED_MULTICOPTER = slice(0, MULTICOPTER_STATE_SIZE)
EXTENDED_COMPENSATOR = slice(MULTICOPTER_STATE_SIZE, MULTICOPTER_STATE_SIZE + COMPENSATOR_STATE_SIZE)
EXTENDED_THRUST = MULTICOPTER_STATE_SIZE + COMPENSATOR_THRUST
EXTENDED_STATE_SIZE = MULTICOPTER_STATE_SIZE + COMPENSATOR_STATE_SIZE
"""The extended multicopter's state ``x̂ = [x_M (15), χ (2)]`` (17 numbers, 16 degrees of freedom)."""

THREE_AXIS_EXTENDED_MULTICOPTER = slice(0, THREE_AXIS_MULTICOPTER_STATE_SIZE)
THREE_AXIS_EXTENDED_COMPENSATOR = slice(THREE_AXIS_MULTICOPTER_STATE_SIZE,
                                        THREE_AXIS_MULTICOPTER_STATE_SIZE + COMPENSATOR_STATE_SIZE)
THREE_AXIS_EXTENDED_THRUST = THREE_AXIS_MULTICOPTER_STATE_SIZE + COMPENSATOR_THRUST
THREE_AXIS_EXTENDED_STATE_SIZE = THREE_AXIS_MULTICOPTER_STATE_SIZE + COMPENSATOR_STATE_SIZE
"""With the three-axis gimbal, ``x̂ = [x_M (16), χ (2)]`` (18 numbers, 17 degrees of freedom)."""

THRUST = 0
"""The one entry of a thrust port (``thrust``, N)."""

GimbalRate = namedview("GimbalRate", ["roll_rate", "pitch_rate"])
"""The gimbal's joint rates (2): ``φ̇_G, θ̇_G`` (rad/s)."""

GIMBAL_RATE_ROLL, GIMBAL_RATE_PITCH = 0, 1
GIMBAL_RATE_CAMERA_ROLL = 2
"""With the three-axis gimbal, the third joint rate ``γ̇_G`` (rad/s)."""
GIMBAL_RATE_TWO_AXIS = slice(0, 2)

HOLD_THRUST = 0
"""The flight software's hold (:class:`~fwemu_drake.systems.command_hold.CommandHold`, two-axis gimbal): its
discrete state is the held thrust ``T`` (N),"""
HOLD_TORQUE = slice(1, 4)
"""the held body torque (N·m),"""
HOLD_GIMBAL_RATE = slice(4, 6)
"""the held gimbal rates (rad/s),"""
HOLD_THRUST_ACCEL = 6
"""the held ``T̈`` the compensator integrates (N/s²),"""
HOLD_PREVIOUS_TORQUE = slice(7, 10)
"""the law's torque at the last tick (N·m),"""
HOLD_PREVIOUS_GIMBAL_RATE = slice(10, 12)
"""its gimbal rates at the last tick (rad/s),"""
HOLD_PREVIOUS_THRUST_ACCEL = 12
"""its ``T̈`` at the last tick (N/s²),"""
HOLD_STARTED = 13
"""and 1 once a tick has run (0 before the first)."""
COMMAND_HOLD_STATE_SIZE = 14

COMMAND_THRUST = 0
"""A held command the vehicle receives (:mod:`~fwemu_drake.run.flight_software`, two-axis gimbal): the thrust
``T`` (N),"""
COMMAND_TORQUE = slice(1, 4)
"""the body torque (N·m, FLU),"""
COMMAND_GIMBAL_RATE = slice(4, 6)
"""and the gimbal's joint rates (rad/s)."""
COMMAND_SIZE = 6
COMMAND_PORTS = ("thrust", "torque", "gimbal_rate")
"""The ports that carry a held command, in its order: the hold's outputs, the vehicle's inputs."""

ACTUATOR_CONTROL_TORQUE = slice(0, 3)
"""``SET_ACTUATOR_CONTROL_TARGET.controls`` (group 0, :mod:`~fwemu_drake.run.mavlink_link`): the roll, pitch and
yaw torques (FRD, each over its largest),"""
ACTUATOR_CONTROL_THRUST = 3
"""the thrust over the rotors' total,"""
ACTUATOR_CONTROLS_USED = slice(0, 4)
"""of its eight controls, the ones the emulation uses."""

CameraRollTarget = namedview("CameraRollTarget", ["camera_roll", "camera_roll_rate"])
"""The three-axis gimbal's redundancy target (2): the planned camera roll ``γ*`` (rad) and its rate (rad/s)."""

CAMERA_ROLL_TARGET_ANGLE, CAMERA_ROLL_TARGET_RATE = 0, 1
CAMERA_ROLL_TARGET_SIZE = 2

CameraPose = namedview("CameraPose", ["x", "y", "z", "qw", "qx", "qy", "qz"])
"""Gimbal camera pose (7): ``p_MC`` (m, W) and ``q_WC``."""

CAMERA_POSITION = slice(0, 3)
CAMERA_QUATERNION = slice(3, 7)
CAMERA_POSE_SIZE = 7

ExtendedInput = namedview("ExtendedInput", ["thrust_accel", "tau_x", "tau_y", "tau_z", "roll_rate", "pitch_rate"])
"""The extended multicopter's input ``û`` (6): ``T̈`` (N/s²), ``τ`` (N·m, body), ``φ̇_G, θ̇_G`` (rad/s)."""

INPUT_THRUST_ACCEL = 0
INPUT_TORQUE = slice(1, 4)
INPUT_GIMBAL_RATE = slice(4, 6)
EXTENDED_INPUT_SIZE = 6
THREE_AXIS_INPUT_GIMBAL_RATE = slice(4, 7)
THREE_AXIS_EXTENDED_INPUT_SIZE = 7
"""With the three-axis gimbal, ``û`` (7) ends with the three joint rates."""

LinearisedInput = namedview("LinearisedInput", ["snap_x", "snap_y", "snap_z", "heading_accel", "roll_rate",
                                                "pitch_rate"])
"""The linearised system's new input ``v`` (6): ``p⁽⁴⁾`` (m/s⁴, W), ``ḧ`` (1/s²), ``φ̇_G, θ̇_G`` (rad/s)."""

V_SNAP = slice(0, 3)
V_HEADING = 3
V_GIMBAL_RATES = slice(4, 6)
V_SIZE = 6
V_CAMERA_ROLL_RATE = 6
"""With the three-axis gimbal, ``v`` (7) ends with the camera roll's rate ``γ̇_G`` (rad/s)."""

LinearisingOutputs = namedview("LinearisingOutputs", ["x", "y", "z", "heading", "gimbal_roll", "gimbal_pitch"])
"""The linearising outputs ``y`` (6): ``p_WM`` (m), ``h = b1·c2``, ``φ_G, θ_G`` (rad)."""

OUTPUT_POSITION = slice(0, 3)
OUTPUT_SIZE = 6

DflIntermediates = namedview("DflIntermediates", ["snap_x", "snap_y", "snap_z", "heading_accel", "roll_rate",
                                                  "pitch_rate", "heading_drift", "b2_c2", "b3_c2"])
"""The law's stage-2 results (9): the commanded ``v`` (6), the input-free part of ``ḧ`` (1/s²), and
``b2·c2``, ``b3·c2``."""

INTERMEDIATE_V = slice(0, V_SIZE)
INTERMEDIATE_DRIFT, INTERMEDIATE_B2_C2, INTERMEDIATE_B3_C2 = 6, 7, 8
DFL_INTERMEDIATES_SIZE = 9

# --- Sensing ----------------------------------------------------------------------------------

SensorNoiseSample = namedview("SensorNoiseSample", [
    "x", "y", "z", "roll", "pitch", "yaw", "vx", "vy", "vz", "wx", "wy", "wz", "gimbal_roll", "gimbal_pitch"])
"""One sample of the sensors' noise (14): position (m, W), attitude (rad, a body-axes rotation vector), velocity
(m/s, W), body rate (rad/s) and the gimbal's encoders (rad)."""

NOISE_POSITION = slice(0, 3)
NOISE_ATTITUDE = slice(3, 6)
NOISE_VELOCITY = slice(6, 9)
NOISE_ANGULAR_VELOCITY = slice(9, 12)
NOISE_GIMBAL = slice(12, 14)
SENSOR_NOISE_SIZE = 14

# --- The multicopter plant's numeric parameters ---------------------------------------------

# The plant's Drake numeric parameter: mass (kg), the inertia's diagonal (kg·m²), then every drag coefficient
# (``DragParams.flat()``: rotor drag ``d`` (N per m/s), body drag ``c`` (N per (m/s)²), body axes, and any
# further drag model's, in ``DragParams``' field order). Its controller keeps its own, nominal, values.
PARAMETER_MASS = 0
PARAMETER_INERTIA = slice(1, 4)
PARAMETER_DRAG = slice(4, None)
PHYSICAL_PARAMETER_BASE_SIZE = 4
"""The numeric parameter's entries before the drag's coefficients."""

# --- The air at the multicopter and the wind observer ----------------------------------------

AirMotion = namedview("AirMotion", ["wx", "wy", "wz", "wx_rate", "wy_rate", "wz_rate",
                                    "wx_acceleration", "wy_acceleration", "wz_acceleration"])
"""The air's motion at the multicopter (9): velocity (m/s), its rate (m/s²) and its second rate (m/s³), W;
the wind observer's ``wind_estimate``."""

AIR_VELOCITY = slice(0, 3)
AIR_ACCELERATION = slice(3, 6)
AIR_JERK = slice(6, 9)
AIR_MOTION_SIZE = 9

WindObserverState = namedview("WindObserverState", [
    "vx_hat", "vy_hat", "vz_hat", "z1x", "z1y", "z1z", "z2x", "z2y", "z2z", "z3x", "z3y", "z3z"])
"""The wind observer's state (12): the predicted velocity ``v̂`` (m/s, W) and its wind filter's states
``z1, z2, z3`` (per axis a chain ``ż1 = z2, ż2 = z3``; ``ŵ = n0 z1 + n1 z2``; W)."""

OBSERVER_VELOCITY = slice(0, 3)
OBSERVER_Z1 = slice(3, 6)
OBSERVER_Z2 = slice(6, 9)
OBSERVER_Z3 = slice(9, 12)
WIND_OBSERVER_STATE_SIZE = 12

DragTerms = namedview("DragTerms", ["ax", "ay", "az", "jx", "jy", "jz", "sx", "sy", "sz"]
                      + [f"M{i}{j}" for i in range(3) for j in range(3)])
"""The drag's terms the linearising law reads (18, :class:`~fwemu_drake.models.drag.DragDerivatives`): its
acceleration ``a_d`` (m/s², W), jerk ``ȧ_d`` (m/s³, W), the snap's part free of ``ω̇`` ``m Rᵀ ä_d|ω̇=0`` (N/s²,
body) and the coupling ``M`` (N·s², row-major); fast mode's compiled drag stage."""

DRAG_ACCELERATION = slice(0, 3)
DRAG_JERK = slice(3, 6)
DRAG_SNAP_BODY = slice(6, 9)
DRAG_COUPLING = slice(9, 18)
DRAG_TERMS_SIZE = 18

# --- The camera reference -------------------------------------------------------------------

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
REF_POSITION_DERIVATIVES = slice(0, 15)
"""``p_AC`` and its four derivatives, order by order (3 each)."""
REF_QUATERNION = slice(15, 19)
REF_ANGULAR_VELOCITY = slice(19, 22)
REF_ANGULAR_ACCELERATION = slice(22, 25)
CAMERA_REFERENCE_SIZE = 25


def ref_position_derivative(order: int) -> slice:
    """The slice of ``v_MC`` holding the ``order``-th time derivative of ``p_AC`` (0 … 4)."""
    return slice(3 * order, 3 * order + 3)


CameraAxes = namedview("CameraAxes", [f"R{i}{j}" for i in range(3) for j in range(3)]
                       + ["dc2x", "dc2y", "dc2z", "ddc2x", "ddc2y", "ddc2z"])
"""The aircraft camera's axes (15): ``R_WA`` (row-major; its columns are ``c_i``), ``ċ2``, ``c̈2`` (W)."""

AXES_ROTATION = slice(0, 9)
AXES_C2_RATE = slice(9, 12)
AXES_C2_ACCELERATION = slice(12, 15)
CAMERA_AXES_SIZE = 15

LeverArmError = namedview("LeverArmError", ["kappa", "bound_m"])
"""The lever arm's feedforward (2): ``κ = |(R_ref t_G)¨|/|f|`` and the bound on the camera position error (m)."""

LEVER_ARM_KAPPA, LEVER_ARM_BOUND = 0, 1
LEVER_ARM_BOUND_SIZE = 2

DECOUPLING_MATRIX_SIZE = 36
"""The scaled decoupling matrix ``Δ_n`` (6×6, row-major)."""

# --- Fast mode's compiled signals -----------------------------------------------------------

FAST_MULTICOPTER_EXTENDED = slice(0, EXTENDED_STATE_SIZE)
FAST_MULTICOPTER_ROTATION = slice(EXTENDED_STATE_SIZE, EXTENDED_STATE_SIZE + 9)
FAST_MULTICOPTER_OUTPUT_SIZE = EXTENDED_STATE_SIZE + 9
"""The compiled extended multicopter's output: ``[x_M, χ]`` (17) and ``R_WM`` (9, row-major)."""

LAW_REFERENCE_FEEDFORWARD = slice(0, 3)
LAW_REFERENCE_ANGULAR_VELOCITY = slice(3, 6)
LAW_REFERENCE_AXES = slice(6, 6 + CAMERA_AXES_SIZE)
LAW_REFERENCE_SIZE = 6 + CAMERA_AXES_SIZE
"""What fast mode's reference source gives the compiled law (21): the position feedforward
``p⁗ + k₃ p‴ + k₂ p̈ + k₁ ṗ + k₀ p`` of ``p_AC`` (m/s⁴, W), ``ω_A`` (rad/s, body), and the camera axes
(``R_WA``, ``ċ2``, ``c̈2``: :data:`CameraAxes`)."""

LAW_OUTPUT_INTERMEDIATES = slice(0, DFL_INTERMEDIATES_SIZE)
LAW_OUTPUT_ROTATION = slice(DFL_INTERMEDIATES_SIZE, DFL_INTERMEDIATES_SIZE + 9)
LAW_OUTPUT_SIZE = DFL_INTERMEDIATES_SIZE + 9
"""The compiled law's output: :data:`DflIntermediates` (9), then ``R_WM`` (9) passed on."""

REFERENCE_POSITION_DERIVATIVES = slice(0, 15)
REFERENCE_ANGULAR_VELOCITY = slice(15, 18)
REFERENCE_ROTATION = slice(18, 27)
REFERENCE_C2_DERIVATIVES = slice(27, 33)
REFERENCE_ATTITUDE = slice(15, 33)
REFERENCE_VALUES_SIZE = 33
"""Rows of fast mode's reference polynomials: ``p_AC`` and its four derivatives (15, W), ``ω_A`` (3, body),
``R_WA`` (9, row-major), ``ċ2, c̈2`` (6, W)."""

# --- The reference governor ----------------------------------------------------------------

GOVERNOR_HELD_SNAP = slice(0, 3)
"""Of the governor's discrete state: the snap ``u`` it holds (m/s⁴, W)."""
GOVERNOR_HELD_STATUS = slice(3, 7)
"""Of the governor's discrete state: its status, as the ``governor_status`` output."""
GOVERNOR_STATUS_SIZE = 4
GOVERNOR_ACTIVE, GOVERNOR_OFFSET_NORM, GOVERNOR_SLACK, GOVERNOR_SOLVE_TIME = range(GOVERNOR_STATUS_SIZE)
"""The ``governor_status`` output (4): whether the offset is in use (0 or 1), ``|e|`` (m), the largest slack of
the last program and its solve time (s)."""

# --- The PX4-style cascade baseline -----------------------------------------------------------

PX4_VELOCITY_INTEGRAL = slice(0, 3)
"""Of the cascade's continuous state: the velocity loop's integral ``∫ K_vi e_v`` (m/s², W)."""
PX4_VELOCITY_FILTER = slice(3, 6)
"""The velocity low-passed at ``MPC_VELD_LP`` (m/s, W): its derivative estimate is ``ω_v (v − z_v)``."""
PX4_RATE_INTEGRAL = slice(6, 9)
"""The rate loop's integral (rad/s², body FLU: PX4's normalised integral times the torque's authority)."""
PX4_RATE_FILTER = slice(9, 12)
"""The body rate low-passed at ``IMU_DGYRO_CUTOFF`` (rad/s): its derivative estimate is ``ω_r (ω − z_ω)``."""
PX4_YAW_TORQUE = 12
"""The yaw torque low-passed at ``MC_YAW_TQ_CUTOFF`` (N·m), the one the multicopter receives."""
PX4_CASCADE_STATE_SIZE = 13
