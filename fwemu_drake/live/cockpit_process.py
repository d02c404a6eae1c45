"""The cockpit's own process: the page's HTTP server and both cameras' renders, away from the flight's core.

This module owns :func:`run_cockpit`, the child process :class:`~fwemu_drake.live.cockpit.Cockpit` starts, and
the page (:data:`PAGE`). Serving and rendering here keeps the flight's process free of both: the simulation
holds its interpreter most of the time, and a server thread there answered slowly.

The child listens on 127.0.0.1 (Python's ``http.server``) and serves:

- ``/``: the page. Meshcat's page fills its left in a frame (``/?scene=0``: without it, for a second screen);
  on its right, the readout (each line green, amber
  near a limit, red past one) and the two cameras' newest images side by side, each with the rate at which new
  images arrive in the page, measured there. Keys pressed on the page (outside Meshcat's frame, where Meshcat
  takes them itself) are sent to ``/key``.
- ``/readout.json``: the newest readout the flight sent.
- ``/camera/aircraft_camera.jpg?after=N`` and ``/camera/gimbal_camera.jpg?after=N``: the newest image, once there
  is one newer than frame N (waiting at most a second), its frame number in the ``X-Frame`` header.
- ``POST /key`` (``{"code"}``) and ``POST /page`` (``{"fps": {camera: images a second}, "webgl": the browser's
  WebGL renderer}``), passed to the flight.

From the flight it takes ``("readout", dict)`` and None (the end), and answers ``("ready", url)``,
``("rendered", number, seconds)``, ``("key", code)`` and ``("page", report)``. The flight sends the cameras'
poses to a renderer's process of their own (:func:`run_renderer`: a
:class:`~fwemu_drake.viz.camera_render.CameraRenderer` of ``fwemu render``'s scene, each image encoded as JPEG
with Pillow, which matplotlib already needs), which sends the images here.
"""

import html
import http.server
import io
import json
import os
import tempfile
import threading
import time
from pathlib import Path

from PIL import Image

from ..viz.camera_render import CameraRenderer
from ..viz.camera_scene import CameraIntrinsics, CameraScene

CAMERAS = ("aircraft_camera", "gimbal_camera")
"""The two streams: the aircraft's camera and the multicopter's gimbal camera."""
JPEG_QUALITY = 85
RENDERER_NICENESS = 5
"""How much lower than the flight's the renderer's priority is (``os.nice``): the flight first, then the images,
then a browser started at :data:`BROWSER_NICENESS`."""
BROWSER_NICENESS = 15
"""The niceness the page asks for when the browser draws WebGL in software: ten steps below the renderer's
priority, so that the renderer gets some nine tenths of what the two contend for (Linux's scheduler weighs each
step of niceness by about 1.25)."""
IMAGE_WAIT_S = 1.0
"""How long a request for a newer image waits for one (s)."""
PAGE_KEYS = ("KeyW", "KeyS", "KeyA", "KeyD", "ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "KeyP", "KeyR",
             "KeyQ", "KeyC")
"""The keys the page passes on (the sticks', the controls' and the chase view's)."""
SOFTWARE_WEBGL = ("SwiftShader", "llvmpipe", "softpipe", "Software Rasterizer")
"""Words in the name of a WebGL renderer that draws in software, as browsers name them (any case): on such a
browser the page says so and asks for the browser to run at a lower priority."""


def software_webgl(renderer: str) -> bool:
    """Whether the WebGL renderer named ``renderer`` (as a browser names it) draws in software."""
    return any(word.lower() in renderer.lower() for word in SOFTWARE_WEBGL)

PAGE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>TITLE</title>
<style>
body { margin: 0; display: flex; height: 100vh; font: 13px monospace; background: #111; color: #ddd; }
#scene { flex: 1; border: 0; }
#side { width: 660px; padding: 8px; overflow-y: auto; }
.line { padding: 1px 4px; } .ok { color: #8f8; } .near { color: #fb3; } .past { color: #f44; font-weight: bold; }
#status { font-size: 15px; margin: 6px 0; } .cams { display: flex; gap: 8px; }
.cam img { width: 320px; height: 240px; background: #333; display: block; }
</style></head><body>
<iframe id="scene" src="MESHCAT" allow="gamepad; fullscreen"></iframe>
<div id="side">
<div id="status"></div>
<div id="webgl" class="near"></div>
<div class="cams">
<div class="cam"><div>aircraft camera <span id="fps_aircraft_camera">-</span> fps</div><img id="aircraft_camera"></div>
<div class="cam"><div>multicopter camera <span id="fps_gimbal_camera">-</span> fps</div><img id="gimbal_camera"></div>
</div>
<div id="readout"></div>
<p>Keys: W/S throttle, A/D yaw, arrows roll and pitch (up: nose down); P pause, R reset, C chase view, Q quit.
A gamepad works in transmitter mode MODE. Meshcat's controls (top right of the scene) hold the sliders and
buttons.</p>
</div>
<script>
if (new URLSearchParams(location.search).get("scene") === "0") document.getElementById("scene").remove();
const KEYS = PAGE_KEYS;
document.addEventListener("keydown", e => {
  if (!KEYS.includes(e.code)) return;
  e.preventDefault();
  fetch("/key", {method: "POST", body: JSON.stringify({code: e.code})}).catch(() => {});
});
const fps = {};
const webgl = (() => {
  const gl = document.createElement("canvas").getContext("webgl");
  if (!gl) return null;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  return gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
})();
if (webgl && SOFTWARE_WEBGL.some(w => webgl.toLowerCase().includes(w)) && document.getElementById("scene"))
  document.getElementById("webgl").textContent = "This browser draws the 3-D scene in software (" + webgl +
    "): it takes every cycle it gets. Start the browser at a lower priority (nice -n BROWSER_NICENESS) so " +
    "that the flight and the cameras keep their rates.";
async function camera(name) {
  let last = -1, shown = [];
  for (;;) {
    try {
      const response = await fetch("/camera/" + name + ".jpg?after=" + last, {cache: "no-store"});
      const number = parseInt(response.headers.get("X-Frame") || "-1");
      if (response.ok && number > last) {
        const url = URL.createObjectURL(await response.blob());
        const img = document.getElementById(name);
        const old = img.src; img.src = url; if (old.startsWith("blob:")) URL.revokeObjectURL(old);
        last = number; shown.push(performance.now());
      }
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
      document.getElementById("readout").innerHTML = (r.lines || []).map(l =>
        '<div class="line ' + l.level + '">' + l.text.replace(/&/g, "&amp;").replace(/</g, "&lt;") + "</div>").join("");
      const s = document.getElementById("status");
      s.className = r.frozen ? "past" : "ok";
      s.textContent = r.frozen ? "FROZEN: " + r.frozen + " (R resets)" : (r.paused ? "PAUSED (P resumes)" : "flying");
    } catch (e) {}
    await new Promise(r => setTimeout(r, 100));
  }
}
setInterval(() => fetch("/page", {method: "POST", body: JSON.stringify({fps: fps, webgl: webgl})})
  .catch(() => {}), 1000);
CAMERA_LOOPS
readout();
</script></body></html>
"""


class _Shared:
    """What the server threads and the render loop share."""

    def __init__(self, connection):
        self.connection, self.send_lock = connection, threading.Lock()
        self.changed = threading.Condition()
        self.images: dict[str, bytes] = {}
        self.frame, self.frame_time_s = -1, 0.0
        self.readout: dict = {"lines": [], "frozen": None, "paused": False}

    def send(self, message: tuple) -> None:
        with self.send_lock:
            self.connection.send(message)


def _handler(shared: _Shared, page: bytes):
    class Handler(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # quiet: the terminal is the pilot's
            pass

        def _send(self, body: bytes, kind: str, headers: dict | None = None, status: int = 200) -> None:
            self.send_response(status)
            for key, value in {"Content-Type": kind, "Content-Length": str(len(body)), "Cache-Control": "no-store",
                               **(headers or {})}.items():
                self.send_header(key, value)
            self.end_headers()
            try:
                self.wfile.write(body)
            except (BrokenPipeError, ConnectionResetError):  # the page went away meanwhile
                pass

        def do_GET(self) -> None:
            path, _, query = self.path.partition("?")
            if path == "/":
                self._send(page, "text/html; charset=utf-8")
            elif path == "/readout.json":
                with shared.changed:
                    body = json.dumps(shared.readout).encode()
                self._send(body, "application/json")
            elif path.startswith("/camera/") and path.removeprefix("/camera/").removesuffix(".jpg") in CAMERAS:
                after = int(query.removeprefix("after=")) if query.removeprefix("after=").lstrip("-").isdigit() else -1
                name = path.removeprefix("/camera/").removesuffix(".jpg")
                with shared.changed:
                    shared.changed.wait_for(lambda: shared.frame > after, timeout=IMAGE_WAIT_S)
                    image, frame, time_s = shared.images.get(name), shared.frame, shared.frame_time_s
                if image is None:
                    self._send(b"", "image/jpeg", status=404)
                else:
                    self._send(image, "image/jpeg", {"X-Frame": str(frame), "X-Time": f"{time_s:.3f}"})
            else:
                self._send(b"not found", "text/plain", status=404)

        def do_POST(self) -> None:
            length = min(int(self.headers.get("Content-Length") or 0), 65536)
            try:
                report = json.loads(self.rfile.read(length) or b"{}")
            except ValueError:
                report = None
            if not isinstance(report, dict) or self.path not in ("/key", "/page"):
                self._send(b"", "text/plain", status=400)
                return
            if self.path == "/key" and report.get("code") in PAGE_KEYS:
                shared.send(("key", report["code"]))
            elif self.path == "/page":
                shared.send(("page", report))
            self._send(b"", "text/plain", status=204)

    return Handler


def _jpeg(rgb) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="JPEG", quality=JPEG_QUALITY)
    return buffer.getvalue()


def run_renderer(poses, images, scene: CameraScene, intrinsics: CameraIntrinsics) -> None:
    """The renderer's process: renders each ``(number, time_s, {camera: (p_W, R_WC)})`` from ``poses`` and sends
    ``(number, time_s, {camera: JPEG}, seconds it took)`` to the cockpit's process on ``images`` (after "ready",
    once built); ends on None. It runs below the flight's priority (:data:`RENDERER_NICENESS`): when the machine
    is busy, the images drop, never the flight."""
    os.nice(RENDERER_NICENESS)
    with tempfile.TemporaryDirectory(prefix="fwemu_live_textures_") as folder:
        renderer = CameraRenderer(scene, intrinsics, Path(folder))
    images.send("ready")
    try:
        while (request := poses.recv()) is not None:
            number, time_s, camera_poses = request
            started = time.perf_counter()
            rendered = {name: _jpeg(renderer.render_colour(*camera_poses[name])) for name in CAMERAS}
            images.send((number, time_s, rendered, time.perf_counter() - started))
    except (EOFError, OSError):
        pass


def _receive_renders(renderer, shared: _Shared) -> None:
    """The images the renderer answers, published to the server's threads and reported to the flight."""
    while True:
        try:
            number, time_s, images, seconds = renderer.recv()
        except (EOFError, OSError):
            return
        with shared.changed:
            shared.images, shared.frame, shared.frame_time_s = images, number, time_s
            shared.changed.notify_all()
        shared.send(("rendered", number, seconds))


def run_cockpit(connection, images, title: str, meshcat_url: str, transmitter_mode: int, cameras: bool,
                port: int) -> None:
    """The cockpit's process (see the module): serves the page on ``127.0.0.1:port`` (0: a free port) and, with
    ``cameras``, publishes the images the renderer's process (:func:`run_renderer`) sends on ``images``: a render
    holds its interpreter, so it runs apart from the server, which then never waits for one."""
    shared = _Shared(connection)
    loops = "\n".join(f'camera("{name}");' for name in CAMERAS) if cameras else ""
    page = (PAGE.replace("TITLE", html.escape(title)).replace("MESHCAT", html.escape(meshcat_url))
            .replace("CAMERA_LOOPS", loops).replace("MODE", str(transmitter_mode))
            .replace("PAGE_KEYS", json.dumps(list(PAGE_KEYS))).replace("BROWSER_NICENESS", str(BROWSER_NICENESS))
            .replace("SOFTWARE_WEBGL", json.dumps([word.lower() for word in SOFTWARE_WEBGL])))
    if cameras:
        if images.recv() != "ready":
            return
        threading.Thread(target=_receive_renders, args=(images, shared), daemon=True,
                         name="fwemu-cockpit-renders").start()
    server = http.server.ThreadingHTTPServer(("127.0.0.1", port), _handler(shared, page.encode()))
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True, name="fwemu-cockpit-server").start()
    shared.send(("ready", f"http://127.0.0.1:{server.server_address[1]}/"))
    try:
        while (message := connection.recv()) is not None:
            if message[0] == "readout":
                with shared.changed:
                    shared.readout = message[1]
    except (EOFError, OSError):
        pass
    finally:
        server.shutdown()
        server.server_close()
