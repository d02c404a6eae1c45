"""The manoeuvre library's table for docs/manoeuvres.md: every scenario in scenarios/manoeuvres, run in
both modes, with what the multicopter needs and how exactly it follows.

Prints a Markdown table: per manoeuvre and mode, the status (completed, or the stop's reason and time),
the camera position and attitude errors (max), the thrust-to-weight range, the largest body rate, the
gimbal roll's smallest margin |cos φ_G| and the aircraft's speed range. Timing-free: the numbers do not
depend on the machine.

Run: ``python benchmarks/manoeuvre_table.py``.
"""

from pathlib import Path

from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

MANOEUVRES = Path(__file__).resolve().parents[1] / "scenarios" / "manoeuvres"


def row(path: Path, mode: str) -> str:
    """One table row: the scenario run in ``mode``."""
    try:
        result = simulate(load_scenario(path, overrides=[f"simulation_mode: {mode}"]))
        status = "completed"
    except SimulationStopped as stop:
        result = stop.result
        status = f"stopped at {stop.time_s:.3f} s: {str(stop).split(' reached ')[0].split(' fell to ')[0]}"
    m = result.metrics
    speeds = m["aircraft_speed_range_m_s"]
    return (f"| `{path.stem}` | {mode} | {status} | {m['camera_position_error_max_m']:.1e} | "
            f"{m['camera_attitude_error_max_deg']:.1e} | {m['thrust_to_weight_min']:.2f}–{m['thrust_to_weight_max']:.2f} | "
            f"{m['multicopter_body_rate_max_deg_s']:.0f} | {m['min_abs_cos_gimbal_roll']:.3f} | "
            f"{speeds[0]:.0f}–{speeds[1]:.0f} |")


def main() -> None:
    print("| manoeuvre | mode | status | camera position error max (m) | attitude error max (deg) | T/W | "
          "body rate max (deg/s) | min abs(cos φ_G) | aircraft speed (m/s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in sorted(MANOEUVRES.glob("*.yaml")):
        for mode in ("python", "fast"):
            print(row(path, mode), flush=True)


if __name__ == "__main__":
    main()
