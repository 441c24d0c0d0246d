"""Issue 18, the point/branch side of many-contact HBM: the chord contact homotopy that reuses
its factorizations (solvers/hbm_homotopy.py), the sparse bordered solve of the arclength
corrector (solvers/hbm_sparse_branch.py) and the blade/casing element's compact per-sample
Jacobians — each against the path it replaces (plain Newton, the dense bordered LU, the dense
(N, n_nl, n_nl) sample arrays) on bladed_disc_casing and on a 48-blade variant."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import windmill_fe as wf
import windmill_fe.solvers.hbm_homotopy as hbm_homotopy
import windmill_fe.solvers.hbm_sparse as hbm_sparse
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.arclength import Tracer
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.hbm_sparse_branch import SparseBorderedOperator

REPO = Path(__file__).resolve().parents[1]
SPEED = 150.0


def _bench():
    spec = importlib.util.spec_from_file_location("bench_contact_scale",
                                                  REPO / "benchmarks" / "contact_scale.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def bladed(H, blades=None, **rub):
    """The shipped model (24 blades, 32 casing nodes) or the benchmark's family member with
    ``blades`` blades on 4/3 as many casing nodes; ``rub``: changed contact parameters."""
    if blades is None:
        model = wf.load_model("bladed_disc_casing")
    else:
        model = wf.load_model(text=_bench().bladed_model_text(blades, blades * 4 // 3))
    if rub:
        el = next(e for e in model.elements if e.name == "blade_rub")
        el.params.update(rub)
        el.refresh()
    return HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=H)


@pytest.fixture
def forced(monkeypatch):
    """The sparse step below its measured switch-over (small H keeps the tests fast)."""
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_UNKNOWNS", 0)
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_NL", 0)


# ------------------------------------------------------------------ 1. chord homotopy
@pytest.mark.parametrize("case", ["shipped H=5 dense", "48 blades H=3 sparse"])
def test_chord_homotopy_reaches_the_newton_point_with_fewer_factorizations(case, monkeypatch):
    """The chord contact homotopy (the last LU reused across iterations and steps) ends on the
    point plain Newton converges to: both polished to ‖R‖∞ ≤ 1e-14 by Newton they agree to
    1e-10 (conditioning ~1e3 × round-off), and the chord end itself is within 1e-10 of it
    (its chord polish at s = 1 to 1e-3 tol = 1e-13, times the conditioning; measured 2e-11
    and 1.5e-13, 1.7e-10 without the polish; plain Newton stops at ‖R‖∞ ≤ tol, 3e-9 / 1e-9
    off). It takes fewer factorizations than plain Newton (measured 8 vs 24 on the shipped
    model at H = 5; 12 at 48 blades H = 3) in at most 12 steps."""
    if "sparse" in case:
        monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_UNKNOWNS", 0)
        hb = bladed(3, 48)
        assert hbm_sparse.sparse_pays(hb)
    else:
        hb = bladed(5)
        assert not hbm_sparse.sparse_pays(hb) and hb.n_unknowns == 726
    y_plain = hb.contact_homotopy(SPEED, reuse=False)
    f_plain = hb.homotopy_factorizations
    y_chord = hb.contact_homotopy(SPEED)
    f_chord, steps = hb.homotopy_factorizations, hb.homotopy_steps
    assert 0 < f_chord < f_plain and steps <= 12
    ref, _, _ = hb.newton(SPEED, y0=y_plain, tol=1e-14)
    pol, _, _ = hb.newton(SPEED, y0=y_chord, tol=1e-14)
    scale = np.abs(ref).max()
    assert np.abs(pol - ref).max() <= 1e-10 * scale
    assert np.abs(y_chord - ref).max() <= 1e-10 * scale
    assert np.abs(hb.evaluate(y_chord, SPEED, jacobian=False)[0]).max() <= hb.tol


# ------------------------------------------------------------------ 2. sparse corrector
@pytest.mark.parametrize("blades", [None, 48])
def test_sparse_bordered_solve_and_tangent_are_the_dense_ones(blades, forced):
    """The corrector's bordered step [[A], [tᵀ]] δ = [R; g] and the tangent with sign det by
    block elimination with the sparse LU equal the Tracer's dense LAPACK path: 1e-10 relative
    (two factorizations of a matrix of condition ~1e4–1e6), the same sign det."""
    hb = bladed(3, blades)
    y0 = hb.initial_guess(SPEED)
    R, J = hb.residual_and_jacobian(y0, SPEED)
    y = y0 - 0.5 * np.linalg.solve(J, R)          # half a Newton step: many blades touching
    ys = 0.7                                      # a scale ≠ 1 (the scaled columns)
    tr = Tracer(hb, ys, 10.0, hb.default_tol, 10)
    z = np.append(y / ys, SPEED / 10.0)
    Rs, As = tr.eval(z)
    assert isinstance(As, SparseBorderedOperator)
    Ad = np.asarray(As)
    Rd, Ad2 = Tracer(_NoOperator(hb), ys, 10.0, hb.default_tol, 10).eval(z)
    assert np.array_equal(Rs, Rd) and np.abs(Ad - Ad2).max() <= 1e-12 * np.abs(Ad2).max()
    rng = np.random.default_rng(3)
    t = rng.standard_normal(z.size)
    t /= np.linalg.norm(t)
    off = 1e-3 * rng.standard_normal(z.size)
    ds, dd = tr.newton_step(Rs, As, t, off), tr.newton_step(Rd, Ad2, t, off)
    assert np.abs(ds - dd).max() <= 1e-10 * np.abs(dd).max()
    t_prev = np.zeros(z.size)
    t_prev[-1] = 1.0
    (ts, sgs), (td, sgd) = tr.tangent(As, t_prev), tr.tangent(Ad2, t_prev)
    assert np.abs(ts - td).max() <= 1e-10 and sgs == sgd != 0
    assert sgs == np.linalg.slogdet(np.vstack([Ad2, ts[None, :]]))[0]
    (ts, sgs), (td, sgd) = tr.tangent(As, -t_prev), tr.tangent(Ad2, -t_prev)
    assert np.abs(ts - td).max() <= 1e-10 and sgs == sgd


def test_a_declined_sparse_bordered_solve_takes_the_dense_path(forced, monkeypatch):
    """Near a fold the elimination declines (None) and the Tracer solves the dense bordered
    matrix: forced here by FOLD_CHECK above any |t_λ| ≤ 1, the step and the tangent must be
    the dense path's to round-off (the same LAPACK calls on the same matrix: 1e-12)."""
    import windmill_fe.solvers.hbm_sparse_branch as sb
    hb = bladed(3, 48)
    y0 = hb.initial_guess(SPEED)
    tr = Tracer(hb, 1.0, 10.0, hb.default_tol, 10)
    z = np.append(y0, SPEED / 10.0)
    Rs, As = tr.eval(z)
    assert isinstance(As, SparseBorderedOperator)
    Rd, Ad = Tracer(_NoOperator(hb), 1.0, 10.0, hb.default_tol, 10).eval(z)
    monkeypatch.setattr(sb, "FOLD_CHECK", 2.0)
    t = np.zeros(z.size)
    t[-1] = 1.0
    assert As.bordered_solve(Rs, t, 0.0) is None and As.tangent(t) is None
    ds, dd = tr.newton_step(Rs, As, t, 0 * z), tr.newton_step(Rd, Ad, t, 0 * z)
    assert np.abs(ds - dd).max() <= 1e-12 * np.abs(dd).max()
    (ts, sgs), (td, sgd) = tr.tangent(As, t), tr.tangent(Ad, t)
    assert np.abs(ts - td).max() <= 1e-12 and sgs == sgd != 0


class _NoOperator:
    """The formulation without its sparse bordered operator (the Tracer's dense path)."""

    def __init__(self, form):
        self._form = form

    def evaluate(self, *a, **k):
        return self._form.evaluate(*a, **k)


def test_sparse_branch_is_the_dense_branch(forced, monkeypatch):
    """Four continuation points of bladed_disc_casing (H = 3, 140 → 160 rad/s) by the sparse
    corrector equal those of the dense corrector: the same speeds and states to 1e-10 (Newton
    converged points; the two linear solvers' round-off), the same evaluation count, status."""
    hb = bladed(3)
    y0, _, _ = hb.newton(140.0)
    kw = dict(y0=y0, max_points=4, stability=False)
    with pytest.warns(Warning):
        bs = continue_branch(hb, 140.0, 160.0, **kw)
    hd = bladed(3)
    monkeypatch.setattr(hd, "arclength_operator", lambda *a: None)
    with pytest.warns(Warning):
        bd = continue_branch(hd, 140.0, 160.0, **kw)
    assert len(bs.parameters) == len(bd.parameters) == 4
    assert np.abs(bs.parameters - bd.parameters).max() <= 1e-10 * 160.0
    assert np.abs(bs.states - bd.states).max() <= 1e-10 * np.abs(bd.states).max()
    assert bs.n_evaluations == bd.n_evaluations and bs.status == bd.status
    assert bs.parameters[-1] > 141.0


# ------------------------------------------------------------------ 3. compact Jacobians
@pytest.fixture(scope="module")
def contact_state_48():
    """The 48-blade model at H = 3, half a Newton step from the linear response into
    contact (many blades touching)."""
    hb = bladed(3, 48)
    y0 = hb.initial_guess(SPEED)
    R, J = hb.residual_and_jacobian(y0, SPEED)
    return hb, y0 - 0.5 * np.linalg.solve(J, R)


@pytest.mark.parametrize("blades", [None, "damped", 48])
def test_compact_sample_jacobians_are_the_dense_ones(blades, contact_state_48):
    """The blade/casing element's compact Jacobians S + Q A + B Qᵀ (evaluate_compact) rebuild
    its dense (n, n, N) arrays to 1e-14 of max |J| (sums of a few O(max |J|) products in
    another order), S only on the local pattern (< 30 % of the pairs; 48 blades: < 10 %),
    the same forces bit for bit, and matvec equals the dense product."""
    if blades in (None, "damped"):   # damped: tangential contact damping, ∂f/∂v ≠ 0
        hb = bladed(3, **({"c_t": 300.0} if blades else {}))
        y0 = hb.initial_guess(SPEED)
        R, J = hb.residual_and_jacobian(y0, SPEED)
        y = y0 - 0.5 * np.linalg.solve(J, R)
    else:
        hb, y = contact_state_48
    q, v, phi = hb._nl_time(hb._phys(y)[:, hb._nl_u], SPEED)
    f1, Ju1, Jv1 = hb.problem.evaluate_nl(q, v, phi, jacobian=True, speed=SPEED)
    f2, Ju2, Jv2 = hb.problem.evaluate_nl(q, v, phi, jacobian=True, speed=SPEED, compact=True)
    assert type(Ju2).__name__ == "CompactJacobian" and np.array_equal(f1, f2)
    assert np.abs(Ju1).max() > 0        # (∂f/∂v: zero where the friction is saturated)
    assert blades != "damped" or np.abs(Jv1).max() > 0
    for dense, comp in ((Ju1, Ju2), (Jv1, Jv2)):
        top = np.abs(dense).max()
        assert np.abs(np.asarray(comp) - dense).max() <= 1e-14 * top
        x = np.random.default_rng(5).standard_normal(q.shape)
        ref = np.einsum("ijt,jt->it", dense, x)
        assert np.abs(comp.matvec(x) - ref).max() <= 1e-13 * np.abs(ref).max(initial=0.0)
    n = hb.n_nl
    assert Ju2.S.shape[1] < (0.1 if blades == 48 else 0.3) * n * n
    assert np.abs(Ju2[..., :4].S - Ju2.S[:4]).max() == 0.0


def test_compact_path_gives_the_dense_path_step_and_point(contact_state_48, monkeypatch):
    """The sparse Newton step and ∂R/∂Ω from the compact Jacobians equal those from the dense
    sample arrays (the element's evaluate_compact switched off) to 1e-12 (the split's fit
    against the element's exact parts: round-off), the residual bit for bit; the point
    reached from the linear response is the same to 1e-10."""
    from windmill_fe_elements.blade_casing import BladeCasingContact
    hb, y = contact_state_48
    monkeypatch.setattr(hbm_sparse, "SPARSE_MIN_UNKNOWNS", 0)
    assert hbm_sparse.sparse_pays(hb)
    R1, J1, d1 = hb._evaluate(y, SPEED, True, True, sparse=True)
    assert type(J1.Ju).__name__ == "CompactJacobian"
    x1 = J1.solve(R1)
    y1, _, _ = hb.newton(SPEED)
    monkeypatch.setattr(BladeCasingContact, "evaluate_compact", None)
    R0, J0, d0 = hb._evaluate(y, SPEED, True, True, sparse=True)
    assert isinstance(J0.Ju, np.ndarray)
    x0 = J0.solve(R0)
    y0, _, _ = hb.newton(SPEED)
    assert np.array_equal(R1, R0)
    assert np.abs(d1 - d0).max() <= 1e-12 * np.abs(d0).max()
    assert np.abs(x1 - x0).max() <= 1e-12 * np.abs(x0).max()
    assert np.abs(y1 - y0).max() <= 1e-10 * np.abs(y0).max()


# ------------------------------------------------------------------ 4. the benchmark's count
def test_the_benchmark_counts_the_contact_steps_the_monodromy_multiplies():
    """benchmarks/contact_scale.py reports the stability check's arithmetic floor from the
    contact steps it counts through the step propagators: that count is the number of steps
    whose samples hold contact (``_active_steps`` of the whole period, counted independently),
    N the reduced monodromy's states 2 (n_nl + modes), and the propagators are restored."""
    from windmill_fe.solvers import stability_reduced as sr
    cs = _bench()
    hb = bladed(3)
    y, _, _ = hb.newton(SPEED)
    before = dict(sr.PROPAGATORS)
    with cs.counted_contact_steps() as work:
        res = sr.reduced_monodromy_stability(hb, y, SPEED, step_check=False)
    assert sr.PROPAGATORS == before
    q = 2 * sr.SUBSTEPS
    lin = hb.linearization(y, SPEED, n_time=q * sr.STEPS)
    active = sr._active_steps((sr._time_first(lin["Ju"]), sr._time_first(lin["Jv"])),
                              sr.STEPS, q)
    assert 0 < work["steps"] == int(active.sum()) < sr.STEPS   # contact over part of the period
    assert work["states"] == 2 * (hb.n_nl + res.n_modes)
