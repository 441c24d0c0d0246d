"""Linear bearing: spring–damper between a node and ground or between two nodes.

Radial stiffness and damping are full 2×2 matrices on (uy, uz):
    K_b = [[kyy, kyz], [kzy, kzz]],  C_b = [[cyy, cyz], [czy, czz]]
(cross-coupled terms make them non-symmetric, as for fluid-film bearings). Between two nodes
(rotor–stator, inter-shaft) the element matrix is [[K_b, −K_b], [−K_b, K_b]]. Optional axial
(kxx, cxx on ux) and angular (k_tilt, c_tilt on ry, rz) stiffness.

Speed-dependent coefficients: give ``speeds`` (a table of speeds) and any coefficient as a list
of the same length; the value at speed Ω is interpolated linearly in Ω and held constant
outside the table (no extrapolation). Ω is the reference speed times the ratio of
``speed_spool`` (default: the reference speed itself).
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element import ElementMatrices, Field, LinearElement
from windmill_fe.element.glyphs import Spring

_RADIAL = ("kyy", "kyz", "kzy", "kzz", "cyy", "cyz", "czy", "czz")


class Bearing(LinearElement):
    type_name = "bearing"
    summary = "spring-damper to ground or between two nodes; 2x2 radial, speed tables"
    fields = {
        "nodes": Field("nodes", required=True, doc="[node] (to ground) or [node_a, node_b]"),
        "k": Field("float", check="nonnegative", doc="isotropic radial stiffness [N/m] (kyy = kzz)"),
        "c": Field("float", check="nonnegative", doc="isotropic radial damping [N s/m]"),
        **{name: Field("coef", doc=f"{name} [{'N/m' if name[0] == 'k' else 'N s/m'}], "
                       "a number or a list per entry of speeds") for name in _RADIAL},
        "speeds": Field("floats", unit="speed", doc="speed table for coefficient lists [rad/s]"),
        "speed_spool": Field("str", doc="spool whose speed the table refers to"),
        "kxx": Field("float", check="nonnegative", doc="axial stiffness on ux [N/m]"),
        "cxx": Field("float", check="nonnegative", doc="axial damping on ux [N s/m]"),
        "k_tilt": Field("float", check="nonnegative", doc="angular stiffness on ry, rz [N m/rad]"),
        "c_tilt": Field("float", check="nonnegative", doc="angular damping on ry, rz [N m s/rad]"),
    }

    def __init__(self, params, name="", spool=None, group=None):
        super().__init__(params, name, spool, group)
        self.speed_dependent = any(isinstance(params.get(k), (list, tuple, np.ndarray))
                                   for k in _RADIAL)

    @classmethod
    def cross_check(cls, p):
        out = []
        nodes = p.get("nodes") or []
        if len(nodes) not in (1, 2):
            out.append(("nodes", f"a bearing connects 1 node (to ground) or 2 nodes; found "
                        f"{len(nodes)}"))
        elif len(nodes) == 2 and nodes[0] == nodes[1]:
            out.append(("nodes", "a bearing cannot connect a node to itself"))
        for iso, pair in (("k", ("kyy", "kzz")), ("c", ("cyy", "czz"))):
            if p.get(iso) is not None and any(p.get(k) is not None for k in pair):
                out.append((iso, f"give either {iso} or {pair[0]}/{pair[1]}, not both"))
        speeds = p.get("speeds")
        lists = [k for k in _RADIAL if isinstance(p.get(k), (list, tuple))]
        if lists and speeds is None:
            out.append((lists[0], "a coefficient list needs a `speeds` table"))
        if speeds is not None:
            s = np.asarray(speeds, float)
            if s.size < 2 or np.any(np.diff(s) <= 0):
                out.append(("speeds", "speeds must be a strictly increasing list of at least "
                            "2 speeds"))
            for k in lists:
                if len(p[k]) != s.size:
                    out.append((k, f"{len(p[k])} values given for {s.size} speeds"))
        if not any(p.get(k) is not None for k in ("k", "c", "kxx", "cxx", "k_tilt", "c_tilt")
                   + _RADIAL):
            out.append(("k", "a bearing needs at least one stiffness or damping coefficient"))
        return out

    @property
    def nodes(self):
        return tuple(int(n) for n in self.params["nodes"])

    def glyphs(self, coords):
        return [Spring(self.nodes)]

    def _local_dofs(self):
        p = self.params
        names = ["uy", "uz"]
        if p.get("kxx") is not None or p.get("cxx") is not None:
            names.insert(0, "ux")
        if p.get("k_tilt") is not None or p.get("c_tilt") is not None:
            names += ["ry", "rz"]
        return names

    def dofs(self):
        names = self._local_dofs()
        return tuple((n, d) for n in self.nodes for d in names)

    def coefficients(self, speed: float) -> dict[str, float]:
        """The eight radial coefficients at speed [rad/s] (interpolated, held outside)."""
        p = self.params
        out = {}
        for k in _RADIAL:
            v = p.get(k)
            if v is None:
                v = p.get(k[0]) if k in ("kyy", "kzz", "cyy", "czz") else None
            if v is None:
                out[k] = 0.0
            elif isinstance(v, (list, tuple, np.ndarray)):
                out[k] = float(np.interp(speed, p["speeds"], v))
            else:
                out[k] = float(v)
        return out

    def matrices(self, ctx):
        p = self.params
        ratio = ctx.spool_ratio(p["speed_spool"]) if p.get("speed_spool") else 1.0
        co = self.coefficients(ctx.speed * ratio)
        names = self._local_dofs()
        m = len(names)
        Kb, Cb = np.zeros((m, m)), np.zeros((m, m))
        iy = names.index("uy")
        Kb[iy:iy + 2, iy:iy + 2] = [[co["kyy"], co["kyz"]], [co["kzy"], co["kzz"]]]
        Cb[iy:iy + 2, iy:iy + 2] = [[co["cyy"], co["cyz"]], [co["czy"], co["czz"]]]
        if "ux" in names:
            Kb[0, 0], Cb[0, 0] = p.get("kxx") or 0.0, p.get("cxx") or 0.0
        if "ry" in names:
            j = names.index("ry")
            Kb[j, j] = Kb[j + 1, j + 1] = p.get("k_tilt") or 0.0
            Cb[j, j] = Cb[j + 1, j + 1] = p.get("c_tilt") or 0.0
        if len(self.nodes) == 2:
            pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
            Kb, Cb = np.kron(pair, Kb), np.kron(pair, Cb)
        return ElementMatrices(self.dofs(), K=Kb, C=Cb)

    @classmethod
    def contract_examples(cls):
        cross = {"kyy": 2e7, "kyz": 5e6, "kzy": -8e6, "kzz": 3e7,
                 "cyy": 1e3, "cyz": 50.0, "czy": 80.0, "czz": 2e3}
        at = {1: (0.2, 0.0, 0.0)}
        pair = {1: (0.2, 0.0, 0.0), 2: (0.2, 0.0, 0.0)}  # rotor and stator node at one station
        return [
            (at, {"nodes": [1], "k": 1e7, "c": 500.0}, None),  # isotropic, to ground
            (at, {"nodes": [1], **cross}, None),  # cross-coupled, to ground
            (pair, {"nodes": [1, 2], "k": 1e7, "c": 500.0}, None),  # isotropic, two nodes
            (pair, {"nodes": [1, 2], **cross}, None),  # cross-coupled, two nodes
            (at, {"nodes": [1], "kyy": 1e7, "kzz": 2e7, "cyy": 100.0, "czz": 200.0,
                  "kxx": 5e6, "cxx": 50.0, "k_tilt": 1e4, "c_tilt": 2.0}, None),  # axial + tilt
            (pair, {"nodes": [1, 2], "k": 1e7, "kxx": 5e6, "k_tilt": 1e4, "c_tilt": 2.0},
             None),  # axial + tilt between two nodes
            # speed table, cross-coupled (fluid-film like)
            (at, {"nodes": [1], "speeds": [0.0, 100.0, 300.0],
                  "kyy": [1e7, 2e7, 4e7], "kzz": [1.5e7, 2.5e7, 5e7],
                  "kyz": [0.0, 1e6, 3e6], "kzy": [0.0, -1e6, -3e6],
                  "cyy": [300.0, 400.0, 600.0], "czz": [300.0, 400.0, 600.0]}, None),
            # speed table, symmetric, two nodes, referred to a spool
            (pair, {"nodes": [1, 2], "speeds": [50.0, 150.0], "kyy": [1e6, 3e6],
                    "kzz": [2e6, 2e6], "c": 80.0, "speed_spool": "hp"}, None),
        ]
