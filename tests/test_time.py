"""Time marching (windmill_fe.solvers.time): adaptive SciPy integrators and fixed-step
Newmark / generalized-α on the seed's 4-DOF Jeffcott rotor/stator (2.12–2.15, Table 4.1)
and on the rig FE model, constant speed and run-up / run-down.

Reference solutions:
* the closed-form steady unbalance response of the linear Jeffcott rotor,
  R = m e Ω² e^{iπ/2} / (k − Ω² m + iΩc);
* the algebraic full annular rub (isotropic, concentric, linear contact law, c_c = 0):
  the synchronous circular orbit with constant penetration δ solves
  e^{iψ}[(h + δ) + (H_r + H_s)(1 + iμ) k_c δ] = H_r m e Ω² e^{iπ/2},
  H_r = 1/(k_r − Ω² m_r + iΩc_r), H_s = 1/(k_s − Ω² m_s + iΩc_s) (seed 2.16, 2.21–2.24 with
  friction), a 1-D root in δ per speed — independent of every solver in the package;
* a tight Radau solution (rtol 1e-9) for the convergence orders.
Each tolerance says where it comes from.
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from windmill_fe import ConvergenceError, load_model
from windmill_fe.system.assembly import DofMap, LinearSystem, assemble
from windmill_fe.model import Model, Node, Spool, Unbalance
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.system.reduction import craig_bampton, modal_truncation
from windmill_fe.results import load_result
from windmill_fe.solvers.time import TimeHistory, integrate, sweep
from windmill_fe_elements.bearing import Bearing
from windmill_fe_elements.point_mass import PointMass
from windmill_fe_elements.ring_contact import RingContact
from windmill_fe_elements.suspension import StatorSuspension

RNG = np.random.default_rng(1618)
ZR, ZS, GK, GC, MU, H = 0.05, 0.07, 2.0, 20.0, 0.1, 2.0  # Table 4.1
CS = 2 * ZS * np.sqrt(GK)


def jeffcott(gm=0.5, h=H, mu=MU, law="linear", speed=1.0, **ring):
    """Seed 4-DOF rotor (node 1) and stator (node 2): m_r = k_r = 1, c_r = 2ζ_r, m_s = γ_m,
    k_s = γ_k, c_s = 2ζ_s ω_s (ω_s² = γ_k), ring contact k_c = γ_c, μ, gap h; unbalance
    m e = 1 at 90°."""
    nodes = {1: Node(1, (0.0, 0.0, 0.0)), 2: Node(2, (0.0, 0.0, 0.0))}
    els = [PointMass({"node": 1, "mass": 1.0, "dofs": ["uy", "uz"]}, name="rotor_mass"),
           Bearing({"nodes": [1], "k": 1.0, "c": 2 * ZR}, name="shaft"),
           StatorSuspension({"node": 2, "directions": ["uy", "uz"], "kx": 0.0, "ky": GK,
                             "kz": GK, "cx": 0.0, "cy": CS, "cz": CS, "kyz": 0.0, "mass": gm},
                            name="stator")]
    rp = dict(rotor_node=1, stator_node=2, clearance=h, law=law, k_c=GC, mu=mu)
    rp.update(ring)
    els.append(RingContact(rp, name="rub", spool="shaft"))
    model = Model(name="jeffcott", nodes=nodes, elements=els,
                  spools={"shaft": Spool("shaft", 1.0)},
                  unbalances=[Unbalance(1, "shaft", 1.0, np.pi / 2)], reference_speed=1.0)
    return NonlinearProblem(assemble(model), speed=speed)


def H_r(w):
    return 1.0 / (1.0 - w * w + 2j * ZR * w)


def H_s(w, gm):
    return 1.0 / (GK - gm * w * w + 1j * w * CS)


def rub_residual(w, d, gm):
    return abs((H + d) + (H_r(w) + H_s(w, gm)) * (1 + 1j * MU) * GC * d) - abs(H_r(w)) * w * w


def rub_depths(w, gm, dmax=30.0, n=30001):
    """Penetrations δ > 0 of every full-annular-rub solution at speed w."""
    d = np.linspace(1e-12, dmax, n)
    g = rub_residual(w, d, gm)
    i = np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))
    return [brentq(lambda x: rub_residual(w, x, gm), d[k], d[k + 1], xtol=1e-15) for k in i]


def rub_state(w, d, gm):
    """(R_r, R_s) complex amplitudes of the full annular rub with penetration d."""
    lhs = (H + d) + (H_r(w) + H_s(w, gm)) * (1 + 1j * MU) * GC * d
    e = H_r(w) * w * w * 1j / lhs
    F = (1 + 1j * MU) * GC * d * e
    Rs = H_s(w, gm) * F
    return Rs + (H + d) * e, Rs


def rub_x0(problem, w, gm):
    """Physical state [q; v] at φ = 0 on the upper full-annular-rub branch."""
    Rr, Rs = rub_state(w, rub_depths(w, gm)[-1], gm)
    s, n = problem.system, problem.n
    x = np.zeros(2 * n)
    for node, R in ((1, Rr), (2, Rs)):
        iy, iz = s.index(node, "uy"), s.index(node, "uz")
        x[[iy, iz]] = R.real, R.imag
        x[[n + iy, n + iz]] = (1j * w * R).real, (1j * w * R).imag
    return x


# ------------------------------------------------------------------------------ linear

@pytest.mark.parametrize("method", ["Radau", "BDF", "LSODA", "RK45", "DOP853"])
def test_linear_jeffcott_converges_to_closed_form_steady_state(method):
    """No contact (gap 1000): from rest, 40 revolutions at Ω = 0.7 (the transient decays as
    e^{−ζ_r t}, e^{−18} here). Error of the orbit over the last revolution, normalised by
    the requested tolerance atol + rtol |R| (SciPy's own test measure): below 50, because
    solve_ivp controls the local error per step, and a damped forced oscillator accumulates
    local errors over its memory 1/(ζ_r ω_r) = 20 s, i.e. over ≲ 50 steps of the sizes these
    methods take (measured: Radau 0.25, BDF 2.2, LSODA 1.2, RK45 0.8, DOP853 20)."""
    w = 0.7
    p = jeffcott(h=1000.0, speed=w)
    th = integrate(p, n_revolutions=40, method=method)
    R = w * w * 1j * H_r(w)
    last = th.t >= th.t[-1] - 2 * np.pi / w
    err = np.abs(th.complex("node1")[last] - R * np.exp(1j * th.phi[last])).max()
    assert err / (th.atol + th.rtol * abs(R)) < 50
    assert th.success and th.method == method
    assert abs(th.amplitude("node1") / abs(R) - 1) < 50 * th.rtol


def linear_orbit_start(w):
    """(problem, R, x0): the linear Jeffcott (gap 1000: no contact) at Ω = w, the closed-form
    rotor orbit amplitude R and the state [q; v] on that orbit at t = 0."""
    p = jeffcott(h=1000.0, speed=w)
    R = w * w * 1j * H_r(w)
    s, n = p.system, p.n
    x0 = np.zeros(2 * n)
    iy, iz = s.index(1, "uy"), s.index(1, "uz")
    x0[[iy, iz]] = R.real, R.imag
    x0[[n + iy, n + iz]] = (1j * w * R).real, (1j * w * R).imag
    return p, R, x0


@pytest.mark.parametrize("method", ["Radau", "DOP853"])
def test_adaptive_error_falls_with_the_tolerance(method):
    """Started on the closed-form orbit, 3 revolutions: tightening rtol, atol by 1e4 lowers
    the error by more than 100 (the error is controlled, not lucky)."""
    w = 0.7
    p, R, x0 = linear_orbit_start(w)
    errs = []
    for rtol, atol in ((1e-4, 1e-6), (1e-8, 1e-10)):
        th = integrate(p, n_revolutions=3, x0=x0, method=method, rtol=rtol, atol=atol)
        errs.append(np.abs(th.complex("node1") - R * np.exp(1j * th.phi)).max())
    assert errs[1] < errs[0] / 100


@pytest.mark.parametrize("method", ["newmark", "generalized_alpha"])
def test_fixed_step_linear_steady_state_second_order(method):
    """Linear Jeffcott started on the closed-form orbit, 10 revolutions: the error against the
    closed form (the discrete steady state's O(h²) offset plus the decaying O(h²) transient it
    starts) falls 4× per halving of the step (order 2)."""
    w = 0.7
    p, R, x0 = linear_orbit_start(w)
    errs = []
    for spr in (32, 64, 128):
        th = integrate(p, n_revolutions=10, x0=x0, method=method, steps_per_rev=spr)
        last = th.t >= th.t[-1] - 2 * np.pi / w
        errs.append(np.abs(th.complex("node1")[last] - R * np.exp(1j * th.phi[last])).max())
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(order, 2.0, atol=0.1)


def test_newmark_conserves_energy_of_undamped_linear_system():
    """Average acceleration on M q'' + Ω G q' + K q = 0 (random SPD M, K; skew G, which does no
    work): E = ½ vᵀMv + ½ qᵀKq is conserved to round-off (the scheme is the trapezoidal rule,
    which for a linear system is the implicit midpoint rule and conserves quadratic
    invariants). 1e-12 relative over 2000 steps: ~2000 · 1e-16 · κ(S) with κ ≲ 1e3."""
    n = 6
    A = RNG.normal(size=(n, n))
    K = A @ A.T + n * np.eye(n)
    B = RNG.normal(size=(n, n))
    M = B @ B.T / n + np.eye(n)
    Gm = RNG.normal(size=(n, n))
    G = Gm - Gm.T
    import scipy.sparse as sp
    keys = np.array([(i // 2 + 1) * 8 + 1 + i % 2 for i in range(n)], np.int64)
    s = LinearSystem(DofMap(keys), sp.csr_matrix(M), sp.csr_matrix((n, n)), sp.csr_matrix(K),
                     {"shaft": sp.csr_matrix(G)}, {"shaft": 1.0})
    p = NonlinearProblem(s, elements=[], speed=1.5)
    x0 = RNG.normal(size=2 * n)
    h = 0.05
    t_eval = h * np.arange(2001)
    th = integrate(p, (0.0, t_eval[-1]), x0, method="newmark", dt=h, t_eval=t_eval,
                   store_velocity=True)
    q, v = th.q, th.v
    E = 0.5 * np.einsum("it,ij,jt->t", v, M, v) + 0.5 * np.einsum("it,ij,jt->t", q, K, q)
    assert np.abs(E / E[0] - 1).max() < 1e-12
    # and generalized-α (ρ∞ < 1) dissipates it
    th2 = integrate(p, (0.0, t_eval[-1]), x0, method="generalized_alpha", rho_inf=0.5, dt=h,
                    t_eval=t_eval, store_velocity=True)
    E2 = 0.5 * np.einsum("it,ij,jt->t", th2.v, M, th2.v) + \
        0.5 * np.einsum("it,ij,jt->t", th2.q, K, th2.q)
    assert E2[-1] < 0.99 * E2[0]


def test_run_up_tracks_steady_state_away_from_resonance():
    """Linear Jeffcott, run-up Ω̇ = 0.001 from Ω = 0.2 (Table 4.1's rate) to 0.7. Per
    revolution, the envelope is compared with the quasi-static amplitude |H(Ω)| m e Ω² at the
    revolution's end (the amplitude grows within a revolution). The slow-sweep correction of
    a linear system to first order in Ω̇ is y = [H(Ω) − (iΩ̇/2) H''(Ω)] F − iΩ̇ H'(Ω) F'/Ω̇..., i.e.
    relative |Ω̇ (H''/(2H) + 2H'/(ΩH))|; the measured error must lie below it (plus 10 rtol
    for the integration). Measured: 0.27–0.54 % against the bound 0.64–1.4 %."""
    a = 0.001
    p = jeffcott(h=1000.0)
    th = sweep(p, 0.2, 0.7, a, method="LSODA")
    s, amp = th.envelope("node1")
    w_end = 0.2 + a * (th.env_time + 2 * np.pi / s)
    sel = (s > 0.3) & (s < 0.65)
    err = np.abs(amp / (w_end ** 2 * np.abs(H_r(w_end))) - 1)[sel]
    dw = 1e-4
    Hp = (H_r(s + dw) - H_r(s - dw)) / (2 * dw)
    Hpp = (H_r(s + dw) - 2 * H_r(s) + H_r(s - dw)) / dw ** 2
    bound = (a * np.abs(Hpp / (2 * H_r(s)) + 2 * Hp / (s * H_r(s))))[sel]
    assert sel.sum() > 15
    assert np.all(err < bound + 10 * th.rtol)
    np.testing.assert_allclose(th.omega, 0.2 + a * th.t, rtol=1e-14)
    assert np.all(np.diff(s) > 0)


# ------------------------------------------------------------------------------ contact

def test_fixed_step_order_two_on_contact_case():
    """4-DOF with ring contact (smooth_linear law, ε = 0.05 — C^∞, so the asymptotic rate
    shows), Ω = 1.2, from the linear steady state, which is 1.15 deep in contact: the state
    after 2 revolutions against Radau at rtol 1e-8. Newmark and generalized-α (ρ∞ = 0.8)
    converge at order 2 (fitted log2 error ratios 1.97–2.06 over 128…512 steps/rev; 64 is
    pre-asymptotic). The reference is checked against DOP853 at rtol 1e-10: its error is
    < 1 % of the smallest fixed-step error."""
    p = jeffcott(law="smooth_linear", epsilon=0.05, speed=1.2)
    ref = integrate(p, n_revolutions=2, x0="linear", method="Radau", rtol=1e-8, atol=1e-10)
    chk = integrate(p, n_revolutions=2, x0="linear", method="DOP853", rtol=1e-10, atol=1e-12)
    scale = np.abs(ref.q[:, -1]).max()
    ref_err = np.abs(chk.q[:, -1] - ref.q[:, -1]).max() / scale
    for method in ("newmark", "generalized_alpha"):
        errs = []
        for spr in (128, 256, 512):
            th = integrate(p, n_revolutions=2, x0="linear", method=method, steps_per_rev=spr,
                           rtol=1e-8, atol=1e-10)
            errs.append(np.abs(th.q[:, -1] - ref.q[:, -1]).max() / scale)
        order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        np.testing.assert_allclose(order, 2.0, atol=0.15, err_msg=f"{method}: {errs}")
        assert ref_err < 0.01 * errs[-1]


def test_radau_newmark_alpha_agree_on_contact_orbit():
    """Full annular rub (Table 4.1, γ_m = 0.5, Ω = 1.2; stable: it is where the transient of a
    long run settles): started on the algebraic orbit, every method stays on it for 3
    revolutions. Bounds: Radau at rtol 1e-4 — 50 rtol (the linear test's measure);
    Newmark / generalized-α at 384 steps/rev — 1e-3, 2.4× the accumulated phase error
    (Ωh)²/12 · 2π · 3 = 4.2e-4 of a second-order scheme (the amplitude error is smaller)."""
    w = 1.2
    p = jeffcott(speed=w)
    x0 = rub_x0(p, w, 0.5)
    Rr, Rs = rub_state(w, rub_depths(w, 0.5)[-1], 0.5)
    runs = {m: integrate(p, n_revolutions=3, x0=x0, method=m, steps_per_rev=384)
            for m in ("Radau", "newmark", "generalized_alpha")}
    for m, th in runs.items():
        exact = Rr * np.exp(1j * th.phi)
        err = np.abs(th.complex("node1") - exact).max() / abs(Rr)
        assert err < (50 * th.rtol if m == "Radau" else 1e-3), (m, err)
        np.testing.assert_allclose(th.env_amplitude[1], abs(Rs), rtol=1e-3)
    ra = runs["Radau"].complex("node1")
    for m in ("newmark", "generalized_alpha"):
        assert np.abs(runs[m].complex("node1") - ra).max() / abs(Rr) < 1e-3


@pytest.mark.parametrize("method", ["Radau", "LSODA", "generalized_alpha"])
def test_massless_stator_case_a(method):
    """γ_m = 0 (seed case A): the stator DOFs are massless and damped — first-order DOFs.
    The adaptive methods integrate x = [q; v_rotor] with the stator velocity from its own
    equation; generalized-α needs nothing special. On the algebraic full annular rub at
    Ω = 1.2 the orbit stays put (bounds as in the γ_m = 0.5 test), and the modal reduction
    (2 rotor modes + the 2 massless contact DOFs, Guyan first) gives the same orbit."""
    w = 1.2
    p = jeffcott(gm=0.0, speed=w)
    x0 = rub_x0(p, w, 0.0)
    Rr, Rs = rub_state(w, rub_depths(w, 0.0)[-1], 0.0)
    th = integrate(p, n_revolutions=2, x0=x0, method=method, steps_per_rev=384)
    tol = 50 * th.rtol if method != "generalized_alpha" else 1e-3
    assert np.abs(th.complex("node1") - Rr * np.exp(1j * th.phi)).max() / abs(Rr) < tol
    assert np.abs(th.complex("node2") - Rs * np.exp(1j * th.phi)).max() / abs(Rs) < tol
    r = modal_truncation(p.system, 2, p.nl_index)
    assert r.massless.size == 2
    thr = integrate(p, n_revolutions=2, x0=x0, method=method, steps_per_rev=384, reduced=r)
    # all modes kept: the same equations, so the same result to the integrator's noise
    assert np.abs(thr.q - th.q).max() / np.abs(th.q).max() < 10 * th.rtol
    assert thr.reduction.startswith("modal (2 modes + 2 massless")


def test_run_down_jumps_up_at_the_fold_and_run_up_lags_it():
    """Table 4.1 with γ_m = 0 (the acceptance case): the full-annular-rub branch overhangs
    between Ω ≈ 1.407 (where it meets the out-of-contact solution, amplitude = h) and its
    fold at Ω_f ≈ 1.579 (algebraic solution above). At Ω̇ = 0.001:
    * the run-down (from the out-of-contact state at 1.6) jumps up within 2 % of 1.407;
    * the run-up (from the contact branch at 1.45) follows it and jumps down *after* the fold,
      by the slow-passage delay of a saddle-node, ΔΩ ∝ Ω̇^{2/3} (measured 0.058 at Ω̇ = 1e-3,
      0.037 / 0.024 / 0.016 at ½, ¼, ⅛ of it: ratios 0.64, 0.65, 0.67 per halving vs
      2^{-2/3} = 0.63) — 3.7 % above the fold, a physical lag, not an integration error; the
      test bounds it by 5 %, and checks that the branch is followed below 1.5 within the
      quasi-static lag Ω̇ τ |d ln A/dΩ| (τ = 1/(ζ_r ω_r) = 20 s, the rotor's memory), i.e.
      ≈ 2 % (measured 0.3–1.4 %)."""
    gm = 0.0
    grid = np.arange(1.55, 1.60, 0.0005)
    n_roots = np.array([len(rub_depths(w, gm)) for w in grid])
    fold = grid[np.flatnonzero(n_roots == 0)[0]]
    graze = brentq(lambda w: w * w * abs(H_r(w)) - H, 1.3, 1.5)
    assert 1.57 < fold < 1.59 and abs(graze - 1.407) < 1e-3
    p = jeffcott(gm=gm)
    down = sweep(p, 1.6, 1.3, 0.001, method="LSODA")
    jd = down.jump_speeds("node1")
    assert jd.size == 1 and abs(jd[0] / graze - 1) < 0.02
    up = sweep(p, 1.45, 1.7, 0.001, x0=rub_x0(p, 1.45, gm), method="LSODA")
    ju = up.jump_speeds("node1")
    assert ju.size == 1 and fold < ju[0] < 1.05 * fold
    s, a = up.envelope("node1")
    sel = s < 1.5
    amp = lambda w: abs(rub_state(w, rub_depths(w, gm)[-1], gm)[0])  # noqa: E731
    exact = np.array([amp(w) for w in s[sel]])
    dlnA = np.array([(np.log(amp(w + 1e-4)) - np.log(amp(w - 1e-4))) / 2e-4 for w in s[sel]])
    lag = 0.001 * (1 / (ZR * 1.0)) * np.abs(dlnA)
    assert np.all(np.abs(a[sel] / exact - 1) < lag + 1e-3)


def hand_written_case_a_run_up(x0, w0, w1, rate):
    """Seed 2.12–2.13 for case A written out by hand (complex r = uy + i uz, scipy only, no
    package code): rotor r'' + c_r r' + r = −f_c + m e (Ω² − iΩ̇) e^{iφ} e^{iπ/2} (the unbalance
    of φ = ∫Ω dt), massless stator c_s r_s' + k_s r_s = f_c (first order), linear contact with
    friction on the stator, f_c = (1 + iμ) k_c ⟨|r_r − r_s| − h⟩ (r_r − r_s)/|r_r − r_s|.
    Returns (revolution mean speeds, per-revolution max |r_r|)."""
    from scipy.integrate import solve_ivp

    def rhs(t, x):
        rr, vr, rs = x[0] + 1j * x[1], x[2] + 1j * x[3], x[4] + 1j * x[5]
        w, phi = w0 + rate * t, w0 * t + 0.5 * rate * t * t
        d = rr - rs
        fc = (1 + 1j * MU) * GC * max(abs(d) - H, 0.0) * d / abs(d)
        acc = -2 * ZR * vr - rr - fc + (w * w - 1j * rate) * 1j * np.exp(1j * phi)
        vs = (fc - GK * rs) / CS
        return [vr.real, vr.imag, acc.real, acc.imag, vs.real, vs.imag]

    t_end = (w1 - w0) / rate
    t = np.linspace(0.0, t_end, int(t_end / 0.01) + 1)
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="LSODA", rtol=1e-9, atol=1e-10,
                    max_step=0.05, t_eval=t)
    assert sol.success
    rev = np.floor((w0 * t + 0.5 * rate * t * t) / (2 * np.pi)).astype(int)
    r, w = np.hypot(sol.y[0], sol.y[1]), w0 + rate * t
    n = rev.max()  # complete revolutions only
    return (np.array([w[rev == k].mean() for k in range(n)]),
            np.array([r[rev == k].max() for k in range(n)]))


def test_run_up_lag_past_the_fold_is_in_the_equations_not_in_the_package():
    """The +3.6 % run-up jump of case A at Ω̇ = 0.001 (previous test, and the issue's 2 %
    criterion it misses) reproduced without any package code: the hand-written equations above
    give the same per-revolution envelope on the same output samples (1e-4 relative: both
    integrators at rtol 1e-9, the post-jump transient amplifying their difference) and the
    same jump speed (within 0.01, about one revolution's change of Ω: the package smooths
    over 3 revolutions, the hand check takes the steepest single-revolution drop). Both jumps
    lie 3–5 % above the algebraic fold (measured +3.6 % and +3.5 %)."""
    gm, w0, w1, rate = 0.0, 1.5, 1.7, 0.001
    grid = np.arange(1.575, 1.582, 1e-5)
    fold = grid[np.flatnonzero([len(rub_depths(w, gm, dmax=8.0, n=8001)) == 0
                                for w in grid])[0]]
    p = jeffcott(gm=gm)
    x0 = rub_x0(p, w0, gm)
    idx = [p.system.index(nd, d) for nd in (1, 2) for d in ("uy", "uz")]
    n = p.n
    x_hand = [x0[idx[0]], x0[idx[1]], x0[n + idx[0]], x0[n + idx[1]], x0[idx[2]], x0[idx[3]]]
    s_hand, a_hand = hand_written_case_a_run_up(x_hand, w0, w1, rate)
    t_end = (w1 - w0) / rate
    up = sweep(p, w0, w1, rate, x0=x0, method="LSODA", rtol=1e-9,
               t_eval=np.linspace(0.0, t_end, int(t_end / 0.01) + 1))  # the hand run's samples
    s, a = up.envelope("node1")
    assert s.size == s_hand.size and np.abs(s - s_hand).max() < 1e-5  # revolution means
    assert np.abs(a / a_hand - 1).max() < 1e-4  # measured 3.5e-5 (3e-6 before the jump)
    k = np.argmax(np.abs(np.diff(np.log(a_hand))))  # steepest drop between two revolutions
    jump_hand = 0.5 * (s_hand[k] + s_hand[k + 1])
    (jump,) = up.jump_speeds("node1")
    assert abs(jump - jump_hand) < 1e-2
    assert 0.03 < jump / fold - 1 < 0.05 and 0.03 < jump_hand / fold - 1 < 0.05


# ------------------------------------------------------------------------------ FE rig

def rig(law="smooth_linear"):
    """rig_setup_A with its ring contact ``rub`` changed through the element (gap 2 mm,
    k_c = 7.6e5 N/m = 20 k_r, μ = 0.1, ``law``)."""
    s = assemble(load_model("rig_setup_A"))
    (c,) = [e for e in s.model.elements if e.name == "rub"]
    c.params.update(rotor_node=19, stator_node=101, clearance=2e-3, law=law, k_c=7.6e5, mu=0.1)
    c.refresh()
    return NonlinearProblem(s, [c], speed=s.model.reference_speed)


def test_modal_reduced_time_marching_converges_to_full_rig_model():
    """Rig set-up A (166 DOFs) with a disc/stator ring contact (gap 2 mm, k_c = 20 k_r), at
    the 1st critical speed, from the linear steady state (3 mm: in contact), 3 revolutions,
    generalized-α at 128 steps/rev for every model (the same time discretization, so the
    difference is the truncation). The error of the disc/stator orbits falls monotonically
    with the number of modes (measured 0.89, 0.11, 1.3e-2, 5.2e-4, 8.9e-6 for 2…32 modes;
    2 modes lack the stator mode). Bound at 32 modes: a tenth of the full model's own
    time-discretization error at this step (its change from 128 to 256 steps/rev, measured
    3.3e-2: contact impacts excite modes this step resolves coarsely): beyond that, more
    modes buy no accuracy. (The static residual flexibility of the
    dropped modes at the contact DOFs is only 7e-8: the remaining error is dynamic.)"""
    p = rig()
    kw = dict(n_revolutions=3, method="generalized_alpha", x0="linear", dofs="outputs")
    full = integrate(p, **kw)
    assert full.env_amplitude[1].max() > 1e-4  # the stator moves: contact
    errs = []
    for n in (2, 4, 8, 16, 32):
        th = integrate(p, reduced=n, **kw)
        errs.append(np.abs(th.q - full.q).max() / np.abs(full.q).max())
    assert np.all(np.diff(errs) < 0), errs
    fine = integrate(p, **{**kw, "steps_per_rev": 256})
    disc = np.abs(fine.q - full.q).max() / np.abs(full.q).max()
    assert errs[-1] < 0.1 * disc, (errs, disc)


def test_craig_bampton_time_marching_beats_modal_with_as_many_coordinates():
    p = rig()
    kw = dict(n_revolutions=3, method="generalized_alpha", x0="linear", dofs="outputs")
    full = integrate(p, **kw)
    cb = integrate(p, reduced=craig_bampton(p.system, 8, p.nl_index), **kw)
    mt = integrate(p, reduced=12, **kw)
    e_cb = np.abs(cb.q - full.q).max() / np.abs(full.q).max()
    e_mt = np.abs(mt.q - full.q).max() / np.abs(full.q).max()
    assert e_cb < e_mt
    assert cb.reduction.startswith("Craig–Bampton (8 modes + 4 boundary")


# ------------------------------------------------------------------------------ API

def test_time_history_round_trip_and_envelope(tmp_path):
    p = jeffcott(speed=1.2)
    th = integrate(p, n_revolutions=4, x0="linear", method="LSODA", store_velocity=True)
    f = th.save(tmp_path / "th.npz")
    back = load_result(f)
    assert isinstance(back, TimeHistory) and back == th
    s, a = th.envelope("node1")
    assert s.shape == (4,) and np.allclose(s, 1.2)
    # the envelope is the max of the sampled radial amplitude per revolution
    sel = (th.phi >= 2 * np.pi * 3 - 1e-9) & (th.phi < 2 * np.pi * 4 - 1e-9)
    assert a[3] == pytest.approx(th.radial("node1")[sel].max(), rel=1e-14)
    assert th.v.shape == th.q.shape
    fig = th.plot()
    assert fig.axes
    assert th.plot(kind="orbit").axes


def test_newton_failure_raises_convergence_error_with_time():
    p = jeffcott(speed=1.2)
    with pytest.raises(ConvergenceError, match=r"t = .* s") as exc:
        integrate(p, n_revolutions=1, x0="linear", method="newmark", max_newton=1,
                  max_cuts=2, newton_tol=1e-12)
    assert "residual" in str(exc.value)


def test_bad_arguments():
    p = jeffcott(speed=1.2)
    with pytest.raises(ValueError, match="method"):
        integrate(p, n_revolutions=1, method="euler")
    with pytest.raises(ValueError, match="t_span or n_revolutions"):
        integrate(p)
    with pytest.raises(ValueError, match="x0"):
        integrate(p, n_revolutions=1, x0=np.zeros(3))


def test_a_diverged_march_is_a_failure_not_nan_states():
    """The seed 4.7.2 model with strong normal and weak tangential contact damping
    (c_c = 0.1, c_t = 1e-4 s/m) blows up within the first revolution under LSODA: SciPy
    reported success while the samples were NaN. The march must say it failed (non-finite
    states, or LSODA's own failure), keep only finite samples, and raise with
    raise_on_failure (no silent wrong answer)."""
    import warnings
    from pathlib import Path
    model = load_model(Path(__file__).resolve().parents[1] / "examples" / "studies"
                       / "seed_4_7_2_model.yaml",
                       overrides=["elements[3].c_c=0.1", "elements[3].c_t=1e-4"])
    prob = NonlinearProblem(assemble(model), speed=9 * 2 * np.pi)
    kw = dict(n_revolutions=2, x0="linear", method="LSODA", atol=1e-9, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        th = integrate(prob, **kw)
        assert not th.success and np.isfinite(th.q).all()
        with pytest.raises(ConvergenceError):
            integrate(prob, raise_on_failure=True, **kw)


@pytest.mark.parametrize("method", ["DOP853", "RK45", "Radau", "BDF", "LSODA"])
def test_adaptive_march_takes_solve_ivps_steps(method):
    """ivp.march_ivp steps SciPy's solver class itself (so that an interrupt keeps the
    samples so far): on a forced Duffing oscillator it must give solve_ivp's samples and
    counters to the last bit (the same solver, options and dense output)."""
    from scipy.integrate import solve_ivp
    from windmill_fe.solvers.ivp import march_ivp

    def f(t, y):
        return np.array([y[1], -0.05 * y[1] - y[0] - 0.5 * y[0] ** 3 + 0.3 * np.cos(1.2 * t)])

    def jac(t, y):
        return np.array([[0.0, 1.0], [-1.0 - 1.5 * y[0] ** 2, -0.05]])
    t_eval = np.linspace(0.0, 60.0, 601)
    opts = dict(rtol=1e-7, atol=1e-9, **({"jac": jac} if method in ("Radau", "BDF", "LSODA")
                                         else {}))
    ref = solve_ivp(f, (0.0, 60.0), [0.1, 0.0], method=method, t_eval=t_eval, **opts)
    t, y, stats = march_ivp(f, 0.0, 60.0, np.array([0.1, 0.0]), method, t_eval, opts)
    assert ref.success and stats["success"]
    assert np.array_equal(t, ref.t) and np.array_equal(y, ref.y)
    assert (stats["nfev"], stats["njev"], stats["nlu"]) == (ref.nfev, ref.njev, ref.nlu)


# ------------------------------------------------------------------------------ plugin integrators

def test_a_non_native_method_name_delegates_to_the_plugin_integrator(monkeypatch):
    """issue 16: integrate(..., method=NAME) with NAME not native calls
    methods.integrator(NAME)(problem, t_span, x0, **every other keyword of integrate) and
    returns its TimeHistory (the contract of the Exudyn backend); sweep goes the same way."""
    import inspect
    from windmill_fe.solvers import methods
    p = jeffcott(speed=1.2)
    calls = []

    def fake(problem, t_span, x0, **kw):  # a plugin that marches with the native 'rk4'
        calls.append((problem, t_span, x0, kw))
        return integrate(problem, t_span, x0, **{**kw, "method": "rk4"})

    monkeypatch.setattr(methods, "integrator", lambda name: {"fake-rk4": fake}[name])
    th = integrate(p, (0.0, 10.0), "linear", method="fake-rk4", samples_per_rev=16,
                   progress=False)
    ref = integrate(p, (0.0, 10.0), "linear", method="rk4", samples_per_rev=16, progress=False)
    (problem, t_span, x0, kw), = calls
    assert problem is p and t_span == (0.0, 10.0) and x0 == "linear"
    every = set(inspect.signature(integrate).parameters) - {"problem", "t_span", "x0"}
    assert set(kw) == every and kw["method"] == "fake-rk4" and kw["samples_per_rev"] == 16
    assert kw["progress"] is False and kw["steps_per_rev"] == 128   # defaults passed on
    assert np.array_equal(th.q, ref.q)   # the same native march: identical samples
    sweep(p, 1.0, 1.1, 0.05, method="fake-rk4", progress=False)
    assert len(calls) == 2 and calls[1][3]["speed_law"] is not None


def test_an_unknown_method_name_lists_the_native_and_the_plugin_names(monkeypatch):
    """An unknown name is a ValueError naming every native method and every plugin
    integrator installed; a plugin returning something else than a TimeHistory is refused."""
    from windmill_fe.solvers import methods
    monkeypatch.setattr(methods, "integrator_names", lambda: ["exudyn-rk44", "exudyn-genalpha"])

    def lookup(name):
        if name == "bad-plugin":
            return lambda problem, t_span, x0, **kw: {"t": [0.0]}
        raise KeyError(name)
    monkeypatch.setattr(methods, "integrator", lookup)
    p = jeffcott(speed=1.2)
    with pytest.raises(ValueError) as err:
        integrate(p, (0.0, 1.0), method="no-such-method", progress=False)
    msg = str(err.value)
    assert "'no-such-method'" in msg
    for name in ("Radau", "LSODA", "DOP853", "newmark", "generalized_alpha", "rk4",
                 "exudyn-rk44", "exudyn-genalpha"):
        assert name in msg
    with pytest.raises(TypeError, match="bad-plugin"):
        integrate(p, (0.0, 1.0), method="bad-plugin", progress=False)


# ------------------------------------------------------------------------------ progress

def test_integrate_reports_through_the_one_progress_reporter(monkeypatch, capsys):
    """Time marching reports through windmill_fe.progress.Progress (log lines when stderr is
    not a terminal) in the format 'windmill: integrate (<method>) <pct>%  t [s] = <t>', at
    most once per 1/1000 of the simulated span however many right-hand sides run."""
    monkeypatch.setenv("WINDMILL_PROGRESS_INTERVAL", "1e-9")   # every value passed on prints
    monkeypatch.delenv("WINDMILL_QUIET", raising=False)
    p = jeffcott(speed=1.2)
    th = integrate(p, n_revolutions=5, x0="linear", method="RK45", progress=True)
    lines = capsys.readouterr().err.strip().split("\n")
    assert th.nfev > 1500                       # far more right-hand sides than reports
    assert 100 < len(lines) <= 1002             # ≤ one per 1/1000 of the span, + the last one
    assert all(ln.startswith("windmill: integrate (RK45) ") and "%  t [s] = " in ln
               for ln in lines)


def test_progress_update_passes_a_value_on_every_thousandth_of_the_span():
    """Progress.update (the hot-loop report): a value is passed on to set() once it has moved
    1/1000 of the span past the last one passed on, towards total, in either direction."""
    from windmill_fe.progress import Progress
    for start, total in ((0.0, 2.0), (5.0, 3.0)):
        bar = Progress("t", total=total, start=start, enabled=True, stream=open("/dev/null", "w"))
        seen = []
        bar.set = lambda value=None, text="": seen.append(value)
        values = np.linspace(start, total, 20001)
        for v in values:
            bar.update(v)
        bar.close()
        # 1000 steps of the span, a few lost to round-off of the 1e-4 grid against the 1e-3 step
        assert 950 <= len(seen) <= 1001 and seen[0] == start
        steps = np.abs(np.diff(seen))
        assert np.all(steps >= 1e-3 * abs(total - start) * (1 - 1e-9))
    off = Progress("t", total=1.0, enabled=False)
    calls = []
    off.set = lambda value=None, text="": calls.append(value)
    for v in np.linspace(0, 1, 100):
        off.update(v)
    assert len(calls) == 1   # off: one comparison per call after the first
