"""The virtual aircraft in turbulence, emulated: camera errors in both modes and how far the gusts move the camera
(docs/robustness.md).

The loop and the level turn, each in MIL-F-8785C light, moderate and severe turbulence (the aircraft's own gusts,
``aircraft.turbulence``, seed 1; the multicopter's air still, model = plant). Per scenario, intensity and mode:
the status, the camera position error (max, RMS) and attitude error (max) over the whole run, and the largest
distance between the turbulent and the still-air run's aircraft camera (what the gusts did to the reference).
Timing-free.

Run: ``python benchmarks/aircraft_turbulence_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

import numpy as np

from table_rows import print_table, simulated

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = (SCENARIOS / "loop.yaml", SCENARIOS / "manoeuvres" / "level_turn.yaml")
INTENSITIES = ("light", "moderate", "severe")
MODES = ("python", "fast")


def _row(job: tuple) -> str:
    path, intensity, mode = job
    result, status = simulated(path, [f"simulation_mode: {mode}",
                                      f"aircraft: {{turbulence: {{intensity: {intensity}, seed: 1}}}}"])
    calm, _ = simulated(path, [f"simulation_mode: {mode}"])
    m = result.metrics
    count = min(len(result.log.t), len(calm.log.t))
    moved = np.linalg.norm(result.log["reference"][:3, :count] - calm.log["reference"][:3, :count], axis=0).max()
    return (f"| `{path.stem}` | {intensity} | {mode} | {status} | {m['camera_position_error_max_m']:.2e} | "
            f"{m['camera_position_error_rms_m']:.2e} | {m['camera_attitude_error_max_deg']:.2e} | {moved:.2f} |")


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | turbulence | mode | status | camera position error, max (m) | RMS (m) | "
        "attitude error, max (deg) | the gusts moved the camera by, max (m) |",
        "|---|---|---|---|---|---|---|---|"], _row,
        [(path, intensity, mode) for path in CASES for intensity in INTENSITIES for mode in MODES])


if __name__ == "__main__":
    main()
