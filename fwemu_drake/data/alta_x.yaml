# Freefly Alta X with a two-axis camera gimbal, the paper's Table I.
name: alta_x
mass_kg: 10.6
inertia_diagonal_kg_m2: [0.48, 0.48, 0.41]
gravity_m_s2: 9.81
# Published maximum gross take-off weight: reported against, never enforced.
max_takeoff_mass_kg: 34.9
