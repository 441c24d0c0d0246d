"""Linear analyses of a :class:`~windmill_fe.system.assembly.LinearSystem`: damped modes, Campbell
diagrams with MAC tracking and critical speeds, unbalance response and FRFs.

Modules: :mod:`~windmill_fe.linear.eigensolver` (the verified eigen-solver, mode selection,
whirl), :mod:`~windmill_fe.linear.modes` (:func:`modal`), :mod:`~windmill_fe.linear.tracking`
(:func:`campbell`, critical speeds), :mod:`~windmill_fe.linear.response`
(:func:`unbalance_response`, :func:`frf`), :mod:`~windmill_fe.linear.shapes` (MAC, shape
normalisation, eigenvalue clusters), :mod:`~windmill_fe.linear.processing` (selection,
normalisation and whirl of the modes; compiled with the other kernels),
:mod:`~windmill_fe.linear.arguments`; the numerical
kernels (LU, Krylov–Schur, dense QEP, inertia counts) are in :mod:`windmill_fe.system.linalg`.

Equation of motion at reference speed Ω [rad/s] (ARCHITECTURE.md):
M q'' + (C(Ω) + Ω G_Ω) q' + K(Ω) q = f, with D = C + Ω G_Ω the velocity matrix.

Eigenproblem. λ² M φ + λ D φ + K φ = 0 is solved as the first-order pencil A z = λ B z with
z = [φ; λφ], A = [[0, I], [−K, −D]], B = blkdiag(I, M).

* dense (by default modal: n ≤ 25 √n_modes DOFs; Campbell: n ≤ 40; FRF by modal
  superposition: n ≤ 600 — the first two the crossovers measured by benchmarks/linear.py): DOFs with neither mass nor damping (a
  stator DOF with only a spring) are condensed statically first (exact: their rows of M and D
  are zero), the rest is diagonally equilibrated (M_ii → 1) and the spectrum scaled by
  ω_s = sqrt(max K_ii / M_ii). With M regular, the standard eigenproblem of B⁻¹A
  (``numpy.linalg.eig``, several times faster than QZ; left vectors from the inverse of the
  right ones); otherwise QZ (``scipy.linalg.eig(A, B)``), where the infinite eigenvalues of
  massless damped DOFs come out as |λ/ω_s| > 1e8 and are dropped.
* sparse: shift-invert on (A − σB)⁻¹B with a real shift σ < 0, λ = σ + 1/ν. Only the n × n
  matrix K + σD + σ²M is factorised (sparse LU, SuperLU): (A − σB)⁻¹ is applied by block
  elimination. The eigen-solver is a Krylov–Schur restarted Arnoldi (system/linalg.py)
  (:func:`krylov_schur`) rather than ARPACK: SciPy's ARPACK spent ~0.3 s per call just
  extracting eigenvectors for 2000 DOFs, and a single-vector Krylov method (ARPACK too) can
  silently return only one copy of an exactly repeated eigenvalue (every y/z pair of an
  isotropic rotor at standstill); ours verifies the converged set from a fresh direction. The
  state is scaled as [q; v/ω0] (ω0 ~ the wanted |λ|) to keep the operator far from
  non-normal. Infinite eigenvalues are ν = 0 and never found. Campbell diagrams start every
  speed after the first from the previous speed's modes, and there ARPACK
  (``scipy.sparse.linalg.eigs``, compiled bookkeeping: half the time of ours on a few hundred
  DOFs) is used where the Arnoldi expansion is not compiled, else Krylov–Schur in a subspace
  of 2k without its verification pass: the warm result is checked as any other (below) and a
  failure is redone by the verified Krylov–Schur from a fresh start. Before that, with the
  compiled kernels on a band (speed-independent system): the Newton warm path
  (:mod:`windmill_fe.linear.warm`) — each pair of the previous speed extrapolated in Ω and
  refined by compiled residual inverse iteration on its own complex band LU, checked (each to
  its own eigenvalue, none twice) and verified as any other; any failure goes on to the warm
  Krylov–Schur solve (measured on the 204-DOF rotor: 1.3–1.6× the diagram's speed, CPU).
  For a speed-independent system
  the sparsity pattern of K, C, G, M is merged once and only the numbers change with speed.
  A mostly full pattern (≥ 10 % of n², from 500 DOFs: a modal damping matrix
  C_modal = Σ 2ζω (Mφ)(Mφ)ᵀ is dense over the DOFs with mass) is factorised by LAPACK's dense
  LU and D + σM applied as a dense product instead (linalg.DenseLU).
  Campbell diagrams (and modal up to 2 000 DOFs) factorise narrowly banded matrices (rotors
  numbered node by node) with LAPACK's band LU instead of SuperLU (linalg.BandLU), and the
  operator applies one sparse product [D + σM, ω0 M] z per step; on a band LU the Arnoldi
  expansion (operator and Gram–Schmidt) is compiled by numba
  (linalg.compiled.band_arnoldi_expander), and so is the inertia count of the window check
  (LDLᴴ on the band, linalg.compiled.band_negative_count; SuperLU where it is undecided).
  σ starts at −1 rad/s and adapts once: to −max(0.3 |λ₁|, 1e-4 ω_s) when rigid-body modes
  are present (λ₁ the lowest flexible eigenvalue, ω_s = sqrt(max K_ii/M_ii) the top of the FE
  spectrum: K + σ²M is singular at σ = 0 and its condition ~ (ω_s/σ)² limits the accuracy),
  to −0.05 |λ₁| when σ is too large for the lowest modes to come first.
  Rigid-body modes: |λ| < rigid_tol · max(ω_ref, ω_s), as in the dense solver (they come out
  at ~sqrt(ε) ω_s from any solver, far above rigid_tol times the largest |λ| a shift-invert
  solve finds: the free-free rig_shaft_collets_reference then gave 40.8, 42.6, 97.2 … Hz).
  Every sparse result is checked before it is returned (_Solver._verify): relative residuals
  (normwise backward errors ≤ 1e-8) and completeness of the window by a Sylvester-inertia
  count of the conservative part K_s + iμD_s − μ²M (exact for undamped gyroscopic systems);
  a failure is retried once, then solved dense with a warning (≤ 2000 DOFs) or raised as
  ConvergenceError. Eigenvalues of conservative problems are polished by the quadratic
  Rayleigh functional. Dense results have their residuals checked too.
* uncoupled components (e.g. rotor and stator without contact) are solved separately, so that
  a mode of one is exactly zero on the other.

Mode selection. Modes with Im λ > 0 (one of each conjugate pair): the ``n_modes`` of lowest
|λ| (undamped natural frequency; so heavily damped high modes with a small Im λ do not crowd
out the lower ones, and dense and sparse solvers select alike), listed by Im λ; overdamped
(real) modes only with ``include_overdamped`` (competing for the same places, listed last);
rigid-body modes |λ| < rigid_tol · ω_ref are dropped and counted (ω_ref: the largest |λ|
computed, at least |σ|), ``n_rigid`` = their number of eigenvalues / 2.

Whirl. At nodes carrying both uy and uz: S_f = Σ|φ_uy + iφ_uz|², S_b = Σ|φ_uy − iφ_uz|² (the
squared forward / backward circular amplitudes, i.e. weighted by magnitude²); whirl index
w = (S_f − S_b)/(S_f + S_b); "forward" if w > whirl_tol, "backward" if w < −whirl_tol, else
"none" (planar, or no lateral motion). ``whirl_tol`` = 1e-3 by default: an elliptic orbit with
semi-axes a ≥ b has w = 2ab/(a² + b²), so only orbits flatter than b/a ≈ 5e-4 count as planar.
Modes without lateral translation (pure disc tilting) use the slopes (rz, −ry) instead.
Degenerate modes (|Δλ| ≤ 1e-8 |λ|, e.g. an isotropic rotor at standstill) are rotated within
their eigenspace into pure forward / backward circular modes (backward first), so that shapes
and whirl are well defined and Campbell tracking can start at Ω = 0.

Normalisation. Largest |translational component| = 1 and that component real positive (first
one within 1e-6 of the maximum, so that ties break by DOF order); rotations only if the mode
has no translation (translations below 1e-6 of the largest component).
"""
from __future__ import annotations

# the thresholds (DENSE_MAX_DOFS, ...) are read by the submodule that defines them: set them
# there (e.g. windmill_fe.linear.eigensolver.SPARSE_FALLBACK_DENSE_MAX_DOFS)
from windmill_fe.linear.eigensolver import (BACKWARD_ERROR_TOL, CAMPBELL_DENSE_MAX_DOFS,  # noqa: F401
                                            DENSE_MAX_DOFS, SPARSE_FALLBACK_DENSE_MAX_DOFS,
                                            MODAL_DENSE_DOFS_PER_SQRT_MODE, modal_dense_max,
                                            DofGeometry, EigenSolver, SubSystem, mac)
from windmill_fe.linear.modes import modal
from windmill_fe.linear.response import frf, unbalance_response
from windmill_fe.linear.tracking import CRITICAL_XTOL, campbell  # noqa: F401
from windmill_fe.results import FRF, Campbell, Modes, UnbalanceResponse  # noqa: F401

__all__ = ["modal", "campbell", "unbalance_response", "frf", "mac", "DENSE_MAX_DOFS",
           "CAMPBELL_DENSE_MAX_DOFS"]
