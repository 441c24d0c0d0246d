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
from windmill_fe.element.glyphs import Support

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
        dirs = p.get("directions")
        if dirs is None:  # absent: the schema default (params built in Python may omit it)
            dirs = cls.fields["directions"].default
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

    def glyphs(self, coords):
        return [Support(self.nodes[0], tuple(self.params.get("directions") or ("uy", "uz")))]

    def _value(self, key):
        """params[key], or the schema default when the key is absent (elements built in Python
        need not repeat the defaults the YAML loader fills in)."""
        v = self.params.get(key)
        return self.fields[key].default if v is None else v

    def dofs(self):
        dirs = [d for d in _DIRS if d in self._value("directions")]
        return tuple((n, d) for n in self.nodes for d in dirs)

    def matrices(self, ctx):
        dirs = [d for d in _DIRS if d in self._value("directions")]
        k = np.diag([float(self._value("k" + d[1])) for d in dirs])
        c = np.diag([float(self._value("c" + d[1])) for d in dirs])
        if "uy" in dirs and "uz" in dirs:
            i, j = dirs.index("uy"), dirs.index("uz")
            k[i, j] = k[j, i] = float(self._value("kyz"))
        mass = float(self._value("mass"))
        m = np.eye(len(dirs)) * mass
        if len(self.nodes) == 2:
            pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
            k, c = np.kron(pair, k), np.kron(pair, c)
            m = np.kron(np.diag([1.0, 0.0]), m)
        return ElementMatrices(self.dofs(), M=m if mass else None, C=c, K=k)

    @classmethod
    def contract_examples(cls):
        at = {1: (0.4, 0.0, 0.3)}
        pair = {1: (0.4, 0.0, 0.3), 8: (0.4, 0.0, 0.9)}
        return [
            (at, {"node": 1, "directions": ["uz"], "kz": 5e6, "cz": 200.0}, None),  # one direction
            # default directions (uy, uz), principal axes at an angle (symmetric kyz)
            (at, {"node": 1, "ky": 4e6, "kz": 9e6, "kyz": 2e6, "cy": 100.0, "cz": 300.0}, None),
            (at, {"node": 1, "directions": ["ux", "uy", "uz"], "kx": 1e7, "ky": 2e6, "kz": 3e6,
                  "cx": 10.0, "mass": 3.0}, None),  # three directions, with mass
            (pair, {"node": 1, "to_node": 8, "directions": ["uy", "uz"], "ky": 2e6, "kz": 1e6,
                    "kyz": -5e5, "cy": 20.0, "cz": 20.0}, None),  # to another node
            (pair, {"node": 8, "to_node": 1, "directions": ["uz"], "kz": 1e6, "cz": 5.0,
                    "mass": 40.0}, None),  # a wing on a pylon: one direction, to_node, mass
        ]
