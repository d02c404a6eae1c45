"""The multicopter with a two-axis roll–pitch camera gimbal (SPEC §3).

This module owns the multicopter model: the scalar-generic equations
(:func:`multicopter_state_derivative`, :func:`camera_pose`) and the Drake
system :class:`MulticopterGimbalPlant`.

Departure from the paper, documented on the ports: the linear velocity is the
world-frame ``v_WM`` (the paper uses body axes), which makes ``p̈ = (T/m) b3 − g e3``
and keeps the position chain of the linearising controller free of Coriolis
terms. The gimbal integrates its two joint angles (SPEC §1).
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .layouts import (
    ANGULAR_VELOCITY,
    CAMERA_POSE_SIZE,
    MULTICOPTER_STATE_SIZE,
    POSITION,
    QUATERNION,
    VELOCITY,
)
from .params import MulticopterParams, load_multicopter_params, validate_multicopter_params
from .rotation import (
    cross,
    gimbal_quaternion,
    matvec,
    quaternion_product,
    quaternion_rate,
    rotation_matrix_from_quaternion,
)


def multicopter_state_derivative(
    x: np.ndarray,
    thrust: object,
    torque_M: np.ndarray,
    gimbal_rate: np.ndarray,
    params: MulticopterParams,
) -> np.ndarray:
    """Returns ``ẋ_M = f_M(x_M, u_M, u_G)`` (SPEC §3). Scalar-generic.

    Args:
        x: multicopter state (15): ``p_WM`` (m), ``q_WM``, ``v_WM`` (m/s, in W),
            ``ω_M`` (rad/s, body FLU), ``φ_G, θ_G`` (rad).
        thrust: total thrust ``T`` along body z (N).
        torque_M: body torques ``[τ_φ, τ_θ, τ_ψ]`` (N·m).
        gimbal_rate: joint rates ``[φ̇_G, θ̇_G]`` (rad/s).
        params: the multicopter.
    """
    q, v, w = x[QUATERNION], x[VELOCITY], x[ANGULAR_VELOCITY]
    R_WM = rotation_matrix_from_quaternion(q)
    J = params.inertia_matrix_kg_m2()
    J_inv = 1.0 / np.asarray(params.inertia_diagonal_kg_m2, dtype=float)
    specific_thrust = thrust * (1.0 / params.mass_kg)
    vdot = np.array(
        [
            specific_thrust * R_WM[0][2],
            specific_thrust * R_WM[1][2],
            specific_thrust * R_WM[2][2] - params.gravity_m_s2,
        ]
    )
    gyroscopic = cross(w, matvec(J, w))
    wdot = np.array([J_inv[i] * (torque_M[i] - gyroscopic[i]) for i in range(3)])
    return np.concatenate([v, quaternion_rate(q, w), vdot, wdot, np.array([gimbal_rate[0], gimbal_rate[1]])])


def camera_pose(x: np.ndarray, lever_arm_M: np.ndarray) -> np.ndarray:
    """Returns the gimbal camera pose ``[p_MC (3), q_WC (4)]``. Scalar-generic.

    ``p_MC = p_WM + R_WM t_G`` (m, W) and ``q_WC = q̂_WM ⊗ q_x(φ_G) ⊗ q_y(θ_G)``
    with ``q̂_WM`` the normalised body quaternion. ``x`` may also hold samples
    in its columns (15, k): the result is then (7, k).
    """
    q = x[QUATERNION]
    R_WM = rotation_matrix_from_quaternion(q)
    inverse_norm = 1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q_WC = quaternion_product(q * inverse_norm, gimbal_quaternion(x[13], x[14]))
    lever = np.asarray(lever_arm_M, dtype=float)
    position = x[POSITION] + R_WM[:, 0] * lever[0] + R_WM[:, 1] * lever[1] + R_WM[:, 2] * lever[2]
    return np.concatenate([position, q_WC])


@TemplateSystem.define("MulticopterGimbalPlant_")
def MulticopterGimbalPlant_(T):
    class Impl(LeafSystem_[T]):
        """Multicopter (Freefly Alta X by default) carrying a roll–pitch gimbal camera.

        .. pydrake_system::

            name: MulticopterGimbalPlant
            input_ports:
            - thrust
            - torque
            - gimbal_rate
            output_ports:
            - state
            - camera_pose

        - ``thrust`` (1): total thrust ``T`` along body z (N).
        - ``torque`` (3): body torques ``[τ_φ, τ_θ, τ_ψ]`` (N·m, FLU).
        - ``gimbal_rate`` (2): joint rates ``[φ̇_G, θ̇_G]`` (rad/s).
        - ``state`` (15): ``p_WM`` (m, W), ``q_WM`` (scalar first), ``v_WM``
          (m/s, expressed in W — not body axes), ``ω_M`` (rad/s, body FLU),
          gimbal roll ``φ_G`` and pitch ``θ_G`` (rad).
        - ``camera_pose`` (7): ``p_MC`` (m, W) and ``q_WC`` (unit, scalar
          first) of the camera at lever arm ``t_G`` (m, body axes).

        ``default_state`` (15) is the state of a default context (default: level
        at the origin, at rest).
        """

        def _construct(self, params: MulticopterParams | None = None, camera_lever_arm_m=(0.0, 0.0, 0.0),
                       default_state=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_multicopter_params(params or load_multicopter_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            if default_state is None:
                default_state = np.zeros(MULTICOPTER_STATE_SIZE)
                default_state[3] = 1.0  # level at the origin
            self.default_state = np.array(default_state, dtype=float).reshape(MULTICOPTER_STATE_SIZE)
            self._thrust_port = self.DeclareVectorInputPort("thrust", 1)
            self._torque_port = self.DeclareVectorInputPort("torque", 3)
            self._gimbal_rate_port = self.DeclareVectorInputPort("gimbal_rate", 2)
            state_index = self.DeclareContinuousState(BasicVector_[T](self.default_state), 0, 0,
                                                      MULTICOPTER_STATE_SIZE)
            self._state_port = self.DeclareStateOutputPort("state", state_index)
            self._camera_pose_port = self.DeclareVectorOutputPort(
                "camera_pose", CAMERA_POSE_SIZE, self._calc_camera_pose,
                prerequisites_of_calc={self.all_state_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, other.default_state, converter=converter)

        def get_thrust_input_port(self):
            """Returns the ``thrust`` input port."""
            return self._thrust_port

        def get_torque_input_port(self):
            """Returns the ``torque`` input port."""
            return self._torque_port

        def get_gimbal_rate_input_port(self):
            """Returns the ``gimbal_rate`` input port."""
            return self._gimbal_rate_port

        def get_state_output_port(self):
            """Returns the ``state`` output port."""
            return self._state_port

        def get_camera_pose_output_port(self):
            """Returns the ``camera_pose`` output port."""
            return self._camera_pose_port

        def _calc_camera_pose(self, context, output: BasicVector_[T]):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(camera_pose(x, self.camera_lever_arm_m))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            xdot = multicopter_state_derivative(
                x,
                self._thrust_port.Eval(context)[0],
                self._torque_port.Eval(context),
                self._gimbal_rate_port.Eval(context),
                self.params,
            )
            derivatives.get_mutable_vector().SetFromVector(xdot)

    return Impl


MulticopterGimbalPlant = MulticopterGimbalPlant_[None]
