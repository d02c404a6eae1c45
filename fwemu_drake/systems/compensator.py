"""The dynamic compensator: a double integrator on the thrust.

This module owns :class:`DynamicCompensator`, whose state ``χ = [T, Ṫ]`` turns
the thrust from an input of the multicopter into a state of the extended
system ``f̂_M`` (17 numbers, 16 degrees of freedom), so that it first appears
in the fourth derivative of the position.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE


@TemplateSystem.define("DynamicCompensator_")
def DynamicCompensator_(T):
    class Impl(LeafSystem_[T]):
        """Double integrator ``T̈ = u`` whose output is the thrust.

        .. pydrake_system::

            name: DynamicCompensator
            input_ports:
            - thrust_second_derivative
            output_ports:
            - thrust
            - state

        - ``thrust_second_derivative`` (1): ``T̈`` (N/s²).
        - ``thrust`` (1): ``T = χ₁`` (N); no direct feedthrough.
        - ``state`` (2): ``χ = [T (N), Ṫ (N/s)]``.

        A default context starts at ``[initial_thrust_N, initial_thrust_rate_N_s]``.
        """

        def _construct(self, initial_thrust_N: float = 0.0, initial_thrust_rate_N_s: float = 0.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.initial_thrust_N = float(initial_thrust_N)
            self.initial_thrust_rate_N_s = float(initial_thrust_rate_N_s)
            self._input_port = self.DeclareVectorInputPort("thrust_second_derivative", 1)
            state_index = self.DeclareContinuousState(
                BasicVector_[T](np.array([self.initial_thrust_N, self.initial_thrust_rate_N_s])), 1, 1, 0
            )
            self._thrust_port = self.DeclareVectorOutputPort(
                "thrust", 1, self._calc_thrust, prerequisites_of_calc={self.all_state_ticket()}
            )
            self._state_port = self.DeclareStateOutputPort("state", state_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.initial_thrust_N, other.initial_thrust_rate_N_s, converter=converter)

        def get_thrust_second_derivative_input_port(self):
            """Returns the ``thrust_second_derivative`` input port."""
            return self._input_port

        def get_thrust_output_port(self):
            """Returns the ``thrust`` output port."""
            return self._thrust_port

        def get_state_output_port(self):
            """Returns the ``state`` output port."""
            return self._state_port

        def _calc_thrust(self, context, output: BasicVector_[T]):
            output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(COMPENSATOR_THRUST))

        def DoCalcTimeDerivatives(self, context, derivatives):
            chi = context.get_continuous_state_vector().CopyToVector()
            (thrust_accel,) = self._input_port.Eval(context)
            derivatives.get_mutable_vector().SetFromVector(np.array([chi[COMPENSATOR_THRUST_RATE], thrust_accel]))

    return Impl


DynamicCompensator = DynamicCompensator_[None]
