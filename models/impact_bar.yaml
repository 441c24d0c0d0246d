# Free-free rectangular steel bar of the LADISK hammer test (shared/data/ladisk-beam-impact):
# material, cross-section and the accelerometer are not documented, so this model ASSUMES
#   length 300 mm (the README: roughly 25-30 cm), width 20 mm, steel rho = 7850 kg/m^3, nu = 0.3;
#   an accelerometer of 5 g on node 1 (one end, its usual place in a roving-hammer test);
# and leaves thickness (height, the bending direction z) and E to be identified by updating
# (starting values 10 mm and 200 GPa). 30 Timoshenko elements of 10 mm; no supports (the foam
# blocks are far softer than the bar: free-free). Bending in the x-z plane uses I_y = b h^3 / 12.
name: impact_bar
description: >-
  LADISK hammer-test bar: free-free rectangular steel bar (assumed 300 x 20 mm, 5 g
  accelerometer at one end); thickness and E to be identified by updating.
reference_speed: 0.0
materials:
  steel: {E: 200.0e9, rho: 7850.0, nu: 0.3}
nodes:
  - line: {first_id: 1, count: 31, start: [0, 0, 0], end: [300 mm, 0, 0]}
elements:
  - type: timoshenko_beam
    chain: {first: 1, last: 31}
    material: steel
    width: 20 mm
    height: 10 mm
    group: bar
  - {type: point_mass, node: 1, mass: 5 g, group: accelerometer}
outputs:
  accelerometer: {node: 1, dofs: [uz]}
