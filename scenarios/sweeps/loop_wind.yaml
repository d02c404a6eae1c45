# The sweep of docs/sweeps.md, as written there: the loop with rotor drag in a random wind, with and without
# the wind observer (200 runs; about 20 minutes on two workers).
name: loop_wind                       # names the default folder, results/sweeps/<name>/
scenario: ../loop.yaml                # the base scenario, from the sweep file's folder
runs: 200
seed: 1
set:                                  # applied to every run first, as fwemu run --set
  - "multicopter: {drag: rotor}"
simulation_mode: auto                 # auto (the default) | python | fast
parameters:                           # scenario field: one distribution
  multicopter.wind_velocity_m_s[0]: {uniform: [-5, 5]}
  multicopter.initial_position_offset_m: {normal: [[0, 0, 0], [0.1, 0.1, 0.1]]}
  multicopter.turbulence.seed: {integers: [0, 1000000]}
  controller.wind_observer_poles: {choice: [[], [-4, -4, -4, -4]]}
metrics: [wind_estimate_error_max_after_transient_m_s]   # more columns from metrics.json
