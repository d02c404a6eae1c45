"""A pilot's sticks in the browser: Meshcat's sliders, their keys and a gamepad, as a live pilot's source.

This module owns :class:`MeshcatSticks` (a :data:`~fwemu_drake.systems.live_pilot.PilotSource` for
:func:`~fwemu_drake.run.live.fly`) and its pure maps: :func:`gamepad_sticks` (a gamepad's axes to the four
sticks, in the RC transmitters' modes, with a dead zone) and :func:`stick_command` (the sticks to the
aircraft's command about its trim).

The sticks are normalised: throttle in [0, 1], roll, pitch and yaw in [−1, 1], each +1 as a transmitter's stick
is pushed right or forward: roll right (a positive aileron, the right wing down), the nose down (a positive
elevator), the nose right (a negative rudder, ``docs/model.md``'s signs). The keys move the sliders
(:data:`KEYS`); roll, pitch and yaw spring back to the centre when left alone, as a transmitter's sticks do;
the throttle stays where it is put.
"""

import dataclasses
import math

import numpy as np
from pydrake.geometry import Meshcat

STICKS = ("throttle", "roll", "pitch", "yaw")
"""The four sticks, in the order of the aircraft's command ``[F, δa, δe, δr]``."""
THROTTLE, ROLL, PITCH, YAW = range(4)
LET_GO_S = 0.15
"""A stick is left alone once nobody has moved it for this long (s): longer than a held key's repeat interval,
so that a held key is not sprung back between its repeats."""
SLIDER_STEP = 0.05
"""The sliders' step: a key press moves a stick by it, so that a held key (repeating about 30 times a second)
moves a stick at about 1.5 a second."""
KEYS = {"throttle": ("KeyS", "KeyW"), "roll": ("ArrowLeft", "ArrowRight"), "pitch": ("ArrowDown", "ArrowUp"),
        "yaw": ("KeyA", "KeyD")}
"""Each stick's keys (decrease, increase), as JavaScript key codes: W/S the throttle, A/D the yaw, the arrows
the right stick (up pushes it forward: the nose down)."""
MODES = {1: {"throttle": (3, -1.0), "roll": (2, 1.0), "pitch": (1, -1.0), "yaw": (0, 1.0)},
         2: {"throttle": (1, -1.0), "roll": (2, 1.0), "pitch": (3, -1.0), "yaw": (0, 1.0)}}
"""The transmitters' modes: each stick's gamepad axis (the browser's standard mapping: 0, 1 the left stick's
x and y, 2, 3 the right one's; x is +1 right, y +1 down, towards the pilot) and its sign. Mode 2 (throttle and
yaw on the left) is the default; mode 1 swaps throttle and pitch."""


@dataclasses.dataclass(frozen=True)
class StickAuthority:
    """What full stick does to the aircraft."""

    thrust_N: float
    """The thrust at full throttle (N); half throttle is the trim's."""
    aileron_rad: float = 0.3
    elevator_rad: float = 0.3
    rudder_rad: float = 0.3
    """Each surface's deflection at full stick from its trim (rad)."""


def gamepad_sticks(axes: list[float], mode: int = 2, dead_zone: float = 0.05) -> np.ndarray:
    """The four sticks (throttle in [0, 1], roll, pitch, yaw in [−1, 1]) from a gamepad's ``axes`` (each in
    [−1, 1]) in transmitter ``mode`` (1 or 2, :data:`MODES`). Within ``dead_zone`` of the centre an axis reads
    0, and beyond it the rest of its travel is stretched over [0, 1]."""
    _check_mode(mode)
    sticks = np.zeros(len(STICKS))
    for i, name in enumerate(STICKS):
        axis, sign = MODES[mode][name]
        value = sign * float(np.clip(axes[axis], -1.0, 1.0)) if axis < len(axes) else 0.0
        value = math.copysign(max(abs(value) - dead_zone, 0.0) / (1.0 - dead_zone), value)
        sticks[i] = (value + 1.0) / 2.0 if i == THROTTLE else value
    return sticks


def stick_command(sticks: np.ndarray, trim: np.ndarray, authority: StickAuthority) -> np.ndarray:
    """The aircraft's command ``[F (N), δa, δe, δr (rad)]`` from the sticks: the thrust is linear in the
    throttle from 0 through the trim's at half to ``authority.thrust_N``; each surface is its trim plus the
    stick's share of its authority, the rudder's negated (a positive rudder yaws the nose left)."""
    trim = np.asarray(trim, dtype=float)
    throttle = float(np.clip(sticks[THROTTLE], 0.0, 1.0))
    half = trim[THROTTLE]
    thrust = (2.0 * throttle * half if throttle <= 0.5
              else half + (2.0 * throttle - 1.0) * (authority.thrust_N - half))
    return np.array([thrust, trim[ROLL] + sticks[ROLL] * authority.aileron_rad,
                     trim[PITCH] + sticks[PITCH] * authority.elevator_rad,
                     trim[YAW] - sticks[YAW] * authority.rudder_rad])


class MeshcatSticks:
    """The sticks as Meshcat's sliders (with :data:`KEYS`) and its gamepad: a pilot source ``(t, x_A) → u``.

    A connected gamepad flies the aircraft; without one, the sliders do. A stick left alone springs back to
    the centre with ``spring_time_s``: a slider that nobody moved for :data:`LET_GO_S` is set nearer to it at each
    read, by at least a step.
    With nobody connected the sliders stay at the trim, and the aircraft holds its trim command.
    """

    def __init__(self, meshcat: Meshcat, trim: np.ndarray, authority: StickAuthority, *, mode: int = 2,
                 dead_zone: float = 0.05, spring_time_s: float = 0.5) -> None:
        """Adds the four sliders to ``meshcat``, at the trim (throttle 0.5, the others 0)."""
        _check_mode(mode)
        self.meshcat, self.trim, self.authority = meshcat, np.asarray(trim, dtype=float), authority
        self.mode, self.dead_zone, self.spring_time_s = mode, dead_zone, spring_time_s
        self._set = np.array([0.5, 0.0, 0.0, 0.0])
        for name, value in zip(STICKS, self._set):
            low, high = KEYS[name]
            meshcat.AddSlider(name, 0.0 if name == "throttle" else -1.0, 1.0, SLIDER_STEP, value,
                              decrement_keycode=low, increment_keycode=high)
        self._last_t = None
        self._moved_t = np.full(len(STICKS), -math.inf)

    def nudge(self, stick: str, direction: int) -> None:
        """Moves ``stick``'s slider a step (:data:`SLIDER_STEP`) in ``direction`` (±1), as its key does in
        Meshcat's page (:data:`KEYS`)."""
        low = 0.0 if stick == "throttle" else -1.0
        value = self.meshcat.GetSliderValue(stick) + direction * SLIDER_STEP
        _set_slider(self.meshcat, stick, min(max(value, low), 1.0))

    def sticks(self, t: float) -> np.ndarray:
        """The sticks at ``t`` (s): the gamepad's where one is connected, else the sliders' after the springs."""
        gamepad = self.meshcat.GetGamepad()
        if gamepad.index is not None:
            return gamepad_sticks(list(gamepad.axes), self.mode, self.dead_zone)
        values = np.array([self.meshcat.GetSliderValue(name) for name in STICKS])
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        decay = math.exp(-dt / self.spring_time_s) if self.spring_time_s > 0.0 else 0.0
        moved = values != self._set
        self._moved_t[moved] = t
        for i in (ROLL, PITCH, YAW):
            if t - self._moved_t[i] >= LET_GO_S and values[i] != 0.0:  # left alone: back towards the centre
                spring = values[i] * decay
                if abs(round(spring / SLIDER_STEP) * SLIDER_STEP - values[i]) < 0.5 * SLIDER_STEP:  # at least a step
                    spring = values[i] - math.copysign(min(SLIDER_STEP, abs(values[i])), values[i])
                values[i] = _set_slider(self.meshcat, STICKS[i], spring)
        self._set = values
        return values

    def __call__(self, t: float, x_A: np.ndarray) -> np.ndarray:
        """The aircraft's command ``[F (N), δa, δe, δr (rad)]`` at ``t`` (s) (:func:`stick_command`)."""
        return stick_command(self.sticks(t), self.trim, self.authority)


def _check_mode(mode: int) -> None:
    if mode not in MODES:
        raise ValueError(f"the transmitter mode must be 1 or 2, got {mode}")


def _set_slider(meshcat: Meshcat, name: str, value: float) -> float:
    """Sets the slider ``name`` to ``value`` (Meshcat rounds it to the slider's steps) and returns what it
    holds."""
    meshcat.SetSliderValue(name, value)
    return meshcat.GetSliderValue(name)
