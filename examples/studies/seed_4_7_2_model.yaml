# The 4-DOF rotor/stator of the seed's section 4.7.2 (von Groll, "Windmilling in Aero-Engines",
# contact-damping study, Figs 4.30-4.38), dimensional, with the parameters listed there:
#   eps_r = eps_s = 0, h = 0.3 mm, omega_r = 23.5 Hz, omega_s = 105 Hz, Omega = 9 Hz,
#   zeta_r = zeta_s = 0.03, m_r = 36 kg, m_s = 24 kg, mu = 0.5, k_c = 1e10 N/m^1.5,
#   Omega^2 m_r eps_m = 700 N
# Hertzian contact with damping in normal (c_n, seed 4.3) and tangential (c_t, 4.4) direction:
# ring_contact law hunt_crossley, f = k_c delta^1.5 (1 + 1.5 c_c delta') with the safeguard 4.7.
# Reading of the parameters (the section does not spell it out): omega_s = sqrt(k_s/m_s) (the
# stator's own frequency), zeta = c / (2 sqrt(k m)).
#   k_r = m_r (2 pi 23.5)^2 = 7.8487e5 N/m,  c_r = 2 zeta_r sqrt(k_r m_r) = 318.92 N s/m
#   k_s = m_s (2 pi 105)^2  = 1.04457e7 N/m, c_s = 2 zeta_s sqrt(k_s m_s) = 950.02 N s/m
#   m e = 700 N / (2 pi 9 Hz)^2 = 0.218907 kg m
name: seed_4_7_2
description: Seed section 4.7.2 4-DOF rotor/stator with Hertzian contact (c_n, c_t study)
reference_speed: 9 Hz
speed_range: [0.0, 30 Hz]
spools:
  shaft: {speed_ratio: 1.0}
nodes:
  - {id: 1, x: 0.0}
  - {id: 2, x: 0.0}
elements:
  - {type: point_mass, name: rotor_mass, node: 1, mass: 36.0, dofs: [uy, uz]}
  - {type: bearing, name: rotor_shaft, nodes: [1], k: 7.8487e5, c: 318.92}
  - type: stator_suspension
    name: stator
    node: 2
    directions: [uy, uz]
    ky: 1.04457e7
    kz: 1.04457e7
    cy: 950.02
    cz: 950.02
    mass: 24.0
  - type: ring_contact
    name: rub
    spool: shaft
    rotor_node: 1
    stator_node: 2
    law: hunt_crossley
    k_c: 1.0e10
    c_c: 0.0        # c_n [s/m]
    c_t: 0.0        # c_t [s/m]
    mu: 0.5
    clearance: 0.3 mm
excitation:
  unbalance:
    - {node: 1, spool: shaft, me: 0.218907, phase: 0 deg}
outputs:
  rotor: {node: 1}
  stator: {node: 2}
