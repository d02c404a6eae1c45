"""The real air's velocity at the multicopter as a Drake system: :class:`MulticopterWind`.

This module owns the block that turns the multicopter's height into the sheared mean wind and adds the
turbulence; the equations are :mod:`~fwemu_drake.models.turbulence`.
"""

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import GIMBALS, HEIGHT, multicopter_state_size
from ..models.turbulence import sheared_wind
from .port_getters import port_getters

@TemplateSystem.define("MulticopterWind_")
def MulticopterWind_(T):
    @port_getters(
        inputs=("multicopter_state", ("turbulence", "with ``turbulence=True`` only")),
        outputs=("wind_velocity",),
    )
    class Impl(LeafSystem_[T]):
        """The air's velocity at the multicopter: power-law shear of a mean wind, plus gusts.

        .. pydrake_system::

            name: MulticopterWind
            input_ports:
            - multicopter_state
            - turbulence (only with turbulence=True)
            output_ports:
            - wind_velocity

        - ``multicopter_state`` (15, or 16): the multicopter plant's ``state``; its height sets the shear.
        - ``turbulence`` (3): the gust velocity (m/s, W), e.g. from
          :func:`~fwemu_drake.run.weather.add_multicopter_turbulence`.
        - ``wind_velocity`` (3): ``w_ref (z/z_ref)^α + gust`` (m/s, W), to the plant's ``wind_velocity``;
          direct feedthrough from both inputs.

        Scalar types: float, AutoDiffXd, Expression.
        """

        def _construct(self, wind_velocity_m_s=(0.0, 0.0, 0.0), reference_height_m: float = 10.0,
                       shear_exponent: float = 0.0, turbulence: bool = False, gimbal: str = "two_axis",
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            if gimbal not in GIMBALS:
                raise ValueError(f"gimbal must be one of {list(GIMBALS)}, got {gimbal!r}")
            self.wind_velocity_m_s = np.array(wind_velocity_m_s, dtype=float).reshape(3)
            self.reference_height_m = float(reference_height_m)
            self.shear_exponent = float(shear_exponent)
            self.turbulence = bool(turbulence)
            self.gimbal = gimbal
            self._state_port = self.DeclareVectorInputPort("multicopter_state", multicopter_state_size(gimbal))
            self._turbulence_port = self.DeclareVectorInputPort("turbulence", 3) if self.turbulence else None
            self._wind_port = self.DeclareVectorOutputPort("wind_velocity", 3, self._calc_wind)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.wind_velocity_m_s, other.reference_height_m, other.shear_exponent,
                            other.turbulence, other.gimbal, converter=converter)

        def _calc_wind(self, context, output):
            height = self._state_port.Eval(context)[HEIGHT]
            wind = sheared_wind(self.wind_velocity_m_s, height, self.reference_height_m, self.shear_exponent)
            if self._turbulence_port is not None:
                gust = self._turbulence_port.Eval(context)  # entry by entry: numpy's vectorised object add warns on symbolic entries
                wind = np.array([wind[i] + gust[i] for i in range(3)])
            output.SetFromVector(wind)

    return Impl


MulticopterWind = MulticopterWind_[None]
