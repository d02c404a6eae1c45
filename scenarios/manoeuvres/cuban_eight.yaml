# A Cuban eight, entered straight and level at 88.4 m/s and 300 m (the Edge 540 trimmed at δe = 0):
# a 5/8 loop (δe = −0.2 rad, 2000 N), a half roll to upright on the 45° down line (δa = 0.5 rad,
# braked by −0.3 rad) with the lift eased (δe ≈ −0.04), and a pull through the bottom with a brief
# left aileron (≈ −0.12 rad) that squares the next loop with the first; then the same again the other
# way, and a level-off. Each pull-out's heading is the reverse of its loop's entry within a few
# degrees. The release, brake and correction times were found by a Nelder–Mead search on the
# emulation in fast mode (heading and bank at each bottom, within the library's limits).
name: cuban_eight
description: "Edge 540 Cuban eight (entry 88.4 m/s, 300 m): two 5/8 loops joined by half rolls on the 45° down lines"
duration_s: 27.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: 0.0
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.2, thrust_N: 2000.0}
  - {time_s: 6.2, shape: raised_cosine, duration_s: 0.4, elevator_rad: -0.0416}
  - {time_s: 6.4, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.5}
  - {time_s: 7.687, shape: raised_cosine, duration_s: 0.3, aileron_rad: -0.3}
  - {time_s: 8.087, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 8.487, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.0970, aileron_rad: -0.1154}
  - {time_s: 9.487, shape: raised_cosine, duration_s: 0.5, aileron_rad: 0.0}
  - {time_s: 19.908, shape: raised_cosine, duration_s: 0.4, elevator_rad: -0.0367}
  - {time_s: 20.108, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.5}
  - {time_s: 21.460, shape: raised_cosine, duration_s: 0.3, aileron_rad: -0.3}
  - {time_s: 21.860, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 22.260, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.0915, aileron_rad: -0.1480}
  - {time_s: 23.260, shape: raised_cosine, duration_s: 0.5, aileron_rad: 0.0}
  - {time_s: 24.6, shape: raised_cosine, duration_s: 1.0, elevator_rad: 0.0, thrust_N: 1000.0}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
