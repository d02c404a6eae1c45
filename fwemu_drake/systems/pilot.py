"""The pilot's command as a Drake system: :class:`PilotSchedule`."""

from pydrake.systems.framework import BasicVector_, LeafSystem_, NumericParameterIndex
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import FIXED_WING_CONTROL_SIZE
from ..models.pilot_command import PIECE_PARAMETERS, PilotCommand, piece_value
from .port_getters import port_getters


@TemplateSystem.define("PilotSchedule_")
def PilotSchedule_(T):
    @port_getters(outputs=("aircraft_control", "command_piece"))
    class Impl(LeafSystem_[T]):
        """The pilot's command ``u_cmd(t)`` (:class:`~fwemu_drake.models.pilot_command.PilotCommand`).

        .. pydrake_system::

            name: PilotSchedule
            output_ports:
            - aircraft_control
            - command_piece

        ``aircraft_control`` (4): ``[F (N), δa, δe, δr (rad)]`` at the context's
        time, from the current piece's parameters; ``command_piece`` (4 × 6, row-major) those
        parameters (:data:`~fwemu_drake.models.pilot_command.PIECE_PARAMETERS` per input), from which a
        block can take the command's derivatives. The parameters are a discrete state,
        replaced exactly at each break by a timed update: the simulator stops at
        every break, and every integrator stage up to it reads the piece before
        it (a step's old value, a ramp's end), so the flight is integrated to the
        integrator's order across it. One timed update per break; a command of one
        piece holds its parameters as a numeric parameter instead (no state, so a
        Diagram around it can be linearised). Scalar types: float, AutoDiffXd,
        Expression.

        Args:
            command: the pilot's command (or ``PilotCommand.steps(times, inputs)``
                for piecewise-constant inputs).
        """

        def _construct(self, command: PilotCommand, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.command = command
            size = FIXED_WING_CONTROL_SIZE * PIECE_PARAMETERS
            first = command.parameters[0].reshape(size)
            if command.pieces == 1:
                index = self.DeclareNumericParameter(BasicVector_[T](first))
                ticket = self.numeric_parameter_ticket(NumericParameterIndex(index))

                def piece(context):
                    return context.get_numeric_parameter(index).CopyToVector()
            else:
                index = self.DeclareDiscreteState(BasicVector_[T](first))
                ticket = self.discrete_state_ticket(index)

                def piece(context):
                    return context.get_discrete_state(index).CopyToVector()

                for k in range(1, command.pieces):  # each break fires once: offset at its time, period beyond the run
                    self.DeclarePeriodicDiscreteUpdateEvent(1e12, float(command.breaks[k]), self._updater(k))

            def calc(context, output):
                parameters = piece(context).reshape(FIXED_WING_CONTROL_SIZE, PIECE_PARAMETERS)
                output.SetFromVector(piece_value(parameters, context.get_time()))

            self._output_port = self.DeclareVectorOutputPort(
                "aircraft_control", FIXED_WING_CONTROL_SIZE, calc,
                prerequisites_of_calc={self.time_ticket(), ticket})
            self._piece_port = self.DeclareVectorOutputPort(
                "command_piece", size, lambda context, output: output.SetFromVector(piece(context)),
                prerequisites_of_calc={ticket})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.command, converter=converter)

        def _updater(self, k: int):
            values = self.command.parameters[k].reshape(-1)

            def update(context, discrete_state):
                discrete_state.set_value(values)
            return update

    return Impl


PilotSchedule = PilotSchedule_[None]
