"""Fast mode's compiled systems: the blocks' own equations as Drake ``SymbolicVectorSystem`` s.

This module owns the compiled forms of the multicopter side that Drake
evaluates in C++ (the aircraft's is :func:`fwemu_drake.run.aircraft.symbolic_aircraft_system`):
the controller's law up to the new input ``v`` (:func:`symbolic_controller_law`,
:func:`~fwemu_drake.models.dfl.dfl_intermediates` on Expressions) and the
extended multicopter (:func:`symbolic_extended_multicopter`: the plant's and
the compensator's ``ToSymbolic()`` dynamics driven by the law's input map
``û = α + β v``). Nothing here is written twice: every expression comes from
the models the Python blocks run.

With rotor drag, the drag's terms are a stage of their own (:class:`DragTermsStage`, in Python): the law
and the input map read them as inputs, so that Drake's expression trees, which share no subexpressions
when evaluated, stay small. With moving air at the multicopter the real air is another stateless stage
(:func:`symbolic_multicopter_wind`, fed by the Dryden gusts' C++ systems), and the wind observer is a
stateful one (:func:`symbolic_wind_observer`).
"""

import dataclasses

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import SymbolicVectorSystem

from ...layouts import (
    AIR_MOTION_SIZE,
    CAMERA_REFERENCE_SIZE,
    COMPENSATOR_THRUST,
    DRAG_TERMS_SIZE,
    EXTENDED_COMPENSATOR,
    EXTENDED_INPUT_SIZE,
    EXTENDED_MULTICOPTER,
    EXTENDED_STATE_SIZE,
    FAST_MULTICOPTER_EXTENDED,
    FAST_MULTICOPTER_OUTPUT_SIZE,
    FAST_MULTICOPTER_ROTATION,
    HEIGHT,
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
    MULTICOPTER_STATE_SIZE,
    QUATERNION,
    REF_ANGULAR_VELOCITY,
    REF_SNAP,
    WIND_OBSERVER_STATE_SIZE,
)
from ...models.dfl import dfl_intermediates, dfl_outputs, law_drag_terms
from ...models.turbulence import sheared_wind
from ...models.wind_observer import wind_observer_rates
from ...numerics.rotation import rotation_matrix_from_quaternion, rotation_matrix_from_unit_quaternion
from ...models.params import MulticopterParams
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


def _drag_terms_input(resolved: ResolvedScenario, inputs: list) -> np.ndarray | None:
    """With drag, appends the drag stage's 18 input variables to ``inputs`` and returns them as Expressions;
    None without drag."""
    if not resolved.has_drag:
        return None
    drag, edrag = expression_variables(DRAG_TERMS_SIZE, "d")
    inputs.append(drag)
    return edrag


def symbolic_sensed_side(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """What the controller reads with sensing, in the extended multicopter's output layout: input the sensed
    state ``x̂_M`` (15, the sensing chain's) then the extended multicopter's output (26); output ``[x̂_M, χ,
    R(q̂)]`` (26): the compensator's ``χ`` is the controller's own, and ``R(q̂)`` normalises the estimate's
    quaternion as python mode's controller does."""
    sensed, esensed = expression_variables(MULTICOPTER_STATE_SIZE, "s")
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")
    with quiet_symbolic():
        rotation = rotation_matrix_from_quaternion(esensed[QUATERNION]).reshape(-1)
        output = np.concatenate([esensed, eside[FAST_MULTICOPTER_EXTENDED][EXTENDED_COMPENSATOR], rotation])
        return stateless_system(np.concatenate([sensed, side]), output)


def symbolic_input_map(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The law's input map ``û = α(x̂) + β(x̂) v`` (:func:`~fwemu_drake.models.dfl.dfl_outputs`) as a stateless
    SymbolicVectorSystem, for sensing: input the controller's side (26, :func:`symbolic_sensed_side`), the
    law's output (18), then with drag the drag stage's terms (18); output ``û = [T̈, τ, φ̇_G, θ̇_G]`` (6)."""
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")
    law, elaw = expression_variables(LAW_OUTPUT_SIZE, "v")
    inputs = [side, law]
    edrag = _drag_terms_input(resolved, inputs)
    extended = eside[FAST_MULTICOPTER_EXTENDED]
    with quiet_symbolic():
        u_hat = dfl_outputs(extended[EXTENDED_MULTICOPTER], extended[EXTENDED_COMPENSATOR], elaw[LAW_OUTPUT_ROTATION],
                            elaw[LAW_OUTPUT_INTERMEDIATES], resolved.multicopter, drag_terms=edrag)[0]
        return stateless_system(np.concatenate(inputs), u_hat)


class DragTermsStage(LeafSystem):
    """The drag's terms the law reads (:func:`~fwemu_drake.models.dfl.law_drag_terms`, the controller's model),
    evaluated in Python on floats: fast mode's one stage that is not a SymbolicVectorSystem.

    Compiled, the terms' expressions are trees that Drake evaluates without sharing their common
    subexpressions (about 1 ms an evaluation, against about 0.1 ms here), and whose direct-feedthrough
    analysis alone takes seconds at every build (``docs/performance.md``).

    Input ``[x_M, χ, R_WM]`` (the extended multicopter's output), then with the observer its estimate
    ``[ŵ, ŵ̇, ŵ̈]`` (9): one vector port ``input``. Output ``drag_terms`` (18,
    :data:`~fwemu_drake.layouts.DragTerms`), direct feedthrough.
    """

    def __init__(self, resolved: ResolvedScenario):
        super().__init__()
        self._params = resolved.multicopter
        self._observer = resolved.feedback.wind_observer is not None
        size = FAST_MULTICOPTER_OUTPUT_SIZE + (AIR_MOTION_SIZE if self._observer else 0)
        self._input = self.DeclareVectorInputPort("input", size)
        self.DeclareVectorOutputPort("drag_terms", DRAG_TERMS_SIZE, self._calc_terms,
                                     {self._input.ticket()})

    def _calc_terms(self, context, output):
        side = self._input.Eval(context)
        extended = side[FAST_MULTICOPTER_EXTENDED]
        estimate = side[FAST_MULTICOPTER_OUTPUT_SIZE:] if self._observer else None
        output.SetFromVector(law_drag_terms(extended[EXTENDED_MULTICOPTER], extended[EXTENDED_COMPENSATOR],
                                            side[FAST_MULTICOPTER_ROTATION], self._params, estimate))


def symbolic_wind_observer(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The wind observer (:func:`~fwemu_drake.models.wind_observer.wind_observer_rates`, the controller's model)
    as a SymbolicVectorSystem: state ``[v̂, z1, z2, z3]`` (12), input the extended multicopter's output, output
    ``[ŵ, ŵ̇, ŵ̈]`` (9; ``ŵ̈`` feeds through from the input)."""
    state, estate = expression_variables(WIND_OBSERVER_STATE_SIZE, "z")
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")
    extended = eside[FAST_MULTICOPTER_EXTENDED]
    with quiet_symbolic():
        rates, estimate = wind_observer_rates(extended[EXTENDED_MULTICOPTER],
                                              extended[EXTENDED_COMPENSATOR][COMPENSATOR_THRUST], estate,
                                              resolved.multicopter, resolved.feedback.wind_observer)
        return SymbolicVectorSystem(state=state, input=side, dynamics=rates, output=estimate)


def symbolic_multicopter_wind(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The real air at the multicopter (:class:`~fwemu_drake.systems.multicopter_wind.MulticopterWind`'s
    equation, :func:`~fwemu_drake.models.turbulence.sheared_wind` plus the gusts) as a stateless
    SymbolicVectorSystem: input the extended multicopter's output, then with turbulence the gusts (3, m/s,
    W); output the air's velocity (3, m/s, W)."""
    setup = resolved.scenario.multicopter
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")
    inputs = [side]
    with quiet_symbolic():
        height = eside[FAST_MULTICOPTER_EXTENDED][EXTENDED_MULTICOPTER][HEIGHT]
        wind = sheared_wind(setup.wind_velocity_m_s, height, setup.wind_reference_height_m, setup.wind_shear_exponent)
        if resolved.multicopter_turbulence is not None:
            gust, egust = expression_variables(3, "g")
            inputs.append(gust)
            wind = np.array([wind[i] + egust[i] for i in range(3)])
        return stateless_system(np.concatenate(inputs), wind)


@dataclasses.dataclass(frozen=True)
class CompiledEquations:
    """One compiled system's equations as Drake Expressions: what a SymbolicVectorSystem wraps, and what a
    code generator reads."""

    inputs: np.ndarray
    """The input's Variables, in the system's input layout."""
    output: np.ndarray
    """The output's Expressions."""
    state: np.ndarray | None = None
    """The state's Variables (None: stateless)."""
    dynamics: np.ndarray | None = None
    """The state's time derivatives (Expressions; None: stateless)."""


def symbolic_controller_law(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The controller's law up to the new input (:func:`controller_law_equations`) as a stateless
    SymbolicVectorSystem."""
    equations = controller_law_equations(resolved)
    return stateless_system(equations.inputs, equations.output)


def controller_law_equations(resolved: ResolvedScenario) -> CompiledEquations:
    """The controller's law up to the new input: :func:`~fwemu_drake.models.dfl.dfl_intermediates` on
    Expressions.

    Input ``[x_M, χ, R_WM, law reference]`` (the extended multicopter's output,
    :data:`~fwemu_drake.layouts.FAST_MULTICOPTER_OUTPUT_SIZE`, then the reference
    source's, :data:`~fwemu_drake.layouts.LAW_REFERENCE_SIZE`), then with drag the
    drag stage's terms (:class:`DragTermsStage`); output the
    commanded ``v`` and the heading terms, then ``R_WM`` passed on
    (:data:`~fwemu_drake.layouts.LAW_OUTPUT_SIZE`), so that the input map reads
    the attitude's matrix instead of rebuilding it. The aircraft camera's axes
    and the derivatives of ``c2`` come from the polynomials (python mode computes
    the same from ``q_WA, ω_A, ω̇_A``), so the law converts no quaternion.
    """
    side, eside = expression_variables(FAST_MULTICOPTER_OUTPUT_SIZE, "x")  # [x_M, χ, R_WM]
    ref, eref = expression_variables(LAW_REFERENCE_SIZE, "ref")
    inputs = [side, ref]
    edrag = _drag_terms_input(resolved, inputs)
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
                                resolved.feedback, resolved.multicopter_camera_lever_arm_m, drag_terms=edrag)
        return CompiledEquations(np.concatenate(inputs), np.concatenate([law, eR]))


def symbolic_plant_rates(params: MulticopterParams, x_M: np.ndarray, thrust: np.ndarray, torque: np.ndarray,
                         gimbal_rate: np.ndarray, air: np.ndarray | None = None) -> np.ndarray:
    """The multicopter-gimbal plant's ``ẋ_M`` as Expressions: its ``ToSymbolic()`` form's time derivatives at the
    state ``x_M`` under the inputs ``thrust`` (1, N), ``torque`` (3, N·m), ``gimbal_rate`` and, with moving air,
    ``air`` (3, m/s, W; None: still air). Call it under :func:`quiet_symbolic`."""
    plant = MulticopterGimbalPlant(params).ToSymbolic()
    context = plant.CreateDefaultContext()
    context.SetContinuousState(x_M)
    plant.get_thrust_input_port().FixValue(context, thrust)
    plant.get_torque_input_port().FixValue(context, torque)
    plant.get_gimbal_rate_input_port().FixValue(context, gimbal_rate)
    if air is not None:
        plant.get_wind_velocity_input_port().FixValue(context, air)
    return plant.EvalTimeDerivatives(context).CopyToVector()


def symbolic_extended_multicopter(resolved: ResolvedScenario) -> SymbolicVectorSystem:
    """The multicopter, the compensator and the law's input map (:func:`extended_multicopter_equations`), as one
    SymbolicVectorSystem."""
    equations = extended_multicopter_equations(resolved)
    return SymbolicVectorSystem(state=equations.state, input=equations.inputs, dynamics=equations.dynamics,
                                output=equations.output)


def extended_multicopter_equations(resolved: ResolvedScenario) -> CompiledEquations:
    """The multicopter, the compensator and the law's input map, as Expressions.

    State ``[x_M, χ]`` (17); input the controller law's output (``v``, the
    heading terms and ``R_WM``, :data:`~fwemu_drake.layouts.LAW_OUTPUT_SIZE`), then
    with drag the drag stage's terms (18) (with sensing instead ``û`` (6), from
    :func:`symbolic_input_map`), then with moving air the real air's
    velocity at the multicopter (3, m/s, W: the plant's ``wind_velocity``);
    dynamics those of the multicopter's and the compensator's ``ToSymbolic()``
    forms, driven by ``T = χ₀`` and by ``û = [T̈, τ, φ̇_G, θ̇_G]`` from
    :func:`~fwemu_drake.models.dfl.dfl_outputs` at the system's own state (the
    input map ``û = α(x̂) + β(x̂) v`` needs nothing else, so it costs no system
    of its own); output ``[x_M, χ, R_WM]``, a function of the state alone.
    """
    params = resolved.multicopter
    state, estate = expression_variables(EXTENDED_STATE_SIZE, "x")
    inputs, edrag, eair = [], None, None
    if resolved.sensed:  # the input map is a stage of its own, on the sensed state
        mapped, u_hat = expression_variables(EXTENDED_INPUT_SIZE, "u")
        inputs.append(mapped)
    else:
        law, elaw = expression_variables(LAW_OUTPUT_SIZE, "v")
        inputs.append(law)
        edrag = _drag_terms_input(resolved, inputs)
    if resolved.multicopter_air_moves:
        air, eair = expression_variables(3, "air")
        inputs.append(air)
    ex, echi = estate[EXTENDED_MULTICOPTER], estate[EXTENDED_COMPENSATOR]
    with quiet_symbolic():
        R_WM = rotation_matrix_from_unit_quaternion(ex[QUATERNION]).reshape(-1)
        if not resolved.sensed:
            u_hat = dfl_outputs(ex, echi, elaw[LAW_OUTPUT_ROTATION], elaw[LAW_OUTPUT_INTERMEDIATES], params,
                                drag_terms=edrag)[0]
        # The controller above keeps the nominal params; the plant flies the real ones.
        plant_rates = symbolic_plant_rates(resolved.plant, ex, echi[COMPENSATOR_THRUST:COMPENSATOR_THRUST + 1],
                                           u_hat[INPUT_TORQUE], u_hat[INPUT_GIMBAL_RATE], eair)
        compensator = DynamicCompensator().ToSymbolic()
        compensator_context = compensator.CreateDefaultContext()
        compensator_context.SetContinuousState(echi)
        compensator.get_thrust_second_derivative_input_port().FixValue(
            compensator_context, u_hat[INPUT_THRUST_ACCEL:INPUT_THRUST_ACCEL + 1])
        dynamics = np.concatenate([plant_rates, compensator.EvalTimeDerivatives(compensator_context).CopyToVector()])
        return CompiledEquations(np.concatenate(inputs), np.concatenate([estate, R_WM]), state, dynamics)
