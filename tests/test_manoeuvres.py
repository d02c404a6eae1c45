"""The manoeuvre library (``scenarios/manoeuvres``): the aircraft really flies each manoeuvre (its pass
criterion below), and both modes emulate it within the library's bars, or stop by name where a
manoeuvre is beyond the multicopter."""

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.layouts import (
    FW_ANGULAR_VELOCITY,
    FW_POSITION,
    FW_QUATERNION,
    FW_VELOCITY,
    GIMBAL_ROLL,
    REF_QUATERNION,
    ref_position_derivative,
)
from fwemu_drake.models.aerodynamics import air_data
from fwemu_drake.models.fixed_wing import (
    fixed_wing_constants,
    fixed_wing_state_derivative,
    trim_level_flight,
    trim_steady_turn,
)
from fwemu_drake.models.params import DATA_DIR, load_fixed_wing_params
from fwemu_drake.numerics.rotation import rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.check import check_report
from fwemu_drake.run.log import SimulationStopped
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario, resolve

MANOEUVRES = SCENARIOS / "manoeuvres"
REF_ACCELERATION = ref_position_derivative(2)
LIBRARY = ["aileron_roll", "level_turn", "climbing_turn", "immelmann", "split_s", "barrel_roll", "cuban_eight"]
"""The manoeuvres the multicopter emulates to the library's bars."""
PYTHON_MODE_SAMPLE = ["aileron_roll", "split_s", "barrel_roll"]
"""The manoeuvres also run in python mode here: a roll, an inverted half loop and both at once. Fast mode runs
every one (it compiles the same model; tests/test_fast_mode.py holds the two modes together), and
``benchmarks/manoeuvre_table.py`` runs all of them in both modes."""


def _longest_true_s(mask: np.ndarray, t: np.ndarray) -> float:
    """The longest stretch (s) of consecutive samples where ``mask`` holds."""
    best, start = 0.0, None
    for k, ok in enumerate(mask):
        if ok and start is None:
            start = t[k]
        if ok:
            best = max(best, t[k] - start)
        else:
            start = None
    return best


def heading_deg(aircraft_states: np.ndarray) -> np.ndarray:
    """The direction of the aircraft's horizontal velocity (deg, counterclockwise from +x), unwrapped."""
    R = rotation_matrix_from_quaternion(aircraft_states[FW_QUATERNION])
    v_W = np.einsum("ijk,jk->ik", R, aircraft_states[FW_VELOCITY])
    return np.degrees(np.unwrap(np.arctan2(v_W[1], v_W[0])))


def level_turn_flown(log) -> bool:
    """Bank 45–60° held for at least 15 s, the altitude within ±10 m of the entry's throughout."""
    x, t = log["aircraft_state"], log.t
    return (_longest_true_s((bank_deg(x) >= 45.0) & (bank_deg(x) <= 60.0), t) >= 15.0
            and np.abs(x[FW_POSITION][2] - x[FW_POSITION][2][0]).max() <= 10.0)


def climbing_turn_flown(log) -> bool:
    """After the roll-in (t ≥ 4 s) the bank stays within 30–60°; the heading turns right by at least 90°
    and the aircraft climbs at least 100 m."""
    x, t = log["aircraft_state"], log.t
    bank = bank_deg(x)[t >= 4.0]
    return (bank.min() >= 30.0 and bank.max() <= 60.0 and heading_deg(x)[-1] - heading_deg(x)[0] <= -90.0
            and x[FW_POSITION][2][-1] - x[FW_POSITION][2][0] >= 100.0)


def heading_reversed(x: np.ndarray) -> bool:
    """The heading at the end is the entry's reversed, within ±20°."""
    change = (heading_deg(x)[-1] - heading_deg(x)[0]) % 360.0
    return abs(change - 180.0) <= 20.0


def was_inverted(x: np.ndarray) -> bool:
    """At some sample the aircraft's body z pointed down (within 25° of the vertical)."""
    return bool((rotation_matrix_from_quaternion(x[FW_QUATERNION])[2, 2] < -0.9).any())


def immelmann_flown(log) -> bool:
    """Heading reversed (180° ± 20°), inverted at the top, ending higher than it entered."""
    x = log["aircraft_state"]
    return heading_reversed(x) and was_inverted(x) and x[FW_POSITION][2][-1] > x[FW_POSITION][2][0]


def split_s_flown(log) -> bool:
    """Heading reversed (180° ± 20°), inverted before the pull-through, ending at least 100 m lower."""
    x = log["aircraft_state"]
    return heading_reversed(x) and was_inverted(x) and x[FW_POSITION][2][-1] < x[FW_POSITION][2][0] - 100.0


def barrel_roll_flown(log) -> bool:
    """Roll 360° ± 20° with the nose at least 30° up on the way and inverted over the top; ends within
    30° of the entry heading and 50 m of its altitude."""
    x = log["aircraft_state"]
    R = rotation_matrix_from_quaternion(x[FW_QUATERNION])
    nose_up = np.degrees(np.arcsin(np.clip(R[2, 0], -1.0, 1.0)))
    change = (heading_deg(x)[-1] - heading_deg(x)[0] + 180.0) % 360.0 - 180.0
    return (abs(bank_deg(x)[-1] - 360.0) <= 20.0 and nose_up.max() >= 30.0 and was_inverted(x)
            and abs(change) <= 30.0 and abs(x[FW_POSITION][2][-1] - x[FW_POSITION][2][0]) <= 50.0)


def cuban_eight_flown(log) -> bool:
    """Two loops, each over the top inverted and followed by a half roll back to upright; at the bottom of
    each pull-out after a half roll (upright, the nose coming up through the horizon) the heading is the
    reverse of that loop's entry heading within ±15°."""
    x, t = log["aircraft_state"], log.t
    R = rotation_matrix_from_quaternion(x[FW_QUATERNION])
    nose, up = R[2, 0], R[2, 2]
    tops = [k for k in range(1, len(t)) if up[k] < -0.5 and nose[k - 1] > 0.0 >= nose[k]]
    bottoms = [k for k in range(1, len(t)) if up[k] > 0.5 and nose[k - 1] < 0.0 <= nose[k] and tops and k > tops[0]]
    if len(tops) < 2 or len(bottoms) < 2 or not tops[0] < bottoms[0] < tops[1] < bottoms[1]:
        return False
    heading = heading_deg(x)
    entries = [heading[0], heading[bottoms[0]]]
    return all(abs((heading[b] - entry) % 360.0 - 180.0) <= 15.0 for b, entry in zip(bottoms[:2], entries))


def bank_deg(aircraft_states: np.ndarray) -> np.ndarray:
    """The aircraft's bank (deg, right wing down positive), unwrapped in time: the angle of the body's z
    axis about its x axis from the vertical plane, ``atan2(R_WA[2, 1], R_WA[2, 2])``."""
    R = rotation_matrix_from_quaternion(aircraft_states[FW_QUATERNION])
    return np.degrees(np.unwrap(np.arctan2(R[2, 1], R[2, 2])))


PASS_CRITERIA = {
    "aileron_roll": lambda log: abs(bank_deg(log["aircraft_state"])[-1] - 360.0) <= 10.0,
    "level_turn": level_turn_flown,
    "climbing_turn": climbing_turn_flown,
    "immelmann": immelmann_flown,
    "split_s": split_s_flown,
    "barrel_roll": barrel_roll_flown,
    "cuban_eight": cuban_eight_flown,
}
"""What each manoeuvre must do, on the logged aircraft: an aileron roll accumulates 360° ± 10° of bank;
the turns as their functions say."""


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
@pytest.mark.parametrize("name", PYTHON_MODE_SAMPLE)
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


@pytest.mark.parametrize("name, bank_deg_, climb_deg", [("level_turn", 50.0, 0.0), ("climbing_turn", 45.0, 10.0),
                                                        ("aerosonde_level_turn", 30.0, 0.0)])
def test_the_turns_fly_their_steady_turns_trim(name, bank_deg_, climb_deg):
    """The turn files' inputs are trim_steady_turn's at their entry speed (to the 10 digits written)."""
    resolved = resolve(load_scenario(MANOEUVRES / f"{name}.yaml"))
    turn = trim_steady_turn(resolved.aircraft, resolved.trim.speed_m_s, np.radians(bank_deg_), np.radians(climb_deg))
    np.testing.assert_allclose(resolved.pilot.value_at(resolved.scenario.duration_s), turn.control, rtol=1e-8)


def test_a_steady_turn_trim_is_steady(edge540):
    """At the solved turn the body accelerations vanish, the body rates are a turn about world z, the
    flight path climbs at the given angle; with no bank it is the level trim."""
    constants = fixed_wing_constants(edge540, actuators=False)
    for bank, climb in ((np.radians(50.0), 0.0), (np.radians(-30.0), np.radians(8.0))):
        turn = trim_steady_turn(edge540, 60.0, bank, climb)
        xdot = fixed_wing_state_derivative(turn.state, turn.control, np.zeros(3), constants)
        np.testing.assert_allclose(xdot[FW_VELOCITY], 0.0, atol=1e-9)
        np.testing.assert_allclose(xdot[FW_ANGULAR_VELOCITY], 0.0, atol=1e-9)
        R = rotation_matrix_from_quaternion(turn.state[FW_QUATERNION])
        np.testing.assert_allclose(R @ turn.state[FW_ANGULAR_VELOCITY], [0.0, 0.0, turn.turn_rate_rad_s], atol=1e-12)
        assert (R @ turn.state[FW_VELOCITY])[2] == pytest.approx(60.0 * np.sin(climb), abs=1e-9)
        assert np.sign(turn.turn_rate_rad_s) == -np.sign(bank)  # right wing down turns right (clockwise)
    level = trim_steady_turn(edge540, 60.0, 0.0)
    np.testing.assert_allclose(level.control, trim_level_flight(edge540, speed_m_s=60.0).control, rtol=1e-9)


def test_a_flying_wings_steady_turn_holds_the_rudder_at_zero_and_solves_the_sideslip():
    """The Skywalker X8 has no rudder (every δr coefficient 0): its turn trim keeps δr = 0 and solves β in its
    place, and the body accelerations still vanish there; it is the level trim at no bank."""
    x8 = load_fixed_wing_params(DATA_DIR / "skywalker_x8.yaml")
    constants = fixed_wing_constants(x8, actuators=False)
    turn = trim_steady_turn(x8, 18.0, np.radians(30.0), np.radians(5.0))
    xdot = fixed_wing_state_derivative(turn.state, turn.control, np.zeros(3), constants)
    np.testing.assert_allclose(xdot[FW_VELOCITY], 0.0, atol=1e-9)
    np.testing.assert_allclose(xdot[FW_ANGULAR_VELOCITY], 0.0, atol=1e-9)
    assert turn.control[3] == 0.0 and abs(turn.sideslip_rad) > np.radians(1.0)
    assert np.degrees(air_data(turn.state[FW_VELOCITY])[2]) == pytest.approx(np.degrees(turn.sideslip_rad), abs=1e-9)
    level = trim_steady_turn(x8, 18.0, 0.0)
    assert level.sideslip_rad == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(level.control, trim_level_flight(x8, speed_m_s=18.0).control, rtol=1e-9, atol=1e-12)


def test_the_aircraft_flies_the_knife_edge_pass():
    """Flown alone: the bank stays within 90° ± 10° for at least 3 s."""
    resolved = resolve(load_scenario(MANOEUVRES / "knife_edge.yaml"))
    t = np.arange(0.0, resolved.scenario.duration_s, 0.02)
    bank = bank_deg(fly_aircraft(resolved, t, accuracy=1e-9))
    assert _longest_true_s(np.abs(bank - 90.0) <= 10.0, t) >= 3.0


@pytest.mark.parametrize("mode", ["python", "fast"])
def test_the_two_axis_gimbal_cannot_fly_the_knife_edge_and_says_so(mode):
    """With the specific force along the wing axis the gimbal roll φ_G = asin(c2·f̂) reaches the
    singularity: the run stops there by name, with the camera errors still within the library's bars."""
    with pytest.raises(SimulationStopped) as info:
        simulate(load_scenario(MANOEUVRES / "knife_edge.yaml", overrides=[f"simulation_mode: {mode}"]))
    stop = info.value
    assert str(stop).startswith("singular: gimbal roll reached 88.")
    assert 2.0 < stop.time_s < 2.5
    assert stop.result.metrics["camera_position_error_max_m"] <= 1e-3
    assert stop.result.metrics["camera_attitude_error_max_deg"] <= 1e-2


THREE_AXIS_MARGIN_DEG = 45.0
"""The stated minimum margin of the three-axis gimbal's roll to its lock over the library (90° − |φ_G|)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", ["knife_edge", "aileron_roll", "level_turn"])
def test_the_three_axis_gimbal_flies_the_knife_edge_and_the_library(name):
    """With the camera roll joint the knife edge, which the two-axis gimbal cannot fly, and a sample of the
    library (a roll and a turn) complete within the library's bars, the gimbal roll at least 45° from its lock.
    ``benchmarks/capability_table.py`` flies every manoeuvre with it (docs/manoeuvres.md)."""
    result = simulate(load_scenario(MANOEUVRES / f"{name}.yaml", overrides=["multicopter: {gimbal: three_axis}"]))
    _check_library_bars(result)
    assert result.metrics["gimbal_lock_margin_min_deg"] >= THREE_AXIS_MARGIN_DEG


def test_the_gimbal_roll_is_fixed_by_the_wing_axis_and_the_specific_force(fast_run):
    """With t_G = 0 the thrust axis b3 is along the camera's specific force f = p̈_AC − g, and the
    gimbal camera's wing axis is c2 = R_WM Rx(φ_G) Ry(θ_G) e2 = R_WM (0, cos φ_G, sin φ_G), so
    sin φ_G = c2·b3 = c2·f̂: bank is no limit, specific force along the wing axis is. Holds to the
    tracking's accuracy (1e-3°) along every manoeuvre."""
    reference, x = fast_run.log["reference"], fast_run.log["multicopter_state"]
    f = reference[REF_ACCELERATION] - np.array([0.0, 0.0, -fast_run.resolved.multicopter.gravity_m_s2])[:, None]
    c2 = rotation_matrix_from_quaternion(reference[REF_QUATERNION])[:, 1, :]
    predicted = np.arcsin(np.einsum("ik,ik->k", c2, f) / np.linalg.norm(f, axis=0))
    assert np.degrees(np.abs(predicted - x[GIMBAL_ROLL])).max() <= 1e-3


def test_the_aerosonde_turn_is_flown_and_within_the_alta_x_envelope():
    """Flown alone: after the roll-in (t ≥ 3 s) the bank stays within 30–40°, the heading turns right by more than
    150° and the aircraft sinks less than 15 m; the emulation asks nothing beyond the Alta X's limits (the
    check's verdict, at every sample of the flight), with a margin of 5 % or more on its speed."""
    resolved = resolve(load_scenario(MANOEUVRES / "aerosonde_level_turn.yaml"))
    t = np.arange(0.0, resolved.scenario.duration_s, 0.02)
    x = fly_aircraft(resolved, t, accuracy=1e-9)
    bank = bank_deg(x)[t >= 3.0]
    assert 30.0 <= bank.min() and bank.max() <= 40.0
    assert heading_deg(x)[-1] - heading_deg(x)[0] < -150.0
    assert x[FW_POSITION][2][0] - x[FW_POSITION][2].min() < 15.0
    report = check_report(resolved)
    assert report["feasible"], report
    speed = next(entry for entry in report["limits"] if entry["limit"] == "speed")
    assert speed["margin"] >= 0.05 * speed["upper"]
