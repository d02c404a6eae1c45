"""Every shipped scenario's metrics, in both modes where the scenario allows fast mode: written as a baseline,
or compared with one.

The restructuring of the pipeline must leave behaviour unchanged: every metric of every shipped scenario,
timing fields aside, within ``--rtol`` (1e-12) relative of the baseline. The baseline
``benchmarks/metrics_baseline.json`` was written after the trust issue's fixes.

Run: ``python benchmarks/metrics_baseline.py --write benchmarks/metrics_baseline.json`` or
``python benchmarks/metrics_baseline.py --compare benchmarks/metrics_baseline.json [--rtol 1e-12]``
(exit 1 when a metric differs, naming it).
"""

import argparse
import json
import math
import sys
from pathlib import Path

from fwemu_drake.run.log import SimulationStopped

from fwemu_drake.run.metrics import TIMING_FIELDS
from fwemu_drake.run.simulate import BACKENDS, simulate
from fwemu_drake.scenario import load_scenario, resolve

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
UNCOMPARED = (*TIMING_FIELDS, "simulation_mode")


def scenario_metrics() -> dict[str, dict]:
    """``{"<scenario> <mode>": metrics}`` for every shipped scenario, in python mode and, where it runs, in
    fast mode."""
    results = {}
    for path in [*sorted(SCENARIOS.glob("*.yaml")), *sorted((SCENARIOS / "manoeuvres").glob("*.yaml"))]:
        for mode in ("python", "fast"):
            resolved = resolve(load_scenario(path, overrides=[f"simulation_mode: {mode}"]))
            if BACKENDS[mode].supports(resolved) is not None:
                continue  # a scenario fast mode does not run
            try:
                metrics = simulate(resolved).metrics
            except SimulationStopped as stopped:
                metrics = stopped.result.metrics if stopped.result is not None else {"status": str(stopped)}
            key = f"{path.relative_to(SCENARIOS).with_suffix('')} {mode}"
            results[key] = {k: v for k, v in metrics.items() if k not in UNCOMPARED}
            print(f"{key}: {metrics.get('status', '')[:60]}", file=sys.stderr, flush=True)
    return results


def differences(baseline: object, current: object, rtol: float, where: str = "") -> list[str]:
    """Where ``current`` differs from ``baseline`` beyond ``rtol`` (relative) in any number, or in structure."""
    if isinstance(baseline, dict) and isinstance(current, dict):
        found = [f"{where}.{k}: missing" for k in baseline if k not in current]
        found += [f"{where}.{k}: new" for k in current if k not in baseline]
        for key in baseline.keys() & current.keys():
            found += differences(baseline[key], current[key], rtol, f"{where}.{key}")
        return found
    if isinstance(baseline, list) and isinstance(current, list) and len(baseline) == len(current):
        return [d for i, (b, c) in enumerate(zip(baseline, current)) for d in differences(b, c, rtol, f"{where}[{i}]")]
    numbers = (int, float)
    if (isinstance(baseline, numbers) and isinstance(current, numbers) and not isinstance(baseline, bool)
            and not isinstance(current, bool)):
        if math.isclose(baseline, current, rel_tol=rtol, abs_tol=0.0) or baseline == current:
            return []
        return [f"{where}: {baseline!r} → {current!r}"]
    return [] if baseline == current else [f"{where}: {baseline!r} → {current!r}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", type=Path, help="write the baseline to this JSON file")
    action.add_argument("--compare", type=Path, help="compare with the baseline in this JSON file")
    parser.add_argument("--rtol", type=float, default=1e-12, help="relative tolerance (default 1e-12)")
    args = parser.parse_args()
    current = scenario_metrics()
    if args.write:
        args.write.write_text(json.dumps(current, indent=1, sort_keys=True) + "\n")
        print(f"wrote {len(current)} runs' metrics to {args.write}")
        return 0
    found = differences(json.loads(args.compare.read_text()), current, args.rtol)
    for line in found:
        print(line)
    print(f"{len(current)} runs compared with {args.compare} at rtol {args.rtol:g}: "
          f"{len(found)} difference(s)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
