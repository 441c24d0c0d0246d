# Case (b) of tests/test_vs_ross.py: shaft with two discs on anisotropic, cross-coupled,
# damped bearings. ROSS twin (ROSS x, y, z = our y, z, x; ROSS kxx -> kyy, kyy -> kzz,
# kxy -> kyz, kyx -> kzy, likewise for c):
#   12 x ShaftElement(L=0.1, idl=0, odl=0.05, steel, shear_effects, rotary_inertia, gyroscopic)
#   DiskElement(4, m=15, Id=0.07, Ip=0.12), DiskElement(8, m=25, Id=0.14, Ip=0.25)
#   BearingElement(0,  kxx=1.5e7, kyy=1.0e7, kxy=5e5, kyx=-5e5, cxx=3000, cyy=2500, cxy=100, cyx=-80)
#   BearingElement(12, kxx=2.0e7, kyy=1.2e7, kxy=3e5, kyx=-4e5, cxx=3500, cyy=2800, cxy=50, cyx=-60)
name: ross_two_disc_anisotropic
description: 1.2 m x 50 mm shaft, discs at 0.4 m and 0.8 m, anisotropic cross-coupled bearings
spools:
  rotor: {speed_ratio: 1.0}
materials:
  # ROSS's `steel` (ross.materials.steel): E and G_s given, Poisson = E/(2 G_s) - 1
  steel: {E: 2.11e11, G: 8.12e10, nu: 0.29926108374384236, rho: 7810.0}

nodes:
  - line: {first_id: 0, count: 13, start: [0, 0, 0], end: [1.2, 0, 0]}
elements:
  - type: timoshenko_beam
    chain: {first: 0, last: 12}
    material: steel
    outer_diameter: 0.05
    spool: rotor
  - {type: disc, node: 4, mass: 15.0, Ip: 0.12, Id: 0.07, spool: rotor}
  - {type: disc, node: 8, mass: 25.0, Ip: 0.25, Id: 0.14, spool: rotor}
  - type: bearing
    nodes: [0]
    kyy: 1.5e7
    kzz: 1.0e7
    kyz: 5.0e5
    kzy: -5.0e5
    cyy: 3000.0
    czz: 2500.0
    cyz: 100.0
    czy: -80.0
  - type: bearing
    nodes: [12]
    kyy: 2.0e7
    kzz: 1.2e7
    kyz: 3.0e5
    kzy: -4.0e5
    cyy: 3500.0
    czz: 2800.0
    cyz: 50.0
    czy: -60.0
constraints:
  - {nodes: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12], dofs: [ux, rx]}
excitation:
  unbalance:
    - {node: 4, spool: rotor, me: 2.0e-4, phase: 0.0}
    - {node: 8, spool: rotor, me: 1.0e-4, phase: 90 deg}
outputs:
  disc_1: {node: 4}
  disc_2: {node: 8}
