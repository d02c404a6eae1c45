"""The geometric SE(3) tracking controller as a Drake system, a baseline for the DFL law: :class:`Se3Controller`.

This module owns the block's ports and its cached evaluation; the law is
:func:`~fwemu_drake.models.baselines.se3_control`.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import CAMERA_REFERENCE_SIZE, MULTICOPTER_STATE_SIZE
from ..models.baselines import Se3Gains, se3_control
from ..models.params import MulticopterParams
from .float_evaluation import cached_slice_output, float_vector
from .port_getters import port_getters

_SIZES = {"thrust": 1, "torque": 3, "gimbal_rate": 2, "thrust_state": 2}
"""The outputs, in the order of the cached evaluation ``[f, M, φ̇_G, θ̇_G, f, ḟ]``."""


@TemplateSystem.define("Se3Controller_")
def Se3Controller_(T):
    @port_getters(inputs=("reference", "multicopter_state"),
                  outputs=("thrust", "torque", "gimbal_rate", "thrust_state"))
    class Impl(LeafSystem_[T]):
        """The geometric tracking controller on SE(3) of Lee, Leok & McClamroch (CDC 2010): the thrust and the
        body torque that track the camera's position, and the gimbal's rates that hold its attitude.

        .. pydrake_system::

            name: Se3Controller
            input_ports:
            - reference
            - multicopter_state
            output_ports:
            - thrust
            - torque
            - gimbal_rate
            - thrust_state

        - ``reference`` (25): the camera reference ``v_MC``, which it reads up to the snap and ``ω̇_A``.
        - ``multicopter_state`` (15): ``x_M``, the two-axis gimbal's.
        - ``thrust`` (1): the collective thrust ``f`` (N), straight to the multicopter: it has no compensator.
        - ``torque`` (3): ``M`` (N·m, body FLU).
        - ``gimbal_rate`` (2): ``[φ̇_G, θ̇_G]`` (rad/s).
        - ``thrust_state`` (2): ``[f (N), ḟ (N/s)]``, the thrust and its rate in its model: what a run logs and
          checks in the compensator's place.

        The law is :func:`~fwemu_drake.models.baselines.se3_control`: it knows no drag, and the camera sits at
        the body's centre. All outputs come from one cached evaluation per context. It computes on floats
        (AutoDiffXd inputs are read as their values).

        Args:
            params: the multicopter (mass, inertia, gravity).
            gains: the gains (default: Lee's, scaled to the vehicle).
        """

        def _construct(self, params: MulticopterParams, gains: Se3Gains | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params, self.gains = params, gains or Se3Gains()
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self._cache = self.DeclareCacheEntry(
                "se3_control", ValueProducer(allocate=lambda: Value[object](None), calc=self._calc_control),
                {self.all_input_ports_ticket()})
            offset = 0
            for name, size in _SIZES.items():
                self.DeclareVectorOutputPort(name, size, cached_slice_output(self._cache, offset, size),
                                             prerequisites_of_calc={self._cache.ticket()})
                offset += size

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.gains, converter=converter)

        def _calc_control(self, context, abstract_value):
            x_M = float_vector(self._state_port.Eval(context))
            reference = float_vector(self._reference_port.Eval(context))
            thrust, torque, gimbal_rate, thrust_rate = se3_control(x_M, reference, self.params, self.gains)
            abstract_value.set_value(np.concatenate([[thrust], torque, gimbal_rate, [thrust, thrust_rate]]))

    return Impl


Se3Controller = Se3Controller_[None]
