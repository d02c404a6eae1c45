"""The benchmark tables' shared driver: one Markdown row per job, computed in worker processes, printed in
order (``--workers N``, default 2)."""

import argparse
import multiprocessing
from collections.abc import Callable, Sequence
from pathlib import Path

from fwemu_drake.run.log import RunResult, SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario


def simulated(path: Path, overrides: list[str]) -> tuple[RunResult, str]:
    """Runs a scenario with overrides; returns its result (what was logged, if it stopped) and its status:
    ``completed``, or ``stopped at T s: <kind>``."""
    try:
        return simulate(load_scenario(path, overrides=overrides)), "completed"
    except SimulationStopped as stop:
        return stop.result, f"stopped at {stop.time_s:.3f} s: {str(stop).split(':')[0]}"


def print_table(description: str, header: Sequence[str], row_of: Callable[[tuple], str], jobs: list[tuple]) -> None:
    """Parses ``--workers``, prints ``header``'s lines, then ``row_of(job)`` for every job in order.

    ``row_of`` must be a module-level function (the workers are spawned and import it).
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"argument --workers: must be at least 1, got {args.workers}")
    for line in header:
        print(line)
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        for line in pool.imap(row_of, jobs):
            print(line, flush=True)
