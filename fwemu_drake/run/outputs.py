"""The output folder of a run: ``metrics.json``, ``trajectory.csv``, its provenance and the figures.

This module owns :func:`write_outputs`, the CSV layout (:data:`TRAJECTORY_COLUMNS`),
:class:`RunFolder` (a folder held by one command: created, locked with ``flock``
and checked before any work) and :func:`check_output_dir`, which refuses a
folder that is not a folder or holds any file fwemu did not write: a folder's
run marker (:data:`RUN_MARKER`) lists the files fwemu wrote there, under the
run's id. A run writes only inside its folder: first into a hidden part
folder there, then each file replaces its predecessor, and outputs of an
earlier run that this run does not produce (figures after ``--no-figures``,
its renders) are removed, so the folder never holds a mix of two runs.
"""

import contextlib
import datetime
import fcntl
import json
import os
import shutil
import socket
import sys
import uuid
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
from .provenance import PROVENANCE_FILE, RESOLVED_SCENARIO_FILE, RunSource, resolved_scenario_yaml, run_provenance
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
OUTPUT_FILES = ("metrics.json", "trajectory.csv", PROVENANCE_FILE, RESOLVED_SCENARIO_FILE, *FIGURE_FILES,
                *CAMERA_OUTPUT_FILES, REPLAY_FILE)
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


RUN_MARKER = ".fwemu-run.json"
"""The file that makes a folder a run folder: the run's id, the command that wrote it, its start, and every
file fwemu wrote there (``files``); any other entry makes the folder foreign."""
LOCK_FILE = ".fwemu-lock"
"""The file a command holds an exclusive lock on (``flock``) while it writes the folder; it names the holder."""
BOOKKEEPING = (RUN_MARKER, LOCK_FILE, PART_FOLDER)
"""fwemu's own entries in a run folder besides the files the marker lists."""


def read_marker(out_dir: Path) -> dict | None:
    """The run marker of ``out_dir`` (:data:`RUN_MARKER`), or None where there is none or it is not one."""
    try:
        marker = json.loads((Path(out_dir) / RUN_MARKER).read_text())
    except (OSError, ValueError):
        return None
    if not (isinstance(marker, dict) and isinstance(marker.get("run_id"), str)
            and isinstance(marker.get("files"), list)):
        return None
    return marker


def check_output_dir(out_dir: Path, argument: str = "--out") -> dict | None:
    """Refuses an output folder that a command must not write into; returns the marker of the run it holds
    (None for a new or empty folder).

    ``argument`` names the folder in the messages (``--out``, or the folder
    ``fwemu render`` and ``fwemu replay`` write into).

    Raises:
        ParameterError: ``out_dir`` exists and is not a folder, holds entries
            without a run marker (:data:`RUN_MARKER`) or entries its marker
            does not list, whatever their names, or cannot be written.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"{argument} {out_dir}: exists and is not a folder")
    marker = None
    if out_dir.is_dir():
        entries = sorted(p.name for p in out_dir.iterdir() if p.name not in BOOKKEEPING)
        marker = read_marker(out_dir)
        listed = set(marker["files"]) if marker else set()
        foreign = [name for name in entries if name not in listed or not (out_dir / name).is_file()
                   or (out_dir / name).is_symlink()]
        if foreign:
            advice = "choose a new or empty folder" if argument == "--out" else "fwemu writes only into its own folders"
            why = "" if marker else f"; it has no run marker {RUN_MARKER}"
            raise ParameterError(f"{argument} {out_dir}: holds files that fwemu did not write ({', '.join(foreign[:5])}"
                                 f"{', …' if len(foreign) > 5 else ''}){why}; {advice}")
    existing = next(parent for parent in [out_dir, *out_dir.parents] if parent.exists())
    if not existing.is_dir():
        raise ParameterError(f"{argument} {out_dir}: {existing} is not a folder")
    if not os.access(existing, os.W_OK):
        raise ParameterError(f"{argument} {out_dir}: {existing} is not writable")
    return marker


class FolderLock:
    """An exclusive, non-waiting ``flock`` on a folder's :data:`LOCK_FILE`, which names the holder; a context
    manager. The OS releases it if the process dies.

    Raises (on entry):
        ParameterError: the lock file cannot be written, or another process holds the lock (naming it).
    """

    def __init__(self, path: Path, argument: str = "--out", holder: str = ""):
        self.path, self.argument = Path(path), argument
        self.holder = holder or " ".join(sys.argv)
        self._fd: int | None = None

    def __enter__(self) -> "FolderLock":
        where = f"{self.argument} {self.path}"
        try:
            fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            raise ParameterError(f"{where}: cannot be written ({error.strerror or error})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 4096).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise ParameterError(f"{where}: in use by another fwemu command ({holder}); wait for it to finish or "
                                 "choose another folder") from None
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}, `{self.holder}`, since "
                         f"{datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds')}\n".encode())
        except OSError as error:
            os.close(fd)
            raise ParameterError(f"{where}: cannot be written ({error.strerror or error})") from None
        self._fd = fd
        return self

    def __exit__(self, *exc_info) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def create_folder(path: Path, argument: str) -> None:
    """Creates ``path`` and its parents unless it is a folder already; refuses, naming ``argument``, a path
    that cannot be created or written."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ParameterError(f"{argument} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ParameterError(f"{argument} {path}: cannot be created ({error.strerror or error})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ParameterError(f"{argument} {path}: is not writable")


class RunFolder:
    """An output folder held by one command: created, locked and checked, before any work.

    Use it as a context manager. On entry it refuses (:class:`ParameterError`,
    by the folder's ``argument``) a folder that is not one or holds files
    fwemu did not write (:func:`check_output_dir`), creates it (a folder that
    cannot be created or written is refused), takes its :class:`FolderLock`
    (a folder another command holds is refused, naming the holder), and
    checks it again under the lock. The lock is released on exit.

    Attributes:
        path: the folder.
        previous: the marker of the run the folder held on entry (None for a new or empty folder).
    """

    def __init__(self, path: Path, *, argument: str = "--out", create: bool = True, holder: str = ""):
        self.path, self.argument, self.create = Path(path), argument, create
        self.previous: dict | None = None
        self._created: list[Path] = []
        self._lock = FolderLock(self.path, argument, holder)

    def __enter__(self) -> "RunFolder":
        check_output_dir(self.path, self.argument)
        if not self.path.is_dir() and not self.create:
            raise ParameterError(f"{self.argument} {self.path}: not a folder (it does not exist)")
        self._created = [folder for folder in [self.path, *self.path.parents] if not folder.exists()]
        create_folder(self.path, self.argument)
        self._lock.__enter__()
        try:
            self.previous = check_output_dir(self.path, self.argument)
        except ParameterError:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc_info) -> None:
        """Releases the lock. Where no run was written (no run marker), the lock file goes again, and so do
        the folder and its parents that this command created."""
        self._lock.__exit__()
        if not (self.path / RUN_MARKER).exists():
            with contextlib.suppress(OSError):
                (self.path / LOCK_FILE).unlink()
                for folder in self._created:  # deepest first; one that holds anything else stays
                    folder.rmdir()

    def part_folder(self) -> Path:
        """A fresh hidden part folder inside the folder, to write files into before they are published."""
        part = self.path / PART_FOLDER
        if part.exists():
            shutil.rmtree(part)
        part.mkdir()
        return part

    def publish(self, names: list[str], owned: tuple[str, ...], *, new_run: dict | None = None) -> list[Path]:
        """Moves ``names`` from the part folder over their predecessors, after removing the files of ``owned``
        that this write did not produce, and records them in the run marker; returns the new paths.

        Args:
            names: the files this command wrote into :meth:`part_folder`.
            owned: the files this command replaces (those it did not write this time are removed).
            new_run: for a new run, its marker fields (``run_id``, ``command``, ``started``): the marker then
                lists only this run's files. Otherwise the marker keeps its run and gains ``names``.
        """
        marker = read_marker(self.path) or {}
        files = set() if new_run is not None else set(marker.get("files", []))
        record = {**({k: v for k, v in marker.items() if k != "files"} if new_run is None else new_run),
                  "files": sorted((files - set(owned)) | set(names))}
        part = self.path / PART_FOLDER
        (part / RUN_MARKER).write_text(json.dumps(record, indent=1) + "\n")
        for name in owned:
            if name not in names and (self.path / name).exists():
                (self.path / name).unlink()
        for name in names:
            os.replace(part / name, self.path / name)
        os.replace(part / RUN_MARKER, self.path / RUN_MARKER)
        part.rmdir()
        return [self.path / name for name in names]


def write_outputs(result: RunResult, folder: RunFolder, *, figures: bool = True,
                  source: RunSource | None = None, started: datetime.datetime | None = None) -> list[Path]:
    """Writes a run's files into its held folder; returns their paths.

    ``metrics.json``, ``trajectory.csv``, ``run.json`` (:func:`~fwemu_drake.run.provenance.run_provenance`
    of ``source``: what made the run), ``resolved_scenario.yaml`` and (with ``figures``) the figures. They are
    written into the part folder and then moved over the earlier run's; the earlier run's files this run does
    not write (its figures after ``--no-figures``, its renders and replay) are removed, and the run marker
    lists this run's files under a new run id.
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
    if figures and len(result.log.t) > 1:
        for name, figure in run_figures(result.log, result.resolved.multicopter, result.stop).items():
            figure.savefig(part / name, dpi=110)
            plt.close(figure)
            names.append(name)
    return folder.publish(names, OUTPUT_FILES, new_run={"run_id": run_id, "command": "run",
                                                        "started": started.isoformat(timespec="seconds")})
