"""The reduced monodromy with the element Jacobians sampled a part of the period at a time
(issue 18, stability at scale): the same multipliers and verdict as today's route, which holds
the whole period's (n_nl, n_nl, N) Jacobians (``lin=`` given: the exact reference kept), on the
shipped bladed_disc_casing and on a 48-blade point; no request for the whole period; and the
time-invariance decision taken on the way equal to is_time_invariant's full scan, also when
the contact-free samples come last or never."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import windmill_fe as wf
import windmill_fe.solvers.stability_reduced as sr
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.exponents import is_time_invariant
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability import hill_stability
from windmill_fe.solvers.stability_reduced import (critical_multipliers,
                                                   reduced_monodromy_stability)

ROOT = Path(__file__).resolve().parents[1]
SPEED = 150.0


def bladed(blades=None, H=5):
    """The shipped model, or the benchmark family's ``blades``-blade variant (its generator:
    benchmarks/contact_scale.py, the figures of docs/contact-scale.md)."""
    if blades is None:
        model = wf.load_model("bladed_disc_casing")
    else:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        try:
            from contact_scale import SIZES, bladed_model_text
        finally:
            sys.path.pop(0)
        model = wf.load_model(text=bladed_model_text(blades, SIZES[blades]))
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=H)
    y, _, _ = hb.newton(SPEED)
    return hb, y


@pytest.fixture(scope="module")
def shipped():
    return bladed()


class Spy:
    """A formulation that records its linearization calls and may rewrite the Jacobians
    sample by sample (``rewrite(Ju, Jv, sample_indices)``)."""

    def __init__(self, hb, rewrite=None):
        self.hb, self.rewrite, self.calls = hb, rewrite, []

    def __getattr__(self, name):
        return getattr(self.hb, name)

    def linearization(self, y, lam, n_time=None, samples=None):
        lin = self.hb.linearization(y, lam, n_time=n_time, samples=samples)
        self.calls.append(lin["Ju"].shape[-1])
        if self.rewrite is not None:
            idx = np.arange(n_time) if samples is None else np.asarray(samples)
            lin = dict(lin, **dict(zip(("Ju", "Jv"), self.rewrite(lin["Ju"], lin["Jv"], idx))))
        return lin


def today(formulation, y, **kw):
    """Today's route: the whole period's Jacobians in one linearization (``lin=``)."""
    steps = kw.get("steps", sr.STEPS) * max(int(getattr(formulation, "nu", 1) or 1), 1)
    n_time = 2 * kw.get("substeps", sr.SUBSTEPS) * steps
    return reduced_monodromy_stability(formulation, y, SPEED, **kw,
                                       lin=formulation.linearization(y, SPEED, n_time=n_time))


def assert_same(new, ref, rel):
    assert new.method == ref.method == "reduced_monodromy"
    assert new.stable == ref.stable and new.n_modes == ref.n_modes
    a, b = critical_multipliers(new, 6), critical_multipliers(ref, 6)
    assert np.max(np.abs(a - b)) <= rel * np.abs(b).max()


def test_streamed_is_todays_route_on_the_shipped_model(shipped, monkeypatch):
    """hill_stability(method='auto') at 150 rad/s (H = 5, 256 steps, 14 modes): the same
    critical multipliers as today's whole-period route and the same verdict. 1e-12: the
    two routes form the same step matrices from the same samples (round-off of the harmonic
    synthesis on a part of the grid, then 96–164 products of 160 × 160 exponentials,
    |μ| ≈ 2.2); the issue allows 1e-6. The Jacobians are evaluated in ≥ 2 parts here
    (STREAM_ENTRIES lowered), so the parts' joins and the runs of contact-free steps across
    them are exercised."""
    hb, y = shipped
    monkeypatch.setattr(sr, "STREAM_ENTRIES", 8 * 66 * 66 * 100)       # 100 steps a part
    spy = Spy(hb)
    new = hill_stability(spy, y, SPEED, method="auto")
    assert len(spy.calls) == 1 + 3 and max(spy.calls) == 801     # the linear part, 3 parts
    assert_same(new, today(hb, y), 1e-12)
    assert new.n_modes == 14 and not new.stable


def test_streamed_never_holds_the_whole_period(shipped, monkeypatch):
    """With a bound of a quarter period (the default, 16 M entries, is a quarter period at
    ~130 contact DOFs), the Jacobians are requested in parts within it (+ one shared sample)
    — never the (n_nl, n_nl, 2048) whole period, which today's route asks for — and every
    sample once."""
    hb, y = shipped
    q = 2 * sr.SUBSTEPS
    monkeypatch.setattr(sr, "STREAM_ENTRIES", q * 64 * hb.n_nl ** 2, raising=False)
    spy = Spy(hb)
    reduced_monodromy_stability(spy, y, SPEED)
    assert max(spy.calls) == q * 64 + 1 < q * sr.STEPS
    assert sum(spy.calls) == 1 + q * sr.STEPS + 4             # the linear part; 4 joins


@pytest.mark.slow
def test_streamed_is_todays_route_at_48_blades(monkeypatch):
    """The 48-blade member of the benchmark family (130 contact DOFs, 1 430 unknowns, H = 5):
    the same critical multipliers (1e-12, as above: 288 × 288 exponentials, |μ| ≈ 6.5) and
    verdict as today's route, 128 steps (the scheme's default 256 costs twice as much and
    exercises nothing more)."""
    hb, y = bladed(48)
    monkeypatch.setattr(sr, "COMPACT_STREAM", False)   # the dense samples: the same arithmetic
    new = reduced_monodromy_stability(hb, y, SPEED, steps=128)   # (compact: test_stability_compact)
    assert_same(new, today(hb, y, steps=128), 1e-12)
    assert not new.stable


def zero_from(first):
    """In contact at every sample before ``first`` (∂f/∂q offset by 1e3 N/m), contact-free
    from there on: the first contact-free sample comes in the last two parts."""
    def rewrite(Ju, Jv, idx):
        keep = (idx < first)[None, None, :]
        return (Ju + 1.0e3) * keep, Jv * keep
    return rewrite


def constant(Ju, Jv, idx):
    """One constant nonzero ∂f/∂q at every sample (time-invariant, in contact everywhere)."""
    J0 = np.full(Ju.shape[:2] + (1,), 1.0e5)
    return np.repeat(J0, idx.size, axis=-1), np.zeros_like(Jv)


def nothing(Ju, Jv, idx):
    return np.zeros_like(Ju), np.zeros_like(Jv)


@pytest.mark.parametrize("kind", ["contact-free last", "constant", "none"])
def test_invariance_decided_on_the_way_is_the_full_scan(shipped, monkeypatch, kind):
    """The streamed decision (a contact-free sample and a large one: varying; else the
    period's per-entry min / max) equals is_time_invariant's full scan of the whole period:
    contact everywhere but at the end (decided in the third of four parts: varying), a constant
    nonzero Jacobian and no contact (invariant: the QEP of the mean). Same result as today's
    route on the same rewritten Jacobians (64 steps, 10 modes; 1e-12 as above)."""
    hb, y = shipped
    monkeypatch.setattr(sr, "STREAM_ENTRIES", 4 * 66 * 66 * 20)        # 20 steps a part
    rewrite = {"contact-free last": zero_from(4 * 60 - 2), "constant": constant,
               "none": nothing}[kind]
    kw = dict(steps=64, substeps=2, n_modes=10)
    spy = Spy(hb, rewrite)
    whole = spy.linearization(y, SPEED, n_time=4 * 64)
    assert is_time_invariant(whole) == (kind != "contact-free last")
    new = reduced_monodromy_stability(spy, y, SPEED, **kw)
    ref = reduced_monodromy_stability(spy, y, SPEED, **kw, lin=whole)
    assert new.stable == ref.stable and new.n_modes == ref.n_modes == 10
    a, b = critical_multipliers(new, 6), critical_multipliers(ref, 6)
    assert np.max(np.abs(a - b)) <= 1e-12 * np.abs(b).max()
