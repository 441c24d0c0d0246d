"""FE model -> 3D surface with a linear deformation operator, for off-screen renders and export.

What is drawn comes from the elements: each declares glyphs
(:meth:`~windmill_fe.element.ElementBase.glyphs`, :mod:`windmill_fe.element.glyphs`) and this
module draws every glyph type one way, whatever element declared it; it knows no element type
and reads no element parameter. A :class:`Scene` holds one :class:`Part` per kind of surface
(the glyphs' ``part`` hint: "shaft": spinning tubes, "structure": non-spinning tubes (casings,
stator tubes), "disc", "blades", "stator": contact rings, casings and stops, "bearing" /
"support" / "mass": symbols; "axis": the tube centrelines as lines). Every part is a set of
*stations* (a tube cross-section at one axial position, a rigid body's reference node) and
surface points attached to them:

    p = c_st + R_x(ratio_st φ) r0 + s (t_st + rigid · θ_st × R_x(ratio_st φ) r0)

with c_st the undeformed station centre [m], r0 the point's offset from it, φ the reference
spool angle [rad] (spinning parts turn about x with their spool ratio), s the displacement
scale, and the station translation t_st and rotation θ_st linear in the DOF vector q:
(t, θ) = (B_t q, B_r q) with sparse B built once. A frame is then one sparse product per part
and a few vectorized array operations: no loop over points, elements or frames.

Tubes (beams; elements/beam.py convention). In the element's local frame (x' along the axis, y', z')
the bending displacements between the nodes are the cubic Hermite interpolants of the nodal
deflections and rotations, v(ξ) = H1 v1 + H2 L θz1 + H3 v2 + H4 L θz2 (θz = dv/dx') and
w(ξ) = H1 w1 − H2 L θy1 + H3 w2 − H4 L θy2 (θy = −dw/dx'), with H1 = 1 − 3ξ² + 2ξ³,
H2 = ξ − 2ξ² + ξ³, H3 = 3ξ² − 2ξ³, H4 = ξ³ − ξ², ξ = x'/L; the axial displacement is linear.
(For a Timoshenko beam the nodal rotation includes shear; the interpolant uses it as the slope,
which is exact for Euler–Bernoulli beams and smooth for all.) The sections are carried by the
centreline (translated, not tilted), so at a node every surface point of a beam moves by the
node's displacement exactly.

Rigid bodies (discs, blades on their disc node, point masses) translate and rotate with their
node (small rotations θ × r). Contact glyphs are drawn with their clearance multiplied by
``gap_magnification`` (so that, with displacements magnified by the same factor, touching in
the picture is touching in the model); glyphs of unstated size are fitted to the discs and
tube sections drawn at their nodes (the rules are in :mod:`windmill_fe.element.glyphs`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from windmill_fe.element import line_frames
from windmill_fe.element.glyphs import (Blades, ContactRing, GapNodes, Mass, NodeBand,
                                        NodeRingContact, Patch, Spring, Support, Tube)
from windmill_fe.element.glyphs import Disc as DiscGlyph
from windmill_fe.errors import ModelError
from windmill_fe.model import DOF_NAMES

_CODE = {n: i for i, n in enumerate(DOF_NAMES)}
_EX = np.array([1.0, 0.0, 0.0])

#: default colours per part kind
COLORS = {"shaft": "#8f9aa6", "structure": "#c9a66b", "disc": "#4f7cac", "blades": "#d1d6db",
          "stator": "#b5651d", "bearing": "#3a3a3a", "support": "#6b8e23", "mass": "#7b3f99",
          "axis": "#202020"}


# ============================================================================ parts

@dataclass
class Part:
    """One kind of surface. ``faces`` in VTK's flat format ([n, i0, .., i(n-1), n, ...]);
    ``lines`` likewise for line cells (the axis part)."""

    kind: str
    station: np.ndarray            # (n_p,) station of each point
    offset: np.ndarray             # (n_p, 3) r0: point minus its station centre [m]
    centre: np.ndarray             # (n_st, 3) undeformed station centres [m]
    Bt: sp.csr_matrix              # (3 n_st, n_full): station translation per DOF
    Br: sp.csr_matrix | None       # (3 n_st, n_full): station rotation (rigid parts)
    ratio: np.ndarray              # (n_st,) spin ratio (0: not spinning)
    faces: np.ndarray | None = None
    lines: np.ndarray | None = None
    cell_data: dict = field(default_factory=dict)
    point_data: dict = field(default_factory=dict)
    #: named index sets into the points (e.g. "tips" of the blades, per element name)
    marks: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return len(self.station)

    @property
    def points0(self) -> np.ndarray:
        """Undeformed points [m] (φ = 0)."""
        return self.centre[self.station] + self.offset

    def station_motion(self, q: np.ndarray):
        """(t, θ): station translations and rotations, each (n_st, 3, n_q), for DOF vectors q
        (n_full, n_q) in the scene's full DOF space."""
        q = np.asarray(q)
        q2 = q.reshape(q.shape[0], -1)
        n_st = len(self.centre)
        t = np.asarray(self.Bt @ q2).reshape(n_st, 3, -1)
        r = None if self.Br is None else np.asarray(self.Br @ q2).reshape(n_st, 3, -1)
        return t, r

    def points(self, t=None, r=None, phi: float = 0.0, scale: float = 1.0,
               out: np.ndarray | None = None) -> np.ndarray:
        """Deformed points (n_p, 3) for station motions t, θ (n_st, 3) (from
        :meth:`station_motion`, one column), reference angle φ [rad] and scale s."""
        st = self.station
        off = self.offset
        if phi and np.any(self.ratio):
            a = self.ratio[st] * phi
            c, s = np.cos(a), np.sin(a)
            off = np.column_stack([off[:, 0], c * off[:, 1] - s * off[:, 2],
                                   s * off[:, 1] + c * off[:, 2]])
        p = np.add(self.centre[st], off, out=out)
        if t is not None and scale:
            p += scale * t[st]
            if r is not None:
                p += scale * np.cross(r[st], off)
        return p


@dataclass
class Scene:
    """Surfaces of a model. ``keys`` is the full DOF space (node * 8 + DOF code, sorted) in
    which DOF vectors are given to the parts; :meth:`full` maps labelled vectors into it."""

    parts: dict
    keys: np.ndarray
    length: float            # characteristic model size [m] (largest bounding-box side)
    radius: float            # characteristic section radius [m]
    gap_magnification: float = 1.0
    node_xyz: dict = field(default_factory=dict)   # drawn node positions [m]
    contact: list = field(default_factory=list)    # contact-point descriptors (see render)
    disc_nodes: list = field(default_factory=list)  # nodes carrying a disc glyph
    tube_nodes: list = field(default_factory=list)  # nodes on tubes (beams)

    @property
    def n_full(self) -> int:
        return len(self.keys)

    def index(self, labels) -> np.ndarray:
        """Positions in the full DOF space of (node, DOF) labels; -1 where absent."""
        k = np.fromiter((int(n) * 8 + _CODE[str(d)] for n, d in labels), np.int64,
                        count=len(labels))
        i = np.minimum(np.searchsorted(self.keys, k), len(self.keys) - 1)
        return np.where(self.keys[i] == k, i, -1)

    def full(self, labels, values) -> np.ndarray:
        """Scatter ``values`` (n_labels, ...) given on (node, DOF) ``labels`` into the full
        space (n_full, ...); DOFs not given (constrained, unused) are zero."""
        values = np.asarray(values)
        idx = self.index(labels)
        out = np.zeros((self.n_full,) + values.shape[1:], values.dtype)
        ok = idx >= 0
        out[idx[ok]] = values[ok]
        return out

    def polydata(self, kind: str, points=None):
        """The part as a pyvista PolyData (undeformed unless ``points`` is given)."""
        import pyvista as pv
        part = self.parts[kind]
        pts = part.points0 if points is None else points
        mesh = pv.PolyData(np.ascontiguousarray(pts, float),
                           faces=part.faces, lines=part.lines)
        for k, v in part.cell_data.items():
            mesh.cell_data[k] = v
        for k, v in part.point_data.items():
            mesh.point_data[k] = v
        return mesh


# ============================================================================ builders

class _Builder:
    """Accumulates stations, points and cells of one part."""

    def __init__(self, kind, scene_keys):
        self.kind = kind
        self.keys = scene_keys
        self.centres, self.ratios = [], []
        self.bt = ([], [], [])   # rows, cols, vals
        self.br = ([], [], [])
        self.rigid = False
        self.stations, self.offsets = [], []
        self.faces, self.lines = [], []
        self.cell = {}
        self.marks = {}
        self.n_st = 0
        self.n_p = 0

    def col(self, nodes, dofs):
        """Full-space columns of (node, dof) pairs (arrays), -1 when absent."""
        k = np.asarray(nodes, np.int64) * 8 + np.asarray([_CODE[d] for d in np.ravel(dofs)]
                                                         ).reshape(np.shape(dofs))
        i = np.minimum(np.searchsorted(self.keys, k), len(self.keys) - 1)
        return np.where(self.keys[i] == k, i, -1)

    def add_stations(self, centres, ratio):
        centres = np.asarray(centres, float).reshape(-1, 3)
        first = self.n_st
        self.centres.append(centres)
        self.ratios.append(np.broadcast_to(np.asarray(ratio, float), (len(centres),)))
        self.n_st += len(centres)
        return first + np.arange(len(centres))

    def add_operator(self, which, stations, comp, cols, vals):
        """B[3 st + comp, col] += val (broadcast arrays); absent columns (-1) dropped."""
        st, comp, cols, vals = np.broadcast_arrays(stations, comp, cols, vals)
        ok = (cols >= 0) & (vals != 0)
        rows, cc, vv = self.bt if which == "t" else self.br
        rows.append((3 * st + comp)[ok]); cc.append(cols[ok]); vv.append(vals[ok])

    def add_rigid(self, stations, nodes):
        """Stations moving rigidly with nodes: translation u and rotation θ of each node."""
        self.rigid = True
        stations = np.asarray(stations)[:, None]
        nodes = np.asarray(nodes)[:, None]
        comp = np.arange(3)[None, :]
        for which, names in (("t", ("ux", "uy", "uz")), ("r", ("rx", "ry", "rz"))):
            cols = self.col(np.broadcast_to(nodes, (len(nodes), 3)),
                            np.broadcast_to(np.array(names), (len(nodes), 3)))
            self.add_operator(which, stations, comp, cols, 1.0)

    def add_points(self, stations, offsets, cells=None, ncell=4, cell_data=None, lines=None):
        """Points at ``stations`` (n,) with offsets (n, 3); ``cells`` (n_c, ncell) local point
        indices of polygons (or ``lines`` (n_l, 2))."""
        first = self.n_p
        self.stations.append(np.asarray(stations, np.int64))
        self.offsets.append(np.asarray(offsets, float).reshape(-1, 3))
        self.n_p += len(self.stations[-1])
        if cells is not None and len(cells):
            cells = np.asarray(cells, np.int64) + first
            self.faces.append(np.column_stack([np.full(len(cells), cells.shape[1]), cells]).ravel())
            for k, v in (cell_data or {}).items():
                self.cell.setdefault(k, []).append(np.broadcast_to(v, (len(cells),)))
        if lines is not None and len(lines):
            lines = np.asarray(lines, np.int64) + first
            self.lines.append(np.column_stack([np.full(len(lines), 2), lines]).ravel())
        return first + np.arange(len(self.stations[-1]))

    def build(self, n_full) -> Part | None:
        if not self.n_p:
            return None

        def mat(acc):
            r = np.concatenate(acc[0]) if acc[0] else np.zeros(0, np.int64)
            c = np.concatenate(acc[1]) if acc[1] else np.zeros(0, np.int64)
            v = np.concatenate(acc[2]) if acc[2] else np.zeros(0)
            return sp.csr_matrix((v, (r, c)), shape=(3 * self.n_st, n_full))

        # VTK orders line cells before polygons: cell data only for polygon-only parts
        cell = {} if self.lines else {k: np.concatenate(v) for k, v in self.cell.items()}
        return Part(self.kind, np.concatenate(self.stations), np.concatenate(self.offsets),
                    np.concatenate(self.centres), mat(self.bt),
                    mat(self.br) if self.rigid else None, np.concatenate(self.ratios),
                    faces=np.concatenate(self.faces) if self.faces else None,
                    lines=np.concatenate(self.lines) if self.lines else None,
                    cell_data=cell, marks=self.marks)


def _sweep_cells(n_b, n_pp, n_c, closed_profile: bool):
    """Quad cells (n_b * n_seg * n_c, 4) of a swept/revolved profile: body b, profile point k,
    section point c -> local index (b n_pp + k) n_c + c."""
    k = np.arange(n_pp if closed_profile else n_pp - 1)
    k1 = (k + 1) % n_pp
    c = np.arange(n_c)
    c1 = (c + 1) % n_c
    b = np.arange(n_b)[:, None, None]
    base = b * n_pp
    i00 = (base + k[None, :, None]) * n_c + c[None, None, :]
    i01 = (base + k[None, :, None]) * n_c + c1[None, None, :]
    i11 = (base + k1[None, :, None]) * n_c + c1[None, None, :]
    i10 = (base + k1[None, :, None]) * n_c + c[None, None, :]
    quads = np.stack([i00, i01, i11, i10], axis=-1).reshape(-1, 4)
    band = np.broadcast_to(c[None, None, :], i00.shape).reshape(-1)
    return quads, band


def hermite_operator(lam, L, xi):
    """Station displacement operator of beams: A (n_el, n_xi, 3, 12) with the global
    displacement at ξ equal to A @ q_e, q_e = (ux, uy, uz, rx, ry, rz) of node 1 then node 2
    in global axes; cubic Hermite bending, linear axial (module docstring)."""
    xi = np.asarray(xi, float)
    H1 = 1 - 3 * xi ** 2 + 2 * xi ** 3
    H2 = xi - 2 * xi ** 2 + xi ** 3
    H3 = 3 * xi ** 2 - 2 * xi ** 3
    H4 = xi ** 3 - xi ** 2
    n, m = len(L), len(xi)
    S = np.zeros((n, m, 3, 12))  # local displacement from local DOFs
    S[:, :, 0, 0] = 1 - xi
    S[:, :, 0, 6] = xi
    S[:, :, 1, 1] = H1
    S[:, :, 1, 5] = H2[None, :] * L[:, None]
    S[:, :, 1, 7] = H3
    S[:, :, 1, 11] = H4[None, :] * L[:, None]
    S[:, :, 2, 2] = H1
    S[:, :, 2, 4] = -H2[None, :] * L[:, None]
    S[:, :, 2, 8] = H3
    S[:, :, 2, 10] = -H4[None, :] * L[:, None]
    # q_local = T q_global with T = blockdiag(λ x4); global displacement = λᵀ d_local
    S4 = S.reshape(n, m, 3, 4, 3)
    return np.einsum("nia,nmibj,njc->nmabc", lam, S4, lam, optimize=True).reshape(n, m, 3, 12)


def build_scene(model, system=None, *, gap_magnification: float = 1.0,
                resolution: int | None = None, stations_per_beam: int | None = None) -> Scene:
    """The 3D surfaces of ``model`` (a :class:`windmill_fe.model.Model`): the glyphs its
    elements declare (:meth:`~windmill_fe.element.ElementBase.glyphs`), drawn by kind.

    ``resolution``: points around a circular section (discs and rings get twice as many);
    ``stations_per_beam``: sections per tube (≥ 2, ends included) at which the Hermite
    interpolant is evaluated. Defaults scale with the number of tubes n_b (the render cost is
    the triangle count): 24 points and 5 stations up to 300 tubes, 16 and 3 up to 1000, then
    16 and 2 (elements are then short against the model: the nodes alone draw a smooth line);
    ``gap_magnification``: factor on the drawn clearances of contact glyphs (drawing only).
    ``system`` is accepted for symmetry with the render functions (the DOF space is the
    model's six DOFs per node; constrained DOFs simply stay at zero).
    """
    if model is None:
        raise ValueError("build_scene needs the model (results do not carry their geometry)")
    els = list(model.elements)
    declared = [(e, list(e.glyphs(model.coords))) for e in els]
    tubes = [(e, g) for e, gs in declared for g in gs if isinstance(g, Tube)]
    discs = [(e, g) for e, gs in declared for g in gs if isinstance(g, DiscGlyph)]
    n_beams = len(tubes)
    if resolution is None:
        resolution = 24 if n_beams <= 300 else 16
    if stations_per_beam is None:
        stations_per_beam = 5 if n_beams <= 300 else 3 if n_beams <= 1000 else 2
    if stations_per_beam < 2:
        raise ValueError(f"stations_per_beam must be >= 2 (got {stations_per_beam})")
    if resolution < 3:
        raise ValueError(f"resolution must be >= 3 points around a section (got {resolution})")
    ids = np.array(sorted(model.nodes), np.int64)
    if not len(ids):
        raise ModelError([model.problem("nodes", "the model has no nodes to draw")])
    keys = (ids[:, None] * 8 + np.arange(6)[None, :]).ravel()
    n_full = len(keys)
    xyz = {int(i): np.asarray(model.nodes[int(i)].xyz, float) for i in ids}
    allxyz = np.array(list(xyz.values()))
    clearances = [float(g.clearance) for _, gs in declared for g in gs
                  if isinstance(g, ContactRing)]
    length = float(np.ptp(allxyz, axis=0).max())
    if not length > 0:  # lumped models with coincident nodes (the seed's 4-DOF Jeffcott)
        length = 20.0 * max(clearances) if clearances else 1.0
    M = float(gap_magnification)
    if not M > 0:
        raise ValueError(f"gap_magnification must be > 0 (got {gap_magnification})")

    # --- section radius at each node (for glyph sizes and rotor radii)
    node_r: dict[int, float] = {}
    for _, g in tubes:
        for n in g.nodes:
            node_r[n] = max(node_r.get(n, 0.0), g.radius)
    radius = float(np.median(list(node_r.values()))) if node_r else 0.01 * length
    disc_geo = {g.node: _disc_size(g, radius) for _, g in discs}

    # --- drawn node positions: nodes standing a gap off a contact pushed out by the magnified gap
    draw = dict(xyz)
    if M != 1.0:
        for _, gs in declared:
            for g in gs:
                if isinstance(g, GapNodes):
                    dirs, gaps = np.asarray(g.directions, float), np.asarray(g.gaps, float)
                    for n, d, h in zip(g.nodes, dirs, gaps):
                        draw[int(n)] = draw[int(n)] + d * (M - 1) * h

    def ratio(el):
        return model.spool_ratio(el.spool) if el.spool is not None else 0.0

    sizes = _Sizes(node_r, radius, disc_geo, length, M, {n for _, g in tubes for n in g.nodes})
    builders = {k: _Builder(k, keys) for k in COLORS}
    _add_beams(builders, tubes, draw, ratio, resolution, stations_per_beam)
    for e, g in discs:
        _add_disc(builders[g.part], g.node, draw, disc_geo[g.node], ratio(e), 2 * resolution)
    scene_contact = []
    for e, gs in declared:
        for g in gs:
            if isinstance(g, (Tube, DiscGlyph, GapNodes)):
                continue
            add = _DRAW.get(type(g))
            if add is None:
                raise ValueError(f"element {e.name!r} declares a glyph the viewer does not "
                                 f"know: {type(g).__name__} (windmill_fe.element.glyphs)")
            desc = add(builders, g, e, draw, sizes, 2 * resolution, ratio(e))
            if desc:
                scene_contact.append(desc)
    parts = {}
    for k, b in builders.items():
        part = b.build(n_full)
        if part is not None:
            parts[k] = part
    if not parts:
        raise ModelError([model.problem("elements", "nothing to draw: the model has no beams, "
                                        "discs, contact rings or supports")])
    return Scene(parts, keys, length, radius, M, draw, scene_contact,
                 sorted({g.node for _, g in discs}), sorted(sizes.tube_nodes))


@dataclass
class _Sizes:
    """What the glyphs drawn so far put at the nodes, for glyphs sized to fit them."""

    node_r: dict          # node -> largest tube radius there [m]
    radius: float         # characteristic section radius [m]
    disc_geo: dict        # node -> (outer radius, inner radius, width) [m] of its disc
    length: float         # model size [m]
    M: float              # gap magnification
    tube_nodes: set


def _disc_size(g, shaft_radius) -> tuple[float, float, float]:
    """(outer radius, inner radius, width) [m] of a disc glyph; one of unknown size is 4 shaft
    radii wide and one thick."""
    if g.outer_radius is not None:
        return float(g.outer_radius), float(g.inner_radius), float(g.width)
    ro, w = 4 * shaft_radius, shaft_radius
    return float(ro), 0.0, float(max(w, 0.04 * ro))


# ----------------------------------------------------------------------------- tubes

def _add_beams(builders, tubes, xyz, ratio, n_c, n_s):
    if not tubes:
        return
    xi = np.linspace(0.0, 1.0, n_s)
    ids = np.array([g.nodes for _, g in tubes], np.int64)
    p1 = np.array([xyz[int(a)] for a in ids[:, 0]])
    p2 = np.array([xyz[int(b)] for b in ids[:, 1]])
    ref = np.array([(0.0, 0.0, 0.0) if g.orientation is None else g.orientation
                    for _, g in tubes], float)
    lam, L = line_frames(p1, p2, ref)
    A = hermite_operator(lam, L, xi)                                    # (n, n_s, 3, 12)
    rat = np.array([ratio(e) for e, _ in tubes])
    spinning = rat != 0
    names = np.array(DOF_NAMES)
    kind_of = np.where(spinning, "shaft", "structure")
    circ = np.array([not g.rectangular for _, g in tubes])
    ro = np.array([g.radius for _, g in tubes])
    ri = np.array([g.inner_radius if not g.rectangular else 0.0 for _, g in tubes])
    # axis (centrelines): one station per (element, ξ)
    for kind in ("shaft", "structure", "axis"):
        sel = np.ones(len(tubes), bool) if kind == "axis" else (kind_of == kind)
        if not sel.any():
            continue
        for shape in ((None,) if kind == "axis" else ("circle", "rect")):
            s = sel if shape is None else sel & (circ if shape == "circle" else ~circ)
            if not s.any():
                continue
            idx = np.flatnonzero(s)
            b = builders[kind]
            n = len(idx)
            centres = p1[idx, None, :] + xi[None, :, None] * (p2 - p1)[idx, None, :]
            st = b.add_stations(centres.reshape(-1, 3), np.repeat(rat[idx], n_s)).reshape(n, n_s)
            nodes12 = np.repeat(ids[idx], 6, axis=1)                     # (n, 12)
            dofs12 = np.tile(names, 2)
            cols = b.col(nodes12, np.broadcast_to(dofs12, nodes12.shape))  # (n, 12)
            b.add_operator("t", st[:, :, None, None], np.arange(3)[None, None, :, None],
                           cols[:, None, None, :], A[idx])
            if kind == "axis":
                seg = np.arange(n_s - 1)
                lines = (np.arange(n)[:, None, None] * n_s + np.stack([seg, seg + 1], -1)[None]
                         ).reshape(-1, 2)
                b.add_points(st.ravel(), np.zeros((n * n_s, 3)), lines=lines)
                continue
            e2, e3 = lam[idx, 1], lam[idx, 2]
            if shape == "circle":
                ang = 2 * np.pi * np.arange(n_c) / n_c
                unit = np.stack([np.cos(ang), np.sin(ang)], -1)           # (n_c, 2)
                sec = ro[idx, None, None] * unit[None]                    # (n, n_c, 2)
                rel = ri[idx] / ro[idx]
            else:
                w = np.array([float(tubes[i][1].width) for i in idx])
                h = np.array([float(tubes[i][1].height) for i in idx])
                corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float) / 2
                sec = corners[None] * np.stack([w, h], -1)[:, None, :]   # (n, 4, 2)
                rel = np.zeros(n)
            nc = sec.shape[1]
            for hollow in (False, True):
                hs = (rel > 0) if hollow else (rel == 0)
                if not hs.any():
                    continue
                j = np.flatnonzero(hs)
                if hollow:   # closed profile: outer forward, inner backward
                    kk = np.r_[np.arange(n_s), np.arange(n_s)[::-1]]
                    scale = np.concatenate([np.ones((len(j), n_s)),
                                            np.repeat(rel[j, None], n_s, 1)], 1)
                else:        # open profile: axis, outer surface, axis (end caps)
                    kk = np.r_[0, np.arange(n_s), n_s - 1]
                    scale = np.concatenate([np.zeros((len(j), 1)), np.ones((len(j), n_s)),
                                            np.zeros((len(j), 1))], 1)
                n_pp = len(kk)
                off = (scale[:, :, None, None] *
                       (sec[j, None, :, 0, None] * e2[j, None, None, :] +
                        sec[j, None, :, 1, None] * e3[j, None, None, :]))   # (j, n_pp, nc, 3)
                stations = np.broadcast_to(st[j][:, kk, None], (len(j), n_pp, nc))
                quads, band = _sweep_cells(len(j), n_pp, nc, closed_profile=hollow)
                stripe = ((band * 4) // nc) % 2 if kind == "shaft" else np.zeros_like(band)
                b.add_points(stations.ravel(), off.reshape(-1, 3), cells=quads,
                             cell_data={"stripe": stripe.astype(float)})


# ----------------------------------------------------------------------------- bodies

def _revolve(b, station, centre, profile, n_c, rigid_node=None, stripes=0):
    """Revolve a closed (axial offset, radius) profile about the x axis through ``centre``;
    points attached to ``station``. ``stripes``: number of coloured sectors (0: none)."""
    profile = np.asarray(profile, float)
    n_pp = len(profile)
    ang = 2 * np.pi * np.arange(n_c) / n_c
    off = np.stack([np.broadcast_to(profile[:, 0, None], (n_pp, n_c)),
                    profile[:, 1, None] * np.cos(ang)[None],
                    profile[:, 1, None] * np.sin(ang)[None]], -1)
    quads, band = _sweep_cells(1, n_pp, n_c, closed_profile=True)
    stripe = ((band * stripes) // n_c) % 2 if stripes else np.zeros(len(band))
    return b.add_points(np.full(n_pp * n_c, station), off.reshape(-1, 3), cells=quads,
                        cell_data={"stripe": stripe.astype(float)})


def _add_disc(b, node, xyz, geo, rat, n_c):
    ro, ri, w = geo
    st = b.add_stations([xyz[node]], rat)
    b.add_rigid(st, [node])
    prof = [(-w / 2, ri), (-w / 2, ro), (w / 2, ro), (w / 2, ri)]
    _revolve(b, st[0], xyz[node], prof, n_c, stripes=8 if rat else 0)


def _add_box(b, centre, half, rigid_node=None):
    """An axis-aligned box of half sizes ``half`` (scalar or 3) at ``centre``: its own
    station, fixed or moving rigidly with ``rigid_node``."""
    hs = np.broadcast_to(np.asarray(half, float), (3,))
    station = b.add_stations([centre], 0.0)[0]
    if rigid_node is not None:
        b.add_rigid([station], [rigid_node])
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
                      [1, 5, 7, 3]])
    b.add_points(np.full(8, station), corners * hs, cells=quads, cell_data={"stripe": 0.0})


def _add_spring(builders, g, e, xyz, sz, n_c, rat):
    """A pedestal to ground (one node) or a link line between two nodes."""
    nodes = g.nodes
    r = sz.node_r.get(nodes[0], sz.radius)
    b = builders[g.part]
    if len(nodes) == 1:   # a pedestal to ground (fixed), radially outward (below on the axis)
        c = np.asarray(xyz[nodes[0]], float)
        rad = np.hypot(c[1], c[2])
        d = np.r_[0.0, c[1:] / rad] if rad > 1e-9 * max(abs(c[0]), 1.0) else np.r_[0.0, 0, -1]
        s = min(r, 0.04 * sz.length)            # glyph size: small against the model
        h = 2 * s
        centre = c + d * (r + 0.2 * s + h / 2)
        half = np.array([0.5 * s, 0.5 * s, 0.5 * s])
        half[1:] += np.abs(d[1:]) * (h / 2 - 0.5 * s)
        _add_box(b, centre, half)
    else:                 # a link between two nodes: a line moving with both
        a, c = nodes
        st = b.add_stations([xyz[a], xyz[c]], 0.0)
        b.add_rigid(st, [a, c])
        if np.linalg.norm(xyz[a] - xyz[c]) > 0:
            b.add_points(st, np.zeros((2, 3)), lines=np.array([[0, 1]]))


def _add_support(builders, g, e, xyz, sz, n_c, rat):
    """Fixed blocks on the supported directions, outside the stator."""
    node = g.node
    c = xyz[node]
    r = 1.5 * max(sz.node_r.get(node, sz.radius), max((d[0] for d in sz.disc_geo.values()),
                                                      default=sz.radius))
    for d, axis in (("uy", 1), ("uz", 2)):
        if d not in g.directions:
            continue
        for sgn in (-1.0, 1.0):
            centre = c.copy()
            centre[axis] += sgn * r
            half = np.full(3, 0.08 * r)
            half[axis] = 0.2 * r
            _add_box(builders[g.part], centre, half)


def _add_mass(builders, g, e, xyz, sz, n_c, rat):
    _add_box(builders[g.part], xyz[g.node], 0.8 * sz.node_r.get(g.node, sz.radius),
             rigid_node=g.node)


def _rotor_radius(g, sz):
    """Rotor radius [m] of a contact ring: its own, else the disc's, else the tube's, else (a
    lumped rotor) five clearances, which draws the gap at a readable fraction of the ring."""
    node = g.rotor_node
    if g.rotor_radius is not None:
        return float(g.rotor_radius)
    if node in sz.disc_geo:
        return sz.disc_geo[node][0]
    if node in sz.node_r:
        return sz.node_r[node]
    return max(sz.radius, 5.0 * float(g.clearance))


def _add_contact_ring(builders, g, e, xyz, sz, n_c, rat):
    """Stator ring: inner radius R_r + M h about the stator node (or the rotor node's axis
    when grounded), shifted by M ε_s; a rotor ring where nothing draws the rotor."""
    rn, M = int(g.rotor_node), sz.M
    Rr = _rotor_radius(g, sz)
    h = float(g.clearance)
    width = sz.disc_geo[rn][2] if rn in sz.disc_geo else 2 * sz.node_r.get(rn, sz.radius)
    sn = g.stator_node
    b = builders[g.part]
    centre = np.array(xyz[rn], float) if sn is None else np.array(xyz[int(sn)], float)
    centre = centre.copy()
    centre[0] = xyz[rn][0]
    centre[1:] += M * np.array(g.stator_offset, float)
    st = b.add_stations([centre], 0.0)
    if sn is not None:
        b.add_rigid(st, [int(sn)])
    Ri = Rr + M * h
    t = max(0.12 * Rr, 2 * M * h)
    _revolve(b, st[0], centre, [(-width / 2, Ri), (-width / 2, Ri + t), (width / 2, Ri + t),
                                (width / 2, Ri)], n_c)
    if rn not in sz.disc_geo and (g.rotor_radius is not None or rn not in sz.node_r):
        # the rotor ring itself (no disc or shaft draws it)
        d = builders["disc"]
        rs = d.add_stations([xyz[rn]], rat)
        d.add_rigid(rs, [rn])
        _revolve(d, rs[0], xyz[rn], [(-width / 2, 0.0), (-width / 2, Rr), (width / 2, Rr),
                                     (width / 2, 0.0)], n_c, stripes=8 if rat else 0)
    return {"element": e.name, "type": e.type_name, "placement": "ring",
            "stator_centre": centre, "centre": centre,
            "stator_node": None if sn is None else int(sn), "radius": Ri, "x": xyz[rn][0],
            "rotor_radius": Rr, "clearance": h, "half_width": width / 2}


def _add_blades(builders, g, e, xyz, sz, n_c, rat):
    """Blades as thin radial plates on the disc node (turning with it); a rigid casing ring
    when the glyph has one. Returns the contact descriptor with the blade-tip point indices."""
    dn, M = int(g.node), sz.M
    a = np.asarray(g.angles, float)
    r1 = np.asarray(g.tip_radii, float)
    hub = float(g.hub_radius)
    chord = max(sz.disc_geo[dn][2] if dn in sz.disc_geo else 0.0, 0.3 * float(np.mean(r1 - hub)))
    b = builders[g.part]
    st = b.add_stations([xyz[dn]], rat)
    b.add_rigid(st, [dn])
    r0 = np.full(len(a), hub)
    er = np.stack([np.zeros_like(a), np.cos(a), np.sin(a)], -1)      # (nb, 3)
    x = np.array([-chord / 2, chord / 2, chord / 2, -chord / 2])
    rr = np.stack([r0, r0, r1, r1], -1)                                # (nb, 4)
    off = x[None, :, None] * _EX[None, None, :] + rr[:, :, None] * er[:, None, :]
    quads = np.arange(4 * len(a)).reshape(-1, 4)
    first = b.add_points(np.full(4 * len(a), st[0]), off.reshape(-1, 3), cells=quads,
                         cell_data={"stripe": 0.0})
    tip = float(np.max(r1)) if len(r1) else hub
    index = np.arange(len(a)) if g.index is None else np.asarray(g.index)
    desc = {"element": e.name, "type": e.type_name, "placement": "tips",
            "centre": np.r_[xyz[dn][0], 0.0, 0.0], "blade_points": first.reshape(-1, 4),
            "blades": index, "tip_radius": r1, "rotor_radius": tip,
            "clearance": float(g.clearance)}
    if g.casing is not None:
        cc, Rc = np.asarray(g.casing[0], float), float(g.casing[1])
        tip = float(np.max(r1)) if len(r1) else Rc
        Ri = tip + M * (Rc - tip)
        s = builders["stator"]
        centre = np.r_[xyz[dn][0], cc]
        cs = s.add_stations([centre], 0.0)
        t = max(0.05 * Rc, 2 * M * abs(Rc - tip))
        _revolve(s, cs[0], centre, [(-chord / 2, Ri), (-chord / 2, Ri + t), (chord / 2, Ri + t),
                                    (chord / 2, Ri)], n_c)
    return desc


def _add_node_band(builders, g, e, xyz, sz, n_c, rat):
    """A band through ring nodes that no tube draws (a casing or ring given by its contact
    element only): one translating station per node, a quad between neighbours."""
    nodes = [int(n) for n in g.nodes]
    if not nodes or any(n in sz.tube_nodes for n in nodes):
        return None
    b = builders[g.part]
    width = 2 * sz.radius
    pts = np.array([xyz[n] for n in nodes])
    st = b.add_stations(pts, 0.0)
    comp = np.arange(3)[None, :]
    cols = b.col(np.repeat(np.array(nodes)[:, None], 3, 1),
                 np.broadcast_to(np.array(["ux", "uy", "uz"]), (len(nodes), 3)))
    b.add_operator("t", st[:, None], comp, cols, 1.0)
    n = len(nodes)
    off = np.zeros((n, 2, 3))
    off[:, 0, 0], off[:, 1, 0] = -width / 2, width / 2
    j = np.arange(n)
    quads = np.stack([2 * j, 2 * j + 1, 2 * ((j + 1) % n) + 1, 2 * ((j + 1) % n)], -1)
    b.add_points(np.repeat(st, 2), off.reshape(-1, 3), cells=quads, cell_data={"stripe": 0.0})
    return None


def _node_ring_contact(builders, g, e, xyz, sz, n_c, rat):
    """Contact descriptor of contact points on the ring through nodes (drawn by bands)."""
    nodes = [int(n) for n in g.nodes]
    return {"element": e.name, "type": e.type_name, "placement": "node_ring",
            "centre": np.r_[xyz[nodes[0]][0], 0.0, 0.0], "inner": nodes,
            "rotor_radius": float(g.rotor_radius), "clearance": float(g.clearance)}


def _add_patch(builders, g, e, xyz, sz, n_c, rat):
    """A flat polygon, fixed or translating with its node, moved by (M − 1) times its shift
    (and by the radius of the body it stands off)."""
    pts = np.asarray(g.points, float).reshape(-1, 3)
    if g.shift is not None:
        shift = np.asarray(g.shift, float)
        pts = pts + (sz.M - 1) * shift
        if g.standoff is not None:
            n = int(g.standoff)
            r = sz.disc_geo[n][0] if n in sz.disc_geo else sz.node_r.get(n, 0.0)
            pts = pts + r * shift / np.linalg.norm(shift)
    b = builders[g.part]
    centre = pts.mean(axis=0)
    st = b.add_stations([centre], 0.0)
    if g.node is not None:
        n = int(g.node)
        cols = b.col(np.full((1, 3), n), np.array([["ux", "uy", "uz"]]))
        b.add_operator("t", st[:, None], np.arange(3)[None, :], cols, 1.0)
    b.add_points(np.full(len(pts), st[0]), pts - centre, cells=np.arange(len(pts))[None, :],
                 cell_data={"stripe": 0.0})
    return None


#: how each glyph type is drawn (tubes, discs and gap nodes are drawn first, see build_scene)
_DRAW = {ContactRing: _add_contact_ring, Blades: _add_blades, NodeBand: _add_node_band,
         NodeRingContact: _node_ring_contact, Spring: _add_spring, Support: _add_support,
         Mass: _add_mass, Patch: _add_patch}


def model_extent(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) corners [m] of the undeformed scene."""
    pts = np.concatenate([p.points0 for p in scene.parts.values()])
    return pts.min(axis=0), pts.max(axis=0)


__all__ = ["Scene", "Part", "build_scene", "hermite_operator", "model_extent", "COLORS"]
