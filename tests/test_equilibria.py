"""Single-harmonic rub equilibria of the isotropic concentric 4-DOF system (seed 2.21–2.32,
Table 2.1): the closed-form forward whirl against an independent root finder and against the
ring_contact element, and the backward-whirl existence interval, mode shapes and lead/lag."""
import cmath
import warnings

import numpy as np
import pytest
from scipy.optimize import fsolve

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.equilibria import (JeffcottParameters, backward_whirl,
                                            backward_whirl_at, forward_whirl)

import shipped_contact_models as shipped
from shipped_contact_models import set_rub

T41 = JeffcottParameters.table_4_1()


def jeffcott_problem(mu=0.1, h=2.0, unbalance=True, speed=1.0, **ring):
    """models/jeffcott_4dof.yaml with its ring contact ``rub`` (Table 4.1), μ, h and other
    contact params changed through the element."""
    return shipped.jeffcott_problem(None, speed, unbalance, mu=mu, clearance=h, **ring)


def rhs_residual(prob, rr, rs, w, speed, times=(0.0, 0.41, 3.3)):
    """Max error of the first-order rhs for r_r = rr e^{iwt}, r_s = rs e^{iwt} (the exact
    accelerations are −w² r) at reference speed ``speed``, relative to the acceleration scale."""
    prob = NonlinearProblem(prob.system, prob.elements, speed=speed)
    n = prob.n
    idx = [prob.system.index(1, "uy"), prob.system.index(1, "uz"),
           prob.system.index(2, "uy"), prob.system.index(2, "uz")]
    worst = 0.0
    for t in times:
        r = np.array([rr, rs]) * np.exp(1j * w * t)
        v = 1j * w * r
        x = np.zeros(2 * n)
        x[idx] = [r[0].real, r[0].imag, r[1].real, r[1].imag]
        x[n + np.array(idx)] = [v[0].real, v[0].imag, v[1].real, v[1].imag]
        a = -w ** 2 * r
        d = prob.rhs(t, x)
        exp = np.array([a[0].real, a[0].imag, a[1].real, a[1].imag])
        worst = max(worst, np.abs(d[n + np.array(idx)] - exp).max() / np.abs(exp).max())
    return worst


# ------------------------------------------------------------------------------ parameters

def test_parameters_read_from_the_shipped_model_plus_ring_contact():
    p = JeffcottParameters.from_problem(jeffcott_problem())
    for name in ("omega_r", "zeta_r", "zeta_s", "gamma_m", "gamma_k", "gamma_c", "mu", "h"):
        assert getattr(p, name) == pytest.approx(getattr(T41, name), rel=1e-12), name
    assert p.eps_m == pytest.approx(1j, abs=1e-15) and p.friction_on_stator
    assert p.omega_rs == pytest.approx(np.sqrt(2.0))  # 2.17


@pytest.mark.parametrize("ring,match", [(dict(stator_offset=0.5), "stator offset"),
                                        (dict(c_t=0.1), "tangential"),
                                        (dict(rotor_radius=10.0), "rotor_radius")])
def test_parameters_reject_what_the_algebraic_model_does_not_cover(ring, match):
    with pytest.raises(ValueError, match=match):
        JeffcottParameters.from_problem(jeffcott_problem(**ring))


# ------------------------------------------------------------------------------ forward whirl

def test_forward_whirl_roots_solve_2_22_to_2_24_and_match_fsolve():
    """Every closed-form root solves the complex equations (2.22–2.24 with the contact force
    of 2.10, f_n = k_c δ) to round-off, and an independent fsolve on the four real unknowns
    (Re/Im r̂_r, δ, ψ) started 1 % off lands on it to 1e-10 (closed form vs iteration: both
    exact, so only round-off and fsolve's xtol separate them)."""
    p = T41
    count = {}
    for W in np.linspace(0.5, 3.0, 26):
        sols = forward_whirl(p, W)
        count[round(W, 2)] = sum(s.in_contact for s in sols)
        for s in sols:
            if not s.in_contact:
                assert abs(s.rotor + p.eps_r) <= p.h and s.stator == 0
                continue
            assert s.residual < 1e-12 * max(1.0, abs(s.rotor)) and s.delta > 0

            def F(x, W=W):
                rr = x[0] + 1j * x[1]
                e = cmath.exp(1j * x[3])
                rs = rr - (p.h + x[2]) * e
                fn = p.k_c * x[2]
                r1 = p.Z_r(W) * rr - (W ** 2 * p.eps_m - (1 + 1j * p.mu) * fn * e)
                r2 = p.Z_s(W) * rs - (1 + 1j * p.mu) * fn * e
                return [r1.real, r1.imag, r2.real, r2.imag]

            x0 = np.array([s.rotor.real, s.rotor.imag, s.delta, s.psi]) * 1.01
            with warnings.catch_warnings():   # "no further improvement": at round-off
                warnings.simplefilter("ignore", RuntimeWarning)
                x = fsolve(F, x0, xtol=1e-13)
            assert abs(x[0] + 1j * x[1] - s.rotor) < 1e-10 * abs(s.rotor)
            assert abs(x[2] - s.delta) < 1e-10 * max(s.delta, 1.0)
    # contact range of Table 4.1: one rub state 0.9 … 1.4, none 1.5 … 2.2, two (a fold pair,
    # the 'inverted' second branch) from 2.3 on
    assert all(count[w] == 1 for w in (0.9, 1.0, 1.2, 1.4))
    assert all(count[w] == 0 for w in (0.5, 0.8, 1.5, 2.0, 2.2))
    assert all(count[w] == 2 for w in (2.3, 2.5, 3.0))


@pytest.mark.parametrize("friction_on_stator", [True, False])
def test_forward_whirl_state_is_exact_for_the_ring_contact_element(friction_on_stator):
    """The algebraic state makes the NonlinearProblem (jeffcott_4dof.yaml + ring_contact) rhs
    exact at any time: the conventions of equilibria.py (force on the stator (1 + iμ) f_n e^{iψ},
    2.19/2.20 variants) are those of the element. Tolerance 1e-12: round-off of O(10) terms."""
    prob = jeffcott_problem(friction_on_stator=friction_on_stator)
    p = JeffcottParameters.from_problem(prob)
    for W in (0.9, 1.2, 2.5):
        for s in forward_whirl(p, W, include_free=False):
            assert rhs_residual(prob, s.rotor, s.stator, W, W) < 1e-12


def test_forward_whirl_with_a_rotor_offset_turning_with_the_rotor():
    """ε_r e^{iΩt} keeps the orbit single-harmonic (2.16): still exact for the element."""
    prob = jeffcott_problem(rotor_offset=0.3, rotor_offset_phase=0.7)
    p = JeffcottParameters.from_problem(prob)
    assert p.eps_r == pytest.approx(0.3 * cmath.exp(0.7j))
    sols = [s for W in (0.95, 1.25) for s in forward_whirl(p, W, include_free=False)]
    assert sols
    for s in sols:
        assert rhs_residual(prob, s.rotor, s.stator, s.speed, s.speed) < 1e-12


# ------------------------------------------------------------------------------ backward whirl

LIGHT = dict(zeta_r=0.01, zeta_s=0.01)
CASES = {  # name: (parameters, regular mode expected)
    "stiff stator (regular)": (JeffcottParameters.table_4_1(mu=0.3, **LIGHT), True),
    "soft stator (inverted)": (JeffcottParameters.table_4_1(mu=0.3, gamma_m=1.0, gamma_k=0.5,
                                                             **LIGHT), False),
    "Table 4.1 damping": (JeffcottParameters.table_4_1(mu=0.8), True),
}


@pytest.mark.parametrize("name", list(CASES))
def test_in_phase_backward_whirl_exists_only_between_omega_r_and_omega_rs(name):
    """Scanning the whirl frequency: a self-sustained in-phase whirl (some μ* > 0 sustains it,
    f_n > 0) exists only for |ω| between the lower of the two own natural frequencies and the
    joint frequency ω_rs (2.17; with γ_c → ∞ it bounds the finite-γ_c joint frequency). For the
    stiff stator (ω_r < ω_rs < ω_s,own) that is the seed's interval [ω_r, ω_rs] (4.4.2, Fig.
    4.20), regular with the rotor leading (Table 2.1, B2); for the soft stator
    (ω_s,own < ω_rs < ω_r) it is [ω_s,own, ω_rs], inside the seed's "ω_s < ω < ω_r", inverted
    with the stator leading (2.7.3). Forward whirl (ω > 0) never: the friction of a
    counter-clockwise spin feeds only backward whirl."""
    p, regular = CASES[name]
    lo, hi = min(p.omega_r, p.omega_s_own), p.omega_rs
    assert lo == (p.omega_r if regular else p.omega_s_own)
    ws = np.linspace(-6.0, 6.0, 4801)
    found = []
    for w in ws[ws != 0]:
        b = backward_whirl_at(p, w)
        if b is None or b.phase_relation != "in-phase":
            continue
        assert w < 0 and b.rotor_whirl == b.stator_whirl == "BW"
        assert b.residual < 1e-12
        found.append(b)
    assert len(found) > 20
    absw = np.array([-b.w for b in found])
    if name == "Table 4.1 damping":
        # with ζ_r = 0.05, ζ_s = 0.07 (ζ not small, unlike the seed's ζ = 0 argument) the set
        # leaks a little beyond ω_rs (by < 1 %) and near ω_s,own — but only for friction
        # coefficients μ* > 5 that no physical contact has
        inside = (absw > lo) & (absw < hi)
        assert np.all(inside | (np.array([b.mu for b in found]) > 5))
        assert np.all(absw[absw > hi] < 1.01 * hi) or np.all(
            np.array([b.mu for b in found])[absw > 1.01 * hi] > 10)
    else:
        assert absw.min() > lo and absw.max() < hi
    for b in found:
        if b.mu > 10:
            continue
        assert b.mode_shape == ("regular" if regular else "inverted")
        assert b.leader == ("rotor" if regular else "stator")
        assert b.configuration == ("B2" if regular else "B2-inverted")


@pytest.mark.parametrize("name", ["stiff stator (regular)", "soft stator (inverted)"])
def test_backward_whirl_at_given_friction_follows_2_30_2_32(name):
    """For the given μ the whirl frequencies are the roots of Im W(ω); the in-phase one is in
    (min(ω_r, ω_s,own), ω_rs), the contact-force angle ρ + ψ is 0° / 180° relative to ∠r̂_r
    (2.30) and φ or
    φ + 180° relative to ∠r̂_s = φ (2.32) up to the damping phase (the seed sets ζ = 0 there),
    and the friction power into the whirl equals the damping dissipation."""
    p, regular = CASES[name]
    sols = backward_whirl(p)
    inphase = [b for b in sols if b.phase_relation == "in-phase"]
    assert 1 <= len(inphase) <= 2   # μ*(ω) is not monotonic: one μ may sustain two whirls
    lo, hi = min(p.omega_r, p.omega_s_own), p.omega_rs
    for b in inphase:
        w = abs(b.w)
        assert b.w < 0 and lo < w < hi
        assert b.configuration == ("B2" if regular else "B2-inverted")
        assert abs(np.imag(p.W(b.w))) < 1e-13 * abs(p.W(b.w))
        t_r = 0.0 if w > p.omega_r else np.pi
        t_s = 0.0 if w < p.omega_s_own else np.pi
        damp_r = abs(np.arctan(2 * p.zeta_r * p.omega_r * w / (w ** 2 - p.omega_r ** 2)))
        damp_s = abs(np.arctan(2 * p.zeta_s * p.omega_s * w /
                               (p.omega_s ** 2 - p.gamma_m * w ** 2)))
        wrap = lambda a: abs(np.angle(np.exp(1j * a)))  # noqa: E731
        assert wrap(b.force_angle_rotor - t_r) <= damp_r + 1e-9
        assert wrap(b.force_angle_stator - t_s) <= damp_s + 1e-9
        # power: contact into the whirl = damping (per unit m_r)
        fr = -(1 + 1j * p.mu) * b.f_n * np.exp(1j * b.psi)      # force on the rotor
        P_contact = np.real(np.conj(fr) * 1j * b.w * b.rotor) + \
            np.real(np.conj(b.force) * 1j * b.w * b.stator)
        P_damp = b.w ** 2 * (2 * p.zeta_r * p.omega_r * abs(b.rotor) ** 2 +
                             2 * p.zeta_s * p.omega_s * abs(b.stator) ** 2)
        assert P_contact > 0 and np.isclose(P_contact, P_damp, rtol=1e-10)


def test_anti_phase_family_lies_above_both_natural_frequencies():
    """2.25–2.28 also have solutions with rotor and stator on opposite sides of the origin
    (both above their own natural frequencies, near the contact's out-of-phase mode), which the
    seed's Table 2.1 argument (centres on the same side, Fig. 2.5) does not cover. They are
    reported as 'anti-phase', never as B2."""
    p = T41
    sols = backward_whirl(p)
    anti = [b for b in sols if b.phase_relation == "anti-phase"]
    assert anti and all(b.configuration == "anti-phase" for b in anti)
    for b in anti:
        assert abs(b.w) > max(p.omega_r, p.omega_s_own)
        assert abs(np.angle(b.rotor / b.stator)) > np.pi / 2


@pytest.mark.parametrize("name", ["stiff stator (regular)", "soft stator (inverted)"])
def test_backward_whirl_state_is_exact_for_the_ring_contact_element(name):
    """The equilibrium, fed to the NonlinearProblem (no unbalance, spin Ω = +1, the μ of the
    state), makes the rhs exact: whirl at ω < 0 driven by friction with the spin's direction."""
    p, _ = CASES[name]
    b = [s for s in backward_whirl(p) if s.phase_relation == "in-phase"][0]
    model = wf.load_model("jeffcott_4dof")
    model.unbalances = []
    for i, e in enumerate(model.elements):
        if e.name == "stator":
            prm = dict(e.params)
            prm.update(ky=p.gamma_k, kz=p.gamma_k, mass=p.gamma_m,
                       cy=2 * p.zeta_s * p.omega_s, cz=2 * p.zeta_s * p.omega_s)
            model.elements[i] = type(e)(prm, name="stator")
        if e.name == "rotor_shaft":
            model.elements[i] = type(e)({"nodes": [1], "k": 1.0, "c": 2 * p.zeta_r},
                                        name="rotor_shaft")
    set_rub(model, rotor_node=1, stator_node=2, clearance=p.h, law="linear", k_c=p.k_c,
            mu=p.mu)
    prob = NonlinearProblem(wf.assemble(model), speed=1.0)
    q = JeffcottParameters.from_problem(prob)
    assert q.gamma_k == pytest.approx(p.gamma_k) and q.zeta_s == pytest.approx(p.zeta_s)
    assert rhs_residual(prob, b.rotor, b.stator, b.w, 1.0) < 1e-12
