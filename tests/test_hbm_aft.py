"""The AFT of few contact DOFs (issue 17 item 3): the rfft harmonic operator
(windmill_fe/solvers/hbm_aft.py) against the matrix form Σ_j Γ_aj J(θ_j) Γ⁻¹_jb, the element hook
``explicitly_speed_dependent`` (False: no ±h samples for ∂f/∂Ω; default True keeps the term),
and the NLvib peer branch equal to the reference evaluation (3N samples, matrix-form Jacobian)."""
import sys
from pathlib import Path

import numpy as np
import pytest

from windmill_fe.element import NonlinearElement
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.hbm_aft import RfftGather

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import periodic as periodic_bench  # noqa: E402  (the NLvib peer case)


def matrix_form(hb, J):
    """Σ_j Γ_aj J(θ_j) Γ⁻¹_jb as (n_nl, n_nl, n_b, n_b): the independent reference (the GEMM
    weights W_q of HarmonicBalance.aft_weights, no FFT)."""
    nl, nb, N = J.shape[0], hb.n_blocks, hb.n_time
    W_q, _ = hb.aft_weights()
    return (W_q @ J.reshape(nl * nl, N).T).reshape(nb, nb, nl, nl).transpose(2, 3, 0, 1)


@pytest.mark.parametrize("harmonics, n_time, n_nl", [(21, 1024, 1), ([0, 1, 3, 4], 17, 1),
                                                     ([1, 2, 5], 32, 2), (4, 15, 3)])
def test_rfft_operator_equals_the_matrix_form(harmonics, n_time, n_nl):
    """Even and odd N, gaps in the harmonics, no k = 0, one to three DOFs: the rfft + signed
    gather equals the matrix form to 1e-13 of its largest entry (sums of N ≤ 1024 products in
    a different order: ~N ε)."""
    prob, F = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=harmonics, n_time=n_time, harmonic_forces={})
    J = np.random.default_rng(7).standard_normal((n_nl, n_nl, n_time))
    E = hb._harmonic_operator(J)
    ref = matrix_form(hb, J)
    assert E.shape == ref.shape
    assert np.abs(E - ref).max() <= 1e-13 * np.abs(ref).max()
    g = RfftGather(hb._bk, hb._bsin, n_time)
    assert np.abs(g.operator(J) - ref).max() <= 1e-13 * np.abs(ref).max()


class _SpeedStiffness(periodic_bench._OneDof):
    """f = −κ Ω u on DOF 1: a stiffness proportional to the spin speed read from ``phase``
    (an explicit ∂f/∂Ω = −κ u at frozen states); ``explicit`` sets the hook."""

    type_name = "test_speed_stiffness"

    def __init__(self, explicit=True, kappa=3.0):
        super().__init__({"node": 1}, name="speedy")
        self.node, self.kappa, self.explicitly_speed_dependent = 1, kappa, explicit
        self.samples = []

    def evaluate(self, u, v, phase, jacobian=True):
        self.samples.append(u.shape[1])
        om = phase.spin(None)
        f = -self.kappa * om * (u[0] - 0.3 * u[0] ** 2)
        if not jacobian:
            return f[None], None, None
        return f[None], (-self.kappa * om * (1 - 0.6 * u[0]))[None, None], \
            np.zeros((1, 1, u.shape[1]))


def _hb(element, H=3, N=64):
    base = periodic_bench.peer_problem()
    prob = NonlinearProblem(base.system, elements=[element], speed=0.8)
    F = np.zeros(prob.n, complex)
    F[prob.system.index(2, "uy")] = 0.1
    return HarmonicBalance(prob, harmonics=H, n_time=N, harmonic_forces={1: F})


def _state(hb, lam):
    return hb.initial_guess(lam) * 1.3 + 0.01   # any state with all harmonics present


@pytest.mark.parametrize("harmonics, n_time, n_nl", [(21, 1024, 1), ([0, 1, 3, 4], 17, 1),
                                                     ([1, 2, 5], 32, 2), (4, 15, 3)])
def test_rfft_synthesis_equals_the_matrix_products(harmonics, n_time, n_nl):
    """The AFT's synthesis (q and dq/dθ) and analysis by real FFTs (hbm_aft.RfftSynthesis)
    against the products with the cos/sin matrices Γ⁻¹, its θ-derivative and Γ built
    independently here from their definitions (even and odd N, gaps in the harmonics, no
    k = 0, one to three DOFs): equal to 1e-13 of the largest entry (sums of N ≤ 1024 terms in
    a different order: ~N ε)."""
    prob, _ = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=harmonics, n_time=n_time, harmonic_forces={})
    rng = np.random.default_rng(11)
    Y = rng.standard_normal((hb.n_blocks, n_nl))
    f = rng.standard_normal((n_nl, n_time))
    th = 2 * np.pi * np.arange(n_time) / n_time
    k, sin = hb._bk, hb._bsin
    Gi = np.where(sin, np.sin(np.outer(th, k)), np.cos(np.outer(th, k)))          # (N, n_b)
    Gd = np.where(sin, k * np.cos(np.outer(th, k)), -k * np.sin(np.outer(th, k)))
    Gf = Gi.T * np.where(k == 0, 1.0, 2.0)[:, None] / n_time                       # (n_b, N)
    syn = hb._rfft_synthesis
    q, dq = syn.samples(Y)
    for got, ref in ((q, (Gi @ Y).T), (dq, (Gd @ Y).T),
                     (syn.coefficients(f), Gf @ f.T)):
        assert got.shape == ref.shape
        assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()
    # analysis after synthesis returns the coefficients (the grid resolves every harmonic)
    assert np.abs(syn.coefficients(q) - Y).max() <= 1e-13 * np.abs(Y).max()
    # F-ordered samples (an element may return a transposed array) give the same coefficients
    assert np.array_equal(syn.coefficients(np.asfortranarray(f)), syn.coefficients(f))


def test_default_hook_is_safe_and_keeps_the_explicit_speed_term():
    """A third-party element without the hook depends on Ω (default True); an element reading
    Ω gets its ∂f/∂Ω: the analytic dR/dΩ equals a central difference of the residual to 1e-7
    (step 1e-5: truncation ~1e-10, rounding ~1e-11 of O(1) residuals); the same element
    wrongly flagged False loses that term (the check can fail)."""
    assert NonlinearElement.explicitly_speed_dependent.fget(object()) is True
    hb = _hb(_SpeedStiffness())
    lam = 0.55   # harmonics 1-3 at 0.55-1.65 rad/s, away from DOF 2's √2 (the condensation's pole)
    y = _state(hb, lam)
    _, _, dR = hb.residual_and_jacobian(y, lam, dlam=True)
    h = 1e-5
    fd = (hb.residual(y, lam + h) - hb.residual(y, lam - h)) / (2 * h)
    assert np.abs(dR - fd).max() <= 1e-7 * max(1.0, np.abs(fd).max())
    wrong = _hb(_SpeedStiffness(explicit=False))
    _, _, dRw = wrong.residual_and_jacobian(y, lam, dlam=True)
    assert np.abs(dRw - fd).max() > 1e-3 * np.abs(fd).max()


def test_speed_independent_element_is_evaluated_on_n_samples_only():
    """An element flagged False is called with N samples (not 3N) for R, ∂R/∂y and ∂R/∂Ω, and
    the answers equal those of the 3N-sample path (the same element flagged True, its
    forces not reading Ω: fp − fm = 0 exactly) to the last bit."""
    class Kinked(periodic_bench._OneDof):
        type_name = "test_kinked"

        def __init__(self, explicit):
            super().__init__({"node": 1}, name="kinked")
            self.node, self.explicitly_speed_dependent, self.samples = 1, explicit, []

        def evaluate(self, u, v, phase, jacobian=True):
            self.samples.append(u.shape[1])
            x = u[0] - 0.05
            f = (-100.0 * np.maximum(x, 0.0))[None]
            if not jacobian:
                return f, None, None
            return f, (-100.0 * (x > 0))[None, None].astype(float), np.zeros((1, 1, u.shape[1]))

    N, out = 64, []
    for explicit in (False, True):
        el = Kinked(explicit)
        hb = _hb(el, N=N)
        lam = 0.7
        out.append(hb.residual_and_jacobian(_state(hb, lam), lam, dlam=True))
        assert el.samples[-1] == (3 * N if explicit else N)
    for a, b in zip(*out):
        assert np.array_equal(a, b)


def _points(br):
    return np.column_stack([br.parameters, br.states])


def test_nlvib_branch_equals_the_reference_evaluation():
    """benchmarks/peers.py's pyHarm case (kinked law, H = 21, N = 1024, Ω 0.8 → 0.5): the fast
    evaluation (no ±h samples, rfft operator) against the reference one (the element flagged
    explicitly speed dependent: 3N samples; the Jacobian by the matrix form): the same points,
    evaluations and folds, every point within 1e-12 (measured 6e-15 against the code before)."""
    prob, F = periodic_bench._peer_linear_force(0.0)
    runs = []
    for fast in (True, False):
        el = prob.elements[0]
        el.explicitly_speed_dependent = not fast
        try:
            hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
            if not fast:
                hb._harmonic_operator = lambda J, hb=hb: matrix_form(hb, J)
            runs.append(continue_branch(hb, 0.8, 0.5, progress=False, stability=False))
        finally:
            del el.explicitly_speed_dependent      # the class's False again
    a, b = runs
    assert a.n_points == b.n_points == 159 and a.n_evaluations == b.n_evaluations
    assert np.abs(_points(a) - _points(b)).max() <= 1e-12
    assert [e["kind"] for e in a.events] == [e["kind"] for e in b.events]
    assert np.abs(np.subtract([e["parameter"] for e in a.folds],
                              [e["parameter"] for e in b.folds])).max() <= 1e-12
