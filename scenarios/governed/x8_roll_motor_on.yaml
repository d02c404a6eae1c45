name: governed_x8_roll_motor_on
description: "Skywalker X8 aileron roll with the motor left on: beyond the Alta X's rotors in the pull-out, governed"
duration_s: 20.0
aircraft:
  params_file: ../../fwemu_drake/data/skywalker_x8.yaml
  initial_position_m: [0.0, 0.0, 100.0]
  trim_elevator_rad: 0.037
  camera_lever_arm_m: [0.4, 0.0, 0.05]
multicopter:
  drag: rotor_and_body
  actuation: rotors
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.1}
  - {time_s: 1.1, shape: raised_cosine, duration_s: 0.4, elevator_rad: 0.037}
  - {time_s: 1.5, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.45}
  - {time_s: 3.3, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 3.7, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.05}
  - {time_s: 5.4, shape: raised_cosine, duration_s: 0.8, elevator_rad: 0.05}
  - {time_s: 7.4, shape: raised_cosine, duration_s: 1.5, elevator_rad: 0.045}
governor:
  enabled: true
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
