"""Engine-scale blade/casing contact (issue 18): the Craig–Bampton monodromy route of the
stability check, its automatic choice, and the bounded homotopy start, on the shipped
bladed_disc_casing (140 DOFs, 66 contact DOFs)."""
from __future__ import annotations

import numpy as np
import pytest

import windmill_fe as wf
import windmill_fe.solvers.arclength as arclength
import windmill_fe.solvers.hbm_homotopy as hbm_homotopy
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability import hill_stability, monodromy_stability
from windmill_fe.solvers.stability_reduced import (critical_multipliers,
                                                   reduced_monodromy_stability)

SPEED = 150.0


def bladed(H, **rub):
    model = wf.load_model("bladed_disc_casing")
    if rub:
        el = next(e for e in model.elements if e.name == "blade_rub")
        el.params.update(rub)
        el.refresh()
    return HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=H)


@pytest.fixture(scope="module")
def h2_point():
    """H = 2 (330 unknowns): Newton from the linear response converges directly."""
    hb = bladed(2)
    y, _, _ = hb.newton(SPEED)
    return hb, y


def count_homotopy_steps(monkeypatch):
    steps = [0]
    orig = arclength.Tracer.correct

    def counted(self, *a):
        steps[0] += 1
        return orig(self, *a)
    monkeypatch.setattr(arclength.Tracer, "correct", counted)
    return steps


def test_reduced_monodromy_with_every_mode_is_the_full_monodromy(h2_point):
    """A Craig–Bampton basis with every fixed-interface mode is a similarity of the full
    first-order system, and one Simpson panel per step is the scheme of monodromy_stability:
    the multipliers must be the full model's (independent code path: StateSpace of the whole
    problem). 1e-8: round-off of 64 products of exponentials of 280 × 280 matrices with
    |μ| ≤ ~3."""
    hb, y = h2_point
    full = monodromy_stability(hb, y, SPEED, steps=64)
    red = reduced_monodromy_stability(hb, y, SPEED, n_modes=hb.n - hb.n_nl, steps=64,
                                      substeps=1, propagator="expm")   # the exact steps
    assert red.n_modes == hb.n - hb.n_nl == 74
    a, b = critical_multipliers(red, 6), critical_multipliers(full, 6)
    assert np.max(np.abs(a - b)) < 1e-8 * np.abs(b).max()
    assert red.stable == full.stable


def test_auto_stability_of_many_contact_dofs_is_the_reduced_monodromy(h2_point):
    """hill_stability(method='auto') on 66 contact DOFs takes the Craig–Bampton monodromy
    route (the old code solved Hill's eigenproblem of 1 344–2 496 unknowns, 36 s per point)
    with the default mode count (fixed-interface modes up to 20 × the highest HBM frequency:
    1 081 … 12 961 rad/s here, 14 modes at H = 5, 10 at H = 2 — at least 8), and its verdict is
    the Craig–Bampton Hill verdict of the old route (the kinked linear law makes both converge
    slowly in their discretization — multipliers 2.24 vs 1.46 at 150 rad/s, H = 5 — so only
    the verdict is compared here; the multipliers are compared on a smooth law below)."""
    hb, y = h2_point
    res = hill_stability(hb, y, SPEED)
    assert res.method == "reduced_monodromy"
    assert res.n_modes >= 8
    old = hill_stability(hb, y, SPEED, method="craig_bampton", n_modes=res.n_modes,
                         harmonics=3)
    assert res.stable == old.stable


def test_homotopy_start_is_bounded_on_many_contact_dofs(monkeypatch):
    """At H = 3 (462 unknowns) Newton from the linear response stagnates and a homotopy takes
    over; the old one (the Newton homotopy by arclength with the RMS scale of y₀) took 158
    steps, its path length growing as √n_unknowns. The contact homotopy (forces phased in,
    natural steps in s) must reach the solution within 20 steps (measured 7–11 at H = 3, 5)
    without the arclength fallback."""
    hb = bladed(3)
    arclength = count_homotopy_steps(monkeypatch)
    y, it, r = hb.newton(SPEED)
    assert 0 < hb.homotopy_steps <= 20
    assert arclength[0] == 0
    assert r <= hb.tol


@pytest.mark.slow
def test_homotopy_start_finds_the_old_solution(monkeypatch):
    """The contact homotopy ends at the solution of the old start (the Newton homotopy by
    arclength, RMS scale, no cap on the first Newton): output amplitudes (max radial, disc and
    casing top) equal to 1e-8 relative once both are polished to ‖R‖∞ ≤ 1e-12 (at the
    default 1e-10 two converged points differ by ~1e-8: the contact Jacobian's conditioning)."""
    hb = bladed(3)
    y_new, _, _ = hb.newton(SPEED)
    y_new, _, _ = hb.newton(SPEED, y_new, tol=1e-12)
    monkeypatch.setattr(hbm_homotopy, "HOMOTOPY_MANY_UNKNOWNS", 1 << 60)
    steps = count_homotopy_steps(monkeypatch)
    y_old, _, _ = hb.newton(SPEED)
    assert steps[0] > 100          # the old path (158 steps) really ran
    y_old, _, _ = hb.newton(SPEED, y_old, tol=1e-12)
    a_new = hb.solution(y_new, SPEED, stability=False).amplitudes()
    a_old = hb.solution(y_old, SPEED, stability=False).amplitudes()
    for name, a in a_old.items():
        assert abs(a_new[name] - a) <= 1e-8 * a


def test_hill_and_reduced_monodromy_agree_on_smooth_contact():
    """With a smooth contact law (smooth_linear, ε = 0.1 mm, no friction) both routes converge
    fast, and on the same Craig–Bampton basis (10 modes) the critical multipliers of Hill (H = 4)
    and of the monodromy (128 steps, 2 panels) agree to 1e-4 (measured 1e-8 on the real part
    of the exponent)."""
    hb = bladed(3, law="smooth_linear", epsilon=1e-4, mu=0.0)
    y, _, _ = hb.newton(SPEED)
    mono = reduced_monodromy_stability(hb, y, SPEED, n_modes=10, steps=128, substeps=2)
    hill = hill_stability(hb, y, SPEED, method="craig_bampton", n_modes=10, harmonics=4)
    a, b = critical_multipliers(mono, 2), critical_multipliers(hill, 2)
    assert np.max(np.abs(a - b)) < 1e-4
    assert mono.stable == hill.stable


@pytest.mark.parametrize("speed", [140.0, 150.0, 160.0])
def test_hill_and_reduced_monodromy_agree_on_three_branch_points(speed):
    """The acceptance on its corrected form (docs/contact-scale.md, "Hill and Floquet"): on a
    regularized law (smooth_linear, ε = 0.1 mm, no friction) Hill on the Craig–Bampton basis
    (10 modes, H = 4) and the reduced monodromy (128 Magnus steps, 2 panels) — an eigenproblem
    in the frequency domain and a product of exponentials in time — give the same critical
    multipliers at three points of the 140–160 rad/s branch to 1e-8 (measured 5e-13–9e-13:
    both converged on a smooth Jacobian)."""
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(_smooth_model()), speed=speed),
                         harmonics=3)
    y, _, _ = hb.newton(speed)
    mono = reduced_monodromy_stability(hb, y, speed, n_modes=10, steps=128, substeps=2)
    hill = hill_stability(hb, y, speed, method="craig_bampton", n_modes=10, harmonics=4,
                          convergence_tol=None)
    a, b = critical_multipliers(mono, 2), critical_multipliers(hill, 2)
    assert np.max(np.abs(a - b)) < 1e-8
    assert mono.stable == hill.stable


def _smooth_model():
    model = wf.load_model("bladed_disc_casing")
    el = next(e for e in model.elements if e.name == "blade_rub")
    el.params.update(law="smooth_linear", epsilon=1e-4, mu=0.0)
    el.refresh()
    return model


def test_kinked_contact_jacobian_decays_as_one_over_l(h2_point):
    """Why Hill does not converge on the shipped (kinked, penalty with max()) law: the contact
    Jacobian jumps at every blade's contact onset, so its Fourier coefficients decay as 1/l
    (fitted exponent −0.98 on 64 ≤ l < 2048 at the H = 5 orbit, 8 192 samples) and a Hill
    basis of H harmonics drops couplings of order 1/(2H) — the critical multiplier converges
    algebraically, not spectrally. Fitted here at the H = 2 orbit on 64 ≤ l < 1024 (4 096
    samples): between −1.3 and −0.7."""
    hb, y = h2_point
    lin = hb.linearization(y, SPEED, n_time=4096)
    Jh = np.fft.rfft(lin["Ju"], axis=-1)
    norm = np.sqrt((np.abs(Jh) ** 2).sum(axis=(0, 1)))
    ls = np.arange(64, 1024)
    slope = np.polyfit(np.log(ls), np.log(norm[ls]), 1)[0]
    assert -1.3 < slope < -0.7


def test_aft_jacobian_gemm_equals_the_fft_gather(monkeypatch):
    """The GEMM assembly of the AFT Jacobian equals the FFT + Toeplitz/Hankel gather of
    ``_harmonic_operator`` (the previous assembly, kept) including the velocity term
    ω T(J_v) ∇, on a harmonic set with gaps at ν = 2: 1e-13 relative (round-off of sums of
    N = 64 products)."""
    from shipped_contact_models import jeffcott_problem
    hb = HarmonicBalance(jeffcott_problem(law="smooth_linear", c_c=0.3, epsilon=0.05),
                         [0, 1, 2, 3, 7], nu=2, n_time=64)
    rng = np.random.default_rng(18)
    Ju, Jv = rng.normal(size=(2, hb.n_nl, hb.n_nl, hb.n_time))
    w = 0.7
    nl, nb = hb.n_nl, hb.n_blocks
    Tq, Tv = hb._harmonic_operator(Ju), hb._harmonic_operator(Jv)
    ref = (Tq + (w * hb._dfactor) * Tv[:, :, :, hb._dpartner]).transpose(2, 0, 3, 1)
    ref = ref.reshape(nb * nl, nb * nl)
    import windmill_fe.solvers.hbm_aft as hbm_aft
    monkeypatch.setattr(hbm_aft, "GEMM_MIN_NL", 1)   # this model's 2 contact DOFs: the GEMM
    E = hb._aft_jacobian(Ju, Jv, w)
    assert hb._W_q is not None                          # (the GEMM route was taken)
    assert np.abs(E - ref).max() < 1e-13 * np.abs(ref).max()
