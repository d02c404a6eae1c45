"""The dynamic compensator: a double integrator on the thrust.

This module owns :class:`DynamicCompensator`, whose state ``χ = [T, Ṫ]`` turns
the thrust from an input of the multicopter into a state of the extended
system ``f̂_M`` (17 numbers, 16 degrees of freedom), so that it first appears
in the fourth derivative of the position.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import COMPENSATOR_THRUST, COMPENSATOR_THRUST_RATE, THRUST
from .port_getters import port_getters


@TemplateSystem.define("DynamicCompensator_")
def DynamicCompensator_(T):
    @port_getters(
        inputs=("thrust_second_derivative", ("realised_thrust", "with anti-windup only")),
        outputs=("thrust", "state"),
    )
    class Impl(LeafSystem_[T]):
        """Double integrator ``T̈ = u`` whose output is the thrust.

        .. pydrake_system::

            name: DynamicCompensator
            input_ports:
            - thrust_second_derivative
            - realised_thrust (only with anti-windup)
            output_ports:
            - thrust
            - state

        - ``thrust_second_derivative`` (1): ``T̈`` (N/s²).
        - ``thrust`` (1): ``T = χ₁`` (N); no direct feedthrough.
        - ``state`` (2): ``χ = [T (N), Ṫ (N/s)]``.

        - ``realised_thrust`` (1): with ``anti_windup_gains = (l₁, l₂)``, the collective thrust the actuators
          realise of the command (N). The state then follows it, ``χ̇ = [χ₂ + l₁ (T_r − χ₁), u + l₂ (T_r −
          χ₁)]`` (back-calculation), so that under saturation it does not run away from the rotors' thrust;
          where ``T_r = χ₁`` (no saturation) the block is the double integrator.

        A default context starts at ``[initial_thrust_N, initial_thrust_rate_N_s]``.
        """

        def _construct(self, initial_thrust_N: float = 0.0, initial_thrust_rate_N_s: float = 0.0,
                       anti_windup_gains=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.initial_thrust_N = float(initial_thrust_N)
            self.initial_thrust_rate_N_s = float(initial_thrust_rate_N_s)
            self.anti_windup_gains = None if anti_windup_gains is None else tuple(float(g) for g in anti_windup_gains)
            self._input_port = self.DeclareVectorInputPort("thrust_second_derivative", 1)
            self._realised_port = (self.DeclareVectorInputPort("realised_thrust", 1)
                                   if self.anti_windup_gains is not None else None)
            state_index = self.DeclareContinuousState(
                BasicVector_[T](np.array([self.initial_thrust_N, self.initial_thrust_rate_N_s])), 1, 1, 0
            )
            self._thrust_port = self.DeclareVectorOutputPort(
                "thrust", 1, self._calc_thrust, prerequisites_of_calc={self.all_state_ticket()}
            )
            self._state_port = self.DeclareStateOutputPort("state", state_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.initial_thrust_N, other.initial_thrust_rate_N_s, other.anti_windup_gains,
                            converter=converter)

        def _calc_thrust(self, context, output: BasicVector_[T]):
            output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(COMPENSATOR_THRUST))

        def DoCalcTimeDerivatives(self, context, derivatives):
            chi = context.get_continuous_state_vector().CopyToVector()
            (thrust_accel,) = self._input_port.Eval(context)
            rates = np.array([chi[COMPENSATOR_THRUST_RATE], thrust_accel])
            if self._realised_port is not None:
                shortfall = self._realised_port.Eval(context)[THRUST] - chi[COMPENSATOR_THRUST]
                rates = rates + np.array([self.anti_windup_gains[0], self.anti_windup_gains[1]]) * shortfall
            derivatives.get_mutable_vector().SetFromVector(rates)

    return Impl


DynamicCompensator = DynamicCompensator_[None]
