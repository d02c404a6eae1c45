"""The sampled law's camera error against its rate and latency (docs/flight_software.md).

Each scenario runs in python mode with ``controller: {rate_hz, latency_s, hold}`` over a grid of rates and
latencies (each latency with the latency predictor, ``predict_latency``, and without), and once with the
continuous law (the limit ``f_c → ∞``). The table gives the camera position and
attitude errors (max and RMS over the run) of each run; below it, each hold's measured order of convergence at
zero latency, ``log(e(f₁)/e(f₂)) / log(f₂/f₁)`` between consecutive rates, against the derived one (1 for
``zero_order``, 2 for ``predictive``). The figure plots the position error against the rate, one line per
hold and latency, the continuous error as a floor.

Run: ``python benchmarks/sampled_law_table.py [--scenario scenarios/loop.yaml …] [--rates 100 250 500 1000]
[--latencies-ms 0 2 5 10] [--holds predictive zero_order] [--set 'YAML'…] [--figure FILE] [--workers N]``.
"""

import argparse
import concurrent.futures
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from fwemu_drake.run.log import SimulationStopped  # noqa: E402
from fwemu_drake.run.simulate import simulate  # noqa: E402
from fwemu_drake.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DERIVED_ORDER = {"zero_order": 1, "predictive": 2}


def _run(scenario: Path, overrides: list[str]) -> dict:
    try:
        metrics = simulate(load_scenario(scenario, overrides=["simulation_mode: python", *overrides])).metrics
    except SimulationStopped as stopped:
        metrics = stopped.result.metrics if stopped.result is not None else {"status": str(stopped)}
    return metrics


def _row(name: str, rate: str, latency: str, hold: str, m: dict) -> str:
    def g(key: str) -> str:
        value = m.get(key)
        return "—" if value is None else f"{value:.2e}"
    status = m.get("status", "")
    status = status if status == "completed" else status.split(" at t =")[0]
    return (f"| {name} | {rate} | {latency} | {hold} | {g('camera_position_error_max_m')} | "
            f"{g('camera_position_error_rms_m')} | {g('camera_attitude_error_max_deg')} | "
            f"{g('camera_attitude_error_rms_deg')} | {status} |")


def _cases(args: argparse.Namespace, hold: str) -> list[tuple[float, bool]]:
    """``(latency (ms), predict)`` of a hold's runs: every latency (with and without the predictor) for the
    first hold, zero latency for the others."""
    return [(latency, predict) for latency in (args.latencies_ms if hold == args.holds[0] else [0.0])
            for predict in ((True, False) if latency else (True,))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", nargs="+", default=[str(ROOT / "scenarios" / "loop.yaml")])
    parser.add_argument("--rates", nargs="+", type=float, default=[100.0, 250.0, 500.0, 1000.0])
    parser.add_argument("--latencies-ms", nargs="+", type=float, default=[0.0, 2.0, 5.0, 10.0])
    parser.add_argument("--holds", nargs="+", default=["predictive", "zero_order"])
    parser.add_argument("--set", action="append", default=[], help="a scenario override for every run")
    parser.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "sampled_law_error.png"))
    parser.add_argument("--workers", type=int, default=1, help="runs at once, in processes of their own")
    args = parser.parse_args()
    print("| scenario | rate (Hz) | latency (ms) | hold | position max (m) | position RMS (m) | attitude max (deg) "
          "| attitude RMS (deg) | status |")
    print("|---|---|---|---|---|---|---|---|---|")
    figure, axes = plt.subplots(1, len(args.scenario), figsize=(6 * len(args.scenario), 4.5), squeeze=False)
    plan = []  # (scenario, overrides) of every run, in the table's order
    for scenario in args.scenario:
        plan.append((Path(scenario), args.set))
        for hold in args.holds:
            for latency, predict in _cases(args, hold):
                plan += [(Path(scenario), [*args.set, f"controller: {{rate_hz: {rate}, latency_s: {latency / 1000}, "
                                                      f"hold: {hold}, predict_latency: {str(predict).lower()}}}"])
                         for rate in args.rates]
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        results = iter(pool.map(_run, *zip(*plan)))
    orders = []
    for ax, scenario in zip(axes[0], args.scenario):
        name = Path(scenario).stem
        continuous = next(results)
        print(_row(name, "continuous", "0", "—", continuous), flush=True)
        for hold in args.holds:
            for latency, predict in _cases(args, hold):
                errors = []
                label = f"{hold}{'' if predict or not latency else ', no predictor'}"
                for rate in args.rates:
                    m = next(results)
                    print(_row(name, f"{rate:g}", f"{latency:g}", label, m), flush=True)
                    errors.append(m.get("camera_position_error_max_m"))
                ax.loglog(args.rates, errors, "o-" if predict else "s--", label=f"{label}, {latency:g} ms")
                if latency == 0.0 and all(errors):
                    measured = [math.log(errors[i] / errors[i + 1]) / math.log(args.rates[i + 1] / args.rates[i])
                                for i in range(len(errors) - 1)]
                    orders.append(f"{name}, {hold}: measured order "
                                  f"{', '.join(f'{o:.2f}' for o in measured)} (derived {DERIVED_ORDER[hold]})")
        ax.axhline(continuous["camera_position_error_max_m"], color="k", ls=":", label="continuous law")
        ax.set_xlabel("flight software rate f_c (Hz)")
        ax.set_ylabel("camera position error, max (m)")
        ax.set_title(name)
        ax.legend(fontsize=7)
    print()
    for line in orders:
        print(line)
    figure.tight_layout()
    figure.savefig(args.figure, dpi=120)
    print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
