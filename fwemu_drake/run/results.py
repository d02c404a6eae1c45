"""Running a scenario: simulation with singularity monitoring, metrics, and output files.

This module owns :func:`simulate` (build, start on the reference, integrate
with a monitor that stops at a singularity or divergence, collect the logs),
:func:`compute_metrics` (SPEC §9) and :func:`run_scenario`, which writes
``metrics.json``, ``trajectory.csv`` and the figures.
"""

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from .diagram import EmulationDiagram, build_emulation_diagram
from .fixed_wing import air_data_of_state
from .layouts import REF_POSITION, REF_QUATERNION
from .rotation import rotation_angle_between_deg, rotation_matrix_from_quaternion
from .scenario import Scenario


class SimulationStopped(RuntimeError):
    """The run reached a singularity or diverged; the message says which and when."""

    def __init__(self, message: str, time_s: float, result: "RunResult | None" = None):
        super().__init__(message)
        self.time_s = time_s
        self.result = result


@dataclasses.dataclass
class RunLog:
    """Logged signals of one run, sampled every ``log_period_s``.

    Attributes:
        t: sample times (s), shape (k,).
        signals: name → array of shape (size, k); names as
            :attr:`EmulationDiagram.loggers`.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def camera_position_error_m(self) -> np.ndarray:
        """``|p_MC − p_AC|`` (m) per sample."""
        return np.linalg.norm(self["camera_pose"][0:3] - self["reference"][REF_POSITION], axis=0)

    def camera_attitude_error_deg(self) -> np.ndarray:
        """Geodesic ``∠(R_WCᵀ R_WA)`` (deg) per sample."""
        cam, ref = self["camera_pose"][3:7], self["reference"][REF_QUATERNION]
        return np.asarray(rotation_angle_between_deg(rotation_matrix_from_quaternion(cam),
                                                     rotation_matrix_from_quaternion(ref))).reshape(len(self.t))


@dataclasses.dataclass
class RunResult:
    """What a run produced."""

    scenario: Scenario
    emulation: EmulationDiagram
    log: RunLog
    metrics: dict
    stop_reason: str | None = None
    """None for a complete run; otherwise why and when it stopped."""


def first_stop(limits, params, x_M: np.ndarray, chi: np.ndarray, camera_position: np.ndarray,
               p_AC: np.ndarray, airspeed: np.ndarray | None = None) -> tuple[int, str] | None:
    """Returns ``(index, why)`` of the first sample at which a run must stop, or None. Shared by both modes.

    Every array holds samples in its columns (one sample: a plain vector):
    python mode checks each integrator step, fast mode its whole log at once.

    Args:
        limits: the scenario's ``RunLimits``.
        params: the multicopter (mass and gravity for the thrust-to-weight ratio).
        x_M, chi: multicopter (15, k) and compensator (2, k) states.
        camera_position: ``p_MC`` (3, k, m); ``p_AC``: the aircraft camera's (3, k, m).
        airspeed: the aircraft's (k, m/s), or None where it is checked elsewhere.
    """
    x_M, chi = np.asarray(x_M, dtype=float), np.asarray(chi, dtype=float)
    single = x_M.ndim == 1
    if single:
        x_M, chi = x_M[:, None], chi[:, None]
        camera_position, p_AC = np.asarray(camera_position)[:, None], np.asarray(p_AC)[:, None]
        airspeed = None if airspeed is None else np.atleast_1d(airspeed)
    weight = params.mass_kg * params.gravity_m_s2
    finite = np.isfinite(x_M).all(axis=0) & np.isfinite(chi).all(axis=0)
    with np.errstate(invalid="ignore"):  # non-finite samples fail the first check anyway
        thrust_to_weight = chi[0] / weight
        cos_roll = np.abs(np.cos(x_M[13]))
        error = np.sqrt(((np.asarray(camera_position) - np.asarray(p_AC)) ** 2).sum(axis=0))
    masks = [~finite, thrust_to_weight < limits.min_thrust_to_weight, cos_roll < limits.min_abs_cos_gimbal_roll,
             np.zeros(finite.shape, dtype=bool) if airspeed is None else airspeed < limits.min_airspeed_m_s,
             error > limits.max_camera_position_error_m]
    failing = masks[0] | masks[1] | masks[2] | masks[3] | masks[4]
    if not failing.any():
        return None
    i = int(np.argmax(failing))
    messages = [
        lambda: "diverged: a state became non-finite",
        lambda: (f"singular: thrust fell to {chi[0, i]:.4g} N (T/W = {thrust_to_weight[i]:.4f} < "
                 f"limits.min_thrust_to_weight = {limits.min_thrust_to_weight}; the decoupling divides by T)"),
        lambda: (f"singular: gimbal roll reached {np.degrees(x_M[13, i]):.2f}° (|cos φ_G| = {cos_roll[i]:.4g} "
                 f"< limits.min_abs_cos_gimbal_roll = {limits.min_abs_cos_gimbal_roll})"),
        lambda: (f"singular: aircraft airspeed fell to {airspeed[i]:.3g} m/s (< limits.min_airspeed_m_s = "
                 f"{limits.min_airspeed_m_s}; the aerodynamic model is singular at V = 0)"),
        lambda: (f"diverged: camera position error {error[i]:.4g} m > limits.max_camera_position_error_m = "
                 f"{limits.max_camera_position_error_m}"),
    ]
    return i, next(message() for mask, message in zip(masks, messages) if mask[i])


def _monitor(emulation: EmulationDiagram, progress: bool, state: dict):
    """Returns the per-step monitor: singularity and divergence checks, and progress."""
    scenario, diagram = emulation.scenario, emulation.diagram
    limits = scenario.limits
    lever_A = np.asarray(scenario.aircraft.camera_lever_arm_m)
    wind = np.asarray(scenario.aircraft.wind_velocity_m_s)
    duration = scenario.duration_s
    next_report = [0.1]
    start = time.perf_counter()

    def fail(message: str, t: float):
        state["reason"] = f"{message} at t = {t:.4f} s"
        state["time"] = t
        return EventStatus.Failed(diagram, state["reason"])

    def monitor(context):
        t = context.get_time()
        x_A = diagram.GetSubsystemContext(emulation.fixed_wing, context).get_continuous_state_vector().CopyToVector()
        x_M = diagram.GetSubsystemContext(emulation.multicopter, context).get_continuous_state_vector().CopyToVector()
        chi = diagram.GetSubsystemContext(emulation.compensator, context).get_continuous_state_vector().CopyToVector()
        if not np.all(np.isfinite(x_A)):
            return fail("diverged: the aircraft state became non-finite", t)
        R_WA = rotation_matrix_from_quaternion(x_A[3:7])
        airspeed = air_data_of_state(x_A, wind, R_WA)[0]
        camera = emulation.multicopter.get_camera_pose_output_port().Eval(
            diagram.GetSubsystemContext(emulation.multicopter, context))
        stop = first_stop(limits, emulation.multicopter_params, x_M, chi, camera[0:3], x_A[0:3] + R_WA @ lever_A,
                          airspeed)
        if stop:
            return fail(stop[1], t)
        if progress and t >= next_report[0] * duration:
            wall = time.perf_counter() - start
            print(f"  {scenario.name}: t = {t:6.2f} / {duration:g} s ({100 * t / duration:3.0f} %), "
                  f"wall {wall:6.1f} s", file=sys.stderr, flush=True)
            while next_report[0] * duration <= t:
                next_report[0] += 0.1
        return EventStatus.Succeeded()

    return monitor


def simulate(scenario: Scenario, *, progress: bool = False) -> RunResult:
    """Builds and runs a scenario; returns the logs and metrics.

    Args:
        scenario: a validated scenario.
        progress: print progress lines to stderr every 10 % of the run.

    Raises:
        SimulationStopped: a singularity or divergence stopped the run; its
            ``result`` holds what was logged up to then.
    """
    if scenario.simulation_mode == "fast":
        from .fast import simulate_fast

        return simulate_fast(scenario, progress=progress)
    wall_start = time.perf_counter()  # both modes time the whole run: build, simulate, collect the logs
    emulation = build_emulation_diagram(scenario)
    simulator = Simulator(emulation.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()  # its default state is the start (set_initial_conditions's)
    state: dict = {}
    simulator.set_monitor(_monitor(emulation, progress, state))
    try:
        simulator.Initialize()
        simulator.AdvanceTo(scenario.duration_s)
    except RuntimeError as e:
        if "reason" not in state:
            state["reason"] = f"the integrator failed: {e}"
            state["time"] = context.get_time()
    log = RunLog(
        t=emulation.loggers["camera_pose"].FindLog(context).sample_times().copy(),
        signals={name: logger.FindLog(context).data().copy() for name, logger in emulation.loggers.items()},
    )
    wall = time.perf_counter() - wall_start
    return finish_run(emulation, log, simulator, wall, state, {"simulation_mode": "python"})


def finish_run(emulation, log: RunLog, simulator: Simulator, wall_s: float, state: dict, extra: dict) -> RunResult:
    """Computes the cost and metrics of a run of either mode; raises SimulationStopped if it stopped.

    Args:
        emulation: the built emulation (its ``scenario`` and ``multicopter_params`` are used).
        state: the monitor's record (``reason`` and ``time`` if it stopped the run).
        extra: more entries for the metrics (e.g. the mode).
    """
    simulated = simulator.get_context().get_time()
    cost = {"wall_time_s": wall_s, "simulated_time_s": simulated,
            "realtime_factor": simulated / wall_s if wall_s > 0 else float("inf"),
            "integrator_steps": int(simulator.get_num_steps_taken()), **extra}
    metrics = compute_metrics(emulation, log, cost)
    metrics["status"] = "completed" if "reason" not in state else f"stopped: {state['reason']}"
    result = RunResult(emulation.scenario, emulation, log, metrics, state.get("reason"))
    if "reason" in state:
        raise SimulationStopped(state["reason"], state["time"], result)
    return result


def _max_rms(values: np.ndarray) -> tuple[float, float]:
    if values.size == 0:
        return float("nan"), float("nan")
    return float(np.max(values)), float(np.sqrt(np.mean(values**2)))


def compute_metrics(emulation: EmulationDiagram, log: RunLog, cost: dict) -> dict:
    """Returns the metrics of SPEC §9 as a flat dict (units in the key names)."""
    scenario, mc = emulation.scenario, emulation.multicopter_params
    if len(log.t) == 0:
        return {"scenario": scenario.name, "duration_s": scenario.duration_s, **cost}
    weight = mc.mass_kg * mc.gravity_m_s2
    position_error, attitude_error = log.camera_position_error_m(), log.camera_attitude_error_deg()
    after = log.t >= scenario.transient_s - 1e-12
    thrust = log["compensator_state"][0]
    x_M = log["multicopter_state"]
    R_WM = rotation_matrix_from_quaternion(x_M[3:7])  # (3, 3, samples)
    tilt = np.degrees(np.arctan2(np.hypot(R_WM[0, 2], R_WM[1, 2]), R_WM[2, 2]))
    decoupling = log["decoupling_matrix"].T.reshape(-1, 6, 6)
    singular_values = np.linalg.svd(decoupling, compute_uv=False)
    gimbal_rate = np.degrees(np.abs(log["gimbal_rate"]))
    body_rate = np.degrees(np.linalg.norm(x_M[10:13], axis=0))
    metrics = {"scenario": scenario.name, "duration_s": scenario.duration_s}
    metrics["camera_position_error_max_m"], metrics["camera_position_error_rms_m"] = _max_rms(position_error)
    metrics["camera_attitude_error_max_deg"], metrics["camera_attitude_error_rms_deg"] = _max_rms(attitude_error)
    metrics["transient_s"] = scenario.transient_s
    (metrics["camera_position_error_max_after_transient_m"],
     metrics["camera_position_error_rms_after_transient_m"]) = _max_rms(position_error[after])
    (metrics["camera_attitude_error_max_after_transient_deg"],
     metrics["camera_attitude_error_rms_after_transient_deg"]) = _max_rms(attitude_error[after])
    metrics.update({
        "thrust_min_N": float(thrust.min()),
        "thrust_max_N": float(thrust.max()),
        "thrust_to_weight_min": float(thrust.min() / weight),
        "thrust_to_weight_max": float(thrust.max() / weight),
        "published_max_thrust_N": mc.max_thrust_N(),
        "published_max_thrust_to_weight": mc.max_thrust_N() / weight,
        "thrust_exceeds_published_max": bool(thrust.max() > mc.max_thrust_N()),
        "torque_max_Nm": float(np.linalg.norm(log["torque"], axis=0).max()),
        "gimbal_rate_max_deg_s": float(gimbal_rate.max()),
        "gimbal_roll_range_deg": [float(np.degrees(x_M[13].min())), float(np.degrees(x_M[13].max()))],
        "gimbal_pitch_range_deg": [float(np.degrees(x_M[14].min())), float(np.degrees(x_M[14].max()))],
        "multicopter_tilt_max_deg": float(tilt.max()),
        "multicopter_body_rate_max_deg_s": float(body_rate.max()),
        "min_abs_cos_gimbal_roll": float(np.abs(np.cos(x_M[13])).min()),
        "decoupling_min_singular_value": float(singular_values[:, -1].min()),
        "decoupling_min_abs_determinant": float(np.abs(np.linalg.det(decoupling)).min()),
        "aircraft_speed_range_m_s": [float(log["air_data"][0].min()), float(log["air_data"][0].max())],
    })
    metrics.update(cost)
    return metrics


TRAJECTORY_COLUMNS = (
    ["t", "fw_x", "fw_y", "fw_z", "fw_qw", "fw_qx", "fw_qy", "fw_qz", "ref_x", "ref_y", "ref_z",
     "mc_x", "mc_y", "mc_z", "mc_qw", "mc_qx", "mc_qy", "mc_qz", "cam_x", "cam_y", "cam_z",
     "cam_qw", "cam_qx", "cam_qy", "cam_qz", "gimbal_roll", "gimbal_pitch", "thrust",
     "tau_x", "tau_y", "tau_z", "gimbal_roll_rate", "gimbal_pitch_rate", "cam_pos_err_m", "cam_att_err_deg"]
)
"""Columns of ``trajectory.csv``: SI units (m, rad, N, N·m, rad/s), errors in m and deg."""


def trajectory_table(log: RunLog, sample_period_s: float = 0.01) -> np.ndarray:
    """Returns the ``trajectory.csv`` table (rows at ``sample_period_s``; columns as TRAJECTORY_COLUMNS)."""
    columns = np.vstack([
        log.t[None, :], log["aircraft_state"][0:7], log["reference"][REF_POSITION], log["multicopter_state"][0:7],
        log["camera_pose"], log["multicopter_state"][13:15], log["compensator_state"][0:1], log["torque"],
        log["gimbal_rate"], log.camera_position_error_m()[None, :], log.camera_attitude_error_deg()[None, :],
    ]).T
    if len(log.t) < 2:
        return columns.reshape(len(log.t), len(TRAJECTORY_COLUMNS))
    stride = max(1, int(round(sample_period_s / np.median(np.diff(log.t)))))
    return columns[::stride]


def write_outputs(result: RunResult, out_dir: Path, *, figures: bool = True) -> list[Path]:
    """Writes ``metrics.json``, ``trajectory.csv`` and the figures; returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    metrics_path = out_dir / "metrics.json"
    metrics_path.write_text(json.dumps(result.metrics, indent=2) + "\n")
    written.append(metrics_path)
    csv_path = out_dir / "trajectory.csv"
    np.savetxt(csv_path, trajectory_table(result.log), delimiter=",", header=",".join(TRAJECTORY_COLUMNS),
               comments="", fmt="%.10g")
    written.append(csv_path)
    if figures and len(result.log.t) > 1:
        from .plotting import save_figures

        written += save_figures(result, out_dir)
    return written


def run_scenario(scenario: Scenario, out_dir: Path, *, progress: bool = True, figures: bool = True) -> RunResult:
    """Simulates a scenario and writes its outputs to ``out_dir``.

    Raises:
        SimulationStopped: after writing what was logged up to the stop.
    """
    try:
        result = simulate(scenario, progress=progress)
    except SimulationStopped as stopped:
        if stopped.result is not None:
            write_outputs(stopped.result, out_dir, figures=figures)
        raise
    write_outputs(result, out_dir, figures=figures)
    return result
