"""The figures of a run, checked through their matplotlib objects (axes, labels, lines, legends)."""

import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

from conftest import LOOP, SCENARIOS
from fwemu_drake.layouts import (
    COMPENSATOR_THRUST,
    FW_POSITION,
    GIMBAL_CAMERA_ROLL,
    GIMBAL_PITCH,
    GIMBAL_ROLL,
    LEVER_ARM_BOUND,
    REF_POSITION,
)
from fwemu_drake.run.outputs import trajectory_columns, trajectory_table
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.viz.plotting import (
    CAMERA,
    EULER_REGULAR_PITCH_DEG,
    FIGURE_FILES,
    FRAME_AXES,
    plot_errors,
    plot_tracking,
    run_figures,
)



@pytest.fixture(scope="module")
def short_loop():
    return simulate(load_scenario(LOOP, overrides=["duration_s: 1.5", "simulation_mode: fast",
                                                   "multicopter: {initial_position_offset_m: [0.2, 0.0, 0.1]}"]))


@pytest.fixture(scope="module")
def figures(short_loop):
    made = run_figures(short_loop.log, short_loop.resolved.multicopter)
    yield made
    for figure in made.values():
        plt.close(figure)


def _legend_names_the_lines(ax, entries: int) -> None:
    """The panel has a legend of ``entries`` non-empty entries, each the label of one of its lines (the words
    are the figure's to choose; what is drawn is checked against the log)."""
    texts = [text.get_text() for text in ax.get_legend().get_texts()]
    labels = {line.get_label() for line in ax.lines}
    assert len(texts) == entries and all(texts) and set(texts) <= labels, texts


def test_a_run_makes_the_four_figures_and_the_rotors_figure_only_with_rotors(figures):
    assert tuple(figures) == tuple(name for name in FIGURE_FILES if name != "rotors.png")


def test_trajectory_figure_shows_both_paths_and_camera_frames(figures, short_loop):
    (ax,) = figures["trajectory_3d.png"].axes
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    _legend_names_the_lines(ax, 3)  # the two paths and one entry for the frames
    # The frames' axes share no colour with the vehicles' paths.
    frame_colours = {line.get_color() for line in ax.lines[2:-1]}
    assert frame_colours == set(FRAME_AXES)
    assert not frame_colours & {ax.lines[0].get_color(), ax.lines[1].get_color(), CAMERA}
    frames = len(range(0, len(short_loop.log.t), 100))  # one frame a second at 100 Hz
    assert len(ax.lines) == 2 + 3 * frames + 1
    aircraft = ax.lines[0].get_data_3d()
    np.testing.assert_allclose(aircraft[0], short_loop.log["aircraft_state"][FW_POSITION][0], rtol=1e-12)


def test_tracking_figure_shows_positions_and_camera_axes_with_a_legend_on_every_panel(figures, short_loop):
    axes = figures["tracking.png"].axes
    assert [ax.get_ylabel() for ax in axes] == ["x (m)", "y (m)", "z (m)",
                                                *(f"c1 (optical axis) · {c}_W" for c in "xyz"),
                                                *(f"c2 · {c}_W" for c in "xyz")]
    assert [len(ax.lines) for ax in axes] == [3] * 3 + [2] * 6
    assert [ax.get_xlabel() for ax in axes[6:]] == ["time (s)"] * 3
    for ax in axes:
        _legend_names_the_lines(ax, len(ax.lines))
    np.testing.assert_allclose(axes[0].lines[0].get_ydata(), short_loop.log["reference"][REF_POSITION][0], rtol=1e-12)
    # The optical axis is the first column of R_WA: unit length, continuous through the loop's vertical.
    c1 = np.array([ax.lines[0].get_ydata() for ax in axes[3:6]])
    np.testing.assert_allclose(np.linalg.norm(c1, axis=0), 1.0, rtol=1e-12)


def test_euler_view_is_blanked_where_it_is_singular():
    """Through the loop's vertical flight Z-Y-X roll and yaw flip by 180°: the Euler view leaves out the
    samples beyond 80° of pitch instead of drawing the flips."""
    loop = simulate(load_scenario(LOOP, overrides=["duration_s: 6.0", "simulation_mode: fast"]))
    figure = plot_tracking(loop.log, attitude="euler")
    roll, pitch, yaw = figure.axes[3:6]
    assert [ax.get_ylabel() for ax in (roll, pitch, yaw)] == ["roll (deg)", "pitch (deg; FLU: nose up < 0)",
                                                               "yaw (deg)"]
    pitches = pitch.lines[0].get_ydata()
    assert np.isnan(pitches).any() and np.nanmax(np.abs(pitches)) <= EULER_REGULAR_PITCH_DEG
    assert np.nanmax(np.abs(np.diff(roll.lines[0].get_ydata()))) < 30.0  # no 180° jumps where drawn
    plt.close(figure)


def test_a_stopped_runs_figures_say_when_and_why():
    with pytest.raises(SimulationStopped) as info:
        simulate(load_scenario(SCENARIOS / "manoeuvres" / "zero_g_pushover.yaml", overrides=["simulation_mode: fast"]))
    result = info.value.result
    made = run_figures(result.log, result.resolved.multicopter, result.stop)
    for name, figure in made.items():
        title = (figure.axes[0].get_title() if name == "trajectory_3d.png" else figure.get_suptitle())
        assert "STOPPED at t = 1.850 s: infeasible: multicopter body rate" in title, name
        if name != "trajectory_3d.png":  # a vertical line at the stop on every time axis
            assert all(any(np.all(np.asarray(line.get_xdata(), dtype=float) == info.value.time_s) for line in ax.lines)
                       for ax in figure.axes), name
        plt.close(figure)


def test_error_figure_plots_the_logged_errors_on_log_scales(figures, short_loop):
    position, attitude = figures["errors.png"].axes
    assert position.get_yscale() == attitude.get_yscale() == "log"
    assert position.get_ylabel() == "|p_MC − p_AC| (m)" and attitude.get_ylabel() == "∠(R_WCᵀ R_WA) (deg)"
    np.testing.assert_allclose(position.lines[0].get_ydata()[0], np.hypot(0.2, 0.1), rtol=1e-9)
    np.testing.assert_allclose(position.lines[0].get_ydata(), np.maximum(short_loop.log.camera_position_error_m(),
                                                                         1e-16), rtol=1e-12)


def test_actuation_figure_shows_limits_and_the_gimbal(figures, short_loop):
    thrust, torque, angles, rates = figures["actuation.png"].axes
    assert thrust.get_ylabel() == "thrust (N)"
    max_thrust = short_loop.resolved.multicopter.max_thrust_N()
    params, log = short_loop.resolved.multicopter, short_loop.log
    _legend_names_the_lines(thrust, 3)  # the thrust, its published maximum and the weight
    np.testing.assert_allclose(thrust.lines[0].get_ydata(), log["compensator_state"][COMPENSATOR_THRUST], rtol=1e-12)
    assert thrust.lines[1].get_ydata()[0] == pytest.approx(max_thrust)
    assert thrust.lines[2].get_ydata()[0] == pytest.approx(params.mass_kg * params.gravity_m_s2)
    _legend_names_the_lines(torque, 3)
    np.testing.assert_allclose([line.get_ydata() for line in torque.lines], log["torque"], rtol=1e-12)
    _legend_names_the_lines(angles, 3)  # roll, pitch and one entry for the singularity's two lines
    np.testing.assert_allclose(angles.lines[0].get_ydata(), np.degrees(log["multicopter_state"][GIMBAL_ROLL]),
                               rtol=1e-12)
    np.testing.assert_allclose(angles.lines[1].get_ydata(), np.degrees(log["multicopter_state"][GIMBAL_PITCH]),
                               rtol=1e-12)
    assert [angles.lines[k].get_ydata()[0] for k in (2, 3)] == [90, -90]
    _legend_names_the_lines(rates, 2)
    np.testing.assert_allclose([line.get_ydata() for line in rates.lines], np.degrees(log["gimbal_rate"]), rtol=1e-12)


def test_the_three_axis_gimbal_and_the_lever_arm_bound_are_drawn():
    """A short three-axis run with a lever arm: the camera roll and its rate in the actuation figure, the
    lever arm's error bound beside the position error, and both in trajectory.csv's columns."""
    result = simulate(load_scenario(LOOP, overrides=["duration_s: 0.5", "multicopter: {gimbal: three_axis, "
                                                     "camera_lever_arm_m: [0.1, 0.0, -0.15]}"]))
    made = run_figures(result.log, result.resolved.multicopter)
    _, _, angles, rates = made["actuation.png"].axes
    _legend_names_the_lines(angles, 4)  # the three joints and the singularity
    np.testing.assert_allclose(angles.lines[2].get_ydata(),
                               np.degrees(result.log["multicopter_state"][GIMBAL_CAMERA_ROLL]), rtol=1e-12)
    _legend_names_the_lines(rates, 3)
    np.testing.assert_allclose([line.get_ydata() for line in rates.lines], np.degrees(result.log["gimbal_rate"]),
                               rtol=1e-12)
    position = made["errors.png"].axes[0]
    _legend_names_the_lines(position, 2)  # the error and the lever arm's bound
    np.testing.assert_allclose(position.lines[1].get_ydata(),
                               np.maximum(result.log["lever_arm_error"][LEVER_ARM_BOUND], 1e-16), rtol=1e-12)
    for figure in made.values():
        plt.close(figure)
    columns = trajectory_columns("three_axis", True)
    table = trajectory_table(result.log, gimbal="three_axis")
    assert table.shape[1] == len(columns) and columns[-2:] == ["lever_arm_kappa", "lever_arm_error_bound_m"]
    np.testing.assert_allclose(table[:, columns.index("camera_roll")], result.log["multicopter_state"][GIMBAL_CAMERA_ROLL],
                               rtol=1e-12, atol=1e-15)


def test_plot_functions_draw_into_given_axes(short_loop):
    figure, axes = plt.subplots(2, 1)
    assert plot_errors(short_loop.log, axes) is figure
    assert len(axes[0].lines) == 1 and len(axes[1].lines) == 1
    plt.close(figure)


def test_importing_the_package_selects_no_backend():
    """No ``matplotlib.use`` at import time: a user's notebook keeps its backend."""
    code = ("import matplotlib; before = matplotlib.rcParams['backend']; import fwemu_drake, fwemu_drake.viz.plotting,"
            " fwemu_drake.run.simulate; print(before == matplotlib.rcParams['backend'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={"MPLBACKEND": "svg",
                                                                                            "PATH": ""})
    assert out.stdout.strip() == "True", out.stderr
