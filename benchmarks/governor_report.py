"""The reference governor beyond the envelope, for docs/envelope.md: ``scenarios/governed/`` flown with it, the
camera's errors and the governor's offset over time, and its figures.

Prints a Markdown table (per scenario, with the rotors' 50 ms lag and without: status and envelope verdict, the smallest margin of any limit as a
fraction of its span, the camera position error max and when the offset fell back below 1 mm, the camera
attitude error max, and the programs' solve times) and writes ``docs/figures/governor.png`` (the camera
position error, the offset's use and the camera attitude error against time). Solve times are this machine's
wall clock, so their figures are indicative; every other number is timing-free.

Run: ``python benchmarks/governor_report.py [--workers N] [--figure PATH]`` (default 2 processes; ~2 min).
"""

import argparse
import multiprocessing
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from table_rows import simulated  # noqa: E402

from fwemu_drake.layouts import GOVERNOR_ACTIVE  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GOVERNED = sorted((ROOT / "scenarios" / "governed").glob("*.yaml"))
FIGURE = ROOT / "docs" / "figures" / "governor.png"


LAGS = {"50 ms (as shipped)": [], "none": ["multicopter: {motor_time_constant_s: 0.0}"]}
"""The rotors' lag each scenario is flown with: the vehicle file's, and none (what the lag itself costs)."""


def _run(job: tuple) -> dict:
    path, lag = job
    result, status = simulated(path, LAGS[lag])
    m, log = result.metrics, result.log
    margin = min((e["relative_margin"], e["limit"]) for e in m["envelope"]["limits"] if e["relative_margin"] is not None)
    return {"name": path.stem, "lag": lag, "status": status, "within": m["envelope"]["within"], "verdict": m["envelope"]["verdict"],
            "margin": margin, "governor": m["governor"], "position_max": m["camera_position_error_max_m"],
            "attitude_max": m["camera_attitude_error_max_deg"], "t": log.t,
            "position": log.camera_position_error_m(), "attitude": log.camera_attitude_error_deg(),
            "active": log["governor"][GOVERNOR_ACTIVE]}


def _row(run: dict) -> str:
    g = run["governor"]
    recovered = ("—" if g["recovered_at_s"] is None
                 else f"{g['recovered_at_s']:.2f} s ({g['recovery_time_s']:.1f} s after its peak)")
    within = "yes" if run["within"] else f"**no**: {run['verdict']}"
    return (f"| `{run['name']}` | {run['lag']} | {run['status']} | {within} | {run['margin'][0]:.1%} ({run['margin'][1]}) | "
            f"{run['position_max']:.3g} | {recovered} | {run['attitude_max']:.2g} | {g['active_time_s']:.2f} | "
            f"{g['programs']} | {1000 * g['solve_time_median_s']:.0f} / {1000 * g['solve_time_max_s']:.0f} |")


def _figure(runs: list[dict], path: Path) -> None:
    figure, axes = plt.subplots(3, 1, figsize=(9.0, 8.0), sharex=True, constrained_layout=True)
    for run in runs:
        label = f"{run['name']}, lag {run['lag']}"
        axes[0].semilogy(run["t"], np.maximum(run["position"], 1e-12), label=label)
        axes[1].plot(run["t"], run["active"], label=label)
        axes[2].semilogy(run["t"], np.maximum(run["attitude"], 1e-12), label=label)
    axes[0].set(ylabel="camera position error (m)", title="The reference governor beyond the Alta X's envelope")
    axes[1].set(ylabel="governor in use")
    axes[2].set(ylabel="camera attitude error (deg)", xlabel="time (s)")
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--figure", default=str(FIGURE), help=f"the figure's file (default {FIGURE})")
    args = parser.parse_args()
    with multiprocessing.get_context("spawn").Pool(max(1, args.workers)) as pool:
        runs = pool.map(_run, [(path, lag) for path in GOVERNED for lag in LAGS])
    print("| scenario | rotors' lag | status | within the envelope | smallest margin | camera position error max (m) | offset "
          "below 1 mm from | attitude error max (deg) | governor in use (s) | programs | solve time median / max "
          "(ms) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        print(_row(run))
    _figure(runs, Path(args.figure))
    print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
