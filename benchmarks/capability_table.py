"""The capability table for docs/manoeuvres.md: every scenario in scenarios/manoeuvres, in python mode, with
the two-axis and the three-axis gimbal, with the gimbal's pivot at the centre of mass (t_G = 0) and at
t_G = [0.1, 0, −0.15] m, compensated by the causal feedforward target (``feedforward``, what a live pilot
gets) and by the stable inversion over the schedule (``preview``, the default, non-causal: it reads the whole
schedule in advance).

Prints a Markdown table: per manoeuvre, gimbal and lever arm, the status (completed, or the stop's reason
and time), the camera position and attitude errors (max), the lever arm's κ (max) and error bound (max)
with whether the error stayed within it at every sample and its largest value where κ ≤ 0.3,
the thrust-to-weight range, the gimbal's joint ranges, the smallest margin to the lock (90° − max |φ_G|),
and the largest tilt and body rate. Timing-free: the numbers do not depend on the machine.

Run: ``python benchmarks/capability_table.py [--workers N]`` (default 2 processes; the rows come in order).
"""

from pathlib import Path

from fwemu_drake.layouts import LEVER_ARM_KAPPA
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario
from table_rows import print_table

MANOEUVRES = Path(__file__).resolve().parents[1] / "scenarios" / "manoeuvres"
CONFIGURATIONS = (([0.0, 0.0, 0.0], "preview"), ([0.1, 0.0, -0.15], "feedforward"), ([0.1, 0.0, -0.15], "preview"))
"""The gimbal pivot's offsets from the centre of mass (m, body) and their compensations compared: the causal
feedforward first, which is what a live pilot gets, then the non-causal preview (with no lever arm there is
nothing to compensate)."""
CAUSALITY = {"feedforward": "causal", "preview": "non-causal"}


def run(path: Path, gimbal: str, lever: list[float], compensation: str) -> tuple[str, dict]:
    """``(status, metrics)`` of the scenario with ``gimbal``, the pivot at ``lever`` and the lever arm's
    ``compensation``; with a lever arm the metrics gain ``error_where_kappa_small_max_m``, the largest camera
    position error where κ ≤ 0.3."""
    overrides = ["simulation_mode: python", f"multicopter: {{gimbal: {gimbal}, camera_lever_arm_m: {lever}, "
                 f"lever_arm_compensation: {compensation}}}"]
    try:
        result, status = simulate(load_scenario(path, overrides=overrides)), "completed"
    except SimulationStopped as stop:
        reason = str(stop).split(" reached ")[0].split(" fell to ")[0]
        result, status = stop.result, f"stopped at {stop.time_s:.3f} s: {reason}"
    metrics = dict(result.metrics)
    if "lever_arm_error" in result.log.signals:
        small = result.log["lever_arm_error"][LEVER_ARM_KAPPA] <= 0.3
        error = result.log.camera_position_error_m()
        metrics["error_where_kappa_small_max_m"] = float(error[small].max()) if small.any() else 0.0
    return status, metrics


def _range(values: list[float] | None) -> str:
    return f"{values[0]:.0f}…{values[1]:.0f}" if values else "—"


def row(name: str, gimbal: str, lever: list[float], compensation: str, status: str, m: dict) -> str:
    """One table row."""
    lever_text = ("0" if not any(lever) else
                  f"[{', '.join(f'{v:g}' for v in lever)}] {compensation} ({CAUSALITY[compensation]})")
    kappa = f"{m['lever_arm_kappa_max']:.3f}" if "lever_arm_kappa_max" in m else "—"
    bound = m.get("lever_arm_error_bound_max_m")
    bound_text = "—" if "lever_arm_kappa_max" not in m else ("∞" if bound is None else f"{bound:.1e}")
    if "lever_arm_kappa_max" in m:
        bound_text += (f" ({'within' if m['lever_arm_error_within_bound'] else 'EXCEEDED'}; "
                       f"κ ≤ 0.3: {m['error_where_kappa_small_max_m']:.1e})")
    joints = f"{_range(m['gimbal_roll_range_deg'])} / {_range(m['gimbal_pitch_range_deg'])}"
    if gimbal == "three_axis":
        joints += f" / {_range(m.get('gimbal_camera_roll_range_deg'))}"
    return (f"| `{name}` | {gimbal.replace('_', '-')} | {lever_text} | {status} | "
            f"{m['camera_position_error_max_m']:.1e} | {m['camera_attitude_error_max_deg']:.1e} | {kappa} | "
            f"{bound_text} | {m['thrust_to_weight_min']:.2f}–{m['thrust_to_weight_max']:.2f} | {joints} | "
            f"{m['gimbal_lock_margin_min_deg']:.1f} | {m['multicopter_tilt_max_deg']:.0f} | "
            f"{m['multicopter_body_rate_max_deg_s']:.0f} |")


def _row_of(job: tuple) -> str:
    path, gimbal, lever, compensation = job
    return row(path.stem, gimbal, lever, compensation, *run(path, gimbal, lever, compensation))


def main() -> None:
    jobs = [(path, gimbal, lever, compensation) for path in sorted(MANOEUVRES.glob("*.yaml"))
            for gimbal in ("two_axis", "three_axis") for lever, compensation in CONFIGURATIONS]
    print_table(__doc__.split("\n")[0], [
        "| manoeuvre | gimbal | t_G (m), compensation | status | camera position error max (m) | attitude error max "
        "(deg) | κ max | error bound max (m) (error against it; error max where κ ≤ 0.3) | T/W | joints φ / θ (/ γ) "
        "(deg) | lock margin min (deg) | tilt max (deg) | body rate max (deg/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|"], _row_of, jobs)


if __name__ == "__main__":
    main()
