"""Running a scenario: the backend registry, :func:`simulate` and :func:`run_scenario`.

This module owns :data:`BACKENDS` (``simulation_mode`` → backend) and the two
entry points every caller uses: :func:`simulate` returns a
:class:`~fwemu_drake.run.log.RunResult`; :func:`run_scenario` also writes
the output folder (:mod:`fwemu_drake.run.outputs`).
"""

import datetime
from collections.abc import Callable
from pathlib import Path

from ..scenario.resolve import ResolvedScenario, resolve
from ..scenario.schema import Scenario
from .backend import Backend
from .fast.mode import FastBackend
from .folders import RunFolder
from .outputs import run_into_folder, write_outputs
from .provenance import RunSource
from .python_mode import PythonBackend, simulate_python
from ..strict_yaml import ParameterError
from .log import RunResult

BACKENDS: dict[str, Backend] = {"python": PythonBackend(), "fast": FastBackend()}
"""The backends by ``simulation_mode``; a new backend registers here."""


def check_backend(scenario: Scenario) -> Backend:
    """The backend a scenario's ``simulation_mode`` names.

    Raises:
        ParameterError: no backend of that name is registered (the message names the field).
    """
    if scenario.simulation_mode not in BACKENDS:
        raise ParameterError(f"'simulation_mode' must be one of {sorted(BACKENDS)}, got {scenario.simulation_mode!r}")
    return BACKENDS[scenario.simulation_mode]


def check_supported(resolved: ResolvedScenario) -> Backend:
    """The backend ``resolved`` 's ``simulation_mode`` names, once it says it can run the scenario
    (:meth:`~fwemu_drake.run.backend.Backend.supports`).

    Raises:
        ParameterError: no backend of that name, or it cannot run the scenario (the message names the field).
    """
    backend = check_backend(resolved.scenario)
    refusal = backend.supports(resolved)
    if refusal is not None:
        raise ParameterError(refusal)
    return backend


def simulate(scenario: Scenario | ResolvedScenario, *, progress: bool = False, shared: object | None = None) -> RunResult:
    """Runs a scenario with the backend its ``simulation_mode`` names, once the backend says it can.

    Args:
        scenario: a scenario (resolved here) or a resolved one.
        progress: progress lines on stderr every 10 % of the run.
        shared: what an earlier run of the same backend and :meth:`~fwemu_drake.run.backend.Backend.shared_key`
            left to reuse (its :meth:`~fwemu_drake.run.backend.Backend.shared_part`; a sweep's runs pass it).

    Raises:
        ParameterError: no backend of that name, the scenario does not resolve, or the backend cannot run it.
        SimulationStopped: a limit was crossed; its ``result`` holds what was logged.
    """
    check_backend(scenario.scenario if isinstance(scenario, ResolvedScenario) else scenario)
    resolved = scenario if isinstance(scenario, ResolvedScenario) else resolve(scenario)
    return check_supported(resolved).simulate(resolved, progress=progress, shared=shared)


def run_scenario(resolved: ResolvedScenario, out_dir: Path, *, progress: bool = True, figures: bool = True,
                 source: RunSource | None = None, folder: RunFolder | None = None, extend: Callable | None = None,
                 finish: Callable[[RunResult], dict[str, str]] | None = None) -> RunResult:
    """Simulates a scenario and writes its outputs to ``out_dir`` (see :func:`~fwemu_drake.run.outputs.write_outputs`).

    The folder is held (:class:`~fwemu_drake.run.outputs.RunFolder`: created, locked and checked) for the
    whole run, and within it SIGINT stops the simulation at its next step as a stop of kind
    :attr:`~fwemu_drake.run.log.StopKind.INTERRUPTED`, which keeps what was logged.

    Args:
        resolved: the resolved scenario.
        out_dir: the output folder.
        progress: progress lines on stderr.
        figures: write the figures.
        source: what the user asked for (the scenario file and its overrides), for ``run.json``.
        folder: ``out_dir`` already held by the caller (it stays held on return).
        extend: systems of one's own added to python mode's Diagram
            (:func:`~fwemu_drake.run.diagram.build_emulation_diagram`); refused in another mode.
        finish: called with the result (a stopped run's too) before it is written; returns more files to write
            (name → text, among :data:`~fwemu_drake.run.outputs.OUTPUT_FILES`) and may add metrics.

    Raises:
        ParameterError: ``extend`` outside python mode, or the folder is refused (another command holds it, it holds files fwemu did not write,
            or it cannot be created or written).
        SimulationStopped: after writing what was logged up to the stop.
    """
    started = datetime.datetime.now(datetime.timezone.utc)
    def produce() -> RunResult:
        return (simulate_python(resolved, progress=progress, extend=extend) if extend is not None
                else simulate(resolved, progress=progress))

    if extend is not None:
        if resolved.scenario.simulation_mode != "python":
            raise ParameterError("systems added to the Diagram (the in-loop cameras) need python mode: set "
                                 "'simulation_mode: python'")
        check_supported(resolved)
    return run_into_folder(out_dir, produce,
                           lambda result, held: write_outputs(result, held, figures=figures, source=source,
                                                              started=started,
                                                              extra_files=finish(result) if finish else None),
                           folder)
