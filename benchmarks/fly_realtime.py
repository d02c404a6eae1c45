"""``fwemu fly`` against the wall clock, watched by a browser: how far simulated time falls behind, how late the
pilot's reads come, and how fast both cameras' images update in the page (docs/live_sessions.md).

Runs a live session of ``scenarios/live/aerosonde.yaml`` at 1× for ``--minutes``, in python mode or with
``--mode fast`` in fast mode (the reference built a read period at a time), with the cockpit's page open in
headless Chromium (Debian's, software-rendered: this machine has no GPU) for the whole session: the full page
(the 3-D scene and the cameras), or with ``--page cameras`` the page without its scene (``/?scene=0``), or with
``--page none`` no browser at all (the cameras still render). The browser's keys roll the aircraft a little left
and right every 5 s (a held key's repeats), so that the sticks move and spring back all
through the session; a freeze (a limit crossed) is reset from the page and counted.

The browser runs as a user's would: without the privilege to raise its own priority (as root, Chromium
raises its GPU process to nice -8, above the flight; ``setpriv`` drops that privilege) and, as
docs/live_sessions.md asks on a machine without a GPU, at ``--browser-nice`` (default 15). The JSON gives the
niceness its GPU process had.

Prints one JSON line: the session's real-time figures (the lag of simulated time behind the wall clock at the
end and at worst; the reads, the largest lateness, and how many came more than a read period late), the
cameras' renders (due, made, dropped) and the image rates the page measured (median, tenth percentile and lowest of its
once-a-second reports), and the freezes.

Run: ``python benchmarks/fly_realtime.py [--minutes 10] [--page full|cameras|none] [--camera-rate 15]
[--mode python|fast] [--browser-nice 15]``.
"""

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
UTIME_FIELD, STIME_FIELD, NICE_FIELD = 11, 12, 16
"""User time's, system time's and the niceness' places in ``/proc/PID/stat`` after the command's name (its 14th,
15th and 19th fields)."""
sys.path.insert(0, str(ROOT / "tests"))

from browser import DevTools, chromium  # noqa: E402

import fwemu_drake  # noqa: E402
from fwemu_drake.live.cockpit_process import BROWSER_NICENESS  # noqa: E402
from fwemu_drake.live.fly import FlyOptions, fly_in_browser  # noqa: E402


def browser_launcher(niceness: int) -> tuple[str, ...]:
    """The command that starts the browser at ``niceness``, without the privilege to raise it when run as root."""
    drop = ("setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice")
    return ("nice", "-n", str(niceness), *(drop if os.geteuid() == 0 and shutil.which("setpriv") else ()))


def gpu_process_stats() -> list[list[str]]:
    """The ``/proc/PID/stat`` fields after the command's name of each of the browser's GPU processes (the ones
    drawing WebGL)."""
    stats = []
    for entry in Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and b"--type=gpu-process" in (entry / "cmdline").read_bytes():
                stats.append((entry / "stat").read_text().rsplit(")", 1)[1].split())
        except OSError:
            continue
    return stats


def gpu_process_niceness() -> int | None:
    """The niceness of the browser's GPU process, or None without one."""
    return next((int(fields[NICE_FIELD]) for fields in gpu_process_stats()), None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--page", choices=("full", "cameras", "none"), default="full")
    parser.add_argument("--camera-rate", type=float, default=15.0)
    parser.add_argument("--mode", choices=("python", "fast"), default="python")
    parser.add_argument("--browser-nice", type=int, choices=range(0, 20), default=BROWSER_NICENESS, metavar="0..19")
    args = parser.parse_args()
    seconds = 60.0 * args.minutes
    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(
        ROOT / "scenarios" / "live" / "aerosonde.yaml", overrides=[f"duration_s: {seconds + 600.0}",
                                                               f"simulation_mode: {args.mode}"]))
    urls, frames, out = [], [], {}
    options = FlyOptions(camera_rate_hz=args.camera_rate)

    def fly() -> None:
        out["record"], out["figures"] = fly_in_browser(resolved, options, announce=urls.append,
                                                       observers=[lambda frame: frames.append(frame.frozen)])

    thread = threading.Thread(target=fly, daemon=True)
    thread.start()
    while not urls:
        time.sleep(0.1)
    page = re.search(r"open (\S+)", urls[0]).group(1)
    freezes = 0
    with tempfile.TemporaryDirectory() as work:
        devtools = (DevTools(chromium(), Path(work), size=(1280, 720), launcher=browser_launcher(args.browser_nice))
                    if args.page != "none" else None)
        if devtools is not None:
            devtools.open(page + ("?scene=0" if args.page == "cameras" else ""))
        start, side = time.monotonic(), 1
        while time.monotonic() - start < seconds:
            time.sleep(5.0)
            if devtools is None:
                continue
            if frames and frames[-1]:
                devtools.key("KeyR", key="r", virtual=82)
                freezes += 1
                continue
            code = "ArrowRight" if side > 0 else "ArrowLeft"
            for _ in range(6):
                devtools.key(code, key=code, virtual=39 if side > 0 else 37)
                time.sleep(0.04)
            side = -side
        gpu_nice = gpu_process_niceness()
        if devtools is not None:
            devtools.key("KeyQ", key="q", virtual=81)
            thread.join(60.0)
            devtools.close()
    record, figures = out["record"], out["figures"]
    timing = {key: value for key, value in record.timing.items()}
    print(json.dumps({"mode": args.mode, "page": args.page, "minutes": args.minutes, "timing": timing,
                      "cameras": figures["cameras"],
                      "page_fps": figures["page_fps"], "page_webgl": figures["page_webgl"],
                      "browser_gpu_process_nice": gpu_nice, "freezes_reset": freezes,
                      "resets": sum(event["event"] == "reset" for event in record.events)}))


if __name__ == "__main__":
    main()
