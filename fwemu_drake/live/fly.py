"""``fwemu fly``: a live session in the browser, and its run folder.

This module owns :func:`fly_in_browser` (Drake's Meshcat on 127.0.0.1 with the sticks, the buttons, the 3-D
scene, the cameras and the cockpit page around a :class:`~fwemu_drake.live.session.LiveSession`),
:class:`FlyOptions`, :class:`MeshcatControls` (the Pause, Reset and Quit buttons, keys P, R and Q, and the keys
pressed on the cockpit page),
:func:`live_camera_scene` (the renders' world for a live flight) and :func:`write_session` (the folder).
"""

import dataclasses
import json
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from ..layouts import FW_POSITION, FW_QUATERNION, FW_VELOCITY, REF_POSITION, REF_QUATERNION
from ..models.camera_reference import camera_reference
from ..numerics.rotation import rotation_matrix_from_quaternion
from ..run.feasibility import vehicle_limits
from ..run.folders import RunFolder
from ..run.outputs import FLOWN_SCENARIO_FILE, write_outputs
from ..run.provenance import RunSource, resolved_scenario_yaml
from ..run.sticks import KEYS, MeshcatSticks, StickAuthority
from ..scenario.resolve import ResolvedScenario
from ..viz.camera_scene import CameraIntrinsics, CameraScene, scene_for_flight
from .cockpit import Cockpit
from .scene import CHASE_KEY, LiveScene
from .session import LiveSession, SessionFrame, SessionOptions, SessionRecord

CONTROL_BUTTONS = {"pause": ("Pause", "KeyP"), "reset": ("Reset", "KeyR"), "quit": ("Quit", "KeyQ")}
"""Each control's Meshcat button and key."""
FULL_THROTTLE_TRIMS = 3.0
"""Full throttle's thrust, in trim thrusts (half throttle is the trim's)."""
LANDMARK_PATH_S = 120.0
"""The live scene's landmarks lie along this long a straight flight from the start (s)."""


@dataclasses.dataclass(frozen=True)
class FlyOptions:
    """How ``fwemu fly`` runs."""

    session: SessionOptions = SessionOptions()
    transmitter_mode: int = 2
    """The gamepad's RC transmitter mode (1 or 2)."""
    meshcat_port: int | None = None
    """Meshcat's port (None: Drake's first free one from 7000)."""
    page_port: int = 0
    """The cockpit page's port (0: a free one)."""
    cameras: bool = True
    """Render both cameras' images live."""
    camera_rate_hz: float = 15.0
    """How many camera renders a second are asked for (wall clock)."""
    intrinsics: CameraIntrinsics = CameraIntrinsics(supersample=1)
    """The live cameras' (320 × 240, 60°; not supersampled, to keep their rate)."""
    seed: int = 0
    """The world's textures' and landmarks' seed (``fwemu render --seed``)."""


class MeshcatControls:
    """The session's controls as Meshcat buttons (:data:`CONTROL_BUTTONS`), and the keys pressed on the cockpit
    page: a poll of the clicks and keys since the last.

    The page's keys arrive on another thread (:meth:`press_key`); they are applied here, on the session's, so
    that Meshcat is only ever called from one thread: a stick's key moves its slider a step
    (:data:`~fwemu_drake.run.sticks.KEYS`), P, R and Q press the controls, C toggles the chase view, as the same
    keys do in Meshcat's own page.
    """

    def __init__(self, meshcat: Meshcat, sticks: MeshcatSticks, scene: LiveScene):
        self.meshcat, self.sticks, self.scene = meshcat, sticks, scene
        for name, key in CONTROL_BUTTONS.values():
            meshcat.AddButton(name, key)
        self._clicks = {action: 0 for action in CONTROL_BUTTONS}
        self._keys: list[str] = []
        self._lock = threading.Lock()

    def press_key(self, code: str) -> None:
        """Queues a key pressed on the page (a JavaScript ``KeyboardEvent.code``); safe from any thread."""
        with self._lock:
            self._keys.append(code)

    def __call__(self) -> list[str]:
        """The controls pressed since the last call, each once per click or key; the sticks' keys applied."""
        with self._lock:
            keys, self._keys = self._keys, []
        stick_keys = {key: (name, sign) for name, pair in KEYS.items() for key, sign in zip(pair, (-1, 1))}
        control_keys = {key: action for action, (_, key) in CONTROL_BUTTONS.items()}
        actions = []
        for code in keys:
            if code in stick_keys:
                self.sticks.nudge(*stick_keys[code])
            elif code in control_keys:
                actions.append(control_keys[code])
            elif code == CHASE_KEY:
                self.scene.toggle_chase()
        for action, (name, _) in CONTROL_BUTTONS.items():
            clicks = self.meshcat.GetButtonClicks(name)
            actions += [action] * (clicks - self._clicks[action])
            self._clicks[action] = clicks
        return actions


def live_camera_scene(resolved: ResolvedScenario, intrinsics: CameraIntrinsics, seed: int = 0) -> CameraScene:
    """The renders' world for a live flight: ground and sky centred on, and landmarks placed along, the straight
    flight of :data:`LANDMARK_PATH_S` at the aircraft's starting velocity and camera attitude
    (:func:`~fwemu_drake.viz.camera_scene.scene_for_flight`)."""
    x_A = resolved.aircraft_initial_state
    reference = camera_reference(x_A, resolved.pilot_input_at(0.0), resolved.aircraft_wind_at(0.0),
                                 resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m)
    v_W = rotation_matrix_from_quaternion(x_A[FW_QUATERNION]) @ x_A[FW_VELOCITY]
    times = np.linspace(0.0, LANDMARK_PATH_S, 121)
    path = reference[REF_POSITION][None, :] + times[:, None] * v_W[None, :]
    poses = np.hstack([path, np.tile(reference[REF_QUATERNION], (len(times), 1))])
    return scene_for_flight(poses, [path - reference[REF_POSITION] + x_A[FW_POSITION]], intrinsics, seed=seed)


def fly_in_browser(resolved: ResolvedScenario, options: FlyOptions = FlyOptions(),
                   announce: Callable[[str], None] = print,
                   observers: list[Callable[[SessionFrame], None]] = (),
                   extend: Callable | None = None) -> tuple[SessionRecord, dict]:
    """Runs a live session of ``resolved`` in the browser (see the module) until the pilot quits, Ctrl-C, or a
    segment's ``duration_s``; ``announce`` gets the addresses to open (the cockpit page's, then Meshcat's, in one
    line), and ``observers`` every frame after the scene, the readout and the cameras; ``extend`` adds systems of
    one's own to the emulation's Diagram (:class:`~fwemu_drake.live.session.LiveSession`). Returns the record and
    the page's and cameras' figures (``{"cameras", "page_fps", "page_webgl", "limit_events"}``)."""
    meshcat = Meshcat(MeshcatParams(host="127.0.0.1", port=options.meshcat_port, show_stats_plot=False))
    trim = resolved.pilot_input_at(0.0)
    sticks = MeshcatSticks(meshcat, trim, StickAuthority(thrust_N=FULL_THROTTLE_TRIMS * float(trim[0])),
                           mode=options.transmitter_mode)
    session = LiveSession(resolved, sticks, options.session, extend=extend)
    world = live_camera_scene(resolved, options.intrinsics, options.seed)
    with tempfile.TemporaryDirectory(prefix="fwemu_fly_world_") as folder:
        scene = LiveScene(meshcat, resolved, world, options.intrinsics, Path(folder), options.session.frame_rate_hz)
    controls = MeshcatControls(meshcat, sticks, scene)
    # The page names Meshcat by another host than its own, so that the browser gives Meshcat's frame a process
    # of its own: drawing the scene then does not hold up the page's images.
    meshcat_url = meshcat.web_url().replace("127.0.0.1", "localhost")
    cockpit = Cockpit(resolved, vehicle_limits(resolved)[0], meshcat_url, world if options.cameras else None,
                      options.intrinsics, camera_rate_hz=options.camera_rate_hz,
                      on_key=controls.press_key, port=options.page_port,
                      title=f"fwemu fly: {resolved.scenario.name}", transmitter_mode=options.transmitter_mode)
    announce(f"fwemu fly: open {cockpit.url} (the cockpit: the scene, the readout and both cameras); Meshcat alone "
             f"is at {meshcat.web_url()}")
    try:
        record = session.run(controls, [scene, cockpit, *observers])
    finally:
        cockpit.close()
    figures = {"cameras": cockpit.statistics() if options.cameras else None, "page_fps": cockpit.page_fps(),
               "page_webgl": cockpit.page_webgl(), "limit_events": cockpit.events}
    return record, figures


def write_session(record: SessionRecord, folder: RunFolder, *, figures: bool = True, source: RunSource | None = None,
                  extra: dict | None = None) -> list:
    """Writes a session's folder as ``fwemu run`` writes a run's, with the session's ``live`` metrics (and
    ``extra`` in them) and :data:`~fwemu_drake.run.outputs.FLOWN_SCENARIO_FILE`, the scenario that replays its
    last segment."""
    result = record.flight.result
    result.metrics["live"].update(extra or {})
    flown = ("# The last segment of a live session (fwemu fly): the pilot's reads as its pilot list.\n"
             "# `fwemu run` on this file flies it again.\n" + resolved_scenario_yaml(record.flight.scenario))
    json.dumps(result.metrics)  # a metric that is not JSON fails here, before any file is written
    return write_outputs(result, folder, figures=figures, source=source, command="fly",
                         extra_files={FLOWN_SCENARIO_FILE: flown})
