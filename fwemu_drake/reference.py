"""The reference camera extractor: exact camera derivatives of the aircraft (SPEC §5).

This module owns :func:`camera_reference` and :class:`ReferenceCameraExtractor`.
From the aircraft state and its (piecewise constant) input it produces the
paper's ``v_MC``: the camera position ``p_AC = p_A + R_WA t_AC`` with its
velocity, acceleration, jerk and snap, and the camera attitude ``q_WA`` with
``ω_A`` and ``ω̇_A``. These are Lie derivatives along the aircraft's own model
``f_A`` at the current state, with ``u_A`` and the wind held constant.

Route: truncated Taylor arithmetic (:mod:`fwemu_drake.jets`) run through the
plant's own scalar-generic :func:`~fwemu_drake.fixed_wing.fixed_wing_state_derivative`,
four passes of the recurrence ``x_{k+1} = [f_A(x)]_k/(k+1)``. No finite
differences, no symbolic expansion, and one model shared with the plant, so
the reference cannot drift from the dynamics it differentiates.
"""

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .fixed_wing import _rigid_body_constants, fixed_wing_state_derivative
from .jets import jets_from_coefficients, taylor_coefficients_of_flow
from .layouts import CAMERA_REFERENCE_SIZE, FIXED_WING_STATE_SIZE, QUATERNION
from .params import FixedWingParams, load_fixed_wing_params, validate_fixed_wing_params
from .rotation import matvec, rotation_matrix_from_quaternion

_FACTORIALS = (1.0, 1.0, 2.0, 6.0, 24.0)


def camera_reference(
    x_A: np.ndarray,
    control: np.ndarray,
    wind_W: np.ndarray,
    params: FixedWingParams,
    camera_lever_arm_A: np.ndarray,
    constants=None,
) -> np.ndarray:
    """Returns the camera reference ``v_MC`` (25 entries, see ``CameraReference``).

    Scalar-generic (float, AutoDiffXd, Expression).

    Args:
        x_A: aircraft state (13); its quaternion is normalised first.
        control: ``u_A = [F, δa, δe, δr]`` (N, rad), held constant.
        wind_W: wind velocity in W (m/s), held constant.
        params: the aircraft.
        camera_lever_arm_A: ``t_AC``, camera position in the aircraft body (m).
        constants: derived rigid-body constants (computed when omitted).
    """
    constants = constants or _rigid_body_constants(params)
    x = np.array(x_A, copy=True)
    q = x[QUATERNION]
    x[QUATERNION] = q * (1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))

    def flow(jets: np.ndarray) -> np.ndarray:
        return fixed_wing_state_derivative(jets, control, wind_W, params, constants)

    rows = taylor_coefficients_of_flow(flow, x, 4)
    jets = jets_from_coefficients(rows)
    R_WA = rotation_matrix_from_quaternion(jets[QUATERNION])
    p_AC = jets[0:3] + matvec(R_WA, camera_lever_arm_A)
    position_derivatives = [p_AC[i].c[k] * _FACTORIALS[k] for k in range(5) for i in range(3)]
    attitude = [x[3 + i] for i in range(4)]
    rates = [rows[10 + i][0] for i in range(3)]
    accelerations = [rows[10 + i][1] for i in range(3)]
    return np.array(position_derivatives + attitude + rates + accelerations)


@TemplateSystem.define("ReferenceCameraExtractor_", T_list=(float, AutoDiffXd))
def ReferenceCameraExtractor_(T):
    class Impl(LeafSystem_[T]):
        """Exact camera-pose derivatives of the aircraft along its own dynamics.

        .. pydrake_system::

            name: ReferenceCameraExtractor
            input_ports:
            - aircraft_state
            - aircraft_control
            - wind_velocity (optional)
            output_ports:
            - reference

        - ``aircraft_state`` (13): the ``state`` of :class:`FixedWingPlant`.
        - ``aircraft_control`` (4): ``u_A = [F, δa, δe, δr]`` (N, rad).
        - ``wind_velocity`` (3, optional): wind in W (m/s); zero when unconnected.
        - ``reference`` (25): ``v_MC`` — camera position ``p_AC`` and its first
          four time derivatives (m, m/s, m/s², m/s³, m/s⁴; all in W), then
          ``q_WA`` (unit), ``ω_A`` (rad/s, body), ``ω̇_A`` (rad/s², body).
          Direct feedthrough from all three inputs.

        Scalar types: float and AutoDiffXd. :func:`camera_reference` itself runs
        on symbolic scalars too (the Taylor arithmetic is generic), but the
        system offers no Expression version on purpose: with symbolic inputs
        the fourth-order Lie derivatives of the full aerodynamic model are
        expression trees of impractical size (SPEC §5), and Drake's
        direct-feedthrough analysis in ``DiagramBuilder.Build`` would build them
        (minutes). Without it Drake takes the outputs as feedthrough, which
        they are.
        """

        def _construct(self, params: FixedWingParams | None = None,
                       camera_lever_arm_m=(1.0, 0.0, 0.3), converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self._constants = _rigid_body_constants(self.params)
            self._state_port = self.DeclareVectorInputPort("aircraft_state", FIXED_WING_STATE_SIZE)
            self._control_port = self.DeclareVectorInputPort("aircraft_control", 4)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            self._reference_port = self.DeclareVectorOutputPort(
                "reference", CAMERA_REFERENCE_SIZE, self._calc_reference
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, converter=converter)

        def get_aircraft_state_input_port(self):
            """Returns the ``aircraft_state`` input port."""
            return self._state_port

        def get_aircraft_control_input_port(self):
            """Returns the ``aircraft_control`` input port."""
            return self._control_port

        def get_wind_velocity_input_port(self):
            """Returns the optional ``wind_velocity`` input port."""
            return self._wind_port

        def get_reference_output_port(self):
            """Returns the ``reference`` output port."""
            return self._reference_port

        def _calc_reference(self, context, output: BasicVector_[T]):
            wind = self._wind_port.Eval(context) if self._wind_port.HasValue(context) else np.zeros(3)
            output.SetFromVector(
                camera_reference(
                    self._state_port.Eval(context),
                    self._control_port.Eval(context),
                    wind,
                    self.params,
                    self.camera_lever_arm_m,
                    self._constants,
                )
            )

    return Impl


ReferenceCameraExtractor = ReferenceCameraExtractor_[None]
