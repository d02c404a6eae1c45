"""How the two cameras' images agree as the pose error grows (docs/cameras.md).

Runs the shipped loop exactly and with what breaks exactness: lateral initial offsets (0.1, 0.5, 1 m), the
plant's camera 5 cm from where its controller assumes it, the plant 10 % heavier with 20 % more inertia, and the
rotors' saturation (scenarios/loop_saturating.yaml), and the sensors' noise with the estimator. Each run is rendered from its log at 320 × 240 px and 60°,
a frame every third sample of the 100 Hz log (``fwemu render``'s defaults). Prints one table row per run and
writes, with ``--figure``, every frame's PSNR and landmark pixel error against its camera position and attitude
error, with the one-pixel line and the pinhole's prediction. The rendering time per frame is measured per run
(both cameras, colour and labels), in the same benchmark run.

Run: ``python benchmarks/image_agreement.py [--workers N] [--figure docs/figures/image_agreement.png]``.
The runs' folders are written under ``results/image_agreement/`` (default ``--out``); ``--reuse`` reads back
those already rendered there.
"""

import argparse
import json
import multiprocessing
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fwemu_drake.run.log import SimulationStopped  # noqa: E402
from fwemu_drake.run.simulate import run_scenario  # noqa: E402
from fwemu_drake.scenario import load_scenario, resolve  # noqa: E402
from fwemu_drake.viz.camera_outputs import CAMERA_METRIC_PREFIXES, write_camera_outputs  # noqa: E402
from fwemu_drake.viz.camera_scene import CameraIntrinsics  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RUNS = (
    ("exact", SCENARIOS / "loop.yaml", []),
    ("offset 0.1 m", SCENARIOS / "loop.yaml", ["multicopter: {initial_position_offset_m: [0, 0.1, 0]}"]),
    ("offset 0.5 m", SCENARIOS / "loop.yaml", ["multicopter: {initial_position_offset_m: [0, 0.5, 0]}"]),
    ("offset 1 m", SCENARIOS / "loop.yaml", ["multicopter: {initial_position_offset_m: [0, 0.6, 0.8]}"]),
    ("camera 5 cm off", SCENARIOS / "loop.yaml",
     ["multicopter: {plant_mismatch: {camera_lever_arm_offset_m: [0.03, 0.03, 0.03]}}"]),
    ("mass +10 %, inertia +20 %", SCENARIOS / "loop.yaml",
     ["multicopter: {plant_mismatch: {mass_scale: 1.1, inertia_scale: [1.2, 1.2, 1.2]}}"]),
    ("rotors saturating", SCENARIOS / "loop_saturating.yaml", []),
    ("sensor noise, estimator", SCENARIOS / "loop.yaml", ["multicopter: {sensing: {mode: estimated}}"]),
)


def _run(job: tuple) -> dict:
    name, path, overrides, out, reuse = job
    folder = Path(out) / name.replace(" ", "_").replace("%", "pc").replace(",", "")
    if reuse and (folder / "camera_frames.csv").is_file():
        metrics = json.loads((folder / "metrics.json").read_text())
        table = np.genfromtxt(folder / "camera_frames.csv", delimiter=",", names=True)
        return {"name": name, "status": metrics["status"], "reused": True,
                "summary": {k: v for k, v in metrics.items() if k.startswith(CAMERA_METRIC_PREFIXES)},
                "frames": {k: table[k].tolist() for k in table.dtype.names}}
    if folder.exists():
        shutil.rmtree(folder)
    status = "completed"
    try:
        run_scenario(resolve(load_scenario(path, overrides=overrides)), folder, progress=False, figures=False)
    except SimulationStopped as stop:
        status = f"stopped at {stop.time_s:.2f} s"
    streams, _ = write_camera_outputs(folder, CameraIntrinsics(), every=3, video=False)
    return {"name": name, "status": status, "reused": False, "summary": streams.summary,
            "frames": {k: v.tolist() for k, v in streams.frames.items()}}


def _figure(results: list[dict], path: Path) -> None:
    intrinsics = CameraIntrinsics()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), layout="constrained")
    for result in results:
        f = {k: np.array(v) for k, v in result["frames"].items()}
        for column, error in enumerate(("cam_pos_err_m", "cam_att_err_deg")):
            x = np.maximum(f[error], 1e-9)
            axes[0, column].semilogx(x, f["psnr_db"], ".", ms=3, label=result["name"])
            axes[1, column].loglog(x, np.maximum(f["landmark_pixel_error_max_px"], 1e-3), ".", ms=3,
                                   label=result["name"])
    position = np.logspace(-8, 1, 50)
    for depth in (20.0, 100.0):
        axes[1, 0].loglog(position, position * intrinsics.focal_px / depth, "k--", lw=0.8)
        axes[1, 0].annotate(f"δp · f / {depth:g} m", (position[-8], position[-8] * intrinsics.focal_px / depth),
                            fontsize=8)
    angle = np.logspace(-8, 1, 50)
    axes[1, 1].loglog(angle, np.tan(np.radians(angle)) * intrinsics.focal_px, "k--", lw=0.8)
    axes[1, 1].annotate("f · tan δθ (at the image centre)", (angle[-12], np.tan(np.radians(angle[-12])) *
                                                             intrinsics.focal_px), fontsize=8)
    for column, label in enumerate(("camera position error (m)", "camera attitude error (deg)")):
        axes[0, column].set_ylabel("PSNR, luma (dB; identical frames 120)")
        axes[1, column].set_ylabel("landmark pixel error, max (px)")
        axes[1, column].axhline(1.0, color="tab:red", lw=0.8)
        axes[1, column].set_ylim(1e-3, 100)
        for row in range(2):
            axes[row, column].set_xlabel(label)
            axes[row, column].grid(True, which="both", alpha=0.3)
    axes[1, 1].axvline(intrinsics.pixel_angle_deg(), color="tab:red", lw=0.8, ls=":")
    axes[0, 0].legend(fontsize=8, markerscale=3)
    fig.suptitle(f"Image agreement against pose error: the loop, {intrinsics.width_px}×{intrinsics.height_px} px, "
                 f"{intrinsics.horizontal_fov_deg:g}°, every third sample\n(one pixel: "
                 f"{intrinsics.pixel_angle_deg():.3f}°, or {intrinsics.pixel_footprint_m(20):.3f} m at 20 m)")
    fig.savefig(path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--out", default="results/image_agreement", help="the runs' folders")
    parser.add_argument("--figure", default=None, help="also write the figure to this PNG")
    parser.add_argument("--reuse", action="store_true", help="read back the runs already rendered in --out "
                                                             "(their rows keep the render times they measured)")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"argument --workers: must be at least 1, got {args.workers}")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    print("| run | status | frames | position error max (m) | attitude error max (deg) | PSNR min (dB) | "
          "PSNR median (dB) | SSIM min | pixels within one grey level, min | landmark pixel error max (px) | "
          "landmark detection error max (px) | render time (ms/frame) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    results = []
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        for result in pool.imap(_run, [(*run, args.out, args.reuse) for run in RUNS]):
            m, f = result["summary"], result["frames"]
            results.append(result)
            print(f"| {result['name']} | {result['status']} | {m['camera_image_frames']} | "
                  f"{max(f['cam_pos_err_m']):.2e} | {max(f['cam_att_err_deg']):.2e} | "
                  f"{m['camera_image_psnr_min_db']:.1f} | {m['camera_image_psnr_median_db']:.1f} | "
                  f"{m['camera_image_ssim_min']:.4f} | {100 * m['camera_image_within_one_grey_level_min']:.2f} % | "
                  f"{m['camera_landmark_pixel_error_max_px']:.3f} | {m['camera_landmark_detection_error_max_px']:.3f} | "
                  f"{1e3 * m['camera_render_time_per_frame_s']:.0f} |", flush=True)
    (Path(args.out) / "image_agreement.json").write_text(json.dumps(results) + "\n")
    if args.figure:
        _figure(results, Path(args.figure))
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
