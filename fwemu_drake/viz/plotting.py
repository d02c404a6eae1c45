"""Figures of a run, apart from the simulation: each takes logged data and an optional axis.

This module owns the paper's figures: the 3-D trajectories with camera frames,
the position and attitude tracking (the attitude as the camera axes'
components, which stay regular through aerobatics, or as Z-Y-X Euler angles
where those are regular), the tracking errors on a log scale, and the
actuation (thrust and torques against their limits, gimbal angles and rates).
Every panel names its curves; a stopped run's figures say when and why it
stopped. Every function returns its figure; none selects a matplotlib backend
(the ``fwemu`` command uses Agg; a notebook keeps its own). A ``log`` is a
:class:`~fwemu_drake.run.log.RunLog` (indexable by signal name, with ``t``
and the camera error methods).
"""

import textwrap

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from pydrake.math import RollPitchYaw, RotationMatrix

from ..layouts import (
    CAMERA_POSITION,
    CAMERA_QUATERNION,
    COMPENSATOR_THRUST,
    FW_POSITION,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_RATE_CAMERA_ROLL,
    GIMBAL_RATE_PITCH,
    GIMBAL_RATE_ROLL,
    GIMBAL_ROLL,
    LEVER_ARM_BOUND,
    POSITION,
    QUATERNION,
    REF_POSITION,
    REF_QUATERNION,
    THREE_AXIS_MULTICOPTER_STATE_SIZE,
)
from ..models.params import MulticopterParams
from ..numerics.rotation import rotation_matrix_from_quaternion

FIGURE_FILES = ("trajectory_3d.png", "tracking.png", "errors.png", "actuation.png", "rotors.png")
"""The figures a run may write (:func:`run_figures`; ``rotors.png`` with ``actuation: rotors``)."""
SATURATION_SHADE = "tab:red"

AIRCRAFT, CAMERA, MULTICOPTER = "tab:red", "tab:green", "tab:blue"
FRAME_AXES = ("tab:orange", "tab:purple", "tab:brown")
"""Colours of the camera frames' axes c1, c2, c3 in the 3-D figure (none of the vehicles' colours)."""
EULER_REGULAR_PITCH_DEG = 80.0
"""Euler angles are drawn only where ``|pitch|`` stays below this: near ±90° roll and yaw are undefined
and flip by 180° (a loop's vertical lines)."""


def _euler_deg(quaternions: np.ndarray) -> np.ndarray:
    """Z-Y-X roll, pitch, yaw (deg), unwrapped in time, blanked (nan) where ``|pitch|`` exceeds
    :data:`EULER_REGULAR_PITCH_DEG`; for plotting only."""
    rpy = np.array([
        RollPitchYaw(RotationMatrix(rotation_matrix_from_quaternion(quaternions[:, i]))).vector()
        for i in range(quaternions.shape[1])
    ]).T
    angles = np.degrees(np.unwrap(rpy, axis=1))
    angles[:, np.abs(angles[1]) > EULER_REGULAR_PITCH_DEG] = np.nan
    return angles


def _axes_components(quaternions: np.ndarray, axis: int) -> np.ndarray:
    """The world components (3, k) of a frame's axis ``axis`` (0: x, 1: y, 2: z) from its quaternions."""
    return rotation_matrix_from_quaternion(quaternions)[:, axis, :]


def _stop_line(stop: tuple[str, float]) -> str:
    """``STOPPED at t = … s: <reason>``, wrapped to lines of at most 110 characters."""
    reason, time_s = stop
    return textwrap.fill(f"STOPPED at t = {time_s:.3f} s: {reason.split(' at t = ')[0]}", 110)


def _mark_stop(fig: Figure, axes, stop: tuple[str, float] | None, title: str) -> None:
    """Titles the figure; for a stopped run adds when and why, and a line at the stop on each time axis."""
    if stop is None:
        fig.suptitle(title)
        return
    fig.suptitle(f"{title}\n{_stop_line(stop)}", color="tab:red", fontsize="medium")
    time_s = stop[1]
    for ax in axes:
        ax.axvline(time_s, color="tab:red", lw=1.0, ls="-.", label=f"stop at {time_s:.3f} s")
        ax.legend(fontsize=7)


def plot_trajectory_3d(log, ax=None, frame_every_s: float = 1.0, frame_length_m: float | None = None,
                       stop: tuple[str, float] | None = None) -> Figure:
    """Aircraft path (red), multicopter path (blue, dashed) and the gimbal camera's frames along it (c1
    orange, c2 purple, c3 brown); ``stop``: ``(reason, time_s)`` of a stopped run, marked at its end."""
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
        for axis, color in zip(range(3), FRAME_AXES):
            ax.plot(*np.column_stack([origin, origin + length * R[:, axis]]), color=color, lw=1.0)
    ax.plot([], [], color="k", lw=1.0, label="gimbal camera frames (c1 orange, c2 purple, c3 brown)")
    if stop is not None:
        ax.scatter(*aircraft[:, -1], color="tab:red", marker="x", s=60, label=f"stop at {stop[1]:.3f} s")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    centre = 0.5 * (aircraft.max(axis=1) + aircraft.min(axis=1))
    half = 0.5 * max(extent, 1.0)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("3-D trajectories" if stop is None else f"3-D trajectories\n{_stop_line(stop)}", fontsize="medium")
    return fig


def plot_tracking(log, axes=None, attitude: str = "axes", stop: tuple[str, float] | None = None) -> Figure:
    """Position and attitude of the aircraft camera, the gimbal camera and the multicopter body.

    Args:
        log: the run's log.
        axes: nine axes (3 × 3) to draw into, or six (2 × 3) with ``attitude="euler"``.
        attitude: ``"axes"``: the world components of the cameras' optical axis ``c1`` and wing axis
            ``c2`` (two rows; regular at any attitude); ``"euler"``: Z-Y-X roll, pitch and yaw (deg),
            drawn only where ``|pitch| <`` :data:`EULER_REGULAR_PITCH_DEG`.
        stop: ``(reason, time_s)`` of a stopped run.
    """
    if attitude not in ("axes", "euler"):
        raise ValueError(f"attitude must be 'axes' or 'euler', got {attitude!r}")
    rows = 3 if attitude == "axes" else 2
    if axes is None:
        fig, axes = plt.subplots(rows, 3, figsize=(13, 3.2 * rows + 0.5), sharex=True)
    fig = np.ravel(axes)[0].figure
    axes = np.ravel(axes)
    ref, cam, body = log["reference"], log["camera_pose"], log["multicopter_state"]
    styles = {"aircraft camera": (AIRCRAFT, "-", 2.4), "gimbal camera": (CAMERA, "--", 1.4),
              "multicopter body": (MULTICOPTER, ":", 1.4)}
    panels = [(f"{c} (m)", {"aircraft camera": ref[REF_POSITION][k], "gimbal camera": cam[CAMERA_POSITION][k],
                            "multicopter body": body[POSITION][k]}) for k, c in enumerate("xyz")]
    if attitude == "axes":
        for axis, name in ((0, "c1 (optical axis)"), (1, "c2")):
            aircraft, gimbal = (_axes_components(q, axis) for q in (ref[REF_QUATERNION], cam[CAMERA_QUATERNION]))
            panels += [(f"{name} · {c}_W", {"aircraft camera": aircraft[k], "gimbal camera": gimbal[k]})
                       for k, c in enumerate("xyz")]
    else:
        eulers = {name: _euler_deg(q) for name, q in (("aircraft camera", ref[REF_QUATERNION]),
                                                      ("gimbal camera", cam[CAMERA_QUATERNION]),
                                                      ("multicopter body", body[QUATERNION]))}
        for k, name in enumerate(("roll (deg)", "pitch (deg; FLU: nose up < 0)", "yaw (deg)")):
            panels.append((name, {label: angles[k] for label, angles in eulers.items()}))
    for ax, (label, series) in zip(axes, panels):
        for name, data in series.items():
            color, ls, lw = styles[name]
            ax.plot(log.t, data, color=color, ls=ls, lw=lw, label=name)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[-3:]:
        ax.set_xlabel("time (s)")
    title = ("Position and attitude tracking (camera axes in W)" if attitude == "axes" else
             f"Position and attitude tracking (Z-Y-X Euler angles where |pitch| < {EULER_REGULAR_PITCH_DEG:g}°)")
    _mark_stop(fig, axes, stop, title)
    fig.tight_layout()
    return fig


def plot_errors(log, axes=None, stop: tuple[str, float] | None = None) -> Figure:
    """Camera position error (m), with the lever arm's error bound when the run has one, and attitude error
    (deg) on log scales; ``stop`` as :func:`plot_tracking`."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    fig = axes[0].figure
    floor = 1e-16
    axes[0].semilogy(log.t, np.maximum(log.camera_position_error_m(), floor), color=CAMERA,
                     label="camera position error")
    if "lever_arm_error" in log.signals:  # the lever arm feedforward's bound on that error
        axes[0].semilogy(log.t, np.maximum(log["lever_arm_error"][LEVER_ARM_BOUND], floor), color="k", ls="--",
                         lw=1, label="lever arm error bound")
    axes[0].set_ylabel("|p_MC − p_AC| (m)")
    axes[1].semilogy(log.t, np.maximum(log.camera_attitude_error_deg(), floor), color=CAMERA,
                     label="camera attitude error")
    axes[1].set_ylabel("∠(R_WCᵀ R_WA) (deg)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    _mark_stop(fig, axes, stop, "Camera tracking errors")
    fig.tight_layout()
    return fig


def plot_actuation(log, params: MulticopterParams, axes=None, stop: tuple[str, float] | None = None) -> Figure:
    """Thrust against the hover weight and the published maximum, torques, gimbal angles and rates;
    ``stop`` as :func:`plot_tracking`."""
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
    if len(x_M) == THREE_AXIS_MULTICOPTER_STATE_SIZE:
        a[2].plot(log.t, np.degrees(x_M[GIMBAL_CAMERA_ROLL]), label="camera roll γ_G")
    a[2].axhline(90, color="k", ls="--", lw=1, label="roll singularity ±90°")
    a[2].axhline(-90, color="k", ls="--", lw=1)
    a[2].set_ylabel("gimbal angle (deg)")
    a[2].legend(fontsize=8)
    a[3].plot(log.t, np.degrees(log["gimbal_rate"][GIMBAL_RATE_ROLL]), label="φ̇_G")
    a[3].plot(log.t, np.degrees(log["gimbal_rate"][GIMBAL_RATE_PITCH]), label="θ̇_G")
    if len(log["gimbal_rate"]) > GIMBAL_RATE_CAMERA_ROLL:
        a[3].plot(log.t, np.degrees(log["gimbal_rate"][GIMBAL_RATE_CAMERA_ROLL]), label="γ̇_G")
    a[3].set_ylabel("gimbal rate (deg/s)")
    a[3].legend(fontsize=8)
    for ax in a:
        ax.grid(alpha=0.3)
    for ax in a[2:]:
        ax.set_xlabel("time (s)")
    _mark_stop(fig, a, stop, "Actuation and gimbal")
    fig.tight_layout()
    return fig


def _shade_saturation(ax, t: np.ndarray, saturated: np.ndarray, label: bool) -> None:
    """Shades the log intervals where ``saturated`` holds."""
    edges = np.diff(np.concatenate([[0], saturated.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for k, (a, b) in enumerate(zip(starts, ends)):
        ax.axvspan(t[a], t[b] + step, color=SATURATION_SHADE, alpha=0.12, lw=0,
                   label="saturated" if label and k == 0 else None)


def plot_rotors(log, params: MulticopterParams, axes=None, stop: tuple[str, float] | None = None,
                saturation_tolerance_N: float = 1e-6) -> Figure:
    """Each rotor's thrust (N) against the vehicle's per-rotor range, and the camera position error (m, log
    scale), with the intervals where the limits changed the commands shaded; needs a log with ``rotor_thrust``
    (``actuation: rotors``). ``stop`` as :func:`plot_tracking`."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    fig = axes[0].figure
    thrusts = log["rotor_thrust"]
    saturated = (log["rotor_saturation"][0] > saturation_tolerance_N if "rotor_saturation" in log.signals
                 else np.zeros(len(log.t), dtype=bool))
    for i in range(len(thrusts)):
        axes[0].plot(log.t, thrusts[i], lw=1.2, label=f"rotor {i + 1}")
    rotors = params.rotors
    for value, name in ((rotors.max_thrust_N, "max"), (rotors.min_thrust_N, "min")):
        if np.isfinite(value):
            axes[0].axhline(value, color="k", ls="--", lw=1, label=f"{name} {value:.0f} N")
    axes[0].set_ylabel("rotor thrust (N)")
    axes[1].semilogy(log.t, np.maximum(log.camera_position_error_m(), 1e-16), color=CAMERA,
                     label="camera position error")
    axes[1].set_ylabel("|p_MC − p_AC| (m)")
    axes[1].set_xlabel("time (s)")
    for k, ax in enumerate(axes):
        _shade_saturation(ax, log.t, saturated, label=k == 0)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, ncol=2)
    _mark_stop(fig, axes, stop, "Rotor thrusts against their limits")
    fig.tight_layout()
    return fig


def run_figures(log, params: MulticopterParams, stop: tuple[str, float] | None = None) -> dict[str, Figure]:
    """The figures of a run, by file name (:data:`FIGURE_FILES`; ``rotors.png`` where the log has the rotors'
    thrusts); ``params``: the multicopter; ``stop``: ``(reason, time_s)`` of a stopped run, which every
    figure states."""
    figures = {
        "trajectory_3d.png": plot_trajectory_3d(log, stop=stop),
        "tracking.png": plot_tracking(log, stop=stop),
        "errors.png": plot_errors(log, stop=stop),
        "actuation.png": plot_actuation(log, params, stop=stop),
    }
    if "rotor_thrust" in log.signals:
        figures["rotors.png"] = plot_rotors(log, params, stop=stop)
    return figures
