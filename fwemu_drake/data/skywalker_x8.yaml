# The Skywalker X8 flying wing of Gryte, Hann, Alam, Roháč, Johansen and Fossen, "Aerodynamic modeling of the
# Skywalker X8 fixed-wing UAV" (ICUAS 2018), with the coefficients its first author publishes as the paper's
# model: github.com/krisgry/x8, commit 8bfb2d9 (2018-06-14), x8_param.mat, read at full precision. A 2.1 m,
# 3.4 kg wing trimmed at 18 m/s (simX8.m), slow and light enough for the Alta X (docs/envelope.md).
# The repository's README states three changes from the paper's wind-tunnel values, kept here: C_n_r six times
# XFLR's, C_ell_0 = C_n_0 = C_Y_0 = 0 by symmetry, and C_m_0, C_m_alpha, C_m_delta_e fitted to flight tests.
# Its drag polar is quadratic in α, β and δe (forces.m): C_D = C_D_0 + C_D_alpha α + C_D_alpha_squared α²
# + C_D_beta β + C_D_beta_squared β² + C_D_delta_e_squared δe². It has elevons and no rudder: δa and δe are the
# elevons' half-difference and mean, and every δr term is 0. Not modelled: PyFly's stall blending (M = 50,
# α0 = 0.267), the propeller (the thrust F is the input) and the surfaces' rate limit.
name: skywalker_x8
mass_kg: 3.364
# The inertia is not [KG]'s. Its README calls its values "based on very rough initial tests", and they are not a
# rigid body's: J = [[1.229, 0, −0.9343], [0, 0.1702, 0], [−0.9343, 0, 0.8808]] has principal moments 0.105,
# 0.170 and 2.005 kg m², and 0.105 + 0.170 < 2.005 breaks the triangle inequality every mass distribution keeps
# (this loader refuses it by name; tests/test_params.py). The values here are those of NTNU's fcat toolkit for
# the same wing (its SkywalkerX8Constants: I_xx 0.340, I_yy 0.165, I_zz 0.400, I_xz −0.031 as the tensor's
# element, so J_xz = +0.031 in this file's Beard & McLain sign). The source of its numbers is not stated.
inertia_diagonal_kg_m2: [0.340, 0.165, 0.400]
inertia_xz_kg_m2: 0.031
wingspan_m: 2.1
wing_area_m2: 0.75
mean_chord_m: 0.35714285714285715
# Not in the sources, an assumption: the fastest speed the model is used at, well above the trims the sources
# compute (12-25 m/s).
max_speed_m_s: 30.0
# Not in the source, derived: the repository's propeller model (forces.m) at full throttle and 18 m/s,
# ½ ρ S_prop C_prop k_motor (k_motor − V) = ½ · 1.225 · 0.10179 · 1 · 40 · (40 − 18) = 54.9 N.
max_thrust_N: 55.0
# The elevons' ±30° (PyFly's pyfly_config.json allows −30° to +35°; the JSBSim model ±30°), for δa and δe each;
# the rudder's entry bounds an input with no effect.
max_deflection_rad: [0.5236, 0.5236, 0.5236]
air_density_kg_m3: 1.225
gravity_m_s2: 9.81
aero:
  C_L_0: 0.08673556671610734
  C_L_alpha: 4.020328244000679
  C_L_q: 3.87
  C_L_delta_e: 0.2780736201734713
  C_D_0: 0.01970001181915082
  C_D_alpha: 0.07909146315766297
  C_D_alpha_squared: 1.0554699867680841
  C_D_beta: -0.005842980345415388
  C_D_beta_squared: 0.14781193079241584
  C_D_p: 0.0
  C_D_q: 0.0
  C_D_delta_e: 0.0
  C_D_delta_e_squared: 0.06334739678180232
  C_m_0: 0.02275
  C_m_alpha: -0.4629
  C_m_q: -1.3012370370370372
  C_m_delta_e: -0.2292
  C_Y_beta: -0.22387215700254048
  C_Y_p: -0.13735505263157893
  C_Y_r: 0.08386876842105263
  C_Y_delta_a: 0.043276402502774876
  C_Y_delta_r: 0.0
  C_ell_beta: -0.08489628639662417
  C_ell_p: -0.40419799999999995
  C_ell_r: 0.055520599999999996
  C_ell_delta_a: 0.12018814125782745
  C_ell_delta_r: 0.0
  C_n_beta: 0.0283
  C_n_p: 0.004365511578947368
  C_n_r: -0.07200000000000001
  C_n_delta_a: -0.00339
  C_n_delta_r: 0.0
# The input actuators of PyFly's configuration (pyfly_config.json) for this aircraft: the elevons second order
# at ω0 = 100 rad/s, ζ = 1.71 (their rate limit of 200°/s is not modelled); the throttle first order with
# τ = 0.2 s, here two poles at 10 rad/s (ω_n = 10, ζ = 1), whose delays sum to the same 0.2 s.
actuators:
  natural_frequency_rad_s: [10.0, 100.0, 100.0, 100.0]
  damping_ratio: [1.0, 1.71, 1.71, 1.71]
