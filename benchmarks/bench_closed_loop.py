"""Closed-loop benchmark: python mode against fast mode, measured side by side in one run.

Plain Python, no timing asserts (the machines are shared; compare the ratios of
one run). Prints, for the `loop` scenario: the real-time factor of each mode
(the fastest of five whole runs each, the modes interleaved; reference
building included in fast mode) and their ratio; the cost of one controller and one reference-extractor
evaluation; how far the two modes drift apart (with the scenario's RK3, and
with RK5 in both); and a sweep of N loop emulations with random initial
offsets, serial and then parallel on all cores in multiprocessing workers
(python mode through Drake's RandomSimulation; fast mode restarting one
simulator per worker). The last line is the
summary ``rtf_python=… rtf_fast=… speedup=…``.

With ``--integrators`` it also weighs other integrator settings of the loop
against the modes' agreement (each mode's real-time factor and their gap).

Run: ``python benchmarks/bench_closed_loop.py [--sweep N] [--integrators]``.
"""

import argparse
import multiprocessing
import os
import platform
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, RandomSimulation, Simulator

from fwemu_drake.layouts import (
    CAMERA_POSITION,
    FAST_MULTICOPTER_OUTPUT_SIZE,
    FAST_MULTICOPTER_ROTATION,
    LAW_OUTPUT_INTERMEDIATES,
    EXTENDED_COMPENSATOR,
    EXTENDED_MULTICOPTER,
    EXTENDED_STATE_SIZE,
    DFL_INTERMEDIATES_SIZE,
    REF_POSITION,
)
from fwemu_drake.models.camera_reference import camera_reference
from fwemu_drake.models.dfl import dfl_outputs
from fwemu_drake.run.diagram import build_emulation_diagram
from fwemu_drake.run.fast import (
    advance_fast,
    build_fast_diagram,
    build_reference_polynomials,
    fast_simulator,
    restart_fast_run,
)
from fwemu_drake.run.fast.compiled import quiet_symbolic, stateless_system, expression_variables
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
WALL_RUNS = 5
"""Runs of each mode, interleaved (python, fast, python, …); each mode's fastest gives its wall time
and real-time factor."""


def _per_call_us(fn, repeats: int = 2000, rounds: int = 5) -> float:
    """µs per call of ``fn``: the best of ``rounds`` rounds (the least disturbed by other load)."""
    fn()
    best = float("inf")
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - start) / repeats * 1e6)
    return best


def controller_costs() -> dict:
    """µs per evaluation: python controller, fast (compiled) controller (law + input map), both extractors."""
    resolved = resolve(load_scenario(LOOP))
    emulation = build_emulation_diagram(resolved)
    context = emulation.diagram.CreateDefaultContext()
    controller, extractor = emulation.controller, emulation.reference_extractor
    controller_context = controller.GetMyContextFromRoot(context)
    extractor_context = extractor.GetMyContextFromRoot(context)
    state_context = emulation.multicopter.GetMyMutableContextFromRoot(context)
    x_M = state_context.get_continuous_state_vector().CopyToVector()

    def python_controller():  # a state change invalidates the controller, not the reference
        state_context.SetContinuousState(x_M)
        controller.get_torque_output_port().Eval(controller_context)

    aircraft_context = emulation.fixed_wing.GetMyMutableContextFromRoot(context)
    x_A = aircraft_context.get_continuous_state_vector().CopyToVector()

    def python_extractor():
        aircraft_context.SetContinuousState(x_A)
        extractor.get_reference_output_port().Eval(extractor_context)

    u_A = resolved.pilot_input_at(0.0)

    def generic_extractor():
        camera_reference(x_A, u_A, resolved.wind_W, resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m)

    fast = build_fast_diagram(resolved)
    fast_context = fast.diagram.CreateDefaultContext()
    x_hat = np.concatenate([x_M, emulation.compensator.GetMyContextFromRoot(context).get_continuous_state_vector()
                            .CopyToVector()])
    fast_state = fast.multicopter.GetMyMutableContextFromRoot(fast_context)
    fast_state.SetContinuousState(x_hat)
    fast_law_context = fast.controller.GetMyContextFromRoot(fast_context)

    def fast_law():  # the state's output (R_WM) and the law's stage, as in the loop
        fast_state.SetContinuousState(x_hat)
        fast.controller.get_output_port().Eval(fast_law_context)

    # The input map û = α + β v is fused into the extended multicopter's dynamics in the loop; timed here
    # as a compiled system of its own (an upper bound of its share).
    input_map = _input_map_system(resolved)
    input_map_context = input_map.CreateDefaultContext()
    law = fast.controller.get_output_port().Eval(fast_law_context)
    R_WM = fast.multicopter.get_output_port().Eval(fast.multicopter.GetMyContextFromRoot(fast_context))[
        FAST_MULTICOPTER_ROTATION]
    input_map.get_input_port().FixValue(input_map_context, np.concatenate([x_hat, R_WM, law[LAW_OUTPUT_INTERMEDIATES]]))
    dummy = input_map_context.get_continuous_state_vector().CopyToVector()

    def fast_input_map():
        input_map_context.SetContinuousState(dummy)
        input_map.get_output_port().Eval(input_map_context)

    def state_write_only():  # the cost of the invalidation itself, subtracted below
        fast_state.SetContinuousState(x_hat)

    overhead = _per_call_us(state_write_only)
    law_us, input_map_us = _per_call_us(fast_law) - overhead, _per_call_us(fast_input_map) - overhead
    return {
        "controller_python_us": _per_call_us(python_controller) - overhead,
        "controller_fast_us": law_us + input_map_us,
        "controller_fast_law_us": law_us,
        "controller_fast_input_map_us": input_map_us,
        "extractor_python_us": _per_call_us(python_extractor) - overhead,
        "extractor_generic_jets_us": _per_call_us(generic_extractor, 300, 2),
    }


def _input_map_system(resolved):
    """The law's input map ``û = dfl_outputs(x_M, χ, R_WM, v …)`` as a stateless compiled system
    (input ``[x_M, χ, R_WM, law output]``, 35), for timing only."""
    inputs, e = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE + DFL_INTERMEDIATES_SIZE, "in")
    extended = e[:EXTENDED_STATE_SIZE]
    x_M, chi = extended[EXTENDED_MULTICOPTER], extended[EXTENDED_COMPENSATOR]
    R_WM, law = e[FAST_MULTICOPTER_ROTATION], e[FAST_MULTICOPTER_OUTPUT_SIZE:]
    with quiet_symbolic():
        return stateless_system(inputs, dfl_outputs(x_M, chi, R_WM, law, resolved.multicopter)[0])


def both_modes() -> dict:
    """Full `loop` in each mode (fast includes building its reference); their largest camera gap, with the
    scenario's RK3 and with RK5 in both."""
    def cold(scenario):  # each run resolves its scenario (files, trim, start), as a fresh `fwemu run` does
        return simulate(scenario)

    # The modes' runs interleaved, so that both meet the shared machine in the same states; each mode's
    # fastest run (the least disturbed by other load) gives its wall time and real-time factor.
    python_scenario, fast_scenario = load_scenario(LOOP), load_scenario(LOOP, overrides=["simulation_mode: fast"])
    pythons, fasts = [], []
    for _ in range(WALL_RUNS):
        pythons.append(cold(python_scenario))
        fasts.append(cold(fast_scenario))
    python, fast = (min(runs, key=lambda result: result.metrics["wall_time_s"]) for runs in (pythons, fasts))
    gap = np.abs(python.log["camera_pose"][CAMERA_POSITION] - fast.log["camera_pose"][CAMERA_POSITION]).max()
    # The same comparison with an accurate integrator in both modes: what is left is the implementations'.
    accurate = ["simulator_config: {integration_scheme: runge_kutta5, use_error_control: false, max_step_size: 0.01}"]
    python5 = simulate(load_scenario(LOOP, overrides=accurate))
    fast5 = simulate(load_scenario(LOOP, overrides=accurate + ["simulation_mode: fast"]))
    gap5 = np.abs(python5.log["camera_pose"][CAMERA_POSITION] - fast5.log["camera_pose"][CAMERA_POSITION]).max()
    return {
        "rtf_python": python.metrics["realtime_factor"], "rtf_fast": fast.metrics["realtime_factor"],
        "wall_python_s": python.metrics["wall_time_s"], "wall_fast_s": fast.metrics["wall_time_s"],
        "reference_build_s": fast.metrics["reference_build_time_s"],
        "error_python_m": python.metrics["camera_position_error_max_m"],
        "error_fast_m": fast.metrics["camera_position_error_max_m"],
        "mode_gap_m": float(gap),
        "mode_gap_rk5_both_m": float(gap5),
    }


INTEGRATOR_SETTINGS = {
    "rk3_5ms (the loop's)": ["simulator_config: {integration_scheme: runge_kutta3, use_error_control: false, "
                              "max_step_size: 0.005}"],
    "rk3_10ms": ["simulator_config: {integration_scheme: runge_kutta3, use_error_control: false, max_step_size: 0.01}"],
    "rk5_10ms": ["simulator_config: {integration_scheme: runge_kutta5, use_error_control: false, max_step_size: 0.01}"],
}
"""Integrator settings of the loop weighed against the modes' agreement (``--integrators``)."""


def integrator_study() -> list[tuple[str, float, float, float]]:
    """For each of INTEGRATOR_SETTINGS: ``(name, rtf_python, rtf_fast, gap_m)``, each mode's faster of two
    runs, and the largest camera position gap between the modes."""
    rows = []
    for name, overrides in INTEGRATOR_SETTINGS.items():
        def fastest(extra):
            runs = [simulate(load_scenario(LOOP, overrides=overrides + extra)) for _ in range(2)]
            return min(runs, key=lambda result: result.metrics["wall_time_s"])

        python, fast = fastest([]), fastest(["simulation_mode: fast"])
        gap = float(np.abs(python.log["camera_pose"][CAMERA_POSITION] - fast.log["camera_pose"][CAMERA_POSITION]).max())
        rows.append((name, python.metrics["realtime_factor"], fast.metrics["realtime_factor"], gap))
    return rows


_WORKER: dict = {}


def _offset(generator) -> list[float]:
    """A random initial offset, uniform in ±0.5 m per axis, from Drake's RandomGenerator."""
    return [float(generator()) / 2**32 - 0.5 for _ in range(3)]


def _python_emulation(seed: int) -> float:
    """One python-mode loop emulation from a random offset by Drake's RandomSimulation.

    The blocks' default states are the start on the reference, so the
    ``SetRandomContext`` that RandomSimulation applies keeps it. Returns the
    final camera position error (m).
    """
    built = {}

    def make_simulator(generator):
        scenario = load_scenario(LOOP, overrides=[f"multicopter: {{initial_position_offset_m: {_offset(generator)}}}"])
        built["emulation"] = build_emulation_diagram(scenario)
        simulator = Simulator(built["emulation"].diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        return simulator

    def output(system, context):
        emulation = built["emulation"]
        camera = emulation.multicopter.get_camera_pose_output_port().Eval(
            emulation.multicopter.GetMyContextFromRoot(context))
        target = emulation.reference_extractor.get_reference_output_port().Eval(
            emulation.reference_extractor.GetMyContextFromRoot(context))
        return float(np.linalg.norm(camera[CAMERA_POSITION] - target[REF_POSITION]))

    return RandomSimulation(make_simulator, output, 12.0, RandomGenerator(seed))


def _fast_worker_init() -> None:
    """Each worker builds the loop's reference polynomials and its fast simulator once, for all its runs."""
    resolved = resolve(load_scenario(LOOP, overrides=["simulation_mode: fast"]))
    _WORKER["resolved"] = resolved
    _WORKER["simulator"], _WORKER["emulation"] = fast_simulator(resolved, build_reference_polynomials(resolved))


def _fast_emulation(seed: int) -> float:
    """One fast-mode loop emulation from a random offset, on the worker's simulator.

    Not through RandomSimulation: Drake's SymbolicVectorSystem has no default
    state, so RandomSimulation's SetRandomContext would zero its start. Same
    offsets as the python sweep (same generator and seed); only the start
    changes between runs (``restart_fast_run``), so nothing is rebuilt.
    """
    if "simulator" not in _WORKER:
        _fast_worker_init()
    simulator, emulation = _WORKER["simulator"], _WORKER["emulation"]
    restart_fast_run(simulator, emulation, _WORKER["resolved"].with_initial_offset(_offset(RandomGenerator(seed))))
    advance_fast(simulator, emulation, 12.0)
    x_M = emulation.multicopter.GetMyContextFromRoot(simulator.get_context()).get_continuous_state_vector()
    p_M = x_M.CopyToVector()[CAMERA_POSITION]  # t_G = 0 in the loop: the camera is at p_M
    return float(np.linalg.norm(p_M - emulation.polynomials.values.values(12.0)[REF_POSITION, 0]))


def sweep(runs: int, worker, initializer=None) -> dict:
    """Runs per minute of ``runs`` loop emulations, serial and then on all cores."""
    start = time.perf_counter()
    if initializer:
        initializer()
    serial = [worker(seed) for seed in range(runs)]
    serial_s = time.perf_counter() - start
    cores = os.cpu_count() or 1
    start = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(cores, initializer=initializer) as pool:
        parallel = pool.map(worker, range(runs))
    parallel_s = time.perf_counter() - start
    assert np.allclose(serial, parallel, rtol=1e-9, atol=1e-12), "serial and parallel runs differ"
    return {"serial_runs_per_min": 60 * runs / serial_s, "parallel_runs_per_min": 60 * runs / parallel_s,
            "max_final_error_m": float(max(serial))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=int, default=32, help="emulations in the sweep (0: skip)")
    parser.add_argument("--integrators", action="store_true",
                        help="also weigh other integrator settings against the modes' agreement")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    costs = controller_costs()
    for key, value in costs.items():
        print(f"{key:28s} {value:9.1f}")
    modes = both_modes()
    for key, value in modes.items():
        print(f"{key:28s} {value:9.3g}")
    if args.sweep:
        print(f"sweep: {args.sweep} loop emulations, offsets uniform in ±0.5 m, {os.cpu_count()} cores")
        for mode, worker, initializer in (("python", _python_emulation, None),
                                          ("fast", _fast_emulation, _fast_worker_init)):
            for key, value in sweep(args.sweep, worker, initializer).items():
                print(f"  {mode:6s} {key:26s} {value:9.4g}")
    if args.integrators:
        print("integrator settings: rtf_python, rtf_fast, speedup, mode gap (m)")
        for name, rtf_python, rtf_fast, gap in integrator_study():
            print(f"  {name:28s} {rtf_python:6.2f} {rtf_fast:7.1f} {rtf_fast / rtf_python:6.2f} {gap:9.3g}")
    print(f"rtf_python={modes['rtf_python']:.2f} rtf_fast={modes['rtf_fast']:.2f} "
          f"speedup={modes['rtf_fast'] / modes['rtf_python']:.2f}")


if __name__ == "__main__":
    main()
