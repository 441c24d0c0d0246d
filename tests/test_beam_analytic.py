"""Timoshenko beam element against closed-form and exact beam-theory solutions.

References (all computed here, none from the element):
- Euler–Bernoulli free-free: cos βL cosh βL = 1 (β_n L = 4.7300, 7.8532, 10.9956, 14.1372, 17.2788),
  f = (βL)² / (2π L²) √(EI / ρA);
- exact Timoshenko (and Rayleigh, Euler–Bernoulli) free-free frequencies: roots of the
  characteristic determinant of κGA(w'' − ψ') + ρAω² w = 0, EIψ'' + κGA(w' − ψ) + ρIω² ψ = 0 with
  free ends (ψ' = 0, w' − ψ = 0), split into symmetric and antisymmetric modes, by brentq;
- pinned-pinned Timoshenko: w = sin kx, ψ = cos kx, k = nπ/L gives the closed-form quadratic
  ρ²AI ω⁴ − (ρA EI k² + ρA κGA + ρI κGA k²) ω² + κGA EI k⁴ = 0 (lower root);
- static cantilever tip deflection P L³/(3EI) + P L/(κGA) and the rigid-body inertia of a bar.

Shear coefficient: Cowper's κ (0.886 for a solid circle, ν = 0.3), as the element uses.

Convergence, as measured (see the convergence tests): without shear the element is a cubic
Hermite beam and frequencies converge as O(h⁴). With shear its interpolation (exact static
shape functions, Friedman–Kosmatka/Nelson, as in ROSS) has a constant shear strain per element,
so the frequency error carries an extra O(h²) term proportional to the shear flexibility: tiny
for a slender shaft at coarse meshes, dominant once h is small or the beam is thick.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from windmill_fe import Material, Model, Node, assemble
from windmill_fe_elements.beam import TimoshenkoBeam, cowper_circular

STEEL = Material("steel", E=211e9, rho=7810.0, nu=0.3)
L_SHAFT, D_SHAFT = 1.0, 0.012  # the seed's 1 m × Ø12 mm updating shaft (section 7.2)
BETA_L = np.array([4.7300, 7.8532, 10.9956, 14.1372, 17.2788])  # free-free EB, tabulated


def section(d, mat=STEEL):
    """(EI, ρA, ρI, κGA) of a solid circular section."""
    A, I = np.pi * d ** 2 / 4, np.pi * d ** 4 / 64
    return mat.E * I, mat.rho * A, mat.rho * I, cowper_circular(mat.nu, 0.0) * mat.G * A


# ------------------------------------------------------------------------------ references

def _wavenumbers(w, EI, rhoA, rhoI, kGA):
    """a², −b² roots of the characteristic quadratic in s = k² (divided by κGA, so that
    κGA = inf gives the Rayleigh beam and ρI = 0 as well the Euler–Bernoulli beam), and
    q = ρAω²/κGA. Below the cut-off frequency √(κGA/ρI) one root is positive, one negative."""
    ik = 0.0 if kGA is None else 1.0 / kGA
    c2, c1 = EI, rhoI * w * w + rhoA * w * w * EI * ik
    c0 = rhoA * w * w * (rhoI * w * w * ik - 1.0)
    disc = np.sqrt(c1 * c1 - 4 * c2 * c0)
    s1, s2 = -2 * c0 / (c1 + disc), (-c1 - disc) / (2 * c2)  # no cancellation
    return np.sqrt(s1), np.sqrt(-s2), rhoA * w * w * ik


def free_free_exact(n_modes, L, EI, rhoA, rhoI=0.0, kGA=None):
    """First ``n_modes`` flexible free-free bending frequencies [rad/s] of a uniform beam.

    Solution about the mid-span ξ = x − L/2: w = C₁ cosh aξ + C₂ sinh aξ + C₃ cos bξ + C₄ sin bξ,
    with ψ from ψ' = w'' + q w. Free ends: ψ' = 0 (moment) and w' − ψ = 0 (shear force), at
    ξ = L/2 for symmetric (cosh, cos) and antisymmetric (sinh, sin) modes separately; the shear
    row is divided by q and the cosh/sinh column by cosh(aL/2) to keep the determinants O(1).
    """
    h = L / 2

    def d_sym(w):
        a, b, q = _wavenumbers(w, EI, rhoA, rhoI, kGA)
        return ((a * a + q) * (-np.sin(b * h) / b)
                - (q - b * b) * np.cos(b * h) * (-np.tanh(a * h) / a))

    def d_anti(w):
        a, b, q = _wavenumbers(w, EI, rhoA, rhoI, kGA)
        return ((a * a + q) * np.tanh(a * h) * (np.cos(b * h) / b)
                - (q - b * b) * np.sin(b * h) * (-1.0 / a))

    # Euler–Bernoulli bounds the frequencies from above; search a little beyond its last one
    w_eb = (BETA_L[-1] + np.pi * max(0, n_modes - 5) + 1.0) ** 2 / L ** 2 * np.sqrt(EI / rhoA)
    grid = np.linspace(1e-3 * w_eb, w_eb, 6000)
    roots = []
    for f in (d_sym, d_anti):
        v = np.array([f(w) for w in grid])
        for i in np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]:
            roots.append(brentq(f, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15))
    roots = np.sort(roots)
    assert len(roots) >= n_modes
    return roots[:n_modes]


def free_free_euler_bernoulli(n_modes, L, EI, rhoA):
    """Closed form ω_n = (β_n L)² / L² √(EI/ρA), β_n L the roots of cos x cosh x = 1."""
    bl = np.array([brentq(lambda x: np.cos(x) * np.cosh(x) - 1.0, g - 0.1, g + 0.1, xtol=1e-15)
                   for g in (np.arange(1, n_modes + 1) + 0.5) * np.pi])
    return bl ** 2 / L ** 2 * np.sqrt(EI / rhoA)


def pinned_pinned_exact(n_modes, L, EI, rhoA, rhoI, kGA):
    """Closed-form pinned-pinned Timoshenko frequencies [rad/s] (lower root of the quadratic)."""
    k = np.arange(1, n_modes + 1) * np.pi / L
    a = rhoA * rhoI
    b = rhoA * EI * k ** 2 + rhoA * kGA + rhoI * kGA * k ** 2
    c = kGA * EI * k ** 4
    return np.sqrt(2 * c / (b + np.sqrt(b * b - 4 * a * c)))


# ------------------------------------------------------------------------------ FE models

def shaft(n, L=L_SHAFT, d=D_SHAFT, mat=STEEL, constraints=(), **flags) -> Model:
    """n equal Timoshenko elements along x."""
    m = Model(name=f"shaft{n}", nodes={i: Node(i, (i * L / n, 0.0, 0.0)) for i in range(n + 1)},
              materials={mat.name: mat})
    m.elements = [TimoshenkoBeam({"nodes": [i, i + 1], "material": mat, "outer_diameter": d,
                                  **flags}, name=f"beam{i}") for i in range(n)]
    m.constraints = list(constraints)
    return m


def planar(n, pinned=False):
    """Constraints keeping the x–y bending plane only (v, θz), optionally pinned ends."""
    out = [(i, dof) for i in range(n + 1) for dof in ("ux", "uz", "rx", "ry")]
    if pinned:
        out += [(0, "uy"), (n, "uy")]
    return out


def eig(model):
    """Undamped, non-spinning: K φ = ω² M φ. Returns (ω² sorted, mode shapes, system)."""
    system = assemble(model)
    w2, V = sla.eigh(system.K.toarray(), system.M.toarray())
    return w2, V, system


def _fitted_order(ns, errs):
    return np.polyfit(np.log(1.0 / np.asarray(ns, float)), np.log(np.abs(errs)), 1)[0]


# ------------------------------------------------------------------------------ free-free shaft

def test_characteristic_determinant_reduces_to_euler_bernoulli():
    """The reference solver itself: with κGA = ∞ and ρI = 0 it must give cos βL cosh βL = 1, and
    the tabulated β_n L agree with the precise roots to their 4 decimals."""
    EI, rhoA, rhoI, kGA = section(D_SHAFT)
    # both are root-finds to ~1e-14 of the same equation
    assert_allclose(free_free_exact(5, L_SHAFT, EI, rhoA),
                    free_free_euler_bernoulli(5, L_SHAFT, EI, rhoA), rtol=1e-12)
    bl = np.sqrt(free_free_euler_bernoulli(5, 1.0, 1.0, 1.0))
    assert_allclose(bl, BETA_L, atol=5e-5, rtol=0)  # table rounded to 4 decimals


def test_free_free_shaft_20_timoshenko_elements():
    """Ø12 mm × 1 m steel, 20 elements, all six DOFs per node: six rigid modes at 0, then five
    degenerate (y, z) bending pairs. Measured errors vs the exact Timoshenko values: 0.00035,
    0.0027, 0.010, 0.027, 0.060 %; vs Euler–Bernoulli −0.036 … −0.47 % (shear + rotary inertia)."""
    n = 20
    w2, V, system = eig(shaft(n))
    EI, rhoA, rhoI, kGA = section(D_SHAFT)
    w_t = free_free_exact(5, L_SHAFT, EI, rhoA, rhoI, kGA)
    w_eb = BETA_L ** 2 / L_SHAFT ** 2 * np.sqrt(EI / rhoA)  # the tabulated closed form
    w = np.sqrt(np.abs(w2))

    # rigid modes: ω² is zero up to eigh round-off eps·λ_max, i.e. ω ≲ 1e-5 ω₁ here
    assert_allclose(w[:6], 0.0, atol=1e-4 * w_t[0])
    assert w[6] > 0.9 * w_t[0]  # sanity: exactly six near-zero modes, then mode 1

    pairs = w[6:16].reshape(5, 2)
    # y and z bending of an axisymmetric shaft are degenerate: equal to eigh round-off (~1e-11)
    assert_allclose(pairs[:, 1], pairs[:, 0], rtol=1e-9, err_msg="bending pairs not degenerate")
    codes = np.array([d for _, d in system.dofs])
    axial_torsion = np.isin(codes, ("ux", "rx"))
    Mfull = system.M.toarray()
    for j in range(6, 16):
        phi = V[:, j]
        frac = (phi[axial_torsion] @ (Mfull[np.ix_(axial_torsion, axial_torsion)]
                                      @ phi[axial_torsion])) / (phi @ Mfull @ phi)
        # axial/torsion decouple exactly from bending on a straight beam: round-off only
        assert frac < 1e-10, f"mode {j} is not a bending mode (axial/torsion share {frac:.1e})"

    f = pairs[:, 0]
    # Euler–Bernoulli: the shaft is slender (L/d = 83), shear and rotary inertia lower the
    # frequencies by 0.04–0.5 %, the FE error raises them by < 0.06 %
    assert_allclose(f, w_eb, rtol=5e-3, err_msg="vs Euler–Bernoulli closed form")
    # exact Timoshenko: what is left is discretization error, growing with mode number like
    # (β_n h)⁴ plus the element's O(h²) shear term; 0.05 % holds for modes 1–4, mode 5 is at
    # 0.060 % (ROSS's element gives the same 737.49 Hz)
    assert_allclose(f[:4], w_t[:4], rtol=5e-4, err_msg="modes 1-4 vs exact Timoshenko")
    assert_allclose(f[4], w_t[4], rtol=7e-4, err_msg="mode 5 vs exact Timoshenko")
    assert np.all(f > w_t), "Rayleigh–Ritz: FE frequencies bound the exact ones from above"


def test_free_free_euler_bernoulli_element():
    """shear_deformation: false, rotary_inertia: false is a cubic Hermite Euler–Bernoulli
    element: 20 elements match the closed form; measured 0.0002, 0.0016, 0.0062,
    0.017, 0.037 %."""
    n = 20
    w2, _, _ = eig(shaft(n, shear_deformation=False, rotary_inertia=False))
    EI, rhoA, _, _ = section(D_SHAFT)
    w = np.sqrt(np.abs(w2))[6:16].reshape(5, 2)[:, 0]
    # consistent-mass Hermite error ~ (β_n h)⁴/…: 3.6e-4 for mode 5 at h = L/20
    assert_allclose(w, free_free_euler_bernoulli(5, L_SHAFT, EI, rhoA), rtol=5e-4)


@pytest.mark.parametrize("flags,rotary", [
    ({"shear_deformation": False, "rotary_inertia": False}, False),  # Euler–Bernoulli
    ({"shear_deformation": False}, True),  # Rayleigh (rotary inertia, no shear)
])
def test_convergence_order_4_without_shear(flags, rotary):
    """Mode 3 (free-free, x–y plane): error vs the exact solution of the same beam theory,
    n = 8, 16, 32, 64 elements; fitted order 3.93 for both. (n = 4 is pre-asymptotic: mode 3
    spans 1.75 wavelengths over 4 elements, local order 1.9 from 4 to 8 elements.)"""
    EI, rhoA, rhoI, _ = section(D_SHAFT)
    ref = free_free_exact(3, L_SHAFT, EI, rhoA, rhoI if rotary else 0.0)[2]
    ns = (8, 16, 32, 64)
    errs = []
    for n in ns:
        w2, _, _ = eig(shaft(n, constraints=planar(n), **flags))
        errs.append(np.sqrt(w2[2 + 2]) / ref - 1)  # after the 2 planar rigid modes (v, θz)
    errs = np.array(errs)
    assert np.all(errs > 0) and np.all(np.diff(errs) < 0), f"not monotone from above: {errs}"
    # cubic Hermite: curvature error O(h²), so eigenvalue (Rayleigh quotient) error O(h⁴);
    # ±0.3 covers the remaining pre-asymptotic curvature of the log-log line
    assert abs(_fitted_order(ns, errs) - 4.0) < 0.3, f"order {_fitted_order(ns, errs):.2f}"


def test_convergence_with_shear_thick_beam_order_2():
    """Thick pinned-pinned beam (L/d = 5), modes 1 and 2, n = 10 … 80: the element's shear strain
    is constant per element (exact static shape functions), so γ is approximated to O(h) and the
    eigenvalues to O(h²). Measured order 2.00 for both modes."""
    L, d = 0.5, 0.1
    EI, rhoA, rhoI, kGA = section(d)
    ref = pinned_pinned_exact(2, L, EI, rhoA, rhoI, kGA)
    ns = (10, 20, 40, 80)
    errs = np.array([np.sqrt(eig(shaft(n, L=L, d=d, constraints=planar(n, True)))[0][:2]) / ref
                     - 1 for n in ns])
    for j in range(2):
        assert np.all(errs[:, j] > 0) and np.all(np.diff(errs[:, j]) < 0)
        # asymptotic range already at n = 10: successive error ratios are 4.0 ± 0.1
        assert abs(_fitted_order(ns, errs[:, j]) - 2.0) < 0.1, _fitted_order(ns, errs[:, j])


def test_convergence_with_shear_slender_shaft():
    """The slender free-free shaft, mode 3, vs the exact Timoshenko value. Over n = 4 … 32 the
    fitted order is 2.86: the cubic-Hermite O(h⁴) part dominates at coarse meshes, the shear
    O(h²) part at fine ones. Subtracting the Rayleigh element's error (same mesh, same O(h⁴)
    part, no shear) isolates the shear part, which converges at order 2 (measured 1.92 over
    n = 8 … 64), and the total error keeps going to zero (4.5e-6 at n = 64: no bias, e.g. κ)."""
    EI, rhoA, rhoI, kGA = section(D_SHAFT)
    ref_t = free_free_exact(3, L_SHAFT, EI, rhoA, rhoI, kGA)[2]
    ref_r = free_free_exact(3, L_SHAFT, EI, rhoA, rhoI)[2]

    def err(n, ref, **flags):
        w2, _, _ = eig(shaft(n, constraints=planar(n), **flags))
        return np.sqrt(w2[4]) / ref - 1

    coarse = (4, 8, 16, 32)
    e_t = np.array([err(n, ref_t) for n in coarse])
    assert np.all(e_t > 0) and np.all(np.diff(e_t) < 0)
    p = _fitted_order(coarse, e_t)
    # between the two regimes: above the shear term's 2, below the bending term's 4
    assert 2.0 < p < 4.0, f"fitted order {p:.2f}"

    ns = (8, 16, 32, 64)
    e_t = np.array([err(n, ref_t) for n in ns])
    e_r = np.array([err(n, ref_r, shear_deformation=False) for n in ns])
    shear_part = e_t - e_r
    assert np.all(shear_part > 0)
    # the O(h⁴) parts of the two elements differ slightly (their Φ-dependent shape functions),
    # which bends the fit at n = 8: ±0.2 around 2
    assert abs(_fitted_order(ns, shear_part) - 2.0) < 0.2, _fitted_order(ns, shear_part)
    assert e_t[-1] < 1e-5  # measured 4.5e-6: converges to the exact Timoshenko value


# ------------------------------------------------------------------------------ thick beam

def test_simply_supported_thick_beam():
    """L/d = 5 steel beam, pinned-pinned, 40 elements (x–y plane): first three modes vs the
    closed-form Timoshenko frequencies (measured 0.0017, 0.021, 0.080 %), while Euler–Bernoulli
    is 4.7 %, 17 %, 34 % too high: shear and rotary inertia matter."""
    L, d, n = 0.5, 0.1, 40
    EI, rhoA, rhoI, kGA = section(d)
    w2, _, _ = eig(shaft(n, L=L, d=d, constraints=planar(n, pinned=True)))
    w = np.sqrt(w2[:3])
    ref = pinned_pinned_exact(3, L, EI, rhoA, rhoI, kGA)
    # O(h²) shear-strain discretization error (see the convergence test): 8e-4 for mode 3
    assert_allclose(w, ref, rtol=1e-3)
    w_eb = (np.arange(1, 4) * np.pi / L) ** 2 * np.sqrt(EI / rhoA)
    assert np.all(w_eb / ref - 1 > 0.03), f"Euler–Bernoulli only {w_eb / ref - 1} off"
    # and the reference: κGA = ∞ with ρI = 0 must give the Euler–Bernoulli formula back
    assert_allclose(pinned_pinned_exact(3, L, EI, rhoA, 0.0, 1e30 * kGA), w_eb, rtol=1e-12)


# ------------------------------------------------------------------------------ statics, inertia

@pytest.mark.parametrize("n", [1, 3, 10])
def test_cantilever_tip_deflection_exact(n):
    """The element stiffness is the exact Timoshenko one: a tip load P on a cantilever gives
    δ = P L³/(3EI) + P L/(κGA) and θ = P L²/(2EI) at any number of elements (thick beam)."""
    L, d, P = 0.3, 0.05, 1e3
    EI, _, _, kGA = section(d)
    cons = [(0, dof) for dof in ("ux", "uy", "uz", "rx", "ry", "rz")]
    system = assemble(shaft(n, L=L, d=d, constraints=cons))
    f = np.zeros(system.n)
    f[system.index(n, "uy")] = P
    f[system.index(n, "uz")] = P
    u = sla.solve(system.K.toarray(), f, assume_a="sym")
    # a direct solve of an exact stiffness: round-off only
    assert_allclose(u[system.index(n, "uy")], P * L ** 3 / (3 * EI) + P * L / kGA, rtol=1e-9)
    assert_allclose(u[system.index(n, "uz")], P * L ** 3 / (3 * EI) + P * L / kGA, rtol=1e-9)
    assert_allclose(u[system.index(n, "rz")], P * L ** 2 / (2 * EI), rtol=1e-9)
    assert_allclose(u[system.index(n, "ry")], -P * L ** 2 / (2 * EI), rtol=1e-9)  # θy = −w'


@pytest.mark.parametrize("index", range(len(TimoshenkoBeam.contract_examples())))
def test_rigid_body_inertia_exact(index):
    """For every contract example: the consistent mass reproduces the rigid-body inertia of the
    bar exactly (rigid motions lie in the interpolation space): mass ρAL along x, y, z, and
    about the centre J = λᵀ diag(ρ(Iy+Iz)L, ρIyL + ρAL³/12, ρIzL + ρAL³/12) λ in local axes
    (rotary terms only with rotary inertia)."""
    from windmill_fe.element import AssemblyContext
    nodes, params, spool = TimoshenkoBeam.contract_examples()[index]
    el = TimoshenkoBeam(params, spool=spool)
    ctx = AssemblyContext(lambda ids: np.array([nodes[int(i)] for i in np.atleast_1d(ids)],
                                               float), lambda s: 1.0)
    M = el.matrices(ctx).M
    A, Iy, Iz, _, _ = el.section()
    rho = params["material"].rho
    p1, p2 = (np.asarray(nodes[n], float) for n in el.nodes)
    Lb = np.linalg.norm(p2 - p1)
    c = 0.5 * (p1 + p2)
    # local frame as documented: x' along the beam, y' from orientation (default y, or z)
    e1 = (p2 - p1) / Lb
    ref = params.get("orientation")
    if ref is None:
        ref = (0.0, 0.0, 1.0) if abs(e1[1]) > 0.99 else (0.0, 1.0, 0.0)
    e2 = np.asarray(ref, float) - np.dot(ref, e1) * e1
    e2 /= np.linalg.norm(e2)
    lam = np.array([e1, e2, np.cross(e1, e2)])
    rot = 1.0 if params.get("rotary_inertia", True) else 0.0
    J_loc = np.diag([rho * (Iy + Iz) * Lb,
                     rot * rho * Iy * Lb + rho * A * Lb ** 3 / 12,
                     rot * rho * Iz * Lb + rho * A * Lb ** 3 / 12])
    J = lam.T @ J_loc @ lam
    Phi = np.zeros((12, 6))
    for k, p in enumerate((p1, p2)):
        Phi[6 * k:6 * k + 3, :3] = np.eye(3)
        for j in range(3):
            Phi[6 * k:6 * k + 3, 3 + j] = np.cross(np.eye(3)[j], p - c)
            Phi[6 * k + 3 + j, 3 + j] = 1.0
    Mr = Phi.T @ M @ Phi
    expect = np.zeros((6, 6))
    expect[:3, :3] = rho * A * Lb * np.eye(3)
    expect[3:, 3:] = J
    # exact Gauss quadrature of polynomials: round-off only
    assert_allclose(Mr, expect, rtol=0, atol=1e-10 * np.abs(expect).max())
