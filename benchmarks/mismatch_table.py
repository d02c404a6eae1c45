"""The camera errors a model mismatch leaves: the controller nominal, the plant perturbed (docs/robustness.md).

One table over a loop the Alta X's rotors can fly (``loop_feasible``, the Aerosonde's) and a lateral
manoeuvre (``level_turn``): mass ±10 %, inertia ±20 % (all axes) and drag ±50 % (rotor drag in model and
plant) by ``multicopter.plant_mismatch`` with ideal actuation (fast mode), and the motors' lag 0–50 ms, which
the controller does not model (``actuation: rotors``, python mode). Per row: the status and the camera
position error (max, RMS) and attitude error (max, RMS). Timing-free.

Run: ``python benchmarks/mismatch_table.py [--workers N]`` (default 2 processes).
"""

from pathlib import Path

from table_rows import print_table, simulated

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = (SCENARIOS / "loop_feasible.yaml", SCENARIOS / "manoeuvres" / "level_turn.yaml")
IDEAL = "actuation: ideal, drag: none"
ROTOR_DRAG = "actuation: ideal, drag: rotor"
CONDITIONS = (
    ("nominal", "fast", f"{{{IDEAL}}}"),
    ("mass ×0.9", "fast", f"{{{IDEAL}, plant_mismatch: {{mass_scale: 0.9}}}}"),
    ("mass ×1.1", "fast", f"{{{IDEAL}, plant_mismatch: {{mass_scale: 1.1}}}}"),
    ("inertia ×0.8", "fast", f"{{{IDEAL}, plant_mismatch: {{inertia_scale: [0.8, 0.8, 0.8]}}}}"),
    ("inertia ×1.2", "fast", f"{{{IDEAL}, plant_mismatch: {{inertia_scale: [1.2, 1.2, 1.2]}}}}"),
    ("rotor drag, nominal", "fast", f"{{{ROTOR_DRAG}}}"),
    ("rotor drag ×0.5", "fast", f"{{{ROTOR_DRAG}, plant_mismatch: {{drag_scale: 0.5}}}}"),
    ("rotor drag ×1.5", "fast", f"{{{ROTOR_DRAG}, plant_mismatch: {{drag_scale: 1.5}}}}"),
    ("motor lag 0 ms", "python", "{actuation: rotors, drag: none, motor_time_constant_s: 0.0}"),
    ("motor lag 25 ms", "python", "{actuation: rotors, drag: none, motor_time_constant_s: 0.025}"),
    ("motor lag 50 ms", "python", "{actuation: rotors, drag: none, motor_time_constant_s: 0.05}"),
)


def _row(job: tuple) -> str:
    path, (label, mode, multicopter) = job
    overrides = [f"simulation_mode: {mode}", f"multicopter: {multicopter}"]
    result, status = simulated(path, overrides)
    m = result.metrics
    return (f"| `{path.stem}` | {label} | {mode} | {status} | {m['camera_position_error_max_m']:.2e} | "
            f"{m['camera_position_error_rms_m']:.2e} | {m['camera_attitude_error_max_deg']:.2e} | "
            f"{m['camera_attitude_error_rms_deg']:.2e} |")


def main() -> None:
    print_table(__doc__.split("\n")[0], [
        "| scenario | plant against model | mode | status | position error max (m) | RMS (m) | "
        "attitude error max (deg) | RMS (deg) |",
        "|---|---|---|---|---|---|---|---|"], _row, [(path, condition) for path in CASES for condition in CONDITIONS])


if __name__ == "__main__":
    main()
