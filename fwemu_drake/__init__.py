"""fwemu_drake: a gimballed multicopter camera that emulates a fixed-wing aircraft's camera.

The package implements *Dynamic System Emulation: Fixed Wing Dynamics on a
Multicopter* on Drake's systems framework. Its blocks are scalar-convertible
``LeafSystem`` s, one module each:

- :mod:`fwemu_drake.fixed_wing` — aircraft plant and trim solver;
- :mod:`fwemu_drake.multicopter_gimbal` — multicopter with roll–pitch gimbal;
- :mod:`fwemu_drake.compensator` — the thrust double integrator;
- :mod:`fwemu_drake.reference` — exact camera derivatives of the aircraft;
- :mod:`fwemu_drake.dfl_controller` — the linearising controller.

:mod:`fwemu_drake.diagram` wires them; :mod:`fwemu_drake.scenario` and
:mod:`fwemu_drake.simulation` run scenario files, :mod:`fwemu_drake.fast` in
compiled code (``simulation_mode: fast``); :mod:`fwemu_drake.analysis` checks
relative degree, decoupling and controllability; parameters live in
:mod:`fwemu_drake.params`, layouts in :mod:`fwemu_drake.layouts`.
"""

from .compensator import DynamicCompensator, DynamicCompensator_
from .dfl_controller import ControllerGains, DflController, DflController_
from .fixed_wing import FixedWingPlant, FixedWingPlant_, TrimPoint, trim_level_flight
from .multicopter_gimbal import MulticopterGimbalPlant, MulticopterGimbalPlant_
from .reference import ReferenceCameraExtractor, ReferenceCameraExtractor_
from .params import (
    FixedWingParams,
    MulticopterParams,
    ParameterError,
    load_fixed_wing_params,
    load_multicopter_params,
)

__all__ = [
    "ControllerGains",
    "DflController",
    "DflController_",
    "ReferenceCameraExtractor",
    "ReferenceCameraExtractor_",
    "DynamicCompensator",
    "DynamicCompensator_",
    "FixedWingParams",
    "FixedWingPlant",
    "FixedWingPlant_",
    "MulticopterGimbalPlant",
    "MulticopterGimbalPlant_",
    "MulticopterParams",
    "ParameterError",
    "TrimPoint",
    "load_fixed_wing_params",
    "load_multicopter_params",
    "trim_level_flight",
]
