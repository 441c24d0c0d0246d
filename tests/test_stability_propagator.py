"""The step propagator of the reduced monodromy's contact steps (issue 18, stability at scale):
the scaled Padé (3,3) approximant (``propagator='pade'``) against scipy's exponential
(``'expm'``, the reference route) on the shipped bladed_disc_casing — the same critical
multipliers far below the scheme's own discretization error, the same verdict, at every step
count, so both converge to the same limit — and the automatic choice."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import windmill_fe as wf
import windmill_fe.solvers.stability_reduced as sr
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability_reduced import (critical_multipliers,
                                                   reduced_monodromy_stability)

SPEED = 150.0


@pytest.fixture(scope="module")
def shipped():
    model = wf.load_model("bladed_disc_casing")
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=5)
    y, _, _ = hb.newton(SPEED)
    return hb, y


def critical(hb, y, **kw):
    res = reduced_monodromy_stability(hb, y, SPEED, **kw)
    return critical_multipliers(res, 4), res


def test_pade_is_the_expm_route_on_the_shipped_model(shipped):
    """256 steps, 14 modes: the 4 critical multipliers of the Padé route equal the expm
    route's to 1e-6 relative (measured 1.2e-8 at PADE_THETA = 4): the scheme's own
    discretization error is 1e-2 here (|μ| 2.2406 at 256 steps against 2.250 of an
    independent DOP853 reference, docs/contact-scale.md), so 1e-6 is 4 orders below what
    the answer can be trusted to; the same verdict and modes."""
    hb, y = shipped
    a, new = critical(hb, y, propagator="pade")
    b, ref = critical(hb, y, propagator="expm")
    assert np.max(np.abs(a - b)) <= 1e-6 * np.abs(b).max()
    assert new.stable == ref.stable is False and new.n_modes == ref.n_modes == 14
    assert new.method == ref.method == "reduced_monodromy"


def test_unscaled_pade_is_not_enough(shipped, monkeypatch):
    """Why the scaling: the unscaled Padé (3,3) step (one LU, no squaring; ρ(Ω) ≈ 60 from the
    stiff constraint modes) moves the critical |μ| by > 1e-3 (measured 4.6e-3) — the size of
    the scheme's own discretization error, not below it; the scaled one does not (above)."""
    hb, y = shipped
    monkeypatch.setattr(sr, "PADE_THETA", np.inf)
    a, _ = critical(hb, y, propagator="pade")
    b, _ = critical(hb, y, propagator="expm")
    assert np.max(np.abs(a - b)) > 1e-3


def test_both_propagators_converge_to_the_same_limit(shipped):
    """128 / 256 / 512 steps: each route's critical multiplier moves by > 1e-3 between step
    counts (the kinked contact law's O(h) discretization error), while the two routes stay
    within 1e-6 of each other at every count (the Padé error per step is set by
    PADE_THETA, not by h) — they converge to the same limit; same verdicts."""
    hb, y = shipped
    kw = dict(n_modes=14, substeps=4)
    pade, ref = [], []
    for steps in (128, 256, 512):
        a, ra = critical(hb, y, steps=steps, propagator="pade", **kw)
        b, rb = critical(hb, y, steps=steps, propagator="expm", **kw)
        assert np.max(np.abs(a - b)) <= 1e-6 * np.abs(b).max()
        assert ra.stable == rb.stable
        pade.append(a[0])
        ref.append(b[0])
    assert np.min(np.abs(np.diff(ref))) > 1e-3 and np.min(np.abs(np.diff(pade))) > 1e-3


def test_scaled_pade_step_is_the_exponential_on_the_low_modes():
    """_pade33 on a stiff first-order matrix A = [[0, I], [−K, −D]] (40 modes, ω h = 1…300,
    2 % damping; ρ(A) = 300 like a Magnus step of the 96-blade model, ρ = 238): per mode
    (the 2 × 2 modal blocks, A is block-diagonal in K's modes) equal to scipy's expm to 1e-8
    for ω h ≤ 17 (the modes that decide stability have ω h ≤ ~2.4: measured 9.2e-10; the
    scaled approximant's error ~ (ω h)⁷ / (2^6s · 100 800)), while the stiff modes are wrong
    in phase by up to ~7 % but bounded: the spectral radius (damped: < 1, A-stability) equal
    to the exponential's to 1e-9 (measured 2e-12); no coupling between modes (1e-9)."""
    rng = np.random.default_rng(1)
    n = 40
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    w = np.linspace(1.0, 300.0, n)
    K = Q @ np.diag(w ** 2) @ Q.T
    D = Q @ np.diag(0.02 * w) @ Q.T
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n], A[n:, n:] = -K, -D
    E, ref = sr._pade33(A[None])[0], sla.expm(A)
    T = np.kron(np.eye(2), Q)
    Em, Rm = T.T @ E @ T, T.T @ ref @ T
    blocks = [np.ix_([j, j + n], [j, j + n]) for j in range(n)]
    err = np.array([np.abs(Em[b] - Rm[b]).max() / np.abs(Rm[b]).max() for b in blocks])
    assert err[w <= 17].max() <= 1e-8
    assert err.max() > 1e-3                       # the stiff modes are not resolved ...
    rho, rho_ref = (np.abs(np.linalg.eigvals(X)).max() for X in (E, ref))
    assert rho < 1 and abs(rho - rho_ref) <= 1e-9  # ... but bounded as the exponential
    for b in blocks:
        Em[b] = 0.0
    assert np.abs(Em).max() <= 1e-9


def test_auto_takes_pade_only_from_the_size_where_it_pays(shipped, monkeypatch):
    """propagator='auto' (the default): the expm route below PADE_MIN_STATES states (the
    shipped model, 160 states: bit-identical to 'expm'), the Padé route from there on."""
    hb, y = shipped
    kw = dict(steps=64, substeps=2, n_modes=10)
    used = []
    for name in ("expm", "pade"):
        monkeypatch.setitem(sr.PROPAGATORS, name,
                            lambda Om, f=sr.PROPAGATORS[name], n=name: used.append(n) or f(Om))
    a, _ = critical(hb, y, **kw)
    assert set(used) == {"expm"}
    b, _ = critical(hb, y, propagator="expm", **kw)
    assert np.array_equal(a, b)
    used.clear()
    monkeypatch.setattr(sr, "PADE_MIN_STATES", 2 * (hb.n_nl + 10))
    critical(hb, y, **kw)
    assert set(used) == {"pade"}
    with pytest.raises(ValueError, match="propagator"):
        critical(hb, y, propagator="taylor", **kw)
