"""The multicopter with its camera gimbal (two- or three-axis) as a Drake system: :class:`MulticopterGimbalPlant`.

This module owns the plant's ports, state and caching; its equations are
:func:`~fwemu_drake.models.multicopter.multicopter_state_derivative` and
:func:`~fwemu_drake.models.multicopter.camera_pose`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    CAMERA_POSE_SIZE,
    GIMBALS,
    THRUST,
    MulticopterState,
    ThreeAxisMulticopterState,
    gimbal_joint_count,
    multicopter_state_size,
)
from ..models.multicopter import (
    camera_pose,
    multicopter_state_derivative,
    params_with_physical_parameters,
    physical_parameters,
)
from ..models.params import MulticopterParams, load_multicopter_params, validate_multicopter_params
from .port_getters import port_getters


@TemplateSystem.define("MulticopterGimbalPlant_")
def MulticopterGimbalPlant_(T):
    @port_getters(
        inputs=("thrust", "torque", "gimbal_rate", ("wind_velocity", "optional")),
        outputs=("state", "camera_pose"),
    )
    class Impl(LeafSystem_[T]):
        """Multicopter (Freefly Alta X by default) carrying a gimbal camera: roll–pitch, or roll–pitch–camera roll.

        .. pydrake_system::

            name: MulticopterGimbalPlant
            input_ports:
            - thrust
            - torque
            - gimbal_rate
            - wind_velocity (optional)
            output_ports:
            - state
            - camera_pose

        - ``thrust`` (1): total thrust ``T`` along body z (N).
        - ``torque`` (3): body torques ``[τ_φ, τ_θ, τ_ψ]`` (N·m, FLU).
        - ``gimbal_rate`` (2, or 3): joint rates ``[φ̇_G, θ̇_G]`` (rad/s), then
          ``γ̇_G`` with the three-axis gimbal.
        - ``wind_velocity`` (3, optional): the real air's velocity at the multicopter (m/s, W); still air when
          unconnected. It acts through the drag (``params.drag_model``): without drag it has no effect.
        - ``state`` (15, or 16): ``p_WM`` (m, W), ``q_WM`` (scalar first), ``v_WM``
          (m/s, expressed in W — not body axes), ``ω_M`` (rad/s, body FLU),
          gimbal roll ``φ_G`` and pitch ``θ_G`` (rad), then with the three-axis
          gimbal the camera's roll ``γ_G`` about its optical axis (rad).
        - ``camera_pose`` (7): ``p_MC`` (m, W) and ``q_WC`` (unit, scalar
          first) of the camera at lever arm ``t_G`` (m, body axes) from the centre
          of mass to the gimbal's pivot, and ``camera_offset_m`` ``t_C`` (m,
          camera axes) from the pivot to the camera.

        The mass, inertia and drag coefficients are a Drake numeric parameter
        (:func:`~fwemu_drake.models.multicopter.physical_parameters`, defaults from ``params``), and the lever
        arm ``t_G`` another (:meth:`get_camera_lever_arm`): :meth:`set_physical_parameters` and
        :meth:`set_camera_lever_arm` perturb the plant in a context, its controller keeping the nominal model
        (:func:`~fwemu_drake.run.mismatch.make_random_plant_simulator` draws them for ``RandomSimulation``).

        ``gimbal`` is ``"two_axis"`` (the paper's) or ``"three_axis"``: the camera at
        ``R_WC = R_WM Rx(φ_G) Ry(θ_G)``, times ``Rx(γ_G)`` with the third joint.
        ``default_state`` (15 or 16) is the state of a default context (default:
        level at the origin, at rest). Scalar types: float, AutoDiffXd, Expression.
        """

        def _construct(self, params: MulticopterParams | None = None, camera_lever_arm_m=(0.0, 0.0, 0.0),
                       default_state=None, gimbal: str = "two_axis", camera_offset_m=(0.0, 0.0, 0.0),
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            if gimbal not in GIMBALS:
                raise ValueError(f"gimbal must be one of {list(GIMBALS)}, got {gimbal!r}")
            self.gimbal = gimbal
            self.camera_offset_m = np.array(camera_offset_m, dtype=float).reshape(3)
            size = multicopter_state_size(gimbal)
            self.params = validate_multicopter_params(params or load_multicopter_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            if default_state is None:
                level = (ThreeAxisMulticopterState if gimbal == "three_axis" else MulticopterState)(np.zeros(size))
                level.qw = 1.0  # level at the origin, at rest
                default_state = level[:]
            self.default_state = np.array(default_state, dtype=float).reshape(size)
            self._thrust_port = self.DeclareVectorInputPort("thrust", 1)
            self._torque_port = self.DeclareVectorInputPort("torque", 3)
            self._gimbal_rate_port = self.DeclareVectorInputPort("gimbal_rate", gimbal_joint_count(gimbal))
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            self._parameter_index = self.DeclareNumericParameter(BasicVector_[T](physical_parameters(self.params)))
            self._lever_arm_index = self.DeclareNumericParameter(BasicVector_[T](self.camera_lever_arm_m))
            state_index = self.DeclareContinuousState(BasicVector_[T](self.default_state), 0, 0, size)
            self._state_port = self.DeclareStateOutputPort("state", state_index)
            self._camera_pose_port = self.DeclareVectorOutputPort(
                "camera_pose", CAMERA_POSE_SIZE, self._calc_camera_pose,
                prerequisites_of_calc={self.all_state_ticket(), self.all_parameters_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, other.default_state, other.gimbal,
                            other.camera_offset_m, converter=converter)

        def get_physical_parameters(self, context):
            """The context's physical parameters (:func:`~fwemu_drake.models.multicopter.physical_parameters` layout)."""
            return context.get_numeric_parameter(self._parameter_index).CopyToVector()

        def set_physical_parameters(self, context, values) -> None:
            """Sets the context's physical parameters (:func:`~fwemu_drake.models.multicopter.physical_parameters` layout):
            the plant then flies with them, whatever its controller assumes."""
            context.get_mutable_numeric_parameter(self._parameter_index).SetFromVector(values)

        def get_camera_lever_arm(self, context):
            """The context's gimbal lever arm ``t_G`` (3, m, body): a numeric parameter (default
            ``camera_lever_arm_m``), so a plant's camera may sit apart from where its controller assumes it."""
            return context.get_numeric_parameter(self._lever_arm_index).CopyToVector()

        def set_camera_lever_arm(self, context, lever_arm_m) -> None:
            """Sets the context's gimbal lever arm ``t_G`` (3, m, body)."""
            context.get_mutable_numeric_parameter(self._lever_arm_index).SetFromVector(lever_arm_m)

        def params_in(self, context) -> MulticopterParams:
            """The multicopter as the context's parameters make it (the constructor's ``params`` with its mass,
            inertia and drag replaced). On floats, the last one made is kept for the same values."""
            values = self.get_physical_parameters(context)
            if values.dtype != float:
                return params_with_physical_parameters(self.params, values)
            cached = getattr(self, "_params_made", None)
            if cached is None or not np.array_equal(cached[0], values):
                cached = self._params_made = (values, params_with_physical_parameters(self.params, values))
            return cached[1]

        def _calc_camera_pose(self, context, output: BasicVector_[T]):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(camera_pose(x, self.get_camera_lever_arm(context), self.camera_offset_m))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            xdot = multicopter_state_derivative(
                x,
                self._thrust_port.Eval(context)[THRUST],
                self._torque_port.Eval(context),
                self._gimbal_rate_port.Eval(context),
                self.params_in(context),
                self._wind_port.Eval(context) if self._wind_port.HasValue(context) else None,
            )
            derivatives.get_mutable_vector().SetFromVector(xdot)

    return Impl


MulticopterGimbalPlant = MulticopterGimbalPlant_[None]
