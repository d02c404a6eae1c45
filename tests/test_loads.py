"""One aerodynamic model: the loads through every evaluator agree with the generic function to rounding."""

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression, Variable

from conftest import random_aircraft_control, random_aircraft_state, to_floats
from fwemu_drake.layouts import FW_ANGULAR_VELOCITY, FW_QUATERNION, FW_VELOCITY
from fwemu_drake.models.aerodynamics import COEFFICIENT_LAYOUT, aero_tables, aerodynamic_force_moment
from fwemu_drake.models.camera_reference import FastCameraReference
from fwemu_drake.models.fixed_wing import actuated_state, fixed_wing_constants, fixed_wing_state_derivative
from fwemu_drake.models.params import AeroCoefficients, load_fixed_wing_params
from fwemu_drake.numerics.jets import Jet
from fwemu_drake.numerics.rotation import cross, rotation_matrix_from_quaternion
from fwemu_drake.run.aircraft import symbolic_aircraft_system


@pytest.fixture(scope="module")
def odd_aircraft(tmp_path_factory):
    """An aircraft file whose every coefficient is non-zero and unlike the Edge 540's."""
    rng = np.random.default_rng(77)
    lines = ["name: odd", "mass_kg: 700.0", "inertia_diagonal_kg_m2: [2600.0, 2300.0, 4700.0]",
             "inertia_xz_kg_m2: 60.0", "wingspan_m: 8.1", "wing_area_m2: 10.4", "mean_chord_m: 1.31",
             "max_speed_m_s: 110.0", "air_density_kg_m3: 1.1", "aero:"]
    lines += [f"  {field.name}: {rng.uniform(-1.0, 1.0):.6f}" for field in dataclasses.fields(AeroCoefficients)]
    path = tmp_path_factory.mktemp("aircraft") / "odd.yaml"
    path.write_text("\n".join(lines) + "\n")
    return load_fixed_wing_params(path)


def test_every_coefficient_has_one_place_in_the_tables(odd_aircraft):
    tables = aero_tables(odd_aircraft)
    assert set(COEFFICIENT_LAYOUT) == {field.name for field in dataclasses.fields(AeroCoefficients)}
    assert np.count_nonzero(tables.features) + np.count_nonzero(tables.surfaces) == len(COEFFICIENT_LAYOUT)


def _samples(rng, count=10):
    for _ in range(count):
        x = random_aircraft_state(rng)
        yield x[FW_VELOCITY] - rng.normal(size=3) * 4, x[FW_ANGULAR_VELOCITY], random_aircraft_control(rng), x


@pytest.mark.parametrize("actuators", [False, True])
def test_loads_agree_through_every_evaluator(odd_aircraft, actuators):
    """Floats, AutoDiffXd, Expression, Taylor jets, the Taylor tape's generated code (one point and many),
    and fast mode's compiled aircraft (its loads recovered from its state derivative): all equal the
    generic function to 1e-12 of the largest load component, with the inputs acting directly or through
    the actuators (then at rest on the input)."""
    constants = fixed_wing_constants(odd_aircraft, actuators)
    tables = constants.tables
    fast = FastCameraReference(constants, np.zeros(3))
    compiled = symbolic_aircraft_system(odd_aircraft, np.zeros(3), actuators)
    compiled_context = compiled.CreateDefaultContext()
    rng = np.random.default_rng(5)
    batch = []
    for v_rel, w, u, x in _samples(rng):
        reference = np.concatenate(aerodynamic_force_moment(v_rel, w, u, tables))
        scale = np.abs(reference).max()
        evaluations = {}
        with np.errstate(invalid="ignore"):
            autodiff = aerodynamic_force_moment(np.array([AutoDiffXd(c, np.ones(1)) for c in v_rel]), w, u, tables)
        evaluations["AutoDiffXd"] = to_floats(np.concatenate(autodiff))
        symbols = [Variable(f"v{i}") for i in range(3)]
        with np.errstate(invalid="ignore"):  # numpy's ufuncs on Expressions leave the FPU flag set
            symbolic = np.concatenate(aerodynamic_force_moment(np.array([Expression(s) for s in symbols]), w, u,
                                                               tables))
        environment = dict(zip(symbols, v_rel))
        evaluations["Expression"] = np.array([e.Evaluate(environment) for e in symbolic])
        with np.errstate(invalid="ignore"):  # as above: numpy's object ufuncs leave the FPU flag set
            jets = aerodynamic_force_moment(np.array([Jet([c, 1.0, 0.0]) for c in v_rel], dtype=object),
                                            np.array([Jet([c, 0.0, 0.0]) for c in w], dtype=object), u, tables)
        evaluations["Taylor jets"] = np.array([j.c[0] for j in np.concatenate(jets)])
        evaluations["Taylor tape (floats)"] = fast.loads(v_rel, w, u)
        # The compiled aircraft at a state with this air-relative velocity (no wind): its loads are
        # m (v̇ + ω × v − g_A) − F e1 and J ω̇ + ω × J ω.
        state = x.copy()
        state[FW_VELOCITY] = v_rel
        if actuators:
            state = actuated_state(state, u)
        compiled_context.SetContinuousState(state)
        compiled.get_input_port().FixValue(compiled_context, u)
        xdot = compiled.EvalTimeDerivatives(compiled_context).CopyToVector()
        R_WA = rotation_matrix_from_quaternion(state[FW_QUATERNION])
        gravity_A = R_WA.T @ constants.gravity_W
        force = odd_aircraft.mass_kg * (xdot[FW_VELOCITY] + cross(w, v_rel) - gravity_A) - [u[0], 0.0, 0.0]
        moment = constants.inertia @ xdot[FW_ANGULAR_VELOCITY] + cross(w, constants.inertia @ w)
        evaluations["compiled aircraft"] = np.concatenate([force, moment])
        generic_plant = fixed_wing_state_derivative(state, u, np.zeros(3), constants)
        np.testing.assert_allclose(xdot, generic_plant, rtol=1e-12, atol=1e-12 * np.abs(generic_plant).max())
        for name, value in evaluations.items():
            np.testing.assert_allclose(value, reference, rtol=0, atol=1e-12 * scale, err_msg=name)
        batch.append((v_rel, w, u, reference, scale))
    v_rel, w, u = (np.column_stack([b[i] for b in batch]) for i in range(3))
    many = fast.loads(v_rel, w, u)
    for i, (_, _, _, reference, scale) in enumerate(batch):
        np.testing.assert_allclose(many[:, i], reference, rtol=0, atol=1e-12 * scale, err_msg="Taylor tape (arrays)")


def test_the_packaged_aircraft_is_an_aircraft_file_like_any_other(odd_aircraft, edge540):
    """The extractor and the plant read the tables of the parameters they are given: the odd aircraft's
    loads differ from the Edge 540's at the same state."""
    rng = np.random.default_rng(6)
    v_rel, w, u, _ = next(_samples(rng, 1))
    odd = np.concatenate(aerodynamic_force_moment(v_rel, w, u, aero_tables(odd_aircraft)))
    edge = np.concatenate(aerodynamic_force_moment(v_rel, w, u, aero_tables(edge540)))
    assert np.abs(odd - edge).max() > 0.1 * np.abs(edge).max()
