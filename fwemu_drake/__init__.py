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

from .models.dfl import ControllerGains, initial_state_on_reference
from .models.fixed_wing import TrimPoint, trim_level_flight
from .models.params import (
    FixedWingParams,
    MulticopterParams,
    ParameterError,
    load_fixed_wing_params,
    load_multicopter_params,
)
from .run.diagram import EmulationDiagram, build_emulation_diagram
from .run.results import RunLog, RunResult, SimulationStopped
from .run.simulate import run_scenario, simulate
from .scenario import ResolvedScenario, Scenario, load_scenario, resolve
from .systems import (
    CameraRollPlanner,
    CameraRollPlanner_,
    DflController,
    DflController_,
    DynamicCompensator,
    DynamicCompensator_,
    FixedWingPlant,
    FixedWingPlant_,
    MulticopterGimbalPlant,
    MulticopterGimbalPlant_,
    PilotSchedule,
    PilotSchedule_,
    ReferenceCameraExtractor,
    ReferenceCameraExtractor_,
)

__all__ = [
    "CameraRollPlanner", "CameraRollPlanner_", "ControllerGains", "DflController", "DflController_", "DynamicCompensator", "DynamicCompensator_",
    "EmulationDiagram", "FixedWingParams", "FixedWingPlant", "FixedWingPlant_", "MulticopterGimbalPlant",
    "MulticopterGimbalPlant_", "MulticopterParams", "ParameterError", "PilotSchedule", "PilotSchedule_",
    "ReferenceCameraExtractor", "ReferenceCameraExtractor_", "ResolvedScenario", "RunLog", "RunResult", "Scenario",
    "SimulationStopped", "TrimPoint", "build_emulation_diagram", "initial_state_on_reference",
    "load_fixed_wing_params", "load_multicopter_params", "load_scenario", "resolve", "run_scenario", "simulate",
    "trim_level_flight",
]
