"""The Newton warm path of the Campbell diagram (issue 17, item 2; windmill_fe/linear/warm.py,
windmill_fe/system/linalg/newton.py): every pair of the previous speed refined by compiled
residual inverse iteration on the band, checked (converged, each its own eigenvalue, none
twice) and then verified as every sparse solution (residuals, inertia count of the window);
any failure falls back to the warm Krylov–Schur solve.

References: dense QZ at every speed (an independent solver). Tolerances: 1e-9 relative
against the dense solver (the brief's criterion; the Newton pairs stop at a relative change
of λ ≤ 1e-11, the dense eigenvalues of these rotors carry ~1e-11 – 1e-10 of round-off).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from windmill_fe import assemble, linear, load_model
from windmill_fe.linear import eigensolver, tracking
from windmill_fe.linear import warm as newton_warm
from windmill_fe.linear.tracking import _start_vector
from windmill_fe.system.linalg import backward_errors, compiled, negative_count, newton
from test_linear import rotor_system

REPO = Path(__file__).resolve().parents[1]
N_MODES = 6


@pytest.fixture
def compiled_on(monkeypatch):
    monkeypatch.setattr(compiled, "USE_COMPILED", True)


@pytest.fixture(scope="module")
def bench_rotor(tmp_path_factory):
    """The 50-element Campbell rotor of benchmarks/linear.py (204 DOFs, the one timed against
    ROSS by benchmarks/peers.py) and its 20 speeds 0 … 1000 rad/s."""
    spec = importlib.util.spec_from_file_location("bench_linear", REPO / "benchmarks" / "linear.py")
    lb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lb)
    path = lb.load_yaml_text(lb.campbell_rotor_yaml(50), str(tmp_path_factory.mktemp("r")), "r50")
    return assemble(load_model(path)), np.asarray(lb.CAMPBELL_SPEEDS, float)


def _by_frequency(lam):
    return lam[np.argsort(lam.imag, kind="stable")]


def _solvers(monkeypatch):
    """The EigenSolvers the Campbell builds (to read their Newton counters)."""
    made = []
    base = tracking.EigenSolver

    class Spy(base):
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            made.append(self)
    monkeypatch.setattr(tracking, "EigenSolver", Spy)
    return made


def test_benchmark_rotor_campbell_through_newton_is_the_dense_one(bench_rotor, monkeypatch,
                                                                  compiled_on):
    """The timed Campbell (20 speeds × 6 modes) takes the Newton path at ≥ 15 of its 19 warm
    speeds (measured: all 19) and gives the dense QZ frequencies at every speed to 1e-9."""
    system, speeds = bench_rotor
    made = _solvers(monkeypatch)
    c = linear.campbell(system, speeds, N_MODES, refine=0)
    (s,) = made
    assert s.newton.taken >= 15, (s.newton.taken, s.newton.why)
    for i, w in enumerate(speeds):
        dense = linear.modal(system, w, N_MODES, sparse=False)
        present = np.isfinite(c.eigenvalues[i])
        np.testing.assert_allclose(_by_frequency(c.eigenvalues[i, present]),
                                   _by_frequency(dense.eigenvalues), rtol=1e-9)


def _lowest(e, k):
    lam = e.lam[e.lam.imag > 0]
    return np.sort_complex(lam[np.argsort(np.abs(lam))[:k]])


def _tampered(rotor, speed, edit):
    """A band EigenSolver solved cold at ``speed`` whose Newton history is then edited by
    ``edit(λ, X) → (λ, X)`` (the predictions of the next speed)."""
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True, tol=1e-12)
    e = s.eig(speed, 10)
    s0, lam, X = s.newton.prev
    s.newton.prev = (s0, *edit(lam.copy(), X.copy()))
    s.newton.trail = []
    return s, _start_vector(e.Q, e.lam)


N_WANT = 10
SPEED0, SPEED1 = 500.0, 540.0


def _drop_lowest(lam, X):
    k = int(np.argmin(np.abs(lam)))
    keep = np.arange(lam.size) != k
    return lam[keep], X[:, keep]


def _duplicate_lowest(lam, X):
    """The second lowest pair's prediction replaced by (nearly) the lowest one's: both
    converge to the lowest eigenvalue, the second lowest is predicted by none."""
    o = np.argsort(np.abs(lam))
    lam[o[1]] = lam[o[0]] * (1 + 1e-6)
    X[:, o[1]] = X[:, o[0]]
    return lam, X


@pytest.mark.parametrize("edit", [_drop_lowest, _duplicate_lowest], ids=["missed", "twice"])
def test_a_bad_newton_prediction_is_detected_and_redone(monkeypatch, compiled_on, edit):
    """Predictions that miss the lowest pair (``missed``: only the inertia count of the window
    sees it) or send two predictions to one eigenvalue (``twice``: the count matches with the
    duplicate counted twice, only the distinctness check sees it) are refused and the speed
    is solved by Krylov–Schur: the dense window to 1e-9. The controls, with the check that
    detects each switched off: the wrong window comes out (the edit is really bad)."""
    rotor = rotor_system(40)
    dense = _lowest(eigensolver.EigenSolver(rotor, sparse=False).eig(SPEED1, 0), N_WANT)

    s, v0 = _tampered(rotor, SPEED0, edit)
    e = s.eig(SPEED1, N_WANT, v0=v0)
    assert s.newton.taken == 0 and s.newton.refused == 1, s.newton.why
    np.testing.assert_allclose(_lowest(e, N_WANT), dense, rtol=1e-9)

    # control: the detecting check off
    if edit is _drop_lowest:
        monkeypatch.setattr(eigensolver.EigenSolver, "_verify", lambda self, *a: (None, True))
    else:
        monkeypatch.setattr(newton_warm.NewtonWarmStart, "check",
                            staticmethod(lambda lam, pred, near: None))
    s, v0 = _tampered(rotor, SPEED0, edit)
    e = s.eig(SPEED1, N_WANT, v0=v0)
    assert s.newton.taken == 1
    got = _lowest(e, N_WANT)
    assert not np.allclose(got, dense, rtol=1e-6)


def test_veering_predictions_are_not_tried(compiled_on):
    """Predictions closer to each other than a few times their move (a veering or crossing
    ahead) are handed to Krylov–Schur without a Newton attempt."""
    rotor = rotor_system(40)
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True, tol=1e-12)
    e = s.eig(SPEED0, N_WANT)
    s0, lam, X = s.newton.prev
    o = np.argsort(np.abs(lam))
    slope = np.zeros_like(lam)
    # the two lowest predicted to meet half-way at the next speed
    slope[o[0]], slope[o[1]] = ((lam[o[1]] - lam[o[0]]) / 2 / (SPEED1 - SPEED0),
                                (lam[o[0]] - lam[o[1]]) / 2 / (SPEED1 - SPEED0))
    h = SPEED1 - SPEED0
    s.newton.trail = [(SPEED0 - h, lam - slope * h, X)]  # the linear prediction λ + slope h
    dense = _lowest(eigensolver.EigenSolver(rotor, sparse=False).eig(SPEED1, 0), N_WANT)
    e = s.eig(SPEED1, N_WANT, v0=_start_vector(e.Q, e.lam))
    assert s.newton.taken == 0 and "veering" in s.newton.why
    np.testing.assert_allclose(_lowest(e, N_WANT), dense, rtol=1e-9)


# ------------------------------------------------- the checks around the solves (issue 17)
def _newton_inputs(rotor):
    """A band solver solved cold at SPEED0 and the arguments of qep_refine at SPEED1 (the
    previous pairs as predictions)."""
    s = eigensolver.EigenSolver(rotor, sparse=True, band=True, tol=1e-12)
    s.eig(SPEED0, N_WANT)
    _, lam, X = s.newton.prev
    pat, dm, dd, dk = s.ops.parts(SPEED1)
    return s, (pat, (dm, dd, dk), s.stacked_mcgk()[0], SPEED1, lam, X)


@pytest.mark.parametrize("maxit", [newton.REFINE_MAXIT, 0], ids=["converged", "no step"])
def test_the_kernel_residuals_are_the_verification_ones(compiled_on, maxit):
    """The backward errors the Newton path hands to the verification (from the kernel's own
    last P(λ)x) are linalg.backward_errors of the returned pairs (SciPy products, the same
    norms). Converged pairs (~1e-15, pure round-off: the two sums differ by round-off of
    the terms, so compared absolutely to 1e-12 of the normwise scale); no step (the
    predictions' Rayleigh roots with the previous speed's vectors, 1e-9 – 1e-6: far from
    round-off, 1e-10 relative); the accept/reject decision the same."""
    s, args = _newton_inputs(rotor_system(40))
    pat, (dm, dd, dk) = args[0], args[1]
    lam, X, _, _, res1, x1 = newton.qep_refine(*args, maxit=maxit, residuals=True)
    norms = (pat.norm1(dm), pat.norm1(dd), pat.norm1(dk))
    got = newton_warm.NewtonWarmStart.backward_errors(norms, lam, res1, x1)
    ref = backward_errors(*(pat.csc(d) for d in (dm, dd, dk)), lam, X, norms)
    if maxit == 0:
        assert ref.min() > 1e-9 and ref.max() > 1e-8  # unconverged: the check rejects some
        np.testing.assert_allclose(got, ref, rtol=1e-10)
    else:
        assert ref.max() < 1e-13
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got <= eigensolver.BACKWARD_ERROR_TOL,
                                  ref <= eigensolver.BACKWARD_ERROR_TOL)


def test_an_unconverged_newton_pair_is_rejected_by_its_residual(monkeypatch, compiled_on):
    """Pairs not refined at all (the predictions' Rayleigh roots with the previous speed's
    vectors; the convergence test switched off) pass every check of the warm path but the
    residual one (backward errors > 1e-8): refused, solved by Krylov–Schur, the dense window
    to 1e-9. Control: the kernel's residuals replaced by 0, the same pairs are taken and
    come out wrong (> 1e-10 off the dense ones)."""
    rotor = rotor_system(40)
    dense = _lowest(eigensolver.EigenSolver(rotor, sparse=False).eig(SPEED1, 0), N_WANT)
    no_step = lambda *a, **kw: newton.qep_refine(*a, **{**kw, "maxit": 0})
    monkeypatch.setattr(newton_warm, "qep_refine", no_step)
    monkeypatch.setattr(newton_warm, "ACCEPT_TOL", np.inf)

    s, v0 = _tampered(rotor, SPEED0, lambda lam, X: (lam, X))
    e = s.eig(SPEED1, N_WANT, v0=v0)
    assert s.newton.taken == 0 and "verification" in s.newton.why, s.newton.why
    np.testing.assert_allclose(_lowest(e, N_WANT), dense, rtol=1e-9)

    monkeypatch.setattr(newton_warm.NewtonWarmStart, "backward_errors",
                        staticmethod(lambda norms, lam, res1, x1: np.zeros(lam.size)))
    s, v0 = _tampered(rotor, SPEED0, lambda lam, X: (lam, X))
    e = s.eig(SPEED1, N_WANT, v0=v0)
    assert s.newton.taken == 1
    assert not np.allclose(_lowest(e, N_WANT), dense, rtol=1e-10, atol=0)


def test_compiled_window_counts_are_the_superlu_ones(bench_rotor, compiled_on):
    """The inertia count of the window built in the compiled kernel (K_s − μ²M + iμD_s from
    its parts) equals the count of the same matrix assembled in NumPy (the path before) and
    SuperLU's (linalg.negative_count) at 20 speeds × 8 shifts μ across the Campbell's
    window (0.3 … 1.2 × the 10th |λ|, and the two μ the verification used): integers, so
    exactly equal."""
    system, speeds = bench_rotor
    s = eigensolver.EigenSolver(system, sparse=True, band=True, tol=1e-12)
    checked = 0
    for w in speeds:
        lam = s.eig(w, N_WANT).lam
        top = np.sort(np.abs(lam[lam.imag > 0]))[N_WANT - 1]
        pat, dm, dd, dk = s.ops.parts(w)
        p = pat.transpose_perm
        ks, ds = 0.5 * (dk + dk[p]), 0.5 * (dd - dd[p])
        for mu in top * np.array([0.3, 0.5, 0.7, 0.9, 0.97, 1.03, 1.1, 1.2]):
            data = ks - mu * mu * dm + 1j * mu * ds
            new = compiled.band_negative_count(pat, None, (ks, dm, ds, mu))
            assert new is not None
            assert new == compiled.band_negative_count(pat, data) == negative_count(
                pat.csc(data), banded=True)
            checked += 1
    assert checked == 160


def test_compiled_window_count_of_complex_parts(bench_rotor, compiled_on):
    """Complex K_s parts (not built by the shipped elements, but allowed by the pattern) take
    the general path: the same count as the matrix assembled in NumPy."""
    system, _ = bench_rotor
    s = eigensolver.EigenSolver(system, sparse=True, band=True, tol=1e-12)
    pat, dm, dd, dk = s.ops.parts(300.0)
    p = pat.transpose_perm
    ks, ds = 0.5 * (dk + dk[p]) + 0j, 0.5 * (dd - dd[p])
    mu = 2 * np.pi * 100.0
    data = ks - mu * mu * dm + 1j * mu * ds
    assert compiled.band_negative_count(pat, None, (ks, dm, ds, mu)) == \
        compiled.band_negative_count(pat, data) == negative_count(pat.csc(data), banded=True)
