"""fwemu_drake: a gimballed multicopter camera that emulates a fixed-wing aircraft's camera.

The package implements *Dynamic System Emulation: Fixed Wing Dynamics on a
Multicopter* on Drake's systems framework. Its layers, each importing only
those before it (``docs/architecture.md``):

- :mod:`fwemu_drake.layouts` — the order of every state and port vector;
- :mod:`fwemu_drake.numerics` — rotations, Taylor jets, the Taylor tape, Hermite segments;
- :mod:`fwemu_drake.models` — the equations: parameters, aerodynamics, both vehicles,
  the camera reference, the control law;
- :mod:`fwemu_drake.systems` — one scalar-convertible ``LeafSystem`` per file;
- :mod:`fwemu_drake.scenario` — the schema, layered loading, the resolved run;
- :mod:`fwemu_drake.run` — Diagram builders, the python and fast backends, results, outputs;
- :mod:`fwemu_drake.analysis`, :mod:`fwemu_drake.viz`, :mod:`fwemu_drake.cli`.

The names below are the ones most users need.
"""

import importlib

_EXPORTS = {
    "ControllerGains": ".models.dfl", "initial_state_on_reference": ".models.start",
    "TrimPoint": ".models.fixed_wing", "trim_level_flight": ".models.fixed_wing",
    "FixedWingParams": ".models.params", "MulticopterParams": ".models.params", "ParameterError": ".strict_yaml",
    "load_fixed_wing_params": ".models.params", "load_multicopter_params": ".models.params",
    "EmulationDiagram": ".run.diagram", "build_emulation_diagram": ".run.diagram",
    "RunLog": ".run.log", "RunResult": ".run.log", "SimulationStopped": ".run.log",
    "run_scenario": ".run.simulate", "simulate": ".run.simulate", "fly": ".run.live", "LiveFlight": ".run.live",
    "ResolvedScenario": ".scenario", "Scenario": ".scenario", "load_scenario": ".scenario", "resolve": ".scenario",
    **{name: ".systems" for name in (
        "CameraRollPlanner", "CameraRollPlanner_", "DflController", "DflController_", "DynamicCompensator",
        "DynamicCompensator_", "FixedWingPlant", "FixedWingPlant_", "MulticopterGimbalPlant",
        "MulticopterGimbalPlant_", "PilotSchedule", "PilotSchedule_", "ReferenceCameraExtractor",
        "ReferenceCameraExtractor_")},
}
"""Each public name and the module that defines it: imported on first use (PEP 562), so that the command
line starts, and refuses bad input, without loading Drake's systems it does not need."""

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
