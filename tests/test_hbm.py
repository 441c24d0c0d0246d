"""Harmonic balance (seed 3.9–3.17): against the algebraic forward-whirl equilibrium, analytic vs
finite-difference Jacobians, exact condensation on an FE model, the ½-EO case D (seed 4.5.1,
4.7.3), errors, and the PeriodicFormulation contract."""
import sys

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.integrate import solve_ivp

import windmill_fe as wf
from windmill_fe import ConvergenceError
from windmill_fe.problem.nonlinear import NonlinearProblem, SpoolState
from windmill_fe.solvers.base import Parameter, PeriodicFormulation, PeriodicSolution
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.hbm import HarmonicBalance

from shipped_contact_models import jeffcott_problem, set_rub

RNG = np.random.default_rng(20261213)


def jeffcott(law="linear", gamma_m=None, speed=1.0, **ring):
    """models/jeffcott_4dof.yaml (Table 4.1) with its ring contact ``rub``; ``law`` and
    ``ring`` change the contact's params through the element."""
    return jeffcott_problem(gamma_m, speed, law=law, **ring)


def equilibrium_harmonics(prob, s, n_h):
    """Complex HBM coefficients X (n, n_h) of a forward-whirl state: y + iz = r̂ e^{iθ}, so
    X_y = r̂, X_z = −i r̂ at k = 1."""
    X = np.zeros((prob.n, n_h), complex)
    for node, r in ((1, s.rotor), (2, s.stator)):
        X[prob.system.index(node, "uy"), 1] = r
        X[prob.system.index(node, "uz"), 1] = -1j * r
    return X


# ------------------------------------------------------------------------------ 4-DOF rub

@pytest.mark.parametrize("H,condensed", [(1, True), (10, True), (10, False), (1, False)])
def test_hbm_equals_forward_whirl_equilibrium(H, condensed):
    """HBM (one harmonic, or H = 10; full or condensed) and the algebraic forward-whirl
    equilibrium (2.21–2.24) give the same full-annular-rub state to 1e-8 relative at 12 speeds
    across the contact range 0.85…1.40 (natural continuation from the linear response at the
    first speed) and at both states of the fold pair at Ω = 2.5 (started 1 % off them).
    Tolerance: both are exact solutions of the same equations (a circular full-rub orbit has one
    harmonic and its contact force exactly one harmonic, which the AFT reproduces exactly);
    Newton stops at ‖R‖∞ ≤ 1e-12 with a Jacobian condition number ≲ 1e3, so 1e-8 leaves four
    orders of margin. The higher harmonics vanish (< 1e-10 of the fundamental)."""
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    hb = HarmonicBalance(prob, H, condensed=condensed)
    iy, jy = prob.system.index(1, "uy"), prob.system.index(2, "uy")
    y, n_speeds = None, 0
    for W in np.linspace(0.85, 1.40, 12):
        sol = hb.solve(W, y, stability=False, tol=1e-12)
        y = hb.pack(sol.harmonics)
        (s,) = [s for s in forward_whirl(p, W) if s.in_contact]
        X = sol.harmonics
        assert abs(X[iy, 1] - s.rotor) < 1e-8 * abs(s.rotor)
        assert abs(X[jy, 1] - s.stator) < 1e-8 * abs(s.stator)
        assert sol.amplitude("rotor") == pytest.approx(s.amplitude, rel=1e-8)
        assert np.abs(np.delete(X, 1, axis=1)).max() < 1e-10 * abs(s.rotor)
        assert sol.residual_norm <= 1e-12
        n_speeds += 1
    assert n_speeds >= 10
    for s in forward_whirl(p, 2.5, include_free=False):   # the two states of the fold pair
        y0 = hb.pack(1.01 * equilibrium_harmonics(prob, s, H + 1))
        X = hb.solve(2.5, y0, stability=False, tol=1e-12).harmonics
        assert abs(X[iy, 1] - s.rotor) < 1e-8 * abs(s.rotor)


def test_hbm_through_continuation_matches_the_equilibrium():
    """The formulation driven by the shared pseudo-arclength continuation (protocol check):
    every accepted point is the algebraic equilibrium to 1e-8."""
    from windmill_fe.solvers import continuation
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    hb = HarmonicBalance(prob, 3, tol=1e-12)
    assert isinstance(hb, PeriodicFormulation)
    br = continuation.continue_branch(hb, 0.85, 1.3, stability=False, progress=False)
    assert len(br.parameters) >= 5
    for lam, amp in zip(br.parameters, br.amplitude("rotor")):
        (s,) = [s for s in forward_whirl(p, lam) if s.in_contact]
        assert amp == pytest.approx(s.amplitude, rel=1e-8)


# ------------------------------------------------------------------------------ Jacobians

@pytest.mark.parametrize("condensed", [True, False])
@pytest.mark.parametrize("nu", [1, 2])
def test_jacobian_matches_finite_differences(condensed, nu):
    """Analytic ∂R/∂y (AFT of the element Jacobians, incl. the velocity term through
    contact damping) and ∂R/∂Ω against central differences at a random state with
    intermittent contact (smooth_linear law, contact damping, rotor offset, friction):
    < 1e-6 relative. Reason: step 1e-6 gives truncation ~1e-12·|R'''| and round-off
    ~1e-16/1e-6 = 1e-10 relative; 1e-6 leaves margin for the curvature near contact."""
    prob = jeffcott(law="smooth_linear", c_c=0.3, epsilon=0.05, rotor_offset=0.2)
    hb = HarmonicBalance(prob, 4, nu=nu, condensed=condensed)
    lam = 1.1
    y = hb.initial_guess(lam) + 0.3 * RNG.normal(size=hb.n_unknowns)
    J, dR = hb.jacobian(y, lam)
    J = J.toarray() if sp.issparse(J) else J
    h = 1e-6
    E = np.eye(hb.n_unknowns) * h
    Jfd = np.stack([(hb.residual(y + e, lam) - hb.residual(y - e, lam)) / (2 * h) for e in E],
                   axis=1)
    dfd = (hb.residual(y, lam + h) - hb.residual(y, lam - h)) / (2 * h)
    assert np.abs(J - Jfd).max() < 1e-6 * np.abs(J).max()
    assert np.abs(dR - dfd).max() < 1e-6 * np.abs(dR).max()


def test_aft_operator_equals_the_matrix_form():
    """The FFT/gather assembly of Γ J Γ⁻¹ equals the explicit matrix product Σ_j Γ_aj J(θ_j)
    Γ⁻¹_jb to round-off (1e-13 relative), harmonic set with gaps, ν = 2."""
    prob = jeffcott(law="smooth_linear", c_c=0.3, epsilon=0.05)
    hb = HarmonicBalance(prob, [0, 1, 2, 3, 7], nu=2, n_time=64)
    J = RNG.normal(size=(3, 3, hb.n_time))
    T = hb._harmonic_operator(J)
    ref = np.einsum("at,ijt,tb->ijab", hb._Gf, J, hb._Gi)
    assert np.abs(T - ref).max() < 1e-13 * np.abs(ref).max()


def test_custom_parameter_friction():
    """λ = μ: the same solution as λ = speed at that μ, and ∂R/∂μ (documented central
    difference, step 1e-6) against an independent difference with step 1e-4 (agreement to
    1e-6: the residual is smooth in μ, truncation O(h²))."""
    prob = jeffcott()
    ref = HarmonicBalance(prob, 3).solve(0.95, stability=False, tol=1e-12)
    hb = HarmonicBalance(prob, 3, parameter=Parameter.element("rub", "mu"), speed=0.95)
    sol = hb.solve(0.1, hb.pack(ref.harmonics), stability=False, tol=1e-12)
    assert sol.parameter_name == "rub.mu" and sol.speed == 0.95
    np.testing.assert_allclose(sol.harmonics, ref.harmonics, atol=1e-10)
    y = hb.pack(sol.harmonics)
    _, dR = hb.jacobian(y, 0.1)
    d2 = (hb.residual(y, 0.1 + 1e-4) - hb.residual(y, 0.1 - 1e-4)) / 2e-4
    assert np.abs(d2).max() > 0.1
    assert np.abs(dR - d2).max() < 1e-6 * np.abs(d2).max()
    hb.residual(y, 0.1)
    assert prob.elements[0].mu == 0.1
    s2 = hb.solve(0.2, y, stability=False, tol=1e-12)   # more friction: another state
    assert abs(s2.amplitude("rotor") - sol.amplitude("rotor")) > 1e-3


@pytest.mark.parametrize("key, lam0, lam1", [("mu", 0.05, 0.3), ("clearance", 1.8, 2.3)])
def test_continuation_in_a_contact_parameter_equals_rebuilding_the_element(key, lam0, lam1):
    """λ = μ or the clearance h of ``rub`` through ``Parameter.element`` (params + refresh()):
    at Ω = 0.95 every accepted point equals (i) the algebraic forward-whirl equilibrium of that
    μ / h (seed 2.21–2.24; 1e-8 relative, the corrector's tolerance 1e-12 on a unit-scale
    residual) and (ii) the HBM solution of a problem whose contact is built afresh with that
    value (1e-9 on the harmonics: two converged Newton solutions of the same equations)."""
    from windmill_fe.solvers import continuation
    prob = jeffcott()
    hb = HarmonicBalance(prob, 3, parameter=Parameter.element("rub", key), speed=0.95,
                         tol=1e-12)
    br = continuation.continue_branch(hb, lam0, lam1, stability=False, progress=False,
                                      max_points=40)
    assert br.parameters[0] == pytest.approx(lam0) and br.parameters[-1] == pytest.approx(lam1)
    assert len(br.parameters) >= 4
    amps = br.amplitude("rotor")
    assert np.ptp(amps) > 1e-3 * np.abs(amps).max()      # the parameter does change the state
    seed_key = {"mu": "mu", "clearance": "h"}[key]
    for lam, amp, y in list(zip(br.parameters, amps, br.states))[::2]:
        p = JeffcottParameters.table_4_1(**{seed_key: float(lam)})
        (s,) = [s for s in forward_whirl(p, 0.95) if s.in_contact]
        assert amp == pytest.approx(s.amplitude, rel=1e-8)
        fresh = jeffcott(**{key: float(lam)})
        assert fresh.elements[0].params[key] == float(lam)
        ref = HarmonicBalance(fresh, 3).solve(0.95, y, stability=False, tol=1e-12)
        got = hb.solution(y, float(lam), stability=False)
        np.testing.assert_allclose(got.harmonics, ref.harmonics, rtol=0, atol=1e-9)


# ------------------------------------------------------------------------------ FE model

def rig_with_contact():
    """rig_setup_A (166 DOFs, Timoshenko shaft, disc, stator) with its ring contact disc–stator
    changed to gap 2 mm, stator offset 0.2 mm, smooth law (intermittent rub with higher
    harmonics)."""
    model = wf.load_model("rig_setup_A")
    set_rub(model, rotor_node=19, stator_node=101, clearance=2e-3, law="smooth_linear",
            k_c=7.5e5, mu=0.1, epsilon=2e-5, stator_offset=2e-4)
    return NonlinearProblem(wf.assemble(model), speed=2 * np.pi * 17)


def test_condensed_equals_full_on_an_fe_model():
    """Exact condensation (3.14–3.17): on rig_setup_A + contact (166 DOFs, 4 nonlinear), H = 8,
    15 speeds 15.5…17.25 Hz through the onset of rub (higher harmonics ~1 % of the
    fundamental), the condensed HBM (68 unknowns) and the full one (2822) agree to 1e-10
    relative on every DOF's harmonics, and the expanded condensed solution satisfies the full
    HBM equations (‖R_full‖∞ ≤ 1e-11, scaled). Reason: the condensation is an exact
    elimination; the only differences are Newton's stopping point (‖R‖∞ ≤ 1e-12) and round-off
    amplified by the conditioning of the FE dynamic stiffness (~1e2 here)."""
    prob = rig_with_contact()
    assert prob.n >= 100 and prob.n_nl == 4
    hc = HarmonicBalance(prob, 8, condensed=True)
    hf = HarmonicBalance(prob, 8, condensed=False)
    assert hc.n_unknowns == 68 and hf.n_unknowns == 166 * 17
    yc = yf = None
    worst = worst_r = 0.0
    hi = 0.0
    for f in np.arange(15.5, 17.26, 0.125):
        W = 2 * np.pi * f
        sc = hc.solve(W, yc, stability=False, tol=1e-12)
        sf = hf.solve(W, yf, stability=False, tol=1e-12)
        yc, yf = hc.pack(sc.harmonics), hf.pack(sf.harmonics)
        worst = max(worst, np.abs(sc.harmonics - sf.harmonics).max() /
                    np.abs(sf.harmonics).max())
        worst_r = max(worst_r, np.abs(hf.residual(hf.pack(sc.harmonics), W)).max())
        hi = max(hi, np.abs(sc.harmonics[:, 2:]).max() / np.abs(sc.harmonics[:, 1]).max())
    assert worst < 1e-10
    assert worst_r < 1e-11
    assert hi > 1e-3  # the comparison is not trivial: higher harmonics are present


def test_two_threads_continuing_one_fe_model_at_once_give_the_serial_branches_bit_for_bit():
    """Issue 16: one formulation used by two threads at once (a thread pool of ``multi_start``,
    or two branches of one model) shares no mutable cache. On the rig FE model (162 linear DOFs:
    the banded operator of the linear DOFs, whose band storage and work arrays are written in
    place at every factorization) two continuations over 15.5 → 16 Hz and back, run on
    threads with a 1 µs switch interval, give the states of the same branches run one after
    the other on another formulation — bit for bit (deterministic arithmetic: nothing but the
    interleaving differs). Before, the shared operator mixed the two threads' speeds: other
    points, other point counts."""
    from concurrent.futures import ThreadPoolExecutor
    from windmill_fe.solvers.continuation import continue_branch
    prob = rig_with_contact()
    ranges = [(2 * np.pi * 15.5, 2 * np.pi * 16.0), (2 * np.pi * 16.0, 2 * np.pi * 15.5)]

    def run(form, lams):
        return continue_branch(form, *lams, progress=False, stability=False, max_points=40)
    serial = HarmonicBalance(prob, 8)
    ref = [run(serial, r) for r in ranges]
    shared = HarmonicBalance(prob, 8)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        with ThreadPoolExecutor(2) as pool:
            got = list(pool.map(lambda r: run(shared, r), ranges))
    finally:
        sys.setswitchinterval(interval)
    for a, b in zip(got, ref):
        assert b.status == "complete" and b.n_points > 10
        assert a.states.shape == b.states.shape and np.array_equal(a.states, b.states)
        assert np.array_equal(a.parameters, b.parameters)
    # each thread counted its own evaluations
    assert shared.counters == {"residuals": 0, "jacobians": 0}


# ------------------------------------------------------------------------------ case D

def case_d(law="linear"):
    """Seed case D (4.5.1, Fig. 4.21): stator offset ε_s = 1 e^{iπ/2}, γ_m = 0 (massless
    stator: a first-order DOF; the HBM handles the singular M), other values Table 4.1."""
    return jeffcott(law=law, gamma_m=0.0, speed=2.4, stator_offset=1.0,
                    stator_offset_phase=np.pi / 2)


def flow_case_d(prob, x0, W, t_end, n_out):
    """Exact flow of case D (massless stator: c_s ṙ_s = f_s − k_s r_s) by DOP853, for the
    cross-check of the HBM orbit. State [r_r (2), ṙ_r (2), r_s (2)] in (uy, uz)."""
    el = prob.elements[0]
    p = JeffcottParameters.table_4_1(gamma_m=0.0)
    cs, ks = 2 * p.zeta_s * p.omega_s, p.gamma_k

    def rhs(t, x):
        ph = SpoolState.make(W * t, W, {"shaft": 1.0})
        f = el.force(np.r_[x[0:2], x[4:6]][:, None], np.r_[x[2:4], 0.0, 0.0][:, None], ph)[:, 0]
        fu = W ** 2 * 1j * np.exp(1j * W * t)
        acc = -2 * p.zeta_r * x[2:4] - x[0:2] + f[0:2] + np.array([fu.real, fu.imag])
        return np.r_[x[2:4], acc, (f[2:4] - ks * x[4:6]) / cs]

    t = np.linspace(0, t_end, n_out)
    return solve_ivp(rhs, (0, t_end), x0, method="DOP853", rtol=1e-11, atol=1e-12,
                     t_eval=t).y


def test_case_d_needs_the_half_engine_order():
    """Seed 4.7.3 with case D at Ω = 2.4 (inside the sub-harmonic range 2 < Ω < 3 of Fig. 4.21):

    * HBM with ν = 2 (every ½ EO, 16 components up to 8 EO) finds the period-2 orbit: ½-EO
      content larger than the clearance, amplitude ≈ 2× the clearance, stable by Hill's method;
      the exact flow started on the HBM state stays on the HBM orbit over the period 2T to
      < 1 % of the orbit amplitude (truncation error of 16 components with the kinked
      linear law, which converges algebraically: 2.6e-2 with 4 EO, 2.9e-3 with 8 EO, 1.2e-3
      with 16 EO — measured against a 400-period time integration).
    * HBM *without* the ½-EO terms (ν = 1, H = 8) does not fail: it converges — from the
      linear response and from the integer-EO part of the ½-EO orbit alike — to a *different*
      orbit, the period-1 solution with only grazing contact (amplitude 1.28 vs 3.97), which
      Hill's method finds unstable through a multiplier ≈ −1.32 (exponent at Im λ = ω/2):
      a flip (period-doubling) instability, i.e. the ½-EO orbit is where the motion goes.
    The ½-EO orbit is reached from the period-1 orbit plus a ½-EO perturbation (fixed seed);
    ``PeriodicSolution.q`` holds it for the cross-check against shooting/time integration."""
    prob = case_d()
    W = 2.4
    h1 = HarmonicBalance(prob, 8, nu=1, n_time=256)
    s1 = h1.solve(W, tol=1e-10)
    assert not s1.stable
    crit = s1.exponents[np.argmax(s1.exponents.real)]
    mult = np.exp(crit * 2 * np.pi / W)
    assert crit.real > 0.05 and abs(abs(crit.imag) / W - 0.5) < 1e-2 and mult.real < -1.2
    assert s1.amplitude("rotor") == pytest.approx(1.284, abs=2e-3)

    h2 = HarmonicBalance(prob, 16, nu=2, n_time=256)
    X2 = np.zeros((prob.n, 17), complex)
    X2[:, 0::2] = s1.harmonics[:, :9]               # the period-1 orbit in the ν = 2 basis
    rng = np.random.default_rng(3)
    sol = None
    for _ in range(6):
        Xp = X2.copy()
        Xp[:, 1] += rng.uniform(0.5, 3) * (rng.normal(size=prob.n) + 1j * rng.normal(size=prob.n))
        try:
            sol = h2.solve(W, h2.pack(Xp), tol=1e-10)
            break
        except ConvergenceError:
            continue
    assert sol is not None
    half = np.abs(sol.harmonics[:, 1::2]).max()
    assert half > 2.0 and sol.stable
    assert sol.amplitude("rotor") == pytest.approx(3.967, abs=1e-2)
    assert sol.residual_norm <= 1e-10 and sol.q.shape == (4, 256)
    assert sol.period == pytest.approx(2 * 2 * np.pi / W)
    # the exact flow from the HBM state (uy, uz of rotor; velocities; stator)
    q0 = sol.q[:, 0]
    v0 = (sol.harmonics @ (1j * np.arange(17) * W / 2)).real
    x0 = np.r_[q0[0:2], v0[0:2], q0[2:4]]
    Y = flow_case_d(prob, x0, W, sol.period, 129)
    th = np.linspace(0, 2 * np.pi, 129)
    qh = (sol.harmonics @ np.exp(1j * np.outer(np.arange(17), th))).real
    err = np.abs(np.vstack([Y[0:2], Y[4:6]]) - qh).max() / np.abs(qh).max()
    assert err < 1e-2


# ------------------------------------------------------------------------------ contract

def test_never_returns_an_unconverged_point():
    """From the linear response deep in the contact range (Ω = 1.2: the linear orbit 1.6 × the
    gap) Newton stalls at a local minimum of ‖R‖: given that start explicitly, solve() raises
    ConvergenceError with where (the speed) and why (the residual norm), never a
    PeriodicSolution; likewise with too small an iteration budget."""
    hb = HarmonicBalance(jeffcott(), 3)
    with pytest.raises(ConvergenceError) as exc:
        hb.solve(1.2, hb.initial_guess(1.2), stability=False)
    assert "speed = 1.2" in exc.value.where and "‖R‖∞" in exc.value.why
    with pytest.raises(ConvergenceError):
        hb.solve(1.2, hb.initial_guess(1.2), max_iter=2, stability=False)


@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
def test_cold_start_deep_in_contact_by_newton_homotopy(gamma_m):
    """Without a start, solve() falls back on the Newton homotopy from the linear response
    (F(y) − (1 − s) F(y_lin) = 0 followed from s = 0 to 1) where Newton from the linear
    response fails (asserted first): at Ω = 1.2 and 1.3 (Table 4.1, and case A) it returns a
    full-annular-rub state of the algebraic equilibrium (2.21–2.24, exact for H = 1 and the
    linear law) to 1e-9 — the stable in-contact one, the state the linear response leads to."""
    prob = jeffcott(gamma_m=gamma_m)
    hb = HarmonicBalance(prob, 1)
    for W in (1.2, 1.3):
        with pytest.raises(ConvergenceError):
            hb.newton(W, hb.initial_guess(W))
        sol = hb.solve(W)
        eq = [e for e in forward_whirl(JeffcottParameters.from_problem(prob), W)
              if e.in_contact]
        a = sol.amplitude("rotor")
        best = min(eq, key=lambda e: abs(abs(e.rotor) - a))
        assert abs(abs(best.rotor) - a) <= 1e-9 * a
        assert sol.stable and sol.residual_norm <= 1e-10


def test_options_and_validation():
    prob = jeffcott()
    hb = HarmonicBalance(prob, engine_orders=[0, 0.5, 1, 1.5])
    assert hb.nu == 2 and hb.harmonics.tolist() == [0, 1, 2, 3]
    assert hb.n_time >= 4 * 7 and hb.n_unknowns == 4 * 7
    np.testing.assert_allclose(hb.frequencies(2.0), [0, 1, 2, 3])
    with pytest.raises(ValueError, match="not in the retained set"):
        HarmonicBalance(prob, [0, 2, 3])        # the unbalance excites k = 1
    with pytest.raises(ValueError, match="alias"):
        HarmonicBalance(prob, 8, n_time=16)
    with pytest.raises(ValueError, match="nu"):
        HarmonicBalance(prob, 3, nu=0)
    F = np.zeros(prob.n, complex)
    with pytest.raises(ValueError, match="harmonic_forces"):
        HarmonicBalance(prob, 3, harmonic_forces={5: F})


def test_linear_limit_and_solution_round_trip(tmp_path):
    """Out of contact (gap 100) the HBM is the linear unbalance response Z(Ω)⁻¹ F; the
    PeriodicSolution saves and loads exactly."""
    prob = jeffcott(clearance=100.0)
    hb = HarmonicBalance(prob, 3, condensed=False)
    sol = hb.solve(0.9)
    Z = prob.system.dynamic_stiffness(0.9, 0.9).toarray()
    X = np.linalg.solve(Z, prob.system.unbalance_amplitude(0.9))
    np.testing.assert_allclose(sol.harmonics[:, 1], X, rtol=1e-12)
    assert sol.stable and sol.method == "hbm" and sol.iterations <= 1
    path = sol.save(tmp_path / "sol.npz")
    back = PeriodicSolution.load(path)
    assert back == sol


def test_solution_state_at_is_the_closed_form_unbalance_response():
    """PeriodicSolution.state_at(t) on the shipped Jeffcott model below contact (Ω = 0.5:
    |r| = 0.33 < h = 2): rotor r = uy + i uz equals the closed-form unbalance response
    Ω² ε_m / (ω_r² − Ω² + 2iζ_rΩ ω_r) e^{iΩt} (ε_m = 1·e^{iπ/2}, Table 4.1) and ṙ = iΩ r, to
    the HBM tolerance (1e-10 of the amplitude); the same from the samples alone (rFFT path,
    exact for the band-limited orbit), and state_at(0) is the first sample."""
    import dataclasses
    sol = HarmonicBalance(jeffcott_problem(speed=0.5), 3).solve(0.5)
    W, t = 0.5, np.array([0.0, 1.3, 7.0])
    r = W ** 2 * 1j / (1 - W ** 2 + 2j * 0.05 * W) * np.exp(1j * W * t)
    iy, iz = sol.outputs["rotor"]
    samples_only = dataclasses.replace(sol, harmonics=None, frequencies=None)
    for s in (sol, samples_only):
        q, v = s.state_at(t)
        np.testing.assert_allclose(q[iy] + 1j * q[iz], r, rtol=0, atol=1e-10 * abs(r[0]))
        np.testing.assert_allclose(v[iy] + 1j * v[iz], 1j * W * r, rtol=0,
                                   atol=1e-10 * abs(r[0]))
    q0, v0 = sol.state_at(0.0)
    assert q0.shape == (4,) and np.abs(q0 - sol.q[:, 0]).max() < 1e-14


def test_automatic_length_scale_is_the_same_condensed_or_full():
    """Without a declared clearance (bladed_disc_casing with its clearance hook hidden) the length
    scale is the largest linear response amplitude on the nonlinear DOFs at the reference
    speed — the same for the condensed and the full formulation (the condensed one used to
    index its condensed response with physical DOF numbers, fail, and fall back to 1 m:
    a tolerance 760 × looser than the full form's)."""
    prob = NonlinearProblem(wf.assemble(wf.load_model("bladed_disc_casing")), speed=150.0)
    prob.elements[0].clearance = lambda: None   # hide the declared tip gap: the fallback rule
    cond = HarmonicBalance(prob, 3, condensed=True)
    full = HarmonicBalance(prob, 3, condensed=False)
    Y = full._linear_response(150.0)
    assert cond.length_scale == pytest.approx(full.length_scale, rel=1e-12)
    assert full.length_scale == pytest.approx(np.abs(Y[:, prob.nl_index]).max(), rel=1e-12)
    assert 1e-3 < cond.length_scale < 2e-3
