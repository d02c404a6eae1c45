# A small sweep that runs in under a minute from the repository root:
#   fwemu sweep scenarios/sweeps/loop_offsets.yaml --workers 2
# The loop in fast mode from 20 random initial offsets of the multicopter (σ = 0.2 m on each axis), with
# the camera error after the 3 s transient recorded per run.
name: loop_offsets
scenario: ../loop.yaml
runs: 20
seed: 0
simulation_mode: fast
set:
  - "transient_s: 3.0"
parameters:
  multicopter.initial_position_offset_m: {normal: [[0, 0, 0], [0.2, 0.2, 0.2]]}
