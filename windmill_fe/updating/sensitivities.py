"""Undamped modes of a DOF block and their analytic sensitivities to updating parameters.

Eigenproblem (undamped, standstill): K φ = λ M φ, λ = ω², modes mass-normalised φᵀMφ = 1,
solved dense (``scipy.linalg.eigh``) on a block of DOFs that is decoupled from the rest (e.g.
one bending plane ``(uy, rz)`` of a straight beam model: the y/z pairs of an axisymmetric shaft
are then simple eigenvalues and their sensitivities are defined).

Sensitivities (Fox & Kapoor; eigenvectors by the modal method with the complete basis of the
block, which makes it exact, not a truncation):

* eigenvalue  dλ_k/dp = φ_kᵀ (∂K/∂p − λ_k ∂M/∂p) φ_k
* eigenvector dφ_k/dp = Σ_{j≠k} φ_j φ_jᵀ(∂K/∂p − λ_k ∂M/∂p)φ_k / (λ_k − λ_j)
                        − ½ (φ_kᵀ ∂M/∂p φ_k) φ_k
* frequency   df_k/dp = dλ_k/dp / (8 π² f_k)

∂K/∂p, ∂M/∂p are assembled from the elements the parameter changes only: exact (a secant over
p ± p/2, checked) where the element matrices are affine in p (E with G = E/(2(1+ν)), density,
point masses, spring stiffnesses); otherwise (section dimensions, E with an explicit G) the
Richardson-extrapolated central difference of the element matrices, relative error ~h⁴ with
h = 1e-3.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from windmill_fe.system.assembly import assemble_elements, assemble
from windmill_fe.system.linalg import one_blas_thread
from windmill_fe.element import AssemblyContext, is_nonlinear
from windmill_fe.updating.parameters import ParameterSet

#: largest block solved dense
DENSE_MAX = 3000
_REL_STEP = 1e-3


@dataclass
class BlockModes:
    """All undamped modes of a DOF block: λ [rad²/s²] ascending, Φ (n_block, n) mass-normalised,
    ``n_rigid`` leading rigid-body modes, ``dofs`` the (node, dof) labels of the block rows."""

    lam: np.ndarray
    Phi: np.ndarray
    n_rigid: int
    dofs: list
    index: np.ndarray  # global indices of the block in the system

    @property
    def flexible(self) -> np.ndarray:
        """Indices of the flexible modes."""
        return np.arange(self.n_rigid, len(self.lam))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies [Hz] of the flexible modes."""
        return np.sqrt(np.maximum(self.lam[self.n_rigid:], 0.0)) / (2 * np.pi)

    def rows(self, labels: Sequence) -> np.ndarray:
        """Block rows of (node, dof) labels; ValueError naming a label not in the block."""
        pos = {d: i for i, d in enumerate(self.dofs)}
        out = []
        for lab in labels:
            lab = (int(lab[0]), str(lab[1]))
            if lab not in pos:
                raise ValueError(f"DOF {lab} is not in the updating block (block DOF names: "
                                 f"{', '.join(sorted({d for _, d in self.dofs}))}; nodes "
                                 f"{self.dofs[0][0]}..{self.dofs[-1][0]})")
            out.append(pos[lab])
        return np.array(out, int)


def block_index(system, dofs: Sequence[str] | None) -> np.ndarray:
    """Global indices of the kept DOFs named in ``dofs`` (all when None); ValueError if the
    block is coupled to the other DOFs through M or K."""
    names = np.array([d for _, d in system.dofs])
    if dofs is None:
        return np.arange(system.n)
    idx = np.flatnonzero(np.isin(names, list(dofs)))
    if idx.size == 0:
        raise ValueError(f"no DOF of the model is named {', '.join(dofs)}")
    rest = np.setdiff1d(np.arange(system.n), idx)
    if rest.size:
        for name, A in (("K", system.K), ("M", system.M)):
            A = A.tocsr()
            c = abs(A[idx][:, rest]).max() if A[idx][:, rest].nnz else 0.0
            scale = abs(A).max()
            if c > 1e-12 * scale:
                raise ValueError(f"the DOFs {', '.join(dofs)} are coupled to the others through "
                                 f"{name} (|{name}_coupling| = {c:.3g}); choose a decoupled set "
                                 "(e.g. dofs=('uy', 'rz') for a straight beam along x) or None")
    return idx


def block_modes(system, index: np.ndarray, rigid_tol: float = 1e-5) -> BlockModes:
    """Dense undamped modes of the block (``scipy.linalg.eigh(K, M)``); rigid-body modes are
    those with λ < rigid_tol² λ_max (ω below rigid_tol times the block's highest ω), set to
    exactly 0."""
    if index.size > DENSE_MAX:
        raise ValueError(f"the updating eigen-solution is dense: the block has {index.size} "
                         f"DOFs (> {DENSE_MAX}); select a bending plane with dofs=...")
    K = system.K.tocsr()[index][:, index].toarray()
    M = system.M.tocsr()[index][:, index].toarray()
    if not np.all(np.diag(M) > 0):
        bad = [system.dofs[index[i]] for i in np.flatnonzero(~(np.diag(M) > 0))[:5]]
        raise ValueError(f"DOFs without mass in the updating block: {bad} (the dense "
                         "undamped solver needs M positive definite)")
    with one_blas_thread():  # ~30x faster for these sizes on a busy machine (measured)
        lam, Phi = sla.eigh(K, M, check_finite=False)
    n_rigid = int(np.sum(lam < rigid_tol ** 2 * lam[-1]))
    lam = lam.copy()
    lam[:n_rigid] = 0.0
    all_dofs = system.dofs  # a property that builds the whole list: read it once
    labels = [all_dofs[i] for i in index]
    return BlockModes(lam, Phi, n_rigid, labels, index)


def matrix_derivatives(pset: ParameterSet, values, system, index: np.ndarray,
                       rel_step: float = _REL_STEP) -> tuple[list, list]:
    """∂K/∂p_j, ∂M/∂p_j on the block (dense), from the affected elements only.

    Each is first taken as the secant over p ± p/2 (exact for matrices affine in p, free of
    round-off amplification) and checked against the Richardson-extrapolated central
    difference over steps h, 2h (h = rel_step · p; error O(h⁴)); where they differ by more
    than 1e-7 (relative) the matrices are not affine in p and the extrapolated difference is
    used."""
    values = pset.check_values(values)
    model = pset.model
    ctx = AssemblyContext(coords=model.coords, spool_ratio=model.spool_ratio,
                          speed=model.reference_speed)

    def mats(j, x):
        els = [e for e in pset.perturbed_elements(values, j, x) if not is_nonlinear(e)]
        part = assemble_elements(els, ctx, system.dof_map, system.spool_ratio)
        return (part["K"].tocsr()[index][:, index].toarray(),
                part["M"].tocsr()[index][:, index].toarray())

    dKs, dMs = [], []
    for j, v in enumerate(values):
        h = rel_step * max(abs(v), pset.params[j].scale * 1e-3)
        central = []
        for step in (h, 2 * h):
            (Kp, Mp), (Km, Mm) = mats(j, v + step), mats(j, v - step)
            central.append(((Kp - Km) / (2 * step), (Mp - Mm) / (2 * step)))
        rich = [(4 * a - b) / 3 for a, b in zip(central[0], central[1])]
        big = 0.5 * abs(v) if v != 0 else 0.5 * pset.params[j].scale
        (Kp, Mp), (Km, Mm) = mats(j, v + big), mats(j, v - big)
        secant = [(Kp - Km) / (2 * big), (Mp - Mm) / (2 * big)]
        out = []
        for r_, s_ in zip(rich, secant):
            ref = max(np.max(np.abs(s_)), np.max(np.abs(r_)))
            affine = ref == 0 or np.max(np.abs(r_ - s_)) <= 1e-7 * ref
            out.append(s_ if affine else r_)
        dKs.append(out[0])
        dMs.append(out[1])
    return dKs, dMs


def eigen_sensitivities(modes: BlockModes, dKs, dMs, selected: Sequence[int],
                        vectors: bool = True):
    """dλ (n_sel, n_p) and, with ``vectors``, dΦ (n_block, n_sel, n_p) of the modes
    ``selected`` (indices into ``modes.lam``), by the modal method on the complete basis."""
    lam, Phi = modes.lam, modes.Phi
    sel = np.asarray(selected, int)
    lk = lam[sel]
    gap = lk[None, :] - lam[:, None]  # (n, n_sel): λ_k − λ_j
    same = sel[None, :] == np.arange(len(lam))[:, None]
    close = (np.abs(gap) <= 1e-9 * np.maximum(np.abs(lk)[None, :], 1e-300)) & ~same
    if close.any():
        j, k = np.argwhere(close)[0]
        raise ValueError(f"mode {sel[k]} has a repeated eigenvalue (λ = {lk[k]:.6g}, also mode "
                         f"{j}): its sensitivity is undefined; restrict the block to one "
                         "bending plane (dofs=('uy', 'rz'))")
    n_p = len(dKs)
    dlam = np.empty((len(sel), n_p))
    dPhi = np.empty((Phi.shape[0], len(sel), n_p)) if vectors else None
    Ps = Phi[:, sel]
    for p in range(n_p):  # loop over parameters only
        A = Phi.T @ (dKs[p] @ Ps)  # (n, n_sel)
        B = Phi.T @ (dMs[p] @ Ps)
        F = A - lk[None, :] * B
        dlam[:, p] = F[sel, np.arange(len(sel))]
        if vectors:
            with np.errstate(divide="ignore", invalid="ignore"):
                C = np.where(same, 0.0, F / np.where(same, 1.0, gap))
            C[sel, np.arange(len(sel))] = -0.5 * B[sel, np.arange(len(sel))]
            dPhi[:, :, p] = Phi @ C
    return dlam, dPhi


class ModalModel:
    """Model at parameter values -> block modes and their sensitivities (one assembly each)."""

    def __init__(self, pset: ParameterSet, dofs: Sequence[str] | None = ("uy", "rz"),
                 rigid_tol: float = 1e-5):
        self.pset = pset
        self.dofs = None if dofs is None else tuple(dofs)
        self.rigid_tol = rigid_tol
        system = assemble(pset.model)
        self.index = block_index(system, self.dofs)
        self.n_dof = system.n

    def solve(self, values):
        """(model, system, BlockModes) at ``values``."""
        model = self.pset.apply(values)
        system = assemble(model)
        if system.n != self.n_dof:
            raise ValueError("the parameters changed the model's DOFs")
        return model, system, block_modes(system, self.index, self.rigid_tol)

    def sensitivities(self, values, system, modes: BlockModes, selected, vectors=True):
        """dλ, dΦ of ``selected`` modes at ``values``."""
        dKs, dMs = matrix_derivatives(self.pset, values, system, self.index)
        return eigen_sensitivities(modes, dKs, dMs, selected, vectors)


def frequency_sensitivity(lam, dlam) -> np.ndarray:
    """df/dp [Hz per unit p] from dλ/dp: f = √λ / 2π, df = dλ / (8π² f)."""
    f = np.sqrt(np.asarray(lam)) / (2 * np.pi)
    return np.asarray(dlam) / (8 * np.pi ** 2 * f)[:, None]


__all__ = ["BlockModes", "block_index", "block_modes", "matrix_derivatives",
           "eigen_sensitivities", "ModalModel", "frequency_sensitivity", "DENSE_MAX"]
