"""The optional stages: when each is wanted, which blocks it adds to each backend's Diagram, and what a
backend that has no wiring for it says."""

import pytest

from conftest import SCENARIOS
from fwemu_drake.run.diagram import build_emulation_diagram
from fwemu_drake.run.fast.diagram import build_fast_diagram
from fwemu_drake.run.simulate import BACKENDS, check_supported
from fwemu_drake.run.stages import STAGES, unsupported_stage, wanted_stages
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.strict_yaml import ParameterError

LOOP = SCENARIOS / "loop.yaml"

ASKING = {
    "aircraft_turbulence": ["aircraft: {turbulence: {intensity: light, seed: 3}}"],
    "reference_governor": ["governor: {enabled: true, preview: taylor}"],
    "camera_roll_planner": ["multicopter: {gimbal: three_axis}"],
    "lever_arm_target": ["multicopter: {camera_lever_arm_m: [0.1, 0.0, 0.05]}"],
    "baseline_law": ["controller: {law: se3}"],
    "sampled_law": ["controller: {rate_hz: 250.0, latency_s: 0.005}"],
    "rotors": ["multicopter: {actuation: rotors}"],
    "sensing": ["multicopter: {sensing: {mode: estimated, seed: 1}}"],
    "sampled_state": ["controller: {rate_hz: 250.0, latency_s: 0.005}"],
    "wind_observer": ["multicopter: {drag: rotor}", "controller: {wind_observer_poles: [-4, -4, -4, -4]}"],
    "drag": ["multicopter: {drag: rotor}"],
    "multicopter_air": ["multicopter: {drag: rotor, wind_velocity_m_s: [2.0, 0.0, 0.0]}"],
}
"""Overrides of the loop that ask for each stage."""

PYTHON_BLOCKS = {
    "aircraft_turbulence": set(), "reference_governor": {"reference_governor"},
    "baseline_law": {"baseline_controller"},
    "camera_roll_planner": {"camera_roll_planner"},
    "lever_arm_target": {"lever_arm_target"}, "rotors": {"rotors"},
    "sensing": {"sensor_noise", "state_measurement", "state_estimator"}, "wind_observer": {"wind_observer"},
    "drag": set(), "multicopter_air": {"multicopter_wind"},
    "sampled_law": {"command_hold"}, "sampled_state": {"clock", "latency_sampler", "latency_hold", "latency_predictor"},
}
"""What each stage adds to python mode's Diagram (the drag is inside the plant's and the controller's blocks,
and the aircraft's air is a ``wind`` block either way, its gusts or a constant)."""

FAST_BLOCKS = {
    "aircraft_turbulence": set(), "sensing": {"sensor_noise", "state_measurement", "state_estimator", "sensed_side",
                                              "input_map"},
    "wind_observer": {"wind_observer"}, "drag": {"drag_terms"}, "multicopter_air": {"multicopter_wind"},
}
"""What each stage adds to fast mode's Diagram (the aircraft's gusts are in the reference polynomials)."""


def _names(diagram) -> set[str]:
    return {system.get_name() for system in diagram.GetSystems()}


def test_every_stage_has_a_scenario_that_asks_for_it():
    assert [stage.name for stage in STAGES] == list(ASKING)
    plain = resolve(load_scenario(LOOP))
    assert wanted_stages(plain) == []
    for stage in STAGES:
        resolved = resolve(load_scenario(LOOP, overrides=ASKING[stage.name]))
        assert stage in wanted_stages(resolved), stage.name


@pytest.mark.parametrize("name", list(ASKING))
def test_each_stage_adds_its_blocks_to_each_backend_that_wires_it(name):
    resolved = resolve(load_scenario(LOOP, overrides=["duration_s: 1.0", *ASKING[name]]))
    extra = set().union(*(PYTHON_BLOCKS[stage.name] for stage in wanted_stages(resolved)))
    plain = _names(build_emulation_diagram(resolve(load_scenario(LOOP, overrides=["duration_s: 1.0"]))).diagram)
    assert _names(build_emulation_diagram(resolved).diagram) - plain >= extra
    assert BACKENDS["python"].supports(resolved) is None
    stage = next(stage for stage in STAGES if stage.name == name)
    if "fast" not in stage.wirings:
        assert name not in FAST_BLOCKS
        return
    fast_extra = set().union(*(FAST_BLOCKS[s.name] for s in wanted_stages(resolved)))
    fast_plain = _names(build_fast_diagram(resolve(load_scenario(LOOP, overrides=["duration_s: 1.0"]))).diagram)
    assert _names(build_fast_diagram(resolved).diagram) - fast_plain >= fast_extra


@pytest.mark.parametrize("name, field", [("camera_roll_planner", "'multicopter.gimbal: three_axis'"),
                                         ("lever_arm_target", "'multicopter.lever_arm_compensation: preview'"),
                                         ("rotors", "'multicopter.actuation: rotors'"),
                                         ("sampled_law", "'controller.rate_hz'")])
def test_fast_mode_refuses_by_name_the_stages_it_does_not_compile(name, field):
    resolved = resolve(load_scenario(LOOP, overrides=["simulation_mode: fast", *ASKING[name]]))
    reason = unsupported_stage(resolved, "fast")
    assert reason.startswith(field) and "python" in reason
    assert BACKENDS["fast"].supports(resolved) == reason
    with pytest.raises(ParameterError, match=field):
        check_supported(resolved)
    with pytest.raises(ValueError, match=field):
        build_fast_diagram(resolved)


@pytest.mark.parametrize("name", list(ASKING))
def test_every_blocks_port_getters_return_the_port_they_name(name):
    """``get_<port>_input_port()`` and ``get_<port>_output_port()`` of each of the package's blocks in the Diagram
    that asks for each stage return the port called ``<port>``, or None where the block has no such port."""
    diagram = build_emulation_diagram(resolve(load_scenario(LOOP, overrides=["duration_s: 1.0", *ASKING[name]])))
    checked = 0
    for system in diagram.diagram.GetSystems():
        if not type(system).__module__.startswith("fwemu_drake"):
            continue
        for attribute in dir(system):
            for kind, has in (("input", system.HasInputPort), ("output", system.HasOutputPort)):
                suffix = f"_{kind}_port"
                if attribute.startswith("get_") and attribute.endswith(suffix) and len(attribute) > len("get_" + suffix):
                    port_name = attribute[len("get_"):-len(suffix)]
                    port = getattr(system, attribute)()
                    assert (port is None) == (not has(port_name)), (system.get_name(), attribute)
                    assert port is None or port.get_name() == port_name, (system.get_name(), attribute)
                    checked += 1
    assert checked >= 30
