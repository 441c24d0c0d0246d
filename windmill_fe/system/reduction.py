"""Model reduction of a :class:`~windmill_fe.system.assembly.LinearSystem` for the nonlinear solvers
(seed 3.1–3.2, 3.14–3.17).

Three reductions, all keeping the physical nonlinear DOFs (``problem.nl_index``) reachable:

* :func:`modal_truncation` — keep the lowest ``n`` modes of the non-rotating, undamped system
  K φ = ω² M φ (sparse shift-invert Lanczos, ``eigsh``, with a negative shift so that free-free
  systems with rigid-body modes factorise), mass-normalised; M, C, G, K are projected,
  q = Φ η, and the contact forces are evaluated at the physical nonlinear DOFs
  q_nl = Φ_nl η and projected back with Φ_nlᵀ (seed 3.2: "integrate in modal space, keep the
  low modes, expand to the physical DOFs for the contact forces").
* :func:`craig_bampton` — the nonlinear DOFs (plus any ``boundary`` DOFs) are the boundary:
  static constraint modes Ψ = −K_ii⁻¹ K_ib and ``n`` fixed-interface modes of the interior.
  Exact for static loads on the boundary DOFs, and the boundary coordinates stay physical.
* :class:`HarmonicCondensation` — for each harmonic frequency ω_k the dynamic stiffness
  Z(ω_k) = K − ω_k² M + iω_k (C + Ω G) is condensed onto the master (nonlinear) DOFs:
  Ẑ = Z_mm − Z_ms Z_ss⁻¹ Z_sm (3.15), F̂ = F_m − Z_ms Z_ss⁻¹ F_s (3.16), Ẑ R_m = F_c + F̂ (3.17).

When the harmonic condensation is exact. Ẑ_k R_m = F_c,k + F̂_k is not an approximation: it is
the elimination of the slave unknowns from the harmonic-balance equations of the full model,
valid when (i) the nonlinear forces act only on the master DOFs (every DOF a nonlinear element
touches is a master), and (ii) the linear part is time-invariant over the period (constant
speed, so that each harmonic of the linear part is decoupled from the others: no Ω̇, no
time-periodic stiffness). Then the condensed HBM solution equals the full-DOF HBM solution for
the same harmonic set to round-off, and :meth:`HarmonicCondensation.recover` returns the slave
harmonics exactly. It is *not* a time-domain reduction: it holds frequency by frequency.

Massless DOFs (the seed's γ_m = 0 stator). A DOF whose row of M is zero:

* harmonic condensation — nothing special: Z_ss = K_ss + iω C_ss on such DOFs is a regular
  matrix (the slave block only needs to be nonsingular).
* modal truncation / Craig–Bampton — the eigenproblem is solved after a *static (Guyan)
  condensation of the massless DOFs*: q_s = −K_ss⁻¹ K_sa q_a. This is exact for the undamped
  eigenproblem (a massless row of (K − ω²M)φ = 0 is the static relation), so the mode shapes
  carry their massless components. Massless DOFs that carry no nonlinear force then have no
  coordinate of their own (their damping, if any, is projected: exact for undamped massless
  DOFs, an approximation of a damped one's first-order lag — documented, and avoided by making
  such DOFs nonlinear/boundary DOFs). Massless DOFs *with* nonlinear forces (a massless stator
  in contact) are kept as physical coordinates next to the modal ones: the reduced mass matrix
  then has zero rows for them (a damped massless DOF is a first-order DOF, which
  :mod:`windmill_fe.solvers.time` integrates as such).

:class:`~windmill_fe.problem.reduced.ReducedProblem` (the nonlinear problem in these
coordinates, for the time integrators) and :func:`~windmill_fe.problem.reduced.full_coordinates`
live one layer up, in :mod:`windmill_fe.problem.reduced` (the system layer does not import the
problem layer). The LU and undamped-eigen kernels (:class:`~windmill_fe.system.linalg.LU`,
:func:`~windmill_fe.system.linalg.lowest_modes`, ...) live in :mod:`windmill_fe.system.linalg`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from windmill_fe.system.condensation import (DENSE_SLAVES, Condensation, band_order, condensation_blocks,
                           partition_all)
from windmill_fe.system.linalg import (LU, lowest_modes, massless_dofs, single_blas,  # noqa: F401
                                       static_condensation, symmetric_part)
from windmill_fe.errors import ModelError, Problem

__all__ = ["ReducedSystem", "HarmonicCondensation", "modal_truncation", "craig_bampton",
           "craig_bampton_basis", "guyan", "identity", "reduce", "condense", "lowest_modes",
           "massless_dofs"]


# ============================================================================ helpers

def _as_index(idx, n) -> np.ndarray:
    idx = np.unique(np.asarray(idx if idx is not None else [], dtype=np.int64).ravel())
    if idx.size and (idx[0] < 0 or idx[-1] >= n):
        raise ValueError(f"DOF indices must lie in [0, {n}); got {idx[0]}..{idx[-1]}")
    return idx



# ============================================================================ ReducedSystem

@dataclass(eq=False)
class ReducedSystem:
    """A linear system in generalized coordinates: q = Φ η.

    ``basis`` Φ (n_phys, n) (dense, or sparse for the identity / Guyan transformations);
    ``M, C, K`` the projected constant parts and ``G`` the projected Σ_s ratio_s G_s (per unit
    reference speed), so the velocity term is C + Ω G as in :class:`LinearSystem`; ``kind``
    'modal' | 'craig_bampton' | 'guyan' | 'identity'; ``nl_index`` the physical DOFs the basis
    keeps reachable (nonlinear/boundary DOFs); ``frequencies`` ω [rad/s] of the kept modes;
    ``labels`` one string per coordinate; ``massless`` coordinates with a zero row of M.
    ``matrices_at(speed)`` re-projects speed-dependent parts (bearing tables).
    """

    system: object
    basis: object
    M: object
    C: object
    K: object
    G: object
    kind: str
    nl_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    labels: list = field(default_factory=list)
    basis_speed: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    # --- shape ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.basis.shape[1]

    @property
    def n_phys(self) -> int:
        return self.basis.shape[0]

    @property
    def sparse(self) -> bool:
        return sp.issparse(self.M)

    @property
    def massless(self) -> np.ndarray:
        return massless_dofs(self.M)

    @property
    def speed_dependent(self) -> bool:
        return bool(getattr(self.system, "speed_dependent", False))

    #: the full system's spool speed ratios and named outputs (global DOF indices)
    spool_ratio = property(lambda self: self.system.spool_ratio)
    outputs = property(lambda self: self.system.outputs)

    @property
    def f0(self):
        f0 = getattr(self.system, "f0", None)
        return None if f0 is None else np.asarray(self.project(f0))

    def G_total(self):
        return self.G

    def describe(self) -> str:
        """What the coordinates are, for reports: 'physical', 'modal (8 modes + 2 massless
        DOFs)', 'Craig–Bampton (20 modes + 4 boundary DOFs)', …"""
        if self.kind == "identity":
            return "physical"
        if self.kind == "guyan":
            return f"physical (massless DOFs condensed statically, {self.n} coordinates)"
        if self.kind == "modal":
            nb = len(self.massless)
            return f"modal ({self.n - nb} modes" + (f" + {nb} massless DOFs)" if nb else ")")
        if self.kind == "craig_bampton":
            nm = len(self.frequencies)
            return f"Craig–Bampton ({nm} modes + {self.n - nm} boundary DOFs)"
        return self.kind

    # --- matrices ---------------------------------------------------------------------
    def _project(self, A):
        P = self.basis
        out = P.T @ A @ P
        if sp.issparse(out) and not self.sparse:
            out = out.toarray()
        return np.asarray(out) if not sp.issparse(out) else out.tocsr()

    def matrices_at(self, speed: float = 0.0):
        """(M, C(Ω), K(Ω), G) in the reduced coordinates at reference speed Ω [rad/s]."""
        if not self.speed_dependent:
            return self.M, self.C, self.K, self.G
        key = float(speed)
        hit = self._cache.get(key)
        if hit is None:
            M, C, K, _ = self.system.matrices_at(key)
            hit = (self._project(M), self._project(C), self._project(K), self.G)
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def dynamic_stiffness(self, omega: float, speed: float):
        """Z(ω) = K(Ω) − ω² M + iω (C(Ω) + Ω G) in the reduced coordinates."""
        M, C, K, G = self.matrices_at(speed)
        return K - omega ** 2 * M + 1j * omega * (C + speed * G)

    # --- coordinates ------------------------------------------------------------------
    def expand(self, eta, rows=None) -> np.ndarray:
        """Physical displacements Φ η, (n_phys, ...) or only ``rows``."""
        P = self.basis if rows is None else self.basis[np.asarray(rows)]
        out = P @ np.asarray(eta)
        return np.asarray(out)

    def project(self, f) -> np.ndarray:
        """Generalized forces Φᵀ f for physical forces f (n_phys, ...)."""
        return np.asarray(self.basis.T @ np.asarray(f))

    def coordinates(self, q) -> np.ndarray:
        """Generalized coordinates of physical displacements q (least squares in the
        Euclidean norm; exact when q lies in the span of Φ)."""
        q = np.asarray(q, float)
        P = self.basis.toarray() if sp.issparse(self.basis) else self.basis
        if self.kind == "identity":
            return q.copy()
        return np.linalg.lstsq(P, q, rcond=None)[0]

    # --- excitation (projected) ------------------------------------------------------
    def unbalance_force(self, phi, omega, omega_dot=0.0, spool=None) -> np.ndarray:
        return self.project(self.system.unbalance_force(phi, omega, omega_dot, spool))

    def unbalance_amplitude(self, speed: float, spool=None) -> np.ndarray:
        return self.project(self.system.unbalance_amplitude(speed, spool))


def _make(system, T, kind, nl_index, freqs=None, labels=None, speed=0.0) -> ReducedSystem:
    M, C, K, _ = system.matrices_at(speed) if system.speed_dependent else \
        (system.M, system.C, system.K, None)
    G = system.G_total()
    sparse_basis = sp.issparse(T)
    if not sparse_basis:
        T = np.asarray(T)

    def proj(A):
        out = T.T @ A @ T
        if sparse_basis:
            return sp.csr_matrix(out)
        return _clean(np.asarray(out))

    red = ReducedSystem(system, T, proj(M), proj(C), proj(K), proj(G), kind,
                        nl_index=np.asarray(nl_index, np.int64),
                        frequencies=np.zeros(0) if freqs is None else np.asarray(freqs, float),
                        labels=list(labels or []), basis_speed=float(speed))
    if not sparse_basis:  # exact symmetry / skew-symmetry against round-off
        red.M, red.K, red.C = symmetric_part(red.M), symmetric_part(red.K), red.C
        red.G = 0.5 * (red.G - red.G.T) if np.allclose(red.G, -red.G.T, atol=1e-12 * (
            np.abs(red.G).max(initial=0) + 1e-300)) else red.G
    return red


def _clean(A):
    """Zero entries below 1e-14 of the largest (projections of exact zeros)."""
    A = np.array(A)
    m = np.abs(A).max(initial=0.0)
    if m > 0:
        A[np.abs(A) < 1e-14 * m] = 0.0
    return A


DENSE_MAX = 300  # identity / Guyan forms use dense matrices up to this many coordinates


def identity(system, nl_index=None, dense: bool | None = None) -> ReducedSystem:
    """The unreduced system as a ReducedSystem (identity basis; dense matrices up to
    ``DENSE_MAX`` DOFs — faster per time step — sparse above, or as ``dense`` says)."""
    n = system.n
    lab = [f"{node}.{d}" for node, d in system.dofs] if hasattr(system, "dofs") else []
    dense = n <= DENSE_MAX if dense is None else dense
    T = np.eye(n) if dense else sp.identity(n, format="csr")
    return _make(system, T, "identity", _as_index(nl_index, n), labels=lab)


@single_blas
def guyan(system, condensed, nl_index=None, speed: float = 0.0) -> ReducedSystem:
    """Static (Guyan) condensation of the DOFs ``condensed``: q_c = −K_cc⁻¹ K_cr q_r. Exact for
    DOFs without mass, damping, gyroscopic coupling and external or nonlinear forces."""
    n = system.n
    cond = _as_index(condensed, n)
    nl = _as_index(nl_index, n)
    if np.intersect1d(cond, nl).size:
        raise ValueError("a nonlinear DOF cannot be condensed statically")
    K = system.matrices_at(speed)[2] if system.speed_dependent else system.K
    T, keep = static_condensation(K, None, cond)
    if len(keep) <= DENSE_MAX:
        T = T.toarray()
    lab = [f"{node}.{d}" for node, d in np.asarray(system.dofs, dtype=object)[keep]] \
        if hasattr(system, "dofs") else []
    return _make(system, T, "guyan", nl, labels=lab, speed=speed)


@single_blas
def modal_truncation(system, n_modes: int, nl_index=None, *, speed: float = 0.0,
                     shift: float | None = None) -> ReducedSystem:
    """Keep the lowest ``n_modes`` modes of the non-rotating, undamped system (K at ``speed``
    for speed-dependent bearings; no G, no C).

    Coordinates: η (mass-normalised modal amplitudes) and, if some nonlinear DOFs are
    massless, those DOFs as physical coordinates (appended, with zero mass rows). Massless
    DOFs are condensed statically before the eigen-solution (see the module docstring).
    """
    n = system.n
    nl = _as_index(nl_index, n)
    M = system.M if not system.speed_dependent else system.matrices_at(speed)[0]
    K = system.K if not system.speed_dependent else system.matrices_at(speed)[2]
    ml = massless_dofs(M)
    w2, Phi = lowest_modes(K, M, n_modes, shift)
    keep_b = np.intersect1d(ml, nl)  # massless nonlinear DOFs: kept physically
    cols = [Phi]
    labels = [f"mode {k + 1} ({np.sqrt(w):.6g} rad/s)" for k, w in enumerate(w2)]
    if keep_b.size:
        s = np.setdiff1d(ml, keep_b)
        # columns e_b with the static response of the other massless DOFs to a unit q_b;
        # the modes' own b-rows are zeroed so that the b coordinates are the physical q_b
        T, kept = static_condensation(K, None, s)
        pos = np.searchsorted(kept, keep_b)
        E = np.asarray(T[:, pos].toarray())
        Phi = Phi.copy()
        # keep Φ's s-rows consistent with q_b = 0: subtract the b-part of the static response
        Phi -= E @ Phi[keep_b]
        cols = [Phi, E]
        dofs = system.dofs if hasattr(system, "dofs") else [(i, "?") for i in range(n)]
        labels += [f"{dofs[i][0]}.{dofs[i][1]} (massless)" for i in keep_b]
    T = np.hstack(cols)
    return _make(system, T, "modal", nl, freqs=np.sqrt(w2), labels=labels, speed=speed)


@single_blas
def craig_bampton(system, n_modes: int, nl_index=None, *, boundary=None, speed: float = 0.0,
                  shift: float | None = None) -> ReducedSystem:
    """Craig–Bampton: boundary DOFs b = nonlinear DOFs ∪ ``boundary``, static constraint modes
    Ψ = −K_ii⁻¹ K_ib and the lowest ``n_modes`` fixed-interface modes of the interior.

    Coordinates: [q_b (physical boundary DOFs, in index order), η (interior modal
    amplitudes)]. Exact for static loads applied at the boundary DOFs; ``n_modes = 0`` is the
    Guyan reduction onto the boundary.
    """
    n = system.n
    nl = _as_index(nl_index, n)
    b = np.union1d(nl, _as_index(boundary, n))
    if b.size == 0:
        raise ValueError("Craig–Bampton needs boundary DOFs (nl_index or boundary)")
    M = system.M if not system.speed_dependent else system.matrices_at(speed)[0]
    K = system.K if not system.speed_dependent else system.matrices_at(speed)[2]
    T, freqs = craig_bampton_basis(K, M, b, n_modes, shift)
    dofs = system.dofs if hasattr(system, "dofs") else [(k, "?") for k in range(n)]
    labels = [f"{dofs[k][0]}.{dofs[k][1]}" for k in b]
    labels += [f"fixed-interface mode {k + 1} ({w:.6g} rad/s)" for k, w in enumerate(freqs)]
    return _make(system, T, "craig_bampton", nl, freqs=freqs, labels=labels, speed=speed)


def craig_bampton_basis(K, M, boundary, n_modes: int, shift: float | None = None, *,
                        clip: bool = False):
    """The Craig–Bampton basis of (K, M) (sparse or dense n × n) with boundary DOFs
    ``boundary`` (sorted indices): T (n, n_b + n_modes) dense, columns [unit boundary
    displacements with their static constraint modes Ψ = −K_ii⁻¹ K_ib on the interior i; the
    lowest ``n_modes`` fixed-interface modes of (K_ii, M_ii), mass-normalised
    (:func:`~windmill_fe.system.linalg.lowest_modes`)], and the fixed-interface frequencies ω
    [rad/s]. ``clip``: at most as many modes as the interior has DOFs with mass (else more is
    a ValueError). The one Craig–Bampton of the package (:func:`craig_bampton`, and Hill's
    ``method='craig_bampton'`` on the linearization's matrices)."""
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    n = K.shape[0]
    b = np.asarray(boundary, np.int64)
    i = np.setdiff1d(np.arange(n), b)
    Kii = K[i][:, i]
    Kib = K[i][:, b]
    try:
        Psi = -LU(Kii.tocsc(), "Craig–Bampton K_ii").solve(Kib.toarray()) if i.size else \
            np.zeros((0, b.size))
    except np.linalg.LinAlgError:
        raise ModelError([Problem("Craig–Bampton: the interior is not held by the boundary "
                                  "DOFs (K_ii singular); add boundary DOFs", path="elements")]) \
            from None
    Mii = M[i][:, i]
    k = int(n_modes)
    if clip:
        k = max(min(k, i.size - massless_dofs(Mii).size), 0)
    T = np.zeros((n, b.size + k))
    T[b, np.arange(b.size)] = 1.0
    T[i, :b.size] = Psi
    freqs = np.zeros(0)
    if k:
        w2, Phi = lowest_modes(Kii, Mii, k, shift)
        T[i, b.size:] = Phi
        freqs = np.sqrt(w2)
    return T, freqs


def reduce(system, method: str = "modal", n_modes: int = 10, nl_index=None, **kw) -> ReducedSystem:
    """Dispatch: ``method`` 'modal' | 'craig_bampton' | 'identity'."""
    if method == "modal":
        return modal_truncation(system, n_modes, nl_index, **kw)
    if method in ("craig_bampton", "cb"):
        return craig_bampton(system, n_modes, nl_index, **kw)
    if method in ("identity", "full"):
        return identity(system, nl_index)
    raise ValueError(f"unknown reduction {method!r}: expected 'modal', 'craig_bampton' or "
                     "'identity'")


# ============================================================================ harmonic condensation

class HarmonicCondensation:
    """Exact condensation of the dynamic stiffness of each harmonic onto the master DOFs
    (seed 3.14–3.17), for one speed and one set of harmonic frequencies.

    ``Z[k]`` (n_m × n_m complex) is Ẑ(ω_k) = Z_mm − Z_ms Z_ss⁻¹ Z_sm with
    Z(ω) = K(Ω) − ω²M + iω(C(Ω) + ΩG). Every Z_ss(ω_k) is factorized once here (by
    :class:`windmill_fe.system.condensation.Condensation`, the HBM's own: dense or batched for a few
    slaves, LAPACK band LU in reverse Cuthill–McKee order for FE-sized ones) and kept:
    :meth:`force` (3.16), :meth:`recover`, :meth:`derivative` and :meth:`speed_derivative`
    reuse it, so a Newton/continuation corrector at fixed speed never refactorises.
    Amplitudes are complex with x(t) = Re(X e^{iωt}), arrays DOF-first ((n, n_h));
    :meth:`real_blocks` gives the equivalent real matrices for cos/sin coefficients. Exact
    under the conditions stated in the module docstring.

    Use :func:`condense` to get a cached instance per (system, masters, speed, frequencies).
    """

    @single_blas
    def __init__(self, system, master, speed: float, frequencies):
        self.system = system
        n = system.n
        self.master = _as_index(master, n)
        if self.master.size == 0:
            raise ValueError("harmonic condensation needs master DOFs")
        self.slave = np.setdiff1d(np.arange(n), self.master)
        self.speed = float(speed)
        self.frequencies = np.atleast_1d(np.asarray(frequencies, float)).copy()
        mats = tuple(sp.csc_matrix(A) for A in system.matrices_at(self.speed))
        self._mats = mats
        dense = self.slave.size <= DENSE_SLAVES
        order = self.slave if dense or not self.slave.size else band_order(mats, self.slave)
        self._core = Condensation(
            condensation_blocks(partition_all(mats, self.master, order, dense), self.speed,
                                dense),
            self.master, order, self.frequencies, self.speed,
            remedy="choose other masters or frequencies")
        self.Z = self._core.Z

    @property
    def n_master(self) -> int:
        return len(self.master)

    def force(self, F) -> np.ndarray:
        """F̂_k = F_m − Z_ms Z_ss⁻¹ F_s (3.16) for full complex force amplitudes F (n, n_h)
        (or (n,) for every harmonic alike) → (n_m, n_h)."""
        return self._core.condense_rows(self._forces(F).T).T

    def _forces(self, F):
        F = np.asarray(F, complex)
        nh = len(self.frequencies)
        if F.ndim == 1:
            F = np.repeat(F[:, None], nh, axis=1)
        if F.shape != (self.system.n, nh):
            raise ValueError(f"forces must be (n = {self.system.n}, n_h = {nh}); got {F.shape}")
        return F

    def solve(self, F, Fc=None) -> np.ndarray:
        """Master amplitudes of the linear problem Ẑ R_m = F̂ (+ Fc on the masters)."""
        rhs = self.force(F)
        if Fc is not None:
            rhs = rhs + np.asarray(Fc, complex)
        return np.linalg.solve(self.Z, rhs.T[..., None])[..., 0].T

    def recover(self, R_m, F=None) -> np.ndarray:
        """Full amplitudes (n, n_h): masters R_m (n_m, n_h), slaves
        R_s = Z_ss⁻¹ (F_s − Z_sm R_m) for the linear forces F (default none)."""
        R_m = np.asarray(R_m, complex).T
        return self._core.recover(R_m, None if F is None else self._forces(F).T).T

    def derivative(self, dZ, dF=None, F=None):
        """Derivatives of Ẑ_k and F̂_k for given derivatives of the full matrices: ``dZ`` a
        list of n × n (sparse) matrices (one per harmonic) d Z(ω_k)/dλ, ``dF`` (n, n_h) and
        ``F`` (n, n_h) the force amplitudes and their derivatives. Returns (dẐ (n_h, n_m, n_m),
        dF̂ (n_m, n_h) or None):
        dẐ = dZ_mm − dZ_ms X − Y dZ_sm + Y dZ_ss X (X = Z_ss⁻¹Z_sm, Y = Z_ms Z_ss⁻¹),
        dF̂ = dF_m − Y dF_s − (dZ_ms − Y dZ_ss) Z_ss⁻¹ F_s."""
        core = self._core
        m, s = self.master, core.s
        nh = len(self.frequencies)
        dZh = np.empty_like(self.Z)
        dFh = W = None
        if F is not None or dF is not None:
            F = np.zeros((self.system.n, nh), complex) if F is None else self._forces(F)
            dF = np.zeros((self.system.n, nh), complex) if dF is None else self._forces(dF)
            dFh = dF[m].copy()
        if s.size:
            X = core.slave_solution                                   # (n_h, n_s, n_m)
            Y = core.solve_t(core.Zms().transpose(0, 2, 1)).transpose(0, 2, 1)  # Z_ms Z_ss⁻¹
            if dFh is not None:
                W = core._solve_all(F[s].T[:, :, None])[..., 0]       # Z_ss⁻¹ F_s, (n_h, n_s)
        for k in range(nh):
            D = sp.csr_matrix(dZ[k])
            Dm = D[m]
            Dmm = Dm[:, m].toarray()
            if not s.size:
                dZh[k] = Dmm
                continue
            Ds = D[s]
            Dms, Dsm, Dss = Dm[:, s], Ds[:, m].toarray(), Ds[:, s]
            dZh[k] = Dmm - Dms @ X[k] - Y[k] @ Dsm + Y[k] @ (Dss @ X[k])
            if dFh is not None:
                dFh[:, k] += -Y[k] @ dF[s, k] - (Dms @ W[k] - Y[k] @ (Dss @ W[k]))
        return dZh, dFh

    def speed_derivative(self, F=None, dF=None):
        """dẐ_k/dΩ (and dF̂_k/dΩ) when the harmonic frequencies are proportional to the speed,
        ω_k = o_k Ω (o_k = ω_k/Ω): dZ/dΩ = dK/dΩ − 2 o_k ω_k M + i o_k (C + ΩG) + iω_k (dC/dΩ + G).
        Speed-dependent matrices are differentiated by central differences (relative step
        1e-6)."""
        if self.speed == 0:
            raise ValueError("speed_derivative needs a nonzero speed (ω_k = o_k Ω)")
        o = self.frequencies / self.speed
        M, C, K, G = self._mats
        if self.system.speed_dependent:
            h = 1e-6 * max(abs(self.speed), 1.0)
            _, Cp, Kp, _ = self.system.matrices_at(self.speed + h)
            _, Cm, Km, _ = self.system.matrices_at(self.speed - h)
            dC, dK = (Cp - Cm) / (2 * h), (Kp - Km) / (2 * h)
        else:
            dC = dK = sp.csc_matrix(M.shape)
        dZ = [dK - 2 * o[k] * w * M + 1j * o[k] * (C + self.speed * G) + 1j * w * (dC + G)
              for k, w in enumerate(self.frequencies)]
        return self.derivative(dZ, dF, F)

    def real_blocks(self) -> np.ndarray:
        """(n_h, 2n_m, 2n_m) real matrices acting on [a; b] for x = a cos ωt + b sin ωt
        (X = a − i b): [[Re Ẑ, Im Ẑ], [−Im Ẑ, Re Ẑ]], so that the cos and sin balances of
        Ẑ X = F read  blk @ [a; b] = [F_cos; F_sin]."""
        Zr, Zi = self.Z.real, self.Z.imag
        top = np.concatenate([Zr, Zi], axis=2)
        bot = np.concatenate([-Zi, Zr], axis=2)
        return np.concatenate([top, bot], axis=1)


_COND_CACHE: dict = {}


def condense(system, master, speed: float, frequencies, cache: bool = True) -> HarmonicCondensation:
    """A :class:`HarmonicCondensation`, cached per (system, masters, speed, frequencies) (the
    last 32), so that repeated calls at one speed (Newton iterations, Jacobians) reuse the
    factorisations."""
    freqs = tuple(np.round(np.atleast_1d(np.asarray(frequencies, float)), 15).tolist())
    key = (id(system), tuple(_as_index(master, system.n).tolist()), float(speed), freqs)
    if cache:
        hit = _COND_CACHE.get(key)
        if hit is not None and hit.system is system:
            return hit
    out = HarmonicCondensation(system, master, speed, frequencies)
    if cache:
        if len(_COND_CACHE) >= 32:
            _COND_CACHE.pop(next(iter(_COND_CACHE)))
        _COND_CACHE[key] = out
    return out
