"""The flight software's hold: the commands it sends the vehicle, one per period.

This module owns :class:`CommandHold`, the boundary between the sampled law (software) and the continuous
multicopter (physics). Its equations are :func:`~fwemu_drake.models.sampled.held_commands`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    COMMAND_HOLD_STATE_SIZE,
    COMPENSATOR_STATE_SIZE,
    HOLD_GIMBAL_RATE,
    HOLD_PREVIOUS_GIMBAL_RATE,
    HOLD_PREVIOUS_THRUST_ACCEL,
    HOLD_PREVIOUS_TORQUE,
    HOLD_STARTED,
    HOLD_THRUST,
    HOLD_THRUST_ACCEL,
    HOLD_TORQUE,
    THRUST,
)
from ..models.dfl import HOLDS
from ..models.sampled import held_commands
from .port_getters import port_getters


@TemplateSystem.define("CommandHold_")
def CommandHold_(T):
    @port_getters(
        inputs=("thrust_second_derivative", "compensator_state", "torque", "gimbal_rate"),
        outputs=("thrust", "torque", "gimbal_rate", "thrust_second_derivative"),
    )
    class Impl(LeafSystem_[T]):
        """Samples the law every ``period_s`` and holds its commands until the next tick, as flight software does.

        .. pydrake_system::

            name: CommandHold
            input_ports:
            - thrust_second_derivative
            - compensator_state
            - torque
            - gimbal_rate
            output_ports:
            - thrust
            - torque
            - gimbal_rate
            - thrust_second_derivative

        - ``thrust_second_derivative`` (1, input): the law's ``T̈`` (N/s²); ``compensator_state`` (2, input):
          ``χ = [T (N), Ṫ (N/s)]``; ``torque`` (3, input): the law's body torque (N·m); ``gimbal_rate``
          (2, input): its gimbal rates (rad/s). Read only at the ticks ``t_k = k · period_s``.
        - ``thrust`` (1), ``torque`` (3), ``gimbal_rate`` (2): the held commands the vehicle receives
          (``hold``: ``zero_order`` or ``predictive``, :func:`~fwemu_drake.models.sampled.held_commands`).
        - ``thrust_second_derivative`` (1): the held ``T̈`` (with ``predictive``, extrapolated to the middle of
          the period), which the compensator integrates exactly over the period (a double integrator under a
          constant input).

        ``clocked`` (the default) ticks it every ``period_s`` from ``t = 0`` (a periodic discrete update);
        otherwise its caller ticks it (a forced discrete update, as
        :class:`~fwemu_drake.run.boundary.FlightSoftware` does at each of its ticks).

        The state (:data:`~fwemu_drake.layouts.COMMAND_HOLD_STATE_SIZE`, ``HOLD_*`` in
        :mod:`~fwemu_drake.layouts`) is discrete; a default context holds ``initial_thrust_N`` and zero
        torque and rates until the first tick at ``t = 0``. It computes on floats and AutoDiffXd; its
        Expression form exists, but its update branches on whether a tick has run.
        """

        def _construct(self, period_s: float, hold: str = "predictive", initial_thrust_N: float = 0.0,
                       clocked: bool = True, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if hold not in HOLDS:
                raise ValueError(f"CommandHold: hold must be one of {HOLDS}, got {hold!r}")
            self.period_s, self.hold, self.initial_thrust_N = float(period_s), hold, float(initial_thrust_N)
            self.clocked = bool(clocked)
            self._thrust_accel_in = self.DeclareVectorInputPort("thrust_second_derivative", 1)
            self._chi_in = self.DeclareVectorInputPort("compensator_state", COMPENSATOR_STATE_SIZE)
            self._torque_in = self.DeclareVectorInputPort("torque", 3)
            self._rate_in = self.DeclareVectorInputPort("gimbal_rate", 2)
            initial = np.zeros(COMMAND_HOLD_STATE_SIZE)
            initial[HOLD_THRUST] = self.initial_thrust_N
            self._state_index = self.DeclareDiscreteState(BasicVector_[T](initial))
            if self.clocked:
                self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._tick)
            else:
                self.DeclareForcedDiscreteUpdateEvent(self._tick)
            for name, rows in (("thrust", slice(HOLD_THRUST, HOLD_THRUST + 1)), ("torque", HOLD_TORQUE),
                               ("gimbal_rate", HOLD_GIMBAL_RATE),
                               ("thrust_second_derivative", slice(HOLD_THRUST_ACCEL, HOLD_THRUST_ACCEL + 1))):
                self.DeclareVectorOutputPort(name, rows.stop - rows.start, self._copier(rows),
                                             prerequisites_of_calc={self.xd_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.period_s, other.hold, other.initial_thrust_N, other.clocked,
                            converter=converter)

        def _copier(self, rows: slice):
            def copy(context, output):
                output.SetFromVector(context.get_discrete_state(self._state_index).CopyToVector()[rows])
            return copy

        def _tick(self, context, discrete_state):
            state = context.get_discrete_state(self._state_index).CopyToVector()
            thrust_accel = self._thrust_accel_in.Eval(context)[THRUST]
            torque, rate = self._torque_in.Eval(context), self._rate_in.Eval(context)
            started = state[HOLD_STARTED] != 0.0
            previous = ((state[HOLD_PREVIOUS_THRUST_ACCEL], state[HOLD_PREVIOUS_TORQUE],
                         state[HOLD_PREVIOUS_GIMBAL_RATE]) if started else (thrust_accel, torque, rate))
            held_accel, thrust, held_torque, held_rate = held_commands(
                self.hold, self.period_s, thrust_accel, self._chi_in.Eval(context), torque, rate, *previous)
            updated = np.array(state)
            updated[HOLD_THRUST], updated[HOLD_TORQUE], updated[HOLD_GIMBAL_RATE] = thrust, held_torque, held_rate
            updated[HOLD_THRUST_ACCEL] = held_accel
            updated[HOLD_PREVIOUS_THRUST_ACCEL] = thrust_accel
            updated[HOLD_PREVIOUS_TORQUE], updated[HOLD_PREVIOUS_GIMBAL_RATE] = torque, rate
            updated[HOLD_STARTED] = 1.0
            discrete_state.get_mutable_vector(self._state_index).SetFromVector(updated)

    return Impl


CommandHold = CommandHold_[None]
