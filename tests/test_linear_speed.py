"""The fast paths of the small linear models (issue 17, item 2): Campbell speeds after the first
warm-started from the previous speed's modes (compiled Arnoldi expansion on the band LU, or
ARPACK), each warm result checked as a cold one (residuals, inertia count) and redone cold,
verified, when it fails; the dense/sparse switch of modal and campbell from the measured
crossover (25 √n_modes DOFs, 40 DOFs).

The rotor: tests/test_linear.py's ``rotor_system`` (1.5 m × Ø50 mm shaft, two gyroscopic discs,
damped anisotropic bearings with cross-coupled stiffness): a general damped gyroscopic
problem (no symmetry the solvers could lean on). References: per-speed solves computed
independently (dense QZ, and the cold verified sparse solve of ``modal``).

Tolerances: 1e-10 relative between two sparse solves converged to Krylov residuals ≤ 1e-12
(warm and cold; measured ≤ 1e-13), 1e-9 against the dense solver (the brief's criterion; the
dense eigenvalues of this 164-DOF rotor carry ~1e-11 of their own round-off).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from windmill_fe import assemble, linear, load_model
from windmill_fe.linear import eigensolver
from windmill_fe.linear import warm as newton_warm
from windmill_fe.system import linalg
from windmill_fe.system.linalg import BandLU, band_arnoldi_expander, compiled
from test_linear import rotor_system

SPEEDS = np.linspace(0.0, 1500.0, 10)
N_MODES = 6


@pytest.fixture(scope="module")
def rotor():
    return rotor_system(40)  # 164 DOFs


@pytest.fixture
def compiled_on(monkeypatch):
    """The compiled kernels in use whatever was imported before (default: only once numba is
    imported in the process)."""
    monkeypatch.setattr(compiled, "USE_COMPILED", True)


def _by_frequency(lam):
    return lam[np.argsort(lam.imag, kind="stable")]


def _window(c, i):
    present = np.isfinite(c.eigenvalues[i])
    return _by_frequency(c.eigenvalues[i, present])


def _spy(monkeypatch, module, name):
    orig = getattr(module, name)
    calls = []

    def spy(*a, **kw):
        calls.append(kw)
        return orig(*a, **kw)
    monkeypatch.setattr(module, name, spy)
    return calls


def test_warm_started_campbell_equals_cold_solves(rotor, monkeypatch, compiled_on):
    """Every speed after the first is a warm, compiled solve without the Krylov–Schur
    verification pass (the Newton warm path, tests/test_linear_newton.py, switched off: this
    is its fallback); the diagram equals cold verified sparse solves (1e-10) and dense
    solves (1e-9) at every speed, whirl included."""
    monkeypatch.setattr(newton_warm.NewtonWarmStart, "solve", lambda self, solver, speed, *a: None)
    calls = _spy(monkeypatch, eigensolver, "krylov_schur")
    c = linear.campbell(rotor, SPEEDS, N_MODES, refine=0)
    warm = [kw for kw in calls if kw.get("expand") is not None and kw.get("verify") is False]
    assert len(warm) >= len(SPEEDS) - 1
    monkeypatch.setattr(eigensolver, "krylov_schur", linalg.krylov_schur)
    for i, w in enumerate(SPEEDS):
        cold = linear.modal(rotor, w, N_MODES, sparse=True, tol=1e-12)
        dense = linear.modal(rotor, w, N_MODES, sparse=False)
        np.testing.assert_allclose(_window(c, i), _by_frequency(cold.eigenvalues), rtol=1e-10)
        np.testing.assert_allclose(_window(c, i), _by_frequency(dense.eigenvalues), rtol=1e-9)
        present = np.isfinite(c.eigenvalues[i])
        got = dict(zip(np.round(c.frequencies[i, present], 6), c.whirl[i, present]))
        assert got == dict(zip(np.round(dense.frequency_hz, 6), dense.whirl)), w


def test_compiled_arnoldi_expansion_is_an_arnoldi_relation(rotor, compiled_on):
    """The compiled expansion on the band LU builds S V_m = V_{m+1} H_m with V orthonormal,
    S applied here in Python (LAPACK ?gbtrs and the sparse product), to round-off."""
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True)
    pat, dm, dd, dk = s.ops.parts(700.0)
    sigma, w0 = -30.0, 400.0
    lu = BandLU(pat, dk + sigma * dd + sigma ** 2 * dm, "test")
    MD = s._state_product(pat, dd + sigma * dm, w0 * dm)
    n, m = rotor.n, 40
    expand = band_arnoldi_expander(lu, MD, sigma, w0)
    assert expand is not None
    Vt, H = np.zeros((m + 1, 2 * n)), np.zeros((m + 1, m))
    v = np.random.default_rng(3).standard_normal(2 * n)
    Vt[0] = v / np.linalg.norm(v)
    assert expand(Vt, H, 0, m) == -1
    wq = lu.solve(MD @ Vt[:m].T)
    SV = np.vstack([-wq, (Vt[:m, :n].T - sigma * wq) / w0])
    scale = np.abs(H).max()
    assert np.abs(SV - Vt.T @ H).max() <= 1e-12 * scale  # round-off of 2n-vectors, |H| ~ 1/|σ|
    assert np.abs(Vt @ Vt.T - np.eye(m + 1)).max() <= 1e-13  # DGKS keeps it orthonormal
    # the explicit pattern of [D + σM, ω0 M] is that of the hstack
    ref = sp.hstack([pat.csc(dd + sigma * dm), w0 * pat.csc(dm)]).toarray()
    np.testing.assert_array_equal(MD.toarray(), ref)


def test_warm_start_without_a_band_factor_uses_arpack(rotor, monkeypatch):
    """A warm start on a SuperLU factor (band=False) is solved by ARPACK; a zero start vector
    (a component without the previous modes) falls back to Krylov–Schur; both equal a cold
    solve."""
    cold = eigensolver.EigenSolver(rotor, sparse=True, tol=1e-12)
    ref = cold.modes(900.0, 10)
    s = eigensolver.EigenSolver(rotor, sparse=True, tol=1e-12)
    e0 = s.eig(800.0, 10)
    lam0, Q0, _, real, _ = s.select(e0, 10)
    from windmill_fe.linear.tracking import _start_vector
    v0 = _start_vector(Q0, lam0)
    calls = _spy(monkeypatch, eigensolver, "arpack_eigs")
    warm = s.modes(900.0, 10, e=s.eig(900.0, 10, v0=v0))
    assert len(calls) == 1
    np.testing.assert_allclose(_by_frequency(warm.eigenvalues), _by_frequency(ref.eigenvalues),
                               rtol=1e-10)
    zero = s.modes(900.0, 10, e=s.eig(900.0, 10, v0=np.zeros_like(v0)))
    np.testing.assert_allclose(_by_frequency(zero.eigenvalues), _by_frequency(ref.eigenvalues),
                               rtol=1e-10)


def test_a_warm_solve_missing_a_mode_is_redone_cold(rotor, monkeypatch, compiled_on):
    """A warm solve that loses the pair of its 2nd lowest mode (what a missed copy looks like)
    fails the inertia count of the window and is redone by the verified cold Krylov–Schur:
    the diagram is still the dense one at every speed."""
    orig = eigensolver.krylov_schur
    cold_calls = []

    def lossy(*a, **kw):
        nu, Z = orig(*a, **kw)
        if kw.get("verify", True):
            cold_calls.append(1)
            return nu, Z
        j = np.argsort(-np.abs(nu))[2]  # ν = 1/(λ − σ): the second pair (ν, ν̄ consecutive)
        tol = 1e-9 * abs(nu[j])
        keep = (np.abs(nu - nu[j]) > tol) & (np.abs(nu - np.conj(nu[j])) > tol)
        return nu[keep], Z[:, keep]

    monkeypatch.setattr(eigensolver, "krylov_schur", lossy)
    c = linear.campbell(rotor, SPEEDS[:4], N_MODES, refine=0)
    assert len(cold_calls) >= 4  # the first speed, then every warm solve redone cold
    monkeypatch.setattr(eigensolver, "krylov_schur", orig)
    for i, w in enumerate(SPEEDS[:4]):
        dense = linear.modal(rotor, w, N_MODES, sparse=False)
        np.testing.assert_allclose(_window(c, i), _by_frequency(dense.eigenvalues), rtol=1e-9)


def test_the_automatic_switch_is_the_measured_crossover(rotor):
    """modal: sparse above 25 √n_modes DOFs (61 for 6 modes), the same modes as both solvers;
    dense below. campbell: sparse above 40 DOFs (a 104-DOF rotor was dense before)."""
    assert eigensolver.modal_dense_max(6) == 61 and eigensolver.modal_dense_max(40) == 158
    auto = linear.modal(rotor, 1000.0, N_MODES)
    sparse = linear.modal(rotor, 1000.0, N_MODES, sparse=True)
    dense = linear.modal(rotor, 1000.0, N_MODES, sparse=False)
    assert auto.method == "sparse"
    np.testing.assert_array_equal(auto.eigenvalues, sparse.eigenvalues)
    np.testing.assert_allclose(auto.eigenvalues, dense.eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(auto.shapes, dense.shapes, atol=1e-6)  # normalised shapes
    assert auto.whirl == dense.whirl
    small = rotor_system(10)  # 44 DOFs
    assert linear.modal(small, 1000.0, N_MODES).method == "dense"
    assert linear.modal(small, 1000.0, 1).method == "sparse"  # 1 mode: crossover 25 DOFs
    mid = rotor_system(25)  # 104 DOFs
    s = eigensolver.EigenSolver(mid, dense_max=linear.CAMPBELL_DENSE_MAX_DOFS)
    assert s.sparse
    c = linear.campbell(mid, SPEEDS[:3], N_MODES, refine=0)
    cd = linear.campbell(mid, SPEEDS[:3], N_MODES, refine=0, sparse=False)
    np.testing.assert_allclose(c.eigenvalues, cd.eigenvalues, rtol=1e-9)


def test_linalg_exports_the_fast_paths():
    assert linalg.arpack_eigs is eigensolver.arpack_eigs
    assert linalg.band_arnoldi_expander is band_arnoldi_expander
    assert linalg.use_compiled is compiled.use_compiled


def test_band_inertia_count_is_the_inertia(rotor, compiled_on):
    """The compiled LDLᴴ count of negative eigenvalues of K_s + iμD_s − μ²M on the rotor's
    band equals the count of numpy's eigvalsh (and SuperLU's), over μ crossing 18 modes; an
    undecidable matrix (a zero leading pivot) is left to SuperLU (None)."""
    from windmill_fe.system.linalg import band_negative_count, negative_count
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True)
    pat, dm, dd, dk = s.ops.parts(700.0)
    p = pat.transpose_perm
    ks, ds = 0.5 * (dk + dk[p]), 0.5 * (dd - dd[p])
    for mu in (0.0, 300.0, 1000.0, 3000.0, 10000.0):
        data = ks - mu * mu * dm + 1j * mu * ds
        expect = int(np.sum(np.linalg.eigvalsh(pat.csc(data).toarray()) < 0))
        assert band_negative_count(pat, data) == expect == negative_count(pat.csc(data))
    J = np.zeros(pat.nnz)
    rows, cols = pat.rows_cols
    J[(rows == cols) & (rows > 0)] = 1.0  # A[0, 0] = 0: no LDLᴴ without pivoting
    assert band_negative_count(pat, J) is None


def test_compiled_kernels_only_once_numba_is_imported(rotor, monkeypatch):
    """By default the kernels are used only in a process that imported numba already (a fresh
    command keeps its quick start); without them the warm Campbell speeds are ARPACK's, and
    the diagram is the compiled one to 1e-10."""
    import sys
    monkeypatch.setattr(compiled, "USE_COMPILED", None)
    import numba  # noqa: F401
    assert compiled.use_compiled()
    with_kernels = linear.campbell(rotor, SPEEDS, N_MODES, refine=0)
    monkeypatch.delitem(sys.modules, "numba")
    assert not compiled.use_compiled()
    calls = _spy(monkeypatch, eigensolver, "arpack_eigs")
    without = linear.campbell(rotor, SPEEDS, N_MODES, refine=0)
    assert len(calls) == len(SPEEDS) - 1
    np.testing.assert_allclose(without.eigenvalues, with_kernels.eigenvalues, rtol=1e-10)
    monkeypatch.setattr(compiled, "USE_COMPILED", False)
    assert not compiled.use_compiled()


# ------------------------------------------------------------------ the benchmark's rotor

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench_rotor(tmp_path_factory):
    """The 50-element Campbell rotor of benchmarks/linear.py (204 DOFs; the one timed against
    ROSS by benchmarks/peers.py), and its 20 Campbell speeds."""
    spec = importlib.util.spec_from_file_location("bench_linear", REPO / "benchmarks" / "linear.py")
    lb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lb)
    path = lb.load_yaml_text(lb.campbell_rotor_yaml(50), str(tmp_path_factory.mktemp("r")), "r50")
    return assemble(load_model(path)), np.asarray(lb.CAMPBELL_SPEEDS, float)


@pytest.mark.parametrize("kernels", [True, False], ids=["compiled", "no-kernels"])
def test_benchmark_rotor_campbell_is_the_dense_one(bench_rotor, monkeypatch, kernels):
    """The timed Campbell (20 speeds × 6 modes, warm-started fast path, with and without the
    compiled kernels) gives the dense QZ frequencies at every speed to 1e-9 (the brief's
    criterion; both converge far below: Krylov residuals ≤ 1e-12, dense round-off ~1e-11)."""
    system, speeds = bench_rotor
    assert system.n == 204 and len(speeds) == 20
    monkeypatch.setattr(compiled, "USE_COMPILED", kernels)
    c = linear.campbell(system, speeds, N_MODES, refine=0)
    for i, w in enumerate(speeds):
        dense = linear.modal(system, w, N_MODES, sparse=False)
        assert dense.method == "dense"
        np.testing.assert_allclose(_window(c, i), _by_frequency(dense.eigenvalues), rtol=1e-9)


def _plane_only_start(s, speed, n_want):
    """A bad warm start: the Krylov start vector of the modes of an isotropic rotor with every
    uz / ry entry set to zero — the modes of a planar (x–y) model of it. At standstill the
    x–y and x–z planes are uncoupled exactly, so a Krylov space started there stays in the
    x–y plane to the last bit and finds one copy of each y/z pair only."""
    from windmill_fe.linear.tracking import _start_vector
    e = s.eig(speed, n_want)
    lam, Q, _, real, _ = s.select(e, n_want)
    z_plane = np.array([d in ("uz", "ry") for _, d in s.system.dofs])
    Q = Q.copy()
    Q[z_plane] = 0.0
    return _start_vector(np.hstack([Q, Q.conj()]), np.concatenate([lam, lam.conj()]))


@pytest.mark.parametrize("kernels", [True, False], ids=["compiled", "no-kernels"])
def test_a_bad_warm_start_is_detected_and_redone(monkeypatch, kernels):
    """A warm start that cannot see half of the spectrum (the modes of one plane of an
    isotropic rotor at standstill, every pair a double eigenvalue) makes the unverified warm
    solve return one copy of each pair; the inertia count of the window sees the missing
    copies and the speed is redone by the verified cold Krylov–Schur: both copies of every
    pair, the dense frequencies to 1e-9. Without the check (``_verify`` passing everything)
    the same start returns the wrong window — the control that the start is really bad."""
    monkeypatch.setattr(compiled, "USE_COMPILED", kernels)
    iso = rotor_system(40, anisotropy=1.0, cross=0.0)  # damped isotropic bearings
    n_want = 10
    dense = eigensolver.EigenSolver(iso, sparse=False).modes(0.0, n_want)
    assert np.allclose(dense.eigenvalues[0::2], dense.eigenvalues[1::2], rtol=1e-9)

    s = eigensolver.EigenSolver(iso, sparse=True, band=True, tol=1e-12)
    v0 = _plane_only_start(s, 0.0, n_want)
    calls = _spy(monkeypatch, eigensolver, "krylov_schur")
    arpack = _spy(monkeypatch, eigensolver, "arpack_eigs")
    good = s.modes(0.0, n_want, e=s.eig(0.0, n_want, v0=v0))
    warm = [kw for kw in calls if kw.get("verify") is False] + arpack
    cold = [kw for kw in calls if kw.get("verify", True)]
    assert len(warm) == 1 and len(cold) == 1  # the warm solve, then the verified redo
    np.testing.assert_allclose(_by_frequency(good.eigenvalues), _by_frequency(dense.eigenvalues),
                               rtol=1e-9)

    monkeypatch.setattr(eigensolver.EigenSolver, "_verify", lambda self, *a: (None, True))
    s2 = eigensolver.EigenSolver(iso, sparse=True, band=True, tol=1e-12)
    v0 = _plane_only_start(s2, 0.0, n_want)
    bad = s2.modes(0.0, n_want, e=s2.eig(0.0, n_want, v0=v0))
    f_bad = np.sort(bad.frequency_hz)
    f_ref = np.sort(dense.frequency_hz)
    assert len(f_bad) != len(f_ref) or np.max(np.abs(f_bad / f_ref - 1)) > 1e-3
