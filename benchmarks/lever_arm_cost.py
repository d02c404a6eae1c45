"""What the gimbal lever arm's compensation costs: the loop in python mode with and without it (docs/performance.md).

Three conditions of ``scenarios/loop.yaml`` (12 s simulated, python mode, whose two compensations fast mode
refuses): the camera at the body's centre (``t_G = 0``); a pivot at ``t_G = [0.1, 0, −0.15]`` m with the stable
inversion (``lever_arm_compensation: preview``, the default), whose solve before the run is timed apart
(``run.preview.with_lever_arm_preview``); and the same pivot with the causal feedforward (``feedforward``).
The conditions run interleaved, ``--repeats`` times, in one process; the table gives the fastest whole run
(resolve, preview, simulation) of each, its ratio to ``t_G = 0``, the preview's solve and the camera error.

Run: ``python benchmarks/lever_arm_cost.py [--repeats 2]``.
"""

import argparse
import time
from pathlib import Path

from fwemu_drake.run.preview import with_lever_arm_preview
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
PIVOT = "camera_lever_arm_m: [0.1, 0.0, -0.15]"
CONDITIONS = (
    ("t_G = 0", []),
    ("preview (stable inversion)", [f"multicopter: {{{PIVOT}}}"]),
    ("feedforward (causal)", [f"multicopter: {{{PIVOT}, lever_arm_compensation: feedforward}}"]),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    best: dict[str, float] = {}
    solve: list[float] = []
    errors: dict[str, float] = {}
    for _ in range(args.repeats):
        for name, overrides in CONDITIONS:
            start = time.perf_counter()
            metrics = simulate(resolve(load_scenario(LOOP, overrides=overrides))).metrics
            best[name] = min(best.get(name, float("inf")), time.perf_counter() - start)
            errors[name] = metrics["camera_position_error_max_m"]
        resolved = resolve(load_scenario(LOOP, overrides=CONDITIONS[1][1]))
        start = time.perf_counter()
        with_lever_arm_preview(resolved)
        solve.append(time.perf_counter() - start)
    plain = best[CONDITIONS[0][0]]
    print("| condition | whole run (s) | against t_G = 0 | camera position error, max (m) |")
    print("|---|---|---|---|")
    for name, _ in CONDITIONS:
        print(f"| {name} | {best[name]:.2f} | {best[name] / plain:.2f} | {errors[name]:.2e} |")
    print(f"\nthe stable inversion's solve before the run: {min(solve):.2f} s (fastest of {args.repeats})")


if __name__ == "__main__":
    main()
