"""Linear analyses (windmill_fe.linear) against closed forms.

Systems are built directly as :class:`LinearSystem` (``system`` below) or through ``assemble``
with a tiny test element (``_MatrixElement``, registered here), so that every number has an
independent reference: 2-DOF spring–mass, damped SDOF, Jeffcott rotor with a gyroscopic disc
(closed-form quartic), Euler–Bernoulli beams (closed-form frequencies), massless DOFs (series
springs, first-order dampers), unbalance and FRF of an SDOF.

Tolerances, and why:

* 1e-10 relative on eigenvalues of small systems (≤ 8 DOFs): dense QZ / eig is backward stable
  and these problems are well conditioned, so the error is ~1e-15; 1e-10 leaves room for the
  equilibration and the different code paths without hiding a wrong formula (an error in a
  matrix entry or a sign shows up at ≥ 1e-3).
* 1e-8 dense vs sparse: both solve the same eigenproblem; the dense QZ of the whole spectrum
  carries an absolute error ~ε·ω_max, i.e. ~1e-10 relative on the lowest modes of a 60-element
  beam; the sparse Krylov–Schur solver converges to 1e-13. Mode shapes (normalised, entry by
  entry) to 1e-6: eigenvector error ~ eigenvalue error / relative gap.
* 1e-8 FRF direct vs modal (relative to max |H|): the same linear algebra two ways, each at
  ~1e-12; the margin covers the biorthonormalisation of nearly degenerate pairs.
* critical speeds 1e-8 relative: Brent's method converges to the eigen-solver accuracy
  (measured ~1e-11 on these systems).
* beam frequencies: the discretisation error of cubic beam elements (measured, stated at the
  test).
"""
from __future__ import annotations


import numpy as np
import pytest
import scipy.sparse as sp

from windmill_fe import ConvergenceError, registry
from windmill_fe.system.assembly import DofMap, LinearSystem, UnbalanceDofs, assemble
from windmill_fe.element import ElementMatrices, LinearElement
from windmill_fe.linear import (FRF, Campbell, Modes, UnbalanceResponse, campbell, frf, mac,
                                modal, unbalance_response)
from windmill_fe.model import DOF_NAMES, Model, Node, Output, Spool, Unbalance
from windmill_fe.system.linalg import krylov_schur

TWO_PI = 2 * np.pi
_CODE = {n: i for i, n in enumerate(DOF_NAMES)}


# ============================================================================ builders

def system(dofs, M, C=None, K=None, G=None, unbalances=(), outputs=None, ratio=1.0):
    """A LinearSystem from dense matrices on ``dofs`` [(node, dof), ...] (sorted by node, DOF)."""
    keys = np.array([n * 8 + _CODE[d] for n, d in dofs], dtype=np.int64)
    assert np.all(np.diff(keys) > 0), "dofs must be sorted by node, then DOF"
    n = len(dofs)

    def S(A):
        return sp.csr_matrix(np.zeros((n, n)) if A is None else np.asarray(A, float))

    s = LinearSystem(DofMap(keys), S(M), S(C), S(K), {"rotor": S(G)} if G is not None else {},
                     {"rotor": ratio})
    for node, me, phase in unbalances:
        s.unbalances.append(UnbalanceDofs(s.index(node, "uy"), s.index(node, "uz"), me, phase,
                                          "rotor", ratio))
    for name, items in (outputs or {}).items():
        s.outputs[name] = tuple(s.index(nd, d) for nd, d in items)
    return s


LATERAL = ("uy", "uz", "ry", "rz")


def jeffcott(m=1.0, Id=1.0, Ip=1.5, k11=1.0, k12=0.0, k22=0.5, c=0.0):
    """Rigid disc (m, Id, Ip) on a massless shaft: stiffness [[k11, k12], [k12, k22]] on
    (uy, rz) and the mirror [[k11, −k12], [−k12, k22]] on (uz, ry) (slope dz/dx = −ry);
    damping c on the translations. Gyroscopic block [[0, Ip], [−Ip, 0]] on (ry, rz)."""
    dofs = [(1, d) for d in LATERAL]  # uy 0, uz 1, ry 2, rz 3
    M = np.diag([m, m, Id, Id])
    K = np.zeros((4, 4))
    K[np.ix_([0, 3], [0, 3])] = [[k11, k12], [k12, k22]]
    K[np.ix_([1, 2], [1, 2])] = [[k11, -k12], [-k12, k22]]
    G = np.zeros((4, 4))
    G[2, 3], G[3, 2] = Ip, -Ip
    C = np.diag([c, c, 0.0, 0.0])
    return system(dofs, M, C, K, G)


def jeffcott_closed_form(speed, m=1.0, Id=1.0, Ip=1.5, k11=1.0, k12=0.0, k22=0.5):
    """Whirl frequencies from r = uy + i uz, s = rz − i ry, solutions e^{iωt}:
    det [[k11 − mω², k12], [k12, k22 − Id ω² + Ip Ω ω]] = 0, a quartic in ω; ω > 0 forward,
    ω < 0 backward. Returns (|ω| sorted, whirl labels)."""
    W = speed
    # (k11 − mω²)(k22 + IpWω − Idω²) − k12² expanded in powers of ω
    poly = np.polymul([-m, 0.0, k11], [-Id, Ip * W, k22])
    poly = np.polyadd(poly, [-k12 ** 2])
    w = np.roots(poly)
    assert np.all(np.abs(w.imag) < 1e-9)
    w = w.real
    order = np.argsort(np.abs(w))
    w = w[order]
    return np.abs(w), ["forward" if x > 0 else "backward" for x in w]


def beam(n_el=20, L=1.0, d=0.012, E=211e9, rho=7810.0, supports=(), discs=(), bearing_c=0.0,
         anisotropy=1.0, cross=0.0):
    """Euler–Bernoulli beam (uy, uz, ry, rz per node, nodes 0..n_el), consistent mass.
    ``supports``: [(node, k)] lateral springs (kzz = anisotropy·k, cross-coupled k_yz = cross·k,
    k_zy = −cross·k) with damping ``bearing_c``; ``discs``: [(node, m, Id, Ip)]."""
    n_nodes = n_el + 1
    n = 4 * n_nodes
    h = L / n_el
    A = np.pi * d ** 2 / 4
    I = np.pi * d ** 4 / 64
    k = E * I / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                   [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    mm = rho * A * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                      [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    sgn = np.array([1.0, -1.0, 1.0, -1.0])  # (uz, ry) behaves like (uy, −rz)
    e = np.arange(n_el)[:, None]
    xy = np.hstack([4 * e + 0, 4 * e + 3, 4 * e + 4, 4 * e + 7])  # uy, rz, uy', rz'
    xz = np.hstack([4 * e + 1, 4 * e + 2, 4 * e + 5, 4 * e + 6])  # uz, ry, uz', ry'
    rows, cols, kv, mv = [], [], [], []
    for idx, s in ((xy, np.ones(4)), (xz, sgn)):
        R = np.broadcast_to(idx[:, :, None], (n_el, 4, 4))
        Cc = np.broadcast_to(idx[:, None, :], (n_el, 4, 4))
        rows.append(R.ravel()); cols.append(Cc.ravel())
        kv.append(np.broadcast_to(s[:, None] * k * s[None, :], (n_el, 4, 4)).ravel())
        mv.append(np.broadcast_to(s[:, None] * mm * s[None, :], (n_el, 4, 4)).ravel())
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n, n)).tolil()
    M = sp.coo_matrix((np.concatenate(mv), (r, c)), shape=(n, n)).tolil()
    C = sp.lil_matrix((n, n))
    G = sp.lil_matrix((n, n))
    for node, kb in supports:
        iy, iz = 4 * node, 4 * node + 1
        K[iy, iy] += kb
        K[iz, iz] += anisotropy * kb
        K[iy, iz] += cross * kb
        K[iz, iy] -= cross * kb
        C[iy, iy] += bearing_c
        C[iz, iz] += bearing_c
    for node, md, Id, Ip in discs:
        i = 4 * node
        M[i, i] += md
        M[i + 1, i + 1] += md
        M[i + 2, i + 2] += Id
        M[i + 3, i + 3] += Id
        G[i + 2, i + 3] += Ip
        G[i + 3, i + 2] -= Ip
    keys = np.array([nd * 8 + _CODE[dd] for nd in range(n_nodes) for dd in LATERAL])
    s = LinearSystem(DofMap(keys), M.tocsr(), C.tocsr(), K.tocsr(), {"rotor": G.tocsr()},
                     {"rotor": 1.0})
    return s


def test_beam_builder_dof_order():
    s = beam(2)
    assert s.dofs[:4] == [(0, "uy"), (0, "uz"), (0, "ry"), (0, "rz")]
    M, K = s.M.toarray(), s.K.toarray()
    assert np.allclose(M, M.T) and np.allclose(K, K.T)
    # rigid translation and rotation in both planes are in the null space of K
    x = np.repeat(np.linspace(0, 1, 3), 4)
    d = np.tile(np.array(LATERAL), 3)
    for v in (d == "uy", d == "uz", np.where(d == "uy", x, 0) + (d == "rz"),
              np.where(d == "uz", x, 0) - (d == "ry")):
        assert np.abs(K @ v.astype(float)).max() < 1e-6 * np.abs(K).max()


# ============================================================================ modal: closed forms

def test_two_dof_spring_mass():
    """ground —k1— m1 —k2— m2: ω² roots of m1 m2 ω⁴ − (m1 k2 + m2 (k1 + k2)) ω² + k1 k2."""
    m1, m2, k1, k2 = 1.3, 0.7, 2.0e3, 5.0e3
    s = system([(1, "uy"), (2, "uy")], np.diag([m1, m2]), K=[[k1 + k2, -k2], [-k2, k2]])
    w2 = np.sort(np.roots([m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2]).real)
    md = modal(s, n_modes=5)
    assert md.n_modes == 2 and md.n_rigid == 0
    np.testing.assert_allclose(md.eigenvalues.imag, np.sqrt(w2), rtol=1e-10)
    assert np.all(np.abs(md.eigenvalues.real) <= 1e-10 * np.abs(md.eigenvalues))
    np.testing.assert_allclose(md.frequency_hz, np.sqrt(w2) / TWO_PI, rtol=1e-10)
    np.testing.assert_allclose(md.damping_ratio, 0.0, atol=1e-10)
    assert md.whirl == ["none", "none"]  # no (uy, uz) pair
    # shape normalisation: largest |component| = 1, real
    A = np.abs(md.shapes)
    np.testing.assert_allclose(A.max(0), 1.0, rtol=1e-14)
    top = md.shapes[np.argmax(A, axis=0), [0, 1]]
    np.testing.assert_allclose(top, 1.0, rtol=1e-12)
    # mode 1: in phase, mode 2: out of phase; ratio from the first equation
    for j in range(2):
        r = (k1 + k2 - m1 * w2[j]) / k2  # x2 / x1
        np.testing.assert_allclose(md.shapes[1, j] / md.shapes[0, j], r, rtol=1e-10)


def test_damped_sdof_exact():
    """m x'' + c x' + k x = 0: λ = −ζω_n ± iω_n sqrt(1 − ζ²), log dec 2πζ/sqrt(1 − ζ²)."""
    m, k, zeta = 2.0, 8.0e4, 0.03
    wn = np.sqrt(k / m)
    c = 2 * zeta * np.sqrt(k * m)
    md = modal(system([(1, "uy")], [[m]], [[c]], [[k]]))
    assert md.n_modes == 1
    np.testing.assert_allclose(md.damping_ratio, zeta, rtol=1e-12)
    np.testing.assert_allclose(md.log_dec, TWO_PI * zeta / np.sqrt(1 - zeta ** 2), rtol=1e-12)
    np.testing.assert_allclose(md.frequency_hz, wn * np.sqrt(1 - zeta ** 2) / TWO_PI, rtol=1e-12)
    np.testing.assert_allclose(md.natural_frequency_hz, wn / TWO_PI, rtol=1e-12)
    np.testing.assert_allclose(md.eigenvalues.real, -zeta * wn, rtol=1e-12)


def test_overdamped_only_when_asked():
    """ζ = 2: two real eigenvalues λ = ω_n(−ζ ± sqrt(ζ² − 1)); none by default."""
    m, k, zeta = 1.0, 100.0, 2.0
    c = 2 * zeta * np.sqrt(k * m)
    s = system([(1, "uy")], [[m]], [[c]], [[k]])
    assert modal(s).n_modes == 0
    md = modal(s, include_overdamped=True)
    ref = 10.0 * (-zeta + np.array([1, -1]) * np.sqrt(zeta ** 2 - 1))
    np.testing.assert_allclose(np.sort(md.eigenvalues.real)[::-1], ref, rtol=1e-10)
    assert md.whirl == ["none", "none"]
    np.testing.assert_allclose(md.damping_ratio, 1.0, rtol=1e-12)


@pytest.mark.parametrize("speed", [0.0, 0.2, 1.0, 3.0])
@pytest.mark.parametrize("k12", [0.0, 0.3])
@pytest.mark.parametrize("sparse", [False, True])
def test_jeffcott_gyroscopic_closed_form(speed, k12, sparse):
    """Rigid disc with Ip > Id on springs, translation and tilt coupled by k12: the four whirl
    frequencies are the roots of the closed-form quartic; forward/backward from the sign."""
    s = jeffcott(k12=k12)
    w, whirl = jeffcott_closed_form(speed, k12=k12)
    md = modal(s, speed, 4, sparse=sparse)
    order = np.argsort(md.natural_frequency_hz)
    np.testing.assert_allclose(md.eigenvalues.imag[order], w, rtol=1e-10)
    np.testing.assert_allclose(md.eigenvalues.real, 0.0, atol=1e-10)
    if speed > 0:
        pairs = lambda f, wh: sorted((round(float(x), 8), y) for x, y in zip(f, wh))
        assert pairs(md.eigenvalues.imag, md.whirl) == pairs(w, whirl)
        assert np.all(np.abs(md.whirl_index) > 0.99)  # circular whirl (isotropic)
    else:
        # standstill: the degenerate pairs come out circularised, backward then forward
        assert md.whirl == ["backward", "forward"] * 2
        np.testing.assert_allclose(md.whirl_index, [-1, 1, -1, 1], atol=1e-10)


def test_tilt_only_mode_uses_slopes_for_whirl():
    """Decoupled disc: the tilting modes have no translation; their whirl comes from the slopes
    (rz, −ry): forward ω = (IpΩ + sqrt(Ip²Ω² + 4 Id kθ)) / 2Id."""
    Id, Ip, kt, W = 1.0, 1.5, 0.5, 0.8
    s = jeffcott(Id=Id, Ip=Ip, k22=kt)
    md = modal(s, W, 4)
    wf = (Ip * W + np.sqrt(Ip ** 2 * W ** 2 + 4 * Id * kt)) / (2 * Id)
    wb = (-Ip * W + np.sqrt(Ip ** 2 * W ** 2 + 4 * Id * kt)) / (2 * Id)
    f = md.eigenvalues.imag
    i_f, i_b = np.argmin(np.abs(f - wf)), np.argmin(np.abs(f - wb))
    np.testing.assert_allclose([f[i_f], f[i_b]], [wf, wb], rtol=1e-10)
    assert md.whirl[i_f] == "forward" and md.whirl[i_b] == "backward"
    # normalised on the rotations: the largest |rotation| is 1
    assert np.abs(md.shapes[2:, i_f]).max() == pytest.approx(1.0, rel=1e-12)


def test_anisotropic_planar_modes_have_no_whirl():
    """kyy ≠ kzz, no gyroscopics: each mode moves in one plane → whirl 'none'."""
    s = system([(1, "uy"), (1, "uz")], np.eye(2), K=np.diag([1.0, 2.0]))
    md = modal(s)
    np.testing.assert_allclose(md.eigenvalues.imag, [1.0, np.sqrt(2)], rtol=1e-12)
    assert md.whirl == ["none", "none"]
    np.testing.assert_allclose(md.whirl_index, 0.0, atol=1e-12)


def test_free_free_beam_rigid_modes_dropped():
    """Free-free Euler–Bernoulli beam, 1 m × Ø12 mm steel: four rigid-body modes (translation
    and rotation in two planes) dropped and counted; flexible pairs at
    (βL)² sqrt(EI / ρAL⁴)/2π with (βL) = 4.7300, 7.8532, 10.9956. 20 cubic elements: the
    discretisation error of the first three modes (measured 2.2e-6, 1.6e-5, 6.2e-5, from
    above) sets the tolerance 1e-4."""
    s = beam(20)
    E, rho, d, L = 211e9, 7810.0, 0.012, 1.0
    EI, rA = E * np.pi * d ** 4 / 64, rho * np.pi * d ** 2 / 4
    bl = np.array([4.730040745, 7.853204624, 10.99560784])
    f_ref = np.repeat(bl ** 2 * np.sqrt(EI / (rA * L ** 4)) / TWO_PI, 2)
    for sparse in (False, True):
        md = modal(s, 0.0, 6, sparse=sparse)
        assert md.n_rigid == 4, sparse
        np.testing.assert_allclose(md.frequency_hz, f_ref, rtol=1e-4)
        assert np.all(md.frequency_hz >= f_ref)  # a conforming FE model is too stiff
    np.testing.assert_allclose(f_ref[0], 55.525, rtol=1e-4)  # PEERS.md: EB closed form 55.525 Hz


def test_free_free_pair_of_masses():
    """Two masses joined by an isotropic spring, no ground: 2 rigid modes (uy, uz); the flexible
    pair at sqrt(k (m1 + m2) / (m1 m2))."""
    m1, m2, k = 1.0, 3.0, 400.0
    dofs = [(1, "uy"), (1, "uz"), (2, "uy"), (2, "uz")]
    K = k * np.array([[1, 0, -1, 0], [0, 1, 0, -1], [-1, 0, 1, 0], [0, -1, 0, 1]], float)
    s = system(dofs, np.diag([m1, m1, m2, m2]), K=K)
    for sparse in (False, True):
        md = modal(s, 0.0, 4, sparse=sparse)
        assert md.n_rigid == 2
        np.testing.assert_allclose(md.eigenvalues.imag, np.sqrt(k * (m1 + m2) / (m1 * m2)),
                                   rtol=1e-10)


def rotor_system(n_el=60, **kw):
    """Beam rotor 1.5 m × Ø50 mm: two discs, anisotropic cross-coupled damped bearings."""
    kw.setdefault("supports", [(3, 2.0e7), (n_el - 3, 2.0e7)])
    kw.setdefault("discs", [(n_el // 3, 20.0, 0.2, 0.4), (2 * n_el // 3, 15.0, 0.15, 0.3)])
    kw.setdefault("bearing_c", 800.0)
    kw.setdefault("anisotropy", 0.7)
    kw.setdefault("cross", 0.05)
    return beam(n_el, L=1.5, d=0.05, **kw)


@pytest.mark.parametrize("speed", [0.0, 1500.0])
def test_dense_and_sparse_modal_agree(speed):
    s = rotor_system()
    d = modal(s, speed, 10, sparse=False)
    q = modal(s, speed, 10, sparse=True)
    assert d.method == "dense" and q.method == "sparse"
    np.testing.assert_allclose(q.eigenvalues, d.eigenvalues, rtol=1e-8)
    assert q.whirl == d.whirl
    np.testing.assert_allclose(q.shapes, d.shapes, atol=1e-6)
    if speed == 0:
        assert d.whirl[:4] == ["none"] * 4  # anisotropic bearings, no spin: planar modes
    else:
        assert set(d.whirl[:4]) == {"forward", "backward"}


def test_isotropic_degenerate_pairs_sparse():
    """Exactly repeated eigenvalues (isotropic rotor at standstill): the sparse solver must
    find both copies of each pair (a single-vector Krylov space holds only one)."""
    s = rotor_system(anisotropy=1.0, cross=0.0, bearing_c=0.0)
    d = modal(s, 0.0, 8, sparse=False)
    q = modal(s, 0.0, 8, sparse=True)
    np.testing.assert_allclose(q.eigenvalues.imag, d.eigenvalues.imag, rtol=1e-8)
    np.testing.assert_allclose(q.eigenvalues.imag[0::2], q.eigenvalues.imag[1::2], rtol=1e-9)
    assert q.whirl == ["backward", "forward"] * 4


# ============================================================================ massless DOFs

class _MatrixElement(LinearElement):
    """Test element: given matrices on given DOFs (params 'dofs', 'M', 'C', 'K', 'G')."""

    type_name = "test_linear_matrix_element"

    @property
    def nodes(self):
        return tuple(sorted({n for n, _ in self.params["dofs"]}))

    def dofs(self):
        return tuple((int(n), str(d)) for n, d in self.params["dofs"])

    def matrices(self, ctx):
        p = self.params
        get = lambda key: None if p.get(key) is None else np.asarray(p[key], float)
        return ElementMatrices(self.dofs(), M=get("M"), C=get("C"), K=get("K"), G=get("G"))


if "test_linear_matrix_element" not in registry.available():
    registry.register(_MatrixElement)


def _model(elements, unbalances=(), outputs=None):
    nodes = sorted({n for e in elements for n in e.nodes})
    m = Model(name="test", nodes={n: Node(n, (0.1 * n, 0.0, 0.0)) for n in nodes},
              elements=elements, spools={"rotor": Spool("rotor", 1.0)},
              unbalances=list(unbalances), outputs=outputs or {})
    return assemble(m)


def test_massless_stator_dof_series_springs():
    """Rotor mass m on k_r, linked by k_c to a stator DOF that has only a spring k_s to ground
    (no mass, no damping): ω² = (k_r + k_c k_s / (k_c + k_s)) / m, both solvers, and the
    stator's shape entry is the static k_c / (k_c + k_s) of the rotor's."""
    m, kr, kc, ks = 2.0, 1.0e4, 3.0e4, 5.0e3
    E = _MatrixElement
    els = [E({"dofs": [(1, "uy"), (1, "uz")], "M": np.eye(2) * m, "K": np.eye(2) * kr}),
           E({"dofs": [(1, "uy"), (1, "uz"), (2, "uy"), (2, "uz")],
              "K": kc * np.array([[1, 0, -1, 0], [0, 1, 0, -1], [-1, 0, 1, 0], [0, -1, 0, 1]])}),
           E({"dofs": [(2, "uy"), (2, "uz")], "K": np.eye(2) * ks})]
    s = _model(els)
    w = np.sqrt((kr + kc * ks / (kc + ks)) / m)
    for sparse in (False, True):  # (a 4-DOF system: "sparse" falls back to dense)
        md = modal(s, 0.0, 4, sparse=sparse)
        assert md.n_modes == 2
        np.testing.assert_allclose(md.eigenvalues.imag, w, rtol=1e-10)
        iy1, iy2 = s.index(1, "uy"), s.index(2, "uy")
        ratio = md.shapes[iy2] / np.where(md.shapes[iy1] != 0, md.shapes[iy1], 1)
        big = np.abs(md.shapes[iy1]) > 0.1
        np.testing.assert_allclose(ratio[big], kc / (kc + ks), rtol=1e-10)


def massless_damper_system():
    """Rotor m, k_r to ground, k_c to a massless stator DOF with k_s and damper c_s:
    det [[mλ² + k_r + k_c, −k_c], [−k_c, c_s λ + k_s + k_c]] = 0 (a cubic: one complex pair and
    one real first-order root) per direction."""
    m, kr, kc, ks, cs = 1.0, 100.0, 50.0, 80.0, 3.0
    M = np.diag([m, m, 0, 0])
    K = np.array([[kr + kc, 0, -kc, 0], [0, kr + kc, 0, -kc], [-kc, 0, ks + kc, 0],
                  [0, -kc, 0, ks + kc]])
    C = np.diag([0, 0, cs, cs])
    s = system([(1, "uy"), (1, "uz"), (2, "uy"), (2, "uz")], M, C, K)
    roots = np.roots(np.polysub(np.polymul([m, 0, kr + kc], [cs, ks + kc]), [kc ** 2]))
    return s, roots


def test_massless_damped_dof_first_order_root():
    s, roots = massless_damper_system()
    pair = roots[roots.imag > 0][0]
    real = roots[np.abs(roots.imag) < 1e-12].real[0]
    for sparse in (False, True):
        md = modal(s, 0.0, 4, sparse=sparse, include_overdamped=True)
        cx = np.abs(md.eigenvalues.imag) > 0
        np.testing.assert_allclose(md.eigenvalues[cx], pair, rtol=1e-10)
        np.testing.assert_allclose(md.eigenvalues[~cx].real, real, rtol=1e-10)
        assert cx.sum() == 2 and (~cx).sum() == 2  # one per direction


def with_pedestals(s, nodes, k_link, k_ped, c_ped=0.0):
    """``s`` plus a massless pedestal (uy, uz) per rotor node in ``nodes``: the node is linked
    to its pedestal by k_link, the pedestal to ground by k_ped and (optionally) c_ped."""
    n0 = s.n
    base = 10_000
    keys = np.concatenate([s.dof_map.keys,
                           [(base + i) * 8 + _CODE[d] for i in range(len(nodes)) for d in ("uy", "uz")]])
    n = len(keys)
    grow = lambda A: sp.lil_matrix(sp.block_diag([A, sp.csr_matrix((n - n0, n - n0))]))
    M, C, K = grow(s.M), grow(s.C), grow(s.K)
    G = grow(s.G["rotor"])
    for i, node in enumerate(nodes):
        for j, d in enumerate(("uy", "uz")):
            a, b = s.index(node, d), n0 + 2 * i + j
            K[a, a] += k_link; K[b, b] += k_link + k_ped
            K[a, b] -= k_link; K[b, a] -= k_link
            C[b, b] += c_ped
    return LinearSystem(DofMap(np.array(keys)), M.tocsr(), C.tocsr(), K.tocsr(),
                        {"rotor": G.tocsr()}, {"rotor": 1.0})


@pytest.mark.parametrize("c_ped", [0.0, 2000.0])
def test_massless_pedestals_dense_and_sparse_agree(c_ped):
    """Beam rotor on massless pedestals: without damping they are condensed statically (dense)
    / carried as ν = 0 (sparse); with damping they add first-order roots. Both solvers agree."""
    s = with_pedestals(rotor_system(40, supports=[]), [3, 37], 2.0e7, 5.0e6, c_ped)
    for speed in (0.0, 2000.0):
        d = modal(s, speed, 8, sparse=False)
        q = modal(s, speed, 8, sparse=True)
        assert q.method == "sparse"
        np.testing.assert_allclose(q.eigenvalues, d.eigenvalues, rtol=1e-8)
        np.testing.assert_allclose(q.shapes, d.shapes, atol=1e-6)
    if c_ped:
        od = modal(s, 0.0, s.n, sparse=False, include_overdamped=True)  # everything
        real = od.eigenvalues[od.eigenvalues.imag == 0]
        assert len(real) == 4  # one first-order root per damped pedestal direction
        assert od.whirl[-4:] == ["none"] * 4 and np.all(od.eigenvalues[-4:].imag == 0)


class _SpeedBearing(LinearElement):
    """Test element: bearing on (uy, uz) of one node with speed-dependent, cross-coupled
    stiffness kyy = k0 (1 + Ω/Ω0), kzz = 0.8 k0 (1 + 2Ω/Ω0), kyz = −kzy = 0.1 k0 Ω/Ω0."""

    type_name = "test_linear_speed_bearing"
    speed_dependent = True

    @property
    def nodes(self):
        return (int(self.params["node"]),)

    def dofs(self):
        return ((self.nodes[0], "uy"), (self.nodes[0], "uz"))

    @staticmethod
    def stiffness(k0, speed, w0=1000.0):
        r = speed / w0
        return k0 * np.array([[1 + r, 0.1 * r], [-0.1 * r, 0.8 * (1 + 2 * r)]])

    def matrices(self, ctx):
        return ElementMatrices(self.dofs(), K=self.stiffness(self.params["k0"], ctx.speed),
                               C=np.eye(2) * self.params["c"])


if "test_linear_speed_bearing" not in registry.available():
    registry.register(_SpeedBearing)


def speed_dependent_rotor(at_speed=None):
    """Beam rotor (one matrix element carrying M, C, K, G) on two _SpeedBearing bearings, or,
    with ``at_speed``, on constant bearings frozen at that speed."""
    base = rotor_system(n_el=20, supports=[])
    dofs = base.dofs
    E = _MatrixElement
    els = [E({"dofs": dofs, "M": base.M.toarray(), "C": base.C.toarray(), "K": base.K.toarray(),
              "G": base.G["rotor"].toarray()}, spool="rotor")]
    for node in (2, 18):
        if at_speed is None:
            els.append(_SpeedBearing({"node": node, "k0": 2.0e7, "c": 800.0}))
        else:
            els.append(E({"dofs": [(node, "uy"), (node, "uz")],
                          "K": _SpeedBearing.stiffness(2.0e7, at_speed), "C": np.eye(2) * 800.0}))
    return _model(els, [Unbalance(7, "rotor", 1e-4, 0.0)],
                  {"disc": Output("disc", 7, ("uy", "uz"))})


def test_speed_dependent_coefficients():
    """Speed-dependent bearings are evaluated at each speed: modal, FRF and unbalance
    response of the speed-dependent system at Ω equal those of the system with the bearings
    frozen at Ω (the same numbers, so 1e-10; FRF modal vs direct 1e-8 as elsewhere); dense and
    sparse Campbell agree. (The planes are coupled only through ΩG here, which the solver's
    split into uncoupled components must see.)"""
    s = speed_dependent_rotor()
    assert s.speed_dependent
    for W in (0.0, 1500.0):
        f = speed_dependent_rotor(at_speed=W)
        assert not f.speed_dependent
        np.testing.assert_allclose(modal(s, W, 6).eigenvalues, modal(f, W, 6).eigenvalues,
                                   rtol=1e-10)
        np.testing.assert_allclose(modal(s, W, 6, sparse=True).eigenvalues,
                                   modal(f, W, 6).eigenvalues, rtol=1e-8)
        fr = np.linspace(5.0, 300.0, 60)
        hd = frf(s, [(7, "uy")], [(7, "uy"), (7, "uz")], fr, speed=W)
        np.testing.assert_allclose(hd.H, frf(f, [(7, "uy")], [(7, "uy"), (7, "uz")], fr,
                                             speed=W).H, rtol=1e-10)
        hm = frf(s, [(7, "uy")], [(7, "uy"), (7, "uz")], fr, speed=W, method="modal")
        np.testing.assert_allclose(hm.H, hd.H, rtol=0, atol=1e-8 * np.abs(hd.H).max())
        np.testing.assert_allclose(unbalance_response(s, [W]).Y,
                                   unbalance_response(f, [W]).Y, rtol=1e-10)
    W = np.linspace(0.0, 3000.0, 11)
    a, b = campbell(s, W, 4, sparse=False), campbell(s, W, 4, sparse=True)
    np.testing.assert_allclose(b.frequencies, a.frequencies, rtol=1e-8)
    assert [round(c["speed_rad_s"], 5) for c in a.critical_speeds] == \
        [round(c["speed_rad_s"], 5) for c in b.critical_speeds]


# ============================================================================ Campbell

def test_campbell_tracks_crossing_modes():
    """Decoupled disc: the forward tilt mode ω_f(Ω) rises through the (speed-independent)
    translational pair at Ω = (Id − kθ)/Ip. Sorting would swap them there; MAC tracking keeps
    every column on one mode."""
    Id, Ip, kt = 1.0, 1.5, 0.5
    s = jeffcott(Id=Id, Ip=Ip, k22=kt)
    W = np.linspace(0.0, 1.5, 31)
    c = campbell(s, W, n_modes=4)
    wf = (Ip * W + np.sqrt(Ip ** 2 * W ** 2 + 4 * Id * kt)) / (2 * Id)
    wb = (-Ip * W + np.sqrt(Ip ** 2 * W ** 2 + 4 * Id * kt)) / (2 * Id)
    w = c.frequencies * TWO_PI
    col_f = np.argmin(np.abs(w[-1] - wf[-1]))
    col_b = np.argmin(np.abs(w[-1] - wb[-1]))
    np.testing.assert_allclose(w[:, col_f], wf, rtol=1e-10)
    np.testing.assert_allclose(w[:, col_b], wb, rtol=1e-10)
    others = [j for j in range(4) if j not in (col_f, col_b)]
    np.testing.assert_allclose(w[:, others], 1.0, rtol=1e-10)
    assert np.all(c.whirl[1:, col_f] == "forward") and np.all(c.whirl[1:, col_b] == "backward")
    # sorting by frequency would have swapped: the forward tilt mode is not always the 2nd
    rank = np.argsort(np.argsort(w, axis=1), axis=1)[:, col_f]
    assert len(set(rank)) > 1
    assert np.all(c.mac[1:] > 0.99)


def test_campbell_critical_speeds_closed_form():
    """1× critical speeds: translational pair at sqrt(k/m); backward tilt where
    Id Ω² + Ip Ω² = kθ; no forward tilt crossing since Ip > Id."""
    Id, Ip, kt = 1.0, 1.5, 0.5
    s = jeffcott(Id=Id, Ip=Ip, k22=kt)
    c = campbell(s, np.linspace(0.0, 1.5, 16), n_modes=4, engine_orders=(1.0,))
    got = sorted((round(cs["speed_rad_s"], 6), cs["whirl"]) for cs in c.critical_speeds)
    assert got == sorted([(round(np.sqrt(kt / (Id + Ip)), 6), "backward"), (1.0, "backward"),
                          (1.0, "forward")])
    for cs in c.critical_speeds:
        ref = np.sqrt(kt / (Id + Ip)) if cs["speed_rad_s"] < 0.8 else 1.0
        assert cs["speed_rad_s"] == pytest.approx(ref, rel=1e-8)
        assert cs["speed_rpm"] == pytest.approx(ref * 30 / np.pi, rel=1e-8)
        assert cs["frequency_hz"] == pytest.approx(ref / TWO_PI, rel=1e-8)
        assert cs["engine_order"] == 1.0
        assert set(cs) == {"mode", "engine_order", "speed_rad_s", "speed_rpm", "frequency_hz",
                           "whirl"}


@pytest.mark.parametrize("sparse", [False, True])
def test_campbell_coupled_forward_critical(sparse):
    """Coupled Jeffcott, forward 1× crossing ω = Ω: (k11 − mΩ²)(k22 − (Id − Ip)Ω²) = k12²,
    a quadratic in Ω²; 0.5× line as well (ω = Ω/2 in the quartic)."""
    m, Id, Ip, k11, k12, k22 = 1.0, 1.0, 0.4, 1.0, 0.2, 2.0
    s = jeffcott(m=m, Id=Id, Ip=Ip, k11=k11, k12=k12, k22=k22)
    c = campbell(s, np.linspace(0.0, 4.0, 21), n_modes=4, engine_orders=(1.0, 0.5),
                 sparse=sparse)
    for e in (1.0, 0.5):
        # forward whirl at ω = eΩ: (k11 − m e²Ω²)(k22 − Id e²Ω² + Ip e Ω²) = k12²
        a, b = m * e * e, Id * e * e - Ip * e
        x = np.roots([a * b, -(k11 * b + k22 * a), k11 * k22 - k12 ** 2])
        ref = np.sort(np.sqrt(x[(x.real > 0) & (np.abs(x.imag) < 1e-12)].real))
        ref = ref[ref <= 4.0]
        got = np.sort([cs["speed_rad_s"] for cs in c.critical_speeds
                       if cs["engine_order"] == e and cs["whirl"] == "forward"])
        np.testing.assert_allclose(got, ref, rtol=1e-8)


def test_campbell_dense_sparse_agree():
    s = rotor_system(n_el=30)
    W = np.linspace(0.0, 3000.0, 11)
    a = campbell(s, W, 6, sparse=False)
    b = campbell(s, W, 6, sparse=True)
    np.testing.assert_allclose(b.frequencies, a.frequencies, rtol=1e-8)
    assert np.array_equal(a.whirl, b.whirl)
    assert len(a.critical_speeds) == len(b.critical_speeds) >= 2
    for x, y in zip(a.critical_speeds, b.critical_speeds):
        assert x["mode"] == y["mode"] and x["whirl"] == y["whirl"]
        assert x["speed_rad_s"] == pytest.approx(y["speed_rad_s"], rel=1e-8)


# ============================================================================ arguments, failures

def test_bad_arguments():
    s = jeffcott()
    with pytest.raises(ValueError, match="n_modes"):
        modal(s, 0.0, 0)
    with pytest.raises(ValueError, match="speed"):
        modal(s, float("nan"))
    with pytest.raises(ValueError, match="kind"):
        frf(s, 0, 0, [1.0], kind="compliance")
    with pytest.raises(ValueError, match="method"):
        frf(s, 0, 0, [1.0], method="fancy")
    with pytest.raises(ValueError, match=r"input \(1, 'ux'\)"):
        frf(s, [(1, "ux")], 0, [1.0])
    with pytest.raises(ValueError, match="out of range"):
        frf(s, 0, 17, [1.0])
    with pytest.raises(ValueError, match="unknown output"):
        frf(s, 0, "nope", [1.0])
    with pytest.raises(ValueError, match="frequencies"):
        frf(s, 0, 0, [])
    with pytest.raises(ValueError, match="speeds"):
        campbell(s, [[0.0, 1.0]])


def test_krylov_failure_is_a_convergence_error():
    """Non-convergence raises ConvergenceError naming where and why (a tolerance the solver
    cannot reach within one restart)."""
    rng = np.random.default_rng(1)
    A = rng.standard_normal((200, 200))
    with pytest.raises(ConvergenceError, match="speed 42.*did not converge"):
        krylov_schur(lambda v: A @ v, 200, 10, float, rng.standard_normal(200), 1e-30,
                      where="modal at speed 42 rad/s", maxit=1)


def test_mac():
    a = np.array([[1.0], [1j]])
    assert mac(a, a)[0, 0] == pytest.approx(1.0)
    assert mac(a, np.conj(a))[0, 0] == pytest.approx(0.0, abs=1e-15)  # forward vs backward


def test_result_types():
    s = jeffcott(c=0.01)
    assert isinstance(modal(s), Modes)
    assert isinstance(campbell(s, [0.0, 1.0], 2), Campbell)
    assert isinstance(frf(s, 0, 0, [0.1]), FRF)
    s.unbalances.append(UnbalanceDofs(0, 1, 1e-3, 0.0, "rotor", 1.0))
    assert isinstance(unbalance_response(s, [0.5]), UnbalanceResponse)


# ============================================================================ real elements

def test_500_element_beam_rotor_sanity():
    """A 500-element Timoshenko rotor (2004 DOFs, sparse solver): modal and a 20-speed Campbell
    run, agree with the same rotor meshed with 100 elements (mesh convergence: 1e-4 on the
    first six frequencies), split into backward/forward pairs with speed, and give 1×
    critical speeds inside the frequency range swept. No wall-time assertion (see the report:
    ~0.7 s of CPU on one core)."""
    from windmill_fe.io import load_model

    def rotor(n_el):
        b1, b2 = n_el // 10, 9 * n_el // 10  # the same positions for n_el = 100, 500
        d1, d2 = 3 * n_el // 10, 7 * n_el // 10
        text = f"""
name: beam{n_el}
materials:
  steel: {{E: 211.0e9, rho: 7810.0, nu: 0.3}}
spools:
  shaft: {{speed_ratio: 1.0}}
nodes:
  - line: {{first_id: 0, count: {n_el + 1}, start: [0, 0, 0], end: [1.5, 0, 0]}}
elements:
  - {{type: timoshenko_beam, chain: {{first: 0, last: {n_el}}}, material: steel,
      outer_diameter: 0.05, spool: shaft}}
  - {{type: disc, node: {d1}, mass: 20.0, Ip: 0.4, Id: 0.2, spool: shaft}}
  - {{type: disc, node: {d2}, mass: 15.0, Ip: 0.3, Id: 0.15, spool: shaft}}
  - {{type: bearing, nodes: [{b1}], k: 1.0e7, c: 500.0}}
  - {{type: bearing, nodes: [{b2}], kyy: 1.2e7, kzz: 0.8e7, c: 500.0}}
constraints:
  - {{nodes: [{", ".join(str(i) for i in range(n_el + 1))}], dofs: [ux, rx]}}
"""
        return assemble(load_model(text=text))

    s500, s100 = rotor(500), rotor(100)
    assert s500.n == 2004
    m500 = modal(s500, 0.0, 6)
    m100 = modal(s100, 0.0, 6)
    assert m500.method == "sparse"
    np.testing.assert_allclose(m500.frequency_hz, m100.frequency_hz, rtol=1e-4)
    W = np.linspace(0.0, 3000.0, 20)
    c = campbell(s500, W, 8)
    f = c.frequencies
    assert f.shape == (20, 8) and np.all(np.isfinite(f))
    np.testing.assert_allclose(f[0], modal(s500, 0.0, 8).frequency_hz, rtol=1e-9)
    # the first bending pair splits: the backward member falls, the forward one rises
    # (higher pairs veer into each other on these anisotropic bearings)
    lo, hi = sorted((0, 1), key=lambda i: f[-1, i])
    assert c.whirl[-1, lo] == "backward" and c.whirl[-1, hi] == "forward"
    assert f[-1, hi] > f[0, hi] and f[-1, lo] < f[0, lo]
    assert np.all(c.mac[2:, :2] > 0.9)
    crit = [x for x in c.critical_speeds if x["engine_order"] == 1.0]
    assert len(crit) >= 4
    for x in crit:
        assert 0 < x["speed_rad_s"] < 3000.0
        k = x["mode"]
        assert f[:, k].min() - 1e-9 <= x["frequency_hz"] <= f[:, k].max() + 1e-9
