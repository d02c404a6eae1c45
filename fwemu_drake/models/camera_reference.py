"""The camera reference ``v_MC``: exact derivatives of the aircraft camera's pose (pure equations).

This module owns :func:`camera_reference`, :class:`FastCameraReference` and the higher-order
series the lever arm's target reads (:func:`camera_series`, :meth:`FastCameraReference.series`).
From the aircraft state and its (piecewise constant) input they produce the
paper's ``v_MC``: the camera position ``p_AC = p_A + R_WA t_AC`` with its
velocity, acceleration, jerk and snap, and the camera attitude ``q_WA`` with
``ω_A`` and ``ω̇_A``. These are Lie derivatives along the aircraft's own model
``f_A`` at the current state, with ``u_A`` and the wind held constant: no
finite differences and no symbolic expansion (``docs/model.md``).

Both evaluate the one aircraft model of :mod:`fwemu_drake.models.fixed_wing`:

- :func:`camera_reference` runs :func:`~fwemu_drake.models.fixed_wing.fixed_wing_state_derivative`
  on truncated Taylor jets (:mod:`fwemu_drake.numerics.jets`), four passes of
  ``x_{k+1} = [f_A(x)]_k/(k+1)``; scalar-generic (float, AutoDiffXd, Expression).
- :class:`FastCameraReference` traces :func:`~fwemu_drake.models.fixed_wing.body_axes_flow`
  once on a :class:`~fwemu_drake.numerics.taylor_tape.TaylorTape` and runs the
  generated Taylor code: on Python floats for one point (python mode's
  integrator stages) and on numpy arrays for many (fast mode's knots).
"""

import collections
import math
from collections.abc import Callable

import numpy as np

from ..layouts import (
    BODY_ACTUATOR_POSITION,
    BODY_ANGULAR_VELOCITY,
    BODY_VELOCITY,
    BODY_WIND,
    FIXED_WING_CONTROL_SIZE,
    FW_ACTUATOR_POSITION,
    FW_ACTUATOR_RATE,
    FW_ANGULAR_VELOCITY,
    FW_POSITION,
    FW_QUATERNION,
    FW_VELOCITY,
)
from ..numerics.jets import jets_from_coefficients, taylor_coefficients_of_flow
from ..numerics.rotation import cross, matvec, rotation_matrix_from_quaternion
from ..numerics.taylor_tape import FlowExpander, trace_flow, trace_function
from .aerodynamics import aerodynamic_force_moment
from .fixed_wing import FixedWingConstants, body_axes_flow, fixed_wing_state_derivative

_FACTORIALS = (1.0, 1.0, 2.0, 6.0, 24.0)
TAYLOR_ORDER = 3
"""Coefficients of ``z = (v_A, ω_A, g_A, w_A)`` expanded: ``ω_A`` to its third derivative, which gives
the camera position to its fourth (the snap)."""


def _cauchy(a: list, b: list, k: int) -> object:
    """The k-th coefficient of the product of two series (traced once by :func:`camera_velocity_series`)."""
    return sum(a[i] * b[k - i] for i in range(k + 1))


def _cross_coefficient(w: tuple, a: tuple, k: int) -> tuple[float, float, float]:
    """The k-th coefficient of ``w × a`` for 3-vector series given as three coefficient lists each."""
    return (_cauchy(w[1], a[2], k) - _cauchy(w[2], a[1], k), _cauchy(w[2], a[0], k) - _cauchy(w[0], a[2], k),
            _cauchy(w[0], a[1], k) - _cauchy(w[1], a[0], k))


def camera_reference(
    x_A: np.ndarray,
    control: np.ndarray,
    wind_W: np.ndarray,
    constants: FixedWingConstants,
    camera_lever_arm_A: np.ndarray,
    wind_derivatives_W: np.ndarray | None = None,
) -> np.ndarray:
    """Returns the camera reference ``v_MC`` (25 entries, see ``CameraReference``).

    Scalar-generic (float, AutoDiffXd, Expression).

    Args:
        x_A: aircraft state (13, or 21 with actuators); its quaternion is normalised first.
        control: the pilot's ``[F, δa, δe, δr]`` (N, rad), held constant (``u_A``, or the
            actuators' command).
        wind_W: wind velocity in W (m/s): held constant, or moving with ``wind_derivatives_W``.
        constants: the aircraft (:func:`~fwemu_drake.models.fixed_wing.fixed_wing_constants`).
        camera_lever_arm_A: ``t_AC``, camera position in the aircraft body (m).
        wind_derivatives_W: ``[ẇ, ẅ, w⃛]`` ((3, 3); m/s², m/s³, m/s⁴; W), e.g. of the aircraft's gusts
            (:func:`~fwemu_drake.models.aircraft_gusts.gust_jet`): the wind's own series, which the reference's
            orders read up to the third derivative. None: a constant wind.
    """
    x = np.array(x_A, copy=True)
    q = x[FW_QUATERNION]
    x[FW_QUATERNION] = q * (1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))
    size = len(x)

    def flow(jets: np.ndarray) -> np.ndarray:
        if wind_derivatives_W is None:
            return fixed_wing_state_derivative(jets, control, wind_W, constants)
        # The wind and its derivatives as states after x_A, each the rate of the one before, the last held.
        chain = jets[size:].reshape(-1, 3)
        rates = fixed_wing_state_derivative(jets[:size], control, chain[0], constants)
        return np.concatenate([rates, *chain[1:], 0.0 * chain[-1]])

    if wind_derivatives_W is not None:
        x = np.concatenate([x, np.asarray(wind_W), np.asarray(wind_derivatives_W).reshape(-1)])
    rows = np.array(taylor_coefficients_of_flow(flow, x, 4) + [None], dtype=object)[:-1][:size]
    jets = jets_from_coefficients(rows)
    R_WA = rotation_matrix_from_quaternion(jets[FW_QUATERNION])
    p_AC = jets[FW_POSITION] + matvec(R_WA, camera_lever_arm_A)
    position_derivatives = [p_AC[i].c[k] * _FACTORIALS[k] for k in range(5) for i in range(3)]
    rates = [row[0] for row in rows[FW_ANGULAR_VELOCITY]]
    accelerations = [row[1] for row in rows[FW_ANGULAR_VELOCITY]]
    return np.array(position_derivatives + list(x[FW_QUATERNION]) + rates + accelerations)


def camera_series(x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray, constants: FixedWingConstants,
                  camera_lever_arm_A: np.ndarray, order: int,
                  command_derivatives: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The camera position's derivatives to ``order + 1`` and ``R_WA``'s Taylor coefficients to ``order + 1``,
    as :meth:`FastCameraReference.series`: the command held, or moving with ``command_derivatives =
    (u̇_cmd, ü_cmd, …)`` (its series to that order). Scalar-generic (float, AutoDiffXd)."""
    if command_derivatives is not None and len(command_derivatives):
        count = len(command_derivatives)
        control = jets_from_coefficients(
            [[control[i]] + [command_derivatives[k][i] * (1.0 / math.factorial(k + 1)) for k in range(count)]
             + [0.0 * control[i]] * max(0, order + 1 - count) for i in range(len(control))])
    x = np.array(x_A, copy=True)
    q = x[FW_QUATERNION]
    x[FW_QUATERNION] = q * (1.0 / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))

    def flow(jets: np.ndarray) -> np.ndarray:
        return fixed_wing_state_derivative(jets, control, wind_W, constants)

    rows = np.array(taylor_coefficients_of_flow(flow, x, order + 1) + [None], dtype=object)[:-1]
    jets = jets_from_coefficients(rows)
    R_WA = rotation_matrix_from_quaternion(jets[FW_QUATERNION])
    p_AC = jets[FW_POSITION] + matvec(R_WA, camera_lever_arm_A)
    P = np.array([[p_AC[i].c[k] * math.factorial(k) for i in range(3)] for k in range(order + 2)])
    R = np.array([[[R_WA[a][b].c[k] for b in range(3)] for a in range(3)] for k in range(order + 2)])
    return P, R


def _rotation_rows(w: float, x: float, y: float, z: float) -> list[list[float]]:
    """The rotation matrix of a unit quaternion as rows of Python floats (the one-point path's)."""
    return [[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]]


def body_axes_expander(constants: FixedWingConstants, order: int = TAYLOR_ORDER,
                       command_derivatives: int = 0, wind_derivatives: int = 0) -> FlowExpander:
    """The generated Taylor code of :func:`~fwemu_drake.models.fixed_wing.body_axes_flow` (to ``order``,
    default :data:`TAYLOR_ORDER`; parameters ``u_A``), with the aerodynamic force and moment (6) as extra
    results.

    With ``command_derivatives = m > 0`` (actuated aircraft only) the command is no parameter but
    ``m + 1`` more state groups after ``z``, the command and its first ``m`` derivatives (4 each; the
    last held), which drive the actuators: the series is then exact to the orders that read the
    command's derivatives up to the ``m``-th (the camera position's derivative ``m + 4``).

    With ``wind_derivatives = g > 0`` the wind moves: ``g`` more groups (3 each, after the command's) hold
    ``d_k = R_WAᵀ w⁽ᵏ⁾`` in body axes, so that ``ẇ_A = −ω × w_A + d_1``, ``ḋ_k = −ω × d_k + d_{k+1}`` and
    ``ḋ_g = −ω × d_g`` (the last derivative held in W): exact to the orders that read ``w⁽ᵍ⁾``
    (:data:`~fwemu_drake.models.aircraft_gusts.GUST_DERIVATIVES` for :data:`TAYLOR_ORDER`).

    Generating it costs ~10 ms; the code depends only on the aircraft's constants, so it is generated
    once per distinct set of constants in a process."""
    tables = constants.tables
    actuators = (constants.actuator_stiffness.tobytes(), constants.actuator_damping.tobytes()) \
        if constants.actuated else ()
    key = (tables.features.tobytes(), tables.surfaces.tobytes(), tables.rate_lengths_m, tables.half_rho_S,
           constants.inertia.tobytes(), constants.inverse_inertia.tobytes(), constants.inverse_mass,
           constants.gravity_W.tobytes(), actuators, order, command_derivatives, wind_derivatives)
    return _generated(key, lambda: _generate_expander(constants, order, command_derivatives, wind_derivatives))


_GENERATED: "collections.OrderedDict[tuple, FlowExpander]" = collections.OrderedDict()
"""Generated code by the values it was generated from (compiled code, like a JIT's; never a parsed file),
the :data:`GENERATED_KEPT` most recently used."""

GENERATED_KEPT = 32
"""How many generated expanders a process keeps (a sweep over many aircraft regenerates the oldest)."""


def _generated(key: tuple, generate: Callable[[], FlowExpander]) -> FlowExpander:
    if key in _GENERATED:
        _GENERATED.move_to_end(key)
    else:
        _GENERATED[key] = generate()
        while len(_GENERATED) > GENERATED_KEPT:
            _GENERATED.popitem(last=False)
    return _GENERATED[key]


def _generate_expander(constants: FixedWingConstants, order: int, command_derivatives: int = 0,
                       wind_derivatives: int = 0) -> FlowExpander:
    size, n, m, g = constants.body_axes_size, FIXED_WING_CONTROL_SIZE, command_derivatives, wind_derivatives
    commands = (m + 1) * n if m else 0

    def flow(z: np.ndarray, command: np.ndarray):
        if m:  # the command and its derivatives follow the body-axes state, each the rate of the one before
            chain = [z[size + k * n:size + (k + 1) * n] for k in range(m + 1)]
            command = chain[0]
        winds = [z[size + commands + 3 * k:size + commands + 3 * (k + 1)] for k in range(g)]
        z = z[:size]
        control = z[BODY_ACTUATOR_POSITION] if constants.actuated else command
        force, moment = aerodynamic_force_moment(z[BODY_VELOCITY] - z[BODY_WIND], z[BODY_ANGULAR_VELOCITY], control,
                                                 constants.tables)
        rates = body_axes_flow(z, command, constants)
        if m:
            rates = np.concatenate([rates, *chain[1:], 0.0 * chain[m]])
        if g:
            w = z[BODY_ANGULAR_VELOCITY]
            rates[BODY_WIND] = rates[BODY_WIND] + winds[0]
            turning = [-cross(w, d) for d in winds]
            rates = np.concatenate([rates, *[turning[k] + winds[k + 1] for k in range(g - 1)], turning[g - 1]])
        return rates, np.concatenate([force, moment])

    return trace_flow(flow, size + commands + 3 * g, n, order)


def camera_velocity_series(camera_lever_arm_A: np.ndarray, order: int = TAYLOR_ORDER) -> FlowExpander:
    """Generated code for the camera's derivatives ``p_AC⁽ⁿ⁺¹⁾ = R_WA Y_n`` (n = 0 … order) from the Taylor
    coefficients of ``v_A`` and ``ω_A`` (3 × (order + 1) each, body axes) and ``R_WA`` (9, row-major).

    ``Y_0 = v + ω × t_AC`` as a series, then ``Y_{n+1} = Ẏ_n + ω × Y_n``: the camera's world-frame
    derivatives without a series of ``R_WA``.
    """
    lever = tuple(float(value) for value in camera_lever_arm_A)
    return _generated(("camera", *lever, order), lambda: _generate_camera_series(lever, order))


def _generate_camera_series(lever: tuple[float, float, float], order: int) -> FlowExpander:
    tx, ty, tz = lever

    def derivatives(inputs: np.ndarray) -> list:
        n = order + 1
        v = [list(inputs[i * n:(i + 1) * n]) for i in range(3)]
        w = [list(inputs[3 * n + i * n:3 * n + (i + 1) * n]) for i in range(3)]
        R = inputs[6 * n:6 * n + 9].reshape(3, 3)
        Y = ([v[0][j] + w[1][j] * tz - w[2][j] * ty for j in range(n)],
             [v[1][j] + w[2][j] * tx - w[0][j] * tz for j in range(n)],
             [v[2][j] + w[0][j] * ty - w[1][j] * tx for j in range(n)])
        out = []
        for k in range(n):
            out += [R[i][0] * Y[0][0] + R[i][1] * Y[1][0] + R[i][2] * Y[2][0] for i in range(3)]
            if k < order:
                crossed = [_cross_coefficient(w, Y, j) for j in range(order - k)]
                Y = tuple([(j + 1) * Y[i][j + 1] + crossed[j][i] for j in range(order - k)] for i in range(3))
        return out

    return trace_function(derivatives, 6 * (order + 1) + 9)


class FastCameraReference:
    """Float-only :func:`camera_reference` by generated Taylor code: the integrator's hot path.

    The aircraft's closed body-axes subsystem ``z = (v_A, ω_A, g_A, w_A)``
    (:func:`~fwemu_drake.models.fixed_wing.body_axes_flow`) is expanded by the
    code its tape generates (:func:`body_axes_expander`), so the quaternion
    never enters the series; ``ṗ_AC = R_WA (v + ω × t_AC)`` then gives the
    camera's derivatives. :meth:`__call__` runs on Python floats for one point;
    :meth:`taylor_data` on numpy arrays, for many points at once, and also
    gives the series of ``R_WA(t)`` (fast mode's knots). Tests hold both to
    the generic :func:`camera_reference` at 1e-12.
    """

    def __init__(self, constants: FixedWingConstants, camera_lever_arm_A: np.ndarray, order: int = TAYLOR_ORDER,
                 command_derivatives: int = 0, wind_derivatives: int = 0):
        """Generates the aircraft's Taylor code.

        Args:
            constants: the aircraft (:func:`~fwemu_drake.models.fixed_wing.fixed_wing_constants`).
            camera_lever_arm_A: ``t_AC``, camera position in the aircraft body (m).
            order: the body-axes series' order: the camera position's derivatives reach ``order + 1``
                (:meth:`series`; ``v_MC`` needs the default, :data:`TAYLOR_ORDER`).
            command_derivatives: (actuated aircraft) how many of the command's derivatives :meth:`series`
                takes (the camera's derivative ``k + 4`` reads the ``k``-th; :func:`body_axes_expander`).
            wind_derivatives: how many of the wind's derivatives every method takes (``wind_derivatives_W``;
                :data:`~fwemu_drake.models.aircraft_gusts.GUST_DERIVATIVES` for a moving wind, exact to
                :data:`TAYLOR_ORDER`; 0 for a constant wind).
        """
        self.order = order
        self.command_derivatives = int(command_derivatives) if constants.actuated else 0
        self.constants = constants
        self.lever = np.asarray(camera_lever_arm_A, dtype=float).reshape(3)
        self.gravity_W = constants.gravity_W
        self._gravity = float(constants.gravity_W[2])
        self._lever = self.lever.tolist()
        self.wind_derivatives = int(wind_derivatives)
        self.expander = body_axes_expander(constants, order, self.command_derivatives, self.wind_derivatives)
        self._camera = camera_velocity_series(self.lever, order)

    def loads(self, v_rel_A: np.ndarray, w_A: np.ndarray, control: np.ndarray) -> np.ndarray:
        """The aerodynamic force and moment (6: N, N·m, body FLU) at the input ``control`` (N, rad) as the
        generated code computes them, at one point (floats) or at many (columns)."""
        parts = [v_rel_A, w_A, np.zeros_like(v_rel_A), np.zeros_like(v_rel_A)]
        if self.constants.actuated:
            parts += [np.asarray(control, dtype=float), np.zeros_like(control, dtype=float)]
        z = np.concatenate(parts)
        expand = self.expander.expand if np.ndim(v_rel_A) == 1 else self.expander.expand_arrays
        _, extras = expand(list(z), list(np.asarray(control, dtype=float)))
        return np.array([coefficients[0] for coefficients in extras])

    def __call__(self, x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray,
                 wind_derivatives_W: np.ndarray | None = None) -> np.ndarray:
        """Returns the reference ``v_MC`` (25) at one point, as :func:`camera_reference`.

        The expansion on Python floats (numpy's per-call cost dominates arrays of
        a few entries), and the camera's derivatives in body axes,
        ``p⁽ⁿ⁺¹⁾ = R_WA Y_n`` with ``Y_0 = v + ω × t_AC`` and ``Y_{n+1} = Ẏ_n + ω × Y_n``,
        which needs no series of ``R_WA``.

        Args:
            x_A: aircraft state (13, or 21 with actuators); its quaternion is normalised first.
            control: the pilot's ``[F, δa, δe, δr]`` (N, rad), held constant: ``u_A``, or with
                actuators their command (exact all the same: the camera's snap and ``ω̇_A``
                depend on the command's value only).
            wind_W: wind velocity in W (m/s), held constant, or moving with
                ``wind_derivatives_W`` (``wind_derivatives`` × 3, m/s², …; W; zeros when None).
        """
        x, R, quaternion, w, derivatives = self._expand(x_A, control, wind_W, wind_derivatives_W=wind_derivatives_W)
        position = x[FW_POSITION]
        tx, ty, tz = self._lever
        camera = [position[i] + R[i][0] * tx + R[i][1] * ty + R[i][2] * tz for i in range(3)]
        return np.array(camera + [d[0] for d in derivatives[:3 * (TAYLOR_ORDER + 1)]]
                        + quaternion + [w[0][0], w[1][0], w[2][0], w[0][1], w[1][1], w[2][1]])

    def _expand(self, x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray,
                command_derivatives: tuple | None = None, wind_derivatives_W: np.ndarray | None = None) -> tuple:
        """The one-point expansion: ``(x_A as floats, R_WA rows, q_WA normalised, ω_A's series (3 ×
        (order + 1)), the camera's derivatives p⁽¹⁾ … p⁽ᵒʳᵈᵉʳ⁺¹⁾ as one-entry tuples)``."""
        x = np.asarray(x_A, dtype=float).tolist()
        qw, qx, qy, qz = x[FW_QUATERNION]
        scale = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * scale, qx * scale, qy * scale, qz * scale
        R = _rotation_rows(qw, qx, qy, qz)
        gravity = self._gravity
        wind = np.asarray(wind_W, dtype=float).tolist()
        z0 = (x[FW_VELOCITY] + x[FW_ANGULAR_VELOCITY] + [R[2][0] * gravity, R[2][1] * gravity, R[2][2] * gravity]
              + [R[0][i] * wind[0] + R[1][i] * wind[1] + R[2][i] * wind[2] for i in range(3)])
        if self.constants.actuated:
            z0 += x[FW_ACTUATOR_POSITION] + x[FW_ACTUATOR_RATE]
        if self.command_derivatives:
            given = list(command_derivatives) if command_derivatives is not None else []
            given += [np.zeros(FIXED_WING_CONTROL_SIZE)] * (self.command_derivatives - len(given))
            z0 += np.asarray(control, dtype=float).tolist()
            for derivative in given[:self.command_derivatives]:
                z0 += np.asarray(derivative, dtype=float).tolist()
        if self.wind_derivatives:
            moving = (np.zeros((self.wind_derivatives, 3)) if wind_derivatives_W is None
                      else np.asarray(wind_derivatives_W, dtype=float).reshape(self.wind_derivatives, 3)).tolist()
            for d in moving:  # R_WAᵀ w⁽ᵏ⁾
                z0 += [R[0][i] * d[0] + R[1][i] * d[1] + R[2][i] * d[2] for i in range(3)]
        series, _ = self.expander.expand(z0, np.asarray(control, dtype=float).tolist())
        v, w = series[BODY_VELOCITY], series[BODY_ANGULAR_VELOCITY]
        _, derivatives = self._camera.expand((), [c for row in v for c in row] + [c for row in w for c in row]
                                             + R[0] + R[1] + R[2])
        return x, R, [qw, qx, qy, qz], w, derivatives

    def series(self, x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray,
               command_derivatives: tuple | None = None,
               wind_derivatives_W: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The camera's position derivatives and the attitude's Taylor coefficients at one point, to the
        expander's order: the command held, as in :meth:`__call__`, or moving with ``command_derivatives =
        (u̇_cmd, ü_cmd, …)`` (4 each; missing ones zero) when built with ``command_derivatives``.

        Returns:
            ``(P, R)``: ``P`` (order + 2, 3), ``p_AC`` and its derivatives to ``order + 1`` (m, m/s, …,
            W); ``R`` (order + 2, 3, 3), the Taylor coefficients ``R_k`` of ``R_WA(t)``
            (``R_WA(t₀ + s) = Σ_k R_k s^k``), from ``Ṙ = R [ω_A]×``.
        """
        x, R, _, w, derivatives = self._expand(x_A, control, wind_W, command_derivatives, wind_derivatives_W)
        rotation = np.array(R)
        position = np.asarray(x[FW_POSITION]) + rotation @ self.lever
        P = np.vstack([position, np.array([d[0] for d in derivatives]).reshape(self.order + 1, 3)])
        omega = np.array(w)  # (3, order + 1): ω_A's Taylor coefficients, body axes
        skews = np.zeros((self.order + 1, 3, 3))
        skews[:, 0, 1], skews[:, 0, 2], skews[:, 1, 2] = -omega[2], omega[1], -omega[0]
        skews[:, 1, 0], skews[:, 2, 0], skews[:, 2, 1] = omega[2], -omega[1], omega[0]
        coefficients = [rotation]
        for k in range(self.order + 1):
            coefficients.append(sum(coefficients[i] @ skews[k - i] for i in range(k + 1)) / (k + 1))
        return P, np.array(coefficients)

    def taylor_data(self, x_A: np.ndarray, control: np.ndarray, wind_W: np.ndarray,
                    wind_derivatives_W: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns the reference with the Taylor coefficients of the attitude, at many points at once.

        Args:
            x_A: aircraft states in columns (13 or 21, B).
            control: their inputs (4, B): the pilot's commands with actuators.
            wind_W: the wind (3, m/s, W), or one per point (3, B).
            wind_derivatives_W: with ``wind_derivatives``, the wind's derivatives at the points
                (``wind_derivatives``, 3, B; W); zeros when None.

        Returns:
            ``(reference, body_coefficients, rotation_coefficients)``: ``v_MC`` (25, B)
            as :meth:`__call__`; the Taylor coefficients (12 or 20, 4, B) of ``z = (v_A,
            ω_A, g_A, w_A)`` (body axes: m/s, rad/s, m/s², m/s; then the actuators' outputs and
            rates); and those
            ``R_k`` (4, 3, 3, B) of ``R_WA(t)``, so that ``R_WA(t₀ + s) = Σ_k R_k s^k + O(s⁴)``.
        """
        x_A, control = np.asarray(x_A, dtype=float), np.asarray(control, dtype=float)
        wind_W = np.asarray(wind_W, dtype=float)
        q = x_A[FW_QUATERNION] / np.linalg.norm(x_A[FW_QUATERNION], axis=0)
        R = rotation_matrix_from_quaternion(q)  # (3, 3, B)
        winds = np.broadcast_to(wind_W.reshape(3, -1), (3, R.shape[2]))
        parts = [x_A[FW_VELOCITY], x_A[FW_ANGULAR_VELOCITY], np.einsum("abn,a->bn", R, self.gravity_W),
                 np.einsum("abn,an->bn", R, winds)]
        if self.constants.actuated:
            parts += [x_A[FW_ACTUATOR_POSITION], x_A[FW_ACTUATOR_RATE]]
        if self.wind_derivatives:
            moving = (np.zeros((self.wind_derivatives, 3, R.shape[2])) if wind_derivatives_W is None
                      else np.asarray(wind_derivatives_W, dtype=float).reshape(self.wind_derivatives, 3, -1))
            parts += [np.einsum("abn,an->bn", R, d) for d in moving]
        body = np.concatenate(parts)
        series, _ = self.expander.expand_arrays(list(body), list(control))
        Z = np.array([[np.broadcast_to(c, body.shape[1:]) for c in row] for row in series])  # (12, 4, B)
        Z = Z[:self.constants.body_axes_size]  # the wind's derivatives' groups are not the body's
        reference, _, rotations = self._camera_series(x_A.T, q.T, R.transpose(2, 0, 1), Z.transpose(2, 0, 1))
        return reference.T, Z, rotations.transpose(1, 2, 3, 0)

    def _camera_series(self, x_A: np.ndarray, q: np.ndarray, R: np.ndarray,
                       z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The camera's series from the body-axes series ``z`` at many points on leading axes (see
        :meth:`taylor_data`): ``x_A`` (…, 13), ``q`` (…, 4), ``R`` (…, 3, 3), ``z`` (…, 12, 4) give
        (…, 25), ``z`` and (…, 4, 3, 3)."""
        w = z[..., BODY_ANGULAR_VELOCITY, :]
        # Taylor coefficients of R_WA(t) from Ṙ = R [ω]×, and of the camera's body velocity
        # y = v + ω × t_AC; the camera's world velocity ṗ_AC = R y has coefficients Σ R_i y_{k−i}.
        skews = np.zeros((*z.shape[:-2], 4, 3, 3))
        skews[..., 0, 1], skews[..., 0, 2], skews[..., 1, 2] = -w[..., 2, :], w[..., 1, :], -w[..., 0, :]
        skews[..., 1, 0], skews[..., 2, 0], skews[..., 2, 1] = w[..., 2, :], -w[..., 1, :], w[..., 0, :]
        rotations = np.empty((*z.shape[:-2], 4, 3, 3))
        rotations[..., 0, :, :] = R
        for k in range(3):
            rotations[..., k + 1, :, :] = sum(rotations[..., i, :, :] @ skews[..., k - i, :, :]
                                              for i in range(k + 1)) / (k + 1)
        lever = self.lever
        wx, wy, wz = w[..., 0, :], w[..., 1, :], w[..., 2, :]
        y = z[..., BODY_VELOCITY, :] + np.stack([wy * lever[2] - wz * lever[1], wz * lever[0] - wx * lever[2],
                                       wx * lever[1] - wy * lever[0]], axis=-2)
        products = rotations @ y[..., None, :, :]  # products[…, i, :, j] = R_i y_j
        factorials = (1.0, 1.0, 2.0, 6.0)
        derivatives = [factorials[k] * sum(products[..., i, :, k - i] for i in range(k + 1)) for k in range(4)]
        position = x_A[..., FW_POSITION] + R @ lever
        return np.concatenate([position, *derivatives, q, w[..., :, 0], w[..., :, 1]], axis=-1), z, rotations
