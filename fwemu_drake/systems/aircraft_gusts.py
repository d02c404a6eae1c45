"""The virtual aircraft's wind as a Drake system: :class:`AircraftGusts`.

This module owns the block that plays a seeded sum of sinusoids (the equations are
:mod:`~fwemu_drake.models.aircraft_gusts`) to the aircraft and to the camera extractor.
"""

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import AIR_MOTION_SIZE
from ..models.aircraft_gusts import SinusoidalGusts, gust_jet
from .port_getters import port_getters


@TemplateSystem.define("AircraftGusts_")
def AircraftGusts_(T):
    @port_getters(outputs=("wind_velocity", "wind_derivatives"))
    class Impl(LeafSystem_[T]):
        """The aircraft's wind ``w(t) = w̄ + Σ a cos(Ω t + φ)`` and its exact derivatives, a function of time.

        .. pydrake_system::

            name: AircraftGusts
            output_ports:
            - wind_velocity
            - wind_derivatives

        - ``wind_velocity`` (3): ``w(t)`` (m/s, W), to the aircraft's and the extractor's ``wind_velocity``.
        - ``wind_derivatives`` (9): ``[ẇ, ẅ, w⃛]`` (m/s², m/s³, m/s⁴; W), to the extractor's
          ``wind_derivatives``.

        No state and no inputs; the outputs depend on the time alone. Scalar types: float, AutoDiffXd,
        Expression.
        """

        def _construct(self, gusts: SinusoidalGusts, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.gusts = gusts
            time = {self.time_ticket()}
            self._wind_port = self.DeclareVectorOutputPort("wind_velocity", 3, self._calc_wind, time)
            self._derivatives_port = self.DeclareVectorOutputPort(
                "wind_derivatives", AIR_MOTION_SIZE, self._calc_derivatives, time)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.gusts, converter=converter)

        def _calc_wind(self, context, output):
            output.SetFromVector(gust_jet(self.gusts, context.get_time(), derivatives=0)[0])

        def _calc_derivatives(self, context, output):
            output.SetFromVector(np.asarray(gust_jet(self.gusts, context.get_time())[1:]).reshape(-1))

    return Impl


AircraftGusts = AircraftGusts_[None]
