"""Both cameras' images during a live session, rendered in a child process so that they never slow the flight.

This module owns :class:`LiveCameras`, an observer of the session's frames. A child process holds a
:class:`~fwemu_drake.viz.camera_render.CameraRenderer` of the scene ``fwemu render`` renders (the same
``RenderEngineVtk`` world and intrinsics) and renders the aircraft's and the multicopter's camera at the poses
it is sent, then encodes each image as JPEG (Pillow, which matplotlib already needs).

At each frame the session hands it, a render is due every ``1/rate_hz`` of wall-clock time. A due render is
sent only when the child is idle: when it is still busy, that render is dropped and counted, never waited for.
The newest images, with their simulated time and a frame number, are what the page serves
(:mod:`~fwemu_drake.live.cockpit`).
"""

import io
import multiprocessing
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from PIL import Image

from ..scenario.resolve import ResolvedScenario
from ..viz.camera_render import CameraRenderer
from ..viz.camera_scene import CameraIntrinsics, CameraScene
from .readout import frame_poses
from .session import SessionFrame

JPEG_QUALITY = 85
CAMERAS = ("aircraft_camera", "gimbal_camera")
"""The two streams: the aircraft's camera and the multicopter's gimbal camera."""


def _jpeg(rgb: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="JPEG", quality=JPEG_QUALITY)
    return buffer.getvalue()


def _render_worker(connection, scene: CameraScene, intrinsics: CameraIntrinsics) -> None:
    """The child: renders each request ``(number, time_s, {camera: (p_W, R_WC)})`` and answers ``(number, time_s,
    {camera: jpeg}, seconds it took)``; ends on None. Mesa's software renderer is kept to one thread
    (``LP_NUM_THREADS``), so that the renders leave the flight its core."""
    os.environ.setdefault("LP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory(prefix="fwemu_live_textures_") as folder:
        renderer = CameraRenderer(scene, intrinsics, Path(folder))
    connection.send("ready")
    while (request := connection.recv()) is not None:
        number, time_s, poses = request
        started = time.perf_counter()
        images = {name: _jpeg(renderer.render_colour(*poses[name])) for name in CAMERAS}
        connection.send((number, time_s, images, time.perf_counter() - started))


class LiveCameras:
    """Renders both cameras beside a live session (see the module).

    Args:
        resolved: the scenario flown.
        scene: the rendered world (``fwemu render``'s, for the flight's area).
        intrinsics: both cameras' (320 × 240 by default).
        rate_hz: how many renders a second it asks for (wall clock).
    """

    def __init__(self, resolved: ResolvedScenario, scene: CameraScene, intrinsics: CameraIntrinsics,
                 rate_hz: float = 15.0):
        self.resolved, self.intrinsics, self.rate_hz = resolved, intrinsics, rate_hz
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_render_worker, args=(child, scene, intrinsics), daemon=True,
                                        name="fwemu-live-cameras")
        self._process.start()
        child.close()
        self._lock = threading.Lock()
        self.latest: tuple[int, float, dict[str, bytes]] | None = None
        """The newest images: ``(frame number, simulated time (s), {camera: JPEG bytes})``."""
        self.requested = self.rendered = self.dropped = 0
        self.render_s: list[float] = []
        self._busy, self._next_due = True, 0.0
        self._ready = threading.Event()
        self._receiver = threading.Thread(target=self._receive, daemon=True, name="fwemu-live-camera-receiver")
        self._receiver.start()

    def _receive(self) -> None:
        while True:
            try:
                answer = self._connection.recv()
            except (EOFError, OSError):
                return
            if answer == "ready":
                self._ready.set()
            with self._lock:
                if answer != "ready":
                    number, time_s, images, seconds = answer
                    self.latest = (number, time_s, images)
                    self.rendered += 1
                    self.render_s.append(seconds)
                self._busy = False

    def wait_ready(self, timeout_s: float = 120.0) -> bool:
        """Waits until the child has built its renderer (at most ``timeout_s``); returns whether it has."""
        return self._ready.wait(timeout_s) and self._process.is_alive()

    def __call__(self, frame: SessionFrame) -> None:
        """Sends ``frame``'s camera poses to be rendered when a render is due and the child is idle; a due render
        while it is busy is dropped."""
        now = time.perf_counter()
        if now < self._next_due:
            return
        self._next_due = max(self._next_due + 1.0 / self.rate_hz, now)
        with self._lock:
            if self._busy:
                self.dropped += 1
                return
            self._busy = True
            self.requested += 1
            number = self.requested
        poses = frame_poses(self.resolved, frame)
        self._connection.send((number, frame.time_s, {name: poses[name] for name in CAMERAS}))

    def statistics(self) -> dict:
        """How the images kept up: renders asked for, made and dropped, the drop rate, and the render times."""
        with self._lock:
            times = np.asarray(self.render_s, dtype=float)
            due = self.requested + self.dropped
            return {"rate_hz": self.rate_hz, "width_px": self.intrinsics.width_px,
                    "height_px": self.intrinsics.height_px, "renders_due": due, "rendered": self.rendered,
                    "dropped": self.dropped, "drop_rate": self.dropped / due if due else 0.0,
                    "render_s_median": float(np.median(times)) if times.size else None,
                    "render_s_max": float(times.max()) if times.size else None}

    def close(self) -> None:
        """Ends the child."""
        try:
            self._connection.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.terminate()
        self._connection.close()
