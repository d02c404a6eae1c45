"""The pilot's piecewise-constant input as a Drake system: :class:`PilotSchedule`."""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_, NumericParameterIndex
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import FIXED_WING_CONTROL_SIZE


@TemplateSystem.define("PilotSchedule_")
def PilotSchedule_(T):
    class Impl(LeafSystem_[T]):
        """The pilot's input ``u_A(t)`` as a held discrete state, changed exactly at its steps.

        .. pydrake_system::

            name: PilotSchedule
            output_ports:
            - aircraft_control

        ``aircraft_control`` (4): ``[F (N), δa, δe, δr (rad)]``. Unlike a
        ``TrajectorySource`` of a zero-order-hold trajectory, whose value at a
        step's own time is already the new one, the held state makes the
        simulator stop at every step and gives every integrator stage up to it
        the old input, so the flight is integrated to the integrator's order
        across the step. One timed update per step; a schedule without steps
        holds its input as a numeric parameter instead (no state, so a Diagram
        around it can be linearised). Scalar types: float, AutoDiffXd, Expression.

        Args:
            times: step times (s), increasing, the first 0 (a last entry at or
                beyond the end of the run is ignored as a step).
            inputs: the inputs (4, k) from each time on.
        """

        def _construct(self, times, inputs, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.times = np.array(times, dtype=float)
            self.inputs = np.array(inputs, dtype=float).reshape(FIXED_WING_CONTROL_SIZE, -1)
            if len(self.times) <= 2:  # no step inside the run: the input is a parameter, no state
                parameter = self.DeclareNumericParameter(BasicVector_[T](self.inputs[:, 0]))

                def held(context, output):
                    output.SetFromVector(context.get_numeric_parameter(parameter).CopyToVector())

                self._output_port = self.DeclareVectorOutputPort(
                    "aircraft_control", FIXED_WING_CONTROL_SIZE, held,
                    prerequisites_of_calc={self.numeric_parameter_ticket(NumericParameterIndex(parameter))})
                return
            state = self.DeclareDiscreteState(BasicVector_[T](self.inputs[:, 0]))
            self._output_port = self.DeclareStateOutputPort("aircraft_control", state)
            for k in range(1, len(self.times) - 1):  # each step fires once: offset at its time, period beyond the run
                self.DeclarePeriodicDiscreteUpdateEvent(1e12, float(self.times[k]), self._updater(k))

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.times, other.inputs, converter=converter)

        def get_aircraft_control_output_port(self):
            """Returns the ``aircraft_control`` output port."""
            return self._output_port

        def _updater(self, k: int):
            def update(context, discrete_state):
                discrete_state.set_value(self.inputs[:, k])
            return update

    return Impl


PilotSchedule = PilotSchedule_[None]
