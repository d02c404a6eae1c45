"""The wind observer as a Drake system: :class:`WindObserver`.

This module owns the observer's ports, state and cached evaluation; its equations are
:func:`~fwemu_drake.models.wind_observer.wind_observer_rates`.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    AIR_MOTION_SIZE,
    COMPENSATOR_STATE_SIZE,
    COMPENSATOR_THRUST,
    GIMBALS,
    VELOCITY,
    multicopter_state_size,
)
from ..models.params import MulticopterParams, validate_multicopter_params
from ..models.wind_observer import WindObserverGains, wind_observer_rates, wind_observer_start
from .port_getters import port_getters


@TemplateSystem.define("WindObserver_")
def WindObserver_(T):
    @port_getters(inputs=("multicopter_state", "compensator_state"), outputs=("wind_estimate",))
    class Impl(LeafSystem_[T]):
        """Estimates the air's velocity at the multicopter inside its drag model (``docs/model.md``).

        .. pydrake_system::

            name: WindObserver
            input_ports:
            - multicopter_state
            - compensator_state
            output_ports:
            - wind_estimate

        - ``multicopter_state`` (15, or 16): the multicopter plant's ``state`` (its velocity and attitude are
          read, as a real vehicle's estimator would give them).
        - ``compensator_state`` (2): ``χ = [T (N), Ṫ (N/s)]``; the thrust enters the predicted velocity.
        - ``wind_estimate`` (9): ``[ŵ (m/s), ŵ̇ (m/s²), ŵ̈ (m/s³)]`` in W
          (:data:`~fwemu_drake.layouts.AirMotion`), to the controller's ``wind_estimate``. ``ŵ`` and ``ŵ̇``
          depend on the state alone; ``ŵ̈`` feeds through from ``multicopter_state``.

        The state (12, :data:`~fwemu_drake.layouts.WindObserverState`) is ``[v̂, z1, z2, z3]``; a default context
        starts at ``v̂ = initial_velocity_m_s``, ``z = 0`` (no wind estimated). Scalar types: float,
        AutoDiffXd, Expression.
        """

        def _construct(self, params: MulticopterParams, gains: WindObserverGains,
                       initial_velocity_m_s=(0.0, 0.0, 0.0), gimbal: str = "two_axis", converter=None):
            LeafSystem_[T].__init__(self, converter)
            if gimbal not in GIMBALS:
                raise ValueError(f"gimbal must be one of {list(GIMBALS)}, got {gimbal!r}")
            self.params = validate_multicopter_params(params)
            self.gains = gains
            self.gimbal = gimbal
            self.initial_velocity_m_s = np.array(initial_velocity_m_s, dtype=float).reshape(3)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", multicopter_state_size(gimbal))
            self._compensator_port = self.DeclareVectorInputPort("compensator_state", COMPENSATOR_STATE_SIZE)
            self.DeclareContinuousState(BasicVector_[T](wind_observer_start(self.initial_velocity_m_s)))
            self._cache = self.DeclareCacheEntry(
                "observer_rates", ValueProducer(allocate=lambda: Value[object](None), calc=self._store_rates),
                {self.all_input_ports_ticket(), self.all_state_ticket()})
            self._estimate_port = self.DeclareVectorOutputPort(
                "wind_estimate", AIR_MOTION_SIZE, self._calc_estimate, {self._cache.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.gains, other.initial_velocity_m_s, other.gimbal,
                            converter=converter)

        def initial_state(self, x_M) -> np.ndarray:
            """The observer's start for the multicopter's state ``x_M``: ``v̂ = v``, no wind estimated (12)."""
            return wind_observer_start(np.asarray(x_M, dtype=float)[VELOCITY])

        def _store_rates(self, context, abstract_value):
            abstract_value.set_value(wind_observer_rates(
                self._state_port.Eval(context), self._compensator_port.Eval(context)[COMPENSATOR_THRUST],
                context.get_continuous_state_vector().CopyToVector(), self.params, self.gains))

        def _calc_estimate(self, context, output):
            rates, estimate = self._cache.Eval(context)
            output.SetFromVector(estimate)

        def DoCalcTimeDerivatives(self, context, derivatives):
            rates, estimate = self._cache.Eval(context)
            derivatives.get_mutable_vector().SetFromVector(rates)

    return Impl


WindObserver = WindObserver_[None]
