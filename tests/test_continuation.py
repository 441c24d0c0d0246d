"""Pseudo-arclength continuation (seed 3.18–3.23) and the Branch result.

* Duffing oscillators (test-local cubic springs) against their analytic frequency responses:
  an isotropic "Duffing rotor" f = −k₃|r|²r, whose circular synchronous orbit makes the one-
  harmonic balance exact — every branch point and both folds are checked on the analytic curve
  G(a, Ω²) = 0 (folds: ∂G/∂a = 0), with HBM and with shooting, stability by Hill and Floquet;
  and the classical 1-DOF Duffing against its one-harmonic response.
* Seed case A (γ_m = 0, h = 2) and the Fig. 4.41 case (h = 3, γ_m = 0.1): both folds passed and
  detected, the overhang unstable, Hill and Floquet agreeing on ≥ 20 points including both sides
  of each fold.
* Algebraic toy formulations: closed loops (folds passed without reversing), a pitchfork
  (branch point), a failing corrector (ds_min is reported, not silent), bounds, save/load/JSON.
"""
import json
import math

import numpy as np
import pytest

from windmill_fe.system.assembly import assemble
from windmill_fe.element import NonlinearElement
from windmill_fe.errors import ConvergenceError
from windmill_fe.io import load_model
from windmill_fe.model import Unbalance
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.results import load_result
from windmill_fe.solvers.base import Parameter, PeriodicFormulation, PeriodicSolution
from windmill_fe.solvers.continuation import (Branch, ContinuationWarning, continue_branch,
                                              solve_point)
from windmill_fe.solvers.shooting import Shooting

from test_shooting import jeffcott_problem

from windmill_fe.solvers import hbm  # noqa: E402
HarmonicBalance = hbm.HarmonicBalance


# ============================================================================ Duffing

class CubicSpring(NonlinearElement):
    """Test-local cubic spring on node 1: radial f = −k₃ |r|² r on (uy, uz) (``radial``) or the
    classical f = −k₃ u³ on uy only. ``refresh`` re-reads k₃ (for Parameter.element)."""

    type_name = "test_cubic_spring"

    def __init__(self, k3=1.0, radial=True):
        super().__init__({"k3": k3}, name="cubic")
        self.radial = radial
        self.refresh()

    def refresh(self):
        self.k3 = float(self.params["k3"])

    @property
    def nodes(self):
        return (1,)

    def dofs(self):
        return ((1, "uy"), (1, "uz"))

    def evaluate(self, u, v, phase, jacobian=True):
        k3 = self.k3
        nt = u.shape[1]
        if self.radial:
            r2 = u[0] ** 2 + u[1] ** 2
            f = -k3 * r2 * u
        else:
            f = np.zeros_like(u)
            f[0] = -k3 * u[0] ** 3
        if not jacobian:
            return f, None, None
        Ju = np.zeros((2, 2, nt))
        if self.radial:
            Ju[0, 0] = -k3 * (r2 + 2 * u[0] ** 2)
            Ju[1, 1] = -k3 * (r2 + 2 * u[1] ** 2)
            Ju[0, 1] = Ju[1, 0] = -2 * k3 * u[0] * u[1]
        else:
            Ju[0, 0] = -3 * k3 * u[0] ** 2
        return f, Ju, np.zeros((2, 2, nt))

    def force(self, u, v, phase):
        return self.evaluate(u, v, phase, False)[0]

    def jacobian(self, u, v, phase):
        return self.evaluate(u, v, phase)[1:]


ME, K3, C = 0.05, 1.0, 0.1  # unbalance m e, cubic stiffness, rotor damping (ζ = 0.05)


def duffing_problem(radial=True, k3=K3):
    """The shipped model's rotor alone (m = k = 1, c = 0.1) with unbalance m e = 0.05 and a
    cubic spring."""
    model = load_model("jeffcott_4dof")
    model.elements = [e for e in model.elements if e.name in ("rotor_mass", "rotor_shaft")]
    model.unbalances = [Unbalance(1, "shaft", ME, math.pi / 2)]
    model.outputs = {k: v for k, v in model.outputs.items() if k == "rotor"}
    el = CubicSpring(k3, radial)
    return NonlinearProblem(assemble(model), elements=[el], speed=1.0), el


def G(a, w, k3=K3, c=C, me=ME):
    """Exact amplitude equation of the Duffing rotor, r = a e^{i(Ωt+φ)}, w = Ω²:
    |1 + k₃a² − w + i c Ω| a = m e w  ⇔  (1 − me²/a²) w² − (2K − c²) w + K² = 0, K = 1 + k₃a²."""
    K = 1 + k3 * a * a
    return (1 - me * me / (a * a)) * w * w - (2 * K - c * c) * w + K * K


def G_a(a, w, k3=K3, me=ME):
    K = 1 + k3 * a * a
    return 2 * me * me * w * w / a ** 3 - 4 * k3 * a * w + 4 * K * k3 * a


def _amplitude_error(a, w):
    """Relative amplitude error implied by the residual of G: |G| / (|∂G/∂a| a)."""
    return np.abs(G(a, w)) / np.maximum(np.abs(G_a(a, w)) * a, 1e-300)


def _check_duffing_branch(br, tol=1e-9):
    a = br.amplitude("rotor")
    w = br.parameters ** 2
    assert np.max(_amplitude_error(a, w)) < tol
    folds = br.folds
    assert len(folds) == 2, br.events
    for f in folds:
        af, wf = f["amplitudes"]["rotor"], f["parameter"] ** 2
        K = 1 + K3 * af * af
        assert abs(G(af, wf)) / K ** 2 < 1e-8   # on the curve ...
        assert abs(G_a(af, wf)) / (4 * K * K3 * af) < 1e-5, f  # ... where dΩ/da = 0
    return folds


def test_duffing_rotor_hbm_passes_both_folds_on_the_analytic_curve():
    prob, _ = duffing_problem()
    hb = HarmonicBalance(prob, harmonics=[1])
    br = continue_branch(hb, 0.5, 2.0, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert br.parameters[-1] == pytest.approx(2.0)
    folds = _check_duffing_branch(br)
    # path order: up the resonance, turn back at the upper fold, forward again at the lower
    upper, lower = folds
    assert upper["parameter"] > lower["parameter"]
    assert np.all(br.residual_norms <= 1e-8)
    # the direction comes from the tangent: λ decreases only between the two folds
    i0, i1 = upper["index"], lower["index"]
    assert np.all(br.dlam_ds[:i0] > 0) and np.all(br.dlam_ds[i0:i1] < 0)
    assert np.all(br.dlam_ds[i1:] > 0)


@pytest.fixture(scope="module")
def duffing_shooting_branch():
    prob, _ = duffing_problem()
    sh = Shooting(prob, method="radau_iia", steps=128, segments=4)
    return continue_branch(sh, 0.5, 2.0, progress=False)


def test_duffing_rotor_shooting_with_floquet_marks_the_overhang_unstable(
        duffing_shooting_branch):
    br = duffing_shooting_branch
    assert br.status == "complete" and br.stop_reason == "completed"
    upper, lower = _check_duffing_branch(br, tol=1e-8)
    i0, i1 = upper["index"], lower["index"]
    assert br.stability_known
    assert np.all(br.stable[:i0]) and np.all(br.stable[i1:])
    assert not np.any(br.stable[i0:i1])
    sc = br.events_of("stability_change")
    assert len(sc) == 2
    assert [e["parameter"] for e in sc] == pytest.approx([upper["parameter"],
                                                         lower["parameter"]], abs=1e-12)
    # the fold is a multiplier +1 crossing: the leading multiplier is real there
    assert all("+1" in e["detail"] for e in sc)


def test_duffing_rotor_folds_agree_between_hbm_and_shooting(duffing_shooting_branch):
    prob, _ = duffing_problem()
    br_h = continue_branch(HarmonicBalance(prob, harmonics=[1]), 0.5, 2.0, progress=False,
                           stability=False)
    fh = [f["parameter"] for f in br_h.folds]
    fs = [f["parameter"] for f in duffing_shooting_branch.folds]
    np.testing.assert_allclose(fs, fh, rtol=1e-7)


def test_a_steep_start_deep_in_contact_takes_tens_of_points_not_hundreds():
    """The shipped Table 4.1 model over Ω 1.2 → 1.3, HBM H = 1 (exact for the circular rub):
    the start (Newton homotopy from the linear response) is deep in contact, where the
    amplitude grows 17× faster than Ω; the default largest step is a tenth of the branch
    length estimated from that first tangent (with a tenth of the Ω span, as before: 331
    points), so the branch takes < 60 points, each the algebraic equilibrium's (2.21–2.24)
    to 1e-8."""
    from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
    prob = NonlinearProblem(assemble(load_model("jeffcott_4dof")), speed=1.2)
    br = continue_branch(HarmonicBalance(prob, 1), 1.2, 1.3, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert 10 < br.n_points < 60
    jp = JeffcottParameters.from_problem(prob)
    for W, a in zip(br.parameters, br.amplitude("rotor")):
        ref = [abs(e.rotor) for e in forward_whirl(jp, W) if e.in_contact]
        assert min(abs(r - a) for r in ref) < 1e-8 * a


def test_classical_duffing_one_harmonic_response():
    """f = −k₃u³ on uy only: HBM with the fundamental alone solves exactly the one-harmonic
    equation (1 − Ω² + ¾k₃a²)² + (cΩ)² = (meΩ²/a)² (to 1e-9: points accepted at ‖R‖₂ ≤ 1e-12
    here; the default 2e-10 allows ~2e-9 in that equation)."""
    prob, _ = duffing_problem(radial=False, k3=4.0 / 3.0)
    hb = HarmonicBalance(prob, harmonics=[1])
    br = continue_branch(hb, 0.5, 2.0, progress=False, stability=False, tol=1e-12)
    X = np.array([hb.harmonics_of(y, lam)[0, 0] for y, lam in zip(br.states, br.parameters)])
    ay = np.abs(X)
    w = br.parameters ** 2
    lhs = ((1 - w + 0.75 * (4.0 / 3.0) * ay ** 2) ** 2 + C * C * w) * ay ** 2
    np.testing.assert_allclose(lhs, (ME * w) ** 2, rtol=1e-9)
    assert len(br.folds) == 2


def test_custom_parameter_continuation_in_the_cubic_stiffness():
    """λ = k₃ through Parameter.element (the element's ``refresh`` re-reads it), at Ω = 1.2:
    the amplitude follows the analytic curve with the roles of the unknowns swapped."""
    prob, el = duffing_problem()
    par = Parameter.element("cubic", "k3")
    hb = HarmonicBalance(prob, harmonics=[1], parameter=par, speed=1.2)
    br = continue_branch(hb, 0.1, 2.0, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert br.parameter_name == "cubic.k3"
    a = br.amplitude("rotor")
    for k3, ai in zip(br.parameters, a):
        assert abs(G(ai, 1.44, k3=k3)) / (1 + k3 * ai * ai) ** 2 < 1e-9


# ============================================================================ toy formulations

class Toy(PeriodicFormulation):
    """F(y, λ) = f(y, λ) for a scalar or small y, as a PeriodicFormulation."""

    method_name = "toy"

    def __init__(self, f, jac, n=1, guess=None, stable=None):
        self.f, self.jac, self.n_unknowns = f, jac, n
        self.parameter = Parameter("lam", "custom", lambda p, v: None)
        self._guess = guess
        self._stable = stable
        self.problem = None
        self.calls = 0

    def residual(self, y, lam):
        self.calls += 1
        return np.atleast_1d(self.f(np.asarray(y, float), lam))

    def jacobian(self, y, lam):
        Jy, Jl = self.jac(np.asarray(y, float), lam)
        return np.atleast_2d(Jy), np.atleast_1d(Jl)

    def initial_guess(self, lam):
        return np.asarray(self._guess(lam), float)

    def solution(self, y, lam, stability=True, iterations=0):
        st = None
        mult = None
        if stability and self._stable is not None:
            m = self._stable(y, lam)
            mult = np.atleast_1d(m)
            st = bool(np.max(np.abs(mult)) < 1)
        return PeriodicSolution(parameter=lam, speed=1.0, nu=1, method="toy", t=np.zeros(1),
                                q=np.atleast_2d(y).T[:1], stable=st, multipliers=mult,
                                outputs={"y": [0]}, parameter_name="lam")


def circle():
    return Toy(lambda y, l: y[0] ** 2 + l ** 2 - 1,
               lambda y, l: (2 * y, 2 * l), guess=lambda l: [math.sqrt(1 - l * l)])


def test_closed_loop_passes_both_folds_without_reversing():
    br = continue_branch(circle(), 0.0, 0.9, progress=False, stability=False, ds=0.05,
                         ds_max=0.1, lam_bounds=(-2, 2))
    assert br.status == "complete" and br.stop_reason == "closed_loop"
    folds = br.folds
    assert len(folds) == 2
    assert sorted(f["parameter"] for f in folds) == pytest.approx([-1.0, 1.0], abs=1e-8)
    # the whole circle was traversed once: arclength ≈ 2π
    assert br.arclength[-1] == pytest.approx(2 * np.pi, abs=0.15)
    assert np.all(np.abs(br.states[:, 0] ** 2 + br.parameters ** 2 - 1) < 1e-8)


def test_pitchfork_branch_point_on_the_trivial_branch():
    # F = λ y − y³: the trivial branch y = 0 crosses the parabola λ = y² at (0, 0)
    toy = Toy(lambda y, l: l * y - y ** 3, lambda y, l: (l - 3 * y ** 2, y),
              guess=lambda l: [0.0])
    br = continue_branch(toy, -1.0, 1.0, progress=False, stability=False, ds=0.07, ds_max=0.1)
    assert br.status == "complete" and br.stop_reason == "completed"
    bps = br.events_of("branch_point")
    assert len(bps) == 1 and bps[0]["parameter"] == pytest.approx(0.0, abs=0.1)
    assert not br.folds
    assert np.all(np.abs(br.states) < 1e-10)  # stayed on the trivial branch


def test_stability_change_events_carry_the_multiplier_type():
    # y = λ with "multiplier" −λ: crosses −1 at λ = 1 (period doubling)
    toy = Toy(lambda y, l: y - l, lambda y, l: (np.ones(1), -np.ones(1)),
              guess=lambda l: [l], stable=lambda y, l: -y[0])
    br = continue_branch(toy, 0.5, 1.5, progress=False, ds=0.05, ds_max=0.05)
    sc = br.events_of("stability_change")
    assert len(sc) == 1 and sc[0]["parameter"] == pytest.approx(1.0, abs=1e-3)  # interpolated
    assert "-1" in sc[0]["detail"] and sc[0]["to"] == "unstable"


def test_a_kink_of_the_branch_is_stepped_over_not_cut_to_ds_min():
    """F = y − 2 max(λ − ½, 0): the tangent turns by 63° at λ = ½ whatever the step (a kink,
    as a non-smooth contact law makes in the AFT residual where a sample enters contact).
    A turn from curvature shrinks with the step; this one does not, so after one halving the
    step is accepted instead of being cut to 4 ds_min (which took ~20 corrector calls per
    kink and then many tiny steps growing back): the branch is exact on both sides and
    costs a few dozen residual evaluations. A smooth sharp bend (a circle of radius 0.05)
    is still resolved: every turn between points stays below max_angle = 30°."""
    toy = Toy(lambda y, l: y - 2 * max(l - 0.5, 0.0),
              lambda y, l: (np.ones(1), -np.array([2.0 if l > 0.5 else 0.0])),
              guess=lambda l: [0.0])
    br = continue_branch(toy, 0.0, 1.0, progress=False, stability=False, ds=0.05, ds_max=0.1,
                         ds_min=1e-7)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert np.allclose(br.states[:, 0], 2 * np.maximum(br.parameters - 0.5, 0), atol=1e-12)
    # steps of ds_max = 0.1 in arclength: ~5 to the kink, 0.5·√5/0.1 ≈ 11 beyond it, plus the
    # start, one halving at the kink and the landing: 19 points, 44 calls; the previous rule
    # needed 36 points (cutting to ~1e-6 at the kink and growing back)
    assert br.n_points < 25 and toy.calls < 120
    assert np.diff(br.arclength).min() > 1e-3   # no step cut towards ds_min at the kink
    bend = Toy(lambda y, l: (y[0] - 0.05) ** 2 + (l - 0.5) ** 2 - 0.05 ** 2,
               lambda y, l: (2 * (y - 0.05), 2 * np.array([l - 0.5])),
               guess=lambda l: [0.05 - math.sqrt(max(0.05 ** 2 - (l - 0.5) ** 2, 0.0))])
    br = continue_branch(bend, 0.46, 0.54, progress=False, stability=False, ds=0.05,
                         ds_max=0.05, lam_bounds=(0.44, 0.56))
    t = np.stack([np.gradient(br.states[:, 0]), np.gradient(br.parameters)])
    turns = np.degrees(np.arccos(np.clip(np.sum(t[:, 1:] * t[:, :-1], axis=0) / (
        np.linalg.norm(t[:, 1:], axis=0) * np.linalg.norm(t[:, :-1], axis=0)), -1, 1)))
    assert br.n_points > 8 and turns.max() < 30


def test_a_kink_fold_is_located_at_the_corner_in_few_evaluations():
    """F = λ − 1 + 0.3 |y|: λ(s) turns at a corner (λ = 1, y = 0) where dλ/ds jumps from
    +0.29 to −0.29 without passing 0 (the folds of a kinked contact law). The secant search
    on dλ/ds = 0 cannot converge there and the Hermite estimate is off by 2e-3; the search
    recognises dλ/ds flat on both sides and reports the corner where the two sides' lines
    meet: λ = 1 to 1e-12, in fewer residual calls than 8 secant iterations take."""
    toy = Toy(lambda y, l: l - 1 + 0.3 * abs(y[0]),
              lambda y, l: (0.3 * np.sign(y), np.ones(1)),
              guess=lambda l: [-(1 - l) / 0.3])
    br = continue_branch(toy, 0.5, 0.9, progress=False, stability=False, ds=0.05, ds_max=0.1,
                         lam_bounds=(0.4, 1.2))
    assert br.status == "complete" and br.stop_reason == "bounds"
    assert br.parameters[-1] == pytest.approx(0.4)
    (fold,) = br.folds
    assert fold["located"] == "kink" and abs(fold["parameter"] - 1.0) < 1e-12
    assert toy.calls < 100   # 104 with the 8 secant iterations of the previous search


def ends_at_half():
    """y = λ up to λ = ½; the residual raises ConvergenceError beyond (no solution there)."""
    def f(y, l):
        if l > 0.5:
            raise ConvergenceError("no solution beyond 0.5", f"lam = {l}")
        return y - l
    return Toy(f, lambda y, l: (np.ones(1), -np.ones(1)), guess=lambda l: [l])


def test_an_object_that_is_no_formulation_is_refused_by_name():
    """The drivers call the hooks PeriodicFormulation declares: a duck-typed object is refused
    up front with a TypeError naming the driver and the base class, not an AttributeError from
    somewhere inside."""
    class Duck:
        n_unknowns = 1
    for driver, call in (("continue_branch", lambda d: continue_branch(d, 0.0, 1.0)),
                         ("solve_point", lambda d: solve_point(d, 0.0))):
        with pytest.raises(TypeError, match=f"{driver} needs a PeriodicFormulation"):
            call(Duck())


def test_solve_point_leaves_its_outcome_and_counts_in_the_formulation():
    """The status triple and the counters of PeriodicFormulation: a converged solve says so
    with its iterations and residual; a failed one carries the ConvergenceError's message; the
    evaluations are counted (each Newton iteration one residual + Jacobian, line-search trials
    residuals only)."""
    toy = circle()
    assert toy.last_status.status == "not run" and not toy.last_status.success
    y, info = solve_point(toy, 0.6)
    st = toy.last_status
    assert st.success and st.status == "converged"
    assert f"{info['iterations']} iterations" in st.message and "lam = 0.6" in st.message
    assert y[0] == pytest.approx(0.8, abs=1e-12)
    assert toy.counters["jacobians"] == info["iterations"] + 1   # the start + each iterate
    nothing = Toy(lambda y, l: y ** 2 + 1, lambda y, l: (2 * y, np.zeros(1)),
                  guess=lambda l: [1.0])
    with pytest.raises(ConvergenceError) as err:
        solve_point(nothing, 0.0)
    st = nothing.last_status
    assert not st.success and st.status == "failed" and st.message == str(err.value)


def test_failing_corrector_stops_at_ds_min_with_a_warning():
    toy = ends_at_half()
    with pytest.warns(ContinuationWarning, match="ds_min"):
        br = continue_branch(toy, 0.0, 1.0, progress=False, stability=False, ds=0.1,
                             ds_min=1e-4)
    assert br.status == "ds_min" and "lam = 0.5" in br.message.replace("lam = 0.49", "lam = 0.5")
    assert br.parameters[-1] == pytest.approx(0.5, abs=1e-3)


def test_bounds_landing_and_reverse_direction():
    toy = Toy(lambda y, l: y - l ** 2, lambda y, l: (np.ones(1), -2 * np.array([l])),
              guess=lambda l: [l * l])
    br = continue_branch(toy, 2.0, 0.25, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert br.parameters[0] == 2.0 and br.parameters[-1] == 0.25  # landed exactly
    assert np.all(np.diff(br.parameters) < 0)


def test_start_point_that_does_not_converge_raises():
    toy = Toy(lambda y, l: y ** 2 + 1, lambda y, l: (2 * y, np.zeros(1)), guess=lambda l: [1.0])
    with pytest.raises(ConvergenceError, match="lam = 0"):
        continue_branch(toy, 0.0, 1.0, progress=False)
    with pytest.raises(ConvergenceError):
        solve_point(toy, 0.0)


def test_branch_save_load_json_and_plot(tmp_path, duffing_shooting_branch):
    br = duffing_shooting_branch
    p = br.save(tmp_path / "branch.npz")
    back = Branch.load(p)
    assert back == br and isinstance(load_result(p), Branch)
    doc = json.loads(br.to_json())
    assert set(doc) >= {"points", "events"}
    assert set(doc["points"][0]) >= {"parameter", "amplitudes", "stable", "residual_norm"}
    assert set(doc["points"][0]["amplitudes"]) == {"rotor"}
    kinds = [e["kind"] for e in doc["events"]]
    assert kinds.count("fold") == 2 and set(kinds) <= {"fold", "branch_point",
                                                       "stability_change"}
    assert all(set(e) >= {"kind", "parameter"} for e in doc["events"])
    assert doc["points"][0]["stable"] is True
    fig = br.plot("rotor")
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("speed") and len(ax.lines) >= 4
    fig.savefig(tmp_path / "branch.png")


# ============================================================================ seed cases

def _hill_floquet(prob, br, hb, sh, indices):
    """(Hill stable, Floquet stable, ρ) at the branch points ``indices``."""
    from windmill_fe.solvers.stability import hill_stability
    out = []
    for i in indices:
        y, lam = br.states[i], br.parameters[i]
        hr = hill_stability(hb, y, lam)
        sol = hb.solution(y, lam, stability=False)
        ys = sh.state_from_solution(sol)
        fl = sh.solve(lam, ys, tol=1e-9)
        out.append((hr.stable, fl.stable, float(np.max(np.abs(fl.multipliers))), lam))
    return out


def _pick(br, n_each_side=3, n_total=14):
    """≥ n_total indices: n_each_side points on both sides of every fold, plus spread points."""
    idx = set()
    for f in br.folds:
        i = f["index"]
        for k in range(1, n_each_side + 1):
            idx.update({max(i - k, 0), min(i - 1 + k, br.n_points - 1)})
    rest = np.linspace(0, br.n_points - 1, n_total).astype(int)
    idx.update(rest.tolist())
    return sorted(idx)


@pytest.mark.parametrize("case", [
    pytest.param(dict(gamma_m=0.0, h=2.0, folds=(1.578735, 1.409384)), id="caseA"),
    pytest.param(dict(gamma_m=0.1, h=3.0, folds=(1.441269, 1.216733)), id="fig4.41"),
])
def test_seed_cases_folds_overhang_and_hill_vs_floquet(case):
    prob = jeffcott_problem(case["gamma_m"], case["h"], law="smooth_linear", speed=0.2)
    hb = HarmonicBalance(prob, harmonics=[1])
    br = continue_branch(hb, 0.2, 3.0, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert np.all(br.residual_norms <= 1e-8)
    folds = br.folds
    assert len(folds) == 2
    np.testing.assert_allclose([f["parameter"] for f in folds], case["folds"], atol=2e-6)
    sh = Shooting(prob, method="radau_iia", steps=128, segments=4)
    idx = _pick(br)
    assert len(idx) >= 20
    res = _hill_floquet(prob, br, hb, sh, idx)
    i0, i1 = folds[0]["index"], folds[1]["index"]
    for i, (hill, floq, rho, lam) in zip(idx, res):
        assert hill == floq, (lam, hill, floq, rho)
        assert floq == (not (i0 <= i < i1)), (i, lam, rho)  # overhang unstable, rest stable
    # both sides of each fold were tested
    for f in folds:
        assert f["index"] - 1 in idx and f["index"] in idx


@pytest.mark.slow
@pytest.mark.parametrize("case", [
    pytest.param(dict(gamma_m=0.0, h=2.0, folds=(1.578735, 1.409384)), id="caseA"),
    pytest.param(dict(gamma_m=0.1, h=3.0, folds=(1.441269, 1.216733)), id="fig4.41"),
])
def test_seed_cases_shooting_continuation_with_floquet(case):
    """The whole branch by shooting (Floquet stability at every point): folds equal HBM's, the
    overhang (and only it) unstable, a stability change at each fold."""
    prob = jeffcott_problem(case["gamma_m"], case["h"], law="smooth_linear", speed=0.2)
    sh = Shooting(prob, method="radau_iia", steps=128, segments=8)
    br = continue_branch(sh, 0.2, 3.0, progress=False)
    assert br.status == "complete" and br.stop_reason == "completed"
    folds = br.folds
    np.testing.assert_allclose([f["parameter"] for f in folds], case["folds"], atol=2e-6)
    i0, i1 = folds[0]["index"], folds[1]["index"]
    assert not np.any(br.stable[i0:i1]) and np.all(br.stable[:i0]) and np.all(br.stable[i1:])
    assert len(br.events_of("stability_change")) == 2


# ============================================================================ CLI

# the shipped contact `rub` (elements[3] of jeffcott_4dof.yaml) via --set: h = 3, smooth law
RUB_SET = ["--set", "elements[3].clearance=3.0", "--set", "elements[3].law=smooth_linear"]


@pytest.fixture
def rub_model():
    """Command-line arguments naming the shipped jeffcott_4dof model with its ring contact
    ``rub`` at h = 3, smooth_linear law (k_c = 20, μ = 0.1 as shipped)."""
    return ["jeffcott_4dof", *RUB_SET]


def _cli(argv, capsys):
    from windmill_fe.cli.nonlinear import main
    rc = main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_continue_json_keys(rub_model, capsys):
    rc, out, err = _cli(["continue", *rub_model, "--method", "hbm", "--param", "speed",
                         "--from", "0.2", "--to", "3", "--harmonics", "1", "--no-stability",
                         "--set", "elements[2].mass=0.1", "--json"], capsys)
    assert rc == 0, err
    doc = json.loads(out)
    assert set(doc) >= {"points", "events"}
    p = doc["points"][0]
    assert set(p) >= {"parameter", "amplitudes", "stable", "residual_norm"}
    assert set(p["amplitudes"]) == {"rotor", "stator"} and p["parameter"] == 0.2
    assert doc["points"][-1]["parameter"] == pytest.approx(3.0)
    folds = [e for e in doc["events"] if e["kind"] == "fold"]
    assert [round(e["parameter"], 5) for e in folds] == [1.44127, 1.21673]
    assert all(set(e) >= {"kind", "parameter"} for e in doc["events"])


def test_cli_continue_text_with_stability_and_shooting(rub_model, capsys, tmp_path):
    rc, out, err = _cli(["continue", *rub_model, "--method", "shooting", "--from", "0.5",
                         "--to", "0.7", "--set", "elements[2].mass=0.1", "--max-points", "4",
                         "-o", str(tmp_path / "b.npz"), "--plot", str(tmp_path / "b.png")],
                        capsys)
    assert rc == 3, err  # stopped by --max-points before 0.7: exit 3, the branch still written
    assert "shooting branch in speed" in out and "stable" in out
    assert (tmp_path / "b.npz").exists() and (tmp_path / "b.png").exists()
    assert Branch.load(tmp_path / "b.npz").n_points == 4


def test_cli_search_and_errors(rub_model, capsys):
    rc, out, err = _cli(["search", *rub_model, "--speed", "7", "--starts", "8", "--harmonics",
                         "1", "--set", "elements[2].mass=0.1", "--json"], capsys)
    assert rc == 0, err
    doc = json.loads(out)
    # 8 random starts + the linear response + the seeds (equilibria, clearance-scaled orbits)
    assert doc["parameter"] == 7.0 and doc["n_starts"] > 9
    assert doc["n_converged"] + doc["n_failed"] == doc["n_starts"]
    assert any(s["amplitudes"]["stator"] == 0.0 for s in doc["solutions"])
    assert all(set(s) >= {"amplitudes", "stable", "residual_norm", "count"}
               for s in doc["solutions"])
    rc, out, err = _cli(["continue", *rub_model, "--param", "rub.nope", "--from", "0.1",
                         "--to", "0.2"], capsys)
    assert rc == 2 and "no parameter 'nope'" in err


def test_cli_subharmonic_defaults_and_inconsistent_harmonics(capsys):
    """`continue --subharmonic NU` keeps 5 engine orders by default (harmonics 0..5ν of Ω/ν),
    so the unbalance's k = ν is retained and the T-periodic Table 4.1 rub orbit comes out as
    with ν = 1 (same amplitudes to 1e-8, stable — the Hill basis counts engine orders); a
    harmonic set without k = ν is refused with exit code 2 naming the options (no
    traceback)."""
    base = ["continue", "jeffcott_4dof", "--from", "1.0", "--to", "1.02", "--max-points", "3",
            "--json"]
    rc, out, err = _cli(base, capsys)
    assert rc == 3, err  # --max-points 3 stops before 1.02: exit 3 with the partial branch
    one = json.loads(out)["points"]
    rc, out, err = _cli(base + ["--subharmonic", "2"], capsys)
    assert rc == 3, err
    two = json.loads(out)["points"]
    assert [p["stable"] for p in two] == [p["stable"] for p in one] == [True] * 3
    for a, b in zip(one, two):
        assert b["parameter"] == pytest.approx(a["parameter"], rel=1e-12)
        assert b["amplitudes"]["rotor"] == pytest.approx(a["amplitudes"]["rotor"], rel=1e-8)
    rc, out, err = _cli(base + ["--subharmonic", "4", "--harmonics", "3"], capsys)
    assert rc == 2 and "--harmonics/--subharmonic" in err and "k = nu |ratio| = 4" in err
    assert "Traceback" not in err


def test_cli_shooting_reduces_an_fe_model_and_starts_deep_in_contact(capsys):
    """`continue --method shooting` on the 166-DOF rig reduces it by default (Craig–Bampton:
    the 4 contact DOFs + 20 fixed-interface modes; the physical model's fixed Radau IIA steps
    stall on its stiff high modes) and says so in the JSON (`coordinates`); the amplitudes
    equal the physical HBM's (condensed: exact) to the basis truncation (1e-6, measured
    ~2e-7) at a start in contact (17.5 Hz, 2.35 mm > the 2.2 mm gap). `--modes` with HBM
    exits 2. `continue jeffcott_4dof --from 1.2` (the linear orbit 1.6 gaps wide) starts by
    the HBM homotopy instead of failing."""
    from windmill_fe.system.assembly import assemble
    from windmill_fe.io import load_model
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    rc, out, err = _cli(["continue", "rig_setup_A", "--method", "shooting", "--from", "17.5Hz",
                         "--to", "17.6Hz", "--max-points", "2", "--no-stability", "--json"],
                        capsys)
    assert rc == 3, err  # --max-points 2 stops before 17.6 Hz: exit 3 with the partial branch
    doc = json.loads(out)
    assert doc["coordinates"] == "Craig–Bampton (20 modes + 4 boundary DOFs)"
    prob = NonlinearProblem(assemble(load_model("rig_setup_A")), speed=100.0)
    hb = HarmonicBalance(prob, 5)
    for p in doc["points"]:
        ref = hb.solve(p["parameter"], stability=False).amplitude("rotor")
        assert ref > 2.2e-3 and abs(p["amplitudes"]["rotor"] / ref - 1) < 1e-6
    rc, out, err = _cli(["continue", "rig_setup_A", "--modes", "10", "--from", "15Hz", "--to",
                         "16Hz"], capsys)
    assert rc == 2 and "--modes applies to --method shooting" in err
    rc, out, err = _cli(["continue", "jeffcott_4dof", "--from", "1.2", "--to", "1.21",
                         "--json"], capsys)
    assert rc == 0, err
    # the stable full-annular-rub state of the algebraic equilibrium (test_hbm's cold start)
    assert json.loads(out)["points"][0]["amplitudes"]["rotor"] == pytest.approx(4.50675,
                                                                                 rel=1e-5)
