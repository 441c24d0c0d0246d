# The seed's test-rig shaft alone, free-free (von Groll, "Windmilling in Aero-Engines"):
#   section 5.2: "The shaft was 1m in length and 12mm in diameter and had no shoulders."
#   section 7.2: hammer test of the bare shaft; FE model of "a few Timoshenko beam elements, all of
#   equal diameter and material properties", density from the measured weight, E tuned so the
#   first 5 bending frequencies match the measured ones within 1 % (Figure 7.1).
# The seed prints neither the tuned E nor the density nor the measured frequencies, so nominal
# steel is used (E = 211 GPa, rho = 7810 kg/m^3, nu = 0.3; shaft mass 0.883 kg).
#
# 20 Timoshenko elements of 50 mm, no supports, axial and torsional DOFs left free: the six
# rigid-body modes have zero frequency (modal analyses drop them).
# Expected first five bending frequencies (each a y/z pair):
#   Euler-Bernoulli closed form (beta_n L)^2 sqrt(EI / (rho A L^4)) / (2 pi):
#     55.53, 153.06, 300.05, 496.00, 740.94 Hz
#   ROSS 2.3.0, 20 Timoshenko elements (shared/design/PEERS.md):
#     55.504, 152.89, 299.44, 494.39, 737.49 Hz
name: rig_shaft_free_free
description: >-
  Seed test-rig shaft (sections 5.2, 7.2): uniform steel shaft 1 m x 12 mm, 20 Timoshenko
  elements, free-free.
reference_speed: 0.0
speed_range: [0, 30 Hz]

materials:
  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}

spools:
  shaft: {speed_ratio: 1.0}

nodes:
  - line: {first_id: 1, count: 21, start: [0, 0, 0], end: [1.0, 0, 0]}   # every 50 mm

elements:
  - type: timoshenko_beam
    chain: {first: 1, last: 21}
    material: steel
    outer_diameter: 12 mm
    spool: shaft

outputs:
  end: {node: 1}              # hammer/response point at a free end
  middle: {node: 11}
