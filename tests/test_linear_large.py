"""The large-model paths of the linear solver (system/linalg.py): the union sparsity pattern
built with sparse kernels, the dense LU taken when the pattern is mostly full (a modal damping
matrix C_modal = Σ 2ζω (Mφ)(Mφ)ᵀ), and the sparse modal analysis through them, checked
against dense references and the closed form of modal damping."""
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.testing import assert_allclose

import windmill_fe as wf
from windmill_fe import linear
from windmill_fe.system import linalg
from windmill_fe.system.linalg import DenseLU, Pattern, SingularMatrixError


def _random_matrices(rng, n, cplx):
    """M, C, K, G with duplicate entries and explicit zeros, in mixed sparse formats."""
    mats = {}
    for i, name in enumerate("MCKG"):
        m = int(rng.integers(0, 3 * n))
        r, c = rng.integers(0, n, m), rng.integers(0, n, m)
        v = rng.standard_normal(m)
        v[rng.random(m) < 0.2] = 0.0  # explicit zeros stay in the pattern
        if cplx and name == "C":
            v = v + 1j * rng.standard_normal(m)
        A = sp.coo_matrix((v, (r, c)), shape=(n, n))
        mats[name] = A.asformat(["coo", "csr", "csc", "csr"][i])
    return mats


@pytest.mark.parametrize("seed", range(6))
def test_pattern_is_the_exact_union_with_values_in_place(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    mats = _random_matrices(rng, n, cplx=seed % 2 == 1)
    p = Pattern(mats, n)
    # reference: the union of the stored positions (after summing duplicates) and the diagonal
    want = np.eye(n, dtype=bool)
    for A in mats.values():
        a = sp.coo_matrix(A)
        want[a.row, a.col] = True
    got = np.zeros((n, n), bool)
    rows, cols = p.rows_cols
    got[rows, cols] = True
    assert np.array_equal(got, want)
    assert p.nnz == int(want.sum())
    assert np.all(np.diff(p.indptr) >= 0)
    for j in range(n):  # CSC columns with sorted rows (SuperLU and the band layout need it)
        assert np.all(np.diff(p.indices[p.indptr[j]:p.indptr[j + 1]]) > 0)
    for name, A in mats.items():
        # exact: every value is copied, duplicates summed by SciPy as in the reference
        assert np.array_equal(p.dense(p.data[name]), A.toarray())
        assert np.array_equal(p.csc(p.data[name]).toarray(), A.toarray())


@pytest.mark.parametrize("cplx", [False, True])
def test_dense_lu_solves_like_numpy(cplx):
    rng = np.random.default_rng(3)
    n = 40
    A = rng.standard_normal((n, n)) + (1j * rng.standard_normal((n, n)) if cplx else 0)
    b = rng.standard_normal((n, 3)) + 1j * rng.standard_normal((n, 3))
    lu = DenseLU(sp.csc_matrix(A), "test")
    # conditioning of a random 40 × 40 matrix ~1e2-1e3: 1e-11 leaves two decades of margin
    assert_allclose(lu.solve(b), np.linalg.solve(A, b), rtol=0, atol=1e-11 * np.abs(
        np.linalg.solve(A, b)).max())
    assert_allclose(lu.solve(b[:, 0], "T"), np.linalg.solve(A.T, b[:, 0]), rtol=1e-11)
    assert_allclose(lu.solve(b[:, 0], "H"), np.linalg.solve(A.conj().T, b[:, 0]), rtol=1e-11)
    S = A.copy()
    S[:, 5] = 0.0
    with pytest.raises(SingularMatrixError, match="here: singular matrix"):
        DenseLU(S, "here")


def _shaft_with_modal_damping(n_el=150, zeta=0.01, clusters=4):
    """Ø50 mm × 1.5 m steel shaft on two undamped isotropic bearings, lateral DOFs only
    (4 n_el + 4 DOFs), modal damping ζ on its lowest ``clusters`` bending pairs."""
    text = f"""\
name: damped_shaft
spools:
  rotor: {{speed_ratio: 1.0}}
materials:
  steel: {{E: 2.11e11, rho: 7810.0, nu: 0.3}}
nodes:
  - line: {{first_id: 0, count: {n_el + 1}, start: [0, 0, 0], end: [1.5, 0, 0]}}
elements:
  - {{type: timoshenko_beam, chain: {{first: 0, last: {n_el}}}, material: steel,
      outer_diameter: 0.05, spool: rotor}}
  - {{type: bearing, nodes: [{n_el // 10}], k: 1.0e7}}
  - {{type: bearing, nodes: [{n_el - n_el // 10}], k: 1.0e7}}
constraints:
  - {{nodes: [{", ".join(str(i) for i in range(n_el + 1))}], dofs: [ux, rx]}}
modal_damping:
  default: {zeta}
  modes: {clusters}
"""
    return wf.assemble(wf.load_model("damped_shaft.yaml", text=text))


@pytest.fixture(scope="module")
def damped_shaft():
    return _shaft_with_modal_damping()


def test_modal_damping_pattern_takes_the_dense_lu(damped_shaft):
    s = damped_shaft
    assert s.n == 604
    pat = linalg.SpeedMatrices(s).parts(0.0)[0]
    assert pat.nnz > 0.4 * s.n ** 2  # C_modal fills the lateral blocks of y and z
    assert pat.mostly_full
    lu = linalg.factor_general(pat, pat.data["K"] + pat.data["M"], "test")
    assert isinstance(lu, DenseLU)


def test_sparse_modal_with_modal_damping_matches_dense_and_closed_form(damped_shaft):
    s = damped_shaft
    sp_modes = linear.modal(s, 0.0, 10, sparse=True)
    de_modes = linear.modal(s, 0.0, 10, sparse=False)
    lam_s, lam_d = sp_modes.eigenvalues, de_modes.eigenvalues
    # two independent solvers (Krylov–Schur shift-invert with a dense LU vs the full dense
    # eigen-decomposition of B⁻¹A), both listing by Im λ. The dense one splits each exactly
    # double eigenvalue by up to 7e-10 relative (measured; both are backward stable to
    # ~1e-16, the sparse pairs agree to ~1e-15): 3e-9
    assert_allclose(lam_s, lam_d, rtol=3e-9)
    # closed form: the only damping is C_modal, so the 4 lowest pairs have exactly
    # λ = ω(−ζ ± i√(1 − ζ²)) with ζ = 0.01 and ω the undamped ones (dense eigh of K, M), the
    # pair above is undamped. |λ| = ω to 1e-10 + ε ω_max²/ω² relative: dense eigh and the
    # modes behind C_modal resolve the lowest ω only to ~ε ω_max²/ω² (4.0e-9 on the lowest
    # pair, 5.8e-11 on the fifth; measured 1.25e-9 and 4e-12 with the LAPACK of this venv,
    # 1.4e-10 on the lowest pair with an earlier one); ζ to 1e-9 for the same reason
    # (measured 3.2e-10 on the lowest pair)
    M, _, K, _ = s.matrices_at(0.0)
    ev = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    w, w_max = np.sqrt(ev[:10]), np.sqrt(ev[-1])
    bound = 1e-10 + np.finfo(float).eps * (w_max / w) ** 2
    assert np.all(np.abs(np.abs(lam_s) / w - 1) <= bound)
    zeta = -lam_s.real / np.abs(lam_s)
    assert_allclose(zeta[:8], 0.01, rtol=1e-9)
    assert_allclose(zeta[8:], 0.0, atol=1e-11)
    # shapes agree up to the basis chosen within each exactly repeated pair: compare the
    # subspaces (MAC of the projection), 1e-8: eigenvector accuracy of a double eigenvalue
    for k in range(0, 10, 2):
        A, B = sp_modes.shapes[:, k:k + 2], de_modes.shapes[:, k:k + 2]
        Qa, Qb = np.linalg.qr(A)[0], np.linalg.qr(B)[0]
        sv = np.linalg.svd(Qa.conj().T @ Qb, compute_uv=False)
        assert_allclose(sv, 1.0, atol=1e-8)


def test_subsystem_dofs_are_the_parents(damped_shaft):
    # an uncoupled-component view keeps the parent's DOF labels (fetched once, not per DOF)
    idx = np.arange(3, damped_shaft.n, 7)
    sub = linear.SubSystem(damped_shaft, idx)
    full = damped_shaft.dofs
    assert sub.dofs == [full[i] for i in idx]


def test_direct_frf_through_the_dense_lu_matches_numpy(damped_shaft):
    s = damped_shaft
    dofs = s.dofs
    i_in = dofs.index((75, "uy"))
    i_out = [dofs.index((40, "uy")), dofs.index((75, "uy")), dofs.index((120, "uz"))]
    f_hz = np.array([20.0, 65.6, 150.0])  # one line next to the first pair (65.65 Hz)
    H = linear.frf(s, [i_in], i_out, f_hz).H
    M, C, K, _ = (A.toarray() for A in s.matrices_at(0.0))
    for j, w in enumerate(2 * np.pi * f_hz):
        x = np.linalg.solve(K - w * w * M + 1j * w * C, np.eye(s.n)[:, i_in])
        # the same LAPACK LU of the same matrix (measured: identical); 1e-10 relative to
        # max|H| leaves room for another BLAS kernel path (cond(Z) ~1e8 at the resonance)
        assert_allclose(H[j, :, 0], x[i_out], rtol=0, atol=1e-10 * np.abs(x[i_out]).max())
