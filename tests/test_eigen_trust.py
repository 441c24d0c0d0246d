"""Trust in the eigen-solvers (issue 14, item 1): the sparse shift-invert solver against the
dense one on every shipped model and on generated free-free, free-free-with-springs and
clustered-spectrum models; the checks every eigen-result passes before it is returned
(relative residuals, Sylvester-inertia completeness count) and what happens when one fails
(a retry, a dense fallback with a warning, or a ConvergenceError).

Tolerances, and why:

* sparse vs dense eigenvalues 2e-8 relative: both solve the same eigenproblem. The dense
  solver's absolute error is ~ε ω_max (ω_max the top of the FE spectrum), i.e. up to ~1e-9
  relative on the lowest modes of the finest shipped model (rig_shaft_collets_reference, with
  1e8 N/m interface springs on 10 mm elements: measured 1.6e-9 sparse vs dense, the dense pairs
  themselves split by up to 5e-10); the sparse one is converged to 1e-13 and Rayleigh–Ritz
  refined. The wrong spectra this guards against are off by 1 % to 600 %.
  Eigenvalues near zero are intrinsically less accurate in relative terms: a backward-stable
  solver perturbs K by ~ε‖K‖ ~ ε ω_s² M (ω_s = sqrt(max K_ii/M_ii), the top of the FE
  spectrum), which moves a mode of frequency ω by ~ε ω_s²/ω, i.e. ε (ω_s/ω)² relative. That is
  the rigid-body "noise" and the accuracy of the nutation mode a free rotor gets at speed
  (0.3 Hz in the tied free-free pair at 500 rad/s: dense and sparse differ by 3e-5 there,
  both within the bound): each mode is compared to 2e-8 + 100 ε (ω_s/|λ|)² (100: the norm
  constants).
* rigid-body counts exact (integers).
* inertia counts exact (integers) against numpy's eigvalsh.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import windmill_fe as wf
from windmill_fe import ConvergenceError, linear
from windmill_fe.system.linalg import backward_errors, negative_count

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "models").glob("*.yaml"))
TWO_PI = 2 * np.pi
RTOL_SPARSE_DENSE = 2e-8  # see the module docstring


def _load(text, name="generated.yaml"):
    return wf.assemble(wf.load_model(name, text=text))


def _rel_diff(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.abs(b))) if b.size else 0.0


def _compare(system, speed, n_modes=8):
    """Sparse and dense modes at ``speed``; asserts the same count and rigid-body count and
    returns the largest relative eigenvalue difference."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a dense fallback would hide a failing sparse solve
        s = linear.modal(system, speed, n_modes, sparse=True)
    d = linear.modal(system, speed, n_modes, sparse=False)
    assert s.method == "sparse" or system.n <= 4 * n_modes + 8  # tiny: dense by design
    assert s.n_modes == d.n_modes and s.n_rigid == d.n_rigid
    w_s = linear.EigenSolver(system).spectral_scale(speed)
    a = np.abs(d.eigenvalues)
    allowed = RTOL_SPARSE_DENSE + 100 * np.finfo(float).eps * (w_s / a) ** 2
    rel = np.maximum(np.abs(s.eigenvalues - d.eigenvalues) / a,
                     np.abs(s.frequency_hz - d.frequency_hz) / np.abs(d.frequency_hz))
    return float(np.max(rel / allowed)) * RTOL_SPARSE_DENSE  # ≤ RTOL_SPARSE_DENSE: passes


# ============================================================================ generated models

def free_free_shaft(n_el=150, dofs6=True):
    """1 m × Ø12 mm steel shaft, free-free; all six DOFs per node (6 rigid-body modes:
    translations, tilts, axial, torsion) unless ``dofs6`` is False (lateral only: 4)."""
    cons = "" if dofs6 else (
        "constraints:\n  - {nodes: [" + ", ".join(str(i) for i in range(1, n_el + 2))
        + "], dofs: [ux, rx]}\n")
    return _load(f"""\
materials: {{steel: {{E: 211.0e9, rho: 7810.0, nu: 0.3}}}}
spools: {{shaft: {{speed_ratio: 1.0}}}}
nodes:
  - line: {{first_id: 1, count: {n_el + 1}, start: [0, 0, 0], end: [1.0, 0, 0]}}
elements:
  - {{type: timoshenko_beam, chain: {{first: 1, last: {n_el + 1}}}, material: steel,
      outer_diameter: 12 mm, spool: shaft}}
  - {{type: disc, node: {n_el // 5 + 1}, mass: 1.2, Ip: 0.004, Id: 0.002, spool: shaft}}
{cons}""")


def free_free_with_springs():
    """Two free-free shafts (80 + 40 elements of 10 mm, all six DOFs) tied by stiff radial
    springs at three nodes (no tilt or torsional ties): 6 rigid-body modes of the assembly plus
    the free torsion of the second shaft, stiff ties (1e8 N/m) on fine elements — the setting
    of rig_shaft_collets_reference."""
    ties = "\n".join(f"  - {{type: bearing, nodes: [{a}, {b}], k: 1e8, kxx: 1e8}}"
                     for a, b in ((31, 1001), (51, 1021), (71, 1041)))
    return _load(f"""\
materials: {{steel: {{E: 205.0e9, rho: 7810.0, nu: 0.3}}}}
spools: {{shaft: {{speed_ratio: 1.0}}}}
nodes:
  - line: {{first_id: 1, count: 81, start: [0, 0, 0], end: [0.8, 0, 0]}}
  - line: {{first_id: 1001, count: 41, start: [0.3, 0, 0], end: [0.7, 0, 0]}}
elements:
  - {{type: timoshenko_beam, chain: {{first: 1, last: 81}}, material: steel,
      outer_diameter: 12 mm, spool: shaft}}
  - {{type: timoshenko_beam, chain: {{first: 1001, last: 1041}}, material: steel,
      outer_diameter: 30 mm, inner_diameter: 12 mm, spool: shaft}}
{ties}
""")


def clustered(n_blades=8):
    """A shaft on two bearings carrying ``n_blades`` identical point masses, each on its own
    isotropic spring to the same hub node: the blades' in-phase mode couples to the shaft, the
    other n − 1 combinations (× 2 planes) form one exactly repeated eigenvalue of multiplicity
    2(n − 1) inside the window, with the shaft's pairs around it."""
    nodes = "\n".join(f"  - {{id: {100 + j}, x: 0.25}}" for j in range(n_blades))
    blades = "\n".join(
        f"  - {{type: bearing, nodes: [11, {100 + j}], k: 2.0e5}}\n"
        f"  - {{type: point_mass, node: {100 + j}, mass: 0.05, dofs: [uy, uz]}}"
        for j in range(n_blades))
    return _load(f"""\
materials: {{steel: {{E: 211.0e9, rho: 7810.0, nu: 0.3}}}}
spools: {{shaft: {{speed_ratio: 1.0}}}}
nodes:
  - line: {{first_id: 1, count: 41, start: [0, 0, 0], end: [1.0, 0, 0]}}
{nodes}
elements:
  - {{type: timoshenko_beam, chain: {{first: 1, last: 41}}, material: steel,
      outer_diameter: 20 mm, spool: shaft}}
  - {{type: bearing, nodes: [5], k: 1e6}}
  - {{type: bearing, nodes: [37], k: 1e6}}
{blades}
constraints:
  - {{nodes: [{", ".join(str(i) for i in range(1, 42))}], dofs: [ux, rx]}}
""")


# ============================================================================ sparse vs dense

@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_sparse_equals_dense_on_every_shipped_model(path):
    """Every shipped model at standstill and at speed (gyroscopic): the same modes from both
    solvers. rig_shaft_collets_reference (732 DOFs, free-free, 9 rigid-body modes) gave
    40.8, 42.6, 97.2 … Hz sparse against 43.14 ×2, 130.58 ×2 … dense."""
    system = wf.assemble(wf.load_model(path))
    worst = max(_compare(system, speed) for speed in (0.0, 300.0))
    assert worst <= RTOL_SPARSE_DENSE, f"{path.stem}: {worst:.2e}"


def test_reference_collets_model_lowest_modes():
    """The issue's case, with the dense figures quoted there (0.01 Hz: the quoted digits)."""
    system = wf.assemble(wf.load_model(ROOT / "models" / "rig_shaft_collets_reference.yaml"))
    m = linear.modal(system, 0.0, 8, sparse=True)
    assert m.n_rigid == 9
    np.testing.assert_allclose(m.frequency_hz, np.repeat([43.14, 130.58, 261.20, 439.96], 2),
                               atol=0.01)


@pytest.mark.parametrize("build, speeds", [
    (lambda: free_free_shaft(150), (0.0, 500.0)),
    (lambda: free_free_shaft(160, dofs6=False), (0.0, 500.0)),
    (free_free_with_springs, (0.0, 500.0)),
    (clustered, (0.0, 200.0)),
], ids=["free_free_6dof", "free_free_lateral", "free_free_springs", "clustered"])
def test_sparse_equals_dense_on_generated_models(build, speeds):
    system = build()
    for speed in speeds:
        for n_modes in (6, 12):
            worst = _compare(system, speed, n_modes)
            assert worst <= RTOL_SPARSE_DENSE, (speed, n_modes, worst)


def test_clustered_model_has_the_repeated_eigenvalue():
    """The 2(n − 1)-fold blade eigenvalue sqrt(k/m) is found with its full multiplicity
    (1e-9 relative: an exactly repeated eigenvalue, resolved to the solver's accuracy)."""
    system = clustered(8)
    w_blade = np.sqrt(2.0e5 / 0.05)
    m = linear.modal(system, 0.0, 26, sparse=True)
    hits = np.abs(np.abs(m.eigenvalues) / w_blade - 1) < 1e-9
    assert hits.sum() == 14
    assert m.frequency_hz.min() < w_blade / TWO_PI < m.frequency_hz.max()  # inside the window


def test_rigid_body_modes_counted_alike_in_both_solvers():
    """6 rigid-body modes of the free 6-DOF shaft, 4 of the lateral one, 7 of the tied pair."""
    for build, n in ((lambda: free_free_shaft(150), 6),
                     (lambda: free_free_shaft(160, dofs6=False), 4),
                     (free_free_with_springs, 7)):
        system = build()
        for sparse in (True, False):
            assert linear.modal(system, 0.0, 6, sparse=sparse).n_rigid == n


def test_campbell_sparse_equals_dense_on_the_free_free_reference():
    """windmill campbell on the reference model (sparse above 150 DOFs): the same diagram as
    the dense solver, no duplicated critical speeds."""
    system = wf.assemble(wf.load_model(ROOT / "models" / "rig_shaft_collets_reference.yaml"))
    speeds = np.linspace(0.0, 3000.0, 3)  # 3 dense 732-DOF solves: the slow side
    cs = linear.campbell(system, speeds, n_modes=6)
    cd = linear.campbell(system, speeds, n_modes=6, sparse=False, refine=0)  # frequencies
    np.testing.assert_allclose(np.sort(cs.frequencies, axis=1), np.sort(cd.frequencies, axis=1),
                               rtol=RTOL_SPARSE_DENSE)
    key = lambda c: (round(c["speed_rad_s"], 6), round(c["frequency_hz"], 6))
    assert len({key(c) for c in cs.critical_speeds}) == len(cs.critical_speeds)


# ============================================================================ the checks

def test_residuals_of_returned_modes_are_round_off():
    """The relative residual of every returned pair (the quantity the solvers check) is at
    round-off level: ≤ 1e-11 (measured ≤ 2e-12 on the free-free reference)."""
    system = wf.assemble(wf.load_model(ROOT / "models" / "rig_shaft_collets_reference.yaml"))
    M, C, K, G = system.matrices_at(300.0)
    for sparse in (True, False):
        m = linear.modal(system, 300.0, 8, sparse=sparse)
        be = backward_errors(M, C + 300.0 * G, K, m.eigenvalues, m.shapes)
        assert np.all(be < 1e-11), (sparse, be)


@pytest.mark.parametrize("cplx", [False, True])
def test_negative_count_is_the_inertia(cplx):
    """Sylvester count of a sparse symmetric / Hermitian K − μM against eigvalsh, at several
    μ; and the dense fallback when SuperLU has to pivot off the diagonal (zero diagonal)."""
    rng = np.random.default_rng(3)
    n = 60
    A = sp.random(n, n, density=0.1, random_state=4) * 10
    K = (A @ A.T + sp.identity(n)).tocsc()
    if cplx:
        B = sp.random(n, n, density=0.1, random_state=5)
        K = (K + 1j * 3 * (B - B.T)).tocsc()
    Mm = sp.diags(rng.uniform(0.5, 2.0, n)).tocsc()
    ev = np.linalg.eigvalsh(K.toarray())
    for mu in (0.0, 0.5 * ev.min(), np.median(ev), 2 * ev.max()):
        A = (K - mu * Mm).tocsc()
        expect = int(np.sum(np.linalg.eigvalsh(A.toarray()) < 0))
        assert negative_count(A) == expect
    J = sp.csc_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))  # needs a 2 × 2 pivot
    assert negative_count(J) == 1


def _drop_one_pair(monkeypatch, which):
    """Make the Krylov solver lose the conjugate pair of its ``which``-th lowest flexible
    eigenvalue (what a failed convergence looks like from outside)."""
    orig = linear.EigenSolver._arnoldi
    calls = []

    def lossy(self, speed, sigma, k, v0=None, which_="LM"):
        lam, Q = orig(self, speed, sigma, k, v0, which_)
        calls.append(sigma)
        a = np.abs(lam)
        flex = np.flatnonzero((a > 1e-3 * a.max()) & (lam.imag > 0))
        j = flex[np.argsort(a[flex])[which]]
        keep = np.abs(lam - lam[j]) > 1e-9 * a[j]  # drops λ_j (and an exact copy)
        keep &= np.abs(lam - np.conj(lam[j])) > 1e-9 * a[j]
        return lam[keep], Q[:, keep]

    monkeypatch.setattr(linear.EigenSolver, "_arnoldi", lossy)
    return calls


def test_a_missing_mode_is_detected_and_solved_dense(monkeypatch):
    """A sparse solution missing a mode inside the window fails the inertia count (exact
    here: undamped, gyroscopic); retried, it fails again, and the dense solver answers with a
    warning — the right modes, not a shifted list."""
    system = free_free_shaft(150)
    d = linear.modal(system, 300.0, 8, sparse=False)
    calls = _drop_one_pair(monkeypatch, 2)
    with pytest.warns(RuntimeWarning, match="inertia count"):
        m = linear.modal(system, 300.0, 8, sparse=True)
    assert len(calls) >= 2  # the retry ran
    assert m.method == "dense"
    np.testing.assert_allclose(m.eigenvalues, d.eigenvalues, rtol=1e-12)


def test_a_missing_mode_above_the_dense_limit_is_an_error(monkeypatch):
    system = free_free_shaft(150)
    _drop_one_pair(monkeypatch, 1)
    monkeypatch.setattr(linear.eigensolver, "SPARSE_FALLBACK_DENSE_MAX_DOFS", 100)
    with pytest.raises(ConvergenceError, match="failed its check.*inertia count"):
        linear.modal(system, 0.0, 8, sparse=True)


def test_a_wrong_eigenpair_is_detected(monkeypatch):
    """Returned vectors off by 1e-3 (what an unconverged solve looks like) fail the residual
    check; with no dense fallback allowed, a ConvergenceError says so."""
    orig = linear.EigenSolver._arnoldi
    rng = np.random.default_rng(7)

    def bad(self, speed, sigma, k, v0=None, which="LM"):
        lam, Q = orig(self, speed, sigma, k, v0, which)
        return lam, Q + 1e-3 * np.abs(Q).max(0) * rng.standard_normal(Q.shape)

    monkeypatch.setattr(linear.EigenSolver, "_arnoldi", bad)
    monkeypatch.setattr(linear.eigensolver, "SPARSE_FALLBACK_DENSE_MAX_DOFS", 100)
    with pytest.raises(ConvergenceError, match="relative residuals"):
        linear.modal(free_free_shaft(150), 0.0, 8, sparse=True)
