"""PX4's cascaded multicopter controller as a Drake system, a baseline for the DFL law: :class:`Px4CascadeController`.

This module owns the block's ports, its continuous state (the cascade's integrals and filters), its start and its
cached evaluation; the law is :func:`~fwemu_drake.models.px4_cascade.px4_cascade`.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector_, Context, EventStatus, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import CAMERA_REFERENCE_SIZE, MULTICOPTER_STATE_SIZE, PX4_CASCADE_STATE_SIZE
from ..models.params import MulticopterParams
from ..models.px4_cascade import Px4Gains, px4_cascade, px4_cascade_start
from .float_evaluation import cached_slice_output, float_vector
from .port_getters import port_getters

_SIZES = {"thrust": 1, "torque": 3, "gimbal_rate": 2, "thrust_state": 2}
"""The outputs, in the order of the cached evaluation ``[f, M, φ̇_G, θ̇_G, f, ḟ, ẋ_c]``."""
_STATE_RATE = slice(sum(_SIZES.values()), sum(_SIZES.values()) + PX4_CASCADE_STATE_SIZE)


@TemplateSystem.define("Px4CascadeController_")
def Px4CascadeController_(T):
    @port_getters(inputs=("reference", "multicopter_state"),
                  outputs=("thrust", "torque", "gimbal_rate", "thrust_state"))
    class Impl(LeafSystem_[T]):
        """PX4's cascaded position – velocity – attitude – rate controller: the thrust and the body torque that
        track the camera's position, the yaw setpoint and the gimbal's rates that hold its attitude.

        .. pydrake_system::

            name: Px4CascadeController
            input_ports:
            - reference
            - multicopter_state
            output_ports:
            - thrust
            - torque
            - gimbal_rate
            - thrust_state

        - ``reference`` (25): the camera reference ``v_MC``; it reads the position, velocity, acceleration and
          jerk, and the camera's attitude and rate.
        - ``multicopter_state`` (15): ``x_M``, the two-axis gimbal's.
        - ``thrust`` (1): the collective thrust ``f`` (N), straight to the multicopter.
        - ``torque`` (3): ``M`` (N·m, body FLU), its yaw low-passed.
        - ``gimbal_rate`` (2): ``[φ̇_G, θ̇_G]`` (rad/s).
        - ``thrust_state`` (2): ``[f (N), ḟ (N/s)]``, the thrust and its rate along its model: what a run logs
          and checks in the compensator's place.

        Its continuous state (:data:`~fwemu_drake.layouts.PX4_CASCADE_STATE_SIZE`, the ``PX4_*`` slices) holds
        the velocity and rate loops' integrals and the filters. An initialization event sets it from the inputs
        at the simulation's start (:func:`~fwemu_drake.models.px4_cascade.px4_cascade_start`): its filters and
        (with ``start_thrust_N``) its integrals settled in the start's steady flight. All outputs and the state's rate come from one cached evaluation per
        context. It computes on floats (AutoDiffXd inputs are read as their values).

        Args:
            params: the multicopter (mass, inertia, gravity, rotors, speed limit).
            gains: PX4's gains (default: ``Px4Gains()``, its defaults with the rate loop scaled; the stage passes
                :func:`~fwemu_drake.models.px4_cascade.px4_gains_for`, configured for the vehicle).
            heading_sign: the start's branch of the body's heading (``InitialState.heading_sign``).
            start_thrust_N: the start's collective thrust (N): its integrals start settled in the start's steady
                flight (:func:`~fwemu_drake.models.px4_cascade.px4_cascade_start`); None: they start at zero.
        """

        def _construct(self, params: MulticopterParams, gains: Px4Gains | None = None, heading_sign: float = 1.0,
                       start_thrust_N: float | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params, self.gains, self.heading_sign = params, gains or Px4Gains(), float(heading_sign)
            self.start_thrust_N = start_thrust_N
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self.DeclareContinuousState(BasicVector_[T](np.zeros(PX4_CASCADE_STATE_SIZE)))
            self._cache = self.DeclareCacheEntry(
                "px4_cascade", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_control),
                {self.all_input_ports_ticket(), self.all_state_ticket()})
            offset = 0
            for name, size in _SIZES.items():
                self.DeclareVectorOutputPort(name, size, cached_slice_output(self._cache, offset, size),
                                             prerequisites_of_calc={self._cache.ticket()})
                offset += size
            self.DeclareInitializationUnrestrictedUpdateEvent(self._start)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.gains, other.heading_sign, other.start_thrust_N,
                            converter=converter)

        def _inputs(self, context) -> tuple[np.ndarray, np.ndarray]:
            return float_vector(self._state_port.Eval(context)), float_vector(self._reference_port.Eval(context))

        def start_state(self, context: Context) -> np.ndarray:
            """The state its start puts in ``context`` (its own), from the inputs there."""
            x_M, reference = self._inputs(context)
            return px4_cascade_start(x_M, reference, self.params, self.gains, self.heading_sign,
                                     self.start_thrust_N)

        def set_start(self, context: Context) -> None:
            """Puts its start into ``context`` (its own) now, as the initialization event will: for a caller
            that reads its commands before the simulator initializes (the lagged rotors' start)."""
            context.SetContinuousState(self.start_state(context))

        def _start(self, context, state):
            state.get_mutable_continuous_state().SetFromVector(self.start_state(context))
            return EventStatus.Succeeded()

        def _calc_control(self, context, abstract_value):
            x_M, reference = self._inputs(context)
            x_c = float_vector(context.get_continuous_state_vector().CopyToVector())
            thrust, torque, gimbal_rate, thrust_rate, state_rate = px4_cascade(
                x_M, reference, x_c, self.params, self.gains, self.heading_sign)
            abstract_value.set_value(np.concatenate([[thrust], torque, gimbal_rate, [thrust, thrust_rate],
                                                     state_rate]))

        def DoCalcTimeDerivatives(self, context, derivatives):
            derivatives.get_mutable_vector().SetFromVector(self._cache.Eval(context)[_STATE_RATE])

    return Impl


Px4CascadeController = Px4CascadeController_[None]
