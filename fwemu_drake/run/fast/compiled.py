"""Fast mode's compiled systems: the blocks' own equations as Drake ``SymbolicVectorSystem`` s.

This module owns the compiled forms of the multicopter side that Drake
evaluates in C++ (the aircraft's is :func:`fwemu_drake.run.aircraft.symbolic_aircraft_system`):
the controller's law up to the new input ``v`` (:func:`symbolic_controller_law`,
:func:`~fwemu_drake.models.dfl.dfl_intermediates` on Expressions) and the
extended multicopter (:func:`symbolic_extended_multicopter`: the plant's and
the compensator's ``ToSymbolic()`` dynamics driven by the law's input map
``û = α + β v``). Nothing here is written twice: every expression comes from
the models the Python blocks run.
"""

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.primitives import SymbolicVectorSystem

from ...layouts import (
    CAMERA_REFERENCE_SIZE,
    COMPENSATOR_THRUST,
    EXTENDED_COMPENSATOR,
    EXTENDED_MULTICOPTER,
    EXTENDED_STATE_SIZE,
    FAST_MULTICOPTER_EXTENDED,
    FAST_MULTICOPTER_OUTPUT_SIZE,
    FAST_MULTICOPTER_ROTATION,
    INPUT_GIMBAL_RATE,
    INPUT_THRUST_ACCEL,
    INPUT_TORQUE,
    LAW_OUTPUT_INTERMEDIATES,
    LAW_OUTPUT_ROTATION,
    LAW_OUTPUT_SIZE,
    LAW_REFERENCE_ANGULAR_VELOCITY,
    LAW_REFERENCE_AXES,
    LAW_REFERENCE_FEEDFORWARD,
    LAW_REFERENCE_SIZE,
    QUATERNION,
    REF_ANGULAR_VELOCITY,
    REF_SNAP,
)
from ...models.dfl import dfl_intermediates, dfl_outputs
from ...numerics.rotation import rotation_matrix_from_unit_quaternion
from ...scenario.resolve import ResolvedScenario
from ...systems import DynamicCompensator, MulticopterGimbalPlant


def stateless_system(input: np.ndarray, output: np.ndarray) -> SymbolicVectorSystem:
    """A SymbolicVectorSystem y = f(u). Drake's SymbolicVectorSystem demands a state whenever a
    Diagram asks for time derivatives, so this one carries one constant dummy state (ẋ = 0)."""
    dummy = MakeVectorVariable(1, "unused")
    return SymbolicVectorSystem(state=dummy, input=input, dynamics=np.array([0.0 * Expression(dummy[0])]),
                                output=output)


def expression_variables(n: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    variables = MakeVectorVariable(n, name)
    return variables, np.array([Expression(v) for v in variables])


def quiet_symbolic():
    """numpy's object ufuncs on Expressions leave the FPU 'invalid' flag set (no value is invalid)."""
    return np.errstate(invalid="ignore")


def symbolic_controller_law(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The controller's law up to the new input: :func:`~fwemu_drake.models.dfl.dfl_intermediates` as a
    stateless SymbolicVectorSystem.

    Input ``[x_M, χ, R_WM, law reference]`` (the extended multicopter's output,
    :data:`~fwemu_drake.layouts.FAST_MULTICOPTER_OUTPUT_SIZE`, then the reference
    source's, :data:`~fwemu_drake.layouts.LAW_REFERENCE_SIZE`); output the
    commanded ``v`` and the heading terms, then ``R_WM`` passed on
    (:data:`~fwemu_drake.layouts.LAW_OUTPUT_SIZE`), so that the input map reads
    the attitude's matrix instead of rebuilding it. The aircraft camera's axes
    and the derivatives of ``c2`` come from the polynomials (python mode computes
    the same from ``q_WA, ω_A, ω̇_A``), so the law converts no quaternion.
    """
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")  # [x_M, χ, R_WM]
    ref, eref = expression_variables(LAW_REFERENCE_SIZE, "ref")
    extended = eside[FAST_MULTICOPTER_EXTENDED]
    ex, echi, eR = extended[EXTENDED_MULTICOPTER], extended[EXTENDED_COMPENSATOR], eside[FAST_MULTICOPTER_ROTATION]
    with quiet_symbolic():
        # The reference in its usual layout: the position and its first three derivatives zero and the
        # feedforward in the snap's slot give dfl_intermediates' command its exact value (law_reference);
        # the attitude slots are not read (the axes replace them).
        reference = np.full(CAMERA_REFERENCE_SIZE, 0.0 * eref[0])
        reference[REF_SNAP] = eref[LAW_REFERENCE_FEEDFORWARD]
        reference[REF_ANGULAR_VELOCITY] = eref[LAW_REFERENCE_ANGULAR_VELOCITY]
        law = dfl_intermediates(ex, echi, reference, eR, eref[LAW_REFERENCE_AXES], resolved.multicopter,
                                resolved.feedback, resolved.multicopter_camera_lever_arm_m)
        return stateless_system(np.concatenate([side, ref]), np.concatenate([law, eR]))


def symbolic_extended_multicopter(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The multicopter, the compensator and the law's input map, as one SymbolicVectorSystem.

    State ``[x_M, χ]`` (17); input the controller law's output (``v``, the
    heading terms and ``R_WM``, :data:`~fwemu_drake.layouts.LAW_OUTPUT_SIZE`);
    dynamics those of the multicopter's and the compensator's ``ToSymbolic()``
    forms, driven by ``T = χ₀`` and by ``û = [T̈, τ, φ̇_G, θ̇_G]`` from
    :func:`~fwemu_drake.models.dfl.dfl_outputs` at the system's own state (the
    input map ``û = α(x̂) + β(x̂) v`` needs nothing else, so it costs no system
    of its own); output ``[x_M, χ, R_WM]``, a function of the state alone.
    """
    params = resolved.multicopter
    state, estate = expression_variables(EXTENDED_STATE_SIZE, "x")
    law, elaw = expression_variables(LAW_OUTPUT_SIZE, "v")
    ex, echi = estate[EXTENDED_MULTICOPTER], estate[EXTENDED_COMPENSATOR]
    with quiet_symbolic():
        R_WM = rotation_matrix_from_unit_quaternion(ex[QUATERNION]).reshape(-1)
        u_hat = dfl_outputs(ex, echi, elaw[LAW_OUTPUT_ROTATION], elaw[LAW_OUTPUT_INTERMEDIATES], params)[0]
        plant = MulticopterGimbalPlant(resolved.plant,  # the controller above keeps the nominal params
                                       camera_lever_arm_m=resolved.multicopter_camera_lever_arm_m).ToSymbolic()
        context = plant.CreateDefaultContext()
        context.SetContinuousState(ex)
        plant.get_thrust_input_port().FixValue(context, echi[COMPENSATOR_THRUST:COMPENSATOR_THRUST + 1])
        plant.get_torque_input_port().FixValue(context, u_hat[INPUT_TORQUE])
        plant.get_gimbal_rate_input_port().FixValue(context, u_hat[INPUT_GIMBAL_RATE])
        compensator = DynamicCompensator().ToSymbolic()
        compensator_context = compensator.CreateDefaultContext()
        compensator_context.SetContinuousState(echi)
        compensator.get_thrust_second_derivative_input_port().FixValue(
            compensator_context, u_hat[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1])
        dynamics = np.concatenate([plant.EvalTimeDerivatives(context).CopyToVector(),
                                   compensator.EvalTimeDerivatives(compensator_context).CopyToVector()])
        return SymbolicVectorSystem(state=state, input=law, dynamics=dynamics,
                                    output=np.concatenate([estate, R_WM]))
