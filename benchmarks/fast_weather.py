"""What fast mode's compiled weather stages cost and buy: python against fast mode on the loop (docs/performance.md).

The loop (12 s simulated, RK3 at 5 ms: 2400 steps) in seven conditions: still air without drag; rotor drag; rotor
drag with a constant wind [5, 3, 0] m/s and the wind observer (poles −4 ×4); the same with MIL-F-8785C moderate
turbulence (seed 1); that with a perturbed plant (mass ×1.05, drag ×1.3); that with the estimator on noisy
measurements 10 ms late; and, apart, the aircraft's own moderate turbulence (no drag). Each condition runs in both modes,
interleaved, ``--repeats`` times (default 3), one process; the table gives the fastest whole run per mode (fast
mode's includes its reference build), their ratio, and the largest gap between the two modes' camera positions
over the run. Compare the ratios of one run: the machine's speed drifts.

Run: ``python benchmarks/fast_weather.py [--repeats 3]``.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
OBSERVER = "controller: {wind_observer_poles: [-4, -4, -4, -4]}"
WIND = "wind_velocity_m_s: [5.0, 3.0, 0.0]"
CONDITIONS = (
    ("still air, no drag", []),
    ("rotor drag", ["multicopter: {drag: rotor}"]),
    ("+ wind, observer", [f"multicopter: {{drag: rotor, {WIND}}}", OBSERVER]),
    ("+ moderate turbulence", [f"multicopter: {{drag: rotor, {WIND}, turbulence: {{intensity: moderate, seed: 1}}}}",
                               OBSERVER]),
    ("+ plant mismatch", [f"multicopter: {{drag: rotor, {WIND}, turbulence: {{intensity: moderate, seed: 1}}, "
                          "plant_mismatch: {mass_scale: 1.05, drag_scale: 1.3}}", OBSERVER]),
    ("+ sensing (estimated, 10 ms)", [f"multicopter: {{drag: rotor, {WIND}, turbulence: {{intensity: moderate, "
                                      "seed: 1}, plant_mismatch: {mass_scale: 1.05, drag_scale: 1.3}, "
                                      "sensing: {mode: estimated, latency_s: 0.01}}", OBSERVER]),
    ("aircraft in moderate turbulence", ["aircraft: {turbulence: {intensity: moderate, seed: 1}}"]),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"argument --repeats: must be at least 1, got {args.repeats}")
    print("| condition | python (s) | fast (s) | speed-up | camera position gap, max (m) | "
          "camera position error, max (m) |")
    print("|---|---|---|---|---|---|")
    for label, overrides in CONDITIONS:
        best, logs = {"python": np.inf, "fast": np.inf}, {}
        for _ in range(args.repeats):
            for mode in ("python", "fast"):
                start = time.perf_counter()
                result = simulate(load_scenario(LOOP, overrides=[*overrides, f"simulation_mode: {mode}"]))
                best[mode] = min(best[mode], time.perf_counter() - start)
                logs[mode] = result
        gap = np.abs(logs["fast"].log["camera_pose"][:3] - logs["python"].log["camera_pose"][:3]).max()
        print(f"| {label} | {best['python']:.2f} | {best['fast']:.2f} | {best['python'] / best['fast']:.1f} | "
              f"{gap:.1e} | {logs['fast'].metrics['camera_position_error_max_m']:.2e} |", flush=True)


if __name__ == "__main__":
    main()
