# Straight and level flight that an Alta X can emulate with its drag and on its rotors with their 50 ms lag (the
# vehicle file's): the Skywalker X8 flying wing (fwemu_drake/data/skywalker_x8.yaml) trimmed at δe = 0.037 rad,
# 18.0 m/s, its source's cruise trim, at 100 m. fwemu check passes with every limit at least 10 % of its span
# inside (docs/envelope.md).
name: reachable_level_flight
description: "Skywalker X8 straight and level at 18 m/s (100 m) on the Alta X's rotors, with drag and motor lag"
duration_s: 20.0
aircraft:
  params_file: ../../fwemu_drake/data/skywalker_x8.yaml
  initial_position_m: [0.0, 0.0, 100.0]
  trim_elevator_rad: 0.037
  camera_lever_arm_m: [0.4, 0.0, 0.05]
multicopter:
  drag: rotor_and_body
  actuation: rotors
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
