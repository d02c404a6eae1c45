"""What a sweep saves by reusing fast mode's reference across the runs of one aircraft flight (docs/sweeps.md).

The sweep: ``--runs`` fast-mode loops (``scenarios/loop.yaml``, 12 s simulated) whose multicopter starts at a
drawn offset, so every run flies the same aircraft. One process runs them twice per repetition, interleaved so
that the machine's drift affects both alike:

- shared: as a sweep's worker does (``sweep.runner.simulate_sharing``): the first run builds the reference,
  the others reuse it;
- alone: each run builds its own (``forget_shared_parts`` before each).

Prints, per repetition, the mean wall time of a run each way and of the first run's reference build, then the
medians: the saving per run and its share of a run. Every run's non-timing metrics are checked equal both ways.

Run: ``python benchmarks/shared_reference.py [--runs 8] [--repeats 3]``.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from fwemu_drake.run.metrics import TIMING_FIELDS
from fwemu_drake.scenario import load_scenario
from fwemu_drake.sweep import load_sweep, sweep_cases
from fwemu_drake.sweep.runner import forget_shared_parts, simulate_sharing

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"


def _sweep_scenarios(runs: int) -> list:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "shared.yaml"
        path.write_text(f"name: shared\nscenario: {LOOP}\nruns: {runs}\nseed: 3\nset: ['simulation_mode: fast']\n"
                        "parameters:\n  multicopter.initial_position_offset_m: {normal: [[0, 0, 0], [0.05, 0.05, 0.05]]}\n")
        cases = sweep_cases(load_sweep(path))
    assert len({case.shared_key for case in cases}) == 1
    return [load_scenario(case.scenario_file, overrides=list(case.overrides)) for case in cases]


def _timed(scenarios: list, shared: bool) -> tuple[list[float], list[dict]]:
    walls, metrics = [], []
    forget_shared_parts()
    for scenario in scenarios:
        if not shared:
            forget_shared_parts()
        start = time.perf_counter()
        metrics.append(simulate_sharing(scenario).metrics)
        walls.append(time.perf_counter() - start)
    forget_shared_parts()
    return walls, metrics


def _without_timing(metrics: dict) -> dict:
    return {name: value for name, value in metrics.items() if name not in TIMING_FIELDS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scenarios = _sweep_scenarios(args.runs)
    alone_means, shared_means, builds = [], [], []
    for repeat in range(args.repeats):
        alone, alone_metrics = _timed(scenarios, shared=False)
        shared, shared_metrics = _timed(scenarios, shared=True)
        assert [_without_timing(m) for m in alone_metrics] == [_without_timing(m) for m in shared_metrics]
        alone_means.append(statistics.mean(alone))
        shared_means.append(statistics.mean(shared))
        builds.append(statistics.mean(m["reference_build_time_s"] for m in alone_metrics))
        print(f"repeat {repeat}: {args.runs} runs, a run alone {alone_means[-1]:.3f} s, shared {shared_means[-1]:.3f} s "
              f"(the reference's build {builds[-1]:.3f} s a run alone)")
    alone_s, shared_s = statistics.median(alone_means), statistics.median(shared_means)
    print(f"median: a run alone {alone_s:.3f} s, shared {shared_s:.3f} s: {alone_s - shared_s:.3f} s saved a run "
          f"({100 * (1 - shared_s / alone_s):.0f} %, {alone_s / shared_s:.2f}x the runs a minute); the build takes "
          f"{statistics.median(builds):.3f} s; non-timing metrics identical both ways")

if __name__ == "__main__":
    main()
