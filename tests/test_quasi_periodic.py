"""Two-frequency harmonic balance on the 2-torus (windmill_fe.solvers.quasi_periodic,
torus_continuation; results.torus; issue 22 item 3).

Reference case: the seed's 4-DOF rotor/stator (models/jeffcott_4dof.yaml, Table 4.1) at
Ω = 1.2 rad/s, continued in the friction coefficient μ of the contact ``rub``: its full-annular-
rub orbit loses stability at a Neimark–Sacker point near μ = 0.1238 (`windmill continue
jeffcott_4dof --param rub.mu --speed 1.2 --from 0.05 --to 0.2`: at 0.1237551, multiplier
angle 0.848 rad). Past it (μ = 0.13) time marching settles on a torus with intermittent contact
(|r_r − r_s| dips below the gap): that torus is the independent reference.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from shipped_contact_models import jeffcott_problem
from windmill_fe.errors import ConvergenceError
from windmill_fe.results import Result, TorusBranch, TorusSolution
from windmill_fe.solvers import (HarmonicBalance, Parameter, QuasiPeriodicBalance,
                                 continue_branch, continue_torus,
                                 quasi_periodic_from_neimark_sacker)
from windmill_fe.solvers.time import integrate

SPEED = 1.2
MU_PAST = 0.13
#: the torus's truncation: H₁ = 2 (with the centred ω₂ the lines sit at k₁ = ±1, module doc),
#: H₂ = 16 on a 16 × 1024 grid (the kinked contact law of intermittent contact needs a fine
#: θ₂ grid: at N₂ = 256 ω₂ is 7e-4 off, at 1024 the H₂ = 16 and 24 tori agree to 3e-7 in ω₂
#: and 2e-7 in amplitude; the k₂ = 16 lines are 6e-7 of the orbit)
TORUS = dict(harmonics=2, torus_harmonics=16, n_grid=(16, 1024))


def _periodic_hbm(mu=0.1):
    problem = jeffcott_problem(speed=SPEED, mu=mu)
    return HarmonicBalance(problem, 3, parameter=Parameter.element("rub", "mu"), speed=SPEED)


@pytest.fixture(scope="module")
def neimark_sacker():
    """(hbm, the branch point just past the Neimark–Sacker event, the event) of the periodic
    branch in μ at Ω = 1.2."""
    hbm = _periodic_hbm()
    branch = continue_branch(hbm, 0.10, 0.14, progress=False)
    ns = [e for e in branch.events if e.get("bifurcation") == "neimark_sacker"]
    assert len(ns) == 1, branch.events
    ev = ns[0]
    # the seed-model value the CLI reports (interpolated by the continuation's event location)
    assert ev["parameter"] == pytest.approx(0.1237551, abs=5e-6)
    i = ev["index"]
    y = branch.states[i]
    sol = hbm.solution(y, branch.parameters[i], stability=False)
    return hbm, sol, ev


@pytest.fixture(scope="module")
def torus_branch(neimark_sacker):
    hbm, sol, ev = neimark_sacker
    qp, start = quasi_periodic_from_neimark_sacker(hbm, sol, **TORUS)
    branch = continue_torus(qp, start, MU_PAST, ds=0.05, ds_max=0.3)
    return qp, start, branch


def _time_reference(mu, speed=SPEED, n_transient=500, n_analysed=2000, steps_per_rev=512):
    """The independent reference: the rotor's whirl r = uy + i uz of a time integration of the
    4-DOF model at μ (windmill_fe.solvers.time.integrate, native compiled RK4, 512 steps per
    revolution, from the linear steady state), n_transient revolutions dropped, the next
    n_analysed (≥ 2000) analysed at 64 samples per revolution. Returns (the two strongest
    spectral lines [rad/s] of r, max |r|, the FFT bin [rad/s]).

    Lines: Hann-windowed FFT of r, each peak refined by maximizing the windowed DTFT |Σ w r
    e^{−iωt}| over ω within ±1 bin (bounded Brent, xatol 1e-10): for an isolated line of a
    long record this is its frequency (the Hann side lobes of the other lines, ≥ 4 bins away,
    fall as 1/Δ³). Bin 2π/(2000 · 2π/Ω) = 6.0e-4 rad/s; the refined line is resolved far
    below it. Integration error: the same lines from 256 / 512 / 1024 steps per revolution
    differ by 7.8e-5 / 1.3e-5 relative in ω₂ (RK4, kinks at contact loss), so 512 steps are
    converged to ~1.3e-5, well inside 1e-4."""
    problem = jeffcott_problem(speed=speed, mu=mu)
    h = integrate(problem, n_revolutions=n_transient + n_analysed, x0="linear", method="rk4",
                  steps_per_rev=steps_per_rev, samples_per_rev=64, compiled=True,
                  progress=False)
    assert h.success
    period = 2 * np.pi / speed
    keep = h.t >= n_transient * period - 1e-9
    t, r = h.t[keep], h.q[0, keep] + 1j * h.q[1, keep]
    assert t[-1] - t[0] >= 2000 * period * (1 - 1e-9)
    win = np.hanning(t.size)
    spec = np.abs(np.fft.fft(r * win))
    f = 2 * np.pi * np.fft.fftfreq(t.size, t[1] - t[0])
    dw = 2 * np.pi / (t[-1] - t[0])

    def refine(f0):
        res = minimize_scalar(lambda w: -abs(np.sum(win * r * np.exp(-1j * w * (t - t[0])))),
                              bounds=(f0 - dw, f0 + dw), method="bounded",
                              options=dict(xatol=1e-10))
        return float(res.x)
    lines, mask = [], np.ones(f.size, bool)
    for _ in range(2):
        i = int(np.argmax(np.where(mask, spec, 0.0)))
        lines.append(refine(f[i]))
        mask &= np.abs(f - lines[-1]) > 20 * dw
    return lines, float(np.abs(r).max()), dw


# ----------------------------------------------------------------------------- acceptance

@pytest.mark.slow
def test_torus_past_neimark_sacker_matches_long_time_integration(torus_branch):
    """Past the Neimark–Sacker point (μ = 0.13, Ω = 1.2): the two-frequency HBM's ω₂ equals
    the time integration's second spectral line to 1e-4 relative, and the torus's largest
    rotor amplitude the integration's max |r| over 2000 revolutions to 1e-3."""
    qp, start, branch = torus_branch
    assert branch.status == "complete", branch.message
    torus = branch.torus(len(branch) - 1)
    assert torus.parameter == MU_PAST
    (line1, line2), r_max, dw = _time_reference(MU_PAST)
    # the first line is the unbalance response at Ω (a check of the reference itself:
    # refined to 1e-8 relative, i.e. the line refinement resolves far below the bin)
    assert line1 == pytest.approx(SPEED, rel=1e-8)
    # the second line is the torus's second line: r = e^{iΩt} p(t), p of frequency ω₂ in the
    # whirling frame, lines Ω + nω₂ — the strongest besides Ω is n = −1 at Ω − ω₂
    f_hbm, a_hbm = torus.spectrum("rotor")
    assert f_hbm[0] == pytest.approx(SPEED, rel=1e-12)
    assert f_hbm[1] == pytest.approx(line2, rel=1e-4)        # the 1e-4
    assert torus.omega2 == pytest.approx(abs(line2 - SPEED), rel=1e-4)
    # measured: ω₂ HBM 6.668171, time 6.668078 (512 steps; 1024 steps: 6.668161)
    assert torus.amplitude("rotor") == pytest.approx(r_max, rel=1e-3)
    # measured: 4.465143 against 4.465168 (1024 steps: 4.465145)
    assert torus.rotation_number == pytest.approx(torus.omega2 / SPEED, rel=1e-15)


@pytest.mark.slow
def test_every_returned_torus_has_its_residual_below_tolerance(torus_branch):
    """The start and every continued torus: ‖R‖∞ ≤ tol (recomputed here from the stored
    coefficients, not taken from the record), and the torus did not collapse back onto the
    periodic orbit (its k₂ ≠ 0 lines are a visible share of the response)."""
    qp, start, branch = torus_branch
    assert start.residual_norm <= qp.tol
    assert len(branch) >= 3
    for i in range(len(branch)):
        t = branch.torus(i)
        z = qp.pack(t)
        assert qp.residual_norm(z, t.parameter) <= qp.tol
        assert branch.residual_norms[i] <= qp.tol
        assert qp.torus_content(z) > 1e-3
    # μ beyond the Neimark–Sacker point (supercritical here: the torus exists for μ > μ_NS)
    assert np.all(branch.parameters >= 0.1237551 - 1e-6)


def test_start_frequency_is_the_critical_exponent_centred(neimark_sacker):
    """The start's ω₂ is the Hill critical exponent's |Im η| moved by a whole Ω (7.04 → 8.24
    rad/s, module doc), and its amplitude is small: λ(ε) within 1e-3 of the located point."""
    from windmill_fe.solvers.torus_continuation import critical_frequency
    hbm, sol, ev = neimark_sacker
    w_hill, eta = critical_frequency(hbm, hbm.pack(sol.harmonics), sol.parameter)
    qp, start = quasi_periodic_from_neimark_sacker(hbm, sol, harmonics=2, torus_harmonics=4)
    shift = (start.omega2 - w_hill) / SPEED
    assert shift == pytest.approx(round(shift), abs=2e-3)      # the same Floquet exponent
    assert round(shift) == 1
    # the multiplier angle the CLI reports, 0.8482 rad: ω₂ T mod 2π (T = 2π/Ω), at the branch
    # point just past the event (its angle moves by ~3e-3 rad within the torus's start: the
    # branch is steep, dω₂/dμ ≈ −300 rad/s)
    for w in (w_hill, start.omega2):
        angle = np.angle(np.exp(1j * w * 2 * np.pi / SPEED))
        assert abs(angle) == pytest.approx(0.8482, abs=5e-3)
    assert abs(start.parameter - ev["parameter"]) < 1e-3
    assert start.residual_norm <= qp.tol


# ----------------------------------------------------------------------------- formulation

def _qp_and_state(seed=0):
    hbm = _periodic_hbm(0.1237551)
    sol = hbm.solve(0.1237551, stability=False)
    qp = QuasiPeriodicBalance(hbm, 3, 2, n_grid=(16, 16))
    z = qp.embed(hbm.pack(sol.harmonics), 0.1237551, 8.2)
    rng = np.random.default_rng(seed)
    z[:-1] += 0.05 * rng.normal(size=z.size - 1)
    return qp, z


def test_analytic_jacobian_equals_finite_differences():
    """∂R/∂(y, ω₂) of the 2-D AFT against central differences of the residual (step 1e-6).
    The random state is in and out of contact (|r_r − r_s| 0.50…3.53 against the gap 2), but
    no grid sample lies within a step of the contact law's kink, so the differences are
    accurate to ~h² |R'''| + ε|R|/h ~ 1e-9 of |J|; 1e-7 leaves room for round-off."""
    qp, z = _qp_and_state()
    lam = 0.1237551
    R, J, dR = qp.evaluate(z, lam)
    h = 1e-6
    E = np.eye(z.size) * h
    Jfd = np.array([(qp.residual(z + e, lam) - qp.residual(z - e, lam)) / (2 * h)
                    for e in E]).T
    scale = np.abs(J).max()
    assert np.abs(J - Jfd).max() <= 1e-7 * scale
    assert np.abs(J[:, -1] - Jfd[:, -1]).max() <= 1e-7 * scale   # the ω₂ column
    # ∂R/∂λ (central difference inside the formulation) against a wider difference
    h = 1e-4
    dfd = (qp.residual(z, lam + h) - qp.residual(z, lam - h)) / (2 * h)
    assert np.abs(dR - dfd).max() <= 1e-6 * max(np.abs(dR).max(), 1.0)


def test_two_dimensional_aft_equals_direct_sums():
    """The torus field (results.torus_field, ifft2) and the phase condition against direct
    trigonometric sums Re Σ X e^{i(k₁θ₁ + k₂θ₂)} at random angles (round-off: 1e-12)."""
    from windmill_fe.results.torus import torus_field
    rng = np.random.default_rng(1)
    pairs = np.array([(0, 0), (1, 0), (2, 0), (-2, 1), (0, 1), (3, 1), (-1, 2), (1, 2)])
    X = rng.normal(size=(3, len(pairs))) + 1j * rng.normal(size=(3, len(pairs)))
    X[:, 0] = X[:, 0].real
    n1, n2 = 8, 6
    q = torus_field(pairs, X, n1, n2)
    th1 = 2 * np.pi * np.arange(n1) / n1
    th2 = 2 * np.pi * np.arange(n2) / n2
    E = np.exp(1j * (pairs[:, 0, None, None] * th1[:, None] + pairs[:, 1, None, None] * th2))
    direct = np.einsum("dp,pij->dij", X, E).real
    assert np.abs(q - direct).max() <= 1e-12 * np.abs(direct).max()
    with pytest.raises(ValueError, match="too coarse"):
        torus_field(pairs, X, 6, 6)


def test_residual_is_zero_on_the_periodic_orbit_for_any_omega2():
    """The embedded periodic orbit (no k₂ ≠ 0 lines) solves the torus balance for every ω₂
    (to the HBM's tolerance): the degeneracy the amplitude-pinned start avoids — and a fixed-λ
    solve from it is refused with a ConvergenceError, not returned."""
    hbm = _periodic_hbm(0.12)
    sol = hbm.solve(0.12, stability=False)
    qp = QuasiPeriodicBalance(hbm, 3, 2)
    for w2 in (3.0, 8.2):
        z = qp.embed(hbm.pack(sol.harmonics), 0.12, w2)
        assert np.abs(qp.residual(z, 0.12)).max() <= 1e-9
    with pytest.raises(ConvergenceError, match="periodic orbit"):
        qp.solve(0.12, z)


def test_a_torus_that_does_not_converge_raises():
    """Newton from a state with no torus nearby (μ = 0.05, below the bifurcation: the stable
    periodic orbit is the only nearby solution) within 3 iterations: ConvergenceError naming
    where, never a returned torus."""
    qp, z = _qp_and_state(2)
    with pytest.raises(ConvergenceError, match="rub.mu = 0.05"):
        qp.solve(0.05, z, max_iter=3)


def test_index_sets():
    """'box': k₂ = 0 with 0 ≤ k₁ ≤ H₁, then |k₁| ≤ H₁ for 1 ≤ k₂ ≤ H₂; 'diamond' also
    |k₁| + k₂ ≤ H₁; (0, 0) first, no pair twice, a half plane (no pair and its negative)."""
    hbm = _periodic_hbm()
    box = QuasiPeriodicBalance(hbm, 3, 2).pairs
    diamond = QuasiPeriodicBalance(hbm, 3, 2, index_set="diamond").pairs
    assert len(box) == 4 + 2 * 7 and len(diamond) == 4 + 5 + 3
    for pairs in (box, diamond):
        assert tuple(pairs[0]) == (0, 0)
        keys = {tuple(p) for p in pairs}
        assert len(keys) == len(pairs)
        assert not any((-a, -b) in keys for a, b in keys if (a, b) != (0, 0))
    assert np.all(np.abs(diamond[:, 0]) + diamond[:, 1] <= 3)


def test_bad_arguments_are_refused():
    hbm = _periodic_hbm()
    with pytest.raises(ValueError, match="index_set"):
        QuasiPeriodicBalance(hbm, 3, 2, index_set="circle")
    with pytest.raises(ValueError, match="alias"):
        QuasiPeriodicBalance(hbm, 3, 2, n_grid=(4, 4))
    with pytest.raises(ValueError, match=">= 1"):
        QuasiPeriodicBalance(hbm, 3, 0)


# ----------------------------------------------------------------------------- results

def test_torus_results_round_trip_and_plot(tmp_path, neimark_sacker):
    hbm, sol, ev = neimark_sacker
    qp, start = quasi_periodic_from_neimark_sacker(hbm, sol, harmonics=2, torus_harmonics=3)
    branch = continue_torus(qp, start, 0.1245, ds=0.05)
    assert branch.status == "complete" and branch.parameters[-1] == 0.1245
    for res in (start, branch):
        path = res.save(tmp_path / f"{type(res).__name__}.npz")
        back = Result.load(path)
        assert type(back) is type(res) and back == res
    assert isinstance(branch.torus(1), TorusSolution) and isinstance(branch, TorusBranch)
    # envelope: min ≤ periodic amplitude-ish ≤ max; spectrum's strongest line is Ω
    lo, hi = start.envelope("rotor")
    assert lo < hi and hi == pytest.approx(start.amplitude("rotor"))
    f, a = start.spectrum("rotor")
    assert f[0] == pytest.approx(SPEED) and np.all(np.diff(a) <= 0)
    # the Poincaré section θ₁ = 0 is the torus field's first row
    assert np.allclose(start.poincare(16), start.sample(8, 16)[:, 0, :], atol=1e-12)
    for kind in ("poincare", "spectrum"):
        assert start.plot(kind).axes
    assert branch.plot().axes


@pytest.mark.slow
def test_torus_continued_in_speed_matches_long_time_integration(neimark_sacker):
    """A torus of the μ family (μ = 0.126) taken over by a speed formulation (same index set
    and anchor) and continued in Ω from 1.2 to 1.22 rad/s: every point below tolerance, and the
    last one's ω₂ and largest amplitude equal those of a 2000-revolution time integration at
    Ω = 1.22 (the same reference as above) to 1e-4 and 1e-3 (measured: 7.8e-6 and 1.8e-5).
    (Marching from the torus's own state is no sharper test: a quasi-periodic trajectory's
    phase along θ₂ is neutral, so a relative ω₂ error of 1e-5 — the integrator's own at 512
    steps — already drifts it off the synthesized torus by ~1e-3 in ten revolutions.)"""
    hbm, sol, ev = neimark_sacker
    qp, start = quasi_periodic_from_neimark_sacker(hbm, sol, **TORUS)
    mu = 0.126
    t_mu = continue_torus(qp, start, mu)
    assert t_mu.status == "complete", t_mu.message
    problem = jeffcott_problem(speed=SPEED, mu=mu)
    qs = QuasiPeriodicBalance(HarmonicBalance(problem, 3), TORUS["harmonics"],
                              TORUS["torus_harmonics"], n_grid=TORUS["n_grid"])
    qs.set_anchor(*qp.anchor)
    t0 = qs.solve(SPEED, qs.pack(t_mu.torus(len(t_mu) - 1)))
    branch = continue_torus(qs, t0, 1.22, direction=1)
    assert branch.status == "complete", branch.message
    assert branch.parameter_name == "speed" and branch.parameters[-1] == 1.22
    assert np.array_equal(branch.speeds, branch.parameters)
    for i in range(len(branch)):
        assert qs.residual_norm(qs.pack(branch.torus(i)), branch.parameters[i]) <= qs.tol
    torus = branch.torus(len(branch) - 1)
    (line1, line2), r_max, _ = _time_reference(mu, speed=1.22)
    assert line1 == pytest.approx(1.22, rel=1e-8)
    assert torus.spectrum("rotor")[0][1] == pytest.approx(line2, rel=1e-4)
    assert torus.omega2 == pytest.approx(abs(line2 - 1.22), rel=1e-4)
    assert torus.amplitude("rotor") == pytest.approx(r_max, rel=1e-3)
