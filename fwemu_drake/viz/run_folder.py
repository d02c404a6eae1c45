"""The poses of a finished run, read back from its output folder.

This module owns :class:`LoggedPoses` and :func:`load_logged_poses`, which
read ``trajectory.csv`` (the columns of :func:`~fwemu_drake.run.outputs.trajectory_columns`)
and refuse, by file and column, a folder that is not a run's: no
``trajectory.csv``, missing columns, too few rows, non-finite values,
times that do not increase or quaternions far from unit (the others are
normalised). The replay and
the camera renders work from these poses alone, after the simulation.
"""

import dataclasses
from pathlib import Path

import numpy as np

from ..strict_yaml import ParameterError

_POSE_COLUMNS = {
    "aircraft": ("fw_x", "fw_y", "fw_z", "fw_qw", "fw_qx", "fw_qy", "fw_qz"),
    "aircraft_camera": ("ref_x", "ref_y", "ref_z", "ref_qw", "ref_qx", "ref_qy", "ref_qz"),
    "multicopter": ("mc_x", "mc_y", "mc_z", "mc_qw", "mc_qx", "mc_qy", "mc_qz"),
    "gimbal_camera": ("cam_x", "cam_y", "cam_z", "cam_qw", "cam_qx", "cam_qy", "cam_qz"),
}
_REQUIRED_COLUMNS = ("t", *(c for columns in _POSE_COLUMNS.values() for c in columns), "gimbal_roll",
                     "gimbal_pitch", "cam_pos_err_m", "cam_att_err_deg")
QUATERNION_NORM_RANGE = (0.5, 2.0)
"""The norms a logged quaternion may have. The plants integrate quaternions with a norm-restoring term, so
their norms stray a little from 1 and every reader normalises them; a norm outside this range is not a
rotation."""


@dataclasses.dataclass(frozen=True)
class LoggedPoses:
    """The logged poses of one run, at the rows of its ``trajectory.csv``.

    Attributes:
        t: sample times (s), shape (k,), increasing.
        poses: ``aircraft``, ``aircraft_camera``, ``multicopter`` and ``gimbal_camera`` →
            (k, 7) arrays ``[p_W (m), q_W (scalar first)]``: each body's or camera's pose in W.
        gimbal_angles: ``gimbal_roll``, ``gimbal_pitch`` (and ``camera_roll`` with a three-axis gimbal)
            → (k,) joint angles (rad).
        camera_position_error_m: ``|p_MC − p_AC|`` (m) per row.
        camera_attitude_error_deg: the cameras' geodesic attitude difference (deg) per row.
    """

    t: np.ndarray
    poses: dict[str, np.ndarray]
    gimbal_angles: dict[str, np.ndarray]
    camera_position_error_m: np.ndarray
    camera_attitude_error_deg: np.ndarray

    def rows_at(self, times_s: np.ndarray) -> np.ndarray:
        """The row indices of the logged samples nearest to ``times_s`` (s)."""
        index = np.clip(np.searchsorted(self.t, times_s), 1, len(self.t) - 1)
        earlier = np.abs(times_s - self.t[index - 1]) <= np.abs(self.t[index] - times_s)
        return np.where(earlier, index - 1, index)


def load_logged_poses(results_dir: Path) -> LoggedPoses:
    """Reads the poses of the run in ``results_dir`` (its ``trajectory.csv``).

    Raises:
        ParameterError: the folder or its ``trajectory.csv`` is missing, or the
            table is not a run's (names the file and the column or row).
    """
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise ParameterError(f"{results_dir}: not a folder (give the output folder of `fwemu run`)")
    path = results_dir / "trajectory.csv"
    if not path.is_file():
        raise ParameterError(f"{results_dir}: holds no trajectory.csv (give the output folder of `fwemu run`)")
    header = path.open().readline().strip().split(",")
    missing = [c for c in _REQUIRED_COLUMNS if c not in header]
    if missing:
        raise ParameterError(f"{path}: lacks the column(s) {', '.join(missing[:4])}; not a trajectory of this "
                             "fwemu version (run the scenario again)")
    if len(set(header)) != len(header):
        raise ParameterError(f"{path}: repeats a column name")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as error:
        raise ParameterError(f"{path}: not a numeric table ({error})") from None
    if table.shape[1] != len(header):
        raise ParameterError(f"{path}: rows have {table.shape[1]} values, the header {len(header)} names")
    if table.shape[0] < 2:
        raise ParameterError(f"{path}: needs at least 2 rows, has {table.shape[0]}")
    column = {name: table[:, header.index(name)] for name in header}
    bad_rows = np.nonzero(~np.isfinite(table[:, [header.index(c) for c in _REQUIRED_COLUMNS]]).any(axis=1))[0]
    if bad_rows.size:
        raise ParameterError(f"{path}: row {bad_rows[0] + 2} holds a non-finite value")
    t = column["t"]
    if not np.all(np.diff(t) > 0):
        raise ParameterError(f"{path}: column t does not increase (row {np.argmax(np.diff(t) <= 0) + 3})")
    poses = {name: np.column_stack([column[c] for c in columns]) for name, columns in _POSE_COLUMNS.items()}
    for name, pose in poses.items():
        norm = np.linalg.norm(pose[:, 3:], axis=1)
        outside = (norm < QUATERNION_NORM_RANGE[0]) | (norm > QUATERNION_NORM_RANGE[1])
        if outside.any():
            row = int(np.argmax(outside))
            raise ParameterError(f"{path}: row {row + 2}: the {name} quaternion "
                                 f"({', '.join(_POSE_COLUMNS[name][3:])}) has norm {norm[row]:.6g}, not near 1")
        pose[:, 3:] /= np.linalg.norm(pose[:, 3:], axis=1)[:, None]
    joints = ["gimbal_roll", "gimbal_pitch"] + (["camera_roll"] if "camera_roll" in column else [])
    return LoggedPoses(t=t, poses=poses, gimbal_angles={name: column[name] for name in joints},
                       camera_position_error_m=column["cam_pos_err_m"],
                       camera_attitude_error_deg=column["cam_att_err_deg"])
