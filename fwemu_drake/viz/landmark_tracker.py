"""An example perception system in the loop: the renders' coloured landmarks found in a camera's image.

This module owns :class:`LandmarkTracker`, a small tracker for the in-Diagram cameras
(:mod:`~fwemu_drake.viz.camera_sensors`). It reads a colour image and, for each of the scene's saturated landmark
colours (:data:`TRACKED_COLOURS`), finds the pixels of that colour: saturated (their chroma over their value at
least :data:`MIN_SATURATION`, which the ground's and the sky's colours never reach) and nearest that colour's hue.
It gives their centroid and their count. Fed by the aircraft's camera and by the multicopter's, its outputs
agree as far as the emulation makes the two images agree.
"""

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from .camera_scene import LANDMARK_COLOURS

MIN_SATURATION = 0.7
"""A landmark's pixel has ``(max − min) / max`` of its RGB at least this; the ground's fields and the sky (at
most about 0.6) fall below it."""
TRACKED_COLOURS = tuple(rgb for rgb in LANDMARK_COLOURS if (max(rgb) - min(rgb)) / max(rgb) >= 0.8)
"""The landmark colours it tracks: the saturated ones (red, orange, yellow, magenta, cyan; not white)."""
TRACK_SIZE = 3
"""Per colour: the centroid ``u``, ``v`` (px, continuous image coordinates: pixel (i, j) covers
``[i, i+1) × [j, j+1)``) and the pixel count (0, with ``u = v = 0``, when none is seen)."""


def _hue(rgb: np.ndarray) -> np.ndarray:
    """The hue (rad) of RGB values (..., 3), in [−π, π)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return np.arctan2(math.sqrt(3.0) * (g - b), 2.0 * r - g - b)


def track_landmarks(rgb: np.ndarray) -> np.ndarray:
    """The tracks (``len(TRACKED_COLOURS) × TRACK_SIZE``, row-major) in an RGB image ``(height, width, 3)``."""
    image = np.asarray(rgb, dtype=float)[..., :3] / 255.0
    value, low = image.max(axis=-1), image.min(axis=-1)
    saturated = (value > 0.15) & (value - low >= MIN_SATURATION * value)
    hues = _hue(image)
    references = _hue(np.array(TRACKED_COLOURS))
    distance = np.abs(np.angle(np.exp(1j * (hues[..., None] - references))))
    nearest = np.argmin(distance, axis=-1)
    rows, columns = np.nonzero(saturated)
    tracks = np.zeros((len(TRACKED_COLOURS), TRACK_SIZE))
    for k in range(len(TRACKED_COLOURS)):
        chosen = nearest[rows, columns] == k
        if np.any(chosen):
            tracks[k] = [columns[chosen].mean() + 0.5, rows[chosen].mean() + 0.5, np.count_nonzero(chosen)]
    return tracks.reshape(-1)


class LandmarkTracker(LeafSystem):
    """The landmarks of each tracked colour in a camera's image (see the module).

    .. pydrake_system::

        name: LandmarkTracker
        input_ports:
        - color_image
        output_ports:
        - tracks

    - ``color_image``: an ``ImageRgba8U`` (an ``RgbdSensor`` 's).
    - ``tracks`` (``3 × len(TRACKED_COLOURS)``): per colour of :data:`TRACKED_COLOURS`, ``[u, v (px), count]``
      (:data:`TRACK_SIZE`).
    """

    def __init__(self):
        super().__init__()
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        # Computed again only when the image changes (at the sensor's samples), not at every step.
        self.DeclareVectorOutputPort("tracks", len(TRACKED_COLOURS) * TRACK_SIZE, self._calc,
                                     prerequisites_of_calc={self.input_port_ticket(self._image.get_index())})

    def get_color_image_input_port(self):
        """The ``color_image`` input port."""
        return self._image

    def get_tracks_output_port(self):
        """The ``tracks`` output port."""
        return self.get_output_port(0)

    def _calc(self, context, output) -> None:
        image = self._image.Eval(context)
        output.SetFromVector(track_landmarks(image.data) if image.width() > 0 else
                             np.zeros(len(TRACKED_COLOURS) * TRACK_SIZE))
