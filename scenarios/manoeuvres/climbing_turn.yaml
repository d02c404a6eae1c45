# A climbing turn to the right, entered straight and level at 67.1 m/s and 300 m (the Edge 540
# trimmed at δe = −0.02 rad). The inputs go to the steady turn's trim for 45° of bank climbing at
# 10° (fwemu_drake.models.fixed_wing.trim_steady_turn at 67.1 m/s: F = 1674.6 N, δa = 0.0204,
# δe = −0.0459, δr = −0.0257 rad) by raised cosines, after a 0.25 rad aileron pulse to roll in.
# Open loop: the bank settles at 37–48°, the heading turns by ~144° and the aircraft climbs ~240 m.
name: climbing_turn
description: "Edge 540 climbing turn to the right (entry 67.1 m/s, 300 m): 45° bank, 10° climb trim"
duration_s: 20.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: -0.02
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 1.0, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.25, rudder_rad: -0.0257011509}
  - {time_s: 1.2, shape: raised_cosine, duration_s: 3.0, elevator_rad: -0.0458922439, thrust_N: 1674.61933}
  - {time_s: 1.45, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.020434625}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
