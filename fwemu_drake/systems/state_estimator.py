"""The multicopter's on-board state estimator as a Drake system: :class:`StateEstimator`.

This module owns the estimator's ports and continuous state; its equations are
:func:`~fwemu_drake.models.sensing.estimator_rates`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import MULTICOPTER_STATE_SIZE, THRUST

SAMPLE_TIME = 0
"""The one entry of the ``sample_time`` port (s)."""
from ..models.params import MulticopterParams, validate_multicopter_params
from ..models.sensing import EstimatorRates, estimator_rates
from .port_getters import port_getters


@TemplateSystem.define("StateEstimator_")
def StateEstimator_(T):
    @port_getters(
        inputs=("measured_state", "sample_time", "thrust", "torque", "gimbal_rate"),
        outputs=("estimated_state",),
    )
    class Impl(LeafSystem_[T]):
        """Filters the measurements with the nominal model, as a real vehicle's estimator would (``docs/model.md``).

        .. pydrake_system::

            name: StateEstimator
            input_ports:
            - measured_state
            - sample_time
            - thrust
            - torque
            - gimbal_rate
            output_ports:
            - estimated_state

        - ``measured_state`` (15): from :class:`StateMeasurement`, possibly delayed.
        - ``sample_time`` (1): its timestamp (s), delayed with it: the measurement is carried forward by its age
          ``t − sample_time`` (:func:`~fwemu_drake.models.sensing.estimator_rates`).
        - ``thrust`` (1): the compensator's thrust ``T`` (N). ``torque`` (3): the controller's ``τ`` (N·m,
          body). ``gimbal_rate`` (2): the controller's joint rates (rad/s).
        - ``estimated_state`` (15): the estimate, to the controller's ``multicopter_state``; a function of the
          state alone (no direct feedthrough, so the loop through the controller has no algebraic loop).

        The state starts at ``initial_state`` (the start). Scalar types: float, AutoDiffXd, Expression.
        """

        def _construct(self, params: MulticopterParams, rates: EstimatorRates, initial_state, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_multicopter_params(params)
            self.rates = rates
            self.initial_state = np.array(initial_state, dtype=float).reshape(MULTICOPTER_STATE_SIZE)
            self._measured_port = self.DeclareVectorInputPort("measured_state", MULTICOPTER_STATE_SIZE)
            self._sample_time_port = self.DeclareVectorInputPort("sample_time", 1)
            self._thrust_port = self.DeclareVectorInputPort("thrust", 1)
            self._torque_port = self.DeclareVectorInputPort("torque", 3)
            self._gimbal_rate_port = self.DeclareVectorInputPort("gimbal_rate", 2)
            index = self.DeclareContinuousState(BasicVector_[T](self.initial_state))
            self._estimate_port = self.DeclareStateOutputPort("estimated_state", index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.rates, other.initial_state, converter=converter)

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetFromVector(estimator_rates(
                context.get_continuous_state_vector().CopyToVector(), self._measured_port.Eval(context),
                self._thrust_port.Eval(context)[THRUST], self._torque_port.Eval(context),
                self._gimbal_rate_port.Eval(context), self.params, self.rates,
                context.get_time() - self._sample_time_port.Eval(context)[SAMPLE_TIME]))

    return Impl


StateEstimator = StateEstimator_[None]
