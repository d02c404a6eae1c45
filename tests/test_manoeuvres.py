"""The manoeuvre library (``scenarios/manoeuvres``): the aircraft really flies each manoeuvre (its pass
criterion below), and both modes emulate it within the library's bars, or stop by name where a
manoeuvre is beyond the multicopter."""

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.layouts import FW_QUATERNION
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.results import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

MANOEUVRES = SCENARIOS / "manoeuvres"
LIBRARY = ["aileron_roll"]
"""The manoeuvres the multicopter emulates to the library's bars."""


def bank_deg(aircraft_states: np.ndarray) -> np.ndarray:
    """The aircraft's bank (deg, right wing down positive), unwrapped in time: the angle of the body's z
    axis about its x axis from the vertical plane, ``atan2(R_WA[2, 1], R_WA[2, 2])``."""
    R = rotation_matrix_from_quaternion(aircraft_states[FW_QUATERNION])
    return np.degrees(np.unwrap(np.arctan2(R[2, 1], R[2, 2])))


PASS_CRITERIA = {
    "aileron_roll": lambda log: abs(bank_deg(log["aircraft_state"])[-1] - 360.0) <= 10.0,
}
"""What each manoeuvre must do, on the logged aircraft: an aileron roll accumulates 360° ± 10° of bank."""


@pytest.fixture(scope="module", params=LIBRARY)
def fast_run(request):
    return simulate(load_scenario(MANOEUVRES / f"{request.param}.yaml", overrides=["simulation_mode: fast"]))


def _check_library_bars(result):
    metrics, limits = result.metrics, result.scenario.limits
    assert metrics["status"] == "completed"
    assert metrics["camera_position_error_max_m"] <= 1e-3
    assert metrics["camera_attitude_error_max_deg"] <= 1e-2
    assert metrics["thrust_to_weight_min"] >= 0.3
    assert metrics["multicopter_body_rate_max_deg_s"] <= limits.max_body_rate_deg_s <= 360.0


def test_the_aircraft_flies_the_manoeuvre(fast_run):
    assert PASS_CRITERIA[fast_run.scenario.name](fast_run.log)


def test_fast_mode_emulates_the_manoeuvre_within_the_library_bars(fast_run):
    _check_library_bars(fast_run)


@pytest.mark.slow
@pytest.mark.parametrize("name", LIBRARY)
def test_python_mode_emulates_the_manoeuvre_within_the_library_bars(name):
    result = simulate(load_scenario(MANOEUVRES / f"{name}.yaml"))
    _check_library_bars(result)
    assert PASS_CRITERIA[name](result.log)


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_a_pushover_to_zero_g_stops_at_the_body_rate_limit(mode):
    """Where the specific force passes through zero the thrust axis must turn arbitrarily fast: the stress
    scenario stops by name at the stated body rate, before the thrust-to-weight limit, in both modes at
    the same step (1.85 s), with what it logged."""
    with pytest.raises(SimulationStopped) as info:
        simulate(load_scenario(MANOEUVRES / "zero_g_pushover.yaml", overrides=[f"simulation_mode: {mode}"]))
    stop = info.value
    assert str(stop).startswith("infeasible: multicopter body rate reached")
    assert stop.time_s == pytest.approx(1.85, abs=0.005 + 1e-9)
    metrics = stop.result.metrics
    assert metrics["camera_position_error_max_m"] <= 1e-6
    assert metrics["thrust_to_weight_min"] > stop.result.scenario.limits.min_thrust_to_weight
    assert stop.result.log.t[-1] <= stop.time_s + 1e-12
