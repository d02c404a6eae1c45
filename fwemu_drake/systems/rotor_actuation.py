"""Rotor-level actuation between the controller and the multicopter: :class:`RotorActuation`.

This module owns the block's ports; its allocation is
:func:`~fwemu_drake.models.rotors.allocation_matrix`.
"""

import typing

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..models.params import RotorParams
from ..models.rotors import generic_max, allocation_matrix, prioritised_rotor_thrusts
from .port_getters import port_getters


class RotorCommands(typing.NamedTuple):
    """The rotors' commands for one input (n each, N)."""

    allocated: np.ndarray
    """``f*``: within the rotors' range by priority."""
    plain: np.ndarray
    """``B⁺ [T, τ]``."""


@TemplateSystem.define("RotorActuation_")
def RotorActuation_(T):
    @port_getters(
        inputs=(("thrust", "the command"), ("torque", "the command")),
        outputs=(("thrust", "what the rotors give"), ("torque", "what the rotors give"), "rotor_thrust",
            "allocated_thrust", "saturation"),
    )
    class Impl(LeafSystem_[T]):
        """The collective thrust and body torque commands allocated to the rotors, each rotor's thrust
        following its command with a first-order lag, and the thrust and torque the rotors then give.

        .. pydrake_system::

            name: RotorActuation
            input_ports:
            - thrust
            - torque
            output_ports:
            - thrust
            - torque
            - rotor_thrust
            - allocated_thrust
            - saturation

        - ``thrust`` (1, input): the commanded collective thrust ``T`` (N).
        - ``torque`` (3, input): the commanded body torque ``τ`` (N·m, body FLU).
        - ``rotor_thrust`` (n): the rotors' thrusts ``f`` (N).
        - ``thrust`` (1) and ``torque`` (3) outputs: ``[T, τ] = B f``, what the rotors give.

        - ``allocated_thrust`` (1): the collective of the allocated commands ``Σ f*`` (N), with direct
          feedthrough: what the compensator's anti-windup compares with its thrust.
        - ``saturation`` (1): the largest change the limits made to a rotor's command, ``max |f* − B⁺ [T, τ]|``
          (N); 0 within the limits.

        Each command is ``f* = B⁺ [T, τ]``, or, where the rotors give a thrust range and it would leave it,
        the prioritised allocation :func:`~fwemu_drake.models.rotors.prioritised_rotor_thrusts` (roll and
        pitch, then collective, then yaw). With a motor time constant ``τ_m > 0`` the rotors' thrusts are
        the state, ``ḟ = (f* − f)/τ_m``; the outputs then have no direct feedthrough. With ``τ_m = 0`` they
        are ``f = f*``, so the block passes ``[T, τ]`` through unchanged (four rotors: ``B B⁺ = I``).

        Scalar types: float, AutoDiffXd, Expression.

        Args:
            rotors: the rotors (count, layout, ``k_Q``; ``motor_time_constant_s``, NaN read as 0).
            initial_rotor_thrusts_N: the state's default (n, N); None: an equal share of zero thrust.
            motor_time_constant_s: overrides ``rotors.motor_time_constant_s`` when given (s).
        """

        def _construct(self, rotors: RotorParams, initial_rotor_thrusts_N=None, motor_time_constant_s=None,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.rotors = rotors
            tau = rotors.motor_time_constant_s if motor_time_constant_s is None else motor_time_constant_s
            self.motor_time_constant_s = float(tau) if np.isfinite(tau) else 0.0
            self.initial_rotor_thrusts_N = (np.zeros(rotors.count) if initial_rotor_thrusts_N is None
                                            else np.asarray(initial_rotor_thrusts_N, dtype=float).reshape(-1))
            self._B = allocation_matrix(rotors)
            self._B_inverse = np.linalg.pinv(self._B)
            self.saturates = bool(np.isfinite(rotors.max_thrust_N))
            self._thrust_in = self.DeclareVectorInputPort("thrust", 1)
            self._torque_in = self.DeclareVectorInputPort("torque", 3)
            self.lagged = self.motor_time_constant_s > 0.0
            command_tickets = {self._thrust_in.ticket(), self._torque_in.ticket()}
            # One allocation per input change, shared by the outputs and the derivatives.
            self._commands = self.DeclareCacheEntry(
                "rotor_commands", ValueProducer(allocate=lambda: Value[object](None), calc=self._store_commands),
                command_tickets)
            if self.lagged:
                self.DeclareContinuousState(BasicVector_[T](self.initial_rotor_thrusts_N), 0, 0, rotors.count)
                tickets = {self.all_state_ticket()}
            else:
                tickets = {self._commands.ticket()}
            self._thrust_out = self.DeclareVectorOutputPort("thrust", 1, self._calc_thrust, tickets)
            self._torque_out = self.DeclareVectorOutputPort("torque", 3, self._calc_torque, tickets)
            self._rotor_out = self.DeclareVectorOutputPort("rotor_thrust", rotors.count, self._calc_rotors, tickets)
            self._allocated_out = self.DeclareVectorOutputPort("allocated_thrust", 1, self._calc_allocated,
                                                               {self._commands.ticket()})
            self._saturation_out = self.DeclareVectorOutputPort("saturation", 1, self._calc_saturation,
                                                                {self._commands.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.rotors, other.initial_rotor_thrusts_N, other.motor_time_constant_s,
                            converter=converter)

        def _store_commands(self, context, abstract_value):
            """Caches the :class:`RotorCommands` of the inputs."""
            wrench = np.concatenate([self._thrust_in.Eval(context), self._torque_in.Eval(context)])
            # numpy's object matmul on Expressions leaves the FPU 'invalid' flag set though every value is valid.
            with np.errstate(invalid="ignore" if wrench.dtype == object else "warn"):
                plain = self._B_inverse @ wrench
            commands = (prioritised_rotor_thrusts(wrench, self._B_inverse, self.rotors.min_thrust_N,
                                                  self.rotors.max_thrust_N) if self.saturates else plain)
            abstract_value.set_value(RotorCommands(commands, plain))

        def commanded_rotor_thrusts(self, context) -> np.ndarray:
            """``f*`` (n, N): ``B⁺ [T, τ]`` from the command inputs, within the rotors' range by priority."""
            return np.array(self._commands.Eval(context).allocated, copy=True)

        def _calc_allocated(self, context, output: BasicVector_[T]):
            f = self._commands.Eval(context).allocated
            output.SetAtIndex(0, sum(f[1:], f[0]))

        def _calc_saturation(self, context, output: BasicVector_[T]):
            commands = self._commands.Eval(context)
            change = commands.allocated - commands.plain
            largest = abs(change[0])
            for value in change[1:]:
                largest = generic_max(largest, abs(value))
            output.SetAtIndex(0, largest)

        def _rotor_thrusts(self, context) -> np.ndarray:
            if self.lagged:
                return context.get_continuous_state_vector().CopyToVector()
            return self._commands.Eval(context).allocated

        def _calc_thrust(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._B[:1] @ self._rotor_thrusts(context))

        def _calc_torque(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._B[1:] @ self._rotor_thrusts(context))

        def _calc_rotors(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._rotor_thrusts(context))

        def DoCalcTimeDerivatives(self, context, derivatives):
            if not self.lagged:
                return
            f = context.get_continuous_state_vector().CopyToVector()
            derivatives.get_mutable_vector().SetFromVector(
                (self._commands.Eval(context).allocated - f) * (1.0 / self.motor_time_constant_s))

    return Impl


RotorActuation = RotorActuation_[None]
