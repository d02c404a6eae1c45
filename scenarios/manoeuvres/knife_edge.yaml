# A knife-edge pass, right wing down, entered straight and level at 88.4 m/s and 400 m (the Edge 540
# trimmed at δe = 0): a gentle roll to 90° (δa = 0.13 rad), top rudder δr = 0.32 rad and the elevator
# just below zero lift brought in over 2 s from 0.56 s, and opposite aileron (−0.285 rad) to hold the
# bank against the rudder's rolling moment. The bank stays within 90° ± 10° for over 3 s while the
# fuselage's side force holds the aircraft up. The inputs were found by a Nelder–Mead search that kept
# the specific force's turn rate low (below ~120 deg/s: an abrupt rudder excites the lateral modes and
# swings the specific force at over 500 deg/s, which no multicopter's thrust axis follows) and put the
# specific force along the wing axis. The two-axis gimbal cannot follow that: its roll
# φ_G = asin(c2·f̂) reaches the singularity (the run stops, by name, at t = 2.330 s, φ_G = 88.9°). The
# three-axis gimbal (multicopter: {gimbal: three_axis}) flies it with the gimbal roll within 10° of
# level (docs/manoeuvres.md).
name: knife_edge
description: "Edge 540 knife-edge pass, right wing down (entry 88.4 m/s, 400 m), over 3 s at 90° ± 10° of bank"
duration_s: 8.0
aircraft:
  initial_position_m: [0.0, 0.0, 400.0]
  trim_elevator_rad: 0.0
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.62, aileron_rad: 0.13}
  - {time_s: 0.56, shape: raised_cosine, duration_s: 2.0, rudder_rad: 0.32, elevator_rad: -0.015}
  - {time_s: 1.12, shape: raised_cosine, duration_s: 1.33, aileron_rad: -0.285}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
