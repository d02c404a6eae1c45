"""The reachable library (``scenarios/reachable/``): each scenario passes ``fwemu check`` on the Alta X with at
least 10 % of every limit's span to spare, the aircraft flies the manoeuvre it names, and the emulation on
the rotors without lag is exact to 1e-6 m and within the vehicle's envelope at every step."""

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.layouts import FW_POSITION, FW_QUATERNION, FW_VELOCITY
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.check import check_report
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

REACHABLE = SCENARIOS / "reachable"
LIBRARY = ["level_flight", "coordinated_turn", "climbing_turn", "aileron_roll"]
REQUIRED_MARGIN = 0.10
"""The library's bar: every limit at least this fraction of its span inside (``relative_margin``)."""
NO_LAG = ["multicopter: {motor_time_constant_s: 0.0}"]


def test_the_library_is_what_the_folder_holds():
    assert sorted(p.stem for p in REACHABLE.glob("*.yaml")) == sorted(LIBRARY)


@pytest.mark.parametrize("name", LIBRARY)
def test_fwemu_check_passes_each_with_ten_percent_of_every_limit_to_spare(name):
    """The check at the log's 10 ms for the roll, and every 50 ms for the steady flights, whose requirements are
    constant (``docs/envelope.md`` has each at 10 ms)."""
    sampled = [] if name == "aileron_roll" else ["log_period_s: 0.05"]
    resolved = resolve(load_scenario(REACHABLE / f"{name}.yaml", overrides=sampled))
    assert resolved.multicopter.drag_model == "rotor_and_body" and resolved.scenario.multicopter.actuation == "rotors"
    assert resolved.multicopter.rotors.motor_time_constant_s == 0.05  # the vehicle file's lag, as shipped
    report = check_report(resolved)
    assert report["feasible"], report
    margins = {e["limit"]: e["relative_margin"] for e in report["limits"]}
    assert min(margins.values()) >= REQUIRED_MARGIN, margins
    assert report["unchecked"] == ["tilt"]


def _bank_deg(states: np.ndarray) -> np.ndarray:
    R = rotation_matrix_from_quaternion(states[FW_QUATERNION])
    return np.degrees(np.unwrap(np.arctan2(R[2, 1], R[2, 2])))


def test_the_aircraft_flies_each_manoeuvre():
    """Flown alone: level flight keeps 18 m/s and its height (1e-6); the turns hold their banks (±30°, to 1e-6°)
    at 18 m/s, the climbing one rising at 18 sin 5° m/s; the roll accumulates 360° ± 10° of bank."""
    t = np.arange(0.0, 8.0, 0.05)
    states = {name: fly_aircraft(resolve(load_scenario(REACHABLE / f"{name}.yaml")), t) for name in LIBRARY}
    level = states["level_flight"]
    np.testing.assert_allclose(np.linalg.norm(level[FW_VELOCITY], axis=0), 18.002056, atol=1e-6)
    np.testing.assert_allclose(level[FW_POSITION][2], 100.0, atol=1e-6)
    np.testing.assert_allclose(_bank_deg(states["coordinated_turn"]), 30.0, atol=1e-6)
    climbing = states["climbing_turn"]
    np.testing.assert_allclose(_bank_deg(climbing), -30.0, atol=1e-6)
    np.testing.assert_allclose(np.diff(climbing[FW_POSITION][2]) / 0.05, 18.0 * np.sin(np.radians(5.0)), rtol=1e-6)
    assert abs(_bank_deg(states["aileron_roll"])[-1] - 360.0) <= 10.0


@pytest.mark.parametrize("name, duration_s", [("level_flight", 3.0), ("coordinated_turn", 3.0),
                                              ("climbing_turn", 3.0), ("aileron_roll", None)])
def test_on_the_rotors_without_lag_the_emulation_is_exact_and_within_the_envelope(name, duration_s):
    """Python mode, drag and rotors on, no lag: the camera position error stays within 1e-6 m and the attitude
    error within 1e-4° (the roll's 1.3e-5° is RK3's at 5 ms), at every step within the Alta X's limits. The roll is flown whole; the steady flights
    for 3 s (docs/envelope.md's table has each whole, and with the 50 ms lag)."""
    overrides = NO_LAG + ([] if duration_s is None else [f"duration_s: {duration_s}"])
    result = simulate(load_scenario(REACHABLE / f"{name}.yaml", overrides=overrides))
    m = result.metrics
    assert m["camera_position_error_max_m"] <= 1e-6 and m["camera_attitude_error_max_deg"] <= 1e-4
    assert m["envelope"]["within"], m["envelope"]["verdict"]
