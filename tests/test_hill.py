"""Hill's method (seed 3.24–3.30): exponents of linear systems, agreement with Floquet
multipliers from an independently integrated monodromy matrix (and from the shooting solver),
stability change exactly at folds, and the selection of the physical exponents."""
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability import hill_stability

from shipped_contact_models import jeffcott_problem, set_rub


def jeffcott(gamma_m=None, h=2.0, **ring):
    """models/jeffcott_4dof.yaml (Table 4.1) with its ring contact ``rub``; optional γ_m, gap
    and contact params (changed through the element)."""
    return jeffcott_problem(gamma_m, clearance=h, **ring)


def rub_state(prob, hb, s, tol=1e-12):
    """HBM solution started on the forward-whirl equilibrium s (converges in 1–2 steps); the
    1 EO is harmonic k = ν of a sub-harmonic formulation."""
    X = np.zeros((prob.n, len(hb.harmonics)), complex)
    k1 = int(np.flatnonzero(hb.harmonics == hb.nu)[0])
    for node, r in ((1, s.rotor), (2, s.stator)):
        X[prob.system.index(node, "uy"), k1] = r
        X[prob.system.index(node, "uz"), k1] = -1j * r
    y, _, _ = hb.newton(s.speed, hb.pack(X), tol=tol)
    return y


def monodromy_multipliers(prob, hb, y, W):
    """Eigenvalues of the monodromy matrix of the variational equations along the HBM orbit,
    integrated with DOP853 (rtol 1e-11) — independent of Hill's method (nonsingular M)."""
    X = hb.harmonics_of(y, W)
    k = hb.harmonics
    n = prob.n
    M, C, K, G = prob.system.matrices_at(W)
    Mi = np.linalg.inv(M.toarray())
    D, K = (C + W * G).toarray(), K.toarray()
    nl = prob.nl_index

    def rhs(t, z):
        e = np.exp(1j * k * W * t)
        q, v = (X @ e).real, (X @ (1j * k * W * e)).real
        _, Ju, Jv = prob.evaluate_nl(q[nl, None], v[nl, None], W * t, speed=W)
        Kt, Dt = K.copy(), D.copy()
        Kt[np.ix_(nl, nl)] -= Ju[:, :, 0]
        Dt[np.ix_(nl, nl)] -= Jv[:, :, 0]
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Kt, -Mi @ Dt]])
        return (A @ z.reshape(2 * n, 2 * n)).ravel()

    r = solve_ivp(rhs, (0, 2 * np.pi / W), np.eye(2 * n).ravel(), method="DOP853",
                  rtol=1e-11, atol=1e-12)
    return np.linalg.eigvals(r.y[:, -1].reshape(2 * n, 2 * n))


def match(a, b):
    """Largest distance from an element of a to its nearest in b (and vice versa)."""
    d = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    return max(d.min(axis=1).max(), d.min(axis=0).max())


# ------------------------------------------------------------------------------ linear

@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
def test_linear_system_exponents_are_its_eigenvalues(gamma_m):
    """Without contact (gap 100) the selected exponents are the eigenvalues of
    λ²M + λ(C + ΩG) + K (to 1e-8; observed ~1e-14: the Hill matrix is block diagonal and each
    block's eigenvalues are λ_j − inω exactly) — and by default (no explicit basis) they come
    from that one block directly (the time-invariant shortcut, to 1e-10). Massless stator
    (γ_m = 0): the generalized eigenproblem drops the infinite eigenvalues and keeps the
    2·2 + 2 finite ones (first-order stator DOFs). The 'imag' rule returns the copies
    λ_j + imω of smallest |Im| that the truncation holds instead: the same real parts, but
    not the eigenvalues whenever |Im λ_j| > ω/2."""
    prob = jeffcott(gamma_m=gamma_m, h=100.0)
    for W in (0.3, 1.0, 2.5):
        hb = HarmonicBalance(prob, 4)
        y, _, _ = hb.newton(W)
        M, C, K, G = (A.toarray() for A in prob.system.matrices_at(W))
        D = C + W * G
        n = prob.n
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -D]])
        B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
        ev = sla.eigvals(A, B)
        ev = ev[np.isfinite(ev) & (np.abs(ev) < 1e8)]
        assert len(ev) == (8 if gamma_m else 6)
        for sel in ("centre", "weight"):
            hr = hill_stability(hb, y, W, selection=sel, harmonics=6)   # the Hill matrix
            assert len(hr.exponents) == len(ev) and hr.stable and hr.H == 6
            assert match(hr.exponents, ev) < 1e-8
        # by default a time-invariant linearization skips the Hill matrix: one block's QEP
        hd = hill_stability(hb, y, W)
        assert hd.selection == "time-invariant" and hd.H == 0 and hd.stable
        assert len(hd.exponents) == len(ev) and match(hd.exponents, ev) < 1e-10
        hi = hill_stability(hb, y, W, selection="imag")
        np.testing.assert_allclose(np.sort(hi.exponents.real), np.sort(ev.real), atol=1e-8)
        if np.abs(ev.imag).max() > W / 2:
            assert match(hi.exponents, ev) > 0.1


# ------------------------------------------------------------------------------ Floquet

def test_hill_matches_floquet_multipliers_of_the_monodromy_matrix():
    """Table 4.1 rub orbits (stable ones at 0.9…1.4 and both states of the unstable fold pair
    at 2.5): the multipliers e^{λT} of the selected Hill exponents (default H = 6) equal the
    eigenvalues of the integrated monodromy matrix to 1e-7 (observed ~3e-11; the integrator's
    rtol 1e-11 bounds the reference), and the verdicts agree."""
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    hb = HarmonicBalance(prob, 3)
    verdicts = []
    for W in (0.9, 1.1, 1.3, 1.4, 2.5):
        for s in forward_whirl(p, W, include_free=False):
            y = rub_state(prob, hb, s)
            hr = hill_stability(hb, y, W)
            mu = monodromy_multipliers(prob, hb, y, W)
            assert match(hr.multipliers, mu) < 1e-7
            assert hr.stable == bool(np.abs(mu).max() < 1)
            verdicts.append(hr.stable)
    assert any(verdicts) and not all(verdicts)


def test_velocity_jacobian_enters_the_hill_damping_matrix():
    """With contact damping (c_c > 0, and regularized slip friction) the force depends on the
    velocity; the C̃ term −Ĵv (omitted in the seed's 3.30, whose model has none) makes Hill
    agree with the monodromy matrix (1e-7)."""
    prob = jeffcott(law="smooth_linear", epsilon=0.02, c_c=0.5, c_t=0.2)
    hb = HarmonicBalance(prob, 6, n_time=128)
    y = None
    for W in np.linspace(0.85, 1.2, 8):
        y, _, _ = hb.newton(W, y, tol=1e-12)
    hr = hill_stability(hb, y, W, harmonics=12)
    mu = monodromy_multipliers(prob, hb, y, W)
    assert match(hr.multipliers, mu) < 1e-7


# ------------------------------------------------------------------------------ folds

@pytest.mark.parametrize("nu", [2, 3])
def test_sub_harmonic_formulation_of_a_periodic_orbit_keeps_its_stability(nu):
    """The Table 4.1 rub orbits (stable at 1.1 and 1.4, the unstable/stable fold pair at 2.5)
    solved as 2πν/Ω-periodic (HBM with harmonics 0..3ν of Ω/ν): with the default Hill basis
    the verdict is the one of the T-periodic formulation and the multipliers are its
    multipliers to the power ν (the period is ν times longer) to 1e-8 (both converged to
    ~1e-11). With the basis counted in harmonics of Ω/ν instead of engine orders (H = 3/5
    for any ν) the stable orbit at 1.1 came out unstable (a spurious multiplier 3.9 at ν = 2
    confirmed by an equally truncated check basis)."""
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    hb1, hbn = HarmonicBalance(prob, 3), HarmonicBalance(prob, 3 * nu, nu=nu)
    verdicts = []
    for W in (1.1, 1.4, 2.5):
        for s in forward_whirl(p, W, include_free=False):
            ref = hill_stability(hb1, rub_state(prob, hb1, s), W)
            hr = hill_stability(hbn, rub_state(prob, hbn, s), W)
            assert hr.stable == ref.stable
            assert match(hr.multipliers, ref.multipliers ** nu) < 1e-8
            verdicts.append(hr.stable)
    assert any(verdicts) and not all(verdicts)


def test_monodromy_route_for_long_periods_agrees_with_hill():
    """ν ≥ MONODROMY_MIN_NU = 8: the default stability of an HBM solution integrates the
    monodromy matrix of its linearization (4th-order Magnus, 256 steps per revolution) instead
    of solving a Hill basis of 6ν harmonics. On the Table 4.1 rub orbits at 1.1 and 1.4 (stable)
    and the fold pair at 2.5, solved 16π/Ω-periodic (ν = 8, HBM harmonics 0..24 of Ω/8): the
    verdict and the largest real part of the exponents equal Hill's on the T-periodic
    formulation to 1e-6 ω (Magnus error ~1e-7 at 256 steps: 3e-5 / 2e-6 / 1e-7 at 64 / 128 /
    256 steps on these orbits, 4th order), and the dominant multiplier is Hill's to the power 8.
    On ν = 1, where Hill stays the default, the route gives the same exponents (1e-6)."""
    from windmill_fe.solvers.stability import MONODROMY_MIN_NU, monodromy_stability
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    nu = MONODROMY_MIN_NU
    hb1, hbn = HarmonicBalance(prob, 3), HarmonicBalance(prob, 3 * nu, nu=nu)
    verdicts = []
    for W in (1.1, 1.4, 2.5):
        for s in forward_whirl(p, W, include_free=False):
            y1 = rub_state(prob, hb1, s)
            ref = hill_stability(hb1, y1, W)
            hr = hill_stability(hbn, rub_state(prob, hbn, s), W)
            assert hr.method == "monodromy" and hr.stable == ref.stable
            assert abs(hr.max_real - ref.max_real) < 1e-6 * W
            top = np.argmax(np.abs(ref.multipliers))
            assert np.max(np.abs(hr.multipliers)) == pytest.approx(
                np.abs(ref.multipliers[top]) ** nu, rel=1e-4)
            one = monodromy_stability(hb1, y1, W)
            assert np.abs(np.sort(one.exponents.real) - np.sort(ref.exponents.real)).max() \
                < 1e-6
            verdicts.append(hr.stable)
    assert any(verdicts) and not all(verdicts)


def test_monodromy_batches_do_not_change_the_product(monkeypatch):
    """The monodromy route evaluates the Jacobians in memory-bounded batches of Magnus steps:
    batches of 125 steps instead of one batch for the whole period give the same multipliers
    to round-off (1e-13)."""
    import windmill_fe.solvers.stability as st
    prob = jeffcott()
    hb = HarmonicBalance(prob, 24, nu=8)
    y = rub_state(prob, hb, forward_whirl(JeffcottParameters.from_problem(prob), 1.1,
                                          include_free=False)[0])
    whole = st.monodromy_stability(hb, y, 1.1)
    monkeypatch.setattr(st, "MONODROMY_CHUNK_ENTRIES", 2 * 125 * 8 * 8)
    parts = st.monodromy_stability(hb, y, 1.1)
    assert np.abs(np.sort_complex(whole.multipliers) - np.sort_complex(parts.multipliers)).max() \
        < 1e-13


def fold_speed(p, guess):
    """The fold of the forward-whirl rub branch: where the two contact roots merge
    (bisection on the number of roots, to 1e-15)."""
    a, b = guess - 0.02, guess + 0.02
    n = lambda W: sum(s.in_contact for s in forward_whirl(p, W))  # noqa: E731
    assert n(a) == 2 and n(b) == 0
    for _ in range(60):
        c = 0.5 * (a + b)
        a, b = (c, b) if n(c) == 2 else (a, c)
    return a


@pytest.mark.parametrize("gamma_m,h,guess", [(0.0, 2.0, 1.579), (0.1, 3.0, 1.442)])
def test_stability_changes_exactly_at_the_fold(gamma_m, h, guess):
    """Case A (γ_m = 0, Table 4.1) and the Fig. 4.41 case (h = 3, γ_m = 0.1): on the two rub
    branches that meet at the fold Ω_f, at Ω_f − d for d = 1e-1 … 1e-6, the upper branch is
    stable and the middle (overhang) branch unstable by Hill's method, det(∂R/∂Y) has opposite
    signs on the two, and the critical exponent ±c√d tends to zero at the fold from both sides
    (|max Re λ| falls by √10 per decade of d within 10 % once d ≤ 1e-3): the stability changes
    exactly where the branch turns."""
    prob = jeffcott(gamma_m=gamma_m, h=h)
    p = JeffcottParameters.from_problem(prob)
    Wf = fold_speed(p, guess)
    hb = HarmonicBalance(prob, 3)
    prev = None
    for d in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
        W = Wf - d
        lo, up = forward_whirl(p, W, include_free=False)      # sorted by amplitude
        res = []
        for s in (lo, up):
            y = rub_state(prob, hb, s)
            J, _ = hb.jacobian(y, W)
            hr = hill_stability(hb, y, W)
            res.append((np.linalg.slogdet(J)[0], hr.stable, hr.max_real))
        (dl, sl, rl), (du, su, ru) = res
        assert su and not sl and dl == -du
        assert rl > 0 > ru
        if prev is not None and d <= 1e-4:     # asymptotic regime of the fold
            assert abs(rl) / prev[0] == pytest.approx(10 ** -0.5, rel=0.1)
            assert abs(ru) / prev[1] == pytest.approx(10 ** -0.5, rel=0.1)
        prev = (abs(rl), abs(ru))


# ------------------------------------------------------------------------------ selection

def test_selection_rules_compared():
    """The rub orbit at Ω = 1.3 (Table 4.1, stable: Floquet multipliers inside the circle).
    Rule 'centre' (smallest RMS harmonic index of the eigenvector, shifted copies skipped)
    gives the Floquet multipliers (to 1e-6; observed 4e-11) from H = 3 on, 'weight' (largest
    central-block weight) from H = 2 on. The usual 'smallest |Im λ|' rule picks, at H = 4…6, a
    spurious eigenvalue from the truncation edge (eigenvector centred on an outer block) with
    Re λ > 0 and calls the orbit unstable; at H = 10 and 20 it picks valid copies. H = 1 is too
    small a Hill basis even for this exact one-harmonic orbit (its linearization couples n with
    n ± 2): 'centre' then reports a spurious unstable exponent — hence the default Hill H ≥ 6
    whatever the HBM truncation."""
    prob = jeffcott()
    p = JeffcottParameters.from_problem(prob)
    hb = HarmonicBalance(prob, 3, n_time=256)
    (s,) = forward_whirl(p, 1.3, include_free=False)
    y = rub_state(prob, hb, s)
    mu = monodromy_multipliers(prob, hb, y, 1.3)
    assert np.abs(mu).max() < 1
    for H in (3, 6, 10, 20):
        for sel in ("centre", "weight"):
            hr = hill_stability(hb, y, 1.3, harmonics=H, selection=sel)
            assert hr.stable and match(hr.multipliers, mu) < 1e-6, (H, sel)
    for H in (4, 5, 6):
        bad = hill_stability(hb, y, 1.3, harmonics=H, selection="imag")
        assert not bad.stable
        worst = bad.selected[np.argmax(bad.eigenvalues[bad.selected].real)]
        assert abs(bad.centroid[worst]) > H - 1.5          # an edge eigenvector
    for H in (10, 20):
        good = hill_stability(hb, y, 1.3, harmonics=H, selection="imag")
        assert good.stable and match(good.multipliers, mu) < 1e-6
    assert not hill_stability(hb, y, 1.3, harmonics=1, selection="centre").stable


# ------------------------------------------------------------------------------ shooting

def shooting_multipliers(prob, hb, y, W):
    from windmill_fe.solvers import shooting
    sh = shooting.Shooting(prob)
    q0, v0 = hb.solution(y, W, False).state_at(0.0)
    M = prob.system.matrices_at(W)[0].toarray()
    a = np.flatnonzero(np.any(M != 0, axis=1))
    sol = sh.solve(W, np.concatenate([q0, v0[a]]))
    return sol.multipliers, sol.stable


@pytest.mark.slow
@pytest.mark.parametrize("gamma_m,h,guess", [(0.0, 2.0, 1.579), (0.1, 3.0, 1.442)])
def test_hill_agrees_with_shooting_floquet(gamma_m, h, guess):
    """Jointly with the shooting solver: case A (γ_m = 0: massless stator, first-order DOFs in
    shooting, generalized eigenproblem in Hill) and the Fig. 4.41 case, ≥ 12 points per case
    (≥ 24 in all) across the contact range, both branches near each fold: Hill's verdict
    equals Floquet's at every point, and the multipliers agree to 1e-6 (shooting's rtol 1e-10
    bounds the reference)."""
    prob = jeffcott(gamma_m=gamma_m, h=h)
    p = JeffcottParameters.from_problem(prob)
    Wf = fold_speed(p, guess)
    hb = HarmonicBalance(prob, 3)
    speeds = (0.9, 0.95, 1.05, 1.15, 1.25, 1.35, Wf - 0.1, Wf - 0.05, Wf - 1e-2, Wf - 1e-3)
    pts = [s for W in speeds for s in forward_whirl(p, W, include_free=False)]
    assert len(pts) >= 12
    n = 0
    for s in pts:
        y = rub_state(prob, hb, s)
        hr = hill_stability(hb, y, s.speed)
        mu, stable = shooting_multipliers(prob, hb, y, s.speed)
        assert hr.stable == stable
        big = np.abs(mu) > 1e-6        # shooting's massless-DOF multipliers are ~e^{-kT/c}
        assert match(hr.multipliers[np.abs(hr.multipliers) > 1e-6], mu[big]) < 1e-6
        n += 1
    assert n >= 12


# ------------------------------------------------------------------------------ FE / CB

@pytest.mark.slow
def test_time_invariant_shortcut_only_out_of_contact_on_the_fe_model():
    """rig_setup_A (166 DOFs, Hill on its Craig–Bampton basis by default): out of contact
    (15 Hz, 1.0 mm < the 2.2 mm gap) the default takes the time-invariant shortcut and its
    exponents equal those of the Hill matrix (H = 3) on the same basis to 1e-9 relative (the
    eigenvalues of one block against the centre copies of 7 blocks); in contact (17.5 Hz)
    the Jacobians vary over the orbit and the Hill matrix is solved (H > 0)."""
    prob = NonlinearProblem(wf.assemble(wf.load_model("rig_setup_A")), speed=100.0)
    hb = HarmonicBalance(prob, 5)
    W = 2 * np.pi * 15
    y, _, _ = hb.newton(W)
    short = hill_stability(hb, y, W)
    full = hill_stability(hb, y, W, harmonics=3)
    assert short.selection == "time-invariant" and full.H == 3
    assert short.method == full.method == "craig_bampton" and short.stable == full.stable
    assert len(short.exponents) == len(full.exponents)
    assert max(np.min(np.abs(full.exponents - e)) / abs(e) for e in short.exponents) < 1e-9
    W = 2 * np.pi * 17.5
    y, _, _ = hb.newton(W)
    assert hill_stability(hb, y, W).H > 0


def test_craig_bampton_hill_converges_on_the_fe_model():
    """rig_setup_A + contact (166 DOFs, full annular rub at 16.75 Hz): Hill (H = 3) on the
    Craig–Bampton reduced linearization (the 4 nonlinear DOFs + n fixed-interface modes)
    converges as modes are added — the 16 exponents below 1500 rad/s (the contact-coupled rotor
    and stator modes) of 10 / 20 / 40 modes approach those of 60 modes, to < 1e-6 relative with
    40 — and the verdict is stable throughout. (The full-DOF Hill, 166 × 7 unknowns, gives the
    same verdict; its least damped exponents are the undamped high shaft modes at ~1e6 rad/s,
    Re λ ≈ −3e-7: it took 375 s on the shared test machine, too long for a test.)"""
    model = wf.load_model("rig_setup_A")
    set_rub(model, rotor_node=19, stator_node=101, clearance=2e-3, law="smooth_linear",
            k_c=7.5e5, mu=0.1, epsilon=2e-5)
    prob = NonlinearProblem(wf.assemble(model), speed=2 * np.pi * 17)
    hb = HarmonicBalance(prob, 2)
    y = None
    for f in np.arange(15.5, 16.76, 0.25):
        y, _, _ = hb.newton(2 * np.pi * f, y, tol=1e-11)
    W = 2 * np.pi * f

    def low_band(nm):
        hr = hill_stability(hb, y, W, harmonics=3, method="craig_bampton", n_modes=nm)
        assert hr.method == "craig_bampton" and hr.stable
        ex = hr.exponents
        return ex[np.abs(ex.imag) < 1500]

    ref = low_band(60)
    assert len(ref) == 16
    errs = []
    for nm in (10, 20, 40):
        ex = low_band(nm)
        assert len(ex) == len(ref)
        errs.append(max(np.min(np.abs(ref - e)) / abs(e) for e in ex))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-6
