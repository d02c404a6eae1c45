"""The reference camera extractor as a Drake system: :class:`ReferenceCameraExtractor`.

This module owns the extractor's ports; its equations are
:func:`~fwemu_drake.models.camera_reference.camera_reference` and, on floats,
:class:`~fwemu_drake.models.camera_reference.FastCameraReference`.
"""

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import CAMERA_REFERENCE_SIZE, FIXED_WING_CONTROL_SIZE
from ..models.aircraft_gusts import GUST_DERIVATIVES
from ..models.camera_reference import FastCameraReference, camera_reference
from ..models.fixed_wing import fixed_wing_constants
from ..models.params import FixedWingParams, load_fixed_wing_params, validate_fixed_wing_params
from .port_getters import port_getters


@TemplateSystem.define("ReferenceCameraExtractor_", T_list=(float, AutoDiffXd))
def ReferenceCameraExtractor_(T):
    @port_getters(
        inputs=("aircraft_state", "aircraft_control", ("wind_velocity", "optional"),
            ("wind_derivatives", "with ``moving_wind=True`` only")),
        outputs=("reference",),
    )
    class Impl(LeafSystem_[T]):
        """Exact camera-pose derivatives of the aircraft along its own dynamics.

        .. pydrake_system::

            name: ReferenceCameraExtractor
            input_ports:
            - aircraft_state
            - aircraft_control
            - wind_velocity (optional)
            - wind_derivatives (only with moving_wind=True)
            output_ports:
            - reference

        - ``aircraft_state`` (13, or 21 with actuators): the ``state`` of
          :class:`FixedWingPlant` with the same ``actuators`` setting.
        - ``aircraft_control`` (4): the plant's ``control`` input, ``[F, δa, δe, δr]``
          (N, rad): ``u_A``, or with actuators their command. Either way the
          derivatives are exact: with second-order actuators the camera's snap
          and ``ω̇_A`` depend on the command's value, not on its derivatives.
        - ``wind_velocity`` (3, optional): wind in W (m/s); zero when unconnected.
        - ``wind_derivatives`` (9): with ``moving_wind``, the wind's ``[ẇ, ẅ, w⃛]`` (m/s², m/s³, m/s⁴; W),
          e.g. from :class:`AircraftGusts`: the reference then follows the moving wind exactly.
        - ``reference`` (25): ``v_MC`` — camera position ``p_AC`` and its first
          four time derivatives (m, m/s, m/s², m/s³, m/s⁴; all in W), then
          ``q_WA`` (unit), ``ω_A`` (rad/s, body), ``ω̇_A`` (rad/s², body).
          Direct feedthrough from all three inputs.

        Scalar types: float and AutoDiffXd. :func:`camera_reference` itself runs
        on symbolic scalars too (the Taylor arithmetic is generic), but the
        system offers no Expression version on purpose: with symbolic inputs
        the fourth-order Lie derivatives of the full aerodynamic model are
        expression trees of impractical size, and Drake's
        direct-feedthrough analysis in ``DiagramBuilder.Build`` would build them
        (minutes). Without it Drake takes the outputs as feedthrough, which
        they are.
        """

        def _construct(self, params: FixedWingParams | None = None,
                       camera_lever_arm_m=(1.0, 0.0, 0.3), actuators: bool = True, moving_wind: bool = False,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self.actuators = bool(actuators)
            self.moving_wind = bool(moving_wind)
            self._constants = fixed_wing_constants(self.params, self.actuators)
            self._fast = FastCameraReference(self._constants, self.camera_lever_arm_m,
                                             wind_derivatives=GUST_DERIVATIVES if self.moving_wind else 0
                                             ) if T is float else None
            self._state_port = self.DeclareVectorInputPort("aircraft_state", self._constants.state_size)
            self._control_port = self.DeclareVectorInputPort("aircraft_control", FIXED_WING_CONTROL_SIZE)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            self._wind_derivatives_port = (self.DeclareVectorInputPort("wind_derivatives", 3 * GUST_DERIVATIVES)
                                           if self.moving_wind else None)
            self._reference_port = self.DeclareVectorOutputPort(
                "reference", CAMERA_REFERENCE_SIZE, self._calc_reference
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, other.actuators, other.moving_wind,
                            converter=converter)

        def _calc_reference(self, context, output: BasicVector_[T]):
            wind = self._wind_port.Eval(context) if self._wind_port.HasValue(context) else np.zeros(3)
            moving = (self._wind_derivatives_port.Eval(context).reshape(GUST_DERIVATIVES, 3)
                      if self._wind_derivatives_port is not None else None)
            if self._fast is not None:
                output.SetFromVector(self._fast(self._state_port.Eval(context), self._control_port.Eval(context), wind,
                                                moving))
                return
            output.SetFromVector(
                camera_reference(
                    self._state_port.Eval(context),
                    self._control_port.Eval(context),
                    wind,
                    self._constants,
                    self.camera_lever_arm_m,
                    moving,
                )
            )

    return Impl


ReferenceCameraExtractor = ReferenceCameraExtractor_[None]
