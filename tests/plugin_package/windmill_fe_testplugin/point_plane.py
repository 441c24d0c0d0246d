"""Point-on-plane unilateral spring: one node against a fixed plane (a stop, a snubber).

The node's displacement u = (ux, uy, uz) [m] along the plane's unit normal n closes the gap g
[m]; beyond it a spring of stiffness k [N/m] pushes back along −n:

    f = −k ⟨n·u − g⟩₊ n,    ∂f/∂u = −k H(n·u − g) n nᵀ,    ∂f/∂v = 0,

with ⟨x⟩₊ = max(x, 0) and H the unit step (the Jacobian of the kink taken as H(0) = 0).
Written against the documented element protocol only (windmill_fe.element): the viewer
draws it from its glyphs (a square plate at the gap, drawn magnified), the solvers and plots
read its gap from its clearance hook, and renders mark its node with its force.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element import Field, NonlinearElement
from windmill_fe.element.glyphs import Patch

_TRANSLATIONS = ("ux", "uy", "uz")


class PointPlaneContact(NonlinearElement):
    """Unilateral spring of a node against a fixed plane at gap g along the normal n."""

    type_name = "point_plane_contact"
    summary = "unilateral spring of one node against a fixed plane (gap, normal, stiffness)"
    fields = {
        "node": Field("node", required=True, doc="the contacting node"),
        "normal": Field("floats", required=True, length=3,
                        doc="normal of the plane, pointing away from the node (normalized)"),
        "gap": Field("float", required=True, unit="length", check="positive",
                     doc="distance g from the node to the plane along the normal [m]"),
        "k": Field("float", required=True, check="positive", doc="contact stiffness [N/m]"),
        "plate": Field("float", unit="length", check="positive",
                       doc="side of the drawn plate [m] (default 40 gaps)"),
    }

    def __init__(self, params, name="", spool=None, group=None):
        super().__init__(params, name, spool, group)
        self.refresh()

    @classmethod
    def contract_examples(cls):
        """Configurations for the element contract tests: [(nodes, params, spool)]."""
        at = {1: (0.3, 0.0, 0.0)}
        return [(at, {"node": 1, "normal": [0.0, 1.0, 0.0], "gap": 1e-3, "k": 1e7}, None),
                (at, {"node": 1, "normal": [0.2, -0.6, 0.8], "gap": 5e-4, "k": 3e8}, None)]

    @classmethod
    def cross_check(cls, p):
        n = p.get("normal")
        if n is not None and not np.linalg.norm(np.asarray(n, float)) > 0:
            return [("normal", "the normal must not be the zero vector")]
        return []

    def refresh(self):
        """Re-read gap, stiffness and normal from ``params`` (e.g. continuation in the gap)."""
        p = self.params
        n = np.asarray(p["normal"], float)
        self.n = n / np.linalg.norm(n)
        self.g = float(p["gap"])
        self.k = float(p["k"])

    # --- protocol ---------------------------------------------------------------------
    @property
    def nodes(self):
        return (int(self.params["node"]),)

    def dofs(self):
        return tuple((self.nodes[0], d) for d in _TRANSLATIONS)

    @property
    def velocity_dependent(self) -> bool:
        return False

    def evaluate(self, u, v, phase, jacobian: bool = True):
        u = np.asarray(u, float)
        pen = self.n @ u - self.g                              # (n_t,) penetration [m]
        f = -self.k * np.maximum(pen, 0.0)[None, :] * self.n[:, None]
        if not jacobian:
            return f, None, None
        on = (pen > 0).astype(float)
        Ju = -self.k * np.outer(self.n, self.n)[:, :, None] * on[None, None, :]
        return f, Ju, np.zeros_like(Ju)

    def force(self, u, v, phase):
        return self.evaluate(u, v, phase, jacobian=False)[0]

    def jacobian(self, u, v, phase):
        return self.evaluate(u, v, phase)[1:]

    # --- optional hooks ---------------------------------------------------------------
    def clearance(self):
        """The gap g [m] the node closes before touching."""
        return self.g

    def kinematics(self, u, v, phase):
        """Penetration ``delta`` = n·u − g [m] and normal force ``f_n`` [N], each (n_t,)."""
        pen = self.n @ np.asarray(u, float) - self.g
        return {"delta": pen, "f_n": self.k * np.maximum(pen, 0.0)}

    def glyphs(self, coords):
        """The plane as a square plate centred at the node's foot on it (x0 + g n); it stands
        the gap g n off the body drawn at the node (the viewer adds that body's radius and
        draws the gap magnified)."""
        x0 = np.asarray(coords([self.nodes[0]])[0], float)
        a = np.cross(self.n, (1.0, 0.0, 0.0))
        if np.linalg.norm(a) < 1e-6:
            a = np.cross(self.n, (0.0, 1.0, 0.0))
        a /= np.linalg.norm(a)
        b = np.cross(self.n, a)
        half = 0.5 * float(self.params.get("plate") or 40.0 * self.g)
        foot = x0 + self.g * self.n
        corners = foot + half * np.array([a + b, -a + b, -a - b, a - b])
        return [Patch(corners, shift=self.g * self.n, standoff=self.nodes[0])]

    @classmethod
    def contract_examples(cls):
        """(nodes, params, spool) instances for the element contract tests: a normal along an
        axis and an oblique one."""
        return [({1: (0.0, 0.0, 0.0)}, {"node": 1, "normal": [0.0, 0.0, -1.0], "gap": 1e-4,
                                        "k": 1e7}, None),
                ({3: (0.2, 0.0, 0.0)}, {"node": 3, "normal": [0.0, 0.6, 0.8], "gap": 2e-4,
                                        "k": 5e6, "plate": 0.01}, "rotor")]
