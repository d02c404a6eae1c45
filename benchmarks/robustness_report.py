"""The robustness report's Monte Carlo sweeps: camera error percentiles per condition (docs/robustness.md).

For the loop and a lateral manoeuvre (``level_turn``), each with rotor drag in model and plant, one
``fwemu sweep`` per condition, of ``--runs`` runs (200 by default):

- ``wind``: a constant wind, each horizontal component uniform in ±5 m/s, the observer on (poles −4);
- ``turbulence``: MIL-F-8785C moderate gusts on a 5 m/s wind, the seed drawn, the observer on;
- ``mismatch``: mass ×U(0.9, 1.1), inertia ×U(0.8, 1.2), drag ×U(0.5, 1.5);
- ``noise``: the default sensors and the estimator, the seed drawn;
- ``combined``: all of them at once.

Each run uses fast mode where its scenario allows it (``auto``): every condition here does (the drag, the wind,
the gusts, the observer, the mismatch and the sensing chain), about 3–8 s a loop run on one core. The
level turn is flown for its first 12 s (entry from 1 s to about 4 s, then the steady turn), as long as the
loop. Each sweep writes its folder under ``--out`` and resumes there, so a long report can be stopped and
continued. Prints one Markdown
row per sweep: the runs completed, stopped or failed, and the 50/95/99 % percentiles of the camera's position
error (max after a 2 s transient) and attitude error (max after the transient), over the completed runs.

Run: ``python benchmarks/robustness_report.py [--runs 200] [--workers 2] [--out results/robustness]
[--conditions wind,mismatch,...] [--scenarios loop,level_turn] [--figure docs/figures/robustness_cdf.png]``
(``--figure``: each scenario's error CDFs, one curve per condition).
"""

import argparse
import csv
import io
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np
import yaml

from fwemu_drake.sweep import load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"loop": ROOT / "scenarios" / "loop.yaml",
             "level_turn": ROOT / "scenarios" / "manoeuvres" / "level_turn.yaml"}
BASE = ["transient_s: 2.0", "multicopter: {drag: rotor}"]
DURATIONS = {"level_turn": ["duration_s: 12.0"]}
OBSERVER = "controller: {wind_observer_poles: [-4, -4, -4, -4]}"
WIND = {"multicopter.wind_velocity_m_s[0]": {"uniform": [-5.0, 5.0]},
        "multicopter.wind_velocity_m_s[1]": {"uniform": [-5.0, 5.0]}}
TURBULENCE = {"multicopter.turbulence.seed": {"integers": [0, 2 ** 31]}}
MISMATCH = {"multicopter.plant_mismatch.mass_scale": {"uniform": [0.9, 1.1]},
            "multicopter.plant_mismatch.inertia_scale": {"uniform": [[0.8, 0.8, 0.8], [1.2, 1.2, 1.2]]},
            "multicopter.plant_mismatch.drag_scale": {"uniform": [0.5, 1.5]}}
NOISE = {"multicopter.sensing.seed": {"integers": [0, 2 ** 31]}}
CONDITIONS = {
    "wind": ([OBSERVER], WIND),
    "turbulence": ([OBSERVER, "multicopter: {wind_velocity_m_s: [5.0, 0.0, 0.0], turbulence: {intensity: moderate}}"],
                   TURBULENCE),
    "mismatch": ([], MISMATCH),
    "noise": (["multicopter: {sensing: {mode: estimated}}"], NOISE),
    "combined": ([OBSERVER, "multicopter: {turbulence: {intensity: moderate}, sensing: {mode: estimated}}"],
                 {**WIND, **TURBULENCE, **MISMATCH, **NOISE}),
}
PERCENTILES = (50.0, 95.0, 99.0)
METRICS = ("camera_position_error_max_after_transient_m", "camera_attitude_error_max_after_transient_deg")


def sweep_text(scenario: str, condition: str, runs: int) -> str:
    """The sweep file of one scenario and condition (seed 1)."""
    overrides, parameters = CONDITIONS[condition]
    return yaml.safe_dump({"name": f"{scenario}_{condition}", "scenario": str(SCENARIOS[scenario]), "runs": runs,
                           "seed": 1, "set": [*BASE, *DURATIONS.get(scenario, []), *overrides],
                           "parameters": parameters}, sort_keys=False)


def row(scenario: str, condition: str, table: Path) -> str:
    """The Markdown row of one finished sweep."""
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    completed = [r for r in rows if r["status"] == "completed"]
    cells = []
    for metric in METRICS:
        values = np.array([float(r[metric]) for r in completed if r[metric] not in ("", "nan")])
        cells += [f"{np.percentile(values, p):.2e}" if values.size else "–" for p in PERCENTILES]
    stopped = sum(r["status"] == "stopped" for r in rows)
    failed = sum(r["status"] == "failed" for r in rows)
    modes = sorted({r["simulation_mode"] for r in rows})
    return (f"| `{scenario}` | {condition} | {'/'.join(modes)} | {len(completed)} / {stopped} / {failed} | "
            f"{' | '.join(cells)} |")


def completed_errors(table: Path) -> np.ndarray:
    """The completed runs' camera position errors (max after the transient, m) of one sweep table."""
    rows = list(csv.DictReader(io.StringIO(table.read_text())))
    return np.array([float(r[METRICS[0]]) for r in rows if r["status"] == "completed" and r[METRICS[0]] not in ("", "nan")])


def write_figure(tables: dict, path: Path) -> None:
    """One panel per scenario: each condition's empirical CDF of the camera position error (log axis)."""
    scenarios = sorted({scenario for scenario, _ in tables}, key=list(SCENARIOS).index)
    figure, axes = plt.subplots(1, len(scenarios), figsize=(5.5 * len(scenarios), 4.0), squeeze=False)
    for axis, scenario in zip(axes[0], scenarios):
        for (name, condition), table in tables.items():
            errors = np.sort(completed_errors(table)) if name == scenario else np.array([])
            if errors.size:
                axis.step(errors, np.arange(1, errors.size + 1) / errors.size, where="post",
                          label=f"{condition} ({errors.size} runs)")
        axis.set_xscale("log")
        axis.set_xlabel("camera position error, max after 2 s (m)")
        axis.set_ylabel("fraction of runs")
        axis.set_title(scenario)
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "results" / "robustness"))
    parser.add_argument("--conditions", default=",".join(CONDITIONS))
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--figure", help="also write the conditions' error CDFs to this PNG")
    args = parser.parse_args()
    conditions, scenarios = args.conditions.split(","), args.scenarios.split(",")
    for name in conditions:
        if name not in CONDITIONS:
            parser.error(f"argument --conditions: unknown condition {name!r} (one of {', '.join(CONDITIONS)})")
    for name in scenarios:
        if name not in SCENARIOS:
            parser.error(f"argument --scenarios: unknown scenario {name!r} (one of {', '.join(SCENARIOS)})")
    if args.runs < 1 or args.workers < 1:
        parser.error("arguments --runs and --workers must be positive")
    print("| scenario | condition | mode | completed / stopped / failed | position error p50 (m) | p95 (m) | "
          "p99 (m) | attitude error p50 (deg) | p95 (deg) | p99 (deg) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    tables = {}
    with tempfile.TemporaryDirectory() as folder:
        for scenario in scenarios:
            for condition in conditions:
                path = Path(folder) / f"{scenario}_{condition}.yaml"
                path.write_text(sweep_text(scenario, condition, args.runs))
                outcome = run_sweep(load_sweep(path), Path(args.out) / scenario / condition, workers=args.workers,
                                    progress=True)
                tables[scenario, condition] = outcome.table
                print(row(scenario, condition, outcome.table), flush=True)
    if args.figure:
        write_figure(tables, Path(args.figure))


if __name__ == "__main__":
    main()
