"""The dynamic feedback linearising controller as a Drake system: :class:`DflController`.

This module owns the controller's ports and its cached evaluation; the law is
:func:`~fwemu_drake.models.dfl.dfl_control`.
"""

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    CAMERA_REFERENCE_SIZE,
    COMPENSATOR_STATE_SIZE,
    DECOUPLING_MATRIX_SIZE,
    MULTICOPTER_STATE_SIZE,
    V_SIZE,
)
from ..models.dfl import ControllerGains, dfl_control, feedback_coefficients_of
from ..models.params import MulticopterParams, load_multicopter_params, validate_multicopter_params


_OUTPUT_SIZES = {"thrust_second_derivative": 1, "torque": 3, "gimbal_rate": 2, "commanded_v": V_SIZE,
                 "decoupling_matrix": DECOUPLING_MATRIX_SIZE}
"""The outputs, in the order of the cached evaluation ``[û, v, Δ_n]``."""


@TemplateSystem.define("DflController_")
def DflController_(T):
    class Impl(LeafSystem_[T]):
        """Dynamic feedback linearisation of the extended multicopter (``docs/model.md``).

        .. pydrake_system::

            name: DflController
            input_ports:
            - reference
            - multicopter_state
            - compensator_state
            - v (only with external_v=True)
            output_ports:
            - thrust_second_derivative
            - torque
            - gimbal_rate
            - commanded_v
            - decoupling_matrix

        - ``reference`` (25): ``v_MC`` from :class:`ReferenceCameraExtractor`.
        - ``multicopter_state`` (15): the multicopter plant's ``state``.
        - ``compensator_state`` (2): ``χ = [T (N), Ṫ (N/s)]``.
        - ``v`` (6): with ``external_v=True``, the new input of the linearised
          system, ``[p⁽⁴⁾ (m/s⁴, W), ḧ (1/s²), φ̇_G, θ̇_G (rad/s)]``, replacing
          the tracking law (for Brunovsky-form analysis).
        - ``thrust_second_derivative`` (1): ``T̈`` (N/s²), to the compensator.
        - ``torque`` (3): ``τ`` (N·m, body FLU).
        - ``gimbal_rate`` (2): ``[φ̇_G, θ̇_G]`` (rad/s).
        - ``commanded_v`` (6): the ``v`` realised (units as the ``v`` input).
        - ``decoupling_matrix`` (36): ``Δ̂`` with scaled inputs, row-major
          (see :func:`dfl_control`); its smallest singular value is the
          singularity margin.

        All outputs come from one cached evaluation per context. Scalar types:
        float, AutoDiffXd, Expression.
        """

        def _construct(self, params: MulticopterParams | None = None, gains: ControllerGains | None = None,
                       camera_lever_arm_m=(0.0, 0.0, 0.0), external_v: bool = False, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = validate_multicopter_params(params or load_multicopter_params())
            self.gains = gains or ControllerGains()
            self.camera_lever_arm_m = np.array(camera_lever_arm_m, dtype=float).reshape(3)
            self.external_v = bool(external_v)
            self._coefficients = feedback_coefficients_of(self.gains)
            self._reference_port = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._state_port = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self._compensator_port = self.DeclareVectorInputPort("compensator_state", COMPENSATOR_STATE_SIZE)
            self._v_port = self.DeclareVectorInputPort("v", V_SIZE) if self.external_v else None
            self._cache = self.DeclareCacheEntry(
                "dfl_control", _value_producer(self._calc_control), {self.all_input_ports_ticket()}
            )
            self._outputs = {}
            offset = 0
            for name, size in _OUTPUT_SIZES.items():
                self._outputs[name] = self.DeclareVectorOutputPort(
                    name, size, _slice_copier(self._cache, offset, size), {self._cache.ticket()}
                )
                offset += size

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, other.gains, other.camera_lever_arm_m, other.external_v,
                            converter=converter)

        def get_reference_input_port(self):
            """Returns the ``reference`` input port."""
            return self._reference_port

        def get_multicopter_state_input_port(self):
            """Returns the ``multicopter_state`` input port."""
            return self._state_port

        def get_compensator_state_input_port(self):
            """Returns the ``compensator_state`` input port."""
            return self._compensator_port

        def get_v_input_port(self):
            """Returns the ``v`` input port (``external_v=True`` only)."""
            return self._v_port

        def get_thrust_second_derivative_output_port(self):
            """Returns the ``thrust_second_derivative`` output port."""
            return self._outputs["thrust_second_derivative"]

        def get_torque_output_port(self):
            """Returns the ``torque`` output port."""
            return self._outputs["torque"]

        def get_gimbal_rate_output_port(self):
            """Returns the ``gimbal_rate`` output port."""
            return self._outputs["gimbal_rate"]

        def get_commanded_v_output_port(self):
            """Returns the ``commanded_v`` output port."""
            return self._outputs["commanded_v"]

        def get_decoupling_matrix_output_port(self):
            """Returns the ``decoupling_matrix`` output port."""
            return self._outputs["decoupling_matrix"]

        def _calc_control(self, context) -> np.ndarray:
            u_hat, v_cmd, decoupling = dfl_control(
                self._state_port.Eval(context),
                self._compensator_port.Eval(context),
                self._reference_port.Eval(context),
                self.params,
                self._coefficients,
                self.camera_lever_arm_m,
                self._v_port.Eval(context) if self.external_v else None,
            )
            return np.concatenate([u_hat, v_cmd, decoupling])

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
