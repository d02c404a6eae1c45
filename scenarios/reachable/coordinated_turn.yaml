# A steady level turn to the right at 30° of bank that an Alta X can emulate with its drag and on its rotors
# with their 50 ms lag: the Skywalker X8 (fwemu_drake/data/skywalker_x8.yaml) at 18 m/s and 100 m, started in
# the turn (models.fixed_wing.trim_steady_turn: 16.9°/s, one turn in 21.3 s). A flying wing has no rudder: the
# turn holds a sideslip of 2.3° instead of none. fwemu check passes with every limit at least 10 % of its span
# inside (docs/envelope.md).
name: reachable_coordinated_turn
description: "Skywalker X8 steady level turn, 30° bank at 18 m/s (100 m), on the Alta X's rotors with drag and lag"
duration_s: 25.0
aircraft:
  params_file: ../../fwemu_drake/data/skywalker_x8.yaml
  initial_position_m: [0.0, 0.0, 100.0]
  camera_lever_arm_m: [0.4, 0.0, 0.05]
  steady_turn: {speed_m_s: 18.0, bank_deg: 30.0}
multicopter:
  drag: rotor_and_body
  actuation: rotors
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
