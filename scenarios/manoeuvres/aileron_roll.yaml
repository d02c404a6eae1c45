# An aileron roll to the right, entered straight and level at 67.1 m/s and 300 m (the Edge 540
# trimmed at δe = −0.02 rad): a pull to raise the nose, a full roll at δa = 0.5 rad (about 160°/s
# at its peak), and a pull-out from the dive the inverted half leaves. The aircraft's actuators are
# on (the default), so every input is tracked exactly.
name: aileron_roll
description: "Edge 540 aileron roll (entry 67.1 m/s, 300 m): nose up, 360° right roll at δa = 0.5 rad, pull-out"
duration_s: 8.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.09}
  - {time_s: 1.4, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.02}
  - {time_s: 1.8, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.5}
  - {time_s: 3.4, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.0}
  - {time_s: 4.4, shape: raised_cosine, duration_s: 0.6, elevator_rad: -0.07}
  - {time_s: 6.0, shape: raised_cosine, duration_s: 0.8, elevator_rad: -0.02}
# Third-order Runge–Kutta at a fixed 5 ms step, as the loop: camera errors ~1e-6 m in both modes.
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
# What an Alta X-class multicopter can do (docs/model.md): stop, by name, below T/W 0.3 or above
# 360 deg/s of body rate.
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
