"""The reduced monodromy's step check (issue 18): a verdict near the stability boundary is
recomputed at doubled steps until two step counts agree, and a verdict that still changes is
reported by a StepConvergenceWarning. Reference: the same route called directly at the finer
step counts. On the shipped bladed_disc_casing the 256-step critical multiplier moves by ~1e-2
between step counts (kinked contact law, docs/contact-scale.md), so the tolerance `tol` is
placed between the step counts' max Re λ to force each branch of the check."""
from __future__ import annotations

import warnings

import pytest

import windmill_fe as wf
import windmill_fe.solvers.stability_reduced as sr
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability_reduced import (StepConvergenceWarning,
                                                   reduced_monodromy_stability)

SPEED = 150.0


@pytest.fixture(scope="module")
def point():
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(wf.load_model("bladed_disc_casing")),
                                          speed=SPEED), harmonics=5)
    y, _, _ = hb.newton(SPEED)
    runs = {k: reduced_monodromy_stability(hb, y, SPEED, steps=k, step_check=False)
            for k in (64, 128, 256, 512)}
    return hb, y, runs


def test_far_from_the_boundary_nothing_is_recomputed(point):
    hb, y, runs = point
    # |μ| ≈ 2.2 (max Re λ T ≈ 0.8 ≫ STEP_CHECK_MARGIN): the default result is the 64-step one
    res = reduced_monodromy_stability(hb, y, SPEED, steps=64)
    assert res.max_real == runs[64].max_real


def test_near_the_boundary_the_finer_agreeing_verdict_is_returned(point, monkeypatch):
    hb, y, runs = point
    # tol just below the 64- and 128-step max Re λ (both unstable), the margin widened so that
    # the 64-step result counts as near: the check must return the 128-step result (the
    # verdicts agree), not the 64-step one
    monkeypatch.setattr(sr, "STEP_CHECK_MARGIN", 10.0)
    lo = min(runs[64].max_real, runs[128].max_real)
    res = reduced_monodromy_stability(hb, y, SPEED, steps=64, tol=lo * (1 - 1e-3))
    assert not res.stable
    assert res.max_real == pytest.approx(runs[128].max_real, rel=1e-12)
    assert runs[64].max_real != pytest.approx(runs[128].max_real, rel=1e-6)  # it is a change


def test_a_verdict_that_keeps_changing_is_warned(point, monkeypatch):
    hb, y, runs = point
    a, b, c = (runs[k].max_real for k in (128, 256, 512))
    # measured 20.45, 19.26, 19.40 1/s: a zigzag, so one tol splits 128|256 and 256|512 alike
    assert b < min(a, c), (a, b, c)
    tol = b + 0.5 * (min(a, c) - b)
    monkeypatch.setattr(sr, "STEP_CHECK_MARGIN", 10.0)   # the whole spread counts as near
    with pytest.warns(StepConvergenceWarning, match="changed between"):
        res = reduced_monodromy_stability(hb, y, SPEED, steps=128, tol=tol)
    assert not res.stable and runs[256].max_real < tol     # 128: unstable, 256: stable, 512: not
    assert res.max_real == pytest.approx(c, rel=1e-12)   # the finest is returned


def test_the_reference_route_with_its_own_linearization_is_not_rechecked(point):
    hb, y, runs = point
    lin = hb.linearization(y, SPEED, n_time=2 * sr.SUBSTEPS * 64)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = reduced_monodromy_stability(hb, y, SPEED, steps=64, lin=lin,
                                          tol=runs[64].max_real * (1 - 1e-3))
    assert res.max_real == pytest.approx(runs[64].max_real, rel=1e-9)
