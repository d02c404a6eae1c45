"""Builders for what the multicopter's controller reads: sampled noisy measurements, their latency, the estimator.

This module owns :func:`add_sensing`, which wires a ``RandomSource`` into
:class:`~fwemu_drake.systems.state_measurement.StateMeasurement`, Drake's ``DiscreteTimeDelay`` for the latency,
and :class:`~fwemu_drake.systems.state_estimator.StateEstimator` (the ``estimated`` mode), and
:func:`start_sensing`, which seeds the noise and fills the delay with the start. The equations are
:mod:`~fwemu_drake.models.sensing`.
"""

import dataclasses

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import DiscreteTimeDelay, RandomSource

from ..layouts import MULTICOPTER_STATE_SIZE, SENSOR_NOISE_SIZE
from ..models.params import MulticopterParams
from ..models.sensing import standard_deviations
from ..scenario.schema import Sensing
from ..systems import StateEstimator, StateMeasurement
from ..systems.state_measurement import MEASUREMENT_GROUP, SAMPLE_TIME_GROUP
from .weather import seed_random_source


@dataclasses.dataclass
class SensingBlocks:
    """The sensing chain's blocks; ``state_port`` is what the controller reads."""

    noise: RandomSource
    measurement: StateMeasurement
    delay: DiscreteTimeDelay | None
    """With a latency, the measurement's delay; its timestamp's is ``time_delay``."""
    time_delay: DiscreteTimeDelay | None
    estimator: StateEstimator | None
    state_port: OutputPort
    seed: int


def add_sensing(builder: DiagramBuilder, sensing: Sensing, params: MulticopterParams, plant_state_port: OutputPort,
                initial_state: np.ndarray) -> SensingBlocks:
    """Adds ``sensor_noise``, ``state_measurement``, ``measurement_delay`` (with a latency) and ``state_estimator``
    (in the ``estimated`` mode; its ``thrust``, ``torque`` and ``gimbal_rate`` inputs are left for the caller to
    wire from the compensator and the controller). ``initial_state`` (15) is the start, which the hold, the
    delay and the estimator begin at."""
    period = sensing.sample_period_s
    noise = builder.AddNamedSystem("sensor_noise", RandomSource(RandomDistribution.kGaussian, SENSOR_NOISE_SIZE, period))
    n = sensing.noise
    sigma = standard_deviations(n.position_m, n.velocity_m_s, n.attitude_deg, n.angular_velocity_deg_s,
                                n.gimbal_angle_deg)
    measurement = builder.AddNamedSystem("state_measurement", StateMeasurement(period, sigma, initial_state))
    builder.Connect(plant_state_port, measurement.get_multicopter_state_input_port())
    builder.Connect(noise.get_output_port(), measurement.get_noise_input_port())
    port, time_port = measurement.get_measured_state_output_port(), measurement.get_sample_time_output_port()
    delay = time_delay = None
    periods = int(round(sensing.latency_s / period))
    if periods > 0:
        # The delay samples the measurement before the measurement's own update at the same instant, which is
        # one period already: so periods − 1 steps make a sample arrive latency_s after it was taken. The
        # timestamp is delayed with its measurement, so they stay paired.
        steps = periods - 1
        delay = builder.AddNamedSystem("measurement_delay", DiscreteTimeDelay(period, steps, MULTICOPTER_STATE_SIZE))
        time_delay = builder.AddNamedSystem("sample_time_delay", DiscreteTimeDelay(period, steps, 1))
        builder.Connect(port, delay.get_input_port())
        builder.Connect(time_port, time_delay.get_input_port())
        port, time_port = delay.get_output_port(), time_delay.get_output_port()
    estimator = None
    if sensing.mode == "estimated":
        estimator = builder.AddNamedSystem("state_estimator", StateEstimator(params, sensing.estimator, initial_state))
        builder.Connect(port, estimator.get_measured_state_input_port())
        builder.Connect(time_port, estimator.get_sample_time_input_port())
        port = estimator.get_estimated_state_output_port()
    return SensingBlocks(noise, measurement, delay, time_delay, estimator, port, sensing.seed)


def start_sensing(blocks: SensingBlocks, root_context: Context, start: np.ndarray) -> None:
    """Seeds the sensors' noise from the scenario's seed and puts the start ``x_M`` (15) into the chain: the
    held measurement, the delay (noise-free, taken at t = 0) and the estimate."""
    seed_random_source(blocks.noise, root_context, blocks.seed)
    measurement = blocks.measurement.GetMyMutableContextFromRoot(root_context)
    measurement.get_mutable_discrete_state(MEASUREMENT_GROUP).SetFromVector(start)
    measurement.get_mutable_discrete_state(SAMPLE_TIME_GROUP).SetFromVector([0.0])
    if blocks.delay is not None:
        context = blocks.delay.GetMyMutableContextFromRoot(root_context)
        context.SetDiscreteState(np.tile(start, context.get_discrete_state_vector().size() // MULTICOPTER_STATE_SIZE))
        time_context = blocks.time_delay.GetMyMutableContextFromRoot(root_context)
        time_context.SetDiscreteState(np.zeros(time_context.get_discrete_state_vector().size()))  # taken at t = 0
    if blocks.estimator is not None:
        blocks.estimator.GetMyMutableContextFromRoot(root_context).SetContinuousState(start)
