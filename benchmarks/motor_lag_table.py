"""The camera errors the motors' lag leaves: ``multicopter.actuation: rotors`` with the motor time constant
0–50 ms, which the controller does not model (docs/feasibility.md).

Prints a Markdown table: per scenario and time constant, the status and the camera position error (max,
RMS) and attitude error (max). Timing-free.

Run: ``python benchmarks/motor_lag_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

from table_rows import print_table, simulated

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = (SCENARIOS / "loop.yaml", SCENARIOS / "manoeuvres" / "level_turn.yaml")
TIME_CONSTANTS_S = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05)


def _row(job: tuple) -> str:
    path, tau = job
    overrides = ["simulation_mode: python", f"multicopter: {{actuation: rotors, motor_time_constant_s: {tau}}}"]
    result, status = simulated(path, overrides)
    m = result.metrics
    return (f"| `{path.stem}` | {tau * 1000:.0f} | {status} | {m['camera_position_error_max_m']:.2e} | "
            f"{m['camera_position_error_rms_m']:.2e} | {m['camera_attitude_error_max_deg']:.1e} |")


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | τ_m (ms) | status | camera position error max (m) | RMS (m) | attitude error max (deg) |",
        "|---|---|---|---|---|---|"], _row, [(path, tau) for path in CASES for tau in TIME_CONSTANTS_S])


if __name__ == "__main__":
    main()
