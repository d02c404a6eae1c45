"""``fwemu fly`` in a real browser: headless Chromium presses the keys, moves a slider, resets, watches both
cameras update, quits; the session's folder replays through ``fwemu run``."""

import os
import re
import threading
import time

import numpy as np
import pytest

import fwemu_drake
from browser import DevTools, chromium
from conftest import ROOT
from fwemu_drake.cli import main
from fwemu_drake.layouts import FW_ANGULAR_VELOCITY, FW_POSITION, FW_QUATERNION
from fwemu_drake.live.fly import FlyOptions, fly_in_browser, write_session
from fwemu_drake.run.folders import RunFolder
from fwemu_drake.run.python_mode import simulate_python

BROWSER = chromium()
REQUIRED = bool(os.environ.get("FWEMU_REQUIRE_BROWSER"))
LIVE = ROOT / "scenarios" / "live" / "aerosonde.yaml"
# A slider's row in Meshcat's controls, by its name.
SLIDER = ("Array.from(document.querySelectorAll('li.cr.number')).find(r => "
          "r.querySelector('.property-name').textContent === '{name}').querySelector('.slider')")


class Session:
    """A live session in a thread, with every frame kept."""

    def __init__(self, resolved):
        self.frames, self.urls, self.out = [], [], {}
        self.thread = threading.Thread(target=self._fly, args=(resolved,), daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 120.0
        while not self.urls and self.thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert self.urls, "the session never announced its page"
        self.page, self.meshcat = re.search(r"open (\S+) .* at (\S+)$", self.urls[0]).groups()

    def _fly(self, resolved) -> None:
        self.out["record"], self.out["figures"] = fly_in_browser(resolved, FlyOptions(), announce=self.urls.append,
                                                                 observers=[self.frames.append])

    def since(self, start: int) -> list:
        return self.frames[start:]

    def hold(self, devtools: DevTools, code: str, seconds: float, **key) -> list:
        """Presses ``code`` repeatedly (a held key's auto-repeat, 25 a second) for ``seconds``; returns the frames
        meanwhile and for half a second after."""
        start = len(self.frames)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            devtools.key(code, **key)
            time.sleep(0.04)
        time.sleep(0.5)
        return self.since(start)


def _camera_pixels(png: bytes, devtools: DevTools) -> dict:
    """The two camera images' pixels in a screenshot."""
    import io

    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    crops = {}
    for name in ("aircraft_camera", "gimbal_camera"):
        left, top, width, height = devtools.evaluate(
            f"(() => {{ const r = document.getElementById('{name}').getBoundingClientRect(); "
            "return [r.left, r.top, r.width, r.height]; })()")
        crops[name] = image[int(top):int(top + height), int(left):int(left + width)]
    return crops


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None and not REQUIRED,
                    reason="no Chromium on this machine (.ci/run installs Debian's chromium; docs/cameras.md)")
def test_a_live_session_in_headless_chromium(tmp_path, offscreen_rendering):
    assert BROWSER is not None, "FWEMU_REQUIRE_BROWSER is set, but no Chromium was found"
    resolved = fwemu_drake.resolve(fwemu_drake.load_scenario(LIVE, overrides=["duration_s: 300.0"]))
    trim = resolved.pilot_input_at(0.0)
    session = Session(resolved)
    devtools = DevTools(BROWSER, tmp_path, size=(1280, 720))
    try:
        devtools.open(session.page)
        devtools.wait_for("['aircraft_camera', 'gimbal_camera'].every(name => document.getElementById(name) "
                          "&& document.getElementById(name).src.startsWith('blob:'))", timeout_s=60.0)
        # Both cameras' images update in the page: screenshots a second apart differ in both.
        first = _camera_pixels(devtools.screenshot(), devtools)
        time.sleep(1.0)
        second = _camera_pixels(devtools.screenshot(), devtools)
        for name in first:
            assert np.abs(first[name] - second[name]).max() > 20, name
        assert devtools.evaluate("fps.aircraft_camera") > 0 and devtools.evaluate("fps.gimbal_camera") > 0
        # Keys on the page: the right arrow rolls the aircraft right, the up arrow pushes the nose down.
        roll = session.hold(devtools, "ArrowRight", 1.0, key="ArrowRight", virtual=39)
        assert max(frame.command[1] for frame in roll) > trim[1] + 0.05  # aileron right
        assert max(frame.aircraft_state[FW_ANGULAR_VELOCITY][0] for frame in roll) > 0.05  # rolling right (FLU x)
        pitch = session.hold(devtools, "ArrowUp", 1.0, key="ArrowUp", virtual=38)
        assert max(frame.command[2] for frame in pitch) > trim[2] + 0.05  # elevator down
        # Nose down (FLU y), by however much the key's repeats moved the stick in the second (fewer on a busy
        # machine); level flight holds it at zero to rounding.
        assert max(frame.aircraft_state[FW_ANGULAR_VELOCITY][1] for frame in pitch) > 0.01
        # A slider in Meshcat's own page: the throttle at 90 % raises the thrust.
        meshcat = DevTools(BROWSER, tmp_path / "meshcat", size=(1280, 720))
        try:
            meshcat.open(session.meshcat)
            # The page's controls arrive over Meshcat's websocket after the page loads: wait for the slider.
            meshcat.wait_for("document.querySelector('.close-button') !== null")
            meshcat.wait_for(f"(() => {{ try {{ return ({SLIDER.format(name='throttle')}) != null; }} "
                             "catch (error) { return false; } })()")
            time.sleep(0.5)
            meshcat.click(*meshcat.centre_of("document.querySelector('.close-button')"))
            time.sleep(0.5)
            start = len(session.frames)
            meshcat.click(*meshcat.centre_of(SLIDER.format(name="throttle"), 0.9))
            time.sleep(1.0)
        finally:
            meshcat.close()
        assert max(frame.command[0] for frame in session.since(start)) > 1.5 * trim[0]
        # The browser draws WebGL in software (--disable-gpu: SwiftShader), and the page says so.
        assert "draws the 3-D scene in software" in devtools.evaluate('document.getElementById("webgl").textContent')
        # Reset: back to the start.
        start = len(session.frames)
        devtools.key("KeyR", key="r", virtual=82)
        time.sleep(1.0)
        after = session.since(start)
        restart = next(i for i in range(1, len(after)) if after[i].time_s < after[i - 1].time_s)
        first = after[restart]
        assert first.time_s < 0.2 and first.frozen is None
        x0 = resolved.aircraft_initial_state  # back at the start, flown on for one or two frames at ~30 m/s
        assert np.linalg.norm(first.aircraft_state[FW_POSITION] - x0[FW_POSITION]) < 35.0 * first.time_s + 0.1
        assert np.abs(first.aircraft_state[FW_QUATERNION] - x0[FW_QUATERNION]).max() < 0.01
        # Fly on a little, then quit from the page.
        session.hold(devtools, "ArrowLeft", 0.5, key="ArrowLeft", virtual=37)
        devtools.key("KeyQ", key="q", virtual=81)
        session.thread.join(60.0)
        assert not session.thread.is_alive(), "the session did not end on Q"
    finally:
        devtools.close()
    record, figures = session.out["record"], session.out["figures"]
    assert record.flight.result.metrics["live"]["ended_by"] == "the pilot quit"
    assert [event["event"] for event in record.events][-2:] == ["reset", "end"]
    assert figures["cameras"]["rendered"] > 10 and figures["page_fps"]
    assert figures["page_webgl"]["software"] is True and "SwiftShader" in figures["page_webgl"]["renderer"]
    # The folder, and its replay through `fwemu run`.
    out = tmp_path / "session"
    with RunFolder(out) as folder:
        write_session(record, folder, extra=figures)
    assert {"metrics.json", "trajectory.csv", "flown_scenario.yaml", "run.json"} <= {p.name for p in out.iterdir()}
    replayed = simulate_python(fwemu_drake.resolve(fwemu_drake.load_scenario(out / "flown_scenario.yaml")))
    flown, again = record.flight.result.log.signals["aircraft_state"], replayed.log.signals["aircraft_state"]
    assert flown.shape == again.shape and np.abs(flown[:3] - again[:3]).max() <= 1e-9
    assert main(["run", str(out / "flown_scenario.yaml"), "--out", str(tmp_path / "replay"), "--quiet",
                 "--no-figures"]) == 0
    assert main(["replay", str(out), "--quiet"]) == 0
    assert main(["render", str(out), "--every", "25", "--no-video", "--quiet"]) == 0
    assert (out / "camera_frames.csv").is_file()
