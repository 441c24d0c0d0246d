"""The reduced monodromy at scale (issue 18): the contact steps read in place, the runs of
steps without contact as binary powers of exp(h A₀), the product in time order, and the
cheap time-invariance decision — checked against a straightforward step-by-step product of
the same Magnus scheme written here, on the shipped bladed_disc_casing at H = 5 (at H = 2
some blade touches at every sample)."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.exponents import craig_bampton_of, is_time_invariant
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability_reduced import (_time_invariant, critical_multipliers,
                                                   reduced_monodromy_stability)

SPEED = 150.0
STEPS, SUBSTEPS, MODES = 64, 2, 10


@pytest.fixture(scope="module")
def h5_orbit():
    model = wf.load_model("bladed_disc_casing")
    hb = HarmonicBalance(NonlinearProblem(wf.assemble(model), speed=SPEED), harmonics=5)
    y, _, _ = hb.newton(SPEED)
    lin = hb.linearization(y, SPEED, n_time=2 * SUBSTEPS * STEPS)
    return hb, y, lin


def reference_multipliers(lin, n_modes, steps, substeps):
    """Φ = E_{n−1} ⋯ E_0 one step at a time, every step's exponential from its own samples
    (module doc of stability_reduced: Simpson ∫A over q = 2·substeps panels, 4th-order Magnus
    with the commutator of the step's end matrices), no run or batch shortcuts."""
    T = craig_bampton_of(lin, n_modes)
    Mr, Dr, Kr = (T.T @ (A @ T) for A in (lin["M"], lin["D"], lin["K"]))
    r, nl = Mr.shape[0], len(lin["nl_index"])
    Mi = np.linalg.inv(Mr)

    def A_of(Jq, Jd):
        A = np.zeros((2 * r, 2 * r))
        A[:r, r:] = np.eye(r)
        A[r:, :r] = -Mi @ Kr
        A[r:, r:] = -Mi @ Dr
        A[r:, :nl] += Mi[:, :nl] @ Jq
        A[r:, r:r + nl] += Mi[:, :nl] @ Jd
        return A
    q = 2 * substeps
    ns = lin["Ju"].shape[-1]
    h = 2 * np.pi / float(lin["omega"]) / steps
    w = np.ones(q + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w /= 3.0 * q
    Phi = np.eye(2 * r)
    for i in range(steps):
        k = [(i * q + j) % ns for j in range(q + 1)]
        Iu = sum(w[j] * lin["Ju"][:, :, k[j]] for j in range(q + 1))
        Iv = sum(w[j] * lin["Jv"][:, :, k[j]] for j in range(q + 1))
        Aa = A_of(lin["Ju"][:, :, k[0]], lin["Jv"][:, :, k[0]])
        Ab = A_of(lin["Ju"][:, :, k[-1]], lin["Jv"][:, :, k[-1]])
        Phi = sla.expm(h * A_of(Iu, Iv) + h * h / 12 * (Ab @ Aa - Aa @ Ab)) @ Phi
    return np.linalg.eigvals(Phi)


def test_reduced_monodromy_is_the_step_by_step_product(h5_orbit):
    """The orbit leaves contact on part of the period (so the runs of contact-free steps are
    taken as powers) and the multipliers equal the plain step-by-step product. 1e-10
    relative: round-off of 64 products of 152 × 152 exponentials with |μ| ≤ ~3 (the two
    products only group the same factors differently)."""
    hb, y, lin = h5_orbit
    touching = np.abs(lin["Ju"]).reshape(-1, lin["Ju"].shape[-1]).max(axis=0) > 0
    assert 0 < touching.sum() < touching.size          # both kinds of steps are exercised
    res = reduced_monodromy_stability(hb, y, SPEED, n_modes=MODES, steps=STEPS,
                                      substeps=SUBSTEPS, lin=lin)
    mu = reference_multipliers(lin, MODES, STEPS, SUBSTEPS)
    order = np.lexsort((-mu.imag, -np.round(np.abs(mu), 12)))
    ref = mu[order[:6]]
    got = critical_multipliers(res, 6)
    assert np.max(np.abs(got - ref)) < 1e-10 * np.abs(ref).max()


@pytest.mark.parametrize("kind", ["contact", "constant", "none"])
def test_time_invariance_decision_is_the_full_scan(h5_orbit, kind):
    """The route's two-sample shortcut decides as is_time_invariant's full scan: a contact
    orbit (varying), a constant nonzero Jacobian and no contact at all (both invariant: the
    route then solves one QEP)."""
    hb, y, lin = h5_orbit
    if kind != "contact":
        J0 = np.full(lin["Ju"].shape[:2] + (1,), 1.0e5 if kind == "constant" else 0.0)
        lin = dict(lin, Ju=np.repeat(J0, lin["Ju"].shape[-1], axis=-1),
                   Jv=np.zeros_like(lin["Jv"]))
    assert is_time_invariant(lin) == (kind != "contact")
    assert _time_invariant(lin) == is_time_invariant(lin)
