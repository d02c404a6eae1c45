"""The camera errors the real air at the multicopter leaves, without and with the wind observer (docs/robustness.md).

Rotor drag in model and plant; a constant wind of [5, 3, 0] m/s, and that wind with MIL-F-8785C moderate
turbulence (seed 1); the observer's poles −4 (×4). Per scenario and condition: the status and the camera
position error after 5 s (max, RMS) and the attitude error after 5 s (max). Python mode. Timing-free.

Run: ``python benchmarks/weather_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

from table_rows import print_table, simulated

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = (SCENARIOS / "level_flight.yaml", SCENARIOS / "loop.yaml", SCENARIOS / "manoeuvres" / "level_turn.yaml")
WIND = "wind_velocity_m_s: [5.0, 3.0, 0.0]"
CONDITIONS = (
    ("still air", "{drag: rotor}", False),
    ("wind", f"{{drag: rotor, {WIND}}}", False),
    ("wind", f"{{drag: rotor, {WIND}}}", True),
    ("wind + moderate turbulence", f"{{drag: rotor, {WIND}, turbulence: {{intensity: moderate, seed: 1}}}}", False),
    ("wind + moderate turbulence", f"{{drag: rotor, {WIND}, turbulence: {{intensity: moderate, seed: 1}}}}", True),
)


def _row(job: tuple) -> str:
    path, (label, multicopter, observed) = job
    overrides = ["simulation_mode: python", "transient_s: 5.0", f"multicopter: {multicopter}"]
    if observed:
        overrides.append("controller: {wind_observer_poles: [-4, -4, -4, -4]}")
    result, status = simulated(path, overrides)
    m = result.metrics
    return (f"| `{path.stem}` | {label} | {'on' if observed else 'off'} | {status} | "
            f"{m['camera_position_error_max_after_transient_m']:.2e} | "
            f"{m['camera_position_error_rms_after_transient_m']:.2e} | "
            f"{m['camera_attitude_error_max_after_transient_deg']:.2e} |")


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | air at the multicopter | observer | status | position error after 5 s, max (m) | RMS (m) | "
        "attitude error after 5 s, max (deg) |",
        "|---|---|---|---|---|---|---|"], _row, [(path, condition) for path in CASES for condition in CONDITIONS])


if __name__ == "__main__":
    main()
