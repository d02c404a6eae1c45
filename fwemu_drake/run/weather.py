"""Builders for the real air at the multicopter: Dryden turbulence from seeded white noise.

This module owns :func:`add_multicopter_turbulence` (Drake's ``RandomSource`` into the Dryden forming filters
as a ``LinearSystem``) and :func:`seed_random_source`, which gives a noise source in a context its scenario
seed (the sensors' too). The model is :mod:`~fwemu_drake.models.turbulence`; :mod:`~fwemu_drake.run.diagram` wires the result to
:class:`~fwemu_drake.systems.multicopter_wind.MulticopterWind`.
"""

import math

from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import LinearSystem, RandomSource

from ..models.turbulence import DrydenTurbulence, dryden_state_space


def add_multicopter_turbulence(builder: DiagramBuilder, turbulence: DrydenTurbulence, noise_period_s: float,
                               prefix: str = "turbulence") -> tuple[RandomSource, OutputPort]:
    """Adds ``<prefix>_noise`` (3 Gaussian samples held over ``noise_period_s``) and ``<prefix>_filters``
    (the Dryden filters, their input scaled by ``1/√Δt`` so the held samples approximate unit-intensity white
    noise); returns the noise source and the gust output port (3, m/s, W).

    The noise's seed is a parameter of the source's context: seed it with :func:`seed_random_source` (or Drake's
    ``SetRandomContext``, as ``RandomSimulation`` does); a default context's seed differs between instances.
    """
    A, B, C, D = dryden_state_space(turbulence)
    noise = builder.AddNamedSystem(f"{prefix}_noise", RandomSource(RandomDistribution.kGaussian, 3, noise_period_s))
    filters = builder.AddNamedSystem(f"{prefix}_filters", LinearSystem(A, B / math.sqrt(noise_period_s), C, D))
    builder.Connect(noise.get_output_port(), filters.get_input_port())
    return noise, filters.get_output_port()


def seed_random_source(noise: RandomSource, root_context: Context, seed: int) -> None:
    """Gives a noise source in ``root_context`` (the gusts', the sensors') its samples from ``seed``: the same
    seed, the same samples."""
    noise.SetRandomContext(noise.GetMyMutableContextFromRoot(root_context), RandomGenerator(int(seed)))
