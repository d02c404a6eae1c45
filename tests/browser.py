"""A headless Chromium for the tests: open an HTML file, run a script in it, read back what it found.

:func:`chromium` finds the browser (``$FWEMU_CHROMIUM``, else ``chromium``,
``chromium-browser``, ``google-chrome`` on the PATH); :func:`probe_replay`
injects a script into a copy of a replay, loads it with
``--dump-dom`` (virtual time, so animations and timers run without waiting)
and returns the JSON the script wrote into the page.
"""

import json
import os
import re
import shutil
import subprocess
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
    viewer.scene.updateMatrixWorld(true);
    result.poses.push({t: t, node: Array.from(viewer.scene_tree.find(PATH).object.matrixWorld.elements),
                       root: Array.from(viewer.scene.matrixWorld.elements)});
  }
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


def probe_replay(browser: str, html: Path, node_path: list[str], times_s: list[float], work: Path) -> dict:
    """Opens ``html`` in headless ``browser``, seeks the animation to each of ``times_s`` and returns, per time,
    the named node's and the scene root's world matrices (three.js column-major 4 × 4, as 16 numbers)."""
    page = html.read_text()
    script = _PROBE.replace("TIMES", json.dumps(times_s)).replace("PATH", json.dumps(node_path))
    at = page.rfind("</body>")
    probe = work / "probe.html"
    probe.write_text(page[:at] + script + page[at:])
    child = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                            f"--user-data-dir={work / 'profile'}", "--virtual-time-budget=60000", "--dump-dom",
                            probe.as_uri()], capture_output=True, text=True, timeout=240)
    found = re.search(r'<pre id="fwemu-probe">(.*?)</pre>', child.stdout, re.S)
    assert found, f"the page wrote no probe result; chromium exited {child.returncode}: {child.stderr[-2000:]}"
    return json.loads(found.group(1))
