# A knife-edge pass, right wing down, entered straight and level at 88.4 m/s and 400 m (the Edge 540
# trimmed at δe = 0): a roll to 90° (δa = 0.3 rad, then −0.17 rad to hold the bank against the
# rudder's rolling moment), top rudder δr = 0.2 rad and the elevator near zero lift. The bank stays
# within 90° ± 10° for 6 s while the aircraft sinks slowly. The two-axis gimbal cannot follow: with
# the specific force along the wing axis its roll φ_G = asin(c2·f̂) heads for ±90°, and the
# multicopter's yaw rate, which holds the heading output, grows like 1/cos φ_G. The run stops, by
# name, at the body-rate limit (t = 1.665 s, φ_G = 35°, camera errors ~6e-7 m); with that limit lifted
# it stops at the gimbal-roll singularity 0.09 s later (docs/model.md).
name: knife_edge
description: "Edge 540 knife-edge pass, right wing down (entry 88.4 m/s, 400 m), 6 s at 90° ± 10° of bank"
duration_s: 8.0
aircraft:
  initial_position_m: [0.0, 0.0, 400.0]
  trim_elevator_rad: 0.0
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.3}
  - {time_s: 1.1, shape: raised_cosine, duration_s: 0.3, aileron_rad: -0.17, rudder_rad: 0.2, elevator_rad: 0.02}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
