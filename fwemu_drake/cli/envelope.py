"""``fwemu envelope``: the steady level turns a vehicle can emulate, drawn with the scenarios' paths.

This module owns the subcommand's arguments (each refused by name before any work) and its output folder:
``envelope.png`` and ``envelope.json`` (:func:`~fwemu_drake.run.envelope.compute_envelope`'s data).
"""

import argparse
import datetime
import json
import math
import sys
import uuid
from pathlib import Path

from ..strict_yaml import ParameterError
from .common import EXIT_OK

ENVELOPE_FILES = ("envelope.png", "envelope.json")
"""What ``fwemu envelope`` writes into its folder."""

PATH_FOLDERS = ("", "manoeuvres", "reachable")
"""The checkout's ``scenarios/`` folders whose scenarios are drawn as paths by default."""


def _numbers(text: str, argument: str) -> list[float]:
    """Comma-separated finite numbers, refused by argument name."""
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise ParameterError(f"argument {argument}: {text!r} is not a comma-separated list of numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ParameterError(f"argument {argument}: give finite numbers, got {text!r}")
    return values


def _speeds(text: str) -> list[float]:
    """``--speeds LOW:HIGH:STEP`` (m/s) as the speeds themselves."""
    parts = text.split(":")
    values = _numbers(",".join(parts), "--speeds") if len(parts) == 3 else []
    if len(values) != 3 or not 0.0 < values[0] < values[1] or values[2] <= 0.0:
        raise ParameterError(f"argument --speeds: give LOW:HIGH:STEP with 0 < LOW < HIGH and STEP > 0 (m/s), "
                             f"got {text!r}")
    low, high, step = values
    count = int(math.floor((high - low) / step + 1e-9)) + 1
    if count > 200:
        raise ParameterError(f"argument --speeds: {count} speeds; give at most 200")
    return [low + k * step for k in range(count)]


def _default_paths() -> list[Path]:
    """The checkout's scenarios (top level, the manoeuvres, the reachable library), or none outside one."""
    root = Path(__file__).resolve().parents[2] / "scenarios"
    return sorted(p for folder in PATH_FOLDERS if (root / folder).is_dir() for p in (root / folder).glob("*.yaml"))


def add_envelope_parser(sub) -> None:
    """``fwemu envelope`` 's parser."""
    envelope = sub.add_parser("envelope", help="the steady level turns a vehicle can emulate, in speed and load "
                                               "factor, with the scenarios' paths (envelope.png, envelope.json)")
    envelope.add_argument("vehicle", nargs="?", default="", help="vehicle YAML file (default: the packaged Alta X)")
    envelope.add_argument("--aircraft", default="", help="aircraft whose steady turns are flown (default: the "
                                                         "packaged Skywalker X8)")
    envelope.add_argument("--drag", default="rotor_and_body",
                          help="the vehicle's drag model (default rotor_and_body; 'file': the vehicle file's own)")
    envelope.add_argument("--winds", default="0,5,10", help="steady wind speeds (m/s, comma-separated; default "
                                                            "0,5,10), each from every heading")
    envelope.add_argument("--speeds", default="6:36:2", help="LOW:HIGH:STEP airspeeds (m/s; default 6:36:2)")
    envelope.add_argument("--climb", type=float, default=0.0, help="the turns' flight-path angle (deg; default 0)")
    envelope.add_argument("--paths", nargs="*", default=None, metavar="SCENARIO",
                          help="scenarios drawn as paths (default: the checkout's scenarios/, manoeuvres/ and "
                               "reachable/; none given: no paths)")
    envelope.add_argument("--out", default="results/envelope", help="output folder (default: results/envelope/)")
    envelope.set_defaults(func=_cmd_envelope)


def _cmd_envelope(args: argparse.Namespace) -> int:
    from ..run.folders import RunFolder

    winds = _numbers(args.winds, "--winds")
    if any(w < 0.0 for w in winds):
        raise ParameterError(f"argument --winds: wind speeds are non-negative, got {args.winds!r}")
    speeds = _speeds(args.speeds)
    if not (math.isfinite(args.climb) and abs(args.climb) <= 45.0):
        raise ParameterError(f"argument --climb: must lie within ±45°, got {args.climb}")
    paths = _default_paths() if args.paths is None else [Path(p) for p in args.paths]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ParameterError(f"argument --paths: {missing[0]} is not a file")
    with RunFolder(Path(args.out)) as folder:
        import matplotlib

        matplotlib.use("Agg")  # this process only draws files
        from ..run.envelope import compute_envelope, envelope_scenario, manoeuvre_path
        from ..scenario import load_scenario, resolve
        from ..viz.envelope_figure import write_envelope_figure

        started = datetime.datetime.now(datetime.timezone.utc)
        resolved = envelope_scenario(args.vehicle, args.aircraft, None if args.drag == "file" else args.drag)
        scenarios = [resolve(load_scenario(path)) for path in paths]  # all refused, by file, before any work
        print(f"fwemu envelope: {resolved.multicopter.name} emulating the {resolved.aircraft.name}'s turns at "
              f"{len(speeds)} speeds in {len(winds)} wind(s); {len(scenarios)} path(s)", file=sys.stderr)
        traced = [manoeuvre_path(scenario) for scenario in scenarios]
        envelope = compute_envelope(resolved, speeds, winds, args.climb, paths=traced)
        part = folder.part_folder()
        (part / "envelope.json").write_text(json.dumps(envelope, indent=1) + "\n")
        write_envelope_figure(envelope, part / "envelope.png")
        written = folder.publish(list(ENVELOPE_FILES), ENVELOPE_FILES,
                                 new_run={"run_id": uuid.uuid4().hex, "command": "envelope",
                                          "started": started.isoformat(timespec="seconds")})
    calm = envelope["winds"][0]["boundary"]
    reached = [p for p in calm if p["load_factor"] is not None]
    if reached:
        best = max(reached, key=lambda p: p["load_factor"])
        print(f"{resolved.multicopter.name}: steady level turns of the {resolved.aircraft.name} from "
              f"{reached[0]['speed_m_s']:g} to {reached[-1]['speed_m_s']:g} m/s in calm air; the largest load "
              f"factor {best['load_factor']:.2f} at {best['speed_m_s']:g} m/s ({best['binding']})")
    else:
        print(f"{resolved.multicopter.name}: no steady turn of the {resolved.aircraft.name} within reach at these "
              "speeds")
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK
