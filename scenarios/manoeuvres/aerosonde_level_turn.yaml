# A coordinated level turn to the right at about 33° of bank that the Alta X can emulate: the Aerosonde
# UAV (fwemu_drake/data/aerosonde.yaml) entered straight and level at 29.6 m/s and 200 m (trimmed at
# δe = −0.05 rad), within the vehicle's 34.4 m/s. The turn's inputs are the steady turn's trim at this
# speed and 30° of bank (fwemu_drake.models.fixed_wing.trim_steady_turn: F = 13.07 N, δa = −0.0123,
# δe = −0.0889, δr = −0.0093 rad; 10.8°/s), reached by raised cosines; a 0.1 rad aileron pulse rolls the
# aircraft in. Open loop, as a pilot's schedule: the bank then stays within 33–37° and the aircraft
# sinks 12 m in 20 s. fwemu check passes (T/W 0.98…1.31 against the rotors' 4.69).
name: aerosonde_level_turn
description: "Aerosonde coordinated level turn, ~33° bank (entry 29.6 m/s, 200 m), within the Alta X's envelope"
duration_s: 20.0
aircraft:
  params_file: ../../fwemu_drake/data/aerosonde.yaml
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
pilot:
  - {time_s: 1.0, shape: raised_cosine, duration_s: 0.4, aileron_rad: 0.1, rudder_rad: -0.00931362499}
  - {time_s: 1.2, shape: raised_cosine, duration_s: 3.0, elevator_rad: -0.0889132305, thrust_N: 13.068549}
  - {time_s: 1.75, shape: raised_cosine, duration_s: 0.4, aileron_rad: -0.0123287495}
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
