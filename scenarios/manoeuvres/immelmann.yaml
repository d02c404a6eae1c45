# An Immelmann turn, entered straight and level at 67.1 m/s and 300 m (the Edge 540 trimmed at
# δe = −0.02 rad): a half loop at δe = −0.25 rad and 2500 N, released at the top (inverted, heading
# reversed) to δe = −0.05 rad, a half roll at δa = 0.5 rad, and a pull to level. Ends ~80 m above
# the entry, heading reversed to within 15°, within 30° of wings level.
name: immelmann
description: "Edge 540 Immelmann (entry 67.1 m/s, 300 m): half loop, half roll at the top"
duration_s: 11.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.25, thrust_N: 2500.0}
  - {time_s: 5.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.05}
  - {time_s: 5.7, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.5}
  - {time_s: 6.95, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 7.6, shape: raised_cosine, duration_s: 0.6, elevator_rad: -0.07}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
