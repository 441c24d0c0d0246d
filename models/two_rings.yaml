# Two coaxial flexible tube rings in inter-shaft contact (seed section 4.6, case E: "both rotor
# and stator shafts are modelled as flexible tubes"; the contact model of section 2.3, Fig. 2.2).
#
# Each ring is the cross-section of a tube, meshed with 16 Timoshenko beams around the circle in
# the plane x = 0 (in-plane rings: uy, uz, rx free, ux, ry, rz held). The inner ring (the LP
# shaft tube, node circle r = 50 mm) spins with spool `lp`; the outer ring (the IP shaft tube,
# node circle r = 53 mm, nodes turned by half a pitch) does not. A soft radial foundation (a
# bearing of 2e5 N/m at every node) stands in for the rest of the shafts.
#
# Contact (flexible_ring_contact): both rings' radial and tangential displacements are Fourier-
# interpolated to 1024 points (exact for ring harmonics below 8), paired at the same angle; linear
# penalty law per unit circumference, Coulomb friction mu = 0.1 acting on both rings. The contact
# surfaces are the inner ring's outer face (+2 mm: half its 4 mm wall) and the outer ring's inner
# face (-0.5 mm: a liner), so offset = 2.5 mm and the radial clearance is 53 - 50 - 2.5 = 0.5 mm.
# All values are chosen (the seed gives no data for case E); SI units.
name: two_rings
description: >-
  Two coaxial flexible tube rings (16 Timoshenko beams each, plane x = 0), the inner one spinning
  (spool lp), in Fourier-interpolated line contact (1024 points, linear law, mu = 0.1), 0.5 mm gap.
reference_speed: 100.0          # rad/s
speed_range: [0.0, 300.0]

materials:
  steel: {E: 210.0e9, rho: 7850.0, nu: 0.3}

spools:
  lp: {speed_ratio: 1.0}

nodes:
  # inner ring, r = 50 mm, counter-clockwise from +y
  - {id: 1, x: 0.0, y: 0.05, z: 0.0}
  - {id: 2, x: 0.0, y: 0.046193976626, z: 0.019134171618}
  - {id: 3, x: 0.0, y: 0.035355339059, z: 0.035355339059}
  - {id: 4, x: 0.0, y: 0.019134171618, z: 0.046193976626}
  - {id: 5, x: 0.0, y: 0.0, z: 0.05}
  - {id: 6, x: 0.0, y: -0.019134171618, z: 0.046193976626}
  - {id: 7, x: 0.0, y: -0.035355339059, z: 0.035355339059}
  - {id: 8, x: 0.0, y: -0.046193976626, z: 0.019134171618}
  - {id: 9, x: 0.0, y: -0.05, z: 0.0}
  - {id: 10, x: 0.0, y: -0.046193976626, z: -0.019134171618}
  - {id: 11, x: 0.0, y: -0.035355339059, z: -0.035355339059}
  - {id: 12, x: 0.0, y: -0.019134171618, z: -0.046193976626}
  - {id: 13, x: 0.0, y: 0.0, z: -0.05}
  - {id: 14, x: 0.0, y: 0.019134171618, z: -0.046193976626}
  - {id: 15, x: 0.0, y: 0.035355339059, z: -0.035355339059}
  - {id: 16, x: 0.0, y: 0.046193976626, z: -0.019134171618}
  # outer ring, r = 53 mm, turned by half a node pitch
  - {id: 101, x: 0.0, y: 0.051981619861, z: 0.010339787067}
  - {id: 102, x: 0.0, y: 0.044067889452, z: 0.02944522235}
  - {id: 103, x: 0.0, y: 0.02944522235, z: 0.044067889452}
  - {id: 104, x: 0.0, y: 0.010339787067, z: 0.051981619861}
  - {id: 105, x: 0.0, y: -0.010339787067, z: 0.051981619861}
  - {id: 106, x: 0.0, y: -0.02944522235, z: 0.044067889452}
  - {id: 107, x: 0.0, y: -0.044067889452, z: 0.02944522235}
  - {id: 108, x: 0.0, y: -0.051981619861, z: 0.010339787067}
  - {id: 109, x: 0.0, y: -0.051981619861, z: -0.010339787067}
  - {id: 110, x: 0.0, y: -0.044067889452, z: -0.02944522235}
  - {id: 111, x: 0.0, y: -0.02944522235, z: -0.044067889452}
  - {id: 112, x: 0.0, y: -0.010339787067, z: -0.051981619861}
  - {id: 113, x: 0.0, y: 0.010339787067, z: -0.051981619861}
  - {id: 114, x: 0.0, y: 0.02944522235, z: -0.044067889452}
  - {id: 115, x: 0.0, y: 0.044067889452, z: -0.02944522235}
  - {id: 116, x: 0.0, y: 0.051981619861, z: -0.010339787067}

elements:
  # ring beams: closed chains, rectangular section 10 mm axial (local y' = x) x 4 mm radial
  - type: timoshenko_beam
    name: inner_ring
    chain: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 1]
    material: steel
    width: 0.010
    height: 0.004
    orientation: [1.0, 0.0, 0.0]
  - type: timoshenko_beam
    name: outer_ring
    chain: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116, 101]
    material: steel
    width: 0.010
    height: 0.004
    orientation: [1.0, 0.0, 0.0]
  # soft radial foundation of both rings
  - {type: bearing, nodes: [1], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [2], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [3], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [4], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [5], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [6], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [7], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [8], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [9], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [10], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [11], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [12], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [13], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [14], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [15], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [16], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [101], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [102], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [103], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [104], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [105], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [106], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [107], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [108], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [109], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [110], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [111], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [112], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [113], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [114], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [115], k: 2.0e5, c: 20.0}
  - {type: bearing, nodes: [116], k: 2.0e5, c: 20.0}
  # the contact: inner ring spins with lp, its points turn with the spool angle
  - type: flexible_ring_contact
    name: inter_shaft
    spool: lp
    rotating: inner
    inner: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
    outer: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116]
    points: 1024
    offset: 0.0025              # m: node circles to contact surfaces (2 mm + 0.5 mm)
    law: linear
    k_c: 5.0e9                  # N/m per metre of circumference
    c_c: 0.0
    mu: 0.1

constraints:
  - {nodes: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116], dofs: [ux, ry, rz]}

outputs:
  inner_top: {node: 1}
  outer_top: {node: 101}
