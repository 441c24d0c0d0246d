# Seed test rig, set-up A: rigid disc, medium stator support (von Groll, "Windmilling in
# Aero-Engines", Table 6.1), as a rotor + stator model with the disc/stator rub.
#
# Table 6.1, set-up A:  m_r = 3.3 kg, m_s = 6.6 kg, omega_r = 17.1 Hz, omega_s = 24.0 Hz,
#                     gamma_m = 2.0, gamma_s = 4.0, omega_rs ~ 22 Hz
# In the rig tables omega_s is the stator's OWN frequency sqrt(k_s/m_s) (not the hybrid
# sqrt(k_s/m_r) of eqs 2.14-2.15), and gamma_s = k_s/k_r with k_r = m_r (2 pi omega_r)^2:
#   k_r = 38095 N/m, k_s = m_s (2 pi omega_s)^2 = 150081 N/m, k_s/k_r = 3.94 (table 4.0),
#   omega_s/omega_r = sqrt(gamma_s/gamma_m) = 1.414 (table 24.0/17.1 = 1.404).
# Expected:  omega_r = 17.1 Hz, omega_s = 24.0 Hz, omega_rs ~ 22 Hz (table);
#   eq 2.17 from the table's own numbers: omega_rs = sqrt((k_r + k_s)/(m_r + m_s)) = 21.9 Hz.
# This model gives (speed 0, tests/test_models.py): rotor 1st bending 17.10 Hz (modal mass at
#   the disc 3.246 kg vs m_r = 3.3 kg), 2nd/3rd 91.6/128.6 Hz; stator 24.00 Hz; with a
#   stiff link (100 k_r) disc-stator the in-phase mode at 21.96 Hz.
#
# Geometry. From the seed: shaft 1 m x 12 mm, no shoulders (5.2); disc at mid-span between two
# bearings (Figure 5.3; the 84-DOF rig FE model of 7.3 has "a rigid disc located at the mid-span
# position"); rotor mass varied by adding weights to the disc, stator stiffness by the free length
# of four 10 mm suspension bars (5.1, 5.2); a cylindrical roller bearing (non-locating) near the
# motor coupling and a self-aligning ball bearing (locating) at the other end (5.2). The seed
# gives no span, bearing positions, disc dimensions, bearing stiffness or rig damping, so these
# are CHOSEN here:
#   - x = 0 at the motor coupling; bearings at x = 125 mm and 775 mm (span 650 mm), disc at
#     450 mm. The span sets k_r: 650 mm gives 37.4 kN/m vs the tables' m_r (2 pi omega_r)^2 =
#     37.7-38.1 kN/m (the same rotor in A-F to within 1 %). The unequal overhangs (125/225 mm)
#     put set-up C/F's 2nd and 3rd bending modes at 69.0/112 Hz, near the 69/116 Hz the seed
#     quotes for its rig FE model in 7.3 (which set-up that was is not said).
#   - bearings: radial 1e7 N/m each, no tilt stiffness (self-aligning: pinned), undamped;
#     adaptor sleeves/collets (7.2) and the measurement disc (6.2) are not modelled.
#   - disc: rigid, mass tuned so that the 1st bending frequency is omega_r; Ip, Id of a solid
#     steel disc 200 mm in diameter, 11.7 mm wide (base disc + added weights).
#   - damping: the seed measured modal damping (7.2) but prints no value; Table 4.1's defaults
#     are used, as in the seed's 4-DOF model (2.12-2.13): a rotor damper c_r at the disc
#     giving zeta_r = 0.05 on the 1st rotor mode (c_r = 2 zeta_r omega_r m_modal), and
#     zeta_s = 0.07 on the stator's own mode (c_s = 2 zeta_s sqrt(k_s m_s)). The higher shaft
#     modes are left undamped (stiffness-proportional shaft damping, beta = 2 zeta_r/omega_r,
#     would put real eigenvalues near -beta omega_max^2 ~ -1e9 rad/s into the model, against
#     1e6 rad/s for its highest undamped mode: a needlessly stiff system).
#   - lateral model, as the seed's 84-DOF rig FE model: ux and rx held at every shaft node.
#   - unbalance m e = 1e-3 kg m (10 g at 100 mm; the seed gives no value): eccentricity
#     0.30 mm, i.e. a free-rotor resonance amplitude e/(2 zeta_r) of 3.0 mm against the
#     rig's clearance h = 1.7-2.2 mm (Figures 6.4, 6.5); phase 90 deg as eps_m of Table 4.1.
# Contact: element `rub`, a ring_contact between the disc rim (rotor node 19, spool `shaft`) and
# the stator ring (node 101) in the plane x = 450 mm (Figure 5.3; seed 2.1, 2.2, 2.10, 2.19):
#   - h = 2.2 mm: the set-up A run of Figure 6.5 (orbits, "setup A, h = 2.2 mm");
#   - eps_s = 0: no stator offset is stated for set-up A (ASSUMED concentric);
#   - k_c = 100 k_r = 3.81e+06 N/m with k_r = m_r (2 pi omega_r)^2 = 38095 N/m of Table 6.1:
#     ASSUMED, the seed prints no rig contact stiffness ("set to orders of magnitude higher than
#     the rotor shaft" stiffness, 2.2); linear law (2.2), no contact damping (c_c = 0, Table 4.1);
#   - mu = 0.1: ASSUMED, Table 4.1's default (dry aluminium on aluminium, 6.3.4; the seed calls the
#     friction coefficient uncertain, 7.4.1), acting on rotor and stator (2.19);
#   - no rotor offset (eps_r = 0).
name: rig_setup_A
description: >-
  Seed rig set-up A (Table 6.1): 1 m x 12 mm steel shaft, rigid disc at mid-span,
  medium stator support; m_r = 3.3 kg, m_s = 6.6 kg, omega_r = 17.1 Hz, omega_s = 24.0 Hz,
  omega_rs ~ 22 Hz.
reference_speed: 17.1 Hz         # omega_r, the rotor's critical speed
speed_range: [0, 30 Hz]         # the rig was run up to 30 Hz (Figure 6.4)

materials:
  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}

spools:
  shaft: {speed_ratio: 1.0}

nodes:
  # shaft: 41 nodes every 25 mm; bearing 1 = node 6 (x = 125 mm), disc = node 19 (450 mm),
  # bearing 2 = node 32 (775 mm)
  - line: {first_id: 1, count: 41, start: [0, 0, 0], end: [1.0, 0, 0]}
  - {id: 101, x: 0.45}           # stator ring centre, in the disc plane

elements:
  - type: timoshenko_beam
    name: shaft
    chain: {first: 1, last: 41}
    material: steel
    outer_diameter: 12 mm
    spool: shaft
  - {type: disc, name: disc, node: 19, mass: 2.878, Ip: 0.01439, Id: 0.007228, spool: shaft}
  # rotor damping c_r of eq 2.12 (non-rotating, to ground): zeta_r = 0.05 on the 1st mode
  - {type: bearing, name: rotor_damping, nodes: [19], c: 34.88}
  - {type: bearing, name: roller_bearing, nodes: [6], k: 1.0e7}
  - {type: bearing, name: ball_bearing, nodes: [32], k: 1.0e7}
  # stator: m_s = 6.6 kg on k_s = m_s (2 pi 24.0 Hz)^2 (for scale: four 10 mm steel bars,
  # clamped-guided, of free length 0.32 m), c_s = 2 (0.07) sqrt(k_s m_s)
  - type: stator_suspension
    name: stator
    node: 101
    directions: [uy, uz]
    ky: 1.5008e5
    kz: 1.5008e5
    cy: 139.3
    cz: 139.3
    mass: 6.6
  # disc/stator rub (see the header): gap 2.2 mm, stator offset 0, k_c = 100 k_r, mu = 0.1
  - type: ring_contact
    name: rub
    spool: shaft
    rotor_node: 19
    stator_node: 101
    law: linear
    k_c: 3.8100e+06
    c_c: 0.0
    mu: 0.1
    friction_on_stator: true
    clearance: 2.2 mm
    stator_offset: 0
    stator_offset_phase: 0 deg

constraints:
  - nodes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
            22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41]
    dofs: [ux, rx]

excitation:
  unbalance:
    - {node: 19, spool: shaft, me: 1.0e-3, phase: 90 deg}

outputs:
  rotor: {node: 19}            # disc centre
  stator: {node: 101}
