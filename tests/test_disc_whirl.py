"""Forward and backward whirl of a rigid disc on a massless elastic shaft, against closed forms.

The shaft is made of Timoshenko beam elements with ρ = 0 (exactly massless, so the disc carries
all the inertia); its stiffness is the exact Timoshenko stiffness, so closed forms that include
the shear flexibility are exact references. Axial and torsional DOFs are constrained (the
lateral problem only); supports are rigid pins (uy = uz = 0).

The FE side solves the first-order pencil  [[0, I], [−K, −(C + ΩG)]] x = λ [[I, 0], [0, M]] x
with scipy.linalg.eig (M is singular on the massless nodes: those eigenvalues are infinite and
dropped). The whirl direction of a mode λ = iω, ω > 0, at the disc node: forward if
|φy + iφz| > |φy − iφz| (and likewise for the tilt ry + i rz); for this isotropic rotor every
non-degenerate mode is a pure circular whirl, so the other part vanishes to round-off.

Disc equations (per unit spin Ω about x, ψ = rz − i ry the tilt in the complex plane of
r = uy + i uz):  m r'' + k₁₁ r + k₁₂ ψ = 0,  Id ψ'' − i Ip Ω ψ' + k₁₂ r + k₂₂ ψ = 0. With e^{iωt}:
(k₁₁ − m ω²)(k₂₂ − Id ω² + Ip Ω ω) − k₁₂² = 0, a quartic whose positive roots are forward and
negative roots backward whirl.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from windmill_fe import Material, Model, Node, Spool, assemble
from windmill_fe.element import AssemblyContext
from windmill_fe_elements.beam import TimoshenkoBeam, cowper_circular
from windmill_fe_elements.disc import Disc

MASSLESS = Material("massless steel", E=211e9, rho=0.0, nu=0.3)
D = 0.025  # shaft diameter [m]
# FE vs closed form: both exact for a massless Timoshenko shaft; what is left is eigen-solver
# round-off (measured ≤ 1e-12). The brief's 1e-6 is loose; 1e-9 still leaves a wide margin.
RTOL = 1e-9
# a non-degenerate mode of an isotropic rotor is a pure circular whirl: the opposite
# component is round-off (measured ≤ 1e-12 of the whirl amplitude)
PURE = 1e-6


def shaft_section(d=D, mat=MASSLESS):
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    return mat.E * I, cowper_circular(mat.nu, 0.0) * mat.G * A  # EI, κGA


def rotor(xs, disc_node, supports, m, Ip, Id) -> Model:
    """Massless spinning shaft through stations ``xs``, a disc at ``disc_node``, pins at
    ``supports``; axial and torsional DOFs constrained."""
    n = len(xs) - 1
    model = Model(name="disc on massless shaft",
                  nodes={i: Node(i, (float(x), 0.0, 0.0)) for i, x in enumerate(xs)},
                  materials={MASSLESS.name: MASSLESS}, spools={"rotor": Spool("rotor")})
    model.elements = [TimoshenkoBeam({"nodes": [i, i + 1], "material": MASSLESS,
                                      "outer_diameter": D}, name=f"shaft{i}", spool="rotor")
                      for i in range(n)]
    model.elements.append(Disc({"node": disc_node, "mass": m, "Ip": Ip, "Id": Id},
                               name="disc", spool="rotor"))
    model.constraints = ([(i, d) for i in range(n + 1) for d in ("ux", "rx")]
                         + [(s, d) for s in supports for d in ("uy", "uz")])
    return model


def whirl_modes(system, speed):
    """Finite eigenvalues with Im λ > 0 (sorted by ω = Im λ) and their displacement parts."""
    M, C, K, G = (a.toarray() for a in system.matrices_at(speed))
    n = system.n
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -(C + speed * G)]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam, V = sla.eig(A, B)
    # massless DOFs give infinite (or ~1e16, QZ round-off) eigenvalues; disc modes are < 1e4
    keep = np.isfinite(lam) & (np.abs(lam) < 1e8) & (lam.imag > 0)
    lam, V = lam[keep], V[:n, keep]
    order = np.argsort(lam.imag)
    return lam[order], V[:, order]


def whirl_parts(system, phi, node, ell):
    """(forward, backward) amplitudes of mode shape φ at ``node``: translation r = uy + i uz and
    tilt ry + i rz (weighted by the length ``ell``) for a mode e^{iωt}, ω > 0."""
    g = lambda d: phi[system.index(node, d)]  # noqa: E731
    fwd = np.hypot(abs(g("uy") + 1j * g("uz")), ell * abs(g("ry") + 1j * g("rz")))
    bwd = np.hypot(abs(g("uy") - 1j * g("uz")), ell * abs(g("ry") - 1j * g("rz")))
    return fwd, bwd


def condensed_stiffness(system, node):
    """Static condensation of the FE stiffness onto the lateral DOFs of ``node`` (uy, uz, ry,
    rz): the shaft's exact stiffness seen by the disc. Uses K only."""
    K = system.K.toarray()
    master = [system.index(node, d) for d in ("uy", "uz", "ry", "rz")]
    slave = np.setdiff1d(np.arange(system.n), master)
    Kms = K[np.ix_(master, slave)]
    return K[np.ix_(master, master)] - Kms @ np.linalg.solve(K[np.ix_(slave, slave)], Kms.T)


def quartic_roots(k11, k12, k22, m, Ip, Id, speed):
    """Roots ω of (k₁₁ − mω²)(k₂₂ − Idω² + IpΩω) − k₁₂² = 0: > 0 forward, < 0 backward."""
    coef = [m * Id, -m * Ip * speed, -(m * k22 + Id * k11), k11 * Ip * speed,
            k11 * k22 - k12 ** 2]
    r = np.roots(coef)
    assert np.all(np.abs(r.imag) <= 1e-9 * np.abs(r)), "undamped gyroscopic roots must be real"
    return np.sort(r.real)


# ------------------------------------------------------------------------------ mid-span disc

def test_midspan_disc_translation_and_tilt_decouple():
    """Disc at the middle of a pinned-pinned massless shaft: translation ω = √(k/m) at every
    speed, k = 1/(L³/48EI + L/4κGA); tilt Id ω² ∓ Ip Ω ω − k_θ = 0, k_θ = 1/(L/12EI + 1/κGAL)
    (a mid-span moment M on a pinned-pinned beam: θ = ML/12EI by bending, M/(κGA L) by the
    constant shear force M/L). Speeds 0 … 3 × the first critical √(k/m) (Ip > Id: no forward
    tilt critical)."""
    L, n = 0.8, 8
    m, Ip, Id = 15.0, 0.12, 0.065
    EI, kGA = shaft_section()
    k = 1.0 / (L ** 3 / (48 * EI) + L / (4 * kGA))
    k_theta = 1.0 / (L / (12 * EI) + 1.0 / (kGA * L))
    system = assemble(rotor(np.linspace(0, L, n + 1), n // 2, (0, n), m, Ip, Id))
    mid = n // 2
    w_t = np.sqrt(k / m)
    ell = np.sqrt(Id / m)
    for speed in np.linspace(0.0, 3.0 * w_t, 13):
        s = np.sqrt((Ip * speed) ** 2 + 4 * Id * k_theta)
        w_f, w_b = (Ip * speed + s) / (2 * Id), (s - Ip * speed) / (2 * Id)
        lam, V = whirl_modes(system, speed)
        assert len(lam) == 4, f"expected 4 disc modes, found {len(lam)} at Ω = {speed:.1f}"
        assert_allclose(lam.real, 0.0, atol=1e-9 * w_t)  # undamped: purely imaginary
        assert_allclose(lam.imag, np.sort([w_t, w_t, w_f, w_b]), rtol=RTOL,
                        err_msg=f"whirl frequencies at Ω = {speed:.2f} rad/s")
        for j, w in enumerate(lam.imag):
            phi = V[:, j]
            trans = np.abs([phi[system.index(mid, d)] for d in ("uy", "uz")]).max()
            tilt = ell * np.abs([phi[system.index(mid, d)] for d in ("ry", "rz")]).max()
            # matching a mode to a closed-form frequency: 1e-6 is far above the 1e-12 agreement
            # and far below the gaps between distinct frequencies
            if abs(w / w_t - 1) < 1e-6:
                # symmetric shaft: translation modes carry no tilt at mid-span (round-off)
                assert tilt < 1e-8 * trans, "translation mode with tilt"
                continue  # forward and backward translation are degenerate: no direction
            assert trans < 1e-8 * tilt, "tilt mode with translation at mid-span"
            if speed == 0.0:
                continue  # Ω = 0: forward and backward tilt are degenerate too
            fwd, bwd = whirl_parts(system, phi, mid, ell)
            if abs(w / w_f - 1) < 1e-6:
                assert bwd < PURE * fwd, f"ω_f = {w:.2f} rad/s is not forward whirl"
            else:
                assert abs(w / w_b - 1) < 1e-6
                assert fwd < PURE * bwd, f"ω_b = {w:.2f} rad/s is not backward whirl"


# ------------------------------------------------------------------------------ overhung disc

def _overhung():
    Lb, a = 0.6, 0.25  # bearing span and overhang [m]
    xs = np.concatenate([np.linspace(0, Lb, 7), Lb + np.linspace(0, a, 4)[1:]])
    return Lb, a, xs, len(xs) - 1, (0, 6)


def test_overhung_shaft_condensed_stiffness_matches_beam_theory():
    """The reference stiffness of the overhung test (static condensation of the FE K onto the
    disc) against the overhang flexibility by unit loads, bending + shear:
    F_PP = a²(L+a)/3EI + a(L+a)/(κGA L), F_PM = a(2L+3a)/6EI + a/(κGA L),
    F_MM = (L+3a)/3EI + 1/(κGA L). y and z planes equal, (uz, ry) with the sign of θy = −w'."""
    Lb, a, xs, tip, sup = _overhung()
    EI, kGA = shaft_section()
    system = assemble(rotor(xs, tip, sup, 1.0, 0.1, 0.05))
    Kc = condensed_stiffness(system, tip)  # on (uy, uz, ry, rz)
    F = np.array([[a ** 2 * (Lb + a) / (3 * EI) + a * (Lb + a) / (kGA * Lb),
                   a * (2 * Lb + 3 * a) / (6 * EI) + a / (kGA * Lb)],
                  [a * (2 * Lb + 3 * a) / (6 * EI) + a / (kGA * Lb),
                   (Lb + 3 * a) / (3 * EI) + 1 / (kGA * Lb)]])
    Kxy = np.linalg.inv(F)  # on (uy, rz)
    expect = np.zeros((4, 4))
    expect[np.ix_([0, 3], [0, 3])] = Kxy
    expect[np.ix_([1, 2], [1, 2])] = Kxy * np.array([[1, -1], [-1, 1]])  # (uz, −ry) ~ (uy, rz)
    # exact element stiffness, condensation by a direct solve: round-off (cond(K) ~ 1e6)
    assert_allclose(Kc, expect, rtol=0, atol=1e-9 * np.abs(expect).max())


def test_overhung_disc_whirl_vs_condensed_quartic():
    """Overhung disc (translation and tilt couple): forward and backward whirl frequencies vs the
    roots of the 2×2 complex determinant built from the condensed shaft stiffness, over
    0 … 3 × the first forward critical speed, with the direction of every mode checked."""
    Lb, a, xs, tip, sup = _overhung()
    m, Ip, Id = 8.0, 0.2, 0.11
    system = assemble(rotor(xs, tip, sup, m, Ip, Id))
    Kc = condensed_stiffness(system, tip)
    k11, k12, k22 = Kc[0, 0], Kc[0, 3], Kc[3, 3]
    # isotropic: the z plane mirrors the y plane and the planes do not couple (round-off)
    assert_allclose([Kc[1, 1], Kc[1, 2], Kc[2, 2]], [k11, -k12, k22], rtol=1e-12)
    assert_allclose(Kc[np.ix_([0, 3], [1, 2])], 0.0, atol=1e-12 * abs(k11))
    # first forward critical: ω = Ω in the quartic -> (k11 − mΩ²)(k22 − (Id − Ip)Ω²) = k12²
    c2 = np.roots([m * (Id - Ip), -(m * k22 + (Id - Ip) * k11), k11 * k22 - k12 ** 2])
    crit = np.sqrt(np.min(c2[c2 > 0].real))
    ell = np.sqrt(Id / m)
    for speed in np.linspace(0.0, 3.0 * crit, 13):
        roots = quartic_roots(k11, k12, k22, m, Ip, Id, speed)
        lam, V = whirl_modes(system, speed)
        assert len(lam) == 4
        assert_allclose(lam.real, 0.0, atol=1e-9 * crit)  # undamped: QZ round-off only
        if speed == 0.0:  # forward and backward coincide: two double frequencies
            assert_allclose(lam.imag, np.sort(np.abs(roots)), rtol=RTOL)
            continue
        fwd, bwd = [], []
        for j in range(4):
            f, b = whirl_parts(system, V[:, j], tip, ell)
            assert min(f, b) < PURE * max(f, b), f"mode {j} is not a circular whirl"
            (fwd if f > b else bwd).append(lam[j].imag)
        assert_allclose(np.sort(fwd), roots[roots > 0], rtol=RTOL,
                        err_msg=f"forward whirl at Ω = {speed:.2f} rad/s")
        assert_allclose(np.sort(bwd), np.sort(-roots[roots < 0]), rtol=RTOL,
                        err_msg=f"backward whirl at Ω = {speed:.2f} rad/s")
    # the gyroscopic effect is real here: the tilt-dominated pair splits by tens of percent
    top = quartic_roots(k11, k12, k22, m, Ip, Id, 3.0 * crit)
    assert top[-1] / -top[0] > 1.2


# ------------------------------------------------------------------------------ shaft gyroscopics

@pytest.mark.parametrize("inner", [0.0, 0.03])
def test_spinning_shaft_gyroscopic_sign_matches_disc(inner):
    """A spinning beam element tilted rigidly about its centre has the gyroscopic coupling of a
    disc of polar inertia ρ Ip_section L: Φᵀ G Φ = ρ(Iy + Iz)L [[0, 1], [−1, 0]] on (θy, θz),
    the disc's [[0, Ip], [−Ip, 0]] on (ry, rz) — so shaft and disc whirl the same way."""
    mat = Material("steel", E=211e9, rho=7810.0, nu=0.3)
    L, do = 0.2, 0.05
    xyz = {1: (0.1, 0.0, 0.0), 2: (0.1 + L, 0.0, 0.0)}
    beam = TimoshenkoBeam({"nodes": [1, 2], "material": mat, "outer_diameter": do,
                           "inner_diameter": inner}, spool="rotor")
    ctx = AssemblyContext(lambda ids: np.array([xyz[int(i)] for i in np.atleast_1d(ids)]),
                          lambda s: 1.0)
    G = beam.matrices(ctx).G
    c = 0.5 * (np.array(xyz[1]) + np.array(xyz[2]))
    Phi = np.zeros((12, 2))
    for k, n in enumerate((1, 2)):
        arm = np.array(xyz[n]) - c
        for j, axis in enumerate((1, 2)):  # rotation about y, about z
            e = np.eye(3)[axis]
            Phi[6 * k:6 * k + 3, j] = np.cross(e, arm)
            Phi[6 * k + 3 + axis, j] = 1.0
    Ip_equiv = mat.rho * np.pi * (do ** 4 - inner ** 4) / 32 * L
    disc = Disc({"node": 1, "mass": 1.0, "Ip": Ip_equiv, "Id": 1.0}).matrices(ctx).G
    # Gauss quadrature of polynomials: round-off only
    assert_allclose(Phi.T @ G @ Phi, disc[4:, 4:], rtol=1e-12, atol=1e-14 * Ip_equiv)
