"""NonlinearProblem with the seed's 4-DOF Jeffcott rotor/stator (2.12–2.15, Table 4.1) built in
Python with ring_contact: scatter of forces and Jacobians, the first-order rhs and its Jacobian,
an implicit integration against the linear steady state, and the full annular rub harmonic state
(2.16, 2.21–2.24) as an exact solution of the rhs."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from windmill_fe.system.assembly import assemble
from windmill_fe.model import Model, Node, Spool, Unbalance
from windmill_fe.problem.nonlinear import NonlinearProblem, SpeedLaw, SpoolState, cos_sin
from windmill_fe_elements.bearing import Bearing
from windmill_fe_elements.point_mass import PointMass
from windmill_fe_elements.ring_contact import RingContact
from windmill_fe_elements.suspension import StatorSuspension

RNG = np.random.default_rng(2718)

# Table 4.1 (nondimensional): ω_r = 1, ζ_r = 0.05, ζ_s = 0.07, γ_m = 0.5, γ_k = 2, γ_c = 20,
# c_c = 0, μ = 0.1, h = 2, ε_m = 1 e^{iπ/2}
T41 = dict(zr=0.05, zs=0.07, gm=0.5, gk=2.0, gc=20.0, mu=0.1, h=2.0, em=1.0, em_phase=np.pi / 2)


def jeffcott(h=T41["h"], mu=T41["mu"], extra_node=False, grounded=False, **ring):
    """m_r = k_r = 1; m_s = γ_m, k_s = γ_k, c_r = 2 ζ_r ω_r, c_s = 2 ζ_s ω_s (ω_s² = γ_k ω_r²)."""
    p = T41
    ws = np.sqrt(p["gk"])
    cs = 2 * p["zs"] * ws
    nodes = {1: Node(1, (0.0, 0.0, 0.0)), 2: Node(2, (0.0, 0.0, 0.0))}
    els = [PointMass({"node": 1, "mass": 1.0, "dofs": ["uy", "uz"]}, name="rotor_mass"),
           Bearing({"nodes": [1], "k": 1.0, "c": 2 * p["zr"]}, name="shaft")]
    if not grounded:
        els.append(StatorSuspension({"node": 2, "directions": ["uy", "uz"], "kx": 0.0,
                                     "ky": p["gk"], "kz": p["gk"], "cx": 0.0, "cy": cs, "cz": cs,
                                     "kyz": 0.0, "mass": p["gm"]}, name="stator"))
    if extra_node:  # DOFs the contact does not touch, numbered between and around its DOFs
        nodes[0] = Node(0, (-1.0, 0.0, 0.0))
        els += [PointMass({"node": 0, "mass": 2.0, "dofs": ["uy", "uz"]}),
                Bearing({"nodes": [0], "k": 3.0, "c": 0.1})]
    rp = dict(rotor_node=1, clearance=h, law="linear", k_c=p["gc"] * 1.0, mu=mu)
    if not grounded:
        rp["stator_node"] = 2
    rp.update(ring)
    contact = RingContact(rp, name="rub", spool="shaft")
    els.append(contact)
    model = Model(name="jeffcott_4dof", nodes=nodes, elements=els,
                  spools={"shaft": Spool("shaft", 1.0)},
                  unbalances=[Unbalance(1, "shaft", p["em"], p["em_phase"])], reference_speed=1.0)
    return model, contact


def dof_index(problem, node):
    return [problem.system.index(node, "uy"), problem.system.index(node, "uz")]


# ------------------------------------------------------------------------------ scatter

@pytest.mark.parametrize("grounded", [False, True])
def test_force_and_jacobian_scatter_to_the_element_dofs(grounded):
    model, el = jeffcott(extra_node=True, grounded=grounded, c_c=0.4, rotor_offset=0.3)
    prob = NonlinearProblem(assemble(model), speed=1.3)
    n, nt = prob.n, 257
    q = RNG.normal(size=(n, nt)) * 2.0
    v = RNG.normal(size=(n, nt))
    phi = RNG.uniform(0, 6, nt)
    loc = dof_index(prob, 1) + ([] if grounded else dof_index(prob, 2))
    ph = SpoolState.make(phi, 1.3, {"shaft": 1.0})
    fe, Jue, Jve = el.evaluate(q[loc], v[loc], ph)
    f = prob.force(q, v, phi)
    np.testing.assert_array_equal(f[loc], fe)
    others = np.setdiff1d(np.arange(n), loc)
    assert others.size and np.all(f[others] == 0)
    assert (f[loc] != 0).any()
    fnl, Ju, Jv = prob.evaluate_nl(q[prob.nl_index], v[prob.nl_index], phi)
    pos = np.searchsorted(prob.nl_index, loc)
    np.testing.assert_array_equal(Ju[np.ix_(pos, pos)], Jue)
    np.testing.assert_array_equal(Jv[np.ix_(pos, pos)], Jve)
    # an explicit speed overrides the speed law's Ω(φ)
    f2 = prob.force(q, v, phi, speed=2.0)
    np.testing.assert_array_equal(f2[loc], el.force(q[loc], v[loc],
                                                    SpoolState.make(phi, 2.0, {"shaft": 1.0})))


def test_ramp_speed_law_passes_the_current_speed():
    """With Ω̇ ≠ 0 the element sees Ω(t) (offset velocity iΩ ε_r e^{iφ} in δ̇, 2.6)."""
    model, el = jeffcott(c_c=0.5, rotor_offset=0.4)
    law = SpeedLaw.ramp(0.5, 0.01)
    prob = NonlinearProblem(assemble(model), speed=law)
    t = 37.0
    x = RNG.normal(size=2 * prob.n)
    x[dof_index(prob, 1)] = [2.3, 0.4]
    ph = SpoolState.make(law.phi(np.array([t])), law.omega(np.array([t])), {"shaft": 1.0})
    n = prob.n
    loc = dof_index(prob, 1) + dof_index(prob, 2)
    fe = el.force(x[:n][loc, None], x[n:][loc, None], ph)[:, 0]
    M, C, K, G = prob.system.matrices_at(law.omega(np.array([t]))[0])
    f = prob.external_force(t)[:, 0] - (C + law.omega(np.array([t]))[0] * G) @ x[n:] - K @ x[:n]
    f[loc] += fe
    acc = np.linalg.solve(M.toarray(), f)
    np.testing.assert_allclose(prob.rhs(t, x)[n:], acc, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(law.omega_of_phi(law.phi(np.array([t]))), law.omega(np.array([t])))


def test_rhs_follows_a_replaced_system_matrix():
    """A parameter that replaces a matrix of the system (as the shooting and updating
    parameters do: ``system.C = ...``) is seen by the first-order form at once. The old
    NonlinearProblem.rhs cached C + ΩG per speed and kept integrating the old damping."""
    model, el = jeffcott(c_c=0.5, rotor_offset=0.4)
    prob = NonlinearProblem(assemble(model), speed=0.5)
    n, t = prob.n, 3.0
    x = RNG.normal(size=2 * n)
    prob.rhs(t, x)  # builds (and caches) the first-order form
    prob.system.C = (3.0 * prob.system.C).tocsr()
    ph = SpoolState.make(prob.speed_law.phi(np.array([t])), 0.5, {"shaft": 1.0})
    loc = dof_index(prob, 1) + dof_index(prob, 2)
    M, C, K, G = prob.system.matrices_at(0.5)
    f = prob.external_force(t)[:, 0] - (C + 0.5 * G) @ x[n:] - K @ x[:n]
    f[loc] += el.force(x[:n][loc, None], x[n:][loc, None], ph)[:, 0]
    acc = np.linalg.solve(M.toarray(), f)
    # round-off of a 4-DOF dense solve; the stale damping differs by O(1)
    np.testing.assert_allclose(prob.rhs(t, x)[n:], acc, rtol=1e-13, atol=1e-13)


# ------------------------------------------------------------------------------ rhs Jacobian

@pytest.mark.parametrize("law", ["linear", "smooth_linear", "hunt_crossley"])
def test_rhs_jacobian_matches_finite_differences(law):
    ring = dict(law=law, c_c=0.3 if law != "hunt_crossley" else 0.02, c_t=0.1, rotor_radius=4.0,
                slip_regularization=0.2, rotor_offset=0.2)
    model, el = jeffcott(extra_node=True, **ring)
    prob = NonlinearProblem(assemble(model), speed=1.1)
    n = prob.n
    checked = 0
    for _ in range(40):
        x = RNG.normal(size=2 * n)
        rs = RNG.normal(size=2)
        ang = RNG.uniform(0, 2 * np.pi)
        x[dof_index(prob, 2)] = rs
        x[dof_index(prob, 1)] = rs + (2.0 + RNG.uniform(0.05, 0.4)) * np.array(
            [np.cos(ang), np.sin(ang)])  # in contact, away from first contact
        t = RNG.uniform(0, 10)
        J = prob.rhs_jacobian(t, x).toarray()
        h = 1e-5
        Jfd = np.empty_like(J)
        for j in range(2 * n):
            e = np.zeros(2 * n); e[j] = h
            Jfd[:, j] = (prob.rhs(t, x - 2 * e) - 8 * prob.rhs(t, x - e) + 8 * prob.rhs(t, x + e)
                         - prob.rhs(t, x + 2 * e)) / (12 * h)
        kin = el.kinematics(x[dof_index(prob, 1) + dof_index(prob, 2)][:, None],
                            x[n:][dof_index(prob, 1) + dof_index(prob, 2)][:, None],
                            SpoolState.make(1.1 * t, 1.1, {"shaft": 1.0}))
        if kin["f_raw"][0] <= 1e-3:
            continue  # the safeguard switch is not smooth
        assert np.abs(J - Jfd).max() < 1e-6 * np.abs(J).max()
        checked += 1
    assert checked >= 20


# ------------------------------------------------------------------------------ time integration

def test_radau_out_of_contact_converges_to_linear_unbalance_response():
    """Large gap: no contact; the rotor settles on m e Ω² / (k − m Ω² + i c Ω), the stator at rest."""
    model, el = jeffcott(h=100.0)
    speed = 0.8
    prob = NonlinearProblem(assemble(model), speed=speed)
    rtol, atol = 1e-7, 1e-10
    T = 2 * np.pi / speed
    t_end = 36 * T  # free transient ~ e^{−ζ_r ω_r t} = 7.5e-7 at t_end
    sol = solve_ivp(prob.rhs, (0.0, t_end), np.zeros(2 * prob.n), method="Radau",
                    jac=prob.rhs_jacobian, rtol=rtol, atol=atol, dense_output=True)
    assert sol.success
    tt = np.linspace(t_end - T, t_end, 200)
    y = sol.sol(tt)
    iy, iz = dof_index(prob, 1)
    r = y[iy] + 1j * y[iz]
    c = 2 * T41["zr"]
    R = T41["em"] * speed ** 2 / (1.0 - speed ** 2 + 1j * c * speed)
    expect = R * np.exp(1j * (speed * tt + T41["em_phase"]))
    # amplitude constant at |R| (circular whirl), and the phase: the error is the decayed
    # transient plus the integrator's global error (≲ 100 rtol over 36 periods)
    tol = 2 * np.exp(-T41["zr"] * t_end) + 100 * rtol
    assert np.max(np.abs(np.abs(r) - abs(R))) < tol * abs(R)
    assert np.max(np.abs(r - expect)) < tol * abs(R)
    s = y[dof_index(prob, 2)]
    assert np.abs(s).max() == 0.0
    assert np.abs(r).max() < 100.0  # never touched


# ------------------------------------------------------------------------------ full annular rub

@pytest.mark.parametrize("friction_on_stator", [True, False])
@pytest.mark.parametrize("speed", [1.0, 1.2])
def test_full_annular_rub_harmonic_state_is_exact(speed, friction_on_stator):
    """Forward full annular rub (2.21–2.24): r_r = R_r e^{iΩt}, r_s = R_s e^{iΩt} solved from the
    seed's algebraic equations with f_c = (1 + iμ) k_c δ e^{iψ} on the stator (2.10; 2.20: the
    stator sees only k_c δ e^{iψ}) makes the rhs exact to round-off at any time."""
    p = T41
    model, el = jeffcott(friction_on_stator=friction_on_stator)
    prob = NonlinearProblem(assemble(model), speed=speed)
    ws = np.sqrt(p["gk"])
    Zr = -speed ** 2 + 2j * p["zr"] * speed + 1.0                 # (2.22), ω_r = 1
    Zs = -p["gm"] * speed ** 2 + 2j * p["zs"] * ws * speed + ws ** 2  # (2.23)
    em = p["em"] * np.exp(1j * p["em_phase"])
    kc, mu, h = p["gc"], p["mu"], p["h"]

    def fc(Rr, Rs):
        a = Rr - Rs
        delta = abs(a) - h
        e = a / abs(a)
        on_stator = (1 + 1j * mu if friction_on_stator else 1.0) * kc * delta * e
        return (1 + 1j * mu) * kc * delta * e, on_stator

    def unpack(x):  # r̂_s from the contact geometry (2.24 with the penetration δ)
        Rr = x[0] + 1j * x[1]
        return Rr, Rr - (h + x[2]) * np.exp(1j * x[3])

    def F(x):
        Rr, Rs = unpack(x)
        f_rot, f_sta = fc(Rr, Rs)
        e1 = Zr * Rr - (speed ** 2 * em - f_rot)
        e2 = Zs * Rs - f_sta
        return [e1.real, e1.imag, e2.real, e2.imag]

    x = None  # the rub branch: a few starts around the clearance circle
    for A in (2.5, 4.0, 8.0):
        for ph0 in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            xs, info, ier, msg = fsolve(F, [A * np.cos(ph0), A * np.sin(ph0), 0.05, ph0],
                                        full_output=True, xtol=1e-14)
            if ier == 1 and xs[2] > 0 and np.abs(F(xs)).max() < 1e-12:
                x = xs
                break
        if x is not None:
            break
    assert x is not None, "no full annular rub state found"
    Rr, Rs = unpack(x)
    assert abs(Rr - Rs) > h  # full annular rub: permanent contact
    n = prob.n
    iy, iz = dof_index(prob, 1)
    jy, jz = dof_index(prob, 2)
    for t in (0.0, 0.37, 5.1):
        rr, rs = Rr * np.exp(1j * speed * t), Rs * np.exp(1j * speed * t)
        xs = np.zeros(2 * n)
        xs[[iy, iz, jy, jz]] = [rr.real, rr.imag, rs.real, rs.imag]
        vr, vs = 1j * speed * rr, 1j * speed * rs
        xs[n + np.array([iy, iz, jy, jz])] = [vr.real, vr.imag, vs.real, vs.imag]
        d = prob.rhs(t, xs)
        acc_r, acc_s = -speed ** 2 * rr, -speed ** 2 * rs
        expect = np.zeros(2 * n)
        expect[:n] = xs[n:]
        expect[n + np.array([iy, iz, jy, jz])] = [acc_r.real, acc_r.imag, acc_s.real, acc_s.imag]
        scale = np.abs(expect).max()
        assert np.abs(d - expect).max() < 1e-13 * scale
        # the element's force is the seed's complex contact force
        f = prob.force(xs[:n, None], xs[n:, None], speed * t)[:, 0]
        f_rot, f_sta = fc(rr, rs)
        np.testing.assert_allclose(f[iy] + 1j * f[iz], -f_rot, rtol=1e-13)
        np.testing.assert_allclose(f[jy] + 1j * f[jz], f_sta, rtol=1e-13)


def test_ring_contact_loads_from_yaml():
    """The YAML loader builds ring_contact from its ``fields`` schema (units converted)."""
    from windmill_fe.io import load_model
    text = """
name: rub
spools: {shaft: {speed_ratio: 1.0}}
nodes: [{id: 1, x: 0}, {id: 2, x: 0}]
elements:
  - {type: point_mass, node: 1, mass: 1.0, dofs: [uy, uz]}
  - {type: bearing, nodes: [1], k: 1.0, c: 0.1}
  - {type: stator_suspension, node: 2, ky: 2.0, kz: 2.0, mass: 0.5}
  - {type: ring_contact, name: rub, spool: shaft, rotor_node: 1, stator_node: 2,
     clearance: 2 mm, k_c: 20.0, mu: 0.1, rotor_offset: 0.1 mm, rotor_offset_phase: 90 deg}
"""
    model = load_model(text=text)
    el = [e for e in model.elements if getattr(e, "type_name", "") == "ring_contact"][0]
    assert el.h == pytest.approx(2e-3) and el.er == pytest.approx(1e-4j)
    assert el.spool == "shaft" and el.law.name == "linear" and el.params["friction_on_stator"]
    prob = NonlinearProblem.from_model(model, speed=1.0)
    assert prob.n_nl == 4


def test_cos_sin_from_the_half_angle_tangent_equals_cos_and_sin():
    """problem.cos_sin (one tan of θ/2) against np.cos / np.sin: within 4e-16 on angles up to
    1e9 rad (many revolutions of a long run), at θ = 0 exactly, and at the half-angle pole
    θ = ±π, 3π (tan(π/2) of a double is finite: cos = −1, sin ~ 1e-16 as np.sin gives)."""
    rng = np.random.default_rng(7)
    for scale in (1.0, 1e3, 1e6, 1e9):
        th = rng.uniform(-scale, scale, 20000)
        cs = cos_sin(th)
        assert np.abs(cs[0] - np.cos(th)).max() < 4e-16
        assert np.abs(cs[1] - np.sin(th)).max() < 4e-16
    special = np.array([0.0, np.pi, -np.pi, 3 * np.pi, np.nextafter(np.pi, 0)])
    cs = cos_sin(special)
    np.testing.assert_allclose(cs[0], np.cos(special), rtol=0, atol=4e-16)
    np.testing.assert_allclose(cs[1], np.sin(special), rtol=0, atol=4e-16)
    assert cs[0, 0] == 1.0 and cs[1, 0] == 0.0
    out = np.empty((2, 3, 4))
    assert cos_sin(rng.uniform(0, 7, (3, 4)), out=out) is out   # any shape, in place
