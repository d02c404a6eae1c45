"""The search for a loop the Alta X can fly: ``fwemu check`` over the loop's entry and pull.

The shipped loop (``scenarios/loop.yaml``) with two variables searched:

- the entry speed, through ``aircraft.trim_elevator_rad`` (the aircraft trimmed level at that elevator);
- the elevator step ``pilot[0].elevator_rad`` (the pull), with the loop's 2000 N of thrust.

For each pair the aircraft is flown alone until its pitch has turned 360° (a loop; none within 30 s: "no
loop"), and ``fwemu check`` runs over that time plus 0.5 s, with the scenario's drag (``--drag``, default
``none``, the paper's model). Each row gives the entry speed, the loop's time, its peak load factor
``max |a_C + g e3|/g`` at the camera (the drag-free thrust-to-weight), the required T/W with that drag, the
speed range, the limits violated and the smallest margin as a fraction of its limit's span. The last line
names the feasible loop (with at least ``--margin`` of every span to spare) with the highest peak load
factor, or says there is none.

Run: ``python benchmarks/feasible_loop_search.py [--aircraft FILE] [--drag none|rotor|rotor_and_body]
[--thrust N] [--trim a,b] [--elevator a,b] [--margin FRACTION]`` (~2 min for the default grid). ``docs/feasibility.md`` has the
Edge 540's grid, and the Aerosonde's (``--aircraft fwemu_drake/data/aerosonde.yaml --thrust 20 --trim
0.0,-0.02,-0.03,-0.04 --elevator=-0.45,-0.48,-0.5,-0.52``).
"""

import argparse
from pathlib import Path

import numpy as np

from fwemu_drake.layouts import REF_ACCELERATION
from fwemu_drake.models.camera_reference import FastCameraReference
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.check import check_report
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.scenario import load_scenario, resolve

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
TRIM_ELEVATORS_RAD = (-0.02, -0.05, -0.1, -0.2)
ELEVATOR_STEPS_RAD = (-0.15, -0.2, -0.25, -0.3, -0.4, -0.5)
SEARCH_TIME_S = 30.0


THRUST_N = 2000.0
"""The loop's thrust step (N): the shipped loop's (``--thrust`` changes it)."""
AIRCRAFT_FILE = ""
"""The aircraft's parameter file (``--aircraft``; empty: the Edge 540)."""


def _overrides(trim: float, elevator: float, duration: float, drag: str) -> list[str]:
    aircraft = f"params_file: '{AIRCRAFT_FILE}', " if AIRCRAFT_FILE else ""
    return [f"duration_s: {duration}", f"aircraft: {{{aircraft}trim_elevator_rad: {trim}}}",
            f"pilot: [{{time_s: 0.0, elevator_rad: {elevator}, thrust_N: {THRUST_N}}}]", f"multicopter: {{drag: {drag}}}"]


def loop_time_s(trim: float, elevator: float, drag: str) -> float | None:
    """When the aircraft's pitch has turned 360° (s), or None."""
    resolved = resolve(load_scenario(LOOP, overrides=_overrides(trim, elevator, SEARCH_TIME_S, drag)))
    times = np.arange(0.0, SEARCH_TIME_S, 0.01)
    try:
        states = fly_aircraft(resolved, times)
    except SimulationStopped:
        return None
    R = rotation_matrix_from_quaternion(states[3:7])
    turned = np.abs(np.unwrap(np.arctan2(R[2, 0], R[0, 0])) - np.arctan2(R[2, 0, 0], R[0, 0, 0]))
    done = np.nonzero(turned >= 2.0 * np.pi)[0]
    return float(times[done[0]]) if len(done) else None


def evaluate(trim: float, elevator: float, drag: str) -> dict:
    """One row of the search."""
    row = {"trim_elevator_rad": trim, "elevator_rad": elevator}
    loop_s = loop_time_s(trim, elevator, drag)
    if loop_s is None:
        return {**row, "loop_s": None}
    resolved = resolve(load_scenario(LOOP, overrides=_overrides(trim, elevator, round(loop_s + 0.5, 2), drag)))
    report = check_report(resolved)
    limits = {entry["limit"]: entry for entry in report["limits"]}
    times = np.arange(0.0, resolved.scenario.duration_s + 1e-9, 0.01)
    states = fly_aircraft(resolved, times)
    references, _, _ = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m
                                           ).taylor_data(states, resolved.pilot.values(times), resolved.wind_W)
    g = resolved.multicopter.gravity_m_s2
    load = np.linalg.norm(references[REF_ACCELERATION] + np.array([[0.0], [0.0], [g]]), axis=0) / g
    return {**row, "loop_s": loop_s, "entry_speed_m_s": resolved.trim.speed_m_s, "load_factor_max": float(load.max()),
            "thrust_to_weight_max": limits["thrust_to_weight"]["required_max"],
            "speed_m_s": (limits["speed"]["required_min"], limits["speed"]["required_max"]),
            "violated": [name for name, entry in limits.items() if entry["first_violation_s"] is not None],
            "margin": min((entry["relative_margin"], name) for name, entry in limits.items()
                          if entry["relative_margin"] is not None)}


def main() -> None:
    global THRUST_N, AIRCRAFT_FILE
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drag", default="none", choices=("none", "rotor", "rotor_and_body"))
    parser.add_argument("--thrust", type=float, default=THRUST_N, help="the loop's thrust step (N)")
    parser.add_argument("--aircraft", default="", help="the aircraft's parameter file (default: the Edge 540)")
    parser.add_argument("--trim", default=",".join(map(str, TRIM_ELEVATORS_RAD)), help="trim elevators (rad), comma-separated")
    parser.add_argument("--elevator", default=",".join(map(str, ELEVATOR_STEPS_RAD)), help="elevator steps (rad)")
    parser.add_argument("--margin", type=float, default=0.0,
                        help="the smallest margin, as a fraction of each limit's span, a feasible loop keeps")
    args = parser.parse_args()
    THRUST_N, drag = args.thrust, args.drag
    AIRCRAFT_FILE = str(Path(args.aircraft).resolve()) if args.aircraft else ""
    trims = [float(v) for v in args.trim.split(",")]
    elevators = [float(v) for v in args.elevator.split(",")]
    print(f"| trim δe (rad) | entry (m/s) | δe step (rad) | loop (s) | peak load factor | T/W with drag {drag} "
          "| speed (m/s) | violated | smallest margin |")
    print("|---|---|---|---|---|---|---|---|---|")
    feasible = []
    for trim in trims:
        for elevator in elevators:
            row = evaluate(trim, elevator, drag)
            if row["loop_s"] is None:
                print(f"| {trim} | | {elevator} | no loop in {SEARCH_TIME_S:.0f} s | | | | | |", flush=True)
                continue
            low, high = row["speed_m_s"]
            print(f"| {trim} | {row['entry_speed_m_s']:.1f} | {elevator} | {row['loop_s']:.1f} | "
                  f"{row['load_factor_max']:.2f} | {row['thrust_to_weight_max']:.2f} | {low:.1f}–{high:.1f} | "
                  f"{', '.join(row['violated']) or 'none'} | {row['margin'][0]:.3f} ({row['margin'][1]}) |",
                  flush=True)
            if not row["violated"] and row["margin"][0] >= args.margin:
                feasible.append(row)
    if feasible:
        best = max(feasible, key=lambda r: r["load_factor_max"])
        print(f"feasible loop with the highest peak load factor: trim δe {best['trim_elevator_rad']} rad, "
              f"δe step {best['elevator_rad']} rad, n = {best['load_factor_max']:.2f}, smallest margin "
              f"{best['margin'][0]:.3f} ({best['margin'][1]})")
    else:
        print(f"feasible loops with a margin of {args.margin:g} of every limit's span: none")


if __name__ == "__main__":
    main()
