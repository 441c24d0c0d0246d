# Seed section 7.2, second step: the rig shaft with its three adaptor sleeves (taper/collet
# fixtures carrying the two bearing races and the disc, seed Figure 5.4). The seed gives no collet
# geometry; chosen here (overhung configuration, seed Figures 5.1-5.2): three steel sleeves,
# 50 mm long, 25 mm outer diameter on the 12 mm shaft (sleeve mass 0.1475 kg each), centred at
# x = 50 mm (disc, overhung), 150 mm (bearing) and 950 mm (bearing at the motor end).
# Shaft: 1 m x 12 mm steel, the reference of the study.
# Reference model standing in for the measured rig shaft with collets ("finer model of the
# collets"): 100 shaft elements of 10 mm; each sleeve its own tube (25/12 mm, 5 elements) on
# separate nodes, tied to the shaft at every 10 mm by an interface spring (radial and axial
# 1e8 N/m per node, half at the sleeve ends, no tilt stiffness): a clamp of finite stiffness,
# neither welded nor mass only. "True" material: E = 205 GPa (the nominal 211 GPa of the other
# models is the updating start), rho = 7810 kg/m^3.
name: rig_shaft_collets_reference
description: >-
  Seed section 7.2 reference: rig shaft with three collet sleeves as separate tubes on
  interface springs (finer stand-in for the measured shaft with collets), free-free.
reference_speed: 0.0
materials:
  steel: {E: 205.0e9, rho: 7810.0, nu: 0.3}
spools:
  shaft: {speed_ratio: 1.0}
nodes:
  - line: {first_id: 1, count: 101, start: [0, 0, 0], end: [1.0, 0, 0]}   # every 10 mm
  - line: {first_id: 1001, count: 7, start: [0.025, 0, 0], end: [0.075, 0, 0]}
  - line: {first_id: 2001, count: 7, start: [0.125, 0, 0], end: [0.175, 0, 0]}
  - line: {first_id: 3001, count: 7, start: [0.925, 0, 0], end: [0.975, 0, 0]}
elements:
  - {type: timoshenko_beam, chain: {first: 1, last: 101}, material: steel, outer_diameter: 12 mm, spool: shaft}
  - {type: timoshenko_beam, chain: {first: 1001, last: 1007}, material: steel, outer_diameter: 25 mm, inner_diameter: 12 mm, spool: shaft, group: sleeve}
  - {type: bearing, nodes: [3, 1001], k: 5e+07, kxx: 5e+07, group: interface}
  - {type: bearing, nodes: [4, 1002], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [5, 1003], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [6, 1004], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [7, 1005], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [8, 1006], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [9, 1007], k: 5e+07, kxx: 5e+07, group: interface}
  - {type: timoshenko_beam, chain: {first: 2001, last: 2007}, material: steel, outer_diameter: 25 mm, inner_diameter: 12 mm, spool: shaft, group: sleeve}
  - {type: bearing, nodes: [13, 2001], k: 5e+07, kxx: 5e+07, group: interface}
  - {type: bearing, nodes: [14, 2002], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [15, 2003], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [16, 2004], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [17, 2005], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [18, 2006], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [19, 2007], k: 5e+07, kxx: 5e+07, group: interface}
  - {type: timoshenko_beam, chain: {first: 3001, last: 3007}, material: steel, outer_diameter: 25 mm, inner_diameter: 12 mm, spool: shaft, group: sleeve}
  - {type: bearing, nodes: [93, 3001], k: 5e+07, kxx: 5e+07, group: interface}
  - {type: bearing, nodes: [94, 3002], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [95, 3003], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [96, 3004], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [97, 3005], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [98, 3006], k: 1e+08, kxx: 1e+08, group: interface}
  - {type: bearing, nodes: [99, 3007], k: 5e+07, kxx: 5e+07, group: interface}

outputs:
  tip: {node: 1}
  disc: {node: 6}
  bearing: {node: 16}
  middle: {node: 51}
  end: {node: 101}
