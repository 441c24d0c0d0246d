"""The compiled per-sample kernel of the blade-tip / casing contact (:mod:`.blade_casing`):
force and Jacobians of one sample as numba-compilable scalar code, the numbers of
``BladeCasingContact.evaluate`` to round-off (windmill_fe.element.kernels).
"""
from __future__ import annotations

import math

import numpy as np

from windmill_fe.element.kernels import jitted

from .contact_laws import friction_direction_scalar, gate_scalar, normal_law_scalar


# --------------------------------------------------------------------------- compiled kernel
# fp: [c0y, c0z, R_c, k, c, eps, μ, c_t, v_reg, spool ratio, ρ_b…, β_b…, and for a casing ring
# C_w, cos α, sin α, R_n, sorted angles, then with Fourier interpolation A (n_q × n_c), α_0 and
# the snapping step 2π/N]; ip: [law kind, safeguard, torsion, B, n_c (0: rigid), uniform
# spacing, friction on casing, node order…, and for a casing ring: Fourier (0: linear shape
# functions), n_q, snapped to N points (0: no)]. Compact 9-vectors per blade as in _block; the
# casing shape functions of a blade as m entries (node, N, N', N''): the two neighbouring nodes
# (linear) or every node (Fourier, N⁽ᵏ⁾ = S⁽ᵏ⁾(θ) A).

@jitted
def _cv9(out, rho, mtp0, mtp1, x0, x1, p, c, E, unmasked):
    """One compact 9-vector of ``_block``'s ``cv``: (x_y, x_z, ψ entry, X_y, X_z, γ_ar, γ_br,
    γ_at, γ_bt); ``c`` the four γ weights (NaN: absent), ``E`` (4, 2) the fields' projections
    ΣN e_r, ΣN' e_r, ΣN e_t, ΣN' e_t; X = x + Σ c_k E_k only when ``unmasked``."""
    out[0], out[1] = x0, x1
    out[2] = rho * (mtp0 * x0 + mtp1 * x1) + p
    out[3] = out[4] = 0.0
    for k in range(4):
        out[5 + k] = 0.0
    if unmasked:
        X0, X1 = x0, x1
        for k in range(4):
            if c[k] == c[k]:
                out[5 + k] = c[k]
                X0 += c[k] * E[k, 0]
                X1 += c[k] * E[k, 1]
        out[3], out[4] = X0, X1


@jitted
def _outer9(K, a, w, b):
    """K += a ⊗ (w b) for compact 9-vectors."""
    for i in range(9):
        ai = a[i]
        if ai != 0.0:
            for j in range(9):
                K[i, j] += ai * (w * b[j])


@jitted
def blade_casing_kernel(u, v, phi, omega, fp, ip, f, Ju, Jv, jac):
    """One sample of :meth:`BladeCasingContact.evaluate` for a rigid casing (n_c = 0) or a
    casing ring with linear shape functions or Fourier interpolation (same formulas as
    ``_block``: per blade the force −f_n ∇δ + F_t ∇v_s with the reaction on the blade's casing
    entries — the two neighbouring nodes, or every node — and the rigid translation a_0 row,
    and the Jacobian Σ_b (D s + P γ)(D s' + P γ')ᵀ of compact 9 × 9 blocks)."""
    c0y, c0z, Rc, k, c, eps = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5]
    mu, ct, v_reg, ratio = fp[6], fp[7], fp[8], fp[9]
    kind, safe, torsion, nb, nc, uniform, on_c = ip[0], ip[1], ip[2], ip[3], ip[4], ip[5], ip[6]
    o = 10
    rhos, betas = fp[o:o + nb], fp[o + nb:o + 2 * nb]
    o += 2 * nb
    Cw, ca, sa = fp[o:o + nc], fp[o + nc:o + 2 * nc], fp[o + 2 * nc:o + 3 * nc]
    Rn, srt = fp[o + 3 * nc:o + 4 * nc], fp[o + 4 * nc:o + 5 * nc]
    order = ip[7:7 + nc]
    cas = nc > 0
    fourier = ip[7 + nc] if cas else 0
    nq = ip[8 + nc] if cas else 0
    snap = ip[9 + nc] if cas else 0
    oA = o + 5 * nc
    a0, step_snap = (fp[oA + nq * nc], fp[oA + nq * nc + 1]) if fourier else (0.0, 0.0)
    # the blade's casing entries: nodes and N, N', N'' (m = 2 linear, n_c Fourier)
    m_ent = nc if fourier else 2
    nidx = np.zeros(m_ent, np.int64)
    W0 = np.zeros(m_ent); W1 = np.zeros(m_ent)
    Sb = np.zeros((3, max(nq, 1)))
    if fourier:
        for e_ in range(nc):
            nidx[e_] = e_
    nd = 3 if torsion else 2
    n_loc = nd + 2 * nc
    ph, om = ratio * phi, ratio * omega
    two_pi = 2 * np.pi
    # casing rigid translation (a_0 row) and the radial / tangential fields
    Uy = Uz = Vy = Vz = 0.0
    for j in range(nc):
        Uy += u[nd + 2 * j] * Cw[j]
        Uz += u[nd + 2 * j + 1] * Cw[j]
        Vy += v[nd + 2 * j] * Cw[j]
        Vz += v[nd + 2 * j + 1] * Cw[j]
    wr = np.empty(nc); wrd = np.empty(nc); wtd = np.empty(nc)
    for j in range(nc):
        dy, dz = u[nd + 2 * j] - Uy, u[nd + 2 * j + 1] - Uz
        wr[j] = ca[j] * dy + sa[j] * dz
        dvy, dvz = v[nd + 2 * j] - Vy, v[nd + 2 * j + 1] - Vz
        wrd[j] = ca[j] * dvy + sa[j] * dvz
        wtd[j] = -sa[j] * dvy + ca[j] * dvz
    # Fourier: the fields' coefficients A(R + w_r), A ẇ_r, A ẇ_t, A cos α, A sin α (sums against
    # them per blade in coefficient space, as FourierShape), blade loads gathered as coefficients
    nqf = nq if fourier else 0
    qrv = np.zeros(nqf); qwrd = np.zeros(nqf); qwtd = np.zeros(nqf)
    qca = np.zeros(nqf); qsa = np.zeros(nqf); yrq = np.zeros(nqf); ytq = np.zeros(nqf)
    for q in range(nqf):
        s0 = s1 = s2 = s3 = s4 = 0.0
        for j in range(nc):
            aq = fp[oA + q * nc + j]
            s0 += aq * (Rn[j] + wr[j])
            s1 += aq * wrd[j]
            s2 += aq * wtd[j]
            s3 += aq * ca[j]
            s4 += aq * sa[j]
        qrv[q], qwrd[q], qwtd[q], qca[q], qsa[q] = s0, s1, s2, s3, s4
    f[:n_loc] = 0.0
    if jac:
        Ju[:n_loc, :n_loc] = 0.0
        Jv[:n_loc, :n_loc] = 0.0
    cy_sum = cz_sum = 0.0
    yr = np.zeros(nc); yt = np.zeros(nc)
    E = np.empty((4, 2)); cc = np.empty(4); nan = np.nan
    Gd = np.empty(9); Jt = np.empty(9); An = np.empty(9); At = np.empty(9); Ep = np.empty(9)
    Hd = np.empty(9); Vz9 = np.empty(9); Br = np.empty(9); Bt = np.empty(9)
    Jl = np.empty(9); Anl = np.empty(9); dFn = np.empty(9); r9 = np.empty(9)
    Kn = np.empty(9); Ke = np.empty(9)
    Ku = np.empty((9, 9)); Kv = np.empty((9, 9))
    P4 = np.empty((2 * m_ent, 4))
    T4 = np.empty((4, 2 * m_ent))
    ent = np.empty(2 * m_ent, np.int64)
    Ks_u = np.zeros((5, 5)); Ks_v = np.zeros((5, 5))
    SP_u = np.zeros((5, n_loc)); SP_v = np.zeros((5, n_loc))
    PS_u = np.zeros((n_loc, 5)); PS_v = np.zeros((n_loc, 5))
    for bl in range(nb):
        rho, beta = rhos[bl], betas[bl]
        psi = beta + ph
        zpsi = om
        if torsion:
            psi = psi + u[2]
            zpsi = zpsi + v[2]
        cp, sp = math.cos(psi), math.sin(psi)
        ay = c0y + u[0] + rho * cp - Uy
        az = c0z + u[1] + rho * sp - Uz
        ady = v[0] - rho * zpsi * sp - Vy
        adz = v[1] + rho * zpsi * cp - Vz
        d = math.hypot(ay, az)
        ny, nz = ay / d, az / d
        ty, tz = -nz, ny
        j0 = j1 = 0
        xi, width = 0.0, 1.0
        hpp = 0.0
        if not cas:   # rigid circle
            h, hp, Nwr, Nwt = Rc, 0.0, 0.0, 0.0
        elif fourier:   # N⁽ᵏ⁾ = S⁽ᵏ⁾(θ) A at the contact angle (snapped to the grid of N points)
            theta = math.atan2(az, ay)
            if snap:
                theta = a0 + round((theta - a0) / step_snap) * step_snap
            Sb[0, 0], Sb[1, 0], Sb[2, 0] = 1.0, 0.0, 0.0
            for mm in range(1, (nq - 1) // 2 + 1):
                fm = float(mm)
                cm, sm = math.cos(fm * theta), math.sin(fm * theta)
                Sb[0, 2 * mm - 1], Sb[0, 2 * mm] = cm, sm
                if snap:
                    Sb[1, 2 * mm - 1] = Sb[1, 2 * mm] = Sb[2, 2 * mm - 1] = Sb[2, 2 * mm] = 0.0
                else:
                    Sb[1, 2 * mm - 1], Sb[1, 2 * mm] = -fm * sm, fm * cm
                    Sb[2, 2 * mm - 1], Sb[2, 2 * mm] = -fm * fm * cm, -fm * fm * sm
            h = hp = Nwr = Nwt = 0.0
            for q in range(nq):
                h += Sb[0, q] * qrv[q]
                hp += Sb[1, q] * qrv[q]
                hpp += Sb[2, q] * qrv[q]
                Nwr += Sb[0, q] * qwrd[q]
                Nwt += Sb[0, q] * qwtd[q]
        # linear shape functions: nodes j0, j1, N = (1 − ξ, ξ), N' = (−1, 1)/width
        elif uniform:
            theta = math.atan2(az, ay)
            step = two_pi / nc
            x = ((theta - srt[0]) % two_pi) / step
            kk = min(int(x), nc - 1)
            j0, j1 = order[kk], order[(kk + 1) % nc]
            xi, width = x - kk, step
        else:
            th = math.atan2(az, ay) % two_pi
            kq = np.searchsorted(srt, th, side="right") - 1
            ks = nc - 1 if kq < 0 else kq
            k1 = (ks + 1) % nc
            lo = srt[ks] - (two_pi if kq < 0 else 0.0)
            hi = srt[k1] + (two_pi if kq == nc - 1 else 0.0)
            width = hi - lo
            xi = (th - lo) / width
            j0, j1 = order[ks], order[k1]
        if cas and not fourier:
            nidx[0], nidx[1] = j0, j1
            W0[0], W0[1] = 1.0 - xi, xi
            W1[0], W1[1] = -1.0 / width, 1.0 / width
            h = hp = Nwr = Nwt = 0.0
            for e_ in range(2):
                jn = nidx[e_]
                rvj = Rn[jn] + wr[jn]
                h += W0[e_] * rvj
                hp += W1[e_] * rvj
                Nwr += W0[e_] * wrd[jn]
                Nwt += W0[e_] * wtd[jn]
        delta = d - h
        gay, gaz = ny - hp / d * ty, nz - hp / d * tz
        adn = ady * ny + adz * nz
        adt = ady * ty + adz * tz
        ddot = gay * ady + gaz * adz - Nwr
        vs = adt - Nwt
        fn, fnd, fndd = normal_law_scalar(kind, k, c, eps, safe, delta, ddot)
        Ftc = Ftc_fn = Ftc_v = 0.0
        if mu > 0:
            s_, ds_ = friction_direction_scalar(vs, v_reg)
            Ftc, Ftc_fn, Ftc_v = -mu * fn * s_, -mu * s_, -mu * fn * ds_
        Ftd = Ftd_d = Ftd_v = 0.0
        if ct:
            g, dg = gate_scalar(kind, k, eps, delta)
            Ftd, Ftd_d, Ftd_v = -(ct * g * vs), -(ct * dg * vs), -(ct * g + 0.0 * vs)
        Ft = Ftc + Ftd
        Ft_cas = Ft if on_c else Ftd + 0.0 * fn
        x2y = -fn * gay + Ft * ty
        x2z = -fn * gaz + Ft * tz
        f[0] += x2y
        f[1] += x2z
        if torsion:
            f[2] += rho * (-sp * x2y + cp * x2z)
        cy_sum += -fn * gay + Ft_cas * ty
        cz_sum += -fn * gaz + Ft_cas * tz
        if fourier:
            for q in range(nq):
                yrq[q] += fn * Sb[0, q]
                ytq[q] += -Ft_cas * Sb[0, q]
        elif cas:
            for e_ in range(2):
                yr[nidx[e_]] += fn * W0[e_]
                yt[nidx[e_]] += -Ft_cas * W0[e_]
        if not jac:
            continue
        # projections Σ_k e_r(α_k) N_k, … of the blade's casing fields
        pc = ps = pcp = psp = 0.0
        if fourier:
            for q in range(nq):
                pc += Sb[0, q] * qca[q]
                ps += Sb[0, q] * qsa[q]
                pcp += Sb[1, q] * qca[q]
                psp += Sb[1, q] * qsa[q]
        elif cas:
            for e_ in range(2):
                jn = nidx[e_]
                pc += W0[e_] * ca[jn]
                ps += W0[e_] * sa[jn]
                pcp += W1[e_] * ca[jn]
                psp += W1[e_] * sa[jn]
        E[0, 0], E[0, 1] = pc, ps
        E[1, 0], E[1, 1] = pcp, psp
        E[2, 0], E[2, 1] = -ps, pc
        E[3, 0], E[3, 1] = -psp, pcp
        mtp0, mtp1 = -sp, cp
        cc[:] = nan; cc[0] = -1.0
        _cv9(Gd, rho, mtp0, mtp1, gay, gaz, 0.0, cc, E, cas)
        cc[:] = nan; cc[2] = -1.0
        _cv9(Jt, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, cas)
        cc[:] = nan
        _cv9(An, rho, mtp0, mtp1, ny, nz, 0.0, cc, E, cas)
        _cv9(At, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, cas)
        _cv9(Ep, rho, mtp0, mtp1, 0.0, 0.0, 1.0, cc, E, cas)
        c1 = (1.0 - hpp / d) / d
        c2 = hp / d ** 2
        cpsi = -rho * (gay * cp + gaz * sp)
        Hy = c1 * adt * ty + c2 * (adt * ny + adn * ty)
        Hz = c1 * adt * tz + c2 * (adt * nz + adn * tz)
        Npwr = Npwt = 0.0
        if fourier:
            for q in range(nq):
                Npwr += Sb[1, q] * qwrd[q]
                Npwt += Sb[1, q] * qwtd[q]
        elif cas:
            for e_ in range(2):
                Npwr += W1[e_] * wrd[nidx[e_]]
                Npwt += W1[e_] * wtd[nidx[e_]]
        Hy = Hy - ty * Npwr / d
        Hz = Hz - tz * Npwr / d
        cc[:] = nan; cc[1] = -adt / d
        _cv9(Hd, rho, mtp0, mtp1, Hy, Hz, cpsi * zpsi, cc, E, cas)
        ect = -rho * (cp * ty + sp * tz)
        cc[:] = nan
        _cv9(Vz9, rho, mtp0, mtp1, -ty * (adn + Npwt) / d, -tz * (adn + Npwt) / d, ect * zpsi,
             cc, E, True)
        cc[:] = nan; cc[1] = 1.0
        _cv9(Br, rho, mtp0, mtp1, 0.0, 0.0, 0.0, cc, E, cas)
        cc[:] = nan; cc[3] = 1.0
        _cv9(Bt, rho, mtp0, mtp1, 0.0, 0.0, 0.0, cc, E, cas)
        for i in range(9):
            dFn[i] = fnd * Gd[i] + fndd * Hd[i]
        Ku[:, :] = 0.0
        Kv[:, :] = 0.0
        _outer9(Ku, Gd, -1.0, dFn)
        for i in range(9):
            r9[i] = -fn * c1 * At[i] + -fn * c2 * An[i] + fn / d * Br[i]
        _outer9(Ku, At, 1.0, r9)
        _outer9(Ku, Br, fn / d, At)
        _outer9(Kv, Gd, -fndd, Gd)
        for i in range(9):
            Kn[i] = -fn * c2 * At[i]
            Ke[i] = -fn * cpsi * Ep[i]
        for part in range(2):
            if part == 0:
                if not mu > 0:
                    continue
                Fv, F_fn, F_d, F_v, on_casing = Ftc, Ftc_fn, 0.0, Ftc_v, on_c
            else:
                if not ct > 0:
                    continue
                Fv, F_fn, F_d, F_v, on_casing = Ftd, 0.0, Ftd_d, Ftd_v, 1
            if on_casing:
                Jl[:] = Jt
                Anl[:] = An
            else:
                cc[:] = nan
                _cv9(Jl, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, False)
                _cv9(Anl, rho, mtp0, mtp1, ny, nz, 0.0, cc, E, False)
            for i in range(9):
                r9[i] = F_fn * dFn[i] + F_d * Gd[i] + F_v * Vz9[i]
            _outer9(Ku, Jl, 1.0, r9)
            if not on_casing:
                _outer9(Ku, Anl, -Fv / d, At)
                _outer9(Ku, Ep, Fv * ect, Ep)
            else:
                for i in range(9):
                    Kn[i] = Kn[i] + -Fv / d * At[i]
                    Ke[i] = Ke[i] + Fv * ect * Ep[i]
                _outer9(Ku, Bt, -Fv / d, At)
            for i in range(9):
                r9[i] = F_fn * fndd * Gd[i] + F_v * Jt[i]
            _outer9(Kv, Jl, 1.0, r9)
        _outer9(Ku, An, 1.0, Kn)
        _outer9(Ku, Ep, 1.0, Ke)
        # J += (D s + P γ)(D s' + P γ')ᵀ: the shared block Σ_b K_ss is expanded once after the
        # blade loop; the blade's fields P (2m casing entries: y, z of each node entry) here
        if not cas:   # rigid: the shared block only
            for a_ in range(5):
                for b_ in range(5):
                    Ks_u[a_, b_] += Ku[a_, b_]
                    Ks_v[a_, b_] += Kv[a_, b_]
            continue
        if fourier:   # the nodal shape functions N = S A, N' = S' A of the blade's fields
            for e_ in range(nc):
                s0 = s1 = 0.0
                for q in range(nq):
                    aq = fp[oA + q * nc + e_]
                    s0 += Sb[0, q] * aq
                    s1 += Sb[1, q] * aq
                W0[e_], W1[e_] = s0, s1
        for e_ in range(m_ent):
            jn = nidx[e_]
            ent[2 * e_], ent[2 * e_ + 1] = nd + 2 * jn, nd + 2 * jn + 1
            for kf in range(4):
                wk = W0[e_] if kf % 2 == 0 else W1[e_]
                if kf < 2:   # radial fields E_rᵀ N
                    P4[2 * e_, kf], P4[2 * e_ + 1, kf] = wk * ca[jn], wk * sa[jn]
                else:        # tangential fields E_tᵀ N
                    P4[2 * e_, kf], P4[2 * e_ + 1, kf] = -wk * sa[jn], wk * ca[jn]
        n_e = 2 * m_ent
        for KK, Ks, SP, PS, JJ in ((Ku, Ks_u, SP_u, PS_u, Ju), (Kv, Ks_v, SP_v, PS_v, Jv)):
            for a_ in range(5):
                for b_ in range(5):
                    Ks[a_, b_] += KK[a_, b_]
            for e_ in range(n_e):     # SP[:, e] += K_sγ P[e]ᵀ, PS[e, :] += P[e] K_γs
                r_ = ent[e_]
                for a_ in range(5):
                    s1 = 0.0
                    s2 = 0.0
                    for g_ in range(4):
                        s1 += KK[a_, 5 + g_] * P4[e_, g_]
                        s2 += P4[e_, g_] * KK[5 + g_, a_]
                    SP[a_, r_] += s1
                    PS[r_, a_] += s2
            for e2 in range(n_e):     # CC = P K_γγ Pᵀ on the blade's entries
                for g_ in range(4):
                    t_ = 0.0
                    for g2 in range(4):
                        t_ += KK[5 + g_, 5 + g2] * P4[e2, g2]
                    T4[g_, e2] = t_
            if fourier:               # every casing entry: contiguous rows (vectorized)
                for e_ in range(n_e):
                    p0, p1, p2, p3 = P4[e_, 0], P4[e_, 1], P4[e_, 2], P4[e_, 3]
                    row = JJ[nd + e_]
                    for e2 in range(n_e):
                        row[nd + e2] += (p0 * T4[0, e2] + p1 * T4[1, e2] + p2 * T4[2, e2]
                                         + p3 * T4[3, e2])
            else:
                for e_ in range(n_e):
                    for e2 in range(n_e):
                        s3 = 0.0
                        for g_ in range(4):
                            s3 += P4[e_, g_] * T4[g_, e2]
                        JJ[ent[e_], ent[e2]] += s3
    if jac:   # J += D (Ks Dᵀ + SP) + PS Dᵀ with the shared directions D (n_loc × 5)
        D5 = np.zeros((n_loc, 5))
        D5[0, 0] = D5[1, 1] = 1.0
        if torsion:
            D5[2, 2] = 1.0
        for j in range(nc):
            D5[nd + 2 * j, 3] = -Cw[j]
            D5[nd + 2 * j + 1, 4] = -Cw[j]
        for Ks, SP, PS, JJ in ((Ks_u, SP_u, PS_u, Ju), (Ks_v, SP_v, PS_v, Jv)):
            Y = np.empty((5, n_loc))
            for a_ in range(5):
                for i in range(n_loc):
                    s4 = SP[a_, i]
                    for b_ in range(5):
                        s4 += Ks[a_, b_] * D5[i, b_]
                    Y[a_, i] = s4
            for i in range(n_loc):
                for j in range(n_loc):
                    s5 = 0.0
                    for a_ in range(5):
                        s5 += D5[i, a_] * Y[a_, j] + PS[i, a_] * D5[j, a_]
                    JJ[i, j] += s5
    for j in range(nc if fourier else 0):   # coefficient loads to the nodes: Aᵀ
        s0 = s1 = 0.0
        for q in range(nq):
            aq = fp[oA + q * nc + j]
            s0 += aq * yrq[q]
            s1 += aq * ytq[q]
        yr[j], yt[j] = s0, s1
    # casing nodal forces (as _casing_part)
    Xy, Xz = cy_sum, cz_sum
    for j in range(nc):
        Xy += yr[j] * ca[j] - yt[j] * sa[j]
        Xz += yr[j] * sa[j] + yt[j] * ca[j]
    for j in range(nc):
        f[nd + 2 * j] = -Xy * Cw[j] + ca[j] * yr[j] - sa[j] * yt[j]
        f[nd + 2 * j + 1] = -Xz * Cw[j] + sa[j] * yr[j] + ca[j] * yt[j]
