"""``fwemu serve`` against the wall clock: the flight software's tick timing at its rate (docs/flight_software.md).

Serves a sampled scenario to the in-process vehicle for a stated time, paced by the wall clock, in each
mode asked (``fast``: the compiled software and vehicle; ``python``: the Python blocks), one after the other
in one process, and prints one row per mode: the ticks, the missed deadlines (a command sent after the next
tick's time), the times of the law computed ahead of its tick, of the tick's read and of the tick to its send,
of the whole tick, and the lateness of the ticks' starts (median, 99th percentile, max), and the camera error.
Each mode's ``tick_timing.png`` is written with its run's folder into ``--out``. With ``--probe``, the stall
probe (``benchmarks/stall_probe.py``) runs beside each session, and each missed deadline is listed with the
longest stall the probe saw within 50 ms of it, and the machine's steal time over the session.

Run: ``python benchmarks/serve_realtime.py [--scenario scenarios/loop.yaml] [--seconds 300] [--rate 250]
[--latency-ms 5] [--modes fast python] [--out results/serve_realtime] [--realtime-priority] [--probe]``.
"""

import argparse
import json
import subprocess
import sys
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
    parser.add_argument("--probe", action="store_true", help="run the stall probe beside each session")
    args = parser.parse_args()
    print(f"{Path(args.scenario).stem} at {args.rate:g} Hz, {args.latency_ms:g} ms latency, {args.seconds:g} s "
          f"against the wall clock, the in-process vehicle"
          f"{', SCHED_FIFO' if args.realtime_priority else ''}\n")
    print("| mode | ticks | missed deadlines | the law ahead (ms) | read (ms) | to the send (ms) | whole tick (ms) | "
          "lateness (ms) | camera error max (m) |")
    print("|---|---|---|---|---|---|---|---|---|")
    probes = {}
    for mode in args.modes:
        scenario = load_scenario(args.scenario, overrides=[
            f"simulation_mode: {mode}", f"duration_s: {args.seconds}",
            f"controller: {{rate_hz: {args.rate}, latency_s: {args.latency_ms / 1e3}}}"])
        resolved = resolve(scenario)
        stalls = Path(args.out) / f"stalls_{mode}.json"
        stalls.parent.mkdir(parents=True, exist_ok=True)
        prober = (subprocess.Popen([sys.executable, str(ROOT / "benchmarks" / "stall_probe.py"), "--seconds",
                                    str(args.seconds + 5.0), "--out", str(stalls)]) if args.probe else None)
        try:
            result = serve_scenario(resolved, SimulatedVehicleLink(resolved), Path(args.out) / mode,
                                    ServeOptions(realtime_priority=args.realtime_priority))
        except BaseException:
            if prober is not None:  # no probe outlives its session
                prober.terminate()
                prober.wait()
            raise
        if prober is not None:
            prober.wait()
            probes[mode] = (result.metrics["realtime"], json.loads(stalls.read_text()))
        rt = result.metrics["realtime"]
        print(f"| {mode} | {rt['ticks']} | {rt['missed_deadlines']} | {_ms(rt['prepare_s'])} | {_ms(rt['read_s'])} | "
              f"{_ms(rt['compute_s'])} | "
              f"{_ms(rt['busy_s'])} | {_ms(rt['lateness_s'])} | {result.metrics['camera_position_error_max_m']:.3g} |",
              flush=True)
    print("\n(median / 99th percentile / max)")
    for mode, (rt, stalls) in probes.items():
        _print_stalls(mode, rt, stalls)


def _print_stalls(mode: str, rt: dict, stalls: dict) -> None:
    """Each missed deadline of ``mode`` 's session beside the longest probe gap within 50 ms of it."""
    gaps = stalls["gaps"]
    longest = max((late for _, late in gaps), default=0.0)
    steal = "unknown" if stalls["steal_s"] is None else f"{stalls['steal_s']:.2f} s"
    print(f"\n{mode}: the probe ({stalls['scheduling']}) saw {len(gaps)} gaps over "
          f"{stalls['threshold_s'] * 1e3:g} ms, the longest {longest * 1e3:.1f} ms; steal time {steal}")
    epoch = rt["wall_clock_epoch_s"]
    for t in rt["missed_deadline_times_s"]:
        near = [late for asleep, late in gaps if abs(asleep - (epoch + t)) < 0.05]
        print(f"- missed at t = {t:.3f} s: " + (f"the probe stalled {max(near) * 1e3:.1f} ms there" if near
                                                else "no stall of the probe within 50 ms"))


if __name__ == "__main__":
    main()
