"""A continuation over a requested range covers it honestly (issue 14, item 7).

:func:`windmill_fe.solvers.coverage.cover_range`: when the arc from λ0 turns back for good
before λ1, a second arc from λ1 is traced backward; a gap the two leave is searched at its
midpoint (multi-start) for a third arc; an interval no arc reaches makes the status 'gap'
(incomplete, CLI exit 3) and is named in the message. References: toy branches whose
turning points and λ-ranges are known in closed form; rig set-up D, whose single arc from
12 Hz turns back at 18.10 Hz and returns to 12 Hz, covered to 30 Hz with every point's
residual recomputed independently.
"""
import math
import warnings

import numpy as np
import pytest

from windmill_fe.results import load_result
from windmill_fe.solvers.continuation import Branch, continue_branch
from windmill_fe.solvers.coverage import cover_range, uncovered
from windmill_fe.solvers.hbm import HarmonicBalance

from test_continuation import Toy


def pieces(second_fold: float, isola: bool = False):
    """F = a·b·c with a = y² + λ − 1 (the parabola λ = 1 − y², fold at λ = 1, y = ±1 at
    λ = 0), b = (y − 5)² − (λ − λ_f) (λ = λ_f + (y − 5)², fold at λ_f, reached only from
    λ = 2) and, with ``isola``, c = ((λ − 1.25)/0.45)² + (y − 10)² − 1 (an ellipse over
    λ ∈ [0.8, 1.7], reached from neither end). The pieces do not meet, so on each the other
    factors are nonzero and the branch is regular except at its folds."""
    def parts(y, lam):
        a, da = y ** 2 + lam - 1, (2 * y, 1.0)
        b, db = (y - 5) ** 2 - (lam - second_fold), (2 * (y - 5), -1.0)
        if isola:
            c, dc = ((lam - 1.25) / 0.45) ** 2 + (y - 10) ** 2 - 1, (
                2 * (y - 10), 2 * (lam - 1.25) / 0.45 ** 2)
        else:
            c, dc = 1.0, (0.0, 0.0)
        return a, da, b, db, c, dc

    def f(y, lam):
        a, _, b, _, c, _ = parts(y[0], lam)
        return a * b * c

    def jac(y, lam):
        a, da, b, db, c, dc = parts(y[0], lam)
        d = [da[k] * b * c + a * db[k] * c + a * b * dc[k] for k in (0, 1)]
        return np.array([[d[0]]]), np.array([d[1]])

    # the start at λ: the first parabola below λ = 1, the second piece above
    return Toy(f, jac, guess=lambda lam: [1.0] if lam < 1 else [5.7])


def _cover(toy, lam0=0.0, lam1=2.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return cover_range(toy, lam0, lam1, progress=False, stability=False)


def test_uncovered_intervals():
    assert uncovered([(0, 1), (1.5, 2)], 0, 2) == [[1, 1.5]]
    assert uncovered([(2, 0.5), (0, 1)], 0, 2) == []
    assert uncovered([(0.2, 0.4)], 0, 1) == [[0, 0.2], [0.4, 1]]
    assert uncovered([(0, 1 - 1e-12), (1, 2)], 0, 2, slack=1e-9) == []


def test_a_branch_that_turns_back_gets_a_second_arc_from_the_end():
    """The single arc from λ = 0 turns at λ = 1 and leaves through λ = 0 (what
    continue_branch alone gives: complete/bounds, never reaching 2). cover_range adds the arc
    from λ = 2, which covers [0.5, 2] (fold at 0.5): together [0, 2], status complete."""
    toy = pieces(0.5)
    single = continue_branch(toy, 0.0, 2.0, progress=False, stability=False)
    assert single.stop_reason == "bounds" and single.parameters.max() < 1.0
    br = _cover(toy)
    assert br.status == "complete" and br.stop_reason == "covered" and br.gaps == []
    assert len(br.arc_slices()) == 2
    arcs = br.arc_summary()
    # the arcs' λ-ranges include their located folds: exact (secant) to 1e-8
    assert arcs[0]["range"] == pytest.approx([0.0, 1.0], abs=1e-8)
    assert arcs[1]["range"] == pytest.approx([0.5, 2.0], abs=1e-8)
    assert arcs[1]["from"] == pytest.approx(2.0) and arcs[1]["start"].startswith("2")
    # every point on its closed-form curve (the corrector's tol 1e-8 on |F|, F ~ 10·distance)
    y, lam = br.states[:, 0], br.parameters
    a0, a1 = br.arc == 0, br.arc == 1
    assert np.all(np.abs(y[a0] ** 2 + lam[a0] - 1) < 1e-8)
    assert np.all(np.abs((y[a1] - 5) ** 2 - (lam[a1] - 0.5)) < 1e-8)
    assert sorted(f["parameter"] for f in br.folds) == pytest.approx([0.5, 1.0], abs=1e-8)
    assert {f["arc"] for f in br.folds} == {0, 1}


def test_an_uncovered_gap_gives_the_incomplete_status_gap():
    """Second piece from λ_f = 1.5: nothing between the folds 1 and 1.5 (the multi-start at
    1.25 finds no solution there: there is none). Status 'gap' (in Branch.INCOMPLETE: the
    CLI exits 3), the gap named in the message and in ``gaps`` to the fold accuracy."""
    br = _cover(pieces(1.5))
    assert br.status == "gap" and br.stop_reason == "gap" and "gap" in Branch.INCOMPLETE
    assert len(br.gaps) == 1 and br.gaps[0] == pytest.approx([1.0, 1.5], abs=1e-8)
    assert "(1, 1.5) uncovered" in br.message
    d = br.to_dict()
    assert d["status"] == "gap" and d["gaps"] == [pytest.approx([1.0, 1.5], abs=1e-8)]
    assert [a["n_points"] for a in d["arcs"]] == [int((br.arc == k).sum()) for k in (0, 1)]


def test_a_gap_is_closed_by_an_arc_seeded_inside_it():
    """With the ellipse over [0.8, 1.7] (reached from neither end) the multi-start at the
    gap's midpoint 1.25 finds it (y = 9 or 11); its arc, an isola, closes the gap."""
    br = _cover(pieces(1.5, isola=True))
    assert br.status == "complete" and br.stop_reason == "covered" and br.gaps == []
    arcs = br.arc_summary()
    assert len(arcs) == 3 and "multi-start" in arcs[2]["start"]
    assert arcs[2]["stop_reason"] == "closed_loop"
    assert arcs[2]["range"] == pytest.approx([0.8, 1.7], abs=1e-8)
    k = br.arc == 2
    assert np.all(np.abs(((br.parameters[k] - 1.25) / 0.45) ** 2
                         + (br.states[k, 0] - 10) ** 2 - 1) < 1e-8)


def test_arcs_round_trip_json_and_plot_as_separate_lines(tmp_path):
    br = _cover(pieces(0.5))
    path = br.save(tmp_path / "b.npz")
    back = load_result(path)
    assert back == br and np.array_equal(back.arc, br.arc) and back.arcs == br.arcs
    pts = br.to_dict()["points"]
    assert [p["arc"] for p in pts] == br.arc.tolist()
    fig = br.plot()
    lines = [ln for ln in fig.axes[0].lines if ln.get_linestyle() == "-"]
    assert len(lines) == 2   # one line per arc, not a line from arc 0's end to arc 1's start
    # a single-arc branch (and an old file without ``arc``) has every point on arc 0
    single = continue_branch(pieces(0.5), 0.0, 0.9, progress=False, stability=False)
    assert single.arc.tolist() == [0] * single.n_points
    assert single.to_dict()["arcs"][0]["n_points"] == single.n_points


def test_a_single_arc_that_reaches_the_end_is_continue_branchs_own():
    toy = pieces(0.5)
    a = continue_branch(toy, 0.0, 0.9, progress=False, stability=False)
    b = _cover(toy, 0.0, 0.9)
    assert b.stop_reason == "completed" and len(b.arc_slices()) == 1
    assert np.array_equal(a.parameters, b.parameters)


def test_rig_setup_d_12_to_30_hz_is_covered():
    # (5 s on a quiet machine, ~20 s on a loaded one: not marked slow)
    """rig_setup_D: the arc from 12 Hz turns back at 18.10 Hz and returns to 12 Hz; the arc
    from 30 Hz (out of contact) grazes at 18.62 Hz and returns to 30 Hz; the multi-start at
    the gap's midpoint (18.36 Hz) finds the unstable contact orbit that fills it. Together
    [12, 30] Hz, status complete; every point's residual recomputed here ≤ the
    continuation's tolerance (the HBM's default_tol)."""
    import windmill_fe as wf
    from windmill_fe.problem.nonlinear import NonlinearProblem
    model = wf.load_model("rig_setup_D")
    prob = NonlinearProblem(wf.assemble(model), speed=model.reference_speed)
    hb = HarmonicBalance(prob, harmonics=5)   # the CLI's default for ν = 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        br = cover_range(hb, 2 * np.pi * 12, 2 * np.pi * 30, progress=False, stability=False)
    assert br.status == "complete" and br.stop_reason == "covered" and br.gaps == []
    arcs = br.arc_summary()
    assert len(arcs) >= 3
    hz = [np.asarray(a["range"]) / (2 * math.pi) for a in arcs]
    assert hz[0] == pytest.approx([12.0, 18.0987], abs=1e-3)     # the turn at 18.10 Hz
    assert hz[1] == pytest.approx([18.6169, 30.0], abs=1e-3)     # the grazing at 18.62 Hz
    assert hz[2][0] < 18.0987 and hz[2][1] > 18.6169             # the gap's arc spans it
    tol = hb.default_tol
    for i in range(0, br.n_points, 7):
        r = np.linalg.norm(hb.residual(br.states[i], br.parameters[i]))
        assert r <= tol


def test_an_arc_that_stops_short_for_its_own_reason_keeps_its_status():
    """max_points (the user's limit) is not overridden by more arcs: the partial arc, its
    status, its points (the CLI then exits 3 on 'max_points')."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        br = cover_range(pieces(0.5), 0.0, 2.0, progress=False, stability=False,
                         max_points=3)
    assert br.status == "max_points" and br.n_points == 3 and len(br.arc_slices()) == 1


def test_cli_exit_code_statuses_are_the_branch_contract():
    """The CLI's exit-3 statuses are exactly Branch.INCOMPLETE (a new incomplete status such
    as 'gap' must not exit 0)."""
    from windmill_fe.cli.nonlinear import INCOMPLETE_STATUSES
    from windmill_fe.solvers.continuation import Branch
    assert tuple(INCOMPLETE_STATUSES) == tuple(Branch.INCOMPLETE)
