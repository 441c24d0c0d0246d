"""The shipped models (models/*.yaml) against the seed (von Groll, *Windmilling in Aero-Engines*).

- every shipped model loads and assembles;
- ``jeffcott_4dof``: the linear 4-DOF Jeffcott rotor + stator of eqs 2.12-2.15 with Table 4.1's
  values, checked against exact 2-DOF arithmetic, and the joint frequency of eq 2.17 as the
  contact stiffness γ_c → ∞;
- ``rig_shaft_free_free``: the 1 m × 12 mm shaft of 5.2/7.2 against Euler–Bernoulli and ROSS;
- ``rig_setup_A`` … ``F``: ω_r, ω_s and ω_rs against Tables 6.1 and 6.2.

Eigenvalues and mode shapes (used to tell rotor from stator modes) come from
``windmill_fe.linear.modal``, cross-checked against a dense state-space eigen-solution of the
assembled matrices (the fallback while ``linear`` is absent).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl

import windmill_fe as wf
from windmill_fe.io import load_model
from windmill_fe.linear import modal

MODELS = Path(__file__).resolve().parent.parent / "models"
SHIPPED = sorted(p.stem for p in MODELS.glob("*.yaml"))
TWO_PI = 2 * math.pi


# ------------------------------------------------------------------------------- helpers

def load(name: str, extra_element: str | None = None, overrides=None):
    """Load models/<name>.yaml, optionally with one more element (a YAML flow mapping)
    inserted as ``elements[0]``, and assemble it."""
    path = MODELS / f"{name}.yaml"
    text = path.read_text()
    if extra_element is not None:
        assert text.count("\nelements:\n") == 1
        text = text.replace("\nelements:\n", f"\nelements:\n  - {extra_element}\n")
    model = load_model(str(path), overrides=overrides, text=text)
    return model, wf.assemble(model)


def dense_eigen(system, speed: float = 0.0):
    """Dense state-space modes at ``speed``: natural frequencies |λ| [rad/s], damping ratios
    −Re λ/|λ| and displacement shapes (columns, rows = system DOFs), one per complex-conjugate
    pair (Im λ > 0), sorted by |λ|; rigid-body (|λ| ≈ 0) modes dropped."""
    M, C, K, G = (m.toarray() for m in system.matrices_at(speed))
    n = M.shape[0]
    I, Z = np.eye(n), np.zeros((n, n))
    Minv = np.linalg.inv(M)  # every DOF of the shipped models carries mass
    lam, V = sl.eig(np.block([[Z, I], [-Minv @ K, -Minv @ (C + speed * G)]]))
    scale = np.sqrt(np.abs(np.diag(K)).max() / np.diag(M)[np.diag(M) > 0].max())
    keep = (lam.imag > 0) & (np.abs(lam) > 1e-6 * scale)
    lam, V = lam[keep], V[:n, keep]
    order = np.argsort(np.abs(lam))
    lam, V = lam[order], V[:, order]
    return np.abs(lam), -lam.real / np.abs(lam), V


def eigen(system, speed: float = 0.0, n_modes: int = 12):
    """The lowest ``n_modes`` modes as (|λ| [rad/s], ζ, shapes with rows = system DOFs), sorted
    by |λ|, from ``windmill_fe.linear.modal`` (checked against :func:`dense_eigen` in
    :func:`test_modal_matches_dense`)."""
    modes = modal(system, speed=speed, n_modes=min(n_modes, system.n))
    lam = np.asarray(modes.eigenvalues)
    V = np.zeros((system.n, len(lam)), complex)
    V[[system.index(n, d) for n, d in modes.dofs]] = modes.shapes
    order = np.argsort(np.abs(lam))
    lam, V = lam[order], V[:, order]
    return np.abs(lam), -lam.real / np.abs(lam), V


def follow_ratio(V, system, a, b, j=0):
    """Complex ratio r_b / r_a of the radial motions of nodes ``a`` and ``b`` in mode ``j``
    (least squares over uy and uz: valid for any combination within a degenerate y/z pair)."""
    ra = V[[system.index(a, "uy"), system.index(a, "uz")], j]
    rb = V[[system.index(b, "uy"), system.index(b, "uz")], j]
    return np.vdot(ra, rb) / np.vdot(ra, ra)


def participation(V, system, node):
    """|radial displacement| of ``node`` in each mode shape, relative to the shape's largest
    translational entry."""
    trans = [i for i, (_, d) in enumerate(system.dofs) if d in ("uy", "uz")]
    ref = np.abs(V[trans]).max(axis=0)
    iy, iz = system.index(node, "uy"), system.index(node, "uz")
    return np.hypot(np.abs(V[iy]), np.abs(V[iz])) / ref


def in_phase_2dof(gm, gk, gc):
    """Lower undamped eigenfrequency [rad/s, ω_r = 1] of eq 2.16 without friction:
    M = diag(1, γ_m), K = [[1 + γ_c, −γ_c], [−γ_c, γ_k + γ_c]] (closed form of the quadratic
    γ_m λ² − (γ_m (1 + γ_c) + γ_k + γ_c) λ + (1 + γ_c)(γ_k + γ_c) − γ_c² = 0, λ = ω²)."""
    b = gm * (1 + gc) + gk + gc
    c = (1 + gc) * (gk + gc) - gc ** 2
    lam = (b - math.sqrt(b * b - 4 * gm * c)) / (2 * gm)
    return math.sqrt(lam)


# ------------------------------------------------------------------------------- all models

def test_models_present():
    expected = {"jeffcott_4dof", "rig_shaft_free_free"} | {f"rig_setup_{s}" for s in "ABCDEF"}
    assert expected <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_model_loads_and_assembles(name):
    model, system = load(name)
    assert model.name == name
    assert model.raw.get("description")
    assert system.n > 0 and system.M.shape == (system.n, system.n)
    # M and K symmetric (no cross-coupled bearings in these models): 1e-12 relative, the
    # round-off of assembly
    M, K = system.M.toarray(), system.K.toarray()
    assert np.abs(M - M.T).max() <= 1e-12 * np.abs(M).max()
    assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
    # also by its shipped name, as `windmill run` and users load it
    assert wf.load_model(name).name == name


@pytest.mark.parametrize("name", ["jeffcott_4dof", "rig_setup_A", "rig_setup_D"])
def test_modal_matches_dense(name):
    """windmill_fe.linear.modal against a plain dense eigen-solution of the same matrices."""
    _, s = load(name)
    w, z, _ = eigen(s)
    w_d, z_d, _ = dense_eigen(s)
    # 1e-6: the same eigenproblem solved twice; plain eig of the unscaled first-order matrix
    # splits the degenerate y/z pairs by ~3e-8 relative
    np.testing.assert_allclose(w, w_d[:len(w)], rtol=1e-6)
    # ζ = −Re λ/|λ| carries the same ~3e-8 error absolutely (visible on lightly damped modes)
    np.testing.assert_allclose(z, z_d[:len(w)], rtol=1e-6, atol=1e-7)
    modes = modal(s, n_modes=len(w))
    np.testing.assert_allclose(np.sort(modes.natural_frequency_hz) * TWO_PI, w, rtol=1e-12)


# ------------------------------------------------------------------------------- Jeffcott

# Table 4.1 (nondimensional): ω_r = 1, ζ_r = 0.05, ζ_s = 0.07, γ_m = 0.5, γ_k = 2, γ_c = 20
W_R, ZETA_R, ZETA_S, GAMMA_M, GAMMA_K, GAMMA_C = 1.0, 0.05, 0.07, 0.5, 2.0, 20.0
# the shipped damping set to zero, with the contact link inserted as elements[0]
JEFFCOTT_UNDAMPED = ["elements[2].c=0", "elements[3].cy=0", "elements[3].cz=0"]


def test_jeffcott_parameters():
    """The assembled matrices are the seed's eqs 2.12-2.15 with Table 4.1's values."""
    model, s = load("jeffcott_4dof")
    assert s.n == 4
    r = [s.index(1, "uy"), s.index(1, "uz")]
    st = [s.index(2, "uy"), s.index(2, "uz")]
    M, C, K = s.M.toarray(), s.C.toarray(), s.K.toarray()
    m_r, m_s = M[r[0], r[0]], M[st[0], st[0]]
    k_r, k_s = K[r[0], r[0]], K[st[0], st[0]]
    c_r, c_s = C[r[0], r[0]], C[st[0], st[0]]
    w_s_hybrid = math.sqrt(k_s / m_r)  # the seed's ω_s² = k_s/m_r ≡ γ_k ω_r²
    # 1e-15: the YAML values are these numbers to double precision
    assert math.isclose(math.sqrt(k_r / m_r), W_R, rel_tol=1e-15)
    assert math.isclose(m_s / m_r, GAMMA_M, rel_tol=1e-15)
    assert math.isclose(k_s / k_r, GAMMA_K, rel_tol=1e-15)
    assert math.isclose(w_s_hybrid, math.sqrt(GAMMA_K) * W_R, rel_tol=1e-15)
    assert math.isclose(W_R * c_r / (2 * k_r), ZETA_R, rel_tol=1e-15)
    assert math.isclose(w_s_hybrid * c_s / (2 * k_s), ZETA_S, rel_tol=1e-15)
    # isotropic: the same in y and z, nothing coupling rotor and stator without contact
    assert M[r[1], r[1]] == m_r and K[st[1], st[1]] == k_s and C[st[1], st[1]] == c_s
    assert np.count_nonzero(K - np.diag(np.diag(K))) == 0
    # unbalance: Ω² m_r ε_m e^{iΩt} with m_r |ε_m| = 1, ε_m = e^{iπ/2}
    (u,) = model.unbalances
    assert u.node == 1 and u.me == 1.0 and math.isclose(u.phase, math.pi / 2, rel_tol=1e-15)
    F = s.unbalance_amplitude(1.0)
    # 1e-15: exp(iπ/2) in floating point
    np.testing.assert_allclose(F[r], [1j, 1.0], atol=1e-15)
    assert model.reference_speed == 1.0 and model.speed_range == (0.0, 3.0)
    assert set(model.outputs) == {"rotor", "stator"}


def test_jeffcott_uncoupled_modes():
    """Without contact: rotor at ω_r = 1 with ζ_r = 0.05, stator at its own sqrt(k_s/m_s) = 2
    with ζ = ζ_s sqrt(m_r/m_s) (the seed's hybrid ζ_s refers to m_r)."""
    _, s = load("jeffcott_4dof")
    w, zeta, V = eigen(s)
    # 1e-10: exact 1-DOF arithmetic, |λ| = sqrt(k/m) for any damping
    np.testing.assert_allclose(w, [1.0, 1.0, 2.0, 2.0], rtol=1e-10)
    np.testing.assert_allclose(zeta[:2], ZETA_R, rtol=1e-10)
    np.testing.assert_allclose(zeta[2:], ZETA_S * math.sqrt(1 / GAMMA_M), rtol=1e-10)
    # which is which: rotor modes have no stator motion and vice versa (1e-12: exactly 0)
    assert np.all(participation(V[:, :2], s, 2) < 1e-12)
    assert np.all(participation(V[:, 2:], s, 1) < 1e-12)


def _jeffcott_linked(gc, damped=False):
    link = f"{{type: bearing, name: contact, nodes: [1, 2], k: {gc!r}}}"
    return load("jeffcott_4dof", extra_element=link,
                overrides=None if damped else JEFFCOTT_UNDAMPED)[1]


def test_jeffcott_contact_in_phase_mode():
    """Full annular rub, linearised (eq 2.16 without friction, c_c = 0): contact stiffness
    γ_c k_r as a spring between rotor and stator. The in-phase frequency is the exact 2-DOF
    root; at γ_c = 20 it lies 0.82 % below eq 2.17's ω_rs = ω_r sqrt((1+γ_k)/(1+γ_m)) = sqrt(2),
    which assumes a rigid contact (δ = 0)."""
    s = _jeffcott_linked(GAMMA_C)
    w, _, V = eigen(s)
    exact = in_phase_2dof(GAMMA_M, GAMMA_K, GAMMA_C)
    assert math.isclose(exact, math.sqrt((65 - math.sqrt(3729)) / 2), rel_tol=1e-14)
    # 1e-10: a 2×2 eigenproblem against its closed form
    assert math.isclose(w[0], exact, rel_tol=1e-10)
    # in phase: the stator follows the rotor, (1 + γ_c − ω²)/γ_c = 0.95 of its motion
    # (1e-8: eigenvector accuracy, an undamped mode has a real shape)
    ratio = follow_ratio(V, s, 1, 2)
    assert math.isclose(ratio.real, (1 + GAMMA_C - exact ** 2) / GAMMA_C, rel_tol=1e-8)
    assert abs(ratio.imag) < 1e-8
    w_rs = W_R * math.sqrt((1 + GAMMA_K) / (1 + GAMMA_M))  # eq 2.17
    diff = 1 - w[0] / w_rs
    # the finite contact stiffness lowers ω_rs by 0.82 % (1e-12: the same closed form)
    assert math.isclose(diff, 1 - exact / w_rs, abs_tol=1e-12)
    assert 0.0081 < diff < 0.0083  # 0.822 %: what the model files and the report quote


@pytest.mark.parametrize("gc, tol", [(1e3, 1e-3), (1e6, 1e-5)])
def test_jeffcott_stiff_contact_tends_to_eq_2_17(gc, tol):
    """γ_c → ∞: the in-phase frequency tends to eq 2.17's ω_rs = sqrt(2) like 1/γ_c."""
    s = _jeffcott_linked(gc)
    w, _, _ = eigen(s)
    # 1e-9: closed form vs eigen-solver with the contact mode 1e3 times stiffer
    assert math.isclose(w[0], in_phase_2dof(GAMMA_M, GAMMA_K, gc), rel_tol=1e-9)
    # tol: the O(1/γ_c) gap to the rigid-contact limit (0.82 % at γ_c = 20, 1.7e-4 at 1e3,
    # 1.7e-7 at 1e6)
    assert abs(w[0] / math.sqrt(2.0) - 1) < tol


def test_jeffcott_damped_contact_close_to_undamped():
    """With the shipped damping the in-phase mode keeps its frequency: |λ| within 0.1 % of
    the undamped value (damping ratios of 5-7 % shift |λ| only at second order)."""
    w_d, zeta, _ = eigen(_jeffcott_linked(GAMMA_C, damped=True))
    w_u, _, _ = eigen(_jeffcott_linked(GAMMA_C))
    assert abs(w_d[0] / w_u[0] - 1) < 1e-3
    assert 0.03 < zeta[0] < 0.1


# ------------------------------------------------------------------------------- free-free shaft

def test_free_free_shaft():
    """1 m × 12 mm steel, 20 Timoshenko elements, free-free: six rigid-body modes, then the
    bending pairs at 55.50, 152.9, 299.4, 494.4, 737.5 Hz."""
    model, s = load("rig_shaft_free_free")
    beams = [e for e in model.elements if e.type_name == "timoshenko_beam"]
    assert len(beams) == 20
    assert not model.constraints
    M, K = s.M.toarray(), s.K.toarray()
    w2 = sl.eigh(K, M, eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / TWO_PI
    # rigid-body modes: zero up to round-off (1e-2 Hz against 55 Hz: eigh of K ~ 1e8 scale)
    assert np.all(f[:6] < 1e-2) and f[6] > 50
    bending = f[6:16]
    np.testing.assert_allclose(bending[0::2], bending[1::2], rtol=1e-9)  # y/z pairs
    fb = bending[0::2]
    # ROSS 2.3.0, same mesh and Cowper's κ (shared/design/PEERS.md): 5e-5, its values are
    # printed to 5 significant digits
    np.testing.assert_allclose(fb, [55.504, 152.89, 299.44, 494.39, 737.49], rtol=5e-5)
    # Euler–Bernoulli closed form: Timoshenko is lower by shear and rotary inertia, by less
    # than 0.5 % up to the 5th mode of this slender shaft (L/d = 83)
    A, I = math.pi * 0.006 ** 2, math.pi * 0.012 ** 4 / 64
    bl = np.array([4.730040745, 7.853204624, 10.99560784, 14.13716549, 17.27875966])
    f_eb = bl ** 2 * math.sqrt(211e9 * I / (7810 * A)) / TWO_PI
    assert np.all(fb < f_eb) and np.all(fb > 0.995 * f_eb)
    # shaft mass 0.883 kg (seed 7.2: density from the weighed shaft)
    trans = [i for i, (_, d) in enumerate(s.dofs) if d == "uy"]
    assert math.isclose(M[np.ix_(trans, trans)].sum(), 7810 * A * 1.0, rel_tol=1e-12)


# ------------------------------------------------------------------------------- rig set-ups

# Tables 6.1 and 6.2: m_r [kg], m_s [kg], ω_r [Hz], ω_s [Hz], γ_m, γ_s, ≈ ω_rs [Hz]
RIG = {
    "A": (3.3, 6.6, 17.1, 24.0, 2.0, 4.0, 22.0),
    "B": (5.4, 6.6, 13.3, 24.0, 1.2, 4.0, 20.0),
    "C": (7.5, 6.6, 11.3, 24.0, 0.9, 4.0, 18.0),
    "D": (3.3, 6.6, 17.1, 9.2, 2.0, 0.6, 12.0),
    "E": (5.4, 6.6, 13.3, 9.2, 1.2, 0.6, 11.0),
    "F": (7.5, 6.6, 11.3, 9.2, 0.9, 0.6, 10.0),
}
DISC, STATOR = 19, 101


def _rig_modes(setup, link_factor=None):
    m_r, _, f_r = RIG[setup][:3]
    extra = None
    if link_factor is not None:
        k_r = m_r * (TWO_PI * f_r) ** 2
        extra = (f"{{type: bearing, name: contact, nodes: [{DISC}, {STATOR}], "
                 f"k: {link_factor * k_r!r}}}")
    model, s = load(f"rig_setup_{setup}", extra_element=extra)
    return model, s, eigen(s)


def test_rig_tables_consistent():
    """The tables' own numbers: γ_m = m_s/m_r, γ_s = k_s/k_r with k = m (2π f)² and f_s the
    stator's OWN frequency sqrt(k_s/m_s) (the hybrid sqrt(k_s/m_r) of eq 2.14 would give
    34 Hz for A), and ω_rs ≈ eq 2.17. Tolerances: the tables' rounding (2 significant digits
    for γ, 0.1 Hz for f)."""
    for s, (m_r, m_s, f_r, f_s, g_m, g_s, f_rs) in RIG.items():
        k_r, k_s = m_r * (TWO_PI * f_r) ** 2, m_s * (TWO_PI * f_s) ** 2
        assert abs(m_s / m_r - g_m) <= 0.05, s
        assert abs(k_s / k_r / g_s - 1) <= 0.04, s  # A: 3.94, D: 0.58
        f_217 = math.sqrt((k_r + k_s) / (m_r + m_s)) / TWO_PI
        assert abs(f_217 / f_rs - 1) <= 0.04, s  # F: 10.37 vs "≈ 10"
    # the same rotor in all set-ups (only the disc weights change, seed 5.1): k_r = 37.7-38.1
    # kN/m, within the tables' rounding (1.1 %)
    k = [m_r * (TWO_PI * f_r) ** 2 for m_r, _, f_r, *_ in RIG.values()]
    assert max(k) / min(k) < 1.015


@pytest.mark.parametrize("setup", sorted(RIG))
def test_rig_uncoupled(setup):
    """Rotor 1st bending frequency = ω_r, modal mass at the disc ≈ m_r; stator = ω_s."""
    m_r, m_s, f_r, f_s = RIG[setup][:4]
    model, s, (w, zeta, V) = _rig_modes(setup)
    assert set(model.outputs) == {"rotor", "stator"}
    assert model.outputs["rotor"].node == DISC and model.outputs["stator"].node == STATOR
    p_disc, p_stat = participation(V, s, DISC), participation(V, s, STATOR)
    rotor = [j for j in range(len(w)) if p_stat[j] < 1e-12 and p_disc[j] > 0.1]
    stator = [j for j in range(len(w)) if p_disc[j] < 1e-12 and p_stat[j] > 0.1]
    assert len(stator) == 2  # the stator's y/z pair, uncoupled from the rotor
    j_r = rotor[:2]
    f_rotor, f_stator = w[j_r] / TWO_PI, w[stator] / TWO_PI
    # 2 %: the brief's tolerance; the disc masses were tuned to hit ω_r to 4 digits
    np.testing.assert_allclose(f_rotor, f_r, rtol=2e-2)
    np.testing.assert_allclose(f_stator, f_s, rtol=2e-2)
    # stricter, what the files promise: ω_r to 1e-3 (disc mass rounded to 4 digits), ω_s to
    # 1e-5 (k_s rounded to 5 digits)
    np.testing.assert_allclose(f_rotor, f_r, rtol=1e-3)
    np.testing.assert_allclose(f_stator, f_s, rtol=1e-5)
    # the rotor's 1st mode is its lowest bending mode, and damped as Table 4.1's ζ_r = 0.05
    # (1 %: c_r = 2 ζ_r ω_r m_modal rounded to 4 digits)
    assert set(range(j_r[0])) <= set(stator)  # below it only the stator (D-F)
    np.testing.assert_allclose(zeta[j_r], 0.05, rtol=1e-2)
    np.testing.assert_allclose(zeta[stator], 0.07, rtol=1e-3)  # c_s rounded to 4 digits
    # modal mass at the disc: undamped y-plane rotor mode normalised to 1 at the disc
    ip = [i for i, (n, d) in enumerate(s.dofs) if d in ("uy", "rz") and n != STATOR]
    Mp, Kp = s.M.toarray()[np.ix_(ip, ip)], s.K.toarray()[np.ix_(ip, ip)]
    w2, Vp = sl.eigh(Kp, Mp)
    phi = Vp[:, 0] / Vp[ip.index(s.index(DISC, "uy")), 0]
    m_modal = phi @ Mp @ phi
    # 1e-4: |λ| of the damped mode vs the undamped one (the disc damper is not proportional
    # damping; the shift is of order ζ² times the mode's coupling to the shaft's other modes)
    assert math.isclose(math.sqrt(w2[0]) / TWO_PI, f_rotor[0], rel_tol=1e-4)
    # 3 %: the 650 mm span (on the 25 mm mesh) gives k_r = 37.4 kN/m against the tables'
    # 37.7-38.1 kN/m, so the modal mass is 0.7-1.7 % below m_r
    assert abs(m_modal / m_r - 1) < 0.03, m_modal


@pytest.mark.parametrize("setup", sorted(RIG))
def test_rig_joint_frequency(setup):
    """A stiff linear link (100 k_r) between disc and stator in place of the contact: the
    lowest mode is rotor and stator moving in phase at ω_rs (Tables 6.1, 6.2; eq 2.17)."""
    m_r, m_s, f_r, f_s, _, _, f_rs = RIG[setup]
    model, s, (w, zeta, V) = _rig_modes(setup, link_factor=100.0)
    ratio = follow_ratio(V, s, DISC, STATOR)
    # in phase, and nearly rigidly (the link deflects by ~1/100 of the motion)
    assert abs(ratio - 1) < 0.05, ratio
    f0 = w[0] / TWO_PI
    # 5 %: the tables quote ω_rs rounded to whole Hz ("≈"; eq 2.17 from the tables' own
    # numbers is up to 3.7 % above them, F: 10.37 vs 10)
    assert abs(f0 / f_rs - 1) < 0.05, f0
    # 1 %: against eq 2.17 with the tables' own m_r, k_r, m_s, k_s (the FE modal mass and
    # stiffness at the disc are within 1.7 % of m_r, k_r; the link lowers ω_rs by < 0.2 %)
    k_r, k_s = m_r * (TWO_PI * f_r) ** 2, m_s * (TWO_PI * f_s) ** 2
    f_217 = math.sqrt((k_r + k_s) / (m_r + m_s)) / TWO_PI
    assert abs(f0 / f_217 - 1) < 0.01, (f0, f_217)
