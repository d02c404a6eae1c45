# The Aerosonde UAV (fwemu_drake/data/aerosonde.yaml) trimmed straight and level at 29.6 m/s and 200 m
# (δe = −0.05 rad), for `fwemu fly`: within the Alta X's 34.4 m/s, with the aircraft's second-order input
# actuators, so that the pilot's held commands keep the reference exact. No pilot list: the pilot flies it.
# duration_s is the longest a segment of a live session lasts (an hour). RK3 at fixed 20 ms steps, the
# pilot's read period, logged at each: python mode then flies it at about 5.8 times real time on this machine,
# with room for the browser and the cameras' renders, and the camera error stays near 1e-7 m (1.5e-9 m at 5 ms).
name: aerosonde_live
description: "Aerosonde trimmed level at 29.6 m/s and 200 m, flown live (fwemu fly)"
duration_s: 3600.0
aircraft:
  params_file: ../../fwemu_drake/data/aerosonde.yaml
  initial_position_m: [0.0, 0.0, 200.0]
  trim_elevator_rad: -0.05
  camera_lever_arm_m: [1.0, 0.0, 0.3]
  actuators: true
log_period_s: 0.02
simulator_config:
  integration_scheme: runge_kutta3
  use_error_control: false
  max_step_size: 0.02
