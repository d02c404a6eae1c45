# The Aerosonde UAV of Beard & McLain, "Small Unmanned Aircraft: Theory and Practice" (Princeton, 2012),
# with the coefficients its authors' group publishes in byu-magicc/vtolsim (parameters/
# aerosonde_parameters.py): a 2.9 m, 11 kg fixed-wing UAV cruising at 25 m/s, slow enough for the Alta X
# (docs/feasibility.md). The model here is the Edge 540's linear one: the book's stall blending (M = 50,
# α0 = 0.47) and its propeller model are left out (the thrust F is the input).
name: aerosonde
mass_kg: 11.0
inertia_diagonal_kg_m2: [0.8244, 1.135, 1.759]
inertia_xz_kg_m2: 0.1204
wingspan_m: 2.8956
wing_area_m2: 0.55
mean_chord_m: 0.18994
# Not in the source, an assumption: the dive speed of a 25 m/s UAV, which bounds the model's use.
max_speed_m_s: 45.0
# Not in the source, assumptions: the thrust (N) of its 1.2 kW engine's propeller at full power, about half its
# weight; the surfaces' throws of ±0.6 rad (34°), the linear model's range (the book's autopilot saturates at 45°).
max_thrust_N: 60.0
max_deflection_rad: [0.6, 0.6, 0.6]
air_density_kg_m3: 1.2682
gravity_m_s2: 9.81
aero:
  C_L_0: 0.23
  C_L_alpha: 5.61
  C_L_q: 7.95
  C_L_delta_e: 0.13
  C_D_0: 0.043
  C_D_alpha: 0.03
  C_D_p: 0.0
  C_D_q: 0.0
  C_D_delta_e: 0.0135
  C_m_0: 0.0135
  C_m_alpha: -2.74
  C_m_q: -38.21
  C_m_delta_e: -0.99
  C_Y_beta: -0.98
  C_Y_p: 0.0
  C_Y_r: 0.0
  C_Y_delta_a: 0.075
  C_Y_delta_r: 0.19
  C_ell_beta: -0.13
  C_ell_p: -0.51
  C_ell_r: 0.25
  C_ell_delta_a: 0.17
  C_ell_delta_r: 0.0024
  C_n_beta: 0.073
  C_n_p: 0.069
  C_n_r: -0.095
  C_n_delta_a: -0.011
  C_n_delta_r: -0.069
# The inputs' actuators, as the Edge 540's (plausible, not measured): servos at 20 rad/s, ζ = 0.7; the
# electric motor's thrust at 5 rad/s, ζ = 1.
actuators:
  natural_frequency_rad_s: [5.0, 20.0, 20.0, 20.0]
  damping_ratio: [1.0, 0.7, 0.7, 0.7]
