"""What the multicopter's controller knows of its state: noisy, sampled measurements and the estimator that
filters them (pure equations).

This module owns :func:`measured_state` (the state as the sensors report it: GNSS position and velocity,
the AHRS attitude, the gyros' rates and the gimbal's encoders, each with additive Gaussian noise) and
:func:`estimator_rates`, the continuous-time estimator a real vehicle would run on them: the nominal model
predicts, and each measured quantity corrects its estimate at its own rate. The Drake systems are
:class:`~fwemu_drake.systems.state_measurement.StateMeasurement` and
:class:`~fwemu_drake.systems.state_estimator.StateEstimator`; ``docs/model.md`` has the derivation.

The estimator, with ``l_p, l_v, l_q, l_ω, l_g`` its correction rates (1/s), ``(·)_m`` the measurements:

- ``p̂̇ = v̂ + l_p (p_m − p̂)``;
- ``v̂̇ = (T/m) b̂3 − g e3 + R̂ f(R̂ᵀ v̂)/m + l_v (v_m − v̂)`` (the nominal model with its drag, still air);
- ``q̂̇ = ½ q̂ ⊗ (ω̂ + l_q δθ)``, ``δθ = 2 sign(w) vec(q̂* ⊗ q_m)`` the attitude error in body axes;
- ``ω̂̇ = J⁻¹ (τ − ω̂ × J ω̂) + l_ω (ω_m − ω̂)``;
- ``ĝ̇ = ġ_cmd + l_g (g_m − ĝ)`` for the gimbal's joints.

``T`` is the compensator's thrust and ``τ``, ``ġ_cmd`` the controller's commands, all known on board.
Scalar-generic (float, AutoDiffXd, Expression).
"""

import dataclasses
import math

import numpy as np

from ..layouts import (
    ANGULAR_VELOCITY,
    GIMBAL_ANGLES,
    NOISE_ANGULAR_VELOCITY,
    NOISE_ATTITUDE,
    NOISE_GIMBAL,
    NOISE_POSITION,
    NOISE_VELOCITY,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from ..numerics.rotation import quaternion_product, quaternion_rate, rotation_matrix_from_quaternion
from .multicopter import angular_acceleration, translational_acceleration
from .params import MulticopterParams


@dataclasses.dataclass
class EstimatorRates:
    """The estimator's correction rates (1/s, positive): position, velocity, attitude, body rate, gimbal
    (``multicopter.sensing.estimator`` in a scenario)."""

    position: float = 4.0
    velocity: float = 8.0
    attitude: float = 10.0
    angular_velocity: float = 40.0
    gimbal: float = 40.0


def measured_state(x_M: np.ndarray, noise: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """The state as measured (15): ``x_M`` with the noise ``σ ∘ n`` added (``n`` standard normal,
    :data:`~fwemu_drake.layouts.SensorNoiseSample`); the attitude's noise is a body-axes rotation
    ``q ⊗ [1, n_θ/2]/‖·‖`` (its angle exact to third order in ``|n_θ|``). ``sigma`` (14): m, m/s, rad, rad/s, rad."""
    scaled = np.array([noise[i] * sigma[i] for i in range(len(sigma))])
    half = scaled[NOISE_ATTITUDE] * 0.5
    inverse_norm = 1.0 / np.sqrt(1.0 + half[0] * half[0] + half[1] * half[1] + half[2] * half[2])
    rotation = np.array([inverse_norm, half[0] * inverse_norm, half[1] * inverse_norm, half[2] * inverse_norm])
    measured = np.array(x_M, copy=True)
    measured[POSITION] = x_M[POSITION] + scaled[NOISE_POSITION]
    measured[QUATERNION] = quaternion_product(x_M[QUATERNION], rotation)
    measured[VELOCITY] = x_M[VELOCITY] + scaled[NOISE_VELOCITY]
    measured[ANGULAR_VELOCITY] = x_M[ANGULAR_VELOCITY] + scaled[NOISE_ANGULAR_VELOCITY]
    measured[GIMBAL_ANGLES] = x_M[GIMBAL_ANGLES] + scaled[NOISE_GIMBAL]
    return measured


def estimator_rates(estimate: np.ndarray, measured: np.ndarray, thrust: object, torque: np.ndarray,
                    gimbal_rate: np.ndarray, params: MulticopterParams, rates: EstimatorRates,
                    age_s: object = 0.0) -> np.ndarray:
    """The estimate's derivative (15) of the module's estimator. ``estimate`` and ``measured`` are two-axis
    states (15); ``thrust`` (N), ``torque`` (N·m, body), ``gimbal_rate`` (2, rad/s) are the commands.

    ``age_s`` is how old the held measurement is (s: the latency plus the time since its sample). The
    measurement is first carried forward by its age with its own rates (to first order): ``p_m + v_m age``,
    ``q_m ⊗ [1, ω_m age/2]``, ``v_m + a(x̂) age``, ``ω_m + ω̇(x̂, τ) age``, ``g_m + ġ_cmd age``, so that neither the
    hold nor the latency biases the estimate of a moving vehicle (52 m/s held for 2.5 ms is 0.13 m)."""
    q, v, w = estimate[QUATERNION], estimate[VELOCITY], estimate[ANGULAR_VELOCITY]
    inverse_norm_squared = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    acceleration = translational_acceleration(rotation_matrix_from_quaternion(q), v, thrust, params)
    half_turn = measured[ANGULAR_VELOCITY] * (0.5 * age_s)
    q_m = quaternion_product(measured[QUATERNION], np.array([1.0 + 0.0 * half_turn[0], *half_turn]))
    conjugate = np.array([q[0], -q[1], -q[2], -q[3]])
    error = quaternion_product(conjugate, q_m)
    sign = 1.0 if not isinstance(error[0], float) or error[0] >= 0.0 else -1.0
    attitude_error = error[1:] * (2.0 * sign * inverse_norm_squared / (q_m[0] * q_m[0] + q_m[1] * q_m[1]
                                                                       + q_m[2] * q_m[2] + q_m[3] * q_m[3]) ** 0.5)
    w_rate = angular_acceleration(w, torque, params)
    return np.concatenate([  # in the state's order (MulticopterState): p, q, v, ω, gimbal
        v + (measured[POSITION] + measured[VELOCITY] * age_s - estimate[POSITION]) * rates.position,
        quaternion_rate(q, w + attitude_error * rates.attitude),
        acceleration + (measured[VELOCITY] + acceleration * age_s - v) * rates.velocity,
        w_rate + (measured[ANGULAR_VELOCITY] + w_rate * age_s - w) * rates.angular_velocity,
        np.asarray(gimbal_rate) + (measured[GIMBAL_ANGLES] + np.asarray(gimbal_rate) * age_s
                                   - estimate[GIMBAL_ANGLES]) * rates.gimbal,
    ])


def standard_deviations(position_m: float, velocity_m_s: float, attitude_deg: float,
                        angular_velocity_deg_s: float, gimbal_angle_deg: float) -> np.ndarray:
    """The noise's standard deviations (14, :data:`~fwemu_drake.layouts.SensorNoiseSample`) in SI units."""
    return np.concatenate([np.full(3, position_m), np.full(3, math.radians(attitude_deg)),
                           np.full(3, velocity_m_s), np.full(3, math.radians(angular_velocity_deg_s)),
                           np.full(2, math.radians(gimbal_angle_deg))])
