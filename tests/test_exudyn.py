"""The Exudyn backend (issue 21, windmill_fe.backends.exudyn) against the native integrators and
closed-form references: the same problem, the same TimeHistory."""
from __future__ import annotations

import copy

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.backends import exudyn as xb
from windmill_fe.linear import modal
from windmill_fe.problem.nonlinear import NonlinearProblem, SpeedLaw
from windmill_fe.results.time import TimeHistory
from windmill_fe.solvers import methods
from windmill_fe.solvers.time import integrate, sweep
from windmill_fe.system.reduction import ReducedSystem, craig_bampton

from shipped_contact_models import jeffcott_problem

SPEED = 1.2   # Table 4.1, in the full-annular-rub range


def jeffcott(gamma_m=0.5, speed=SPEED):
    """models/jeffcott_4dof.yaml (Table 4.1: γ_c = 20, μ = 0.1, h = 2) with stator mass γ_m."""
    return jeffcott_problem(gamma_m, speed=speed)


def contact_force(problem, th):
    """Ring-contact force history (n_nl, n_t) from the stored states (vectorized evaluate)."""
    rows = list(th.dof_index)
    pos = [rows.index(i) for i in problem.nl_index]
    f, _, _ = problem.evaluate_nl(th.q[pos], th.v[pos], th.phi, jacobian=False, speed=th.omega)
    return f


def rig():
    """rig_setup_A with its ring contact (gap 2 mm, k_c = 7.6e5 N/m, μ = 0.1, smooth law)."""
    s = wf.assemble(wf.load_model("rig_setup_A"))
    (c,) = [e for e in s.model.elements if e.name == "rub"]
    c.params.update(rotor_node=19, stator_node=101, clearance=2e-3, law="smooth_linear",
                    k_c=7.6e5, mu=0.1)
    c.refresh()
    return NonlinearProblem(s, [c], speed=s.model.reference_speed)


# ------------------------------------------------------------------------------ 4-DOF rub

@pytest.mark.parametrize("name, native, exu", [
    # the same algorithm at the same step: RK4 vs Exudyn's RK44 (512 steps/rev)
    ("exudyn-rk44", dict(method="rk4", steps_per_rev=512), dict(steps_per_rev=512)),
    # adaptive both: DOP853 vs Exudyn's DOPRI5 at tight tolerances
    ("exudyn-dopri5", dict(method="DOP853", rtol=1e-10, atol=1e-12),
     dict(rtol=1e-9, atol=1e-11)),
    # generalized-α ρ∞ = 0.8 (Chung–Hulbert) both, at 512 steps/rev
    ("exudyn-genalpha", dict(method="generalized_alpha", steps_per_rev=512),
     dict(steps_per_rev=512)),
])
def test_4dof_rub_orbit_and_contact_force_agree_with_native(name, native, exu):
    """Table 4.1 at Ω = 1.2 (full annular rub), 20 revolutions from the linear steady state:
    the orbit amplitude of the last revolution within 1e-4 relative (acceptance), the contact
    force history (same φ-uniform samples: phase-aligned) within 1e-3 of its peak
    (acceptance). Measured (amplitude, force): rk44 2e-12, 3e-11 (same algorithm); dopri5 9e-9,
    2e-6; genalpha 2e-11, 8e-9 (same scheme). Called through the registry (entry point) as
    integrate will."""
    p = jeffcott()
    kw = dict(n_revolutions=20, progress=False, store_velocity=True)
    ref = integrate(p, None, "linear", **kw, **native)
    th = methods.integrator(name)(p, None, "linear", method=name, **kw, **exu)
    assert isinstance(th, TimeHistory) and th.success and th.method == name
    assert th.amplitude("rotor") > 2.0 + 0.1     # in contact (gap h = 2)
    assert abs(th.amplitude("rotor") / ref.amplitude("rotor") - 1) < 1e-4
    last = th.phi >= th.phi[-1] - 2 * np.pi
    f_ref, f = contact_force(p, ref)[:, last], contact_force(p, th)[:, last]
    assert np.abs(f_ref).max() > 1.0                # the contact force acts
    assert np.abs(f - f_ref).max() < 1e-3 * np.abs(f_ref).max()
    np.testing.assert_array_equal(th.t, ref.t)     # the native sample times
    assert th.env_amplitude.shape == ref.env_amplitude.shape


def test_kernel_and_evaluate_routes_give_the_same_history():
    """The compiled-kernel route and the vectorized-evaluate route compute the same force
    (to round-off: 1e-12 relative after 3 revolutions of RK44, the chaos-free rub orbit)."""
    p = jeffcott()
    kw = dict(n_revolutions=3, x0="linear", progress=False, steps_per_rev=256)
    a = xb.integrate_exudyn(p, force_route="kernel", **kw)
    b = xb.integrate_exudyn(p, force_route="evaluate", **kw)
    assert np.abs(a.q - b.q).max() < 1e-12 * np.abs(b.q).max()


def test_run_up_through_the_jump_jumps_at_the_native_speed():
    """A run-up 1.2 → 1.8 at Ω̇ = 0.002 of the 4-DOF model with a light stator (γ_m = 0.05,
    case A's jump-down past the fold at ≈ 1.64): Exudyn RK44 (256 steps/rev at the end speed)
    jumps at the speed of the native LSODA (rtol 1e-8) within 0.5 % (acceptance; measured: the
    same revolution boundary, 1.6421, to 1e-14 — the jump speed is located per revolution)."""
    p = jeffcott(0.05, speed=1.2)
    ref = sweep(p, 1.2, 1.8, 0.002, progress=False, method="LSODA", rtol=1e-8, atol=1e-10)
    law = SpeedLaw.ramp(1.2, 0.002)
    th = xb.integrate_exudyn(p, (0.0, 300.0), "linear", speed_law=law, method="exudyn-rk44",
                             steps_per_rev=256, dofs="outputs", progress=False)
    (j_ref,) = ref.jump_speeds("rotor")
    (j,) = th.jump_speeds("rotor")
    assert 1.6 < j_ref < 1.7
    assert abs(j / j_ref - 1) < 5e-3


def test_massless_stator_is_refused_with_a_clear_message():
    """Case A (γ_m = 0): the massless stator DOFs make Exudyn's mass matrix singular: a
    ValueError naming them and the native alternative, before anything runs."""
    with pytest.raises(ValueError, match="massless.*generalized_alpha"):
        xb.integrate_exudyn(jeffcott(0.0), n_revolutions=1, progress=False)


def test_a_diverged_march_is_a_failure_never_a_result():
    """RK44 at 3 steps per revolution is unstable on the contact stiffness (ω h ≈ 7 > 2.8):
    success False with the finite samples before the blow-up and a message saying so;
    with raise_on_failure a ConvergenceError naming the method and the time. A generalized-α
    whose Newton may not converge (1 iteration, no step reduction) fails in Exudyn: the same."""
    from windmill_fe.errors import ConvergenceError
    p = jeffcott()
    kw = dict(n_revolutions=20, x0="linear", steps_per_rev=3, progress=False)
    th = xb.integrate_exudyn(p, **kw)
    assert not th.success and "non-finite" in th.message
    assert 0 < th.t.size < 20 * 64 and np.isfinite(th.q).all()
    with pytest.raises(ConvergenceError, match="exudyn-rk44"):
        xb.integrate_exudyn(p, raise_on_failure=True, **kw)
    th = xb.integrate_exudyn(p, method="exudyn-genalpha", settings={
        "timeIntegration.newton.maxIterations": 1, "timeIntegration.adaptiveStep": False}, **kw)
    assert not th.success and "GeneralizedAlpha failed" in th.message


def test_every_keyword_of_integrate_at_its_default_is_accepted():
    """The delegation contract (solvers.methods): integrate passes every other keyword of its
    own signature, at its default unless given, to the plugin."""
    import inspect
    kw = {k: v.default for k, v in inspect.signature(integrate).parameters.items()
          if v.kind is inspect.Parameter.KEYWORD_ONLY}
    kw.update(method="exudyn-rk44", n_revolutions=1, progress=False)
    th = methods.integrator("exudyn-rk44")(jeffcott(), None, None, **kw)
    assert th.success and th.n_steps == 128


def test_native_only_options_and_unknown_names_are_refused():
    p = jeffcott()
    with pytest.raises(ValueError, match="native integrators only"):
        xb.integrate_exudyn(p, n_revolutions=1, compiled=True, progress=False)
    with pytest.raises(ValueError, match="unknown Exudyn method"):
        xb.integrate_exudyn(p, n_revolutions=1, method="exudyn-euler", progress=False)
    with pytest.raises(ValueError, match="max_step"):
        xb.integrate_exudyn(p, n_revolutions=1, max_step=0.1, progress=False)
    with pytest.raises(TypeError, match="unexpected keyword"):
        xb.integrate_exudyn(p, n_revolutions=1, bogus=1, progress=False)


# ------------------------------------------------------------------------------ CB rig

def test_craig_bampton_rig_run_up_envelope_agrees_with_native():
    """rig_setup_A by Craig–Bampton (8 modes + 4 boundary DOFs), one ring contact, a run-up
    15 → 20 Hz at 4 Hz/s from the linear state (in contact): the per-revolution envelope of
    Exudyn RK44 (256 steps/rev) and of its generalized-α (512/rev) agree with the native DOP853
    (rtol 1e-9) within 1e-3 of its peak (acceptance). Measured: RK44 8e-7, generalized-α 8e-5
    (its O(h²) error: the native generalized-α at 512/rev has the same 7.7e-5)."""
    p = rig()
    cb = craig_bampton(p.system, 8, p.nl_index)
    law = SpeedLaw.ramp(2 * np.pi * 15, 2 * np.pi * 4.0)
    kw = dict(x0="linear", dofs="outputs", reduced=cb, speed_law=law, progress=False)
    ref = integrate(p, (0.0, 1.25), method="DOP853", rtol=1e-9, atol=1e-12, **kw)
    assert ref.env_amplitude[1].max() > 1e-4                 # the stator moves: contact
    assert ref.env_speed[-1] / (2 * np.pi) > 19.5
    for name, extra in (("exudyn-rk44", dict(steps_per_rev=256)),
                        ("exudyn-genalpha", dict(steps_per_rev=512))):
        th = xb.integrate_exudyn(p, (0.0, 1.25), method=name, **kw, **extra)
        assert th.env_amplitude.shape == ref.env_amplitude.shape
        err = np.abs(th.env_amplitude - ref.env_amplitude).max() / ref.env_amplitude.max()
        assert err < 1e-3, (name, err)
        assert th.reduction == ref.reduction


def test_sparse_physical_rig_generalized_alpha_equals_native():
    """The sparse route (CSR MatrixContainers for M, K, C + ΩG and the Jacobian): the physical
    rig (166 DOFs, sparse identity basis, gyroscopic at its reference speed, one ring contact)
    by Exudyn's generalized-α equals the native generalized-α at the same 128 steps/rev to
    1e-9 relative over a revolution in contact (same scheme; measured 7e-12)."""
    from windmill_fe.system.reduction import identity
    p = rig()
    red = identity(p.system, p.nl_index, dense=False)
    assert red.sparse
    kw = dict(n_revolutions=1, x0="linear", dofs="outputs", progress=False, steps_per_rev=128,
              reduced=red)
    ref = integrate(p, method="generalized_alpha", **kw)
    th = xb.integrate_exudyn(p, method="exudyn-genalpha", **kw)
    assert ref.env_amplitude[0, 0] > 2e-3                      # beyond the gap: in contact
    assert np.abs(th.q - ref.q).max() < 1e-9 * np.abs(ref.q).max()


# ------------------------------------------------------------------------------ gyroscopic

def test_gyroscopic_sign_forward_whirl_mode_is_an_exact_free_response():
    """rig_setup_A at 500 Hz without unbalance: the free response from the forward-whirl mode
    φ (linear.modal, λ = σ + iω) is Re(φ e^{λt}) exactly, and a Galerkin basis spanning the
    forward and backward modes' Re/Im parts keeps it exactly. Exudyn RK44 (400 steps per
    period, 8 periods) reproduces it within 1e-5 of its amplitude (measured ~1e-9); with G
    transposed (what a CSC matrix gives) the same run is off by > 1e-3 — the split between
    forward and backward whirl (asserted first) makes the test able to fail."""
    s = copy.copy(wf.assemble(wf.load_model("rig_setup_A")))
    s.unbalances = []
    speed = 2 * np.pi * 500
    m = modal(s, speed, n_modes=4)
    fw = m.whirl.index("forward")
    bw = m.whirl.index("backward")
    lam, phi = m.eigenvalues[fw], m.shapes[:, fw]
    assert abs(lam.imag - m.eigenvalues[bw].imag) > 1e-3 * lam.imag
    T = np.column_stack([phi.real, phi.imag, m.shapes[:, bw].real, m.shapes[:, bw].imag])
    T /= np.linalg.norm(T, axis=0)

    def basis(sign):
        proj = lambda A: T.T @ (A.toarray() if hasattr(A, "toarray") else A) @ T  # noqa: E731
        return ReducedSystem(s, T, proj(s.M), proj(s.C), proj(s.K), sign * proj(s.G_total()),
                             "modal")

    p = NonlinearProblem(s, [], speed=speed)
    period = 2 * np.pi / lam.imag
    x0 = np.concatenate([phi.real, (lam * phi).real])
    t_end = 8 * period
    exact = (phi * np.exp(lam * t_end)).real
    errs = []
    for sign in (1.0, -1.0):
        th = xb.integrate_exudyn(p, (0.0, t_end), x0, method="exudyn-rk44", reduced=basis(sign),
                                 dt=period / 400, progress=False, t_eval=[0.0, t_end])
        errs.append(np.abs(th.q[:, -1] - exact).max() / np.abs(phi).max())
    print('gyroscopic sign test errors (G, G transposed):', errs)
    assert errs[0] < 1e-5, errs
    assert errs[1] > 1e-3, errs


# ------------------------------------------------------------------------------ CLI, quiet

def test_simulate_command_exudyn_equals_native_rk4_and_writes_nothing(tmp_path, monkeypatch,
                                                                       capsys):
    """``windmill simulate`` (JSON): Exudyn RK44 and native rk4 at 256 steps/rev give the same
    per-revolution envelope (1e-9 relative: the same algorithm) and final state; nothing is
    written into the working directory (no solution or sensor files); exit 0."""
    from windmill_fe.cli.main import main
    import json
    monkeypatch.chdir(tmp_path)
    out = {}
    for m in ("exudyn-rk44", "rk4"):
        rc = main(["simulate", "jeffcott_4dof", "--speed", "1.2", "--revolutions", "4",
                   "--method", m, "--steps-per-rev", "256", "--json"])
        assert rc == 0
        out[m] = json.loads(capsys.readouterr().out)
    a, b = out["exudyn-rk44"], out["rk4"]
    assert a["method"] == "exudyn-rk44" and a["success"] and set(a["envelope"]) == {"rotor",
                                                                                   "stator"}
    for name in a["envelope"]:
        ea, eb = (np.array(x["envelope"][name]["amplitude"]) for x in (a, b))
        assert ea.size == 4 and np.abs(ea - eb).max() < 1e-9 * eb.max()
    assert np.abs(np.subtract(a["final_state"]["q"], b["final_state"]["q"])).max() < 1e-9
    assert a["statistics"]["n_steps"] == b["statistics"]["n_steps"] == 1024
    assert list(tmp_path.iterdir()) == []


def test_simulate_command_refuses_bad_input_with_exit_2(capsys):
    from windmill_fe.cli.main import main
    base = ["simulate", "jeffcott_4dof", "--speed", "1.2", "--revolutions", "2"]
    assert main(base + ["--method", "nope"]) == 2
    assert "plugins: exudyn-dopri5" in capsys.readouterr().err
    assert main(base + ["--method", "exudyn-rk44", "--set", "elements[2].mass=0"]) == 2
    assert "massless" in capsys.readouterr().err


def test_missing_exudyn_says_how_to_install(monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "exudyn", None)   # import exudyn -> ImportError
    with pytest.raises(ImportError, match=r"pip install -e '\.\[exudyn\]'"):
        xb.require_exudyn()


# ------------------------------------------------------------------------------ from_samples

def test_time_history_from_samples_envelopes_and_checks():
    """TimeHistory.from_samples (what every integrator hands back): at Ω = 2 rad/s the radial
    output r(t) = 1 + t/10 sampled 64 times per revolution has per-revolution envelope
    max r over each revolution = 1 + (k+1)·π/10 − (one sample) and mean speed 2 (closed
    form); a revolution without samples has a NaN amplitude; bad shapes and non-finite samples
    are ValueErrors."""
    w = 2.0
    t = np.arange(3 * 64 + 1) * (2 * np.pi / w) / 64
    phi = w * t
    r = 1 + t / 10
    q = np.vstack([r * np.cos(phi), r * np.sin(phi)])
    kw = dict(dof_index=[0, 1], dof_labels=[(1, "uy"), (1, "uz")], outputs={"disc": [0, 1]})
    th = TimeHistory.from_samples(t, q, phi, np.full_like(t, w), stats={"nfev": 7}, **kw)
    s, a = th.envelope("disc")
    T = 2 * np.pi / w
    np.testing.assert_allclose(s, w, rtol=1e-12)
    np.testing.assert_allclose(a, 1 + (np.arange(1, 4) * T - T / 64) / 10, rtol=1e-12)
    assert th.nfev == 7 and th.njev == 0 and th.amplitude("disc") == pytest.approx(a[-1])
    sparse = TimeHistory.from_samples(t[[0, 10, -1]], q[:, [0, 10, -1]], phi[[0, 10, -1]],
                                      np.full(3, w), **kw)
    assert np.isnan(sparse.env_amplitude[0, 1:]).all() and np.isfinite(sparse.env_amplitude[0, 0])
    with pytest.raises(ValueError, match="q must be"):
        TimeHistory.from_samples(t, q[:, :-1], phi, np.full_like(t, w), **kw)
    bad = q.copy()
    bad[0, 5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        TimeHistory.from_samples(t, bad, phi, np.full_like(t, w), **kw)
    with pytest.raises(ValueError, match="output 'x'"):
        TimeHistory.from_samples(t, q, phi, np.full_like(t, w),
                                 **{**kw, "outputs": {"x": [0, 2]}})
