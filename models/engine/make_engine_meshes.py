"""Generate the two-spool turbofan engine models: Gmsh meshes and the YAML models that read them.

    python models/engine/make_engine_meshes.py [--out DIR] [--variant full|demo|both]
                                               [--refine F] [--meshes-only]

For each variant it writes ``<name>.msh`` (Gmsh MSH 4.1, ASCII, built with the ``gmsh`` Python
package: the shaft, casing, ring and spoke beams as 1D line cells in named physical groups) and
``<name>.yaml`` (the model: the mesh imported under ``nodes:``, one ``cells:`` entry per physical
group, plus bearings, discs, mounts, the pylon and the contacts A-D on the mesh's node ids).
``full`` is ``two_spool_engine`` (5 000-20 000 DOFs), ``demo`` is ``engine_demo`` (the same
topology, coarse). ``--refine F`` divides every element length by F and multiplies the ring
node counts by F (rounded; the model name gets a ``_rF`` suffix unless F = 1). ``--meshes-only``
writes only the .msh files (tests regenerate them beside the shipped YAML and compare).

Every parameter below is chosen for a large high-bypass turbofan (fan tip diameter 3 m); the
sources and assumptions are in docs/engine-model.md. Axes: x is the engine axis, from the fan
(front) to the rear; the model is lateral (ux, rx held on shafts and casing; rings in-plane).
The meshes are deterministic (same Gmsh options, fixed point order), so regenerating them gives
the same node numbering and the same model.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
PYLON_ID = 100000                  # the wing/pylon node (not in the mesh)
FIRST_ID = 1                       # mesh point k is node FIRST_ID + k


@dataclass(frozen=True)
class Variant:
    """Mesh density of one model variant (lengths [m])."""

    name: str
    shaft_h: float               # LP/HP shaft element length
    casing_h: float              # casing backbone element length
    n_fan_case: int              # ring A nodes
    n_lpt_case: int              # ring D nodes
    n_shaft_ring: int            # nodes of each inter-shaft ring (B, C; LP and HP)
    spokes_fan_case: int         # spokes (fan frame struts) of ring A
    spokes_lpt_case: int         # spokes (turbine rear frame struts) of ring D
    spokes_shaft_ring: int       # spokes of each shaft ring
    fan_blades: int
    lpt_blades: int
    ring_points: int             # Fourier points of the flexible ring contacts B, C
    description: str
    # contact nodes (a model choice, docs/engine-model.md): every (ring nodes / count)-th ring
    # node is a contact DOF of A, D, B and C; 0 = every ring node
    contact_fan_case: int = 0
    contact_lpt_case: int = 0
    contact_shaft_ring: int = 0


FULL = Variant("two_spool_engine", shaft_h=0.010, casing_h=0.010, n_fan_case=256,
               n_lpt_case=128, n_shaft_ring=64, spokes_fan_case=32, spokes_lpt_case=16,
               spokes_shaft_ring=16, fan_blades=20, lpt_blades=72, ring_points=1024,
               description="Two-spool high-bypass turbofan (3 m fan) after a fan-blade-off, "
                           "front bearings failed (soft), windmilling; beams from a Gmsh mesh; "
                           "contacts A (fan tips/fan case), B, C (LP/HP inter-shaft), "
                           "D (LPT tips/LPT case).",
               contact_fan_case=32, contact_lpt_case=32, contact_shaft_ring=8)
DEMO = Variant("engine_demo", shaft_h=0.100, casing_h=0.150, n_fan_case=16, n_lpt_case=16,
               n_shaft_ring=8, spokes_fan_case=8, spokes_lpt_case=8, spokes_shaft_ring=4,
               fan_blades=10, lpt_blades=12, ring_points=256,
               description="Coarse version of two_spool_engine (same topology and parameters, "
                           "few elements, blades and ring nodes) for whole windmilling runs.")

# ---------------------------------------------------------------- geometry and parameters
# stations along the axis [m]
X_FAN = 0.40                # fan disc, contact A (fan case ring)
X_BRG1 = 0.75               # #1 LP ball (thrust) bearing, front
X_BRG2 = 1.00               # #2 LP roller bearing, front; front engine mount
X_FAN_SHAFT_END = 1.00      # fan shaft -> LP shaft section change
X_BRG3 = 1.45               # #3 HP front ball bearing
X_B = 1.70                  # contact B (inter-shaft)
X_HPC = 1.90                # HP compressor (lumped)
X_C = 2.50                  # contact C (inter-shaft)
X_HPT = 2.70                # HP turbine disc
X_BRG4 = 2.85               # #4 inter-shaft roller bearing (HP on LP)
X_LPT = 3.50                # LP turbine (lumped), contact D (LPT case ring)
X_REAR_MOUNT = 3.80         # rear engine mount
X_BRG5 = 3.90               # #5 LP roller bearing, rear (turbine rear frame)
LP_X = (0.30, X_FAN, X_BRG1, X_FAN_SHAFT_END, X_B, X_C, X_BRG4, X_LPT, X_BRG5, 4.20)
HP_X = (1.40, X_BRG3, X_B, X_HPC, X_C, X_HPT, X_BRG4, 2.95)
CASING_X = (0.00, X_FAN, X_BRG1, X_BRG2, X_BRG3, X_LPT, X_REAR_MOUNT, X_BRG5, 4.20)

# sections [m]
FAN_SHAFT = (0.32, 0.28)            # outer, inner diameter
LP_SHAFT = (0.14, 0.11)
HP_SHAFT = (0.22, 0.15)
CASING = (1.20, 1.17)               # core casing backbone tube
FAN_TIP, FAN_HUB = 1.50, 0.45       # fan blade tip / root radius
LPT_TIP, LPT_HUB = 0.90, 0.60
CLEAR_A, CLEAR_D = 10.0e-3, 2.0e-3  # radial tip clearances (A: liner worn by the FBO event)
GAP_B, GAP_C = 3.0e-3, 0.5e-3       # inter-shaft radial gaps at the lands B, C
R_LP_RING = (LP_SHAFT[0] + LP_SHAFT[1]) / 4       # mid-wall radius of the LP tube
R_HP_RING = (HP_SHAFT[0] + HP_SHAFT[1]) / 4
LP_HALF_WALL = (LP_SHAFT[0] - LP_SHAFT[1]) / 4
HP_HALF_WALL = (HP_SHAFT[0] - HP_SHAFT[1]) / 4
# ring sections: width (axial) x height (radial)
RING_A = (0.40, 0.06)
RING_D = (0.30, 0.03)
RING_LP = (0.05, LP_SHAFT[0] / 2 - LP_SHAFT[1] / 2)
RING_HP = (0.05, HP_SHAFT[0] / 2 - HP_SHAFT[1] / 2)
SPOKE_D = {"fan_case": 0.15, "lpt_case": 0.10, "lp": 0.03, "hp": 0.04}   # round rods


# ------------------------------------------------------------------------------ the mesh

def _nodes_on(length: float, h: float) -> int:
    """Transfinite node count of a segment: ceil(L / h) + 1 (at least 2)."""
    return max(2, int(math.ceil(length / h - 1e-9)) + 1)


def ring_angles(n: int) -> np.ndarray:
    """Node angles [rad] of an n-node ring, counter-clockwise from +y (y = R cos, z = R sin)."""
    return 2 * np.pi * np.arange(n) / n


def build_mesh(v: Variant, path: Path) -> None:
    """Write the Gmsh mesh of variant ``v`` to ``path`` (MSH 4.1 ASCII)."""
    import gmsh

    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("Geometry.AutoCoherence", 0)   # coaxial LP/HP nodes stay apart
        gmsh.model.add(v.name)
        geo = gmsh.model.geo
        groups: dict[str, list[int]] = {}

        def axis(name: str, stations, h: float, split=None) -> dict:
            """Points at the stations on the x axis, transfinite lines between them."""
            pts = {x: geo.addPoint(x, 0.0, 0.0) for x in stations}
            xs = list(stations)
            for a, b in zip(xs[:-1], xs[1:]):
                ln = geo.addLine(pts[a], pts[b])
                geo.mesh.setTransfiniteCurve(ln, _nodes_on(b - a, h))
                group = name if split is None else split(a, b)
                groups.setdefault(group, []).append(ln)
            return pts

        lp = axis("lp_shaft", LP_X, v.shaft_h,
                  split=lambda a, b: "fan_shaft" if b <= X_FAN_SHAFT_END + 1e-9 else "lp_shaft")
        hp = axis("hp_shaft", HP_X, v.shaft_h)
        cs = axis("casing", CASING_X, v.casing_h)

        def ring(name: str, spoke_group: str, centre: int, x: float, radius: float, n: int,
                 n_spokes: int) -> None:
            a = ring_angles(n)
            pts = [geo.addPoint(x, radius * math.cos(t), radius * math.sin(t)) for t in a]
            for j in range(n):
                ln = geo.addLine(pts[j], pts[(j + 1) % n])
                geo.mesh.setTransfiniteCurve(ln, 2)
                groups.setdefault(name, []).append(ln)
            step = n // n_spokes
            for j in range(0, n, step):
                ln = geo.addLine(centre, pts[j])
                geo.mesh.setTransfiniteCurve(ln, 2)
                groups.setdefault(spoke_group, []).append(ln)

        ring("ring_fan_case", "spokes_fan_case", cs[X_FAN], X_FAN, FAN_TIP + CLEAR_A,
             v.n_fan_case, v.spokes_fan_case)
        ring("ring_lpt_case", "spokes_lpt_case", cs[X_LPT], X_LPT, LPT_TIP + CLEAR_D,
             v.n_lpt_case, v.spokes_lpt_case)
        for x in (X_B, X_C):
            ring("ring_lp", "spokes_lp", lp[x], x, R_LP_RING, v.n_shaft_ring,
                 v.spokes_shaft_ring)
            ring("ring_hp", "spokes_hp", hp[x], x, R_HP_RING, v.n_shaft_ring,
                 v.spokes_shaft_ring)
        geo.synchronize()
        for name, lines in groups.items():
            gmsh.model.addPhysicalGroup(1, lines, name=name)
        gmsh.model.mesh.generate(1)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.option.setNumber("Mesh.Binary", 0)
        tmp = path.with_name(path.stem + ".part.msh")      # Gmsh picks the format by suffix
        gmsh.write(str(tmp))
        tmp.replace(path)                # nothing half-written on disk
    finally:
        gmsh.finalize()


# ------------------------------------------------------------------------------ the model

class _MeshIndex:
    """Node ids of a written mesh, found by physical group and coordinates (via meshio, as
    the model loader reads it)."""

    def __init__(self, path: Path):
        try:
            from windmill_fe.io.mesh import read_mesh
        except ImportError:             # run from a source tree without the package installed
            sys.path.insert(0, str(HERE.parents[1]))
            from windmill_fe.io.mesh import read_mesh
        self.mesh = read_mesh(path)

    def group_nodes(self, group: str) -> np.ndarray:
        rows = self.mesh.cell_sets[group]["line"]
        return np.unique(self.mesh.cells["line"][rows])

    def node(self, group: str, xyz) -> int:
        idx = self.group_nodes(group)
        d = np.linalg.norm(self.mesh.points[idx] - np.asarray(xyz, float), axis=1)
        k = int(np.argmin(d))
        if d[k] > 1e-9:
            raise RuntimeError(f"no node of {group} at {xyz} (nearest {d[k]:.3g} m away)")
        return FIRST_ID + int(idx[k])

    def axis_node(self, group, x: float) -> int:
        groups = (group,) if isinstance(group, str) else group
        for g in groups:
            try:
                return self.node(g, (x, 0.0, 0.0))
            except RuntimeError:
                continue
        raise RuntimeError(f"no node of {groups} at x = {x}")

    def ring_nodes(self, group: str, x: float, radius: float, n: int) -> list[int]:
        return [self.node(group, (x, radius * math.cos(t), radius * math.sin(t)))
                for t in ring_angles(n)]

    def lateral_nodes(self, groups) -> list[int]:
        return sorted({FIRST_ID + int(i) for g in groups for i in self.group_nodes(g)})


def contact_nodes(ring: list[int], count: int, what: str) -> list[int]:
    """The contact nodes of a ring: every len(ring)/count-th node from angle 0 (all: 0)."""
    if count in (0, len(ring)):
        return list(ring)
    if count < 0 or len(ring) % count:
        raise ValueError(f"{what}: {count} contact nodes do not divide the ring's "
                         f"{len(ring)} nodes")
    return list(ring[::len(ring) // count])


def _ids(ids) -> str:
    return "[" + ", ".join(str(int(i)) for i in ids) + "]"


def _flow(d: dict) -> str:
    return "{" + ", ".join(f"{k}: {v}" for k, v in d.items()) + "}"


def model_yaml(v: Variant, mesh_path: Path) -> str:
    """The YAML model of variant ``v`` on the mesh at ``mesh_path``."""
    m = _MeshIndex(mesh_path)
    lp = lambda x: m.axis_node(("fan_shaft", "lp_shaft"), x)   # noqa: E731
    hp = lambda x: m.axis_node("hp_shaft", x)                   # noqa: E731
    cs = lambda x: m.axis_node("casing", x)                     # noqa: E731
    ring_a = contact_nodes(m.ring_nodes("ring_fan_case", X_FAN, FAN_TIP + CLEAR_A,
                                        v.n_fan_case), v.contact_fan_case, "contact A")
    ring_d = contact_nodes(m.ring_nodes("ring_lpt_case", X_LPT, LPT_TIP + CLEAR_D,
                                        v.n_lpt_case), v.contact_lpt_case, "contact D")
    rings = {(s, x): contact_nodes(m.ring_nodes(f"ring_{s}", x, R_LP_RING if s == "lp"
                                                else R_HP_RING, v.n_shaft_ring),
                                   v.contact_shaft_ring, "contacts B, C")
             for s in ("lp", "hp") for x in (X_B, X_C)}
    axis_nodes = m.lateral_nodes(("fan_shaft", "lp_shaft", "hp_shaft", "casing"))
    ring_nodes = m.lateral_nodes(("ring_fan_case", "ring_lpt_case", "ring_lp", "ring_hp"))
    mesh_file = mesh_path.name
    L = []
    w = L.append
    w(f"# GENERATED by make_engine_meshes.py (variant {v.name!r}); edit the script, not this file.")
    w("# Two-spool high-bypass turbofan after a fan-blade-off (seed section 1.2, Figs 1.1-1.2):")
    w("# the LP spool (fan + LP turbine) windmills at ~1000 rpm driven by the lost blade's")
    w("# unbalance; contacts A (fan blade tips / fan case), B and C (LP shaft in the HP shaft),")
    w("# D (LP turbine blade tips / LPT case). Every value and its source or assumption:")
    w("# docs/engine-model.md. Lateral model: ux, rx held on shafts and casing; rings in-plane.")
    w("# Front bearings FAILED (fused bearing supports, soft residual stiffness): elements[0]")
    w("# and elements[1]; intact: --set elements[0].k=1.5e8 --set elements[1].k=1.0e8")
    w("# (and c=2.0e5 for both). HP speed ratio: --set spools.hp.speed_ratio=R.")
    w(f"name: {v.name}")
    w(f"description: >-\n  {v.description}")
    w("reference_speed: 1000 rpm        # LP windmill speed (seed 1.2: ~1000 rpm, ~17 Hz)")
    w("speed_range: [0, 1500 rpm]")
    w("")
    w("materials:")
    w("  steel: {E: 2.0e11, rho: 8000.0, nu: 0.3}         # maraging shaft steel")
    w("  nickel: {E: 2.0e11, rho: 8190.0, nu: 0.29}       # Inconel 718 (HP shaft, LPT case)")
    w("  titanium: {E: 1.1e11, rho: 4430.0, nu: 0.34}     # Ti-6Al-4V (casings, frames)")
    w("")
    w("spools:")
    w("  lp: {speed_ratio: 1.0}")
    w("  hp: {speed_ratio: 2.0}          # HP / LP windmill speed (assumption)")
    w("")
    w("nodes:")
    w(f"  - mesh: {{file: {mesh_file}, first_id: {FIRST_ID}}}")
    w(f"  - {{id: {PYLON_ID}, x: 2.40, y: 0.0, z: 1.50}}      # wing/pylon attachment")
    w("")
    w("elements:")
    w("  # bearings (2-node: shaft to casing, inter-shaft); #1, #2 failed = soft")
    w(f"  - {{type: bearing, name: brg1_lp_front, nodes: [{lp(X_BRG1)}, {cs(X_BRG1)}], "
      "k: 1.5e6, c: 2.0e4}")
    w(f"  - {{type: bearing, name: brg2_lp_front, nodes: [{lp(X_BRG2)}, {cs(X_BRG2)}], "
      "k: 1.0e6, c: 2.0e4}")
    w(f"  - {{type: bearing, name: brg3_hp_front, nodes: [{hp(X_BRG3)}, {cs(X_BRG3)}], "
      "k: 1.5e8, c: 1.0e5}")
    w(f"  - {{type: bearing, name: brg4_inter_shaft, nodes: [{lp(X_BRG4)}, {hp(X_BRG4)}], "
      "k: 5.0e7, c: 2.0e4}")
    w(f"  - {{type: bearing, name: brg5_lp_rear, nodes: [{lp(X_BRG5)}, {cs(X_BRG5)}], "
      "k: 1.0e8, c: 5.0e4}")
    beam = "type: timoshenko_beam"
    w("  # shafts and casing backbone (Timoshenko beams, mass-proportional damping alpha)")
    for name, group, mat, sec, spool in (
            ("fan_shaft", "fan_shaft", "steel", FAN_SHAFT, "lp"),
            ("lp_shaft", "lp_shaft", "steel", LP_SHAFT, "lp"),
            ("hp_shaft", "hp_shaft", "nickel", HP_SHAFT, "hp"),
            ("casing", "casing", "titanium", CASING, None)):
        sp = f", spool: {spool}" if spool else ""
        w(f"  - {{{beam}, name: {name}, cells: {{file: {mesh_file}, cell_type: line, "
          f"cell_set: {group}}}, material: {mat}, outer_diameter: {sec[0]}, "
          f"inner_diameter: {sec[1]}, alpha: 2.0{sp}}}")
    w("  # in-plane rings (width axial x height radial) and their spokes (round rods)")
    for name, mat, sec in (("ring_fan_case", "titanium", RING_A),
                           ("ring_lpt_case", "nickel", RING_D),
                           ("ring_lp", "steel", RING_LP), ("ring_hp", "nickel", RING_HP)):
        w(f"  - {{{beam}, name: {name}, cells: {{file: {mesh_file}, cell_type: line, "
          f"cell_set: {name}}}, material: {mat}, width: {sec[0]:.6g}, height: {sec[1]:.6g}, "
          "orientation: [1.0, 0.0, 0.0], alpha: 2.0}")
    for key, mat in (("fan_case", "titanium"), ("lpt_case", "nickel"), ("lp", "steel"),
                     ("hp", "nickel")):
        w(f"  - {{{beam}, name: spokes_{key}, cells: {{file: {mesh_file}, cell_type: line, "
          f"cell_set: spokes_{key}}}, material: {mat}, outer_diameter: {SPOKE_D[key]}, "
          "orientation: [1.0, 0.0, 0.0], alpha: 2.0}")
    w("  # rigid discs: fan without the lost blade, LP turbine, HP compressor, HP turbine")
    w(f"  - {{type: disc, name: fan, node: {lp(X_FAN)}, mass: 970.0, Ip: 640.0, Id: 320.0, "
      "spool: lp}")
    w(f"  - {{type: disc, name: lp_turbine, node: {lp(X_LPT)}, mass: 1500.0, Ip: 450.0, "
      "Id: 250.0, spool: lp}")
    w(f"  - {{type: disc, name: hp_compressor, node: {hp(X_HPC)}, mass: 600.0, Ip: 40.0, "
      "Id: 25.0, spool: hp}")
    w(f"  - {{type: disc, name: hp_turbine, node: {hp(X_HPT)}, mass: 400.0, Ip: 25.0, "
      "Id: 14.0, spool: hp}")
    w("  # engine mounts (casing to pylon) and the wing/pylon DOF (stator suspension)")
    w(f"  - {{type: stator_suspension, name: front_mount, node: {cs(X_BRG2)}, "
      f"to_node: {PYLON_ID}, ky: 1.0e8, kz: 1.0e8, cy: 2.0e4, cz: 2.0e4}}")
    w(f"  - {{type: stator_suspension, name: rear_mount, node: {cs(X_REAR_MOUNT)}, "
      f"to_node: {PYLON_ID}, ky: 5.0e7, kz: 5.0e7, cy: 1.0e4, cz: 1.0e4}}")
    w(f"  - {{type: stator_suspension, name: pylon, node: {PYLON_ID}, ky: 3.16e6, kz: 1.23e6, "
      "cy: 7.5e3, cz: 4.7e3, mass: 5000.0}")
    w("  # contact A: fan blade tips on the fan case ring (blade 0 lost)")
    w("  - type: blade_casing_contact")
    w("    name: contact_A")
    w("    spool: lp")
    w(f"    disc_node: {lp(X_FAN)}")
    w(f"    blades: {v.fan_blades}")
    w("    missing: [0]")
    w(f"    hub_radius: {FAN_HUB}")
    w(f"    blade_length: {FAN_TIP - FAN_HUB:.6g}")
    w(f"    casing: {_ids(ring_a)}")
    w("    interpolation: linear")
    w("    law: smooth_linear")
    w("    k_c: 2.0e7                  # N/m, abradable liner")
    w(f"    epsilon: {CLEAR_A / 100:.3g}            # m: 1 % of the clearance")
    w("    k_blade: 1.0e9              # N/m, radial blade stiffness in series")
    w("    mu: 0.15")
    for tag, x, gap in (("B", X_B, GAP_B), ("C", X_C, GAP_C)):
        offset = R_HP_RING - R_LP_RING - gap       # half walls + the land's radial height
        w(f"  # contact {tag}: LP shaft tube inside the HP shaft tube (both spinning), gap "
          f"{gap * 1e3:g} mm")
        w("  - type: flexible_ring_contact")
        w(f"    name: contact_{tag}")
        w("    spool: lp")
        w("    rotating: inner")
        w("    other_spool: hp")
        w(f"    inner: {_ids(rings[('lp', x)])}")
        w(f"    outer: {_ids(rings[('hp', x)])}")
        w(f"    points: {v.ring_points}")
        w(f"    offset: {offset:.6g}          # m: half walls {LP_HALF_WALL + HP_HALF_WALL:g} + "
          f"land {offset - LP_HALF_WALL - HP_HALF_WALL:.3g}")
        w("    law: smooth_linear")
        w("    k_c: 1.0e10                 # N/m per metre of circumference")
        w(f"    epsilon: {gap / 100:.3g}            # m: 1 % of the gap")
        w("    mu: 0.1")
    w("  # contact D: LP turbine blade tips on the LPT case ring")
    w("  - type: blade_casing_contact")
    w("    name: contact_D")
    w("    spool: lp")
    w(f"    disc_node: {lp(X_LPT)}")
    w(f"    blades: {v.lpt_blades}")
    w(f"    hub_radius: {LPT_HUB}")
    w(f"    blade_length: {LPT_TIP - LPT_HUB:.6g}")
    w(f"    casing: {_ids(ring_d)}")
    w("    interpolation: linear")
    w("    law: smooth_linear")
    w("    k_c: 1.0e7                  # N/m, honeycomb shroud")
    w(f"    epsilon: {CLEAR_D / 100:.3g}            # m: 1 % of the clearance")
    w("    k_blade: 5.0e8")
    w("    mu: 0.2")
    w("")
    w("constraints:")
    w(f"  - {{nodes: {_ids(axis_nodes)}, dofs: [ux, rx]}}")
    w(f"  - {{nodes: {_ids(ring_nodes)}, dofs: [ux, ry, rz]}}")
    w("")
    w("excitation:")
    w("  unbalance:                     # the lost fan blade: 30 kg at its c.g. radius 0.9 m,")
    w(f"    - {{node: {lp(X_FAN)}, spool: lp, me: 27.0, phase: 180 deg}}   "
      "# opposite blade 0")
    w("")
    w("outputs:")
    w(f"  fan: {{node: {lp(X_FAN)}}}")
    w(f"  lp_turbine: {{node: {lp(X_LPT)}}}")
    w(f"  lp_at_B: {{node: {lp(X_B)}}}")
    w(f"  hp_at_B: {{node: {hp(X_B)}}}")
    w(f"  lp_at_C: {{node: {lp(X_C)}}}")
    w(f"  hp_at_C: {{node: {hp(X_C)}}}")
    w(f"  fan_case: {{node: {ring_a[0]}}}")
    w(f"  lpt_case: {{node: {ring_d[0]}}}")
    w(f"  pylon: {{node: {PYLON_ID}}}")
    return "\n".join(L) + "\n"


def refined(v: Variant, f: float) -> Variant:
    if f == 1:
        return v
    r = lambda n: max(4, int(round(n * f)))   # noqa: E731
    tag = f"{f:g}".replace(".", "p")
    return replace(v, name=f"{v.name}_r{tag}", shaft_h=v.shaft_h / f, casing_h=v.casing_h / f,
                   n_fan_case=r(v.n_fan_case), n_lpt_case=r(v.n_lpt_case),
                   n_shaft_ring=r(v.n_shaft_ring))


def generate(out: Path, variants=(FULL, DEMO), refine: float = 1.0,
             meshes_only: bool = False) -> list[Path]:
    """Write the meshes (and YAML models) of ``variants`` into ``out``; the written paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for v in variants:
        v = refined(v, refine)
        for n in (v.spokes_fan_case, v.spokes_lpt_case, v.spokes_shaft_ring):
            if n < 1:
                raise ValueError(f"{v.name}: every ring needs at least one spoke")
        msh = out / f"{v.name}.msh"
        build_mesh(v, msh)
        written.append(msh)
        if not meshes_only:
            yml = out / f"{v.name}.yaml"
            tmp = yml.with_name(yml.name + ".part")
            tmp.write_text(model_yaml(v, msh))
            tmp.replace(yml)
            written.append(yml)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=HERE, help="output folder (default: here)")
    ap.add_argument("--variant", choices=("full", "demo", "both"), default="both")
    ap.add_argument("--refine", type=float, default=1.0, help="mesh refinement factor")
    ap.add_argument("--meshes-only", action="store_true", help="write only the .msh files")
    args = ap.parse_args(argv)
    if not args.refine > 0:
        ap.error(f"--refine must be > 0, got {args.refine}")
    variants = {"full": (FULL,), "demo": (DEMO,), "both": (FULL, DEMO)}[args.variant]
    for p in generate(args.out, variants, args.refine, args.meshes_only):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
