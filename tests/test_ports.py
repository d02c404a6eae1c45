"""Every block's caching and feedthrough: after any input or state change, each output equals a fresh
evaluation, it changes exactly where Drake reports direct feedthrough, and the whole Diagram converts."""

import numpy as np
import pytest

from conftest import LOOP, random_actuated_aircraft_state, random_aircraft_control, random_aircraft_state
from fwemu_drake.models.camera_reference import camera_reference
from fwemu_drake.models.start import initial_state_on_reference
from fwemu_drake.run.diagram import build_emulation_diagram
from fwemu_drake.scenario import load_scenario
from fwemu_drake.systems import (
    CameraRollPlanner,
    DflController,
    DynamicCompensator,
    FixedWingPlant,
    LeverArmTarget,
    LinearisingOutputs,
    MulticopterGimbalPlant,
    ReferenceCameraExtractor,
)

RNG_SEED = 31


def _reference(rng, edge540_constants):
    return camera_reference(random_aircraft_state(rng), random_aircraft_control(rng), rng.normal(size=3),
                            edge540_constants, np.array([1.0, 0.0, 0.3]))


def _moving_piece(rng):
    """A pilot command piece (4 × 6, row-major) in the middle of a raised cosine on every input."""
    piece = np.zeros((4, 6))
    piece[:, 0], piece[:, 1] = -0.3, 1.0  # started 0.3 s before t = 0, over 1 s
    piece[:, 2], piece[:, 3], piece[:, 5] = [500.0, 0.0, 0.0, 0.0], [300.0, *(0.1 * rng.normal(size=3))], 1.0
    return piece.reshape(-1)


def _inputs(name, rng, edge540_constants, alta_x):
    """Representative values for every input of a block (a fresh draw each call)."""
    reference = _reference(rng, edge540_constants)
    start = initial_state_on_reference(reference, alta_x)
    x_M = start.multicopter + 0.01 * rng.normal(size=15)
    return {
        "fixed_wing": {"control": random_aircraft_control(rng), "wind_velocity": rng.normal(size=3)},
        "actuated_fixed_wing": {"control": random_aircraft_control(rng), "wind_velocity": rng.normal(size=3)},
        "extractor": {"aircraft_state": random_aircraft_state(rng), "aircraft_control": random_aircraft_control(rng),
                      "wind_velocity": rng.normal(size=3)},
        "actuated_extractor": {"aircraft_state": random_actuated_aircraft_state(rng),
                               "aircraft_control": random_aircraft_control(rng), "wind_velocity": rng.normal(size=3)},
        "controller": {"reference": reference, "multicopter_state": x_M,
                       "compensator_state": start.compensator + [1.0, 5.0]},
        "three_axis_controller": {"reference": reference, "multicopter_state": np.append(x_M, rng.normal()),
                                  "compensator_state": start.compensator + [1.0, 5.0],
                                  "camera_roll_target": rng.normal(size=2)},
        "compensator": {"thrust_second_derivative": rng.normal(size=1)},
        "multicopter": {"thrust": [100 + 50 * rng.random()], "torque": rng.normal(size=3),
                        "gimbal_rate": rng.normal(size=2)},
        "three_axis_multicopter": {"thrust": [100 + 50 * rng.random()], "torque": rng.normal(size=3),
                                   "gimbal_rate": rng.normal(size=3)},
        "planner": {"reference": reference},
        "lever_arm_target": {"aircraft_state": random_actuated_aircraft_state(rng),
                             "aircraft_control": random_aircraft_control(rng), "wind_velocity": rng.normal(size=3),
                             "reference": reference, "command_piece": _moving_piece(rng)},
        "outputs": {"multicopter_state": x_M, "reference": reference},
    }[name]


def _blocks(edge540, alta_x):
    return {
        "fixed_wing": FixedWingPlant(edge540, actuators=False),
        "actuated_fixed_wing": FixedWingPlant(edge540),
        "extractor": ReferenceCameraExtractor(edge540, [1.0, 0.0, 0.3], actuators=False),
        "actuated_extractor": ReferenceCameraExtractor(edge540, [1.0, 0.0, 0.3]),
        "controller": DflController(alta_x, camera_lever_arm_m=[0.05, 0.0, -0.1]),
        "three_axis_controller": DflController(alta_x, camera_lever_arm_m=[0.05, 0.0, -0.1], gimbal="three_axis"),
        "compensator": DynamicCompensator(120.0, 3.0),
        "multicopter": MulticopterGimbalPlant(alta_x, camera_lever_arm_m=[0.1, 0.0, -0.2]),
        "three_axis_multicopter": MulticopterGimbalPlant(alta_x, camera_lever_arm_m=[0.1, 0.0, -0.2],
                                                         gimbal="three_axis"),
        "planner": CameraRollPlanner(alta_x.gravity_m_s2, 20.0, 0.3),
        "lever_arm_target": LeverArmTarget(edge540, [1.0, 0.0, 0.3], gimbal_lever_arm_m=[0.1, 0.0, -0.15],
                                           camera_offset_m=[0.02, 0.0, 0.01]),
        "outputs": LinearisingOutputs(),
    }


def _evaluate(system, values, state=None):
    context = system.CreateDefaultContext()
    if state is not None:
        context.SetContinuousState(state)
    for name, value in values.items():
        system.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    return context, {system.get_output_port(i).get_name(): system.get_output_port(i).Eval(context).copy()
                     for i in range(system.num_output_ports())}


ALL_CONTROLLER_OUTPUTS = {"thrust_second_derivative", "torque", "gimbal_rate", "commanded_v", "decoupling_matrix"}
DEPENDS_ON = {
    "fixed_wing": {"control": set(), "wind_velocity": {"air_data"}},
    "actuated_fixed_wing": {"control": set(), "wind_velocity": {"air_data"}},
    "extractor": {"aircraft_state": {"reference"}, "aircraft_control": {"reference"},
                  "wind_velocity": {"reference"}},
    "actuated_extractor": {"aircraft_state": {"reference"}, "aircraft_control": {"reference"},
                           "wind_velocity": {"reference"}},
    "controller": {"reference": ALL_CONTROLLER_OUTPUTS, "multicopter_state": ALL_CONTROLLER_OUTPUTS,
                   "compensator_state": ALL_CONTROLLER_OUTPUTS - {"gimbal_rate"}},
    "three_axis_controller": {"reference": ALL_CONTROLLER_OUTPUTS, "multicopter_state": ALL_CONTROLLER_OUTPUTS,
                              "compensator_state": ALL_CONTROLLER_OUTPUTS - {"gimbal_rate"},
                              "camera_roll_target": {"gimbal_rate", "commanded_v"}},
    "compensator": {"thrust_second_derivative": set()},
    "multicopter": {"thrust": set(), "torque": set(), "gimbal_rate": set()},
    "three_axis_multicopter": {"thrust": set(), "torque": set(), "gimbal_rate": set()},
    "planner": {"reference": {"virtual_reference", "camera_roll_target"}},
    "lever_arm_target": {"aircraft_state": {"reference", "lever_arm_error"},
                         "aircraft_control": {"reference", "lever_arm_error"},
                         "wind_velocity": {"reference", "lever_arm_error"}, "reference": {"reference"},
                         "command_piece": {"reference"}},  # κ reads the snap, which reads the command's value only
    "outputs": {"multicopter_state": {"y"}, "reference": {"y"}},
}
"""Which outputs each input reaches within one evaluation (the model's direct feedthrough; the gimbal rates
do not read the thrust)."""


@pytest.mark.parametrize("name", list(DEPENDS_ON))
def test_outputs_follow_every_input_and_the_state(name, edge540, edge540_constants, alta_x):
    """For each input: each output is recomputed (equal to a fresh context's), changes exactly where the
    model says it depends on the input, and Drake reports direct feedthrough there (it may report more: a
    cached evaluation shared by all outputs is conservative)."""
    rng = np.random.default_rng(RNG_SEED)
    system = _blocks(edge540, alta_x)[name]
    values = _inputs(name, rng, edge540_constants, alta_x)
    context, before = _evaluate(system, values)
    for port_name in values:
        port = system.GetInputPort(port_name)
        changed = dict(values, **{port_name: _inputs(name, rng, edge540_constants, alta_x)[port_name]})
        port.FixValue(context, np.asarray(changed[port_name], dtype=float))  # on the context with warm caches
        _, fresh = _evaluate(system, changed)
        for i in range(system.num_output_ports()):
            output = system.get_output_port(i)
            cached = output.Eval(context)
            np.testing.assert_array_equal(cached, fresh[output.get_name()],
                                          err_msg=f"{output.get_name()} is stale after a new {port_name}")
            moved = not np.array_equal(cached, before[output.get_name()])
            expected = output.get_name() in DEPENDS_ON[name][port_name]
            assert moved == expected, f"{output.get_name()} {'changed' if moved else 'did not change'} with {port_name}"
            if expected:
                assert system.HasDirectFeedthrough(port.get_index(), output.get_index()), (
                    f"Drake reports no feedthrough from {port_name} to {output.get_name()}")
        port.FixValue(context, np.asarray(values[port_name], dtype=float))
    if system.num_continuous_states():
        state = context.get_continuous_state_vector().CopyToVector()
        moved_state = state * (1.0 + 0.01 * rng.normal(size=state.size)) + 0.01
        context.SetContinuousState(moved_state)
        _, fresh = _evaluate(system, values, moved_state)
        for output_name, value in fresh.items():
            np.testing.assert_array_equal(system.GetOutputPort(output_name).Eval(context), value,
                                          err_msg=f"{output_name} is stale after a state change")


@pytest.mark.parametrize("actuators", [False, True])
def test_air_data_is_the_fixed_wing_plants_only_feedthrough(edge540, actuators):
    plant = FixedWingPlant(edge540, actuators=actuators)
    wind, control = plant.get_wind_velocity_input_port().get_index(), plant.get_control_input_port().get_index()
    assert plant.HasDirectFeedthrough(wind, plant.get_air_data_output_port().get_index())
    assert not plant.HasDirectFeedthrough(control, plant.get_air_data_output_port().get_index())
    assert not plant.HasDirectFeedthrough(wind, plant.get_state_output_port().get_index())


@pytest.mark.parametrize("gimbal", ["two_axis", "three_axis"])
def test_the_whole_emulation_diagram_scalar_converts(gimbal):
    """Every subsystem (the pilot, the planner and the loggers too) converts: the Diagram's AutoDiffXd form
    evaluates the same time derivatives as the float one."""
    emulation = build_emulation_diagram(load_scenario(LOOP, overrides=[f"multicopter: {{gimbal: {gimbal}}}"]))
    diagram = emulation.diagram
    converted = diagram.ToAutoDiffXd()
    xdot = diagram.EvalTimeDerivatives(diagram.CreateDefaultContext()).CopyToVector()
    context = converted.CreateDefaultContext()
    got = np.array([v.value() for v in converted.EvalTimeDerivatives(context).CopyToVector()])
    np.testing.assert_allclose(got, xdot, rtol=1e-12, atol=1e-12)
