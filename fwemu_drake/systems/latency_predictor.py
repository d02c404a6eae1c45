"""The flight software's latency predictor: the state it reads, brought up to the tick with the model.

This module owns :class:`LatencyPredictor`. Its equations are :func:`~fwemu_drake.models.sampled.predicted_state`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import AIR_MOTION_SIZE, AIR_VELOCITY, COMMAND_SIZE, MULTICOPTER_STATE_SIZE, THRUST
from ..models.params import MulticopterParams
from ..models.sampled import predicted_state
from .port_getters import port_getters



def _time_value(t: object) -> float:
    """A time (s) as a float: AutoDiffXd and Expression contexts carry it as their scalar, which times never
    differentiate."""
    return float(t.value()) if hasattr(t, "value") else float(t)


@TemplateSystem.define("LatencyPredictor_")
def LatencyPredictor_(T):
    @port_getters(inputs=("delayed_state", "thrust", "torque", "gimbal_rate", "state_time", "wind_estimate"),
                  outputs=("state",))
    class Impl(LeafSystem_[T]):
        """Propagates the state the software reads, up to ``latency_s`` old, to the present with the nominal
        model.

        .. pydrake_system::

            name: LatencyPredictor
            input_ports:
            - delayed_state
            - thrust
            - torque
            - gimbal_rate
            - state_time
            - wind_estimate (optional)
            output_ports:
            - state

        - ``delayed_state`` (15): the multicopter state (or its estimate) the software read.
        - ``thrust`` (1, N), ``torque`` (3, N·m), ``gimbal_rate`` (2, rad/s): the commands the vehicle holds
          (:class:`~fwemu_drake.systems.command_hold.CommandHold`'s outputs).
        - ``state_time`` (1, s): the time the state read is of. The state is propagated over its own age,
          ``t − state_time``, up to ``latency_s`` (the start's, before the first state read, is of t = 0).
        - ``wind_estimate`` (9; only when built ``windy``): the wind observer's ``[ŵ, ŵ̇, ŵ̈]`` (m/s…, W). The
          propagation's drag then acts in the air ``ŵ`` the block took at its last tick (0 before the first),
          held over the horizon; the output does not feed through from this input, so the observer may read
          the predicted state.
        - ``derivative``: on floats, a compiled ``ẋ_M(x_M, [T, τ, gimbal rates])`` of the same model to propagate
          with instead of the Python one (:mod:`~fwemu_drake.run.fast.flight_software`); None: the model's.
        - ``state`` (15): ``delayed_state`` propagated over its age by RK4 on the nominal model in still air (or
          in ``ŵ``), under the commands held over that time (:func:`~fwemu_drake.models.sampled.predicted_state`).

        Its discrete state keeps the time of its last tick and the commands of the last ``⌈latency/period⌉ + 1``
        periods, newest first, updated at the ticks (every ``period_s`` when ``clocked``, the default; otherwise
        when its caller forces an update); before ``t = 0`` they are ``initial_command``. It computes on
        floats and AutoDiffXd (times as floats); its Expression form exists but cannot take a time's value.
        """

        def _construct(self, params: MulticopterParams, period_s: float, latency_s: float,
                       initial_command=None, clocked: bool = True, derivative=None, windy: bool = False,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params, self.period_s, self.latency_s = params, float(period_s), float(latency_s)
            self.clocked, self.windy = bool(clocked), bool(windy)
            self.derivative = derivative
            self._derivative = derivative if T == float else None
            self.initial_command = (np.zeros(COMMAND_SIZE) if initial_command is None
                                    else np.asarray(initial_command, dtype=float).reshape(COMMAND_SIZE))
            self.periods_kept = int(np.ceil(self.latency_s / self.period_s - 1e-9)) + 1
            self._state_in = self.DeclareVectorInputPort("delayed_state", MULTICOPTER_STATE_SIZE)
            self._thrust_in = self.DeclareVectorInputPort("thrust", 1)
            self._torque_in = self.DeclareVectorInputPort("torque", 3)
            self._rate_in = self.DeclareVectorInputPort("gimbal_rate", 2)
            self._time_in = self.DeclareVectorInputPort("state_time", 1)
            self._wind_in = self.DeclareVectorInputPort("wind_estimate", AIR_MOTION_SIZE) if self.windy else None
            self._state_index = self.DeclareDiscreteState(BasicVector_[T](
                np.concatenate([[0.0], np.tile(self.initial_command, self.periods_kept)])))
            self._wind_index = self.DeclareDiscreteState(AIR_VELOCITY.stop) if self.windy else None
            if self.clocked:
                self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._tick)
            else:
                self.DeclareForcedDiscreteUpdateEvent(self._tick)
            # Not the wind: the tick's copy of it, which breaks the observer's loop.
            read = (self._state_in, self._thrust_in, self._torque_in, self._rate_in, self._time_in)
            self.DeclareVectorOutputPort("state", MULTICOPTER_STATE_SIZE, self._calc_state, prerequisites_of_calc={
                self.time_ticket(), self.xd_ticket(), *(port.ticket() for port in read)})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.period_s, other.latency_s, other.initial_command,
                            other.clocked, other.derivative, other.windy, converter=converter)

        def _command(self, context) -> np.ndarray:
            return np.concatenate([[self._thrust_in.Eval(context)[THRUST]], self._torque_in.Eval(context),
                                   self._rate_in.Eval(context)])

        def _tick(self, context, discrete_state):
            kept = context.get_discrete_state(self._state_index).CopyToVector()
            history = np.concatenate([self._command(context), kept[1:1 + COMMAND_SIZE * (self.periods_kept - 1)]])
            discrete_state.get_mutable_vector(self._state_index).SetFromVector(
                np.concatenate([[context.get_time()], history]))
            if self.windy:
                discrete_state.get_mutable_vector(self._wind_index).SetFromVector(
                    self._wind_in.Eval(context)[AIR_VELOCITY])

        def _calc_state(self, context, output):
            kept = context.get_discrete_state(self._state_index).CopyToVector()
            last = _time_value(kept[0])
            history = kept[1:].reshape(self.periods_kept, COMMAND_SIZE)
            commands = [(last, self._command(context))]
            commands += [(last - (j + 1) * self.period_s, history[j]) for j in range(self.periods_kept)]
            now = _time_value(context.get_time())
            age = now - _time_value(self._time_in.Eval(context).item())
            wind = context.get_discrete_state(self._wind_index).CopyToVector() if self.windy else None
            output.SetFromVector(predicted_state(self._state_in.Eval(context), commands,
                                                 min(self.latency_s, max(age, 0.0)), now, self.params,
                                                 self._derivative, wind))

    return Impl


LatencyPredictor = LatencyPredictor_[None]
