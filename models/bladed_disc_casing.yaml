# A bladed disc on a flexible shaft inside a flexible casing ring, one blade missing (the fan-
# blade-off scenario of the seed, chapter 1: "points A and D refer to locations where blades are
# touching a casing"; blade/casing contact of section 2.3; blades of irregular lengths, 4.6).
#
# Rotor: steel shaft 1 m x 40 mm, 10 Timoshenko beams (nodes 1..11, every 100 mm), bearings of
# 2e7 N/m at both ends, lateral model (ux, rx held on the shaft). Disc at mid-span (node 6,
# x = 0.5 m): 20 kg, Ip = 0.4, Id = 0.2 kg m^2, with 24 blade slots of 100 mm on a 150 mm hub
# (tip radius 250 mm); blade 7 is missing (lost), so the disc carries an unbalance of
# 0.2 kg x 0.2 m = 0.04 kg m at that blade's angle (7 x 15 = 105 deg).
#
# Casing: a steel ring of 32 Timoshenko beams (nodes 201..232, node circle r = 250.5 mm, plane
# x = 0.5 m, in-plane: ux, ry, rz held), section 20 mm axial x 8 mm radial, mounted on four
# springs of 5e6 N/m (nodes 201, 209, 217, 225) and a soft foundation elsewhere (1e4 N/m). The
# node circle is taken as the casing's inner surface: radial tip clearance 0.5 mm.
#
# Contact (blade_casing_contact): each tip force goes to the two neighbouring casing nodes by
# linear shape functions in angle; linear penalty law 1e7 N/m with the blade's radial stiffness
# 5e7 N/m in series (k_eff = 8.33e6 N/m), Coulomb friction mu = 0.15 on blade and casing. All values
# chosen; SI units.
name: bladed_disc_casing
description: >-
  Bladed disc (24 slots, blade 7 missing) on a 1 m x 40 mm shaft in a flexible 32-node casing
  ring, 0.5 mm tip clearance, linear contact with blade flexibility in series, mu = 0.15.
reference_speed: 150.0          # rad/s
speed_range: [0.0, 400.0]

materials:
  steel: {E: 210.0e9, rho: 7850.0, nu: 0.3}

spools:
  rotor: {speed_ratio: 1.0}

nodes:
  - line: {first_id: 1, count: 11, start: [0.0, 0.0, 0.0], end: [1.0, 0.0, 0.0]}
  # casing ring, node circle r = 250.5 mm in the disc plane, counter-clockwise from +y
  - {id: 201, x: 0.5, y: 0.2505, z: 0.0}
  - {id: 202, x: 0.5, y: 0.245686712741, z: 0.048870125665}
  - {id: 203, x: 0.5, y: 0.231431822894, z: 0.095862199807}
  - {id: 204, x: 0.5, y: 0.208283137882, z: 0.139170343371}
  - {id: 205, x: 0.5, y: 0.177130248687, z: 0.177130248687}
  - {id: 206, x: 0.5, y: 0.139170343371, z: 0.208283137882}
  - {id: 207, x: 0.5, y: 0.095862199807, z: 0.231431822894}
  - {id: 208, x: 0.5, y: 0.048870125665, z: 0.245686712741}
  - {id: 209, x: 0.5, y: 0.0, z: 0.2505}
  - {id: 210, x: 0.5, y: -0.048870125665, z: 0.245686712741}
  - {id: 211, x: 0.5, y: -0.095862199807, z: 0.231431822894}
  - {id: 212, x: 0.5, y: -0.139170343371, z: 0.208283137882}
  - {id: 213, x: 0.5, y: -0.177130248687, z: 0.177130248687}
  - {id: 214, x: 0.5, y: -0.208283137882, z: 0.139170343371}
  - {id: 215, x: 0.5, y: -0.231431822894, z: 0.095862199807}
  - {id: 216, x: 0.5, y: -0.245686712741, z: 0.048870125665}
  - {id: 217, x: 0.5, y: -0.2505, z: 0.0}
  - {id: 218, x: 0.5, y: -0.245686712741, z: -0.048870125665}
  - {id: 219, x: 0.5, y: -0.231431822894, z: -0.095862199807}
  - {id: 220, x: 0.5, y: -0.208283137882, z: -0.139170343371}
  - {id: 221, x: 0.5, y: -0.177130248687, z: -0.177130248687}
  - {id: 222, x: 0.5, y: -0.139170343371, z: -0.208283137882}
  - {id: 223, x: 0.5, y: -0.095862199807, z: -0.231431822894}
  - {id: 224, x: 0.5, y: -0.048870125665, z: -0.245686712741}
  - {id: 225, x: 0.5, y: 0.0, z: -0.2505}
  - {id: 226, x: 0.5, y: 0.048870125665, z: -0.245686712741}
  - {id: 227, x: 0.5, y: 0.095862199807, z: -0.231431822894}
  - {id: 228, x: 0.5, y: 0.139170343371, z: -0.208283137882}
  - {id: 229, x: 0.5, y: 0.177130248687, z: -0.177130248687}
  - {id: 230, x: 0.5, y: 0.208283137882, z: -0.139170343371}
  - {id: 231, x: 0.5, y: 0.231431822894, z: -0.095862199807}
  - {id: 232, x: 0.5, y: 0.245686712741, z: -0.048870125665}

elements:
  - type: timoshenko_beam
    name: shaft
    chain: {first: 1, last: 11}
    material: steel
    outer_diameter: 0.040
    spool: rotor
  - {type: bearing, name: bearing_1, nodes: [1], k: 2.0e7, c: 200.0}
  - {type: bearing, name: bearing_2, nodes: [11], k: 2.0e7, c: 200.0}
  - {type: disc, name: disc, node: 6, mass: 20.0, Ip: 0.4, Id: 0.2, spool: rotor}
  - type: timoshenko_beam
    name: casing_ring
    chain: [201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232, 201]
    material: steel
    width: 0.020
    height: 0.008
    orientation: [1.0, 0.0, 0.0]
  - {type: bearing, nodes: [201], k: 5.0e6, c: 500.0}
  - {type: bearing, nodes: [202], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [203], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [204], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [205], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [206], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [207], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [208], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [209], k: 5.0e6, c: 500.0}
  - {type: bearing, nodes: [210], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [211], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [212], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [213], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [214], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [215], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [216], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [217], k: 5.0e6, c: 500.0}
  - {type: bearing, nodes: [218], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [219], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [220], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [221], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [222], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [223], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [224], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [225], k: 5.0e6, c: 500.0}
  - {type: bearing, nodes: [226], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [227], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [228], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [229], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [230], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [231], k: 1.0e4, c: 5.0}
  - {type: bearing, nodes: [232], k: 1.0e4, c: 5.0}
  - type: blade_casing_contact
    name: blade_rub
    spool: rotor
    disc_node: 6
    blades: 24
    missing: [7]
    hub_radius: 0.150
    blade_length: 0.100
    casing: [201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232]
    interpolation: linear
    law: linear
    k_c: 1.0e7                  # N/m
    k_blade: 5.0e7              # N/m, radial blade stiffness in series
    mu: 0.15

constraints:
  - {nodes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11], dofs: [ux, rx]}
  - {nodes: [201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216, 217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232], dofs: [ux, ry, rz]}

excitation:
  unbalance:
    - {node: 6, spool: rotor, me: 0.04, phase: 105 deg}

outputs:
  disc: {node: 6}
  casing_top: {node: 201}
