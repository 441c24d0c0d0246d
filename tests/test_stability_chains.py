"""Hill's method chain by chain (issue 17 item 3): where the element Jacobians along the orbit
couple the harmonics only in steps of d (solvers/exponents.py ``coupling_step``), Hill's matrix
is the direct sum of the chains n ≡ r (mod d) and solvers/stability.py solves them one by one.
Checked against the undivided eigen-solution of the exponential-basis matrices
(``hill_matrices``, an independent construction) and against the undivided route point by point
along the Table 4.1 branch."""
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from windmill_fe.solvers import stability
from windmill_fe.solvers.continuation import continue_branch
from windmill_fe.solvers.exponents import coupling_step
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.stability import harmonic_chains, hill_matrices, hill_stability

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import periodic as periodic_bench  # noqa: E402  (Table 4.1 and the NLvib peer case)

CONTACT = 1.3463657653445684     # Ω in full annular rub on the Table 4.1 branch (smooth_linear)


def rub(nu=1, H=6, speed=CONTACT):
    hb = HarmonicBalance(periodic_bench.jeffcott(), harmonics=H, nu=nu)
    y = hb.newton(speed)[0]
    return hb, y


def sorted_c(z):
    z = np.asarray(z)
    return z[np.lexsort((np.round(z.imag, 7), np.round(z.real, 7)))]


def full_spectrum(lin, H):
    """Finite eigenvalues of Hill's QEP from the undivided complex-basis matrices (companion
    form, M nonsingular here): the reference the chains must reproduce."""
    Mt, Ct, Et, _ = hill_matrices(lin, H)
    n = Mt.shape[0]
    Mi = np.linalg.inv(Mt)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Et, -Mi @ Ct]])
    return sla.eigvals(A)


@pytest.mark.parametrize("nu, step, n_chains", [(1, 2, 2), (2, 4, 3)])
def test_coupling_step_of_a_circular_rub_orbit(nu, step, n_chains):
    """A circular rub orbit of the isotropic Table 4.1 rotor: its Jacobian has the harmonics
    0 and ±2 of Ω only (the contact direction turns with the whirl), i.e. steps of 2ν in the
    fundamental ω = Ω/ν; the real-basis chains are k ≡ ±r (mod d)."""
    hb, y = rub(nu, 6 * nu)
    lin = hb.linearization(y, CONTACT)
    assert coupling_step(lin) == step
    chains = harmonic_chains(3 * nu, step)
    assert len(chains) == n_chains
    assert sorted(np.concatenate(chains).tolist()) == list(range(2 * 3 * nu + 1))
    ka = np.concatenate([[0], np.repeat(np.arange(1, 3 * nu + 1), 2)])
    for c in chains:   # one residue class ±r per chain
        r = np.unique(np.minimum(ka[c] % step, step - ka[c] % step))
        assert r.size == 1


def test_coupling_step_out_of_contact_and_without_structure():
    """Out of contact (Ω = 2.5 on Table 4.1) every Ĵ_l vanishes: 0 (time-invariant); the NLvib
    unilateral spring (one DOF, all harmonics in its kinked Jacobian): 1, nothing to split."""
    hb, y = rub(1, 6, 2.5)
    assert coupling_step(hb.linearization(y, 2.5)) == 0
    prob, F = periodic_bench._peer_linear_force(0.0)
    hb = HarmonicBalance(prob, harmonics=21, n_time=1024, harmonic_forces={1: F})
    br = continue_branch(hb, 0.8, 0.5, progress=False, stability=False)
    i = int(np.argmax(br.amplitude("q1")))          # the resonance peak: deep in contact
    lin = hb.linearization(br.states[i], br.parameters[i])
    assert np.abs(lin["Ju"]).max() > 0
    assert coupling_step(lin) == 1


@pytest.mark.parametrize("nu, H", [(1, 3), (1, 5), (2, 6)])
def test_chain_eigenvalues_equal_the_undivided_matrix(nu, H):
    """The eigenvalues solved chain by chain (_hill, real basis) equal those of the undivided
    exponential-basis Hill matrix, all (2H+1)·8 of them, to 1e-9 relative to the largest
    (the couplings left out are round-off, ~1e-15 of |J|; eigenvalues of a nonnormal
    companion matrix amplify that by its condition, ~1e4 here)."""
    hb, y = rub(nu, 6 * nu)
    lin = hb.linearization(y, CONTACT)
    w = lin["omega"]
    lam = stability._hill(lin, H, 2 * H + 1, w, "full", 30, "centre", None, vectors=False)
    ref = full_spectrum(lin, H)
    assert lam.size == ref.size == (2 * H + 1) * 8
    d = np.abs(sorted_c(lam) - sorted_c(ref)).max()
    assert d <= 1e-9 * np.abs(ref).max()


def test_hill_along_the_table41_branch_equals_the_undivided_route(monkeypatch):
    """Every point of peers.py's hill branch (Ω 0.2 → 3, H = 10, 69 points, 54 in contact):
    the exponents chain by chain equal the undivided solve's (coupling_step forced to ≤ 1) to
    1e-10, with the same basis H, selection and verdict."""
    hb = HarmonicBalance(periodic_bench.jeffcott(), harmonics=10)
    br = continue_branch(hb, 0.2, 3.0, progress=False, stability=False)
    fast = [hill_stability(hb, y, lam) for lam, y in zip(br.parameters, br.states)]
    # the undivided solve: step 1 wherever the Jacobians vary (0 keeps the time-invariant
    # shortcut, taken on both routes)
    monkeypatch.setattr(stability, "coupling_step", lambda lin: min(coupling_step(lin), 1))
    slow = [hill_stability(hb, y, lam) for lam, y in zip(br.parameters, br.states)]
    n_split = 0
    for a, b in zip(fast, slow):
        assert (a.H, a.selection, a.stable) == (b.H, b.selection, b.stable)
        assert a.exponents.size == b.exponents.size
        assert np.abs(sorted_c(a.exponents) - sorted_c(b.exponents)).max() <= 1e-10
        n_split += a.H > 0
    assert n_split >= 40      # the chains were used (in contact), not only the shortcut


@pytest.mark.parametrize("gamma_m", [0.5, 0.0])
def test_small_basis_matrices_are_the_leading_block_of_the_check_basis(gamma_m):
    """Entry (k, j) of the real-basis Hill matrices does not depend on the truncation, so the
    H = 3 matrices are the leading 7·n rows and columns of the H = 5 ones, bit for bit — what
    hill_stability builds once per point (also with a massless stator, γ_m = 0)."""
    hb = HarmonicBalance(periodic_bench.jeffcott(gamma_m=gamma_m), harmonics=10)
    y = hb.newton(CONTACT)[0]
    lin = hb.linearization(y, CONTACT)
    blocks = stability.block_matrices(lin, "full", 30)
    C3, E3 = stability._real_hill_matrices(lin, 3, blocks)
    C5, E5 = stability._real_hill_matrices(lin, 5, blocks)
    assert np.abs(lin["Ju"]).max() > 0
    assert np.array_equal(C3, C5[:28, :28]) and np.array_equal(E3, E5[:28, :28])
