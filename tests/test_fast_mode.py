"""Fast mode: same trajectory as python mode, exact Hermite machinery, fast extractor = generic."""

import math
from pathlib import Path

import numpy as np
import pytest

from fwemu_drake.fast import _hermite_matrix
from fwemu_drake.reference import FastCameraReference, camera_reference
from fwemu_drake.scenario import load_scenario
from fwemu_drake.simulation import simulate

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"


def _assert_signals_agree(python, fast, names, relative: float = 1e-5) -> None:
    """Each logged signal of the two runs agrees to ``relative`` of its largest magnitude."""
    for name in names:
        assert np.abs(python.log[name] - fast.log[name]).max() < relative * np.abs(python.log[name]).max(), name


def test_fast_extractor_equals_the_generic_jets(edge540):
    """Both float paths (one point on Python floats, and the vectorised series of the knots) equal the
    generic jets through the plant's own model, to rounding."""
    rng = np.random.default_rng(12)
    lever = np.array([1.0, 0.0, 0.3])
    fast = FastCameraReference(edge540, lever)
    for _ in range(20):
        q = rng.normal(size=4)
        x = np.concatenate([rng.normal(size=3) * 50, q / np.linalg.norm(q), [40 + 30 * rng.random(), 4 * rng.normal(),
                            4 * rng.normal()], rng.normal(size=3)])
        u = np.array([2000 * rng.random(), 0.1 * rng.normal(), 0.1 * rng.normal(), 0.1 * rng.normal()])
        wind = 3 * rng.normal(size=3)
        generic = camera_reference(x, u, wind, edge540, lever)
        np.testing.assert_allclose(fast(x, u, wind), generic, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast.taylor_data(x, u, wind)[0], generic, rtol=1e-12, atol=1e-12)


def test_fast_extractor_expands_many_points_as_it_expands_each(edge540):
    """Fast mode's knots go through one batched expansion (samples in columns): every result equals the
    single-point one to rounding."""
    rng = np.random.default_rng(5)
    fast = FastCameraReference(edge540, np.array([1.0, 0.0, 0.3]))
    q = rng.normal(size=(4, 6))
    x = np.concatenate([rng.normal(size=(3, 6)) * 50, q, 40 + 30 * rng.random((1, 6)), rng.normal(size=(5, 6))])
    u = np.vstack([2000 * rng.random(6), 0.1 * rng.normal(size=(3, 6))])
    wind = 3 * rng.normal(size=3)
    batched = fast.taylor_data(x, u, wind)
    for b in range(6):
        for many, one in zip(batched, fast.taylor_data(x[:, b], u[:, b], wind)):
            np.testing.assert_allclose(many[..., b], one, rtol=1e-13, atol=1e-12)


def test_hermite_segment_reproduces_a_polynomial_of_degree_nine():
    """Values and derivatives up to the fourth inside the segment, to 1e-8 relative (the solve is
    done in scaled time; what is left is the rounding of the h⁻⁹-scaled top coefficients)."""
    h = 0.1
    coefficients = np.arange(1.0, 11.0)  # P(s) = Σ c_j s^j
    at_zero = coefficients[:5]
    at_h = np.array([sum(math.comb(j, k) * coefficients[j] * h ** (j - k) for j in range(k, 10)) for k in range(5)])
    fitted = _hermite_matrix(h) @ np.concatenate([at_zero, at_h])
    for s in np.linspace(0.0, h, 7):
        for k in range(5):
            def derivative(c):
                return sum(math.perm(j, k) * c[j] * s ** (j - k) for j in range(k, 10))
            assert derivative(fitted) == pytest.approx(derivative(coefficients), rel=1e-8)


def test_hermite_segments_evaluate_as_drakes_piecewise_polynomial():
    """numpy's evaluation of the segments (values and derivatives, many times at once) against Drake's
    ``PiecewisePolynomial`` of the same coefficients and against their Bézier curves, to rounding (1e-12
    relative); on a break, the segment after it, or with ``from_left`` the one before it."""
    from fwemu_drake.fast import HermiteSegments

    rng = np.random.default_rng(3)
    segments = HermiteSegments(np.array([0.0, 0.2, 0.35, 0.6]), rng.normal(size=(3, 2, 8)))
    drake = segments.polynomial()
    t = np.concatenate([np.linspace(0.0, 0.6, 37), [0.2, 0.35]])
    for derivative in range(4):
        expected = drake.derivative(derivative).vector_values(t) if derivative else drake.vector_values(t)
        np.testing.assert_allclose(segments.values(t, derivative), expected, rtol=1e-12, atol=1e-12)
    # The Bézier form the fast loop's source holds: the same values (Bernstein control points of the same
    # polynomials), the segment after a break on it as well.
    from pydrake.trajectories import CompositeTrajectory

    bezier = CompositeTrajectory(segments.bezier_curves())
    np.testing.assert_allclose(np.column_stack([bezier.value(ti)[:, 0] for ti in t]), segments.values(t),
                               rtol=1e-12, atol=1e-12)
    c = segments.coefficients[0]  # the first segment at its end, from the left
    np.testing.assert_allclose(segments.values(0.2, 0, from_left=True)[:, 0], c @ 0.2 ** np.arange(8), rtol=1e-14)
    np.testing.assert_allclose(segments.values(0.2)[:, 0], segments.coefficients[1][:, 0], rtol=1e-14)


def test_law_reference_folds_the_position_rows_into_the_feedforward():
    """``law_reference``: its first three rows are p⁗ + Σ_k k_k p⁽ᵏ⁾ of the reference's position rows
    with each axis's own gains, the other 18 rows the reference's attitude rows, to rounding."""
    from fwemu_drake.dfl_controller import ControllerGains, _coefficients
    from fwemu_drake.fast import HermiteSegments, law_reference

    rng = np.random.default_rng(4)
    knots = np.array([0.0, 0.2, 0.4])
    position = HermiteSegments(knots, rng.normal(size=(2, 3, 10)))
    attitude = HermiteSegments(knots, rng.normal(size=(2, 18, 8)))
    values = HermiteSegments.stack([position, *(position.derivative(k) for k in range(1, 5)), attitude])
    gains = ControllerGains(position_x_poles=[-6, -7, -8, -9], position_y_poles=[-5, -6, -7, -8])
    k = _coefficients(gains).position
    folded = law_reference(values, gains)
    assert folded.row_degrees() == (9, 9, 9) + (7,) * 18
    t = np.linspace(0.0, 0.4, 9)
    rows = values.values(t)
    expected = rows[12:15] + sum(k[i][:, None] * rows[3 * i: 3 * i + 3] for i in range(4))
    np.testing.assert_allclose(folded.values(t)[0:3], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(folded.values(t)[3:], rows[15:], rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(folded.polynomial().vector_values(t), folded.values(t), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("integrator, step_s, tolerance_m", [
    ("runge_kutta5", 0.01, 1e-8),  # both modes integrate exactly the same maths: agreement to 1e-8 m
    ("runge_kutta3", 0.005, 1e-6),  # the loop's setting: the gap is RK3's own error (2.1e-7 m after 0.5 s)
])
def test_both_modes_produce_the_same_trajectory_on_a_short_run(integrator, step_s, tolerance_m):
    """0.5 s of the loop in both modes, the same fixed step. Fast mode integrates the aircraft alone by RK5 at
    1e-8 and python mode with the scenario's integrator, so the gap is the scenario integrator's error; every
    logged signal has the same layout."""
    overrides = ["duration_s: 0.5", f"simulator_config: {{integration_scheme: {integrator}, "
                 f"use_error_control: false, max_step_size: {step_s}}}"]
    python = simulate(load_scenario(LOOP, overrides=overrides))
    fast = simulate(load_scenario(LOOP, overrides=overrides + ["simulation_mode: fast"]))
    assert fast.metrics["simulation_mode"] == "fast" and python.metrics["simulation_mode"] == "python"
    np.testing.assert_array_equal(python.log.t, fast.log.t)
    for name, values in python.log.signals.items():
        assert fast.log[name].shape == values.shape, name
    gap = np.abs(python.log["camera_pose"][0:3] - fast.log["camera_pose"][0:3]).max()
    assert gap < tolerance_m
    np.testing.assert_allclose(fast.log["multicopter_state"], python.log["multicopter_state"], atol=100 * tolerance_m)
    if integrator == "runge_kutta5":
        # The controller's signals: fast mode logs v from its compiled law and computes û and Δ_n from the
        # log after the run; python mode's controller outputs all three. They read the reference's snap, whose
        # Hermite error (~1e-6 relative) is what is left (T̈ ~ 700 N/s² differs by ~3e-4, τ by ~2e-6 N·m).
        for name in ("decoupling_matrix", "commanded_v", "torque", "thrust_second_derivative", "gimbal_rate"):
            np.testing.assert_allclose(fast.log[name], python.log[name], rtol=1e-5, atol=1e-5, err_msg=name)
    assert set(fast.metrics) >= set(python.metrics) - {"reference_build_time_s"}


def test_modes_agree_with_a_gimbal_lever_arm_per_axis_gains_wind_and_an_offset():
    """Fast mode folds the position reference into the feedforward its gains take of it, and leaves
    the lever-arm terms to the multicopter's state: with t_G ≠ 0, different poles per axis, wind and an
    initial offset, both modes (RK5) still agree to 1e-8 m, and the controller's signals to 1e-5
    relative of their size (T̈ reaches 7.8e3 N/s²)."""
    overrides = ["duration_s: 1.0", "simulator_config: {integration_scheme: runge_kutta5, use_error_control: false, "
                 "max_step_size: 0.01}",
                 "multicopter: {camera_lever_arm_m: [0.1, -0.05, 0.2], initial_position_offset_m: [0.3, -0.2, 0.1]}",
                 "controller: {position_x_poles: [-6, -7, -8, -9], position_y_poles: [-5, -6, -7, -8], "
                 "position_z_poles: [-8, -8, -10, -10], heading_poles: [-15, -25]}",
                 "aircraft: {wind_velocity_m_s: [2.0, -1.0, 0.5]}"]
    python = simulate(load_scenario(LOOP, overrides=overrides))
    fast = simulate(load_scenario(LOOP, overrides=overrides + ["simulation_mode: fast"]))
    assert np.abs(python.log["camera_pose"][0:3] - fast.log["camera_pose"][0:3]).max() < 1e-8
    _assert_signals_agree(python, fast, ("commanded_v", "torque", "thrust_second_derivative", "gimbal_rate",
                                         "decoupling_matrix", "reference"))


def test_fast_diagram_compiles_the_blocks_into_named_systems_started_on_the_reference():
    """The reference source, the controller's law and the extended multicopter, whose state is
    ``[x_M, χ]``: at t = 0 python mode's multicopter and compensator states (the start on the reference
    from the aircraft's polynomial instead of its state: the same to rounding)."""
    from fwemu_drake.diagram import build_emulation_diagram, set_initial_conditions
    from fwemu_drake.fast import EXTENDED_STATE_SIZE, fast_simulator

    simulator, emulation = fast_simulator(load_scenario(LOOP, overrides=["simulation_mode: fast"]))
    names = {system.get_name() for system in emulation.diagram.GetSystems()}
    assert {"reference", "controller", "multicopter"} <= names
    python = build_emulation_diagram(load_scenario(LOOP))
    context = python.diagram.CreateDefaultContext()
    set_initial_conditions(python, context)
    expected = np.concatenate([
        system.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        for system in (python.multicopter, python.compensator)])
    extended = emulation.multicopter.GetMyContextFromRoot(simulator.get_context()).get_continuous_state_vector()
    assert extended.size() == EXTENDED_STATE_SIZE
    np.testing.assert_allclose(extended.CopyToVector(), expected, rtol=1e-12, atol=1e-9)


def test_fast_mode_stops_at_the_aircraft_airspeed_singularity():
    """A loop flown without thrust stalls: the reference build stops with the named reason, as python mode does."""
    from fwemu_drake.simulation import SimulationStopped

    scenario = load_scenario(LOOP, overrides=["simulation_mode: fast",
                                              "pilot: [{time_s: 0.0, elevator_rad: -0.25, thrust_N: 0.0}]"])
    with pytest.raises(SimulationStopped, match=r"singular: aircraft airspeed fell to .* m/s") as info:
        simulate(scenario)
    assert 6.0 < info.value.time_s < 7.0


@pytest.fixture
def flight_in_short_stretches(monkeypatch):
    """The overlapped run made deterministic: the multicopter is shown the flight's knots three at a time,
    once the whole flight is in (so no thread timing decides the stretches); returns the stretches' ends."""
    from fwemu_drake.fast import AircraftFlight, _extend_reference

    ends = []
    flown_beyond = AircraftFlight.knots_flown_beyond

    def three_at_a_time(self, count):
        total, _ = flown_beyond(self, len(self.planned_knots))  # waits for the whole flight
        shown = min(total, count + 3)
        return shown, shown == total

    def extend(emulation, polynomials):
        ends.append(float(polynomials.knot_times[-1]))
        _extend_reference(emulation, polynomials)

    monkeypatch.setattr(AircraftFlight, "knots_flown_beyond", three_at_a_time)
    monkeypatch.setattr("fwemu_drake.fast._extend_reference", extend)
    return ends


def test_the_reference_built_while_the_multicopter_runs_gives_what_a_prebuilt_one_gives(flight_in_short_stretches):
    """``simulate`` flies the aircraft on a thread while the multicopter runs, stretch by stretch, through the
    knots flown so far: the same steps, the same trajectory to rounding (1e-9 m; a stretch's Hermite solve
    rounds differently from the whole run's, ~1e-8 relative in the snap, which T̈ and τ read: signals to
    1e-5 relative), and the same stops — at a stall in a later stretch, at t = 0 — as when the polynomials
    are built first."""
    from fwemu_drake.fast import build_reference_polynomials, simulate_fast
    from fwemu_drake.simulation import SimulationStopped

    scenario = load_scenario(LOOP, overrides=["simulation_mode: fast", "duration_s: 3.0"])
    overlapped = simulate(scenario)
    assert flight_in_short_stretches == pytest.approx([0.4, 1.0, 1.6, 2.2, 2.8, 3.0])  # knots every 0.2 s
    polynomials = build_reference_polynomials(scenario)
    prebuilt = simulate_fast(scenario, polynomials=polynomials)
    np.testing.assert_array_equal(overlapped.log.t, prebuilt.log.t)
    assert overlapped.metrics["integrator_steps"] == prebuilt.metrics["integrator_steps"]
    assert np.abs(overlapped.log["camera_pose"][0:3] - prebuilt.log["camera_pose"][0:3]).max() < 1e-9
    _assert_signals_agree(prebuilt, overlapped, prebuilt.log.signals, relative=1e-5)
    for overrides in (["pilot: [{time_s: 0.0, elevator_rad: -0.25, thrust_N: 0.0}]"],  # stalls at ~6.6 s
                      ["duration_s: 2.0", "limits: {min_airspeed_m_s: 52.6}"]):  # 52.5 m/s at t = 0
        stopping = load_scenario(LOOP, overrides=["simulation_mode: fast", *overrides])
        with pytest.raises(SimulationStopped) as overlapped_stop:
            simulate(stopping)
        with pytest.raises(SimulationStopped) as prebuilt_stop:
            build_reference_polynomials(stopping)
        assert str(overlapped_stop.value) == str(prebuilt_stop.value)
        assert overlapped_stop.value.time_s == prebuilt_stop.value.time_s


def test_stretches_end_only_where_the_integration_stops_anyway():
    """A fixed step of 3 ms and a 30 ms log period share no grid with knots every 0.2 s but at every 0.6 s;
    an error-controlled integrator gets stretch ends at the pilot's steps and the end only."""
    from fwemu_drake.fast import _stretch_ends

    knots = np.round(np.arange(0.0, 2.01, 0.2), 12)
    fixed = load_scenario(LOOP, overrides=["duration_s: 2.0", "log_period_s: 0.03", "simulator_config: "
                                           "{integration_scheme: runge_kutta3, use_error_control: false, "
                                           "max_step_size: 0.003}"])
    np.testing.assert_array_equal(knots[_stretch_ends(fixed, knots, np.array([0.0, 1.4]))],
                                  [0.0, 0.6, 1.2, 1.4, 1.8, 2.0])
    adaptive = load_scenario(LOOP, overrides=["duration_s: 2.0", "simulator_config: {integration_scheme: "
                                              "runge_kutta3, use_error_control: true, accuracy: 1.0e-6}"])
    np.testing.assert_array_equal(knots[_stretch_ends(adaptive, knots, np.array([0.0, 1.4]))], [0.0, 1.4, 2.0])


def test_knots_fall_on_every_pilot_step_and_the_end():
    """Each Hermite segment has one constant input: steps off the 0.1 s grid become knots."""
    from fwemu_drake.fast import knot_times

    scenario = load_scenario(LOOP, overrides=["duration_s: 1.0"])
    knots = knot_times(scenario, np.array([0.0, 0.23, 0.5, 1.0 + 1e-9]), 0.1)
    # 0.2 is dropped: 0.03 s from the step at 0.23 (short segments amplify integration error in the snap).
    np.testing.assert_allclose(knots, [0.0, 0.1, 0.23, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0], atol=1e-12)


def test_a_pilot_step_between_knots_keeps_the_modes_together():
    """A second elevator step at 0.23 s (on the 10 ms grid, off the 0.1 s knots): with RK5 in both modes
    the camera trajectories agree to 1e-7 m, which needs the knot at the step and the segment's own input
    at both of its ends (a step inside a segment would put the Hermite snap off by orders of magnitude)."""
    overrides = ["duration_s: 1.0", "simulator_config: {integration_scheme: runge_kutta5, use_error_control: false, "
                 "max_step_size: 0.01}",
                 "pilot: [{time_s: 0.0, elevator_rad: -0.25, thrust_N: 2000.0}, {time_s: 0.23, elevator_rad: -0.1}]"]
    python = simulate(load_scenario(LOOP, overrides=overrides))
    fast = simulate(load_scenario(LOOP, overrides=overrides + ["simulation_mode: fast"]))
    np.testing.assert_array_equal(python.log["aircraft_control"], fast.log["aircraft_control"])
    assert np.abs(python.log["camera_pose"][0:3] - fast.log["camera_pose"][0:3]).max() < 1e-7
    # The sample on the step holds, in both modes, what the integrator used up to it (the piece before).
    _assert_signals_agree(python, fast, ("reference", "commanded_v", "torque", "thrust_second_derivative"))


@pytest.mark.parametrize("first_run_s", [1.0, 0.4])  # to the end, or stopped inside a piece
def test_restart_fast_run_equals_a_fresh_simulator(first_run_s):
    """A sweep reuses one simulator: restarting it with another offset gives what a new one gives, bit for
    bit, with pilot steps during the run (the source's pieces) and after a first run stopped anywhere."""
    from fwemu_drake.fast import advance_fast, fast_simulator, restart_fast_run

    def scenario(offset):
        return load_scenario(LOOP, overrides=[
            "simulation_mode: fast", "duration_s: 1.0", f"multicopter: {{initial_position_offset_m: {offset}}}",
            "pilot: [{time_s: 0.0, elevator_rad: -0.25, thrust_N: 2000.0}, {time_s: 0.23, elevator_rad: -0.1}, "
            "{time_s: 0.57, elevator_rad: -0.2}]"])

    simulator, emulation = fast_simulator(scenario([0.3, -0.2, 0.1]))
    advance_fast(simulator, emulation, first_run_s)
    restart_fast_run(simulator, emulation, scenario([0.0, 0.0, 0.0]))
    advance_fast(simulator, emulation, 1.0)
    fresh, fresh_emulation = fast_simulator(scenario([0.0, 0.0, 0.0]))
    advance_fast(fresh, fresh_emulation, 1.0)
    np.testing.assert_array_equal(simulator.get_context().get_continuous_state_vector().CopyToVector(),
                                  fresh.get_context().get_continuous_state_vector().CopyToVector())
    log = emulation.logger.FindLog(simulator.get_context())
    assert log.num_samples() == 101  # the first run's log is gone
    np.testing.assert_array_equal(log.data(), fresh_emulation.logger.FindLog(fresh.get_context()).data())


def test_fast_mode_stops_where_python_mode_stops():
    """The loop at trim thrust: fast mode checks its log after the run and reports the reason and time that
    python mode's per-step monitor reports for this run (the message pinned here, as measured in python
    mode; SPEC §6: the thrust passes near zero at the top)."""
    from fwemu_drake.simulation import SimulationStopped

    scenario = load_scenario(LOOP, overrides=["simulation_mode: fast", "pilot: [{time_s: 0.0, elevator_rad: -0.25}]"])
    with pytest.raises(SimulationStopped, match=r"singular: thrust fell to 2\.047 N .* at t = 10\.1200 s") as info:
        simulate(scenario)
    result = info.value.result
    assert result.log.t[-1] == pytest.approx(10.12) and result.metrics["simulated_time_s"] == pytest.approx(10.12)
    assert np.isfinite(result.log["camera_pose"]).all()
