"""The Campbell's tracking-only pairs (issue 17, item 2; windmill_fe/linear/warm.py
``TRACKING_TOL``, windmill_fe/system/linalg/newton.py per-pair ``tol``): the n_modes lowest
pairs at every speed (the ones shown) stop at ``REFINE_TOL`` = 1e-10 as before, the extra
tracking candidates at 1e-7; the Krylov solution's two guard pairs beyond the candidates are
not refined at warm speeds, and the window count there ends in the widest gap above the
shown modes (among the candidates).

References: the same kernel with one tolerance for all pairs (the pairs are refined
independently, so the tight ones must be bit-identical) and dense QZ at every speed.
"""
from __future__ import annotations

import numpy as np

from windmill_fe import linear
from windmill_fe.linear import eigensolver
from windmill_fe.linear import warm as newton_warm
from windmill_fe.system.linalg import newton
from test_linear import rotor_system
from test_linear_newton import (N_MODES, N_WANT, SPEED0, SPEED1,  # noqa: F401
                                _drop_lowest, _lowest, _newton_inputs, _solvers, _tampered,
                                bench_rotor, compiled_on)


def test_loose_pairs_stop_earlier_and_the_tight_ones_do_not_change(compiled_on):
    """Half the pairs at TRACKING_TOL: those take fewer solves in all (a loose pair never
    more than a tight one) and stay within 1e-8 of the tight result (a change ≤ 1e-7 that
    contracted ≥ 10×: within ~1e-8 of the limit); the other half bit-identical to the
    one-tolerance call."""
    _, args = _newton_inputs(rotor_system(40))
    ref = newton.qep_refine(*args)
    m = ref[0].size
    tol = np.full(m, newton.REFINE_TOL)
    tol[m // 2:] = newton_warm.TRACKING_TOL
    got = newton.qep_refine(*args, tol=tol)
    tight, loose = slice(0, m // 2), slice(m // 2, m)
    np.testing.assert_array_equal(got[0][tight], ref[0][tight])
    np.testing.assert_array_equal(got[3][tight], ref[3][tight])
    assert (got[3][loose] <= ref[3][loose]).all() and got[3][loose].sum() < ref[3][loose].sum()
    np.testing.assert_allclose(got[0][loose], ref[0][loose], rtol=1e-8)
    assert (got[2][loose] <= newton_warm.TRACKING_TOL).all()


def test_a_loose_pair_that_comes_among_the_lowest_is_refined_again(monkeypatch, compiled_on):
    """If a pair refined only to TRACKING_TOL turns out among the n_accurate lowest (here
    forced: the lowest prediction marked loose), it is refined again to REFINE_TOL: the
    lowest eigenvalues equal the all-tight solve's to 1e-11 (both within ~1e-11 of the limit)
    and the lowest pair took more solves than the loose refinement alone. Control: with the
    second refinement switched off, the lowest pair is left at its loose change (> REFINE_TOL)."""
    s, args = _newton_inputs(rotor_system(40))
    k = int(np.argmin(np.abs(args[4])))

    def lowest_loose(pred, n_accurate):
        loose = np.zeros(pred.size, bool)
        loose[np.argmin(np.abs(pred))] = True
        return loose
    monkeypatch.setattr(newton_warm.NewtonWarmStart, "loose_pairs", staticmethod(lowest_loose))
    e = s.newton.solve(s, SPEED1, n_accurate=N_WANT)
    assert e is not None, s.newton.why
    steps_twice = s.newton.steps[k]
    ref = newton.qep_refine(*args)
    np.testing.assert_allclose(e.lam[k], ref[0][k], rtol=1e-11)

    # control: the loose refinement alone (TRACKING_TOL for the lowest pair) stops earlier
    tol = np.full(args[4].size, newton.REFINE_TOL)
    tol[k] = newton_warm.TRACKING_TOL
    alone = newton.qep_refine(*args, tol=tol)
    assert alone[3][k] < steps_twice and alone[2][k] > newton.REFINE_TOL


def test_campbell_with_loose_tracking_pairs_is_the_dense_one(bench_rotor, monkeypatch,
                                                             compiled_on):
    """The timed Campbell (benchmark rotor, 20 speeds × 6 modes): every shown frequency
    identical to the run with every pair at REFINE_TOL (the shown pairs are refined exactly as
    before), fewer kernel solves in all, every warm speed still by Newton and with the 10
    candidates only (no guards). (The same Campbell against dense QZ at every speed to 1e-9:
    tests/test_linear_newton.py::test_benchmark_rotor_campbell_through_newton_is_the_dense_one.)"""
    system, speeds = bench_rotor
    steps, sizes = [], []
    orig = newton_warm.qep_refine

    def spy(*a, **kw):
        out = orig(*a, **kw)
        steps.append(int(out[3].sum()))
        sizes.append(out[0].size)
        return out
    monkeypatch.setattr(newton_warm, "qep_refine", spy)
    made = _solvers(monkeypatch)
    c = linear.campbell(system, speeds, N_MODES, refine=0)
    loose_steps = sum(steps)
    assert made[-1].newton.taken == speeds.size - 1, made[-1].newton.why
    assert sizes == [N_MODES + 4] * (speeds.size - 1)   # n_cand = 6 + n_extra 4
    steps.clear()
    monkeypatch.setattr(newton_warm, "TRACKING_TOL", newton.REFINE_TOL)
    c_tight = linear.campbell(system, speeds, N_MODES, refine=0)
    assert loose_steps < sum(steps)
    np.testing.assert_array_equal(c.eigenvalues, c_tight.eigenvalues)


def test_a_missed_pair_is_caught_by_the_shown_window(monkeypatch, compiled_on):
    """With the Campbell's window (n_accurate = 6 of the 10 candidates, no guards), predictions
    that miss the lowest pair are still refused by the inertia count of the window (up to the
    widest gap above the 6th) and the speed solved by Krylov–Schur: the dense 10 lowest to
    1e-9. Control: with the verification off the lowest pair is missing from the result."""
    rotor = rotor_system(40)
    dense = _lowest(eigensolver.EigenSolver(rotor, sparse=False).eig(SPEED1, 0), N_WANT)
    s, v0 = _tampered(rotor, SPEED0, _drop_lowest)
    e = s.eig(SPEED1, N_WANT, v0=v0, n_accurate=6)
    assert s.newton.taken == 0 and s.newton.refused == 1, s.newton.why
    np.testing.assert_allclose(_lowest(e, N_WANT), dense, rtol=1e-9)

    monkeypatch.setattr(eigensolver.EigenSolver, "_verify", lambda self, *a: (None, True))
    s, v0 = _tampered(rotor, SPEED0, _drop_lowest)
    e = s.eig(SPEED1, N_WANT, v0=v0, n_accurate=6)
    assert s.newton.taken == 1
    assert not np.isclose(np.abs(_lowest(e, 1)), np.abs(dense[np.argmin(np.abs(dense))]),
                          rtol=1e-6).any()


def test_predicted_vectors_save_solves_and_change_nothing(bench_rotor, monkeypatch, compiled_on):
    """The vectors predicted on the straight line through the last two speeds (phase-aligned)
    take fewer kernel solves over the benchmark Campbell than the last vectors alone
    (measured 2.71 against 2.99 a pair), and the shown frequencies agree to 1e-11 (both
    converged to REFINE_TOL = 1e-10 with a contraction ≥ 10×: within ~1e-11 of the limit)."""
    system, speeds = bench_rotor
    steps = []
    orig = newton_warm.qep_refine

    def spy(*a, **kw):
        out = orig(*a, **kw)
        steps.append(int(out[3].sum()))
        return out
    monkeypatch.setattr(newton_warm, "qep_refine", spy)
    c = linear.campbell(system, speeds, N_MODES, refine=0)
    with_vectors = sum(steps)
    steps.clear()
    predict = newton_warm.NewtonWarmStart.predict

    def last_vectors(self, speed):
        pred, move, _ = predict(self, speed)
        return pred, move, self.prev[2]
    monkeypatch.setattr(newton_warm.NewtonWarmStart, "predict", last_vectors)
    c_last = linear.campbell(system, speeds, N_MODES, refine=0)
    assert with_vectors < 0.95 * sum(steps), (with_vectors, sum(steps))
    np.testing.assert_allclose(c.eigenvalues, c_last.eigenvalues, rtol=1e-11)
