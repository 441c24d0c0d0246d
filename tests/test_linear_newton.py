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
from windmill_fe.system.linalg import compiled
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
    s.newton.trail = [(SPEED0 - h, lam - slope * h)]  # the linear prediction λ + slope h
    dense = _lowest(eigensolver.EigenSolver(rotor, sparse=False).eig(SPEED1, 0), N_WANT)
    e = s.eig(SPEED1, N_WANT, v0=_start_vector(e.Q, e.lam))
    assert s.newton.taken == 0 and "veering" in s.newton.why
    np.testing.assert_allclose(_lowest(e, N_WANT), dense, rtol=1e-9)
