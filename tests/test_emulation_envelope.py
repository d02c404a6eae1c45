"""The emulation envelope (``fwemu envelope``): its boundary is ``fwemu check``'s verdict on steady turns, its
numbers are derived ones, and its command refuses bad input by name."""

import copy
import json
import math

import numpy as np
import pytest

from conftest import SCENARIOS
from fwemu_drake.cli import main
from fwemu_drake.models.fixed_wing import trim_steady_turn
from fwemu_drake.run.check import check_report
from fwemu_drake.run.envelope import (
    envelope_scenario,
    envelope_scenario_data,
    level_turn_rate_load_factor,
    turn_boundary,
    turn_margins,
)
from fwemu_drake.run.feasibility import level_flight_thrust_N
from fwemu_drake.run.folders import RUN_MARKER
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError

AGREEMENT_SPEEDS = np.arange(10.0, 30.0, 1.0)
"""The 20 speeds (m/s) at which the calm-air boundary is checked against ``fwemu check``."""
BANK_STEP_DEG = 0.05
"""How far either side of a boundary bank the check is asked (deg): well above the bisection's 3e-4°."""


@pytest.fixture(scope="module")
def envelope():
    return envelope_scenario()


def _check_of_turn(speed_m_s: float, bank_deg: float, wind_m_s: tuple = (0.0, 0.0, 0.0), duration_s: float = 0.2,
                   shear_exponent: float = 0.0):
    """``fwemu check``'s report on the envelope's aircraft and vehicle started in this steady turn (at 200 m),
    in this wind (at 10 m, sheared with this exponent)."""
    data = copy.deepcopy(envelope_scenario_data(duration_s=duration_s))
    data["log_period_s"] = 0.05
    data["aircraft"]["steady_turn"] = {"speed_m_s": speed_m_s, "bank_deg": bank_deg}
    data["multicopter"] |= {"wind_velocity_m_s": list(wind_m_s), "wind_shear_exponent": shear_exponent}
    return check_report(resolve(load_scenario(data=json.dumps(data))))


def _check_margins(report: dict) -> dict:
    return {entry["limit"]: entry["relative_margin"] for entry in report["limits"]}


def test_the_envelope_boundary_is_fwemu_checks_verdict_at_20_speeds(envelope):
    """At each of 20 speeds, the calm-air boundary turn's margins are ``fwemu check``'s on a scenario started in
    that turn, limit by limit, to 1e-6 of each span (the aircraft flies it for 0.2 s, steady to its integration
    error). Where a vehicle limit bounds the turn, the check passes 0.05° of bank inside it and fails 0.05°
    beyond it on that limit; where the aircraft's lift bounds it, the check (which knows the vehicle only) passes
    beyond it too."""
    bound_by_vehicle = 0
    for speed in AGREEMENT_SPEEDS:
        boundary = turn_boundary(envelope, float(speed))
        assert boundary["bank_deg"] is not None and not boundary["capped"], boundary
        at = _check_margins(_check_of_turn(float(speed), boundary["bank_deg"]))
        for limit, margin in at.items():
            assert margin == pytest.approx(boundary["relative_margins"][limit], abs=1e-6), (speed, limit)
        inside = _check_of_turn(float(speed), boundary["bank_deg"] - BANK_STEP_DEG)
        beyond = _check_of_turn(float(speed), boundary["bank_deg"] + BANK_STEP_DEG)
        assert inside["feasible"], (speed, boundary)
        if boundary["binding"] == "aircraft_lift":
            assert beyond["feasible"] and boundary["relative_margins"]["aircraft_lift"] < 1e-3
            continue
        bound_by_vehicle += 1
        assert not beyond["feasible"]
        crossed = {e["limit"] for e in beyond["limits"] if e["first_violation_s"] is not None}
        assert boundary["binding"] in crossed, (speed, crossed)
    assert bound_by_vehicle >= 10  # the rotors bound the X8's turns from 18 m/s on


def test_a_steady_level_turns_body_rate_is_its_turn_rate(envelope):
    """With the camera at the centre of mass, the body turns with the camera's heading: the required body rate
    is the trim's ``|Ω|`` (to 1e-9 deg/s), and the figure's body-rate line is where ``g √(n² − 1)/V`` reaches the
    limit (220 deg/s)."""
    for speed, bank in ((12.0, 30.0), (20.0, 60.0)):
        turn = trim_steady_turn(envelope.aircraft, speed, math.radians(bank))
        required = turn_margins(envelope, speed, bank).required["body_rate"]
        assert required == pytest.approx(math.degrees(abs(turn.turn_rate_rad_s)), abs=1e-9)
    n = level_turn_rate_load_factor(envelope, np.array([10.0, 20.0]))
    g = envelope.multicopter.gravity_m_s2
    np.testing.assert_allclose(np.degrees(g * np.sqrt(n**2 - 1.0) / np.array([10.0, 20.0])), 220.0, rtol=1e-12)


@pytest.mark.parametrize("shear_exponent", [0.0, 0.2])
def test_the_check_flies_a_headwind_at_the_airspeed_through_it(shear_exponent):
    """``fwemu check`` with the multicopter's steady wind: straight and level at 18 m/s and 200 m into a headwind
    of 6 m/s at 10 m, sheared as ``(z/10 m)^α``, asks the thrust of level flight at ``18 + 6 · 20^α`` m/s through
    the air (:func:`level_flight_thrust_N`, to 1e-9 relative)."""
    report = _check_of_turn(18.0, 0.0, wind_m_s=(-6.0, 0.0, 0.0), shear_exponent=shear_exponent)
    ratio = next(e for e in report["limits"] if e["limit"] == "thrust_to_weight")
    params = envelope_scenario().multicopter
    airspeed = 18.0 + 6.0 * 20.0**shear_exponent
    expected = level_flight_thrust_N(params, airspeed) / (params.mass_kg * params.gravity_m_s2)
    assert ratio["required_min"] == pytest.approx(expected, rel=1e-9)
    assert ratio["required_max"] == pytest.approx(expected, rel=1e-9)


def test_wind_shrinks_the_envelope_and_a_full_turn_in_wind_checks_within_it(envelope):
    """A 5 m/s wind lowers the boundary at 24 m/s. A scenario flying one whole turn at that boundary's bank in a
    5 m/s wind passes ``fwemu check`` only as far as the envelope's 8 headings allow: its thrust margin, taken
    over every heading, is at most the envelope's and within 0.02 of it."""
    calm, windy = turn_boundary(envelope, 24.0), turn_boundary(envelope, 24.0, 5.0)
    assert windy["load_factor"] < calm["load_factor"] - 0.3
    turn = trim_steady_turn(envelope.aircraft, 24.0, math.radians(windy["bank_deg"]))
    one_turn_s = 2.0 * math.pi / abs(turn.turn_rate_rad_s)
    checked = _check_margins(_check_of_turn(24.0, windy["bank_deg"], (5.0, 0.0, 0.0), one_turn_s))["rotor_thrust"]
    enveloped = windy["relative_margins"]["rotor_thrust"]
    assert enveloped - 0.02 <= checked <= enveloped + 1e-9


@pytest.mark.parametrize("turn, message", [
    ({"speed_m_s": -3.0}, "'aircraft.steady_turn.speed_m_s' must be positive"),
    ({"speed_m_s": 18.0, "bank_deg": 90.0}, "'aircraft.steady_turn.bank_deg' must lie within ±85°"),
    ({"speed_m_s": 18.0, "climb_deg": -50.0}, "'aircraft.steady_turn.climb_deg' must lie within ±45°"),
    ({"bank_deg": 30.0}, "'aircraft.steady_turn' needs its 'speed_m_s'"),
])
def test_a_bad_steady_turn_start_is_refused_by_name(turn, message):
    data = envelope_scenario_data()
    data["aircraft"]["steady_turn"] = turn
    with pytest.raises(ParameterError, match=message):
        load_scenario(data=json.dumps(data))


def test_a_steady_turn_start_and_an_initial_speed_are_refused_together():
    data = envelope_scenario_data()
    data["aircraft"] |= {"steady_turn": {"speed_m_s": 18.0}, "initial_speed_m_s": 20.0}
    with pytest.raises(ParameterError, match="'aircraft.initial_speed_m_s' and 'aircraft.steady_turn'"):
        load_scenario(data=json.dumps(data))


@pytest.mark.parametrize("arguments, message", [
    (["--winds", "0,-5"], "argument --winds: wind speeds are non-negative"),
    (["--winds", "calm"], "argument --winds"),
    (["--speeds", "20:10:2"], "argument --speeds"),
    (["--speeds", "5:10"], "argument --speeds"),
    (["--climb", "60"], "argument --climb"),
    (["--paths", "nope.yaml"], "argument --paths: nope.yaml is not a file"),
    (["nope_vehicle.yaml"], "nope_vehicle.yaml"),
])
def test_fwemu_envelope_refuses_bad_arguments_by_name(tmp_path, capsys, arguments, message):
    out = tmp_path / "envelope"
    assert main(["envelope", *arguments, "--paths", "--out", str(out)] if "--paths" not in arguments
                else ["envelope", *arguments, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not (out / "envelope.json").exists()


def test_fwemu_envelope_writes_the_figure_and_the_boundary(tmp_path, capsys):
    """Two speeds in calm air with one path: ``envelope.png`` and ``envelope.json`` in a held folder, the JSON's
    boundary as :func:`turn_boundary`'s, and the summary line naming the largest load factor."""
    out = tmp_path / "envelope"
    turn = SCENARIOS / "manoeuvres" / "aerosonde_level_turn.yaml"
    assert main(["envelope", "--speeds", "16:20:4", "--winds", "0", "--paths", str(turn), "--out", str(out)]) == 0
    data = json.loads((out / "envelope.json").read_text())
    assert (out / "envelope.png").stat().st_size > 10_000 and (out / RUN_MARKER).is_file()
    assert [p["speed_m_s"] for p in data["winds"][0]["boundary"]] == [16.0, 20.0]
    expected = turn_boundary(envelope_scenario(), 20.0)
    assert data["winds"][0]["boundary"][1]["load_factor"] == pytest.approx(expected["load_factor"], rel=1e-12)
    assert [p["scenario"] for p in data["paths"]] == ["aerosonde_level_turn"]
    assert "the largest load factor" in capsys.readouterr().out
