# The Aerosonde UAV (fwemu_drake/data/aerosonde.yaml) trimmed straight and level at 29.6 m/s and 200 m
# (δe = −0.05 rad), for `fwemu fly`: within the Alta X's 34.4 m/s, with the aircraft's second-order input
# actuators, so that the pilot's held commands keep the reference exact. No pilot list: the pilot flies it.
# duration_s is the longest a segment of a live session lasts (an hour).
name: aerosonde_live
description: "Aerosonde trimmed level at 29.6 m/s and 200 m, flown live (fwemu fly)"
duration_s: 3600.0
aircraft:
  params_file: ../../fwemu_drake/data/aerosonde.yaml
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
  actuators: true
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.005
