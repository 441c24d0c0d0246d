"""flexible_ring_contact and the Fourier ring operator (seed 2.3, Fig. 2.2; case E of 4.6).

Checked: the Fourier interpolation is exact (round-off) for any ring deflection made of
harmonics below the Nyquist limit of the node count, also rotated and on unequally spaced nodes;
the FFT Gram equals the explicit sum; analytic Jacobians vs central finite differences at ≥ 1000
random states (smooth law: relative error < 1e-6, including states within 1e-6 of first
contact; non-smooth linear law: away from the kink); the vectorized force equals an independent
per-sample loop (explicit P(φ) per sample, scalar pair loop); nodal forces conserve the
resultant force and the virtual work of the point forces to machine precision; frictionless
elastic contact does zero net work on a closed path; friction dissipates; a rigid rotation of the
whole configuration rotates the forces (objectivity) and a rigid translation changes nothing;
a spinning out-of-round ring gives the closed-form gap and rate; a rigidly offset ring gives
the closed-form resultant; the shipped model loads.
"""
from __future__ import annotations

import zlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from windmill_fe.problem.nonlinear import SpoolState
from windmill_fe_elements.fourier_ring import (FourierRing, UniformGram, ring_geometry,
                                               uniform_gram)
from windmill_fe_elements.flexible_ring import FlexibleRingContact

RNG = np.random.default_rng(20261213)


@pytest.fixture(autouse=True)
def _own_random_states(request):
    """Each test draws its random states from its own generator (seeded by its id), so no
    test depends on which tests ran before it."""
    global RNG
    RNG = np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))
    yield


def ring_xyz(n, R, a0=0.0, first=1, x=0.2, centre=(0.0, 0.0), profile=None):
    """Node coordinates of a ring: {id: (x, y, z)}; profile(β) adds to the radius."""
    out = {}
    for j in range(n):
        a = a0 + 2 * np.pi * j / n
        r = R + (profile(a) if profile else 0.0)
        out[first + j] = (x, centre[0] + r * np.cos(a), centre[1] + r * np.sin(a))
    return out


def make(ni=8, no=8, Ri=0.05, Ro=0.0502, points=64, centre_o=(0.0, 0.0), a0i=0.1, a0o=0.25,
         spool="lp", prof_i=None, **params):
    xyz = {**ring_xyz(ni, Ri, a0i, 1, profile=prof_i),
           **ring_xyz(no, Ro, a0o, 101, centre=centre_o)}
    p = dict(inner=list(range(1, ni + 1)), outer=list(range(101, 101 + no)), points=points,
             law="smooth_linear", k_c=1e9, epsilon=2e-6)
    p.update(params)
    if p["law"] != "smooth_linear" and "epsilon" not in params:
        p.pop("epsilon")
    el = FlexibleRingContact(p, name="frc", spool=spool)
    assert el.bind(xyz) == []
    return el, xyz


def state(el, nt, amp=1.2e-4, vamp=0.05, om=(60.0, 120.0), spools=("lp", "hp")):
    n = len(el.dofs())
    u = RNG.normal(size=(n, nt)) * amp
    v = RNG.normal(size=(n, nt)) * vamp
    ph = SpoolState({s: RNG.uniform(0, 2 * np.pi, nt) for s in spools},
                    {s: RNG.uniform(*om, nt) * (1 if i == 0 else -1) for i, s in
                     enumerate(spools)})
    return u, v, ph


def fd_jac(fun, x, h):
    """4th-order central differences of fun (n, nt) -> (n, nt) wrt each row of x."""
    n = x.shape[0]
    J = np.empty((n, n, x.shape[1]))
    for i in range(n):
        def at(s):
            y = x.copy()
            y[i] += s
            return fun(y)
        J[:, i] = (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h)
    return J


def rel_err(J, Jr):
    """Per-sample Frobenius relative error (n_t,)."""
    num = np.sqrt(((J - Jr) ** 2).sum(axis=(0, 1)))
    den = np.sqrt((Jr ** 2).sum(axis=(0, 1)))
    return num / np.maximum(den, 1e-300)


# ------------------------------------------------------------------------ Fourier operator

@pytest.mark.parametrize("n", [3, 4, 7, 8, 16, 17, 32])
@pytest.mark.parametrize("uniform", [True, False])
def test_fourier_exact_below_nyquist(n, uniform):
    if uniform:
        alpha = 0.37 + 2 * np.pi * np.arange(n) / n
    else:  # mildly perturbed spacing (well conditioned)
        alpha = 2 * np.pi * np.arange(n) / n + RNG.uniform(-0.2, 0.2, n) * np.pi / n
    F = FourierRing(alpha)
    assert F.uniform is uniform
    M = (n - 1) // 2  # strictly below Nyquist
    a, b = RNG.normal(size=M + 1), RNG.normal(size=M + 1)
    f = lambda t: sum(a[m] * np.cos(m * t) + b[m] * np.sin(m * t) for m in range(M + 1))
    theta = RNG.uniform(-7, 7, 200)
    scale = np.abs(a).sum() + np.abs(b).sum()
    assert_allclose(F.interpolate(f(alpha), theta), f(theta), rtol=0, atol=2e-13 * scale)
    assert_allclose(F.matrix(theta) @ f(alpha), f(theta), rtol=0, atol=2e-13 * scale)
    # a ring turned by φ: interpolation at the material angles θ − φ
    phi = RNG.uniform(-4, 4, 5)
    assert_allclose(F.interpolate(f(alpha), theta, phi=phi), f(theta[:, None] - phi),
                    rtol=0, atol=2e-13 * scale)
    assert_allclose(np.einsum("tkn,n->kt", F.matrix(theta, phi), f(alpha)),
                    f(theta[:, None] - phi), rtol=0, atol=2e-13 * scale)
    # any nodal values are interpolated exactly at the nodes
    g = RNG.normal(size=n)
    assert_allclose(F.interpolate(g, alpha), g, rtol=0, atol=1e-13)
    if uniform:
        K = 64
        tk = 0.1 + 2 * np.pi * np.arange(K) / K
        assert_allclose(F.interpolate_fft(f(alpha), K, 0.1, phi=phi), f(tk[:, None] - phi),
                        rtol=0, atol=2e-13 * scale)


def test_fourier_ring_deflection_radial_tangential():
    """A ring deflection u_r(β), u_t(β) of harmonics < n/2, given as nodal (uy, uz), is
    reproduced exactly at 1024 points by the element's interpolation (inner ring rigid grounded
    reference: the gap field equals the outer ring's radial deflection)."""
    n = 16
    el, _ = make(ni=n, no=n, points=1024, law="linear", k_c=1.0)
    ar, at_ = RNG.normal(size=8) * 1e-5, RNG.normal(size=8) * 1e-5
    ur = lambda t: sum(ar[m] * np.cos(m * t + 0.3 * m) for m in range(8))
    ut = lambda t: sum(at_[m] * np.sin(m * t - 0.1 * m) for m in range(8))
    alpha = el.ring_o.geo.angles
    uy = ur(alpha) * np.cos(alpha) - ut(alpha) * np.sin(alpha)
    uz = ur(alpha) * np.sin(alpha) + ut(alpha) * np.cos(alpha)
    u = np.zeros(4 * n)
    u[2 * n::2], u[2 * n + 1::2] = uy, uz
    k = el.kinematics(u, np.zeros_like(u), SpoolState({"lp": [0.0]}, {"lp": [0.0]}))
    th = el.theta_inner
    gap0 = el.clearance()
    # δ = −(g0 + u_r,outer(θ))
    # round-off of the reference geometry (radii 0.05 m): ~1e-17 m
    assert_allclose(-k["delta"][:, 0] - gap0, ur(th), rtol=0, atol=1e-15)


def test_uniform_gram_equals_explicit_sum():
    for n1, n2 in ((8, 8), (7, 12), (16, 5)):
        F1 = FourierRing(2 * np.pi * np.arange(n1) / n1)
        F2 = FourierRing(0.3 + 2 * np.pi * np.arange(n2) / n2)
        K = 64
        w = RNG.normal(size=(7, K))
        tk = 0.4 + 2 * np.pi * np.arange(K) / K
        G = uniform_gram(w, 0.4, F1, F2)
        Gr = np.einsum("kp,tk,kq->tpq", F1.basis(tk), w, F2.basis(tk))
        assert_allclose(G, Gr, rtol=0, atol=1e-12 * np.abs(Gr).max())
        # the precomputed operator (one FFT + one constant matrix), stacked weights too;
        # round-off of O(K) sums
        op = UniformGram(0.4, K, F1, F2)
        assert_allclose(op(w), Gr, rtol=0, atol=1e-12 * np.abs(Gr).max())
        assert_allclose(op(np.stack([w, 2 * w])), np.stack([Gr, 2 * Gr]), rtol=0,
                        atol=2e-12 * np.abs(Gr).max())


def test_rotation_and_derivative_operators():
    F = FourierRing(2 * np.pi * np.arange(10) / 10)
    q = RNG.normal(size=F.n_q)
    phi = RNG.uniform(-3, 3, 4)
    th = RNG.uniform(0, 6, 30)
    # f(θ − φ) = S(θ) R(φ) q
    assert_allclose(F.basis(th) @ F.rotate(q, phi), F.basis(th[:, None] - phi) @ q, atol=1e-13)
    # d/dφ R(φ) q = −R(φ) D q
    h = 1e-6
    d = (F.rotate(q, phi + h) - F.rotate(q, phi - h)) / (2 * h)
    assert_allclose(d, -F.rotate(F.derivative(q), phi), atol=1e-8)
    R = F.rotation_matrices(phi)
    assert_allclose(np.einsum("tpq,q->pt", R, q), F.rotate(q, phi), atol=1e-14)


def test_ring_geometry():
    g = ring_geometry(np.array(list(ring_xyz(12, 0.3, 0.2, centre=(0.01, -0.02)).values())))
    assert g.uniform and not g.problems
    assert_allclose(g.centre, [0.01, -0.02], atol=1e-15)
    assert_allclose(g.radii, 0.3, rtol=1e-14)
    # clockwise order is accepted; a shuffled one is not
    xyz = np.array(list(ring_xyz(12, 0.3).values()))
    assert not ring_geometry(xyz[::-1]).problems
    assert ring_geometry(xyz[[0, 2, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11]]).problems
    bad = xyz.copy()
    bad[3, 0] += 0.01
    assert any("plane" in m for m in ring_geometry(bad).problems)


# ------------------------------------------------------------------------ Jacobians

JAC_CASES = {
    "static_rings": dict(spool=None, mu=0.3, slip_regularization=0.02, c_c=2e3, c_t=1e3),
    "inner_spinning": dict(mu=0.3, slip_regularization=0.5, c_c=2e3, c_t=1e3),
    "outer_spinning_rotating_frame": dict(rotating="outer", frame="rotating", mu=0.2,
                                          slip_regularization=0.5, c_c=2e3),
    "both_spinning_out_of_round": dict(other_spool="hp", mu=0.2, slip_regularization=0.5,
                                       c_c=2e3, prof_i=lambda b: 2e-5 * np.cos(3 * b)),
    "non_coaxial_unequal": dict(no=11, centre_o=(3e-5, -2e-5), mu=0.25,
                                slip_regularization=0.5, c_c=2e3, c_t=500.0),
}


@pytest.mark.parametrize("case", list(JAC_CASES))
def test_jacobian_vs_finite_differences_smooth(case):
    """≥ 1000 random states, 1/4 of them with some pair within 1e-6 of first contact."""
    el, _ = make(**JAC_CASES[case])
    nt = 1100
    u, v, ph = state(el, nt)
    # pull a quarter of the states to within 1e-6 (relative to the clearance) of first
    # contact at their most penetrated pair
    k = el.kinematics(u, v, ph)
    idx = np.arange(0, nt, 4)
    worst = k["delta"][:, idx].max(axis=0)
    target = RNG.uniform(-1e-6, 1e-6, idx.size) * el.clearance()
    shift = np.zeros((len(el.dofs()), idx.size))
    # a rigid shift of one ring along the worst pair's normal moves δ by ∓s there (a ring
    # with inertial components: the inner one unless it spins with co-rotating DOFs)
    kw = k["delta"][:, idx].argmax(axis=0)
    n = el.normal[:, kw]
    ni2 = 2 * el.ring_i.n
    inner_ok = el.ring_i.inertial or el.ring_i.spool is None
    sl, sgn = (slice(0, ni2), -1.0) if inner_ok else (slice(ni2, None), 1.0)
    shift[sl][0::2] = sgn * (worst - target) * n[0]
    shift[sl][1::2] = sgn * (worst - target) * n[1]
    u[:, idx] += shift
    f, Ju, Jv = el.evaluate(u, v, ph)
    hu = 2e-3 * el.law.eps
    hv = 2e-3 * float(el.params["slip_regularization"] or 1.0)
    # the safeguard f = max(f_raw, 0) of a damped separation is the one C⁰ set of the smooth
    # law: samples whose stencil can reach f_raw = 0 at some pair are left out (few)
    kin = el.kinematics(u, v, ph)
    fr, frd, frv = el.law.raw(kin["delta"], kin["delta_dot"])
    reach = 2 * hu * (np.abs(frd) + 500.0 * np.abs(frv)) + 2 * hv * np.abs(frv)
    ok = (np.abs(fr) >= 10 * reach).all(axis=0)
    assert ok.sum() >= 1000 and ok[idx].mean() > 0.9
    Ju_fd = fd_jac(lambda x: el.force(x, v, ph), u, hu)
    Jv_fd = fd_jac(lambda x: el.force(u, x, ph), v, hv)
    eu, ev = rel_err(Ju, Ju_fd)[ok], rel_err(Jv, Jv_fd)[ok]
    assert eu.max() < 1e-6, (case, eu.max())
    assert ev.max() < 1e-6, (case, ev.max())
    # the first-contact states are really there: the chosen pair is within 1e-6 c of δ = 0
    d_sel = el.kinematics(u[:, idx], v[:, idx], SpoolState(
        {s: a[idx] for s, a in ph.items()}, {s: a[idx] for s, a in ph.speed.items()}))["delta"]
    assert np.all(np.abs(d_sel[kw, np.arange(idx.size)]) <= 2e-6 * el.clearance())
    # and most states are in contact somewhere (not only the law's smooth tail)
    assert (el.kinematics(u, v, ph)["delta"].max(axis=0) > 10 * el.law.eps).mean() > 0.5


def test_jacobian_vs_finite_differences_hunt_crossley_away_from_first_contact():
    """Hunt–Crossley is C¹ at first contact (f″ ~ δ^{-1/2}): checked away from it."""
    el, _ = make(law="hunt_crossley", k_c=1e12, c_c=0.05, mu=0.1, slip_regularization=0.5)
    nt = 1200
    u, v, ph = state(el, nt)
    h = 1e-10
    k = el.kinematics(u, v, ph)
    raw = el.law.raw(k["delta"], k["delta_dot"])[0]
    ok = (np.abs(k["delta"]).min(axis=0) > 1e-6) & \
        (np.where(k["delta"] > 0, np.abs(raw), np.inf).min(axis=0) > 1e-3)
    assert ok.sum() >= 1000 and (k["delta"].max(axis=0) > 0).mean() > 0.5
    f, Ju, Jv = el.evaluate(u, v, ph)
    Ju_fd = fd_jac(lambda x: el.force(x, v, ph), u, h)
    Jv_fd = fd_jac(lambda x: el.force(u, x, ph), v, 1e-6)
    assert rel_err(Ju, Ju_fd)[ok].max() < 1e-6
    assert rel_err(Jv, Jv_fd)[ok].max() < 1e-6


def test_jacobian_vs_finite_differences_linear_law_away_from_kink():
    el, _ = make(law="linear", k_c=1e9, epsilon=None, mu=0.3, c_c=2e3, c_t=1e3)
    nt = 1200
    u, v, ph = state(el, nt)
    h = 1e-9   # the law is piecewise linear: only round-off, ε|f|/h, limits the step
    k = el.kinematics(u, v, ph)
    raw = el.law.raw(k["delta"], k["delta_dot"])[0]
    # away from the kinks: first contact δ = 0, the safeguard f_raw = 0 of a separating
    # damped contact, and the slip reversal v_s = 0 (sign friction)
    ok = (np.abs(k["delta"]).min(axis=0) > 1e3 * h) & (np.abs(k["slip"]).min(axis=0) > 1e-4) \
        & (np.where(k["delta"] > 0, np.abs(raw), np.inf).min(axis=0) > 1e-2)
    assert ok.sum() >= 1000 and (k["delta"].max(axis=0) > 0).mean() > 0.5
    f, Ju, Jv = el.evaluate(u, v, ph)
    Ju_fd = fd_jac(lambda x: el.force(x, v, ph), u, h)
    Jv_fd = fd_jac(lambda x: el.force(u, x, ph), v, 1e-6)
    assert rel_err(Ju, Ju_fd)[ok].max() < 1e-6
    assert rel_err(Jv, Jv_fd)[ok].max() < 1e-6


def test_batch_equals_single_samples_and_reference_loop():
    for case in ("inner_spinning", "outer_spinning_rotating_frame", "both_spinning_out_of_round",
                 "non_coaxial_unequal"):
        el, _ = make(**JAC_CASES[case])
        u, v, ph = state(el, 7)
        f, Ju, Jv = el.evaluate(u, v, ph)
        scale = np.abs(f).max()
        assert scale > 1.0
        assert_allclose(el.force_reference(u, v, ph), f, rtol=0, atol=1e-11 * scale)
        for j in (0, 3, 6):
            pj = SpoolState({s: a[j:j + 1] for s, a in ph.items()},
                            {s: a[j:j + 1] for s, a in ph.speed.items()})
            fj, Juj, Jvj = el.evaluate(u[:, j], v[:, j], pj)
            assert_allclose(fj[:, 0] if fj.ndim == 2 else fj, f[:, j], rtol=0,
                            atol=1e-11 * scale)
            assert_allclose(Juj.reshape(Ju[:, :, j].shape), Ju[:, :, j], rtol=0,
                            atol=1e-11 * np.abs(Ju).max())


def test_blocks_of_samples_do_not_change_results():
    el, xyz = make(**JAC_CASES["inner_spinning"])
    el2 = FlexibleRingContact({**el.params, "block": 3}, name="b", spool="lp")
    el2.bind(xyz)
    u, v, ph = state(el, 10)
    for a, b in zip(el.evaluate(u, v, ph), el2.evaluate(u, v, ph)):
        assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(a).max())


# ------------------------------------------------------------------------ conservation

def _point_forces(el, u, v, ph):
    """Point forces (K, 2, nt) on the outer ring from the element's pair state."""
    k = el.kinematics(u, v, ph)
    n, t = el.normal, el.tangent
    return k["f_n"][:, None, :] * n.T[:, :, None] + k["f_t"][:, None, :] * t.T[:, :, None], k


@pytest.mark.parametrize("case", ["inner_spinning", "non_coaxial_unequal",
                                  "outer_spinning_rotating_frame"])
def test_resultant_and_virtual_work_conserved(case):
    el, _ = make(**JAC_CASES[case])
    nt = 20
    u, v, ph = state(el, nt)
    f = el.force(u, v, ph)
    Fo, _ = _point_forces(el, u, v, ph)
    ni2 = 2 * el.ring_i.n
    scale = np.abs(Fo).sum(axis=0).max()
    assert scale > 1.0
    for ring, sl, sign in ((el.ring_i, slice(0, ni2), -1.0), (el.ring_o, slice(ni2, None), 1.0)):
        fy, fz = f[sl][0::2], f[sl][1::2]
        if ring.spool is not None and not ring.inertial:   # co-rotating components
            phi = ph[ring.spool]
            fy, fz = np.cos(phi) * fy - np.sin(phi) * fz, np.sin(phi) * fy + np.cos(phi) * fz
        res = np.stack([fy.sum(axis=0), fz.sum(axis=0)])
        assert_allclose(res, sign * Fo.sum(axis=0), rtol=0, atol=1e-13 * scale)
    # virtual work: f·δu = Σ_k F_k·δΔ_k with δΔ from the explicit interpolation matrices
    du = RNG.normal(size=u.shape) * 1e-5
    for j in range(nt):
        W_pts = 0.0
        for ring, th, sl, sign in ((el.ring_i, el.theta_inner, slice(0, ni2), -1.0),
                                   (el.ring_o, el.theta_outer, slice(ni2, None), 1.0)):
            phi = ph[ring.spool][j] if ring.spool else 0.0
            P = ring.F.matrix(th, np.array([phi]))[0]
            gam = ring.geo.angles + (phi if ring.inertial else 0.0)
            c, s = np.cos(gam), np.sin(gam)
            dy, dz = du[sl][0::2, j], du[sl][1::2, j]
            dr, dt = P @ (c * dy + s * dz), P @ (-s * dy + c * dz)
            er = np.stack([np.cos(th), np.sin(th)])
            et = np.stack([-np.sin(th), np.cos(th)])
            dD = dr * er + dt * et
            W_pts += sign * (Fo[:, :, j].T * dD).sum()
        W_nodes = f[:, j] @ du[:, j]
        assert abs(W_nodes - W_pts) <= 1e-13 * (np.abs(f[:, j]) @ np.abs(du[:, j]))


def test_rigid_offset_resultant_matches_closed_form():
    """Inner ring displaced rigidly by e > clearance c (linear law, per unit length k):
    F = k R̄ [e(θ0 + sin θ0 cos θ0) − 2 c sin θ0], θ0 = arccos(c/e) (pairing at equal angle)."""
    el, _ = make(ni=16, no=16, points=1024, law="linear", k_c=1e9, epsilon=None, spool=None)
    c = el.clearance()
    e = 1.7 * c
    u = np.zeros(64)
    u[0:32:2] = e   # uy of every inner node
    f = el.force(u, np.zeros(64), SpoolState({}, {}))
    Fy_outer = f[32::2].sum()
    Rbar = 0.5 * (el.ring_i.geo.mean_radius + el.ring_o.geo.mean_radius)
    th0 = np.arccos(c / e)
    F = 1e9 * Rbar * (e * (th0 + np.sin(th0) * np.cos(th0)) - 2 * c * np.sin(th0))
    assert_allclose(Fy_outer, F, rtol=2e-5)
    assert_allclose(f[1:32:2].sum(), 0.0, atol=1e-5 * F)    # symmetric: no z resultant
    assert_allclose(f[0:32:2].sum(), -F, rtol=2e-5)


def test_frictionless_elastic_zero_work_on_closed_path():
    el, _ = make(law="smooth_linear", mu=0.0, c_c=0.0)
    n = len(el.dofs())
    ph = SpoolState({"lp": np.array([0.7])}, {"lp": np.array([80.0])})
    u0 = RNG.normal(size=n) * 3e-5
    A, B = RNG.normal(size=n) * 3e-5, RNG.normal(size=n) * 3e-5
    m = 256
    s = 2 * np.pi * np.arange(m) / m
    path = u0[:, None] + A[:, None] * np.cos(s) + B[:, None] * np.sin(s)
    dpath = -A[:, None] * np.sin(s) + B[:, None] * np.cos(s)
    phm = SpoolState({"lp": np.full(m, 0.7)}, {"lp": np.full(m, 80.0)})
    f = el.force(path, np.zeros_like(path), phm)
    W = (f * dpath).sum() * 2 * np.pi / m    # periodic trapezoid: spectrally accurate
    scale = (np.abs(f) * np.abs(dpath)).sum() * 2 * np.pi / m
    assert scale > 0
    assert abs(W) < 1e-10 * scale
    # …and its stiffness is symmetric (a potential force)
    _, Ju, _ = el.evaluate(u0, np.zeros(n), ph)
    assert_allclose(Ju, Ju.T, rtol=0, atol=1e-12 * np.abs(Ju).max())


def test_friction_dissipates():
    for case in ("static_rings", "inner_spinning", "both_spinning_out_of_round"):
        el, _ = make(**{**JAC_CASES[case], "law": "linear", "epsilon": None})
        u, v, ph = state(el, 200)
        k = el.kinematics(u, v, ph)
        assert np.any(k["f_t"] != 0)
        assert np.all(k["f_t"] * k["slip"] <= 0.0)
    # static rings: the friction power on the nodes is the pair power, never positive
    el, xyz = make(**{**JAC_CASES["static_rings"], "law": "linear", "epsilon": None})
    el0 = FlexibleRingContact({**el.params, "mu": 0.0, "c_t": 0.0}, name="nofr", spool=None)
    el0.bind(xyz)
    u, v, ph = state(el, 200)
    P = ((el.force(u, v, ph) - el0.force(u, v, ph)) * v).sum(axis=0)
    k = el.kinematics(u, v, ph)
    assert_allclose(P, (k["f_t"] * k["slip"]).sum(axis=0), rtol=1e-10,
                    atol=1e-12 * np.abs(P).max())
    assert np.all(P <= 1e-12 * np.abs(P).max())


# ------------------------------------------------------------------------ objectivity

def _rot(chi):
    c, s = np.cos(chi), np.sin(chi)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("case", ["inner_spinning", "non_coaxial_unequal",
                                  "outer_spinning_rotating_frame"])
def test_objectivity_rigid_rotation_and_translation(case):
    params = dict(JAC_CASES[case])
    el, xyz = make(**params)
    u, v, ph = state(el, 6)
    f, Ju, Jv = el.evaluate(u, v, ph)
    chi = 0.83
    Rm = _rot(chi)
    xyz2 = {i: (p[0], *(Rm @ np.array(p[1:]))) for i, p in xyz.items()}
    el2 = FlexibleRingContact(el.params, name="rot", spool=el.spool)
    assert el2.bind(xyz2) == []
    T = np.kron(np.eye(len(el.dofs()) // 2), Rm)
    u2, v2 = T @ u, T @ v
    # (co-rotating components are relative to body axes that coincide with the global axes
    # at φ = 0, so they turn with the configuration too)
    f2, Ju2, Jv2 = el2.evaluate(u2, v2, ph)
    sc = np.abs(f).max()
    assert sc > 1.0
    assert_allclose(f2, T @ f, rtol=0, atol=1e-11 * sc)
    assert_allclose(np.einsum("ij,jkt,lk->ilt", T, Ju, T), Ju2, rtol=0,
                    atol=1e-11 * np.abs(Ju).max())
    assert_allclose(np.einsum("ij,jkt,lk->ilt", T, Jv, T), Jv2, rtol=0,
                    atol=1e-11 * np.abs(Jv).max())
    # a rigid translation U (velocity W) of both rings changes nothing; co-rotating components
    # see it as Rot(−φ) U, with velocity Rot(−φ) W − Ω J Rot(−φ) U
    Uy, Uz, Wy, Wz = 3e-4, -2e-4, 0.02, 0.05
    du, dv = np.zeros_like(u), np.zeros_like(v)
    ni2 = 2 * el.ring_i.n
    for ring, sl in ((el.ring_i, slice(0, ni2)), (el.ring_o, slice(ni2, None))):
        if ring.spool is not None and not ring.inertial:
            phi, om = ph[ring.spool], ph.speed[ring.spool]
            c, s_ = np.cos(phi), np.sin(phi)
            by, bz = c * Uy + s_ * Uz, -s_ * Uy + c * Uz          # Rot(−φ) U
            wy, wz = c * Wy + s_ * Wz, -s_ * Wy + c * Wz
            du[sl][0::2], du[sl][1::2] = by, bz
            dv[sl][0::2], dv[sl][1::2] = wy + om * bz, wz - om * by
        else:
            du[sl][0::2], du[sl][1::2] = Uy, Uz
            dv[sl][0::2], dv[sl][1::2] = Wy, Wz
    f3 = el.force(u + du, v + dv, ph)
    assert_allclose(f3, f, rtol=0, atol=1e-11 * sc)


# ------------------------------------------------------------------------ rotation/pairing

@pytest.mark.parametrize("frame", ["inertial", "rotating"])
def test_spinning_ring_pattern_turns_with_the_spool(frame):
    """Inner ring out of round by b cos 3β and deformed by a cos 2β (carried by the material),
    spinning at φ: δ(θ) = b cos 3(θ−φ) + a cos 2(θ−φ) − c and δ̇ = Ω ∂/∂φ, exactly."""
    b, a = 2e-5, 1.5e-5
    el, _ = make(ni=16, no=16, points=256, frame=frame, mu=0.0, c_c=10.0,
                 prof_i=lambda x: b * np.cos(3 * x))
    c0 = float(np.mean(el.g0c)) + el.ring_o.geo.mean_radius - 0.05   # clearance w/o profile
    alpha = el.ring_i.geo.angles
    th = el.theta_inner
    for phi, om in ((0.0, 0.0), (0.4, 50.0), (2.9, -80.0)):
        gam = alpha + (phi if frame == "inertial" else 0.0)
        ur = a * np.cos(2 * alpha)
        u = np.zeros(64)
        u[0:32:2], u[1:32:2] = ur * np.cos(gam), ur * np.sin(gam)
        # the velocity of the material pattern: zero in the rotating frame; in inertial axes
        # d/dt of u_r e_r(α + φ) = Ω u_r e_t
        v = np.zeros(64)
        if frame == "inertial":
            v[0:32:2], v[1:32:2] = -om * ur * np.sin(gam), om * ur * np.cos(gam)
        k = el.kinematics(u, v, SpoolState({"lp": [phi]}, {"lp": [om]}))
        x = th - phi
        assert_allclose(k["delta"][:, 0], b * np.cos(3 * x) + a * np.cos(2 * x) - c0,
                        rtol=0, atol=1e-15)
        assert_allclose(k["delta_dot"][:, 0],
                        om * (3 * b * np.sin(3 * x) + 2 * a * np.sin(2 * x)),
                        rtol=0, atol=1e-13 * max(abs(om), 1.0))


def test_rates_match_time_derivative_along_a_trajectory():
    """δ̇ and the spin terms equal d/dt of δ(u(t), φ(t)) with u = u0 + v t, φ = φ0 + Ω t."""
    for case in ("inner_spinning", "outer_spinning_rotating_frame",
                 "both_spinning_out_of_round", "non_coaxial_unequal"):
        el, _ = make(**JAC_CASES[case])
        u0, v0, ph0 = state(el, 1)

        def at(t):
            ph = SpoolState({s: a + ph0.speed[s] * t for s, a in ph0.items()}, ph0.speed)
            return el.kinematics(u0 + v0 * t, v0, ph)
        h = 1e-6
        dd = (8 * (at(h)["delta"] - at(-h)["delta"])
              - (at(2 * h)["delta"] - at(-2 * h)["delta"])) / (12 * h)
        assert_allclose(at(0.0)["delta_dot"], dd, rtol=0, atol=1e-7 * np.abs(dd).max())


def test_spin_surface_speed_in_slip():
    el, _ = make(mu=0.1, slip_regularization=0.0, spool="lp", other_spool="hp")
    u = np.zeros((32, 1))
    k = el.kinematics(u, u, SpoolState({"lp": [0.3], "hp": [1.1]}, {"lp": [80.0],
                                                                      "hp": [-30.0]}))
    # v_s = Ω_o R_o − Ω_i R_i
    assert_allclose(k["slip"], -30.0 * 0.0502 - 80.0 * 0.05, rtol=1e-13)


def test_speeds_required_with_friction():
    el, _ = make(mu=0.2)
    u = np.zeros(32)
    with pytest.raises(ValueError, match="SpoolState"):
        el.force(u, u, {"lp": np.array([0.0])})
    el0, _ = make(mu=0.0, c_c=0.0)
    el0.force(u, u, {"lp": np.array([0.0])})   # angles suffice without friction/damping


def test_velocity_dependent_flag_keeps_its_promise():
    """``velocity_dependent`` False (no friction, no contact damping) promises f(u, v) =
    f(u, 0): the velocities change nothing then; friction or damping alone makes it True and
    the velocities change the force (the flag of CoordinateBoundContact, blade/casing too)."""
    quiet, _ = make(mu=0.0, c_c=0.0, c_t=0.0)
    assert quiet.velocity_dependent is False
    u, v, ph = state(quiet, 200, amp=3e-4)
    np.testing.assert_array_equal(quiet.force(u, v, ph), quiet.force(u, 0 * v, ph))
    # (μ with a regularized direction: the spin's ~10 m/s slip would hide a sign(v_s) change)
    for extra in ({"mu": 0.2, "slip_regularization": 20.0}, {"c_c": 50.0}, {"c_t": 50.0}):
        loud, _ = make(**{"mu": 0.0, "c_c": 0.0, "c_t": 0.0, **extra})
        assert loud.velocity_dependent is True
        f, f0 = loud.force(u, v, ph), loud.force(u, 0 * v, ph)
        # damping c ~ 50 N s/m × 0.05 m/s against contact forces ~ k_c 1e9 × 1e-4 m: a
        # relative change ~ 1e-5–1e-3, well above the 1e-6 bound and round-off (1e-16)
        assert np.abs(f - f0).max() > 1e-6 * np.abs(f0).max()


def test_cross_checks():
    base = dict(inner=[1, 2, 3], outer=[4, 5, 6, 7], k_c=1.0, points=16)
    assert FlexibleRingContact.cross_check(base) == []
    assert FlexibleRingContact.cross_check({**base, "outer": [3, 5, 6]})
    assert FlexibleRingContact.cross_check({**base, "points": 6})
    assert FlexibleRingContact.cross_check({**base, "inner": [1, 2]})
    assert FlexibleRingContact.cross_check({**base, "epsilon": 1e-3})
    with pytest.raises(ValueError, match="missing"):
        FlexibleRingContact({"inner": [1, 2, 3], "outer": [4, 5, 6]})
    el = FlexibleRingContact(base)
    with pytest.raises(RuntimeError, match="coordinates"):
        el.force(np.zeros(14), np.zeros(14), {})
    xyz = {**ring_xyz(3, 0.1, first=1), **ring_xyz(4, 0.05, first=4)}
    assert el.bind(xyz)   # the outer ring is inside the inner one


# ------------------------------------------------------------------------ model

def test_two_rings_model_loads_and_evaluates():
    from windmill_fe import io
    from windmill_fe import assemble
    from windmill_fe.problem.nonlinear import NonlinearProblem
    m = io.load_model("two_rings")
    (el,) = [e for e in m.elements if getattr(e, "type_name", "") == "flexible_ring_contact"]
    assert el._bound and el.K == 1024 and el.coaxial
    assert_allclose(el.clearance(), 0.5e-3, rtol=1e-6)
    assert el.ring_i.spool == "lp" and el.ring_o.spool is None
    pb = NonlinearProblem(assemble(m))
    assert pb.n_nl == 64
    # push the inner ring by 0.7 mm: contact on one side, resultant against the push
    q = np.zeros((pb.n, 2))
    idx = [pb.system.dof_map.index(n, "uy") for n in range(1, 17)]
    q[idx] = 0.7e-3
    f = pb.force(q, np.zeros_like(q), np.array([0.0, 1.0]))
    assert np.all(f[idx].sum(axis=0) < 0)


def test_yaml_geometry_problems_are_located():
    from windmill_fe import io
    from windmill_fe.errors import ModelError
    ring = lambda first, R: "\n".join(
        f"  - {{id: {first + i}, x: 0.0, y: {float(R * np.cos(a))!r}, "
        f"z: {float(R * np.sin(a))!r}}}" for i, a in enumerate(2 * np.pi * np.arange(8) / 8))
    nodes = ring(1, 0.05) + "\n" + ring(11, 0.04)      # the "outer" ring is inside
    text = f"""nodes:
{nodes}
elements:
  - {{type: point_mass, nodes: null, node: 1, mass: 1.0}}
  - type: flexible_ring_contact
    inner: [1, 2, 3, 4, 5, 6, 7, 8]
    outer: [11, 12, 13, 14, 15, 16, 17, 18]
    points: 64
    k_c: 1.0e9
"""
    text = text.replace("nodes: null, ", "")
    with pytest.raises(ModelError) as exc:
        io.load_model(text=text)
    msg = str(exc.value)
    assert "elements[1].outer" in msg and "not outside the inner ring" in msg, msg
