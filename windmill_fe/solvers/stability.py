"""Stability of periodic solutions: Hill's method for harmonic-balance solutions (seed 3.24–3.30).

(Floquet multipliers from the monodromy matrix belong to ``solvers/shooting.py``; the two must
agree — see tests/test_hill.py for a check against a directly integrated monodromy matrix.)

Hill's method
-------------
A perturbation p(t) = e^{λt} s(t) of a periodic solution q*(t) with s(t) = Σ_{n=−H}^{H} S_n e^{inωt}
(ω = Ω/ν, 3.24) satisfies, to first order (3.25–3.27),

    M p'' + D p' + K p = J_q(t) p + J_v(t) p'          D = C + ΩG, J = ∂f_nl/∂(q, q') along q*

Balancing the harmonics of e^{λt} s(t) gives the quadratic eigenproblem (3.30)

    (λ² M̃ + λ C̃ + Ẽ) S = 0,       M̃_nm = δ_nm M
    C̃_nm = δ_nm (D + 2inω M) − Ĵv_{n−m}
    Ẽ_nm = δ_nm (K − n²ω² M + inω D) − Ĵq_{n−m} − imω Ĵv_{n−m}

in the complex-exponential basis, with Ĵ_l = (1/N) Σ_j J(θ_j) e^{−ilθ_j} the Fourier coefficients of
the element Jacobians on the AFT grid (N ≥ 4H + 1 keeps them alias-free for |l| ≤ 2H). Ẽ is the HBM
Jacobian (3.11) in this basis. The −Ĵv term of C̃ is the exact linearization of velocity-dependent
contact forces (contact damping, regularized friction); the seed's 3.30 omits it (its examples
have none). It is solved as a linear eigenproblem of twice the size (companion form; the
generalized form when M is singular, e.g. a massless stator, whose infinite eigenvalues are
dropped).

Which exponents are physical. The truncated Hill matrix has (2H+1)·n_e finite eigenvalues (n_e =
2n for a nonsingular M). In the untruncated problem they are the n_e Floquet exponents repeated
as λ + imω for every integer m, copy m having the eigenvector S_n ↦ S_{n+m} (shifted by m
blocks); truncation spoils the copies whose eigenvectors reach the outer blocks. Rule used here
(``selection='centre'``, the default), "the eigenvector centred on the fundamental block": for
every eigenvector take the weights w_n = ‖S_n‖² / ‖S‖² of its harmonic blocks, and rank the
eigenvalues by the RMS block index ρ = (Σ n² w_n)^{1/2} = (n̄² + σ²)^{1/2} (centroid n̄, spread
σ; ties: larger central weight w_0 first); take them in that order, skipping any that is a
shifted copy of one already taken — eigenvalue equal to it plus imω (m ≠ 0, within
DEDUPE_TOL·ω) *and* eigenvector parallel to it after the m-block shift (|cos| > DEDUPE_ALIGN) —
until n_e are taken. Why these ingredients: (i) among the copies of one exponent σ is the same
and n̄ shifts by m, so ρ picks the copy nearest the centre; (ii) ρ rather than n̄ alone because
every *real* eigenvalue has a conjugate-symmetric eigenvector (n̄ = 0 exactly), including the
spurious ones truncation produces — for a massless stator with intermittent contact (case D) a
whole cluster of spread-out real eigenvalues between −k_s/c_s and −(k_s + k_c)/c_s — which σ
ranks last; (iii) ρ rather than w_0 alone because an exponent's eigenvector need not peak at
n = 0 (the forward-whirl rub orbit of an isotropic rotor puts it on n = ±1); (iv) the
eigenvector test in the copy check keeps two distinct exponents that happen to be close
modulo iω (a nearly real multiplier pair: λ and λ̄ differ by 2i Im λ ≪ ω). Alternatives:
``selection='weight'`` ranks by w_0 only (same copy check); ``selection='imag'`` is the usual
"smallest |Im λ|" rule (no copy check). tests/test_hill.py verifies the rule against Floquet
multipliers of independently integrated monodromy matrices (4-DOF rub orbits: 4e-11 from
H = 3 on; case D: the two weakly damped pairs to ~1e-3 at H = 32, the slow convergence of the
kinked contact law) and shows the 'imag' rule returning a spurious unstable exponent from the
truncation edge at H = 4…6 on a stable orbit. The Hill basis H (harmonics of the HBM's
fundamental ω = Ω/ν) defaults to at least DEFAULT_MIN_H·ν = 6ν whatever the HBM truncation:
with H = 1 even the exact one-harmonic rub orbit gets a spurious unstable exponent (its
linearization couples n with n ± 2). Unless a basis is given, the exponents are first computed
in the basis H = 3ν and checked in H = 5ν (ADAPTIVE_H in engine orders, a step of 2 EO so that
every harmonic chain grows: a circular-orbit Jacobian couples n with n ± 2ν only; without the
factor ν a sub-harmonic formulation of a T-periodic orbit had chains that did not grow, and a
spurious exponent of the too small basis was "confirmed"): the exponents selected at H = 3 are
returned when the H = 5 spectrum (eigenvalues only) confirms them (same count and verdict,
multipliers within DEFAULT_CONVERGENCE_TOL = 1e-9); otherwise the default basis is solved. The
eigen-solution costs ~(2H+1)³, so on the 4-DOF rub orbits (converged at H = 3) this is ~5–7×
cheaper than H = 10 (tests/test_solver_speedups.py checks it against the full basis). The
matrices are built directly in the real cos/sin basis (the HBM Jacobian's Toeplitz + Hankel
gather plus the θ-derivative terms), never in complex form. Known limitation:
strongly damped exponents of first-order (massless) DOFs under intermittent contact are not
resolved (the kinked Jacobian's Fourier series converges slowly); they are far from the
stability boundary and do not affect the verdict. Where they are near it — the small bases'
multipliers differ by more than NEAR_UNIT_CONVERGENCE = 1e-3 and the default basis puts the
largest |μ| within e^{±NEAR_UNIT_LOG} = e^{±0.25} of 1 — the verdict is settled by the
monodromy route (first-order state ≤ MONODROMY_MAX_STATES) or else by doubling Hill's basis
until the critical multiplier moves by less than 1e-3 (at most NEAR_UNIT_DOUBLINGS times,
within ``max_size``; beyond it, e.g. on FE models, the default basis's verdict stands):
case D's period-1 orbit at Ω = 2.64 (HBM H = 5) was "stable" at the default basis (|μ| =
0.89) where the monodromy of the same orbit gives −1.009 and shooting's Floquet −1.075.

Harmonic chains. Where the element Jacobians couple the harmonics only in steps of d — their
Fourier coefficients Ĵ_l vanish to round-off unless d divides l (:func:`~windmill_fe.solvers.
exponents.coupling_step`, the floor of the time-invariant test below) — Hill's matrix couples
block n only with n ± d, n ± 2d, … and is the direct sum of the chains n ≡ r (mod d); in the
real cos/sin basis the chains r and −r share their blocks (:func:`harmonic_chains`). The
eigenvalues and eigenvectors are then solved chain by chain (``_chain_qep``): a circular rub
orbit of an isotropic rotor (J has the harmonics 0 and ±2Ω only: d = 2) costs two eigen-
solutions of about half the size, ~4× less than the undivided one (~(2H+1)³); a ν-sub-harmonic
formulation of a T-periodic orbit has d ≥ ν. Exact up to the round-off couplings left out
(tests/test_stability_chains.py: the eigenvalues of the undivided matrix to 1e-9 relative,
the exponents along the Table 4.1 branch to 1e-10, the same bases and verdicts); the order of
``HillResult.eigenvalues`` is then chain after chain.

Time-invariant linearizations. Where the element Jacobians are constant over the orbit to
round-off (out of contact they are zero: most of a run-up), Hill's matrix is block diagonal and
its centre copies are the eigenvalues of the single n-DOF QEP λ²M + λ(D − J̄_v) + (K − J̄_q):
without an explicit basis that one block is solved instead (exact; 54 s → 3 s for the
14-point out-of-contact branch of the 96-DOF two_rings model; result H = 0, selection
'time-invariant').

Stability: stable iff max Re λ over the selected exponents < ``tol``; default tol = 1e-7 ω. A
Floquet multiplier e^{λT} then satisfies |μ| < e^{2πν·1e-7}: far above the round-off of the
eigenvalues (~1e-13 of the matrix norm), far below any physically meaningful growth; it only
decides points within ~1e-7 (relative) of a fold or a Neimark–Sacker / period-doubling boundary.

Full or reduced linearization. Hill needs the linearization on all DOFs; it depends only on the
orbit of the nonlinear DOFs (J along q*_nl) and the linear matrices, so it works the same for full
and condensed HBM solutions. ``method='full'`` uses every DOF ((2H+1) n unknowns, dense eigen-
solution: small models); ``method='craig_bampton'`` first reduces the linear part onto the
nonlinear DOFs plus ``n_modes`` fixed-interface modes (Craig–Bampton, at the solution's speed),
which approximates the exponents and converges as modes are added — the route for FE models.
``method='auto'`` picks full when (2H+1)·n ≤ ``max_size`` (default 800), else Craig–Bampton.

Long periods. From ν = MONODROMY_MIN_NU = 8 on (first-order state ≤ MONODROMY_MAX_STATES
entries) ``method='auto'`` takes the monodromy route instead (:func:`monodromy_stability`): the
linearization along the HBM orbit integrated over the period by 4th-order Magnus steps
(MONODROMY_STEPS = 256 per revolution) — the Hill basis of a sub-harmonic orbit needs ~6ν
harmonics and its eigen-solution costs ~(12ν+1)³ n³ (8 s per point at ν = 32 on the 4-DOF
model, 0.4 s by the monodromy). The dominant exponents, which decide stability, agree with
Hill's to ~1e-7 ω; exponents damped by more than ~36/T (|μ| < 1e-16 of the largest) are lost
in the round-off of the product, so their real parts are not resolved by this route.
"""
from __future__ import annotations

import functools

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from windmill_fe.results.periodic import HillResult
from windmill_fe.solvers.exponents import (ADAPTIVE_H, DEFAULT_MIN_H, all_exponents_result,  # noqa: F401
                                           block_matrices, coupling_step, craig_bampton_of,
                                           is_time_invariant, mass_inverse, solve_qep,
                                           stability_tol, time_invariant_result)
from windmill_fe.solvers.stability_reduced import (reduced_monodromy_pays,
                                                   reduced_monodromy_stability)
from windmill_fe.system.linalg import one_blas_thread, single_blas

__all__ = ["HillResult", "hill_stability", "hill_matrices", "select_exponents",
           "monodromy_stability", "harmonic_chains"]


#: method='auto' integrates the monodromy matrix instead of solving Hill's eigenproblem from
#: this sub-harmonic index on (a Hill basis of 3ν–6ν harmonics costs ~(6ν+1)³ n³: 8 s per
#: point at ν = 32 on the 4-DOF model, against ~0.1 s for the monodromy) ...
MONODROMY_MIN_NU = 8
#: ... when the first-order state has at most this many entries (dense N × N products)
MONODROMY_MAX_STATES = 200
#: Magnus steps per revolution of the monodromy route
MONODROMY_STEPS = 256
#: ... evaluated in batches of at most this many Jacobian entries (32 MB)
MONODROMY_CHUNK_ENTRIES = 4_000_000

#: DEFAULT_MIN_H (smallest default Hill truncation) and ADAPTIVE_H (the small Hill basis tried
#: first and the one whose spectrum checks it) live in solvers/exponents.py; the largest multiplier distance accepted as converged (hill_stability)
DEFAULT_CONVERGENCE_TOL = 1e-9
#: two Hill eigenpairs are copies of one exponent if |λ_j − λ_i − imω| ≤ DEDUPE_TOL ω + 1e-9 |λ_i|
#: for an integer m ≠ 0 (loose enough for the slow Hill convergence of non-smooth contact, where
#: the copies' real parts differ by ~1e-3) ...
DEDUPE_TOL = 1e-2
#: ... and if the eigenvector of j is parallel to that of i shifted by m blocks (|cos| above this)
DEDUPE_ALIGN = 0.9




# ------------------------------------------------------------------------------ reduction



# ------------------------------------------------------------------------------ matrices

def hill_matrices(lin: dict, H: int, method: str = "full", n_modes: int = 30, basis=None):
    """(M̃, C̃, Ẽ) of Hill's quadratic eigenproblem in the complex basis n = −H..H (block-major,
    blocks of the (possibly reduced) DOFs), and the (reduced) mass matrix of one block.
    ``basis``: a precomputed Craig–Bampton basis for ``method='craig_bampton'``."""
    M, D, K = lin["M"], lin["D"], lin["K"]
    nl = np.asarray(lin["nl_index"], np.int64)
    w = float(lin["omega"])
    Ju, Jv = lin["Ju"], lin["Jv"]
    if method == "craig_bampton" and nl.size:
        T = craig_bampton_of(lin, n_modes) if basis is None else basis
        Md, Dd, Kd = (T.T @ (A @ T) for A in (sp.csr_matrix(M), sp.csr_matrix(D),
                                                sp.csr_matrix(K)))
        pos = np.arange(nl.size)
    else:
        Md, Dd, Kd = (np.asarray(A.toarray() if sp.issparse(A) else A, float)
                      for A in (M, D, K))
        pos = nl
    nd = Md.shape[0]
    nvec = np.arange(-H, H + 1)
    nb = nvec.size
    Mt = np.zeros((nb, nd, nb, nd), complex)
    Ct = np.zeros_like(Mt)
    Et = np.zeros_like(Mt)
    ii = np.arange(nb)
    Mt[ii, :, ii, :] = Md
    Ct[ii, :, ii, :] = Dd[None] + 2j * (nvec * w)[:, None, None] * Md[None]
    Et[ii, :, ii, :] = (Kd[None] - ((nvec * w) ** 2)[:, None, None] * Md[None]
                        + 1j * (nvec * w)[:, None, None] * Dd[None])
    if nl.size:
        N = Ju.shape[-1]
        Jqh = np.fft.fft(Ju, axis=-1) / N
        Jvh = np.fft.fft(Jv, axis=-1) / N
        L = (nvec[:, None] - nvec[None, :]) % N
        Tq = Jqh[:, :, L].transpose(2, 0, 3, 1)      # (nb, n_nl, nb, n_nl), [n, i, m, j]
        Tv = Jvh[:, :, L].transpose(2, 0, 3, 1)
        sel = np.ix_(ii, pos, ii, pos)
        Ct[sel] -= Tv
        Et[sel] -= Tq + 1j * w * nvec[None, None, :, None] * Tv
    sz = nb * nd
    return Mt.reshape(sz, sz), Ct.reshape(sz, sz), Et.reshape(sz, sz), Md


@functools.lru_cache(maxsize=64)
def _real_basis(H):
    """T (nb, nb): exponential-basis coefficients c_n (n = −H..H) from real ones
    [a_0, a_1, b_1, …, a_H, b_H] of s = a_0 + Σ a_k cos kθ + b_k sin kθ (c_0 = a_0,
    c_{±k} = (a_k ∓ i b_k)/2), and its inverse."""
    nb = 2 * H + 1
    T = np.zeros((nb, nb), complex)
    T[H, 0] = 1.0
    for k in range(1, H + 1):  # set-up of a (2H+1)² matrix
        T[H + k, 2 * k - 1], T[H + k, 2 * k] = 0.5, -0.5j
        T[H - k, 2 * k - 1], T[H - k, 2 * k] = 0.5, 0.5j
    Ti = np.linalg.inv(T)
    T.flags.writeable = Ti.flags.writeable = False   # cached (lru_cache): shared, read-only
    return T, Ti


def _to_real_basis(A, T, Ti, nb, nd):
    """(T⁻¹ ⊗ I) A (T ⊗ I) for a Hill block matrix A in the exponential basis: real for a
    real system (the imaginary part, round-off, is dropped)."""
    A4 = A.reshape(nb, nd, nb, nd)
    R = np.einsum("an,nimj,mb->aibj", Ti, A4, T, optimize=True)
    return np.ascontiguousarray(R.real.reshape(nb * nd, nb * nd))






def _is_copy(lam, Sb, i, j, omega) -> bool:
    """Is eigenpair j a shifted copy of eigenpair i (λ_j = λ_i + imω, S_j,n = S_i,n+m, m ≠ 0)?
    Eigenvalues within DEDUPE_TOL ω (+ round-off) modulo iω *and* eigenvectors parallel after
    the shift (|cos| > DEDUPE_ALIGN on the overlapping blocks): two distinct
    exponents that happen to be close modulo iω (e.g. a nearly real multiplier pair) have
    different eigenvectors and are both kept."""
    if omega <= 0:
        return False
    d = lam[j] - lam[i]
    m = int(np.round(d.imag / omega))
    if m == 0 or abs(d - 1j * m * omega) > DEDUPE_TOL * omega + 1e-9 * abs(lam[i]):
        return False
    nb = Sb.shape[0]
    if abs(m) >= nb:
        return False
    # e^{λ_j t} Σ S_j,n e^{inθ} = e^{λ_i t} Σ S_j,n e^{i(n+m)θ}: a copy has S_j,n = S_i,n+m
    a = Sb[m:, :, i] if m > 0 else Sb[:nb + m, :, i]      # S_i at blocks n + m ...
    b = Sb[:nb - m, :, j] if m > 0 else Sb[-m:, :, j]     # ... against S_j at blocks n
    num = abs(np.vdot(a, b))
    den = np.sqrt(np.vdot(a, a).real * np.vdot(b, b).real)
    return den > 0 and num / den > DEDUPE_ALIGN


def _copy_of_any(lam, Sb, taken, j, omega) -> bool:
    """Is eigenpair j a shifted copy (:func:`_is_copy`) of any of ``taken``? The eigenvalue test
    vectorized over ``taken``, the eigenvector test only for those that pass it."""
    if omega <= 0 or not taken:
        return False
    t = np.asarray(taken)
    d = lam[j] - lam[t]
    m = np.round(d.imag / omega)
    near = (m != 0) & (np.abs(m) < Sb.shape[0]) & (
        np.abs(d - 1j * m * omega) <= DEDUPE_TOL * omega + 1e-9 * np.abs(lam[t]))
    return any(_is_copy(lam, Sb, i, j, omega) for i in t[near])


def select_exponents(lam, S, n_phys, nb, omega, selection="centre"):
    """Indices of the n_phys physically meaningful exponents among Hill eigenvalues ``lam``
    with eigenvector S-parts (sz, n_eig) of nb harmonic blocks; also centroid and w_0."""
    H = (nb - 1) // 2
    nvec = np.arange(-H, H + 1)
    P = np.abs(S.reshape(nb, -1, S.shape[1])) ** 2
    wb = P.sum(axis=1)
    wb = wb / np.maximum(wb.sum(axis=0), 1e-300)           # (nb, n_eig)
    centroid = nvec @ wb
    w0 = wb[H]
    if selection == "imag":
        order = np.argsort(np.abs(lam.imag), kind="stable")
        return order[:n_phys], centroid, w0
    if selection == "centre":
        rms = np.sqrt((nvec ** 2) @ wb)          # = sqrt(centroid² + spread²)
        order = np.lexsort((-w0, np.round(rms, 9)))
    elif selection == "weight":
        order = np.argsort(-w0, kind="stable")
    else:
        raise ValueError(f"selection must be 'centre', 'weight' or 'imag', got {selection!r}")
    Sb = S.reshape(nb, -1, S.shape[1])                     # (nb, n_d, n_eig)
    taken: list[int] = []
    for j in order:
        if len(taken) == n_phys:
            break
        if not _copy_of_any(lam, Sb, taken, j, omega):
            taken.append(j)
    if len(taken) < n_phys:  # not enough distinct ones: fill in rank order
        rest = [j for j in order if j not in taken]
        taken += rest[:n_phys - len(taken)]
    return np.asarray(taken, int), centroid, w0


def hill_stability(formulation, y, lam, *, harmonics: int | None = None,
                   selection: str = "centre", tol: float | None = None, method: str = "auto",
                   n_modes: int | None = None, max_size: int = 800,
                   convergence_tol: float | None = DEFAULT_CONVERGENCE_TOL) -> HillResult:
    """Hill stability of the harmonic-balance solution y at λ of ``formulation`` (a
    :class:`~windmill_fe.solvers.hbm.HarmonicBalance`, or anything with a ``linearization(y,
    lam, n_time)`` giving the same dict). ``harmonics`` H of the Hill basis −H..H (default: the
    largest retained harmonic k, whatever the HBM set skips, but at least
    :data:`DEFAULT_MIN_H`·ν); the element Jacobians are sampled on the HBM grid, or on a finer
    one when it has fewer than 4H + 1 angles. See the module doc for ``selection``, ``tol``,
    ``method``, ``n_modes`` and ``max_size``.

    Default truncation with a convergence check (``harmonics=None``, ``convergence_tol`` > 0):
    the exponents are first computed (and selected) in the small basis H = ADAPTIVE_H[0]·ν = 3ν
    and checked against the eigenvalues of H = ADAPTIVE_H[1]·ν = 5ν: that basis must have as
    many exponents, contain every selected Floquet multiplier e^{λT} within
    ``convergence_tol``, and give the same verdict; then the H = 3 result is returned (its
    exponents persist when the basis grows by two harmonics each way, so they are converged to
    that tolerance). Otherwise — or with
    ``convergence_tol=None``, an explicit ``harmonics`` or ``selection='imag'`` (whose choice
    of copies depends on the truncation by design) — the default basis is solved directly.
    The eigen-solution costs ~(2H+1)³: at H = 10 the check path is ~5–7× cheaper."""
    explicit = harmonics is not None
    # bases count harmonics of the HBM's fundamental ω = Ω/ν: the defaults are in engine
    # orders (a sub-harmonic formulation of a T-periodic orbit needs ν times the harmonics)
    nu = max(int(getattr(formulation, "nu", 1) or 1), 1)
    if harmonics is None:
        harmonics = max(int(np.max(getattr(formulation, "harmonics", [1]))),
                        DEFAULT_MIN_H * nu)
    H = max(int(harmonics), 0)
    nb = 2 * H + 1
    n_grid = getattr(formulation, "n_time", None)
    if n_grid is None or n_grid < 4 * H + 1:
        n_grid = 1 << max(2, int(np.ceil(np.log2(4 * (2 * H + 1)))))
    if method == "auto" and not explicit and nu >= MONODROMY_MIN_NU and \
            _state_size(formulation.system.M) <= MONODROMY_MAX_STATES:
        method = "monodromy"
    if method == "monodromy":   # (before the linearization: it builds what it needs)
        return monodromy_stability(formulation, y, lam, tol=tol)
    if method == "reduced_monodromy" or (method == "auto" and not explicit and
                                         reduced_monodromy_pays(formulation, lam, max_size)):
        return reduced_monodromy_stability(formulation, y, lam, n_modes=n_modes, tol=tol)
    lin = formulation.linearization(y, lam, n_time=n_grid)
    n = lin["M"].shape[0]
    nl = np.asarray(lin["nl_index"])
    if method == "auto":
        method = "full" if nb * n <= max_size or nl.size == 0 else "craig_bampton"
    if method not in ("full", "craig_bampton"):
        raise ValueError(f"method must be 'auto', 'full', 'craig_bampton', 'monodromy' or "
                         f"'reduced_monodromy', got "
                         f"{method!r}")
    if n_modes is None:
        n_modes = 30
    if method == "craig_bampton":
        n_modes = int(min(n_modes, n - nl.size))
    w = float(lin["omega"])
    if convergence_tol is not None and convergence_tol < 0:
        raise ValueError(f"convergence_tol must be >= 0 or None, got {convergence_tol!r}")
    h_small, h_check = ADAPTIVE_H[0] * nu, ADAPTIVE_H[1] * nu
    adaptive = (not explicit and convergence_tol and w > 0 and h_check < H
                and selection != "imag")
    with one_blas_thread():
        # (a time-invariant linearization has no Ĵ_l above the floor: step 0 — tested first)
        step = coupling_step(lin)
        if not explicit and selection != "imag" and step == 0 and is_time_invariant(lin):
            return time_invariant_result(lin, method, n_modes, w, tol)
        if adaptive:
            T = None    # one Craig–Bampton basis for both truncations
            if method == "craig_bampton" and nl.size:
                T = craig_bampton_of(lin, n_modes)
            # the same Jacobians, block matrices and mass inverse for both bases
            blocks = block_matrices(lin, method, n_modes, T)
            kw = dict(basis=T, step=step, blocks=blocks, mass_inv=mass_inverse(blocks[0]),
                      matrices=_real_hill_matrices(lin, h_check, blocks))
            small = _hill(lin, h_small, 2 * h_small + 1, w, method, n_modes, selection, tol,
                          **kw)
            check = _hill(lin, h_check, 2 * h_check + 1, w, method, n_modes, selection, tol,
                          vectors=False, **kw)
            if _confirmed(small, check, 2 * h_check + 1, convergence_tol):
                return small
            unconverged = not (_multiplier_distance(small, check, 2 * h_check + 1)[0]
                               <= NEAR_UNIT_CONVERGENCE)
        result = _hill(lin, H, nb, w, method, n_modes, selection, tol, step=step)
        if adaptive and unconverged and _near_unit_circle(result):
            # not converged in the small bases (a kinked law: the Jacobian's Fourier series
            # converges slowly) and the verdict is near the unit circle: settle it
            return _settled_near_unit_circle(formulation, y, lam, lin, result, H, w, method,
                                             n_modes, selection, tol, max_size)
        return result


#: a Hill verdict is "near the unit circle" when its largest multiplier modulus lies within
#: e^{±NEAR_UNIT_LOG} of 1 (Hill at the default basis put case D's period-1 orbit at
#: |μ| = 0.89, stable, where the converged multiplier is −1.009, unstable)
NEAR_UNIT_LOG = 0.25
#: ... and the small bases' multipliers (H = 3ν against 5ν) differ by more than this, or the
#: basis is doubled until the critical multiplier moves by less than this ...
NEAR_UNIT_CONVERGENCE = 1e-3
#: ... at most this many times, and while the Hill matrix (2H+1) n stays within
#: hill_stability's ``max_size`` (800: ~1 s; an FE model's Craig–Bampton basis of 34 DOFs at
#: H = 6 already costs 1.7 s a point, every doubling 8×)
NEAR_UNIT_DOUBLINGS = 3


def _near_unit_circle(hr: HillResult) -> bool:
    mu = hr.multipliers
    if mu.size == 0 or not np.all(np.isfinite(mu)):
        return False
    return abs(float(np.log(np.abs(mu).max()))) < NEAR_UNIT_LOG


def _settled_near_unit_circle(formulation, y, lam, lin, result, H, w, method, n_modes,
                              selection, tol, max_size) -> HillResult:
    """The stability of an orbit whose Hill exponents did not converge in the small bases and
    whose verdict lies near the unit circle: the monodromy route when the first-order state
    is small enough (MONODROMY_MAX_STATES: exact for the HBM orbit up to the Magnus steps,
    whatever Hill's truncation), else Hill's basis doubled until the critical multiplier
    moves by less than NEAR_UNIT_CONVERGENCE (at most NEAR_UNIT_DOUBLINGS times, while
    (2H+1)·n ≤ ``max_size``)."""
    if _state_size(lin["M"]) <= MONODROMY_MAX_STATES and w > 0:
        try:
            return monodromy_stability(formulation, y, lam, tol=tol)
        except (ValueError, np.linalg.LinAlgError):
            pass
    n = lin["M"].shape[0]
    if method == "craig_bampton":
        n = int(np.asarray(lin["nl_index"]).size + n_modes)

    def critical(hr):
        mu = hr.multipliers
        return mu[int(np.argmax(np.abs(mu)))]
    prev = critical(result)
    for _ in range(NEAR_UNIT_DOUBLINGS):
        H = 2 * H
        if (2 * H + 1) * n > max_size:   # the dense eigen-solution's size class (auto: full)
            break
        n_grid = 1 << max(2, int(np.ceil(np.log2(4 * (2 * H + 1)))))
        lin_h = lin if lin["theta"].size >= 4 * H + 1 else formulation.linearization(
            y, lam, n_time=max(n_grid, lin["theta"].size))
        result = _hill(lin_h, H, 2 * H + 1, w, method, n_modes, selection, tol)
        mu = critical(result)
        if abs(mu - prev) <= NEAR_UNIT_CONVERGENCE * max(abs(mu), 1.0):
            break
        prev = mu
    return result










def _state_size(M) -> int:
    """Entries of the first-order state [q; v_a] for mass matrix M (DOFs with mass count
    twice)."""
    rows = np.asarray(abs(M).sum(axis=1)).ravel() if sp.issparse(M) else np.abs(M).sum(axis=1)
    return int(M.shape[0] + np.count_nonzero(rows))


@single_blas
def monodromy_stability(formulation, y, lam, *, steps: int = MONODROMY_STEPS,
                        tol: float | None = None) -> HillResult:
    """Floquet multipliers of a harmonic-balance solution from the monodromy matrix of its
    linearization, the alternative to Hill's method for long periods (large ν). The orbit
    q*(t), q̇*(t) is synthesized from the HBM harmonics at t_j = jh/2 (h = T/(ν·steps),
    T = 2πν/Ω), the first-order Jacobian A(t) = ∂g/∂x of x' = g(t, x), x = [q; v_a] (massless
    damped DOFs eliminated as in shooting, :mod:`windmill_fe.problem.first_order`) evaluated
    there in batches (of at most MONODROMY_CHUNK_ENTRIES Jacobian entries), and
    Φ(T) = Π exp(Ω_i) with 4th-order Magnus steps
    Ω_i = h/6 (A_0 + 4 A_½ + A_1) + h²/12 [A_1, A_0] (batched expm, each batch's product by
    pairwise reduction). Returns a :class:`HillResult` with ``method='monodromy'``, the
    exponents λ = log(μ)/T (principal branch; equal to Hill's modulo iω) and H = 0; stable iff
    max Re λ < ``tol`` (default 1e-7 ω, as Hill)."""
    from windmill_fe.problem.first_order import StateSpace, evaluate_batch
    speed = formulation.speed_of(lam)
    orbit = formulation.solution(y, lam, stability=False)   # applies λ
    nu = int(formulation.nu)
    w = speed / nu
    if w <= 0:
        raise ValueError("the monodromy route needs a nonzero speed")
    T = 2 * np.pi / w
    n_steps = int(steps) * nu
    h = T / n_steps
    kern = StateSpace(formulation.problem, speed)
    N = kern.N
    chunk = max(1, MONODROMY_CHUNK_ENTRIES // (2 * N * N))   # steps per batch (memory bound)
    eye = np.eye(N)[None]
    Phi = np.eye(N)
    for first in range(0, n_steps, chunk):
        c = min(chunk, n_steps - first)
        t = h * (first + 0.5 * np.arange(2 * c + 1))
        xs = kern.state(*orbit.state_at(t)).T            # (2c + 1, N)
        _, A = evaluate_batch([kern], np.zeros(t.size, int), speed * t, xs, t.size)
        A0, Am, A1 = A[0:-1:2], A[1::2], A[2::2]
        Om = (h / 6) * (A0 + 4 * Am + A1) + (h * h / 12) * (A1 @ A0 - A0 @ A1)
        P = sla.expm(Om)
        while P.shape[0] > 1:                            # E_{c−1} ⋯ E_1 E_0
            if P.shape[0] % 2:
                P = np.concatenate([P, eye])
            P = P[1::2] @ P[0::2]
        Phi = P[0] @ Phi
    mu = np.linalg.eigvals(Phi)
    with np.errstate(divide="ignore"):
        ex = np.log(mu.astype(complex)) / T
    return all_exponents_result(ex, w, tol, "monodromy", "none")


def _confirmed(small: HillResult, lam_big: np.ndarray, nb_big: int, tol: float) -> bool:
    """Are the selected exponents of the small basis converged? The larger basis (eigenvalues
    ``lam_big`` of nb_big blocks) must have as many exponents (finite eigenvalues / blocks),
    hold every selected Floquet multiplier e^{λT} within ``tol`` (multipliers do not see
    which copy λ + imω was taken), and give the same verdict from the matched eigenvalues."""
    dist, j = _multiplier_distance(small, lam_big, nb_big)
    if not dist <= tol:
        return False
    return bool(lam_big[j].real.max() < small.tol) == small.stable


def _multiplier_distance(small: HillResult, lam_big: np.ndarray, nb_big: int):
    """(largest distance of a selected multiplier of ``small`` to the nearest multiplier of
    the larger basis's eigenvalues ``lam_big``, the matched indices); inf when the larger
    basis has another number of exponents or a multiplier is not finite."""
    n = small.exponents.size
    if lam_big.size != n * nb_big or n == 0:
        return np.inf, None
    T = 2 * np.pi / small.omega
    mu, mu_big = small.multipliers, np.exp(lam_big * T)
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(mu_big))):
        return np.inf, None
    d = np.abs(mu[:, None] - mu_big[None, :])
    j = d.argmin(axis=1)
    return float(d[np.arange(n), j].max()), j




@functools.lru_cache(maxsize=64)
def _real_gathers(H: int, N: int):
    """The real harmonic operator T(J) of :func:`_real_hill_matrices` as two signed gathers
    from [Re Ĵ, Im Ĵ] (length 2N; Ĵ_l the N-point DFT coefficients): with d = k − j, s = k + j
    (mod N), cos/cos Re(Ĵ_d + Ĵ_s), cos/sin Im(Ĵ_d − Ĵ_s), sin/cos −Im(Ĵ_d + Ĵ_s), sin/sin
    Re(Ĵ_d − Ĵ_s), the k = 0 row halved (exact: the halving is a power of 2). Returns
    (gather_d, gather_s, sign_d, sign_s), each (nb, nb), read-only."""
    nb = 2 * H + 1
    ka = np.concatenate([[0], np.repeat(np.arange(1, H + 1), 2)])
    bsin = np.zeros(nb, bool)
    bsin[2::2] = True
    case = bsin[:, None].astype(int) * 2 + bsin[None, :].astype(int)   # cc, cs, sc, ss
    off = np.where((case == 1) | (case == 2), N, 0)
    half = np.where(ka == 0, 0.5, 1.0)[:, None]
    out = ((ka[:, None] - ka[None, :]) % N + off, (ka[:, None] + ka[None, :]) % N + off,
           np.where(case == 2, -1.0, 1.0) * half, np.where(case == 0, 1.0, -1.0) * half)
    for a in out:
        a.flags.writeable = False
    return out


def _real_hill_matrices(lin, H, blocks):
    """(C̃, Ẽ) of Hill's QEP (3.30) built directly in the real basis s = a_0 + Σ a_k cos kθ +
    b_k sin kθ, blocks [a_0, a_1, b_1, …, a_H, b_H] (M̃ = I ⊗ M): with ∂ the θ-derivative on
    the coefficients (cos kθ → −k sin kθ, sin kθ → k cos kθ) and T(J) the real harmonic
    operator of a time-varying Jacobian (the HBM's AFT Jacobian, Re/Im of Ĵ_{k−j} ± Ĵ_{k+j}),

        C̃ = I ⊗ D + 2ω ∂ ⊗ M − T(J_v)
        Ẽ = I ⊗ K + ω ∂ ⊗ D + ω² ∂² ⊗ M − T(J_q) − ω T(J_v) (∂ ⊗ I)

    — the same matrices as the exponential-basis ones of :func:`hill_matrices` under the real
    similarity of the cos/sin basis, without forming the complex ones."""
    Md, Dd, Kd, pos = blocks
    w = float(lin["omega"])
    nd, nb = Md.shape[0], 2 * H + 1
    ka = np.concatenate([[0], np.repeat(np.arange(1, H + 1), 2)])
    bsin = np.zeros(nb, bool)
    bsin[2::2] = True
    dth = np.zeros((nb, nb))                       # ∂ on the coefficient vector
    kk = np.arange(1, H + 1)
    dth[2 * kk, 2 * kk - 1] = -kk                  # cos kθ -> −k sin kθ
    dth[2 * kk - 1, 2 * kk] = kk                   # sin kθ -> k cos kθ
    # block structure: ∂ couples cos_k and sin_k, ∂² = −k² on both
    C4, E4 = np.zeros((nb, nd, nb, nd)), np.zeros((nb, nd, nb, nd))
    ii, k2 = np.arange(nb), (w * ka)[:, None, None] ** 2
    C4[ii, :, ii, :] = Dd
    E4[ii, :, ii, :] = Kd[None] - k2 * Md[None]
    c, s = 2 * kk - 1, 2 * kk                                  # cos_k, sin_k blocks
    wk = (w * kk)[:, None, None]
    C4[s, :, c, :] = -2 * wk * Md[None]
    C4[c, :, s, :] = 2 * wk * Md[None]
    E4[s, :, c, :] = -wk * Dd[None]
    E4[c, :, s, :] = wk * Dd[None]
    Cr, Er = C4.reshape(nb * nd, nb * nd), E4.reshape(nb * nd, nb * nd)
    Ju, Jv = lin["Ju"], lin["Jv"]
    if len(pos):
        N = Ju.shape[-1]
        gd, gs, sd, ss = _real_gathers(H, N)

        def T(J):   # (nb, n_nl, nb, n_nl)
            Jh = np.fft.fft(J, axis=-1) / N
            R = np.concatenate([Jh.real, Jh.imag], axis=-1)
            return (R[:, :, gd] * sd + R[:, :, gs] * ss).transpose(2, 0, 3, 1)
        sel = np.ix_(ii, pos, ii, pos)
        E4[sel] -= T(Ju)
        if np.any(Jv):
            Tv = T(Jv)
            C4[sel] -= Tv
            E4[sel] -= w * np.einsum("aibj,bc->aicj", Tv, dth)
    return Cr, Er


@functools.lru_cache(maxsize=64)
def harmonic_chains(H: int, step: int) -> tuple[np.ndarray, ...]:
    """The real-basis blocks [a_0, a_1, b_1, …, a_H, b_H] of Hill's independent harmonic chains
    when the Jacobians couple harmonics in steps of ``step`` (:func:`~windmill_fe.solvers.
    exponents.coupling_step`): the exponential chains n ≡ ±r (mod step) share the real blocks
    of k ≡ ±r, one chain per r = 0 … ⌊step/2⌋ (step 0: one chain per k; 1: one chain)."""
    ka = np.concatenate([[0], np.repeat(np.arange(1, H + 1), 2)])
    cls = ka if step == 0 else np.minimum(ka % max(step, 1), max(step, 1) - ka % max(step, 1))
    chains = tuple(np.flatnonzero(cls == c) for c in np.unique(cls))
    for c in chains:
        c.flags.writeable = False    # cached (lru_cache): shared, read-only
    return chains


def _chain_qep(Cr, Er, scale, Md, H, step, vectors, mass_inv="auto"):
    """(eigenvalues, S-part of the eigenvectors or None) of Hill's real QEP (M̃ = I ⊗ Md),
    solved chain by chain (:func:`harmonic_chains`): the eigen-solution costs ~(2H+1)³, so two
    chains of half the blocks are ~4× cheaper; each chain's eigenvectors are zero on the other
    chains' blocks (what the undivided solve gives, to the round-off of the couplings left
    out). The eigenvalues come chain after chain."""
    nd, nb = Md.shape[0], 2 * H + 1
    chains = harmonic_chains(H, step)
    if len(chains) == 1:
        return solve_qep(None, Cr, Er, scale, Md, vectors, mass_inv)[:2]
    if isinstance(mass_inv, str):
        mass_inv = mass_inverse(Md)
    lams, Ss = [], []
    for blocks in chains:   # ⌊step/2⌋ + 1 chains (a few): one eigen-solution each
        rows = (blocks[:, None] * nd + np.arange(nd)[None, :]).ravel()
        ix = np.ix_(rows, rows)
        lam, S, _ = solve_qep(None, Cr[ix], Er[ix], scale, Md, vectors, mass_inv)
        lams.append(lam)
        if vectors:
            Sf = np.zeros((nb * nd, lam.size), complex)
            Sf[rows] = S
            Ss.append(Sf)
    return np.concatenate(lams), (np.concatenate(Ss, axis=1) if vectors else None)


def _hill(lin, H, nb, w, method, n_modes, selection, tol, basis=None, vectors=True, step=None,
          blocks=None, mass_inv="auto", matrices=None):
    """The HillResult in the basis −H..H (``vectors=False``: only the finite eigenvalues);
    ``step``, ``blocks``, ``mass_inv``: the :func:`~windmill_fe.solvers.exponents.
    coupling_step`, :func:`~windmill_fe.solvers.exponents.block_matrices` and
    :func:`~windmill_fe.solvers.exponents.mass_inverse` of ``lin`` if known; ``matrices``:
    (C̃, Ẽ) of :func:`_real_hill_matrices` in a basis H' ≥ H (entry (k, j) does not depend on
    the basis: the leading (2H+1)·n rows and columns are this basis's)."""
    if blocks is None:
        blocks = block_matrices(lin, method, n_modes, basis)
    Md = blocks[0]
    if matrices is None:
        Cr, Er = _real_hill_matrices(lin, H, blocks)
    else:
        sz = nb * Md.shape[0]
        Cr, Er = (np.ascontiguousarray(A[:sz, :sz]) for A in matrices)
    # a magnitude bound for physical eigenvalues (to drop the infinite ones of a singular M)
    dMd = np.abs(np.diag(Md))
    pos = dMd[dMd > 0]
    mref = pos.min() if pos.size else 1.0
    ediag = np.abs(np.diag(Er)).max() + H * w * np.abs(np.diag(blocks[1])).max()
    scale = (H + 1) * w + np.sqrt(ediag / mref) + np.abs(np.diag(Cr)).max() / mref + 1.0
    # real cos/sin basis (real matrices: a real eigen-solution, ~3× cheaper than the complex
    # one), eigenvectors mapped back to the exponential basis for the selection
    T, _ = _real_basis(H)
    nd = Md.shape[0]
    if step is None:
        step = coupling_step(lin)
    lam_all, Sr = _chain_qep(Cr, Er, scale, np.asarray(Md), H, step, vectors, mass_inv)
    if not vectors:
        return lam_all
    S = (T @ Sr.reshape(nb, -1)).reshape(nb * nd, -1)
    n_phys = int(round(lam_all.size / nb))
    idx, centroid, w0 = select_exponents(lam_all, S, n_phys, nb, w, selection)
    ex = lam_all[idx]
    order = np.argsort(-ex.real, kind="stable")
    ex, idx = ex[order], idx[order]
    tol = stability_tol(tol, w)
    mr = float(ex.real.max()) if ex.size else -np.inf
    return HillResult(exponents=ex, stable=bool(mr < tol), max_real=mr, tol=tol,
                      eigenvalues=lam_all, centroid=centroid, weight0=w0, selected=idx,
                      omega=w, H=H, method=method, selection=selection,
                      n_modes=n_modes if method == "craig_bampton" else 0)
