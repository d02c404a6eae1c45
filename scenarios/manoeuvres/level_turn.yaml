# A steady coordinated level turn to the right at 50° of bank, entered straight and level at
# 52.5 m/s and 300 m (the Edge 540 trimmed at δe = −0.05 rad). The turn's inputs are the steady
# turn's trim at this speed and bank (fwemu_drake.models.fixed_wing.trim_steady_turn: F = 506.5 N,
# δa = 0.0391, δe = −0.1084, δr = −0.0403 rad; 13.1°/s), reached by raised cosines; a 0.25 rad
# aileron pulse rolls the aircraft in. Open loop, as a pilot's schedule: the bank then stays within
# 45–60° for 16 s and the altitude within 6 m.
name: level_turn
description: "Edge 540 steady level turn, 50° bank (entry 52.5 m/s, 300 m), 16 s in the turn"
duration_s: 20.0
aircraft:
  initial_position_m: [0.0, 0.0, 300.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 1.0, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.25, rudder_rad: -0.0402796838}
  - {time_s: 1.2, shape: raised_cosine, duration_s: 3.0, elevator_rad: -0.108380776, thrust_N: 506.532996}
  - {time_s: 1.75, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.0391344586}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
limits:
  min_thrust_to_weight: 0.3
  max_body_rate_deg_s: 360.0
