# The shipped Edge 540 loop (scenarios/loop.yaml) on an Alta X with the vehicle file's drag estimate, on its
# rotors with their 50 ms lag, and with the reference governor (docs/envelope.md). The loop enters at 52.5 m/s,
# peaks at 76 m/s, slows to 31 m/s over its top and asks T/W up to 6.5 with the drag-free vehicle, far beyond
# an Alta X: the governor starts the multicopter at its speed limit (31 m/s, the vehicle's less 10 %) and keeps
# every limit at every step, while the camera's attitude stays exact and its position falls behind the
# aircraft's camera by as little as the limits allow (82 m at the end).
name: governed_edge540_loop
description: "Edge 540 loop on the Alta X with drag and rotors, governed: every limit kept, the attitude exact"
duration_s: 12.0
aircraft:
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
  actuators: false
multicopter:
  camera_lever_arm_m: [0.0, 0.0, 0.0]
  drag: rotor_and_body
  actuation: rotors
pilot:
  - {time_s: 0.0, elevator_rad: -0.25, thrust_N: 2000.0}
governor:
  enabled: true
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
