"""Stator suspension: spring–damper(–mass) from stator nodes to ground, anisotropic, possibly in
one direction only.

On each DOF of ``directions`` (subset of ux, uy, uz) the node is tied to ground — or to
``to_node`` (e.g. a wing node, seed section 4.5.2) — by k_d, c_d; ``mass`` adds a lumped mass on
the same DOFs of ``node``. DOFs not listed are not touched, so a wing that only moves vertically
is ``{node: W, directions: [uz], kz: …, mass: …}``.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element import ElementMatrices, Field, LinearElement

_DIRS = ("ux", "uy", "uz")


class StatorSuspension(LinearElement):
    type_name = "stator_suspension"
    summary = "anisotropic spring-damper(-mass) support of a stator node, 1 to 3 directions"
    fields = {
        "node": Field("node", required=True, doc="supported node"),
        "to_node": Field("node", doc="attach to this node instead of ground"),
        "directions": Field("dofs", default=["uy", "uz"], doc="DOFs supported (ux, uy, uz)"),
        **{f"k{d}": Field("float", check="nonnegative", default=0.0, doc=f"stiffness along {d} [N/m]")
           for d in "xyz"},
        **{f"c{d}": Field("float", check="nonnegative", default=0.0, doc=f"damping along {d} [N s/m]")
           for d in "xyz"},
        "kyz": Field("float", default=0.0, doc="symmetric y–z coupling stiffness [N/m] "
                     "(principal axes at an angle)"),
        "mass": Field("float", unit="mass", check="nonnegative", default=0.0,
                      doc="lumped mass on the supported DOFs of node [kg]"),
    }

    @classmethod
    def cross_check(cls, p):
        dirs = p.get("directions") or []
        out = [("directions", f"{d} is not a translational DOF ({', '.join(_DIRS)})")
               for d in dirs if d not in _DIRS]
        for d in _DIRS:
            if d not in dirs and (p.get("k" + d[1]) or p.get("c" + d[1])):
                out.append(("k" + d[1], f"stiffness/damping along {d} given but {d} is not in "
                            "directions"))
        if p.get("kyz") and not ("uy" in dirs and "uz" in dirs):
            out.append(("kyz", "kyz needs both uy and uz in directions"))
        if p.get("to_node") is not None and p.get("to_node") == p.get("node"):
            out.append(("to_node", "to_node must differ from node"))
        return out

    @property
    def nodes(self):
        n = (int(self.params["node"]),)
        return n + ((int(self.params["to_node"]),) if self.params.get("to_node") is not None else ())

    def dofs(self):
        dirs = [d for d in _DIRS if d in self.params["directions"]]
        return tuple((n, d) for n in self.nodes for d in dirs)

    def matrices(self, ctx):
        p = self.params
        dirs = [d for d in _DIRS if d in p["directions"]]
        k = np.diag([p["k" + d[1]] for d in dirs])
        c = np.diag([p["c" + d[1]] for d in dirs])
        if "uy" in dirs and "uz" in dirs:
            i, j = dirs.index("uy"), dirs.index("uz")
            k[i, j] = k[j, i] = p.get("kyz") or 0.0
        m = np.eye(len(dirs)) * p["mass"]
        if len(self.nodes) == 2:
            pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
            k, c = np.kron(pair, k), np.kron(pair, c)
            m = np.kron(np.diag([1.0, 0.0]), m)
        return ElementMatrices(self.dofs(), M=m if p["mass"] else None, C=c, K=k)
