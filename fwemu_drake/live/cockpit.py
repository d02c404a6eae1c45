"""The cockpit of a live session, on the flight's side: the readout, the cameras' poses, the page's keys.

This module owns :class:`Cockpit`, an observer of the session's frames that starts and feeds the cockpit's own
process (:mod:`~fwemu_drake.live.cockpit_process`: the page and the camera renders).

- **The readout.** At each frame it computes the readout (:func:`~fwemu_drake.live.readout.readout`) and sends
  it at :data:`READOUT_RATE_HZ`. Every change of a limit's level (``ok``, ``near``, ``past``) is kept as an event
  ``{"event": "limit_<level>", "limit", "time_s", "wall_s", "margin"}``.
- **The cameras.** A render falls due every ``1/camera_rate_hz`` of wall-clock time. It is sent (both cameras'
  poses, at the first frame the renderer is idle) to the renderer's process; one still unsent when the next
  falls due is dropped and counted. The flight never waits for the images.
- **The page's keys** go to ``on_key`` (the session's sticks and controls), and what the page measured is kept
  (:meth:`Cockpit.page_fps`), with the browser's WebGL renderer (:meth:`Cockpit.page_webgl`).
"""

import multiprocessing
import threading
import time
from collections.abc import Callable

import numpy as np

from ..run.feasibility import VehicleLimit
from ..scenario.resolve import ResolvedScenario
from ..viz.camera_scene import CameraIntrinsics, CameraScene
from .cockpit_process import CAMERAS, run_cockpit, run_renderer, software_webgl
from .readout import frame_poses, readout
from .session import SessionFrame

READOUT_RATE_HZ = 10.0
"""How often the readout is sent to the page (Hz, wall clock)."""
START_TIMEOUT_S = 120.0
"""How long the cockpit's process may take to start (s): it imports Drake and builds its renderer."""


class CockpitUnavailable(RuntimeError):
    """The cockpit's process did not start."""


class Cockpit:
    """The cockpit (see the module).

    Args:
        resolved: the scenario flown.
        limits: the vehicle's limits, for the readout's margins.
        meshcat_url: the page's scene.
        scene: the rendered world (``fwemu render``'s), or None for no camera images.
        intrinsics: both cameras' (320 × 240 by default).
        camera_rate_hz: how many renders a second are asked for (wall clock).
        on_key: called with each key code the page sends (from a receiver thread).
        port: the page's port (0: a free one).
        title: the page's title.
        transmitter_mode: the gamepad's mode, as the page states it.

    Raises:
        CockpitUnavailable: its process did not start within :data:`START_TIMEOUT_S`.
    """

    def __init__(self, resolved: ResolvedScenario, limits: list[VehicleLimit], meshcat_url: str,
                 scene: CameraScene | None, intrinsics: CameraIntrinsics, *, camera_rate_hz: float = 15.0,
                 on_key: Callable[[str], None] = lambda code: None, port: int = 0, title: str = "fwemu fly",
                 transmitter_mode: int = 2):
        self.resolved, self.limits, self.intrinsics = resolved, limits, intrinsics
        self.cameras, self.camera_rate_hz, self.on_key = scene is not None, camera_rate_hz, on_key
        context = multiprocessing.get_context("spawn")  # fresh interpreters: Drake's threads do not fork
        self._connection, child = context.Pipe()
        images_in, images_out = context.Pipe(duplex=False)
        self._poses = None
        self._processes = [context.Process(target=run_cockpit, daemon=True, name="fwemu-cockpit", args=(
            child, images_in, title, meshcat_url, transmitter_mode, scene is not None, port))]
        if scene is not None:
            poses_in, self._poses = context.Pipe(duplex=False)
            self._processes.append(context.Process(target=run_renderer, daemon=True, name="fwemu-cockpit-renderer",
                                                   args=(poses_in, images_out, scene, intrinsics)))
        for process in self._processes:
            process.start()
        for end in (child, images_in, images_out, *((poses_in,) if scene is not None else ())):
            end.close()
        self._lock, self._ready = threading.Lock(), threading.Event()
        self.url = ""
        self.events: list[dict] = []
        self.page_reports: list[dict] = []
        self.requested = self.rendered = self.dropped = 0
        self.render_s: list[float] = []
        self._levels: dict[str, str] = {}
        self._busy, self._owed, self._next_render, self._next_readout = False, False, 0.0, 0.0
        self._started = time.perf_counter()
        threading.Thread(target=self._receive, daemon=True, name="fwemu-cockpit-receiver").start()
        if not self._ready.wait(START_TIMEOUT_S) or not all(process.is_alive() for process in self._processes):
            self.close()
            raise CockpitUnavailable(f"the cockpit's process did not start within {START_TIMEOUT_S:g} s")

    def _receive(self) -> None:
        while True:
            try:
                message = self._connection.recv()
            except (EOFError, OSError):
                return
            kind = message[0]
            if kind == "ready":
                self.url = message[1]
                self._ready.set()
            elif kind == "rendered":
                with self._lock:
                    self.rendered += 1
                    self.render_s.append(message[2])
                    self._busy = False
            elif kind == "key":
                self.on_key(message[1])
            elif kind == "page":
                with self._lock:
                    self.page_reports.append({"wall_s": time.perf_counter() - self._started, **message[1]})
                    del self.page_reports[:-600]  # the last ten minutes

    @staticmethod
    def _send(connection, message: tuple | None) -> None:
        try:
            connection.send(message)
        except (BrokenPipeError, OSError):  # a cockpit's process ended: the flight goes on without it
            pass

    def __call__(self, frame: SessionFrame) -> None:
        """Sends ``frame``'s readout and, when due and the child is idle, its cameras' poses (see the module)."""
        now = time.perf_counter()
        poses = frame_poses(self.resolved, frame)
        lines = readout(self.resolved, self.limits, frame, poses)
        for line in lines:
            if line.margin is not None and self._levels.get(line.name, "ok") != line.level:
                self.events.append({"event": f"limit_{line.level}", "limit": line.name, "time_s": frame.time_s,
                                    "wall_s": now - self._started, "margin": line.margin})
                self._levels[line.name] = line.level
        if now >= self._next_readout:
            self._next_readout = now + 1.0 / READOUT_RATE_HZ
            self._send(self._connection, ("readout", {"lines": [{"name": line.name, "text": line.text, "level": line.level}
                                              for line in lines], "frozen": frame.frozen, "paused": frame.paused,
                                    "time_s": frame.time_s}))
        if not self.cameras:
            return
        with self._lock:
            if now >= self._next_render:  # a render falls due; one still owed from the last is dropped
                self._next_render = max(self._next_render + 1.0 / self.camera_rate_hz, now)
                self.dropped += int(self._owed)
                self._owed = True
            if not self._owed or self._busy:
                return
            self._owed, self._busy = False, True
            self.requested += 1
            number = self.requested
        self._send(self._poses, (number, frame.time_s, {name: poses[name] for name in CAMERAS}))

    def statistics(self) -> dict:
        """How the images kept up: renders due, made and dropped, the drop rate, and the render times (s)."""
        with self._lock:
            times = np.asarray(self.render_s, dtype=float)
            due = self.requested + self.dropped
            return {"rate_hz": self.camera_rate_hz, "width_px": self.intrinsics.width_px,
                    "height_px": self.intrinsics.height_px, "renders_due": due, "rendered": self.rendered,
                    "dropped": self.dropped, "drop_rate": self.dropped / due if due else 0.0,
                    "render_s_median": float(np.median(times)) if times.size else None,
                    "render_s_max": float(times.max()) if times.size else None}

    def page_fps(self) -> dict:
        """The image rates the page measured (images a second per camera): their median, tenth percentile and
        lowest over its reports once both streams were running, or {} if it never reported."""
        rates: dict[str, list[float]] = {}
        with self._lock:
            reports = list(self.page_reports)
        for report in reports:
            fps = report.get("fps") if isinstance(report.get("fps"), dict) else {}
            if all(isinstance(fps.get(name), (int, float)) and fps[name] > 0 for name in CAMERAS):
                for name in CAMERAS:
                    rates.setdefault(name, []).append(float(fps[name]))
        return {name: {"median": float(np.median(values)), "tenth_percentile": float(np.percentile(values, 10.0)),
                       "lowest": min(values), "reports": len(values)}
                for name, values in rates.items()}

    def page_webgl(self) -> dict:
        """The browser's WebGL renderer as the page last reported it (``renderer``, None before a report) and
        whether it draws in software (``software``: SwiftShader, llvmpipe and the like; None before a report)."""
        with self._lock:
            named = [report["webgl"] for report in self.page_reports if isinstance(report.get("webgl"), str)]
        renderer = named[-1] if named else None
        return {"renderer": renderer,
                "software": None if renderer is None else software_webgl(renderer)}

    def close(self) -> None:
        """Ends the cockpit's processes."""
        for connection in (self._connection, self._poses):
            if connection is not None:
                self._send(connection, None)
        for process in self._processes:
            process.join(timeout=10.0)
            if process.is_alive():
                process.terminate()
        for connection in (self._connection, self._poses):
            if connection is not None:
                connection.close()
