"""The blade/casing element's sample Jacobians from its per-blade compact blocks
(elements/blade_casing.py): dense (``expand``, the (T, n_loc, n_loc) arrays of ``evaluate``) or
compact (``compact``: J = S + Q A + B Qᵀ with S on the element's local pattern —
:class:`windmill_fe.element.compact.CompactJacobian`, issue 18).

Every local-DOF Jacobian of the element is Σ_b (D s + P γ)(D s' + P γ')ᵀ for per-blade compact
K (T, B, 9, 9): shared directions D (n_loc, 5) — disc uy, uz, ψ (= rx with torsion, else
dropped), casing rigid translation y, z (−C on the casing y / z entries) — and P the blades'
casing fields. With the blade sums Ks = Σ_b K_ss, SP = Σ_b K_sγ Pᵀ, PS = Σ_b P K_γs and
CC = Σ_b P K_γγ Pᵀ (scattered for linear shape functions, dense products for Fourier ones):

    J = CC + D Y + PS Dᵀ,      Y = Ks Dᵀ + SP.

The disc columns of D are unit vectors (their rows / columns are on the local pattern), its
casing columns are the shared directions Q: J = [CC + disc rows of Y + disc columns of PS] +
Q Y_c + PS_c Qᵀ, the bracket on the local pattern (a linear-shape blade touches the two nodes
of its interval, neighbours in angular order).
"""
from __future__ import annotations

import numpy as np

__all__ = ["expand", "compact", "blade_sums"]


def blade_sums(K, Pc, D, nc, nd):
    """(Y (T, 5, n_loc), PS (T, n_loc, 5), CC): the blade sums of the module doc; CC is
    (CCb (T, B, 4, 4), idx (T, B, 4)) for linear shape functions (Pc a tuple (values, idx)),
    else the dense (T, 2 n_c, 2 n_c) casing block."""
    n2 = 2 * nc
    nl = nd + n2
    T, B = K.shape[:2]
    Ks = K[:, :, :5, :5].sum(axis=1)
    Ksg, Kgs, Kgg = K[:, :, :5, 5:], K[:, :, 5:, :5], K[:, :, 5:, 5:]
    linear = isinstance(Pc, tuple)
    SP = np.zeros((T, 5, nl))
    PS = np.zeros((T, nl, 5))
    if linear:                     # linear shape functions: 2 nodes per blade (scatter)
        vals, idx = Pc                                        # (T, B, 4, 4), (T, B, 4)
        SPb = np.matmul(Ksg, vals)                            # (T, B, 5, 4 entries)
        PSb = np.matmul(np.swapaxes(vals, 2, 3), Kgs)         # (T, B, 4 entries, 5)
        CCb = np.matmul(np.swapaxes(vals, 2, 3), np.matmul(Kgg, vals))
        tt = np.arange(T)[:, None, None, None]
        cols = nd + idx[:, :, None, :]                        # (T, B, 1, 4)
        five = np.arange(5)[:, None]
        np.add.at(SP.reshape(-1), ((tt * 5 + five) * nl + cols).ravel(), SPb.ravel())
        np.add.at(PS.reshape(-1), ((tt * nl + np.swapaxes(cols, 2, 3)) * 5
                                   + five.T).ravel(), PSb.ravel())
        CC = (CCb, idx)
    else:
        P2 = Pc.reshape(T, B * 4, n2)
        P2T = np.ascontiguousarray(np.swapaxes(P2, 1, 2))
        SP[:, :, nd:] = np.matmul(
            np.ascontiguousarray(np.moveaxis(Ksg, 2, 1).reshape(T, 5, B * 4)), P2)
        PS[:, nd:] = np.matmul(P2T, Kgs.reshape(T, B * 4, 5))
        CC = np.matmul(P2T, np.matmul(Kgg, Pc).reshape(T, B * 4, n2))
    SP += (Ks.reshape(T * 5, 5) @ D.T).reshape(T, 5, nl)      # Y = Ks Dᵀ + SP
    return SP, PS, CC


def expand(K, Pc, D, nc, nd, J):
    """The dense local-DOF Jacobians (T, n_loc, n_loc) written into J: J = [D, PS] [Y; Dᵀ]
    (one batched GEMM writing J) + CC (module doc)."""
    T = K.shape[0]
    if not nc:
        J[...] = K[:, :, :5, :5].sum(axis=1)[:, :nd, :nd]
        return J
    nl = nd + 2 * nc
    Y, PS, CC = blade_sums(K, Pc, D, nc, nd)
    Lm = np.concatenate([np.broadcast_to(D, (T, nl, 5)), PS], axis=2)
    Rm = np.concatenate([Y, np.broadcast_to(D.T, (T, 5, nl))], axis=1)
    np.matmul(Lm, Rm, out=J)
    if isinstance(CC, tuple):
        CCb, idx = CC
        rows = (nd + idx) * nl + (np.arange(T) * nl * nl)[:, None, None]
        flat = J.reshape(-1)           # a view: J is a C-contiguous block of samples
        assert np.shares_memory(flat, J)
        np.add.at(flat, (rows[:, :, :, None] + nd + idx[:, :, None, :]).ravel(), CCb.ravel())
    else:
        J[:, nd:, nd:] += CC
    return J


def compact(K, Pc, D, nc, nd, slot, S, A, B):
    """The compact form J = S + Q A + B Qᵀ (Q = D[:, 3:5]) written into S (T, n_pairs),
    A (T, 2, n_loc), B (T, n_loc, 2) for linear shape functions (module doc); ``slot``
    (n_loc, n_loc) the column of S of each local-pattern pair (−1 off it)."""
    T = K.shape[0]
    Y, PS, (CCb, idx) = blade_sums(K, Pc, D, nc, nd)
    n_pairs = S.shape[1]
    # CC: per blade the 4 × 4 entries of its interval's two nodes, summed by one bincount
    pos = slot[nd + idx[:, :, :, None], nd + idx[:, :, None, :]]          # (T, B, 4, 4)
    pos = pos + (np.arange(T) * n_pairs)[:, None, None, None]
    S[...] = np.bincount(pos.ravel(), CCb.ravel(), minlength=T * n_pairs).reshape(T, n_pairs)
    S[:, slot[:nd].ravel()] += Y[:, :nd].reshape(T, -1)                  # disc rows of D Y
    S[:, slot[:, :nd].ravel()] += PS[:, :, :nd].reshape(T, -1)            # disc cols of PS Dᵀ
    A[...] = Y[:, 3:5]
    B[...] = PS[:, :, 3:5]
