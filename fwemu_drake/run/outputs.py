"""The output files of a run: ``metrics.json``, ``trajectory.csv``, its provenance and the figures.

This module owns :func:`write_outputs`, the CSV layout (:data:`TRAJECTORY_COLUMNS`)
and the files a run folder may hold (:data:`OUTPUT_FILES`). A run writes only
inside its held folder (:class:`~fwemu_drake.run.folders.RunFolder`): first
into a hidden part folder there, then each file replaces its predecessor, and
outputs of an earlier run that this run does not produce (figures after
``--no-figures``, its renders) are removed, so the folder never holds a mix of
two runs.
"""

import contextlib
import datetime
import json
import uuid
from collections.abc import Callable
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
from ..viz.plotting import FIGURE_FILES, run_figures
from ..viz.tick_timing import TICK_TIMING_FILE
from .folders import RunFolder
from .provenance import PROVENANCE_FILE, RESOLVED_SCENARIO_FILE, RunSource, resolved_scenario_yaml, run_provenance
from .interrupts import interruptible
from .log import RunLog, RunResult, SimulationStopped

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
VEHICLE_FILES = ("vehicle.json", "vehicle_trajectory.csv")
"""The files ``fwemu vehicle`` writes into its folder (:mod:`~fwemu_drake.run.vehicle_process`)."""
FLOWN_SCENARIO_FILE = "flown_scenario.yaml"
"""The scenario a live session writes (``fwemu fly``): its pilot's reads as the ``pilot:`` list, so that ``fwemu
run`` on it flies the session's last segment again."""
IN_LOOP_TRACKS_FILE = "in_loop_tracks.csv"
"""The example tracker's tracks of both in-loop cameras (``fwemu run --cameras-in-loop``,
:mod:`~fwemu_drake.viz.camera_sensors`)."""
OUTPUT_FILES = ("metrics.json", "trajectory.csv", PROVENANCE_FILE, RESOLVED_SCENARIO_FILE, *FIGURE_FILES,
                TICK_TIMING_FILE, FLOWN_SCENARIO_FILE, IN_LOOP_TRACKS_FILE, *CAMERA_OUTPUT_FILES, REPLAY_FILE, *VEHICLE_FILES)
"""Every file a run, its render and its replay may write into its folder."""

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


def run_into_folder(out_dir: Path, produce: Callable[[], RunResult], write: Callable[[RunResult, RunFolder], object],
                    folder: RunFolder | None = None) -> RunResult:
    """Holds ``out_dir`` (:class:`~fwemu_drake.run.folders.RunFolder`: created, locked and checked; or the
    caller's ``folder``, which stays held on return) and, with SIGINT a stop at the next step, runs
    ``produce``; ``write(result, folder)`` writes its result, or what a stopped run logged before the
    :class:`~fwemu_drake.run.log.SimulationStopped` goes on."""
    with (contextlib.nullcontext(folder) if folder is not None else RunFolder(out_dir)) as held, interruptible():
        try:
            result = produce()
        except SimulationStopped as stopped:
            if stopped.result is not None:
                write(stopped.result, held)
            raise
        write(result, held)
    return result


def write_outputs(result: RunResult, folder: RunFolder, *, figures: bool = True,
                  source: RunSource | None = None, started: datetime.datetime | None = None,
                  command: str = "run", extra_figures: dict | None = None,
                  extra_files: dict[str, str] | None = None) -> list[Path]:
    """Writes a run's files into its held folder; returns their paths.

    ``metrics.json``, ``trajectory.csv``, ``run.json`` (:func:`~fwemu_drake.run.provenance.run_provenance`
    of ``source``: what made the run), ``resolved_scenario.yaml`` and (with ``figures``) the figures. They are
    written into the part folder and then moved over the earlier run's; the earlier run's files this run does
    not write (its figures after ``--no-figures``, its renders and replay) are removed, and the run marker
    lists this run's files under a new run id, made by ``command`` (``run``, ``serve``, ``fly``). ``extra_figures``
    (file name → Figure, with ``figures``) are written beside the run's own, and ``extra_files`` (file name, one
    of :data:`OUTPUT_FILES` → text) with them.
    """
    started = started or datetime.datetime.now(datetime.timezone.utc)
    run_id = uuid.uuid4().hex
    part = folder.part_folder()
    names = ["metrics.json", "trajectory.csv", PROVENANCE_FILE, RESOLVED_SCENARIO_FILE]
    (part / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    gimbal = result.resolved.gimbal
    np.savetxt(part / "trajectory.csv", trajectory_table(result.log, gimbal=gimbal), delimiter=",",
               header=",".join(trajectory_columns(gimbal, "lever_arm_error" in result.log.signals)), comments="",
               fmt="%.10g")
    (part / PROVENANCE_FILE).write_text(json.dumps(run_provenance(source or RunSource(), run_id, started),
                                                   indent=2) + "\n")
    (part / RESOLVED_SCENARIO_FILE).write_text(resolved_scenario_yaml(result.scenario))
    for name, text in (extra_files or {}).items():
        assert name in OUTPUT_FILES, name
        (part / name).write_text(text)
        names.append(name)
    if figures and len(result.log.t) > 1:
        for name, figure in run_figures(result.log, result.resolved.multicopter, result.stop).items():
            figure.savefig(part / name, dpi=110)
            plt.close(figure)
            names.append(name)
        for name, figure in (extra_figures or {}).items():
            figure.savefig(part / name, dpi=110)
            names.append(name)
    return folder.publish(names, OUTPUT_FILES, new_run={"run_id": run_id, "command": command,
                                                        "started": started.isoformat(timespec="seconds")})
