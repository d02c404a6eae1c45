"""``fwemu sweep``'s throughput on 1 and 2 local workers (target: 2 workers ≥ 1.7× one).

One benchmark run measures both, interleaved and repeated (1, 2, 1, 2, …), so that the machine's drift
(up to 5× within an hour on shared machines) affects both alike: each repetition runs the same sweep of
``--runs`` fast-mode loops (``scenarios/loop.yaml``, 12 s simulated, the initial offset drawn) into a fresh
folder. Two throughputs per sweep:

- whole: runs per minute over the whole sweep, the workers' start (spawning, importing Drake) included;
- steady: the runs after the first record, per minute from the first record to the last (the start left out,
  as in a long sweep).

Each repetition also measures the machine itself: the throughput of a pure-Python busy loop in 2 spawned
processes against 1 (``machine``), the ceiling any 2-worker sweep can reach on that machine at that time.
Prints each sweep's figures, each pair's ratios (2 workers over 1), and the medians.

Run: ``python benchmarks/sweep_throughput.py [--runs 48] [--repeats 3]``.
"""

import argparse
import multiprocessing
import statistics
import tempfile
import time
from pathlib import Path

from fwemu_drake.sweep import load_sweep, run_sweep
from fwemu_drake.sweep.runner import local_executor

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"


BUSY_LOOP_STEPS = 10_000_000


def busy_loop(steps: int) -> int:
    """CPU-bound pure Python, independent of memory and I/O (about 1.5 s on a quiet core)."""
    total = 0
    for i in range(steps):
        total += i * i % 7
    return total


def machine_ratio() -> float:
    """Throughput of the busy loop on 2 spawned processes over 1 (each process started before the timing)."""
    times = {}
    for processes in (1, 2):
        with multiprocessing.get_context("spawn").Pool(processes) as pool:
            pool.map(busy_loop, [1] * processes)  # started and warm
            start = time.perf_counter()
            pool.map(busy_loop, [BUSY_LOOP_STEPS] * processes)
            times[processes] = time.perf_counter() - start
    return 2.0 * times[1] / times[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=48)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    ratios = {"whole": [], "steady": [], "machine": []}
    with tempfile.TemporaryDirectory() as folder:
        sweep = Path(folder) / "throughput.yaml"
        sweep.write_text(f"name: throughput\nscenario: {LOOP}\nruns: {args.runs}\nseed: 1\n"
                         "set: ['simulation_mode: fast']\nparameters:\n"
                         "  multicopter.initial_position_offset_m: {normal: [[0, 0, 0], [0.1, 0.1, 0.1]]}\n")
        spec = load_sweep(sweep)
        for repeat in range(args.repeats):
            rates = {}
            for workers in (1, 2):
                finished = []

                def timed(cases, workers=workers, finished=finished):
                    for record in local_executor(workers)(cases):
                        finished.append(time.perf_counter())
                        yield record

                start = time.perf_counter()
                run_sweep(spec, Path(folder) / f"out_{repeat}_{workers}", progress=False, figures=False,
                          executor=timed)
                wall = time.perf_counter() - start
                steady = (len(finished) - 1) / (finished[-1] - finished[0]) * 60.0
                rates[workers] = (args.runs / wall * 60.0, steady)
                print(f"repeat {repeat} workers {workers}: {wall:.1f} s, whole {rates[workers][0]:.1f} runs/min, "
                      f"steady {steady:.1f} runs/min")
            for i, kind in enumerate(("whole", "steady")):
                ratios[kind].append(rates[2][i] / rates[1][i])
            ratios["machine"].append(machine_ratio())
            print(f"repeat {repeat} throughput ratio 2/1 workers: whole {ratios['whole'][-1]:.2f}, "
                  f"steady {ratios['steady'][-1]:.2f}; machine (busy loop) {ratios['machine'][-1]:.2f}")
    for kind, values in ratios.items():
        print(f"median {kind} throughput ratio 2/1 workers over {args.repeats} repeats: "
              f"{statistics.median(values):.2f} (min {min(values):.2f}, max {max(values):.2f})")


if __name__ == "__main__":
    main()
