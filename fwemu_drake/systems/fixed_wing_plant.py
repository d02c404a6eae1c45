"""The fixed-wing aircraft as a Drake system: :class:`FixedWingPlant`.

This module owns the plant's ports, state and caching; its equations are
:func:`~fwemu_drake.models.fixed_wing.fixed_wing_state_derivative` and
:func:`~fwemu_drake.models.aerodynamics.air_data_of_state`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import AIR_DATA_SIZE, FIXED_WING_CONTROL_SIZE
from ..models.aerodynamics import air_data_of_state
from ..models.fixed_wing import actuated_state, fixed_wing_constants, fixed_wing_state_derivative, trim_level_flight
from ..models.params import FixedWingParams, load_fixed_wing_params, validate_fixed_wing_params
from .port_getters import port_getters


@TemplateSystem.define("FixedWingPlant_")
def FixedWingPlant_(T):
    @port_getters(inputs=("control", ("wind_velocity", "optional")), outputs=("state", "air_data"))
    class Impl(LeafSystem_[T]):
        """The fixed-wing aircraft (Zivko Edge 540 by default; model in ``docs/model.md``).

        .. pydrake_system::

            name: FixedWingPlant
            input_ports:
            - control
            - wind_velocity (optional)
            output_ports:
            - state
            - air_data

        - ``control`` (4): the pilot's ``[F, δa, δe, δr]``: thrust along body x
          (N), aileron, elevator, rudder (rad). Positive δe is trailing edge down
          (nose down); positive δa rolls the right wing down. With actuators
          (the default) it is their command; without, the input ``u_A`` itself.
        - ``wind_velocity`` (3, optional): wind in W (m/s); zero when unconnected.
        - ``state`` (13, or 21 with actuators): ``p_WA`` (m, W), ``q_WA`` (scalar
          first, unit norm on output), ``v_A`` (m/s, body FLU), ``ω_A`` (rad/s,
          body FLU); then the actuators' outputs ``u_A`` (N, rad) and their rates
          (:data:`~fwemu_drake.layouts.ActuatedFixedWingState`). Each actuator is
          of second order, ``ü = ω_n² (u_cmd − u) − 2 ζ ω_n u̇``
          (``params.actuators``).
        - ``air_data`` (3): airspeed V (m/s), angle of attack α, sideslip β (rad)
          relative to the air; depends on the state and the wind (direct
          feedthrough from ``wind_velocity``).

        ``default_state`` (13 or 21) is the state of a default context; by default
        the wings-level trim for δe = −0.05 rad at the origin, heading +x (with
        the actuators at rest on the trim input). ``actuators=False`` gives the
        paper's aircraft, whose inputs act directly.
        Scalar types: float, AutoDiffXd, Expression.
        """

        def _construct(self, params: FixedWingParams | None = None, default_state=None, actuators: bool = True,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self.actuators = bool(actuators)
            self._constants = fixed_wing_constants(self.params, self.actuators)
            size = self._constants.state_size
            if default_state is None:
                trim = trim_level_flight(self.params, elevator_rad=-0.05)
                default_state = actuated_state(trim.state, trim.control) if self.actuators else trim.state
            self.default_state = np.array(default_state, dtype=float).reshape(size)
            self._control_port = self.DeclareVectorInputPort("control", FIXED_WING_CONTROL_SIZE)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            state_index = self.DeclareContinuousState(BasicVector_[T](self.default_state), 0, 0, size)
            self._state_port = self.DeclareStateOutputPort("state", state_index)
            self._air_data_port = self.DeclareVectorOutputPort(
                "air_data", AIR_DATA_SIZE, self._calc_air_data,
                prerequisites_of_calc={self.all_state_ticket(), self._wind_port.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.default_state, other.actuators, converter=converter)

        def _wind(self, context) -> np.ndarray:
            if self._wind_port.HasValue(context):
                return self._wind_port.Eval(context)
            return np.zeros(3)

        def _calc_air_data(self, context, output: BasicVector_[T]):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(air_data_of_state(x, self._wind(context)))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            xdot = fixed_wing_state_derivative(x, self._control_port.Eval(context), self._wind(context),
                                               self._constants)
            derivatives.get_mutable_vector().SetFromVector(xdot)

    return Impl


FixedWingPlant = FixedWingPlant_[None]
