"""A pilot in the loop: :class:`LivePilot`, the aircraft's command read from a source at a fixed rate and held.

This module owns the block. Its source is any callable of the time and the aircraft's state (a person's sticks
read through a browser, or an autopilot); what it read is kept, so that the flight can be written as a
scenario's ``pilot:`` list (:mod:`~fwemu_drake.run.live`).
"""

from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import FIXED_WING_CONTROL_SIZE
from ..models.pilot_command import PIECE_PARAMETERS, PIECE_SPAN, PIECE_VALUE
from .float_evaluation import float_value
from .port_getters import port_getters

PilotSource = Callable[[float, np.ndarray], np.ndarray]
"""``(t (s), x_A) → [F (N), δa, δe, δr (rad)]``: the pilot's command at a read."""


def held_after_read(command: np.ndarray, held: np.ndarray, lower: np.ndarray,
                    upper: np.ndarray) -> tuple[np.ndarray, bool, bool]:
    """What a read holds (4; N, rad) when its source gives ``command``: ``command`` clipped to ``[lower, upper]``,
    or, if it is not finite, the command ``held`` before it. Returns ``(held, clipped, rejected)``: whether the
    limits changed it, and whether it was not finite."""
    command = np.asarray(command, dtype=float).reshape(FIXED_WING_CONTROL_SIZE)
    if not np.all(np.isfinite(command)):
        return np.asarray(held, dtype=float).copy(), False, True
    clipped = np.clip(command, lower, upper)
    return clipped, bool(np.any(clipped != command)), False


@TemplateSystem.define("LivePilot_")
def LivePilot_(T):
    @port_getters(inputs=("aircraft_state",), outputs=("aircraft_control", "command_piece"))
    class Impl(LeafSystem_[T]):
        """The aircraft's command, read from ``source`` every ``read_period_s`` and held until the next read.

        .. pydrake_system::

            name: LivePilot
            input_ports:
            - aircraft_state
            output_ports:
            - aircraft_control
            - command_piece

        - ``aircraft_state``: the aircraft's state (its plant's ``state`` output), which the source reads.
        - ``aircraft_control`` (4): the command held, ``[F (N), δa, δe, δr (rad)]``: ``initial_command`` until
          the first read at ``t = read_period_s``, then each read's, clipped to ``[lower, upper]``.
        - ``command_piece`` (4 × 6, row-major): the held command as constant pieces, in
          :class:`~fwemu_drake.systems.pilot.PilotSchedule`'s layout, so that a block reading the command's
          derivatives reads zero.

        Held between reads, the command enters the aircraft's actuators as a step does, and the reference stays
        exact whatever the source does. A read that is not finite is never used: the last command stays held.
        On floats, ``reads`` keeps every read ``(t, command held from t)``, ``clipped`` counts the reads that the
        limits changed and ``rejected`` those not finite. It computes on float and AutoDiffXd (the source reads
        values).

        Args:
            read_period_s: the time between reads (s).
            initial_command: the command before the first read (4; N, rad).
            source: the pilot (:data:`PilotSource`).
            lower, upper: the command's limits (4 each; N, rad).
            state_size: the aircraft state's size (13, or 21 with its actuators).
        """

        def _construct(self, read_period_s: float, initial_command, source: PilotSource, lower, upper,
                       state_size: int, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.read_period_s, self.source = float(read_period_s), source
            self.initial_command = np.asarray(initial_command, dtype=float).reshape(FIXED_WING_CONTROL_SIZE)
            self.lower = np.asarray(lower, dtype=float).reshape(FIXED_WING_CONTROL_SIZE)
            self.upper = np.asarray(upper, dtype=float).reshape(FIXED_WING_CONTROL_SIZE)
            self.reads: list[tuple[float, np.ndarray]] = []
            self.clipped = self.rejected = 0
            self.state_size = int(state_size)
            self._state_in = self.DeclareVectorInputPort("aircraft_state", self.state_size)
            self._held = self.DeclareDiscreteState(BasicVector_[T](self.initial_command))
            self.DeclarePeriodicDiscreteUpdateEvent(self.read_period_s, self.read_period_s, self._read)
            self.DeclareVectorOutputPort("aircraft_control", FIXED_WING_CONTROL_SIZE, self._calc_control,
                                         prerequisites_of_calc={self.xd_ticket()})
            self.DeclareVectorOutputPort("command_piece", FIXED_WING_CONTROL_SIZE * PIECE_PARAMETERS,
                                         self._calc_piece, prerequisites_of_calc={self.xd_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.read_period_s, other.initial_command, other.source, other.lower,
                            other.upper, other.state_size, converter=converter)

        def _read(self, context, discrete_state):
            t = float_value(context.get_time())
            x_A = np.array([float_value(v) for v in self._state_in.Eval(context)])
            before = np.array([float_value(v) for v in context.get_discrete_state(self._held).CopyToVector()])
            held, clipped, rejected = held_after_read(self.source(t, x_A), before, self.lower, self.upper)
            if T == float:
                self.clipped += int(clipped)
                self.rejected += int(rejected)
                self.reads.append((t, held))
            discrete_state.get_mutable_vector(self._held).SetFromVector(held)

        def _calc_control(self, context, output):
            output.SetFromVector(context.get_discrete_state(self._held).CopyToVector())

        def _calc_piece(self, context, output):
            held = context.get_discrete_state(self._held).CopyToVector()
            piece = np.zeros((FIXED_WING_CONTROL_SIZE, PIECE_PARAMETERS), dtype=held.dtype)
            piece[:, PIECE_SPAN] = 1.0  # a constant piece's, as PilotCommand.steps gives it
            piece[:, PIECE_VALUE] = held
            output.SetFromVector(piece.reshape(-1))

    return Impl


LivePilot = LivePilot_[None]
