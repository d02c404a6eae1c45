"""The reference governor's model: the camera position offset it adds, and what the vehicle's limits ask of it.

The governor (:class:`~fwemu_drake.systems.ReferenceGovernor`) flies the multicopter on ``p_AC + e`` instead
of the camera reference ``p_AC``, with the camera's attitude reference untouched. This module owns the pieces
that are equations, not solvers:

- the offset's dynamics, a chain of four integrators per axis driven by its snap ``u`` held over each period,
  ``ξ = [e, ė, ë, e⃛]`` (12; m … m/s³, W) and its exact discretisation (:func:`offset_chain`);
- the reference's prediction over the horizon from its own derivatives at the present, a Taylor polynomial
  with the snap held (:func:`predicted_reference`; causal: it reads nothing of the future);
- the limits the governor keeps (:class:`GovernorLimits`) and the force the multicopter's thrust must give,
  ``F = m (p̈ + g e3) − F_drag(ṗ)`` (N, W), with the drag linearised about the reference
  (:func:`thrust_force_model`).

The law tracks the governed reference exactly (its position feedforward is the sum's snap), so the camera's
attitude stays exact wherever the gimbal's range allows, and the offset is the camera position error.
"""

import dataclasses
import math

import numpy as np

from ..layouts import REF_ACCELERATION, REF_JERK, REF_POSITION_DERIVATIVES, REF_SNAP, REF_VELOCITY
from .drag import DragCoefficients, drag_force_of
from .params import MulticopterParams, ParameterError

OFFSET_STATE_SIZE = 12
"""``ξ = [e, ė, ë, e⃛]`` (3 each)."""
OFFSET_POSITION, OFFSET_VELOCITY, OFFSET_ACCELERATION, OFFSET_JERK = (slice(3 * k, 3 * k + 3) for k in range(4))


@dataclasses.dataclass(frozen=True)
class GovernorLimits:
    """What the governor keeps the governed flight within (from the vehicle file, less the margin)."""

    mass_kg: float
    gravity_m_s2: float
    thrust_min_N: float
    """The collective thrust's floor (N)."""
    thrust_max_N: float
    """Its ceiling (N): the rotors' total, less the margin."""
    speed_max_m_s: float
    body_rate_max_rad_s: float
    """The tilting part of the body rate, ``|ȷ⊥| / |f|``, is kept below this (rad/s)."""
    thrust_rate_max_N_s: float
    """The collective thrust's rate ``|Ṫ| ≈ m |ȷ·F̂|`` is kept below this (N/s)."""
    gimbal_roll_max_rad: float = math.inf
    """``|φ_G|`` is kept below this (rad), through ``|c2·F| ≤ sin(φ_max) F̂·F``; inf: not kept."""
    gimbal_pitch_range_rad: tuple[float, float] = (-math.inf, math.inf)
    """``θ_G = atan2(−F·c1, F·c3)`` (at zero gimbal roll) is kept in this range (rad); infinite: not kept."""


THRUST_RISE_TIME_S = 0.25
"""The time the governed collective thrust may take to cross its whole range, at the least (s; an assumption:
five of the Alta X's 50 ms motor time constants, so that the lagging rotors follow it), which sets its rate
limit."""


def governor_limits_of(params: MulticopterParams, min_thrust_to_weight: float, fallback_body_rate_deg_s: float,
                       margin: float) -> GovernorLimits:
    """The limits the governor keeps, from the vehicle file as ``fwemu check`` reads it
    (:func:`~fwemu_drake.run.feasibility.vehicle_limits`; a test holds the two together): the collective thrust
    within ``[min_thrust_to_weight · m g, count × max_thrust_N]``, the speed below ``max_speed_m_s`` and the body
    rate below ``max_body_rate_deg_s`` (else ``fallback_body_rate_deg_s``), each with ``margin`` of its span kept
    inside, the thrust's rate below ``(1 − 2 margin)`` of that range per :data:`THRUST_RISE_TIME_S`, and the
    gimbal's roll and pitch within their ranges less ``margin`` of each span, where the file gives them.

    Raises:
        ParameterError: the vehicle file states no rotor thrust or speed limit.
    """
    rotors = params.rotors
    if not (math.isfinite(rotors.max_thrust_N) and math.isfinite(params.max_speed_m_s)):
        raise ParameterError("'governor': the vehicle file states no 'rotors.max_thrust_N' or 'max_speed_m_s' to "
                             "keep within")
    weight = params.mass_kg * params.gravity_m_s2
    low, high = min_thrust_to_weight * weight, rotors.max_thrust_N * rotors.count
    rate = params.max_body_rate_deg_s if math.isfinite(params.max_body_rate_deg_s) else fallback_body_rate_deg_s
    gimbal = params.gimbal_limits
    roll_low, roll_high = gimbal.roll_range_deg
    pitch_low, pitch_high = gimbal.pitch_range_deg
    roll_max = min(abs(roll_low), abs(roll_high)) - margin * (roll_high - roll_low)
    pitch = (math.radians(pitch_low + margin * (pitch_high - pitch_low)),
             math.radians(pitch_high - margin * (pitch_high - pitch_low)))
    kept = {"gimbal_roll_max_rad": math.radians(roll_max)} if math.isfinite(roll_max) else {}
    if all(math.isfinite(p) for p in pitch):
        kept["gimbal_pitch_range_rad"] = pitch
    return GovernorLimits(**kept,
        mass_kg=params.mass_kg, gravity_m_s2=params.gravity_m_s2,
        thrust_min_N=low + margin * (high - low), thrust_max_N=high - margin * (high - low),
        speed_max_m_s=params.max_speed_m_s * (1.0 - margin), body_rate_max_rad_s=math.radians(rate * (1.0 - margin)),
        thrust_rate_max_N_s=(1.0 - 2.0 * margin) * (high - low) / THRUST_RISE_TIME_S)


def offset_chain(period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Φ, Γ)``: ``ξ(t + h) = Φ ξ(t) + Γ u`` for the snap ``u`` (m/s⁴, W) held over ``h = period_s`` (exact)."""
    h = period_s
    chain = np.array([[1.0, h, h**2 / 2, h**3 / 6], [0.0, 1.0, h, h**2 / 2], [0.0, 0.0, 1.0, h],
                      [0.0, 0.0, 0.0, 1.0]])
    drive = np.array([h**4 / 24, h**3 / 6, h**2 / 2, h])
    return np.kron(chain, np.eye(3)), np.kron(drive[:, None], np.eye(3))


def predicted_reference(reference: np.ndarray, times_s: np.ndarray) -> dict[str, np.ndarray]:
    """The reference's velocity, acceleration and jerk (3, K; W) at ``times_s`` ahead of now, from its own
    derivatives now with its snap held: causal."""
    tau = np.asarray(times_s, dtype=float)[None, :]
    v, a, j, s = (np.asarray(reference, dtype=float)[part][:, None]
                  for part in (REF_VELOCITY, REF_ACCELERATION, REF_JERK, REF_SNAP))
    return {"velocity": v + a * tau + j * tau**2 / 2 + s * tau**3 / 6,
            "acceleration": a + j * tau + s * tau**2 / 2, "jerk": j + s * tau}


def thrust_force_model(acceleration_W: np.ndarray, velocity_W: np.ndarray, limits: GovernorLimits,
                       coefficients: DragCoefficients | None, R_WM: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(F, ∂F/∂v)``: the force the thrust must give at this acceleration and velocity (N, W), and its change with
    the velocity (N/(m/s)), with the drag in the body axes ``R_WM`` held (central differences, 1e-4 m/s)."""
    m, g = limits.mass_kg, limits.gravity_m_s2
    gravity = np.array([0.0, 0.0, m * g])
    if coefficients is None:
        return m * np.asarray(acceleration_W, dtype=float) + gravity, np.zeros((3, 3))

    def drag_W(v: np.ndarray) -> np.ndarray:
        return R_WM @ np.array(drag_force_of(list(R_WM.T @ v), coefficients), dtype=float)

    v = np.asarray(velocity_W, dtype=float)
    step = 1e-4
    jacobian = np.column_stack([(drag_W(v + step * e) - drag_W(v - step * e)) / (2 * step) for e in np.eye(3)])
    return m * np.asarray(acceleration_W, dtype=float) + gravity - drag_W(v), -jacobian


def camera_axes_ahead(R_WA: np.ndarray, w_A: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """``R_WA`` at ``times_s`` ahead (K, 3, 3), turning at the body rate ``w_A`` (rad/s) held (Rodrigues)."""
    angle_rate = float(np.linalg.norm(w_A))
    axis = w_A / angle_rate if angle_rate > 0.0 else np.zeros(3)
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    turns = [np.eye(3) + np.sin(angle_rate * t) * K + (1.0 - np.cos(angle_rate * t)) * K @ K for t in times_s]
    return np.array([R_WA @ turn for turn in turns])


def gimbal_rows(R_WA: np.ndarray, limits: GovernorLimits, direction: np.ndarray) -> list[np.ndarray]:
    """Rows ``n`` with ``n·F ≤ 0`` for each kept gimbal limit at the camera attitude ``R_WA``: the pitch's range
    as a wedge in the camera's x–z plane, and the roll's as ``±c2·F − sin(φ_max) F̂·F ≤ 0`` about the force's
    direction ``direction``."""
    c1, c2, c3 = R_WA[:, 0], R_WA[:, 1], R_WA[:, 2]
    rows = []
    low, high = limits.gimbal_pitch_range_rad
    if math.isfinite(low):
        rows += [np.cos(low) * c1 + np.sin(low) * c3, -(np.cos(high) * c1 + np.sin(high) * c3)]
    if math.isfinite(limits.gimbal_roll_max_rad):
        s = math.sin(limits.gimbal_roll_max_rad)
        rows += [c2 - s * direction, -c2 - s * direction]
    return rows


def unit(vector: np.ndarray) -> np.ndarray:
    """``vector / |vector|`` (the vector itself where it is zero)."""
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 0.0 else vector


def within_limits(force_N: np.ndarray, velocity_W: np.ndarray, jerk_W: np.ndarray, limits: GovernorLimits,
                  camera_axes: np.ndarray) -> bool:
    """Whether forces (3, K), velocities and jerks along a flight, with the camera's attitudes there (K, 3, 3), are
    within the limits: the thrust's range and rate ``m |ȷ·F̂|``, the speed, the tilting body rate
    ``|ȷ⊥| / (|F|/m)`` and the gimbal's (:func:`gimbal_rows`)."""
    for k in range(force_N.shape[1]):
        if any(row @ force_N[:, k] > 0.0 for row in gimbal_rows(camera_axes[k], limits, unit(force_N[:, k]))):
            return False
    thrust = np.linalg.norm(force_N, axis=0)
    along = np.sum(jerk_W * force_N, axis=0) / np.where(thrust > 0.0, thrust, 1.0)
    perpendicular = np.sqrt(np.maximum(np.sum(jerk_W**2, axis=0) - along**2, 0.0))
    rate = perpendicular * limits.mass_kg / np.where(thrust > 0.0, thrust, math.inf)
    return bool(np.all(thrust <= limits.thrust_max_N) and np.all(thrust >= limits.thrust_min_N)
                and np.all(np.abs(along) * limits.mass_kg <= limits.thrust_rate_max_N_s)
                and np.all(np.linalg.norm(velocity_W, axis=0) <= limits.speed_max_m_s)
                and np.all(rate <= limits.body_rate_max_rad_s))


def _clipped(vector: np.ndarray, bound: float) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector if norm <= bound else vector * (bound / norm)


def feasible_start_offset(reference: np.ndarray, limits: GovernorLimits, coefficients: DragCoefficients | None,
                          R_WM: np.ndarray) -> np.ndarray:
    """``ξ(0)`` (12): the smallest offset, derivative by derivative, that puts the governed reference's start
    within the limits: no position offset; the speed brought down to its limit along the velocity; the force's
    magnitude into the thrust's range along its direction; the jerk's parts along and across the force clipped to
    the thrust's rate and the body rate. Zero where the reference's start is within them."""
    reference = np.asarray(reference, dtype=float)
    v, a, j = reference[REF_VELOCITY], reference[REF_ACCELERATION], reference[REF_JERK]
    speed = float(np.linalg.norm(v))
    velocity_offset = -(speed - limits.speed_max_m_s) * unit(v) if speed > limits.speed_max_m_s else np.zeros(3)
    force, _ = thrust_force_model(a, v + velocity_offset, limits, coefficients, R_WM)
    thrust = float(np.linalg.norm(force))
    target = min(max(thrust, limits.thrust_min_N), limits.thrust_max_N)
    acceleration_offset = (target - thrust) / limits.mass_kg * unit(force)
    direction = unit(force)
    along, across = direction @ j, j - (direction @ j) * direction
    along_max = limits.thrust_rate_max_N_s / limits.mass_kg
    across_max = limits.body_rate_max_rad_s * target / limits.mass_kg
    within = abs(along) <= along_max and float(np.linalg.norm(across)) <= across_max
    jerk_offset = np.zeros(3) if within else (min(max(along, -along_max), along_max) * direction
                                              + _clipped(across, across_max) - j)
    return np.concatenate([np.zeros(3), velocity_offset, acceleration_offset, jerk_offset])


def with_offset(reference: np.ndarray, offset: np.ndarray, snap: np.ndarray | None = None) -> np.ndarray:
    """The reference (25) with ``[e, ė, ë, e⃛]`` (12) and the snap (3; default 0) added to ``p_AC`` and its four
    derivatives."""
    governed = np.array(reference, dtype=float, copy=True)
    governed[REF_POSITION_DERIVATIVES] += np.concatenate([offset, np.zeros(3) if snap is None else snap])
    return governed
