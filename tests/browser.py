"""A headless Chromium for the tests: open an HTML file, run a script in it, read back what it found.

:func:`chromium` finds the browser (``$FWEMU_CHROMIUM``, else ``chromium``,
``chromium-browser``, ``google-chrome`` on the PATH); :func:`probe_replay`
injects a script into a copy of a replay, loads it with
``--dump-dom`` (virtual time, so animations and timers run without waiting)
and returns the JSON the script wrote into the page; :class:`DevTools` drives a live page (``fwemu fly``'s).
"""

import base64
import contextlib
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")

_PROBE = """<script>
(async () => {
  const wait = () => new Promise(resolve => setTimeout(resolve, 50));
  for (let i = 0; i < 1200; i++) {
    if (typeof viewer !== "undefined" && viewer.animator && viewer.animator.actions
        && viewer.animator.actions.length > 0) break;
    await wait();
  }
  const result = {actions: viewer.animator.actions.length, duration: viewer.animator.duration, poses: []};
  for (const t of TIMES) {
    viewer.animator.pause();
    viewer.animator.seek(t);
    if (SETTLE_MS > 0) await new Promise(resolve => setTimeout(resolve, SETTLE_MS));
    viewer.scene.updateMatrixWorld(true);
    result.poses.push({t: t, node: Array.from(viewer.scene_tree.find(PATH).object.matrixWorld.elements),
                       root: Array.from(viewer.scene.matrixWorld.elements)});
  }
  await new Promise(resolve => setTimeout(resolve, Math.max(SETTLE_MS, 50)));
  const readout = document.getElementById("fwemu-readout");
  result.readout = readout ? readout.textContent : null;
  const out = document.createElement("pre");
  out.id = "fwemu-probe";
  out.textContent = JSON.stringify(result);
  document.body.appendChild(out);
})();
</script>"""


def chromium() -> str | None:
    """The path of a Chromium-like browser, or None."""
    given = os.environ.get("FWEMU_CHROMIUM")
    if given:
        return given
    return next((path for name in BROWSERS if (path := shutil.which(name))), None)


def probe_replay(browser: str, html: Path, node_path: list[str], times_s: list[float], work: Path,
                 settle_ms: float = 0.0) -> dict:
    """Opens ``html`` in headless ``browser``, seeks the animation to each of ``times_s`` and returns, per time,
    the named node's and the scene root's world matrices (three.js column-major 4 × 4, as 16 numbers), read
    ``settle_ms`` (the page's virtual time) after the seek, so that the page's own timers have run; and the
    readout's text at the end."""
    page = html.read_text()
    script = (_PROBE.replace("TIMES", json.dumps(times_s)).replace("PATH", json.dumps(node_path))
              .replace("SETTLE_MS", json.dumps(float(settle_ms))))
    at = page.rfind("</body>")
    probe = work / "probe.html"
    probe.write_text(page[:at] + script + page[at:])
    child = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                            f"--user-data-dir={work / 'profile'}", "--virtual-time-budget=60000", "--dump-dom",
                            probe.as_uri()], capture_output=True, text=True, timeout=240)
    found = re.search(r'<pre id="fwemu-probe">(.*?)</pre>', child.stdout, re.S)
    assert found, f"the page wrote no probe result; chromium exited {child.returncode}: {child.stderr[-2000:]}"
    return json.loads(found.group(1))


class DevTools:
    """A headless Chromium driven through the DevTools protocol over a pipe (``--remote-debugging-pipe``: it
    reads commands on its fd 3 and answers on its fd 4, each message JSON ended by a NUL byte), so that the
    tests need no WebSocket library. One page (:meth:`open`); :meth:`evaluate` runs JavaScript in it,
    :meth:`key` presses a key, :meth:`screenshot` captures it. ``launcher`` is a command that runs the browser
    (e.g. ``("nice", "-n", "10")``; empty: the browser itself)."""

    def __init__(self, browser: str, work: Path, size: tuple[int, int] = (1400, 800),
                 launcher: tuple[str, ...] = ()):
        commands_read, self._commands = os.pipe()
        self._answers, answers_write = os.pipe()
        arguments = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                     "--remote-debugging-pipe", f"--user-data-dir={work / 'devtools_profile'}",
                     f"--window-size={size[0]},{size[1]}", "about:blank"]
        # The browser's fds 3 and 4 are the pipes' ends: a shell puts them there and becomes the browser.
        redirect = f'exec "$0" "$@" 3<&{commands_read} 4>&{answers_write} {commands_read}<&- {answers_write}>&-'
        command = [*launcher, browser, *arguments]
        self.process = subprocess.Popen(["bash", "-c", redirect, *command], stdin=subprocess.DEVNULL,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                        pass_fds=(commands_read, answers_write))
        os.close(commands_read)
        os.close(answers_write)
        self._buffer, self._id, self.session = b"", 0, None

    def _receive(self) -> dict:
        while b"\0" not in self._buffer:
            chunk = os.read(self._answers, 1 << 20)
            assert chunk, "Chromium closed its DevTools pipe"
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method: str, params: dict | None = None, *, page: bool = True) -> dict:
        """Sends one command (to the page's session unless ``page`` is false) and returns its result."""
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if page and self.session is not None:
            message["sessionId"] = self.session
        os.write(self._commands, json.dumps(message).encode() + b"\0")
        while True:
            answer = self._receive()
            if answer.get("id") == self._id:
                assert "error" not in answer, f"{method}: {answer['error']}"
                return answer.get("result", {})

    def open(self, url: str) -> None:
        """Opens ``url`` in a new page and attaches to it."""
        target = self.send("Target.createTarget", {"url": url}, page=False)["targetId"]
        self.session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True},
                                 page=False)["sessionId"]
        self.send("Page.enable")
        self.send("Runtime.enable")

    def evaluate(self, expression: str):
        """The value of JavaScript ``expression`` in the page (promises awaited)."""
        result = self.send("Runtime.evaluate", {"expression": expression, "awaitPromise": True,
                                                "returnByValue": True})
        assert "exceptionDetails" not in result, result["exceptionDetails"]
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout_s: float = 60.0, interval_s: float = 0.2):
        """Polls ``expression`` until it is truthy; returns it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            time.sleep(interval_s)
        raise AssertionError(f"{expression} stayed falsy for {timeout_s} s")

    def key(self, code: str, hold_s: float = 0.0, key: str | None = None, virtual: int = 0) -> None:
        """Presses the key ``code`` (a JavaScript ``KeyboardEvent.code``), held ``hold_s``."""
        event = {"code": code, "key": key or code, "windowsVirtualKeyCode": virtual}
        self.send("Input.dispatchKeyEvent", {"type": "keyDown", **event})
        time.sleep(hold_s)
        self.send("Input.dispatchKeyEvent", {"type": "keyUp", **event})

    def click(self, x: float, y: float) -> None:
        """A left click at page coordinates ``(x, y)`` (CSS px)."""
        for kind in ("mousePressed", "mouseReleased"):
            self.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1})

    def centre_of(self, expression: str, fraction: float = 0.5) -> tuple[float, float]:
        """The point ``fraction`` across, half-way down, of the element ``expression`` gives (CSS px)."""
        box = self.evaluate(f"(() => {{ const r = ({expression}).getBoundingClientRect(); "
                            "return [r.left, r.top, r.width, r.height]; })()")
        return box[0] + fraction * box[2], box[1] + 0.5 * box[3]

    def screenshot(self) -> bytes:
        """A PNG of the page."""
        return base64.b64decode(self.send("Page.captureScreenshot", {"format": "png"})["data"])

    def close(self) -> None:
        """Ends the browser."""
        with contextlib.suppress(Exception):
            self.send("Browser.close", page=False)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=10)
        if self.process.poll() is None:
            self.process.kill()
        for fd in (self._commands, self._answers):
            with contextlib.suppress(OSError):
                os.close(fd)
