# Seed section 7.2, second step: the rig shaft with its three adaptor sleeves (taper/collet
# fixtures carrying the two bearing races and the disc, seed Figure 5.4). The seed gives no collet
# geometry; chosen here (overhung configuration, seed Figures 5.1-5.2): three steel sleeves,
# 50 mm long, 25 mm outer diameter on the 12 mm shaft (sleeve mass 0.1475 kg each), centred at
# x = 50 mm (disc, overhung), 150 mm (bearing) and 950 mm (bearing at the motor end).
# Shaft: 1 m x 12 mm steel, 40 Timoshenko elements of 25 mm, free-free. Collet elements carry
# group: collet (nodes 2-4, 6-8, 38-40).
# Variant (c) lumped masses plus a locally raised Young's modulus of the collet shaft elements
# (material collet_steel, the updating parameter): matches after updating.
name: rig_shaft_collets_masses_E
description: >-
  Seed section 7.2: rig shaft 1 m x 12 mm, free-free, with three collets (c) collets as lumped masses plus a locally raised E (updating parameter).
reference_speed: 0.0
materials:
  steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}
  collet_steel: {E: 211.0e9, rho: 7810.0, nu: 0.3}   # updated: locally raised E
spools:
  shaft: {speed_ratio: 1.0}

nodes:
  - line: {first_id: 1, count: 41, start: [0, 0, 0], end: [1.0, 0, 0]}   # every 25 mm

elements:
  - {type: timoshenko_beam, chain: {first: 1, last: 2}, material: steel, outer_diameter: 12 mm, spool: shaft, group: shaft}
  - {type: timoshenko_beam, chain: {first: 2, last: 4}, material: collet_steel, outer_diameter: 12 mm, spool: shaft, group: collet}
  - {type: timoshenko_beam, chain: {first: 4, last: 6}, material: steel, outer_diameter: 12 mm, spool: shaft, group: shaft}
  - {type: timoshenko_beam, chain: {first: 6, last: 8}, material: collet_steel, outer_diameter: 12 mm, spool: shaft, group: collet}
  - {type: timoshenko_beam, chain: {first: 8, last: 38}, material: steel, outer_diameter: 12 mm, spool: shaft, group: shaft}
  - {type: timoshenko_beam, chain: {first: 38, last: 40}, material: collet_steel, outer_diameter: 12 mm, spool: shaft, group: collet}
  - {type: timoshenko_beam, chain: {first: 40, last: 41}, material: steel, outer_diameter: 12 mm, spool: shaft, group: shaft}
  # half the sleeve mass (0.147522 kg) on the first and last node of each collet (seed Fig. 7.4)
  - {type: point_mass, node: 2, mass: 0.073761, group: collet_mass}
  - {type: point_mass, node: 4, mass: 0.073761, group: collet_mass}
  - {type: point_mass, node: 6, mass: 0.073761, group: collet_mass}
  - {type: point_mass, node: 8, mass: 0.073761, group: collet_mass}
  - {type: point_mass, node: 38, mass: 0.073761, group: collet_mass}
  - {type: point_mass, node: 40, mass: 0.073761, group: collet_mass}

outputs:
  tip: {node: 1}
  disc: {node: 3}
  bearing: {node: 7}
  middle: {node: 21}
  end: {node: 41}
