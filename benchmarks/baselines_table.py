"""The baselines side by side: the DFL law, the SE(3) controller and the PX4 cascade flying the reachable library
(``scenarios/reachable/``, the X8 on the Alta X with its drag and rotors) and the paper's loop, for
docs/envelope.md.

Every run is python mode, from the same start on the same exact reference; each law reads what it uses of it.
The conditions:

- ``calm, no lag``: the rotors without their lag (the loop: as shipped, the paper's, without drag or rotors);
- ``calm, 50 ms lag``: as shipped, the vehicle file's motor lag (the loop: none, it needs 168 N a rotor against
  the Alta X's 122);
- ``wind + turbulence``: the robustness report's: 5 m/s of wind along x with MIL-F-8785C moderate turbulence
  (seed 1), with the lag; the DFL law with its wind observer (poles −4), the baselines without one (they have
  none); the loop with rotor drag, as the report flies it;
- ``250 Hz``: every law sampled at 250 Hz (the DFL law's predictive hold, the baselines' zero-order hold), with
  the lag (the loop: as shipped).

Prints a Markdown table (per scenario, condition and law: the status, the camera position error max and RMS,
the attitude error max and RMS) and the ratio of each baseline's position error max to the DFL law's; writes
the rows as JSON (``--json``) and the figure (``--figure``). Timing-free.

Run: ``python benchmarks/baselines_table.py [--workers 2] [--json results/baselines.json]
[--figure docs/figures/baselines.png]`` (about 12 minutes on 2 cores); ``--rows results/baselines.json``
prints and draws an earlier run's rows again.
"""

import argparse
import json
import multiprocessing
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from table_rows import simulated  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {**{path.stem: path for path in sorted((ROOT / "scenarios" / "reachable").glob("*.yaml"))},
             "paper_loop": ROOT / "scenarios" / "loop.yaml"}
LAWS = ("dfl", "se3", "px4_cascade")
OBSERVER = "controller: {wind_observer_poles: [-4, -4, -4, -4]}"
WEATHER = "multicopter: {wind_velocity_m_s: [5.0, 0.0, 0.0], turbulence: {intensity: moderate, seed: 1}}"
CONDITIONS = {
    "calm, no lag": {"reachable": ["multicopter: {motor_time_constant_s: 0.0}"], "loop": []},
    "calm, 50 ms lag": {"reachable": [], "loop": None},
    "wind + turbulence": {"reachable": [WEATHER], "loop": ["multicopter: {drag: rotor}", WEATHER]},
    "250 Hz": {"reachable": ["controller: {rate_hz: 250.0}"], "loop": ["controller: {rate_hz: 250.0}"]},
}
"""Each condition's overrides, for the reachable library and for the loop (None: not flown)."""
METRICS = ("camera_position_error_max_m", "camera_position_error_rms_m", "camera_attitude_error_max_deg",
           "camera_attitude_error_rms_deg")


def overrides_of(scenario: str, condition: str, law: str) -> list[str] | None:
    """The overrides of one run, or None where the condition does not apply."""
    base = CONDITIONS[condition]["loop" if scenario == "paper_loop" else "reachable"]
    if base is None:
        return None
    law_part = [f"controller: {{law: {law}}}"]
    if condition == "wind + turbulence" and law == "dfl":
        law_part.append(OBSERVER)
    return ["simulation_mode: python", *base, *law_part]


def run(job: tuple[str, str, str]) -> dict:
    """One run's row: its status, the four camera error metrics and whether it stayed within the envelope."""
    scenario, condition, law = job
    overrides = overrides_of(scenario, condition, law)
    row = {"scenario": scenario, "condition": condition, "law": law}
    if overrides is None:
        return {**row, "status": "not flown"}
    result, status = simulated(SCENARIOS[scenario], overrides)
    m = result.metrics
    return {**row, "status": status, **{name: m.get(name) for name in METRICS},
            "within_envelope": m.get("envelope", {}).get("within"),
            "verdict": m.get("envelope", {}).get("verdict", "")}


def _cell(row: dict) -> str:
    if row["status"] == "not flown":
        return "—"
    text = (f"{row['camera_position_error_max_m']:.2g} / {row['camera_position_error_rms_m']:.2g} m, "
            f"{row['camera_attitude_error_max_deg']:.2g}° / {row['camera_attitude_error_rms_deg']:.2g}°")
    if row["status"] != "completed":
        text += f" (**{row['status']}**)"
    if row["within_envelope"] is False:
        text += " (beyond the envelope)"
    return text


def print_markdown(rows: list[dict]) -> None:
    """The table: one line per scenario and condition, one column per law, then each baseline's ratio."""
    by = {(r["scenario"], r["condition"], r["law"]): r for r in rows}
    print("| scenario | condition | DFL (position max / RMS, attitude max / RMS) | SE(3) | PX4 cascade | "
          "SE(3) / DFL | PX4 / DFL |")
    print("|---|---|---|---|---|---|---|")
    for scenario in SCENARIOS:
        for condition in CONDITIONS:
            cells = [by[(scenario, condition, law)] for law in LAWS]
            ratios = []
            for baseline in cells[1:]:
                if "not flown" in (cells[0]["status"], baseline["status"]):
                    ratios.append("—")
                else:
                    ratio = baseline["camera_position_error_max_m"] / max(cells[0]["camera_position_error_max_m"],
                                                                          1e-300)
                    ratios.append(f"{ratio:.2g}")
            print(f"| `{scenario}` | {condition} | " + " | ".join(_cell(c) for c in cells) + " | "
                  + " | ".join(ratios) + " |")


def draw(rows: list[dict], path: Path) -> None:
    """Each condition's camera position and attitude error max per scenario and law (log scales)."""
    by = {(r["scenario"], r["condition"], r["law"]): r for r in rows}
    names = list(SCENARIOS)
    figure, axes = plt.subplots(2, len(CONDITIONS), figsize=(4.2 * len(CONDITIONS), 7.0), sharey="row")
    colours = {"dfl": "tab:blue", "se3": "tab:orange", "px4_cascade": "tab:green"}
    labels = {"dfl": "DFL", "se3": "SE(3)", "px4_cascade": "PX4 cascade"}
    for column, condition in enumerate(CONDITIONS):
        for row_index, (metric, unit) in enumerate((("camera_position_error_max_m", "m"),
                                                    ("camera_attitude_error_max_deg", "deg"))):
            ax = axes[row_index, column]
            for k, law in enumerate(LAWS):
                values = [by[(s, condition, law)].get(metric) for s in names]
                heights = [max(v, 1e-15) if v is not None and np.isfinite(v) else np.nan for v in values]
                ax.bar(np.arange(len(names)) + (k - 1) * 0.27, heights, 0.27, color=colours[law],
                       label=labels[law], log=True)
                for i, s in enumerate(names):
                    if by[(s, condition, law)]["status"] not in ("completed", "not flown"):
                        ax.text(i + (k - 1) * 0.27, heights[i], "×", ha="center", va="bottom", color="red")
            ax.set_xticks(np.arange(len(names)), [n.replace("_", "\n") for n in names], fontsize=7)
            ax.grid(True, axis="y", which="major", alpha=0.3)
            if row_index == 0:
                ax.set_title(condition)
            if column == 0:
                ax.set_ylabel(f"camera {'position' if unit == 'm' else 'attitude'} error max ({unit})")
    handles, names_ = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, names_, loc="upper right", fontsize=9, ncol=3)
    figure.suptitle("The DFL law and two baselines on the Alta X (×: the run stopped; its error up to the stop; "
                    "no bars: not flown)", x=0.4)
    figure.tight_layout(rect=(0, 0, 1, 0.95))
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--json", type=Path, default=None, help="where to write the rows as JSON")
    parser.add_argument("--figure", type=Path, default=None, help="where to draw the figure (PNG)")
    parser.add_argument("--rows", type=Path, default=None,
                        help="read the rows from this JSON file (an earlier --json) instead of running")
    args = parser.parse_args()
    if args.workers < 1:
        parser.error(f"argument --workers: must be at least 1, got {args.workers}")
    if args.rows is not None:
        if not args.rows.is_file():
            parser.error(f"argument --rows: no such file: {args.rows}")
        rows = json.loads(args.rows.read_text())
    else:
        jobs = [(s, c, law) for s in SCENARIOS for c in CONDITIONS for law in LAWS]
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            rows = pool.map(run, jobs, chunksize=1)
    print_markdown(rows)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))
    if args.figure is not None:
        draw(rows, args.figure)


if __name__ == "__main__":
    main()
