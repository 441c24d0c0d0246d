"""The reduced monodromy's streamed Jacobians in the element's compact form (issue 18: J(t) =
S(t) + Q A(t) + B(t) Qᵀ, :class:`~windmill_fe.element.compact.CompactJacobian`): the compact
blocks' sample windows, weighted sums and left products equal the dense arrays' (independent
reference: the dense einsum / matmul of ``np.asarray(J)``); the step matrices formed from them
equal those of the dense samples; the whole check equals the dense stream (COMPACT_STREAM
False, the route before) on the shipped bladed_disc_casing and on 48 blades; an element
without a compact form keeps the dense stream; the time-invariance decision on compact parts
equals the dense one."""
from __future__ import annotations

import numpy as np
import pytest

import windmill_fe.solvers.stability_reduced as sr
from windmill_fe.element.compact import CompactJacobian
from windmill_fe.solvers.stability import hill_stability
from windmill_fe.solvers.stability_reduced import (critical_multipliers,
                                                   reduced_monodromy_stability)
from test_stability_streamed import SPEED, bladed   # the shipped / 48-blade HBM points
#: compact vs dense stream: the same step matrices up to the order of the sums in M_r⁻¹ J
#: (S, Q A, B Qᵀ summed after the product instead of before): ~1e-15 relative on the step
#: matrices, then 100–200 products of exponentials (|μ| ≈ 2.2 … 6.5); measured 2.7e-15 on
#: the shipped model, 1.4e-11 at 48 blades (where a 1e-15 relative change of ∂f/∂q alone
#: moves μ by 1.3e-10: the problem's own round-off sensitivity). 1 % off one Simpson weight
#: of the compact sum moves μ of the shipped model by 2.6e-3
REL = 1e-10


@pytest.fixture(scope="module")
def shipped():
    return bladed()


class CompactSpy:
    """A formulation that always samples the compact Jacobians, records what it was asked
    and returned, may rewrite the compact blocks (``rewrite(J, sample_indices)`` → a
    CompactJacobian), and hands back the dense arrays of the very same (rewritten) samples when
    the caller did not ask for the compact form (the dense stream's reference)."""

    def __init__(self, hb, rewrite=None):
        self.hb, self.rewrite, self.calls = hb, rewrite, []

    def __getattr__(self, name):
        return getattr(self.hb, name)

    def linearization(self, y, lam, n_time=None, samples=None, compact=False):
        lin = self.hb.linearization(y, lam, n_time=n_time, samples=samples, compact=True)
        Ju, Jv = lin["Ju"], lin["Jv"]
        if self.rewrite is not None and isinstance(Ju, CompactJacobian):
            idx = np.arange(n_time) if samples is None else np.asarray(samples)
            Ju, Jv = self.rewrite(Ju, idx), self.rewrite(Jv, idx)
        if not compact:
            Ju, Jv = np.ascontiguousarray(np.asarray(Ju)), np.ascontiguousarray(np.asarray(Jv))
        self.calls.append((compact, type(Ju).__name__))
        return dict(lin, Ju=Ju, Jv=Jv)


def random_compact(rng, n=9, N=11, p=17, r=2):
    idx = rng.choice(n * n, p, replace=False)
    return CompactJacobian(idx // n, idx % n, rng.standard_normal((N, p)),
                           rng.standard_normal((n, r)), rng.standard_normal((N, r, n)),
                           rng.standard_normal((N, n, r)))


def test_compact_windows_sums_and_products_are_the_dense_ones():
    """take / windowed_sum (Simpson weights over overlapping windows) / left_product /
    sample_peaks / nonzero_samples of a random compact Jacobian against the dense samples'
    fancy index, einsum and matmul. 1e-13: sums of ≤ 20 products of O(1) numbers in another
    order."""
    rng = np.random.default_rng(18)
    J = random_compact(rng)
    J.S[4], J.A[4], J.B[4] = 0.0, 0.0, 0.0                   # one contact-free sample
    D = J.samples_first()                                    # (N, n, n)
    assert np.array_equal(np.moveaxis(np.asarray(J), -1, 0), D)
    idx = np.array([7, 0, 7, 3])
    assert np.array_equal(J.take(idx).samples_first(), D[idx])
    w = sr._simpson_weights(4)
    windows = np.array([[0, 1, 2, 3, 4], [4, 5, 6, 7, 8], [6, 7, 8, 9, 10]])
    np.testing.assert_allclose(J.windowed_sum(windows, w).samples_first(),
                               np.einsum("k,bkij->bij", w, D[windows]), rtol=0, atol=1e-13)
    M = rng.standard_normal((5, J.n))
    np.testing.assert_allclose(J.left_product(M), M @ D, rtol=0, atol=1e-13)
    peaks = np.abs(D).reshape(D.shape[0], -1).max(axis=1)
    bound = J.sample_peaks()
    assert np.all(bound >= peaks) and bound[4] == 0.0 and np.all(bound[peaks > 0] > 0)
    assert np.array_equal(J.nonzero_samples(), peaks > 0)


@pytest.mark.parametrize("same_y", [True, False])
def test_block_commutator_is_the_plain_one(same_y):
    """[A_b, A_a] of first-order matrices [[0, I], [X, Y]] by blocks equals A_b A_a − A_a A_b:
    the general four-product form and the one-product form of equal Y blocks (∂f/∂v zero at
    both ends, the frictionless blade tips). 1e-12 of max |A|²: sums of 2 r products of O(1)
    numbers, r = 30."""
    rng = np.random.default_rng(7)
    r = 30
    A = np.zeros((2, 3, 2 * r, 2 * r))
    A[:, :, :r, r:] = np.eye(r)
    A[:, :, r:] = rng.standard_normal((2, 3, r, 2 * r))
    if same_y:
        A[1, :, r:, r:] = A[0, :, r:, r:]
    Aa, Ab = A
    C = sr._commutator_of_first_order(Ab, Aa, r)
    np.testing.assert_allclose(C, Ab @ Aa - Aa @ Ab, rtol=0, atol=1e-12 * np.abs(A).max() ** 2)


def test_compact_step_matrices_are_the_dense_ones(shipped):
    """The Magnus step matrices (A at both ends, h A of the Simpson integral) of 12 steps of
    the shipped orbit from the element's compact samples equal those formed from the dense
    samples with the dense route's own arithmetic (M_r⁻¹ J of the dense Jacobians, the einsum
    of the Simpson rule); a wrong weight in the compact sum (Simpson's 4 → 4.04 at one
    sample) is caught. 1e-12 of max |A|: the same sums reordered."""
    hb, y = shipped
    q = 2 * sr.SUBSTEPS
    n_time = q * sr.STEPS
    samples = np.arange(0, 12 * q + 1)
    lin = hb.linearization(y, SPEED, n_time=n_time, samples=samples, compact=True)
    Ju, Jv = lin["Ju"], lin["Jv"]
    assert isinstance(Ju, CompactJacobian) and isinstance(Jv, CompactJacobian)
    Du, Dv = sr._time_first(np.asarray(Ju)), sr._time_first(np.asarray(Jv))
    assert Du.any()                                          # in contact on these steps
    nl = Du.shape[1]
    rng = np.random.default_rng(5)
    r, N = nl + 4, 2 * (nl + 4)
    A0 = rng.standard_normal((N, N)) * 1e3
    Mnl = rng.standard_normal((r, nl)) * 1e-2

    def A_of(Pq, Pd):
        A = np.broadcast_to(A0, (Pq.shape[0], N, N)).copy()
        A[:, r:, :nl] += Pq
        A[:, r:, r:r + nl] += Pd
        return A
    h = 1e-4
    wS = sr._simpson_weights(q)
    win = np.arange(12)[:, None] * q + np.arange(q + 1)
    Aa, Ab, Om = sr._compact_step_matrices(A_of, Mnl, Ju, Jv, win, wS, h)
    Su, Sv = Du[win], Dv[win]
    ref = (A_of(Mnl @ Su[:, 0], Mnl @ Sv[:, 0]), A_of(Mnl @ Su[:, -1], Mnl @ Sv[:, -1]),
           h * A_of(Mnl @ np.einsum("k,bkij->bij", wS, Su), Mnl @ np.einsum("k,bkij->bij", wS, Sv)))
    scale = max(np.abs(x).max() for x in ref)
    for got, want in zip((Aa, Ab, Om), ref):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    wrong = wS.copy()
    wrong[1] *= 1.01
    bad = sr._compact_step_matrices(A_of, Mnl, Ju, Jv, win, wrong, h)[2]
    assert np.abs(bad - ref[2]).max() > 1e3 * 1e-12 * scale


def assert_same(new, ref):
    assert new.method == ref.method == "reduced_monodromy"
    assert new.stable == ref.stable and new.n_modes == ref.n_modes
    a, b = critical_multipliers(new, 6), critical_multipliers(ref, 6)
    assert np.max(np.abs(a - b)) <= REL * np.abs(b).max()


def dense_stream(formulation, y, monkeypatch, **kw):
    """The stability check with the dense streamed samples (the route before)."""
    with monkeypatch.context() as m:
        m.setattr(sr, "COMPACT_STREAM", False)
        return reduced_monodromy_stability(formulation, y, SPEED, **kw)


def test_compact_stream_is_the_dense_stream_on_the_shipped_model(shipped, monkeypatch):
    """hill_stability(method='auto') at 150 rad/s (H = 5, 256 steps, 14 modes, 3 parts):
    every part requested and received in the compact form, and the same critical multipliers
    (REL) and verdict as the dense stream of the same samples."""
    hb, y = shipped
    monkeypatch.setattr(sr, "STREAM_ENTRIES", 8 * 66 * 66 * 100)       # 100 steps a part
    spy = CompactSpy(hb)
    new = hill_stability(spy, y, SPEED, method="auto")
    parts = spy.calls[1:]
    assert len(parts) == 3 and all(c == (True, "CompactJacobian") for c in parts)
    ref = dense_stream(hb, y, monkeypatch)
    assert_same(new, ref)
    assert new.n_modes == 14 and not new.stable


def test_an_element_without_a_compact_form_keeps_the_dense_stream(shipped, monkeypatch):
    """The element's evaluate_compact declining (None, as a Fourier-interpolated or rigid
    casing does): linearization(…, compact=True) returns the dense arrays and the stream takes
    them — the same multipliers (REL) as the compact stream."""
    hb, y = shipped
    new = reduced_monodromy_stability(hb, y, SPEED, steps=64)
    el = hb.problem.elements[0]
    monkeypatch.setattr(el, "evaluate_compact", lambda u, v, phase: None)
    lin = hb.linearization(y, SPEED, n_time=64, samples=np.arange(9), compact=True)
    assert isinstance(lin["Ju"], np.ndarray) and lin["Ju"].shape == (66, 66, 9)
    assert_same(reduced_monodromy_stability(hb, y, SPEED, steps=64), new)


def zero_from(first):
    """In contact at every sample before ``first`` (A offset by 10 N/m: every casing row),
    contact-free from there on (the first contact-free sample in the last parts)."""
    def rewrite(J, idx):
        keep = (idx < first).astype(float)
        return CompactJacobian(J.rows, J.cols, J.S * keep[:, None], J.Q,
                               (J.A + 10.0) * keep[:, None, None], J.B * keep[:, None, None])
    return rewrite


def nothing(J, idx):
    return CompactJacobian(J.rows, J.cols, 0 * J.S, J.Q, 0 * J.A, 0 * J.B)


def constant(J, idx):
    """One constant nonzero Jacobian at every sample: ∂f/∂q = −1e5 N/m on the diagonal (a
    stiffening spring on every contact DOF)."""
    S = np.broadcast_to(np.where(J.rows == J.cols, -1.0e5, 0.0), J.S.shape).copy()
    return CompactJacobian(J.rows, J.cols, S, J.Q, 0 * J.A, 0 * J.B)


@pytest.mark.parametrize("kind", ["contact-free last", "constant", "none"])
def test_invariance_decided_on_compact_parts_is_the_dense_decision(shipped, monkeypatch, kind):
    """The time-invariance decision on compact parts (peak bounds, the largest sample made
    dense for the two-sample test; before a contact-free sample, the first sample against the
    one of the largest variation bound) equals the dense stream's on the same samples: contact
    everywhere but at the end (varying, decided in the first part by the variation), a
    constant nonzero Jacobian and no contact (invariant: the QEP of the mean). 64 steps,
    10 modes, 4 parts; REL as above."""
    hb, y = shipped
    monkeypatch.setattr(sr, "STREAM_ENTRIES", 4 * 66 * 66 * 20)        # 20 steps a part
    spy = CompactSpy(hb, {"contact-free last": zero_from(4 * 60 - 2), "constant": constant,
                          "none": nothing}[kind])
    kw = dict(steps=64, substeps=2, n_modes=10)
    new = reduced_monodromy_stability(spy, y, SPEED, **kw)
    assert all(c == (True, "CompactJacobian") for c in spy.calls[1:])
    ref = dense_stream(spy, y, monkeypatch, **kw)
    assert all(c == (False, "ndarray") for c in spy.calls[len(spy.calls) // 2 + 1:])
    assert_same(new, ref)


class Perturbed:
    """A formulation whose dense sample Jacobians ∂f/∂q are scaled by 1 + ``rel`` (no
    ``compact`` keyword: the dense stream): the route's own response to round-off in J."""

    def __init__(self, hb, rel):
        self.hb, self.rel = hb, rel

    def __getattr__(self, name):
        return getattr(self.hb, name)

    def linearization(self, y, lam, n_time=None, samples=None):
        lin = self.hb.linearization(y, lam, n_time=n_time, samples=samples)
        return dict(lin, Ju=lin["Ju"] * (1.0 + self.rel)) if lin["Ju"].shape[-1] > 1 else lin


@pytest.mark.slow
def test_compact_stream_is_the_dense_stream_at_48_blades(monkeypatch):
    """The 48-blade member of the benchmark family (130 contact DOFs, H = 5, 128 steps): the
    same verdict as the dense stream and the same critical multipliers within the dense
    route's own round-off response — 10 × the change of μ when the dense ∂f/∂q is scaled by
    1 + 4ε (measured: compact vs dense 1.6e-10 relative on the critical pair 6.46 ± 1.03i,
    1e-16 on the others; the 4ε scaling moves it by 8.5e-11: the critical pair of this Φ is
    that ill-conditioned), at least REL."""
    hb, y = bladed(48)
    new = reduced_monodromy_stability(hb, y, SPEED, steps=128)
    ref = dense_stream(hb, y, monkeypatch, steps=128)
    assert new.stable == ref.stable and new.n_modes == ref.n_modes and not new.stable
    a, b = critical_multipliers(new, 6), critical_multipliers(ref, 6)
    c = critical_multipliers(reduced_monodromy_stability(
        Perturbed(hb, 4 * np.finfo(float).eps), y, SPEED, steps=128), 6)
    sensitivity = np.max(np.abs(c - b))
    assert 0 < sensitivity < 1e-6 * np.abs(b).max()           # round-off, not a change
    assert np.max(np.abs(a - b)) <= max(REL * np.abs(b).max(), 10 * sensitivity)
