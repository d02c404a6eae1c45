# A barrel roll to the right, entered straight and level at 67.1 m/s and 400 m (the Edge 540 trimmed
# at δe = −0.02 rad): a steady pull (δe = −0.2 rad, 1500 N) with a gentle roll (δa = 0.25 rad) traces
# one turn of a helix around the entry line: nose ~36° up, over the top inverted, down and back up.
# Ends wings level, within ~10° of the entry heading and ~15 m of its altitude.
name: barrel_roll
description: "Edge 540 barrel roll to the right (entry 67.1 m/s, 400 m)"
duration_s: 9.0
aircraft:
  initial_position_m: [0.0, 0.0, 400.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.2, thrust_N: 1500.0}
  - {time_s: 1.0, shape: raised_cosine, duration_s: 0.5, aileron_rad: 0.25}
  - {time_s: 4.3, shape: raised_cosine, duration_s: 0.5, aileron_rad: 0.0}
  - {time_s: 5.6, shape: raised_cosine, duration_s: 0.8, elevator_rad: -0.02, thrust_N: 1000.0}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
