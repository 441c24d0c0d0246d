"""Correlation of measured and model modes and FRFs: MAC, auto-MAC, mode pairing, FRAC.

* MAC_jk = |ψ_jᴴ φ_k|² / (‖ψ_j‖² ‖φ_k‖²) (Allemang & Brown 1982), between the columns of two
  shape matrices (rows: the same measured DOFs); auto-MAC of one set with itself.
* Pairing: each measured mode gets one model mode by the assignment (Hungarian,
  ``scipy.optimize.linear_sum_assignment``) that minimises Σ (1 − MAC) + w_f |ln(f_a/f_m)|;
  with fewer than two measured DOFs (MAC is 1 for any pair: reported as NaN) or no shapes, by
  frequency alone and order-preserving (the k-th measured mode pairs with a model mode above
  the one of the (k−1)-th; dynamic programming over Σ |ln(f_a/f_m)|); ``order=True`` pairs the
  k-th lowest measured mode with the k-th lowest model mode (a block holding one family of
  modes, e.g. the bending modes of one plane, measured from the first one up), which no
  frequency offset of the start can confuse.
* Confidence of a pairing (:func:`pairing_confidence`): c_j = 1 − d_j / r_j with d_j the
  log-frequency distance |ln(f_a/f_m)| of the pair and r_j that of its nearest rival (another
  model mode to the measured one, or another measured mode to the model one); 1 for an exact
  and isolated match, 0 for a measured mode half-way between two model modes. With measured
  shapes on ≥ 2 DOFs the shape can resolve what frequency cannot: c_j is the larger of that
  and 1 − MAC_rival / MAC_pair (the best MAC of another model mode); a pair whose MAC is low
  is weak whatever its confidence.
* Frequency error (f_model − f_measured) / f_measured.
* FRAC (frequency response assurance criterion) per (output, input) pair:
  |Σ_ω H_mᴴ H_a|² / (Σ|H_m|² Σ|H_a|²).
"""
from __future__ import annotations

from dataclasses import dataclass
import numpy as np
from scipy.optimize import linear_sum_assignment

from windmill_fe.linear import mac as _mac


def mac(measured, model) -> np.ndarray:
    """MAC matrix (n_measured, n_model) between shape columns (rows: the same DOFs)."""
    A, B = np.asarray(measured), np.asarray(model)
    if A.ndim != 2 or B.ndim != 2 or A.shape[0] != B.shape[0]:
        raise ValueError(f"MAC needs two shape matrices with the same rows (DOFs), found "
                         f"{A.shape} and {B.shape}")
    return _mac(A, B)


def auto_mac(shapes) -> np.ndarray:
    """MAC of a shape set with itself (off-diagonal terms show spatial aliasing)."""
    return mac(shapes, shapes)


@dataclass
class Pairing:
    """Measured mode j ↔ model mode ``model_index[j]``; ``mac`` the paired MAC (NaN without
    shapes), ``error`` the relative frequency error of each pair."""

    model_index: np.ndarray
    mac: np.ndarray
    frequency_measured: np.ndarray
    frequency_model: np.ndarray

    @property
    def error(self) -> np.ndarray:
        return (self.frequency_model - self.frequency_measured) / self.frequency_measured


def pair_modes(f_measured, f_model, shapes_measured=None, shapes_model=None,
               frequency_weight: float = 1.0, order: bool = False) -> Pairing:
    """Pair measured modes to model modes (see module docstring). Shapes are (n_dof, n_modes)
    on the same DOFs, or None to pair by frequency only."""
    fm = np.asarray(f_measured, float).ravel()
    fa = np.asarray(f_model, float).ravel()
    if fa.size < fm.size:
        raise ValueError(f"{fm.size} measured modes but only {fa.size} model modes to pair "
                         "them with: compute more model modes")
    if np.any(fm <= 0) or np.any(fa <= 0):
        raise ValueError("mode pairing needs positive frequencies")
    cost = frequency_weight * np.abs(np.log(fa[None, :] / fm[:, None]))
    M = None
    if shapes_measured is not None and shapes_model is not None \
            and np.asarray(shapes_measured).shape[0] >= 2:
        M = mac(shapes_measured, shapes_model)
    if order:
        idx = np.empty(fm.size, int)
        idx[np.argsort(fm, kind="stable")] = np.argsort(fa, kind="stable")[:fm.size]
    elif (shapes_measured is not None and shapes_model is not None
            and np.asarray(shapes_measured).shape[0] >= 2):
        rows, cols = linear_sum_assignment(cost + (1.0 - M))
        idx = np.empty(fm.size, int)
        idx[rows] = cols
    else:
        idx = _ordered_assignment(cost, np.argsort(fm, kind="stable"), np.argsort(fa))
    pm = M[np.arange(fm.size), idx] if M is not None else np.full(fm.size, np.nan)
    return Pairing(idx, pm, fm, fa[idx])


def pairing_confidence(f_measured, f_model, model_index, shapes_measured=None,
                       shapes_model=None) -> np.ndarray:
    """Confidence in [0, 1] of each pair measured j ↔ model ``model_index[j]`` (module
    notes); frequencies [Hz] > 0, shapes (n_dof, n) on the same DOFs or None."""
    lm = np.log(np.asarray(f_measured, float).ravel())
    la = np.log(np.asarray(f_model, float).ravel())
    idx = np.asarray(model_index, int).ravel()
    j = np.arange(lm.size)
    d = np.abs(la[idx] - lm)
    D = np.abs(la[None, :] - lm[:, None])                 # measured × model
    D[j, idx] = np.inf
    Dm = np.abs(lm[None, :] - la[idx][:, None])           # pair's model mode × measured
    Dm[j, j] = np.inf
    rival = np.minimum(D.min(axis=1, initial=np.inf), Dm.min(axis=1, initial=np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(d == 0, 1.0, np.clip(1.0 - d / rival, 0.0, 1.0))
    if shapes_measured is not None and shapes_model is not None \
            and np.asarray(shapes_measured).shape[0] >= 2 and la.size > 1:
        M = mac(shapes_measured, shapes_model)
        pm = M[j, idx]
        M[j, idx] = -np.inf
        with np.errstate(divide="ignore", invalid="ignore"):
            cm = np.where(pm > 0, np.clip(1.0 - M.max(axis=1) / pm, 0.0, 1.0), 0.0)
        c = np.maximum(c, cm)
    return c


def _ordered_assignment(cost, order_m, order_a) -> np.ndarray:
    """Order-preserving assignment of measured to model modes (both in ascending frequency)
    of least total cost, by dynamic programming over the measured modes."""
    C = cost[np.ix_(order_m, order_a)]
    n_m, n_a = C.shape
    D = np.full((n_m, n_a), np.inf)
    D[0] = C[0]
    arg = np.zeros((n_m, n_a), int)
    for i in range(1, n_m):  # over measured modes (a handful), vectorised over model modes
        best = np.minimum.accumulate(D[i - 1])
        pos = np.flatnonzero(np.r_[True, D[i - 1][1:] < best[:-1]])  # positions of new minima
        where = pos[np.searchsorted(pos, np.arange(n_a), side="right") - 1]
        D[i, 1:] = C[i, 1:] + best[:-1]
        arg[i, 1:] = where[:-1]
    j = int(np.argmin(D[-1]))
    picked = np.empty(n_m, int)
    for i in range(n_m - 1, -1, -1):
        picked[i] = j
        j = arg[i, j]
    idx = np.empty(n_m, int)
    idx[order_m] = order_a[picked]
    return idx


def frac(H_measured, H_model) -> np.ndarray:
    """FRAC per (output, input) pair of H[f, out, in] arrays (same frequency lines)."""
    Hm, Ha = np.asarray(H_measured), np.asarray(H_model)
    if Hm.shape != Ha.shape:
        raise ValueError(f"FRAC needs FRFs on the same lines and DOFs, found {Hm.shape} and "
                         f"{Ha.shape}")
    num = np.abs(np.sum(np.conj(Hm) * Ha, axis=0)) ** 2
    den = np.sum(np.abs(Hm) ** 2, axis=0) * np.sum(np.abs(Ha) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


def normalised_shapes(shapes) -> np.ndarray:
    """Real shapes scaled to unit norm with the largest component positive (for tables)."""
    S = np.real_if_close(np.asarray(shapes))
    if np.iscomplexobj(S):  # complex measured shapes: rotate each onto its best real line
        ang = 0.5 * np.angle(np.sum(S ** 2, axis=0))
        S = np.real(S * np.exp(-1j * ang)[None, :])
    S = S / np.linalg.norm(S, axis=0, keepdims=True)
    k = np.argmax(np.abs(S), axis=0)
    return S * np.sign(S[k, np.arange(S.shape[1])])[None, :]


__all__ = ["mac", "auto_mac", "Pairing", "pair_modes", "pairing_confidence", "frac",
           "normalised_shapes"]
