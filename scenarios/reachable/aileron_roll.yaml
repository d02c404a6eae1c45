# An aileron roll to the right that an Alta X can emulate with its drag and on its rotors with their 50 ms lag:
# the Skywalker X8 (fwemu_drake/data/skywalker_x8.yaml) entered straight and level at 18 m/s and 100 m (trimmed
# at δe = 0.037 rad). A flying wing rolls slowly (its roll damping C_ell_p = −0.40): a slight pull, then
# δa = 0.47 rad for 2.45 s, about 180°/s at its peak, with the motor off so that the dive the inverted half
# leaves stays below 30 m/s, a push that holds the pull-out's load factor down, and the trim again. The bank
# accumulates 360° (±1°); its lowest point is 47 m below the entry. The schedule was found by a search over the pull, the
# roll's throw and length and the push, for the largest smallest margin of fwemu check (14 %, on the speed).
name: reachable_aileron_roll
description: "Skywalker X8 aileron roll (entry 18 m/s, 100 m): 360° right roll at δa = 0.47 rad, motor off"
duration_s: 8.05
aircraft:
  params_file: ../../fwemu_drake/data/skywalker_x8.yaml
  initial_position_m: [0.0, 0.0, 100.0]
  trim_elevator_rad: 0.037
  camera_lever_arm_m: [0.4, 0.0, 0.05]
multicopter:
  drag: rotor_and_body
  actuation: rotors
pilot:
  - {time_s: 0.5, shape: raised_cosine, duration_s: 0.5, elevator_rad: -0.003}
  - {time_s: 1.1, shape: raised_cosine, duration_s: 0.4, elevator_rad: 0.037}
  - {time_s: 1.5, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.47}
  - {time_s: 1.6, shape: raised_cosine, duration_s: 0.5, thrust_N: 0.0}
  - {time_s: 3.95, shape: raised_cosine, duration_s: 0.3, aileron_rad: 0.0}
  - {time_s: 4.35, shape: raised_cosine, duration_s: 0.5, elevator_rad: 0.057}
  - {time_s: 6.05, shape: raised_cosine, duration_s: 0.8, elevator_rad: 0.037, thrust_N: 3.4596066099}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
