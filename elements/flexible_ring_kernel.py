"""The compiled per-sample kernel of the flexible ring-ring contact (:mod:`.flexible_ring`):
force and Jacobians of one sample as numba-compilable scalar code, the numbers of
``FlexibleRingContact.evaluate`` to round-off (windmill_fe.element.kernels).
"""
from __future__ import annotations

import math

import numpy as np

from windmill_fe.element.kernels import jitted

from .contact_laws import friction_direction_scalar, gate_scalar, normal_law_scalar


# --------------------------------------------------------------------------- compiled kernel
# Coaxial rings. ip: [law kind, safeguard, K, n_i, n_o, nq_i, nq_o, nq (larger), J = 2M,
# spins_i, spins_o, inertial_i, inertial_o, rates, same S, offsets of the 15 arrays of fp];
# fp: [k, c, eps, μ, c_t, v_reg, ratio_i, ratio_o, 0, g0c, ell, S_i, S_o, A_i, α_i, qR_i, dqR_i,
# A_o, α_o, qR_o, dqR_o, G (UniformGram), cos 2πjk/N, sin 2πjk/N].

@jitted
def _ring_maps(fp, oA, oang, nq, n, phi, spins, inertial, rates, M, Mp, Nm):
    """One ring's M (2nq, 2n), and M_φ, N (rates of a spinning ring) as ``_Ring.maps``;
    returns (has M_φ, has N)."""
    RA = np.empty((nq, n))
    dRA = np.empty((nq, n))
    for j in range(n):
        RA[0, j] = fp[oA + j]
        dRA[0, j] = 0.0
    for m in range(1, (nq - 1) // 2 + 1):
        ia, ib = 2 * m - 1, 2 * m
        mp = float(m) * phi
        c, s = (math.cos(mp), math.sin(mp)) if spins else (1.0, 0.0)
        for j in range(n):
            a, b = fp[oA + ia * n + j], fp[oA + ib * n + j]
            if spins:
                RA[ia, j] = c * a - s * b
                RA[ib, j] = s * a + c * b
                da, db = float(m) * b, -float(m) * a      # derivative D A
                dRA[ia, j] = -(c * da - s * db)
                dRA[ib, j] = -(s * da + c * db)
            else:
                RA[ia, j], RA[ib, j] = a, b
    for j in range(n):
        gam = fp[oang + j] + (phi if (spins and inertial) else 0.0)
        cg, sg = math.cos(gam), math.sin(gam)
        for p in range(nq):
            M[p, 2 * j] = RA[p, j] * cg
            M[p, 2 * j + 1] = RA[p, j] * sg
            M[nq + p, 2 * j] = -RA[p, j] * sg
            M[nq + p, 2 * j + 1] = RA[p, j] * cg
            if spins and rates:
                d = dRA[p, j]
                if inertial:
                    Mp[p, 2 * j] = d * cg - RA[p, j] * sg
                    Mp[p, 2 * j + 1] = d * sg + RA[p, j] * cg
                    Mp[nq + p, 2 * j] = -d * sg - RA[p, j] * cg
                    Mp[nq + p, 2 * j + 1] = d * cg - RA[p, j] * sg
                else:
                    Mp[p, 2 * j] = d * cg
                    Mp[p, 2 * j + 1] = d * sg
                    Mp[nq + p, 2 * j] = -d * sg
                    Mp[nq + p, 2 * j + 1] = d * cg
    if spins and rates and not inertial:
        for p in range(nq):
            for j in range(2 * n):
                Nm[p, j] = -M[nq + p, j]
                Nm[nq + p, j] = M[p, j]
    return spins and rates, spins and rates and not inertial


@jitted.inline
def _row_dot(A, p, x, n):
    """Σ_j<n A[p, j] x[j], summed in order (the kernels' scalar matrix-vector product)."""
    s = 0.0
    for j in range(n):
        s += A[p, j] * x[j]
    return s


@jitted.inline
def _pair_dot3(fp, o, Q, Qd, Qm, nq):
    """Σ_p<nq fp[o + p] (Q[p], Qd[p], Qm[nq + p]), summed in order: one ring's radial,
    radial-rate and tangential coefficient products with a pair's row."""
    a = b = c = 0.0
    for p in range(nq):
        sk = fp[o + p]
        a += Q[p] * sk
        b += Qd[p] * sk
        c += Qm[nq + p] * sk
    return a, b, c


@jitted.inline
def _col_dot2(K, p, A, B, j, n):
    """(Σ_q<n K[p, q] A[q, j], Σ_q<n K[p, q] B[q, j]), summed in order."""
    s = s2 = 0.0
    for q in range(n):
        s += K[p, q] * A[q, j]
        s2 += K[p, q] * B[q, j]
    return s, s2


@jitted
def _ring_coefficients(fp, oA, oang, oqR, odqR, nq, n, phi, om, spins, inertial, rates, uu, vv,
                       M, Mp, Nm, Q, Qdot, Qmat):
    """Q = M u + (qR, 0), Q̇ and the material-velocity coefficients of one ring (``_block``)."""
    has_mp, has_nm = _ring_maps(fp, oA, oang, nq, n, phi, spins, inertial, rates, M, Mp, Nm)
    for p in range(2 * nq):
        Q[p] = _row_dot(M, p, uu, 2 * n)
        Qdot[p] = _row_dot(M, p, vv, 2 * n)
        Qmat[p] = Qdot[p]
    if has_mp:
        for p in range(2 * nq):
            Qdot[p] += om * _row_dot(Mp, p, uu, 2 * n)
        if has_nm:
            for p in range(2 * nq):
                Qmat[p] += om * _row_dot(Nm, p, uu, 2 * n)
    # rotated reference radius coefficients and their φ-derivative
    for m in range(0, (nq - 1) // 2 + 1):
        if m == 0:
            q0 = fp[oqR]
            Q[0] += q0
            continue
        ia, ib = 2 * m - 1, 2 * m
        a, b = fp[oqR + ia], fp[oqR + ib]
        da, db = fp[odqR + ia], fp[odqR + ib]
        if spins:
            mp = float(m) * phi
            c, s = math.cos(mp), math.sin(mp)
            qa, qb = c * a - s * b, s * a + c * b
            dqa, dqb = -(c * da - s * db), -(s * da + c * db)
        else:
            qa, qb, dqa, dqb = a, b, 0.0, 0.0
        Q[ia] += qa
        Q[ib] += qb
        if spins and rates:
            Qdot[ia] += om * dqa
            Qdot[ib] += om * dqb
            Qmat[nq + ia] += om * qa
            Qmat[nq + ib] += om * qb
    if spins and rates:
        Qmat[nq] += om * fp[oqR]
        Qdot[0] += om * (-fp[odqR])
    return has_mp, has_nm


@jitted.inline
def _pair_tangential(kind, k_, eps, mu, ct, v_reg, ell, fn, ldf, ldv, delta, lt, kk, a_w, b_w,
                     tg_w, tgd_w, e_w):
    """A pair's tangential force F_t = −μ f_n s(v_s) − ℓ c_t g(δ) v_s (slip v_s = ``lt``) and
    its derivative weights written at ``kk``: a = ∂f_n/∂g, b = ∂f_n/∂ġ, ∂F_t/∂g, ∂F_t/∂ġ,
    ∂F_t/∂v_s (as ``_block``)."""
    Ft = 0.0
    dft_dfn = dft_dv = 0.0
    tdd = tdv = 0.0
    if mu > 0:
        sg, dsg = friction_direction_scalar(lt, v_reg)
        Ft = -mu * fn * sg
        dft_dfn = -mu * sg
        dft_dv = -mu * fn * dsg if v_reg else 0.0
    if ct > 0:
        g, dg = gate_scalar(kind, k_, eps, delta)
        td, tdd, tdv = -(ct * g * lt), -(ct * dg * lt), -(ct * g + 0.0 * lt)
        Ft = ell * td if not mu > 0 else Ft + ell * td
    a_w[kk] = -ell * ldf
    b_w[kk] = -ell * ldv
    if mu > 0:
        tg_w[kk] = dft_dfn * a_w[kk]
        tgd_w[kk] = dft_dfn * b_w[kk]
        e_w[kk] = dft_dv
    if ct > 0:
        tg_w[kk] = -ell * tdd if not mu > 0 else tg_w[kk] - ell * tdd
        e_w[kk] = ell * tdv if not (mu > 0 and v_reg) else e_w[kk] + ell * tdv
    return Ft


@jitted
def _uniform_gram(fp, oG, ocos, osin, K, J, nq, w, out):
    """Σ_k w_k S(θ_k)ᵀ S(θ_k) (nq × nq) as :class:`fourier_ring.UniformGram` (a direct DFT of
    the J + 1 frequencies instead of the FFT)."""
    R = np.zeros(2 * (J + 1))
    for k in range(K):
        wk = w[k]
        if wk != 0.0:
            for j in range(J + 1):
                R[j] += wk * fp[ocos + k * (J + 1) + j]
                R[J + 1 + j] -= wk * fp[osin + k * (J + 1) + j]
    for p in range(nq):
        for q in range(nq):
            s = 0.0
            for r in range(2 * (J + 1)):
                if R[r] != 0.0:
                    s += R[r] * fp[oG + r * nq * nq + p * nq + q]
            out[p, q] = s


@jitted
def flexible_ring_kernel(u, v, phi, omega, fp, ip, f, Ju, Jv, jac):
    """One sample of :meth:`FlexibleRingContact.evaluate` for coaxial rings (the formulas of
    ``_block`` and ``_jacobian_coaxial``)."""
    k_, c_, eps, mu, ct, v_reg, r_i, r_o = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], fp[6], fp[7]
    kind, safe, K, ni, no, nqi, nqo, nq, J = ip[0], ip[1], ip[2], ip[3], ip[4], ip[5], ip[6], \
        ip[7], ip[8]
    sp_i, sp_o, in_i, in_o, rates, same = ip[9], ip[10], ip[11], ip[12], ip[13], ip[14]
    o = ip[15:30]
    og0, oell, oSi, oSo = o[0], o[1], o[2], o[3]
    oAi, oangi, oqRi, odqRi, oAo, oango, oqRo, odqRo = o[4], o[5], o[6], o[7], o[8], o[9], \
        o[10], o[11]
    oG, ocos, osin = o[12], o[13], o[14]
    ni2 = 2 * ni
    n_loc = ni2 + 2 * no
    phi_i, om_i = (r_i * phi, r_i * omega) if sp_i else (0.0, 0.0)
    phi_o, om_o = (r_o * phi, r_o * omega) if sp_o else (0.0, 0.0)
    Mi = np.zeros((2 * nqi, ni2)); Mpi = np.zeros((2 * nqi, ni2)); Nmi = np.zeros((2 * nqi, ni2))
    Mo = np.zeros((2 * nqo, 2 * no)); Mpo = np.zeros((2 * nqo, 2 * no))
    Nmo = np.zeros((2 * nqo, 2 * no))
    Qi = np.empty(2 * nqi); Qdi = np.empty(2 * nqi); Qmi = np.empty(2 * nqi)
    Qo = np.empty(2 * nqo); Qdo = np.empty(2 * nqo); Qmo = np.empty(2 * nqo)
    mpi, nmi = _ring_coefficients(fp, oAi, oangi, oqRi, odqRi, nqi, ni, phi_i, om_i, sp_i, in_i,
                                  rates, u[:ni2], v[:ni2], Mi, Mpi, Nmi, Qi, Qdi, Qmi)
    mpo, nmo = _ring_coefficients(fp, oAo, oango, oqRo, odqRo, nqo, no, phi_o, om_o, sp_o, in_o,
                                  rates, u[ni2:], v[ni2:], Mo, Mpo, Nmo, Qo, Qdo, Qmo)
    # per contact point: δ = −(L_n Q) − g0, δ̇, v_s = L_t Q_mat (coaxial: S products only)
    a_w = np.zeros(K); b_w = np.zeros(K); tg_w = np.zeros(K); tgd_w = np.zeros(K)
    e_w = np.zeros(K)
    Fi = np.zeros(2 * nqi); Fo = np.zeros(2 * nqo)
    has_t = mu > 0 or ct > 0
    for kk in range(K):
        lr = ld = lt = 0.0
        if same:
            for p in range(nqo):
                sk = fp[oSo + kk * nqo + p]
                lr += (Qo[p] - Qi[p]) * sk
                ld += (Qdo[p] - Qdi[p]) * sk
                lt += (Qmo[nqo + p] - Qmi[nqi + p]) * sk
        else:
            lro, ldo, lto = _pair_dot3(fp, oSo + kk * nqo, Qo, Qdo, Qmo, nqo)
            lri, ldi, lti = _pair_dot3(fp, oSi + kk * nqi, Qi, Qdi, Qmi, nqi)
            lr, ld, lt = lro - lri, ldo - ldi, lto - lti
        delta = -lr - fp[og0 + kk]
        ddot = -ld
        ell = fp[oell + kk]
        lf, ldf, ldv = normal_law_scalar(kind, k_, c_, eps, safe, delta, ddot)
        fn = ell * lf
        Ft = _pair_tangential(kind, k_, eps, mu, ct, v_reg, ell, fn, ldf, ldv, delta, lt, kk,
                              a_w, b_w, tg_w, tgd_w, e_w)
        # L_nᵀ f_n + L_tᵀ F_t on the rings' coefficients
        for p in range(nqo):
            sk = fp[oSo + kk * nqo + p]
            Fo[p] += fn * sk
            if has_t:
                Fo[nqo + p] += Ft * sk
        for p in range(nqi):
            sk = fp[oSo + kk * nqo + p] if same else fp[oSi + kk * nqi + p]
            Fi[p] -= fn * sk
            if has_t:
                Fi[nqi + p] -= Ft * sk
    for j in range(ni2):
        s = 0.0
        for p in range(2 * nqi):
            s += Fi[p] * Mi[p, j]
        f[j] = s
    for j in range(2 * no):
        s = 0.0
        for p in range(2 * nqo):
            s += Fo[p] * Mo[p, j]
        f[ni2 + j] = s
    if not jac:
        return
    # Δ_r, Δ_t (nq, n_loc): the rings' radial / tangential coefficient rows, inner negated
    D0 = np.zeros((nq, n_loc)); D1 = np.zeros((nq, n_loc))
    P0 = np.zeros((nq, n_loc)); N1 = np.zeros((nq, n_loc))
    for p in range(nqi):
        for j in range(ni2):
            D0[p, j] = -Mi[p, j]
            D1[p, j] = -Mi[nqi + p, j]
            if mpi:
                P0[p, j] = -om_i * Mpi[p, j]
            if nmi:
                N1[p, j] = -om_i * Nmi[nqi + p, j]
    for p in range(nqo):
        for j in range(2 * no):
            D0[p, ni2 + j] = Mo[p, j]
            D1[p, ni2 + j] = Mo[nqo + p, j]
            if mpo:
                P0[p, ni2 + j] = om_o * Mpo[p, j]
            if nmo:
                N1[p, ni2 + j] = om_o * Nmo[nqo + p, j]
    Ka = np.empty((nq, nq)); Kb = np.empty((nq, nq))
    _uniform_gram(fp, oG, ocos, osin, K, J, nq, a_w, Ka)
    _uniform_gram(fp, oG, ocos, osin, K, J, nq, b_w, Kb)
    Ru = np.zeros((2 * nq, n_loc)); Rv = np.zeros((2 * nq, n_loc))
    Kt = np.empty((nq, nq))
    want_p = rates and (mpi or mpo)
    for p in range(nq):
        for j in range(n_loc):
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            for q in range(nq):
                s1 += Ka[p, q] * D0[q, j]
                s2 += Kb[p, q] * D0[q, j]
                if want_p:
                    s3 += Kb[p, q] * P0[q, j]
            Ru[p, j] = s1 + s3 if want_p else s1
            Rv[p, j] = s2
    if has_t:
        for w_, which in ((tg_w, 0), (tgd_w, 1), (e_w, 2)):
            if which == 0 and not (mu > 0 or ct > 0):
                continue
            if which == 1 and not mu > 0:
                continue
            if which == 2 and not ((mu > 0 and v_reg) or ct > 0):
                continue
            _uniform_gram(fp, oG, ocos, osin, K, J, nq, w_, Kt)
            for p in range(nq):
                for j in range(n_loc):
                    if which == 0:
                        s = 0.0
                        for q in range(nq):
                            s += Kt[p, q] * D0[q, j]
                        Ru[nq + p, j] += s
                    elif which == 1:
                        s, s2 = _col_dot2(Kt, p, D0, P0, j, nq)
                        Rv[nq + p, j] += s
                        if want_p:
                            Ru[nq + p, j] += s2
                    else:
                        s, s2 = _col_dot2(Kt, p, D1, N1, j, nq)
                        Rv[nq + p, j] += s
                        if want_p and (nmi or nmo):
                            Ru[nq + p, j] += s2
    for i in range(n_loc):
        for j in range(n_loc):
            s1 = 0.0
            s2 = 0.0
            for p in range(nq):
                s1 += D0[p, i] * Ru[p, j] + D1[p, i] * Ru[nq + p, j]
                s2 += D0[p, i] * Rv[p, j] + D1[p, i] * Rv[nq + p, j]
            Ju[i, j] = s1
            Jv[i, j] = s2


# --------------------------------------------------------------------------- non-coaxial rings
# ip: [law kind, safeguard, K, n_i, n_o, nq_i, nq_o, spins_i, spins_o, inertial_i, inertial_o,
# rates, offsets of the 12 arrays of fp]; fp: [k, c, eps, μ, c_t, v_reg, ratio_i, ratio_o, 0,
# g0c, ell, L_n (K × nQ), L_t (K × nQ), A_i, α_i, qR_i, dqR_i, A_o, α_o, qR_o, dqR_o].

@jitted.inline
def _lrow_times(fp, oL, nQ, kk, X, ni2, nqi2, Xi, Xo):
    """(L row kk) · blockdiag(Xi, Xo) into X (n_loc,): the pair's row of L M (or L Ω M_φ …)
    on the local DOFs, Σ_p summed in order."""
    X[:] = 0.0
    for p in range(nqi2):          # rows of Xi, Xo contiguous (each X[j] summed over p in order)
        lp = fp[oL + kk * nQ + p]
        if lp != 0.0:
            for j in range(ni2):
                X[j] += lp * Xi[p, j]
    no2 = X.shape[0] - ni2
    for p in range(nQ - nqi2):
        lp = fp[oL + kk * nQ + nqi2 + p]
        if lp != 0.0:
            for j in range(no2):
                X[ni2 + j] += lp * Xo[p, j]


@jitted
def flexible_ring_kernel_general(u, v, phi, omega, fp, ip, f, Ju, Jv, jac):
    """One sample of :meth:`FlexibleRingContact.evaluate` for rings that are not coaxial (the
    general pairing of ``_block``: g = g0 + L_n Q, v_s = L_t Q_mat with the full (K, nQ) pair
    rows, f = Mᵀ (L_nᵀ f_n + L_tᵀ F_t), and the Jacobians Mᵀ G M of the Grams
    G_xy(w) = L_xᵀ diag(w) L_y taken pair by pair on the rows L M — pairs with all weights
    zero (out of contact) skipped)."""
    k_, c_, eps, mu, ct, v_reg, r_i, r_o = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], fp[6], fp[7]
    kind, safe, K, ni, no, nqi, nqo = ip[0], ip[1], ip[2], ip[3], ip[4], ip[5], ip[6]
    sp_i, sp_o, in_i, in_o, rates = ip[7], ip[8], ip[9], ip[10], ip[11]
    o = ip[12:24]
    og0, oell, oLn, oLt = o[0], o[1], o[2], o[3]
    oAi, oangi, oqRi, odqRi, oAo, oango, oqRo, odqRo = o[4], o[5], o[6], o[7], o[8], o[9], \
        o[10], o[11]
    ni2 = 2 * ni
    n_loc = ni2 + 2 * no
    nqi2 = 2 * nqi
    nQ = nqi2 + 2 * nqo
    phi_i, om_i = (r_i * phi, r_i * omega) if sp_i else (0.0, 0.0)
    phi_o, om_o = (r_o * phi, r_o * omega) if sp_o else (0.0, 0.0)
    Mi = np.zeros((nqi2, ni2)); Mpi = np.zeros((nqi2, ni2)); Nmi = np.zeros((nqi2, ni2))
    Mo = np.zeros((2 * nqo, 2 * no)); Mpo = np.zeros((2 * nqo, 2 * no))
    Nmo = np.zeros((2 * nqo, 2 * no))
    Qa = np.empty(nQ); Qd = np.empty(nQ); Qm = np.empty(nQ)
    mpi, nmi = _ring_coefficients(fp, oAi, oangi, oqRi, odqRi, nqi, ni, phi_i, om_i, sp_i, in_i,
                                  rates, u[:ni2], v[:ni2], Mi, Mpi, Nmi, Qa[:nqi2], Qd[:nqi2],
                                  Qm[:nqi2])
    mpo, nmo = _ring_coefficients(fp, oAo, oango, oqRo, odqRo, nqo, no, phi_o, om_o, sp_o, in_o,
                                  rates, u[ni2:], v[ni2:], Mo, Mpo, Nmo, Qa[nqi2:], Qd[nqi2:],
                                  Qm[nqi2:])
    a_w = np.zeros(K); b_w = np.zeros(K); tg_w = np.zeros(K); tgd_w = np.zeros(K)
    e_w = np.zeros(K)
    Fh = np.zeros(nQ)
    has_t = mu > 0 or ct > 0
    for kk in range(K):
        lr = ld = lt = 0.0
        for p in range(nQ):
            ln = fp[oLn + kk * nQ + p]
            lr += ln * Qa[p]
            ld += ln * Qd[p]
        delta = -lr - fp[og0 + kk]
        ddot = -ld
        ell = fp[oell + kk]
        lf, ldf, ldv = normal_law_scalar(kind, k_, c_, eps, safe, delta, ddot)
        fn = ell * lf
        if ct > 0 or (mu > 0 and (fn != 0.0 or ldf != 0.0 or ldv != 0.0)):
            # the slip only matters then (F_t = −μ f_n s(v_s) and its derivatives)
            for p in range(nQ):
                lt += fp[oLt + kk * nQ + p] * Qm[p]
        Ft = _pair_tangential(kind, k_, eps, mu, ct, v_reg, ell, fn, ldf, ldv, delta, lt, kk,
                              a_w, b_w, tg_w, tgd_w, e_w)
        if fn != 0.0:         # L_nᵀ f_n + L_tᵀ F_t (pairs out of contact add zeros)
            for p in range(nQ):
                Fh[p] += fn * fp[oLn + kk * nQ + p]
        if has_t and Ft != 0.0:
            for p in range(nQ):
                Fh[p] += Ft * fp[oLt + kk * nQ + p]
    for j in range(ni2):
        s = 0.0
        for p in range(nqi2):
            s += Fh[p] * Mi[p, j]
        f[j] = s
    for j in range(2 * no):
        s = 0.0
        for p in range(2 * nqo):
            s += Fh[nqi2 + p] * Mo[p, j]
        f[ni2 + j] = s
    if not jac:
        return
    # rate maps Ω M_φ and Ω N of the spinning rings
    want_p = rates and (mpi or mpo)
    want_n = want_p and (nmi or nmo)
    for p in range(nqi2):
        for j in range(ni2):
            Mpi[p, j] = om_i * Mpi[p, j] if mpi else 0.0
            Nmi[p, j] = om_i * Nmi[p, j] if nmi else 0.0
    for p in range(2 * nqo):
        for j in range(2 * no):
            Mpo[p, j] = om_o * Mpo[p, j] if mpo else 0.0
            Nmo[p, j] = om_o * Nmo[p, j] if nmo else 0.0
    for i in range(n_loc):
        for j in range(n_loc):
            Ju[i, j] = 0.0
            Jv[i, j] = 0.0
    xn = np.empty(n_loc); xt = np.zeros(n_loc); xnp = np.zeros(n_loc); xtn = np.zeros(n_loc)
    rn_u = np.empty(n_loc); rn_v = np.empty(n_loc); rt_u = np.empty(n_loc)
    rt_v = np.empty(n_loc)
    for kk in range(K):
        a, b = a_w[kk], b_w[kk]
        tg, tgd, e = tg_w[kk], tgd_w[kk], e_w[kk]
        if a == 0.0 and b == 0.0 and tg == 0.0 and tgd == 0.0 and e == 0.0:
            continue   # no contribution of this pair
        _lrow_times(fp, oLn, nQ, kk, xn, ni2, nqi2, Mi, Mo)
        if want_p:
            _lrow_times(fp, oLn, nQ, kk, xnp, ni2, nqi2, Mpi, Mpo)
        if has_t:
            _lrow_times(fp, oLt, nQ, kk, xt, ni2, nqi2, Mi, Mo)
            if want_n:
                _lrow_times(fp, oLt, nQ, kk, xtn, ni2, nqi2, Nmi, Nmo)
        for j in range(n_loc):
            # right factors: ∂(f_n, F_t)/∂u and /∂v of the pair on the local DOFs
            rn_u[j] = a * xn[j] + b * xnp[j]
            rn_v[j] = b * xn[j]
            rt_u[j] = tg * xn[j] + tgd * xnp[j] + e * xtn[j]
            rt_v[j] = tgd * xn[j] + e * xt[j]
        for i in range(n_loc):   # rank-2 updates, contiguous rows (vectorized)
            xi = xn[i]
            Jui, Jvi = Ju[i], Jv[i]
            if has_t:
                ti = xt[i]
                for j in range(n_loc):
                    Jui[j] += xi * rn_u[j] + ti * rt_u[j]
                    Jvi[j] += xi * rn_v[j] + ti * rt_v[j]
            else:
                for j in range(n_loc):
                    Jui[j] += xi * rn_u[j]
                    Jvi[j] += xi * rn_v[j]
