# SPEC §8: δe = −0.05 at trim thrust, started at 45 m/s with the trimmed attitude: a phugoid.
name: level_flight_perturbed
description: "Edge 540 at trim elevator and thrust, started slow (45 m/s): a phugoid, 20 s."
duration_s: 20.0
aircraft:
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  initial_speed_m_s: 45.0
  camera_lever_arm_m: [1.0, 0.0, 0.3]
multicopter:
  camera_lever_arm_m: [0.0, 0.0, 0.0]
  initial_position_offset_m: [0.0, 0.0, 0.0]
pilot: []
simulator_config:
  integration_scheme: runge_kutta5
  accuracy: 1.0e-8
  max_step_size: 0.1
