"""The reachable library (``scenarios/reachable/``) on the Alta X: ``fwemu check`` 's smallest margin, and each
scenario flown with the law's wrench applied at once, on its rotors without lag, and as shipped (on its rotors
with the vehicle file's 50 ms lag), for docs/envelope.md.

Prints a Markdown table: per scenario and actuation, the check's smallest margin as a fraction of its limit's
span (and that limit), the run's status and envelope verdict, and the camera position error (max, RMS) and
attitude error (max). Timing-free.

Run: ``python benchmarks/reachable_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

from table_rows import print_table, simulated

from fwemu_drake.run.check import check_report
from fwemu_drake.scenario import load_scenario, resolve

REACHABLE = Path(__file__).resolve().parents[1] / "scenarios" / "reachable"
ACTUATIONS = {
    "wrench at once": ["multicopter: {actuation: ideal}"],
    "rotors, no lag": ["multicopter: {motor_time_constant_s: 0.0}"],
    "rotors, 50 ms lag (as shipped)": [],
}
"""Each row's actuation and the overrides that give it."""


def smallest_margin(path: Path) -> tuple[float, str]:
    """``fwemu check`` 's smallest relative margin on the scenario as shipped, and its limit."""
    report = check_report(resolve(load_scenario(path)))
    return min((entry["relative_margin"], entry["limit"]) for entry in report["limits"]
               if entry["relative_margin"] is not None)


def _row(job: tuple) -> str:
    path, actuation = job
    margin, limit = smallest_margin(path)
    result, status = simulated(path, ACTUATIONS[actuation])
    m = result.metrics
    within = "yes" if m["envelope"]["within"] else f"**no**: {m['envelope']['verdict']}"
    return (f"| `{path.stem}` | {actuation} | {margin:.0%} ({limit}) | {status} | {within} | "
            f"{m['camera_position_error_max_m']:.2e} | {m['camera_position_error_rms_m']:.2e} | "
            f"{m['camera_attitude_error_max_deg']:.1e} |")


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | actuation | check's smallest margin | status | within the envelope | camera position error "
        "max (m) | RMS (m) | attitude error max (deg) |",
        "|---|---|---|---|---|---|---|---|"], _row,
        [(path, actuation) for path in sorted(REACHABLE.glob("*.yaml")) for actuation in ACTUATIONS])


if __name__ == "__main__":
    main()
