"""The 3-D replay of a run: one self-contained HTML file, viewable offline.

This module owns :func:`write_replay` (``fwemu replay``) and the names of the
replay's animated nodes (:data:`REPLAY_NODES`). It draws the logged poses
(:mod:`~fwemu_drake.viz.run_folder`) into Drake's Meshcat, records them as
an animation at the log's rate, and writes Meshcat's static HTML export
(three.js and the recording inlined; no server, no network). It shows the live session's scene
(:mod:`~fwemu_drake.viz.scene_shapes`):

- the renders' world: the textured ground and sky, and the landmarks ``fwemu render`` places for this log;
- the aircraft (the Edge 540's shape, translucent, so that the multicopter flying inside it at its camera
  stays visible), the multicopter and its gimbal: the roll yoke at ``R_WM Rx(φ_G)`` and the camera at its logged
  pose;
- both cameras' frusta (aircraft red, gimbal blue) at the render intrinsics' field of view, and their trails,
  growing with time;
- a chase view: while the animation's time moves, the page's script puts the camera behind and above the
  aircraft (:func:`_chase_views`, the live chase view's offsets, along its heading smoothed over 1 s), in the
  y-up frame Meshcat's camera and orbit target use; paused, the mouse orbits and zooms it;
- a head-up readout at the animation's time (time, altitude, ground speed, both camera errors);
- Meshcat's animation controls (play, pause, time slider, speed).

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
import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from ..strict_yaml import ParameterError
from ..run.folders import RunFolder
from ..run.outputs import REPLAY_FILE
from ..numerics.rotation import gimbal_rotation, rotation_matrix_from_quaternion
from .camera_scene import CameraIntrinsics, scene_for_flight
from .run_folder import LoggedPoses, load_logged_poses
from .scene_shapes import (
    AIRCRAFT_CAMERA_RGBA,
    EDGE_540_WINGSPAN_M,
    GIMBAL_CAMERA_RGBA,
    SCENE_NODES,
    add_vehicles,
    add_world,
    chase_heading,
    chase_view,
)

REPLAY_NODES = SCENE_NODES
"""The animated nodes, under ``/fwemu/``."""
POSITION_GRID_M = 8.0
"""The grid of the parent nodes' translations (m): a power of two, so that its multiples are exact in
single precision."""
READOUT_RATE_HZ = 25.0
"""The readout's samples of the log (Hz)."""
READOUT_HTML = """<div id="fwemu-readout" style="position: fixed; left: 8px; bottom: 8px; padding: 6px 10px;
font: 13px monospace; color: #8f8; background: rgba(0, 0, 0, 0.6); white-space: pre; pointer-events: none"></div>
<script>
(() => {
  const S = SERIES, box = document.getElementById("fwemu-readout");
  let shown = null;
  function show() {
    const ready = typeof viewer !== "undefined" && viewer.animator;
    const a = ready && viewer.animator.actions.length ? viewer.animator.actions[0].time : 0;
    let i = 0, lo = 0, hi = S.t.length - 1;
    while (lo <= hi) { const m = (lo + hi) >> 1; if (S.t[m] <= a) { i = m; lo = m + 1; } else { hi = m - 1; } }
    if (ready && viewer.controls && viewer.camera && a !== shown) {  // the chase view, when the time moves
      viewer.camera.position.set(...S.eye[i]);
      viewer.controls.target.set(...S.target[i]);
      viewer.controls.update();
      viewer.set_dirty();
      shown = a;
    }
    box.textContent = "t " + S.t[i].toFixed(2) + " s   altitude " + S.altitude[i].toFixed(1) + " m   speed "
      + S.speed[i].toFixed(1) + " m/s\\ncamera error " + S.position_error[i].toExponential(2) + " m, "
      + S.attitude_error[i].toExponential(2) + " deg";
  }
  setInterval(show, 20);  // timers, not animation frames: they run in a headless page's virtual time too
  show();
})();
</script>
"""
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


def _chase_views(positions: np.ndarray, R_WA: np.ndarray, sample_period_s: float,
                 span_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The chase view's eyes and targets (k, 3; m, W) along the aircraft's path (:func:`chase_heading`,
    :func:`chase_view`, as the live scene's), looking along W's x until the heading is known."""
    heading, eyes, targets = None, [], []
    for position, R in zip(positions, R_WA):
        heading = chase_heading(heading, R, sample_period_s)
        eye, target = chase_view(position, np.array([1.0, 0.0, 0.0]) if heading is None else heading, span_m)
        eyes.append(eye)
        targets.append(target)
    return np.array(eyes), np.array(targets)


def _readout(poses: LoggedPoses, R_WA: np.ndarray) -> str:
    """The replay's head-up readout and chase view: an overlay that shows, at the animation's time, the time, the
    altitude, the aircraft's ground speed and both camera errors, and puts the camera at the chase view there,
    from :data:`READOUT_RATE_HZ` samples of the log (``R_WA``: the aircraft's attitude at each)."""
    step = max(1, int(round(1.0 / (READOUT_RATE_HZ * float(np.median(np.diff(poses.t)))))))
    rows = slice(None, None, step)
    p = poses.poses["aircraft"][:, :3]
    speed = np.linalg.norm(np.gradient(p, poses.t, axis=0), axis=1)
    data = {"t": poses.t[rows], "altitude": p[rows, 2], "speed": speed[rows],
            "position_error": poses.camera_position_error_m[rows], "attitude_error": poses.camera_attitude_error_deg[rows]}
    series = {name: [round(float(v), 9) for v in values] for name, values in data.items()}
    views = _chase_views(p[rows], R_WA[rows], float(np.median(np.diff(poses.t[rows]))), EDGE_540_WINGSPAN_M)
    # three.js's world is y-up: W's (x, y, z) is its (x, z, −y), the frame Meshcat's camera and its target use.
    for name, points in zip(("eye", "target"), views):
        series[name] = [[round(float(x), 4), round(float(z), 4), round(float(-y), 4)] for x, y, z in points]
    series = json.dumps(series)
    return READOUT_HTML.replace("SERIES", series)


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
    scene = scene_for_flight(poses.poses["aircraft_camera"],
                             [poses.poses["gimbal_camera"][:, :3], poses.poses["multicopter"][:, :3]], intrinsics)
    with tempfile.TemporaryDirectory(prefix="fwemu_replay_world_") as folder:
        add_world(meshcat, scene, Path(folder))
    eyes, targets = _chase_views(positions["aircraft"][:1], rotations["aircraft"][:1], sample_period,
                                 EDGE_540_WINGSPAN_M)
    meshcat.SetCameraPose(eyes[0], targets[0])  # the view until the page's script first sets it
    page = meshcat.StaticHtml()
    page = re.sub(r"<title>[^<]*</title>", lambda _: f"<title>{html.escape(title)}</title>", page, count=1)
    at = page.rfind("</body>")
    return page[:at] + _readout(poses, rotations["aircraft"]) + page[at:]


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
