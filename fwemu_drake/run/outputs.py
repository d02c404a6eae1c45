"""The output folder of a run: ``metrics.json``, ``trajectory.csv`` and the figures.

This module owns :func:`write_outputs`, the CSV layout (:data:`TRAJECTORY_COLUMNS`)
and :func:`check_output_dir`, which refuses, before any simulation, a folder
that is not a folder or holds files fwemu did not write. A run writes only
inside its folder: first into a hidden part folder there, then each file
replaces its predecessor, and outputs of an earlier run that this run does not
produce (figures after ``--no-figures``) are removed, so the folder never holds
a mix of two runs.
"""

import json
import os
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..layouts import (
    COMPENSATOR_THRUST,
    FW_POSITION,
    FW_QUATERNION,
    POSITION,
    QUATERNION,
    REF_POSITION,
    REF_QUATERNION,
    gimbal_joints,
)
from ..models.params import ParameterError
from ..viz.plotting import FIGURE_FILES, run_figures
from .results import RunLog, RunResult

TRAJECTORY_COLUMNS = (
    ["t", "fw_x", "fw_y", "fw_z", "fw_qw", "fw_qx", "fw_qy", "fw_qz", "ref_x", "ref_y", "ref_z",
     "ref_qw", "ref_qx", "ref_qy", "ref_qz", "mc_x", "mc_y", "mc_z", "mc_qw", "mc_qx", "mc_qy", "mc_qz",
     "cam_x", "cam_y", "cam_z",
     "cam_qw", "cam_qx", "cam_qy", "cam_qz", "gimbal_roll", "gimbal_pitch", "thrust",
     "tau_x", "tau_y", "tau_z", "gimbal_roll_rate", "gimbal_pitch_rate", "cam_pos_err_m", "cam_att_err_deg"]
)
"""Columns of ``trajectory.csv`` (two-axis gimbal): SI units (m, rad, N, N·m, rad/s), errors in m and deg.
``fw_*`` is the aircraft's body pose, ``ref_*`` its camera's pose, ``mc_*`` the multicopter's and ``cam_*`` the
gimbal camera's (quaternions scalar first, body or camera to W)."""


def trajectory_columns(gimbal: str, lever_arm_target: bool = False) -> list[str]:
    """The ``trajectory.csv`` columns: :data:`TRAJECTORY_COLUMNS`, with the three-axis gimbal's
    ``camera_roll`` after ``gimbal_pitch`` and ``camera_roll_rate`` after ``gimbal_pitch_rate``, and with
    a lever arm's position target ``lever_arm_kappa`` and ``lever_arm_error_bound_m`` at the end."""
    columns = list(TRAJECTORY_COLUMNS)
    if gimbal == "three_axis":
        columns.insert(columns.index("gimbal_pitch") + 1, "camera_roll")
        columns.insert(columns.index("gimbal_pitch_rate") + 1, "camera_roll_rate")
    if lever_arm_target:
        columns += ["lever_arm_kappa", "lever_arm_error_bound_m"]
    return columns

CAMERA_OUTPUT_FILES = ("camera_frames.csv", "camera_agreement.png", "cameras.mp4", "cameras.gif")
"""The files ``fwemu render`` writes into a run's folder (see :mod:`fwemu_drake.viz.camera_outputs`)."""
REPLAY_FILE = "replay.html"
"""The 3-D replay ``fwemu replay`` writes into a run's folder (see :mod:`fwemu_drake.viz.replay`)."""
OUTPUT_FILES = ("metrics.json", "trajectory.csv", *FIGURE_FILES, *CAMERA_OUTPUT_FILES, REPLAY_FILE)
"""Every file a run, its render and its replay may write into its folder."""

PART_FOLDER = ".fwemu-part"
"""The hidden folder, inside the output folder, that files are written into before they replace their
predecessors."""


def trajectory_table(log: RunLog, sample_period_s: float = 0.01, gimbal: str = "two_axis") -> np.ndarray:
    """Returns the ``trajectory.csv`` table (rows at ``sample_period_s``; columns :func:`trajectory_columns`)."""
    columns = np.vstack([
        log.t[None, :], log["aircraft_state"][FW_POSITION], log["aircraft_state"][FW_QUATERNION],
        log["reference"][REF_POSITION], log["reference"][REF_QUATERNION],
        log["multicopter_state"][POSITION], log["multicopter_state"][QUATERNION],
        log["camera_pose"], log["multicopter_state"][gimbal_joints(gimbal)],
        log["compensator_state"][COMPENSATOR_THRUST:COMPENSATOR_THRUST + 1], log["torque"],
        log["gimbal_rate"], log.camera_position_error_m()[None, :], log.camera_attitude_error_deg()[None, :],
        *([log["lever_arm_error"]] if "lever_arm_error" in log.signals else []),
    ]).T
    if len(log.t) < 2:
        return columns.reshape(len(log.t), len(trajectory_columns(gimbal, "lever_arm_error" in log.signals)))
    stride = max(1, int(round(sample_period_s / np.median(np.diff(log.t)))))
    return columns[::stride]


def check_output_dir(out_dir: Path, argument: str = "--out") -> None:
    """Refuses an output folder that a run must not write into (before any simulation).

    ``argument`` names the folder in the messages (``--out``, or the folder
    ``fwemu render`` and ``fwemu replay`` write into).

    Raises:
        ParameterError: ``out_dir`` exists and is not a folder, or holds entries
            other than a run's outputs (:data:`OUTPUT_FILES`), which a run would
            otherwise mix with or hide.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"{argument} {out_dir}: exists and is not a folder")
    if out_dir.is_dir():
        foreign = sorted(p.name for p in out_dir.iterdir()
                         if not ((p.name in OUTPUT_FILES and p.is_file() and not p.is_symlink())
                                 or (p.name == PART_FOLDER and p.is_dir() and not p.is_symlink())))
        if foreign:
            advice = "choose a new or empty folder" if argument == "--out" else "fwemu writes only into its own folders"
            raise ParameterError(f"{argument} {out_dir}: holds files that fwemu did not write ({', '.join(foreign[:5])}"
                                 f"{', …' if len(foreign) > 5 else ''}); {advice}")
    existing = next(parent for parent in [out_dir, *out_dir.parents] if parent.exists())
    if not existing.is_dir():
        raise ParameterError(f"{argument} {out_dir}: {existing} is not a folder")
    if not os.access(existing, os.W_OK):
        raise ParameterError(f"{argument} {out_dir}: {existing} is not writable")


def write_outputs(result: RunResult, out_dir: Path, *, figures: bool = True) -> list[Path]:
    """Writes ``metrics.json``, ``trajectory.csv`` and (with ``figures``) the figures; returns their paths.

    The files are written into a part folder inside ``out_dir`` and then
    moved over the earlier run's; earlier outputs this run does not write are
    removed (see the module).
    """
    out_dir = Path(out_dir)
    check_output_dir(out_dir)
    part = out_dir / PART_FOLDER
    if part.exists():
        shutil.rmtree(part)
    part.mkdir(parents=True)
    names = ["metrics.json", "trajectory.csv"]
    (part / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    gimbal = result.resolved.gimbal
    np.savetxt(part / "trajectory.csv", trajectory_table(result.log, gimbal=gimbal), delimiter=",",
               header=",".join(trajectory_columns(gimbal, "lever_arm_error" in result.log.signals)), comments="",
               fmt="%.10g")
    if figures and len(result.log.t) > 1:
        for name, figure in run_figures(result.log, result.resolved.multicopter, result.stop).items():
            figure.savefig(part / name, dpi=110)
            plt.close(figure)
            names.append(name)
    return publish_part_folder(out_dir, names, OUTPUT_FILES)


def publish_part_folder(out_dir: Path, names: list[str], owned: tuple[str, ...]) -> list[Path]:
    """Moves the files ``names`` from ``out_dir``'s part folder over their predecessors, after removing the
    files of ``owned`` that this write did not produce; removes the part folder; returns the new paths."""
    out_dir = Path(out_dir)
    for name in owned:
        if name not in names and (out_dir / name).exists():
            (out_dir / name).unlink()
    for name in names:
        os.replace(out_dir / PART_FOLDER / name, out_dir / name)
    (out_dir / PART_FOLDER).rmdir()
    return [out_dir / name for name in names]

