# A stress case, not a manoeuvre to emulate: from straight and level flight at 67.1 m/s and 300 m, the
# pilot pushes to zero g and beyond. The camera's specific force passes through zero, where the
# multicopter's thrust axis, which must follow it, would have to turn arbitrarily fast: the run stops,
# by name, when the body rate passes the stated 360 deg/s (before the thrust itself reaches zero).
name: zero_g_pushover
description: "Edge 540 pushover to negative g (entry 67.1 m/s, 300 m): stops at the multicopter's body-rate limit"
duration_s: 6.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 1.0, shape: raised_cosine, duration_s: 0.8, elevator_rad: 0.1}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  max_body_rate_deg_s: 360.0
