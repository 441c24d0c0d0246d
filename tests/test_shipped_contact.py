"""The contacts the shipped models carry, and changing a contact's params in place.

- ``jeffcott_4dof``: the ring contact ``rub`` of the seed's Table 4.1 (γ_c = 20, c_c = 0, μ = 0.1
  on rotor and stator, h = 2, ε_r = ε_s = 0): its parameters read back through
  ``JeffcottParameters.from_problem`` equal ``JeffcottParameters.table_4_1()``, and the HBM
  solution of the unmodified shipped model is the algebraic forward-whirl equilibrium
  (seed 2.21–2.24) — the model, as shipped, is the seed's 4-DOF system.
- ``rig_setup_A..F``: one ``rub`` between disc node 19 and stator node 101, with the values and
  sources stated in each file (h from Fig. 6.5 / Table 6.3, ε_s = 0.4 mm for set-up D from
  Table 6.3, k_c = 100 k_r of Tables 6.1/6.2, μ = 0.1); below the gap the contact is silent (the
  HBM solution is the closed-form linear unbalance response).
- ``refresh()``: an element whose ``params`` were changed in place behaves exactly as one built
  afresh with those params (ring, blade/casing and flexible-ring contacts), and bad values are
  refused with the key named.
"""
import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import windmill_fe as wf
from windmill_fe.problem.nonlinear import NonlinearProblem, SpoolState
from windmill_fe.solvers.base import Parameter
from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe_elements.ring_contact import RingContact

RNG = np.random.default_rng(4141)

# Tables 6.1 / 6.2: m_r [kg], ω_r [Hz]; the contact values each rig file states
RIG = {"A": (3.3, 17.1), "B": (5.4, 13.3), "C": (7.5, 11.3),
       "D": (3.3, 17.1), "E": (5.4, 13.3), "F": (7.5, 11.3)}
RIG_GAP = {"A": 2.2e-3, "D": 2.1e-3}           # Fig. 6.5 (A), Table 6.3 (D); others 2 mm
RIG_OFFSET = {"D": 0.4e-3}                     # Table 6.3


def rub_of(model):
    rubs = [e for e in model.elements if getattr(e, "nonlinear", False)]
    assert [e.name for e in rubs] == ["rub"], [e.name for e in rubs]
    return rubs[0]


# ------------------------------------------------------------------------------ jeffcott_4dof

def test_jeffcott_contact_is_table_4_1():
    model = wf.load_model("jeffcott_4dof")
    rub = rub_of(model)
    assert rub.type_name == "ring_contact" and rub.spool == "shaft"
    p = rub.params
    assert (p["rotor_node"], p["stator_node"], p["law"]) == (1, 2, "linear")
    assert (p["k_c"], p["c_c"], p["mu"], p["clearance"]) == (20.0, 0.0, 0.1, 2.0)
    assert p["friction_on_stator"] is True            # 2.19: friction on rotor and stator
    assert p["rotor_offset"] == 0.0 and p["stator_offset"] == 0.0
    q = JeffcottParameters.from_problem(NonlinearProblem.from_model(model))
    t41 = JeffcottParameters.table_4_1()
    for name in ("omega_r", "zeta_r", "zeta_s", "gamma_m", "gamma_k", "gamma_c", "mu", "h"):
        assert getattr(q, name) == pytest.approx(getattr(t41, name), rel=1e-12), name
    assert q.eps_m == pytest.approx(1j, abs=1e-15)     # ε_m = 1 e^{iπ/2}
    assert q.eps_r == 0 and q.friction_on_stator
    assert set(model.outputs) >= {"rotor", "stator"}
    assert model.outputs["rotor"].node == 1 and model.outputs["stator"].node == 2


@pytest.mark.parametrize("speed", [0.9, 1.2])
def test_shipped_jeffcott_model_gives_the_forward_whirl_equilibrium(speed):
    """HBM (H = 3) on the model exactly as shipped: rotor and stator radii equal the algebraic
    in-contact equilibrium of Table 4.1 (1e-8 relative: Newton to 1e-12 on a unit-scale
    residual; the concentric synchronous orbit is exactly single-harmonic)."""
    prob = NonlinearProblem.from_model(wf.load_model("jeffcott_4dof"), speed=speed)
    (s,) = [s for s in forward_whirl(JeffcottParameters.table_4_1(), speed) if s.in_contact]
    hb = HarmonicBalance(prob, 3)
    n = prob.n
    X = np.zeros((n, len(hb.harmonics)), complex)
    for node, r in ((1, s.rotor), (2, s.stator)):
        X[prob.system.index(node, "uy"), 1] = r
        X[prob.system.index(node, "uz"), 1] = -1j * r
    sol = hb.solve(speed, hb.pack(X), stability=False, tol=1e-12)
    assert sol.amplitude("rotor") == pytest.approx(abs(s.rotor), rel=1e-8)
    assert sol.amplitude("stator") == pytest.approx(abs(s.stator), rel=1e-8)


def test_set_overrides_reach_the_contact():
    model = wf.load_model("jeffcott_4dof", ["elements[3].mu=0.3", "elements[3].clearance=3.0",
                                            "elements[3].friction_on_stator=false"])
    rub = rub_of(model)
    assert (rub.mu, rub.h, rub.params["friction_on_stator"]) == (0.3, 3.0, False)
    q = JeffcottParameters.from_problem(NonlinearProblem.from_model(model))
    assert (q.mu, q.h, q.friction_on_stator) == (0.3, 3.0, False)


# ------------------------------------------------------------------------------ rig set-ups

@pytest.mark.parametrize("setup", sorted(RIG))
def test_rig_contact_values_and_sources(setup):
    model = wf.load_model(f"rig_setup_{setup}")
    rub = rub_of(model)
    p = rub.params
    assert rub.type_name == "ring_contact" and rub.spool == "shaft"
    assert (p["rotor_node"], p["stator_node"], p["law"]) == (19, 101, "linear")
    assert p["clearance"] == pytest.approx(RIG_GAP.get(setup, 2.0e-3), rel=1e-12)
    assert p["stator_offset"] == pytest.approx(RIG_OFFSET.get(setup, 0.0), abs=1e-15)
    assert p["mu"] == 0.1 and p["c_c"] == 0.0 and p["friction_on_stator"] is True
    m_r, f_r = RIG[setup]
    k_r_table = m_r * (2 * math.pi * f_r) ** 2
    # k_c = 100 k_r of the table, rounded to 3 significant digits in the file
    assert p["k_c"] == pytest.approx(100 * k_r_table, rel=2e-3)
    # and ≈ 100 times the model's own static shaft stiffness at the disc (37.4 kN/m: the
    # chosen span; 1.9 % below the tables' 37.7–38.1 kN/m, see the file header)
    system = wf.assemble(model)
    i = system.index(19, "uy")
    f = np.zeros(system.n)
    f[i] = 1.0
    k_r_model = 1.0 / spla.spsolve(system.K.tocsc(), f)[i]
    assert 37.0e3 < k_r_model < 37.8e3
    assert p["k_c"] / k_r_model == pytest.approx(100.0, rel=0.025)


@pytest.mark.parametrize("setup", ["A", "D"])
def test_rig_contact_is_silent_below_the_gap(setup):
    """At 5 Hz the unbalance orbit of the disc (≈ 0.03 mm) stays far inside the gap (minus the
    stator offset): HBM with the shipped contact returns the closed-form linear response
    Q = Z(Ω)⁻¹ F at the disc (1e-9 relative) and a stator at rest."""
    W = 2 * np.pi * 5.0
    prob = NonlinearProblem.from_model(wf.load_model(f"rig_setup_{setup}"), speed=W)
    M, C, K, G = (A.toarray() for A in prob.system.matrices_at(W))
    Q = np.linalg.solve(K - W ** 2 * M + 1j * W * (C + W * G),
                        prob.system.unbalance_amplitude(W))
    i = prob.system.index(19, "uy")
    sol = HarmonicBalance(prob, 2).solve(W, stability=False, tol=1e-12)
    rub = rub_of(prob.system.model)
    assert sol.amplitude("rotor") < 0.05 * (rub.h - abs(rub.es))
    assert sol.amplitude("rotor") == pytest.approx(abs(Q[i]), rel=1e-9)
    assert sol.amplitude("stator") < 1e-12


# ------------------------------------------------------------------------------ refresh()

def _ring_states(el, n=64):
    u = RNG.normal(size=(4, n)) * 1.5
    u[:2] += 2.1 * np.stack([np.cos(np.arange(n)), np.sin(np.arange(n))])  # many in contact
    v = RNG.normal(size=(4, n))
    return u, v, SpoolState.make(RNG.uniform(0, 2 * np.pi, n), 1.3, {"shaft": 1.0})


@pytest.mark.parametrize("change", [
    {"mu": 0.35}, {"clearance": 1.7}, {"k_c": 55.0, "c_c": 0.4},
    {"law": "smooth_linear", "epsilon": 0.02}, {"law": "hunt_crossley", "c_c": 0.1},
    {"stator_offset": 0.3, "stator_offset_phase": 0.4, "rotor_offset": 0.2},
    {"friction_on_stator": False, "c_t": 0.3}, {"rotor_radius": 4.0, "slip_regularization": 0.1},
])
def test_ring_refresh_equals_a_rebuilt_element(change):
    """Same force and Jacobians bit for bit (the same arithmetic on the same cached values)."""
    model = wf.load_model("jeffcott_4dof")
    el = rub_of(model)
    el.params.update(change)
    el.refresh()
    fresh = RingContact({**wf.load_model("jeffcott_4dof").elements[3].params, **change},
                        name="rub", spool="shaft")
    u, v, ph = _ring_states(el)
    for a, b in zip(el.evaluate(u, v, ph), fresh.evaluate(u, v, ph)):
        np.testing.assert_array_equal(a, b)


def test_parameter_element_sets_and_refreshes():
    prob = NonlinearProblem.from_model(wf.load_model("jeffcott_4dof"))
    el = prob.elements[0]
    Parameter.element("rub", "clearance").apply(prob, 3.0)
    Parameter.element("rub", "mu").apply(prob, 0.25)
    assert (el.h, el.mu, el.law.k) == (3.0, 0.25, 20.0)
    q = JeffcottParameters.from_problem(prob)
    assert (q.h, q.mu) == (3.0, 0.25)


@pytest.mark.parametrize("change, match", [
    ({"clearance": -1.0}, "ring_contact: clearance: must be > 0"),
    ({"mu": -0.1}, "ring_contact: mu: must be >= 0"),
    ({"epsilon": 0.1}, "ring_contact: epsilon: epsilon is the regularization length"),
    ({"k_c": float("nan")}, "ring_contact: k_c: expected a finite real number"),
])
def test_refresh_refuses_bad_values(change, match):
    el = rub_of(wf.load_model("jeffcott_4dof"))
    el.params.update(change)
    with pytest.raises(ValueError, match=match):
        el.refresh()


@pytest.mark.parametrize("model, name, change", [
    ("bladed_disc_casing", "blade_rub", {"mu": 0.3, "k_c": 2.0e7}),
    ("bladed_disc_casing", "blade_rub", {"blade_length": 0.098}),
    ("two_rings", "inter_shaft", {"mu": 0.25, "offset": 0.002}),
])
def test_bound_contacts_refresh_equals_a_reloaded_model(model, name, change):
    """blade_casing_contact / flexible_ring_contact bound to their node coordinates: refresh()
    re-binds, and forces and Jacobians equal those of the model loaded with the same values
    through --set overrides (bit for bit: the same arithmetic)."""
    m = wf.load_model(model)
    (el,) = [e for e in m.elements if e.name == name]
    el.params.update(change)
    el.refresh()
    (idx,) = [i for i, e in enumerate(m.raw["elements"]) if e.get("name") == name]  # YAML index
    ref = wf.load_model(model, [f"elements[{idx}].{k}={v!r}" for k, v in change.items()])
    (fresh,) = [e for e in ref.elements if e.name == name]
    n = len(el.dofs())
    u = RNG.normal(size=(n, 6)) * 2e-3
    v = RNG.normal(size=(n, 6)) * 0.1
    spools = sorted(m.spools)
    ph = SpoolState({s: RNG.uniform(0, 6, 6) for s in spools},
                    {s: np.full(6, 90.0) for s in spools})
    fa = el.evaluate(u, v, ph)
    fb = fresh.evaluate(u, v, ph)
    assert np.abs(fa[0]).max() > 0          # in contact somewhere: the check is not vacuous
    for a, b in zip(fa, fb):
        np.testing.assert_array_equal(a, b)
