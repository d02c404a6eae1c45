# The paper's perturbed level flight: δe = −0.05 at trim thrust, started at 45 m/s with the trimmed attitude: a phugoid.
name: level_flight_perturbed
description: "Edge 540 at trim elevator and thrust, started slow (45 m/s): a phugoid, 20 s."
duration_s: 20.0
aircraft:
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  initial_speed_m_s: 45.0
  camera_lever_arm_m: [1.0, 0.0, 0.3]
  # The paper's aircraft: inputs act directly (no actuators; 13 states).
  actuators: false
multicopter:
  camera_lever_arm_m: [0.0, 0.0, 0.0]
  initial_position_offset_m: [0.0, 0.0, 0.0]
pilot: []
# Third-order Runge–Kutta at a fixed 10 ms step (the 100 Hz log sets the step anyway): the
# controller is exact, so the camera error is this integrator's error (~1e-6 m in the loop).
# For ~1e-8 m use: {integration_scheme: runge_kutta5, use_error_control: true, accuracy: 1.0e-8}.
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.01
