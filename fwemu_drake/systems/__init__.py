"""The Drake systems: one scalar-convertible ``LeafSystem`` per file (ports, state, caching).

Their equations live in :mod:`fwemu_drake.models`; :mod:`fwemu_drake.run.diagram` wires them.
"""

from .aircraft_gusts import AircraftGusts, AircraftGusts_
from .camera_roll_planner import CameraRollPlanner, CameraRollPlanner_
from .clock import Clock, Clock_
from .command_hold import CommandHold, CommandHold_
from .compensator import DynamicCompensator, DynamicCompensator_
from .dfl_controller import DflController, DflController_
from .fixed_wing_plant import FixedWingPlant, FixedWingPlant_
from .latency_predictor import LatencyPredictor, LatencyPredictor_
from .lever_arm_target import LeverArmTarget, LeverArmTarget_
from .linearising_outputs import LinearisingOutputs, LinearisingOutputs_
from .live_pilot import LivePilot, LivePilot_
from .multicopter_wind import MulticopterWind, MulticopterWind_
from .multicopter_gimbal import MulticopterGimbalPlant, MulticopterGimbalPlant_
from .pilot import PilotSchedule, PilotSchedule_
from .px4_cascade_controller import Px4CascadeController, Px4CascadeController_
from .reference_extractor import ReferenceCameraExtractor, ReferenceCameraExtractor_
from .reference_governor import ReferenceGovernor, ReferenceGovernor_
from .rotor_actuation import RotorActuation, RotorActuation_
from .se3_controller import Se3Controller, Se3Controller_
from .state_estimator import StateEstimator, StateEstimator_
from .state_measurement import StateMeasurement, StateMeasurement_
from .wind_observer import WindObserver, WindObserver_

__all__ = ["AircraftGusts", "AircraftGusts_", "CameraRollPlanner", "CameraRollPlanner_", "Clock", "Clock_", "CommandHold", "CommandHold_", "DflController", "DflController_", "DynamicCompensator",
           "DynamicCompensator_", "FixedWingPlant", "FixedWingPlant_", "LatencyPredictor", "LatencyPredictor_", "LeverArmTarget", "LeverArmTarget_",
           "LinearisingOutputs", "LinearisingOutputs_", "LivePilot", "LivePilot_", "MulticopterGimbalPlant", "MulticopterGimbalPlant_", "MulticopterWind", "MulticopterWind_",
           "PilotSchedule", "PilotSchedule_", "Px4CascadeController", "Px4CascadeController_", "ReferenceCameraExtractor", "ReferenceCameraExtractor_",
           "ReferenceGovernor", "ReferenceGovernor_",
           "RotorActuation", "RotorActuation_", "Se3Controller", "Se3Controller_", "StateEstimator", "StateEstimator_", "StateMeasurement",
           "StateMeasurement_", "WindObserver", "WindObserver_"]
