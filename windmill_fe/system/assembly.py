"""Model -> LinearSystem: sparse global matrices assembled from COO triplets in one pass.

Equation of motion (ARCHITECTURE.md):  M q'' + (C + sum_s Omega_s G_s) q' + K q = f_u(t) + f_0,
with Omega_s = ratio_s * Omega the speed of spool s and Omega the reference speed [rad/s].
Arrays over time are time-last: forces have shape (n_dof, n_t).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from windmill_fe.element import AssemblyContext, BatchMatrices, LinearElement, is_nonlinear
from windmill_fe.errors import ModelError
from windmill_fe.model import DOF_NAMES, Dof, Model
from windmill_fe.system.linalg import UndampedModesError, all_undamped_modes, lowest_undamped_modes

_CODE = {n: i for i, n in enumerate(DOF_NAMES)}


def dof_keys(dofs) -> np.ndarray:
    """Integer key node*8 + code of DOF tuples (vectorized lookups)."""
    return np.fromiter((n * 8 + _CODE[d] for n, d in dofs), dtype=np.int64, count=len(dofs))


@dataclass
class DofMap:
    """Bijection between kept DOFs (node, name) and global indices 0..n-1 (sorted by node, DOF)."""

    keys: np.ndarray  # sorted int64 keys node*8 + code

    @property
    def n(self) -> int:
        return len(self.keys)

    @property
    def dofs(self) -> list[Dof]:
        return [(int(k // 8), DOF_NAMES[int(k % 8)]) for k in self.keys]

    def index(self, node: int, dof: str) -> int:
        """Global index of (node, dof); KeyError if the DOF is not kept."""
        k = int(node) * 8 + _CODE[dof]
        i = int(np.searchsorted(self.keys, k))
        if i >= len(self.keys) or self.keys[i] != k:
            raise KeyError(f"DOF {dof} of node {node} is not in the system (unused or constrained)")
        return i

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Indices of integer keys; -1 where the key is not kept (constrained)."""
        i = np.searchsorted(self.keys, keys)
        i = np.minimum(i, len(self.keys) - 1)
        return np.where(self.keys[i] == keys, i, -1)

    def nodes(self) -> np.ndarray:
        return np.unique(self.keys // 8)

    def has(self, node: int, dof: str) -> bool:
        try:
            self.index(node, dof)
            return True
        except KeyError:
            return False


@dataclass
class UnbalanceDofs:
    iy: int
    iz: int
    me: float
    phase: float
    spool: str
    ratio: float


def unbalance_components(me: float, ratio: float, phase: float, phi, omega, omega_dot):
    """(F_y, F_z) [N] of an unbalance m e = ``me`` [kg m] at angle ``phase`` [rad] on a spool at
    speed ratio r = ``ratio``, for reference angle φ [rad], speed Ω [rad/s] and acceleration
    Ω̇ [rad/s²] (arrays alike): with θ = r φ + phase, Ω_s = r Ω, (seed eq. 2.12 generalised to
    Ω̇ ≠ 0)  F_y + i F_z = m e (Ω_s² − i Ω̇_s) e^{iθ}. The one time-domain unbalance formula
    (:meth:`LinearSystem.unbalance_force`, the reduced problems' external force)."""
    th = ratio * phi + phase
    w2, wd = (ratio * omega) ** 2, ratio * omega_dot
    c, s = np.cos(th), np.sin(th)
    return me * (w2 * c + wd * s), me * (w2 * s - wd * c)


@dataclass
class LinearSystem:
    """Assembled linear system.

    ``M, C, K``: constant sparse parts (CSR); ``G[spool]``: gyroscopic matrix per unit spin speed
    of that spool; ``spool_ratio[spool]``: its speed ratio. Speed-dependent elements (bearing
    tables) are re-evaluated by :meth:`K_at` / :meth:`C_at`.
    """

    dof_map: DofMap
    M: sp.csr_matrix
    C: sp.csr_matrix
    K: sp.csr_matrix
    G: dict[str, sp.csr_matrix]
    spool_ratio: dict[str, float]
    unbalances: list[UnbalanceDofs] = field(default_factory=list)
    f0: np.ndarray | None = None  # constant force (side loads, gravity) [N]
    outputs: dict[str, tuple[int, ...]] = field(default_factory=dict)
    model: Model | None = None
    #: the YAML ``modal_damping`` as applied (see :func:`modal_damping_matrix`), else None
    modal_damping: "ModalDampingTable | None" = None
    _speed_elements: list = field(default_factory=list, repr=False)
    _ctx: AssemblyContext | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return self.dof_map.n

    @property
    def dofs(self) -> list[Dof]:
        return self.dof_map.dofs

    @property
    def speed_dependent(self) -> bool:
        return bool(self._speed_elements)

    # --- speed-dependent parts -------------------------------------------------------------
    def _speed_part(self, speed: float):
        if not self._speed_elements:
            return None
        ctx = AssemblyContext(self._ctx.coords, self._ctx.spool_ratio, float(speed))
        parts = assemble_elements(self._speed_elements, ctx, self.dof_map, self.spool_ratio,
                                   self.model)
        return parts

    def matrices_at(self, speed: float = 0.0):
        """(M, C(Ω), K(Ω), G_Ω) at reference speed Ω [rad/s], with G_Ω = sum_s ratio_s G_s so
        that the velocity term is (C + Ω G_Ω)."""
        M, C, K = self.M, self.C, self.K
        part = self._speed_part(speed)
        if part is not None:
            M, C, K = M + part["M"], C + part["C"], K + part["K"]
        return M, C, K, self.G_total()

    def K_at(self, speed: float) -> sp.csr_matrix:
        return self.matrices_at(speed)[2]

    def C_at(self, speed: float) -> sp.csr_matrix:
        return self.matrices_at(speed)[1]

    def G_total(self) -> sp.csr_matrix:
        """sum_s ratio_s G_s: gyroscopic matrix per unit *reference* speed."""
        out = sp.csr_matrix((self.n, self.n))
        for s, g in self.G.items():
            out = out + self.spool_ratio[s] * g
        return out

    def dynamic_stiffness(self, omega: float, speed: float) -> sp.csc_matrix:
        """Z(ω) = K(Ω) − ω² M + iω (C(Ω) + Ω G) at excitation frequency ω and speed Ω [rad/s]."""
        M, C, K, G = self.matrices_at(speed)
        return (K - omega ** 2 * M + 1j * omega * (C + speed * G)).tocsc()

    # --- excitation -----------------------------------------------------------------------
    def unbalance_force(self, phi, omega, omega_dot=0.0, spool: str | None = None) -> np.ndarray:
        """Unbalance force f_u [N], shape (n_dof, n_t), for reference angle φ [rad], speed Ω
        [rad/s] and acceleration Ω̇ [rad/s²] (arrays of n_t samples, or scalars).

        Each unbalance on spool s at angle θ_s = ratio_s φ + phase acts on its node with
        (seed eq. 2.12 generalised to Ω̇ ≠ 0)  F_y + i F_z = m e (Ω_s² − i Ω̇_s) e^{i θ_s}.
        If ``spool`` is given, only that spool's unbalances are included.
        """
        phi, omega, omega_dot = np.broadcast_arrays(np.atleast_1d(np.asarray(phi, float)),
                                                    np.atleast_1d(np.asarray(omega, float)),
                                                    np.atleast_1d(np.asarray(omega_dot, float)))
        f = np.zeros((self.n, phi.shape[0]))
        for u in self.unbalances:
            if spool is not None and u.spool != spool:
                continue
            fy, fz = unbalance_components(u.me, u.ratio, u.phase, phi, omega, omega_dot)
            f[u.iy] += fy
            f[u.iz] += fz
        return f

    def unbalance_amplitude(self, speed: float, spool: str | None = None,
                            ratio: float | None = None) -> np.ndarray:
        """Complex amplitude F with f_u(t) = Re(F e^{iΩ_s t}) at constant reference speed
        ``speed`` (φ = Ω t) for the unbalances of one spool (default: all, assumed to share
        one ratio) or of the spools turning at speed ratio ``ratio``.
        F_y = m e Ω_s² e^{iθ}, F_z = −i m e Ω_s² e^{iθ}: :func:`unbalance_components` at
        Ω̇ = 0 as a phasor."""
        F = np.zeros(self.n, complex)
        for u in self.unbalances:
            if (spool is not None and u.spool != spool) or (
                    ratio is not None and float(u.ratio) != ratio):
                continue
            a = u.me * (u.ratio * speed) ** 2 * np.exp(1j * u.phase)
            F[u.iy] += a
            F[u.iz] += -1j * a
        return F

    def index(self, node: int, dof: str) -> int:
        return self.dof_map.index(node, dof)


# ------------------------------------------------------------------------------- assembly

#: magnitudes an element matrix entry may have (SI): beyond, the squares and ratios the solvers
#: form (ω² = K/M, K − ω²M) under- or overflow float64 -- an input such as an outer diameter of
#: 1e-100 m (I = πd⁴/64 underflows to 0) or E = 1e300 Pa, refused at assembly with its place
MATRIX_ENTRY_RANGE = (1e-150, 1e150)


def _implausible(bm: BatchMatrices) -> str | None:
    """Why the matrices of a batch cannot be used (non-finite or out-of-range entries), or None."""
    lo, hi = MATRIX_ENTRY_RANGE
    for name in ("M", "C", "K", "G"):
        m = getattr(bm, name)
        if m is None:
            continue
        a = np.abs(np.asarray(m, float))
        if not np.isfinite(a).all():
            return f"its {name} matrix has non-finite entries (an input overflows)"
        nz = a[a != 0]
        if nz.size and (nz.min() < lo or nz.max() > hi):
            x = nz.min() if nz.min() < lo else nz.max()
            return (f"its {name} matrix has an entry of magnitude {x:.3g}, outside "
                    f"[{lo:g}, {hi:g}]: an input value under- or overflows (a section, "
                    "modulus, density, length or coefficient far outside physical values)")
    return None


def _check_batches(cls, els, bms, ctx, model) -> None:
    """ModelError locating every element of ``els`` whose matrices are implausible."""
    if all(_implausible(bm) is None for bm in bms):
        return
    problems = []
    for el in els:  # only on the error path: find the culprits one by one
        why = next((w for bm in cls.matrices_batch([el], ctx) if (w := _implausible(bm))), None)
        if why is None:
            continue
        msg = f"element {el.name!r} ({el.type_name}): {why}"
        path = getattr(el, "yaml_path", None) or "elements"
        problems.append(model.problem(path, msg) if model is not None else msg)
    raise ModelError(problems or [f"{cls.__name__} matrices are not finite or out of range"])


def assemble_elements(elements, ctx, dof_map: DofMap, spool_ratio, model=None) -> dict:
    """Sum the matrices of ``elements`` into sparse (n, n) matrices: one COO pass per kind.
    Matrices with non-finite or out-of-range entries (:data:`MATRIX_ENTRY_RANGE`) raise a
    ModelError located at the element (via ``model``)."""
    rows = defaultdict(list)
    cols = defaultdict(list)
    vals = defaultdict(list)
    by_class: dict[tuple[type, str | None], list[LinearElement]] = defaultdict(list)
    for el in elements:
        by_class[(type(el), el.spool)].append(el)
    for (cls, spool), els in by_class.items():
        with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
            bms = cls.matrices_batch(els, ctx)  # overflows are reported below, located
            _check_batches(cls, els, bms, ctx, model)
        for bm in bms:
            _scatter(bm, dof_map, spool, rows, cols, vals)
    n = dof_map.n
    out = {}
    for key in set(rows) | {"M", "C", "K"}:
        if key in rows:
            r = np.concatenate(rows[key]); c = np.concatenate(cols[key]); v = np.concatenate(vals[key])
            out[key] = sp.csr_matrix(sp.coo_matrix((v, (r, c)), shape=(n, n)))
        else:
            out[key] = sp.csr_matrix((n, n))
    return out


def _scatter(bm: BatchMatrices, dof_map: DofMap, spool, rows, cols, vals) -> None:
    n_el = len(bm.dofs)
    if n_el == 0:
        return
    nloc = len(bm.dofs[0])
    keys = dof_keys([d for dd in bm.dofs for d in dd]).reshape(n_el, nloc)
    idx = dof_map.lookup(keys)  # (n_el, nloc), -1 = constrained
    R = np.broadcast_to(idx[:, :, None], (n_el, nloc, nloc))
    Cc = np.broadcast_to(idx[:, None, :], (n_el, nloc, nloc))
    keep = (R >= 0) & (Cc >= 0)
    for name, mat in (("M", bm.M), ("C", bm.C), ("K", bm.K), ("G", bm.G)):
        if mat is None:
            continue
        key = name if name != "G" else ("G", spool)
        if name == "G" and spool is None:
            continue  # a non-spinning element has no gyroscopic effect
        m = np.asarray(mat, float)
        sel = keep & (m != 0.0)
        rows[key].append(R[sel]); cols[key].append(Cc[sel]); vals[key].append(m[sel])


def assemble(model: Model) -> LinearSystem:
    """Assemble ``model`` into a :class:`LinearSystem`.

    Keeps only the DOFs some element uses, removes constrained DOFs (zero displacement), and
    builds the unbalance and constant-force data. Raises :class:`ModelError` for a model that
    cannot be assembled (no elements, no mass, excitation on a DOF no element has).
    """
    problems = []
    if not model.elements:
        raise ModelError([model.problem("elements", "the model has no elements")])
    ctx = AssemblyContext(coords=model.coords, spool_ratio=model.spool_ratio, speed=0.0)
    all_dofs = set()
    for el in model.elements:
        all_dofs.update(el.dofs())
    used = np.unique(dof_keys(list(all_dofs)))
    constrained = dof_keys([(int(n), d) for n, d in model.constraints]) if model.constraints \
        else np.zeros(0, np.int64)
    kept = np.setdiff1d(used, constrained)
    if kept.size == 0:
        raise ModelError([model.problem("constraints", "every DOF of the model is constrained")])
    dof_map = DofMap(kept)
    spool_ratio = {s.name: s.speed_ratio for s in model.spools.values()}

    linear = [e for e in model.elements if not is_nonlinear(e)]  # contact elements add forces
    const = [e for e in linear if not getattr(e, "speed_dependent", False)]
    speedy = [e for e in linear if getattr(e, "speed_dependent", False)]
    parts = assemble_elements(const, ctx, dof_map, spool_ratio, model)
    G = {key[1]: mat for key, mat in parts.items() if isinstance(key, tuple)}
    system = LinearSystem(dof_map, parts["M"], parts["C"], parts["K"], G, spool_ratio,
                          model=model, _speed_elements=speedy, _ctx=ctx)

    M_ref = system.matrices_at(model.reference_speed)[0]
    if M_ref.nnz == 0 or not np.any(M_ref.diagonal() > 0):
        problems.append(model.problem("elements", "the model has no mass (every mass matrix "
                                      "entry is zero): add discs, point masses or a density"))

    for i, u in enumerate(model.unbalances):
        try:
            iy, iz = dof_map.index(u.node, "uy"), dof_map.index(u.node, "uz")
        except KeyError as exc:
            problems.append(model.problem(f"excitation.unbalance[{i}]",
                                          f"unbalance at node {u.node}: {exc.args[0]}"))
            continue
        system.unbalances.append(UnbalanceDofs(iy, iz, u.me, u.phase, u.spool,
                                               spool_ratio.get(u.spool, 1.0)))
    f0 = np.zeros(dof_map.n)
    for i, f in enumerate(model.forces):
        try:
            f0[dof_map.index(f.node, f.dof)] += f.value
        except KeyError as exc:
            problems.append(model.problem(f"excitation.forces[{i}]",
                                          f"force at node {f.node}: {exc.args[0]}"))
    if model.gravity is not None:
        r = np.zeros(dof_map.n)
        codes = dof_map.keys % 8
        for c, g in enumerate(model.gravity):
            r[codes == c] = g
        f0 += system.M @ r
    system.f0 = f0
    for name, out in model.outputs.items():
        try:
            system.outputs[name] = tuple(dof_map.index(out.node, d) for d in out.dofs)
        except KeyError as exc:
            problems.append(model.problem(f"outputs.{name}", f"output {name!r}: {exc.args[0]}"))
    if problems:
        raise ModelError(problems)
    if model.modal_damping is not None:
        C_modal, system.modal_damping = modal_damping_matrix(model, system)
        system.C = sp.csr_matrix(system.C + C_modal)
    return system


def free_dof_problems(model: Model, system: LinearSystem, rtol: float = 1e-13) -> list:
    """The DOFs with neither mass nor stiffness (their rows of M and of K at the reference
    speed vanish, |row| ≤ ``rtol`` × the largest diagonal entry): their static and dynamic
    stiffness K − ω²M is singular, so every linear response, condensation and Newton step
    would fail. One located :class:`~windmill_fe.errors.Problem` per node, naming its DOFs and
    the YAML entry of the node (``nodes[i]``) when the model came from a file."""
    M, _, K, _ = system.matrices_at(model.reference_speed)
    M, K = sp.csr_matrix(M), sp.csr_matrix(K)
    row_m = np.asarray(abs(M).sum(axis=1)).ravel()
    row_k = np.asarray(abs(K).sum(axis=1)).ravel()
    tol_m = rtol * max(float(np.abs(M.diagonal()).max(initial=0.0)), np.finfo(float).tiny)
    tol_k = rtol * max(float(np.abs(K.diagonal()).max(initial=0.0)), np.finfo(float).tiny)
    free = np.flatnonzero((row_m <= tol_m) & (row_k <= tol_k))
    if free.size == 0:
        return []
    dofs = system.dofs
    by_node: dict[int, list[str]] = {}
    for i in free:
        node, dof = dofs[int(i)]
        by_node.setdefault(int(node), []).append(dof)
    out = []
    for node, names in by_node.items():
        out.append(model.problem(_node_path(model, node),
                                 f"node {node}: DOF {', '.join(names)} with neither mass nor "
                                 f"stiffness (a free, massless DOF: every solve of K − ω²M is "
                                 f"singular) — give it a mass, a support or hold it "
                                 f"(constraints)"))
    return out


def _node_path(model: Model, node: int) -> str:
    """YAML path of the ``nodes`` entry that defines ``node`` (an explicit id, or a line/mesh
    generator whose range holds it); 'nodes' when unknown."""
    raw = getattr(model, "raw", None)
    entries = raw.get("nodes") if isinstance(raw, dict) else None
    if not isinstance(entries, list):
        return "nodes"
    for i, e in enumerate(entries):
        if not isinstance(e, dict):
            continue
        if e.get("id") == node:
            return f"nodes[{i}]"
        gen = e.get("line") or e.get("mesh")
        if isinstance(gen, dict) and isinstance(gen.get("first_id"), int):
            count = gen.get("count")
            if isinstance(count, int) and gen["first_id"] <= node < gen["first_id"] + count:
                return f"nodes[{i}]"
    return "nodes"


# ------------------------------------------------------------------------- modal damping

MODAL_DAMPING_MAX_DOFS = 5000  # C_modal is dense over the DOFs with mass: refused above
MODAL_CLUSTER_RTOL = 1e-6  # modes whose frequencies agree to this (relative) share a ratio
MODAL_MATCH_RTOL = 0.10  # a `frequency:` entry farther than this from every cluster: error
MODAL_RIGID_RTOL = 1e-6  # ω < this · √max(K_ii/M_ii): a rigid-body mode, no damping
MODAL_DENSE_MAX_DOFS = 2000  # dense eigh of a component up to this many DOFs with mass


@dataclass
class ModalDampingTable:
    """The flexible mode clusters of the undamped system at speed 0 with the ratio each got:
    ``frequency_hz`` (n_c,), ``ratio`` (n_c,) (0: none), ``multiplicity`` (n_c,) modes per
    cluster, ``n_rigid`` rigid-body modes (undamped)."""

    frequency_hz: np.ndarray
    ratio: np.ndarray
    multiplicity: np.ndarray
    n_rigid: int


def _md_error(model: Model, message: str) -> ModelError:
    return ModelError([model.problem(model.modal_damping.path, "modal damping: " + message)])


def _undamped_modes(M: sp.spmatrix, K: sp.spmatrix, model: Model, n_need: int,
                    w_need: float):
    """Undamped modes of (K, M) at speed 0, φ mass-normalised (φᵀ M φ = 1): at least the
    ``n_need`` lowest flexible clusters and every mode below ``w_need`` [rad/s]. Returns
    (ω² (n_modes,), [(DOF indices with mass, M φ there)] per component, component of each
    mode, ω_ref for the rigid-body test).

    Each connected component of |M| + |K| is solved apart, so that a mode of one is exactly
    zero on the others (as in :mod:`windmill_fe.linear`): dense ``scipy.linalg.eigh`` of all
    its modes up to MODAL_DENSE_MAX_DOFS DOFs with mass (:func:`~windmill_fe.system.linalg.
    all_undamped_modes`, DOFs without mass condensed statically), else the lowest ones by
    :func:`~windmill_fe.system.linalg.lowest_undamped_modes`, doubling their number until the wanted clusters are complete
    in every component. ARPACK (eigsh) is not used: a single-vector Krylov method can return
    one copy only of an exactly repeated frequency (the y/z pair of an isotropic rotor),
    which would leave half the pair undamped."""
    from scipy.sparse.csgraph import connected_components
    # the modes of the symmetric parts: cross-coupled bearing terms (k_yz = −k_zy) make K
    # non-symmetric, and undamped normal modes (the basis the ratios refer to) are those of
    # the conservative part
    M, K = sp.csr_matrix(M), sp.csr_matrix(K)
    K, M = 0.5 * (K + K.T).tocsr(), 0.5 * (M + M.T).tocsr()
    massy = np.asarray(abs(M).sum(axis=1)).ravel() > 0
    n_mass = int(massy.sum())
    if n_mass > MODAL_DAMPING_MAX_DOFS:
        raise _md_error(model, f"C_modal is a dense matrix over the DOFs with mass: the model "
                        f"has {n_mass} DOFs with mass, at most {MODAL_DAMPING_MAX_DOFS} are "
                        "supported; use Rayleigh damping (the beams' alpha, beta) or a reduced "
                        "model")
    d = M.diagonal()
    w_ref = float(np.sqrt(np.max(K.diagonal()[d > 0] / d[d > 0]))) if np.any(d > 0) else 0.0
    graph = sp.csr_matrix(abs(M) + abs(K))
    graph.eliminate_zeros()
    nc, label = connected_components(graph, directed=False)
    comps = [idx for idx in (np.flatnonzero(label == c) for c in range(nc)) if massy[idx].any()]

    def solve(idx, k):
        """[λ, M φ, complete] of component ``idx``: all modes, or the k lowest."""
        Kc, Mc, mass = K[idx][:, idx], M[idx][:, idx], massy[idx]
        if mass.sum() <= MODAL_DENSE_MAX_DOFS or 2 * k >= mass.sum():
            try:
                return [*all_undamped_modes(Kc, Mc, mass), True]
            except UndampedModesError as exc:
                raise _md_error(model, str(exc)) from None
        # shift s = (1e-4 ω_ref)²: K + sM regular with rigid-body modes, condition ~1e8
        try:
            return [*lowest_undamped_modes(Kc, Mc, mass, k, (1e-4 * w_ref) ** 2), False]
        except UndampedModesError as exc:
            raise _md_error(model, str(exc)) from None

    k = 2 * n_need + 4
    parts = [solve(idx, k) for idx in comps]
    while True:
        # modes are trusted below the lowest top frequency of an incomplete component
        tops = [np.sqrt(max(p[0][-1], 0.0)) for p in parts if not p[2]]
        w_top = min(tops) * (1 - 2 * MODAL_CLUSTER_RTOL) if tops else np.inf
        lam = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0)
        w = np.sqrt(np.maximum(lam, 0.0))
        ok = w < w_top
        flex = np.sort(w[ok & (w >= MODAL_RIGID_RTOL * w_ref)])
        n_clusters = int(np.sum(np.r_[True, np.diff(flex) > MODAL_CLUSTER_RTOL * flex[1:]])) \
            if flex.size else 0
        if not tops or (n_clusters > n_need and w_top > w_need):
            break
        k *= 2
        parts = [p if p[2] else solve(idx, k) for p, idx in zip(parts, comps)]
    lams, blocks, comp = [], [], []
    for b, (p, idx) in enumerate(zip(parts, comps)):
        w = np.sqrt(np.maximum(p[0], 0.0))
        keep = w < w_top
        lams.append(p[0][keep])
        blocks.append((idx[massy[idx]], p[1][:, keep]))
        comp.append(np.full(int(keep.sum()), b))
    return (np.concatenate(lams) if lams else np.zeros(0)), blocks, \
        (np.concatenate(comp) if comp else np.zeros(0, int)), w_ref


def _flexible_clusters(omega: np.ndarray, rigid: np.ndarray) -> list[np.ndarray]:
    """Mode indices grouped by frequency (relative agreement MODAL_CLUSTER_RTOL, chained),
    flexible modes only, lowest first."""
    flex = np.flatnonzero(~rigid)
    flex = flex[np.argsort(omega[flex], kind="stable")]
    if flex.size == 0:
        return []
    w = omega[flex]
    new = np.r_[True, np.diff(w) > MODAL_CLUSTER_RTOL * w[1:]]
    return np.split(flex, np.flatnonzero(new)[1:])


def modal_damping_matrix(model: Model, system: LinearSystem):
    """(C_modal (n, n) CSR, :class:`ModalDampingTable`) for ``model.modal_damping``.

    C_modal = Σ_k 2 ζ_k ω_k (M φ_k)(M φ_k)ᵀ over the undamped modes φ_k (speed 0, constrained
    DOFs removed, φᵀMφ = 1) of the clusters given a ratio, so that φ_jᵀ C_modal φ_k =
    2 ζ_k ω_k δ_jk: each included mode gets damping ratio ζ_k exactly and the others none
    (rigid-body modes are never damped). Seed section 7.2: damping values of the individual
    modes, from modal analysis of the measured FRF, are used in the windmill simulations. A cluster (the y/z pair of an isotropic shaft) gets one ratio, so C_modal
    does not depend on the basis the eigen-solver picked within it. Raises ModelError located
    at the offending ``modal_damping`` entry.
    """
    md = model.modal_damping
    M, _, K, _ = system.matrices_at(0.0)
    n_need = max([r.mode for r in md.ratios if r.mode is not None] + [md.modes or 0, 1])
    w_need = max([r.frequency for r in md.ratios if r.frequency is not None] + [0.0]) \
        * (1 + 2 * MODAL_MATCH_RTOL)  # the nearest cluster of an entry may lie above it
    lam, blocks, comp, w_ref = _undamped_modes(M, K, model, n_need, w_need)
    omega = np.sqrt(np.maximum(lam, 0.0))
    rigid = omega < MODAL_RIGID_RTOL * w_ref
    clusters = _flexible_clusters(omega, rigid)
    f_c = np.array([omega[c].mean() for c in clusters]) / (2 * np.pi)
    zeta = np.zeros(len(clusters))
    given: dict[int, str] = {}
    problems = []

    def listing(k):
        return f"mode {k + 1} at {f_c[k]:.6g} Hz"

    for r in md.ratios:
        if r.mode is not None:
            k = r.mode - 1
            if k >= len(clusters):
                problems.append(model.problem(r.path + ".mode", f"mode {r.mode}: the model has "
                                f"{len(clusters)} flexible mode clusters (distinct undamped "
                                f"frequencies at speed 0), the highest at "
                                f"{f_c[-1] if len(f_c) else 0:.6g} Hz"))
                continue
        else:
            f = r.frequency / (2 * np.pi)
            if not clusters:
                problems.append(model.problem(r.path + ".frequency", "the model has no "
                                              "flexible modes to match"))
                continue
            k = int(np.argmin(np.abs(f_c - f)))
            if abs(f_c[k] - f) > MODAL_MATCH_RTOL * f:
                problems.append(model.problem(
                    r.path + ".frequency", f"no model mode within {100 * MODAL_MATCH_RTOL:g} % "
                    f"of {f:.6g} Hz: the nearest is {listing(k)} "
                    f"({100 * (f_c[k] / f - 1):+.1f} %)"))
                continue
        if k in given:
            problems.append(model.problem(r.path, f"this entry and {given[k]} both give a "
                                          f"ratio to {listing(k)}"))
            continue
        given[k] = r.path
        zeta[k] = r.ratio
    if md.default is not None:
        if md.modes > len(clusters):
            problems.append(model.problem(md.path + ".modes", f"modes: {md.modes}, but the model "
                            f"has {len(clusters)} flexible mode clusters"))
        rest = [k for k in range(min(md.modes, len(clusters))) if k not in given]
        zeta[rest] = md.default
    if problems:
        raise ModelError(problems)
    # 2 ζ ω per mode, 0 for rigid-body modes and clusters without a ratio
    d = np.zeros(omega.size)
    for k, c in enumerate(clusters):
        d[c] = 2 * zeta[k] * omega[c]
    n = system.n
    rows, cols, vals = [], [], []
    for b, (m, MPhi) in enumerate(blocks):
        sel = np.flatnonzero((comp == b) & (d > 0))
        if sel.size == 0:
            continue
        local = sel - np.flatnonzero(comp == b)[0]  # columns of this block's M Φ
        B = MPhi[:, local]
        Cb = (B * d[sel]) @ B.T
        Cb = 0.5 * (Cb + Cb.T)
        rows.append(np.repeat(m, m.size)); cols.append(np.tile(m, m.size)); vals.append(Cb.ravel())
    if rows:
        C = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n))
    else:
        C = sp.csr_matrix((n, n))
    table = ModalDampingTable(f_c, zeta, np.array([len(c) for c in clusters], int),
                              int(rigid.sum()))
    return C, table
