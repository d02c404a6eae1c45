"""Model mismatch drawn at random: the plant's physical parameters for Drake's ``RandomSimulation``.

This module owns :class:`PlantDistribution` (distributions of the plant's mass, inertia and drag scales, as
Drake's ``pydrake.common.schema`` distributions, so they load from YAML with ``yaml_load_typed``) and
:func:`make_random_plant_simulator`, the simulator factory ``RandomSimulation`` calls with its generator.

The plant's mass, inertia and drag are a Drake numeric parameter of
:class:`~fwemu_drake.systems.multicopter_gimbal.MulticopterGimbalPlant`; the controller keeps the nominal
model. ``RandomSimulation`` calls ``SetRandomContext`` after the factory, which resets every parameter to
its default, and pydrake does not forward a Python ``LeafSystem``'s override of ``SetRandomParameters``: so
the factory draws the scales from the generator and builds the plant with them as its parameter's default.
The same generator seed gives the same plant and trajectory, another seed another one.
"""

import dataclasses
from collections.abc import Callable

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.common.schema import Deterministic, Gaussian, Uniform
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, System

from ..layouts import CAMERA_POSITION, REF_POSITION
from ..scenario.resolve import ResolvedScenario, mismatched
from ..scenario.schema import PlantMismatch
from .diagram import build_emulation_diagram

ScalarDistribution = Deterministic | Gaussian | Uniform


@dataclasses.dataclass
class PlantDistribution:
    """Distributions of the plant's scales against the nominal model (each ``Deterministic``, ``Gaussian`` or
    ``Uniform`` from ``pydrake.common.schema``); the inertia's one scale applies to all three axes."""

    mass_scale: ScalarDistribution = dataclasses.field(default_factory=lambda: Deterministic(1.0))
    inertia_scale: ScalarDistribution = dataclasses.field(default_factory=lambda: Deterministic(1.0))
    drag_scale: ScalarDistribution = dataclasses.field(default_factory=lambda: Deterministic(1.0))

    def sample(self, generator: RandomGenerator) -> PlantMismatch:
        """One draw of the scales (mass, inertia, drag, in that order) from ``generator``."""
        mass, inertia, drag = (float(d.Sample(generator)) for d in (self.mass_scale, self.inertia_scale,
                                                                     self.drag_scale))
        for name, value in (("mass_scale", mass), ("inertia_scale", inertia), ("drag_scale", drag)):
            if not value > 0.0:
                raise ValueError(f"PlantDistribution.{name} drew {value}: scales must be positive (narrow the "
                                 "distribution)")
        return PlantMismatch(mass_scale=mass, inertia_scale=[inertia] * 3, drag_scale=drag)


def make_random_plant_simulator(resolved: ResolvedScenario, distribution: PlantDistribution
                                ) -> Callable[[RandomGenerator], Simulator]:
    """The factory for ``RandomSimulation``: each call draws the plant's scales from the generator, builds the
    scenario's emulation (no loggers) with the plant so perturbed, and returns its simulator, configured with
    the scenario's ``SimulatorConfig``. The plant subsystem (``multicopter``) holds the drawn model as its
    ``params``."""
    def make(generator: RandomGenerator) -> Simulator:
        mismatch = distribution.sample(generator)
        plant = mismatched(resolved.multicopter, mismatch) or resolved.multicopter
        emulation = build_emulation_diagram(dataclasses.replace(resolved, plant_multicopter=plant), loggers=False)
        simulator = Simulator(emulation.diagram)
        ApplySimulatorConfig(resolved.scenario.simulator_config, simulator)
        return simulator
    return make


def camera_position_error_m(system: System, context: Context) -> float:
    """The camera position error (m) in a context of an emulation Diagram: an output for ``RandomSimulation``."""
    multicopter = system.GetSubsystemByName("multicopter")
    extractor = system.GetSubsystemByName("reference_extractor")
    camera = multicopter.get_camera_pose_output_port().Eval(multicopter.GetMyContextFromRoot(context))
    reference = extractor.get_reference_output_port().Eval(extractor.GetMyContextFromRoot(context))
    return float(np.linalg.norm(camera[CAMERA_POSITION] - reference[REF_POSITION]))
