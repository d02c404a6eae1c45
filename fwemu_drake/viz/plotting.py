"""Figures of a run, apart from the simulation: each takes logged data and an optional axis.

This module owns the paper's figures: the 3-D trajectories with camera frames,
the six-panel position and attitude tracking, the tracking errors on a log
scale, and the actuation (thrust and torques against their limits, gimbal
angles and rates). Every function returns its figure; none selects a
matplotlib backend (the ``fwemu`` command uses Agg; a notebook keeps its own).
A ``log`` is a :class:`~fwemu_drake.run.results.RunLog` (indexable by signal
name, with ``t`` and the camera error methods).
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from pydrake.math import RollPitchYaw, RotationMatrix

from ..layouts import (
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    COMPENSATOR_THRUST,
    FW_POSITION,
    GIMBAL_PITCH,
    GIMBAL_RATE_PITCH,
    GIMBAL_RATE_ROLL,
    GIMBAL_ROLL,
    POSITION,
    QUATERNION,
    REF_POSITION,
    REF_QUATERNION,
)
from ..models.params import MulticopterParams
from ..numerics.rotation import rotation_matrix_from_quaternion

FIGURE_FILES = ("trajectory_3d.png", "tracking.png", "errors.png", "actuation.png")
"""The figures a run writes (:func:`run_figures`)."""

AIRCRAFT, CAMERA, MULTICOPTER = "tab:red", "tab:green", "tab:blue"


def _euler_deg(quaternions: np.ndarray) -> np.ndarray:
    """Z-Y-X roll, pitch, yaw (deg), unwrapped in time, for plotting only."""
    rpy = np.array([
        RollPitchYaw(RotationMatrix(rotation_matrix_from_quaternion(quaternions[:, i]))).vector()
        for i in range(quaternions.shape[1])
    ]).T
    return np.degrees(np.unwrap(rpy, axis=1))


def plot_trajectory_3d(log, ax=None, frame_every_s: float = 1.0, frame_length_m: float | None = None) -> Figure:
    """Aircraft path (red), multicopter path (blue) and camera frames along it (x red, y green, z blue)."""
    if ax is None:
        fig = plt.figure(figsize=(8, 6.5))
        ax = fig.add_subplot(projection="3d")
    fig = ax.figure
    aircraft = log["aircraft_state"][FW_POSITION]
    multicopter = log["multicopter_state"][POSITION]
    camera = log["camera_pose"]
    ax.plot(*aircraft, color=AIRCRAFT, lw=2.0, label="aircraft p_A")
    ax.plot(*multicopter, color=MULTICOPTER, lw=1.2, ls="--", label="multicopter p_M")
    extent = np.ptp(np.hstack([aircraft, multicopter]), axis=1).max()
    length = frame_length_m or 0.06 * max(extent, 1.0)
    step = max(1, int(round(frame_every_s / np.median(np.diff(log.t))))) if len(log.t) > 1 else 1
    for i in range(0, len(log.t), step):
        R = rotation_matrix_from_quaternion(camera[CAMERA_QUATERNION, i])
        origin = camera[CAMERA_POSITION, i]
        for axis, color in zip(range(3), ("r", "g", "b")):
            ax.plot(*np.column_stack([origin, origin + length * R[:, axis]]), color=color, lw=1.0)
    ax.plot([], [], color="k", lw=1.0, label="gimbal camera frames (x r, y g, z b)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    centre = 0.5 * (aircraft.max(axis=1) + aircraft.min(axis=1))
    half = 0.5 * max(extent, 1.0)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("3-D trajectories")
    return fig


def plot_tracking(log, axes=None) -> Figure:
    """Six panels: x, y, z (m) and roll, pitch, yaw (deg) of aircraft camera, gimbal camera, multicopter body."""
    if axes is None:
        fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    fig = np.ravel(axes)[0].figure
    axes = np.ravel(axes)
    ref, cam, body = log["reference"], log["camera_pose"], log["multicopter_state"]
    positions = (ref[REF_POSITION], cam[CAMERA_POSITION], body[POSITION])
    attitudes = (_euler_deg(ref[REF_QUATERNION]), _euler_deg(cam[CAMERA_QUATERNION]), _euler_deg(body[QUATERNION]))
    labels = ("aircraft camera", "gimbal camera", "multicopter body")
    styles = ((AIRCRAFT, "-", 2.4), (CAMERA, "--", 1.4), (MULTICOPTER, ":", 1.4))
    for k, name in enumerate(("x (m)", "y (m)", "z (m)", "roll (deg)", "pitch (deg)", "yaw (deg)")):
        series = positions if k < 3 else attitudes
        for data, label, (color, ls, lw) in zip(series, labels, styles):
            axes[k].plot(log.t, data[k % 3], color=color, ls=ls, lw=lw, label=label)
        axes[k].set_ylabel(name if k != 4 else "pitch (deg; FLU: nose up < 0)")
        axes[k].grid(alpha=0.3)
    for ax in axes[3:]:
        ax.set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Position and attitude tracking (Z-Y-X Euler angles, unwrapped)")
    fig.tight_layout()
    return fig


def plot_errors(log, axes=None) -> Figure:
    """Camera position error (m) and attitude error (deg) on log scales."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    fig = axes[0].figure
    floor = 1e-16
    axes[0].semilogy(log.t, np.maximum(log.camera_position_error_m(), floor), color=CAMERA)
    axes[0].set_ylabel("|p_MC − p_AC| (m)")
    axes[1].semilogy(log.t, np.maximum(log.camera_attitude_error_deg(), floor), color=CAMERA)
    axes[1].set_ylabel("∠(R_WCᵀ R_WA) (deg)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Camera tracking errors")
    fig.tight_layout()
    return fig


def plot_actuation(log, params: MulticopterParams, axes=None) -> Figure:
    """Thrust against the hover weight and the published maximum, torques, gimbal angles and rates."""
    if axes is None:
        fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), sharex=True)
    fig = np.ravel(axes)[0].figure
    a = np.ravel(axes)
    weight = params.mass_kg * params.gravity_m_s2
    a[0].plot(log.t, log["compensator_state"][COMPENSATOR_THRUST], color=MULTICOPTER, label="thrust T")
    a[0].axhline(params.max_thrust_N(), color="k", ls="--", lw=1,
                 label=f"published max {params.max_thrust_N():.0f} N")
    a[0].axhline(weight, color="gray", ls=":", lw=1, label=f"weight {weight:.0f} N")
    a[0].set_ylabel("thrust (N)")
    a[0].legend(fontsize=8)
    for i, name in enumerate(("τ_φ", "τ_θ", "τ_ψ")):
        a[1].plot(log.t, log["torque"][i], label=name)
    a[1].set_ylabel("body torque (N·m)")
    a[1].legend(fontsize=8)
    x_M = log["multicopter_state"]
    a[2].plot(log.t, np.degrees(x_M[GIMBAL_ROLL]), label="roll φ_G")
    a[2].plot(log.t, np.degrees(x_M[GIMBAL_PITCH]), label="pitch θ_G")
    a[2].axhline(90, color="k", ls="--", lw=1, label="roll singularity ±90°")
    a[2].axhline(-90, color="k", ls="--", lw=1)
    a[2].set_ylabel("gimbal angle (deg)")
    a[2].legend(fontsize=8)
    a[3].plot(log.t, np.degrees(log["gimbal_rate"][GIMBAL_RATE_ROLL]), label="φ̇_G")
    a[3].plot(log.t, np.degrees(log["gimbal_rate"][GIMBAL_RATE_PITCH]), label="θ̇_G")
    a[3].set_ylabel("gimbal rate (deg/s)")
    a[3].legend(fontsize=8)
    for ax in a:
        ax.grid(alpha=0.3)
    for ax in a[2:]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Actuation and gimbal")
    fig.tight_layout()
    return fig


def run_figures(log, params: MulticopterParams) -> dict[str, Figure]:
    """The four figures of a run, by file name (:data:`FIGURE_FILES`); ``params``: the multicopter."""
    return {
        "trajectory_3d.png": plot_trajectory_3d(log),
        "tracking.png": plot_tracking(log),
        "errors.png": plot_errors(log),
        "actuation.png": plot_actuation(log, params),
    }
