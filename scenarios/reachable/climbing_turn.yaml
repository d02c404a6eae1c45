# A steady climbing turn to the left, 30° of bank and 5° of climb, that an Alta X can emulate with its drag and
# on its rotors with their 50 ms lag: the Skywalker X8 (fwemu_drake/data/skywalker_x8.yaml) at 18 m/s from
# 100 m, started in the turn (models.fixed_wing.trim_steady_turn), climbing 1.6 m/s. fwemu check passes with
# every limit at least 10 % of its span inside (docs/envelope.md).
name: reachable_climbing_turn
description: "Skywalker X8 steady climbing turn, 30° bank, 5° climb at 18 m/s, on the Alta X's rotors with drag and lag"
duration_s: 25.0
aircraft:
  params_file: ../../fwemu_drake/data/skywalker_x8.yaml
  initial_position_m: [0.0, 0.0, 100.0]
  camera_lever_arm_m: [0.4, 0.0, 0.05]
  steady_turn: {speed_m_s: 18.0, bank_deg: -30.0, climb_deg: 5.0}
multicopter:
  drag: rotor_and_body
  actuation: rotors
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
