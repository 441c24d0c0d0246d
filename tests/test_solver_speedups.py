"""The faster paths of the periodic solvers give the same numbers as the direct ones, and the
run-up jump lag of the time-marching sweep is the slow-passage delay of a saddle-node.

* Hill (seed 3.24–3.30): the default truncation with a convergence check (H = 3, checked by
  the H = 5 spectrum) against the full default basis, and its fall-back where H = 3 is not
  converged (case D); the real-basis Hill matrices against the similarity transform
  of the exponential-basis ones (3.30).
* HBM condensation (3.14–3.17) on an FE model: the band-LU path against a dense Schur
  complement computed independently with numpy.
* Hill reuses the AFT Jacobians of the point just evaluated, and only of that point.
* Run-up past a fold (Table 4.1, γ_m = 0, seed section 4.2.1): delay ∝ Ω̇^{2/3}, within 2 % of
  the continuation's fold at Ω̇/4, and of the size predicted by the saddle-node normal form.
* ``windmill_fe.solvers`` re-exports lazily.
"""
import subprocess
import sys

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers import HarmonicBalance, continue_branch, hill_stability, sweep
from windmill_fe.solvers import stability as st
from windmill_fe_elements.ring_contact import RingContact

from shipped_contact_models import set_stator_mass


def with_ring(model, **ring):
    """``model`` with its shipped ring contacts replaced by one RingContact(``ring``)."""
    model.elements = [e for e in model.elements if e.type_name != "ring_contact"]
    model.elements.append(RingContact(ring, name="rub", spool="shaft"))
    return model


def jeffcott(gamma_m=0.5, h=2.0, law="smooth_linear", **extra):
    """models/jeffcott_4dof.yaml (Table 4.1) with stator mass γ_m and the ring contact of
    Table 4.1 (γ_c = 20, μ = 0.1, gap h)."""
    model = wf.load_model("jeffcott_4dof")
    set_stator_mass(model, gamma_m)
    with_ring(model, rotor_node=1, stator_node=2, clearance=h, law=law, k_c=20.0, mu=0.1,
              **extra)
    return NonlinearProblem(wf.assemble(model), speed=1.0)


def match(a, b):
    """Largest distance from an element of a to its nearest in b (and vice versa)."""
    d = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    return max(d.min(axis=1).max(), d.min(axis=0).max())


# ------------------------------------------------------------------------------ Hill

@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
def test_default_hill_truncation_with_check_equals_the_full_default_basis(gamma_m):
    """Along the HBM (H = 10) branch over Ω ∈ [0.2, 3] (Table 4.1; case A with its fold pair
    and unstable overhang): the default Hill result (H = 3, checked against the H = 5 spectrum)
    has the same verdict as the full default basis H = max(k_max, 6) = 10 at every point, and
    multipliers within 1e-8 (the check accepts 1e-9 between H = 3 and 5; observed ~1e-13:
    the circular rub orbit's Jacobian has only harmonics 0, ±2, so the exponents converge at
    H = 3). Out of contact the default takes the time-invariant shortcut (one block, H = 0,
    the same multipliers). At a point in contact, a check that cannot pass (tolerance
    1e-300) or ``convergence_tol=None`` solves the full default basis."""
    prob = jeffcott(gamma_m)
    hb = HarmonicBalance(prob, 10)
    br = continue_branch(hb, 0.2, 3.0, progress=False, stability=False)
    verdicts, shortcut = [], []
    amps = br.amplitude("rotor")
    for y, lam, a in zip(br.states[::3], br.parameters[::3], amps[::3]):
        fast = hill_stability(hb, y, lam)
        full = hill_stability(hb, y, lam, harmonics=10)
        # out of contact the linearization is time-invariant: one block, H = 0 (test_hill)
        assert fast.H == (0 if fast.selection == "time-invariant" else 3) and full.H == 10
        if a > 2.0 + 1e-6:
            assert fast.H == 3          # in contact: the Jacobians vary over the orbit
        shortcut.append(fast.H == 0)
        assert fast.stable == full.stable
        assert match(fast.multipliers, full.multipliers) < 1e-8
        verdicts.append(fast.stable)
    assert any(shortcut) and not all(shortcut)
    if gamma_m == 0.0:
        assert any(verdicts) and not all(verdicts)       # the overhang is unstable
    i = int(np.argmax(amps))            # a point in contact
    y, lam = br.states[i], br.parameters[i]
    assert hill_stability(hb, y, lam, convergence_tol=1e-300).H == 10
    assert hill_stability(hb, y, lam, convergence_tol=None).H == 10
    assert hill_stability(hb, y, lam, selection="imag").H == 10
    with pytest.raises(ValueError, match="convergence_tol"):
        hill_stability(hb, y, lam, convergence_tol=-1.0)


def test_default_hill_falls_back_to_the_full_basis_when_h3_is_not_converged():
    """Seed case D (stator offset ε_s = 1 e^{iπ/2}, γ_m = 0, kinked linear law, Ω = 2.4; HBM
    ν = 1, H = 8): intermittent contact makes the Jacobian's Fourier series converge slowly, the
    H = 3 multipliers differ from the H = 5 ones by ~1e-2 (measured 8.6e-3), so the check
    rejects them and the default basis H = 8 is solved: the result is the
    explicit H = 8 one (flip-unstable, multiplier ≈ −1.34)."""
    prob = jeffcott(0.0, law="linear", stator_offset=1.0, stator_offset_phase=np.pi / 2)
    hb = HarmonicBalance(prob, 8, nu=1, n_time=256)
    y, _, _ = hb.newton(2.4, tol=1e-10)
    h3 = hill_stability(hb, y, 2.4, harmonics=3)
    h5 = hill_stability(hb, y, 2.4, harmonics=5)
    assert match(h3.multipliers, h5.multipliers) > 1e-3
    fast = hill_stability(hb, y, 2.4)
    full = hill_stability(hb, y, 2.4, harmonics=8)
    assert fast.H == 8 and not fast.stable
    np.testing.assert_array_equal(fast.exponents, full.exponents)
    assert np.min(fast.multipliers.real) == pytest.approx(-1.338, abs=5e-3)


def test_real_basis_hill_matrices_are_the_exponential_ones_transformed():
    """With contact damping (c_c > 0: a velocity Jacobian J_v enters C̃ and Ẽ) the directly
    built real cos/sin-basis matrices C̃, Ẽ equal (T⁻¹ ⊗ I) A (T ⊗ I) of the exponential-basis
    matrices of 3.30 to round-off (1e-13 of their largest entry; observed ~1e-16)."""
    prob = jeffcott(0.5, c_c=0.3)
    hb = HarmonicBalance(prob, 4)
    y, _, _ = hb.newton(1.0)
    lin = hb.linearization(y, 1.0, n_time=64)
    assert np.abs(lin["Jv"]).max() > 0.1
    for H in (3, 6):
        nb = 2 * H + 1
        Mt, Ct, Et, Md = st.hill_matrices(lin, H)
        T, Ti = st._real_basis(H)
        ref = [st._to_real_basis(A, T, Ti, nb, Md.shape[0]) for A in (Ct, Et)]
        new = st._real_hill_matrices(lin, H, st.block_matrices(lin, "full", 0))
        for a, b in zip(new, ref):
            assert np.abs(a - b).max() < 1e-13 * np.abs(b).max()


# ------------------------------------------------------------------------------ condensation

def rig(speed=2 * np.pi * 16):
    """rig_setup_A (166 DOFs) with a disc/stator ring contact (gap 2 mm, k_c = 7.6e5 N/m)."""
    model = with_ring(wf.load_model("rig_setup_A"), rotor_node=19, stator_node=101,
                      clearance=2e-3, law="smooth_linear", k_c=7.6e5, mu=0.1)
    return NonlinearProblem(wf.assemble(model), speed=speed)


def test_band_lu_condensation_equals_a_dense_schur_complement():
    """Rig FE model, H = 4, at 16 Hz: the condensed dynamic stiffness Ẑ_k = Z_mm − Z_ms Z_ss⁻¹
    Z_sm (3.14–3.15), the condensed force F̂ (3.16) and the recovered linear DOFs (3.17) of the
    band-LU path (162 linear DOFs, reverse Cuthill–McKee order) equal numpy's dense solves to
    1e-11 relative (both backward stable; the dense Z_ss has a condition number ~1e5)."""
    prob = rig()
    W = 2 * np.pi * 16
    hb = HarmonicBalance(prob, 4)
    d = hb._linear(W)
    hc = d["hc"]
    assert all(isinstance(lu, tuple) for lu in hc.lu)        # the band LU path is tested
    assert hc.lu[0][2] and not hc.lu[1][2]                   # real static, complex others
    M, C, K, G = (A.toarray() for A in prob.system.matrices_at(W))
    D = C + W * G
    m, s = hb.nl_index, hb._slave
    Fc = d["Fc"]
    Xm = np.random.default_rng(1).standard_normal((len(hb.harmonics), m.size)) * 1e-3 + 0j
    for i, w in enumerate(hb.frequencies(W)):
        Z = K - w * w * M + 1j * w * D
        Zss_inv_Zsm = np.linalg.solve(Z[np.ix_(s, s)], Z[np.ix_(s, m)])
        Zhat = Z[np.ix_(m, m)] - Z[np.ix_(m, s)] @ Zss_inv_Zsm
        assert np.abs(hc.Z[i] - Zhat).max() < 1e-11 * np.abs(Zhat).max()
        Fs = np.linalg.solve(Z[np.ix_(s, s)], Fc[i, s])
        Fhat = Fc[i, m] - Z[np.ix_(m, s)] @ Fs
        assert np.abs(d["Fhat"][i] - Fhat).max() <= 1e-11 * np.abs(Fc[i]).max()
        Xs = np.linalg.solve(Z[np.ix_(s, s)], Fc[i, s] - Z[np.ix_(s, m)] @ Xm[i])
        Xrec = hc.recover(Xm, Fc)[i]
        assert np.abs(Xrec[s] - Xs).max() < 1e-11 * np.abs(Xs).max()
        assert np.array_equal(Xrec[m], Xm[i])


def test_hill_reuses_the_jacobians_of_the_point_just_evaluated_only():
    """After a residual/Jacobian evaluation at (y, λ) the linearization at (y, λ) reuses its
    AFT Jacobians (identical to a fresh formulation's), and one at another y or λ does not."""
    prob = jeffcott(0.5)
    hb = HarmonicBalance(prob, 6)
    y, _, _ = hb.newton(1.2)
    hb.residual_and_jacobian(y, 1.2)
    fresh = HarmonicBalance(prob, 6).linearization(y, 1.2)
    lin = hb.linearization(y, 1.2)
    assert lin["Ju"] is hb._last_jac[3]
    assert np.array_equal(lin["Ju"], fresh["Ju"]) and np.array_equal(lin["Jv"], fresh["Jv"])
    hb.residual_and_jacobian(y, 1.2)
    y2 = 1.01 * y
    other = hb.linearization(y2, 1.2)
    assert other["Ju"] is not hb._last_jac[3]
    assert np.array_equal(other["Ju"], HarmonicBalance(prob, 6).linearization(y2, 1.2)["Ju"])
    assert hb.linearization(y, 1.21)["speed"] == 1.21


# ------------------------------------------------------------------------------ run-up lag

def test_run_up_jump_lags_the_fold_by_the_slow_passage_delay():
    """Case A (Table 4.1, γ_m = 0, smooth_linear contact; Ω̇ in rad/s² with ω_r = 1 rad/s as
    in the seed, so the model's time is the seed's τ = ω_r t). A run-up from the stable rub
    branch at 1.5 follows it and drops after the continuation's fold Ω_f ≈ 1.5787: a
    trajectory passing slowly through a saddle-node stays near the vanished state for a time
    ∝ Ω̇^{-1/3}, i.e. a speed delay ΔΩ ∝ Ω̇^{2/3} (normal form ξ' = −αΔΩ(t) − βξ², the
    Riccati/Airy blow-up at the first zero 2.338 of Ai(−z): ΔΩ = 2.338 (αβ)^{-1/3} Ω̇^{2/3},
    with 4αβ = κ² from the critical Hill exponent λ = −κ √(Ω_f − Ω) on the stable branch).
    Asserted: ΔΩ/Ω_f is 3–5 % at Ω̇ = 1e-3 (Table 4.1's rate: outside the 2 % of the issue's
    criterion — physics, not integration error) and < 2 % at Ω̇/4; the two delays' ratio is
    4^{-2/3} = 0.397 within 10 % (observed 0.43); the normal form's prediction is of the
    measured size (measured/predicted within [0.6, 1.0]; observed 0.74–0.80: the jump speed
    is the envelope's steepest drop, after the blow-up of the leading-order normal form)."""
    prob = jeffcott(0.0)
    hb = HarmonicBalance(prob, 3)
    br = continue_branch(hb, 0.2, 3.0, progress=False, stability=False)
    wf_ = max(f["parameter"] for f in br.folds)
    assert abs(wf_ - 1.5787) < 1e-3
    # κ from Hill's critical exponent just below the fold on the stable (upper) branch
    near = [i for i in range(br.n_points) if abs(br.parameters[i] - 1.5) < 0.05]
    i = max(near, key=lambda i: br.amplitude("rotor")[i])
    y, _, _ = hb.newton(1.5, br.states[i])
    x0 = np.concatenate(hb.solution(y, 1.5, False).state_at(0.0))
    yk = y
    for d in (1e-2, 1e-3, 1e-4, 5e-5):
        yk, _, _ = hb.newton(wf_ - d, yk, tol=1e-12)
    hr = hill_stability(hb, yk, wf_ - 5e-5)
    assert hr.stable
    kappa = abs(hr.max_real) / np.sqrt(5e-5)
    delays = {}
    for rate in (1e-3, 2.5e-4):
        th = sweep(prob, 1.5, 1.7, rate, x0=x0, progress=False)
        (jump,) = th.jump_speeds("rotor")
        delays[rate] = jump - wf_
        predicted = 2.338 * (kappa ** 2 / 4) ** (-1 / 3) * rate ** (2 / 3)
        assert 0.6 < delays[rate] / predicted < 1.0
    assert 0.03 < delays[1e-3] / wf_ < 0.05
    assert 0 < delays[2.5e-4] / wf_ < 0.02
    assert delays[2.5e-4] / delays[1e-3] == pytest.approx(4 ** (-2 / 3), rel=0.1)


# ------------------------------------------------------------------------------ package

def test_solvers_package_reexports_lazily():
    """``import windmill_fe.solvers`` loads only its base module; every re-exported name is
    the defining module's object; an unknown name is an AttributeError."""
    code = ("import sys, windmill_fe.solvers as S\n"
            "print(sorted(m for m in sys.modules if m.startswith('windmill_fe.solvers')))\n"
            "from windmill_fe.solvers import hbm, continuation, time, stability\n"
            "assert S.HarmonicBalance is hbm.HarmonicBalance\n"
            "assert S.continue_branch is continuation.continue_branch\n"
            "assert S.sweep is time.sweep and S.hill_stability is stability.hill_stability\n"
            "[getattr(S, n) for n in S.__all__]\n"
            "try:\n    S.no_such_solver\nexcept AttributeError:\n    print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == "['windmill_fe.solvers', 'windmill_fe.solvers.base']"
    assert out[1] == "ok"
