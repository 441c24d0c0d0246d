"""blade_casing_contact: blade tips of a rotating disc against a casing ring (seed 2.3, 4.6).

Checked: analytic Jacobians vs central finite differences at ≥ 1000 random states (smooth law
with Fourier casing interpolation, torsion, damping, regularized friction: relative error
< 1e-6, including states within 1e-6 of first contact; linear law and linear shape functions
away from their kinks); the vectorized force equals an independent per-sample, per-blade loop;
a whirling disc with one blade in a rigid casing (grounded circle, and a grounded FE casing ring)
gives the closed-form contact force history over a revolution (synchronous and non-synchronous
whirl, with damping and friction); a missing blade shows up as the once-per-rev gap in the
contact events; action–reaction (zero resultant), the two-node distribution of linear shape
functions, virtual work = −dV for frictionless contact, zero net work on a closed path;
friction dissipates; objectivity under rigid rotation and translation; blade flexibility in
series; the shipped model loads.
"""
from __future__ import annotations

import zlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from windmill_fe.problem.nonlinear import SpoolState
from windmill_fe_elements.blade_casing import BladeCasingContact

RNG = np.random.default_rng(71)


@pytest.fixture(autouse=True)
def _own_random_states(request):
    """Each test draws its random states from its own generator (seeded by its id), so no
    test depends on which tests ran before it."""
    global RNG
    RNG = np.random.default_rng(zlib.crc32(request.node.nodeid.encode()))
    yield
RC = 0.2          # casing radius
DISC = 1


def casing_xyz(nc=16, R=RC, a0=0.03, x=0.5, centre=(0.0, 0.0), wobble=0.0):
    out = {DISC: (x, 0.0, 0.0)}
    for j in range(nc):
        a = a0 + 2 * np.pi * j / nc
        r = R * (1 + wobble * np.cos(3 * a))
        out[10 + j] = (x, centre[0] + r * np.cos(a), centre[1] + r * np.sin(a))
    return out


def make(nc=16, rigid=False, spool="rotor", xyz=None, **params):
    xyz = casing_xyz(nc) if xyz is None else xyz
    p = dict(disc_node=DISC, blades=5, blade_length=0.1995, hub_radius=0.0,
             law="smooth_linear", k_c=1e6, epsilon=2e-6)
    if rigid:
        p["casing_radius"] = RC
    else:
        p["casing"] = [10 + j for j in range(nc)]
    p.update(params)
    if p["law"] != "smooth_linear" and "epsilon" not in params:
        p.pop("epsilon")
    el = BladeCasingContact({k: v for k, v in p.items() if v is not None}, name="bc",
                            spool=spool)
    assert el.bind(xyz) == []
    return el, xyz


def state(el, nt, amp=4.5e-4, vamp=0.05, om=(50.0, 120.0)):
    n = len(el.dofs())
    u = RNG.normal(size=(n, nt)) * amp
    if el.torsion:
        u[2] *= 2e-3
    v = RNG.normal(size=(n, nt)) * vamp
    ph = SpoolState({"rotor": RNG.uniform(0, 2 * np.pi, nt)},
                    {"rotor": RNG.uniform(*om, nt)})
    return u, v, ph


def fd_jac(fun, x, h):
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
    num = np.sqrt(((J - Jr) ** 2).sum(axis=(0, 1)))
    return num / np.maximum(np.sqrt((Jr ** 2).sum(axis=(0, 1))), 1e-300)


def away_from_safeguard(law, kin, hu, hv, rate=200.0):
    """Samples whose finite-difference stencil cannot reach the safeguard set f_raw = 0 of
    any blade (the one C⁰ set of a damped smooth law): |f_raw| > 10 × its change over the
    stencil (δ moves by ≲ 2h_u, δ̇ by ≲ rate·2h_u and 2h_v)."""
    f, fd, fv = law.raw(kin["delta"], kin["delta_dot"])
    reach = 2 * hu * (np.abs(fd) + rate * np.abs(fv)) + 2 * hv * np.abs(fv)
    return (np.abs(f) >= 10 * reach).all(axis=0)


def sub(ph, idx):
    return SpoolState({s: a[idx] for s, a in ph.items()}, {s: a[idx] for s, a in
                                                            ph.speed.items()})


# ------------------------------------------------------------------------ Jacobians

SMOOTH = {
    "fourier": dict(interpolation="fourier", mu=0.3, slip_regularization=0.05, c_c=30.0,
                    c_t=10.0),
    "fourier_torsion_no_casing_friction": dict(interpolation="fourier", torsion=True, mu=0.3,
                                               slip_regularization=0.05, c_c=30.0,
                                               friction_on_casing=False, c_t=5.0),
    "rigid_torsion": dict(rigid=True, torsion=True, mu=0.2, slip_regularization=0.05,
                          c_c=30.0, c_t=10.0),
    "mistuned_missing_series": dict(interpolation="fourier", blades=7, missing=[2, 5],
                                    blade_lengths=[0.1995, 0.1993, 0.1996, 0.1994, 0.1995,
                                                   0.1992, 0.1997], blade_length=None,
                                    blade_angles=[0.0, 0.8, 1.9, 2.7, 3.6, 4.4, 5.5],
                                    k_blade=3e6, mu=0.15, slip_regularization=0.05),
    "out_of_round_casing": dict(interpolation="fourier", mu=0.2, slip_regularization=0.05,
                                c_c=20.0, xyz=casing_xyz(16, wobble=1e-3)),
    # slow spin: slip velocities ~ v_reg, so the regularized friction direction is not
    # saturated and its derivative is exercised
    "slow_spin_regularized_friction": dict(interpolation="fourier", torsion=True, mu=0.3,
                                           slip_regularization=0.05, om=(0.0, 0.3)),
}


@pytest.mark.parametrize("case", list(SMOOTH))
def test_jacobian_vs_finite_differences_smooth(case):
    params = dict(SMOOTH[case])
    om = params.pop("om", (50.0, 120.0))
    el, _ = make(**params)
    nt = 1100
    u, v, ph = state(el, nt, om=om)
    # a quarter of the states: the most penetrating blade moved to within 1e-6 c of contact
    # by a radial shift of the disc along its contact normal
    idx = np.arange(0, nt, 4)
    for _ in range(3):   # the normal moves a little with the shift: iterate
        k = el.kinematics(u[:, idx], v[:, idx], sub(ph, idx))
        b = k["delta"].argmax(axis=0)
        cols = np.arange(idx.size)
        target = RNG.uniform(-1e-6, 1e-6, idx.size) * el.clearance() if _ == 0 else target
        d = k["delta"][b, cols] - target
        th = k["theta"][b, cols]
        u[0, idx] -= d * np.cos(th)
        u[1, idx] -= d * np.sin(th)
    k = el.kinematics(u[:, idx], v[:, idx], sub(ph, idx))
    assert np.all(np.abs(k["delta"][b, cols] - target) <= 1e-7 * el.clearance())
    kin = el.kinematics(u, v, ph)
    assert (kin["delta"].max(axis=0) > 10 * el.law.eps).mean() > 0.3
    f, Ju, Jv = el.evaluate(u, v, ph)
    hu = 2e-3 * el.law.eps
    # the safeguard f = max(f_raw, 0) of a damped separation (δ̇ < 0) is the one C⁰ set of the
    # smooth law: samples where a blade's f_raw is within reach of 0 are left out (few)
    ok = away_from_safeguard(el.law, kin, hu, 1e-4)
    assert ok[idx].mean() > 0.9 and ok.sum() >= 1000
    Ju_fd = fd_jac(lambda x: el.force(x, v, ph), u, hu)
    Jv_fd = fd_jac(lambda x: el.force(u, x, ph), v, 1e-4)
    eu, ev = rel_err(Ju, Ju_fd)[ok], rel_err(Jv, Jv_fd)[ok]
    assert eu.max() < 1e-6, eu.max()
    assert ev.max() < 1e-6, ev.max()
    if case.startswith("slow_spin"):   # the friction direction's slope is really there
        kin = el.kinematics(u, v, ph)
        assert (np.abs(kin["slip"][kin["f_n"] > 0]) < 2 * 0.05).mean() > 0.2
        assert np.abs(Jv).max() > 0


def test_jacobian_linear_law_linear_shape_functions_away_from_kinks():
    el, _ = make(interpolation="linear", law="linear", k_c=1e6, mu=0.3, c_c=20.0, c_t=10.0,
                 torsion=True)
    nt = 1300
    u, v, ph = state(el, nt)
    h = 1e-9
    k = el.kinematics(u, v, ph)
    raw = el.law.raw(k["delta"], k["delta_dot"])[0]
    # casing node angles: the linear shape functions have kinks there
    a = el.geo.angles
    dist = np.abs(np.angle(np.exp(1j * (k["theta"][..., None] - a)))).min(axis=-1)
    contact = k["delta"] > 0
    ok = (np.abs(k["delta"]).min(axis=0) > 1e-6) & (np.abs(k["slip"]).min(axis=0) > 1e-3) \
        & (np.where(contact, np.abs(raw), np.inf).min(axis=0) > 1e-2) \
        & (np.where(contact, dist, np.inf).min(axis=0) > 1e-6)
    assert ok.sum() >= 1000 and (k["delta"].max(axis=0) > 0).mean() > 0.5
    f, Ju, Jv = el.evaluate(u, v, ph)
    Ju_fd = fd_jac(lambda x: el.force(x, v, ph), u, h)
    Jv_fd = fd_jac(lambda x: el.force(u, x, ph), v, 1e-6)
    assert rel_err(Ju, Ju_fd)[ok].max() < 1e-6
    assert rel_err(Jv, Jv_fd)[ok].max() < 1e-6


@pytest.mark.parametrize("case", ["linear", "fourier", "fourier_snap", "rigid_torsion",
                                  "no_casing_friction"])
def test_vectorized_equals_reference_loop(case):
    params = {"linear": dict(interpolation="linear", mu=0.3, c_c=30.0, c_t=10.0),
              "fourier": SMOOTH["fourier"],
              "fourier_snap": dict(interpolation="fourier", points=256, mu=0.3, c_c=10.0),
              "rigid_torsion": SMOOTH["rigid_torsion"],
              "no_casing_friction": dict(interpolation="linear", torsion=True, mu=0.3,
                                         friction_on_casing=False, c_t=5.0)}[case]
    el, _ = make(**params)
    u, v, ph = state(el, 9)
    f = el.force(u, v, ph)
    sc = np.abs(f).max()
    assert sc > 1.0
    assert_allclose(el.force_reference(u, v, ph), f, rtol=0, atol=1e-11 * sc)
    # batch of one = column of the batch; blocks of samples change nothing
    el2 = BladeCasingContact({**el.params, "block": 2}, name="b2", spool="rotor")
    el2.bind(casing_xyz(16))
    for a, b in zip(el.evaluate(u, v, ph), el2.evaluate(u, v, ph)):
        assert_allclose(a, b, rtol=0, atol=1e-11 * np.abs(a).max())
    f3, J3, _ = el.evaluate(u[:, 3], v[:, 3], sub(ph, slice(3, 4)))
    assert_allclose(np.squeeze(f3), f[:, 3], rtol=0, atol=1e-11 * sc)


# ------------------------------------------------------------------------ closed forms

def _whirl(el, nt, r, omega_w, Om, phase_w=0.3):
    """Disc centre on a circular orbit r e^{i(ω t + φ_w)} over one spin revolution."""
    t = np.linspace(0.0, 2 * np.pi / Om, nt, endpoint=False)
    z = r * np.exp(1j * (omega_w * t + phase_w))
    zd = 1j * omega_w * z
    n = len(el.dofs())
    u = np.zeros((n, nt))
    v = np.zeros((n, nt))
    u[0], u[1], v[0], v[1] = z.real, z.imag, zd.real, zd.imag
    ph = SpoolState({"rotor": Om * t}, {"rotor": np.full(nt, Om)})
    return t, z, zd, u, v, ph


@pytest.mark.parametrize("rigid", [True, False])
@pytest.mark.parametrize("sync", [True, False])
def test_whirling_disc_one_blade_closed_form(rigid, sync):
    """One blade (length ρ, angle β) on a disc whirling at r e^{iωt} in a rigid casing:
    tip p = r e^{iωt} + ρ e^{i(Ωt+β)}, δ = |p| − R, δ̇ = Re(ṗ p̄)/|p|, v_s = Im(ṗ p̄)/|p|;
    f_n = k δ + c δ̇ (clipped at 0), force on the disc −f_n p/|p| − μ f_n sign(v_s) i p/|p|."""
    k, c, mu, beta, rho = 1e6, 30.0, 0.2, 0.4, 0.1995
    Om = 100.0
    omega_w = Om if sync else -37.0          # synchronous, or a backward whirl
    r = 8e-4
    el, _ = make(rigid=rigid, blades=1, blade_angles=[beta], blade_length=rho, law="linear",
                 k_c=k, c_c=c, mu=mu, interpolation="linear")
    t, z, zd, u, v, ph = _whirl(el, 720, r, omega_w, Om)
    p = z + rho * np.exp(1j * (Om * t + beta))
    pd = zd + 1j * Om * rho * np.exp(1j * (Om * t + beta))
    d = np.abs(p)
    n = p / d
    delta = d - RC
    ddot = (pd * np.conj(n)).real
    vs = (pd * np.conj(1j * n)).real
    fn = np.where(delta > 0, np.maximum(k * delta + c * ddot, 0.0), 0.0)
    F = -fn * n - mu * fn * np.sign(vs) * 1j * n
    f = el.force(u, v, ph)
    kin = el.kinematics(u, v, ph)
    assert_allclose(kin["delta"][0], delta, rtol=0, atol=1e-15)
    assert_allclose(kin["delta_dot"][0], ddot, rtol=0, atol=1e-12)
    assert_allclose(f[0], F.real, rtol=0, atol=1e-9 * np.abs(F).max())
    assert_allclose(f[1], F.imag, rtol=0, atol=1e-9 * np.abs(F).max())
    assert np.all(fn > 0) if sync else (0 < (fn > 0).mean() < 1)
    if sync:   # constant penetration: δ = |r e^{iφw} + ρ e^{iβ}| − R, δ̇ = 0
        assert_allclose(delta, abs(r * np.exp(0.3j) + rho * np.exp(1j * beta)) - RC,
                        rtol=1e-10)
        assert_allclose(ddot, 0.0, atol=1e-12)
    if not rigid:   # the (grounded) casing ring takes the reaction
        fc = f[2:].reshape(-1, 2, f.shape[1]).sum(axis=0)
        assert_allclose(fc[0], -F.real, rtol=0, atol=1e-9 * np.abs(F).max())
        assert_allclose(fc[1], -F.imag, rtol=0, atol=1e-9 * np.abs(F).max())


def test_missing_blade_once_per_rev_gap():
    """A statically offset disc (e along +y) with 8 blades, blade 3 missing: each blade rubs
    once per revolution as it passes +y (ψ ≈ 0), so over a revolution the contact events come
    every 2π/8 except one gap of 2·2π/8 where blade 3 would have been (φ = −β_3)."""
    B, miss = 8, 3
    el, _ = make(rigid=True, blades=B, missing=[miss], blade_length=0.1995, law="linear",
                 k_c=1e6, mu=0.0)
    nt = 4096
    phi = 2 * np.pi * np.arange(nt) / nt
    u = np.zeros((2, nt))
    u[0] = 5.2e-4                    # a tip passing +y penetrates 20 µm (|ψ| < 0.28 rad)
    kin = el.kinematics(u, np.zeros_like(u), SpoolState({"rotor": phi}, {"rotor": np.ones(nt)}))
    assert list(kin["blade"]) == [b for b in range(B) if b != miss]
    on = kin["f_n"] > 0                                # (7, nt)
    # each present blade: exactly one contact interval per revolution, centred at φ = −β_b
    centres = []
    for row, b in zip(on, kin["blade"]):
        runs = np.flatnonzero(np.diff(np.r_[row[-1], row].astype(int)) == 1)
        assert len(runs) == 1
        centres.append(np.angle(np.exp(1j * phi[row]).mean()))
        assert_allclose(np.angle(np.exp(1j * (centres[-1] + 2 * np.pi * b / B))), 0.0,
                        atol=2 * np.pi / nt)
    events = np.sort(np.mod(centres, 2 * np.pi))
    gaps = np.diff(np.r_[events, events[0] + 2 * np.pi])
    assert_allclose(np.sort(gaps)[:-1], 2 * np.pi / B, atol=2 * 2 * np.pi / nt)
    assert_allclose(gaps.max(), 2 * 2 * np.pi / B, atol=2 * 2 * np.pi / nt)
    # the gap is centred where blade 3 would have rubbed
    i = gaps.argmax()
    mid = events[i] + gaps[i] / 2
    assert_allclose(np.angle(np.exp(1j * (mid + 2 * np.pi * miss / B))), 0.0, atol=1e-2)
    # the summed contact force sees it too: 7 pulses per revolution, one missing
    total = np.abs(el.force(u, np.zeros_like(u), SpoolState({"rotor": phi},
                                                            {"rotor": np.ones(nt)}))[0])
    rising = np.diff(np.r_[total[-1] > 0, total > 0].astype(int)) == 1
    assert rising.sum() == B - 1


# ------------------------------------------------------------------------ conservation

@pytest.mark.parametrize("interp", ["linear", "fourier"])
def test_action_reaction_and_two_node_distribution(interp):
    el, _ = make(interpolation=interp, mu=0.3, c_c=20.0, torsion=True)
    u, v, ph = state(el, 40)
    f = el.force(u, v, ph)
    sc = np.abs(f).max()
    assert sc > 1.0
    # zero resultant: what pushes the blades pushes the casing back
    assert_allclose(f[0] + f[3::2].sum(axis=0), 0.0, atol=1e-12 * sc)
    assert_allclose(f[1] + f[4::2].sum(axis=0), 0.0, atol=1e-12 * sc)
    if interp != "linear":
        return
    # one blade: the casing loads are the rigid-translation share −C_j X (the same on every
    # node of a uniform casing) plus the tip load on the two nodes bracketing the contact
    # angle θ, by linear shape functions: radial f_n N_j, tangential −F_t N_j
    el1, _ = make(interpolation="linear", blades=1, mu=0.3)
    u, v, ph = state(el1, 300)
    f = el1.force(u, v, ph)
    kin = el1.kinematics(u, v, ph)
    a = np.mod(el1.geo.angles, 2 * np.pi)
    nc = len(a)
    checked = 0
    for j in range(f.shape[1]):
        fn, ft = kin["f_n"][0, j], kin["f_t"][0, j]
        if fn <= 1.0:
            continue
        th = np.mod(kin["theta"][0, j], 2 * np.pi)
        j1 = int(np.searchsorted(a, th)) % nc        # a is increasing (nodes CCW from 0.03)
        j0 = (j1 - 1) % nc
        width = np.mod(a[j1] - a[j0], 2 * np.pi)
        xi = np.mod(th - a[j0], 2 * np.pi) / width
        fc = f[2:, j].reshape(nc, 2)
        off = [i for i in range(nc) if i not in (j0, j1)]
        common = fc[off].mean(axis=0)
        assert_allclose(fc[off], np.broadcast_to(common, (len(off), 2)), rtol=0,
                        atol=1e-12 * fn)
        for node, N in ((j0, 1 - xi), (j1, xi)):
            extra = fc[node] - common
            er = np.array([np.cos(a[node]), np.sin(a[node])])
            et = np.array([-er[1], er[0]])
            assert_allclose([extra @ er, extra @ et], [fn * N, -ft * N], rtol=0,
                            atol=1e-10 * fn)
        checked += 1
    assert checked >= 20


def test_frictionless_virtual_work_and_closed_path():
    """f·du = −dV/dε with V = Σ_b k δ₊²/2 (linear law), and zero work on a closed path."""
    # a smooth law resolved by the quadrature (ε = 50 µm against 300 µm amplitudes)
    el, _ = make(interpolation="fourier", law="smooth_linear", epsilon=5e-5, mu=0.0, c_c=0.0,
                 torsion=True)
    n = len(el.dofs())
    phi = np.array([0.9])
    ph = SpoolState({"rotor": phi}, {"rotor": np.array([70.0])})
    u0 = RNG.normal(size=n) * 3e-4
    u0[2] *= 1e-3
    A, B = RNG.normal(size=n) * 3e-4, RNG.normal(size=n) * 3e-4
    A[2] *= 1e-3
    B[2] *= 1e-3
    m = 4096
    s = 2 * np.pi * np.arange(m) / m
    path = u0[:, None] + A[:, None] * np.cos(s) + B[:, None] * np.sin(s)
    dpath = -A[:, None] * np.sin(s) + B[:, None] * np.cos(s)
    phm = SpoolState({"rotor": np.full(m, 0.9)}, {"rotor": np.full(m, 70.0)})
    f = el.force(path, np.zeros_like(path), phm)
    W = (f * dpath).sum() * 2 * np.pi / m
    scale = (np.abs(f) * np.abs(dpath)).sum() * 2 * np.pi / m
    assert scale > 0 and abs(W) < 1e-10 * scale
    _, Ju, _ = el.evaluate(u0, np.zeros(n), ph)
    assert_allclose(Ju, Ju.T, rtol=0, atol=1e-11 * np.abs(Ju).max())
    # virtual work against the potential (linear law: V = k δ₊²/2 per blade)
    el2, _ = make(interpolation="linear", law="linear", k_c=1e6, mu=0.0, torsion=True)
    rng = np.random.default_rng(4)      # own generator: independent of the test order
    u0 = rng.normal(size=n) * 3e-4
    u0[2] *= 1e-3
    du = rng.normal(size=n) * 1e-4
    du[2] *= 1e-3

    def V(x):
        d = el2.kinematics(x, np.zeros(n), ph)["delta"]
        return 0.5 * 1e6 * (np.maximum(d, 0.0) ** 2).sum()
    u1 = u0.copy()
    u1[0] += 1.1e-3 * np.cos(0.9)       # push towards blade 0 (at ψ = 0.9): in contact
    u1[1] += 1.1e-3 * np.sin(0.9)
    h = 1e-5   # V is piecewise quadratic in δ: the step is limited by round-off of δ (~|a| ε)
    dV = (V(u1 + h * du) - V(u1 - h * du)) / (2 * h)
    fw = el2.force(u1, np.zeros(n), ph) @ du
    assert abs(V(u1)) > 0
    assert_allclose(fw, -dV, rtol=1e-6)


def test_friction_dissipates():
    for params in (dict(interpolation="linear", mu=0.3, c_t=10.0),
                   dict(rigid=True, mu=0.3, torsion=True), SMOOTH["fourier"]):
        el, _ = make(**params)
        u, v, ph = state(el, 300)
        k = el.kinematics(u, v, ph)
        assert np.any(k["f_t"] != 0)
        assert np.all(k["f_t"] * k["slip"] <= 0.0)
    # no spin: the friction power on the DOFs is the blades' slip power, never positive
    el, xyz = make(interpolation="linear", law="linear", k_c=1e6, mu=0.3, c_t=10.0,
                   torsion=True)
    el0 = BladeCasingContact({**el.params, "mu": 0.0, "c_t": 0.0}, name="nofr", spool="rotor")
    el0.bind(xyz)
    u, v, ph = state(el, 300, om=(0.0, 0.0))
    P = ((el.force(u, v, ph) - el0.force(u, v, ph)) * v).sum(axis=0)
    k = el.kinematics(u, v, ph)
    assert_allclose(P, (k["f_t"] * k["slip"]).sum(axis=0), rtol=1e-9,
                    atol=1e-12 * np.abs(P).max())
    assert np.all(P <= 1e-12 * np.abs(P).max()) and P.min() < 0


def _rot(chi):
    c, s = np.cos(chi), np.sin(chi)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("params", [dict(interpolation="linear", mu=0.3, c_c=20.0),
                                    dict(interpolation="fourier", mu=0.3, torsion=True,
                                         slip_regularization=0.05, c_t=5.0),
                                    dict(rigid=True, mu=0.2)])
def test_objectivity_rigid_rotation_and_translation(params):
    el, xyz = make(**params)
    u, v, ph = state(el, 6)
    f, Ju, Jv = el.evaluate(u, v, ph)
    chi = 1.13
    Rm = _rot(chi)
    xyz2 = {i: (p[0], *(Rm @ np.array(p[1:]))) for i, p in xyz.items()}
    ang = el.params.get("blade_angles")
    ang = np.asarray(ang if ang is not None else 2 * np.pi * np.arange(5) / 5) + chi
    el2 = BladeCasingContact({**el.params, "blade_angles": list(ang)}, name="rot",
                             spool="rotor")
    assert el2.bind(xyz2) == []
    nd = 3 if el.torsion else 2
    blocks = [Rm] + ([np.eye(1)] if el.torsion else []) + [Rm] * el.nc
    T = np.zeros((len(el.dofs()),) * 2)
    i = 0
    for Bk in blocks:
        T[i:i + len(Bk), i:i + len(Bk)] = Bk
        i += len(Bk)
    f2, Ju2, Jv2 = el2.evaluate(T @ u, T @ v, ph)
    sc = np.abs(f).max()
    assert sc > 1.0
    assert_allclose(f2, T @ f, rtol=0, atol=1e-10 * sc)
    assert_allclose(Ju2, np.einsum("ij,jkt,lk->ilt", T, Ju, T), rtol=0,
                    atol=1e-10 * np.abs(Ju).max())
    assert_allclose(Jv2, np.einsum("ij,jkt,lk->ilt", T, Jv, T), rtol=0,
                    atol=1e-10 * np.abs(Jv).max())
    if el.rigid:
        return
    # a rigid translation (and common velocity) of disc and casing changes nothing
    d = np.zeros_like(u)
    d[0], d[1] = 4e-4, -3e-4
    d[nd::2], d[nd + 1::2] = 4e-4, -3e-4
    assert_allclose(el.force(u + d, v + 50 * d, ph), f, rtol=0, atol=1e-10 * sc)


def test_blade_flexibility_in_series():
    el, _ = make(rigid=True, blades=1, law="linear", k_c=1e6, k_blade=3e6, mu=0.0)
    u = np.array([[6e-4], [0.0]])
    ph = SpoolState({"rotor": [0.0]}, {"rotor": [0.0]})
    delta = el.kinematics(u, 0 * u, ph)["delta"][0, 0]
    f = el.force(u, 0 * u, ph)
    assert delta > 0
    assert_allclose(-f[0, 0], 1.0 / (1 / 1e6 + 1 / 3e6) * delta, rtol=1e-13)


def test_cross_checks_and_errors():
    base = dict(disc_node=1, blades=4, blade_length=0.1, casing_radius=0.2, k_c=1.0)
    assert BladeCasingContact.cross_check(base) == []
    bad = [dict(blade_angles=[0.0, 1.0]), dict(missing=[4]), dict(missing=[0, 1, 2, 3]),
           dict(casing=[2, 3, 4]), dict(blade_length=None), dict(interpolation="fourier"),
           dict(points=64), dict(k_blade=1.0, law="hunt_crossley"),
           dict(blade_lengths=[0.1] * 4), dict(missing=[1.5])]
    for b in bad:
        p = {**base, **b}
        p = {k: v for k, v in p.items() if v is not None}
        assert BladeCasingContact.cross_check(p), b
    el = BladeCasingContact(base)
    with pytest.raises(RuntimeError, match="coordinates"):
        el.force(np.zeros(2), np.zeros(2), {})
    el.bind({1: (0.0, 0.0, 0.0)})
    elf = BladeCasingContact({**base, "mu": 0.1}, spool="rotor")
    elf.bind({1: (0.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match="SpoolState"):
        elf.force(np.zeros(2), np.zeros(2), {"rotor": np.zeros(1)})


def test_bladed_disc_casing_model_loads():
    from windmill_fe import io
    from windmill_fe import assemble
    from windmill_fe.problem.nonlinear import NonlinearProblem
    m = io.load_model("bladed_disc_casing")
    (el,) = [e for e in m.elements if getattr(e, "type_name", "") == "blade_casing_contact"]
    assert el._bound and el.nc == 32 and len(el.rho) == 23 and 7 not in el.blade_index
    assert_allclose(el.clearance(), 0.5e-3, rtol=1e-6)
    pb = NonlinearProblem(assemble(m))
    assert pb.n_nl == 2 + 64
    # push the disc by 0.8 mm towards +y and turn through a revolution: 23 rubs, one gap
    q = np.zeros((pb.n, 360))
    q[pb.system.dof_map.index(6, "uy")] = 0.8e-3
    phi = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    f = pb.force(q, np.zeros_like(q), phi, speed=150.0)
    fy = f[pb.system.dof_map.index(6, "uy")]
    assert np.all(fy <= 0) and np.any(fy < 0)


def test_clearance_hook_is_the_gap_solvers_and_plots_read():
    """bladed_disc_casing (32 casing nodes on a circle about the disc axis, equal tips at
    hub + length = 0.25 m): the element's clearance() is the casing radius minus the tip
    radius, and it is what the HBM length scale, the branch gap and the plots' clearance line
    read (one rule: windmill_fe.element.problem_clearance)."""
    import windmill_fe as wf
    from windmill_fe.element import problem_clearance
    from windmill_fe.problem.nonlinear import NonlinearProblem
    from windmill_fe.solvers.hbm import HarmonicBalance
    from windmill_fe.viz.plots_base import _contact_gap
    model = wf.load_model("bladed_disc_casing")
    problem = NonlinearProblem.from_model(model, speed=100.0)
    (el,) = problem.elements
    cas = np.array([model.nodes[int(n)].xyz for n in el.params["casing"]])
    disc = np.array(model.nodes[int(el.params["disc_node"])].xyz)
    R_c = np.mean(np.hypot(cas[:, 1] - disc[1], cas[:, 2] - disc[2]))
    tips = float(el.params["hub_radius"]) + float(el.params["blade_length"])
    assert el.clearance() == pytest.approx(R_c - tips, rel=1e-9)   # round-off of R_c − tips
    assert problem_clearance(problem.elements) == el.clearance() > 0
    hb = HarmonicBalance(problem, 1)
    assert hb.length_scale == el.clearance()
    assert hb.clearance() == el.clearance() == _contact_gap(problem)
