"""The gimbal lever arm's compensations: the stable inversion over the schedule (``preview``: against the
linearised pendulum's solution, and exact in closed loop) and the causal feedforward target (its derivatives,
its start, the camera error within the stated bound), the κ stop, and what fast mode refuses."""

import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.layouts import LEVER_ARM_BOUND, LEVER_ARM_KAPPA, POSITION, REF_POSITION
from fwemu_drake.models.camera_reference import FastCameraReference, camera_series
from fwemu_drake.models.lever_arm import SERIES_COEFFICIENTS, lever_arm_target
from fwemu_drake.models.lever_arm_preview import LeverArmPreviewError, solve_lever_arm_preview
from fwemu_drake.models.params import ParameterError
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.preview import with_lever_arm_preview
from fwemu_drake.run.limits import preview_stop
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import check_supported, simulate
from fwemu_drake.scenario import load_scenario, resolve

LEVER = [0.1, 0.0, -0.15]
OFFSET_PIVOT = [f"multicopter: {{camera_lever_arm_m: {LEVER}}}"]
FEEDFORWARD = [f"multicopter: {{camera_lever_arm_m: {LEVER}, lever_arm_compensation: feedforward}}"]
G = 9.81


def _target_at(resolved, x_A, t_G=LEVER):
    fast = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m,
                               order=SERIES_COEFFICIENTS - 2)
    P, R = fast.series(x_A, resolved.pilot_input_at(0.0), resolved.wind_W)
    return lever_arm_target(P, R, np.asarray(t_G, dtype=float), G, resolved.start.heading_sign)


def test_the_generated_and_the_generic_series_agree():
    """The camera position to its sixth derivative and ``R_WA``'s coefficients to the sixth: the generated
    code (floats) against the generic jets (to 1e-12 relative)."""
    resolved = resolve(load_scenario(LOOP))
    x_A = fly_aircraft(resolved, [3.0])[:, 0]
    fast = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m, order=5)
    P, R = fast.series(x_A, resolved.pilot_input_at(3.0), resolved.wind_W)
    P_generic, R_generic = camera_series(x_A, resolved.pilot_input_at(3.0), resolved.wind_W,
                                         resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m, 5)
    for k in range(len(P)):  # each derivative to 1e-12 of its own scale
        np.testing.assert_allclose(P[k], P_generic[k].astype(float), rtol=1e-12, atol=1e-12 * np.abs(P[k]).max())
    np.testing.assert_allclose(R, R_generic.astype(float), rtol=1e-12, atol=1e-14)


def test_the_series_reads_the_commands_rate_and_acceleration_as_the_generic_jets_do():
    """An actuated aircraft with its command moving (rate and acceleration given): the generated series
    against the generic jets with the command as a jet, to 1e-11 of each derivative's scale; and the
    command's motion reaches the fifth and sixth derivatives only."""
    resolved = resolve(load_scenario(SCENARIOS / "manoeuvres" / "aileron_roll.yaml"))
    rng = np.random.default_rng(4)
    x_A = resolved.aircraft_initial_state + 0.01 * rng.normal(size=21)
    control, rates = resolved.pilot_input_at(0.0), (np.array([300.0, 1.0, -0.5, 0.3]), np.array([-900.0, 4.0, 2.0, -1.0]))
    fast = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m, order=5,
                               command_derivatives=2)
    P, R = fast.series(x_A, control, resolved.wind_W, rates)
    P_generic, R_generic = camera_series(x_A, control, resolved.wind_W, resolved.aircraft_constants,
                                         resolved.aircraft_camera_lever_arm_m, 5, rates)
    for k in range(len(P)):
        np.testing.assert_allclose(P[k], P_generic[k].astype(float), atol=1e-11 * np.abs(P[k]).max())
    held, _ = fast.series(x_A, control, resolved.wind_W)
    np.testing.assert_allclose(held[:5], P[:5], rtol=1e-13, atol=1e-13 * np.abs(P[:5]).max())
    assert np.abs(held[5:] - P[5:]).max() > 1e-3 * np.abs(P[5:]).max()


def test_without_a_lever_arm_the_target_is_the_camera():
    resolved = resolve(load_scenario(LOOP))
    fast = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m, order=5)
    P, R = fast.series(resolved.aircraft_initial_state, resolved.pilot_input_at(0.0), resolved.wind_W)
    derivatives, kappa, bound = lever_arm_target(P, R, np.zeros(3), G, 1.0)
    np.testing.assert_array_equal(derivatives, P[:5])
    assert kappa == 0.0 and bound == 0.0


def test_the_targets_rows_are_its_time_derivatives():
    """Along the loop (inputs constant from 3 s on), fourth-order central differences of ``p_M*`` and its
    first three derivatives over 1 ms give the next rows, to 1e-6 of their scale."""
    resolved = resolve(load_scenario(LOOP, overrides=FEEDFORWARD))
    h = 1e-3
    times = 4.0 + h * np.arange(-2, 3)
    states = fly_aircraft(resolved, times, accuracy=1e-13)
    rows = np.array([_target_at(resolved, states[:, k])[0] for k in range(len(times))])  # (5 times, 5 rows, 3)
    differences = (rows[0] - 8 * rows[1] + 8 * rows[3] - rows[4]) / (12 * h)
    for k in range(4):
        scale = np.abs(rows[2][k + 1]).max()
        np.testing.assert_allclose(differences[k], rows[2][k + 1], atol=1e-6 * scale + 1e-9)


def test_the_multicopter_starts_on_the_target():
    resolved = resolve(load_scenario(LOOP, overrides=FEEDFORWARD))
    target_derivatives, kappa, bound = _target_at(resolved, resolved.aircraft_initial_state)
    np.testing.assert_allclose(resolved.start.multicopter[POSITION], target_derivatives[0], atol=1e-12)
    assert 0.0 <= kappa < 1.0 and np.isfinite(bound)


def test_the_stable_inversion_is_the_linearised_pendulums_solution():
    """A pivot 0.15 m below the centre of mass, hovering under a small sideways acceleration ``A sin ωt``:
    linearised, ``c_x − (l/g) c̈_x = −(l/g) f_x`` with the particular solution ``c_x = K sin ωt``, ``K =
    −(l/g) A/(1 + l ω²/g)``, and the ends' layers decaying at ``√(g/l)`` (8.1 s⁻¹). Away from the ends the
    solution and its interpolant's first two derivatives match it to 1e-9 m (the neglected terms are
    ``O(A³)`` and ``O((h ω)²)``)."""
    l, A, omega = 0.15, 0.01, 3.0
    times = np.linspace(0.0, 4.0, 1601)
    acceleration = np.stack([A * np.sin(omega * times), np.zeros_like(times), np.zeros_like(times)], axis=1)
    d2 = np.tile([0.0, 1.0, 0.0], (len(times), 1))
    preview = solve_lever_arm_preview(times, acceleration, d2, [0.0, 0.0, -l], G, 1.0)
    K = -(l / G) * A / (1.0 + l * omega ** 2 / G)
    for t in np.linspace(1.5, 2.5, 11):
        c = preview.derivatives(t)
        assert abs(c[0][0] - K * np.sin(omega * t)) <= 1e-9
        assert abs(c[1][0] - K * omega * np.cos(omega * t)) <= 1e-9
        assert abs(c[2][0] + K * omega ** 2 * np.sin(omega * t)) <= 1e-8
    assert preview.residual_m <= 1e-12


def test_the_stable_inversion_refuses_a_vanishing_specific_force():
    times = np.linspace(0.0, 1.0, 101)
    free_fall = np.tile([0.0, 0.0, -G], (len(times), 1))
    with pytest.raises(LeverArmPreviewError, match="vanishing specific force"):
        solve_lever_arm_preview(times, free_fall, np.tile([0.0, 1.0, 0.0], (len(times), 1)), LEVER, G, 1.0)


def test_the_multicopter_starts_on_the_stable_inversion():
    """The default compensation: the start is the preview's target, ``p_AC − c(0)``."""
    resolved = with_lever_arm_preview(resolve(load_scenario(LOOP, overrides=OFFSET_PIVOT)))
    assert resolved.lever_arm_compensation == "preview" and resolved.lever_arm_preview is not None
    camera = FastCameraReference(resolved.aircraft_constants, resolved.aircraft_camera_lever_arm_m)(
        resolved.aircraft_initial_state, resolved.pilot_input_at(0.0), resolved.wind_W)
    np.testing.assert_allclose(resolved.start.multicopter[POSITION],
                               camera[REF_POSITION] - resolved.lever_arm_preview.derivatives(0.0)[0], atol=1e-12)


@pytest.mark.slow
def test_the_stable_inversion_makes_the_loop_exact_with_the_pivot_off_the_centre_of_mass():
    """``t_G = [0.1, 0, −0.15]`` m, the default compensation, the loop's first 8 s (its top included): the
    camera error stays at the integrator's level (≤ 1e-6 m, ≤ 1e-6°; ~2e-7 m measured, as with
    ``t_G = 0``) and within the residual the preview reports, plus the integrator's allowance."""
    metrics = simulate(load_scenario(LOOP, overrides=[*OFFSET_PIVOT, "duration_s: 8.0"])).metrics
    assert metrics["lever_arm_compensation"] == "preview"
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-6
    assert metrics["lever_arm_error_within_bound"] is True


@pytest.mark.slow
def test_the_feedforward_through_the_loop_stays_within_its_bound():
    """``t_G = [0.1, 0, −0.15]`` m, the causal feedforward, through the loop's first 8 s (its top included):
    the camera error stays within the reported bound at every sample, below 1e-2 m where κ ≤ 0.3, and below
    the current-attitude law's error."""
    result = simulate(load_scenario(LOOP, overrides=[*FEEDFORWARD, "duration_s: 8.0"]))
    metrics, log = result.metrics, result.log
    assert metrics["lever_arm_error_within_bound"] is True
    assert metrics["lever_arm_kappa_max"] < 1.0
    error = log.camera_position_error_m()
    kappa, bound = log["lever_arm_error"][LEVER_ARM_KAPPA], log["lever_arm_error"][LEVER_ARM_BOUND]
    assert np.all(error <= bound + 1e-6)
    assert np.all(error[kappa <= 0.3] <= 1e-2)
    old = simulate(load_scenario(LOOP, overrides=[*OFFSET_PIVOT, "duration_s: 8.0", "multicopter: "
                                                                 "{lever_arm_compensation: current_attitude}"])).metrics
    assert metrics["camera_position_error_max_m"] < old["camera_position_error_max_m"]


def test_a_kappa_beyond_the_limit_stops_the_run_by_name():
    """The feedforward stops where κ reaches the limit; the preview, whose grid would end there, before it
    starts, naming κ all the same."""
    overrides = [*FEEDFORWARD, "limits: {max_lever_arm_kappa: 0.001}", "duration_s: 2.0"]
    with pytest.raises(SimulationStopped, match=r"^infeasible: lever arm κ reached .* limits.max_lever_arm_kappa"):
        simulate(load_scenario(LOOP, overrides=overrides))
    overrides = [*OFFSET_PIVOT, "limits: {max_lever_arm_kappa: 0.001}", "duration_s: 2.0"]
    with pytest.raises(SimulationStopped, match=r"^infeasible: lever arm κ reaches .* limits.max_lever_arm_kappa"):
        simulate(load_scenario(LOOP, overrides=overrides))


def test_fast_mode_refuses_the_position_targets_by_name():
    with pytest.raises(ParameterError, match=r"'multicopter.lever_arm_compensation: preview' \(the default"):
        check_supported(resolve(load_scenario(LOOP, overrides=[*OFFSET_PIVOT, "simulation_mode: fast"])))
    with pytest.raises(ParameterError, match="'multicopter.lever_arm_compensation: feedforward' runs in python"):
        check_supported(resolve(load_scenario(LOOP, overrides=[*FEEDFORWARD, "simulation_mode: fast"])))
    assert check_supported(resolve(load_scenario(LOOP, overrides=[
        *OFFSET_PIVOT, "simulation_mode: fast", "multicopter: {lever_arm_compensation: current_attitude}"]))).name == "fast"
    with pytest.raises(ParameterError, match="'multicopter.lever_arm_compensation' must be one of"):
        load_scenario(LOOP, overrides=["multicopter: {lever_arm_compensation: magic}"])


def test_a_camera_offset_from_the_pivot_is_compensated_exactly():
    """``t_C`` in camera axes, no lever arm: the first 4 s of the loop stay within 1e-6 m and 1e-5° (κ = 0)."""
    metrics = simulate(load_scenario(LOOP, overrides=["multicopter: {camera_offset_in_camera_m: [0.05, 0.02, -0.03]}",
                                                      "duration_s: 4.0"])).metrics
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["camera_attitude_error_max_deg"] <= 1e-5
    assert metrics["lever_arm_kappa_max"] == 0.0


@pytest.mark.slow
def test_the_three_axis_gimbal_with_both_offsets_is_exact():
    """The three-axis gimbal with ``t_G`` and ``t_C`` through the first 6 s of the loop, the default
    compensation: at the integrator's level (≤ 1e-6 m), and within the reported residual."""
    metrics = simulate(load_scenario(LOOP, overrides=[
        f"multicopter: {{camera_lever_arm_m: {LEVER}, camera_offset_in_camera_m: [0.05, 0.02, -0.03], "
        "gimbal: three_axis}", "duration_s: 6.0"])).metrics
    assert metrics["lever_arm_error_within_bound"] is True
    assert metrics["camera_position_error_max_m"] <= 1e-6


@pytest.mark.slow
def test_a_refinement_pass_contracts_the_error_where_the_flight_is_smooth():
    """One fixed-point pass through the loop: after the start's transient (from 1 s on) the camera error
    falls more than tenfold (about by κ ≈ 1e-3 there), and stays within its own bound."""
    runs = {passes: simulate(load_scenario(LOOP, overrides=[
        f"multicopter: {{camera_lever_arm_m: {LEVER}, lever_arm_compensation: feedforward, "
        f"lever_arm_refinement_passes: {passes}}}", "duration_s: 3.0"]))
        for passes in (0, 1)}
    errors = {passes: run.log.camera_position_error_m()[run.log.t >= 1.0].max() for passes, run in runs.items()}
    assert errors[1] < 0.1 * errors[0]
    assert runs[1].metrics["lever_arm_error_within_bound"] is True


def test_the_refinement_passes_are_checked_by_name():
    with pytest.raises(ParameterError, match="'multicopter.lever_arm_refinement_passes' must be an integer from 0"):
        load_scenario(LOOP, overrides=["multicopter: {lever_arm_refinement_passes: 5}"])


def test_a_run_past_the_previews_end_stops_by_name():
    assert preview_stop(2.0, 2.3, "the gimbal's lock") is None
    assert preview_stop(2.4, 2.3, "") is None  # a preview that covers the run never stops it
    assert preview_stop(2.4, 2.3, "the gimbal's lock").startswith("singular: lever arm preview ends at 2.3000 s")


@pytest.mark.slow
def test_the_preview_stops_short_of_the_two_axis_gimbals_lock():
    """The knife edge with the two-axis gimbal and ``t_G``: the preview ends just before the lock on the
    ``t_G = 0`` body's path (2.33 s, ``docs/manoeuvres.md``), and the run stops there by name with its log,
    its camera error at the integrator's level until κ nears 1."""
    scenario = load_scenario(SCENARIOS / "manoeuvres" / "knife_edge.yaml", overrides=OFFSET_PIVOT)
    resolved = with_lever_arm_preview(resolve(scenario))
    preview = resolved.lever_arm_preview
    assert preview.end_reason.startswith(("the gimbal's lock", "κ ≥ 1")) and 2.2 < preview.times[-1] < 2.34
    with pytest.raises(SimulationStopped, match=r"^(infeasible: lever arm κ|singular: )") as stopped:
        simulate(resolved)
    log = stopped.value.result.log
    kappa = log["lever_arm_error"][LEVER_ARM_KAPPA]
    assert np.all(log.camera_position_error_m()[kappa <= 0.3] <= 1e-5)
