"""Where a continuation ends and what it reports there (issue 14 items 4, 5, 7; issue 15.3).

* The Branch ``status`` contract: 'complete' | 'ds_min' | 'max_points' | 'interrupted' |
  'failed', with ``message`` naming where, saved/loaded and in the JSON; older files load as
  'complete'; a forced early stop of each kind gives its status and the partial branch.
* Arguments that would make the loop endless (inf/NaN ends or steps, ds_max <= 0, …) are
  refused up front, naming the argument.
* Folds on the kinked contact law of the NLvib / pyHarm peer case (2-DOF chain, unilateral
  spring, benchmarks/periodic.py): exactly the two physical turning points — the grazing
  corner at the linear response's grazing speed (closed form) and the smooth fold (the
  regularized law's) — not the dozen sign flips of the tangent's dλ/ds.
* Multipliers: a real multiplier through −1 is a period doubling whatever the truncation's
  imaginary part; stability changes located on the critical multiplier, against shooting's
  Floquet multipliers (case D, ν = 1).
* The rig set-ups A and D get through their grazing points (slow).
"""
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from windmill_fe.results import load_result
from windmill_fe.solvers import branch_events
from windmill_fe.solvers.continuation import Branch, ContinuationWarning, continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance

from test_continuation import Toy, ends_at_half
from test_shooting import jeffcott_problem

REPO = Path(__file__).resolve().parents[1]


def line_toy(**kw):
    """y = λ: a straight branch, every corrector converges in one update."""
    return Toy(lambda y, l: y - l, lambda y, l: (np.ones(1), -np.ones(1)),
               guess=lambda l: [l], **kw)


# ============================================================================ status contract

def test_complete_branch_status_message_json_and_round_trip(tmp_path):
    br = continue_branch(line_toy(), 0.0, 1.0, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "completed" and br.complete
    assert "lam = 1" in br.message
    doc = json.loads(br.to_json())
    assert doc["status"] == "complete" and doc["message"] == br.message
    back = Branch.load(br.save(tmp_path / "b.npz"))
    assert back == br and back.status == "complete" and back.stop_reason == "completed"


def test_old_files_load_as_complete(tmp_path):
    """A file written before the contract (status 'completed' / 'bounds' / '' in its
    metadata) loads as status 'complete' with the old value as stop_reason."""
    br = continue_branch(line_toy(), 0.0, 1.0, progress=False, stability=False)
    for old, reason in (("completed", "completed"), ("bounds", "bounds"), ("", "completed")):
        br.status, br.stop_reason = old, ""
        path = br.save(tmp_path / f"old_{old or 'empty'}.npz")
        back = load_result(path)
        assert back.status == "complete" and back.stop_reason == reason
    with pytest.raises(ValueError, match="status"):
        Branch(**{**{f.name: getattr(back, f.name) for f in dataclasses.fields(back)},
                  "status": "finished", "stop_reason": ""})


def test_max_points_stop_says_where_and_warns():
    with pytest.warns(ContinuationWarning, match="max_points"):
        br = continue_branch(line_toy(), 0.0, 1.0, progress=False, stability=False,
                             max_points=5, ds=0.01, ds_max=0.01)
    assert br.status == "max_points" and br.n_points == 5 and not br.complete
    assert f"lam = {br.parameters[-1]:.8g}" in br.message


def test_ds_min_stop_keeps_the_partial_branch(tmp_path):
    with pytest.warns(ContinuationWarning, match="ds_min"):
        br = continue_branch(ends_at_half(), 0.0, 1.0, progress=False, stability=False, ds=0.1,
                             ds_min=1e-4)
    assert br.status == "ds_min" and br.n_points > 3
    assert json.loads(br.to_json())["status"] == "ds_min"
    assert Branch.load(br.save(tmp_path / "partial.npz")).status == "ds_min"


def test_keyboard_interrupt_returns_the_partial_branch():
    calls = {"n": 0}

    def f(y, l):
        calls["n"] += 1
        if calls["n"] > 25:
            raise KeyboardInterrupt
        return y - l
    toy = Toy(f, lambda y, l: (np.ones(1), -np.ones(1)), guess=lambda l: [l])
    br = continue_branch(toy, 0.0, 1.0, progress=False, stability=False, ds=0.01,
                         ds_max=0.01)
    assert br.status == "interrupted" and 2 < br.n_points < 30
    assert "interrupted" in br.message and f"{br.parameters[-1]:.8g}" in br.message
    np.testing.assert_allclose(br.states[:, 0], br.parameters, atol=1e-12)  # all converged


def test_a_solver_error_mid_branch_is_status_failed_with_the_partial_branch():
    """A linear-algebra failure inside the loop (a singular factorization raises
    RuntimeError in SuperLU, LinAlgError in LAPACK) ends the branch with status 'failed' and
    the reason, the points before it kept."""
    toy = line_toy(stable=lambda y, l: np.array([0.5]) if l < 0.3 else np.linalg.inv(
        np.zeros((2, 2))))
    with pytest.warns(ContinuationWarning, match="LinAlgError"):
        br = continue_branch(toy, 0.0, 1.0, progress=False, ds=0.05, ds_max=0.05)
    assert br.status == "failed" and "LinAlgError" in br.message
    assert br.n_points >= 5 and br.parameters[-1] < 0.3


@pytest.mark.parametrize("kw, name", [
    (dict(lam1=math.inf), "lam1"), (dict(lam1=math.nan), "lam1"), (dict(lam0=-math.inf), "lam0"),
    (dict(ds=math.nan), "ds"), (dict(ds=math.inf), "ds"), (dict(ds=0.0), "ds"),
    (dict(ds_max=0.0), "ds_max"), (dict(ds_max=-1.0), "ds_max"), (dict(ds_min=math.nan), "ds_min"),
    (dict(ds_min=0.5, ds_max=0.1), "ds_min"), (dict(max_points=0), "max_points"),
    (dict(max_points=2.5), "max_points"), (dict(tol=math.nan), "tol"),
    (dict(max_iterations=0), "max_iterations"), (dict(lam_scale=0.0), "lam_scale"),
    (dict(max_angle=0.0), "max_angle"), (dict(lam_bounds=(0.0, math.inf)), "lam_bounds"),
    (dict(fold_tol=math.nan), "fold_tol"), (dict(lam1=1e308, lam0=-1e308), "lam"),
])
def test_arguments_that_would_never_end_are_refused_up_front(kw, name):
    """(issue 15.3: `--to inf` and `--ds nan` looped forever, ds < ds_min never true)."""
    toy = line_toy()
    args = {"lam0": 0.0, "lam1": 1.0, **kw}
    lam0, lam1 = args.pop("lam0"), args.pop("lam1")
    with pytest.raises(ValueError, match=name):
        continue_branch(toy, lam0, lam1, progress=False, stability=False, **args)
    assert toy.calls == 0   # refused before any evaluation


# ============================================================================ folds

def test_turning_points_need_a_retreat_larger_than_the_tolerance():
    lam = np.array([0.0, 1.0, 2.0, 1.99, 2.01, 3.0, 2.0, 1.0, 1.5, 0.5])
    turns = branch_events.turning_points(lam, 0.1)
    assert [(k, d) for k, d, _, _ in turns] == [(5, 1.0), (7, -1.0), (8, 1.0)]
    assert len(branch_events.turning_points(lam, 0.005)) == 5


def _peer(eps):
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        from periodic import _peer_linear_force
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    prob, F = _peer_linear_force(eps)
    hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
    return continue_branch(hb, 0.8, 0.5, progress=False, stability=False)


def _grazing_speed():
    """Ω where the linear response of the peer chain (M = I, K = [[1, −1], [−1, 2]],
    D = 0.03 K, 0.1 cos Ωt on DOF 2) has |q1| = the gap 1 (closed form)."""
    K = np.array([[1.0, -1.0], [-1.0, 2.0]])
    F = np.array([0.0, 0.1])

    def q1(w):
        return abs(np.linalg.solve(K - w * w * np.eye(2) + 1j * w * 0.03 * K, F)[0])
    return brentq(lambda w: q1(w) - 1.0, 0.6, 0.7, xtol=1e-14)


def test_peer_case_kinked_law_has_exactly_the_two_physical_folds():
    """The kinked law max(q − 1, 0): the tangent's dλ/ds flips sign 22 times (the AFT's
    Jacobian jumps where a sample enters contact) but λ turns back twice. Old code: 12 folds.
    The grazing fold is at the closed-form grazing speed (1e-6: the corner located by the
    corrector's tolerance, measured 6e-8) and labelled grazing; the smooth fold agrees with
    the regularized law's (ε = 3e-3 of the gap) to 5e-5 (the regularization and the AFT
    sampling of the kink move it by ~1.5e-5 over ε = 1e-4…3e-3, measured)."""
    br = _peer(0.0)
    assert br.status == "complete"
    assert np.count_nonzero(np.diff(np.sign(br.dlam_ds))) > 10   # the noisy tangent is there
    folds = br.folds
    assert len(folds) == 2, [f["parameter"] for f in folds]
    graze, smooth = sorted(folds, key=lambda f: f["parameter"])
    assert abs(graze["parameter"] - _grazing_speed()) < 1e-6
    assert graze["grazing"] is True and smooth["grazing"] is False
    (ref_graze, ref_fold) = sorted(f["parameter"] for f in _peer(3e-3).folds)
    assert abs(smooth["parameter"] - ref_fold) < 5e-5
    # every dropped sign flip is kept for inspection, none is a turning point
    assert len(br.minor_events) >= 10 and "minor_events" in br.message
    doc = json.loads(br.to_json())
    # in path order (Ω from 0.8 down): the grazing corner first, then the smooth fold
    assert [e.get("grazing") for e in doc["events"] if e["kind"] == "fold"] == [True, False]


def test_fold_candidates_are_located_only_where_they_can_be_reported(monkeypatch):
    """Issue 17: on the kinked peer case 20 of the 22 sign flips of dλ/ds are no turn of the
    branch; locating each by refine_fold cost ~290 of the 1 047 evaluations. Deferred to the
    end and located only where confirm_folds can keep them, the reported folds are the same
    to the last digit (index, parameter, how located, grazing) as when every candidate is
    located at once (the old behaviour, forced here by detect_events without its deferred
    list), with at least 200 evaluations fewer (measured 1 047 → 758; old code: equal)."""
    from windmill_fe.solvers import continuation
    lazy = _peer(0.0)
    eager_detect = continuation.detect_events

    def detect_now(*args, **kw):
        kw.pop("deferred", None)
        return eager_detect(*args, **kw)
    monkeypatch.setattr(continuation, "detect_events", detect_now)
    eager = _peer(0.0)

    def key(br):
        return [(f["index"], f["parameter"], f["located"], f["grazing"]) for f in br.folds]
    assert key(lazy) == key(eager) and len(key(lazy)) == 2
    np.testing.assert_array_equal(lazy.parameters, eager.parameters)   # the same points
    assert len(lazy.minor_events) == len(eager.minor_events) and lazy.message == eager.message
    assert lazy.n_evaluations <= eager.n_evaluations - 200, (lazy.n_evaluations,
                                                             eager.n_evaluations)


def test_smooth_law_peer_case_keeps_two_smooth_folds():
    br = _peer(1e-3)
    assert len(br.folds) == 2 and not any(f["grazing"] for f in br.folds)


# ============================================================================ multipliers

def test_real_multiplier_through_minus_one_is_period_doubling_not_neimark_sacker():
    """Hill on a kinked law gives the multiplier through −1 a small imaginary part from the
    truncation (angle 3.129 rad here; the old angle rule said Neimark–Sacker for 3.07–3.14):
    no conjugate partner among the multipliers, so it is real. A genuine complex pair at the
    same angle has its partner."""
    classify_multiplier = branch_events.classify_multiplier
    crit = -1.07446 - 0.01366j
    others = np.array([0.3 + 0.1j, 0.3 - 0.1j, -0.95 + 0.0j])
    assert classify_multiplier(crit, np.r_[crit, others]) == "period_doubling"
    assert classify_multiplier(crit, np.r_[crit, np.conj(crit), others]) == "neimark_sacker"
    assert classify_multiplier(1.02 + 0.003j, [1.02 + 0.003j, 0.5]) == "real_plus_one"
    assert classify_multiplier(-1.2 + 0j) == "period_doubling"
    assert classify_multiplier(0.2 + 1.1j, [0.2 + 1.1j, 0.2 - 1.1j]) == "neimark_sacker"


def test_stability_change_is_located_on_the_multiplier_not_interpolated():
    """Multiplier −λ³: crosses −1 at λ = 1 exactly. Interpolating log ρ between the two points
    around it misses by ~1e-4 at these steps; the secant on the multiplier along the branch
    finds it to 1e-6 (its stopping rule |log ρ| ≤ 1e-6)."""
    toy = line_toy(stable=lambda y, l: np.array([-y[0] ** 3, 0.2]))
    br = continue_branch(toy, 0.5, 1.5, progress=False, ds=0.07, ds_max=0.07)
    (sc,) = br.events_of("stability_change")
    assert abs(sc["parameter"] - 1.0) < 1e-6 and sc["located"] == "secant"
    assert sc["bifurcation"] == "period_doubling" and "-1" in sc["detail"]
    assert sc["to"] == "unstable"


@pytest.fixture(scope="module")
def case_d1():
    """Case D (γ_m = 0, stator offset 1, linear law, h = 2), the period-1 orbit."""
    return jeffcott_problem(0.0, 2.0, law="linear", speed=2.5, stator_offset=1.0)


def _floquet(prob, speed):
    from windmill_fe.solvers.continuation import solve_point
    from windmill_fe.solvers.shooting import Shooting
    sh = Shooting(prob, nu=1, method="DOP853", rtol=1e-11, segments=8)
    y, _ = solve_point(sh, speed)
    mu = sh.solution(y, speed, True).multipliers
    return mu[np.argmax(np.abs(mu))]


def test_case_d_period_doubling_by_hbm_agrees_with_shooting_floquet(case_d1):
    """Case D's period-1 orbit loses stability by a real multiplier through −1 (shooting:
    −1.026 at Ω = 2.66, −0.958 at 2.68 — a PD between them). HBM H = 10 with Hill: one
    stability change, a period doubling (old code: 'Neimark-Sacker' at angle ~3.1), located
    within shooting's bracket. HBM H = 5 at Ω = 2.64: unstable through a real multiplier
    < −1 as shooting says (−1.075; old code: 'stable', |μ| = 0.89 at the default Hill basis,
    the kinked law's exponents unconverged)."""
    mu_a, mu_b = _floquet(case_d1, 2.66), _floquet(case_d1, 2.68)
    assert mu_a.real < -1 < mu_b.real and abs(mu_a.imag) < 1e-8
    hb = HarmonicBalance(case_d1, harmonics=10, nu=1)
    br = continue_branch(hb, 2.4, 2.9, progress=False)
    (sc,) = br.events_of("stability_change")
    assert sc["bifurcation"] == "period_doubling" and "period doubling" in sc["detail"]
    assert 2.66 < sc["parameter"] < 2.68
    h5 = HarmonicBalance(case_d1, harmonics=5, nu=1)
    sol = h5.solve(2.64)
    mu = sol.exponents[np.argmax(sol.exponents.real)]
    mult = np.exp(mu * sol.period)
    ref = _floquet(case_d1, 2.64)
    assert not sol.stable and ref.real < -1
    assert mult.real < -1 and abs(mult.imag) < 1e-6 * abs(mult)


# ============================================================================ rig set-ups

def _rig_branch(name, f0, f1, stability=True):
    import windmill_fe as wf
    from windmill_fe.problem.nonlinear import NonlinearProblem
    model = wf.load_model(name)
    prob = NonlinearProblem(wf.assemble(model), speed=model.reference_speed)
    hb = HarmonicBalance(prob, harmonics=5)   # the CLI's default for ν = 1
    return continue_branch(hb, 2 * np.pi * f0, 2 * np.pi * f1, progress=False,
                           stability=stability)


@pytest.mark.slow
def test_rig_setup_a_gets_through_its_grazing_point():
    """`windmill continue rig_setup_A --from 12Hz --to 25Hz` stopped at ds_min at 18.06 Hz (a
    kink-fold: the circular orbit grazes the linear law and the branch turns back onto the
    out-of-contact response). Now complete, with the smooth fold near 19.3 Hz and the grazing
    fold where the disc amplitude equals the clearance 2.2 mm (to 1e-6 relative: the branch
    points are exact and the steps towards the corner fall to ~ds_min)."""
    br = _rig_branch("rig_setup_A", 12.0, 25.0)
    assert br.status == "complete" and br.stop_reason == "completed"
    assert br.parameters[-1] == pytest.approx(2 * np.pi * 25)
    folds = sorted(br.folds, key=lambda f: f["parameter"])
    assert len(folds) == 2
    graze, smooth = folds
    assert graze["grazing"] and not smooth["grazing"]
    i = graze["index"]
    amp = br.amplitude("rotor")
    # the last point before the corner: at the gap to 1e-5 (the steps there fell to ~ds_min)
    assert abs(amp[i - 1] - 2.2e-3) < 1e-5 * 2.2e-3
    assert 18.0 < graze["parameter"] / (2 * np.pi) < 18.1 < 19.2 < smooth["parameter"] / (
        2 * np.pi) < 19.4


@pytest.mark.slow
def test_rig_setup_d_gets_past_16_3_hz():
    """rig_setup_D (stator offset 0.4 mm) stopped at ds_min at 16.3 Hz, at two corners of
    the branch where intermittent contact starts; they are crossed now. The branch then
    rises to a cusp-like fold at 18.10 Hz and comes back to 12 Hz (status complete, left
    through the start bound): the out-of-contact branch above the resonance is not
    connected to it in this HBM (H = 5). Without stability: Hill on the FE model's
    Craig–Bampton basis (1.8 s a point) would make this 5 minutes; the corners do not depend
    on it."""
    br = _rig_branch("rig_setup_D", 12.0, 30.0, stability=False)
    assert br.status == "complete" and br.stop_reason == "bounds"
    assert br.parameters.max() / (2 * np.pi) > 18.0
    corners = [f["parameter"] / (2 * np.pi) for f in br.folds if f["grazing"]]
    assert sum(16.3 < f < 16.33 for f in corners) == 2 and any(18.0 < f < 18.2 for f in corners)


def test_close_turning_points_each_get_their_own_fold():
    """Two turns a few points apart (λ up to 1, down to 0.9, up to 2) and a candidate fold
    (a sign change of dλ/ds) only at the first: that fold is not taken again for the second
    turn (which would move it to λ = 0.9); the second gets its own fold at its extremal
    point."""
    lam = [0.0, 0.5, 1.0, 0.95, 0.9, 1.5, 2.0]
    dlam = [1.0, 1.0, 0.1, -1.0, -0.5, 1.0, 1.0]
    events = [{"kind": "fold", "index": 3, "parameter": 1.001, "located": "secant"}]
    keep, minor = branch_events.confirm_folds(events, lam, dlam, 0.01)
    assert [e["parameter"] for e in keep] == [1.001, 0.9] and not minor
    assert keep[1]["located"] == "extremum" and keep[1]["index"] == 5
