# Case (a) of tests/test_vs_ross.py: uniform shaft on two isotropic, damped bearings.
# ROSS twin (ROSS axes x, y, z = our y, z, x):
#   15 x ShaftElement(L=0.1, idl=0, odl=0.06, steel, shear_effects, rotary_inertia, gyroscopic)
#   BearingElement(0 and 15, kxx=1e7, cxx=1e3)   (kyy = kxx, cyy = cxx by ROSS's defaults)
name: ross_uniform_shaft
description: 1.5 m x 60 mm steel shaft, 15 Timoshenko elements, bearings at both ends
spools:
  rotor: {speed_ratio: 1.0}
materials:
  # ROSS's `steel` (ross.materials.steel): E and G_s given, Poisson = E/(2 G_s) - 1
  steel: {E: 2.11e11, G: 8.12e10, nu: 0.29926108374384236, rho: 7810.0}

nodes:
  - line: {first_id: 0, count: 16, start: [0, 0, 0], end: [1.5, 0, 0]}
elements:
  - type: timoshenko_beam
    chain: {first: 0, last: 15}
    material: steel
    outer_diameter: 0.06
    spool: rotor
  - {type: bearing, nodes: [0], k: 1.0e7, c: 1.0e3}
  - {type: bearing, nodes: [15], k: 1.0e7, c: 1.0e3}
constraints:
  # lateral model: ROSS's axial and torsional DOFs are uncoupled from the lateral ones in a
  # straight rotor; the test drops ROSS's axial/torsional modes instead
  - {nodes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15], dofs: [ux, rx]}
excitation:
  unbalance:
    - {node: 7, spool: rotor, me: 1.0e-4, phase: 0.0}
outputs:
  probe: {node: 7}
