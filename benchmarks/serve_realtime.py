"""``fwemu serve`` against the wall clock: the flight software's tick timing at its rate (docs/flight_software.md).

Serves a sampled scenario to the in-process vehicle for a stated time, paced by the wall clock, in each
mode asked (``fast``: the compiled software and vehicle; ``python``: the Python blocks), one after the other
in one process, and prints one row per mode: the ticks, the missed deadlines (a command sent after the next
tick's time), the times of the law computed ahead of its tick, of the tick's read and of the tick to its send,
of the whole tick, and the lateness of the ticks' starts (median, 99th percentile, max), and the camera error.
Each mode's ``tick_timing.png`` is written with its run's folder into ``--out``.

Run: ``python benchmarks/serve_realtime.py [--scenario scenarios/loop.yaml] [--seconds 300] [--rate 250]
[--latency-ms 5] [--modes fast python] [--out results/serve_realtime] [--realtime-priority]``.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from fwemu_drake.run.serve import ServeOptions, SimulatedVehicleLink, serve_scenario  # noqa: E402
from fwemu_drake.scenario import load_scenario, resolve  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _ms(d: dict) -> str:
    return f"{d['median'] * 1e3:.3f} / {d['p99'] * 1e3:.3f} / {d['max'] * 1e3:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "loop.yaml"))
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--rate", type=float, default=250.0)
    parser.add_argument("--latency-ms", type=float, default=5.0)
    parser.add_argument("--modes", nargs="+", default=["fast", "python"], choices=["fast", "python"])
    parser.add_argument("--out", default=str(ROOT / "results" / "serve_realtime"))
    parser.add_argument("--realtime-priority", action="store_true", help="SCHED_FIFO, as fwemu serve's option")
    args = parser.parse_args()
    print(f"{Path(args.scenario).stem} at {args.rate:g} Hz, {args.latency_ms:g} ms latency, {args.seconds:g} s "
          f"against the wall clock, the in-process vehicle"
          f"{', SCHED_FIFO' if args.realtime_priority else ''}\n")
    print("| mode | ticks | missed deadlines | the law ahead (ms) | read (ms) | to the send (ms) | whole tick (ms) | "
          "lateness (ms) | camera error max (m) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for mode in args.modes:
        scenario = load_scenario(args.scenario, overrides=[
            f"simulation_mode: {mode}", f"duration_s: {args.seconds}",
            f"controller: {{rate_hz: {args.rate}, latency_s: {args.latency_ms / 1e3}}}"])
        resolved = resolve(scenario)
        result = serve_scenario(resolved, SimulatedVehicleLink(resolved), Path(args.out) / mode,
                                ServeOptions(realtime_priority=args.realtime_priority))
        rt = result.metrics["realtime"]
        print(f"| {mode} | {rt['ticks']} | {rt['missed_deadlines']} | {_ms(rt['prepare_s'])} | {_ms(rt['read_s'])} | "
              f"{_ms(rt['compute_s'])} | "
              f"{_ms(rt['busy_s'])} | {_ms(rt['lateness_s'])} | {result.metrics['camera_position_error_max_m']:.3g} |",
              flush=True)
    print("\n(median / 99th percentile / max)")


if __name__ == "__main__":
    main()
