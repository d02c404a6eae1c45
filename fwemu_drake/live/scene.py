"""A live session's 3-D scene in Meshcat: the bodies at each frame, both cameras' trails, a chase view.

This module owns :class:`LiveScene`, an observer of :class:`~fwemu_drake.live.session.LiveSession`'s frames. It
draws the world and the bodies of :mod:`~fwemu_drake.viz.scene_shapes` (the replay's) under :data:`ROOT`, poses
them at each frame (:func:`~fwemu_drake.live.readout.frame_poses`), draws the last :data:`TRAIL_SECONDS` of
both cameras' paths, and, until the pilot turns it off with the ``Chase view`` button (key C), keeps Meshcat's
camera behind and above the aircraft: :data:`CHASE_DISTANCE_SPANS` wingspans behind it along its heading,
smoothed over :data:`CHASE_HEADING_TIME_S` so that a loop or a roll does not swing the view round at once.
"""

import collections
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat

from ..scenario.resolve import ResolvedScenario
from ..viz.camera_scene import CameraIntrinsics, CameraScene
from ..viz.scene_shapes import (
    AIRCRAFT_CAMERA_RGBA,
    GIMBAL_CAMERA_RGBA,
    add_vehicles,
    add_world,
    chase_heading,
    chase_view,
    set_pose,
)
from .readout import frame_poses
from .session import SessionFrame

ROOT = "/fwemu"
TRAIL_SECONDS = 30.0
"""How much of each camera's path the trails show (s)."""
TRAIL_REDRAW_FRAMES = 5
"""The trails are drawn again every this many frames."""
CHASE_BUTTON, CHASE_KEY = "Chase view", "KeyC"


class LiveScene:
    """Draws a live session's frames into ``meshcat`` (see the module).

    Args:
        meshcat: the session's Meshcat.
        resolved: the scenario flown.
        scene: the rendered world (ground, sky, landmarks), as ``fwemu render`` and the live cameras see it.
        intrinsics: the cameras' (their frusta).
        folder: where the world's textures and meshes are written for Meshcat to read (a temporary folder).
        frame_rate_hz: the session's frame rate (the trails' length in frames).
    """

    def __init__(self, meshcat: Meshcat, resolved: ResolvedScenario, scene: CameraScene, intrinsics: CameraIntrinsics,
                 folder: Path, frame_rate_hz: float):
        self.meshcat, self.resolved = meshcat, resolved
        self.span_m = float(resolved.aircraft.wingspan_m)
        add_world(meshcat, scene, folder)
        add_vehicles(meshcat, ROOT, intrinsics, self.span_m)
        points = max(2, int(TRAIL_SECONDS * frame_rate_hz))
        self.trails = {name: collections.deque(maxlen=points) for name in ("aircraft_camera", "gimbal_camera")}
        self.frame_period_s = 1.0 / frame_rate_hz
        self.heading: np.ndarray | None = None
        self.frames = 0
        self._toggles = 0
        meshcat.AddButton(CHASE_BUTTON, CHASE_KEY)

    @property
    def chase(self) -> bool:
        """Whether the chase view is on (the button, and :meth:`toggle_chase`, toggle it)."""
        return (self.meshcat.GetButtonClicks(CHASE_BUTTON) + self._toggles) % 2 == 0

    def toggle_chase(self) -> None:
        """Turns the chase view off or on, as its button does."""
        self._toggles += 1

    def __call__(self, frame: SessionFrame) -> None:
        """Draws ``frame``."""
        poses = frame_poses(self.resolved, frame)
        for name, (position, R) in poses.items():
            set_pose(self.meshcat, f"{ROOT}/{name}/pose", position, R)
        for name, trail in self.trails.items():
            trail.append(np.array(poses[name][0], dtype=float))
        self.frames += 1
        if self.frames % TRAIL_REDRAW_FRAMES == 0 and len(self.trails["aircraft_camera"]) > 1:
            for name, rgba in (("aircraft_camera", AIRCRAFT_CAMERA_RGBA), ("gimbal_camera", GIMBAL_CAMERA_RGBA)):
                self.meshcat.SetLine(f"{ROOT}/trails/{name}", np.array(self.trails[name]).T, 3.0, rgba)
        self._chase(*poses["aircraft"])

    def _chase(self, position: np.ndarray, R_WA: np.ndarray) -> None:
        self.heading = chase_heading(self.heading, R_WA, self.frame_period_s)
        if self.heading is not None and self.chase:
            self.meshcat.SetCameraPose(*chase_view(position, self.heading, self.span_m))
