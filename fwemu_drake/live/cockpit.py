"""The cockpit page of a live session: the 3-D scene, the head-up readout and both cameras' images in one page.

This module owns :class:`ReadoutKeeper` (an observer of the session's frames: the newest readout, and every
change of a limit's level as an event with its time) and :class:`CockpitServer`, a small HTTP server on
127.0.0.1 (Python's own ``http.server``, in a thread) that serves:

- ``/``: the page. Meshcat's page fills its left in a frame (which takes the keyboard's focus, so that the
  sticks' keys reach Meshcat's sliders); on its right, the readout (each line green, amber near a limit, red
  past one) and the two cameras' newest images, side by side, each with the rate at which new images arrive in
  the page, measured there;
- ``/readout.json``: the readout, the freeze and pause, and the cameras' statistics;
- ``/camera/aircraft_camera.jpg`` and ``/camera/gimbal_camera.jpg``: the newest image, its frame number in the
  ``X-Frame`` header;
- ``POST /page``: what the page measured (``{"fps": {camera: images a second}}``), kept for the session's
  metrics.
"""

import html
import http.server
import json
import threading
import time

from ..run.feasibility import VehicleLimit
from ..scenario.resolve import ResolvedScenario
from .cameras import CAMERAS, LiveCameras
from .readout import readout
from .session import SessionFrame

PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>TITLE</title>
<style>
body { margin: 0; display: flex; height: 100vh; font: 13px monospace; background: #111; color: #ddd; }
#scene { flex: 1; border: 0; }
#side { width: 680px; padding: 8px; overflow-y: auto; }
.line { padding: 1px 4px; } .ok { color: #8f8; } .near { color: #fb3; } .past { color: #f44; font-weight: bold; }
#status { font-size: 15px; margin: 6px 0; } .cams { display: flex; gap: 8px; }
.cam img { width: 320px; height: 240px; background: #333; display: block; }
</style></head><body>
<iframe id="scene" src="MESHCAT" allow="gamepad; fullscreen"></iframe>
<div id="side">
<div id="status"></div>
<div class="cams">
<div class="cam"><div>aircraft camera <span id="fps_aircraft_camera">–</span> fps</div><img id="aircraft_camera"></div>
<div class="cam"><div>multicopter camera <span id="fps_gimbal_camera">–</span> fps</div><img id="gimbal_camera"></div>
</div>
<div id="readout"></div>
<div>Keys (click the scene first): W/S throttle, A/D yaw, arrows roll and pitch; P pause, R reset, C chase view,
Q quit. A gamepad works in transmitter mode MODE.</div>
</div>
<script>
const frame = document.getElementById("scene");
frame.addEventListener("load", () => frame.focus());
document.addEventListener("click", e => { if (e.target !== frame) frame.focus(); });
const fps = {};
async function camera(name) {
  let last = -1, shown = [];
  for (;;) {
    try {
      const response = await fetch("/camera/" + name + ".jpg?after=" + last, {cache: "no-store"});
      const number = parseInt(response.headers.get("X-Frame") || "-1");
      if (response.ok && number !== last) {
        const url = URL.createObjectURL(await response.blob());
        const img = document.getElementById(name);
        const old = img.src; img.src = url; if (old.startsWith("blob:")) URL.revokeObjectURL(old);
        last = number; shown.push(performance.now());
      } else { await new Promise(r => setTimeout(r, 15)); }
    } catch (e) { await new Promise(r => setTimeout(r, 500)); }
    const now = performance.now();
    shown = shown.filter(t => now - t < 2000);
    fps[name] = shown.length / 2;
    document.getElementById("fps_" + name).textContent = fps[name].toFixed(1);
  }
}
async function readout() {
  for (;;) {
    try {
      const r = await (await fetch("/readout.json", {cache: "no-store"})).json();
      document.getElementById("readout").innerHTML = r.lines.map(l =>
        '<div class="line ' + l.level + '">' + l.text.replace(/&/g, "&amp;").replace(/</g, "&lt;") + "</div>").join("");
      const s = document.getElementById("status");
      s.className = r.frozen ? "past" : "ok";
      s.textContent = r.frozen ? "FROZEN: " + r.frozen + " (R resets)" : (r.paused ? "PAUSED (P resumes)" : "flying");
    } catch (e) {}
    await new Promise(r => setTimeout(r, 100));
  }
}
setInterval(() => fetch("/page", {method: "POST", body: JSON.stringify({fps: fps})}).catch(() => {}), 1000);
CAMERA_LOOPS
readout();
</script></body></html>
"""


class ReadoutKeeper:
    """Keeps the newest readout of a session's frames, and each change of a limit's level (``ok``, ``near``,
    ``past``) as an event ``{"event": "limit_<level>", "limit", "time_s", "wall_s", "margin"}``."""

    def __init__(self, resolved: ResolvedScenario, limits: list[VehicleLimit]):
        self.resolved, self.limits = resolved, limits
        self._lock = threading.Lock()
        self._levels: dict[str, str] = {}
        self._started = time.perf_counter()
        self.events: list[dict] = []
        self.latest: dict = {"lines": [], "frozen": None, "paused": False, "time_s": 0.0}

    def __call__(self, frame: SessionFrame) -> None:
        """Computes ``frame``'s readout (:func:`~fwemu_drake.live.readout.readout`)."""
        lines = readout(self.resolved, self.limits, frame)
        with self._lock:
            for line in lines:
                if line.margin is not None and self._levels.get(line.name, "ok") != line.level:
                    self.events.append({"event": f"limit_{line.level}", "limit": line.name, "time_s": frame.time_s,
                                        "wall_s": time.perf_counter() - self._started, "margin": line.margin})
                    self._levels[line.name] = line.level
            self.latest = {"lines": [{"name": line.name, "text": line.text, "level": line.level} for line in lines],
                           "frozen": frame.frozen, "paused": frame.paused, "time_s": frame.time_s}

    def snapshot(self) -> dict:
        """The newest readout (a copy)."""
        with self._lock:
            return dict(self.latest)


class CockpitServer:
    """Serves the cockpit page (see the module) on ``127.0.0.1:port`` (0: a free port) in a thread."""

    def __init__(self, meshcat_url: str, keeper: ReadoutKeeper, cameras: LiveCameras | None, *, port: int = 0,
                 title: str = "fwemu fly", transmitter_mode: int = 2):
        self.keeper, self.cameras = keeper, cameras
        self.page_reports: list[dict] = []
        loops = "\n".join(f'camera("{name}");' for name in CAMERAS) if cameras is not None else ""
        page = (PAGE.replace("TITLE", html.escape(title)).replace("MESHCAT", html.escape(meshcat_url))
                .replace("CAMERA_LOOPS", loops).replace("MODE", str(transmitter_mode)))
        self._page = page.encode()
        self._server = http.server.ThreadingHTTPServer(("127.0.0.1", port), self._handler())
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True, name="fwemu-cockpit")
        self._thread.start()

    @property
    def url(self) -> str:
        """The page's address."""
        return f"http://127.0.0.1:{self._server.server_address[1]}/"

    def _handler(self):
        server = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args) -> None:  # quiet: the terminal is the pilot's
                pass

            def _send(self, body: bytes, kind: str, headers: dict | None = None, status: int = 200) -> None:
                self.send_response(status)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                for key, value in (headers or {}).items():
                    self.send_header(key, value)
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self) -> None:
                path = self.path.split("?", 1)[0]
                if path == "/":
                    self._send(server._page, "text/html; charset=utf-8")
                elif path == "/readout.json":
                    body = {**server.keeper.snapshot(),
                            "cameras": server.cameras.statistics() if server.cameras is not None else None}
                    self._send(json.dumps(body).encode(), "application/json")
                elif path.startswith("/camera/") and server.cameras is not None:
                    name = path.removeprefix("/camera/").removesuffix(".jpg")
                    latest = server.cameras.latest
                    if name not in CAMERAS or latest is None:
                        self._send(b"", "image/jpeg", status=404)
                    else:
                        self._send(latest[2][name], "image/jpeg", {"X-Frame": str(latest[0]),
                                                                    "X-Time": f"{latest[1]:.3f}"})
                else:
                    self._send(b"not found", "text/plain", status=404)

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length") or 0)
                try:
                    report = json.loads(self.rfile.read(min(length, 65536)) or b"{}")
                except ValueError:
                    report = None
                if self.path == "/page" and isinstance(report, dict):
                    server.page_reports.append({"wall_s": time.perf_counter(), **report})
                    del server.page_reports[:-600]  # the last ten minutes
                self._send(b"", "text/plain", status=204 if isinstance(report, dict) else 400)

        return Handler

    def page_fps(self) -> dict:
        """The image rates the page measured (images a second per camera): their median and lowest over the
        page's reports once both streams were running, or {} if it never reported."""
        rates: dict[str, list[float]] = {}
        for report in self.page_reports:
            fps = report.get("fps") if isinstance(report.get("fps"), dict) else {}
            if all(isinstance(fps.get(name), (int, float)) and fps[name] > 0 for name in CAMERAS):
                for name in CAMERAS:
                    rates.setdefault(name, []).append(float(fps[name]))
        return {name: {"median": sorted(values)[len(values) // 2], "lowest": min(values), "reports": len(values)}
                for name, values in rates.items()}

    def close(self) -> None:
        """Stops serving."""
        self._server.shutdown()
        self._server.server_close()
