"""Reductions (windmill_fe.system.reduction): modal truncation, Craig–Bampton, exact harmonic
condensation (seed 3.14–3.17), massless DOFs (γ_m = 0), and the ReducedProblem interface.

Tolerances. Exact operations (condensation, projections with a complete basis) are checked
to 1e-10 relative: they are a few sparse LU solves of matrices with condition numbers ≲ 1e4,
so round-off is ~1e-12; 1e-10 leaves a margin and would catch any approximation (the smallest
truncation effect tested here is 1e-6). Eigenvalues against dense LAPACK to 1e-8 relative
(ARPACK is asked for tol = 1e-12; degenerate pairs converge to the square root of that in the
eigenvector, not in the eigenvalue)."""
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import windmill_fe.system.linalg as system_linalg
from windmill_fe import load_model
from windmill_fe.system.assembly import DofMap, LinearSystem, assemble
from windmill_fe.model import Model, Node, Spool, Unbalance
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.problem.reduced import ReducedProblem, full_coordinates
from windmill_fe.system.reduction import (HarmonicCondensation, condense, craig_bampton, guyan,
                                          lowest_modes, modal_truncation)
from windmill_fe_elements.bearing import Bearing
from windmill_fe_elements.point_mass import PointMass
from windmill_fe_elements.ring_contact import RingContact
from windmill_fe_elements.suspension import StatorSuspension

RNG = np.random.default_rng(31415)


# ------------------------------------------------------------------------------ models

def jeffcott(gm=0.5, h=2.0, mu=0.1, law="linear", **ring):
    """Seed 4-DOF rotor/stator, Table 4.1 (m_r = k_r = 1, ζ_r = 0.05, γ_k = 2, ζ_s = 0.07,
    γ_c = 20), γ_m = ``gm`` (0: massless stator, seed case A)."""
    cs = 2 * 0.07 * np.sqrt(2.0)
    nodes = {1: Node(1, (0.0, 0.0, 0.0)), 2: Node(2, (0.0, 0.0, 0.0))}
    els = [PointMass({"node": 1, "mass": 1.0, "dofs": ["uy", "uz"]}, name="rotor_mass"),
           Bearing({"nodes": [1], "k": 1.0, "c": 0.1}, name="shaft"),
           StatorSuspension({"node": 2, "directions": ["uy", "uz"], "kx": 0.0, "ky": 2.0,
                             "kz": 2.0, "cx": 0.0, "cy": cs, "cz": cs, "kyz": 0.0,
                             "mass": gm}, name="stator")]
    rp = dict(rotor_node=1, stator_node=2, clearance=h, law=law, k_c=20.0, mu=mu)
    rp.update(ring)
    contact = RingContact(rp, name="rub", spool="shaft")
    els.append(contact)
    model = Model(name="jeffcott", nodes=nodes, elements=els,
                  spools={"shaft": Spool("shaft", 1.0)},
                  unbalances=[Unbalance(1, "shaft", 1.0, np.pi / 2)], reference_speed=1.0)
    return NonlinearProblem(assemble(model), speed=1.0)


def rig(law="smooth_linear", h=2e-3, k_c=7.6e5, mu=0.1):
    """Seed rig set-up A (rig_setup_A.yaml, 166 DOFs) with its ring contact ``rub`` between the
    disc (node 19) and the stator ring (node 101), changed through the element to gap ``h``,
    ``law``, ``k_c``, ``mu``."""
    s = assemble(load_model("rig_setup_A"))
    (c,) = [e for e in s.model.elements if e.name == "rub"]
    c.params.update(rotor_node=19, stator_node=101, clearance=h, law=law, k_c=k_c, mu=mu)
    c.refresh()
    return NonlinearProblem(s, [c], speed=s.model.reference_speed)


def random_system(n_nodes=60, massless=(), seed=7):
    """A random linear FE-like system: a chain of nodes with (uy, uz), SPD K (chain springs
    plus random sparse couplings and springs to ground), diagonal M (zero on ``massless``
    DOF indices), C = 1e-3 K + 0.02 M + a random PSD part, skew gyroscopic G."""
    rng = np.random.default_rng(seed)
    n = 2 * n_nodes
    keys = np.array([(i + 1) * 8 + c for i in range(n_nodes) for c in (1, 2)], np.int64)
    dm = DofMap(keys)
    k = rng.uniform(0.5, 2.0, n)
    K = sp.lil_matrix((n, n))
    for i in range(n - 2):  # chain springs between successive nodes, per direction
        K[i, i] += k[i]; K[i + 2, i + 2] += k[i]; K[i, i + 2] -= k[i]; K[i + 2, i] -= k[i]
    for _ in range(n):  # random couplings (symmetric, diagonally dominated below)
        i, j = rng.integers(0, n, 2)
        if i != j:
            w = rng.uniform(-0.3, 0.3)
            K[i, j] += w; K[j, i] += w; K[i, i] += abs(w); K[j, j] += abs(w)
    K.setdiag(K.diagonal() + rng.uniform(0.05, 0.5, n))  # springs to ground
    K = sp.csr_matrix(K)
    md = rng.uniform(0.5, 2.0, n)
    md[list(massless)] = 0.0
    M = sp.diags(md).tocsr()
    A = sp.random(n, n, density=0.02, random_state=rng)
    C = (1e-3 * K + 0.02 * M + 0.05 * (A @ A.T)).tocsr()
    B = sp.random(n, n, density=0.02, random_state=rng)
    G = (0.1 * (B - B.T)).tocsr()
    return LinearSystem(dm, M, C, K, {"shaft": G}, {"shaft": 1.0})


# ------------------------------------------------------------------------------ modes

def test_modal_truncation_matches_dense_eigenproblem_and_is_mass_normalised():
    p = rig()
    s = p.system
    r = modal_truncation(s, 12, p.nl_index)
    w_ref = np.sqrt(sla.eigh(s.K.toarray(), s.M.toarray(), eigvals_only=True)[:12])
    np.testing.assert_allclose(r.frequencies, w_ref, rtol=1e-8)
    np.testing.assert_allclose(r.M, np.eye(12), atol=1e-12)
    np.testing.assert_allclose(r.K, np.diag(r.frequencies ** 2), atol=1e-9 * w_ref[-1] ** 2)
    # the rig's 1st rotor bending and the stator mode (rig_setup_A.yaml: 17.10 / 24.00 Hz)
    np.testing.assert_allclose(r.frequencies[[0, 2]] / (2 * np.pi), [17.10, 24.00], atol=0.01)
    assert r.kind == "modal" and r.n == 12 and r.massless.size == 0


def test_sparse_shift_invert_handles_free_free(monkeypatch):
    """The free-free rig shaft (6 DOFs per node: six rigid-body modes): the negative shift
    makes K − σM definite; ARPACK (forced by lowering the dense threshold) agrees with
    LAPACK on the flexible modes."""
    s = assemble(load_model("rig_shaft_free_free"))
    w_ref = np.sqrt(np.abs(sla.eigh(s.K.toarray(), s.M.toarray(), eigvals_only=True)[:10]))
    monkeypatch.setattr(system_linalg.undamped, "DENSE_EIG_MAX", 10)
    w2, Phi = lowest_modes(s.K, s.M, 10)
    w = np.sqrt(w2)
    assert np.all(w[:6] < 1e-5 * w[6])
    np.testing.assert_allclose(w[6:], w_ref[6:], rtol=1e-8)
    np.testing.assert_allclose(Phi.T @ (s.M @ Phi), np.eye(10), atol=1e-10)


def test_craig_bampton_static_exact_and_better_than_modal():
    """Static loads at the boundary (contact) DOFs: Craig–Bampton reproduces K⁻¹f exactly
    (its constraint modes are the static responses); modal truncation with as many
    coordinates does not (residual flexibility of the dropped modes)."""
    p = rig()
    s = p.system
    f = np.zeros(s.n)
    f[p.nl_index] = [1.0, 2.0, -1.5, 0.5]
    q = spla.spsolve(s.K.tocsc(), f)
    cb = craig_bampton(s, 8, p.nl_index)
    mt = modal_truncation(s, cb.n, p.nl_index)

    def static(r):
        return r.expand(np.linalg.solve(r.K, r.project(f)))

    e_cb = np.abs(static(cb) - q).max() / np.abs(q).max()
    e_mt = np.abs(static(mt) - q).max() / np.abs(q).max()
    assert e_cb < 1e-10
    assert e_mt > 1e-4  # measured 1.2e-3 with 12 modes
    # boundary coordinates are the physical contact DOFs
    np.testing.assert_array_equal(cb.basis[p.nl_index][:, :4], np.eye(4))
    # dynamically too, in the quasi-static range below the 1st critical speed (5 Hz; near a
    # kept free-interface mode, e.g. at 17.1 Hz, modal truncation is the better one: it has
    # that mode exactly — measured 1e-9 vs 1e-4)
    w = 2 * np.pi * 5.0
    Z = s.dynamic_stiffness(w, w)
    X = spla.spsolve(Z.tocsc(), f.astype(complex))

    def harm(r):
        return r.expand(np.linalg.solve(r.dynamic_stiffness(w, w), r.project(f)))

    d_cb = np.abs(harm(cb)[p.nl_index] - X[p.nl_index]).max() / np.abs(X[p.nl_index]).max()
    d_mt = np.abs(harm(mt)[p.nl_index] - X[p.nl_index]).max() / np.abs(X[p.nl_index]).max()
    assert d_cb < 0.1 * d_mt


# ------------------------------------------------------------------------------ condensation

@pytest.mark.parametrize("massless", [(), (5, 6, 40, 77)])
def test_harmonic_condensation_is_exact(massless):
    """Random 120-DOF model, 6 masters, harmonics 0..4 of Ω: Ẑ R_m = F̂ + F_c reproduces the
    full solution Z R = F + F_c at the masters, and recover() the slaves, to 1e-10 (3.15–3.17;
    exact, so only round-off remains). Massless slave DOFs need nothing special."""
    s = random_system(massless=massless)
    master = [3, 4, 17, 18, 90, 91]
    speed = 0.7
    freqs = speed * np.arange(5)
    hc = HarmonicCondensation(s, master, speed, freqs)
    F = RNG.normal(size=(s.n, 5)) + 1j * RNG.normal(size=(s.n, 5))
    Fc = RNG.normal(size=(6, 5)) + 1j * RNG.normal(size=(6, 5))  # "contact" forces at masters
    Rm = hc.solve(F, Fc)
    R = hc.recover(Rm, F)
    for k, w in enumerate(freqs):
        Ftot = F[:, k].copy()
        Ftot[master] += Fc[:, k]
        Z = s.dynamic_stiffness(w, speed).tocsc()
        X = spla.spsolve(Z, Ftot)
        assert np.abs(R[:, k] - X).max() <= 1e-10 * np.abs(X).max()
        np.testing.assert_allclose(hc.Z[k] @ Rm[:, k], hc.force(F)[:, k] + Fc[:, k],
                                   rtol=1e-10, atol=1e-10 * np.abs(Fc).max())


def test_condensation_cache_reuses_factorisations_and_real_blocks():
    s = random_system()
    a = condense(s, [0, 1], 1.3, [1.3, 2.6])
    b = condense(s, [1, 0], 1.3, np.array([1.3, 2.6]))
    assert a is b  # same (speed, harmonics, masters): no refactorisation
    assert condense(s, [0, 1], 1.31, [1.31, 2.62]) is not a
    # real cos/sin form: x = a cos ωt + b sin ωt with X = a − i b
    X = RNG.normal(size=2) + 1j * RNG.normal(size=2)
    blk = a.real_blocks()[1]
    F = a.Z[1] @ X
    np.testing.assert_allclose(blk @ np.concatenate([X.real, -X.imag]),
                               np.concatenate([F.real, -F.imag]), rtol=1e-12, atol=1e-12)


def test_condensation_speed_derivative_matches_finite_differences():
    s = random_system()
    master = [10, 11, 50]
    nu_orders = np.array([0.5, 1.0, 2.0])
    F = RNG.normal(size=(s.n, 3)) + 1j * RNG.normal(size=(s.n, 3))
    W, h = 0.9, 1e-6
    dZ, dF = condense(s, master, W, nu_orders * W).speed_derivative(F=F)
    zp, zm = (HarmonicCondensation(s, master, W + d, nu_orders * (W + d)) for d in (h, -h))
    fd = (zp.Z - zm.Z) / (2 * h)
    np.testing.assert_allclose(dZ, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    fdF = (zp.force(F) - zm.force(F)) / (2 * h)
    np.testing.assert_allclose(dF, fdF, rtol=1e-6, atol=1e-6 * np.abs(fdF).max())


def _condensation_case(path):
    """(system, masters, speed) whose slaves take the named solver path of
    windmill_fe.system.condensation.Condensation: 'small' (≤ 24 slaves, batched inverses), 'dense'
    (≤ 48, one dense LU per harmonic), 'sparse' (random couplings: SuperLU), 'band' (the rig
    FE mesh: LAPACK band LU in reverse Cuthill–McKee order)."""
    if path == "band":
        p = rig()
        return p.system, p.nl_index, 2 * np.pi * 16
    n_nodes = {"small": 12, "dense": 20, "sparse": 60}[path]
    return random_system(n_nodes=n_nodes), [3, 4, 17], 0.9


@pytest.mark.parametrize("path", ["small", "dense", "sparse", "band"])
def test_condensation_on_every_solver_path(path):
    """Each backend of the one condensation (HBM and HarmonicCondensation share it): Ẑ_k, F̂_k
    and the recovered slaves equal a dense Schur complement (numpy solves of the full
    matrices) to 1e-10 relative (exact algebra; cond(Z_ss) ≲ 1e5 on the rig, so round-off
    ~1e-11), and the speed derivative — which needs the transposed solves Y = Z_ms Z_ss⁻¹ —
    equals 4th-order central differences of Ẑ and F̂ to 1e-6 of their largest entry (step
    1e-4 relative: a 2nd-order difference is truncation-limited at ~1e-4 on the lightly damped
    random systems, and at a step of 1e-6 the rig's F̂ difference is round-off-limited at
    ~1e-5)."""
    s, master, W = _condensation_case(path)
    orders = np.array([0.0, 0.5, 1.0, 2.0])
    hc = HarmonicCondensation(s, master, W, orders * W)
    core = hc._core
    expected = {"small": (True, True), "dense": (True, False), "sparse": (False, False),
                "band": (False, False)}[path]
    assert (core.dense, core.small) == expected
    if path in ("sparse", "band"):
        assert isinstance(core.lu[1], tuple) == (path == "band")
    m = np.asarray(master)
    sl = np.setdiff1d(np.arange(s.n), m)
    F = RNG.normal(size=(s.n, orders.size)) + 1j * RNG.normal(size=(s.n, orders.size))
    Rm = RNG.normal(size=(m.size, orders.size)) + 1j * RNG.normal(size=(m.size, orders.size))
    R = hc.recover(Rm, F)
    for k, w in enumerate(orders * W):
        Z = s.dynamic_stiffness(w, W).toarray()
        Zss = Z[np.ix_(sl, sl)]
        Zhat = Z[np.ix_(m, m)] - Z[np.ix_(m, sl)] @ np.linalg.solve(Zss, Z[np.ix_(sl, m)])
        Fhat = F[m, k] - Z[np.ix_(m, sl)] @ np.linalg.solve(Zss, F[sl, k])
        Rs = np.linalg.solve(Zss, F[sl, k] - Z[np.ix_(sl, m)] @ Rm[:, k])
        assert np.abs(hc.Z[k] - Zhat).max() <= 1e-10 * np.abs(Zhat).max()
        assert np.abs(hc.force(F)[:, k] - Fhat).max() <= 1e-10 * np.abs(F).max()
        assert np.abs(R[sl, k] - Rs).max() <= 1e-10 * np.abs(Rs).max()
        assert np.array_equal(R[m, k], Rm[:, k])
    dZ, dF = hc.speed_derivative(F=F)
    h = 1e-4 * W
    z2p, zp, zm, z2m = (HarmonicCondensation(s, master, W + d, orders * (W + d))
                        for d in (2 * h, h, -h, -2 * h))

    def diff(f):
        return (8 * (f(zp) - f(zm)) - (f(z2p) - f(z2m))) / (12 * h)
    fd = diff(lambda c: c.Z)
    assert np.abs(dZ - fd).max() <= 1e-6 * np.abs(fd).max()
    fdF = diff(lambda c: c.force(F))
    assert np.abs(dF - fdF).max() <= 1e-6 * np.abs(fdF).max()


def test_condensation_massless_stator_jeffcott():
    """γ_m = 0 (seed case A): the massless stator DOFs as slaves (masters: rotor), and as
    masters (the contact DOFs): the condensed response equals the full one."""
    p = jeffcott(gm=0.0)
    s = p.system
    rotor = [s.index(1, "uy"), s.index(1, "uz")]
    W = 1.3
    F = s.unbalance_amplitude(W)
    X = np.linalg.solve(s.dynamic_stiffness(W, W).toarray(), F)
    for master in (rotor, p.nl_index):
        hc = HarmonicCondensation(s, master, W, [W])
        R = hc.recover(hc.solve(F), F)[:, 0]
        np.testing.assert_allclose(R, X, rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------------------ massless

def test_guyan_first_modal_reduction_of_massless_stator():
    """γ_m = 0: the massless stator DOFs carry the contact, so the modal reduction keeps them
    as physical coordinates with zero mass rows next to the rotor modes; with every mode kept
    the reduced model is exact (its dynamic stiffness reproduces the full response)."""
    p = jeffcott(gm=0.0)
    s = p.system
    r = modal_truncation(s, 2, p.nl_index)
    assert r.n == 4 and r.massless.size == 2
    np.testing.assert_array_equal(r.M[r.massless], 0.0)
    W = 0.8
    F = s.unbalance_amplitude(W)
    X = np.linalg.solve(s.dynamic_stiffness(W, W).toarray(), F)
    Xr = r.expand(np.linalg.solve(r.dynamic_stiffness(W, W), r.project(F)))
    np.testing.assert_allclose(Xr, X, rtol=1e-12, atol=1e-14)


def test_guyan_condensation_of_linear_massless_dofs_is_static_exact():
    """Massless DOFs without nonlinear forces are condensed statically (exact for a static
    load and for undamped massless DOFs at any frequency: their rows of M, C are zero)."""
    s = random_system(massless=(20, 21, 33))
    # make the massless DOFs undamped so the Guyan condensation is exact dynamically
    C = s.C.tolil()
    G = s.G["shaft"].tolil()
    for i in (20, 21, 33):
        C[i, :] = 0; C[:, i] = 0; G[i, :] = 0; G[:, i] = 0
    s.C, s.G = C.tocsr(), {"shaft": G.tocsr()}
    g = guyan(s, [20, 21, 33])
    w = 0.6
    F = np.zeros(s.n, complex)
    F[[0, 7, 50]] = [1, 2j, -1]
    X = spla.spsolve(s.dynamic_stiffness(w, 0.3).tocsc(), F)
    Xg = g.expand(np.linalg.solve(g.dynamic_stiffness(w, 0.3), g.project(F)))
    np.testing.assert_allclose(Xg, X, rtol=1e-10, atol=1e-10 * np.abs(X).max())
    # modal truncation of this system (Guyan first) has modes with the static relation on
    # the massless DOFs: K_s· φ = 0
    r = modal_truncation(s, 6)
    res = (s.K @ r.basis)[[20, 21, 33]]
    assert np.abs(res).max() < 1e-10 * np.abs(s.K @ r.basis).max()


# ------------------------------------------------------------------------------ problem API

def _fd_jacobian(f, x, h=1e-7):
    f0 = f(x)
    J = np.empty((f0.size, x.size))
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = h * max(1.0, abs(x[j]))
        J[:, j] = (f(x + dx) - f(x - dx)) / (2 * dx[j])
    return J


def test_full_coordinates_rhs_is_the_equation_of_motion():
    """The one first-order form (full_coordinates; NonlinearProblem.rhs calls it) against the
    equation of motion written out densely: x' = [v; M⁻¹(f_u + f_0 − (C + ΩG) v − K q + f_nl)],
    its Jacobian against central differences."""
    p = jeffcott(law="smooth_linear", c_c=0.3, rotor_offset=0.2)
    f = full_coordinates(p)
    n = p.n
    M, C, K, G = (A.toarray() for A in p.system.matrices_at(0.0))
    for _ in range(5):
        x = RNG.normal(size=2 * n) * 2
        t = RNG.uniform(0, 10)
        q, v = x[:n], x[n:]
        speed = float(p.speed_law.omega(np.array([t]))[0])
        r = (p.external_force(t)[:, 0] - (C + speed * G) @ v - K @ q
             + p.force(q, v, p.speed_law.phi(np.array([t])), speed=speed)[:, 0])
        expect = np.concatenate([v, np.linalg.solve(M, r)])
        # round-off of a 4-DOF solve with entries O(10)
        np.testing.assert_allclose(f.rhs(t, x), expect, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(p.rhs(t, x), expect, rtol=1e-13, atol=1e-13)
        # central differences (h = 1e-7 relative): truncation ~1e-7 of the smooth contact law
        Jfd = _fd_jacobian(lambda y: f.rhs(t, y), x)
        np.testing.assert_allclose(f.rhs_jacobian(t, x), Jfd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(p.rhs_jacobian(t, x).toarray(), f.rhs_jacobian(t, x),
                                   rtol=0, atol=0)


@pytest.mark.parametrize("gm", [0.5, 0.0])
@pytest.mark.parametrize("contact", ["damping", "slip_friction"])
def test_reduced_problem_rhs_jacobian_matches_finite_differences(gm, contact):
    """Modal-reduced Jeffcott with contact (smooth law with contact damping, or friction with
    the regularized slip direction tanh(v_t/v_reg) and tangential damping: velocity-dependent
    forces, so the massless first-order DOFs need the Newton velocity solve). 40 draws in a
    row on one problem, so each velocity solve is warm-started from the previous draw's: a
    start where the clipped damping force is 0 (∂f/∂v = 0 there) once stopped the solve after
    one step (wrong v_b, ~20 % Jacobian errors on 9 % of draws), and tanh friction made plain
    Newton cycle (30 % of draws). FD step 1e-5: the tanh case's rhs carries the velocity
    solve's round-off, amplified by 1/v_reg (FD error at 1e-5 below 2e-6, here 1e-7)."""
    ring = (dict(c_c=0.3, epsilon=0.05) if contact == "damping" else
            dict(c_c=0.3, c_t=0.2, epsilon=0.05, rotor_radius=5.0, slip_regularization=0.1))
    p = jeffcott(gm=gm, law="smooth_linear", **ring)
    rp = ReducedProblem(p, modal_truncation(p.system, 2 if gm == 0 else 4, p.nl_index))
    rng = np.random.default_rng(2718)
    for _ in range(40):
        x = rng.normal(size=rp.n_state)
        x[:rp.n] *= 2.5  # in contact for most draws
        J = rp.rhs_jacobian(0.7, x)
        Jfd = _fd_jacobian(lambda y: rp.rhs(0.7, y), x, h=1e-5)
        np.testing.assert_allclose(J, Jfd, rtol=1e-5, atol=2e-6 * np.abs(Jfd).max())


def test_reduced_problem_forces_and_external_force_are_projections():
    p = rig()
    r = modal_truncation(p.system, 10, p.nl_index)
    rp = ReducedProblem(p, r)
    t = np.array([0.0, 0.013, 0.2])
    np.testing.assert_allclose(rp.external_force(t), r.project(p.external_force(t)),
                               rtol=1e-12, atol=1e-12 * np.abs(p.external_force(t)).max())
    eta = RNG.normal(size=(10, 3)) * 1e-3
    q = r.expand(eta)
    fq = p.force(q, 0 * q, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(rp.force(eta, 0 * eta, [0.0, 1.0, 2.0]), r.project(fq),
                               rtol=1e-12, atol=1e-12 * np.abs(fq).max())
