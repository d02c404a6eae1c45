"""The 3-D replay of a run: one self-contained HTML file, viewable offline.

This module owns :func:`write_replay` (``fwemu replay``) and the names of the
replay's animated nodes (:data:`REPLAY_NODES`). It draws the logged poses
(:mod:`~fwemu_drake.viz.run_folder`) into Drake's Meshcat, records them as
an animation at the log's rate, and writes Meshcat's static HTML export
(three.js and the recording inlined; no server, no network). It shows:

- the aircraft (fuselage, wings, tailplane, fin; 6.3 m long and 7.4 m across,
  the Edge 540's size) at its logged pose, translucent, so that the
  multicopter flying inside it at its camera stays visible;
- the multicopter (body, four arms and rotors), and its gimbal: the roll
  yoke at ``R_WM Rx(φ_G)`` and the camera at its logged pose;
- both cameras' frusta (aircraft red, gimbal blue), 20 m deep, at the
  render intrinsics' field of view;
- both cameras' trails, growing with time;
- Meshcat's animation controls (play, pause, time slider, speed), and a view of the whole flight.

The animated nodes are ``/fwemu/NAME/pose`` for NAME in :data:`REPLAY_NODES`
(``aircraft``, ``aircraft_camera``, ``multicopter``, ``gimbal_yoke``,
``gimbal_camera``): each child's pose in W is its logged pose ``X_W``
(Meshcat's own root turns three.js's y-up into z-up above them). three.js
stores animation keys in single precision (a 200 m coordinate to 1.5e-5 m),
so each pose is split in two: ``/fwemu/NAME`` is translated by the position
rounded to a :data:`POSITION_GRID_M` grid (exact in single precision) and
``/fwemu/NAME/pose`` carries the rotation and the remainder (at most 4 m, kept
to 1.2e-7 m). Both tracks are linear in time between samples, so their sum is
the interpolated position at any slider time.
"""

import contextlib
import html
import os
import re
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from ..strict_yaml import ParameterError
from ..run.folders import RunFolder
from ..run.outputs import REPLAY_FILE
from ..numerics.rotation import gimbal_rotation, rotation_matrix_from_quaternion
from .camera_scene import CameraIntrinsics
from .run_folder import LoggedPoses, load_logged_poses
from .scene_shapes import AIRCRAFT_CAMERA_RGBA, EDGE_540_WINGSPAN_M, GIMBAL_CAMERA_RGBA, SCENE_NODES, add_vehicles

REPLAY_NODES = SCENE_NODES
"""The animated nodes, under ``/fwemu/``."""
POSITION_GRID_M = 8.0
"""The grid of the parent nodes' translations (m): a power of two, so that its multiples are exact in
single precision."""
TRAIL_CHUNKS = 120
"""Each trail is drawn as this many pieces, each shown from the time it begins."""


def _trail(meshcat: Meshcat, path: str, frames: np.ndarray, positions: np.ndarray, rgba: Rgba) -> None:
    """The trail of ``positions`` (k, 3) in :data:`TRAIL_CHUNKS` pieces, each visible from its first frame."""
    recording = meshcat.get_mutable_recording()
    edges = np.linspace(0, len(frames) - 1, min(TRAIL_CHUNKS, len(frames) - 1) + 1).round().astype(int)
    for k, (start, end) in enumerate(zip(edges[:-1], edges[1:])):
        piece = f"{path}/{k:03d}"
        meshcat.SetLine(piece, positions[start:end + 1].T.copy(), 3.0, rgba)
        recording.SetProperty(int(frames[0]), piece, "visible", False)
        recording.SetProperty(int(frames[start]), piece, "visible", True)


def replay_html(poses: LoggedPoses, intrinsics: CameraIntrinsics | None = None, *, title: str = "fwemu replay") -> str:
    """The replay of ``poses`` as one self-contained HTML document (see the module)."""
    intrinsics = intrinsics or CameraIntrinsics()
    meshcat = Meshcat(MeshcatParams(host="localhost", port=None, show_stats_plot=False))
    root = "/fwemu"
    add_vehicles(meshcat, root, intrinsics, EDGE_540_WINGSPAN_M)
    sample_period = float(np.median(np.diff(poses.t)))
    frames = np.round(poses.t / sample_period).astype(int)
    meshcat.StartRecording(frames_per_second=1.0 / sample_period, set_visualizations_while_recording=False)
    recording = meshcat.get_mutable_recording()
    rotations = {name: np.moveaxis(rotation_matrix_from_quaternion(poses.poses[name][:, 3:].T), -1, 0)
                 for name in ("aircraft", "aircraft_camera", "multicopter", "gimbal_camera")}
    positions = {name: poses.poses[name][:, :3] for name in rotations}
    roll = poses.gimbal_angles["gimbal_roll"]
    rotations["gimbal_yoke"] = rotations["multicopter"] @ np.moveaxis(gimbal_rotation(roll, 0.0 * roll), -1, 0)
    positions["gimbal_yoke"] = positions["gimbal_camera"]
    for name in REPLAY_NODES:
        grid = POSITION_GRID_M * np.round(positions[name] / POSITION_GRID_M)
        remainder = positions[name] - grid
        for k, frame in enumerate(frames.tolist()):
            recording.SetTransform(frame, f"{root}/{name}", RigidTransform(grid[k]))
            recording.SetTransform(frame, f"{root}/{name}/pose", RigidTransform(RotationMatrix(rotations[name][k]),
                                                                                remainder[k]))
    _trail(meshcat, f"{root}/trails/aircraft_camera", frames, poses.poses["aircraft_camera"][:, :3],
           AIRCRAFT_CAMERA_RGBA)
    _trail(meshcat, f"{root}/trails/gimbal_camera", frames, poses.poses["gimbal_camera"][:, :3], GIMBAL_CAMERA_RGBA)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    path = poses.poses["aircraft_camera"][:, :3]
    centre, extent = path.mean(axis=0), max(float(np.ptp(path, axis=0).max()), 20.0)
    meshcat.SetCamera(Meshcat.PerspectiveCamera(fov=50.0, aspect=1.5, near=0.1, far=20.0 * extent))
    meshcat.SetCameraPose(centre + np.array([0.0, -1.6, 0.6]) * extent, centre)
    page = meshcat.StaticHtml()
    return re.sub(r"<title>[^<]*</title>", lambda _: f"<title>{html.escape(title)}</title>", page, count=1)


def write_replay(results_dir: Path, out: Path | None = None, *, folder: RunFolder | None = None) -> Path:
    """Writes the replay of the run in ``results_dir`` to ``out`` (default ``results_dir/replay.html``).

    The file is written next to its destination under a hidden name and then
    renamed over it, so an earlier replay is never left half-written.

    With the default ``out`` the run folder is held (:class:`~fwemu_drake.run.folders.RunFolder`) while the
    replay is written, unless the caller passes it held as ``folder`` (``fwemu run --replay``).

    Raises:
        ParameterError: ``results_dir`` is not a run's folder (or, with the default ``out``, holds files fwemu did
            not write, or another command holds it), or ``out`` is a folder or in a missing one.
    """
    results_dir = Path(results_dir)
    if out is None:
        held = contextlib.nullcontext(folder) if folder is not None else RunFolder(
            results_dir, argument="the run folder", create=False)
        with held as run_folder:
            page = replay_html(load_logged_poses(results_dir), title=f"fwemu replay: {results_dir.resolve().name}")
            (run_folder.part_folder() / REPLAY_FILE).write_text(page)
            return run_folder.publish([REPLAY_FILE], (REPLAY_FILE,))[0]
    out = Path(out)
    if out.is_dir():
        raise ParameterError(f"argument --out: {out} is a folder")
    if not out.resolve().parent.is_dir():
        raise ParameterError(f"argument --out: the folder of {out} does not exist")
    if not os.access(out.resolve().parent, os.W_OK):
        raise ParameterError(f"argument --out: the folder of {out} is not writable")
    page = replay_html(load_logged_poses(results_dir), title=f"fwemu replay: {results_dir.resolve().name}")
    partial = out.with_name(f".{out.name}.part")
    partial.write_text(page)
    partial.replace(out)
    return out
