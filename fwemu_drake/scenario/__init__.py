"""Scenarios: the schema, layered loading with validation, and the resolved run."""

from .loading import load_scenario, validate_scenario
from .resolve import ResolvedScenario, pilot_schedule, resolve
from .schema import AircraftSetup, MulticopterSetup, PilotStep, RunLimits, Scenario

__all__ = ["AircraftSetup", "MulticopterSetup", "PilotStep", "ResolvedScenario", "RunLimits", "Scenario",
           "load_scenario", "pilot_schedule", "resolve", "validate_scenario"]
