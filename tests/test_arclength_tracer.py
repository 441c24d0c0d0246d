"""The pseudo-arclength pieces of windmill_fe/solvers/arclength.py on their dense fast paths
(issue 17: the continuation's own overhead): the tangent and sign det from one LU (matrix
determinant lemma) against an SVD null vector and slogdet, the bordered Newton step against
NumPy's dense solve, and two whole branches (the NLvib 2-DOF kinked case and Table 4.1 with
Hill) traced on the fast paths and on the general ones (the code before them) point for point."""
import sys
from pathlib import Path

import numpy as np
import pytest

from windmill_fe.solvers import arclength
from windmill_fe.solvers.arclength import Tracer
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import periodic as periodic_bench  # noqa: E402  (the peer models: NLvib case, Table 4.1)

TR = Tracer(None, 1.0, 1.0, 1e-8, 10)   # (the pieces under test use no formulation)


def _svd_tangent(A, t_prev):
    """Independent reference: the unit null vector of A by SVD, oriented along t_prev, and
    sign det [[A], [tᵀ]] by slogdet."""
    t = np.linalg.svd(A)[2][-1]
    if t @ t_prev < 0:
        t = -t
    return t, np.linalg.slogdet(np.vstack([A, t]))[0]


@pytest.mark.parametrize("seed", range(20))
def test_tangent_from_one_lu_is_the_oriented_null_vector_with_its_det_sign(seed):
    """Random full-rank 12 × 13 A (the orientation and the row pivots vary with the seed):
    t equals the SVD null vector to 1e-12 (both backward-stable on a matrix of condition
    ~1e2: error ~1e-14), and the determinant lemma's sign equals slogdet's of [[A], [tᵀ]]."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((12, 13))
    t_prev = rng.standard_normal(13)
    t_prev /= np.linalg.norm(t_prev)
    t, det = TR.tangent(A, t_prev)
    t_ref, det_ref = _svd_tangent(A, t_prev)
    np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-12)
    assert det == det_ref
    assert t @ t_prev > 0


def test_tangent_signs_change_with_the_orientation_and_at_a_simple_bifurcation():
    """A = [[1, 0, 0], [0, s, 0]]: null vector e₃, det [[A], [e₃ᵀ]] = s. Both orientations
    of t_prev and both signs of s (a simple bifurcation flips it) give the closed form."""
    for s in (2.0, -2.0):
        A = np.array([[1.0, 0.0, 0.0], [0.0, s, 0.0]])
        for sign in (1.0, -1.0):
            t_prev = sign * np.array([0.3, -0.2, 0.9])
            t, det = TR.tangent(A, t_prev / np.linalg.norm(t_prev))
            np.testing.assert_array_equal(t, [0.0, 0.0, sign])
            assert det == np.sign(s) * sign


def test_tangent_with_a_singular_bordered_matrix_takes_the_general_path():
    """t_prev ⟂ null(A): B = [[A], [t_prevᵀ]] is exactly singular (getrf info > 0): the
    answer is the general path's (least squares, then the SVD null vector), as before."""
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    t_prev = np.array([1.0, 0.0, 0.0])
    t, det = TR.tangent(A, t_prev)
    t_ref, det_ref = TR._tangent_general(A, t_prev)
    np.testing.assert_array_equal(t, t_ref)
    assert det == det_ref


def test_newton_step_equals_the_bordered_dense_solve():
    """δ of [[A], [tᵀ]] δ = [R; t·offset] equals np.linalg.solve on the stacked system to
    1e-13 relative (the same LAPACK getrf/getrs: equal in practice, a different build of
    the library may round differently); an exactly singular system gives least squares."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((9, 10))
    R, t, off = rng.standard_normal(9), rng.standard_normal(10), rng.standard_normal(10)
    ref = np.linalg.solve(np.vstack([A, t]), np.append(R, t @ off))
    d = TR.newton_step(R, A, t, off)
    np.testing.assert_allclose(d, ref, rtol=1e-13, atol=0)
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    t = np.array([1.0, 0.0, 0.0])
    d = TR.newton_step(np.array([1.0, 2.0]), A, t, np.ones(3))
    ref = np.linalg.lstsq(np.vstack([A, t]), [1.0, 2.0, 1.0], rcond=None)[0]
    np.testing.assert_allclose(d, ref, rtol=1e-13, atol=1e-15)


@pytest.fixture
def general_paths(monkeypatch):
    """The Tracer of before the fast paths: a bordered solve plus a separate sign det for the
    tangent, np.vstack/np.append + solve_linear for the Newton step."""
    def undo():
        monkeypatch.setattr(Tracer, "tangent", Tracer._tangent_general)
        monkeypatch.setattr(Tracer, "newton_step", lambda self, R, A, t, off: arclength.solve_linear(
            self.bordered(A, t), np.append(R, t @ off)))
    return undo


def _nlvib():
    prob, F = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
    return continue_branch(hb, 0.8, 0.5, progress=False, stability=False)


def _table41_hill():
    hb = HarmonicBalance(periodic_bench.jeffcott(), harmonics=10)
    return continue_branch(hb, 0.2, 3.0, progress=False, stability=True)


@pytest.mark.parametrize("trace", [_nlvib, _table41_hill], ids=["nlvib_kinked", "table41_hill"])
def test_branch_on_the_fast_paths_equals_the_general_paths(trace, general_paths):
    """Every point (parameters, states, arclength, dλ/ds) equal to 1e-12, the same
    evaluation count, iterations, folds, minor events and stability: rounding of the same LAPACK
    factorizations only (bit-equal on this machine) — any change of the step sequence would
    move points by a step length, ≫ 1e-12."""
    fast = trace()
    general_paths()
    ref = trace()
    assert fast.n_evaluations == ref.n_evaluations
    assert len(fast.parameters) == len(ref.parameters)
    for name in ("parameters", "states", "arclength", "dlam_ds", "amplitudes"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-12,
                                   err_msg=name)
    np.testing.assert_array_equal(fast.iterations, ref.iterations)
    np.testing.assert_array_equal(fast.stable, ref.stable)
    key = [(e["kind"], e["index"]) for e in fast.events]
    assert key == [(e["kind"], e["index"]) for e in ref.events]
    np.testing.assert_allclose([e["parameter"] for e in fast.events],
                               [e["parameter"] for e in ref.events], rtol=0, atol=1e-12)
    assert len(fast.minor_events) == len(ref.minor_events)
    assert fast.status == ref.status == "complete"
