"""What rendering the camera streams costs, per frame, against simulating the run (docs/cameras.md).

Simulates the shipped loop (python mode, 12 s), then renders the same frames, every 30th 100 Hz sample, at
each configuration: the output size and the colour supersampling (labels at 4×). The configurations are
interleaved over ``--repeats`` rounds in one process, so that their ratios hold on a drifting machine. One
frame is both cameras (colour and labels) and the comparisons. Prints a table: the median time per frame
and per camera, and the simulation's wall time per simulated second for scale.

Run: ``python benchmarks/render_cost.py [--repeats 3]``.
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from fwemu_drake.run.simulate import run_scenario
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.viz.camera_render import CameraRenderer
from fwemu_drake.viz.camera_scene import CameraIntrinsics, scene_for_flight
from fwemu_drake.viz.camera_streams import render_camera_streams
from fwemu_drake.viz.run_folder import load_logged_poses

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
CONFIGURATIONS = ((320, 240, 1), (320, 240, 2), (640, 480, 1), (640, 480, 2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds (default 3)")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"argument --repeats: must be at least 1, got {args.repeats}")
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        run_scenario(resolve(load_scenario(LOOP)), Path(folder), progress=False, figures=False)
        simulation_s = time.perf_counter() - started
        poses = load_logged_poses(Path(folder))
        renderers = {}
        for width, height, supersample in CONFIGURATIONS:
            intrinsics = CameraIntrinsics(width_px=width, height_px=height, supersample=supersample)
            scene = scene_for_flight(poses.poses["aircraft_camera"], [poses.poses["gimbal_camera"][:, :3]],
                                     intrinsics)
            renderers[(width, height, supersample)] = (scene, CameraRenderer(scene, intrinsics, Path(folder)))
        times = {key: [] for key in renderers}
        frames = 0
        for _ in range(args.repeats):
            for key, (scene, renderer) in renderers.items():
                streams = render_camera_streams(poses, scene, renderer, every=30)
                times[key].append(streams.summary["camera_render_time_per_frame_s"])
                frames = streams.summary["camera_image_frames"]
    print(f"The loop: simulated in {simulation_s:.1f} s (python mode, {simulation_s / 12.0:.2f} s per simulated s); "
          f"{frames} frames per configuration, {args.repeats} interleaved rounds.\n")
    print("| image (px) | colour supersampling | labels | time per frame, median (ms) | per camera (ms) | "
          "the loop's 401 frames (s) |")
    print("|---|---|---|---|---|---|")
    for (width, height, supersample), measured in times.items():
        per_frame = float(np.median(measured))
        print(f"| {width}×{height} | {supersample}× | 4× | {1e3 * per_frame:.0f} | {5e2 * per_frame:.0f} | "
              f"{401 * per_frame:.0f} |")


if __name__ == "__main__":
    main()
