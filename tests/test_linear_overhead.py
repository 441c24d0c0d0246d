"""The set-up and per-speed bookkeeping of the linear analyses rewritten for speed (issue 17,
item 2: the work around the Newton kernel of the Campbell diagram) give what the code they
replace gave: the union pattern by sorted NumPy keys against the SciPy sparse-sum union (and
dense references), the stacked [M; C; G; K] in one constructor against ``sp.vstack`` +
``eliminate_zeros``, the pattern's diagonal against SciPy's, the compiled shape normalisation
+ whirl index against the NumPy path and against the whirl index written out from its
definition (forward/backward parts F, B = a ± i b), and the whole Campbell diagram with and
without the compiled kernels.

Tolerances: exact (``array_equal``) where the same values are only moved (patterns, stacked
matrices, diagonals); 1e-14 on shapes normalised to a unit largest entry and on whirl
indices (|w| ≤ 1) where only the order of a sum or of a complex product changes (a few ulps,
measured ≤ 4e-15); 1e-12 relative between two Campbell diagrams through the same solvers
whose post-processing differs by round-off (measured ≤ 1e-14).
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from windmill_fe import linear
from windmill_fe.linear import eigensolver
from windmill_fe.linear.shapes import normalise_shapes
from windmill_fe.system.linalg import Pattern, SpeedMatrices, compiled, lu
from test_linear import rotor_system
from test_linear_large import _random_matrices


@pytest.fixture(scope="module")
def rotor():
    return rotor_system(20)  # 84 DOFs: damped, gyroscopic, anisotropic, cross-coupled


@pytest.mark.parametrize("seed", range(8))
def test_pattern_by_keys_is_the_sparse_sum_pattern(seed, monkeypatch):
    """Both merges (NumPy keys for small patterns, SciPy sparse sums for large ones) give the
    same CSC structure and the same aligned values, duplicates summed and explicit zeros
    kept, for COO / CSR / CSC / dense inputs, real and complex."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 60))
    mats = _random_matrices(rng, n, cplx=seed % 2 == 1)
    if seed % 3 == 0:
        mats["K"] = mats["K"].toarray()  # a dense input
    keys = Pattern(mats, n)
    monkeypatch.setattr(lu, "PATTERN_KEYS_MAX_NNZ", -1)
    sums = Pattern(mats, n)
    assert keys.indices.dtype == sums.indices.dtype == np.int32
    assert np.array_equal(keys.indices, sums.indices)
    assert np.array_equal(keys.indptr, sums.indptr)
    for name, A in mats.items():
        assert keys.data[name].dtype == sums.data[name].dtype
        assert np.array_equal(keys.data[name], sums.data[name])
        dense = A.toarray() if sp.issparse(A) else A
        assert np.array_equal(keys.dense(keys.data[name]), dense)


def test_pattern_keys_path_is_taken_for_small_patterns(monkeypatch):
    """The switch: small unions by keys, large by sparse sums (the control that the test above
    compares two different merges)."""
    used = []
    for name in ("_merge_keys", "_merge_sparse"):
        orig = getattr(Pattern, name)
        monkeypatch.setattr(Pattern, name,
                            lambda self, *a, _o=orig, _n=name: (used.append(_n), _o(self, *a)))
    n = 30
    Pattern({"K": sp.identity(n, format="csr")}, n)
    monkeypatch.setattr(lu, "PATTERN_KEYS_MAX_NNZ", 10)
    Pattern({"K": sp.identity(n, format="csr")}, n)
    assert used == ["_merge_keys", "_merge_sparse"]


@pytest.mark.parametrize("seed", range(4))
def test_csr_stack_and_diagonal_are_scipys(seed):
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(2, 50))
    mats = _random_matrices(rng, n, cplx=False)
    p = Pattern(mats, n)
    want = sp.vstack([p.csc(p.data[x]).tocsr() for x in "MCGK"], format="csr")
    want.eliminate_zeros()
    got = p.csr_stack([p.data[x] for x in "MCGK"])
    assert got.shape == want.shape and got.indices.dtype == want.indices.dtype
    assert np.array_equal(got.indptr, want.indptr)
    assert np.array_equal(got.indices, want.indices)
    assert np.array_equal(got.data, want.data)
    assert got.has_canonical_format
    for x in "MCGK":
        assert np.array_equal(p.diagonal(p.data[x]), p.csc(p.data[x]).diagonal())


def test_parts_of_the_last_speed_are_kept_and_right(rotor):
    ops = SpeedMatrices(rotor)
    M, C, K, G = rotor.matrices_at(0.0)
    for speed in (100.0, 250.0, 100.0, 100.0):
        pat, dm, dd, dk = ops.parts(speed)
        assert np.array_equal(pat.dense(dd), (C + speed * G).toarray())
    assert ops.parts(100.0)[2] is ops.parts(100.0)[2]  # kept, not recomputed


def _whirl_by_definition(Q, geom, rot_only):
    """(|F|² − |B|²)/(|F|² + |B|²), F, B = a ± i b summed over the nodes; NaN where the pairs
    carry ≤ 1e-12 of ‖q‖² (the old NumPy code, column by column)."""
    out = np.full(Q.shape[1], np.nan)
    for j in range(Q.shape[1]):
        q = Q[:, j]
        a, b = (q[geom.irz], -q[geom.iry]) if rot_only[j] else (q[geom.iy], q[geom.iz])
        f2 = np.sum(np.abs(a + 1j * b) ** 2)
        b2 = np.sum(np.abs(a - 1j * b) ** 2)
        if f2 + b2 > 1e-12 * np.sum(np.abs(q) ** 2):
            out[j] = (f2 - b2) / (f2 + b2)
    return out


@pytest.mark.parametrize("speed", [0.0, 800.0])
def test_normalise_and_whirl_compiled_numpy_and_by_definition(rotor, speed, monkeypatch):
    """Shapes with translations, rotation-only shapes (translations zeroed) and a zero column:
    the compiled kernel and the NumPy path normalise alike (largest translational entry, or
    largest entry of a rotation-only shape, = 1, real) and give the whirl index of its
    definition."""
    monkeypatch.setattr(compiled, "USE_COMPILED", True)
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True)
    lam, Q, _, real, _ = s.select(s.eig(speed, 8), 8)
    Q = Q.astype(complex)
    rot = Q.copy()
    rot[s.geom.trans] = 0.0
    rot[:, 0] = 0.0
    trans = s.geom.trans
    for shapes in (Q, rot):
        A, ro = normalise_shapes(shapes, trans)
        B, ro2, w2 = s._normalise_whirl_compiled(shapes)
        w1 = s._whirl_index(A, ro)
        assert np.array_equal(ro, ro2)
        np.testing.assert_allclose(B, A, rtol=0, atol=1e-14)
        ref = _whirl_by_definition(A, s.geom, ro)
        assert np.array_equal(np.isnan(w1), np.isnan(ref))
        assert np.array_equal(np.isnan(w2), np.isnan(ref))
        np.testing.assert_allclose(w1, ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(w2, ref, rtol=0, atol=1e-14)
        # the normalisation itself: the largest (translational) entry is 1 and real
        for j in range(A.shape[1]):
            rows = np.ones(len(trans), bool) if ro[j] else trans
            big = np.abs(A[rows, j]).max()
            if big > 0:
                assert big == pytest.approx(1.0, abs=1e-15)
                k = np.flatnonzero(rows)[np.argmax(np.abs(A[rows, j]) >= (1 - 1e-6))]
                # real positive to round-off (conj(q) q / |q|: ~1 ulp of imaginary part)
                assert abs(A[k, j].imag) <= 1e-15 and A[k, j].real > 0
    assert ro2.sum() >= 1 and np.isnan(w2[0])  # the control: both kinds of column were seen


def test_campbell_with_and_without_compiled_post_processing(rotor, monkeypatch):
    """The same Campbell diagram (frequencies, MAC, whirl, critical speeds) whether finish
    runs compiled or in NumPy (the solvers themselves kept compiled in both)."""
    monkeypatch.setattr(compiled, "USE_COMPILED", True)
    speeds = np.linspace(0.0, 1500.0, 8)
    a = linear.campbell(rotor, speeds, 6, (1.0,), refine=2)
    from windmill_fe.linear import processing
    monkeypatch.setattr(processing, "use_compiled", lambda: False)
    b = linear.campbell(rotor, speeds, 6, (1.0,), refine=2)
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-12)
    np.testing.assert_allclose(a.mac, b.mac, rtol=0, atol=1e-12)
    assert np.array_equal(a.whirl, b.whirl)
    assert len(a.critical_speeds) == len(b.critical_speeds) > 0
    for x, y in zip(a.critical_speeds, b.critical_speeds):
        assert x["whirl"] == y["whirl"] and x["mode"] == y["mode"]
        assert x["speed_rad_s"] == pytest.approx(y["speed_rad_s"], rel=1e-10)  # CRITICAL_XTOL
