# Case (c) of tests/test_vs_ross.py: ROSS's own `ross.rotor_assembly.rotor_example()`
# (ross-rotordynamics 2.3.0), rebuilt in our format:
#   6 x ShaftElement(0.25, idl=0, odl=0.05, steel, shear_effects, rotary_inertia, gyroscopic)
#   DiskElement.from_geometry(n=2 and 4, steel, width=0.07, i_d=0.05, o_d=0.28)
#   BearingElement(0 and 6, kxx=1e6, kyy=0.8e6, cxx=0)       -- undamped
# ROSS kxx (its x) -> our kyy, ROSS kyy (its y) -> our kzz.
name: ross_rotor_example
description: ROSS rotor_example() -- 1.5 m x 50 mm shaft, two discs, undamped anisotropic bearings
spools:
  rotor: {speed_ratio: 1.0}
materials:
  # ROSS's `steel` (ross.materials.steel): E and G_s given, Poisson = E/(2 G_s) - 1
  steel: {E: 2.11e11, G: 8.12e10, nu: 0.29926108374384236, rho: 7810.0}

nodes:
  - line: {first_id: 0, count: 7, start: [0, 0, 0], end: [1.5, 0, 0]}
elements:
  - type: timoshenko_beam
    chain: {first: 0, last: 6}
    material: steel
    outer_diameter: 0.05
    spool: rotor
  - {type: disc, node: 2, material: steel, outer_diameter: 0.28, inner_diameter: 0.05, width: 0.07, spool: rotor}
  - {type: disc, node: 4, material: steel, outer_diameter: 0.28, inner_diameter: 0.05, width: 0.07, spool: rotor}
  - {type: bearing, nodes: [0], kyy: 1.0e6, kzz: 0.8e6}
  - {type: bearing, nodes: [6], kyy: 1.0e6, kzz: 0.8e6}
constraints:
  - {nodes: [0, 1, 2, 3, 4, 5, 6], dofs: [ux, rx]}
excitation:
  unbalance:
    - {node: 3, spool: rotor, me: 1.0e-4, phase: 30 deg}
outputs:
  mid: {node: 3}
