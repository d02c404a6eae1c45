"""The reference governor between the reference extractor and the controller: :class:`ReferenceGovernor`.

This module owns the block's ports, its state and its quadratic program (Drake's ``MathematicalProgram``,
solved by Clarabel or OSQP); the model it predicts with is :mod:`fwemu_drake.models.governor`.
"""

import time

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from ..layouts import (
    CAMERA_REFERENCE_SIZE,
    GOVERNOR_HELD_SNAP,
    GOVERNOR_HELD_STATUS,
    GOVERNOR_OFFSET_NORM,
    GOVERNOR_STATUS_SIZE,
    MULTICOPTER_STATE_SIZE,
    QUATERNION,
    REF_ACCELERATION,
    REF_ANGULAR_VELOCITY,
    REF_JERK,
    REF_POSITION_DERIVATIVES,
    REF_QUATERNION,
    REF_VELOCITY,
)
from ..models.drag import DragCoefficients
from ..models.governor import (
    OFFSET_ACCELERATION,
    OFFSET_JERK,
    OFFSET_POSITION,
    OFFSET_STATE_SIZE,
    OFFSET_VELOCITY,
    GovernorLimits,
    camera_axes_ahead,
    gimbal_rows,
    offset_chain,
    predicted_reference,
    thrust_force_model,
    unit,
    within_limits,
)
from ..numerics.rotation import rotation_matrix_from_quaternion
from .float_evaluation import float_value, float_vector
from .port_getters import port_getters

SOLVERS = {"clarabel": ClarabelSolver, "osqp": OsqpSolver}
"""The solvers the program may be given to, by name (both ship with Drake)."""
OFFSET_WEIGHTS = (1.0, 0.3, 0.03, 0.003)
"""The cost's weights on ``|e|², |ė|², |ë|², |e⃛|²`` at each step of the horizon (1/m² … 1/(m/s³)²)."""
SNAP_WEIGHT = 1e-4
"""The cost's weight on the held snap ``|u|²`` (1/(m/s⁴)²)."""
SLACK_WEIGHTS = (1e6, 1e3, 1e5, 1e6)
"""The cost of each unit of slack on the thrust (per N), the speed (per m/s), the jerk across the force (per
m/s³) and the gimbal's range (per N of force beyond it): the limits are soft, so that the program always has a
solution, and kept wherever they can be, the thrust and the gimbal's stops first (no rotor or joint can pass
them) and the speed last (a flight that starts beyond it must slow down)."""
SLACK_KINDS = len(SLACK_WEIGHTS)
PASSES = 2
"""Solves per update: the second linearises the limits about the first's predicted flight."""


@TemplateSystem.define("ReferenceGovernor_")
def ReferenceGovernor_(T):
    @port_getters(inputs=("reference", "multicopter_state"), outputs=("governed_reference", "governor_status"))
    class Impl(LeafSystem_[T]):
        """The camera reference with a position offset ``e`` that keeps the flight within the vehicle's limits:
        its attitude untouched, its position as near the reference as the limits allow, and the offset brought
        back to zero when the reference returns within them.

        .. pydrake_system::

            name: ReferenceGovernor
            input_ports:
            - reference
            - multicopter_state
            output_ports:
            - governed_reference
            - governor_status

        - ``reference`` (25): the camera reference ``v_MC``.
        - ``multicopter_state`` (15): ``x_M``, whose attitude the drag's body axes are taken at.
        - ``governed_reference`` (25): ``v_MC`` with ``[e, ė, ë, e⃛, u]`` added to ``p_AC`` and its four
          derivatives (m … m/s⁴, W); the attitude, ``ω_A`` and ``ω̇_A`` as given.
        - ``governor_status`` (4): whether the offset is in use, ``|e|`` (m), the largest slack of the last
          program (0: every limit kept over its horizon) and its solve time (s).

        The offset ``ξ = [e, ė, ë, e⃛]`` (12) is the continuous state, a chain of integrators driven by the snap
        ``u`` (3, discrete state), which each update, every ``period_s``, sets for the next period. An update
        reads the reference over ``horizon_steps`` periods ahead from ``preview`` (non-causal), or predicts it
        from its derivatives now (causal: :func:`~fwemu_drake.models.governor.predicted_reference`). Where the offset is zero and that flight is
        within the limits, ``u = 0`` and no program is solved, so the governed reference is the reference itself
        and the run is unchanged. Otherwise a quadratic program over the held snaps minimises the offset and its
        derivatives over the horizon, with the limits as linear constraints linearised about the predicted
        flight (:data:`PASSES` solves):

        - the thrust along the force's direction within ``[thrust_min_N, thrust_max_N]``, with the drag's force
          at the predicted velocity (:func:`~fwemu_drake.models.governor.thrust_force_model`);
        - the speed along the velocity's direction below ``speed_max_m_s``;
        - the jerk across the force within ``body_rate_max_rad_s · |F|/m`` in each of two directions (a square
          inside the circle the body rate bounds), and along it within ``thrust_rate_max_N_s / m``;
        - the gimbal's roll and pitch within their ranges, as half-spaces of the force about the camera's
          attitude, turned ahead at its rate (:func:`~fwemu_drake.models.governor.gimbal_rows`).

        Each limit is soft, with a heavy cost on its slack (:data:`SLACK_WEIGHTS`), so a program always has a
        solution. On floats,
        ``solve_times_s`` keeps every program's solve time. It computes on float and AutoDiffXd (the program
        reads values).

        Args:
            limits: what the governed flight keeps within.
            drag: the multicopter's drag coefficients, or None.
            period_s: the update period (s).
            horizon_steps: the periods the program looks ahead.
            solver: ``clarabel`` or ``osqp`` (:data:`SOLVERS`).
            initial_offset: ``ξ(0)`` (12; None: zero), the state's default
                (:func:`~fwemu_drake.models.governor.feasible_start_offset`).
            preview: ``(times (M,), references (25, M))``, the reference at times every period from 0 (s), read
                ahead instead of the prediction (non-causal: it needs the flight to come); None: predicted.
        """

        def _construct(self, limits: GovernorLimits, drag: DragCoefficients | None, period_s: float,
                       horizon_steps: int, solver: str = "clarabel", initial_offset=None, preview=None,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.limits, self.drag, self.period_s = limits, drag, float(period_s)
            self.horizon_steps, self.solver_name = int(horizon_steps), solver
            self.solver = SOLVERS[solver]()
            self.solve_times_s: list[float] = []
            self.preview = preview
            self.initial_offset = (np.zeros(OFFSET_STATE_SIZE) if initial_offset is None
                                   else np.asarray(initial_offset, dtype=float).reshape(OFFSET_STATE_SIZE))
            self._prepare_prediction()
            self._reference = self.DeclareVectorInputPort("reference", CAMERA_REFERENCE_SIZE)
            self._state_in = self.DeclareVectorInputPort("multicopter_state", MULTICOPTER_STATE_SIZE)
            self.DeclareContinuousState(BasicVector_[T](self.initial_offset))
            self._held = self.DeclareDiscreteState(BasicVector_[T](np.zeros(3 + GOVERNOR_STATUS_SIZE)))
            self.DeclarePeriodicDiscreteUpdateEvent(self.period_s, 0.0, self._update)
            self.DeclareVectorOutputPort("governed_reference", CAMERA_REFERENCE_SIZE, self._calc_reference,
                                         prerequisites_of_calc={self.all_sources_ticket()})
            self.DeclareVectorOutputPort("governor_status", GOVERNOR_STATUS_SIZE, self._calc_status,
                                         prerequisites_of_calc={self.xd_ticket(), self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.limits, other.drag, other.period_s, other.horizon_steps,
                            other.solver_name, other.initial_offset, other.preview, converter=converter)

        def _prepare_prediction(self) -> None:
            """``ξ_k = Φᵏ ξ₀ + L_k U`` for k = 1 … N, with ``U`` the N held snaps (3N)."""
            phi, gamma = offset_chain(self.period_s)
            n = self.horizon_steps
            self.free = np.empty((n, OFFSET_STATE_SIZE, OFFSET_STATE_SIZE))
            self.driven = np.zeros((n, OFFSET_STATE_SIZE, 3 * n))
            power = np.eye(OFFSET_STATE_SIZE)
            for k in range(n):
                power = phi @ power
                self.free[k] = power
                if k > 0:
                    self.driven[k] = phi @ self.driven[k - 1]
                self.driven[k][:, 3 * k:3 * k + 3] = gamma
            weights = np.repeat(OFFSET_WEIGHTS, 3)
            self.hessian = 2.0 * (np.einsum("kia,i,kib->ab", self.driven, weights, self.driven)
                                  + SNAP_WEIGHT * np.eye(3 * n))
            self.weights = weights

        def DoCalcTimeDerivatives(self, context, derivatives):
            xi = context.get_continuous_state_vector().CopyToVector()
            u = context.get_discrete_state(self._held).CopyToVector()[GOVERNOR_HELD_SNAP]
            derivatives.get_mutable_vector().SetFromVector(np.concatenate([xi[OFFSET_VELOCITY.start:], u]))

        def _calc_reference(self, context, output):
            reference = self._reference.Eval(context).copy()
            xi = context.get_continuous_state_vector().CopyToVector()
            u = context.get_discrete_state(self._held).CopyToVector()[GOVERNOR_HELD_SNAP]
            with np.errstate(invalid="ignore"):  # a context not yet started carries NaN, passed on as such
                reference[REF_POSITION_DERIVATIVES] = reference[REF_POSITION_DERIVATIVES] + np.concatenate([xi, u])
            output.SetFromVector(reference)

        def _calc_status(self, context, output):
            status = context.get_discrete_state(self._held).CopyToVector()[GOVERNOR_HELD_STATUS].copy()
            e = context.get_continuous_state_vector().CopyToVector()[OFFSET_POSITION]
            with np.errstate(invalid="ignore"):
                status[GOVERNOR_OFFSET_NORM] = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
            output.SetFromVector(status)

        def _update(self, context, discrete_state):
            reference = float_vector(self._reference.Eval(context))
            xi = float_vector(context.get_continuous_state_vector().CopyToVector())
            q = float_vector(self._state_in.Eval(context))[QUATERNION]
            R_WM = rotation_matrix_from_quaternion(q / np.linalg.norm(q))
            u, status = self.governed_snap(reference, xi, R_WM, float_value(context.get_time()))
            discrete_state.get_mutable_vector(self._held).SetFromVector(np.concatenate([u, status]))

        def reference_ahead(self, reference: np.ndarray, t: float) -> dict[str, np.ndarray]:
            """The reference over the horizon after ``t`` (s): its velocity, acceleration and jerk (3, N each) and
            its attitude (N, 3, 3), from the preview where given (non-causal), else predicted from ``reference``
            now (causal)."""
            times = self.period_s * np.arange(1, self.horizon_steps + 1)
            if self.preview is None:
                ahead = predicted_reference(reference, times)
                ahead["axes"] = camera_axes_ahead(rotation_matrix_from_quaternion(reference[REF_QUATERNION]),
                                                  reference[REF_ANGULAR_VELOCITY], times)
                return ahead
            preview_times, previewed = self.preview
            columns = np.minimum(np.searchsorted(preview_times, t + times - 1e-9), len(preview_times) - 1)
            rows = previewed[:, columns]
            return {"velocity": rows[REF_VELOCITY], "acceleration": rows[REF_ACCELERATION], "jerk": rows[REF_JERK],
                    "axes": np.array([rotation_matrix_from_quaternion(rows[REF_QUATERNION, k])
                                      for k in range(self.horizon_steps)])}

        def recovery_gain(self) -> np.ndarray:
            """``K`` (3, 12): the first held snap, ``u = −K ξ``, of the program where no limit binds."""
            gradient_of_offset = 2.0 * np.einsum("kia,i,kib->ab", self.driven, self.weights, self.free)
            return np.linalg.solve(self.hessian, gradient_of_offset)[GOVERNOR_HELD_SNAP]

        def predicted_offsets(self, xi: np.ndarray, snaps: np.ndarray) -> np.ndarray:
            """The offsets ``ξ`` (12, N) over the horizon for the held ``snaps`` (3N)."""
            return (self.free @ xi + self.driven @ snaps).T

        def governed_snap(self, reference: np.ndarray, xi: np.ndarray, R_WM: np.ndarray, t: float = 0.0):
            """The snap for the next period and the status ``[active, |e|, slack, solve time]``, at ``t`` (s)."""
            snaps = np.zeros(3 * self.horizon_steps)
            ahead = self.reference_ahead(reference, t)
            if not xi.any():
                forces = np.column_stack([thrust_force_model(ahead["acceleration"][:, k], ahead["velocity"][:, k],
                                                             self.limits, self.drag, R_WM)[0]
                                          for k in range(self.horizon_steps)])
                if within_limits(forces, ahead["velocity"], ahead["jerk"], self.limits, ahead["axes"]):
                    return np.zeros(3), np.zeros(GOVERNOR_STATUS_SIZE)
            started, slack = time.perf_counter(), 0.0
            for _ in range(PASSES):
                snaps, slack = self._solve(ahead, xi, R_WM, snaps)
            elapsed = time.perf_counter() - started
            if T == float:
                self.solve_times_s.append(elapsed)
            return snaps[GOVERNOR_HELD_SNAP], np.array([1.0, np.linalg.norm(xi[OFFSET_POSITION]), slack, elapsed])

        def _solve(self, ahead: dict, xi: np.ndarray, R_WM: np.ndarray, about: np.ndarray):
            """One program, its limits linearised about the flight the held snaps ``about`` give."""
            n, lim = self.horizon_steps, self.limits
            offsets = self.predicted_offsets(xi, about)
            program = MathematicalProgram()
            snaps = program.NewContinuousVariables(3 * n, "u")
            slack = program.NewContinuousVariables(SLACK_KINDS * n, "s")
            free = (self.free @ xi)
            gradient = 2.0 * np.einsum("kia,i,ki->a", self.driven, self.weights, free)
            program.AddQuadraticCost(self.hessian, gradient, snaps, is_convex=True)
            program.AddLinearCost(np.tile(SLACK_WEIGHTS, n), 0.0, slack)
            program.AddBoundingBoxConstraint(0.0, np.inf, slack)
            rows, upper, kinds = [], [], []
            axes = ahead["axes"]
            for k in range(n):
                velocity = ahead["velocity"][:, k] + offsets[OFFSET_VELOCITY, k]
                acceleration = ahead["acceleration"][:, k] + offsets[OFFSET_ACCELERATION, k]
                jerk = ahead["jerk"][:, k] + offsets[OFFSET_JERK, k]
                force, along_velocity = thrust_force_model(acceleration, velocity, lim, self.drag, R_WM)
                # F(U) ≈ force + m Δë + (∂F/∂v) Δė, with Δ from the held snaps ``about``.
                d_acceleration = self.driven[k][OFFSET_ACCELERATION]
                d_velocity = self.driven[k][OFFSET_VELOCITY]
                d_force = lim.mass_kg * d_acceleration + along_velocity @ d_velocity
                base_force = force - d_force @ about
                direction = unit(force)
                thrust_row = direction @ d_force
                thrust_base = direction @ base_force
                rows += [thrust_row, -thrust_row]
                upper += [lim.thrust_max_N - thrust_base, thrust_base - lim.thrust_min_N]
                speed_direction = unit(velocity)
                rows.append(speed_direction @ d_velocity)
                upper.append(lim.speed_max_m_s - speed_direction @ (velocity - d_velocity @ about))
                kinds += [SLACK_KINDS * k, SLACK_KINDS * k, SLACK_KINDS * k + 1]
                for row in gimbal_rows(axes[k], lim, direction):
                    rows.append(row @ d_force)
                    upper.append(-(row @ base_force))
                    kinds.append(SLACK_KINDS * k + 3)
                across = np.linalg.svd(direction[None, :])[2][1:]  # two unit vectors across the force
                bound = lim.body_rate_max_rad_s * np.linalg.norm(force) / lim.mass_kg / np.sqrt(2.0)
                d_jerk = self.driven[k][OFFSET_JERK]
                base_jerk = jerk - d_jerk @ about
                for axis in across:
                    rows += [axis @ d_jerk, -(axis @ d_jerk)]
                    upper += [bound - axis @ base_jerk, bound + axis @ base_jerk]
                    kinds += [SLACK_KINDS * k + 2, SLACK_KINDS * k + 2]
                along = lim.thrust_rate_max_N_s / lim.mass_kg
                rows += [direction @ d_jerk, -(direction @ d_jerk)]
                upper += [along - direction @ base_jerk, along + direction @ base_jerk]
                kinds += [SLACK_KINDS * k, SLACK_KINDS * k]
            A = np.zeros((len(rows), (3 + SLACK_KINDS) * n))
            A[:, :3 * n] = np.array(rows)
            A[np.arange(len(rows)), 3 * n + np.array(kinds)] = -1.0
            program.AddLinearConstraint(A, np.full(len(rows), -np.inf), np.array(upper),
                                        np.concatenate([snaps, slack]))
            result = self.solver.Solve(program)
            if not result.is_success():
                return about, float("inf")
            return result.GetSolution(snaps), float(np.max(result.GetSolution(slack)))

    return Impl


ReferenceGovernor = ReferenceGovernor_[None]
