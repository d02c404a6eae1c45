"""The three-axis gimbal's redundancy law as a Drake system: :class:`CameraRollPlanner`.

This module owns the planner's ports and state; its equations are
:mod:`fwemu_drake.models.redundancy`.
"""

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import CAMERA_REFERENCE_SIZE, CAMERA_ROLL_TARGET_RATE, CAMERA_ROLL_TARGET_SIZE
from ..models.redundancy import camera_roll_rate, virtual_reference
from .port_getters import port_getters


@TemplateSystem.define("CameraRollPlanner_")
def CameraRollPlanner_(T):
    @port_getters(inputs=("reference",), outputs=("virtual_reference", "camera_roll_target"))
    class Impl(LeafSystem_[T]):
        """Plans the three-axis gimbal's camera roll ``γ*`` from the camera reference, and gives the
        two-axis law its virtual camera (:mod:`fwemu_drake.models.redundancy`).

        .. pydrake_system::

            name: CameraRollPlanner
            input_ports:
            - reference
            output_ports:
            - virtual_reference
            - camera_roll_target

        - ``reference`` (25): the aircraft camera's ``v_MC``.
        - ``virtual_reference`` (25): the same position and derivatives, the
          attitude of the virtual camera ``R_WP = R_WA Rx(−γ*)`` with its angular
          velocity and acceleration (body axes of P): what
          :class:`~fwemu_drake.systems.dfl_controller.DflController` tracks.
        - ``camera_roll_target`` (2): ``[γ* (rad), γ̇* (rad/s)]``, what the outer
          joint tracks.

        State: ``γ*`` (rad), ``γ̇* = k σ2 σ3``. Scalar types: float, AutoDiffXd, Expression.

        Args:
            gravity_m_s2: ``g`` (m/s²), the multicopter's.
            gain: the flow's rate ``k`` (1/s).
            initial_camera_roll: ``γ*(0)`` (rad), see
                :func:`~fwemu_drake.models.redundancy.initial_camera_roll`.
        """

        def _construct(self, gravity_m_s2: float = 9.81, gain: float = 20.0, initial_camera_roll: float = 0.0,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.gravity_m_s2, self.gain = float(gravity_m_s2), float(gain)
            self.initial_camera_roll = float(initial_camera_roll)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self.DeclareContinuousState(BasicVector_[T](np.array([self.initial_camera_roll])), 0, 0, 1)
            self._virtual_port = self.DeclareVectorOutputPort(
                "virtual_reference", CAMERA_REFERENCE_SIZE, self._calc_virtual,
                prerequisites_of_calc={self.all_state_ticket(), self._reference_port.ticket()})
            self._target_port = self.DeclareVectorOutputPort(
                "camera_roll_target", CAMERA_ROLL_TARGET_SIZE, self._calc_target,
                prerequisites_of_calc={self.all_state_ticket(), self._reference_port.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.gravity_m_s2, other.gain, other.initial_camera_roll, converter=converter)

        def _roll(self, context):
            return context.get_continuous_state_vector().GetAtIndex(0)

        def _calc_virtual(self, context, output):
            virtual, _ = virtual_reference(self._roll(context), self._reference_port.Eval(context),
                                           self.gravity_m_s2, self.gain)
            output.SetFromVector(virtual)

        def _calc_target(self, context, output):
            roll = self._roll(context)
            output.SetFromVector(np.array([roll, camera_roll_rate(roll, self._reference_port.Eval(context),
                                                                  self.gravity_m_s2, self.gain)]))

        def DoCalcTimeDerivatives(self, context, derivatives):  # γ̇* is the target output's (cached) rate
            derivatives.get_mutable_vector().SetAtIndex(
                0, self._target_port.Eval(context)[CAMERA_ROLL_TARGET_RATE])

    return Impl


CameraRollPlanner = CameraRollPlanner_[None]
