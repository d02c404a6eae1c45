"""The second baseline: PX4's cascaded multicopter controller, position – velocity – attitude – rate.

This module owns :func:`px4_cascade` (the commands and the state's derivative), :func:`px4_cascade_start` (its
state on a run's start), :class:`Px4Gains` and :func:`yaw_setpoint` (the trajectory setpoint's heading that
lets the two-axis gimbal hold the camera). It follows PX4's ``PositionControl``, ``ControlMath``,
``AttitudeControl`` and ``RateControl`` (main of June 2025, ``docs/envelope.md``) in this project's z-up world
and FLU body, in continuous time:

- the position P loop ``v_sp = v_d + K_p (p_d − p)``, the speed capped at the vehicle's;
- the velocity PID ``a_sp = a_d + K_vp e_v + ∫K_vi e_v − K_vd v̇̂``, its derivative on the velocity low-passed at
  ``MPC_VELD_LP``, the vertical integral clamped at ±g;
- the thrust vector with horizontal and vertical acceleration decoupled (``MPC_ACC_DECOUPLE``): the thrust
  axis ``normalize(a_x, a_y, g)`` tilted at most ``MPC_TILTMAX_AIR``, the collective ``m (g + a_z) / cos θ``
  (the hover thrust is the vehicle's weight: its mass is known), within ``[MPC_THR_MIN, 1]`` of the rotors'
  total;
- the attitude setpoint from the thrust axis and the yaw setpoint; the attitude P law of Brescianini's reduced
  attitude with ``MC_YAW_WEIGHT``, the yaw rate's feedforward, the rate limits;
- the rate PID with PX4's integral factor and limits, its derivative on the body rate low-passed at
  ``IMU_DGYRO_CUTOFF``, and the yaw torque low-passed at ``MC_YAW_TQ_CUTOFF``.

**Scaled to the vehicle.** PX4's position and velocity gains are accelerations and so carry over. Its rate
gains act on a normalised torque: here a unit of it is the angular acceleration it gives PX4's reference
quadrotor, the x500 (:data:`X500_ANGULAR_ACCELERATION_PER_UNIT_TORQUE`), and the torque is that times the
vehicle's inertia, so that every loop keeps the closed-loop rates PX4's defaults give the x500.

It knows no drag, does not feed the reference's jerk forward, and commands nothing through the rotors'
allocation: the multicopter's own limits (its rotors) saturate what it asks. Not modelled: PX4's allocation
feedback to its integrals, the velocity loop's anti-windup at saturated thrust (only the vertical integral's ±g
clamp is here), the hover-thrust estimator, and each loop's own sampling rate. The gimbal is held as the SE(3)
baseline holds it (:func:`~fwemu_drake.models.baselines.gimbal_angles_and_rates`).
"""

import dataclasses
import math

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    AXES_C2_RATE,
    AXES_ROTATION,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    POSITION,
    PX4_CASCADE_STATE_SIZE,
    PX4_RATE_FILTER,
    PX4_RATE_INTEGRAL,
    PX4_VELOCITY_FILTER,
    PX4_VELOCITY_INTEGRAL,
    PX4_YAW_TORQUE,
    QUATERNION,
    REF_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_POSITION,
    REF_VELOCITY,
    VELOCITY,
)
from ..numerics.jets import Jet
from ..numerics.rotation import quaternion_from_rotation_matrix, quaternion_product, rotation_matrix_from_quaternion
from .baselines import gimbal_angles_and_rates
from .dfl import aircraft_camera_axes
from .params import MulticopterParams

_E3 = np.array([0.0, 0.0, 1.0])
_X500_MAX_THRUST_N, _X500_ARM_M, _X500_TORQUE_PER_THRUST_M = 8.54858e-6 * 1000.0**2, 0.174, 0.016
_X500_INERTIA_KG_M2 = (0.02166666666666667, 0.02166666666666667, 0.04)
X500_ANGULAR_ACCELERATION_PER_UNIT_TORQUE = (
    4.0 * math.sqrt(0.5) * _X500_MAX_THRUST_N * _X500_ARM_M / _X500_INERTIA_KG_M2[0],
    4.0 * math.sqrt(0.5) * _X500_MAX_THRUST_N * _X500_ARM_M / _X500_INERTIA_KG_M2[1],
    4.0 * _X500_MAX_THRUST_N * _X500_TORQUE_PER_THRUST_M / _X500_INERTIA_KG_M2[2])
"""The angular acceleration (rad/s², FLU) a unit of PX4's normalised torque gives its x500 (PX4's Gazebo model:
2 kg, four rotors of 8.55 N at (±0.174, ±0.174) m, drag torque 0.016 m per newton, the inertia above). PX4's
allocation normalises the pseudo-inverse's roll and pitch columns so that a unit asks each rotor ``±√½`` of its
range, and its yaw column to ``±1``: 194 rad/s² in roll and pitch, 13.7 in yaw."""


@dataclasses.dataclass(frozen=True)
class Px4Gains:
    """PX4's multicopter defaults (``mc_pos_control`` and ``mc_att_control``/``mc_rate_control`` parameters, named
    in each field's note), in SI units and FLU axes."""

    position: tuple[float, float, float] = (0.95, 0.95, 1.0)
    """``MPC_XY_P``, ``MPC_Z_P`` (1/s)."""
    velocity_p: tuple[float, float, float] = (1.8, 1.8, 4.0)
    """``MPC_XY_VEL_P_ACC``, ``MPC_Z_VEL_P_ACC`` (1/s)."""
    velocity_i: tuple[float, float, float] = (0.4, 0.4, 2.0)
    """``MPC_XY_VEL_I_ACC``, ``MPC_Z_VEL_I_ACC`` (1/s²)."""
    velocity_d: tuple[float, float, float] = (0.2, 0.2, 0.0)
    """``MPC_XY_VEL_D_ACC``, ``MPC_Z_VEL_D_ACC`` (dimensionless)."""
    velocity_derivative_cutoff_hz: float = 5.0
    """``MPC_VELD_LP`` (Hz)."""
    tilt_max_deg: float = 45.0
    """``MPC_TILTMAX_AIR`` (deg)."""
    thrust_min_fraction: float = 0.12
    """``MPC_THR_MIN``, of the rotors' total thrust."""
    attitude_p: tuple[float, float, float] = (6.5, 6.5, 2.8)
    """``MC_ROLL_P``, ``MC_PITCH_P``, ``MC_YAW_P`` (1/s)."""
    yaw_weight: float = 0.4
    """``MC_YAW_WEIGHT``: the yaw's share of the attitude error's correction."""
    rate_max_deg_s: tuple[float, float, float] = (220.0, 220.0, 200.0)
    """``MC_ROLLRATE_MAX``, ``MC_PITCHRATE_MAX``, ``MC_YAWRATE_MAX`` (deg/s)."""
    rate_p: tuple[float, float, float] = (0.15, 0.15, 0.2)
    """``MC_*RATE_P`` (normalised torque per rad/s)."""
    rate_i: tuple[float, float, float] = (0.2, 0.2, 0.1)
    """``MC_*RATE_I`` (normalised torque per rad)."""
    rate_d: tuple[float, float, float] = (0.003, 0.003, 0.0)
    """``MC_*RATE_D`` (normalised torque per rad/s²)."""
    rate_integral_limit: tuple[float, float, float] = (0.3, 0.3, 0.3)
    """``MC_RR_INT_LIM``, ``MC_PR_INT_LIM``, ``MC_YR_INT_LIM`` (normalised torque)."""
    angular_acceleration_cutoff_hz: float = 30.0
    """``IMU_DGYRO_CUTOFF`` (Hz)."""
    yaw_torque_cutoff_hz: float = 2.0
    """``MC_YAW_TQ_CUTOFF`` (Hz)."""
    angular_acceleration_per_unit_torque: tuple[float, float, float] = X500_ANGULAR_ACCELERATION_PER_UNIT_TORQUE
    """A unit of normalised torque's angular acceleration (rad/s², FLU)."""
    gimbal: float = 30.0
    """``k_g``, the gimbal angles' error gain (1/s), as the SE(3) baseline's."""


def px4_gains_for(params: MulticopterParams, gains: Px4Gains = Px4Gains()) -> Px4Gains:
    """``gains`` configured for the vehicle, as its integrator would: ``MPC_TILTMAX_AIR`` at the vehicle file's
    ``max_tilt_deg``, or at the parameter's largest value, 89°, where it gives none (PX4's 45° would not let an
    Alta X hold the 48° tilt of a 30° turn at 18 m/s against its drag), and ``MC_ROLLRATE_MAX`` and
    ``MC_PITCHRATE_MAX`` at its ``max_body_rate_deg_s`` where it gives one."""
    tilt = params.max_tilt_deg if np.isfinite(params.max_tilt_deg) else 89.0
    rates = gains.rate_max_deg_s
    if np.isfinite(params.max_body_rate_deg_s):
        rates = (params.max_body_rate_deg_s, params.max_body_rate_deg_s, rates[2])
    return dataclasses.replace(gains, tilt_max_deg=float(tilt), rate_max_deg_s=tuple(float(r) for r in rates))


def yaw_setpoint(reference: np.ndarray, gravity_m_s2: float, heading_sign: float = 1.0,
                 axes: np.ndarray | None = None, thrust_axis: np.ndarray | None = None) -> tuple[float, float]:
    """The yaw setpoint ``ψ`` (rad, about W's z) and its rate (rad/s) for the camera reference ``v_MC``: PX4's
    attitude setpoint on the thrust axis ``b3`` then puts the camera's y axis ``c2`` in the body's y–z plane,
    where the two-axis gimbal can hold it. Its body x axis is ``heading_sign · (c2 × b3)`` normalised (the
    start's branch, ``InitialState.heading_sign``).

    ``b3`` is ``thrust_axis`` (the cascade's own setpoint, whose integral learns what its model lacks), or the
    reference's own ``normalize(a_x, a_y, g)``; the rate is along the latter, exact from the reference's jerk and
    ``ċ2``. ``axes``: the reference's camera axes, if already computed
    (:func:`~fwemu_drake.models.dfl.aircraft_camera_axes`)."""
    axes = aircraft_camera_axes(reference) if axes is None else axes
    c2 = np.asarray(axes[AXES_ROTATION], dtype=float).reshape(3, 3)[:, 1]
    c2_dot = np.asarray(axes[AXES_C2_RATE], dtype=float)
    a, j = reference[REF_ACCELERATION], reference[REF_JERK]
    thrust = [Jet([a[0], j[0]]), Jet([a[1], j[1]]), Jet([gravity_m_s2, 0.0])]
    c = [Jet([c2[i], c2_dot[i]]) for i in range(3)]
    ratio = c[2] / thrust[2]
    y_x, y_y = heading_sign * (c[0] - ratio * thrust[0]), heading_sign * (c[1] - ratio * thrust[1])
    yaw = (-y_x).arctan2(y_y)  # y_C = (−sin ψ, cos ψ, 0)
    if thrust_axis is None:
        return float(yaw.c[0]), float(yaw.c[1])
    y_C = heading_sign * (c2 - c2[2] / thrust_axis[2] * thrust_axis)
    return math.atan2(-y_C[0], y_C[1]), float(yaw.c[1])


def _shortest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quaternion of the smallest rotation taking the unit vector ``a`` to ``b`` (PX4's ``Quatf(a, b)``)."""
    axis, cosine = np.cross(a, b), float(a @ b)
    if np.linalg.norm(axis) < 1e-9 and cosine < 0.0:  # opposite: half a turn about any normal axis
        normal = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return np.concatenate([[0.0], normal / np.linalg.norm(normal)])
    q = np.concatenate([[cosine + 1.0], axis])
    return q / np.linalg.norm(q)


def _conjugate(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _canonical(q: np.ndarray) -> np.ndarray:
    return q if q[0] >= 0.0 else -q


def attitude_setpoint(thrust_axis: np.ndarray, yaw: float) -> np.ndarray:
    """``R_sp`` from the thrust axis (unit, W) and the yaw (rad), as PX4's ``bodyzToAttitude``: the body x axis
    ``y_C × b3`` with ``y_C = (−sin ψ, cos ψ, 0)``, reversed when the thrust points down."""
    y_C = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    b1 = np.cross(y_C, thrust_axis)
    if thrust_axis[2] < 0.0:
        b1 = -b1
    if abs(thrust_axis[2]) < 1e-6:  # PX4's (0, 0, 1) in NED: down
        b1 = np.array([0.0, 0.0, -1.0])
    b1 /= np.linalg.norm(b1)
    return np.column_stack([b1, np.cross(thrust_axis, b1), thrust_axis])


def rate_setpoint(q: np.ndarray, q_sp: np.ndarray, yaw_rate: float, gains: Px4Gains) -> np.ndarray:
    """PX4's attitude P law (``AttitudeControl::update``): the body rate setpoint (rad/s, FLU) that turns the
    attitude ``q`` (body to W, scalar first) towards ``q_sp``, its tilt first and its yaw at ``yaw_weight``,
    with the yaw rate's feedforward, within the rate limits."""
    R, R_sp = rotation_matrix_from_quaternion(q), rotation_matrix_from_quaternion(q_sp)
    weight = min(max(gains.yaw_weight, 0.0), 1.0)
    p = np.array(gains.attitude_p, dtype=float)
    if weight > 1e-4:
        p[2] /= weight
    reduced = _shortest_rotation(R[:, 2], R_sp[:, 2])
    if abs(reduced[1]) > 1.0 - 1e-5 or abs(reduced[2]) > 1.0 - 1e-5:
        reduced = q_sp
    else:
        reduced = quaternion_product(reduced, q)
    yaw_part = _canonical(quaternion_product(_conjugate(reduced), q_sp))
    w, z = min(max(yaw_part[0], -1.0), 1.0), min(max(yaw_part[3], -1.0), 1.0)
    mixed = quaternion_product(reduced, np.array([math.cos(weight * math.acos(w)), 0.0, 0.0,
                                                  math.sin(weight * math.asin(z))]))
    error = 2.0 * _canonical(quaternion_product(_conjugate(q), mixed))[1:]
    rates = p * error + R.T @ _E3 * yaw_rate
    limits = np.radians(gains.rate_max_deg_s)
    return np.clip(rates, -limits, limits)


def _thrust_axis_and_collective(a_sp: np.ndarray, params: MulticopterParams, gains: Px4Gains):
    """The thrust axis (W), the collective thrust (N) and its gradient in ``a_sp`` (N per m/s², zero where it
    is clamped), with horizontal and vertical acceleration decoupled."""
    m, g = params.mass_kg, params.gravity_m_s2
    axis = np.array([a_sp[0], a_sp[1], g])
    norm = float(np.linalg.norm(axis))
    axis = axis / norm
    tilt, limit = math.acos(min(axis[2], 1.0)), math.radians(gains.tilt_max_deg)
    if tilt > limit:
        horizontal = axis - axis[2] * _E3
        axis = math.cos(limit) * _E3 + math.sin(limit) * horizontal / np.linalg.norm(horizontal)
        collective = m * (g + a_sp[2]) / math.cos(limit)
        gradient = np.array([0.0, 0.0, m / math.cos(limit)])
    else:
        collective = m * (g + a_sp[2]) * norm / g
        gradient = m / g * np.array([(g + a_sp[2]) * a_sp[0] / norm, (g + a_sp[2]) * a_sp[1] / norm, norm])
    rotors = params.rotors
    total = rotors.count * rotors.max_thrust_N if np.isfinite(rotors.max_thrust_N) else math.inf
    low = gains.thrust_min_fraction * total if math.isfinite(total) else 0.0
    if not low <= collective <= total:
        return axis, min(max(collective, low), total), np.zeros(3)
    return axis, collective, gradient


def _velocity_loop(x_M, reference, state, params, gains, speed_max_m_s):
    """The velocity setpoint's error ``e_v`` (m/s), the acceleration setpoint (m/s²), the velocity integral's
    rate (m/s³) and the velocity's derivative estimate (m/s²), all in W, and whether the speed cap binds."""
    p, v = x_M[POSITION], x_M[VELOCITY]
    k_p, k_vp = np.asarray(gains.position), np.asarray(gains.velocity_p)
    k_vi, k_vd = np.asarray(gains.velocity_i), np.asarray(gains.velocity_d)
    w_v = 2.0 * math.pi * gains.velocity_derivative_cutoff_hz
    v_sp = reference[REF_VELOCITY] + k_p * (reference[REF_POSITION] - p)
    speed = float(np.linalg.norm(v_sp))
    capped = speed > speed_max_m_s
    if capped:
        v_sp = v_sp * (speed_max_m_s / speed)
    e_v = v_sp - v
    v_dot_estimate = w_v * (v - state[PX4_VELOCITY_FILTER])
    integral = state[PX4_VELOCITY_INTEGRAL]
    a_sp = reference[REF_ACCELERATION] + k_vp * e_v + integral - k_vd * v_dot_estimate
    integral_rate = k_vi * e_v
    g = params.gravity_m_s2
    if (integral[2] >= g and integral_rate[2] > 0.0) or (integral[2] <= -g and integral_rate[2] < 0.0):
        integral_rate[2] = 0.0
    return e_v, a_sp, integral_rate, v_dot_estimate, capped


def _acceleration_setpoint_rate(x_M, reference, gains, v_dot, integral_rate, v_dot_estimate, capped):
    """The rate of :func:`_velocity_loop` 's acceleration setpoint (m/s³, W) when the velocity changes at
    ``v_dot`` (m/s²): the reference's jerk, the P term's rate (the setpoint's without the speed cap), the
    integral's and the D term's through its filter."""
    k_p, k_vp = np.asarray(gains.position), np.asarray(gains.velocity_p)
    w_v = 2.0 * math.pi * gains.velocity_derivative_cutoff_hz
    v_sp_dot = np.zeros(3) if capped else reference[REF_ACCELERATION] + k_p * (reference[REF_VELOCITY] - x_M[VELOCITY])
    return (reference[REF_JERK] + k_vp * (v_sp_dot - v_dot) + integral_rate
            - np.asarray(gains.velocity_d) * w_v * (v_dot - v_dot_estimate))


def px4_cascade(x_M: np.ndarray, reference: np.ndarray, state: np.ndarray, params: MulticopterParams,
                gains: Px4Gains = Px4Gains(),
                heading_sign: float = 1.0) -> tuple[float, np.ndarray, np.ndarray, float, np.ndarray]:
    """The cascade's commands and its state's rate (floats): the collective thrust ``f`` (N), the body torque
    ``M`` (N·m, FLU), the gimbal's rates ``[φ̇_G, θ̇_G]`` (rad/s), the thrust's rate ``ḟ`` (N/s) its model gives
    (approximate while the speed cap binds: the capped setpoint's turning is left out),
    and ``ẋ_c`` (:data:`~fwemu_drake.layouts.PX4_CASCADE_STATE_SIZE`, the ``PX4_*`` slices of
    :mod:`~fwemu_drake.layouts`).

    Args:
        x_M: the multicopter state (15).
        reference: the camera reference ``v_MC`` (25), of which it reads the position, velocity, acceleration,
            jerk (the yaw rate's feedforward and ``ḟ``) and the camera's attitude and rate.
        state: the cascade's own state ``x_c``.
        params: the multicopter (mass, inertia, gravity, rotors, speed limit).
        gains: PX4's gains.
        heading_sign: the start's branch of the body's heading (:func:`yaw_setpoint`).
    """
    m, g = params.mass_kg, params.gravity_m_s2
    speed_max = params.max_speed_m_s if np.isfinite(params.max_speed_m_s) else math.inf
    e_v, a_sp, velocity_integral_rate, v_dot_estimate, capped = _velocity_loop(
        x_M, reference, state, params, gains, speed_max)
    axis, f, gradient = _thrust_axis_and_collective(a_sp, params, gains)
    q = x_M[QUATERNION] / np.linalg.norm(x_M[QUATERNION])
    R, w = rotation_matrix_from_quaternion(q), x_M[ANGULAR_VELOCITY]
    axes = aircraft_camera_axes(reference)
    yaw, yaw_rate = yaw_setpoint(reference, g, heading_sign, axes, axis)
    q_sp = quaternion_from_rotation_matrix(attitude_setpoint(axis, yaw))
    rate_sp = rate_setpoint(q, q_sp, yaw_rate, gains)
    # The rate PID, in angular accelerations: PX4's normalised torque times its authority.
    authority = np.asarray(gains.angular_acceleration_per_unit_torque)
    w_r = 2.0 * math.pi * gains.angular_acceleration_cutoff_hz
    angular_acceleration = w_r * (w - state[PX4_RATE_FILTER])
    e_w = rate_sp - w
    rate_integral = state[PX4_RATE_INTEGRAL]
    commanded = authority * (np.asarray(gains.rate_p) * e_w - np.asarray(gains.rate_d) * angular_acceleration) \
        + rate_integral
    factor = np.maximum(0.0, 1.0 - (e_w / math.radians(400.0)) ** 2)
    rate_integral_rate = authority * np.asarray(gains.rate_i) * factor * e_w
    limit = authority * np.asarray(gains.rate_integral_limit)
    rate_integral_rate[((rate_integral >= limit) & (rate_integral_rate > 0.0))
                       | ((rate_integral <= -limit) & (rate_integral_rate < 0.0))] = 0.0
    raw = np.asarray(params.inertia_diagonal_kg_m2) * commanded
    torque = np.array([raw[0], raw[1], state[PX4_YAW_TORQUE]])
    yaw_torque_rate = 2.0 * math.pi * gains.yaw_torque_cutoff_hz * (raw[2] - state[PX4_YAW_TORQUE])
    # ḟ along the model (no drag): v̇ = f/m b3 − g e3.
    a_sp_dot = _acceleration_setpoint_rate(x_M, reference, gains, f / m * R[:, 2] - g * _E3,
                                           velocity_integral_rate, v_dot_estimate, capped)
    R_WA = np.asarray(axes[AXES_ROTATION], dtype=float).reshape(3, 3)
    angles, rates = gimbal_angles_and_rates(R, w, R_WA, reference[REF_ANGULAR_VELOCITY])
    current = np.array([x_M[GIMBAL_ROLL], x_M[GIMBAL_PITCH]])
    state_rate = np.zeros(PX4_CASCADE_STATE_SIZE)
    state_rate[PX4_VELOCITY_INTEGRAL] = velocity_integral_rate
    state_rate[PX4_VELOCITY_FILTER] = v_dot_estimate
    state_rate[PX4_RATE_INTEGRAL] = rate_integral_rate
    state_rate[PX4_RATE_FILTER] = angular_acceleration
    state_rate[PX4_YAW_TORQUE] = yaw_torque_rate
    return float(f), torque, rates + gains.gimbal * (angles - current), float(gradient @ a_sp_dot), state_rate


def px4_cascade_start(x_M: np.ndarray, reference: np.ndarray, params: MulticopterParams,
                      gains: Px4Gains = Px4Gains(), heading_sign: float = 1.0,
                      thrust_N: float | None = None) -> np.ndarray:
    """The cascade's state at a start in steady flight (``ω̇ = 0``), as if it had flown it long enough to settle:
    its filters at the state's velocity and body rate (no derivative), and the yaw torque at the value its law
    asks there.

    With ``thrust_N`` (the start's collective thrust, N, along the body's z axis) its integrals hold what its
    model lacks there: the velocity loop's the acceleration the thrust gives beyond the reference's (the drag),
    through its decoupled thrust mapping; the rate loop's the gyroscopic torque ``ω × Jω`` per inertia. Without
    it they are zero."""
    state = np.zeros(PX4_CASCADE_STATE_SIZE)
    state[PX4_VELOCITY_FILTER], state[PX4_RATE_FILTER] = x_M[VELOCITY], x_M[ANGULAR_VELOCITY]
    if thrust_N is not None:
        m, g = params.mass_kg, params.gravity_m_s2
        force = thrust_N * rotation_matrix_from_quaternion(x_M[QUATERNION] / np.linalg.norm(x_M[QUATERNION]))[:, 2]
        needed = np.array([g * force[0] / force[2], g * force[1] / force[2], force[2] / m - g])
        state[PX4_VELOCITY_INTEGRAL] = needed - reference[REF_ACCELERATION]
        state[PX4_VELOCITY_INTEGRAL][2] = min(max(state[PX4_VELOCITY_INTEGRAL][2], -g), g)
        w, J = x_M[ANGULAR_VELOCITY], np.asarray(params.inertia_diagonal_kg_m2)
        limit = np.asarray(gains.angular_acceleration_per_unit_torque) * np.asarray(gains.rate_integral_limit)
        state[PX4_RATE_INTEGRAL] = np.clip(np.cross(w, J * w) / J, -limit, limit)
    rate = px4_cascade(x_M, reference, state, params, gains, heading_sign)[4]
    cutoff = 2.0 * math.pi * gains.yaw_torque_cutoff_hz
    state[PX4_YAW_TORQUE] = rate[PX4_YAW_TORQUE] / cutoff  # the raw yaw torque: its filter's rate from zero
    return state
