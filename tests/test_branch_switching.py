"""Branch switching at period doubling (issue 22.2) and the whole picture (22.4).

(a) A forced oscillator with quadratic and cubic stiffness,

    x'' + 0.1 x' + x + x² + x³ = 0.5 cos Ωt,

the system of Nayfeh & Mook, *Nonlinear Oscillations* (1979), §4.6–4.7 (quadratic + cubic
nonlinearity: the period-1 response loses stability through period doubling in the
sub-harmonic ½ resonance Ω ≈ 2ω₀), here a small YAML model (point mass + bearing) with a
test-only polynomial element passed to NonlinearProblem (not registered). The references are
computed here independently of the HBM code: the period-1 orbit by Newton on the Poincaré map
of a DOP853 integration (rtol 1e-12), its Floquet multipliers from the variational equations
integrated along it, the period-doubling speeds by Brent on μ_min(Ω) + 1; the ν = 2 orbit by
a long time integration (300 forcing periods from the period-1 orbit plus a kick) sampled
stroboscopically.

(b) The seed's case D (4-DOF, stator offset 1, γ_m = 0, linear law; seed Fig. 4.21): from
ν = 1 with ``--subharmonic auto`` the ½-EO branch is found without naming ν.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import windmill_fe as wf
from windmill_fe.element import NonlinearElement
from windmill_fe.io import load_model
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.results.periodic import BranchPicture
from windmill_fe.solvers.adaptive_harmonics import hbm_variant, transfer
from windmill_fe.solvers.branch_switching import (follow_picture, multiplied_formulation,
                                                  new_harmonics_blocks)
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.newton import solve_point

C, A2, A3, F = 0.1, 1.0, 1.0, 0.5

OSCILLATOR = f"""
name: quadratic_cubic_oscillator
nodes:
  - {{id: 1, x: 0.0}}
elements:
  - {{type: point_mass, name: m, node: 1, mass: 1.0, dofs: [uy, uz]}}
  - {{type: bearing, name: s, nodes: [1], kyy: 1.0, kzz: 1.0, cyy: {C}, czz: {C}}}
outputs:
  x: {{node: 1}}
"""


class QuadraticCubicSpring(NonlinearElement):
    """f = −(a₂ u² + a₃ u³) on uy of node 1 (test-only, not registered)."""

    type_name = "test_quadratic_cubic_spring"

    def __init__(self):
        super().__init__({}, name="spring")

    @property
    def nodes(self):
        return (1,)

    def dofs(self):
        return ((1, "uy"),)

    def evaluate(self, u, v, phase, jacobian=True):
        f = -(A2 * u ** 2 + A3 * u ** 3)
        if not jacobian:
            return f, None, None
        return f, (-2 * A2 * u - 3 * A3 * u ** 2)[None], np.zeros((1, 1, u.shape[-1]))


@pytest.fixture(scope="module")
def oscillator():
    prob = NonlinearProblem(wf.assemble(load_model(text=OSCILLATOR)),
                            elements=[QuadraticCubicSpring()], speed=2.6)
    Fv = np.zeros(prob.n, complex)
    Fv[prob.nl_index[0]] = F
    return HarmonicBalance(prob, 12, harmonic_forces={1: Fv}, scaling=None)


# ------------------------------------------------------------------ independent references

def _rhs(t, s, W):
    x, v = s[0], s[1]
    return [v, F * np.cos(W * t) - C * v - x - A2 * x * x - A3 * x ** 3]


def _rhs_var(t, s, W):
    x = s[0]
    k = 1 + 2 * A2 * x + 3 * A3 * x * x
    Phi = s[2:].reshape(2, 2)
    A = np.array([[0.0, 1.0], [-k, -C]])
    return np.r_[_rhs(t, s, W), (A @ Phi).ravel()]


def _flow(x0, W, periods=1):
    T = 2 * np.pi / W * periods
    s = solve_ivp(_rhs_var, (0, T), np.r_[x0, 1.0, 0.0, 0.0, 1.0], args=(W,),
                  method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return s[:2], s[2:].reshape(2, 2)


def _period_one(W, x0):
    """Fixed point of the Poincaré map (Newton with the monodromy), its multipliers."""
    x = np.array(x0, float)
    for _ in range(30):
        xT, M = _flow(x, W)
        dx = np.linalg.solve(M - np.eye(2), -(xT - x))
        x = x + dx
        if np.abs(dx).max() < 1e-12:
            break
    return x, np.linalg.eigvals(_flow(x, W)[1])


def _pd_speed(W_a, W_b, x_start):
    """Ω where the smallest real multiplier of the period-1 orbit is −1 (Brent)."""
    state = {"x": np.array(x_start, float)}

    def g(W):
        x, mu = _period_one(W, state["x"])
        state["x"] = x
        return float(np.min(mu.real)) + 1.0
    return brentq(g, W_a, W_b, xtol=1e-10)


@pytest.fixture(scope="module")
def pd_references():
    """(Ω_low, Ω_high): the two period doublings of the period-1 orbit (Floquet, above)."""
    return (_pd_speed(1.7, 1.95, _period_one(1.7, [0.1, 0.0])[0]),
            _pd_speed(2.3, 2.0, _period_one(2.3, [0.1, 0.0])[0]))


# ------------------------------------------------------------------ (a)

def test_period_doubling_located_switched_and_equal_to_time_marching(oscillator,
                                                                     pd_references):
    """The picture from ν = 1 over Ω 2.6 -> 1.6: two period doublings on the ν = 1 branch,
    each within 1e-3 (relative) of the Floquet reference (measured: 2.1e-8 at Ω = 1.8534 and
    5e-12 at 2.1051 with H = 12: the polynomial law's harmonics decay geometrically); one ν = 2
    branch between them, linked to the ν = 1 branch by both events, ending on the located
    merge (the second period doubling, ~2e-8 from the reference); its orbit at Ω = 2.0
    (solved from the nearest branch point) equals the time-marched one to 1e-4 of its
    amplitude (measured 5e-12 at H = 24)."""
    pic = follow_picture(oscillator, 2.6, 1.6, stability=True)
    assert pic.status == "complete"
    pds = sorted((e for e in pic.events if e["kind"] == "period_doubling"),
                 key=lambda e: e["parameter"])
    assert len(pds) == 2
    # references: the ν = 1 orbit's multiplier through −1 by the variational equations
    ref_lo, ref_hi = pd_references
    assert abs(pds[1]["parameter"] / ref_hi - 1) < 1e-3
    assert abs(pds[0]["parameter"] / ref_lo - 1) < 1e-3
    nu2 = [k for k, b in enumerate(pic.branches) if b["nu"] == 2]
    assert len(nu2) == 1
    (child,) = nu2
    assert all(e["links"] == [0, child] for e in pds)
    br = pic.branch(child)
    # from one period doubling to the other: it ends on the located merge (odd part zero)
    assert abs(br.parameters.min() / ref_lo - 1) < 1e-6 and br.parameters.max() > 2.09
    assert "merged back" in br.message
    # every reported point is converged
    assert np.all(pic.residual_norms <= oscillator.default_tol * 2 * np.sqrt(2))
    # the ν = 2 orbit at Ω = 2.0 against time marching
    W = 2.0
    h2 = multiplied_formulation(oscillator, 2)
    j = int(np.argmin(np.abs(br.parameters - W)))
    y, _ = solve_point(h2, W, br.state_of(j))
    assert np.abs(y[new_harmonics_blocks(h2, 2)]).max() > 0.05   # a genuine ½ response
    X = h2.harmonics_of(y, W)[0]
    x0, _ = _period_one(W, [0.1, 0.0])
    s = solve_ivp(_rhs, (0, 300 * 2 * np.pi / W), x0 + [0.05, 0.0], args=(W,),
                  method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
    T2 = 2 * 2 * np.pi / W
    t = 298 * 2 * np.pi / W + np.linspace(0, T2, 200, endpoint=False)   # an even start
    x_tm = s.sol(t)[0]
    th = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    x_hb = (X @ np.exp(1j * np.outer(h2.harmonics, th))).real
    x_hb_shift = np.roll(x_hb, -100)          # the other copy, shifted by one forcing period
    amp = np.abs(x_hb).max()
    err = min(np.abs(x_tm - x_hb).max(), np.abs(x_tm - x_hb_shift).max()) / amp
    assert err < 1e-4


def test_adaptive_picture_finds_both_period_doublings_across_changes_of_h(oscillator,
                                                                          pd_references):
    """The picture with adaptive H (tol 1e-6, H from 3): H rises along the ν = 1 branch; the
    stability change that falls between two segments of different H (no single continuation
    saw both points) is still found; both period doublings within 1e-6 of the Floquet
    references (measured ~1e-10: located on the critical block at the point's own H), the
    second linked to the ν = 2 branch the first one started (which merges back there)."""
    hb3 = hbm_variant(oscillator, 3)
    pic = follow_picture(hb3, 2.6, 1.6, adaptive={"tol": 1e-6, "h_min": 3, "h_max": 20},
                         stability=True)
    assert pic.status == "complete" and [b["nu"] for b in pic.branches] == [1, 2]
    root = pic.branch(0)
    assert root.harmonics_per_point.max() > 3
    pds = sorted((e for e in pic.events if e["kind"] == "period_doubling"),
                 key=lambda e: e["parameter"])
    assert len(pds) == 2 and all(e["links"] == [0, 1] for e in pds)
    for e, ref in zip(pds, pd_references):
        assert abs(e["parameter"] / ref - 1) < 1e-6
    assert pic.branch(1).harmonics_per_point.min() >= 6        # ν = 2: 2 × h_min


def test_picture_json_and_file_round_trip(oscillator, tmp_path):
    """The picture's JSON has branches[] (nu, H_range, points) and events[] (kind, parameter,
    links); the file loads back equal."""
    pic = follow_picture(oscillator, 2.3, 1.95, stability=True, max_branches=2)
    doc = json.loads(pic.to_json())
    assert {b["nu"] for b in doc["branches"]} == {1, 2}
    assert all({"nu", "H_range", "points"} <= set(b) for b in doc["branches"])
    kinds = {e["kind"] for e in doc["events"]}
    assert "period_doubling" in kinds
    assert all("links" in e and "parameter" in e for e in doc["events"])
    back = BranchPicture.load(pic.save(tmp_path / "p.npz"))
    assert back == pic
    # `windmill plot` draws it: every branch on one axes, the amplitude axis spanning all
    from windmill_fe.viz.plots import plot
    fig = plot(back)
    (ax,) = fig.axes
    assert ax.get_ylim()[1] >= np.nanmax(pic.amplitudes)


# ------------------------------------------------------------------ (b) case D from the CLI

@pytest.mark.slow
def test_case_d_half_order_branch_found_from_nu_1_by_the_cli(tmp_path, capsys):
    """``windmill continue`` on case D (stator offset 1, γ_m = 0) from ν = 1, H = 10 with
    ``--subharmonic auto``: the ν = 1 branch's period doubling (shooting's Floquet bracket
    2.66–2.68, tests/test_branch_status.py; here the 2ν balance's critical block at ≈ 2.6755)
    is switched to a ν = 2 branch without naming ν. Its orbits at Ω = 2.5 and 2.6, refined by
    Newton at H = 320 half orders from the branch's points, are followed by the exact flow
    (DOP853, rtol 1e-11) over the period 2T to 1e-4 of their amplitude (measured 4.0e-5 and
    3.8e-5; the kinked linear law converges algebraically, ~H^-2: 6.3e-4 / 8.3e-4 at H = 80,
    ~7e-3 at the branch's own H = 20, asserted below 1e-2)."""
    from test_hbm import flow_case_d
    from shipped_contact_models import jeffcott_problem
    from windmill_fe.cli.main import main
    out = tmp_path / "picture.npz"
    rc = main(["continue", "jeffcott_4dof", "--set", "elements[2].mass=0", "--set",
               "elements[3].stator_offset=1.0", "--from", "2.4", "--to", "2.9",
               "--harmonics", "10", "--subharmonic", "auto", "--json", "-o", str(out)])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["status"] == "complete"
    nus = [b["nu"] for b in doc["branches"]]
    assert nus[0] == 1 and 2 in nus
    (pd,) = [e for e in doc["events"] if e["kind"] == "period_doubling"]
    assert 2.66 < pd["parameter"] < 2.68 and pd["links"] == [0, nus.index(2)]
    pic = BranchPicture.load(out)
    br = pic.branch(nus.index(2))
    assert br.parameters.min() <= 2.4 + 1e-9
    prob = jeffcott_problem(gamma_m=0.0, speed=2.5, stator_offset=1.0)
    h2 = multiplied_formulation(HarmonicBalance(prob, 10), 2)
    h320 = hbm_variant(h2, 320)

    def flow_error(f, y, W):
        sol = f.solution(y, W, stability=False)
        X = sol.harmonics
        q0 = sol.q[:, 0]
        v0 = (X @ (1j * f.harmonics * W / 2)).real
        x0 = np.r_[q0[0:2], v0[0:2], q0[2:4]]
        Y = flow_case_d(prob, x0, W, sol.period, 257)
        th = np.linspace(0, 2 * np.pi, 257)
        qh = (X @ np.exp(1j * np.outer(f.harmonics, th))).real
        return np.abs(np.vstack([Y[0:2], Y[4:6]]) - qh).max() / np.abs(qh).max(), X

    for W in (2.5, 2.6):
        j = int(np.argmin(np.abs(br.parameters - W)))
        y, _ = solve_point(h2, W, br.state_of(j))
        err20, X = flow_error(h2, y, W)
        assert np.abs(X[:, 1::2]).max() > 0.05     # a ½-EO response (the ν = 1 orbit: 0)
        assert err20 < 1e-2, (W, err20)
        y, _ = solve_point(h320, W, transfer(y, W, h2, h320))
        err, _ = flow_error(h320, y, W)
        assert err < 1e-4, (W, err)


# ------------------------------------------------------------------ Neimark–Sacker

def test_resonance_of_names_p_over_q_only_close_to_it():
    """e^{2πi p/q} with q ≤ 32 is resonant; an angle 1e-3 off 3/22 is not (the fractions of
    denominator ≤ 32 are ~1e-3 apart)."""
    from windmill_fe.solvers.branch_switching import resonance_of
    assert resonance_of(np.exp(2j * np.pi * 3 / 22)) == (3, 22)
    assert resonance_of(np.exp(-2j * np.pi / 3)) == (1, 3)
    assert resonance_of(np.exp(2j * np.pi * (3 / 22 - 1e-3))) is None
    assert resonance_of(-1.0 + 0j) is None            # −1 is a period doubling, not q = 2 here
    assert resonance_of(None) is None


def test_neimark_sacker_in_mu_starts_the_torus(capsys):
    """Table 4.1 at Ω = 1.2 continued in the friction coefficient μ from 0.10 to 0.15 with
    --subharmonic auto: the Neimark–Sacker point near μ ≈ 0.124 (issue 22) is an event of the
    picture (a complex pair at angle 0.848 rad, not resonant) and the torus born there is
    continued by the two-frequency HBM (solvers/quasi_periodic.py, item 3) to μ = 0.15: the
    event's ``torus`` gives its extent and rotation number; exit code 0."""
    from windmill_fe.cli.main import main
    rc = main(["continue", "jeffcott_4dof", "--param", "rub.mu", "--from", "0.10", "--to",
               "0.15", "--speed", "1.2", "--subharmonic", "auto", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and len(doc["branches"]) == 1 and doc["branches"][0]["H_range"] == [5, 5]
    (ns,) = [e for e in doc["events"] if e["kind"] == "neimark_sacker"]
    assert abs(ns["parameter"] - 0.124) < 1e-3 and ns["links"] == [0]
    assert "resonance" not in ns
    torus = ns["torus"]
    assert torus["status"] == "complete" and torus["n_points"] > 2
    assert torus["parameter"][0] == pytest.approx(ns["parameter"], abs=2e-3)
    assert torus["parameter"][1] == pytest.approx(0.15, abs=1e-9)
    assert 0 < torus["rotation_number"][0] <= torus["rotation_number"][1] < 10


@pytest.mark.slow
def test_case_d_auto_harmonics_and_auto_subharmonic_together(capsys):
    """``--harmonics auto:5:15:1e-2 --subharmonic auto`` on case D over Ω 2.6 -> 2.75: H rises
    on the ν = 1 branch, the period doubling is switched, and the ν = 2 branch (bounds ×2:
    H in [10, 30] half orders) leaves the pitchfork at the switching H before its own H
    adapts (a re-solve at fixed λ next to the pitchfork fell back onto the ν = 1 orbit: the
    branch had one point)."""
    from windmill_fe.cli.main import main
    rc = main(["continue", "jeffcott_4dof", "--set", "elements[2].mass=0", "--set",
               "elements[3].stator_offset=1.0", "--from", "2.6", "--to", "2.75",
               "--harmonics", "auto:5:15:1e-2", "--subharmonic", "auto", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["status"] == "complete"
    root, child = doc["branches"]
    assert root["nu"] == 1 and 5 <= root["H_range"][0] <= root["H_range"][1] <= 15
    assert child["nu"] == 2 and 10 <= child["H_range"][0] <= child["H_range"][1] <= 30
    assert len(child["points"]) > 5
    assert min(p["parameter"] for p in child["points"]) <= 2.6 + 1e-9
    assert all(p["H"] >= 10 for p in child["points"])
