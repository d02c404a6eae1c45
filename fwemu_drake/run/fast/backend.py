"""The fast simulation mode: the same blocks evaluated in compiled code (issue 5).

This module owns ``simulation_mode: fast``. The aircraft and the multicopter
side (controller, compensator, plant) are turned into Drake
``SymbolicVectorSystem`` s from the blocks' own scalar-generic code
(``ToSymbolic`` of the plants, the :func:`dfl_control` stages on
Expressions), which Drake evaluates in C++: the controller's law up to the
new input ``v`` (:func:`symbolic_controller_law`) and the extended
multicopter — the plant, the compensator and the law's input map
``û = α + β v`` (:func:`symbolic_extended_multicopter`). The reference does
not depend on the multicopter, so it is computed once: the aircraft is
simulated alone by error-controlled RK5, stopping at knots every
``knot_period_s`` and at every pilot step; the exact Taylor data at the knots
(the camera position to fourth order; ``ω_A``, ``R_WA`` and the state to
third) fixes Hermite polynomials (degree 9 and 7) (:class:`ReferencePolynomials`,
shareable across a sweep). One ``TrajectorySource`` feeds the law what it
reads of them (:func:`law_reference`), one piece between pilot steps at a time
(:func:`advance_fast`); a single run flies the aircraft on a thread while the
multicopter runs through the knots flown so far. The metrics and files are those of python mode; the
signals the loop does not carry as ports (``û``, ``Δ_n``) are computed from
the log after the run by the controller's own functions."""

import dataclasses
import functools
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import (
    LogVectorOutput,
    Multiplexer,
    SymbolicVectorSystem,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import BezierCurve, CompositeTrajectory, PiecewisePolynomial

from .dfl_controller import DFL_INTERMEDIATE_NAMES, _coefficients, dfl_outputs
from .diagram import PilotSchedule, aircraft_initial_state, pilot_schedule
from .fixed_wing import FixedWingPlant, air_data_of_state
from .layouts import FIXED_WING_STATE_SIZE, MULTICOPTER_STATE_SIZE
from .multicopter_gimbal import camera_pose
from .params import FixedWingParams, MulticopterParams
from .reference import FastCameraReference
from .rotation import quaternion_product, rotation_matrix_from_quaternion, rotation_matrix_from_unit_quaternion
from .scenario import Scenario, aircraft_params, multicopter_params

if TYPE_CHECKING:
    from .dfl_controller import ControllerGains
    from .simulation import RunResult

POSITION_ORDER = 4
"""Derivatives of the camera position matched at both ends of a segment (degree 2·4 + 1 = 9)."""
ATTITUDE_ORDER = 3
"""Derivatives of ``ω_A`` and ``R_WA`` matched at both ends (degree 7)."""


def _hermite_matrix(h: float, order: int = POSITION_ORDER) -> np.ndarray:
    """Maps the Taylor coefficients (orders 0…order) at both ends of a segment of length h to the
    monomial coefficients of the Hermite polynomial (degree 2·order + 1).

    Solved in the scaled time ``s/h`` (a well-conditioned system), then rescaled.
    """
    n = 2 * (order + 1)
    A = np.zeros((n, n))
    for k in range(order + 1):
        A[k, k] = 1.0  # P⁽ᵏ⁾(0)/k! = c_k
        for j in range(k, n):  # P⁽ᵏ⁾(1)/k! = Σ_j C(j, k) c_j in the scaled time
            A[order + 1 + k, j] = math.comb(j, k)
    # Scaled data: the k-th Taylor coefficient times h^k; scaled result: c_j times h^j.
    powers = h ** np.arange(order + 1)
    data_scale = np.concatenate([powers, powers])
    return np.diag(h ** -np.arange(n)) @ np.linalg.inv(A) @ np.diag(data_scale)


@dataclasses.dataclass(frozen=True)
class HermiteSegments:
    """Piecewise polynomials as arrays: each segment's monomial coefficients in its local time, evaluated
    by numpy at many times at once (fast mode's post-processing; Drake's ``PiecewisePolynomial`` of the
    same data is :meth:`polynomial`)."""

    knots: np.ndarray
    """Segment boundaries (s), (n + 1,)."""
    coefficients: np.ndarray
    """(n, rows, degree + 1): segment i is ``Σ_j c[i, :, j] (t − knots[i])^j``."""
    degrees: tuple = ()
    """Each row's degree (rows stacked from polynomials of lower degree are zero-padded); empty: all
    ``degree``."""

    def row_degrees(self) -> tuple:
        """Each row's degree."""
        return self.degrees or (self.coefficients.shape[-1] - 1,) * self.coefficients.shape[1]

    def derivative(self, order: int = 1) -> "HermiteSegments":
        """The segments of the ``order``-th derivative (degrees lowered by ``order``; zero beyond the degree)."""
        if order >= self.coefficients.shape[-1]:
            return HermiteSegments(self.knots, np.zeros((*self.coefficients.shape[:2], 1)),
                                   (0,) * self.coefficients.shape[1])
        powers = np.arange(order, self.coefficients.shape[-1])
        weights = np.array([math.perm(int(j), order) for j in powers], dtype=float)
        return HermiteSegments(self.knots, self.coefficients[..., order:] * weights,
                               tuple(max(d - order, 0) for d in self.row_degrees()))

    def rows(self, selection: slice) -> "HermiteSegments":
        """The segments of some rows only."""
        return HermiteSegments(self.knots, self.coefficients[:, selection], self.row_degrees()[selection])

    @staticmethod
    def stack(parts: list) -> "HermiteSegments":
        """The rows of several segment sets on the same knots, one above the other."""
        if any(not np.array_equal(part.knots, parts[0].knots) for part in parts):
            raise ValueError("HermiteSegments.stack needs segments on the same knots")
        width = max(part.coefficients.shape[-1] for part in parts)
        padded = [np.pad(part.coefficients, ((0, 0), (0, 0), (0, width - part.coefficients.shape[-1])))
                  for part in parts]
        return HermiteSegments(parts[0].knots, np.concatenate(padded, axis=1),
                               tuple(d for part in parts for d in part.row_degrees()))

    @staticmethod
    def concatenate(parts: list) -> "HermiteSegments":
        """Consecutive segment sets (each starting at the knot where the one before ends) as one."""
        if any(not np.isclose(a.knots[-1], b.knots[0], rtol=0.0, atol=1e-12) or a.row_degrees() != b.row_degrees()
               for a, b in zip(parts, parts[1:])):
            raise ValueError("HermiteSegments.concatenate needs consecutive segments with the same rows")
        return HermiteSegments(np.concatenate([parts[0].knots] + [part.knots[1:] for part in parts[1:]]),
                               np.concatenate([part.coefficients for part in parts]), parts[0].degrees)

    def values(self, t: np.ndarray, derivative: int = 0, from_left: bool = False) -> np.ndarray:
        """Values (rows, len(t)) of the polynomials or their ``derivative``-th derivative at the times ``t`` (s).

        On a break, the segment that starts there (as Drake's ``PiecewisePolynomial``), or with
        ``from_left`` the one that ends there.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        segment = np.searchsorted(self.knots, t, side="left" if from_left else "right") - 1
        segment = np.clip(segment, 0, len(self.knots) - 2)
        c = (self.derivative(derivative) if derivative else self).coefficients[segment]  # (k, rows, degree + 1)
        s = (t - self.knots[segment])[:, None]
        result = c[..., -1]
        for j in range(c.shape[-1] - 2, -1, -1):  # Horner
            result = result * s + c[..., j]
        return result.T

    def polynomial(self) -> PiecewisePolynomial:
        """The same segments as a Drake ``PiecewisePolynomial`` (each row with its own degree's terms)."""
        ends = [d + 1 for d in self.row_degrees()]
        segments = [np.array([[Polynomial(row[:end])] for row, end in zip(segment, ends)])
                    for segment in self.coefficients]
        return PiecewisePolynomial(segments, list(self.knots))

    def bezier_curves(self) -> list[BezierCurve]:
        """The same segments as Drake ``BezierCurve`` s, one per segment (for a ``CompositeTrajectory``).

        Each segment's monomial coefficients ``a_j`` in ``s = t − t_i ∈ [0, h]`` become its Bernstein
        control points ``b_k = Σ_{j≤k} C(k, j)/C(n, j) a_j h^j`` (an exact, positive map). Built ~10×
        faster than :meth:`polynomial` and evaluated ~2× faster, which is why fast mode's source
        holds them. A curve is not extrapolated: read past its end, it gives its end value.
        """
        n = self.coefficients.shape[-1] - 1
        to_bernstein = np.array([[math.comb(k, j) / math.comb(n, j) if j <= k else 0.0 for j in range(n + 1)]
                                 for k in range(n + 1)])
        lengths = np.diff(self.knots)
        control_points = (self.coefficients * lengths[:, None, None] ** np.arange(n + 1)) @ to_bernstein.T
        return [BezierCurve(float(self.knots[i]), float(self.knots[i + 1]), control_points[i])
                for i in range(len(lengths))]


@dataclasses.dataclass
class ReferencePolynomials:
    """The aircraft and its camera as piecewise polynomials (build once, share across a sweep)."""

    values: HermiteSegments
    """The aircraft camera's reference (:data:`REFERENCE_VALUES_SIZE` rows): ``p_AC`` (m, W; degree 9)
    and its four derivatives, ``ω_A`` (rad/s, body) and ``R_WA`` (row-major; its columns are the
    camera axes ``c_i``) (degree 7), and the first two derivatives of its second column
    ``c2 = R_WA e2`` (what the heading needs); derivatives exact up to the Hermite error. The law
    reads them combined (:func:`law_reference`)."""
    state_segments: HermiteSegments
    """The aircraft state ``x_A(t)`` (13, :class:`~fwemu_drake.fixed_wing.FixedWingPlant`'s layout),
    degree 7: what fast mode logs for the aircraft (:meth:`aircraft_states_at`; as a Drake
    ``PiecewisePolynomial``, :attr:`aircraft_state`)."""
    knot_times: np.ndarray
    """Segment boundaries (s): every ``knot_period_s`` and at every pilot step."""
    pilot_times: np.ndarray
    pilot_inputs: np.ndarray
    """The pilot's schedule ``u_A(t)`` it was flown with (:func:`~fwemu_drake.diagram.pilot_schedule`)."""
    build_time_s: float
    """The work (s) of building them: the flight's and the fits' (they may overlap a run's)."""

    @staticmethod
    def concatenate(parts: list) -> "ReferencePolynomials":
        """Consecutive pieces of one flight (each from the knot where the one before ends) as one; its
        build time is theirs summed."""
        values = HermiteSegments.concatenate([part.values for part in parts])
        return ReferencePolynomials(
            values=values, state_segments=HermiteSegments.concatenate([part.state_segments for part in parts]),
            knot_times=values.knots, pilot_times=parts[0].pilot_times, pilot_inputs=parts[0].pilot_inputs,
            build_time_s=sum(part.build_time_s for part in parts))

    @functools.cached_property
    def aircraft_state(self) -> PiecewisePolynomial:
        """The aircraft state ``x_A(t)`` (13) as a Drake ``PiecewisePolynomial`` (built on first use)."""
        return self.state_segments.polynomial()

    def aircraft_states_at(self, t: np.ndarray) -> np.ndarray:
        """The aircraft state (13, len(t)) at the times ``t`` (s)."""
        return self.state_segments.values(t)

    def step_times(self) -> np.ndarray:
        """The pilot's steps inside the run (s): where the reference's derivatives jump."""
        end = self.knot_times[-1]
        return self.pilot_times[(self.pilot_times > 0.0) & (self.pilot_times < end)]

    def piece_bounds(self, t: float) -> tuple[float, float]:
        """``(start, end)`` (s) of the stretch between the pilot's steps that holds ``t`` (a step
        starts the stretch after it)."""
        steps = self.step_times()
        i = int(np.searchsorted(steps, t, side="right"))
        bounds = np.concatenate([[self.knot_times[0]], steps, [self.knot_times[-1]]])
        return float(bounds[i]), float(bounds[i + 1])

    def piece_segments(self, t: float) -> tuple[int, int, float]:
        """``(first, count, end)``: the segments (of :attr:`knot_times`) between the pilot's steps around
        ``t``, and where they end (s). Each piece ends at a step, so that an integrator stage at the step
        sees the values before it (a piecewise trajectory read at a break gives the next segment's)."""
        start, end = self.piece_bounds(t)
        first, last = np.searchsorted(self.knot_times, start), np.searchsorted(self.knot_times, end)
        return int(first), int(last - first), end


def quaternion_taylor(q: np.ndarray, w_coefficients: np.ndarray, order: int) -> np.ndarray:
    """Taylor coefficients (4, order + 1) of ``q(t)`` from ``q̇ = ½ q ⊗ (0, ω)``.

    Args:
        q: the unit quaternion at the expansion point (4), or several in columns (4, B).
        w_coefficients: Taylor coefficients of ``ω(t)`` (rad/s, body), (3, ≥ order)
            or (3, ≥ order, B).

    Returns:
        (4, order + 1), or (4, order + 1, B) for several points.
    """
    coefficients = [np.asarray(q, dtype=float)]
    zero = np.zeros_like(coefficients[0][0])
    for k in range(order):
        # (q ⊗ (0, ω))_k: the Cauchy product of the two series.
        rate = sum(quaternion_product(coefficients[i], np.array([zero, *w_coefficients[:, k - i]]))
                   for i in range(k + 1))
        coefficients.append(0.5 * rate / (k + 1))
    return np.stack(coefficients, axis=1)


def symbolic_aircraft_system(params: FixedWingParams, wind_W: np.ndarray) -> SymbolicVectorSystem:
    """The aircraft plant as a SymbolicVectorSystem (input ``u_A``, output the state)."""
    x = MakeVectorVariable(13, "xA")
    u = MakeVectorVariable(4, "uA")
    # Any default state will do (the variables replace it); giving one spares the plant its trim solve.
    plant = FixedWingPlant(params, default_state=np.eye(1, FIXED_WING_STATE_SIZE, 3).ravel()).ToSymbolic()
    context = plant.CreateDefaultContext()
    context.SetContinuousState(np.array([Expression(v) for v in x]))
    plant.get_control_input_port().FixValue(context, np.array([Expression(v) for v in u]))
    plant.get_wind_velocity_input_port().FixValue(context, np.asarray(wind_W, dtype=float))
    with _quiet_symbolic():
        dynamics = plant.EvalTimeDerivatives(context).CopyToVector()
    return SymbolicVectorSystem(state=x, input=u, dynamics=dynamics, output=np.array([Expression(v) for v in x]))


def _stateless(input: np.ndarray, output: np.ndarray) -> SymbolicVectorSystem:
    """A SymbolicVectorSystem y = f(u). Drake's SymbolicVectorSystem demands a state whenever a
    Diagram asks for time derivatives, so this one carries one constant dummy state (ẋ = 0)."""
    dummy = MakeVectorVariable(1, "unused")
    return SymbolicVectorSystem(state=dummy, input=input, dynamics=np.array([0.0 * Expression(dummy[0])]),
                                output=output)


def _variables(n: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    variables = MakeVectorVariable(n, name)
    return variables, np.array([Expression(v) for v in variables])


def _quiet_symbolic():
    """numpy's object ufuncs on Expressions leave the FPU 'invalid' flag set (no value is invalid)."""
    return np.errstate(invalid="ignore")


EXTENDED_STATE_SIZE = MULTICOPTER_STATE_SIZE + 2
"""The extended multicopter's state ``[x_M (15), χ (2)]`` (SPEC §6's ``x̂``)."""

MULTICOPTER_OUTPUT_SIZE = EXTENDED_STATE_SIZE + 9
"""The extended multicopter's output: ``[x_M, χ]`` (17) and ``R_WM`` (9, row-major, from the unit quaternion)."""

LAW_OUTPUT_SIZE = 18
"""The compiled law's output: ``v`` and the heading terms (9,
:data:`~fwemu_drake.dfl_controller.DFL_INTERMEDIATE_NAMES`), then ``R_WM`` (9) passed on from its input, so
that the extended multicopter's input map reads the attitude's matrix instead of rebuilding it from the
quaternion at every use (~2 % of a full evaluation)."""

REFERENCE_VALUES_SIZE = 33
"""Rows of :attr:`ReferencePolynomials.values`: ``p_AC`` and its four derivatives (15, W), ``ω_A`` (3, body),
``R_WA`` (9, row-major), and ``ċ2, c̈2`` (6, W; ``c2`` itself is ``R_WA`` 's second column)."""

LAW_REFERENCE_SIZE = 21
"""What the ``reference`` source gives the controller's law (:func:`law_reference`): the position
feedforward ``p⁗ + k₃ p‴ + k₂ p̈ + k₁ ṗ + k₀ p`` of ``p_AC`` (3, m/s⁴, W), then ``ω_A``, ``R_WA``,
``ċ2, c̈2`` as in :attr:`ReferencePolynomials.values` (18)."""


def law_reference(values: HermiteSegments, gains: "ControllerGains") -> HermiteSegments:
    """The reference as the law reads it: :attr:`ReferencePolynomials.values` with the camera position's
    five rows folded into the one combination the law takes of them (:data:`LAW_REFERENCE_SIZE`).

    The position channel's command is ``p⁗* + Σ_k k_k (p⁽ᵏ⁾* − p⁽ᵏ⁾)``, and the targets ``p⁽ᵏ⁾*`` are
    the reference's minus lever-arm terms of the multicopter's own state, so the reference enters it
    only as ``p⁗ + Σ_k k_k p⁽ᵏ⁾``: one polynomial (degree 9) instead of fifteen rows, which the
    compiled law then neither reads nor sums. ``gains``: the scenario's ``controller``.
    """
    k = _coefficients(gains).position  # (4, 3): k_0 … k_3 of each axis
    c = values.coefficients
    feedforward = c[:, 12:15] + sum(k[i][:, None] * c[:, 3 * i: 3 * i + 3] for i in range(POSITION_ORDER))
    rows = HermiteSegments(values.knots, feedforward, values.row_degrees()[0:3])
    return HermiteSegments.stack([rows, values.rows(slice(15, None))])


def symbolic_controller_law(params: MulticopterParams, scenario: Scenario) -> SymbolicVectorSystem:
    """The controller's law up to the new input: :func:`~fwemu_drake.dfl_controller.dfl_intermediates` as a
    stateless SymbolicVectorSystem.

    Input ``[x_M, χ, R_WM, law reference]`` (:data:`MULTICOPTER_OUTPUT_SIZE` +
    :data:`LAW_REFERENCE_SIZE`: the extended multicopter's output, then the
    reference source's, :func:`law_reference`); output the commanded ``v`` and the heading terms
    (:data:`~fwemu_drake.dfl_controller.DFL_INTERMEDIATE_NAMES`), then ``R_WM`` passed on
    (:data:`LAW_OUTPUT_SIZE`). ``R_WM`` comes
    with the multicopter's output and the aircraft camera's axes with the
    derivatives of ``c2`` from the polynomials (python mode computes the same
    from ``q_WA, ω_A, ω̇_A``,
    :func:`~fwemu_drake.dfl_controller.aircraft_camera_axes`), so the law
    converts no quaternion.
    """
    from .dfl_controller import dfl_intermediates

    coefficients = _coefficients(scenario.controller)
    lever = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    side, eside = _variables(MULTICOPTER_OUTPUT_SIZE, "x")  # [x_M, χ, R_WM]
    ref, eref = _variables(LAW_REFERENCE_SIZE, "ref")
    ex, echi, eR = eside[0:15], eside[15:17], eside[17:26]
    eaxes = eref[6:21]  # R_WA, ċ2, c̈2: aircraft_camera_axes's layout
    with _quiet_symbolic():
        # The reference in its usual layout: the position and its first three derivatives zero and the
        # feedforward in the snap's slot give dfl_intermediates' command its exact value (law_reference);
        # the attitude slots are not read (the axes replace them).
        zero = 0.0 * eref[0]
        reference = np.concatenate([np.full(12, zero), eref[0:3], np.full(4, zero), eref[3:6], np.full(3, zero)])
        law = dfl_intermediates(ex, echi, reference, eR, eaxes, params, coefficients, lever)
        return _stateless(np.concatenate([side, ref]), np.concatenate([law, eR]))


def symbolic_extended_multicopter(params: MulticopterParams, scenario: Scenario) -> SymbolicVectorSystem:
    """The multicopter, the compensator and the law's input map, as one SymbolicVectorSystem.

    State ``[x_M, χ]`` (:data:`EXTENDED_STATE_SIZE`); input the controller law's
    output (``v``, the heading terms and ``R_WM``, :data:`LAW_OUTPUT_SIZE`); dynamics those of the
    multicopter's and the compensator's ``ToSymbolic()`` forms, driven by
    ``T = χ₀`` and by ``û = [T̈, τ, φ̇_G, θ̇_G]`` from
    :func:`~fwemu_drake.dfl_controller.dfl_outputs` at the system's own state
    (the input map ``û = α(x̂) + β(x̂) v`` needs nothing else, so it costs no
    system of its own); output ``[x_M, χ, R_WM]``
    (:data:`MULTICOPTER_OUTPUT_SIZE`), a function of the state alone.
    """
    from .compensator import DynamicCompensator
    from .multicopter_gimbal import MulticopterGimbalPlant

    lever = np.asarray(scenario.multicopter.camera_lever_arm_m, dtype=float)
    state, estate = _variables(EXTENDED_STATE_SIZE, "x")
    law, elaw = _variables(LAW_OUTPUT_SIZE, "v")
    intermediates = len(DFL_INTERMEDIATE_NAMES)
    ex, echi = estate[0:MULTICOPTER_STATE_SIZE], estate[MULTICOPTER_STATE_SIZE:]
    with _quiet_symbolic():
        R_WM = rotation_matrix_from_unit_quaternion(ex[3:7]).reshape(-1)
        u_hat = dfl_outputs(ex, echi, elaw[intermediates:], elaw[:intermediates], params)[0]
        plant = MulticopterGimbalPlant(params, camera_lever_arm_m=lever).ToSymbolic()
        context = plant.CreateDefaultContext()
        context.SetContinuousState(ex)
        plant.get_thrust_input_port().FixValue(context, echi[0:1])
        plant.get_torque_input_port().FixValue(context, u_hat[1:4])
        plant.get_gimbal_rate_input_port().FixValue(context, u_hat[4:6])
        compensator = DynamicCompensator().ToSymbolic()
        compensator_context = compensator.CreateDefaultContext()
        compensator_context.SetContinuousState(echi)
        compensator.get_thrust_second_derivative_input_port().FixValue(compensator_context, u_hat[0:1])
        dynamics = np.concatenate([plant.EvalTimeDerivatives(context).CopyToVector(),
                                   compensator.EvalTimeDerivatives(compensator_context).CopyToVector()])
        return SymbolicVectorSystem(state=state, input=law, dynamics=dynamics,
                                    output=np.concatenate([estate, R_WM]))


def knot_times(scenario: Scenario, pilot_times: np.ndarray, knot_period_s: float) -> np.ndarray:
    """Segment boundaries (s): every pilot step, the end, and the ``knot_period_s`` grid between them.

    Grid points closer than half a period to a step or to the end are left
    out: a short segment would divide the aircraft's integration error by its
    length to the fourth power in the snap.
    """
    duration = scenario.duration_s
    fixed = _sorted_distinct(np.concatenate([[0.0], pilot_times[(pilot_times > 0.0) & (pilot_times < duration)],
                                             [duration]]))
    grid = np.arange(0.0, duration, knot_period_s)
    far = np.abs(grid[:, None] - fixed[None, :]).min(axis=1) >= 0.5 * knot_period_s
    return _sorted_distinct(np.concatenate([fixed, grid[far]]))


def _sorted_distinct(values: np.ndarray) -> np.ndarray:
    """Sorted, repeats removed (``np.unique`` without the ~15 ms it costs on its first call)."""
    values = np.sort(values)
    return values[np.r_[True, np.diff(values) > 0.0]]


class AircraftFlight:
    """The aircraft flown alone (compiled), stopping at every knot: what the reference is fitted to.

    The aircraft is integrated by error-controlled RK5 at ``aircraft_accuracy``
    (not by the scenario's integrator: Hermite data must lie on one smooth
    trajectory, and a low-order trajectory's local errors, divided by ``h⁴``
    in the snap, would dominate it), stopping at the :func:`knot_times`. The
    flight ends early where the airspeed falls below ``limits.min_airspeed_m_s``
    or the state stops being finite (:func:`fit_reference` then reports it).

    :meth:`fly` may run on a thread of its own (Drake's ``AdvanceTo`` releases
    the GIL): :func:`simulate_fast` integrates the multicopter on the knots
    flown so far while the rest of the flight is integrated.
    """

    def __init__(self, scenario: Scenario, knot_period_s: float = 0.2, aircraft_accuracy: float = 1e-8):
        """Trims the aircraft and sets up its compiled simulator (nothing is integrated yet).

        Args:
            scenario: the scenario (its aircraft, pilot, wind, duration and limits).
            knot_period_s: knot spacing (s) between the pilot's steps.
            aircraft_accuracy: the RK5 integrator's target accuracy (relative).
        """
        self.scenario = scenario
        self.params = aircraft_params(scenario)
        x_A0, trim = aircraft_initial_state(scenario, self.params)
        self.pilot_times, self.pilot_inputs = pilot_schedule(scenario, trim)
        self.wind = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
        self.extractor = FastCameraReference(self.params, np.asarray(scenario.aircraft.camera_lever_arm_m,
                                                                     dtype=float))
        """The reference extractor's arithmetic the knots are expanded with."""
        self.planned_knots = knot_times(scenario, self.pilot_times, knot_period_s)
        builder = DiagramBuilder()
        pilot = builder.AddNamedSystem("pilot", PilotSchedule(self.pilot_times, self.pilot_inputs))
        aircraft = builder.AddNamedSystem("fixed_wing", symbolic_aircraft_system(self.params, self.wind))
        builder.Connect(pilot.get_output_port(), aircraft.get_input_port())
        self._simulator = Simulator(builder.Build())
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta5", accuracy=aircraft_accuracy,
                                             max_step_size=knot_period_s), self._simulator)
        self._aircraft_context = aircraft.GetMyMutableContextFromRoot(self._simulator.get_mutable_context())
        self._aircraft_context.SetContinuousState(x_A0)
        self.states = [x_A0]
        """The states (13) at ``planned_knots[:len(states)]``, appended as they are flown."""
        self.failure = ""
        """Why the integrator stopped the flight, if it did."""
        self.finished = False
        self.flight_time_s = 0.0
        """CPU time (s) of the flight's own thread: its work, however it overlapped with another's."""
        self._condition = threading.Condition()
        self._cancelled = threading.Event()

    def cancel(self) -> None:
        """Asks :meth:`fly` to stop after the knot it is integrating to (the run that needed it stopped)."""
        self._cancelled.set()

    def fly(self) -> None:
        """Integrates knot after knot to the end of the run or to where the flight stops being valid."""
        start = time.thread_time()
        min_airspeed = self.scenario.limits.min_airspeed_m_s
        try:
            for t in self.planned_knots[1:]:
                if self._cancelled.is_set():
                    break
                try:
                    self._simulator.AdvanceTo(t)
                except RuntimeError as e:
                    self.failure = f"the aircraft integrator failed ({e})"
                    break
                state = self._aircraft_context.get_continuous_state_vector().CopyToVector()
                with self._condition:
                    self.states.append(state)
                    self._condition.notify_all()
                with np.errstate(invalid="ignore"):
                    airspeed = float(air_data_of_state(state, self.wind)[0])
                if not (np.all(np.isfinite(state)) and airspeed >= min_airspeed):
                    break  # located to the log period by fit_reference, from the polynomial
        except Exception as e:  # noqa: BLE001 (on a thread: reported by fit_reference, not lost)
            self.failure = f"the aircraft flight failed ({e!r})"
        finally:
            self.flight_time_s = time.thread_time() - start
            with self._condition:
                self.finished = True
                self._condition.notify_all()

    def knots_flown_beyond(self, count: int) -> tuple[int, bool]:
        """Waits until more than ``count`` knot states are flown or the flight has ended; returns how many
        there are then and whether it has ended (read together)."""
        with self._condition:
            self._condition.wait_for(lambda: self.finished or len(self.states) > count)
            return len(self.states), self.finished

    def failure_time_s(self) -> float:
        """Where the integrator stopped the flight (s)."""
        return float(self._simulator.get_context().get_time())


def build_reference_polynomials(scenario: Scenario, knot_period_s: float = 0.2,
                                aircraft_accuracy: float = 1e-8) -> ReferencePolynomials:
    """Simulates the aircraft alone (compiled, :class:`AircraftFlight`) and fits its polynomials
    (:func:`fit_reference`): build once, share across a sweep.

    Args:
        scenario: the scenario whose aircraft flight is fitted.
        knot_period_s: knot spacing (s) between the pilot's steps.
        aircraft_accuracy: the aircraft integrator's target accuracy (relative, RK5).

    Each segment's input is constant (knots sit at the pilot's steps), so the
    exact Taylor data of both its ends, taken with that input by the reference
    extractor's arithmetic, fixes its Hermite polynomials: ``p_AC`` to fourth
    order (degree 9); ``ω_A``, ``R_WA`` and the state to third (degree 7).

    Raises:
        SimulationStopped: the aircraft's airspeed fell below
            ``limits.min_airspeed_m_s`` (or its state became non-finite): the
            aerodynamic model is singular there.
    """
    start = time.perf_counter()
    flight = AircraftFlight(scenario, knot_period_s, aircraft_accuracy)
    flight.fly()
    result = fit_reference(flight, 0, len(flight.states) - 1, whole=True)
    result.build_time_s = time.perf_counter() - start
    return result


def fit_reference(flight: AircraftFlight, first: int, last: int, whole: bool) -> ReferencePolynomials:
    """The reference polynomials on the segments between the knots ``first`` and ``last`` flown.

    The airspeed singularity is located to the log period (as python mode's
    per-step check) on these segments, and with ``whole`` a flight that ended
    before the run's end is reported.

    Raises:
        SimulationStopped: as :func:`build_reference_polynomials`.
    """
    from .simulation import SimulationStopped

    scenario, wind = flight.scenario, flight.wind
    times, inputs = flight.pilot_times, flight.pilot_inputs
    min_airspeed = scenario.limits.min_airspeed_m_s

    def stopped(t: float, why: str) -> SimulationStopped:
        return SimulationStopped(f"{why} at t = {t:.4f} s, while building the fast-mode reference", t)

    if whole and flight.failure:
        raise stopped(flight.failure_time_s(), flight.failure)
    if last <= first:  # the flight ended on the last knot already fitted (its samples passed the checks)
        raise stopped(float(flight.planned_knots[last]), "the aircraft flight ended early")
    states = np.column_stack(flight.states[first:last + 1])
    knots = flight.planned_knots[first:last + 1]
    segments = len(knots) - 1
    extractor = flight.extractor
    # Each segment's input is constant, so both of its ends are expanded with it: the data at a knot
    # serves the segments on either side of it, except at a pilot step, where the segment ending
    # there gets its own expansion with the input before the step.
    segment_inputs = inputs[:, np.searchsorted(times, knots[:-1], side="right") - 1]
    knot_inputs = np.column_stack([segment_inputs, segment_inputs[:, -1:]])
    steps = [k for k in range(1, segments) if np.any(segment_inputs[:, k] != segment_inputs[:, k - 1])]
    with np.errstate(invalid="ignore"):
        at_knots = _knot_data(extractor, states, knot_inputs, wind)
        before_steps = _knot_data(extractor, states[:, steps], segment_inputs[:, [k - 1 for k in steps]],
                                  wind) if steps else ()
    lefts = [data[..., :-1] for data in at_knots]
    rights = [data[..., 1:].copy() for data in at_knots]
    for right, before in zip(rights, before_steps):
        right[..., [k - 1 for k in steps]] = before
    position, attitude, state = (
        _hermite_segments(knots, left, right, order) for (left, right, order) in zip(lefts, rights, (
            POSITION_ORDER, ATTITUDE_ORDER, ATTITUDE_ORDER)))
    # c2 = R_WA e2: the attitude rows of R_WA's second column (after ω_A's three).
    y_axis = attitude.rows(slice(4, 11, 3))
    values = HermiteSegments.stack([position, *(position.derivative(k) for k in range(1, POSITION_ORDER + 1)),
                                    attitude, y_axis.derivative(1), y_axis.derivative(2)])
    result = ReferencePolynomials(values=values, state_segments=state, knot_times=knots, pilot_times=times,
                                  pilot_inputs=inputs, build_time_s=0.0)
    # The airspeed singularity, located to the log period (as python mode's per-step check).
    period = scenario.log_period_s
    first_sample = np.ceil(knots[0] / period - 1e-9) + 0.0  # + 0.0: never a sample at −0.0 s
    last_sample = np.floor(knots[-1] / period + 1e-9)
    samples = np.arange(first_sample, last_sample + 1) * period  # the log's times, k · period, in any stretch
    with np.errstate(invalid="ignore"):
        sampled = result.aircraft_states_at(samples)
        airspeeds = air_data_of_state(sampled, wind)[0]
        bad = ~np.isfinite(sampled).all(axis=0) | ~(airspeeds >= min_airspeed)
    short = whole and knots[-1] < scenario.duration_s - 1e-9
    if bad.any() or short:
        i = int(np.argmax(bad)) if bad.any() else len(samples) - 1
        if not np.isfinite(sampled[:, i]).all():
            raise stopped(float(samples[i]), "diverged: the aircraft state became non-finite")
        raise stopped(float(samples[i]), f"singular: aircraft airspeed fell to {airspeeds[i]:.3g} m/s "
                      f"(< limits.min_airspeed_m_s = {min_airspeed}; the aerodynamic model is singular at V = 0)")
    return result


def _knot_data(extractor: FastCameraReference, states: np.ndarray, controls: np.ndarray,
               wind: np.ndarray) -> tuple[np.ndarray, ...]:
    """Taylor coefficients at many points (columns) with their inputs: camera position (3, 5, B),
    ``[ω_A, R_WA]`` (12, 4, B) and the state (13, 4, B)."""
    reference, body, rotations = extractor.taylor_data(states, controls, wind)
    factorials = np.array([math.factorial(k) for k in range(POSITION_ORDER + 1)], dtype=float)
    position = reference[0:15].reshape(POSITION_ORDER + 1, 3, -1).transpose(1, 0, 2) / factorials[:, None]
    order = ATTITUDE_ORDER + 1
    axes = rotations[:order].reshape(order, 9, -1).transpose(1, 0, 2)
    # p_A = p_AC − R_WA t_AC, term by term; q from q̇ = ½ q ⊗ (0, ω); v and ω as expanded.
    lever_terms = np.einsum("kabn,b->akn", rotations[:order], extractor.lever)
    q = states[3:7] / np.sqrt((states[3:7] ** 2).sum(axis=0))
    state = np.concatenate([position[:, :order] - lever_terms, quaternion_taylor(q, body[3:6], ATTITUDE_ORDER),
                            body[0:3, :order], body[3:6, :order]])
    return position, np.concatenate([body[3:6, :order], axes]), state


def _hermite_segments(knots: np.ndarray, left: np.ndarray, right: np.ndarray, order: int) -> HermiteSegments:
    """Hermite segments (degree 2·order + 1) matching Taylor coefficients (rows, order + 1, segments)
    at the start (``left``) and the end (``right``) of every segment."""
    lengths = np.diff(knots)
    data = np.concatenate([left, right], axis=1)  # (rows, 2·(order + 1), segments)
    cache: dict[float, np.ndarray] = {}  # one solve per distinct length
    for h in lengths:
        cache.setdefault(round(float(h), 12), None)
    for key in cache:
        cache[key] = _hermite_matrix(key, order)
    maps = np.stack([cache[round(float(h), 12)] for h in lengths])
    return HermiteSegments(knots, np.einsum("sjd,rds->srj", maps, data))  # (segments, rows, degree + 1)


@dataclasses.dataclass
class FastEmulation:
    """The fast-mode Diagram with its parts (what :func:`simulate_fast` needs)."""

    diagram: Diagram
    multicopter: SymbolicVectorSystem
    """The extended multicopter (:func:`symbolic_extended_multicopter`): state ``[x_M, χ]``, output
    ``[x_M, χ, R_WM]`` (:data:`MULTICOPTER_OUTPUT_SIZE`)."""
    controller: SymbolicVectorSystem
    """The law (:func:`symbolic_controller_law`): output ``v`` (6), the heading terms
    (:data:`~fwemu_drake.dfl_controller.DFL_INTERMEDIATE_NAMES`) and ``R_WM`` passed on (:data:`LAW_OUTPUT_SIZE`)."""
    logger: VectorLogSink
    """Logs ``[multicopter output, controller output]`` every ``log_period_s`` (the reference's values
    at the log times come from ``polynomials.values``)."""
    log_rows: dict
    """Rows of each of them in the log: name → slice."""
    source: TrajectorySource
    """The ``reference`` source of what the law reads (fed one piece at a time)."""
    law_curves: list
    """:func:`law_reference` of the polynomials for this Diagram's gains, one ``BezierCurve`` per segment."""
    law_trajectory: CompositeTrajectory
    """The same over the whole run, as one trajectory."""
    scenario: Scenario
    multicopter_params: MulticopterParams
    aircraft_params: FixedWingParams
    polynomials: ReferencePolynomials | None
    """The reference (None only while :func:`simulate_fast` waits for the first knots of its flight)."""
    fed_piece: tuple = ()
    """``(start, end)`` (s) of the reference piece the source holds."""


def build_fast_diagram(scenario: Scenario, polynomials: ReferencePolynomials | None = None,
                       knot_period_s: float = 0.2) -> FastEmulation:
    """Wires the reference source, the controller's law and the extended multicopter, all compiled.

    Args:
        scenario: the scenario.
        polynomials: the aircraft camera polynomials (built when omitted); pass
            the same object to every run of a sweep over multicopter settings.
        knot_period_s: knot spacing (s) when the polynomials are built here.
    """
    polynomials = polynomials or build_reference_polynomials(scenario, knot_period_s)
    return _wire_fast_diagram(scenario, polynomials, _compiled_systems(scenario))


def _compiled_systems(scenario: Scenario) -> tuple[MulticopterParams, SymbolicVectorSystem, SymbolicVectorSystem]:
    """``(params, law, extended multicopter)`` of a scenario: the compiled systems, which need no reference."""
    params = multicopter_params(scenario)
    return params, symbolic_controller_law(params, scenario), symbolic_extended_multicopter(params, scenario)


def _wire_fast_diagram(scenario: Scenario, polynomials: ReferencePolynomials | None,
                       systems: tuple) -> FastEmulation:
    """The fast Diagram around ``systems`` (:func:`_compiled_systems`); with ``polynomials`` None its source
    holds zeros until :func:`_extend_reference` gives it a reference (which a run needs first)."""
    params, law, extended = systems
    builder = DiagramBuilder()

    def mux(sources):
        m = builder.AddSystem(Multiplexer([source.size() for source in sources]))
        for i, source in enumerate(sources):
            builder.Connect(source, m.get_input_port(i))
        return m.get_output_port()

    if polynomials is None:
        law_curves = []
        law_trajectory = CompositeTrajectory([BezierCurve(0.0, scenario.duration_s, np.zeros((LAW_REFERENCE_SIZE, 1)))])
    else:
        law_curves = law_reference(polynomials.values, scenario.controller).bezier_curves()
        law_trajectory = CompositeTrajectory(law_curves)
    source = builder.AddNamedSystem("reference", TrajectorySource(law_trajectory))  # LAW_REFERENCE_SIZE
    controller = builder.AddNamedSystem("controller", law)
    multicopter = builder.AddNamedSystem("multicopter", extended)
    builder.Connect(mux([multicopter.get_output_port(), source.get_output_port()]), controller.get_input_port())
    builder.Connect(controller.get_output_port(), multicopter.get_input_port())
    # One logger for everything (each periodic logger adds its own event to every step's bookkeeping).
    logged = [("multicopter", multicopter.get_output_port()), ("controller", controller.get_output_port())]
    logger = LogVectorOutput(mux([port for _, port in logged]), builder, publish_period=scenario.log_period_s)
    offsets = np.cumsum([0] + [port.size() for _, port in logged])
    log_rows = {name: slice(offsets[i], offsets[i + 1]) for i, (name, _) in enumerate(logged)}
    diagram = builder.Build()
    diagram.set_name(f"emulation_{scenario.name}_fast")
    whole_run = (float(polynomials.knot_times[0]), float(polynomials.knot_times[-1])) if polynomials else ()
    return FastEmulation(diagram, multicopter, controller, logger, log_rows, source, law_curves, law_trajectory,
                         scenario, params, aircraft_params(scenario), polynomials, whole_run)


def fast_simulator(scenario: Scenario,
                   polynomials: ReferencePolynomials | None = None) -> tuple[Simulator, "FastEmulation"]:
    """Returns ``(Simulator, FastEmulation)`` for fast mode, started on the reference (SPEC §7).

    Advance it with :func:`advance_fast` (see there why not a plain ``AdvanceTo``
    when the pilot steps during the run). For sweeps: build ``polynomials`` once
    with :func:`build_reference_polynomials` and pass them to every call, or build
    one simulator and :func:`restart_fast_run` it for each run that changes only
    the multicopter's initial offset.
    """
    emulation = build_fast_diagram(scenario, polynomials)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    restart_fast_run(simulator, emulation, scenario)
    return simulator, emulation


def restart_fast_run(simulator: Simulator, emulation: FastEmulation, scenario: Scenario) -> None:
    """Puts a fast-mode simulator back at t = 0, on the reference with ``scenario``'s initial offset.

    ``scenario`` must describe the same aircraft flight, multicopter and gains
    as the one ``emulation`` was built for; only
    ``multicopter.initial_position_offset_m`` may differ (what a sweep over
    initial offsets varies). The log is cleared; advance it with :func:`advance_fast`.
    """
    from .diagram import start_on_reference

    polynomials = emulation.polynomials
    start = start_on_reference(scenario, emulation.aircraft_params, emulation.multicopter_params,
                               polynomials.aircraft_states_at(0.0)[:, 0], polynomials.pilot_inputs[:, 0])
    context = simulator.get_mutable_context()
    _feed_whole_run(emulation)
    context.SetTime(0.0)  # after the feed: the source's cached values belonged to the last piece
    emulation.multicopter.GetMyMutableContextFromRoot(context).SetContinuousState(
        np.concatenate([start.multicopter, start.compensator]))
    emulation.logger.FindMutableLog(context).Clear()
    simulator.Initialize()


def _feed_piece(emulation: FastEmulation, t: float) -> tuple[float, bool]:
    """Gives the source the reference piece that starts at or before ``t`` unless it holds it already;
    returns where it ends (s) and whether the source changed."""
    bounds = emulation.polynomials.piece_bounds(t)
    if bounds == emulation.fed_piece:
        return bounds[1], False
    first, count, end = emulation.polynomials.piece_segments(t)
    emulation.source.UpdateTrajectory(CompositeTrajectory(emulation.law_curves[first:first + count]))
    emulation.fed_piece = bounds
    return end, True


def _feed_whole_run(emulation: FastEmulation) -> bool:
    """Gives the source the whole run's reference (one trajectory) unless it holds it already; returns
    whether it changed.

    What a plain ``Simulator.AdvanceTo`` should meet: the whole reference, whose only flaw is at a
    pilot step (a stage exactly at the step reads the segment after it), where a piece would end and
    be held at its end value past it."""
    whole = (float(emulation.polynomials.knot_times[0]), float(emulation.polynomials.knot_times[-1]))
    if emulation.fed_piece == whole:
        return False
    emulation.source.UpdateTrajectory(emulation.law_trajectory)
    emulation.fed_piece = whole
    return True


def advance_fast(simulator: Simulator, emulation: FastEmulation, t_final: float) -> None:
    """``simulator.AdvanceTo(t_final)`` for a fast-mode simulator, one piece of the reference at a time.

    Stops at each pilot step and hands the source the next piece there, so
    every integrator step sees one smooth reference (python mode's pilot block
    does the same with a held input). Without steps inside the run it is one
    ``AdvanceTo``. Use it rather than ``simulator.AdvanceTo`` whenever the
    pilot steps after t = 0: a plain ``AdvanceTo`` integrates the stages at a
    step with the input after it (a first-order error at each step). It leaves
    the source with the whole run's polynomial.
    """
    context = simulator.get_mutable_context()
    while context.get_time() < t_final:
        end, changed = _feed_piece(emulation, context.get_time())
        if changed:
            context.SetTime(context.get_time())  # the source's cached values belonged to the last piece
        simulator.AdvanceTo(min(end, t_final))
    if _feed_whole_run(emulation):
        context.SetTime(context.get_time())


def camera_position_error_m(emulation: "FastEmulation", context: Context) -> float:
    """``|p_MC − p_AC|`` (m) at the root ``context``'s time (``p_AC`` from the polynomial)."""
    x_M = emulation.multicopter.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()[
        :MULTICOPTER_STATE_SIZE]
    p_MC = camera_pose(x_M, emulation.scenario.multicopter.camera_lever_arm_m)[0:3]
    return float(np.linalg.norm(p_MC - emulation.polynomials.values.values(context.get_time())[0:3, 0]))


def _progress_monitor(emulation: FastEmulation):
    """A monitor that prints progress every 10 % of the run (and checks nothing: fast mode checks its log)."""
    scenario = emulation.scenario
    duration = scenario.duration_s
    next_report = [0.1]

    def monitor(root_context):
        t = root_context.get_time()
        if t >= next_report[0] * duration:
            print(f"  {scenario.name} (fast): t = {t:6.2f} / {duration:g} s", file=sys.stderr, flush=True)
            while next_report[0] * duration <= t:
                next_report[0] += 0.1
        return EventStatus.Succeeded()

    return monitor


def _stretch_ends(scenario: Scenario, knots: np.ndarray, pilot_times: np.ndarray) -> np.ndarray:
    """Where a stretch of :func:`_fly_and_emulate` may end (one flag per knot) without changing the
    integration: at a pilot step (:func:`advance_fast` stops there anyway), at the end, and, for a
    fixed-step integrator, at a time on both its step grid and the log period's grid. An
    error-controlled integrator's steps depend on every stop, so it gets no other."""
    flags = np.isin(knots, pilot_times) | (knots >= knots[-1])
    config = scenario.simulator_config
    if not config.use_error_control:
        def on_grid(period: float) -> np.ndarray:
            ratio = knots / period
            return np.abs(ratio - np.round(ratio)) < 1e-9 * np.maximum(1.0, ratio)
        flags |= on_grid(config.max_step_size) & on_grid(scenario.log_period_s)
    return flags


def _fly_and_emulate(scenario: Scenario, progress: bool,
                     advance: Callable[[Simulator, "FastEmulation", float], bool]) -> tuple[Simulator, "FastEmulation"]:
    """Builds the reference while the multicopter is integrated on it: the aircraft flies on a thread
    (:class:`AircraftFlight`), and the multicopter runs, stretch by stretch, through the knots flown so
    far (the compiled aircraft flies ~7× faster than the compiled loop runs, so there are three or
    four stretches, and the multicopter waits only for the first).

    The same results as building the reference first, to rounding: a stretch ends only where the
    integration is not changed by it (:func:`_stretch_ends`), so however the threads are timed the
    steps are the same. The cost reported counts the flight's and the fits' work, however they
    overlapped. ``advance(simulator, emulation, t)`` advances and returns False if the run failed.
    Returns the advanced simulator and its emulation (holding the whole run's polynomials).

    Raises:
        SimulationStopped: as :func:`build_reference_polynomials`, before the stretch it concerns.
    """
    flight = AircraftFlight(scenario)
    flyer = threading.Thread(target=flight.fly, name="fwemu aircraft flight", daemon=True)
    flyer.start()
    try:
        # While the aircraft flies: the compiled systems, their Diagram and its simulator.
        emulation = _wire_fast_diagram(scenario, None, _compiled_systems(scenario))
        simulator = Simulator(emulation.diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        ends = _stretch_ends(scenario, flight.planned_knots, flight.pilot_times)
        reached, waited_for = 0, 1  # the knot the multicopter has reached; the knot states to wait for
        while True:
            flown, finished = flight.knots_flown_beyond(waited_for - 1)
            finished = finished or flown == len(flight.planned_knots)  # the last knot is in: nothing can follow
            candidates = np.flatnonzero(ends[reached + 1:flown]) + reached + 1
            if not finished and candidates.size == 0:
                waited_for = flown + 1  # no knot to stop at yet
                continue
            last = flown - 1 if finished else int(candidates[-1])
            fit_start = time.perf_counter()
            part = fit_reference(flight, reached, last, whole=finished)
            part.build_time_s = time.perf_counter() - fit_start
            first_stretch = emulation.polynomials is None
            _extend_reference(emulation, part if first_stretch else
                              ReferencePolynomials.concatenate([emulation.polynomials, part]))
            if first_stretch:
                restart_fast_run(simulator, emulation, scenario)
                if progress:
                    simulator.set_monitor(_progress_monitor(emulation))
            end = scenario.duration_s if finished else float(part.knot_times[-1])
            if not advance(simulator, emulation, end) or finished:
                break
            reached, waited_for = last, last + 2
        flyer.join()
        emulation.polynomials.build_time_s += flight.flight_time_s
        return simulator, emulation
    finally:
        flight.cancel()  # a run that stopped early needs no more of the flight
        flyer.join()


def _extend_reference(emulation: FastEmulation, polynomials: ReferencePolynomials) -> None:
    """Gives a fast-mode emulation the polynomials of a longer stretch of the same flight (the curves of
    the segments it holds already are kept)."""
    held = len(emulation.law_curves)
    new = HermiteSegments(polynomials.values.knots[held:], polynomials.values.coefficients[held:],
                          polynomials.values.degrees)
    emulation.polynomials = polynomials
    emulation.law_curves = emulation.law_curves + law_reference(new, emulation.scenario.controller).bezier_curves()
    emulation.law_trajectory = CompositeTrajectory(emulation.law_curves)
    emulation.fed_piece = ()  # the source's piece is fed anew, from the new curves


def simulate_fast(scenario: Scenario, *, progress: bool = False,
                  polynomials: ReferencePolynomials | None = None) -> "RunResult":
    """Runs a scenario in fast mode; returns the same :class:`~fwemu_drake.simulation.RunResult` as python mode.

    The cost reported includes building the reference polynomials (unless
    ``polynomials`` is given, as in a sweep that shares them); built here, the
    aircraft flies on a second thread while the multicopter runs, stretch by
    stretch, through the knots flown so far (:func:`_fly_and_emulate`). The singularity
    and divergence checks of python mode (:func:`~fwemu_drake.simulation.first_stop`)
    run on the whole log after the integration, not at every step (a Python
    monitor per step would cost a fifth of the run): the run is cut at the
    first logged sample that fails, and its reason and time are reported as
    python mode reports them (to within a log period).

    Raises:
        SimulationStopped: as python mode, with the same limits.
    """
    from .simulation import RunLog, finish_run, first_stop

    wall_start = time.perf_counter()
    state: dict = {}

    def advance(simulator: Simulator, emulation: FastEmulation, t_final: float) -> bool:
        try:
            advance_fast(simulator, emulation, t_final)
            return True
        except RuntimeError as e:
            context = simulator.get_context()
            state["reason"], state["time"] = f"the integrator failed: {e}", context.get_time()
            return False

    if polynomials is not None:
        simulator, emulation = fast_simulator(scenario, polynomials)
        if progress:
            simulator.set_monitor(_progress_monitor(emulation))
        advance(simulator, emulation, scenario.duration_s)  # fast_simulator has initialised it
    else:
        simulator, emulation = _fly_and_emulate(scenario, progress, advance)
    polynomials = emulation.polynomials
    mc_params = emulation.multicopter_params
    times, inputs = polynomials.pilot_times, polynomials.pilot_inputs
    wind = np.asarray(scenario.aircraft.wind_velocity_m_s, dtype=float)
    lever_A = np.asarray(scenario.aircraft.camera_lever_arm_m, dtype=float)
    context = simulator.get_mutable_context()
    log = emulation.logger.FindLog(context)
    t, data = log.sample_times().copy(), log.data()
    logs = {name: data[rows] for name, rows in emulation.log_rows.items()}
    x_M = logs["multicopter"][0:MULTICOPTER_STATE_SIZE].copy()
    chi = logs["multicopter"][MULTICOPTER_STATE_SIZE:EXTENDED_STATE_SIZE].copy()
    k = len(t)
    x_A = polynomials.aircraft_states_at(t)
    # The camera error is measured against the aircraft itself, not its polynomial.
    R_WA = rotation_matrix_from_quaternion(x_A[3:7])
    # v_MC in its 25-row layout: the pose from the aircraft itself, the derivatives as the controller read
    # them (a sample on a pilot step from the piece before it, which the source held), and ω̇_A.
    derivatives = polynomials.values.rows(slice(3, 18)).values(t, from_left=True)  # ṗ … p⁗, ω_A
    reference = np.concatenate([
        x_A[0:3] + (R_WA * lever_A[None, :, None]).sum(axis=1), derivatives[0:12],
        x_A[3:7] / np.linalg.norm(x_A[3:7], axis=0), derivatives[12:15],
        polynomials.values.rows(slice(15, 18)).values(t, 1, from_left=True)])  # ω̇_A
    with np.errstate(all="ignore"):  # a run that went singular logged garbage after it; it is cut below
        camera = camera_pose(x_M, scenario.multicopter.camera_lever_arm_m)
    stop = first_stop(scenario.limits, mc_params, x_M, chi, camera[0:3], reference[0:3])
    if stop:
        i = stop[0]
        state = {"reason": f"{stop[1]} at t = {t[i]:.4f} s", "time": float(t[i])}
        k = i + 1
        t, x_M, chi, x_A, reference, camera = t[:k], x_M[:, :k], chi[:, :k], x_A[:, :k], reference[:, :k], camera[:, :k]
        context.SetTime(float(t[-1]))  # the run ends, as in python mode, where it stopped
    # û and Δ_n from the logged states and law outputs, by the controller's own functions (vectorised).
    R_WM, law = logs["multicopter"][EXTENDED_STATE_SIZE:, :k], logs["controller"][:len(DFL_INTERMEDIATE_NAMES), :k]
    with np.errstate(all="ignore"):
        control, _, decoupling = dfl_outputs(x_M, chi, R_WM, law, mc_params)
    signals = {
        "aircraft_state": x_A,
        # At a step's own time the log holds the input before it, as python mode's held pilot input.
        "aircraft_control": inputs[:, np.maximum(np.searchsorted(times, t, side="left") - 1, 0)],
        "air_data": air_data_of_state(x_A, wind),
        "reference": reference,
        "multicopter_state": x_M,
        "camera_pose": camera,
        "compensator_state": chi,
        "thrust_second_derivative": control[0:1].copy(),
        "torque": control[1:4].copy(),
        "gimbal_rate": control[4:6].copy(),
        "commanded_v": law[0:6].copy(),
        "decoupling_matrix": decoupling,
    }
    wall = time.perf_counter() - wall_start  # the whole of fast mode's work, its post-processing included
    return finish_run(emulation, RunLog(t, signals), simulator, wall, state,
                      {"reference_build_time_s": polynomials.build_time_s, "simulation_mode": "fast"})
