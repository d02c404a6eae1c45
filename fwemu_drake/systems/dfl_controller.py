"""The dynamic feedback linearising controller as a Drake system: :class:`DflController`.

This module owns the controller's ports and its cached evaluation; the law is
:func:`~fwemu_drake.models.dfl.dfl_control`.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    AIR_MOTION_SIZE,
    CAMERA_REFERENCE_SIZE,
    CAMERA_ROLL_TARGET_ANGLE,
    CAMERA_ROLL_TARGET_RATE,
    CAMERA_ROLL_TARGET_SIZE,
    COMPENSATOR_STATE_SIZE,
    GIMBAL_CAMERA_ROLL,
    GIMBALS,
    TWO_AXIS_STATE,
    V_CAMERA_ROLL_RATE,
    V_SIZE,
    gimbal_joint_count,
    linearised_input_size,
    multicopter_state_size,
)
from ..models.dfl import ControllerGains, dfl_control, feedback_coefficients_of
from ..models.params import MulticopterParams, load_multicopter_params, validate_multicopter_params
from .port_getters import port_getters


def _output_sizes(gimbal: str) -> dict[str, int]:
    """The outputs with ``gimbal``, in the order of the cached evaluation ``[û, v, Δ_n]``."""
    n = linearised_input_size(gimbal)
    return {"thrust_second_derivative": 1, "torque": 3, "gimbal_rate": gimbal_joint_count(gimbal), "commanded_v": n,
            "decoupling_matrix": n * n}


@TemplateSystem.define("DflController_")
def DflController_(T):
    @port_getters(
        inputs=("reference", "multicopter_state", "compensator_state",
            ("camera_roll_target", "three-axis gimbal only"), ("v", "``external_v=True`` only"),
            ("wind_estimate", "``wind_observer=True`` only")),
        outputs=("thrust_second_derivative", "torque", "gimbal_rate", "commanded_v", "decoupling_matrix"),
    )
    class Impl(LeafSystem_[T]):
        """Dynamic feedback linearisation of the extended multicopter (``docs/model.md``).

        .. pydrake_system::

            name: DflController
            input_ports:
            - reference
            - multicopter_state
            - compensator_state
            - camera_roll_target (only with the three-axis gimbal)
            - v (only with external_v=True)
            - wind_estimate (only with wind_observer=True)
            output_ports:
            - thrust_second_derivative
            - torque
            - gimbal_rate
            - commanded_v
            - decoupling_matrix

        - ``reference`` (25): ``v_MC`` from :class:`ReferenceCameraExtractor`.
        - ``multicopter_state`` (15, or 16 with the three-axis gimbal): the
          multicopter plant's ``state``.
        - ``compensator_state`` (2): ``χ = [T (N), Ṫ (N/s)]``.
        - ``camera_roll_target`` (2): with the three-axis gimbal, ``[γ* (rad),
          γ̇* (rad/s)]`` from :class:`CameraRollPlanner`, whose virtual camera
          then comes on ``reference``.
        - ``v`` (6, or 7): with ``external_v=True``, the new input of the
          linearised system, ``[p⁽⁴⁾ (m/s⁴, W), ḧ (1/s²), φ̇_G, θ̇_G (rad/s)]``
          (then ``γ̇_G``), replacing the tracking law (for Brunovsky-form analysis).
        - ``wind_estimate`` (9): with ``wind_observer=True``, ``[ŵ, ŵ̇, ŵ̈]`` (m/s, m/s², m/s³; W) from
          :class:`WindObserver`; the law's drag model then acts on the velocity through the estimated air.
        - ``thrust_second_derivative`` (1): ``T̈`` (N/s²), to the compensator.
        - ``torque`` (3): ``τ`` (N·m, body FLU).
        - ``gimbal_rate`` (2, or 3): ``[φ̇_G, θ̇_G]`` (rad/s), then ``γ̇_G =
          γ̇* + k_γ (γ* − γ_G)``.
        - ``commanded_v`` (6, or 7): the ``v`` realised (units as the ``v`` input).
        - ``decoupling_matrix`` (36, or 49): ``Δ̂`` with scaled inputs, row-major
          (see :func:`dfl_control`; the camera roll adds a unit row and
          column); its smallest singular value is the singularity margin.

        All outputs come from one cached evaluation per context. Scalar types:
        float, AutoDiffXd, Expression.
        """

        def _construct(self, params: MulticopterParams | None = None, gains: ControllerGains | None = None,
                       camera_lever_arm_m=(0.0, 0.0, 0.0), external_v: bool = False, gimbal: str = "two_axis",
                       wind_observer: bool = False, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if gimbal not in GIMBALS:
                raise ValueError(f"gimbal must be one of {list(GIMBALS)}, got {gimbal!r}")
            self.gimbal = gimbal
            self._three_axis = gimbal == "three_axis"
            self.params = validate_multicopter_params(params or load_multicopter_params())
            self.gains = gains or ControllerGains()
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self.external_v = bool(external_v)
            self.wind_observer = bool(wind_observer)
            self._coefficients = feedback_coefficients_of(self.gains)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", multicopter_state_size(gimbal))
            self._compensator_port = self.DeclareVectorInputPort("compensator_state", COMPENSATOR_STATE_SIZE)
            self._roll_target_port = (self.DeclareVectorInputPort("camera_roll_target", CAMERA_ROLL_TARGET_SIZE)
                                      if self._three_axis else None)
            self._v_port = (self.DeclareVectorInputPort("v", linearised_input_size(gimbal))
                            if self.external_v else None)
            self._wind_port = (self.DeclareVectorInputPort("wind_estimate", AIR_MOTION_SIZE)
                               if self.wind_observer else None)
            self._cache = self.DeclareCacheEntry(
                "dfl_control", _value_producer(self._calc_control), {self.all_input_ports_ticket()}
            )
            self._outputs = {}
            offset = 0
            for name, size in _output_sizes(gimbal).items():
                self._outputs[name] = self.DeclareVectorOutputPort(
                    name, size, _slice_copier(self._cache, offset, size), {self._cache.ticket()}
                )
                offset += size

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.gains, other.camera_lever_arm_m, other.external_v,
                            other.gimbal, other.wind_observer, converter=converter)

        def _calc_control(self, context) -> np.ndarray:
            x_M = self._state_port.Eval(context)
            external_v = self._v_port.Eval(context) if self.external_v else None
            u_hat, v_cmd, decoupling = dfl_control(
                x_M[TWO_AXIS_STATE] if self._three_axis else x_M,
                self._compensator_port.Eval(context),
                self._reference_port.Eval(context),
                self.params,
                self._coefficients,
                self.camera_lever_arm_m,
                None if external_v is None else external_v[:V_SIZE],
                self._wind_port.Eval(context) if self.wind_observer else None,
            )
            if not self._three_axis:
                return np.concatenate([u_hat, v_cmd, decoupling])
            if external_v is not None:
                roll_rate = external_v[V_CAMERA_ROLL_RATE]
            else:
                target = self._roll_target_port.Eval(context)
                roll_rate = (target[CAMERA_ROLL_TARGET_RATE] + self._coefficients.camera_roll
                             * (target[CAMERA_ROLL_TARGET_ANGLE] - x_M[GIMBAL_CAMERA_ROLL]))
            zero = 0.0 * roll_rate  # the camera roll's row and column of Δ̂: its rate is its own input
            square = np.asarray(decoupling).reshape(V_SIZE, V_SIZE)
            bordered = [[*square[i], zero] for i in range(V_SIZE)] + [[zero] * V_SIZE + [1.0 + zero]]
            return np.concatenate([u_hat, [roll_rate], v_cmd, [roll_rate], np.array(bordered).reshape(-1)])

    return Impl


def _value_producer(calc):
    def store(context, abstract_value):
        abstract_value.set_value(calc(context))

    return ValueProducer(allocate=lambda: Value[object](None), calc=store)


def _slice_copier(cache_entry, offset: int, size: int):
    def copy(context, output):
        output.SetFromVector(cache_entry.Eval(context)[offset : offset + size])

    return copy


DflController = DflController_[None]
