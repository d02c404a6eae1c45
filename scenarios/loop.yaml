# The paper's loop: from trimmed level flight, at t = 0 the elevator steps to −0.25 rad and
# the thrust to 2000 N (full power, as a pilot enters a loop): one inside loop in 12 s.
name: loop
description: "Edge 540 inside loop (δe −0.25 rad, 2000 N from t = 0), 12 s."
duration_s: 12.0
aircraft:
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
  # The paper's aircraft: inputs act directly (no actuators; 13 states).
  actuators: false
multicopter:
  camera_lever_arm_m: [0.0, 0.0, 0.0]
  initial_position_offset_m: [0.0, 0.0, 0.0]
pilot:
  - {time_s: 0.0, elevator_rad: -0.25, thrust_N: 2000.0}
# Third-order Runge–Kutta at a fixed 5 ms step (two steps per 100 Hz log sample): the controller
# is exact, so the camera error is this integrator's error (~2e-7 m in the loop; ~2e-6 m at 10 ms,
# where python and fast mode, which integrate the aircraft differently, differ by ~4e-6 m).
# For ~1e-8 m use: {integration_scheme: runge_kutta5, use_error_control: true, accuracy: 1.0e-8}.
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
