# The reachable aileron roll (scenarios/reachable/aileron_roll.yaml) flown as a pilot who leaves the motor on
# would: the Skywalker X8 at 18 m/s and 100 m, a pull, δa = 0.45 rad for 1.8 s, a pull-out, and the phugoid
# that follows. The pull-out asks T/W 5.6 of the Alta X (with its drag) against its rotors' 4.69: beyond reach
# for about a second, within it before and after. With the reference governor (docs/envelope.md) every limit is
# kept, the camera's attitude stays exact up to the rotors' lag, and the position error grows while the
# reference is beyond reach and returns below 1 mm once it is back.
name: governed_x8_roll_motor_on
description: "Skywalker X8 aileron roll with the motor left on: beyond the Alta X's rotors in the pull-out, governed"
duration_s: 30.0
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
