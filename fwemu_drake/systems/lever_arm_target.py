"""The gimbal lever arm's position target as a Drake system: :class:`LeverArmTarget`.

This module owns the block's ports; its equations are the stable inversion of
:mod:`fwemu_drake.models.lever_arm_preview` (with a preview) or the causal
feedforward :func:`~fwemu_drake.models.lever_arm.lever_arm_target`, on the
camera series of :mod:`fwemu_drake.models.camera_reference`.
"""

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    CAMERA_REFERENCE_SIZE,
    CAMERA_ROLL_TARGET_ANGLE,
    CAMERA_ROLL_TARGET_SIZE,
    FIXED_WING_CONTROL_SIZE,
    LEVER_ARM_BOUND_SIZE,
    REF_POSITION_DERIVATIVES,
)
from ..models.camera_reference import FastCameraReference, camera_series
from ..models.fixed_wing import fixed_wing_constants
from ..models.lever_arm import (
    command_derivative_count,
    lever_arm_kappa,
    lever_arm_target,
    pivot_derivatives,
    pivot_offset_residual,
    series_order,
)
from ..models.lever_arm_preview import LeverArmPreview

PREVIEW_SERIES_ORDER = 3
"""The body-axes series' order with a preview: the camera position to its fourth derivative."""
from ..models.params import FixedWingParams, load_fixed_wing_params, validate_fixed_wing_params
from ..models.pilot_command import PIECE_PARAMETERS, piece_derivatives
from .port_getters import port_getters


@TemplateSystem.define("LeverArmTarget_", T_list=(float, AutoDiffXd))
def LeverArmTarget_(T):
    @port_getters(
        inputs=("aircraft_state", "aircraft_control", "wind_velocity", "reference", "command_piece",
            ("camera_roll_target", "three-axis gimbal only")),
        outputs=(("reference", "the target"), ("lever_arm_error", "``[κ, bound (m)]``")),
    )
    class Impl(LeafSystem_[T]):
        """The multicopter's position target for a gimbal pivot off the centre of mass: ``p_M* = p_AC − R_WA t_C
        − c(t)``, with ``c`` the stable inversion's pivot offset over the whole run (``preview``,
        :mod:`~fwemu_drake.models.lever_arm_preview`), or the causal feedforward ``c = R_ref t_G`` from the
        reference alone (:func:`~fwemu_drake.models.lever_arm.lever_arm_target`).

        .. pydrake_system::

            name: LeverArmTarget
            input_ports:
            - aircraft_state
            - aircraft_control
            - wind_velocity
            - reference
            - command_piece
            - camera_roll_target (only with the three-axis gimbal)
            output_ports:
            - reference
            - lever_arm_error

        - ``aircraft_state``, ``aircraft_control``, ``wind_velocity``: as
          :class:`ReferenceCameraExtractor`'s (the block expands the aircraft to
          the camera's sixth derivative itself).
        - ``command_piece`` (24): :class:`PilotSchedule`'s current piece, whose
          derivatives drive the actuators in the series (the camera's derivative
          ``k + 4`` reads the command's ``k``-th); unconnected, the command is held.
        - ``reference`` (25, input): the camera reference the controller would
          track (the extractor's, or the three-axis planner's virtual camera).
        - ``camera_roll_target`` (2): the planner's ``[γ*, γ̇*]``.
        - ``reference`` (25, output): the input with its position rows replaced
          by ``p_M*`` and its first four derivatives (m … m/s⁴, W): what a
          controller with no lever arm of its own tracks.
        - ``lever_arm_error`` (2): ``κ = |(R_ref t_G)¨|/|f|`` and the bound on the
          camera position error (m): with a preview, the residual
          :func:`~fwemu_drake.models.lever_arm.pivot_offset_residual` of its
          offset (the error exact tracking leaves); for the feedforward, its
          bound (infinite where ``κ ≥ 1``).

        Scalar types: float and AutoDiffXd (no Expression form, as the extractor).

        Args:
            params: the aircraft.
            camera_lever_arm_m: the aircraft camera's ``t_AC`` (m, aircraft body).
            actuators: with the aircraft's actuators.
            gimbal_lever_arm_m: ``t_G`` (m, multicopter body).
            gravity_m_s2: the multicopter's ``g`` (m/s²).
            heading_sign: the branch of the body's x axis (±1,
                :func:`~fwemu_drake.models.lever_arm.heading_sign_at` at the start).
            planner_rate: with the three-axis gimbal, the planner's ``k`` (1/s); 0 for the two-axis gimbal.
            camera_offset_m: ``t_C``, the camera from the gimbal's pivot in camera axes (m).
            refinement_passes: fixed-point refinements of the feedforward's ``R_ref`` (each needs two
                more reference derivatives; :func:`~fwemu_drake.models.lever_arm.lever_arm_target`).
            preview: the stable inversion over the run, which replaces the feedforward target
                (:func:`fwemu_drake.run.preview.lever_arm_preview_of`).
        """

        def _construct(self, params: FixedWingParams | None = None, camera_lever_arm_m=(1.0, 0.0, 0.3),
                       actuators: bool = True, gimbal_lever_arm_m=(0.0, 0.0, 0.0), gravity_m_s2: float = 9.81,
                       heading_sign: float = 1.0, planner_rate: float = 0.0, camera_offset_m=(0.0, 0.0, 0.0),
                       refinement_passes: int = 0, preview: LeverArmPreview | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_fixed_wing_params(params or load_fixed_wing_params())
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self.actuators = bool(actuators)
            self.gimbal_lever_arm_m = np.array(gimbal_lever_arm_m, dtype=float).reshape(3)
            self.gravity_m_s2, self.heading_sign = float(gravity_m_s2), float(heading_sign)
            self.planner_rate = float(planner_rate)
            self.camera_offset_m = np.array(camera_offset_m, dtype=float).reshape(3)
            self.refinement_passes = int(refinement_passes)
            self.preview = preview
            # The preview reads the camera to its snap only (its offset comes from the interpolant); the
            # feedforward to its derivative 6 + 2 passes.
            self._order = PREVIEW_SERIES_ORDER if preview is not None else series_order(self.refinement_passes)
            self._command_derivatives = 0 if preview is not None else command_derivative_count(self.refinement_passes)
            self._constants = fixed_wing_constants(self.params, self.actuators)
            self._fast = (FastCameraReference(self._constants, self.camera_lever_arm_m, order=self._order,
                                              command_derivatives=self._command_derivatives)
                          if T is float else None)
            self._state_port = self.DeclareVectorInputPort("aircraft_state", self._constants.state_size)
            self._control_port = self.DeclareVectorInputPort("aircraft_control", FIXED_WING_CONTROL_SIZE)
            self._wind_port = self.DeclareVectorInputPort("wind_velocity", 3)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._piece_port = self.DeclareVectorInputPort("command_piece", FIXED_WING_CONTROL_SIZE * PIECE_PARAMETERS)
            self._roll_port = (self.DeclareVectorInputPort("camera_roll_target", CAMERA_ROLL_TARGET_SIZE)
                               if self.planner_rate > 0.0 else None)
            self._cache = self.DeclareCacheEntry(
                "lever_arm_target", ValueProducer(allocate=lambda: Value[object](None), calc=self._store_target),
                {self.all_input_ports_ticket()})
            self._target_port = self.DeclareVectorOutputPort("reference", CAMERA_REFERENCE_SIZE, self._calc_reference,
                                                             {self._cache.ticket()})
            self._error_port = self.DeclareVectorOutputPort("lever_arm_error", LEVER_ARM_BOUND_SIZE, self._calc_error,
                                                            {self._cache.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.camera_lever_arm_m, other.actuators, other.gimbal_lever_arm_m,
                            other.gravity_m_s2, other.heading_sign, other.planner_rate, other.camera_offset_m,
                            other.refinement_passes, other.preview, converter=converter)

        def _store_target(self, context, abstract_value):
            abstract_value.set_value(self._target(context))

        def _target(self, context):
            x_A, control, wind = (self._state_port.Eval(context), self._control_port.Eval(context),
                                  self._wind_port.Eval(context))
            rates = None
            if self.actuators and self._piece_port.HasValue(context):
                piece = self._piece_port.Eval(context).reshape(FIXED_WING_CONTROL_SIZE, PIECE_PARAMETERS)
                rates = piece_derivatives(piece, context.get_time(), self._command_derivatives)
            if self._fast is not None:
                P, R = self._fast.series(x_A, control, wind, rates)
            else:
                P, R = camera_series(x_A, control, wind, self._constants, self.camera_lever_arm_m, self._order, rates)
            roll = (self._roll_port.Eval(context)[CAMERA_ROLL_TARGET_ANGLE] if self._roll_port is not None
                    else None)
            if self.preview is None:
                return lever_arm_target(P, R, self.gimbal_lever_arm_m, self.gravity_m_s2, self.heading_sign, roll,
                                        self.planner_rate, self.camera_offset_m, self.refinement_passes)
            kappa = lever_arm_kappa(P, R, self.gimbal_lever_arm_m, self.gravity_m_s2, self.heading_sign, roll,
                                    self.planner_rate, self.camera_offset_m)
            pivot = pivot_derivatives(P, R, self.camera_offset_m)
            now = context.get_time()
            offset = self.preview.derivatives(now.value() if isinstance(now, AutoDiffXd) else float(now))
            residual = pivot_offset_residual(pivot, R[0], offset, self.gimbal_lever_arm_m, self.gravity_m_s2,
                                             self.heading_sign, roll)
            return pivot - offset, kappa, residual

        def _calc_reference(self, context, output: BasicVector_[T]):
            derivatives, _, _ = self._cache.Eval(context)
            reference = np.array(self._reference_port.Eval(context), copy=True)
            reference[REF_POSITION_DERIVATIVES] = np.asarray(derivatives).reshape(-1)
            output.SetFromVector(reference)

        def _calc_error(self, context, output: BasicVector_[T]):
            _, kappa, bound = self._cache.Eval(context)
            output.SetFromVector(np.array([kappa, bound]))

    return Impl


LeverArmTarget = LeverArmTarget_[None]
