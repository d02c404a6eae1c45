"""The pilot's sticks (``run.sticks``): a gamepad's axes in the transmitters' modes, the sticks' command about
the trim with the aircraft's signs, and Meshcat's sliders as a live pilot, springs and all."""

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.layouts import FW_QUATERNION
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.live import fly
from fwemu_drake.run.sticks import (
    PITCH,
    ROLL,
    THROTTLE,
    YAW,
    MeshcatSticks,
    StickAuthority,
    gamepad_sticks,
    stick_command,
)
from fwemu_drake.scenario import load_scenario, resolve
from pydrake.geometry import Meshcat

TRIM = np.array([400.0, 0.01, -0.05, 0.002])
AUTHORITY = StickAuthority(thrust_N=1000.0, aileron_rad=0.3, elevator_rad=0.2, rudder_rad=0.1)


def test_a_gamepad_flies_mode_2_and_mode_1_with_a_dead_zone():
    """Mode 2: the left stick's y (up is −1) is the throttle, its x the yaw; the right stick's x the roll and
    its y the pitch (forward, up, is +1). Mode 1 swaps throttle and pitch. Within the dead zone an axis is 0,
    beyond it the travel is stretched: 0.5 reads (0.5 − 0.05)/0.95."""
    axes = [0.5, -1.0, 0.03, 0.8]  # left x, left y (full up), right x (inside the dead zone), right y (back)
    stretched = (0.8 - 0.05) / 0.95
    np.testing.assert_allclose(gamepad_sticks(axes, mode=2), [1.0, 0.0, -stretched, (0.5 - 0.05) / 0.95])
    np.testing.assert_allclose(gamepad_sticks(axes, mode=1), [(1.0 - stretched) / 2.0, 0.0, 1.0,
                                                              (0.5 - 0.05) / 0.95])
    np.testing.assert_allclose(gamepad_sticks([0.0, 0.0, 0.0, 0.0]), [0.5, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="mode"):
        gamepad_sticks(axes, mode=3)


def test_the_sticks_command_the_aircraft_about_its_trim_with_its_signs():
    """Half throttle is the trim's thrust, none is 0, full the authority's; roll right is a positive aileron,
    the stick forward a positive elevator (the nose down), yaw right a negative rudder (the nose right)."""
    centred = stick_command(np.array([0.5, 0.0, 0.0, 0.0]), TRIM, AUTHORITY)
    np.testing.assert_allclose(centred, TRIM)
    assert stick_command(np.array([0.0, 0, 0, 0]), TRIM, AUTHORITY)[THROTTLE] == 0.0
    assert stick_command(np.array([1.0, 0, 0, 0]), TRIM, AUTHORITY)[THROTTLE] == pytest.approx(1000.0)
    full = stick_command(np.array([0.75, 1.0, 1.0, 1.0]), TRIM, AUTHORITY)
    np.testing.assert_allclose(full, [700.0, 0.31, 0.15, 0.002 - 0.1])


def test_the_sliders_spring_back_and_the_throttle_stays():
    """A pilot who moves the roll slider to 0.5 and the throttle to 0.8, then lets go: the first read takes
    both, and after 2 s of 50 Hz reads the roll is back at the centre while the throttle stays."""
    meshcat = Meshcat()
    sticks = MeshcatSticks(meshcat, TRIM, AUTHORITY)
    np.testing.assert_allclose(sticks.sticks(0.0), [0.5, 0.0, 0.0, 0.0])
    meshcat.SetSliderValue("roll", 0.5)
    meshcat.SetSliderValue("throttle", 0.8)
    first = sticks.sticks(0.02)
    assert first[ROLL] == 0.5 and first[THROTTLE] == 0.8
    for k in range(2, 102):
        last = sticks.sticks(0.02 * k)
    assert last[ROLL] == 0.0 and last[THROTTLE] == 0.8 and meshcat.GetSliderValue("roll") == 0.0
    assert last[PITCH] == last[YAW] == 0.0


def test_a_slider_moved_in_flight_rolls_the_aircraft_right():
    """Flown by the sliders, the aircraft holds its trim until the roll slider is moved right at 0.5 s (as
    the right arrow key moves it), whose spring then brings it back; by 1 s it banks right, the right wing
    down (measured 1.3°), and the camera stays exact."""
    scenario = load_scenario(SCENARIOS / "level_flight.yaml", overrides=["duration_s: 1.0",
                                                                         "aircraft: {actuators: true}"])
    resolved = resolve(scenario)
    meshcat = Meshcat()
    trim = resolved.pilot_input_at(0.0)
    sticks = MeshcatSticks(meshcat, trim, StickAuthority(thrust_N=2.0 * trim[THROTTLE]))

    def pilot(t: float, x_A: np.ndarray) -> np.ndarray:
        if abs(t - 0.5) < 1e-9:
            meshcat.SetSliderValue("roll", 0.3)
        return sticks(t, x_A)

    flown = fly(scenario, pilot)
    commands = np.array([command for _, command in flown.reads])
    np.testing.assert_allclose(commands[:24], np.tile(trim, (24, 1)))
    assert commands[24][ROLL] == pytest.approx(trim[ROLL] + 0.3 * 0.3) and commands[-1][ROLL] < commands[24][ROLL]
    R = rotation_matrix_from_quaternion(flown.result.log["aircraft_state"][FW_QUATERNION, -1])
    assert np.arctan2(R[2, 1], R[2, 2]) > np.radians(1.0)
    assert flown.result.metrics["camera_position_error_max_m"] < 1e-8
