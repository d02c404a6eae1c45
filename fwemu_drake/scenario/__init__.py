"""Scenarios: the schema, layered loading with validation, and the resolved run."""

from .loading import load_scenario, validate_scenario
from .resolve import ResolvedScenario, pilot_command_of, resolve
from .schema import AircraftSetup, MulticopterSetup, PilotInput, RunLimits, Scenario

__all__ = ["AircraftSetup", "MulticopterSetup", "PilotInput", "ResolvedScenario", "RunLimits", "Scenario",
           "load_scenario", "pilot_command_of", "resolve", "validate_scenario"]
