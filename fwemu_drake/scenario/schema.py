"""The scenario schema: what a scenario file may say, as plain dataclasses.

This module owns the schema of ``scenarios/*.yaml``: the aircraft's start and
trim, the pilot's inputs (steps, ramps, raised cosines, doublets), both lever arms, the multicopter's initial
offset, the controller poles, Drake's ``SimulatorConfig`` for the integrator,
the duration, the run's limits for singularity and divergence detection, and
the simulation mode. Loading is :mod:`fwemu_drake.scenario.loading`; the
resolved run (parameters, trim, schedules, start) :mod:`fwemu_drake.scenario.resolve`.
No ``from __future__ import annotations`` here: ``yaml_load_typed`` reads the
field types.
"""

import dataclasses
import math

from pydrake.systems.analysis import SimulatorConfig

from ..models.dfl import ControllerGains
from ..models.sensing import EstimatorRates


PILOT_FIELDS = ("thrust_N", "aileron_rad", "elevator_rad", "rudder_rad")
"""The inputs a pilot entry may name, in the order of ``u_A``."""
LEVER_ARM_COMPENSATIONS = ("preview", "feedforward", "current_attitude")
VEHICLE_LIMITS = ("thrust_to_weight", "rotor_thrust", "body_rate", "tilt", "gimbal_roll", "gimbal_pitch",
                  "gimbal_rate", "speed")
"""The limits of a vehicle file a run is checked against at every step (``docs/feasibility.md``)."""
ACTUATIONS = ("ideal", "rotors")
"""How the multicopter's thrust and torque are produced (``multicopter.actuation``)."""
"""How the controller compensates a gimbal lever arm (``multicopter.lever_arm_compensation``)."""
MAX_DEFLECTION_RAD = 0.6
"""The largest control-surface command a scenario may give (rad): a trim elevator or a pilot entry, and the
extremes a doublet reaches."""


@dataclasses.dataclass
class PilotInput:
    """From ``time_s`` on, the named inputs change by ``shape`` (the others are kept).

    - ``step`` (the default): to the given values at ``time_s``.
    - ``ramp``: linearly from the values in force to the given ones over ``duration_s``.
    - ``raised_cosine``: the same along ``(1 − cos π s)/2``, smooth at both ends.
    - ``doublet``: the given values are amplitudes: ``+value`` for the first half of
      ``duration_s``, ``−value`` for the second, then back to the value in force.
    """

    time_s: float = math.nan
    shape: str = "step"
    duration_s: float | None = None
    """The transition's length (s): required by ``ramp``, ``raised_cosine`` and ``doublet``."""
    thrust_N: float | None = None
    aileron_rad: float | None = None
    elevator_rad: float | None = None
    rudder_rad: float | None = None


@dataclasses.dataclass
class AircraftTurbulence:
    """Dryden turbulence in the virtual aircraft's air (MIL-F-8785C, low altitude), realised as a seeded sum of
    sinusoids so that the camera's derivatives stay exact (``docs/model.md``)."""

    intensity: str = "none"
    """``none``, ``light``, ``moderate`` or ``severe`` (W20 = 15, 30, 45 knots)."""
    seed: int = 0
    """The draws' seed (a non-negative integer): the same seed gives the same gusts."""
    altitude_m: float | None = None
    """The height (m) that sets the scale lengths; None: the aircraft's initial height."""
    airspeed_m_s: float | None = None
    """The speed (m/s) through the frozen field; None: the aircraft's trimmed speed."""
    components: int = 50
    """Sinusoids per component of W (each in its own band of ``log ω``)."""


@dataclasses.dataclass
class SteadyTurnStart:
    """A start in a steady turn (:func:`~fwemu_drake.models.fixed_wing.trim_steady_turn`), set by its speed."""

    speed_m_s: float | None = None
    """The turn's airspeed (m/s); unset (the default): the aircraft starts in wings-level trim instead."""
    bank_deg: float = 0.0
    """Bank φ (deg; positive: right wing down, a right turn), within ±85°."""
    climb_deg: float = 0.0
    """Flight-path angle γ (deg; positive: climbing), within ±45°."""


@dataclasses.dataclass
class AircraftSetup:
    """The aircraft: parameters, camera, and its trimmed start."""

    params_file: str = ""
    """Parameter YAML; empty for the packaged Edge 540. A relative path is taken from the scenario
    file's folder (from the working folder in ``--set`` text)."""
    camera_lever_arm_m: list[float] = dataclasses.field(default_factory=lambda: [1.0, 0.0, 0.3])
    """``t_AC``: camera position in the aircraft body (m, FLU)."""
    initial_position_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 200.0])
    trim_elevator_rad: float = -0.05
    """Trimmed for wings-level level flight at this elevator, heading +x."""
    initial_speed_m_s: float | None = None
    """If set, the trimmed attitude is kept but the speed replaced (a phugoid start)."""
    steady_turn: SteadyTurnStart = dataclasses.field(default_factory=SteadyTurnStart)
    """With its ``speed_m_s`` set, the aircraft starts in that steady turn, heading +x at ``initial_position_m``,
    with the pilot's command starting at the turn's inputs (``trim_elevator_rad`` and ``initial_speed_m_s`` then
    do not apply)."""
    wind_velocity_m_s: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Constant wind in W (m/s); with ``turbulence``, the gusts' mean."""
    turbulence: AircraftTurbulence = dataclasses.field(default_factory=AircraftTurbulence)
    """The gusts the virtual aircraft meets (none by default)."""
    actuators: bool = True
    """Second-order actuators on all four inputs (the parameter file's ``actuators``), which keep the
    camera's snap piecewise continuous through any pilot input; ``false`` gives the paper's aircraft,
    whose inputs act directly (13 states)."""


@dataclasses.dataclass
class MulticopterTurbulence:
    """Dryden turbulence in the real air at the multicopter (MIL-F-8785C, low altitude; ``docs/model.md``)."""

    intensity: str = "none"
    """``none``, ``light``, ``moderate`` or ``severe`` (W20 = 15, 30, 45 knots)."""
    seed: int = 0
    """The white noise's seed (a non-negative integer): the same seed gives the same gusts."""
    altitude_m: float | None = None
    """The height (m) that sets the scale lengths; None: the aircraft's initial height."""
    airspeed_m_s: float | None = None
    """The speed (m/s) through the frozen field; None: the aircraft's trimmed speed."""
    noise_period_s: float = 0.01
    """The white noise's sample period (s), well below the shortest ``L/V``."""


@dataclasses.dataclass
class PlantMismatch:
    """The real vehicle against its model: the plant's mass, inertia and drag scaled, the controller nominal."""

    mass_scale: float = 1.0
    """The plant's mass over the vehicle file's."""
    inertia_scale: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0, 1.0])
    """The plant's inertia diagonal over the file's, per body axis."""
    drag_scale: float = 1.0
    """The plant's drag coefficients (every one of the vehicle file's ``drag``) over the file's."""
    camera_lever_arm_offset_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """The plant's gimbal lever arm minus ``camera_lever_arm_m``, the controller's (m, body)."""


SENSING_MODES = ("ideal", "measured", "estimated")
"""What the controller reads (``multicopter.sensing.mode``): the true state (the paper's), the sampled noisy
measurement, or the on-board estimator's filtered estimate of it."""


@dataclasses.dataclass
class SensorNoise:
    """The sensors' standard deviations, per axis: assumptions for a vehicle with an RTK GNSS, an AHRS and
    14-bit gimbal encoders (``docs/model.md``)."""

    position_m: float = 0.02
    velocity_m_s: float = 0.05
    attitude_deg: float = 0.2
    angular_velocity_deg_s: float = 0.1
    gimbal_angle_deg: float = 0.02


@dataclasses.dataclass
class Sensing:
    """What the multicopter's controller knows of its state (both backends)."""

    mode: str = "ideal"
    """``ideal`` (the true state), ``measured`` (noisy samples, held) or ``estimated`` (the estimator on them)."""
    sample_period_s: float = 0.005
    """The sensors' period (s): 200 Hz."""
    latency_s: float = 0.0
    """The measurement's delay (s), a whole number of sample periods (Drake's ``DiscreteTimeDelay``)."""
    seed: int = 0
    """The noise's seed (a non-negative integer)."""
    noise: SensorNoise = dataclasses.field(default_factory=SensorNoise)
    estimator: EstimatorRates = dataclasses.field(default_factory=EstimatorRates)
    """The estimator's correction rates (1/s, positive): ``position``, ``velocity``, ``attitude``,
    ``angular_velocity``, ``gimbal``."""


@dataclasses.dataclass
class MulticopterSetup:
    """The multicopter: parameters, gimbal camera, and its start relative to the reference."""

    params_file: str = ""
    """Parameter YAML; empty for the packaged Alta X. A relative path is taken from the scenario
    file's folder (from the working folder in ``--set`` text)."""
    camera_lever_arm_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """``t_G``: gimbal camera position in the multicopter body (m, FLU)."""
    initial_position_offset_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Added to the on-reference start position (m, W)."""
    camera_offset_in_camera_m: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """``t_C``: the camera's optical centre from the gimbal's pivot, in camera axes (m, FLU of the camera);
    compensated exactly from the reference by a position target (``preview`` or ``feedforward``)."""
    lever_arm_compensation: str = "preview"
    """With ``camera_lever_arm_m ≠ 0``: ``preview`` tracks the stable inversion of the whole scheduled run,
    exact to its grid (non-causal: it reads the schedule ahead); ``feedforward`` tracks
    ``p_M* = p_AC − R_ref t_G`` from the reference at the current time alone, causal, with a stated error
    bound; ``current_attitude`` uses the current attitude in the target, to second order (the paper's). The
    first two are the ``lever_arm_target`` stage (which backends run it: ``docs/architecture.md``)."""
    lever_arm_refinement_passes: int = 0
    """Fixed-point refinements of the feedforward target's attitude (0–3): each contracts its error by about
    ``κ`` where the flight is smooth, but reads two more derivatives of the reference, which transients
    amplify (``docs/model.md``)."""
    actuation: str = "ideal"
    """``ideal`` (the paper's: the commanded thrust and torque act at once) or ``rotors`` (allocated to the
    vehicle file's rotors, each following its command with the motor time constant, ``docs/feasibility.md``; the
    ``rotors`` stage, and which backends run it: ``docs/architecture.md``)."""
    drag: str | None = None
    """The multicopter's drag, instead of the vehicle file's ``drag_model``: one of the drag models of
    ``docs/model.md`` (``fwemu_drake.models.params.DRAG_MODELS``; ``none`` is the paper's model), with the
    vehicle file's coefficients; the plant and the controller both have it (``docs/model.md``). Needs the
    camera at the body's centre and the two-axis gimbal."""
    wind_velocity_m_s: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    """The real air's constant velocity at the multicopter (m/s, W), apart from the virtual aircraft's wind; it
    acts through the multicopter's drag, and the controller does not know it (both backends). With a shear it is
    the wind at ``wind_reference_height_m``."""
    wind_shear_exponent: float = 0.0
    """The power-law shear ``w(z) = w_ref (z/z_ref)^α``: ``α`` (0 for a uniform wind; 1/7 over open ground)."""
    wind_reference_height_m: float = 10.0
    """``z_ref`` (m above the ground at z = 0), where the wind is ``wind_velocity_m_s``."""
    turbulence: MulticopterTurbulence = dataclasses.field(default_factory=MulticopterTurbulence)
    """Gusts in the real air at the multicopter (both backends)."""
    plant_mismatch: PlantMismatch = dataclasses.field(default_factory=PlantMismatch)
    """The plant's mass, inertia and drag against the controller's nominal model (both modes)."""
    sensing: Sensing = dataclasses.field(default_factory=Sensing)
    """Sensor noise, latency and the on-board estimator (both backends; the default, ``ideal``, is the paper's)."""
    motor_time_constant_s: float | None = None
    """With ``actuation: rotors``, the motors' time constant (s) instead of the vehicle file's."""
    gimbal: str = "two_axis"
    """``two_axis`` (roll–pitch, the paper's) or ``three_axis`` (roll–pitch, then the camera's roll about its
    optical axis, planned by the redundancy law of ``docs/model.md``; the ``camera_roll_planner`` stage
    of ``docs/architecture.md``, which says which backends run it)."""


@dataclasses.dataclass
class RunLimits:
    """When a run stops as singular or divergent (checked at every integrator step, in both modes)."""

    min_thrust_to_weight: float = 0.02
    """Stop when ``T/(m g)`` falls below this: the decoupling divides by ``T``."""
    min_abs_cos_gimbal_roll: float = 0.02
    """Stop when ``|cos φ_G|`` falls below this: the heading decoupling divides by it."""
    max_camera_position_error_m: float = 100.0
    """Stop as divergent beyond this camera position error."""
    min_airspeed_m_s: float = 5.0
    """Stop when the aircraft's airspeed falls below this (its model is singular at 0)."""
    max_body_rate_deg_s: float = 720.0
    """Stop when the multicopter's body rate ``|ω_M|`` exceeds this (deg/s): where the specific force
    nears zero the thrust axis must turn arbitrarily fast. The default, two turns a second, stops that
    blow-up but not a brisk transient from an initial offset; the manoeuvre library states 360 deg/s,
    an assumption for a heavy-lift multicopter (the Alta X's figure is not published)."""
    max_lever_arm_kappa: float = 1.0
    """With the lever arm feedforward, stop when ``κ = |(R_ref t_G)¨|/|f|`` reaches this: at 1 the error bound
    fails (``docs/model.md``)."""
    stop_at_vehicle_limits: list[str] = dataclasses.field(default_factory=list)
    """The vehicle limits (:data:`VEHICLE_LIMITS`) whose first crossing at an integrator step stops the run, by
    name (``fwemu run --strict``: all of them). The others, and all of them when empty, are only recorded: such
    a run completes as the idealised model, and its ``envelope`` metrics say where it left the vehicle's
    reach."""


@dataclasses.dataclass
class GovernorSetup:
    """The reference governor (``docs/envelope.md``): a camera position offset that keeps the flight within the
    vehicle's limits, the camera's attitude left exact."""

    enabled: bool = False
    rate_hz: float = 50.0
    """How often its program is solved (Hz)."""
    horizon_s: float = 0.5
    """How far it looks ahead (s; a whole number of its periods)."""
    margin: float = 0.1
    """The fraction of each limit's span it keeps inside: the collective thrust's, the speed's, the body rate's
    and the gimbal's roll and pitch ranges'."""
    solver: str = "clarabel"
    """``clarabel`` or ``osqp``."""
    preview: str = "flight"
    """What it reads of the reference ahead: ``flight``, the aircraft's flight flown ahead of the run
    (non-causal: a scripted flight's), or ``taylor``, its prediction from the reference's derivatives now
    (causal, as a live pilot needs)."""


@dataclasses.dataclass
class Scenario:
    """One emulation run (see ``scenarios/*.yaml``)."""

    name: str = ""
    description: str = ""
    duration_s: float = math.nan
    transient_s: float = 0.0
    """Metrics are also reported from this time on ("after the transient")."""
    log_period_s: float = 0.01
    aircraft: AircraftSetup = dataclasses.field(default_factory=AircraftSetup)
    multicopter: MulticopterSetup = dataclasses.field(default_factory=MulticopterSetup)
    pilot: list[PilotInput] = dataclasses.field(default_factory=list)
    controller: ControllerGains = dataclasses.field(default_factory=ControllerGains)
    simulator_config: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(integration_scheme="runge_kutta5", accuracy=1e-8,
                                                max_step_size=0.1)
    )
    limits: RunLimits = dataclasses.field(default_factory=RunLimits)
    governor: GovernorSetup = dataclasses.field(default_factory=GovernorSetup)
    simulation_mode: str = "python"
    """The backend that runs it (``fwemu_drake.run.simulate.BACKENDS``): ``python``, the blocks as Python
    systems; ``fast``, the same model compiled (SymbolicVectorSystems, the reference as polynomials: see
    ``docs/performance.md``). Each backend says which scenarios it runs (its ``supports``, from the stages
    of ``docs/architecture.md``), before any simulation."""
