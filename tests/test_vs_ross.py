"""Peer comparison with ROSS (``ross-rotordynamics`` 2.3.0): the same rotor built in ROSS and
read from our YAML must give the same lateral modes and unbalance response.

Cases (YAML in ``tests/data/ross_*.yaml``, ROSS twins built below):

(a) ``uniform``: uniform 1.5 m × Ø60 mm shaft on two isotropic damped bearings;
(b) ``two_disc``: 1.2 m × Ø50 mm shaft, two discs given by (m, Ip, Id), anisotropic bearings
    with cross-coupled stiffness and damping (all eight coefficients differ);
(c) ``rotor_example``: ROSS's own ``rotor_example()`` (used as is on the ROSS side), rebuilt in
    YAML: 6 × 0.25 m, Ø50 mm, two discs from geometry, kxx = 1e6, kyy = 0.8e6, undamped.

Conventions (ROSS → ours), checked below on the assembled matrices:

* axes: ROSS (x, y, z = shaft axis) → ours (y, z, x = spin axis). This is a cyclic permutation,
  so right-handedness is kept and no DOF changes sign: ROSS per-node DOFs
  [x, y, z, α, β, θ] → ours [uy, uz, ux, ry, rz, rx]. ROSS α = −dy/dz is the right-handed
  rotation about its x = our ry = −duz/dx; ROSS β = +dx/dz = our rz = +duy/dx.
* speed: positive Ω spins about +z in ROSS and about +x here; forward whirl turns x → y in
  ROSS and y → z here, i.e. the same way. Both gyroscopic disc blocks are [[0, Ip], [−Ip, 0]]
  on (α, β) = (ry, rz). Both write M q̈ + (C + Ω G) q̇ + K q = f with speeds in rad/s.
* bearings: ROSS kxx → kyy, kyy → kzz, kxy → kyz, kyx → kzy (and the same for c): both
  codes put k_ab at row a, column b, force f_a = −k_ab u_b.
* unbalance: ROSS F_x = m e ω² e^{iφ}, F_y = −i m e ω² e^{iφ}; ours F_y = m e Ω² e^{iθ},
  F_z = −i m e Ω² e^{iθ}; both with f(t) = Re(F e^{iΩt}) and responses X with
  x(t) = Re(X e^{iΩt}) (ROSS solves (K − ω²M + iω(C + ΩG)) X = F, as we do). The unbalance
  angle is measured from ROSS +x = our +y towards ROSS +y = our +z, so the same phase value
  is given to both codes and the complex responses are compared directly, no phase offset.
* DOF sets: ROSS keeps axial and torsional DOFs; in a straight rotor they are uncoupled from
  the lateral ones (asserted: the coupling blocks of ROSS's M, C, K, G are zero), so our YAML
  constrains ux, rx and the ROSS modes with any axial/torsional content are dropped. ROSS also
  drops eigenvalues with |λ| ≤ 0.1 (rigid axial/torsional modes); we compare sorted lists of
  lateral modes (lowest damped frequencies first) with ``sparse=False`` (dense ``eig``) so that
  ROSS's side carries no ARPACK scatter.

Tolerances and their reasons:

* element and assembled matrices: rtol 1e-10 (of the largest entry). Both codes implement the
  same Timoshenko element (Cowper's κ, consistent mass with rotary inertia, Nelson's
  gyroscopics) and the same disc/bearing blocks, so they must agree to round-off; any mapping or
  sign error shows up here first, before it is blurred into eigenvalues.
* damped frequencies: 0.1 % (acceptance criterion). Measured agreement is round-off level
  (~1e-12), so the margin is only for solver changes. 0.1 % alone would NOT catch every
  formulation slip (measured with ROSS on cases a/b): dropping shear moves modes 1–6 by
  0.12–0.65 %, dropping rotary inertia by only 0.01–0.17 %, and flipping the sign of G leaves
  the sorted frequencies of the isotropic case (a) unchanged (forward and backward swap;
  0.07–0.27 % in case b at 1000 rad/s). Hence the exact matrix check above and the whirl
  checks below.
* log decrements: 1 % relative (acceptance), plus 1e-6 absolute: case (c) is undamped, both
  codes return δ ≈ 0 up to eigen-solver round-off (|Re λ| ~ 1e-12 |λ|), and 1e-6 is far below
  any physical damping (δ ≥ 1e-3 for the damped cases).
* whirl index (S_f − S_b)/(S_f + S_b) ∈ [−1, 1] of ROSS's eigenvectors vs ours: 1e-6
  absolute — a mode-shape comparison at speeds > 0 (no degenerate pairs), eigenvector
  round-off is ~1e-10.
* unbalance response: 0.5 % in amplitude and 1° in phase (acceptance); the response is a direct
  solve of the same dynamic stiffness, so these tolerances only leave room for solver round-off
  and for the speeds being near a resonance (there, Δ|X|/|X| ≈ Q · Δf/f).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from windmill_fe import assemble, load_model

DATA = Path(__file__).parent / "data"

SPEEDS = (0.0, 500.0, 1000.0)  # rad/s
N_MODES = 6

MATRIX_RTOL = 1e-10
FREQ_RTOL = 1e-3
LOGDEC_RTOL = 1e-2
LOGDEC_ATOL = 1e-6
AMP_RTOL = 5e-3
PHASE_TOL_DEG = 1.0
WHIRL_ATOL = 1e-6

# ROSS DOF index inside a node's 6 DOFs for each of our lateral DOF names
_ROSS_LOCAL = {"uy": 0, "uz": 1, "ux": 2, "ry": 3, "rz": 4, "rx": 5}
_ROSS_AXIAL_TORSION = (2, 5)


# ------------------------------------------------------------------------- ROSS twins

def _shaft(rs, n_el, length, od):
    return [rs.ShaftElement(length, idl=0.0, odl=od, material=rs.materials.steel,
                            shear_effects=True, rotary_inertia=True, gyroscopic=True)
            for _ in range(n_el)]


def ross_uniform(rs):
    """(a) 15 × 0.1 m, Ø60 mm, isotropic bearings k = 1e7 N/m, c = 1e3 N s/m."""
    bearings = [rs.BearingElement(n, kxx=1.0e7, cxx=1.0e3) for n in (0, 15)]
    return rs.Rotor(_shaft(rs, 15, 0.1, 0.06), [], bearings)


def ross_two_disc(rs):
    """(b) 12 × 0.1 m, Ø50 mm, discs at nodes 4 and 8, anisotropic cross-coupled bearings."""
    discs = [rs.DiskElement(4, m=15.0, Id=0.07, Ip=0.12),
             rs.DiskElement(8, m=25.0, Id=0.14, Ip=0.25)]
    bearings = [
        rs.BearingElement(0, kxx=1.5e7, kyy=1.0e7, kxy=5e5, kyx=-5e5,
                          cxx=3000.0, cyy=2500.0, cxy=100.0, cyx=-80.0),
        rs.BearingElement(12, kxx=2.0e7, kyy=1.2e7, kxy=3e5, kyx=-4e5,
                          cxx=3500.0, cyy=2800.0, cxy=50.0, cyx=-60.0),
    ]
    return rs.Rotor(_shaft(rs, 12, 0.1, 0.05), discs, bearings)


def ross_rotor_example(rs):
    """(c) ROSS's own example rotor, unchanged."""
    return rs.rotor_assembly.rotor_example()


@dataclass
class Case:
    name: str
    yaml: str
    build_ross: Callable
    unbalance: list  # [(node, m·e [kg m], phase [rad])], the same as the YAML's
    outputs: dict  # our output name -> node
    response_speeds: np.ndarray  # rad/s
    damped: bool = True


CASES = {
    "uniform": Case("uniform", "ross_uniform_shaft.yaml", ross_uniform,
                    unbalance=[(7, 1.0e-4, 0.0)], outputs={"probe": 7},
                    # 50 … 1500 rad/s: through the 1st (≈317 rad/s) and 2nd (≈1014 rad/s)
                    # critical speeds
                    response_speeds=np.linspace(50.0, 1500.0, 30)),
    "two_disc": Case("two_disc", "ross_two_disc.yaml", ross_two_disc,
                     unbalance=[(4, 2.0e-4, 0.0), (8, 1.0e-4, np.pi / 2)],
                     outputs={"disc_1": 4, "disc_2": 8},
                     response_speeds=np.linspace(50.0, 1500.0, 30)),
    # undamped: speeds kept > 5 % away from the synchronous critical speeds (ROSS: 91.8,
    # 96.3, 271.3, 300.4, 636.0, 866.8 rad/s), where the response is unbounded
    "rotor_example": Case("rotor_example", "ross_rotor_example.yaml", ross_rotor_example,
                          unbalance=[(3, 1.0e-4, np.pi / 6)], outputs={"mid": 3},
                          response_speeds=np.array([20.0, 50.0, 150.0, 200.0, 400.0, 500.0,
                                                    600.0]),
                          damped=False),
}


# ------------------------------------------------------------------------- helpers

def ross_lateral_modes(rotor, speed):
    """Lateral modes of a ROSS rotor at ``speed`` [rad/s], sorted by damped frequency:
    (eigenvalues λ with Im λ > 0, displacement eigenvectors (ndof, n), whirl per mode)."""
    modal = rotor.run_modal(speed, num_modes=2 * N_MODES, sparse=False)
    lam = np.asarray(modal.evalues)
    V = np.asarray(modal.evectors)[: rotor.ndof]
    nd = rotor.number_dof
    at = sum(np.sum(np.abs(V[k::nd]) ** 2, axis=0) for k in _ROSS_AXIAL_TORSION)
    lat = sum(np.sum(np.abs(V[k::nd]) ** 2, axis=0) for k in (0, 1, 3, 4))
    keep = (lam.imag > 0) & (at <= 1e-8 * lat)
    lam, V = lam[keep], V[:, keep]
    order = np.argsort(lam.imag)
    lam, V = lam[order], V[:, order]
    whirl = [_whirl(V[0::nd, j], V[1::nd, j]) for j in range(V.shape[1])]
    return lam, V, whirl


def _whirl_index(x, y):
    """Our whirl index (S_f − S_b)/(S_f + S_b), S_f = Σ|x + iy|², S_b = Σ|x − iy|² over the
    nodes, evaluated on ROSS's eigenvector (invariant to its complex scaling)."""
    sf, sb = np.sum(np.abs(x + 1j * y) ** 2), np.sum(np.abs(x - 1j * y) ** 2)
    return (sf - sb) / (sf + sb)


def _whirl(x, y):
    """ROSS's criterion (sign of the orbit's κ at every node): forward if the forward circular
    component |x + i y| dominates at every node that moves, backward if the backward one
    |x − i y| does, else mixed."""
    fw, bw = np.abs(x + 1j * y), np.abs(x - 1j * y)
    moving = (fw + bw) > 1e-6 * np.max(fw + bw)
    d = fw[moving] - bw[moving]
    tol = 1e-6 * np.max(fw + bw)
    if np.all(d > tol):
        return "forward"
    if np.all(d < -tol):
        return "backward"
    return "mixed"


def _log_dec(lam):
    return -2 * np.pi * lam.real / lam.imag


def _norm_whirl(w):
    s = str(w).strip().lower()
    return {"f": "forward", "b": "backward"}.get(s[:1], "mixed")


def _our_lateral_index(system):
    """ROSS global index of each of our DOFs, in our order."""
    return np.array([6 * n + _ROSS_LOCAL[d] for n, d in system.dofs])


def _complex_response(resp, name):
    """Our complex amplitudes (uy, uz) of one output, shape (2, n_speeds)."""
    j = list(resp.output_names).index(name)
    return np.stack([np.asarray(resp.Y)[:, j], np.asarray(resp.Z)[:, j]])


# ------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module", params=list(CASES))
def case(request, ross):
    """Both models of one case and the ROSS runs (modal at SPEEDS, unbalance response),
    computed once per module; our analyses run in the tests themselves."""
    c = CASES[request.param]
    model = load_model(DATA / c.yaml)
    system = assemble(model)
    rotor = c.build_ross(ross)
    out = {"c": c, "model": model, "system": system, "rotor": rotor}
    out["ross_modes"] = {s: ross_lateral_modes(rotor, s) for s in SPEEDS}
    nodes, mags, phases = zip(*c.unbalance)
    r = rotor.run_unbalance_response(node=list(nodes), unbalance_magnitude=list(mags),
                                     unbalance_phase=list(phases),
                                     frequency=c.response_speeds)
    out["ross_resp"] = np.asarray(r.forced_resp)
    return out


# ------------------------------------------------------------------------- tests

def test_same_model(case):
    """The YAML and the ROSS twin describe the same rotor: same nodes, unbalances."""
    c, model, rotor = case["c"], case["model"], case["rotor"]
    xs = np.array([model.nodes[i].xyz[0] for i in sorted(model.nodes)])
    np.testing.assert_allclose(xs, rotor.nodes_pos, rtol=0, atol=1e-12)
    ub = sorted((u.node, u.me, u.phase) for u in model.unbalances)
    np.testing.assert_allclose(np.array(ub), np.array(sorted(c.unbalance)), rtol=1e-14)


def test_matrices_identical(case):
    """Assembled M, C, K, G agree entry by entry under the DOF mapping, and ROSS's axial and
    torsional DOFs are uncoupled from the lateral ones (so dropping them changes nothing)."""
    system, rotor = case["system"], case["rotor"]
    idx = _our_lateral_index(system)
    assert len(idx) == 4 * len(rotor.nodes)
    other = np.setdiff1d(np.arange(rotor.ndof), idx)
    M, C, K, G = system.matrices_at(0.0)
    ours = {"M": M, "C": C, "K": K, "G": G}
    theirs = {"M": rotor.M(0), "C": rotor.C(0), "K": rotor.K(0), "G": rotor.G()}
    for name in ours:
        R = np.asarray(theirs[name])
        scale = max(np.abs(R).max(), 1e-300)
        O = ours[name].toarray()
        err = np.abs(O - R[np.ix_(idx, idx)]).max() / scale
        assert err <= MATRIX_RTOL, f"{c_name(case)} {name}: max relative entry difference {err:.3g}"
        coupling = np.abs(R[np.ix_(idx, other)]).max(initial=0.0) / scale
        assert coupling == 0.0, f"{name}: ROSS couples lateral and axial/torsional DOFs"


def c_name(case):
    return case["c"].name


@pytest.mark.parametrize("solver", ["dense", "sparse"])
@pytest.mark.parametrize("speed", SPEEDS)
def test_modal(case, speed, solver):
    """First 6 lateral damped natural frequencies within 0.1 %, log decrements within 1 %
    (+1e-6 absolute), the same whirl where ROSS's whirl is definite; with both of our
    eigen-solvers (dense QZ, the default at this size, and sparse shift-invert Arnoldi)."""
    from windmill_fe.linear import modal

    lam, V, whirl = case["ross_modes"][speed]
    modes = modal(case["system"], speed, N_MODES, sparse=(solver == "sparse"))
    f_r = lam.imag[:N_MODES] / (2 * np.pi)
    d_r = _log_dec(lam[:N_MODES])
    z_r = -lam.real[:N_MODES] / np.abs(lam[:N_MODES])
    f_o = np.asarray(modes.frequency_hz)[:N_MODES]
    d_o = np.asarray(modes.log_dec)[:N_MODES]
    z_o = np.asarray(modes.damping_ratio)[:N_MODES]
    assert len(f_o) == N_MODES and len(f_r) == N_MODES
    df = np.abs(f_o / f_r - 1)
    dd = np.abs(d_o - d_r)
    print(f"\n[{c_name(case)} @ {speed:g} rad/s, {solver}] f_ROSS = {np.array2string(f_r, precision=4)} Hz;"
          f" max |Δf/f| = {df.max():.2e}; δ_ROSS = {np.array2string(d_r, precision=4)};"
          f" max |Δδ| = {dd.max():.2e}, max |Δδ/δ| = "
          f"{(dd / np.maximum(np.abs(d_r), 1e-300)).max() if case['c'].damped else 0:.2e}")
    assert df.max() <= FREQ_RTOL, f"frequencies: ours {f_o}, ROSS {f_r}"
    np.testing.assert_allclose(d_o, d_r, rtol=LOGDEC_RTOL, atol=LOGDEC_ATOL,
                               err_msg="log decrements")
    np.testing.assert_allclose(z_o, z_r, rtol=LOGDEC_RTOL, atol=LOGDEC_ATOL / (2 * np.pi),
                               err_msg="damping ratios")
    if speed > 0:  # at standstill ROSS's whirl of a degenerate pair is arbitrary
        # (1) where ROSS's own criterion is definite (the same sign of κ at every node), the
        # same whirl; (2) our whirl index evaluated on ROSS's eigenvectors equals ours (this
        # compares the mode shapes, and covers "mixed" modes too)
        ours_w = [_norm_whirl(w) for w in list(modes.whirl)[:N_MODES]]
        n_cmp = 0
        for k, (wo, wr) in enumerate(zip(ours_w, whirl[:N_MODES])):
            if wr != "mixed":
                n_cmp += 1
                assert wo == wr, f"mode {k} ({f_r[k]:.3f} Hz): whirl ours {wo}, ROSS {wr}"
        assert n_cmp >= N_MODES - 2, f"ROSS's whirl is definite for only {n_cmp} modes"
        nd = case["rotor"].number_dof
        w_r = np.array([_whirl_index(V[0::nd, k], V[1::nd, k]) for k in range(N_MODES)])
        np.testing.assert_allclose(np.asarray(modes.whirl_index)[:N_MODES], w_r, rtol=0,
                                   atol=WHIRL_ATOL, err_msg="whirl index")


def test_modal_damped_cases_have_damping(case):
    """The damped cases exercise log decs well above the absolute floor (guard on the data);
    the undamped one (rotor_example) has none: ROSS's log decs are round-off, below the 1e-6
    absolute floor of the comparison."""
    for s in SPEEDS:
        dec = np.abs(_log_dec(case["ross_modes"][s][0][:N_MODES]))
        if case["c"].damped:
            assert np.all(dec > 1e-3)
        else:
            assert np.all(dec < 1e-6)


def test_unbalance_response(case):
    """Steady unbalance response at the output nodes: amplitude within 0.5 %, phase within 1°,
    for both radial components (our uy, uz = ROSS x, y)."""
    from windmill_fe.linear import unbalance_response

    c = case["c"]
    R = case["ross_resp"]
    resp = unbalance_response(case["system"], c.response_speeds, outputs=list(c.outputs))
    worst_a = worst_p = 0.0
    for name, node in c.outputs.items():
        ours = _complex_response(resp, name)
        theirs = R[[6 * node + 0, 6 * node + 1]]
        assert ours.shape == theirs.shape
        amp = np.abs(np.abs(ours) / np.abs(theirs) - 1)
        ph = np.abs(np.degrees(np.angle(ours / theirs)))
        worst_a, worst_p = max(worst_a, amp.max()), max(worst_p, ph.max())
        assert amp.max() <= AMP_RTOL, f"{name}: amplitude differs by {amp.max():.3g}"
        assert ph.max() <= PHASE_TOL_DEG, f"{name}: phase differs by {ph.max():.3g} deg"
    print(f"\n[{c.name} unbalance] max |Δ|X|/|X|| = {worst_a:.2e}, max |Δphase| = "
          f"{worst_p:.2e} deg over {len(c.response_speeds)} speeds")


# ------------------------------------------------------------------------- Campbell window

def test_campbell_lists_the_modes_ross_finds_at_speed(ross):
    """A rotor whose higher modes fall into the window as the speed rises (the gyroscopic
    overhung rotor of tests/test_linear_campbell.py, ROSS steel): our Campbell row at
    1000 rad/s holds the 4 lowest modes that ROSS's modal finds there (0.1 %, FREQ_RTOL).
    The old tracking kept the standstill set and listed 65.28 Hz for ROSS's 63.79 Hz."""
    from rotor_yaml import ROSS_STEEL, disc_rotor_yaml
    from windmill_fe.linear import campbell

    text = disc_rotor_yaml("gyroscopic_overhung", 1.0, 20, 40,
                           discs=[(9, 15.0, 0.9, 0.45), (21, 10.0, 0.6, 0.3)],
                           bearings=[(1, 5.0e6), (15, 5.0e6)], steel=ROSS_STEEL)
    system = assemble(load_model("gyroscopic_overhung.yaml", text=text))
    rotor = ross.Rotor(_shaft(ross, 20, 0.05, 0.04),
                       [ross.DiskElement(8, m=15.0, Id=0.45, Ip=0.9),
                        ross.DiskElement(20, m=10.0, Id=0.3, Ip=0.6)],
                       [ross.BearingElement(n, kxx=5.0e6, cxx=0.0) for n in (0, 14)])
    speeds = np.linspace(0.0, 1000.0, 11)
    camp = campbell(system, speeds, n_modes=4)
    row = camp.frequencies[-1]
    ours = np.sort(row[np.isfinite(row)])
    lam_r = ross_lateral_modes(rotor, 1000.0)[0]
    theirs = np.sort(lam_r.imag / (2 * np.pi))[:4]
    np.testing.assert_allclose(ours, theirs, rtol=FREQ_RTOL)
