# A split-S, entered straight and level at 67.1 m/s and 600 m (the Edge 540 trimmed at δe = −0.02
# rad): a half roll to inverted (δa = 0.5 rad, braked by −0.3 rad) with a little back pressure, then a
# half loop down at δe = −0.2 rad with the thrust back to 200 N (a trace of left aileron, −0.03 rad,
# keeps the loop's plane square to the entry), and a level-off. Ends upright ~330 m lower, heading
# reversed.
name: split_s
description: "Edge 540 split-S (entry 67.1 m/s, 600 m): half roll to inverted, half loop down"
duration_s: 10.0
aircraft:
  initial_position_m: [0.0, 0.0, 600.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.5, elevator_rad: -0.04}
  - {time_s: 1.7, shape: raised_cosine, duration_s: 0.3, aileron_rad: -0.3}
  - {time_s: 2.2, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 2.6, shape: raised_cosine, duration_s: 0.6, elevator_rad: -0.2, thrust_N: 200.0, aileron_rad: -0.03}
  - {time_s: 5.8, shape: raised_cosine, duration_s: 0.8, elevator_rad: -0.02, thrust_N: 1000.0, aileron_rad: 0.0}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
