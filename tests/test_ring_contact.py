"""ring_contact: forces against the seed's formulas, analytic Jacobians against finite
differences, and the physics checks of issue 3 (work, dissipation, objectivity, safeguard,
backward-whirl sign conventions of seed 2.25–2.32 / Table 2.1)."""
import numpy as np
import pytest
from scipy.optimize import fsolve

from windmill_fe import registry
from windmill_fe.problem.nonlinear import SpoolState, phase_slice
from windmill_fe_elements.ring_contact import RingContact

RNG = np.random.default_rng(31415)
RATIOS = {"rotor": 1.0, "casing": -0.7}

LAW_PARAMS = {"linear": dict(k_c=20.0, c_c=0.3),
              "hunt_crossley": dict(k_c=20.0, c_c=0.05),
              "smooth_linear": dict(k_c=20.0, c_c=0.3, epsilon=2e-3)}

CONFIGS = {
    # bearing clearance to ground, spin-sign friction (seed simplification), seed δ̇_t damping
    "grounded": dict(mu=0.2, c_t=0.1, rotor_offset=0.3, rotor_offset_phase=0.4,
                     stator_offset=0.15, stator_offset_phase=-1.0),
    # rotor vs suspended stator, slip-velocity friction (regularized), friction ignored on the
    # stator (2.20), whirl-velocity tangential damping
    "stator": dict(stator_node=2, mu=0.3, c_t=0.2, friction_on_stator=False,
                   tangential_velocity="whirl", rotor_radius=5.0, slip_regularization=0.5,
                   rotor_offset=0.2, stator_offset=0.1, stator_offset_phase=2.0),
    # inter-shaft contact: both rings spin, Coulomb sign of the surface slip velocity
    "intershaft": dict(stator_node=2, stator_spool="casing", mu=0.1, c_t=0.05,
                       rotor_radius=3.0, rotor_offset=0.25, stator_offset=0.2),
}


def make(law="linear", config="stator", **over):
    p = dict(rotor_node=1, clearance=2.0, law=law, **LAW_PARAMS[law], **CONFIGS[config])
    p.update(over)
    return RingContact({k: v for k, v in p.items() if v is not None}, name="rub", spool="rotor")


def states(el, n=3000, near=1e-6, smooth=True, box=0.5):
    """Random states around the clearance; a third of them within ``near`` of first contact
    (on both sides for smooth laws, inside for the non-smooth ones)."""
    phi = RNG.uniform(0, 2 * np.pi, n)
    omega = RNG.uniform(0.3, 2.0, n) * RNG.choice([1.0, 1.0, 1.0, -1.0], n)
    ph = SpoolState.make(phi, omega, RATIOS)
    delta = RNG.uniform(-box, box, n)
    m = n // 3
    delta[:m] = RNG.uniform(-near, near, m) if smooth else RNG.uniform(near / 10, near, m)
    psi = RNG.uniform(0, 2 * np.pi, n)
    a = (el.h + delta) * np.exp(1j * psi)
    rs = (RNG.normal(size=n) + 1j * RNG.normal(size=n)) * (0 if el.grounded else 1.0)
    er = el.er * np.exp(1j * ph.angle("rotor"))
    ss = el.params.get("stator_spool")
    es = el.es * np.exp(1j * (ph.angle(ss) if ss else 0.0))
    rr = a + rs + es - er
    u = np.stack([rr.real, rr.imag] + ([] if el.grounded else [rs.real, rs.imag]))
    v = RNG.normal(size=u.shape)
    return u, v, ph


def fd4_jacobian(el, u, v, ph, h):
    """4th-order central differences of the force, per-state steps h (n_t,)."""
    nl, nt = u.shape
    Ju = np.zeros((nl, nl, nt)); Jv = np.zeros((nl, nl, nt))
    for J, which in ((Ju, 0), (Jv, 1)):
        for j in range(nl):
            e = np.zeros((nl, nt)); e[j] = h
            def f(s):
                uu, vv = (u + s * e, v) if which == 0 else (u, v + s * e)
                return el.force(uu, vv, ph)
            J[:, j] = (f(-2) - 8 * f(-1) + 8 * f(1) - f(2)) / (12 * h)
    return Ju, Jv


def stencil_is_smooth(el, u, v, ph, h):
    """True where no kink of the non-smooth pieces lies inside the FD stencil: the sign of δ
    (linear law), of the law before the safeguard, and of the slip velocity (Coulomb sign)."""
    base = el.kinematics(u, v, ph)
    ok = np.ones(u.shape[1], bool)
    nl = u.shape[0]
    for which in (0, 1):
        for j in range(nl):
            for s in (-2, 2):
                e = np.zeros_like(u); e[j] = s * h
                k = el.kinematics(u + e, v, ph) if which == 0 else el.kinematics(u, v + e, ph)
                if not el.law.smooth:
                    ok &= np.sign(k["delta"]) == np.sign(base["delta"])
                if el.law.c:
                    ok &= np.sign(k["f_raw"]) == np.sign(base["f_raw"])
                if base["slip"] is not None and not el.v_reg:
                    ok &= np.sign(k["slip"]) == np.sign(base["slip"])
    return ok


def rel_error(J, Jfd):
    per = np.abs(J - Jfd).max(axis=(0, 1))
    scale = np.maximum(np.abs(J).max(axis=(0, 1)), 1e-9 * np.abs(J).max())
    return per / scale


# ------------------------------------------------------------------------------- basics

def test_registered_with_schema():
    cls = registry.get("ring_contact")
    assert cls is RingContact and cls.nonlinear
    for key in ("rotor_node", "stator_node", "clearance", "law", "k_c", "c_c", "c_t", "mu",
                "friction_on_stator", "rotor_radius", "rotor_offset", "rotor_offset_phase",
                "stator_offset", "stator_offset_phase", "safeguard", "epsilon"):
        assert key in cls.fields and cls.fields[key].doc
    assert cls.fields["clearance"].unit == "length" and cls.fields["rotor_offset_phase"].unit == \
        "angle"
    assert cls.cross_check(dict(rotor_node=1, stator_node=1))
    assert cls.cross_check(dict(rotor_node=1, law="linear", epsilon=1e-3))
    assert cls.cross_check(dict(rotor_node=1, slip_regularization=0.1))
    el = make("linear", "grounded")
    assert el.dofs() == ((1, "uy"), (1, "uz")) and make().dofs()[2:] == ((2, "uy"), (2, "uz"))


def test_needs_speeds_from_a_spool_state():
    el = make("linear", "grounded")
    u = np.array([[2.5], [0.0]]); v = np.zeros((2, 1))
    with pytest.raises(ValueError, match="SpoolState"):
        el.force(u, v, {"rotor": np.zeros(1)})
    frictionless = make("linear", "grounded", mu=0.0, rotor_offset=0.0, stator_offset=0.0)
    np.testing.assert_allclose(frictionless.force(u, v, {"rotor": np.zeros(1)})[:, 0],
                               [-20 * 0.5 * np.cos(0), 0.0], atol=1e-14)


@pytest.mark.parametrize("config", sorted(CONFIGS))
@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
def test_force_matches_seed_formulas(law, config):
    """Vectorized force = a per-sample complex-arithmetic transcription of 2.5–2.10, 4.4–4.6."""
    el = make(law, config)
    u, v, ph = states(el, 600)
    f = el.force(u, v, ph)
    np.testing.assert_allclose(f, el.force_reference(u, v, ph), rtol=1e-12,
                               atol=1e-12 * np.abs(f).max())
    # one sample as 1-D arrays
    f1 = el.force(u[:, 0], v[:, 0], SpoolState.make(ph.reference_phase[0],
                                                   ph.reference_speed[0], RATIOS))
    np.testing.assert_allclose(f1, f[:, 0], rtol=1e-14, atol=1e-14)


def test_seed_eq_2_10_complex_form():
    """Concentric-free grounded ring, Ω > 0: force on the stator = (1 + iμ) k_c δ e^{iψ}."""
    el = make("linear", "stator", mu=0.1, c_c=0.0, c_t=0.0, rotor_radius=None,
              slip_regularization=0.0, friction_on_stator=True, rotor_offset=0.0,
              stator_offset=0.0)
    psi = RNG.uniform(0, 2 * np.pi, 50)
    rs = RNG.normal(size=50) + 1j * RNG.normal(size=50)
    rr = rs + 2.3 * np.exp(1j * psi)
    u = np.stack([rr.real, rr.imag, rs.real, rs.imag])
    f = el.force(u, RNG.normal(size=u.shape), SpoolState.make(0.0, 1.0, RATIOS))
    fc = (1 + 0.1j) * 20.0 * 0.3 * np.exp(1j * psi)
    np.testing.assert_allclose(f[2] + 1j * f[3], fc, rtol=1e-12)
    np.testing.assert_allclose(f[0] + 1j * f[1], -fc, rtol=1e-12)


# ------------------------------------------------------------------------------- Jacobians

@pytest.mark.parametrize("config", sorted(CONFIGS))
@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
def test_jacobian_vs_finite_differences(law, config):
    el = make(law, config)
    smooth = el.law.name == "smooth_linear"
    u, v, ph = states(el, 3000, smooth=smooth)
    f, Ju, Jv = el.evaluate(u, v, ph)
    k = el.kinematics(u, v, ph)
    h = np.full(u.shape[1], 1e-5)
    if smooth:
        h = np.minimum(h, 1e-3 * el.law.eps)
    else:
        h = np.minimum(h, 0.03 * np.abs(k["delta"]))
    if k["slip"] is not None and not el.v_reg:
        h = np.minimum(h, 0.03 * np.abs(k["slip"]) / (1 + np.abs(k["delta_dot"])))
    if el.law.c:  # distance to the safeguard switch f_raw = 0 along u and along v
        _, rd, rv = el.law.raw(k["delta"], k["delta_dot"])
        grad = np.abs(rd) + np.abs(rv) * (1 + np.abs(k["psi_dot"]))
        h = np.minimum(h, 0.03 * np.abs(k["f_raw"]) / np.maximum(grad, 1e-300))
    h = np.maximum(h, 1e-13)
    ok = stencil_is_smooth(el, u, v, ph, h)
    assert ok.mean() > 0.97
    near = np.abs(k["delta"]) <= 1e-6
    assert np.sum(ok & near) >= 900  # states within 1e-6 of first contact are in the check
    assert np.sum(ok) >= 1000
    Jfu, Jfv = fd4_jacobian(el, u, v, ph, h)
    eu, ev = rel_error(Ju, Jfu)[ok], rel_error(Jv, Jfv)[ok]
    assert eu.max() < 1e-6 and ev.max() < 1e-6, (eu.max(), ev.max())


@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
def test_jacobian_is_symmetric_for_frictionless_elastic_contact(law):
    """No friction, no damping: the force derives from a potential, ∂f/∂u is symmetric."""
    el = make(law, "stator", mu=0.0, c_c=0.0, c_t=0.0)
    u, v, ph = states(el, 500)
    _, Ju, Jv = el.evaluate(u, v, ph)
    np.testing.assert_allclose(Ju, Ju.transpose(1, 0, 2), atol=1e-12 * np.abs(Ju).max())
    assert np.all(Jv == 0)


# ------------------------------------------------------------------------------- physics

@pytest.mark.parametrize("config", ["grounded", "stator"])
@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
def test_frictionless_elastic_contact_does_no_work_on_a_closed_path(law, config):
    el = make(law, config, mu=0.0, c_c=0.0, c_t=0.0)
    n = 20000
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ph = SpoolState.make(np.full(n, 0.7), 1.0, RATIOS)  # frozen time: offsets fixed
    # a closed loop of the ring-centre vector a(θ) crossing the clearance circle, plus (with a
    # stator) a closed loop of the stator node: u_r = a + r_s + ε_s − ε_r e^{iφ}
    c1, c2, c3 = RNG.uniform(0.3, 0.6, 3)
    rho = el.h + c1 * np.cos(th) + 0.2 * np.sin(2 * th) + 0.1
    drho = -c1 * np.sin(th) + 0.4 * np.cos(2 * th)
    psi = c2 * np.sin(th) + c3 * np.cos(3 * th)
    dpsi = c2 * np.cos(th) - 3 * c3 * np.sin(3 * th)
    a = rho * np.exp(1j * psi)
    da = (drho + 1j * rho * dpsi) * np.exp(1j * psi)
    rs = 0 if el.grounded else 0.8 * np.exp(1j * th) + 0.3 * np.sin(th)
    drs = 0 if el.grounded else 0.8j * np.exp(1j * th) + 0.3 * np.cos(th)
    rr = a + rs + el.es - el.er * np.exp(0.7j)
    drr = da + drs
    uth = np.stack([rr.real, rr.imag] + ([] if el.grounded else [rs.real, rs.imag]))
    du = np.stack([drr.real, drr.imag] + ([] if el.grounded else [drs.real, drs.imag]))
    f = el.force(uth, np.zeros_like(uth), ph)
    kin = el.kinematics(uth, np.zeros_like(uth), ph)
    assert 0.05 < np.mean(kin["delta"] > 0) < 0.95  # the loop enters and leaves contact
    p = np.sum(f * du, axis=0)
    W, scale = p.mean() * 2 * np.pi, np.abs(p).mean() * 2 * np.pi
    assert abs(W) < 1e-6 * scale
    # the check discriminates: friction (a non-conservative force field) does work
    fr = make(law, config, mu=0.3, c_c=0.0, c_t=0.0, slip_regularization=0.0,
              rotor_radius=None).force(uth, np.zeros_like(uth), ph)
    assert abs(np.sum(fr * du, axis=0).mean()) * 2 * np.pi > 1e-3 * scale


def _material_power(el, u, v, ph, f):
    """Power of the contact forces on the material contact points (lateral + spin)."""
    a, ad, wr, ws = el._centres(u, v, ph)
    a, ad = np.stack(a), np.stack(ad)
    ws = np.broadcast_to(ws, a[0].shape)   # the scalar 0.0 of a non-spinning stator
    n = a / np.hypot(a[0], a[1])
    t = np.stack([-n[1], n[0]])
    R = el.radius
    Vr = v[0:2] + (0 if el.er == 0 else 0)  # node velocity; offset/spin parts below
    er = el.er * np.exp(1j * ph.angle("rotor"))
    Vr = Vr + np.stack([(-wr * er.imag), (wr * er.real)]) + wr * R * t
    P = np.sum(f[0:2] * Vr, axis=0)
    if not el.grounded:
        ss = el.params.get("stator_spool")
        es = el.es * np.exp(1j * (ph.angle(ss) if ss else 0.0))
        Vs = v[2:4] + np.stack([(-ws * es.imag), (ws * es.real)]) + ws * (R + el.h) * t
        P = P + np.sum(f[2:4] * Vs, axis=0)
    ddot = np.sum(n * ad, axis=0)
    return P, n, t, ddot


@pytest.mark.parametrize("config", ["grounded", "intershaft", "stator"])
@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
def test_friction_and_contact_damping_never_produce_energy(law, config):
    """Friction power on the sliding surfaces (slip velocity incl. the spin, R_r given) is
    −μ f_n s(v_t) v_t ≤ 0; the normal and tangential contact damping never feed the lateral
    (whirl) motion: their power on the ring centres is ≤ 0. (The seed's tangential damping acts
    on the whirl velocity, 4.6, not on the slip: its torque on the spinning ring is the drive's.)"""
    over = dict(rotor_radius=4.0, friction_on_stator=True)
    u, v, ph = states(make(law, config), 4000)
    # damping, no friction: power on the ring centres minus the elastic (conservative) part
    el = make(law, config, **over, mu=0.0)
    f = el.force(u, v, ph)
    P_lat = _centre_power(el, u, v, ph, f)
    kin = el.kinematics(u, v, ph)
    nonconservative = P_lat + el.law.elastic(kin["delta"])[0] * kin["delta_dot"]
    scale = np.abs(P_lat).max()
    assert np.all(nonconservative <= 1e-12 * scale)
    assert np.mean(nonconservative < -1e-9 * scale) > 0.2
    # friction alone: −μ f_n s v_t on the material contact points, never positive
    el0 = make(law, config, **over, c_c=0.0, c_t=0.0)
    elf = make(law, config, **over, c_c=0.0, c_t=0.0, mu=0.0)
    Pf = _material_power(el0, u, v, ph, el0.force(u, v, ph))[0] - \
        _material_power(elf, u, v, ph, elf.force(u, v, ph))[0]
    kin = el0.kinematics(u, v, ph)
    s = np.tanh(kin["slip"] / el0.v_reg) if el0.v_reg else np.sign(kin["slip"])
    scale = np.abs(Pf).max()
    np.testing.assert_allclose(Pf, -el0.mu * kin["f_n"] * s * kin["slip"], rtol=1e-9,
                               atol=1e-12 * scale)
    assert np.all(Pf <= 1e-12 * scale) and np.mean(Pf < -1e-9 * scale) > 0.2


def _centre_power(el, u, v, ph, f):
    """Power of the element forces on the ring centres (node velocities + offset rotation)."""
    er = el.er * np.exp(1j * ph.angle("rotor"))
    wr = ph.spin("rotor")
    Vr = v[0:2] + np.stack([-wr * er.imag, wr * er.real])
    P = np.sum(f[0:2] * Vr, axis=0)
    if not el.grounded:
        ss = el.params.get("stator_spool")
        nt = u.shape[1]
        ws = ph.spin(ss) if ss else np.zeros(nt)
        es = el.es * np.exp(1j * (ph.angle(ss) if ss else np.zeros(nt)))
        P = P + np.sum(f[2:4] * (v[2:4] + np.stack([-ws * es.imag, ws * es.real])), axis=0)
    return P


def test_spin_sign_friction_opposes_the_spin():
    """Seed simplification (no rotor_radius): friction on the rotor acts against the rotor's
    spin relative to the stator, whatever the whirl."""
    el = make("linear", "intershaft", rotor_radius=None, c_c=0.0, c_t=0.0)
    u, v, ph = states(el, 2000, box=0.3)
    f = el.force(u, v, ph)
    kin = el.kinematics(u, v, ph)
    t = np.stack([-np.sin(kin["psi"]), np.cos(kin["psi"])])
    rel_spin = ph.spin("rotor") - ph.spin("casing")
    ft_rotor = np.sum(f[0:2] * t, axis=0)
    assert np.all(ft_rotor * rel_spin <= 1e-14)
    np.testing.assert_allclose(np.abs(ft_rotor), el.mu * kin["f_n"], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("law", sorted(LAW_PARAMS))
@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_safeguard_never_attracts(law, config):
    el = make(law, config, c_c=50.0 if law != "hunt_crossley" else 5.0)
    u, v, ph = states(el, 4000)
    v *= 20  # violent separation included
    f = el.force(u, v, ph)
    kin = el.kinematics(u, v, ph)
    n = np.stack([np.cos(kin["psi"]), np.sin(kin["psi"])])
    tol = 1e-14 * (1 + np.abs(f).max(axis=0))  # roundoff of the tangential part
    assert np.all(np.sum(f[0:2] * n, axis=0) <= tol)  # the rotor is pushed back, never pulled
    if not el.grounded:
        assert np.all(np.sum(f[2:4] * n, axis=0) >= -tol)
    assert np.any(kin["f_raw"] < 0) and np.all(kin["f_n"] >= 0)
    raw = make(law, config, c_c=el.law.c, safeguard=False)
    assert np.any(np.sum(raw.force(u, v, ph)[0:2] * n, axis=0) > 0)  # 2.2 as written attracts


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_objectivity_rotation_translation_and_mirror(config):
    """Rotating the whole configuration (displacements, velocities, ε_r, ε_s) by β rotates the
    forces (and the Jacobians) by β; a common translation changes nothing; mirroring z with the
    spin reversed mirrors the forces (friction follows the spin)."""
    el = make("smooth_linear", config)
    u, v, ph = states(el, 500)
    f, Ju, Jv = el.evaluate(u, v, ph)
    beta = 0.83
    c, s = np.cos(beta), np.sin(beta)
    R2 = np.array([[c, -s], [s, c]])
    nb = u.shape[0] // 2
    R = np.kron(np.eye(nb), R2)
    p = dict(el.params)
    p["rotor_offset_phase"] = p["rotor_offset_phase"] + beta
    p["stator_offset_phase"] = p["stator_offset_phase"] + beta
    rot = RingContact(p, spool="rotor")
    fr, Jur, Jvr = rot.evaluate(R @ u, R @ v, ph)
    np.testing.assert_allclose(fr, R @ f, atol=1e-11 * np.abs(f).max())
    np.testing.assert_allclose(Jur, np.einsum("ij,jkt,lk->ilt", R, Ju, R),
                               atol=1e-9 * np.abs(Ju).max())
    np.testing.assert_allclose(Jvr, np.einsum("ij,jkt,lk->ilt", R, Jv, R),
                               atol=1e-9 * np.abs(Jv).max())
    if not el.grounded:
        shift = np.tile(RNG.normal(size=(2, 1)) * 3, (2, 1))
        vshift = np.tile(RNG.normal(size=(2, 1)), (2, 1))
        np.testing.assert_allclose(el.force(u + shift, v + vshift, ph), f,
                                   atol=1e-11 * np.abs(f).max())
    # mirror z -> -z, spin and angles reversed
    M = np.kron(np.eye(nb), np.diag([1.0, -1.0]))
    p = dict(el.params)
    p["rotor_offset_phase"] = -p["rotor_offset_phase"]
    p["stator_offset_phase"] = -p["stator_offset_phase"]
    mir = RingContact(p, spool="rotor")
    phm = SpoolState.make(-ph.reference_phase, -ph.reference_speed, RATIOS)
    np.testing.assert_allclose(mir.force(M @ u, M @ v, phm), M @ f, atol=1e-11 * np.abs(f).max())


# ------------------------------------------------------------------------------- seed 2.25–2.32

def jeffcott_bw(gm, gk, mu=0.3, zr=0.01, zs=0.01, gc=20.0, h=2.0, spin=1.0, radius=None,
                guess=None):
    """Backward-whirl equilibrium (2.25–2.27) of the isotropic concentric 4-DOF system with the
    element as the contact force: r_r = A e^{iωt} (∠r̂_r = 0), r_s = r̂_s e^{iωt}."""
    wr = 1.0
    ws = np.sqrt(gk) * wr  # the seed's hybrid ω_s (2.14)
    el = RingContact(dict(rotor_node=1, stator_node=2, clearance=h, law="linear", k_c=gc * wr ** 2,
                          mu=mu, rotor_radius=radius), spool="rotor")
    ph = SpoolState.make(0.0, spin, {"rotor": 1.0})

    def contact(w, A, rs):
        u = np.array([A, 0.0, rs.real, rs.imag])
        vel = 1j * w * np.array([A, rs])
        v = np.array([vel[0].real, vel[0].imag, vel[1].real, vel[1].imag])
        f = el.force(u, v, ph)
        return f[0] + 1j * f[1], f[2] + 1j * f[3]

    def unpack(x):  # r̂_s from the contact geometry, so the trivial r = 0 is not a root
        w, A, delta, psi = x
        return w, A, A - (h + delta) * np.exp(1j * psi)

    def F(x):
        w, A, rs = unpack(x)
        fr, fs = contact(w, A, rs)
        R1 = (-w ** 2 + 2j * zr * wr * w + wr ** 2) * A - fr        # (2.26), −f̂_c = f on rotor
        R2 = (-gm * w ** 2 + 2j * zs * ws * w + ws ** 2) * rs - fs  # (2.27)
        return [R1.real, R1.imag, R2.real, R2.imag]

    wrs = np.sqrt((1 + gk) / (1 + gm))  # (2.17)
    rho = np.arctan(mu)
    # the joint (in-phase) backward-whirl mode: Newton from starts near ω_rs with the contact
    # angle of 2.30 (ψ = −ρ regular, π − ρ inverted), keeping the solution in contact with
    # rotor and stator in phase within 30° and both whirling at more than h (not the
    # rotor-only whirl at ω ≈ ω_r against a nearly still stator the system also has)
    A_est = 0.17 / max(zr, zs)  # amplitude from the friction/damping energy balance
    starts = [[-np.sign(spin) * wrs, A0, 0.5, np.sign(spin) * (psi0 - rho)]
              for A0 in (A_est, 0.5 * A_est, 2 * A_est, 0.25 * A_est) for psi0 in (0, np.pi)]
    x = None
    for x0 in ([guess] if guess is not None else []) + starts:
        xs, info, ier, msg = fsolve(F, x0, full_output=True, xtol=1e-13)
        if xs[1] < 0:  # the same state rotated by π (isotropy): normalise to ∠r̂_r = 0
            xs = np.array([xs[0], -xs[1], xs[2], xs[3] + np.pi])
        _, A_, rs_ = unpack(xs)
        if ier == 1 and xs[2] > 0 and abs(np.angle(rs_ / A_)) < np.radians(30) \
                and min(abs(A_), abs(rs_)) > h and np.abs(F(xs)).max() < 1e-10:
            x = xs
            break
    assert x is not None, "no joint backward-whirl equilibrium found"
    w, A, rs = unpack(x)
    fr, fs = contact(w, A, rs)
    return dict(w=w, rr=A + 0j, rs=rs, fs=fs, fr=fr, res=np.abs(F(x)).max(), x=x,
                psi=np.angle(A - rs), delta=abs(A - rs) - h, ws_nat=np.sqrt(gk / gm) * wr,
                wr=wr, zr=zr, zs=zs, ws=ws, gm=gm)


@pytest.mark.parametrize("radius", [None, 50.0])
def test_backward_whirl_regular_mode_rotor_leads(radius):
    """ω_r < |ω| < ω_s (ω_s² = k_s/m_s): regular mode |r̂_r| > |r̂_s|, the rotor leads the stator
    in backward whirl (seed 2.7.2, configuration B2 of Table 2.1)."""
    s = jeffcott_bw(1.0, 4.0, radius=radius)
    assert s["res"] < 1e-10 and s["delta"] > 0
    assert s["w"] < 0  # friction of a counter-clockwise rotor drives backward whirl
    assert s["wr"] < abs(s["w"]) < s["ws_nat"]
    assert abs(s["rr"]) > abs(s["rs"])
    lead = np.angle(s["rr"] / s["rs"])  # angle of the rotor ahead of the stator (ccw > 0)
    assert lead * np.sign(s["w"]) > 0  # ahead in the (clockwise) whirl direction: leads
    # contact force on the stator at ρ + ψ (2.10): friction leads the normal force by 90°
    rho = np.arctan(0.3)
    assert np.isclose(np.angle(s["fs"] * np.exp(-1j * s["psi"])), rho, atol=1e-12)
    assert np.isclose(s["fr"], -s["fs"])


@pytest.mark.parametrize("radius", [None, 50.0])
def test_backward_whirl_inverted_mode_stator_leads(radius):
    """ω_s < |ω| < ω_r: inverted mode |r̂_s| > |r̂_r|, the stator leads the rotor."""
    s = jeffcott_bw(1.0, 0.5, radius=radius)
    assert s["res"] < 1e-10 and s["delta"] > 0 and s["w"] < 0
    assert s["ws_nat"] < abs(s["w"]) < s["wr"]
    assert abs(s["rs"]) > abs(s["rr"])
    lead = np.angle(s["rs"] / s["rr"])
    assert lead * np.sign(s["w"]) > 0


@pytest.mark.parametrize("gm,gk", [(1.0, 4.0), (1.0, 0.5), (2.0, 0.5)])
def test_backward_whirl_contact_angles_2_30_2_32(gm, gk):
    """The contact force angle ρ + ψ is 0° (ω_r < |ω|, regular) or 180° (inverted) relative to
    ∠r̂_r = 0 (2.30), and φ (ω_s > |ω|) or φ + 180° relative to ∠r̂_s = φ (2.32), up to the small
    phase of the damping the seed sets to zero there; the friction feeds the whirl exactly the
    energy the damping takes. (A ζ → 0 limit does not exist with linear contact: below a
    critical damping the dry-whip amplitude grows without bound — seed Fig. 4.32 'U'.)"""
    guess, z_old = None, None
    for z in (1e-2, 5e-3):
        if guess is not None:  # continuation in ζ: the amplitude grows like 1/ζ²
            guess = np.array([guess[0], guess[1] * (z_old / z) ** 2, guess[2] * (z_old / z) ** 2,
                              guess[3]])
        s = jeffcott_bw(gm, gk, zr=z, zs=z, guess=guess)
        guess, z_old = s["x"], z
        w = abs(s["w"])
        ang = np.angle(s["fs"])  # = ρ + ψ
        assert np.isclose(ang, np.arctan(0.3) + s["psi"])
        regular = abs(s["rr"]) > abs(s["rs"])
        assert regular == (gk / gm > 1) == (w > s["wr"]) == (w < s["ws_nat"])
        target_r = 0.0 if w > s["wr"] else np.pi                       # (2.30)
        target_s = np.angle(s["rs"]) + (0.0 if w < s["ws_nat"] else np.pi)  # (2.32)
        damp_r = abs(np.arctan(2 * z * s["wr"] * w / (w ** 2 - s["wr"] ** 2)))
        damp_s = abs(np.arctan(2 * z * s["ws"] * w / (s["ws"] ** 2 - s["gm"] * w ** 2)))
        e1 = abs(np.angle(np.exp(1j * (ang - target_r))))
        e2 = abs(np.angle(np.exp(1j * (ang - target_s))))
        assert e1 <= damp_r + 1e-9 and e2 <= damp_s + 1e-9
        assert max(damp_r, damp_s) < np.radians(10)
        # energy: friction power into the whirl balances the damping dissipation
        P_contact = np.real(np.conj(s["fr"]) * 1j * s["w"] * s["rr"]) + \
            np.real(np.conj(s["fs"]) * 1j * s["w"] * s["rs"])
        P_damp = s["w"] ** 2 * (2 * z * s["wr"] * abs(s["rr"]) ** 2 +
                                2 * z * s["ws"] * abs(s["rs"]) ** 2)
        assert P_contact > 0 and np.isclose(P_contact, P_damp, rtol=1e-8)


def test_reversed_spin_mirrors_the_backward_whirl():
    a = jeffcott_bw(1.0, 4.0, spin=1.0)
    b = jeffcott_bw(1.0, 4.0, spin=-1.0)
    assert np.isclose(b["w"], -a["w"]) and np.isclose(b["rs"], np.conj(a["rs"]))


def test_friction_ignored_on_stator_variant_2_20():
    """2.20: the stator sees only the normal force (its deflection along the contact normal for a
    massless, undamped stator), the rotor still sees (1 + iμ) f_n."""
    el = make("linear", "stator", friction_on_stator=False, c_c=0.0, c_t=0.0, rotor_radius=None,
              slip_regularization=0.0, rotor_offset=0.0, stator_offset=0.0)
    u, v, ph = states(el, 300, box=0.3)
    ph = SpoolState.make(ph.reference_phase, np.abs(ph.reference_speed), RATIOS)
    f = el.force(u, v, ph)
    kin = el.kinematics(u, v, ph)
    e = np.exp(1j * kin["psi"])
    np.testing.assert_allclose(f[2] + 1j * f[3], kin["f_n"] * e, atol=1e-13)
    np.testing.assert_allclose(f[0] + 1j * f[1], -(1 + 0.3j) * kin["f_n"] * e, atol=1e-13)


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_velocity_dependent_flag_keeps_its_promise(config):
    """``velocity_dependent`` False promises f(u, v) = f(u, 0) (solvers then skip velocity
    iterations on massless DOFs): it is False exactly when c_c = c_t = 0 and friction takes
    the spin sign (no rotor_radius), and then any velocities leave the force unchanged; each
    velocity ingredient alone makes it True, and then velocities do change the force."""
    quiet = dict(c_c=0.0, c_t=0.0, rotor_radius=None, slip_regularization=0.0)
    el = make("linear", config, **quiet)
    assert el.velocity_dependent is False
    u, v, ph = states(el, n=500)
    np.testing.assert_array_equal(el.force(u, v, ph), el.force(u, 0 * v, ph))
    for key, value in (("c_c", 0.3), ("c_t", 0.2), ("rotor_radius", 5.0)):
        loud = make("linear", config, **{**quiet, key: value})
        assert loud.velocity_dependent is True
        # (×10: the inter-shaft slip ~ 10 Ω flips sign only for fast whirl). Bound: c_c = 0.3
        # or c_t = 0.2 times O(1) velocities, or μ f_n ~ 0.3 × O(1) on a slip sign flip, give
        # force changes of O(0.1–1); 1e-3 is far below that and far above round-off (1e-15)
        assert np.abs(loud.force(u, 10 * v, ph) - loud.force(u, 0 * v, ph)).max() > 1e-3


def test_long_batches_in_chunks_equal_short_batches():
    """Batches longer than 2048 samples are evaluated in 1024-sample chunks (cache-sized):
    force and Jacobians equal the unchunked evaluation of short pieces, bit for bit, for a
    SpoolState and for a plain dict of angles."""
    el = make("smooth_linear", "intershaft")
    u, v, ph = states(el, n=4500)
    full = el.evaluate(u, v, ph)
    pieces = [el.evaluate(u[:, s], v[:, s], phase_slice(ph, s))
              for s in (slice(0, 2000), slice(2000, 4000), slice(4000, 4500))]
    for j in range(3):
        np.testing.assert_array_equal(full[j], np.concatenate([p[j] for p in pieces], -1))
    grounded = make("linear", "grounded", mu=0.0, rotor_offset=0.0)
    ug, vg, phg = states(grounded, n=4500)
    plain = {"rotor": phg["rotor"]}   # angles only: enough without friction and offsets
    halves = [grounded.force(ug[:, s], vg[:, s], phase_slice(plain, s))
              for s in (slice(0, 1000), slice(1000, None))]
    np.testing.assert_array_equal(grounded.force(ug, vg, plain), np.concatenate(halves, -1))
