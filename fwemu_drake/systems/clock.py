"""The simulation's time as a signal: :class:`Clock`.

This module owns the block. The sampled law's latency chain carries its output beside the state it samples,
so that the state the software reads comes with the time it is of.
"""

from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .port_getters import port_getters


@TemplateSystem.define("Clock_")
def Clock_(T):
    @port_getters(outputs=("time",))
    class Impl(LeafSystem_[T]):
        """The context's time.

        .. pydrake_system::

            name: Clock
            output_ports:
            - time

        - ``time`` (1, s): ``t``, on every scalar type.
        """

        def _construct(self, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.DeclareVectorOutputPort("time", 1, self._calc_time, prerequisites_of_calc={self.time_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, converter=converter)

        def _calc_time(self, context, output: BasicVector_[T]):
            output.SetAtIndex(0, context.get_time())

    return Impl


Clock = Clock_[None]
