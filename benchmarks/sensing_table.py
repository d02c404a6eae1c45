"""The camera errors sensing leaves: the true state, noisy samples, and the estimator with 0–50 ms of latency
(docs/robustness.md).

The default noise of ``multicopter.sensing`` (2 cm GNSS, 5 cm/s, 0.2° AHRS, 0.1 deg/s gyros, 0.02° encoders;
200 Hz; seed 1). Per scenario and condition: the status, the camera position error after 2 s (max, RMS), the
attitude error after 2 s (max, RMS) and the estimate's position error (RMS). Python mode. Timing-free.

Run: ``python benchmarks/sensing_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

from table_rows import print_table, simulated

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = (SCENARIOS / "level_flight.yaml", SCENARIOS / "loop.yaml", SCENARIOS / "manoeuvres" / "level_turn.yaml")
CONDITIONS = (
    ("true state", "{mode: ideal}"),
    ("measured, no latency", "{mode: measured, seed: 1}"),
    ("estimated, no latency", "{mode: estimated, seed: 1}"),
    ("estimated, 20 ms", "{mode: estimated, seed: 1, latency_s: 0.02}"),
    ("estimated, 50 ms", "{mode: estimated, seed: 1, latency_s: 0.05}"),
)


def _row(job: tuple) -> str:
    path, (label, sensing) = job
    overrides = ["simulation_mode: python", "transient_s: 2.0", f"multicopter: {{sensing: {sensing}}}"]
    result, status = simulated(path, overrides)
    m = result.metrics
    cells = [_number(m.get(name)) for name in (
        "camera_position_error_max_after_transient_m", "camera_position_error_rms_after_transient_m",
        "camera_attitude_error_max_after_transient_deg", "camera_attitude_error_rms_after_transient_deg",
        "sensed_position_error_rms_after_transient_m")]
    return f"| `{path.stem}` | {label} | {status} | {' | '.join(cells)} |"


def _number(value) -> str:
    """A table cell: ``–`` where the run has no such figure (none logged, or it stopped before the transient ended)."""
    return "–" if value is None else f"{value:.2e}"


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | controller reads | status | position error after 2 s, max (m) | RMS (m) | "
        "attitude error after 2 s, max (deg) | RMS (deg) | sensed position error RMS (m) |",
        "|---|---|---|---|---|---|---|---|"], _row, [(path, condition) for path in CASES for condition in CONDITIONS])


if __name__ == "__main__":
    main()
