"""Shooting (seed 3.7–3.8) and Floquet multipliers on the seed's 4-DOF Jeffcott rotor/stator.

Analytic references: the linear steady state Q = Z(Ω)⁻¹F, the Floquet multipliers of a linear
system exp(λ_k T) from the eigenvalues of λ²M + λD + K, the period of the van der Pol limit
cycle; and the algebraic full-annular-rub equilibrium (seed 2.21–2.24) for the nonlinear orbit.
The model is the shipped ``jeffcott_4dof`` (Table 4.1) with its ring contact ``rub`` (gap, law and
μ changed through the element where a test needs another variant).
"""
import math
import pickle

import numpy as np
import pytest
import scipy.linalg as sla

from windmill_fe.system.assembly import assemble
from windmill_fe.element import NonlinearElement
from windmill_fe.io import load_model
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.base import Parameter, PeriodicFormulation
from windmill_fe.solvers.shooting import Shooting, StateSpace

ZETA_S = 0.07


def jeffcott_problem(gamma_m=0.5, h=2.0, *, law="smooth_linear", contact=True, speed=1.0,
                     zeta_s_own_mass=False, cs=None, mu=0.1, **ring):
    """The shipped 4-DOF model (Table 4.1) with stator mass γ_m and, optionally, the ring contact
    (γ_c = 20, μ = 0.1, clearance h). ``zeta_s_own_mass``: stator damping c_s = 2 ζ_s √(k_s m_s)
    (ζ_s on the stator's own mass) instead of the shipped hybrid c_s = 2 ζ_s k_s / ω_s."""
    over = [f"elements[2].mass={gamma_m}"]
    if zeta_s_own_mass:
        cs = 2 * ZETA_S * math.sqrt(2.0 * gamma_m)
    if cs is not None:
        over += [f"elements[2].cy={cs}", f"elements[2].cz={cs}"]
    model = load_model("jeffcott_4dof", over)
    if contact:  # the shipped contact `rub` (Table 4.1), its params changed through the element
        rub = next(e for e in model.elements if e.name == "rub")
        rub.params.update(clearance=h, law=law, k_c=20.0, mu=mu, **ring)
        rub.refresh()
    system = assemble(model)
    return NonlinearProblem(system, elements=None if contact else [], speed=speed)


def assert_dlam_matches_central_differences(sh, lam, e, rel):
    """∂R/∂λ of ``sh`` at its initial guess against central differences of R with step e,
    to ``rel`` of its largest entry."""
    y = sh.initial_guess(lam)
    _, _, dR = sh.residual_and_jacobian(y, lam, dlam=True)
    fd = (sh.residual(y, lam + e) - sh.residual(y, lam - e)) / (2 * e)
    np.testing.assert_allclose(dR, fd, atol=rel * np.abs(dR).max())


def linear_steady_state(problem, speed):
    """Closed-form unbalance response Q (n,) with q(t) = Re(Q e^{iΩt})."""
    sysm = problem.system
    M, C, K, G = (A.toarray() for A in sysm.matrices_at(speed))
    Z = K - speed ** 2 * M + 1j * speed * (C + speed * G)
    return np.linalg.solve(Z, sysm.unbalance_amplitude(speed))


def finite_eigenvalues(problem, speed):
    """Finite eigenvalues of λ²M + λD + K (companion pencil; infinite ones of massless DOFs
    dropped)."""
    M, C, K, G = (A.toarray() for A in problem.system.matrices_at(speed))
    D = C + speed * G
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -D]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    w = sla.eig(A, B, right=False)
    return w[np.isfinite(w) & (np.abs(w) < 1e8)]


# ------------------------------------------------------------------ linear: closed forms

@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
@pytest.mark.parametrize("method,kw", [("DOP853", dict(rtol=1e-12)),
                                       ("radau_iia", dict(steps=256))])
def test_linear_jeffcott_equals_closed_form_steady_state(gamma_m, method, kw):
    speed = 1.3
    prob = jeffcott_problem(gamma_m, contact=False, speed=speed)
    sh = Shooting(prob, method=method, **kw)
    assert isinstance(sh, PeriodicFormulation)
    Q = linear_steady_state(prob, speed)
    y0 = sh.initial_guess(speed) * 0.7 + 0.1  # start away from the answer
    sol = sh.solve(speed, y0)
    n = prob.n
    kern = StateSpace(prob, speed)
    x_exact = kern.state(Q.real, (1j * speed * Q).real)
    np.testing.assert_allclose(sh.last_y, x_exact, rtol=0, atol=1e-8 * np.abs(Q).max())
    q_exact = np.real(Q[:, None] * np.exp(1j * speed * sol.t[None, :]))
    np.testing.assert_allclose(sol.q, q_exact, rtol=0, atol=1e-8 * np.abs(Q).max())
    assert sol.residual_norm < 1e-9 and sol.stable
    assert sh.n_state == n + (n - 2 if gamma_m == 0 else n)


@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
def test_floquet_multipliers_of_linear_system_are_exp_lambda_T(gamma_m):
    speed = 0.8
    prob = jeffcott_problem(gamma_m, contact=False, speed=speed)
    sh = Shooting(prob, method="DOP853", rtol=1e-12)
    sh.solve(speed)
    mu = sh.multipliers(sh.last_y, speed)
    lam = finite_eigenvalues(prob, speed)
    expected = np.exp(lam * 2 * np.pi / speed)
    assert len(mu) == len(expected) == sh.n_state
    # match as multisets (nearest neighbour after sorting by modulus and angle)
    for m in expected:
        assert np.min(np.abs(mu - m)) < 1e-8 * max(1.0, abs(m)), (m, mu)


def test_sub_harmonic_period_nu_2():
    """ν = 2: T = 4π/Ω; the synchronous linear response is also 2T-periodic and the
    multipliers are exp(λ 2T)."""
    speed = 1.1
    prob = jeffcott_problem(0.5, contact=False, speed=speed)
    sh = Shooting(prob, nu=2, method="radau_iia", steps=128)
    sol = sh.solve(speed)
    assert sol.period == pytest.approx(4 * np.pi / speed)
    Q = linear_steady_state(prob, speed)
    np.testing.assert_allclose(sol.q, np.real(Q[:, None] * np.exp(1j * speed * sol.t)),
                               atol=1e-8 * np.abs(Q).max())
    lam = finite_eigenvalues(prob, speed)
    for m in np.exp(lam * 4 * np.pi / speed):
        assert np.min(np.abs(sol.multipliers - m)) < 1e-8


def test_radau_steps_are_per_revolution_whatever_nu():
    """The Table 4.1 rub orbit at Ω = 1.2 (T-periodic) shot as a ν = 2 orbit with the default
    Radau IIA steps: 2·128 steps per period of 4π/Ω, i.e. the same steps per revolution as
    ν = 1, so the discrete 2T map is the T map applied twice — the same orbit and multipliers
    equal to the ν = 1 ones squared, to round-off of the Newton solve (1e-9). (With the steps
    counted per period, ν = 2 halved the resolution: multiplier errors of 0.4 % here.)"""
    speed = 1.2
    prob = jeffcott_problem(0.5, 2.0, law="linear", speed=speed)
    one = Shooting(prob, method="radau_iia", segments=4)
    two = Shooting(prob, nu=2, method="radau_iia", segments=8)
    assert two.steps_per_period == 2 * one.steps_per_period == 256
    sol1 = one.solve(speed, one.state_from_solution(_rub_orbit_hbm(prob, speed)))
    sol2 = two.solve(speed, two.state_from_solution(sol1))
    assert sol2.amplitude("rotor") == pytest.approx(sol1.amplitude("rotor"), rel=1e-9)
    mu1 = np.sort_complex(sol1.multipliers ** 2)
    mu2 = np.sort_complex(sol2.multipliers)
    assert np.abs(mu2 - mu1).max() < 1e-9


def _rub_orbit_hbm(prob, speed):
    """The HBM rub orbit (H = 5) at ``speed``, continued from below contact (Ω = 0.8)."""
    from windmill_fe.solvers.continuation import continue_branch
    from windmill_fe.solvers.hbm import HarmonicBalance
    hb = HarmonicBalance(prob, 5)
    br = continue_branch(hb, 0.8, speed, progress=False, stability=False)
    return hb.solution(br.states[-1], br.parameters[-1], stability=False)


# ------------------------------------------------------------------ nonlinear: monodromy

@pytest.mark.parametrize("method,kw", [("radau_iia", dict(steps=128, segments=4)),
                                       ("DOP853", dict(rtol=1e-11, segments=4))])
def test_monodromy_variational_equals_finite_differences(method, kw):
    """In contact (full annular rub, Ω = 1.3, γ_m = 0.5) and off the periodic orbit."""
    speed = 1.3
    prob = jeffcott_problem(0.5, 2.0, speed=speed)
    var = Shooting(prob, method=method, **kw)
    fd = Shooting(prob, method=method, monodromy="fd", **kw)
    rng = np.random.default_rng(3)
    y = var.initial_guess(speed) * 1.05 + 0.05 * rng.normal(size=var.n_unknowns)
    R1, J1, d1 = var.residual_and_jacobian(y, speed, dlam=True)
    R2, J2, d2 = fd.residual_and_jacobian(y, speed, dlam=True)
    np.testing.assert_allclose(R1, R2, atol=1e-12)
    assert np.abs(J1 - J2).max() < 1e-6 * max(1.0, np.abs(J1).max())
    np.testing.assert_allclose(var.monodromy_matrix(y, speed), fd.monodromy_matrix(y, speed),
                               atol=1e-6)


def test_speed_derivative_matches_central_difference_of_residual():
    speed = 1.25
    prob = jeffcott_problem(0.1, 3.0, speed=speed, zeta_s_own_mass=True)
    sh = Shooting(prob, method="radau_iia", steps=96, segments=4)
    assert_dlam_matches_central_differences(sh, speed, 1e-5, 1e-6)


def test_full_annular_rub_orbit_matches_algebraic_equilibrium():
    """Massless stator (case A, γ_m = 0): the shooting orbit is the circular rub orbit of seed
    2.21–2.24 (linear law, so the comparison is exact)."""
    from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
    speed = 1.2
    prob = jeffcott_problem(0.0, 2.0, law="linear", speed=speed)
    sh = Shooting(prob, method="radau_iia", steps=256, segments=4)
    eq = [s for s in forward_whirl(JeffcottParameters.table_4_1(gamma_m=0.0), speed)
          if s.in_contact]
    assert len(eq) == 1
    e = eq[0]
    Qr, Qs = e.rotor, e.stator
    Q = np.array([Qr, -1j * Qr, Qs, -1j * Qs])  # (uy, uz) = Re(r̂ e^{iΩt}), Re(−i r̂ e^{iΩt})
    kern = StateSpace(prob, speed)
    X0 = np.concatenate([kern.state(np.real(Q * np.exp(1j * speed * t)),
                                    np.real(1j * speed * Q * np.exp(1j * speed * t)))
                         for t in np.arange(4) * 2 * np.pi / speed / 4])
    assert np.linalg.norm(sh.residual(X0, speed)) < 1e-8 * abs(Qr)
    sol = sh.solve(speed, X0 + 1e-3)
    assert sol.amplitude("rotor") == pytest.approx(abs(Qr), rel=1e-9)
    assert sol.amplitude("stator") == pytest.approx(abs(Qs), rel=1e-9)


# ------------------------------------------------------------------ other problem kinds

class VanDerPol(NonlinearElement):
    """f = μ (1 − u²) v on uy (self-excited) and −c v on uz (so uz decays): test-local."""

    type_name = "test_van_der_pol"

    def __init__(self, mu=1.0, c=0.5):
        super().__init__({"mu": mu, "c": c}, name="vdp")

    @property
    def nodes(self):
        return (1,)

    def dofs(self):
        return ((1, "uy"), (1, "uz"))

    def evaluate(self, u, v, phase, jacobian=True):
        mu, c = self.params["mu"], self.params["c"]
        f = np.stack([mu * (1 - u[0] ** 2) * v[0], -c * v[1]])
        if not jacobian:
            return f, None, None
        nt = u.shape[1]
        Ju = np.zeros((2, 2, nt))
        Jv = np.zeros((2, 2, nt))
        Ju[0, 0] = -2 * mu * u[0] * v[0]
        Jv[0, 0] = mu * (1 - u[0] ** 2)
        Jv[1, 1] = -c
        return f, Ju, Jv

    def force(self, u, v, phase):
        return self.evaluate(u, v, phase, False)[0]

    def jacobian(self, u, v, phase):
        return self.evaluate(u, v, phase)[1:]


def test_deep_in_contact_solve_falls_back_to_the_hbm_start():
    """The shipped Table 4.1 model at Ω = 1 (linear response 10 × the gap 2): Newton from the
    linear response fails, and marching from it does not help (with μ = 0.1 the first deep
    penetration starts a growing backward whirl: |x| ~ 5e7 after 10 periods, by Radau IIA and
    DOP853 alike), so solve() starts from the HBM solution (fallback_first; the linear
    response second) and returns the stable forward-whirl rub orbit: its amplitude is the
    algebraic equilibrium's (seed 2.21–2.24, exact for the linear law) to 1e-9 (Radau IIA at
    128 steps: ~1e-10)."""
    from windmill_fe.errors import ConvergenceError
    from windmill_fe.solvers.newton import damped_newton
    from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
    prob = NonlinearProblem(assemble(load_model("jeffcott_4dof")), speed=1.0)
    sh = Shooting(prob, method="radau_iia", segments=4)
    assert sh.fallback_first
    with pytest.raises(ConvergenceError):   # (with the budget a first start gets)
        damped_newton(lambda u: sh.residual_and_jacobian(u, 1.0), lambda u: sh.residual(u, 1.0),
                      sh.initial_guess(1.0), tol=1e-10, max_iter=sh.first_start_iterations)
    sol = sh.solve(1.0)
    eq = [e for e in forward_whirl(JeffcottParameters.from_problem(prob), 1.0) if e.in_contact]
    best = min(abs(abs(e.rotor) - sol.amplitude("rotor")) for e in eq)
    assert best <= 1e-9 * sol.amplitude("rotor") and sol.stable


def test_reduced_fe_model_in_contact_starts_from_the_physical_hbm_orbit():
    """rig_setup_A (166 DOFs) on a Craig–Bampton basis (the 4 contact DOFs + 20 fixed-interface
    modes) at 17.5 Hz, in contact: the HBM start is computed on the physical problem
    (condensed: exact) and projected onto the basis; shooting converges from it in a few
    iterations to the physical HBM amplitude within the truncation of the basis (1e-6,
    measured 1.7e-7; 1.5e-6 with 10 modes, 4.6e-9 with 40)."""
    from windmill_fe.problem.reduced import ReducedProblem
    from windmill_fe.system.reduction import craig_bampton
    from windmill_fe.solvers.hbm import HarmonicBalance
    prob = NonlinearProblem(assemble(load_model("rig_setup_A")), speed=100.0)
    W = 2 * np.pi * 17.5
    ref = HarmonicBalance(prob, 5).solve(W, stability=False).amplitude("rotor")
    assert ref > 2.2e-3    # beyond the gap: in contact
    rp = ReducedProblem(prob, craig_bampton(prob.system, 20, prob.nl_index))
    sh = Shooting(rp, method="radau_iia")
    sol = sh.solve(W, stability=False)
    assert sh.n_integrations <= 8
    assert abs(sol.amplitude("rotor") / ref - 1) < 1e-6


class _NoRestart(Shooting):
    def restart_guess(self, lam):   # the continuation's corrector gets no second start
        return None


def test_continuation_passes_grazing_of_the_kinked_law_by_the_hbm_restart():
    """The shipped Table 4.1 model (linear law: stiffness kinked at the gap) over Ω 0.8 → 0.85:
    at grazing (Ω ≈ 0.8206) the orbit is a circle of radius h, every instant at the kink at
    once, and Newton from the continuation's predictor cycles between contact states (the
    perturbed flow spirals in and out of contact) — without a second start the branch ends
    there (status ds_min, asserted). With the corrector's restart from the HBM solution
    (Shooting.restart_guess) the branch completes, and every point equals the algebraic
    equilibrium (2.21–2.24, exact for the linear law) in contact, the linear response out
    of it, to 1e-8 (measured 5e-11: Radau IIA at 128 steps per revolution, the
    continuation's ‖F‖ ≤ 1e-10)."""
    import warnings

    from windmill_fe.solvers.continuation import continue_branch
    from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
    prob = NonlinearProblem(assemble(load_model("jeffcott_4dof")), speed=0.7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        stuck = continue_branch(_NoRestart(prob, method="radau_iia", segments=4), 0.8, 0.85,
                                progress=False, stability=False, ds=0.01, ds_max=0.05,
                                ds_min=1e-3)
    assert stuck.status == "ds_min" and abs(stuck.parameters[-1] - 0.8206) < 1e-3
    br = continue_branch(Shooting(prob, method="radau_iia", segments=4), 0.8, 0.85,
                         progress=False, stability=False, ds=0.01, ds_max=0.05)
    assert br.status == "complete" and br.n_points > 10
    jp = JeffcottParameters.from_problem(prob)
    errors = []
    for W, a in zip(br.parameters, br.amplitude("rotor")):
        ref = [abs(e.rotor) for e in forward_whirl(jp, W) if e.in_contact]
        if not ref:   # out of contact: the linear unbalance response m e Ω² |H_r(Ω)|
            ref = [W * W / abs(1 - W * W + 0.1j * W)]
        errors.append(min(abs(r - a) for r in ref) / a)
    assert max(errors) < 1e-8
    assert np.count_nonzero(br.amplitude("rotor") > 2.0 + 1e-6) >= 5   # points in contact


def test_autonomous_van_der_pol_period_and_trivial_multiplier():
    """Autonomous: period as unknown plus a phase condition. μ = 1: T = 6.6632868593."""
    model = load_model("jeffcott_4dof", ["elements[1].c=0"])
    model.elements = [e for e in model.elements if e.name in ("rotor_mass", "rotor_shaft")]
    model.unbalances = []
    model.outputs = {k: v for k, v in model.outputs.items() if k == "rotor"}
    prob = NonlinearProblem(assemble(model), elements=[VanDerPol()], speed=1.0)
    sh = Shooting(prob, autonomous=True, period=6.0, method="DOP853", rtol=1e-11, segments=2)
    y0 = sh.initial_guess(1.0)
    X, _ = sh.split(y0)
    X[:] = 0.0
    X[0, 0], X[1, 0] = 2.0, -2.0  # uy on the limit cycle's extremes (amplitude ≈ 2)
    y0[:-1] = X.ravel()
    sh.update_reference(y0)
    sol = sh.solve(1.0, y0)
    # (PeriodicSolution.period is 2πν/Ω by definition; the autonomous period is an unknown)
    assert sh.period(1.0, sh.last_y) == pytest.approx(6.6632868593231, rel=1e-8)
    assert sol.t[-1] + sol.t[1] == pytest.approx(6.6632868593231, rel=1e-8)
    mu = np.sort(np.abs(sol.multipliers))[::-1]
    assert mu[0] == pytest.approx(1.0, abs=1e-7)  # the trivial multiplier
    assert sol.stable and mu[1] < 1
    assert sol.amplitude("rotor") == pytest.approx(2.00861986, rel=1e-6)


def test_reduced_problem_in_generalized_coordinates_gives_the_same_orbit():
    from windmill_fe.problem.reduced import full_coordinates
    speed = 1.25
    prob = jeffcott_problem(0.5, 2.0, speed=speed)
    a = Shooting(prob, method="radau_iia", segments=4)
    b = Shooting(full_coordinates(prob), method="radau_iia", segments=4)
    y = a.initial_guess(speed)
    np.testing.assert_allclose(a.residual(y, speed), b.residual(y, speed), atol=1e-12)
    np.testing.assert_allclose(a.jacobian(y, speed)[0], b.jacobian(y, speed)[0], atol=1e-10)


def test_custom_parameter_derivative_by_finite_differences():
    speed = 1.25
    prob = jeffcott_problem(0.5, 2.0, speed=speed)

    def set_cs(problem, value):  # a parameter that changes the linear part (stator damping)
        problem.system.C = problem.system.C.tolil()
        for i in (2, 3):
            problem.system.C[i, i] = value
        problem.system.C = problem.system.C.tocsr()

    par = Parameter("stator_damping", "custom", set_cs)
    sh = Shooting(prob, parameter=par, speed=speed, method="radau_iia", segments=4)
    lam = 0.2
    assert_dlam_matches_central_differences(sh, lam, 1e-4, 1e-5)


def test_massless_undamped_dofs_are_refused_with_a_clear_message():
    prob = jeffcott_problem(0.0, 2.0, cs=0.0)
    with pytest.raises(ValueError, match="massless DOFs without damping"):
        Shooting(prob)


def test_pickles_for_process_executors():
    speed = 1.25
    prob = jeffcott_problem(0.5, 2.0, speed=speed)
    sh = Shooting(prob, method="radau_iia", segments=4)
    y = sh.initial_guess(speed)
    r = sh.residual(y, speed)
    sh2 = pickle.loads(pickle.dumps(sh))
    np.testing.assert_array_equal(sh2.residual(y, speed), r)
    assert sh.residual(y, speed) is not None  # the original still works


# ------------------------------------------------------------------ case D: ½ EO orbit

CASE_D_SPEED = 2.5  # seed Fig. 4.21: sub-harmonics for 2 < Ω/ω_r < 3


@pytest.fixture(scope="module")
def case_d():
    """Case D (γ_m = 0, stator offset ε_s = 1, linear law, h = 2) at Ω = 2.5: the stable
    2T-periodic (½ EO) orbit — 10 periods of fixed-step marching from the linear response,
    fixed-step shooting, then polished by adaptive shooting (DOP853, rtol 1e-11, the kinks of
    the partial contact resolved by step control)."""
    W = CASE_D_SPEED
    prob = jeffcott_problem(0.0, 2.0, law="linear", speed=W, stator_offset=1.0)
    rough = Shooting(prob, nu=2, method="radau_iia", steps=128, segments=8, warmup_periods=10)
    rough.solve(W, stability=False)
    sh = Shooting(prob, nu=2, method="DOP853", rtol=1e-11, segments=8, n_samples=1024)
    sol = sh.solve(W, rough.last_y)
    return prob, sh, sol


def _orbit_errors(q, ref):
    """Largest distance between two sampled orbits, rotor and stator, over the largest orbit
    amplitude (the rotor's)."""
    amp = np.hypot(ref[0], ref[1]).max()
    er = np.hypot(q[0] - ref[0], q[1] - ref[1]).max()
    es = np.hypot(q[2] - ref[2], q[3] - ref[3]).max()
    return er / amp, es / amp


def _hbm_orbit(prob, sol, H, n_time):
    from windmill_fe.solvers.hbm import HarmonicBalance
    hb = HarmonicBalance(prob, harmonics=H, nu=2, n_time=n_time)
    ns = sol.q.shape[1]
    X = np.fft.rfft(sol.q, axis=1) / ns  # least-squares fit of the harmonics (seed 4.7.3)
    X[:, 1:] *= 2
    s = hb.solve(CASE_D_SPEED, hb.pack(X[:, :H + 1]), stability=False)
    return hb.time_response(hb.pack(s.harmonics), CASE_D_SPEED, n_t=ns)[1]


def test_case_d_half_engine_order_orbit_shooting_is_stable_and_2T_periodic(case_d):
    prob, sh, sol = case_d
    assert sol.nu == 2 and sol.residual_norm < 1e-8 and sol.stable
    # a genuine ½ EO orbit: not T-periodic (the halves differ)
    half = sol.q.shape[1] // 2
    assert np.abs(sol.q[:, :half] - sol.q[:, half:]).max() > 0.1
    # partial contact: the ring-centre distance crosses the clearance
    d = np.hypot(sol.q[0] - sol.q[2] - 1.0, sol.q[1] - sol.q[3])
    assert d.min() < 2.0 < d.max()
    assert sol.amplitude("rotor") == pytest.approx(1.46005, rel=1e-5)


def test_case_d_hbm_with_half_orders_converges_to_the_shooting_orbit(case_d):
    """HBM over k/2 EO, k = 0..128, started from the harmonics of the shooting orbit: the rotor
    orbit agrees to 1e-5 of the orbit amplitude. The massless stator driven by the kinked contact
    force has harmonics decaying only like k^-2.5, so its orbit converges slowly with H (max
    distance / orbit amplitude: 1.7e-3 at H = 64, 5.3e-4 at 128, 1.5e-4 at 256, 6.4e-5 at 400,
    measured): 1e-4 needs H ≈ 400 (the slow test below)."""
    prob, sh, sol = case_d
    er, es = _orbit_errors(_hbm_orbit(prob, sol, 128, 2048), sol.q)
    assert er < 1e-5 and es < 1e-3, (er, es)


@pytest.mark.slow
def test_case_d_hbm_shooting_agree_to_1e_4_with_400_half_orders(case_d):
    prob, sh, sol = case_d
    er, es = _orbit_errors(_hbm_orbit(prob, sol, 400, 4096), sol.q)
    assert max(er, es) < 1e-4, (er, es)


def test_case_d_hbm_without_half_orders_finds_a_different_unstable_orbit(case_d):
    """Seed 4.7.3: without the ½ EO terms HBM does not find the orbit. Here (H = 20, integer EO
    only) Newton from the linear response converges to a *different* orbit — a genuine T-periodic
    solution (shooting with ν = 1 confirms it) that is unstable through a real multiplier
    beyond the unit circle (the period-doubling parent of the ½ EO orbit, |μ| ≈ 1.27)."""
    from windmill_fe.solvers.hbm import HarmonicBalance
    prob, _, sol = case_d
    hb = HarmonicBalance(prob, harmonics=20, nu=1)
    s1 = hb.solve(CASE_D_SPEED, stability=False)
    assert abs(s1.amplitude("rotor") - sol.amplitude("rotor")) > 0.1
    sh1 = Shooting(prob, nu=1, method="DOP853", rtol=1e-11, segments=4)
    f1 = sh1.solve(CASE_D_SPEED, sh1.state_from_solution(s1))
    assert f1.amplitude("rotor") == pytest.approx(s1.amplitude("rotor"), rel=1e-3)
    mu = f1.multipliers[0]
    assert not f1.stable and abs(mu.imag) < 1e-9 and abs(mu) == pytest.approx(1.2707, rel=1e-3)


@pytest.mark.slow
def test_case_d_long_time_integration_reproduces_the_orbit(case_d):
    """windmill_fe.solvers.time.integrate (independent code) from the orbit perturbed by 2 %,
    30 periods (60 revolutions): the last period equals the shooting orbit to 1e-4."""
    from windmill_fe.problem.first_order import evaluate_batch
    from windmill_fe.solvers.time import integrate
    prob, sh, sol = case_d
    T2 = sol.period
    kern = StateSpace(prob, CASE_D_SPEED)
    x0 = sh.last_y[:kern.N]
    g, _ = evaluate_batch([kern], np.zeros(1, int), np.zeros(1), x0[None], 0)
    xx = 1.02 * np.concatenate([x0[:kern.n], g[0, :kern.n]])
    n = 30
    th = integrate(prob, t_span=(0.0, n * T2), x0=xx, method="DOP853", rtol=1e-10,
                   atol=1e-11, t_eval=(n - 1) * T2 + sol.t, progress=False)
    assert th.success
    er, es = _orbit_errors(th.q, sol.q)
    assert max(er, es) < 1e-4, (er, es)


def test_fallback_guess_builds_its_harmonic_balance_once_per_thread(monkeypatch):
    """Shooting.fallback_guess (the HBM start) built a new HarmonicBalance per call: now one
    per Shooting and thread for the speed parameter — answering bit for bit as a new one
    (its per-speed caches hold what a new one computes), and another thread builds its own."""
    import threading
    from windmill_fe.solvers import hbm
    built = []
    init = hbm.HarmonicBalance.__init__

    def counting(self, *a, **k):
        built.append(threading.get_ident())
        init(self, *a, **k)

    speeds = (1.2, 1.3, 1.2)
    fresh = [Shooting(jeffcott_problem(speed=s), method="radau_iia").fallback_guess(s)
             for s in speeds]
    monkeypatch.setattr(hbm.HarmonicBalance, "__init__", counting)
    sh = Shooting(jeffcott_problem(speed=1.2), method="radau_iia")
    got = [sh.fallback_guess(s) for s in speeds]
    assert len(built) == 1
    for a, b in zip(got, fresh):
        assert np.array_equal(a, b)
    other = []
    t = threading.Thread(target=lambda: other.append(sh.fallback_guess(1.3)))
    t.start(); t.join()
    assert len(built) == 2 and built[1] != built[0] and np.array_equal(other[0], fresh[1])
