"""The two gimbals side by side for docs/manoeuvres.md: every scenario in scenarios/manoeuvres, in python
mode, with the two-axis and the three-axis gimbal.

Prints a Markdown table: per manoeuvre and gimbal, the status (completed, or the stop's reason and time),
the camera position and attitude errors (max), the smallest margin to the gimbal's lock
(``90° − max |φ_G|``), the three-axis gimbal's camera roll range, the thrust-to-weight range and the
largest body rate. A run that stops at the library's body-rate limit is run again with that limit
lifted (``limits.max_body_rate_deg_s: 1e6``, marked "rate limit lifted"), to show what the gimbal
alone allows. Timing-free: the numbers do not depend on the machine.

Run: ``python benchmarks/gimbal_table.py``.
"""

from pathlib import Path

from fwemu_drake.run.results import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

MANOEUVRES = Path(__file__).resolve().parents[1] / "scenarios" / "manoeuvres"
LIFTED = "limits: {max_body_rate_deg_s: 1.0e6}"


def run(path: Path, gimbal: str, lifted: bool) -> tuple[str, dict, bool]:
    """``(status, metrics, stopped at the body-rate limit)`` of the scenario with ``gimbal``."""
    overrides = ["simulation_mode: python", f"multicopter: {{gimbal: {gimbal}}}", *([LIFTED] if lifted else [])]
    try:
        result = simulate(load_scenario(path, overrides=overrides))
        return "completed", result.metrics, False
    except SimulationStopped as stop:
        reason = str(stop).split(" reached ")[0].split(" fell to ")[0]
        return f"stopped at {stop.time_s:.3f} s: {reason}", stop.result.metrics, reason.endswith("body rate")


def row(name: str, gimbal: str, status: str, m: dict) -> str:
    """One table row."""
    camera_roll = m.get("gimbal_camera_roll_range_deg")
    roll_text = f"{camera_roll[0]:.0f}…{camera_roll[1]:.0f}" if camera_roll else "—"
    return (f"| `{name}` | {gimbal.replace('_', '-')} | {status} | {m['camera_position_error_max_m']:.1e} | "
            f"{m['camera_attitude_error_max_deg']:.1e} | {m['gimbal_lock_margin_min_deg']:.1f} | {roll_text} | "
            f"{m['thrust_to_weight_min']:.2f}–{m['thrust_to_weight_max']:.2f} | "
            f"{m['multicopter_body_rate_max_deg_s']:.0f} |")


def main() -> None:
    print("| manoeuvre | gimbal | status | camera position error max (m) | attitude error max (deg) | "
          "lock margin min (deg) | camera roll (deg) | T/W | body rate max (deg/s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in sorted(MANOEUVRES.glob("*.yaml")):
        for gimbal in ("two_axis", "three_axis"):
            status, metrics, rate_stop = run(path, gimbal, lifted=False)
            print(row(path.stem, gimbal, status, metrics), flush=True)
            if rate_stop:
                status, metrics, _ = run(path, gimbal, lifted=True)
                print(row(path.stem, gimbal, f"rate limit lifted: {status}", metrics), flush=True)


if __name__ == "__main__":
    main()
