"""What a run produces, whatever backend ran it: its log and its result, or the stop that ended it.

This module owns :class:`RunLog`, :class:`RunResult`, :class:`SimulationStopped` and its :class:`StopKind`,
and the signals every backend logs (:data:`LOGGED_SIGNALS`). The checks that stop a run are
:mod:`~fwemu_drake.run.limits`; the metrics, :mod:`~fwemu_drake.run.metrics`. No backend owns them; every
backend returns these types.
"""

import dataclasses
import enum

import numpy as np

from ..layouts import CAMERA_POSITION, CAMERA_QUATERNION, REF_POSITION, REF_QUATERNION
from ..numerics.rotation import rotation_angle_between_deg, rotation_matrix_from_quaternion
from ..scenario.resolve import ResolvedScenario
from ..scenario.schema import Scenario

LOGGED_SIGNALS = ("aircraft_state", "aircraft_control", "air_data", "reference", "multicopter_state",
                  "camera_pose", "compensator_state", "thrust_second_derivative", "torque", "gimbal_rate",
                  "commanded_v", "decoupling_matrix")
"""The signals every backend logs (the ports of the same names, see ``docs/architecture.md``)."""

class StopKind(enum.Enum):
    """Why a run ended before its duration. Code branches on the kind, never on the message; the CLI's exit
    status follows it (4 for ``ENVELOPE``, 130 for ``INTERRUPTED``, 3 for the others)."""

    NON_FINITE = "non_finite"
    """A state became non-finite."""
    SINGULAR = "singular"
    """The model's singularities, by the scenario's ``limits``: the thrust's floor, the gimbal's lock, the
    aircraft's airspeed, the end of the lever arm's stable inversion."""
    INFEASIBLE = "infeasible"
    """The scenario's ``limits`` on what the law may ask: the body rate, the lever arm's ``κ``."""
    DIVERGED = "diverged"
    """The camera position error beyond ``limits.max_camera_position_error_m``."""
    INTEGRATOR_FAILED = "integrator_failed"
    """Drake's integrator raised (its message is the reason)."""
    ENVELOPE = "outside_envelope"
    """With ``limits.stop_at_vehicle_limits`` (``--strict``), the first crossing of a vehicle limit."""
    INTERRUPTED = "interrupted"
    """The user interrupted it (SIGINT, Ctrl-C)."""
    LINK_LOST = "link_lost"
    """A served session's failsafe: no usable state from the vehicle for its timeout (``fwemu serve``)."""


class SimulationStopped(RuntimeError):
    """The run ended early; the message says why and when, ``kind`` which kind of end it was.

    Attributes:
        time_s: the simulated time of the stop (s).
        result: what was logged up to the stop (None if nothing was).
        kind: :class:`StopKind`.
    """

    def __init__(self, message: str, time_s: float, result: "RunResult | None" = None,
                 kind: StopKind | None = None):
        super().__init__(message)
        self.time_s = time_s
        self.result = result
        self.kind = kind if kind is not None else (result.stop_kind if result is not None else None)


@dataclasses.dataclass
class RunLog:
    """Logged signals of one run, sampled every ``log_period_s``.

    Attributes:
        t: sample times (s), shape (k,).
        signals: name (:data:`LOGGED_SIGNALS`) → array of shape (size, k).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def camera_position_error_m(self) -> np.ndarray:
        """``|p_MC − p_AC|`` (m) per sample."""
        return np.linalg.norm(self["camera_pose"][CAMERA_POSITION] - self["reference"][REF_POSITION], axis=0)

    def camera_attitude_error_deg(self) -> np.ndarray:
        """Geodesic ``∠(R_WCᵀ R_WA)`` (deg) per sample."""
        cam, ref = self["camera_pose"][CAMERA_QUATERNION], self["reference"][REF_QUATERNION]
        return np.asarray(rotation_angle_between_deg(rotation_matrix_from_quaternion(cam),
                                                     rotation_matrix_from_quaternion(ref))).reshape(len(self.t))


@dataclasses.dataclass
class RunResult:
    """What a run produced."""

    resolved: ResolvedScenario
    log: RunLog
    metrics: dict
    stop_reason: str | None = None
    """None for a complete run; otherwise why and when it stopped."""
    emulation: object = None
    """The backend's built Diagram and handles (python mode: ``EmulationDiagram``; fast mode:
    ``FastEmulation``), for inspection."""
    stop_time_s: float | None = None
    """The simulated time of the stop (s), or None for a complete run."""
    stop_kind: StopKind | None = None
    """Which kind of stop it was, or None for a complete run."""
    tick_timing: dict | None = None
    """A served session's per-tick timing (``fwemu serve``: name → array, s), or None."""

    @property
    def stop(self) -> tuple[str, float] | None:
        """``(stop_reason, stop_time_s)`` of a stopped run, or None (what the figures mark)."""
        return None if self.stop_reason is None else (self.stop_reason, self.stop_time_s)

    @property
    def scenario(self) -> Scenario:
        """The scenario that was run."""
        return self.resolved.scenario
