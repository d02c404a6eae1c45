"""The bodies and the world of the 3-D scenes (the replay's and a live session's), drawn into Drake's Meshcat.

This module owns the vehicles' shapes (:func:`add_aircraft`, :func:`add_multicopter`, :func:`add_camera` with
its frustum, and :func:`add_vehicles`, which puts all five under ``ROOT/NAME/pose`` for NAME in
:data:`SCENE_NODES`), :func:`add_world` (the renders' textured ground and sky, and their landmarks, from
:mod:`~fwemu_drake.viz.camera_scene`), :func:`set_pose`, and the chase view both scenes use
(:func:`chase_heading`, :func:`chase_view`).

- The aircraft (fuselage, wings, tailplane, fin) is the Edge 540's shape, 6.3 m long and 7.4 m across, scaled
  to the aircraft's wingspan; translucent, so that the multicopter flying inside it at its camera stays visible.
- The multicopter: body, four arms and rotors, 1.2 m across; its gimbal's roll yoke and camera.
- Both cameras' frusta (aircraft red, gimbal blue), :data:`FRUSTUM_DEPTH_M` deep, at the render intrinsics'
  field of view.
- The world is the one ``fwemu render`` renders: a textured ground (z = 0) and the inside of a textured sky
  cube, both :data:`~fwemu_drake.viz.camera_scene.GROUND_SIZE_M` across and centred on the scene, as OBJ meshes
  with the seeded textures (as JPEG, for the page); the landmarks as their coloured spheres. Meshcat's grid, axes and background are
  hidden.
"""

import math
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Cylinder, Mesh, Meshcat, Rgba, Sphere
from PIL import Image
from pydrake.math import RigidTransform, RotationMatrix

from .camera_scene import GROUND_SIZE_M, SKY_SIZE_M, CameraIntrinsics, CameraScene, write_textures

TEXTURE_JPEG_QUALITY = 90
"""The world's textures go to Meshcat as JPEG at this quality."""
SCENE_NODES = ("aircraft", "aircraft_camera", "multicopter", "gimbal_yoke", "gimbal_camera")
"""The posed nodes, under ``ROOT/``."""
EDGE_540_WINGSPAN_M = 7.4
CHASE_DISTANCE_SPANS, CHASE_HEIGHT_SPANS, CHASE_AHEAD_SPANS = 6.0, 2.0, 2.0
"""The chase view (live and in the replay): the eye this many wingspans behind the aircraft and above it, looking
at a point this many ahead of it."""
CHASE_HEADING_TIME_S = 1.0
"""The time constant of the chase view's heading (s)."""

AIRCRAFT_RGBA = Rgba(0.85, 0.2, 0.15, 0.35)
MULTICOPTER_RGBA = Rgba(0.15, 0.3, 0.85, 1.0)
AIRCRAFT_CAMERA_RGBA, GIMBAL_CAMERA_RGBA = Rgba(0.9, 0.1, 0.1, 1.0), Rgba(0.1, 0.3, 1.0, 1.0)
FRUSTUM_DEPTH_M = 20.0


def add_aircraft(meshcat: Meshcat, path: str, wingspan_m: float = EDGE_540_WINGSPAN_M) -> None:
    """A simple fixed-wing in body axes (FLU, origin at the centre of mass): fuselage, wings, tailplane, fin, the
    Edge 540's shape scaled to ``wingspan_m`` (m)."""
    s = wingspan_m / EDGE_540_WINGSPAN_M
    parts = {"fuselage": ((6.3, 0.7, 0.8), (0.0, 0.0, 0.0)), "wing": ((1.6, 7.4, 0.12), (0.4, 0.0, 0.0)),
             "tailplane": ((0.8, 2.6, 0.08), (-2.8, 0.0, 0.1)), "fin": ((0.9, 0.08, 1.2), (-2.8, 0.0, 0.7)),
             "propeller": ((0.08, 1.9, 0.15), (3.2, 0.0, 0.0))}
    for name, (size, position) in parts.items():
        meshcat.SetObject(f"{path}/{name}", Box(*(s * np.asarray(size))), AIRCRAFT_RGBA)
        meshcat.SetTransform(f"{path}/{name}", RigidTransform(s * np.asarray(position)))


def add_multicopter(meshcat: Meshcat, path: str) -> None:
    """A quadrotor in body axes (FLU): a body, two crossed arms and four rotor discs, 1.2 m across."""
    meshcat.SetObject(f"{path}/body", Box(0.3, 0.3, 0.12), MULTICOPTER_RGBA)
    for k, angle in enumerate((45.0, 135.0)):
        meshcat.SetObject(f"{path}/arm_{k}", Box(1.2, 0.05, 0.04), MULTICOPTER_RGBA)
        meshcat.SetTransform(f"{path}/arm_{k}", RigidTransform(RotationMatrix.MakeZRotation(math.radians(angle)),
                                                               [0.0, 0.0, 0.0]))
    for k in range(4):
        angle = math.radians(45.0 + 90.0 * k)
        meshcat.SetObject(f"{path}/rotor_{k}", Cylinder(0.25, 0.02), Rgba(0.2, 0.2, 0.2, 0.6))
        meshcat.SetTransform(f"{path}/rotor_{k}", RigidTransform([0.6 * math.cos(angle), 0.6 * math.sin(angle), 0.08]))


def add_camera(meshcat: Meshcat, path: str, rgba: Rgba, intrinsics: CameraIntrinsics) -> None:
    """A camera body and its frustum in camera axes (optical axis +x, y left, z up)."""
    meshcat.SetObject(f"{path}/body", Box(0.16, 0.1, 0.1), rgba)
    meshcat.SetObject(f"{path}/lens", Sphere(0.04), rgba)
    meshcat.SetTransform(f"{path}/lens", RigidTransform([0.1, 0.0, 0.0]))
    half_width = FRUSTUM_DEPTH_M * intrinsics.width_px / (2.0 * intrinsics.focal_px)
    half_height = FRUSTUM_DEPTH_M * intrinsics.height_px / (2.0 * intrinsics.focal_px)
    corners = np.array([[FRUSTUM_DEPTH_M, sy * half_width, sz * half_height]
                        for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))]).T
    starts = np.hstack([np.zeros((3, 4)), corners])
    ends = np.hstack([corners, np.roll(corners, -1, axis=1)])
    meshcat.SetLineSegments(f"{path}/frustum", starts, ends, 2.0, rgba)


def add_vehicles(meshcat: Meshcat, root: str, intrinsics: CameraIntrinsics, wingspan_m: float) -> None:
    """Adds the five :data:`SCENE_NODES` under ``root/NAME/pose``."""
    add_aircraft(meshcat, f"{root}/aircraft/pose", wingspan_m)
    add_multicopter(meshcat, f"{root}/multicopter/pose")
    meshcat.SetObject(f"{root}/gimbal_yoke/pose/ring", Box(0.04, 0.22, 0.18), Rgba(0.3, 0.3, 0.3, 1.0))
    add_camera(meshcat, f"{root}/aircraft_camera/pose", AIRCRAFT_CAMERA_RGBA, intrinsics)
    add_camera(meshcat, f"{root}/gimbal_camera/pose", GIMBAL_CAMERA_RGBA, intrinsics)


def chase_heading(heading: np.ndarray | None, R_WA: np.ndarray, period_s: float) -> np.ndarray | None:
    """The chase view's heading (a horizontal unit vector, W) after ``period_s`` (s) more of the aircraft at
    attitude ``R_WA``: ``heading`` drawn towards the nose's horizontal direction over :data:`CHASE_HEADING_TIME_S`,
    or that direction where ``heading`` is None; kept as it is while the nose points up or down."""
    forward = np.array([R_WA[0, 0], R_WA[1, 0], 0.0])
    if np.linalg.norm(forward) <= 0.2:
        return heading
    forward /= np.linalg.norm(forward)
    if heading is None:
        return forward
    blend = 1.0 - math.exp(-period_s / CHASE_HEADING_TIME_S)
    mixed = (1.0 - blend) * heading + blend * forward
    return mixed / np.linalg.norm(mixed) if np.linalg.norm(mixed) > 1e-6 else forward


def chase_view(position: np.ndarray, heading: np.ndarray, span_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The chase view's eye and target (m, W) for the aircraft at ``position`` along ``heading``: the eye
    :data:`CHASE_DISTANCE_SPANS` wingspans ``span_m`` behind it and :data:`CHASE_HEIGHT_SPANS` above, the target
    :data:`CHASE_AHEAD_SPANS` ahead of it."""
    eye = position - CHASE_DISTANCE_SPANS * span_m * heading + np.array([0.0, 0.0, CHASE_HEIGHT_SPANS * span_m])
    return eye, position + CHASE_AHEAD_SPANS * span_m * heading


def set_pose(meshcat: Meshcat, path: str, position_W: np.ndarray, R_W: np.ndarray) -> None:
    """Poses node ``path`` at ``position_W`` (m) with attitude ``R_W``."""
    meshcat.SetTransform(path, RigidTransform(RotationMatrix(np.asarray(R_W, dtype=float)),
                                              np.asarray(position_W, dtype=float)))


def _write_mesh(folder: Path, name: str, vertices: list, quads: list, texture: Path) -> Path:
    """An OBJ mesh of ``quads`` (vertex indices, counter-clockwise seen from the side that shows) over
    ``vertices``, each quad textured with the whole of ``texture``, and its MTL; returns the OBJ's path."""
    lines = [f"mtllib {name}.mtl", *(f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in vertices),
             "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", f"usemtl {name}"]
    for a, b, c, d in quads:
        lines += [f"f {a + 1}/1 {b + 1}/2 {c + 1}/3", f"f {a + 1}/1 {c + 1}/3 {d + 1}/4"]
    (folder / f"{name}.obj").write_text("\n".join(lines) + "\n")
    (folder / f"{name}.mtl").write_text(f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nmap_Ka {texture.name}\n"
                                        f"map_Kd {texture.name}\n")
    return folder / f"{name}.obj"


def _as_jpeg(texture: Path) -> Path:
    """``texture`` (a PNG) as a JPEG beside it (:data:`TEXTURE_JPEG_QUALITY`): a tenth of the bytes, which a page
    loads and decodes at once."""
    jpeg = texture.with_suffix(".jpg")
    Image.open(texture).convert("RGB").save(jpeg, format="JPEG", quality=TEXTURE_JPEG_QUALITY)
    return jpeg


def add_world(meshcat: Meshcat, scene: CameraScene, folder: Path, root: str = "/world") -> None:
    """Adds the renders' world under ``root`` (see the module): its textures and meshes are written into
    ``folder``, which Meshcat reads here (the caller may delete it afterwards)."""
    folder = Path(folder)
    ground_texture, sky_texture = (_as_jpeg(texture) for texture in write_textures(folder, scene.seed))
    cx, cy = float(scene.centre_m[0]), float(scene.centre_m[1])
    g, h = 0.5 * GROUND_SIZE_M, 0.5 * SKY_SIZE_M
    ground = [(cx - g, cy - g, 0.0), (cx + g, cy - g, 0.0), (cx + g, cy + g, 0.0), (cx - g, cy + g, 0.0)]
    sky = [(cx + sx * h, cy + sy * h, sz * h) for sz in (-1, 1) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    inward = [(0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0), (4, 7, 6, 5)]  # the walls and the ceiling
    meshcat.SetObject(f"{root}/ground", Mesh(str(_write_mesh(folder, "ground", ground, [(0, 1, 2, 3)],
                                                             ground_texture))))
    meshcat.SetObject(f"{root}/sky", Mesh(str(_write_mesh(folder, "sky", sky, inward, sky_texture))))
    for landmark in scene.landmarks:
        path = f"{root}/landmarks/{landmark.label}"
        meshcat.SetObject(path, Sphere(landmark.radius_m), Rgba(*landmark.rgb, 1.0))
        meshcat.SetTransform(path, RigidTransform(np.asarray(landmark.position_m, dtype=float)))
    for hidden in ("/Grid", "/Axes", "/Background"):
        meshcat.SetProperty(hidden, "visible", False)
    meshcat.SetProperty("/Lights/AmbientLight/<object>", "intensity", 1.2)
    meshcat.SetCamera(Meshcat.PerspectiveCamera(fov=60.0, aspect=1.5, near=0.5, far=4.0 * GROUND_SIZE_M))
