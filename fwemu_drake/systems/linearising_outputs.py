"""The controller's linearising outputs as a Drake system: :class:`LinearisingOutputs`.

This module owns the system the analysis linearises to (its outputs are
:func:`~fwemu_drake.models.dfl.linearising_outputs`).
"""

from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import CAMERA_REFERENCE_SIZE, MULTICOPTER_STATE_SIZE, OUTPUT_SIZE
from ..models.dfl import linearising_outputs
from .port_getters import port_getters


@TemplateSystem.define("LinearisingOutputs_")
def LinearisingOutputs_(T):
    @port_getters(inputs=("multicopter_state", "reference"), outputs=("y",))
    class Impl(LeafSystem_[T]):
        """The controller's linearising outputs, as a system for linearisation.

        .. pydrake_system::

            name: LinearisingOutputs
            input_ports:
            - multicopter_state
            - reference
            output_ports:
            - y

        - ``multicopter_state`` (15), ``reference`` (25): as :class:`DflController`.
        - ``y`` (6): ``[p_WM (m), b1·c2, φ_G, θ_G (rad)]``.

        Scalar types: float, AutoDiffXd, Expression.
        """

        def _construct(self, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._y_port = self.DeclareVectorOutputPort("y", OUTPUT_SIZE, self._calc_y)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, converter=converter)

        def _calc_y(self, context, output: BasicVector_[T]):
            output.SetFromVector(linearising_outputs(self._state_port.Eval(context),
                                                     self._reference_port.Eval(context)))

    return Impl


LinearisingOutputs = LinearisingOutputs_[None]
