"""The two processes on loopback against the single-process sampled run (docs/flight_software.md).

For each scenario: ``fwemu vehicle`` in a process of its own, the flight software here
(:func:`~fwemu_drake.run.serve.serve` over :class:`~fwemu_drake.run.mavlink_link.MavlinkVehicleLink`), both
against the wall clock; then the same scenario as one sampled simulation in python mode. One row each: the
camera position error of the vehicle's true states against the software's reference at every logged tick, the
same error of the states as the software received them (single precision), the single-process run's and the
ratio, the same two processes' ticks in lockstep in one process with every state and command rounded as the
wire rounds them (``SimulatedVehicleLink(wire=True)``: the wire's precision without its timing) and the ratio,
and the link's counters (late and clipped commands, refused states, missed deadlines).

Run: ``python benchmarks/mavlink_pair.py [--scenario FILE …] [--set YAML …] [--rate 250] [--latency-ms 5]
[--mode fast] [--port 14590]``.
"""

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from fwemu_drake.layouts import CAMERA_POSITION, REF_POSITION
from fwemu_drake.models.multicopter import camera_pose
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.mavlink_link import MavlinkVehicleLink
from fwemu_drake.run.serve import ServeOptions, SimulatedVehicleLink, serve
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

ROOT = Path(__file__).resolve().parents[1]


def _truth_error(result, vehicle_csv: Path) -> float:
    truth = np.loadtxt(vehicle_csv, delimiter=",", skiprows=1, ndmin=2)
    rows = {round(t, 6): k for k, t in enumerate(truth[:, 0])}
    r = result.resolved
    errors = [np.linalg.norm(camera_pose(truth[rows[round(t, 6)], 1:16], r.plant_camera_lever_arm_m,
                                         r.camera_offset_C)[CAMERA_POSITION] - result.log["reference"][REF_POSITION, j])
              for j, t in enumerate(result.log.t) if round(t, 6) in rows]
    return max(errors)


def _pair(scenario: Path, overrides: list[str], mode: str, port: int) -> tuple:
    fwemu = shutil.which("fwemu") or sys.executable
    prefix = [fwemu] if fwemu != sys.executable else [sys.executable, "-m", "fwemu_drake.cli"]
    with tempfile.TemporaryDirectory() as folder:
        arguments = [*prefix, "vehicle", str(scenario), "--mavlink", f"udpin:127.0.0.1:{port}", "--out",
                     f"{folder}/vehicle", "--quiet"]
        for override in (*overrides, f"simulation_mode: {mode}"):
            arguments += ["--set", override]
        vehicle = subprocess.Popen(arguments, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        resolved = resolve(load_scenario(scenario, overrides=[*overrides, f"simulation_mode: {mode}"]))
        try:
            result = serve(resolved, MavlinkVehicleLink(resolved, f"udpout:127.0.0.1:{port}"), ServeOptions())
        except SimulationStopped as stopped:
            result = stopped.result
        vehicle.wait(timeout=120)
        vehicle_json = Path(folder) / "vehicle" / "vehicle.json"
        late = __import__("json").loads(vehicle_json.read_text())["late_commands"] if vehicle_json.exists() else None
        return result, _truth_error(result, Path(folder) / "vehicle" / "vehicle_trajectory.csv"), late


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=[str(ROOT / "scenarios/manoeuvres/aerosonde_level_turn.yaml")])
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--rate", type=float, default=250.0)
    parser.add_argument("--latency-ms", type=float, default=5.0)
    parser.add_argument("--mode", default="fast", choices=["fast", "python"])
    parser.add_argument("--port", type=int, default=14590)
    args = parser.parse_args()
    sampled = f"controller: {{rate_hz: {args.rate}, latency_s: {args.latency_ms / 1e3}}}"
    print(f"{args.rate:g} Hz, {args.latency_ms:g} ms, the software in {args.mode} mode, the vehicle in its own process\n")
    print("| scenario | pair, true states (m) | pair, states received (m) | one process (m) | ratio | one process, "
          "the wire's rounding (m) | ratio | late commands | clipped commands | refused states | missed deadlines "
          "| status |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for k, scenario in enumerate(map(Path, args.scenario)):
        overrides = [sampled, *args.set]
        result, truth, late = _pair(scenario, overrides, args.mode, args.port + k)
        try:
            single = simulate(load_scenario(scenario, overrides=[*overrides, "simulation_mode: python"])).metrics
        except SimulationStopped as stopped:
            single = stopped.result.metrics
        resolved = resolve(load_scenario(scenario, overrides=[*overrides, f"simulation_mode: {args.mode}"]))
        try:
            rounded = serve(resolved, SimulatedVehicleLink(resolved, wire=True), ServeOptions(pace=False))
        except SimulationStopped as stopped:
            rounded = stopped.result
        rounded_error = rounded.log.camera_position_error_m().max()
        m, rt = result.metrics, result.metrics["realtime"]
        link = rt["link"]
        one = single["camera_position_error_max_m"]
        print(f"| {scenario.stem} | {truth:.3g} | {m['camera_position_error_max_m']:.3g} | {one:.3g} | "
              f"{truth / one:.2f} | {rounded_error:.3g} | {truth / rounded_error:.2f} | {late} | "
              f"{link['commands_clipped_to_the_rotors']} | {sum(link['rejected'].values())} | "
              f"{rt['missed_deadlines']} | {m['status']} |", flush=True)


if __name__ == "__main__":
    main()
