"""The shipped scenarios against the vehicle's envelope, for docs/manoeuvres.md and the README.

Runs every scenario in scenarios/ and scenarios/manoeuvres/ as shipped (its own mode) and prints a
Markdown table: the aircraft, the run's status, whether it stayed within the vehicle file's limits at every
integrator step (the run's ``envelope`` metrics, the same computation as ``fwemu check``), each limit it
exceeds with the required extreme against the bound, and the camera position error. Timing-free.

Run: ``python benchmarks/envelope_table.py``.
"""

from pathlib import Path

from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def row(path: Path) -> str:
    """One table row: the scenario as shipped."""
    resolved = resolve(load_scenario(path))
    try:
        result = simulate(resolved)
        status = "completed"
    except SimulationStopped as stop:
        kind = f" ({stop.kind.value})"
        result, status = stop.result, f"stopped at {stop.time_s:.2f} s{kind}"
    envelope = result.metrics["envelope"]
    exceeded = []
    for entry in envelope["limits"]:
        if entry["first_violation_s"] is None:
            continue
        bound = entry["upper"] if entry["required_peak"] == entry["required_max"] and entry["upper"] is not None \
            else entry["lower"]
        unit = f" {entry['unit']}" if entry["unit"] else ""
        exceeded.append(f"{entry['limit']} {entry['required_peak']:.3g}{unit} vs {bound:.4g}")
    for name, crossing in envelope["step_crossings"].items():
        if not any(e["limit"] == name and e["first_violation_s"] is not None for e in envelope["limits"]):
            exceeded.append(f"{name} {crossing['value']:.3g} vs {crossing['bound']:.4g} (between samples)")
    return (f"| `{path.relative_to(SCENARIOS).with_suffix('')}` | {resolved.aircraft.name} | {status} | "
            f"{'yes' if envelope['within'] else '**no**'} | {'; '.join(exceeded) or '—'} | "
            f"{result.metrics['camera_position_error_max_m']:.1e} |")


def main() -> None:
    print("| scenario | aircraft | status | within the Alta X's envelope | exceeds (required vs limit) | "
          "camera position error max (m) |")
    print("|---|---|---|---|---|---|")
    for path in [*sorted(SCENARIOS.glob("*.yaml")), *sorted((SCENARIOS / "manoeuvres").glob("*.yaml"))]:
        print(row(path), flush=True)


if __name__ == "__main__":
    main()
