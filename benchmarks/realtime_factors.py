"""The loop's real-time factor in python and fast mode, with rotorpy's in the same run, interleaved and repeated.

Each repetition times, in turn:

- ``python`` and ``fast``: this checkout's ``scenarios/loop.yaml`` (12 s simulated) in that mode, the whole
  ``simulate`` call (the build, the reference, the integration, the checks and the logs; the scenario's load
  outside it), in a fresh interpreter each time, best of ``--runs`` runs after one warm-up run;
- ``fast@<checkout>`` for each ``--checkout DIR`` (another checkout of this repository, e.g. a
  ``git worktree`` of an older commit): the same in that checkout's code (its own API is found: this one's,
  or the pre-restructure ``fwemu_drake.simulation``);
- ``rotorpy``: ``benchmarks/peer_rotorpy.py`` under ``--peer-python`` (an interpreter with rotorpy
  installed; without one the peer is left out, and the table says so).

Prints a Markdown table: per entry, the best real-time factor over the repetitions, its median, and its ratio
to rotorpy's best (and, with checkouts, to this checkout's fast mode). The machine is shared and its speed
drifts: only ratios from one run compare.

Run: ``python benchmarks/realtime_factors.py [--repeat 5] [--runs 3] [--peer-python peer/bin/python]
[--checkout /tmp/old ...]``.
"""

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIMULATED_S = 12.0
_WORKER = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
try:
    from fwemu_drake.run.simulate import simulate
except ImportError:
    from fwemu_drake.simulation import simulate
from fwemu_drake.scenario import load_scenario
scenario = load_scenario(sys.argv[1] + "/scenarios/loop.yaml", overrides=["simulation_mode: " + sys.argv[2]])
simulate(scenario)
best = min(_time(simulate, scenario) for _ in range(int(sys.argv[3])))
print(f"wall={best!r}")
"""
_TIMER = "def _time(f, s):\n    t = __import__('time').perf_counter(); f(s); return __import__('time').perf_counter() - t\n"


def fwemu_rtf(checkout: Path, mode: str, runs: int) -> float:
    """The loop's best real-time factor over ``runs`` runs of ``checkout`` 's code in ``mode``, in a fresh
    interpreter (after one warm-up run)."""
    out = subprocess.run([sys.executable, "-c", _TIMER + _WORKER, str(checkout), mode, str(runs)],
                         capture_output=True, text=True, check=True, cwd="/")
    wall = float(out.stdout.strip().splitlines()[-1].split("=")[1])
    return SIMULATED_S / wall


def rotorpy_rtf(peer_python: str, runs: int) -> float:
    """rotorpy's best real-time factor over ``runs`` runs of its task (``peer_rotorpy.py``)."""
    out = subprocess.run([peer_python, str(ROOT / "benchmarks" / "peer_rotorpy.py"), "--duration",
                          str(SIMULATED_S), "--repeat", str(runs)], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1].split("=")[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="interleaved repetitions (default 5)")
    parser.add_argument("--runs", type=int, default=3, help="runs per entry and repetition, the best kept (3)")
    parser.add_argument("--peer-python", default=None, help="an interpreter with rotorpy installed")
    parser.add_argument("--checkout", type=Path, action="append", default=[],
                        help="another checkout whose fast mode to time too (repeatable)")
    args = parser.parse_args()
    if args.repeat < 1 or args.runs < 1:
        parser.error("--repeat and --runs must be at least 1")
    for checkout in args.checkout:
        if not (checkout / "fwemu_drake").is_dir() or not (checkout / "scenarios" / "loop.yaml").is_file():
            parser.error(f"argument --checkout: {checkout} is not a checkout of fwemu_drake")
    entries = {"python": lambda: fwemu_rtf(ROOT, "python", args.runs),
               "fast": lambda: fwemu_rtf(ROOT, "fast", args.runs),
               **{f"fast@{c}": (lambda c=c: fwemu_rtf(c, "fast", args.runs)) for c in args.checkout}}
    if args.peer_python:
        entries["rotorpy"] = lambda: rotorpy_rtf(args.peer_python, args.runs)
    factors: dict[str, list[float]] = {name: [] for name in entries}
    for _ in range(args.repeat):
        for name, measure in entries.items():
            factors[name].append(measure())
    best = {name: max(values) for name, values in factors.items()}
    print("| entry | real-time factor, best | median | vs rotorpy (best) | vs fast (best) |")
    print("|---|---|---|---|---|")
    for name, values in factors.items():
        peer = f"{best[name] / best['rotorpy']:.2f}×" if "rotorpy" in best else "(no peer)"
        print(f"| {name} | {best[name]:.1f} | {statistics.median(values):.1f} | {peer} | "
              f"{best[name] / best['fast']:.2f}× |")


if __name__ == "__main__":
    main()
