# SPEC §8: level flight, δe = −0.05 at trim thrust, trimmed: quasi-steady.
name: level_flight
description: "Trimmed level flight of the Edge 540 (δe = −0.05 rad, trim thrust), 20 s."
duration_s: 20.0
aircraft:
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
multicopter:
  camera_lever_arm_m: [0.0, 0.0, 0.0]
  initial_position_offset_m: [0.0, 0.0, 0.0]
pilot: []
simulator_config:
  integration_scheme: runge_kutta5
  accuracy: 1.0e-8
  max_step_size: 0.1
