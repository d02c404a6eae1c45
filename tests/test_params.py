"""Parameter files: packaged values, and every kind of bad input named in the error."""

from pathlib import Path

import numpy as np
import pytest

from fwemu_drake.models.fixed_wing import trim_level_flight
from fwemu_drake.models.params import DATA_DIR, ParameterError, load_fixed_wing_params, load_multicopter_params

EDGE = (DATA_DIR / "edge540.yaml").read_text()
ALTA = (DATA_DIR / "alta_x.yaml").read_text()


def test_packaged_values_are_the_papers_table(edge540, alta_x):
    assert edge540.mass_kg == 530.0
    assert edge540.inertia_diagonal_kg_m2 == [2419.0, 2133.0, 4552.0]
    assert (edge540.wingspan_m, edge540.wing_area_m2, edge540.mean_chord_m) == (7.40, 9.10, 1.23)
    assert (edge540.aero.C_m_0, edge540.aero.C_m_alpha, edge540.aero.C_m_q, edge540.aero.C_m_delta_e) == (
        -0.01, -0.5, -3.6, -0.5)
    assert (edge540.aero.C_n_beta, edge540.aero.C_n_delta_r) == (0.25, -0.032)
    assert alta_x.mass_kg == 10.6 and alta_x.inertia_diagonal_kg_m2 == [0.48, 0.48, 0.41]
    assert alta_x.max_thrust_N() == pytest.approx(342.369, abs=1e-3)


@pytest.mark.parametrize(
    "text, loader, message",
    [
        (EDGE.replace("mass_kg: 530.0", "mass_kg: 0.0"), load_fixed_wing_params, "'mass_kg' must be positive"),
        (EDGE.replace("mass_kg: 530.0", "mass_kg: -1"), load_fixed_wing_params, "'mass_kg' must be positive"),
        (EDGE.replace("wing_area_m2: 9.10", "wing_area_m2: 0"), load_fixed_wing_params, "'wing_area_m2'"),
        (EDGE.replace("mass_kg: 530.0\n", ""), load_fixed_wing_params, "missing or non-finite required value 'mass_kg'"),
        (EDGE.replace("  C_m_q: -3.6\n", ""), load_fixed_wing_params, "'aero.C_m_q'"),
        (EDGE.replace("C_L_alpha:", "C_L_alfa:"), load_fixed_wing_params, "unknown key 'aero.C_L_alfa' (did you mean 'C_L_alpha'?)"),
        (EDGE.replace("[2419.0, 2133.0, 4552.0]", "[2419.0, -2133.0, 4552.0]"), load_fixed_wing_params,
         "'inertia_diagonal_kg_m2[1]' must be positive"),
        (EDGE.replace("inertia_xz_kg_m2: 0.0", "inertia_xz_kg_m2: 5000.0"), load_fixed_wing_params,
         "not positive definite"),
        (EDGE.replace("[2419.0, 2133.0, 4552.0]", "[2419.0, 2133.0]"), load_fixed_wing_params, "needs 3 values"),
        (EDGE.replace("mass_kg: 530.0", "mass_kg: heavy"), load_fixed_wing_params, "'mass_kg' must be a number"),
        (EDGE.replace("  C_m_q: -3.6\n", "  C_m_q: [1]\n"), load_fixed_wing_params, "'aero.C_m_q' must be a number"),
        (EDGE + "mass_kg: 531.0\n", load_fixed_wing_params, "duplicate key 'mass_kg'"),
        (EDGE.replace("  C_L_0: 0.20\n", "  C_L_0: 0.20\n  C_L_0: 0.30\n"), load_fixed_wing_params,
         "duplicate key 'C_L_0'"),
        (ALTA.replace("[0.48, 0.48, 0.41]", "[0.1, 0.1, 0.41]"), load_multicopter_params, "triangle inequality"),
        (ALTA.replace("mass_kg: 10.6", "mass_kg: 0"), load_multicopter_params, "'mass_kg' must be positive"),
        (ALTA.replace("mass_kg: 10.6", "mass_kg: 50"), load_multicopter_params, "'max_takeoff_mass_kg'"),
        (ALTA + "thrust_N: 3\n", load_multicopter_params, "unknown key 'thrust_N'"),
        ("mass_kg: [1, 2", load_multicopter_params, "is not valid YAML"),
    ],
)
def test_bad_parameters_raise_naming_the_field(text, loader, message):
    with pytest.raises(ParameterError) as info:
        loader(data=text)
    assert message in str(info.value)


def test_missing_file_is_named(tmp_path: Path):
    with pytest.raises(ParameterError, match="cannot read .*nope.yaml"):
        load_fixed_wing_params(tmp_path / "nope.yaml")


def test_the_packaged_aerosonde_trims_with_lift_and_thrust_balancing_its_weight():
    """The Aerosonde file (Beard & McLain's coefficients) in the linear model: trimmed level at δe = −0.1 rad,
    lift and the thrust's vertical part carry the weight, ``½ρV²S (C_L0 + C_Lα α + C_Lδe δe) + F sin α = m g``,
    and drag balances the thrust's horizontal part, to 1e-6 relative; it cruises near the book's 25 m/s."""
    params = load_fixed_wing_params(DATA_DIR / "aerosonde.yaml")
    trim = trim_level_flight(params, elevator_rad=-0.1)
    a, V, F, de = trim.alpha_rad, trim.speed_m_s, trim.control[0], -0.1
    aero, q_S = params.aero, 0.5 * params.air_density_kg_m3 * trim.speed_m_s**2 * params.wing_area_m2
    lift = q_S * (aero.C_L_0 + aero.C_L_alpha * a + aero.C_L_delta_e * de)
    drag = q_S * (aero.C_D_0 + aero.C_D_alpha * a + aero.C_D_delta_e * de)
    weight = params.mass_kg * params.gravity_m_s2
    assert lift + F * np.sin(a) == pytest.approx(weight, rel=1e-6)
    assert F * np.cos(a) == pytest.approx(drag, rel=1e-6)
    assert 24.0 < V < 28.0


PROPELLER_DISC_M2 = 0.10178760197630929
"""[KG]'s ``S_prop`` (a 0.36 m disc); with ``C_prop`` 1 and ``k_motor`` 40 m/s its thrust is
``½ ρ S_prop C_prop V_d (V_d − V)``, ``V_d = V + δt (k_motor − V)`` (``forces.m``)."""


def test_the_packaged_skywalker_x8_trims_where_its_published_model_does():
    """The X8 file (krisgry/x8's coefficients, quadratic drag polar) trimmed level at 18 m/s gives the trim its
    source publishes (``simX8.m``: α = 0.0308 rad, δe = 0.0370 rad, throttle 0.1219), to the 4 digits printed:
    α and δe within 5e-5 rad, and the thrust within 0.0017 N of what the propeller gives at that throttle (the
    throttle's rounding, 5e-5, times ∂F/∂δt = ½ ρ S_prop (2 V_d − V)(k_motor − V) = 32.0 N)."""
    params = load_fixed_wing_params(DATA_DIR / "skywalker_x8.yaml")
    trim = trim_level_flight(params, speed_m_s=18.0)
    speed, motor_speed, throttle = 18.0, 40.0, 0.1219
    discharge = speed + throttle * (motor_speed - speed)
    propeller_thrust = 0.5 * params.air_density_kg_m3 * PROPELLER_DISC_M2 * discharge * (discharge - speed)
    assert trim.alpha_rad == pytest.approx(0.0308, abs=5e-5)
    assert trim.elevator_rad == pytest.approx(0.0370, abs=5e-5)
    assert trim.thrust_N == pytest.approx(propeller_thrust, abs=0.0017)


def test_the_skywalker_x8_sources_own_inertia_is_refused_as_no_rigid_bodys():
    """[KG]'s inertia (Jx 1.229, Jy 0.1702, Jz 0.8808, Jxz 0.9343) has principal moments 0.105, 0.170, 2.005
    kg m²: the file says why it ships another, and the loader refuses these by name."""
    text = (DATA_DIR / "skywalker_x8.yaml").read_text()
    published = text.replace("[0.340, 0.165, 0.400]", "[1.229, 0.1702, 0.8808]").replace(
        "inertia_xz_kg_m2: 0.031", "inertia_xz_kg_m2: 0.9343")
    assert published != text
    with pytest.raises(ParameterError, match="'inertia_diagonal_kg_m2': principal moments .* triangle inequality"):
        load_fixed_wing_params(data=published)
