"""Fast mode's Diagram: the reference source, the compiled law and the compiled extended multicopter.

This module owns :class:`FastEmulation` and its builders
(:func:`build_fast_diagram`, :func:`fast_simulator`), the restart of a
simulator for a sweep (:func:`restart_fast_run`) and :func:`advance_fast`,
which feeds the reference one piece between pilot steps at a time.
"""

import dataclasses

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.primitives import LogVectorOutput, RandomSource, SymbolicVectorSystem, TrajectorySource, VectorLogSink
from pydrake.trajectories import CompositeTrajectory

from ...layouts import VELOCITY
from ...scenario.resolve import ResolvedScenario
from ...models.wind_observer import wind_observer_start
from ...systems import WindObserver
from ..sensing import SensingBlocks, start_sensing
from ..stages import FastWiring, add_stages
from ..weather import seed_random_source
from .compiled import DragTermsStage, symbolic_controller_law, symbolic_extended_multicopter
from .reference import ReferencePolynomials, build_reference_polynomials, law_reference


@dataclasses.dataclass
class FastEmulation:
    """The fast-mode Diagram with its parts."""

    diagram: Diagram
    multicopter: SymbolicVectorSystem
    """The extended multicopter (:func:`~fwemu_drake.run.fast.compiled.symbolic_extended_multicopter`):
    state ``[x_M, χ]``, output ``[x_M, χ, R_WM]``."""
    controller: SymbolicVectorSystem
    """The law (:func:`~fwemu_drake.run.fast.compiled.symbolic_controller_law`): output ``v``, the
    heading terms and ``R_WM`` passed on."""
    logger: VectorLogSink
    """Logs ``[multicopter output, controller output]`` every ``log_period_s`` (the reference's values
    at the log times come from ``polynomials.values``)."""
    step_logger: VectorLogSink
    """Logs what :attr:`logger` logs at initialisation and after every integrator step (what fast mode's
    limit checks read; the backend clears it as it goes)."""
    log_rows: dict
    """Rows of each of them in the log: name → slice."""
    source: TrajectorySource
    """The ``reference`` source of what the law reads (fed one piece at a time)."""
    law_curves: list
    """:func:`~fwemu_drake.run.fast.reference.law_reference` of the polynomials for this Diagram's gains,
    one ``BezierCurve`` per segment."""
    law_trajectory: CompositeTrajectory
    """The same over the whole reference, as one trajectory."""
    resolved: ResolvedScenario
    polynomials: ReferencePolynomials
    drag_stage: DragTermsStage | None = None
    """With drag, the drag's terms for the law and the input map
    (:class:`~fwemu_drake.run.fast.compiled.DragTermsStage`)."""
    wind_observer: SymbolicVectorSystem | WindObserver | None = None
    """With ``controller.wind_observer_poles``, the observer (state ``[v̂, z1, z2, z3]``): compiled, or with body
    drag the Python block."""
    multicopter_wind: SymbolicVectorSystem | None = None
    """With moving air at the multicopter, the real air's velocity there."""
    turbulence_noise: RandomSource | None = None
    """With ``multicopter.turbulence``, the white noise behind the gusts (seeded at every restart)."""
    sensing: SensingBlocks | None = None
    """With ``multicopter.sensing``, the sensing chain (seeded and started at every restart)."""
    fed_piece: tuple = ()
    """``(start, end)`` (s) of the reference piece the source holds."""


def build_fast_diagram(resolved: ResolvedScenario, polynomials: ReferencePolynomials | None = None,
                       knot_period_s: float | None = None) -> FastEmulation:
    """Wires the reference source, the controller's law and the extended multicopter, all compiled, then every
    stage the scenario asks for (:data:`~fwemu_drake.run.stages.STAGES`).

    Args:
        resolved: the resolved scenario.
        polynomials: the aircraft camera polynomials (built when omitted); pass
            the same object to every run of a sweep over multicopter settings.
        knot_period_s: knot spacing (s) when the polynomials are built here (default: the scenario's,
            :func:`~fwemu_drake.run.fast.reference.default_knot_period`).

    Raises:
        ValueError: the scenario asks for a stage fast mode has no wiring for (:meth:`FastBackend.supports`).
    """
    polynomials = polynomials or build_reference_polynomials(resolved, knot_period_s)
    builder = DiagramBuilder()
    law_curves = law_reference(polynomials.values, resolved.feedback).bezier_curves()
    law_trajectory = CompositeTrajectory(law_curves)
    source = builder.AddNamedSystem("reference", TrajectorySource(law_trajectory))
    controller = builder.AddNamedSystem("controller", symbolic_controller_law(resolved))
    multicopter = builder.AddNamedSystem("multicopter", symbolic_extended_multicopter(resolved))
    plant = multicopter.get_output_port()
    w = FastWiring(builder, resolved, plant, plant, controller.get_output_port(),
                   logged=[("multicopter", plant), ("controller", controller.get_output_port())])
    add_stages(w, "fast")
    builder.Connect(w.mux([w.side, source.get_output_port(), *w.law_extra]), controller.get_input_port())
    if w.input_map is not None:
        builder.Connect(w.mux([w.side, controller.get_output_port(), *w.map_extra]), w.input_map.get_input_port())
    builder.Connect(w.mux([w.commands, *w.plant_extra]), multicopter.get_input_port())
    # One logger for everything (each periodic logger adds its own event to every step's bookkeeping).
    everything = w.mux([port for _, port in w.logged])
    logger = LogVectorOutput(everything, builder, publish_period=resolved.scenario.log_period_s)
    offsets = np.cumsum([0] + [port.size() for _, port in w.logged])
    log_rows = {name: slice(offsets[i], offsets[i + 1]) for i, (name, _) in enumerate(w.logged)}
    step_logger = builder.AddNamedSystem("step_logger", VectorLogSink(everything.size(), {TriggerType.kPerStep}))
    builder.Connect(everything, step_logger.get_input_port())
    diagram = builder.Build()
    diagram.set_name(f"emulation_{resolved.scenario.name}_fast")
    whole = (float(polynomials.knot_times[0]), float(polynomials.knot_times[-1]))
    return FastEmulation(diagram, multicopter, controller, logger, step_logger, log_rows, source, law_curves,
                         law_trajectory, resolved, polynomials, fed_piece=whole, **w.blocks)


def fast_simulator(resolved: ResolvedScenario,
                   polynomials: ReferencePolynomials | None = None) -> tuple[Simulator, FastEmulation]:
    """Returns ``(Simulator, FastEmulation)`` for fast mode, started on the reference plus the initial offset.

    Advance it with :func:`advance_fast` (see there why not a plain ``AdvanceTo``
    when the pilot steps during the run). For sweeps: build ``polynomials`` once
    with :func:`~fwemu_drake.run.fast.reference.build_reference_polynomials` and
    pass them to every call, or build one simulator and :func:`restart_fast_run`
    it for each run that changes only the multicopter's initial offset.
    """
    emulation = build_fast_diagram(resolved, polynomials)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
    restart_fast_run(simulator, emulation, resolved)
    return simulator, emulation


def restart_fast_run(simulator: Simulator, emulation: FastEmulation, resolved: ResolvedScenario) -> None:
    """Puts a fast-mode simulator back at t = 0, at ``resolved.start`` (the reference plus its offset).

    ``resolved`` must describe the same aircraft flight, multicopter and gains
    as the one ``emulation`` was built for; only the start (and the noise seeds) may differ
    (:meth:`~fwemu_drake.scenario.resolve.ResolvedScenario.with_initial_offset`,
    what a sweep over initial offsets varies). The log is cleared.
    """
    context = simulator.get_mutable_context()
    _feed_whole_run(emulation)
    context.SetTime(0.0)  # after the feed: the source's cached values belonged to the last piece
    emulation.multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(
        np.concatenate([resolved.start.multicopter, resolved.start.compensator]))
    if emulation.wind_observer is not None:
        emulation.wind_observer.GetMyMutableContextFromRoot(context).SetContinuousState(
            wind_observer_start(resolved.start.multicopter[VELOCITY]))
    if emulation.sensing is not None:
        start_sensing(emulation.sensing, context, resolved.start.multicopter)
    if emulation.turbulence_noise is not None:
        seed_random_source(emulation.turbulence_noise, context, resolved.scenario.multicopter.turbulence.seed)
    emulation.logger.FindMutableLog(context).Clear()
    emulation.step_logger.FindMutableLog(context).Clear()
    simulator.Initialize()


def _feed_piece(emulation: FastEmulation, t: float) -> tuple[float, bool]:
    """Gives the source the reference piece that starts at or before ``t`` unless it holds it already;
    returns where it ends (s) and whether the source changed."""
    bounds = emulation.polynomials.piece_bounds(t)
    if bounds == emulation.fed_piece:
        return bounds[1], False
    first, count, end = emulation.polynomials.piece_segments(t)
    emulation.source.UpdateTrajectory(CompositeTrajectory(emulation.law_curves[first:first + count]))
    emulation.fed_piece = bounds
    return end, True


def _feed_whole_run(emulation: FastEmulation) -> bool:
    """Gives the source the whole reference (one trajectory) unless it holds it already; returns whether it
    changed. What a plain ``Simulator.AdvanceTo`` meets: the whole reference, whose only flaw is at a pilot
    step (a stage exactly at the step reads the segment after it)."""
    whole = (float(emulation.polynomials.knot_times[0]), float(emulation.polynomials.knot_times[-1]))
    if emulation.fed_piece == whole:
        return False
    emulation.source.UpdateTrajectory(emulation.law_trajectory)
    emulation.fed_piece = whole
    return True


def advance_fast(simulator: Simulator, emulation: FastEmulation, t_final: float) -> None:
    """``simulator.AdvanceTo(t_final)`` for a fast-mode simulator, one piece of the reference at a time.

    Stops at each pilot step and hands the source the next piece there, so
    every integrator step sees one smooth reference (python mode's pilot block
    does the same with a held input). Without steps inside the run it is one
    ``AdvanceTo``. Use it rather than ``simulator.AdvanceTo`` whenever the
    pilot steps after t = 0: a plain ``AdvanceTo`` integrates the stages at a
    step with the input after it (a first-order error at each step). It leaves
    the source with the whole run's polynomial.
    """
    context = simulator.get_mutable_context()
    if t_final > emulation.polynomials.end_s + 1e-12:
        raise ValueError(f"advance_fast to t = {t_final} s: the reference ends at {emulation.polynomials.end_s} s")
    while context.get_time() < t_final:
        end, changed = _feed_piece(emulation, context.get_time())
        if changed:
            context.SetTime(context.get_time())  # the source's cached values belonged to the last piece
        simulator.AdvanceTo(min(end, t_final))
    if _feed_whole_run(emulation):
        context.SetTime(context.get_time())
