"""The ``fwemu`` command line: run scenarios, check and analyse them, render their Diagrams, trim the aircraft.

This package owns argument parsing and the terminal output: this module the offline subcommands and
:func:`main`, :mod:`~fwemu_drake.cli.live` those against the wall clock (``serve``, ``vehicle``, ``fly``), and
:mod:`~fwemu_drake.cli.common` the exit codes. Each subcommand imports what it needs when it runs, so
``fwemu --help`` is quick.
"""

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from ..strict_yaml import ParameterError
from .common import (
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_INFEASIBLE,
    EXIT_INTERRUPTED,
    EXIT_NO_RENDERING,
    EXIT_OK,
    EXIT_STOPPED,
    quiet_drake,
)
from .envelope import add_envelope_parser
from .live import add_live_parsers




def _writable_file(path: str, name: str) -> Path:
    """An output file named by argument ``name``, refused before any work where it is a folder or cannot be
    written (tried by opening it for appending; a file that did not exist is removed again)."""
    target = Path(path)
    if target.exists() and target.is_dir():
        raise ParameterError(f"argument {name}: {path} is a folder")
    if not target.resolve().parent.is_dir():
        raise ParameterError(f"argument {name}: the folder of {path} does not exist")
    existed = target.exists()
    try:
        with target.open("a"):
            pass
    except OSError as error:
        raise ParameterError(f"argument {name}: {path} cannot be written ({error.strerror or error})") from None
    if not existed:
        target.unlink()
    return target


def _strict_override(strict: str | None) -> list[str]:
    """What ``fwemu run --strict [LIMITS]`` merges over the scenario: ``limits.stop_at_vehicle_limits``, all the
    vehicle's limits or the comma-separated ones named."""
    from ..scenario.schema import VEHICLE_LIMITS

    if strict is None:
        return []
    names = list(VEHICLE_LIMITS) if strict == "all" else [name.strip() for name in strict.split(",")]
    unknown = [name for name in names if name not in VEHICLE_LIMITS]
    if unknown:
        raise ParameterError(f"argument --strict: {unknown[0]!r} is not a vehicle limit; the limits are "
                             f"{', '.join(VEHICLE_LIMITS)} (or all)")
    return [json.dumps({"limits": {"stop_at_vehicle_limits": names}})]


def _cmd_run(args: argparse.Namespace) -> int:
    import contextlib

    from ..run.interrupts import interruptible
    from ..run.folders import RunFolder

    with contextlib.ExitStack() as stack:
        stack.enter_context(interruptible())  # a Ctrl-C while loading stops the run at its first step
        # A given folder is held first, before Drake's systems load, so that a second run on it is refused
        # before any other work.
        folder = stack.enter_context(RunFolder(Path(args.out))) if args.out else None
        overrides = [*args.set, *_strict_override(args.strict)]
        import matplotlib

        from ..run.provenance import RunSource
        from ..run.log import SimulationStopped, StopKind
        from ..run.simulate import check_backend, check_supported, run_scenario
        from ..scenario import load_scenario, resolve

        quiet_drake(args)
        scenario = load_scenario(args.scenario, overrides=overrides)
        check_backend(scenario)
        out_dir = Path(args.out) if args.out else Path("results") / scenario.name
        folder = folder or stack.enter_context(RunFolder(out_dir))
        if args.render or args.cameras_in_loop:
            from ..viz.camera_render import RenderingUnavailable, check_offscreen_rendering

            _check_render_options(args)
            try:
                check_offscreen_rendering()
            except RenderingUnavailable as error:
                print(f"fwemu: {'--render' if args.render else '--cameras-in-loop'}: {error}", file=sys.stderr)
                return EXIT_NO_RENDERING
            args.rendering_checked = True
        resolved = resolve(scenario)
        check_supported(resolved)
        in_loop = _cameras_in_loop(args, resolved, stack)
        matplotlib.use("Agg")  # this process only draws files
        if folder.previous is not None:
            previous = folder.previous
            print(f"fwemu: replacing the earlier run in {out_dir}/ ({previous.get('command', 'run')} "
                  f"{previous['run_id'][:8]} of {previous.get('started', '?')}, {len(previous['files'])} files)",
                  file=sys.stderr)
        print(f"fwemu: running {scenario.name} ({scenario.duration_s:g} s simulated, {scenario.simulation_mode} "
              f"mode{', strict' if args.strict else ''}) into {out_dir}/", file=sys.stderr)
        try:
            result = run_scenario(resolved, out_dir, progress=not args.quiet, figures=not args.no_figures,
                                  source=RunSource.of_file(args.scenario, args.set, strict=args.strict),
                                  folder=folder, **in_loop)
        except SimulationStopped as stopped:
            if stopped.kind is StopKind.INTERRUPTED:
                print(f"fwemu: {scenario.name} interrupted at t = {stopped.time_s:.4f} s; what was logged up to then "
                      f"is in {out_dir}/", file=sys.stderr)
                return EXIT_INTERRUPTED
            print(f"fwemu: {scenario.name} stopped: {stopped}", file=sys.stderr)
            exit_status = EXIT_INFEASIBLE if stopped.kind is StopKind.ENVELOPE else EXIT_STOPPED
            if stopped.result is None:
                return exit_status
            print(f"{scenario.name}: {stopped.result.metrics['summary']}; what was logged up to t = "
                  f"{stopped.time_s:.4f} s is in {out_dir}/")
            status = _after_run(args, out_dir, folder)
            return status if status != EXIT_OK else exit_status
        m = result.metrics
        print(f"{scenario.name}: {m['summary']}; camera error max {m['camera_position_error_max_m']:.3e} m, "
              f"{m['camera_attitude_error_max_deg']:.3e} deg; T/W {m['thrust_to_weight_min']:.2f}…"
              f"{m['thrust_to_weight_max']:.2f}; wall {m['wall_time_s']:.2f} s (real-time factor "
              f"{m['realtime_factor']:.2f}); wrote {out_dir}/")
        return _after_run(args, out_dir, folder)


def _after_run(args: argparse.Namespace, out_dir: Path, folder: object) -> int:
    """``fwemu run --replay`` and ``--render``: the replay and the camera streams of the run just written, in
    the folder the run still holds."""
    if args.replay:
        args.results, args.replay_out = out_dir, None
        _cmd_replay(args, folder)
    if args.render:
        args.results = out_dir
        return _cmd_render(args, folder)
    return EXIT_OK


def _cameras_in_loop(args: argparse.Namespace, resolved, stack) -> dict:
    """``fwemu run --cameras-in-loop``: both cameras in the Diagram and the example tracker on each
    (``run_scenario`` 's ``extend`` and ``finish``), or nothing without it."""
    if not args.cameras_in_loop:
        return {}
    import tempfile

    from ..viz.camera_sensors import scene_before_the_run, tracker_extension, tracker_outputs

    if not (math.isfinite(args.camera_rate) and 0.0 < args.camera_rate <= 100.0):
        raise ParameterError(f"argument --camera-rate: must lie in (0, 100] Hz, got {args.camera_rate}")
    if resolved.scenario.simulation_mode != "python":
        raise ParameterError("argument --cameras-in-loop: the cameras are Drake systems in python mode's Diagram: "
                             "set 'simulation_mode: python'")
    intrinsics = dataclasses.replace(_check_render_options(args), supersample=1)
    textures = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="fwemu_in_loop_textures_")))
    scene = scene_before_the_run(resolved, intrinsics, seed=args.seed)
    return {"extend": tracker_extension(scene, intrinsics, textures, args.camera_rate),
            "finish": lambda result: tracker_outputs(result, args.camera_rate)}


def _check_render_options(args: argparse.Namespace):
    """The render's intrinsics from the arguments (refused by name before any work)."""
    from ..viz.camera_scene import CameraIntrinsics

    if args.every < 1:
        raise ParameterError(f"argument --every: must be a positive number of samples, got {args.every}")
    fields = {"--width": "'width_px'", "--height": "'height_px'", "--fov": "'horizontal_fov_deg'",
              "--supersample": "'supersample'"}
    try:
        return CameraIntrinsics(width_px=args.width, height_px=args.height, horizontal_fov_deg=args.fov,
                                supersample=args.supersample)
    except ParameterError as error:
        message = str(error)
        for argument, field in fields.items():
            message = message.replace(field, f"argument {argument}")
        raise ParameterError(message) from None


def _cmd_replay(args: argparse.Namespace, folder: object = None) -> int:
    from ..viz.replay import write_replay

    quiet_drake(args)
    path = write_replay(Path(args.results), Path(args.replay_out) if args.replay_out else None, folder=folder)
    print(f"fwemu: wrote the replay {path} (open it in a browser; it needs no network)", file=sys.stderr)
    return EXIT_OK


def _cmd_render(args: argparse.Namespace, folder: object = None) -> int:
    import matplotlib

    matplotlib.use("Agg")  # this process only draws files
    from ..viz.camera_outputs import write_camera_outputs
    from ..viz.camera_render import RenderingUnavailable

    intrinsics = _check_render_options(args)
    results = Path(args.results)

    def progress(i: int, n: int) -> None:
        if not args.quiet and (i + 1 == n or (i + 1) % 50 == 0):
            print(f"fwemu render: {i + 1}/{n} frames", file=sys.stderr)

    try:
        streams, paths = write_camera_outputs(results, intrinsics, every=args.every, seed=args.seed,
                                              video=not args.no_video, progress=progress,
                                              check_rendering=not args.rendering_checked, folder=folder)
    except RenderingUnavailable as error:
        print(f"fwemu: render: {error}", file=sys.stderr)
        return EXIT_NO_RENDERING
    m = streams.summary
    landmark = m["camera_landmark_pixel_error_max_px"]
    print(f"{results.name}: {m['camera_image_frames']} frames at {intrinsics.width_px}×{intrinsics.height_px}: PSNR "
          f"min {m['camera_image_psnr_min_db']:.1f} dB, median {m['camera_image_psnr_median_db']:.1f} dB; SSIM min "
          f"{m['camera_image_ssim_min']:.6f}; landmark pixel error max "
          f"{'n/a' if landmark is None else f'{landmark:.3f} px'}; {m['camera_render_time_per_frame_s'] * 1e3:.0f} ms "
          f"per frame; wrote {', '.join(p.name for p in paths)}")
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    from ..run.check import check_report
    from ..run.feasibility import format_report
    from ..run.log import SimulationStopped
    from ..scenario import load_scenario, resolve

    json_path = _writable_file(args.json, "--json") if args.json else None
    resolved = resolve(load_scenario(args.scenario, overrides=args.set))
    try:
        report = check_report(resolved)
    except SimulationStopped as stopped:
        print(f"fwemu: {resolved.scenario.name}: the aircraft's own flight stopped: {stopped}", file=sys.stderr)
        return EXIT_STOPPED
    print(format_report(report))
    if json_path:
        json_path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {json_path}")
    return EXIT_OK if report["feasible"] else EXIT_INFEASIBLE


def _cmd_analyse(args: argparse.Namespace) -> int:
    from ..analysis.report import analyse, format_report
    from ..scenario import load_scenario, resolve

    if args.samples < 1:
        raise ParameterError(f"argument --samples: must be at least 1, got {args.samples}")
    if not 0 <= args.drag_samples <= args.samples:
        raise ParameterError(f"argument --drag-samples: must be from 0 to --samples ({args.samples}), got "
                             f"{args.drag_samples}")
    json_path = _writable_file(args.json, "--json") if args.json else None
    resolved = resolve(load_scenario(_default_scenario(args.scenario, "scenario"), overrides=args.set))
    at = args.at
    if at is not None and not (math.isfinite(at) and 0.0 <= at <= resolved.scenario.duration_s):
        raise ParameterError(f"argument --at: must lie in [0, duration_s = {resolved.scenario.duration_s}], got {at}")
    result = analyse(resolved, samples=args.samples, seed=args.seed, linearise_at_s=at,
                     drag_samples=args.drag_samples)
    print(format_report(result))
    if json_path:
        json_path.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {json_path}")
    checks = (result["extended_relative_degree"] == [4, 4, 4, 2, 1, 1], result["extended_decoupling_rank"] == 6,
              result["brunovsky_check_passed"], result["controllability_rank"] == 16)
    return EXIT_OK if all(checks) else EXIT_CHECK_FAILED


def _cmd_diagrams(args: argparse.Namespace) -> int:
    from ..run.folders import create_folder
    from ..scenario import load_scenario, resolve
    from ..viz.graphviz import write_diagram_files

    out = Path(args.out) if args.out else _checkout("argument --out: give a folder") / "results" / "diagrams"
    create_folder(out, "--out")
    for path in write_diagram_files(resolve(load_scenario(_default_scenario(args.scenario, "--scenario"))), out):
        print(f"wrote {path}")
    return EXIT_OK


def _default_scenario(given: str | None, argument: str) -> str:
    """The scenario a command was given, else the source checkout's ``scenarios/loop.yaml`` (found from this
    package, wherever the command runs)."""
    if given is not None:
        return given
    return str(_checkout(f"argument {argument}: give a scenario file") / "scenarios" / "loop.yaml")


def _checkout(refusal: str) -> Path:
    """The source checkout this package runs from (found from the package, wherever the command runs);
    refused with ``refusal`` where the installation has none."""
    root = Path(__file__).resolve().parents[2]  # fwemu_drake/cli/__init__.py
    if not (root / "pyproject.toml").is_file() or not (root / "scenarios" / "loop.yaml").is_file():
        raise ParameterError(f"{refusal} (the default is in the source checkout, which this installation does not "
                             "have)")
    return root


def _cmd_trim(args: argparse.Namespace) -> int:
    import numpy as np

    from ..layouts import FW_ANGULAR_VELOCITY, FW_POSITION, FW_QUATERNION, FW_VELOCITY
    from ..models.fixed_wing import trim_level_flight
    from ..models.params import load_fixed_wing_params
    from ..run.aircraft import fly_aircraft
    from ..scenario import load_scenario, resolve

    if not (math.isfinite(args.duration) and args.duration >= 0):
        raise ParameterError(f"argument --duration: must be a non-negative number of seconds, got {args.duration}")
    for name, value in (("--elevator", args.elevator), ("--altitude", args.altitude)):
        if not math.isfinite(value):
            raise ParameterError(f"argument {name}: must be a finite number, got {value}")
    params = load_fixed_wing_params(args.aircraft)
    trim = trim_level_flight(params, elevator_rad=args.elevator)
    print(f"trim ({params.name}, δe = {trim.elevator_rad:+.4f} rad): V = {trim.speed_m_s:.4f} m/s, "
          f"α = {trim.alpha_rad:.6f} rad, F = {trim.thrust_N:.3f} N")
    if args.duration > 0:
        aircraft = {"params_file": str(Path(args.aircraft).resolve()) if args.aircraft else "",
                    "trim_elevator_rad": args.elevator, "initial_position_m": [0.0, 0.0, args.altitude]}
        resolved = resolve(load_scenario(data=json.dumps({"name": "trim", "duration_s": args.duration,
                                                           "aircraft": aircraft})))
        x = fly_aircraft(resolved, [args.duration])[:, 0]
        np.set_printoptions(precision=6, suppress=True)
        print(f"state after {args.duration:g} s of trimmed flight:")
        print(f"  p_WA = {x[FW_POSITION]} m\n  q_WA = {x[FW_QUATERNION]}\n  v_A  = {x[FW_VELOCITY]} m/s\n"
              f"  ω_A  = {x[FW_ANGULAR_VELOCITY]} rad/s")
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")  # this process only draws files
    from ..sweep import load_sweep, run_sweep

    if args.workers < 1:
        raise ParameterError(f"argument --workers: must be a positive number of processes, got {args.workers}")
    if args.scheduler is not None and args.workers != 1:
        raise ParameterError("argument --workers: the Dask cluster sets its own workers; give --scheduler or --workers")
    spec = load_sweep(args.sweep)
    out_dir = Path(args.out) if args.out else Path("results") / "sweeps" / spec.name
    where = f"the Dask scheduler at {args.scheduler}" if args.scheduler else f"{args.workers} local worker(s)"
    print(f"fwemu: sweep {spec.name}: {spec.runs} runs of {spec.scenario_file.name} on {where}, into {out_dir}/",
          file=sys.stderr)
    try:
        outcome = run_sweep(spec, out_dir, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
                            figures=not args.no_figures)
    except KeyboardInterrupt:
        print(f"fwemu: sweep {spec.name} interrupted; its finished runs are in {out_dir}/ (run the same command "
              "to resume)", file=sys.stderr)
        return EXIT_INTERRUPTED
    statuses = [r["status"] for r in outcome.records.values()]
    print(f"{spec.name}: {len(statuses)} runs recorded ({outcome.ran} now): {statuses.count('completed')} completed, "
          f"{statuses.count('stopped')} stopped, {statuses.count('failed')} failed; wrote {outcome.table}")
    return EXIT_OK


def _render_options(parser: argparse.ArgumentParser) -> None:
    """The camera render's options (``fwemu render`` and ``fwemu run --render``)."""
    parser.add_argument("--width", type=int, default=320, help="image width (px, default 320)")
    parser.add_argument("--height", type=int, default=240, help="image height (px, default 240)")
    parser.add_argument("--fov", type=float, default=60.0, help="horizontal field of view (deg, default 60)")
    parser.add_argument("--supersample", type=int, default=2, help="render at this many times the size and "
                                                                   "average down (default 2)")
    parser.add_argument("--every", type=int, default=3, help="a frame every this many logged samples (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="the landmarks' and textures' seed (default 0)")
    parser.add_argument("--no-video", action="store_true", help="skip the side-by-side video")
    parser.set_defaults(rendering_checked=False)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fwemu-drake")
    except PackageNotFoundError:
        return "(not installed)"


def _add_run_parser(sub, overrides: dict) -> None:
    """``fwemu run`` 's parser."""
    run = sub.add_parser("run", help="run a scenario; write metrics.json, trajectory.csv and figures")
    run.add_argument("scenario", help="scenario YAML file (see scenarios/)")
    run.add_argument("--out", default=None, help="output folder (default: results/<scenario name>/)")
    run.add_argument("--set", **overrides)
    run.add_argument("--quiet", action="store_true", help="no progress lines, and no INFO lines from Drake")
    run.add_argument("--strict", nargs="?", const="all", default=None, metavar="LIMITS",
                     help="stop at the first step beyond a limit of the vehicle file, by name, with exit 4: all of "
                          "them, or those named (comma-separated, e.g. gimbal_roll,rotor_thrust; "
                          "limits.stop_at_vehicle_limits)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--replay", action="store_true", help="also write the 3-D replay (replay.html)")
    run.add_argument("--render", action="store_true", help="also render and compare both cameras' images "
                                                           "(as `fwemu render`, with its defaults or options below)")
    run.add_argument("--cameras-in-loop", action="store_true",
                     help="put both cameras in the Diagram as RgbdSensors with the example landmark tracker on each "
                          "(python mode; in_loop_tracks.csv, metrics in_loop_cameras)")
    run.add_argument("--camera-rate", type=float, default=10.0, help="the in-loop cameras' rate (Hz, default 10)")
    _render_options(run)
    run.set_defaults(func=_cmd_run)


def build_parser() -> argparse.ArgumentParser:
    """Returns the argument parser of ``fwemu``."""
    parser = argparse.ArgumentParser(prog="fwemu", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"fwemu {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    overrides = {"action": "append", "default": [], "metavar": "YAML",
                 "help": "YAML mapping merged over the scenario, e.g. "
                         "--set 'multicopter: {initial_position_offset_m: [1, 0, 0.5]}' (repeatable)"}
    _add_run_parser(sub, overrides)
    check = sub.add_parser("check", help="feasibility before flight: what the emulation asks of the multicopter, "
                                         "against its limits (exit 4 when one is violated)")
    check.add_argument("scenario", help="scenario YAML file")
    check.add_argument("--json", default=None, help="also write the report as JSON to this file")
    check.add_argument("--set", **overrides)
    check.set_defaults(func=_cmd_check)
    add_envelope_parser(sub)
    analyse = sub.add_parser("analyse", help="relative degrees, decoupling, Brunovsky form, controllability")
    analyse.add_argument("scenario", nargs="?", default=None,
                         help="scenario whose multicopter and flight are analysed (default: the checkout's "
                              "scenarios/loop.yaml)")
    analyse.add_argument("--set", **overrides)
    analyse.add_argument("--at", type=float, default=None, help="time (s) of the flight to linearise the loop at "
                                                                "(default: half the duration)")
    analyse.add_argument("--json", default=None, help="also write the results as JSON to this file")
    analyse.add_argument("--samples", type=int, default=50, help="random states for the rank checks")
    analyse.add_argument("--drag-samples", type=int, default=6,
                         help="of those, the states checked with the vehicle's rotor drag (0: skip; ~30 s each run)")
    analyse.add_argument("--seed", type=int, default=0, help="random seed")
    analyse.set_defaults(func=_cmd_analyse)
    diagrams = sub.add_parser("diagrams", help="render the closed-loop Diagrams (.dot, and .svg/.png with Graphviz)")
    diagrams.add_argument("--scenario", default=None, help="scenario (default: the checkout's scenarios/loop.yaml)")
    diagrams.add_argument("--out", default=None,
                          help="output folder (default: the checkout's results/diagrams/, wherever it runs; its "
                               "committed diagrams/ is written only when named)")
    diagrams.set_defaults(func=_cmd_diagrams)
    sweep = sub.add_parser("sweep", help="seeded Monte Carlo over scenario fields: a table of every run's "
                                         "parameters and metrics, and summary figures (resumable)")
    sweep.add_argument("sweep", help="sweep YAML file (see docs/sweeps.md)")
    sweep.add_argument("--out", default=None, help="output folder (default: results/sweeps/<sweep name>/); the same "
                                                   "sweep in it is resumed")
    sweep.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the Dask cluster of this scheduler (e.g. tcp://10.0.0.5:8786) instead")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.add_argument("--no-figures", action="store_true", help="skip the summary figures")
    sweep.set_defaults(func=_cmd_sweep)
    replay = sub.add_parser("replay", help="write a run's 3-D replay: one self-contained HTML file (Meshcat)")
    replay.add_argument("results", help="a run's output folder (from `fwemu run`)")
    replay.add_argument("--out", dest="replay_out", default=None, help="HTML file (default: RESULTS/replay.html)")
    replay.add_argument("--quiet", action="store_true", help="no INFO lines from Drake")
    replay.set_defaults(func=_cmd_replay)
    render = sub.add_parser("render", help="render both cameras' images from a run's log and compare them "
                                           "(camera_frames.csv, cameras.mp4, camera_agreement.png, metrics)")
    render.add_argument("results", help="a run's output folder (from `fwemu run`)")
    _render_options(render)
    render.add_argument("--quiet", action="store_true", help="no progress lines")
    render.set_defaults(func=_cmd_render)
    add_live_parsers(sub, overrides)
    trim = sub.add_parser("trim", help="trim the aircraft for an elevator and fly it")
    trim.add_argument("--elevator", type=float, default=-0.05, help="elevator δe (rad)")
    trim.add_argument("--duration", type=float, default=20.0, help="seconds to fly from trim (0: none)")
    trim.add_argument("--altitude", type=float, default=200.0, help="initial altitude (m)")
    trim.add_argument("--aircraft", default=None, help="aircraft parameter YAML (default: Edge 540)")
    trim.set_defaults(func=_cmd_trim)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs ``fwemu``; returns the process exit status (0; 1 a failed analysis check; 2 refused input; 3 a
    stopped run; 4 a vehicle limit crossed, by ``fwemu check`` or ``--strict``; 5 no offscreen rendering;
    130 interrupted)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParameterError as e:
        print(f"fwemu: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # outside a simulation (which stops as interrupted and writes its log)
        print(f"fwemu {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
