"""The ``fwemu`` command line: run scenarios, trim and fly the aircraft alone.

This module owns argument parsing and the terminal output of the tool.
"""

import argparse
import sys

import numpy as np

from .params import ParameterError


def _cmd_trim(args: argparse.Namespace) -> int:
    from pydrake.systems.analysis import Simulator

    from .fixed_wing import FixedWingPlant, trim_level_flight
    from .params import load_fixed_wing_params

    params = load_fixed_wing_params(args.aircraft)
    trim = trim_level_flight(params, elevator_rad=args.elevator)
    print(f"trim ({params.name}, δe = {trim.elevator_rad:+.4f} rad): V = {trim.speed_m_s:.4f} m/s, "
          f"α = {trim.alpha_rad:.6f} rad, F = {trim.thrust_N:.3f} N")
    if args.duration > 0:
        plant = FixedWingPlant(params)
        context = plant.CreateDefaultContext()
        x0 = trim.state.copy()
        x0[2] = args.altitude
        context.SetContinuousState(x0)
        plant.get_control_input_port().FixValue(context, trim.control)
        simulator = Simulator(plant, context)
        simulator.get_mutable_integrator().set_target_accuracy(1e-10)
        simulator.AdvanceTo(args.duration)
        x = context.get_continuous_state_vector().CopyToVector()
        np.set_printoptions(precision=6, suppress=True)
        print(f"state after {args.duration:g} s of trimmed flight:")
        print(f"  p_WA = {x[0:3]} m\n  q_WA = {x[3:7]}\n  v_A  = {x[7:10]} m/s\n  ω_A  = {x[10:13]} rad/s")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .scenario import load_scenario
    from .simulation import SimulationStopped, run_scenario

    scenario = load_scenario(args.scenario, overrides=args.set)
    out_dir = Path(args.out) if args.out else Path("results") / scenario.name
    print(f"fwemu: running {scenario.name} ({scenario.duration_s:g} s simulated) into {out_dir}/", file=sys.stderr)
    try:
        result = run_scenario(scenario, out_dir, progress=not args.quiet, figures=not args.no_figures)
    except SimulationStopped as stopped:
        print(f"fwemu: {scenario.name} stopped: {stopped}", file=sys.stderr)
        if stopped.result is not None:
            print(f"fwemu: what was logged up to t = {stopped.time_s:.4f} s is in {out_dir}/", file=sys.stderr)
        return 3
    m = result.metrics
    print(f"{scenario.name}: camera error max {m['camera_position_error_max_m']:.3e} m, "
          f"{m['camera_attitude_error_max_deg']:.3e} deg; T/W {m['thrust_to_weight_min']:.2f}…"
          f"{m['thrust_to_weight_max']:.2f}; wall {m['wall_time_s']:.1f} s (real-time factor "
          f"{m['realtime_factor']:.2f}); wrote {out_dir}/")
    return 0


def _cmd_analyse(args: argparse.Namespace) -> int:
    import json

    from .analysis import analyse, format_report

    result = analyse(samples=args.samples, seed=args.seed)
    print(format_report(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
            f.write("\n")
        print(f"wrote {args.json}")
    checks = (result["extended_relative_degree"] == [4, 4, 4, 2, 1, 1], result["extended_decoupling_rank"] == 6,
              result["brunovsky_check_passed"], result["controllability_rank"] == 16)
    return 0 if all(checks) else 1


def _cmd_diagrams(args: argparse.Namespace) -> int:
    from .diagram import write_diagram_files

    for path in write_diagram_files(args.out):
        print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Returns the argument parser of ``fwemu``."""
    parser = argparse.ArgumentParser(prog="fwemu", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario; write metrics.json, trajectory.csv and figures")
    run.add_argument("scenario", help="scenario YAML file (see scenarios/)")
    run.add_argument("--out", default=None, help="output folder (default: results/<scenario name>/)")
    run.add_argument("--set", action="append", default=[], metavar="YAML",
                     help="YAML mapping merged over the scenario, e.g. "
                          "--set 'multicopter: {initial_position_offset_m: [1, 0, 0.5]}' (repeatable)")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.set_defaults(func=_cmd_run)
    analyse = sub.add_parser("analyse", help="relative degrees, decoupling, Brunovsky form, controllability")
    analyse.add_argument("--json", default=None, help="also write the results as JSON to this file")
    analyse.add_argument("--samples", type=int, default=50, help="random states for the rank checks")
    analyse.add_argument("--seed", type=int, default=0, help="random seed")
    analyse.set_defaults(func=_cmd_analyse)
    diagrams = sub.add_parser("diagrams", help="render the closed-loop Diagram (.dot, and .svg/.png with Graphviz)")
    diagrams.add_argument("--out", default="diagrams", help="output folder (default: diagrams/)")
    diagrams.set_defaults(func=_cmd_diagrams)
    trim = sub.add_parser("trim", help="trim the aircraft for an elevator and fly it")
    trim.add_argument("--elevator", type=float, default=-0.05, help="elevator δe (rad)")
    trim.add_argument("--duration", type=float, default=20.0, help="seconds to fly from trim (0: none)")
    trim.add_argument("--altitude", type=float, default=200.0, help="initial altitude (m)")
    trim.add_argument("--aircraft", default=None, help="aircraft parameter YAML (default: Edge 540)")
    trim.set_defaults(func=_cmd_trim)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs ``fwemu``; returns the process exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParameterError as e:
        print(f"fwemu: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
