"""The sparse harmonic Jacobian of many-contact HBM (issue 18, item 2; solvers/hbm_sparse.py):
the split of the blade/casing sample Jacobians into a spatially sparse part plus the casing's
shared-coordinate terms, the Newton step through the bordered uncondensed sparse form, and the
automatic switch — every figure against the dense condensed path (the independent reference:
the exact condensation and the dense AFT GEMM of hbm.py, a different code path)."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import windmill_fe as wf
import windmill_fe.solvers.hbm_sparse as hbm_sparse
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.hbm_sparse import SparseHarmonicJacobian, plan_of, sparse_pays

SPEED = 150.0


def bladed(H):
    model = wf.load_model("bladed_disc_casing")
    return HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=H)


@pytest.fixture
def forced(monkeypatch):
    """The sparse step on the shipped model (66 contact DOFs), below its measured switch."""
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_UNKNOWNS", 0)
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_NL", 0)


@pytest.fixture(scope="module")
def in_contact():
    """H = 3 and a state half a Newton step into contact (many blades touching)."""
    hb = bladed(3)
    y0 = hb.initial_guess(SPEED)
    R, J = hb.residual_and_jacobian(y0, SPEED)
    y = y0 - 0.5 * np.linalg.solve(J, R)
    return hb, y


def test_split_rebuilds_the_sample_jacobians(in_contact):
    """J(t) = S(t) + Q A(t) + B(t) Qᵀ with S on the element's local pattern: rebuilt from the
    parts, the element's dense sample Jacobians to round-off (1e-12 of max |J|: sums of a few
    products of O(max |J|) terms), and the pattern is sparse (a casing node couples its two
    neighbours only: ≤ 30 % of the pairs on 32 casing nodes)."""
    hb, y = in_contact
    plan = plan_of(hb)
    _, Jobj = hb._evaluate(y, SPEED, True, False, sparse=True)[:2]
    Ju = Jobj.Ju
    assert Ju.shape[0] == hb.n_nl == 66 and np.abs(Ju).max() > 0
    S, A, B = plan.split(Ju)
    Q = plan.Q
    assert Q.shape == (66, 2)
    rebuilt = np.einsum("ir,trj->tij", Q, A) + np.einsum("tir,jr->tij", B, Q)
    pi, pj = plan.pairs
    rebuilt[:, pi, pj] += S
    Jt = np.moveaxis(Ju, -1, 0)
    assert np.abs(rebuilt - Jt).max() <= 1e-12 * np.abs(Jt).max()
    assert plan.pattern.mean() < 0.3
    # far pairs of the dense J are not zero: the shared terms carry them
    far = ~plan.pattern
    assert np.abs(Jt[:, far]).max() > 1e-6 * np.abs(Jt).max()


def test_sparse_newton_step_is_the_dense_step(in_contact, forced):
    """The Newton step through the bordered uncondensed sparse form equals the dense LU of the
    condensed Jacobian Ẑ − E: 1e-10 relative (the two factorizations' round-off on a matrix
    with condition ~1e4–1e6); also with the homotopy's contact weight s = 0.37."""
    hb, y = in_contact
    R, Jd = hb.residual_and_jacobian(y, SPEED)
    R2, Js = hb.newton_evaluate(y, SPEED)
    assert isinstance(Js, SparseHarmonicJacobian) and np.array_equal(R, R2)
    ref = np.linalg.solve(Jd, R)
    x = Js.solve(R)
    assert Js.nnz is not None and Js.nnz < 0.25 * Js._lu.shape[0] ** 2
    assert np.abs(x - ref).max() <= 1e-10 * np.abs(ref).max()
    L = hb._linear(SPEED)["L"] * (hb.length_scale / hb.force_scale)
    s = 0.37
    ref_s = np.linalg.solve((1 - s) * L + s * Jd, R)
    xs = Js.contact_weighted(s).solve(R)
    assert np.abs(xs - ref_s).max() <= 1e-10 * np.abs(ref_s).max()
    # (the sample Jacobians come from the element's compact form here, the dense arrays for
    # Jd: the same matrix to round-off of the expansion, 1e-14 of max |J|)
    assert np.abs(Js.toarray() - Jd).max() <= 1e-14 * np.abs(Jd).max()


def test_wrong_pattern_falls_back_to_the_dense_step(in_contact, forced):
    """A pattern that misses pairs the element couples (only the diagonal) leaves more than
    round-off off the pattern: the split refuses (None) and the step is the dense one."""
    hb, y = in_contact
    R, Jd = hb.residual_and_jacobian(y, SPEED)
    _, Js = hb.newton_evaluate(y, SPEED)
    plan = Js.plan
    saved = plan.pattern, plan.pairs
    try:
        plan.pattern = np.eye(hb.n_nl, dtype=bool)
        plan.pairs = np.nonzero(plan.pattern)
        assert plan.split(Js.Ju) is None
        x = Js.solve(R)
        assert Js._lu is False
    finally:
        plan.pattern, plan.pairs = saved
    ref = np.linalg.solve(Jd, R)
    assert np.abs(x - ref).max() <= 1e-12 * np.abs(ref).max()


def test_sparse_point_is_the_dense_point(forced, monkeypatch):
    """The acceptance equality at reduced H: one HBM point of bladed_disc_casing at 150 rad/s
    (H = 3, from the linear response through the contact homotopy) by the sparse path and by
    the dense path (switch off) — the same amplitudes to 1e-8 (both Newton-converged to
    ‖R‖∞ ≤ 1e-10: the difference is the conditioning times the tolerance), the same linear
    response to 1e-10, and the homotopy in a bounded number of steps (≤ 12, measured 9)."""
    hb = bladed(3)
    assert sparse_pays(hb)
    lin_s = hb.initial_guess(SPEED)
    y_s, _, _ = hb.newton(SPEED)
    steps_s = hb.homotopy_steps
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_NL", 10 ** 9)
    hd = bladed(3)
    assert not sparse_pays(hd)
    lin_d = hd.initial_guess(SPEED)
    y_d, _, _ = hd.newton(SPEED)
    assert np.abs(lin_s - lin_d).max() <= 1e-10 * np.abs(lin_d).max()
    assert np.abs(y_s - y_d).max() <= 1e-8 * np.abs(y_d).max()
    assert steps_s == hd.homotopy_steps <= 12


def test_switch_over_is_automatic():
    """Below SPARSE_MIN_UNKNOWNS the dense LU (the shipped model at H = 5: 726 unknowns, dense
    measured faster), above it the sparse step; never for the full (uncondensed) form."""
    assert not sparse_pays(bladed(5))
    assert sparse_pays(bladed(10))          # 1 386 unknowns
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(wf.load_model("bladed_disc_casing")),
                                          speed=SPEED), harmonics=10, condensed=False)
    assert not sparse_pays(hb)
    assert sp.issparse(hb.system.K)
