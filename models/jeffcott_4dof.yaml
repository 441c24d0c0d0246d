# The seed's 4-DOF Jeffcott rotor + stator (von Groll, "Windmilling in Aero-Engines", section 2.5,
# eqs 2.12-2.15; Figure 1.4) with the default parameters of Table 4.1, nondimensional:
#
#   rotor  (2.12):  m_r r_r'' + c_r r_r' + k_r r_r = -f_c + Omega^2 m_r eps_m e^{i Omega t}
#   stator (2.13):  m_s r_s'' + c_s r_s' + k_s r_s =  f_c
#
# with r = uy + i uz, and the seed's parameters (2.14-2.15)
#   omega_r^2 = k_r/m_r = 1        zeta_r = omega_r c_r / (2 k_r) = 0.05  ->  c_r = 0.1
#   gamma_m = m_s/m_r = 0.5        gamma_k = k_s/k_r = 2
#   omega_s^2 = k_s/m_r = gamma_k omega_r^2 = 2   (the seed's "hybrid" definition: referred to
#                                                  m_r, not m_s, so that gamma_m = 0 is allowed)
#   zeta_s = omega_s c_s / (2 k_s) = 0.07  ->  c_s = 2 zeta_s k_s / omega_s = 0.14 sqrt(2)
# (the stator's own undamped frequency is sqrt(k_s/m_s) = 2 rad/s and its own damping ratio
#  c_s / (2 sqrt(k_s m_s)) = zeta_s sqrt(m_r/m_s) = 0.0990).
#
# Contact (Table 4.1; seed 2.1, 2.2, 2.10, 2.14-2.15, 2.19): element `rub`, a ring_contact between
# the rotor ring (node 1) and the stator ring (node 2) on spool `shaft`: linear law (2.2),
# gamma_c = k_c/k_r = 20 -> k_c = 20, contact damping c_c = 0, Coulomb friction mu = 0.1 acting on
# rotor AND stator (the seed's variant 2.19: f_c = (1 + i mu) f_n e^{i psi} on the stator, its
# opposite on the rotor; `friction_on_stator: false` gives Isaksson's 2.20), clearance h = 2,
# no offsets eps_r = eps_s = 0; eps_m = 1 e^{i pi/2} is the unbalance below. Not in the model:
# the sweep rate Omega' = 0.001 rad/s^2 of Table 4.1 (a solver setting, windmill_fe.solvers.time).
# In full annular rub the in-phase frequency tends to omega_rs = omega_r sqrt((1 + gamma_k)/
# (1 + gamma_m)) = sqrt(2) rad/s (eq 2.17, gamma_c -> inf); with gamma_c = 20 as a linear spring
# (no friction, undamped) it is 1.40258 rad/s, 0.82 % lower.
# Linear analyses (modal, campbell, unbalance) use the linear elements only; the contact enters
# the nonlinear solvers (windmill_fe.problem.nonlinear.NonlinearProblem), e.g. `--set elements[3].mu=0.2`.
name: jeffcott_4dof
description: >-
  Seed 4-DOF Jeffcott rotor + stator with ring contact (eqs 2.12-2.15, Table 4.1),
  nondimensional: omega_r = 1, zeta_r = 0.05, zeta_s = 0.07, gamma_m = 0.5, gamma_k = 2,
  eps_m = 1 at 90 deg; contact `rub`: gamma_c = 20, c_c = 0, mu = 0.1, h = 2.
reference_speed: 1.0          # Omega = omega_r [rad/s]
speed_range: [0.0, 3.0]       # [rad/s], the range of the seed's chapter 4 plots

spools:
  shaft: {speed_ratio: 1.0}

nodes:
  - {id: 1, x: 0.0}           # rotor (disc centre), r_r
  - {id: 2, x: 0.0}           # stator, r_s (same axial plane)

elements:
  # rotor: m_r = 1 on a massless shaft of stiffness k_r = 1, damping c_r = 2 zeta_r k_r / omega_r
  - {type: point_mass, name: rotor_mass, node: 1, mass: 1.0, dofs: [uy, uz]}
  - {type: bearing, name: rotor_shaft, nodes: [1], k: 1.0, c: 0.1}
  # stator: m_s = gamma_m m_r = 0.5, k_s = gamma_k k_r = 2, c_s = 0.14 sqrt(2)
  - type: stator_suspension
    name: stator
    node: 2
    directions: [uy, uz]
    ky: 2.0
    kz: 2.0
    cy: 0.1979898987322333
    cz: 0.1979898987322333
    mass: 0.5
  # rotor/stator rub (Table 4.1): k_c = gamma_c k_r = 20, c_c = 0, mu = 0.1 on rotor and stator
  # (2.19), gap h = 2, eps_r = eps_s = 0
  - type: ring_contact
    name: rub
    spool: shaft
    rotor_node: 1
    stator_node: 2
    law: linear
    k_c: 20.0
    c_c: 0.0
    mu: 0.1
    friction_on_stator: true
    clearance: 2.0
    rotor_offset: 0.0
    stator_offset: 0.0

excitation:
  unbalance:
    # m e = m_r |eps_m| = 1, eps_m = 1 e^{i pi/2} (Table 4.1)
    - {node: 1, spool: shaft, me: 1.0, phase: 90 deg}

outputs:
  rotor: {node: 1}            # r_r = uy + i uz (radial displacement |r_r| of the rotor ring)
  stator: {node: 2}           # r_s (|r_s|: the stator ring centre)
