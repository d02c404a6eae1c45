"""Offscreen rendering of the scene from a camera pose, with Drake's ``RenderEngineVtk``.

This module owns :class:`CameraRenderer` (a SceneGraph holding the
:class:`~fwemu_drake.viz.camera_scene.CameraScene` as anchored geometry, and
one VTK render engine), what it shares with the cameras inside a Diagram
(:mod:`~fwemu_drake.viz.camera_sensors`): :func:`add_scene_renderer`, :func:`register_scene` and
:func:`colour_camera`, and :func:`check_offscreen_rendering`. Colour and label
images are rendered at ``supersample`` times the output size; colour is
box-averaged down to 8 bits (VTK's colour images also get FXAA, which is
deterministic); labels, rendered at their own factor, are kept at full size for sub-pixel detection.
VTK renders headless through EGL (or OSMesa) where the machine has it; where
it has neither, rendering can abort the process, so
:func:`check_offscreen_rendering` tries it first in a child process and
raises :class:`RenderingUnavailable` with what it printed.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    Box,
    ClippingRange,
    ColorRenderCamera,
    GeometryInstance,
    InMemoryMesh,
    LightParameter,
    MakeRenderEngineVtk,
    Mesh,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from .camera_scene import (
    GROUND_LABEL,
    GROUND_SIZE_M,
    R_CD,
    SKY_LABEL,
    SKY_SIZE_M,
    CameraIntrinsics,
    CameraScene,
    landmark_obj,
    write_textures,
)

RENDERER_NAME = "fwemu_vtk"
SCENE_LIGHTS = (("world", (0.3, 0.2, -1.0), 0.7), ("world", (0.0, 0.0, 1.0), 0.35), ("camera", (0.0, 0.0, 1.0), 0.5))
"""The directional lights ``(frame, direction, intensity)``: a sun from above, a fill from below (it lights the
sky's ceiling, seen from inside) and a light along the view. The same for both cameras."""

_PROBE = """
import numpy as np
from pydrake.geometry import (Box, ClippingRange, ColorRenderCamera, GeometryInstance, MakeRenderEngineVtk,
    PerceptionProperties, RenderCameraCore, RenderEngineVtkParams, SceneGraph)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo
builder = DiagramBuilder()
scene_graph = builder.AddSystem(SceneGraph())
scene_graph.AddRenderer("probe", MakeRenderEngineVtk(RenderEngineVtkParams()))
source = scene_graph.RegisterSource("probe")
geometry = scene_graph.RegisterAnchoredGeometry(source, GeometryInstance(RigidTransform([0, 0, 2]), Box(1, 1, 1), "b"))
scene_graph.AssignRole(source, geometry, PerceptionProperties())
diagram = builder.Build()
context = diagram.CreateDefaultContext()
query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
camera = ColorRenderCamera(RenderCameraCore("probe", CameraInfo(8, 8, 1.0), ClippingRange(0.1, 10), RigidTransform()))
image = query.RenderColorImage(camera, scene_graph.world_frame_id(), RigidTransform())
assert image.width() == 8
print("offscreen rendering works")
"""


class RenderingUnavailable(RuntimeError):
    """This machine cannot render offscreen (no EGL or OSMesa for VTK); the message says what VTK reported."""


def check_offscreen_rendering(timeout_s: float = 120.0) -> None:
    """Renders one 8 × 8 image in a child process, so that a machine without offscreen OpenGL gives an error
    instead of a crash.

    Raises:
        RenderingUnavailable: the child failed or crashed (its last output lines are in the message).
    """
    try:
        child = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise RenderingUnavailable(f"a one-frame test render did not finish within {timeout_s:g} s") from None
    if child.returncode != 0 or "offscreen rendering works" not in child.stdout:
        said = (child.stderr.strip() or child.stdout.strip() or "nothing").splitlines()[-3:]
        raise RenderingUnavailable("Drake's RenderEngineVtk cannot render offscreen on this machine (it needs EGL or "
                                   f"OSMesa, e.g. Debian's libegl1 with Mesa); the test render exited "
                                   f"{child.returncode} and said: {' | '.join(said)}")


def add_scene_renderer(scene_graph: SceneGraph) -> None:
    """Adds the scene's render engine to ``scene_graph``: ``RenderEngineVtk`` named :data:`RENDERER_NAME`, lit by
    :data:`SCENE_LIGHTS`."""
    lights = [LightParameter(type="directional", frame=frame, direction=list(direction), intensity=intensity)
              for frame, direction, intensity in SCENE_LIGHTS]
    scene_graph.AddRenderer(RENDERER_NAME, MakeRenderEngineVtk(RenderEngineVtkParams(lights=lights)))


def register_scene(scene_graph: SceneGraph, scene: CameraScene, texture_folder: Path) -> int:
    """Registers ``scene`` (its textured ground and sky, its landmarks) as anchored geometry with perception
    properties and labels, from a new source named ``fwemu_camera_scene``; returns the source's id. The
    textures are written into ``texture_folder`` and read as the geometry is registered with the engine (add it
    first, :func:`add_scene_renderer`); the folder may go afterwards."""
    ground_texture, sky_texture = write_textures(texture_folder, scene.seed)
    landmark_mesh = InMemoryMesh(mesh_file=MemoryFile(landmark_obj(), ".obj", "landmark_icosphere.obj"))
    source = scene_graph.RegisterSource("fwemu_camera_scene")

    def add(shape, position, rgb, label: int, name: str, texture: Path | None = None) -> None:
        geometry = scene_graph.RegisterAnchoredGeometry(
            source, GeometryInstance(RigidTransform(np.asarray(position, dtype=float)), shape, name))
        properties = PerceptionProperties()
        properties.AddProperty("phong", "diffuse", Rgba(*rgb, 1.0))
        if texture is not None:
            properties.AddProperty("phong", "diffuse_map", str(texture))
        properties.AddProperty("label", "id", RenderLabel(label))
        scene_graph.AssignRole(source, geometry, properties)

    centre = scene.centre_m
    add(Box(GROUND_SIZE_M, GROUND_SIZE_M, 1.0), [centre[0], centre[1], -0.5], (1.0, 1.0, 1.0), GROUND_LABEL, "ground",
        ground_texture)
    add(Box(SKY_SIZE_M, SKY_SIZE_M, SKY_SIZE_M), [centre[0], centre[1], 0.0], (1.0, 1.0, 1.0), SKY_LABEL, "sky",
        sky_texture)
    for landmark in scene.landmarks:
        add(Mesh(landmark_mesh, landmark.radius_m), landmark.position_m, landmark.rgb, landmark.label,
            f"landmark_{landmark.label}")
    return source


def colour_camera(intrinsics: CameraIntrinsics, supersample: int = 1) -> ColorRenderCamera:
    """The render camera of ``intrinsics`` at ``supersample`` times their size (on :data:`RENDERER_NAME`)."""
    width, height = intrinsics.width_px * supersample, intrinsics.height_px * supersample
    focal = intrinsics.focal_px * supersample
    core = RenderCameraCore(RENDERER_NAME, CameraInfo(width, height, focal, focal, 0.5 * width, 0.5 * height),
                            ClippingRange(intrinsics.near_m, intrinsics.far_m), RigidTransform())
    return ColorRenderCamera(core, False)


class CameraRenderer:
    """Renders :class:`CameraScene` from camera poses, at :class:`CameraIntrinsics`.

    The textures are written into ``texture_folder`` and read once, when the
    renderer is built; the caller may delete them afterwards.
    """

    def __init__(self, scene: CameraScene, intrinsics: CameraIntrinsics, texture_folder: Path):
        self.scene, self.intrinsics = scene, intrinsics
        builder = DiagramBuilder()
        self._scene_graph = builder.AddSystem(SceneGraph())
        add_scene_renderer(self._scene_graph)
        register_scene(self._scene_graph, scene, texture_folder)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._query = self._scene_graph.get_query_output_port().Eval(
            self._scene_graph.GetMyContextFromRoot(self._context))
        self._colour_camera = colour_camera(intrinsics, intrinsics.supersample)
        self._label_camera = colour_camera(intrinsics, intrinsics.label_supersample)

    def _pose(self, position_W: np.ndarray, R_WC: np.ndarray) -> RigidTransform:
        return RigidTransform(RotationMatrix(np.asarray(R_WC) @ R_CD), np.asarray(position_W, dtype=float))

    def render_colour(self, position_W: np.ndarray, R_WC: np.ndarray) -> np.ndarray:
        """The colour image from the camera at ``position_W`` (m, W) with attitude ``R_WC`` (C: FLU, optical axis
        +x): ``(height, width, 3)`` uint8 at the output size, box-averaged from the supersampled render (rounded
        half up)."""
        X_WD = self._pose(position_W, R_WC)
        colour = self._query.RenderColorImage(self._colour_camera, self._scene_graph.world_frame_id(),
                                              X_WD).data[:, :, :3]
        s, height, width = self.intrinsics.supersample, self.intrinsics.height_px, self.intrinsics.width_px
        summed = np.zeros((height, width, 3), dtype=np.uint32)
        for row in range(s):
            for column in range(s):
                summed += colour[row::s, column::s]
        return ((summed + (s * s) // 2) // (s * s)).astype(np.uint8)

    def render(self, position_W: np.ndarray, R_WC: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Renders from the camera at ``position_W`` (m, W) with attitude ``R_WC`` (C: FLU, optical axis +x).

        Returns:
            ``(rgb, labels)``: the colour image (:meth:`render_colour`); the label image at ``label_supersample``
            times the size.
        """
        X_WD = self._pose(position_W, R_WC)
        labels = self._query.RenderLabelImage(self._label_camera, self._scene_graph.world_frame_id(),
                                              X_WD).data[:, :, 0].copy()
        return self.render_colour(position_W, R_WC), labels
