"""The lever arm's stable inversion for a scenario: the aircraft flown ahead over the whole schedule.

This module owns :func:`lever_arm_preview_of` (the reference sampled on the
preview grid and :func:`~fwemu_drake.models.lever_arm_preview.solve_lever_arm_preview`
solved on it) and :func:`with_lever_arm_preview` (a resolved scenario carrying
that solution, its multicopter started on it).
"""

import dataclasses
import math

import numpy as np

from ..layouts import REF_ACCELERATION, REF_JERK, REF_SNAP
from ..models.camera_reference import FastCameraReference
from ..models.lever_arm_preview import (
    PREVIEW_STEP_S,
    STENCIL_POINTS,
    LeverArmPreview,
    LeverArmPreviewError,
    pivot_offset,
    solve_lever_arm_preview,
)
from ..scenario.resolve import ResolvedScenario
from .aircraft import fly_to_knots
from .limits import STOP_REASONS
from .log import SimulationStopped, StopKind

PREVIEW_AIRCRAFT_ACCURACY = 1e-10
"""The aircraft's flight ahead: error-controlled RK5 at this relative accuracy."""


def _planned_camera_roll(roll0: float, reference: np.ndarray, rotations: np.ndarray, gravity_m_s2: float,
                         gain: float, h: float) -> np.ndarray:
    """The three-axis planner's ``γ*`` at the nodes (s apart ``h``), by RK4 on ``γ̇* = k σ2 σ3``, ``σ = Rx(γ*)
    R_WAᵀ f̂``, ``f = p̈_AC + g e3``; the midpoints' ``R_WA`` and ``f`` from each node's series (``R_k`` to the
    third, the camera's snap)."""
    def rates(R: np.ndarray, f: np.ndarray) -> np.ndarray:  # s = R_WAᵀ f̂ at many points: (3, 3, M), (3, M)
        return np.einsum("abn,an->bn", R, f / np.linalg.norm(f, axis=0))

    f = reference[REF_ACCELERATION] + np.array([[0.0], [0.0], [gravity_m_s2]])
    half = 0.5 * h
    R_mid = sum(rotations[k] * half ** k for k in range(rotations.shape[0]))
    f_mid = f + reference[REF_JERK] * half + reference[REF_SNAP] * (0.5 * half * half)
    s_node, s_mid = rates(rotations[0], f), rates(R_mid, f_mid)

    def rate(gamma: float, s: np.ndarray) -> float:
        c, si = math.cos(gamma), math.sin(gamma)
        return gain * (c * s[1] - si * s[2]) * (si * s[1] + c * s[2])

    roll = np.empty(s_node.shape[1])
    roll[0] = roll0
    for i in range(len(roll) - 1):
        g = roll[i]
        k1 = rate(g, s_node[:, i])
        k2 = rate(g + half * k1, s_mid[:, i])
        k3 = rate(g + half * k2, s_mid[:, i])
        k4 = rate(g + h * k3, s_node[:, i + 1])
        roll[i + 1] = g + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    return roll


def lever_arm_preview_of(resolved: ResolvedScenario) -> LeverArmPreview:
    """Flies the aircraft over the whole run and solves the lever arm's stable inversion on its reference.

    The grid divides the run into equal steps of at most
    :data:`~fwemu_drake.models.lever_arm_preview.PREVIEW_STEP_S`; one flight of the
    aircraft samples its state at every node. The preview ends early where the
    aircraft's flight stops (its airspeed limit), or just before the ``t_G = 0``
    body's path crosses the scenario's limits on the gimbal's roll, the thrust or
    ``κ``, where the inversion has no regular solution (``end_reason``; the run then
    stops there by name).

    Raises:
        SimulationStopped: the inversion has no regular solution (``singular: lever arm preview``).
    """
    duration = resolved.scenario.duration_s
    steps = max(STENCIL_POINTS, int(math.ceil(duration / PREVIEW_STEP_S - 1e-9)))
    h = duration / steps
    flight = fly_to_knots(resolved, np.array([0.0, duration]), PREVIEW_AIRCRAFT_ACCURACY, sample_period_s=h)
    times, states = flight.knots, flight.states
    if len(times) < STENCIL_POINTS + 1:
        raise SimulationStopped(f"{STOP_REASONS[7]}: the aircraft flew only {times[-1]:.4f} s "
                                f"({flight.stop})", float(times[-1]), kind=StopKind.SINGULAR)
    controls = resolved.pilot.values(times)
    reference, _, rotations = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m
                                                  ).taylor_data(states, controls, resolved.wind_W)
    t_C = resolved.camera_offset_C
    pivot_acceleration = reference[REF_ACCELERATION] - 2.0 * np.einsum("abn,b->an", rotations[2], t_C)
    R_WA = rotations[0]  # (3, 3, M)
    c2, c3 = R_WA[:, 1, :], R_WA[:, 2, :]
    g = resolved.multicopter.gravity_m_s2
    if resolved.gimbal == "three_axis":
        roll = _planned_camera_roll(resolved.start.planned_camera_roll, reference, rotations, g,
                                    resolved.feedback.camera_roll_planner_rate, h)
        d2 = np.cos(roll) * c2 - np.sin(roll) * c3
    else:
        d2 = c2
    # The grid stops short of the first singularity on the t_G = 0 body's path (the scenario's own limits on
    # the gimbal's roll, the thrust and κ), where the inversion has no regular solution: the run stops there.
    f = pivot_acceleration + np.array([[0.0], [0.0], [g]])
    norm = np.linalg.norm(f, axis=0)
    limits = resolved.scenario.limits
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_roll = np.linalg.norm(np.cross(d2.T, (f / norm).T), axis=1)
    locked = ~(cos_roll >= limits.min_abs_cos_gimbal_roll)
    unloaded = ~(norm / g >= limits.min_thrust_to_weight)
    with np.errstate(invalid="ignore", divide="ignore"):  # κ of the t_G = 0 body's offset, as the target reports it
        plain = pivot_offset(f.T, d2.T, resolved.multicopter_camera_lever_arm_m, resolved.start.heading_sign)
        kappa = np.zeros(len(times))
        kappa[1:-1] = np.linalg.norm(plain[:-2] - 2.0 * plain[1:-1] + plain[2:], axis=1) / (h * h) / norm[1:-1]
    fast = ~(kappa < limits.max_lever_arm_kappa)
    end_reason = ""
    if np.any(locked | unloaded | fast):
        k = int(np.argmax(locked | unloaded | fast))
        end_reason = (f"the gimbal's lock (|cos φ_G| < {limits.min_abs_cos_gimbal_roll}) at {times[k]:.4f} s"
                      if locked[k] else
                      f"a thrust-to-weight below {limits.min_thrust_to_weight} at {times[k]:.4f} s" if unloaded[k]
                      else f"κ ≥ {limits.max_lever_arm_kappa} at {times[k]:.4f} s")
        if k < STENCIL_POINTS + 1:  # no room for a preview: the run would stop at its first steps
            if fast[k] and not (locked[k] or unloaded[k]):
                raise SimulationStopped(f"{STOP_REASONS[6]} reaches {kappa[k]:.4g} at {times[k]:.4f} s on the "
                                        f"reference's path (≥ limits.max_lever_arm_kappa = "
                                        f"{limits.max_lever_arm_kappa}), before the stable inversion can start",
                                        float(times[k]), kind=StopKind.INFEASIBLE)
            raise SimulationStopped(f"{STOP_REASONS[7]}: {end_reason}, before it can start", float(times[k]),
                                    kind=StopKind.SINGULAR)
        times, pivot_acceleration, d2 = times[:k], pivot_acceleration[:, :k], d2[:, :k]
    elif flight.stop:
        end_reason = f"the aircraft's stop ({flight.stop}) at {times[-1]:.4f} s"
    try:
        return solve_lever_arm_preview(times, pivot_acceleration.T, d2.T, resolved.multicopter_camera_lever_arm_m,
                                       g, resolved.start.heading_sign, end_reason)
    except LeverArmPreviewError as e:
        raise SimulationStopped(f"{STOP_REASONS[7]}: {e}", 0.0, kind=StopKind.SINGULAR) from None


def with_lever_arm_preview(resolved: ResolvedScenario) -> ResolvedScenario:
    """``resolved`` with its lever arm's stable inversion solved (:func:`lever_arm_preview_of`) and its
    multicopter started on it; unchanged if it needs none or already has one."""
    if resolved.lever_arm_compensation != "preview" or resolved.lever_arm_preview is not None:
        return resolved
    preview = lever_arm_preview_of(resolved)
    with_preview = dataclasses.replace(resolved, lever_arm_preview=preview)
    offset = np.asarray(resolved.scenario.multicopter.initial_position_offset_m, dtype=float)
    return with_preview.with_initial_offset(offset)
