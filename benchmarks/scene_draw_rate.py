"""What drawing the live 3-D scene costs a browser without a GPU (docs/live_sessions.md).

Flies ``scenarios/live/aerosonde.yaml`` live at 1× without the cameras, and opens Meshcat's own page (not the
cockpit's) in headless Chromium (Debian's, drawing WebGL in software: this machine has no GPU), at 620 × 720
(the scene's share of the cockpit page in ``benchmarks/fly_realtime.py``). After the page has loaded the scene,
it counts Meshcat's renders over ``--seconds`` and the CPU time of the browser's GPU process (the one drawing
WebGL), first with the whole scene shown, then with the scene hidden (``/fwemu`` and ``/world`` not drawn:
Meshcat still draws its empty frame whenever a message arrives). The browser runs as fly_realtime.py starts it.

Prints one JSON line: per case, renders a second, the GPU process's cores, and its CPU time per render.

Run: ``python benchmarks/scene_draw_rate.py [--seconds 10]``.
"""

import argparse
import json
import os
import re
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from browser import DevTools, chromium  # noqa: E402
from fly_realtime import STIME_FIELD, UTIME_FIELD, browser_launcher, gpu_process_stats  # noqa: E402

import fwemu_drake  # noqa: E402
from fwemu_drake.live.cockpit_process import BROWSER_NICENESS  # noqa: E402
from fwemu_drake.live.fly import FlyOptions, fly_in_browser  # noqa: E402

LOADED_S = 12.0
"""How long the page is given to load the scene (textures included) before counting (s)."""
COUNT_RENDERS = """(() => { window.fwemuRenders = 0; const render = viewer.render.bind(viewer);
viewer.render = function () { window.fwemuRenders += 1; render(); }; return true; })()"""
CASES = (("scene shown", "true"), ("scene hidden", "false"))


def gpu_process_ticks() -> int:
    """The CPU time (clock ticks) of the browser's GPU processes so far."""
    return sum(int(fields[UTIME_FIELD]) + int(fields[STIME_FIELD]) for fields in gpu_process_stats())


def measure(devtools: DevTools, seconds: float) -> dict:
    """Meshcat's renders a second and the GPU process's cores over ``seconds``."""
    devtools.evaluate("window.fwemuRenders = 0")
    ticks, started = gpu_process_ticks(), time.monotonic()
    time.sleep(seconds)
    cores = (gpu_process_ticks() - ticks) / os.sysconf("SC_CLK_TCK") / (time.monotonic() - started)
    renders = devtools.evaluate("window.fwemuRenders") / seconds
    return {"renders_per_s": round(renders, 1), "gpu_process_cores": round(cores, 2),
            "gpu_cpu_ms_per_render": round(1e3 * cores / renders, 1) if renders else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="each case's count (s, default 10)")
    parser.add_argument("--browser-nice", type=int, choices=range(0, 20), default=BROWSER_NICENESS, metavar="0..19")
    args = parser.parse_args()
    if args.seconds <= 0.0:
        parser.error(f"argument --seconds: must be positive, got {args.seconds:g}")
    flight_s = LOADED_S + len(CASES) * args.seconds + 5.0
    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(
        ROOT / "scenarios" / "live" / "aerosonde.yaml", overrides=[f"duration_s: {flight_s}"]))
    urls: list[str] = []
    thread = threading.Thread(target=fly_in_browser, args=(resolved, FlyOptions(cameras=False)),
                              kwargs={"announce": urls.append}, daemon=True)
    thread.start()
    while not urls:
        time.sleep(0.1)
    meshcat_url = re.search(r"Meshcat alone is at (\S+)", urls[0]).group(1)
    results = {}
    with tempfile.TemporaryDirectory() as work:
        devtools = DevTools(chromium(), Path(work), size=(620, 720), launcher=browser_launcher(args.browser_nice))
        try:
            devtools.open(meshcat_url)
            time.sleep(LOADED_S)
            devtools.evaluate(COUNT_RENDERS)
            for name, visible in CASES:
                devtools.evaluate(f"for (const path of [['fwemu'], ['world']]) "
                                  f"viewer.scene_tree.find(path).object.visible = {visible}; viewer.set_dirty()")
                results[name] = measure(devtools, args.seconds)
            webgl = devtools.evaluate("(() => { const gl = viewer.renderer.getContext(); "
                                      "const info = gl.getExtension('WEBGL_debug_renderer_info'); "
                                      "return gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER); })()")
            size = devtools.evaluate("[viewer.renderer.domElement.width, viewer.renderer.domElement.height]")
        finally:
            devtools.close()
    thread.join()
    print(json.dumps({"webgl": webgl, "canvas_px": size, "browser_nice": args.browser_nice, **results}))


if __name__ == "__main__":
    main()
