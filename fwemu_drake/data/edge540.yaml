# Zivko Edge 540 (Red Bull), the paper's Table I. Beard–McLain coefficient layout
# (first edition); C_Y0 = C_l0 = C_n0 = 0 are left at their defaults.
name: edge540
mass_kg: 530.0
inertia_diagonal_kg_m2: [2419.0, 2133.0, 4552.0]
inertia_xz_kg_m2: 0.0
wingspan_m: 7.40
wing_area_m2: 9.10
mean_chord_m: 1.23
max_speed_m_s: 118.0
# Not in the paper's Table I, assumptions: the thrust (N) of its 340 hp engine's propeller at full power, about
# its weight (aerobatic aircraft of its class climb vertically), and the surfaces' throws of ±0.6 rad (34°), the
# linear model's range (real aerobatic throws reach 30–40°).
max_thrust_N: 5500.0
max_deflection_rad: [0.6, 0.6, 0.6]
air_density_kg_m3: 1.225
gravity_m_s2: 9.81
aero:
  C_L_0: 0.20
  C_L_alpha: 4.0
  C_L_q: 0.0
  C_L_delta_e: -0.36
  C_D_0: 0.03
  C_D_alpha: 0.04
  C_D_p: 0.0
  C_D_q: 0.0
  C_D_delta_e: 0.0
  C_m_0: -0.01
  C_m_alpha: -0.5
  C_m_q: -3.6
  C_m_delta_e: -0.5
  C_Y_beta: -0.98
  C_Y_p: 0.0
  C_Y_r: 0.0
  C_Y_delta_a: 0.0
  C_Y_delta_r: -0.17
  C_ell_beta: -0.12
  C_ell_p: -0.26
  C_ell_r: 0.14
  C_ell_delta_a: 0.08
  C_ell_delta_r: 0.105
  C_n_beta: 0.25
  C_n_p: 0.022
  C_n_r: -0.35
  C_n_delta_a: 0.06
  C_n_delta_r: -0.032
# The inputs' actuators: u'' = w_n^2 (u_cmd - u) - 2 zeta w_n u' per channel, order
# [thrust, aileron, elevator, rudder]. Plausible values, not measured on an Edge 540 (whose
# surfaces are cable-driven by the pilot and whose engine is a Lycoming AEIO-540 with a
# constant-speed propeller):
# - surfaces: w_n = 20 rad/s, zeta = 0.7, the bandwidth of the first-order 20.2 rad/s surface
#   actuators of Stevens, Lewis & Johnson, "Aircraft Control and Simulation" (3rd ed., 2016),
#   F-16 model; 10-90 % rise in ~0.11 s, about how fast an aerobatic pilot moves the stick to
#   full deflection;
# - thrust: w_n = 5 rad/s, zeta = 1 (no overshoot), 10-90 % rise in ~0.67 s: a piston engine's
#   manifold pressure and propeller governor settle in about a second; the same book's F-16
#   engine lag runs at 1-5 1/s.
actuators:
  natural_frequency_rad_s: [5.0, 20.0, 20.0, 20.0]
  damping_ratio: [1.0, 0.7, 0.7, 0.7]
