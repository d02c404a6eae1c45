"""The multicopter's sensors as a Drake system: :class:`StateMeasurement`.

This module owns the sampled measurement's ports and discrete state; the noise model is
:func:`~fwemu_drake.models.sensing.measured_state`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import MULTICOPTER_STATE_SIZE, SENSOR_NOISE_SIZE
from ..models.sensing import measured_state
from .port_getters import port_getters

MEASUREMENT_GROUP, SAMPLE_TIME_GROUP = 0, 1
"""The discrete state's groups: the held measurement (15) and its sample time (1)."""


@TemplateSystem.define("StateMeasurement_")
def StateMeasurement_(T):
    @port_getters(inputs=("multicopter_state", "noise"), outputs=("measured_state", "sample_time"))
    class Impl(LeafSystem_[T]):
        """Samples the multicopter's state every ``period_s`` with additive Gaussian noise, and holds it.

        .. pydrake_system::

            name: StateMeasurement
            input_ports:
            - multicopter_state
            - noise
            output_ports:
            - measured_state
            - sample_time

        - ``multicopter_state`` (15): the plant's two-axis ``state``.
        - ``noise`` (14): standard normal samples (:data:`~fwemu_drake.layouts.SensorNoiseSample`), e.g. from a
          ``RandomSource`` of the same period; scaled here by ``sigma``.
        - ``measured_state`` (15): the last sample, held (no direct feedthrough).
        - ``sample_time`` (1): when it was taken (s): its timestamp, delayed with it, tells an estimator its age.

        ``sigma`` (14) are the standard deviations (m, rad, m/s, rad/s, rad; see
        :func:`~fwemu_drake.models.sensing.standard_deviations`). The discrete state starts at
        ``initial_measurement`` (the start, noise-free), so the first period holds no zeros. Scalar types:
        float, AutoDiffXd, Expression.
        """

        def _construct(self, period_s: float, sigma, initial_measurement, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.period_s = float(period_s)
            self.sigma = np.array(sigma, dtype=float).reshape(SENSOR_NOISE_SIZE)
            self.initial_measurement = np.array(initial_measurement, dtype=float).reshape(MULTICOPTER_STATE_SIZE)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self._noise_port = self.DeclareVectorInputPort("noise", SENSOR_NOISE_SIZE)
            index = self.DeclareDiscreteState(BasicVector_[T](self.initial_measurement))
            time_index = self.DeclareDiscreteState(BasicVector_[T](np.zeros(1)))
            self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._sample)
            self._measured_port = self.DeclareStateOutputPort("measured_state", index)
            self._time_port = self.DeclareStateOutputPort("sample_time", time_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.period_s, other.sigma, other.initial_measurement, converter=converter)

        def _sample(self, context, discrete_state):
            discrete_state.get_mutable_vector(MEASUREMENT_GROUP).SetFromVector(measured_state(
                self._state_port.Eval(context), self._noise_port.Eval(context), self.sigma))
            discrete_state.get_mutable_vector(SAMPLE_TIME_GROUP).SetFromVector([context.get_time()])
            return EventStatus.Succeeded()

    return Impl


StateMeasurement = StateMeasurement_[None]
