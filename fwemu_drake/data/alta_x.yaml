# Freefly Alta X with a two-axis camera gimbal, the paper's Table I.
name: alta_x
mass_kg: 10.6
inertia_diagonal_kg_m2: [0.48, 0.48, 0.41]
gravity_m_s2: 9.81
# Published maximum gross take-off weight: reported against, never enforced.
max_takeoff_mass_kg: 34.9
# The rotors, the gimbal's limits and the speed limit (fwemu check). Freefly publishes no rotor data;
# each number below is an assumption, with its reasoning:
# - count 4, in an X: the Alta X is a quadcopter.
# - arm_length_m 0.68: half a motor-to-motor diagonal of ~1.36 m, which 33-inch (0.84 m) rotors need so
#   that neighbours (0.96 m apart) clear each other.
# - max_thrust_N 122 per rotor: hovering at the published maximum take-off mass (342 N, the lower
#   bound) at 70 % of the maximum, the margin heavy-lift multicopters keep for control: 342/0.7/4.
# - torque_per_thrust_m 0.05: k_Q/k_T = (C_P/C_T) D/(2π) with the static C_P/C_T ≈ 0.4 of large
#   propellers and D = 0.84 m.
# - motor_time_constant_s 0.05: the 30–80 ms of large outrunners turning 33-inch rotors.
# - gimbal roll ±80°, pitch −120…+30°, 300 deg/s: a cinema gimbal's stops (the two-axis gimbal locks at
#   ±90° roll) and its rate.
# - max_speed_m_s 34.4: Freefly publishes none; this is the level-flight speed at which the weight and the
#   drag below take all four rotors' 488 N (fwemu_drake.run.feasibility.drag_limited_speed_m_s; a test holds
#   this number to it). No faster flight can be held, with or without a scenario's drag.
max_speed_m_s: 34.4
# The largest body rate (an assumption): PX4's default rate limits for multicopters (MC_ROLLRATE_MAX and
# MC_PITCHRATE_MAX 220 deg/s), which a heavy-lift vehicle keeps or lowers. No tilt limit is stated: the
# emulation commands torques and rates, not PX4's tilt-limited attitude setpoints.
max_body_rate_deg_s: 220.0
rotors:
  count: 4
  arm_length_m: 0.68
  first_rotor_azimuth_deg: 45.0
  first_rotor_spin: 1
  torque_per_thrust_m: 0.05
  min_thrust_N: 0.0
  max_thrust_N: 122.0
  motor_time_constant_s: 0.05
gimbal_limits:
  roll_range_deg: [-80.0, 80.0]
  pitch_range_deg: [-120.0, 30.0]
  max_rate_deg_s: 300.0
# Drag (docs/model.md), in body axes; 'drag_model' (or a scenario's 'multicopter.drag') switches it on.
# Freefly publishes none. Rotor drag D u (Faessler et al., RA-L 2018) is scaled from rotorpy's AscTec
# Hummingbird (hummingbird_params.py: k_d 1.19e-4 kg/rad, k_z 2.32e-4 kg/rad, k_eta 5.57e-6 N s², 0.10 m
# rotors, 0.5 kg): its rotor drag per newton of thrust at hover (ω = 469 rad/s) is 0.0455 s/m in x, y and
# 0.0888 s/m in z. Blade-flapping and induced drag make that ratio scale as 1/(ΩR), the hover tip speed:
# 46.9 m/s there, 54.5 m/s here (33-inch rotors, C_T = T/(ρ n² D⁴) ≈ 0.1 as the Hummingbird's 0.11, 26 N
# each at 10.6 kg: 1240 rpm). So D = (0.0455, 0.0455, 0.0888) · 46.9/54.5 · m g = (4.08, 4.08, 7.95) N per m/s,
# held at its hover value (an assumption: rotor drag grows with rotor speed).
# Body drag |u| C u (rotorpy's parasitic drag): C = ½ ρ C_D A with C_D ≈ 1 and the frame, gimbal and camera's
# area seen from the front (≈ 0.15 m²) and from above (≈ 0.3 m²): an assumption.
# Translational lift k_h (u_x² + u_y²) along b3 (Faessler et al.'s thrust model, 'drag_model: rotor_and_lift'):
# not identified for the Alta X, so zero here; a flight test's k_h (N per (m/s)²) goes in its place.
drag_model: none
drag:
  rotor_kg_s: [4.08, 4.08, 7.95]
  body_kg_m: [0.09, 0.09, 0.18]
  translational_lift_kg_m: [0.0]
