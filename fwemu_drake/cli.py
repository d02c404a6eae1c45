"""The ``fwemu`` command line: trim and fly the aircraft alone.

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


def build_parser() -> argparse.ArgumentParser:
    """Returns the argument parser of ``fwemu``."""
    parser = argparse.ArgumentParser(prog="fwemu", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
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
