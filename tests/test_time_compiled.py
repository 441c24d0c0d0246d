"""The compiled time-marching path (windmill_fe.solvers.marching, windmill_fe.element.kernels): the
elements' compiled per-sample kernels against their vectorized ``evaluate``, and the compiled
step loops / right-hand sides against the vectorized NumPy path of the same methods
(``integrate(..., compiled=False)``, today's code) — the same algorithm, so the same answers to
round-off — on the seed's 4-DOF rotor/stator with friction (Table 4.1), on a Craig–Bampton
reduced rig model over a run-up, with several elements, with an element that offers no kernel,
and through the step-cut fallback. The new explicit 'rk4' is checked against the closed-form
steady state of the linear Jeffcott rotor (fourth order) and against Exudyn-independent
references in benchmarks/time_marching.py.
"""
import itertools

import numpy as np
import pytest

from windmill_fe import load_model
from windmill_fe.system.assembly import assemble
from windmill_fe.element import NonlinearElement
from windmill_fe.problem.nonlinear import NonlinearProblem, SpeedLaw, SpoolState
from windmill_fe.system.reduction import craig_bampton
from windmill_fe.solvers import fixed_step
from windmill_fe.solvers.time import integrate
from windmill_fe_elements.ring_contact import RingContact

from test_time import H_r, jeffcott, rig

RNG = np.random.default_rng(2718)


def table_4_1(speed=1.2):
    """The shipped 4-DOF model (Table 4.1, μ = 0.1) at a speed of full annular rub."""
    return NonlinearProblem(assemble(load_model("jeffcott_4dof")), speed=speed)


# ------------------------------------------------------------------------------ kernels


def _kernel_error(el, kern, u, v, phi, om, ratios):
    """Largest difference, per sample, of the kernel's force (with and without Jacobians) and
    Jacobians from ``evaluate``'s, relative to 1 + the largest entry of each."""
    phase = SpoolState.make(phi, om, ratios)
    f, Ju, Jv = el.evaluate(u, v, phase, jacobian=True)
    f_only = el.evaluate(u, v, phase, jacobian=False)[0]
    assert np.any(f) and np.any(Ju)  # in contact at some samples
    worst = 0.0
    for j in range(u.shape[1]):
        fk, Juk, Jvk = kern(u[:, j], v[:, j], phi[j], om[j])
        fk2 = kern(u[:, j], v[:, j], phi[j], om[j], jacobian=False)[0]
        for a, b in ((fk, f[:, j]), (fk2, f_only[:, j]), (Juk, Ju[..., j]), (Jvk, Jv[..., j])):
            worst = max(worst, np.abs(a - b).max() / (1.0 + np.abs(b).max()))
    return worst, f

RING_VARIANTS = [
    dict(),
    dict(mu=0.3),
    dict(mu=0.3, rotor_radius=0.5),
    dict(mu=0.3, rotor_radius=0.5, slip_regularization=0.1),
    dict(mu=0.3, friction_on_stator=False, c_t=0.5),
    dict(c_c=0.4, c_t=0.5, tangential_velocity="whirl"),
    dict(c_c=0.4, c_t=0.5, mu=0.2, rotor_radius=0.5, slip_regularization=0.05),
    dict(rotor_offset=0.3, rotor_offset_phase=0.4, stator_offset=0.2, stator_offset_phase=-1.1,
         mu=0.2),
    dict(stator_spool="lp", stator_offset=0.2, stator_offset_phase=0.7, mu=0.2,
         rotor_radius=0.5, c_t=0.3),
    dict(safeguard=False, c_c=0.6),
    dict(grounded=True, mu=0.2, c_c=0.3, rotor_offset=0.1),
]


@pytest.mark.parametrize("law", ["linear", "hunt_crossley", "smooth_linear"])
def test_ring_contact_kernel_matches_evaluate_on_random_states(law):
    """Every variant of ring_contact: the kernel's force and Jacobians equal ``evaluate``'s
    (with and without Jacobians) per sample. Tolerance 1e-12 of (1 + max |entry|): NumPy's
    vectorized tanh / exp / log1p / cos differ from libm's by a few ulps, and the tanh
    derivative (1 − s²)/v_reg amplifies them near saturation (measured ≤ 1e-13)."""
    ratios = {"shaft": 1.0, "lp": -0.7}
    worst = 0.0
    for variant in RING_VARIANTS:
        p = dict(rotor_node=1, stator_node=2, clearance=1.0, law=law, k_c=20.0)
        p.update(variant)
        if p.pop("grounded", False):
            p.pop("stator_node")
        el = RingContact(p, name="rub", spool="shaft")
        kern = el.compiled_kernel(ratios.__getitem__)
        n = 2 if el.grounded else 4
        nt = 12
        u = RNG.normal(size=(n, nt)) * 0.8
        v = RNG.normal(size=(n, nt))
        u[:, 0] = 0.0   # concentric rings: the kernel's fallback normal
        phi, om = RNG.uniform(-10, 10, nt), RNG.normal(size=nt) * 2
        worst = max(worst, _kernel_error(el, kern, u, v, phi, om, ratios)[0])
    assert worst < 1e-12, worst


# ------------------------------------------------------------------------------ fixed step

def _same(a, b, tol):
    """Largest difference of two time histories relative to the largest amplitude."""
    assert a.q.shape == b.q.shape
    return np.abs(a.q - b.q).max() / np.abs(b.q).max()


@pytest.mark.parametrize("method", ["generalized_alpha", "newmark"])
def test_compiled_fixed_step_matches_vectorized_on_the_4dof_rub(method):
    """Table 4.1 with friction in full annular rub, 60 revolutions at 64 steps/rev from the
    linear steady state: the compiled step loop reproduces today's vectorized loop (same
    Newton iterations, same evaluations) — the final state to 1e-10 (the same arithmetic in
    another order: round-off, measured 0)."""
    p = table_4_1()
    kw = dict(n_revolutions=60, x0="linear", method=method, rho_inf=0.8, steps_per_rev=64,
              store_velocity=True)
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert fast.amplitude("rotor") > 2.0 + 1.0          # in contact (clearance 2)
    assert np.abs(fast.q[:, -1] - ref.q[:, -1]).max() < 1e-10
    assert np.abs(fast.v[:, -1] - ref.v[:, -1]).max() < 1e-10
    assert _same(fast, ref, 1e-10) < 1e-10
    assert (fast.nfev, fast.njev, fast.n_steps) == (ref.nfev, ref.njev, ref.n_steps)


def test_compiled_matches_vectorized_on_craig_bampton_rig_run_up():
    """rig_setup_A reduced by Craig–Bampton (8 modes + 4 boundary DOFs), one ring contact
    (smooth law, μ = 0.1), a run-up at 2 Hz/s from the 1st critical speed (in contact; the
    unbalance's Ω̇ term, the
    iteration matrix refreshed along the ramp): compiled vs vectorized to 1e-10 relative
    (round-off of the 12 × 12 products, measured 1e-13); and at constant speed."""
    p = rig()
    cb = craig_bampton(p.system, 8, p.nl_index)
    law = SpeedLaw.ramp(float(p.speed_law.omega(np.zeros(1))[0]), 2 * np.pi * 2.0)
    kw = dict(method="generalized_alpha", x0="linear", dofs="outputs", reduced=cb)
    for extra in (dict(t_span=(0.0, 0.4), speed_law=law), dict(n_revolutions=3)):
        fast = integrate(p, compiled=True, **kw, **extra)
        ref = integrate(p, compiled=False, **kw, **extra)
        assert ref.env_amplitude[1].max() > 1e-4      # the stator moves: contact
        assert _same(fast, ref, 1e-10) < 1e-10
        assert (fast.njev, fast.nlu) == (ref.njev, ref.nlu)
    assert ref.nlu == 1 and fast.nlu == 1   # constant speed: one factorisation


class CubicSpring(NonlinearElement):
    """A third-party-like element without a compiled kernel: an isotropic cubic spring
    f = −k₃ |r|² r on one node's (uy, uz) (vectorized ``evaluate`` only)."""

    type_name = "test_cubic_spring"

    def __init__(self, node, k3):
        super().__init__({}, name="cubic")
        self.node, self.k3 = node, k3

    @property
    def nodes(self):
        return (self.node,)

    def dofs(self):
        return ((self.node, "uy"), (self.node, "uz"))

    def evaluate(self, u, v, phase, jacobian=True):
        r2 = u[0] ** 2 + u[1] ** 2
        f = -self.k3 * r2 * u
        if not jacobian:
            return f, None, None
        nt = u.shape[1]
        Ju = np.empty((2, 2, nt))
        Ju[0, 0] = -self.k3 * (r2 + 2 * u[0] ** 2)
        Ju[1, 1] = -self.k3 * (r2 + 2 * u[1] ** 2)
        Ju[0, 1] = Ju[1, 0] = -self.k3 * 2 * u[0] * u[1]
        return f, Ju, np.zeros((2, 2, nt))


def test_element_without_kernel_keeps_the_vectorized_path():
    """A problem with an element that offers no kernel integrates through ``evaluate`` by
    default (identical to ``compiled=False``), and ``compiled=True`` says why it cannot."""
    base = table_4_1()
    (rub,) = base.elements
    p = NonlinearProblem(base.system, [rub, CubicSpring(1, 0.01)], speed=1.2)
    assert getattr(CubicSpring, "compiled_kernel", None) is None   # the protocol's default
    kw = dict(n_revolutions=5, x0="linear", method="generalized_alpha")
    auto = integrate(p, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert np.array_equal(auto.q, ref.q)
    assert np.abs(auto.q - integrate(base, **kw).q).max() > 1e-3   # the spring acts
    with pytest.raises(ValueError, match="kernel for every nonlinear element"):
        integrate(p, compiled=True, **kw)
    with pytest.raises(ValueError, match="kernel for every nonlinear element"):
        integrate(p, compiled=True, n_revolutions=1, method="DOP853")


def test_several_elements_with_kernels_sum_on_shared_dofs():
    """The rotor/stator rub plus a grounded Hunt–Crossley bumper on the stator (sharing the
    stator DOFs): compiled sum of both kernels vs the vectorized sum, to 1e-10."""
    base = table_4_1()
    (rub,) = base.elements
    bumper = RingContact(dict(rotor_node=2, clearance=1.5, law="hunt_crossley", k_c=50.0,
                              c_c=0.05, mu=0.05), name="bumper", spool="shaft")
    p = NonlinearProblem(base.system, [rub, bumper], speed=1.2)
    kw = dict(n_revolutions=20, x0="linear", method="generalized_alpha")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert fast.amplitude("stator") > 1.5       # the bumper is hit
    assert _same(fast, ref, 1e-10) < 1e-10


def test_step_cuts_of_the_compiled_loop_go_through_the_python_step(monkeypatch):
    """With at most 2 Newton iterations some steps at contact onset fail and are cut: the
    compiled loop hands exactly those to the Python step (counted) and still reproduces the
    vectorized run to 1e-10."""
    p = jeffcott(speed=1.2)
    calls = []
    original = fixed_step.run_fixed

    def counting(*a, **k):
        calls.append(k.get("start") is not None)
        return original(*a, **k)

    monkeypatch.setattr(fixed_step, "run_fixed", counting)
    kw = dict(n_revolutions=10, x0=None, method="newmark", max_newton=2, steps_per_rev=32)
    fast = integrate(p, compiled=True, **kw)
    n_fallback = len(calls)
    ref = integrate(p, compiled=False, **kw)
    assert 10 <= n_fallback < 320 and all(calls[:n_fallback])   # measured 27 of 320 steps
    assert _same(fast, ref, 1e-10) < 1e-10


# ------------------------------------------------------------------------------ first order

@pytest.mark.parametrize("method", ["DOP853", "Radau"])
def test_compiled_rhs_matches_vectorized_for_scipy_methods(method):
    """solve_ivp with the compiled right-hand side (and Jacobian for Radau): the same steps,
    so the same samples to 1e-10 (measured bitwise), at constant speed and on a ramp."""
    p = table_4_1()
    for extra in (dict(n_revolutions=8), dict(t_span=(0.0, 40.0),
                                              speed_law=SpeedLaw.ramp(0.8, 0.01))):
        kw = dict(x0="linear", method=method, **extra)
        fast = integrate(p, compiled=True, **kw)
        ref = integrate(p, compiled=False, **kw)
        assert fast.nfev == ref.nfev
        assert _same(fast, ref, 1e-10) < 1e-10


def test_rk4_is_fourth_order_on_the_linear_jeffcott_and_compiled_equals_python():
    """The explicit fixed-step 'rk4' from the exact linear steady state (gap 50: no contact):
    the error against the closed form R = m e Ω² e^{iπ/2} H_r(Ω) after 10 revolutions falls
    by 2⁴ per halving of the step (ratio in [12, 20]: asymptotic fourth order); the compiled
    loop equals the Python steps to 1e-12 relative."""
    w = 0.8
    p = jeffcott(h=50.0, speed=w)
    R = 1j * w * w * H_r(w)
    errs = []
    for spr in (32, 64):
        th = integrate(p, n_revolutions=10, x0="linear", method="rk4", steps_per_rev=spr)
        z = th.complex("node1")
        errs.append(np.abs(z - R * np.exp(1j * th.phi)).max() / abs(R))
    assert 12 < errs[0] / errs[1] < 20, errs
    fast = integrate(p, n_revolutions=3, x0="linear", method="rk4", compiled=True)
    slow = integrate(p, n_revolutions=3, x0="linear", method="rk4", compiled=False)
    assert _same(fast, slow, 1e-12) < 1e-12


# ------------------------------------------------------------------------------ blade casing

def _bladed(p_extra=None, **kw):
    from windmill_fe_elements.blade_casing import BladeCasingContact
    p = dict(disc_node=1, blades=7, blade_length=0.3, hub_radius=0.1, casing_radius=0.42,
             k_c=1e4, missing=[2])
    p.update(p_extra or {})
    el = BladeCasingContact(p, name="bc", spool="shaft")
    el.bind({1: (0.0, 0.0, 0.0), 2: (0.0, 0.0, 0.0)})
    return el


@pytest.mark.parametrize("law", ["linear", "hunt_crossley", "smooth_linear"])
def test_blade_casing_rigid_kernel_matches_evaluate_on_random_states(law):
    """blade_casing_contact on a rigid casing (7 slots, one blade missing), with and without
    torsion, friction (sign and tanh), normal and tangential damping: kernel = ``evaluate``
    per sample; tolerance as for ring_contact (measured ≤ 2e-13)."""
    ratios = {"shaft": 1.3}
    worst = 0.0
    for mu, ct, c, torsion, vreg in itertools.product([0, 0.3], [0, 0.2], [0, 0.3],
                                                       [False, True], [0, 0.05]):
        el = _bladed(dict(law=law, c_c=c, c_t=ct, mu=mu, torsion=torsion,
                          slip_regularization=vreg))
        kern = el.compiled_kernel(ratios.__getitem__)
        n = 3 if torsion else 2
        u, v = RNG.normal(size=(n, 8)) * 0.02, RNG.normal(size=(n, 8))
        phi, om = RNG.uniform(-5, 5, 8), RNG.normal(size=8) * 3
        worst = max(worst, _kernel_error(el, kern, u, v, phi, om, ratios)[0])
    assert worst < 1e-12, worst


def test_compiled_march_with_blades_on_a_rigid_casing():
    """The 4-DOF rotor carrying 5 blades (tips at 1.5) in a rigid casing of radius 3.2 (no
    ring contact), generalized-α: compiled vs vectorized to 1e-10."""
    from windmill_fe_elements.blade_casing import BladeCasingContact
    base = table_4_1()
    el = BladeCasingContact(dict(disc_node=1, blades=5, blade_length=1.5, casing_radius=3.2,
                                 k_c=20.0, mu=0.1), name="blades", spool="shaft")
    p = NonlinearProblem(base.system, [el], speed=1.2)
    kw = dict(n_revolutions=20, x0="linear", method="generalized_alpha")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert fast.amplitude("rotor") > 3.2 - 1.5     # the tips touch
    assert _same(fast, ref, 1e-10) < 1e-10


def test_without_numba_the_vectorized_path_runs(monkeypatch):
    """numba missing (simulated): the default runs the vectorized path with the same result,
    ``compiled=True`` says what is missing, and the kernels still run as plain Python."""
    from windmill_fe.element import kernels
    p = table_4_1()
    kw = dict(n_revolutions=3, x0="linear", method="generalized_alpha")
    ref = integrate(p, compiled=False, **kw)
    monkeypatch.setattr(kernels, "_NUMBA", False)
    assert np.array_equal(integrate(p, **kw).q, ref.q)
    with pytest.raises(ValueError, match="numba"):
        integrate(p, compiled=True, **kw)
    (rub,) = p.elements
    kern = rub.compiled_kernel(lambda s: 1.0)
    u, v = np.array([2.5, 0.3, 0.1, 0.0]), np.array([0.1, 1.0, 0.0, 0.2])
    f_py = kern(u, v, 0.3, 1.2)[0]
    f_vec = rub.evaluate(u[:, None], v[:, None], SpoolState.make(0.3, 1.2, {"shaft": 1.0}),
                         jacobian=False)[0][:, 0]
    assert np.abs(f_py - f_vec).max() < 1e-12


def test_compiled_fixed_step_with_a_massless_damped_stator():
    """Case A (γ_m = 0: the stator DOFs are massless, damped): the compiled generalized-α
    handles the zero rows of M as the vectorized loop does (to 1e-10); 'rk4' needs the
    first-order form, so it runs the Python steps (massless velocities by Newton)."""
    p = jeffcott(gm=0.0, speed=1.2)
    kw = dict(n_revolutions=10, x0="linear", method="generalized_alpha")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert fast.amplitude("node2") > 0.1        # the stator is pushed
    assert _same(fast, ref, 1e-10) < 1e-10
    with pytest.raises(ValueError, match="massless"):
        integrate(p, n_revolutions=1, method="rk4", compiled=True)


def test_blade_casing_ring_kernel_matches_evaluate_on_random_states():
    """The shipped bladed disc (23 blades) on its 32-node casing ring with linear shape
    functions — and the same casing with unevenly spaced nodes — every friction / damping /
    torsion variant: kernel = ``evaluate`` per sample to 1e-12 of (1 + max |entry|). The
    regularized friction is taken at v_reg = 20 m/s, where tanh is not saturated: at deep
    saturation (1 − s²)/v_reg carries no significant digit (NumPy's and libm's tanh differ by
    an ulp there, and 1 − s² by 25 %); the sign law v_reg = 0 covers the saturated case."""
    m = load_model("bladed_disc_casing")
    (bc,) = [e for e in m.elements if e.type_name == "blade_casing_contact"]
    assert bc.params["interpolation"] == "linear" and bc.geo.uniform
    assert casing_kernel_error(m, bc) < 1e-12   # Fourier casing: test_element_kernels_general


def casing_kernel_error(m, bc):
    """Largest ``_kernel_error`` of the blade_casing_contact ``bc`` of model ``m`` over every
    friction / damping / torsion / friction-on-casing variant, on its casing ring and on the
    same ring with unevenly spaced nodes (``bc`` is left bound to the uneven ring)."""
    ratios = {s: m.spool_ratio(s) for s in m.spools}
    ids = [int(i) for i in bc.params["casing"]]
    xyz = m.coords(ids)
    centre = bc.geo.centre
    ang = np.arctan2(xyz[:, 2] - centre[1], xyz[:, 1] - centre[0])
    ang = ang + 0.3 * (2 * np.pi / len(ids)) * np.sin(np.arange(len(ids)))    # uneven
    r = np.hypot(xyz[:, 1] - centre[0], xyz[:, 2] - centre[1])
    uneven = {int(bc.params["disc_node"]): tuple(m.coords([bc.params["disc_node"]])[0])}
    uneven.update({i: (xyz[k, 0], centre[0] + r[k] * np.cos(ang[k]),
                       centre[1] + r[k] * np.sin(ang[k])) for k, i in enumerate(ids)})
    sc = 3 * abs(bc.clearance())
    worst = 0.0
    for geometry in ("uniform", "uneven"):
        if geometry == "uneven":
            assert bc.bind(uneven) == [] and not bc.geo.uniform
        for mu, ct, c, torsion, vreg, onc in itertools.product(
                [0, 0.3], [0, 0.2], [0, 0.001], [False, True], [0, 20.0], [True, False]):
            if onc is False and not mu:
                continue
            bc.params.update(mu=mu, c_t=ct, c_c=c, torsion=torsion, slip_regularization=vreg,
                             friction_on_casing=onc)
            bc.refresh()
            kern = bc.compiled_kernel(ratios.__getitem__)
            n = len(bc.dofs())
            u, v = RNG.normal(size=(n, 3)) * sc, RNG.normal(size=(n, 3)) * 50 * sc
            phi, om = RNG.uniform(-5, 5, 3), RNG.normal(size=3) * 100
            err, f = _kernel_error(bc, kern, u, v, phi, om, ratios)
            assert np.any(f[2:])          # the casing nodes are loaded
            worst = max(worst, err)
    return worst




def test_compiled_march_of_the_shipped_bladed_disc_in_its_casing_ring():
    """models/bladed_disc_casing.yaml (23 blades, 32-node casing ring, linear shape functions,
    μ = 0.15) in 12 modes, one revolution from the linear state, generalized-α 128/rev:
    compiled vs vectorized to 1e-10 relative (measured 5e-13)."""
    p = NonlinearProblem(assemble(load_model("bladed_disc_casing")))
    kw = dict(n_revolutions=1, x0="linear", method="generalized_alpha", reduced=12,
              dofs="outputs")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert _same(fast, ref, 1e-10) < 1e-10
    assert fast.njev == ref.njev


# ------------------------------------------------------------------------------ flexible rings

def _ring_pair(n_in, n_out, r_in=0.05, r_out=0.0525, shift=0.0, **params):
    """Two coaxial (or shifted) node rings in the plane x = 0 and their contact element."""
    from windmill_fe_elements.flexible_ring import FlexibleRingContact
    coords = {}
    for base, n, r in ((1, n_in, r_in), (101, n_out, r_out)):
        for k in range(n):
            a = 2 * np.pi * k / n
            coords[base + k] = (0.0, (shift if base == 101 else 0.0) + r * np.cos(a),
                                r * np.sin(a))
    p = dict(inner=list(range(1, n_in + 1)), outer=list(range(101, 101 + n_out)), points=256,
             law="linear", k_c=5e9, mu=0.1, offset=0.0)
    p.update(params)
    el = FlexibleRingContact(p, name="rings", spool="lp")
    assert el.bind(coords) == []
    return el


def test_flexible_ring_kernel_matches_evaluate_on_random_states():
    """flexible_ring_contact (coaxial rings): the shipped two_rings model (16 + 16 nodes, 1024
    points) and rings of 12 and 16 nodes, each ring spinning or not, inertial or rotating
    frame, friction (sign, tanh), normal and tangential damping: kernel = ``evaluate`` per
    sample to 1e-12 of (1 + max |entry|) (measured 8e-15; the Grams by a direct DFT instead of
    the FFT). Non-coaxial rings: test_element_kernels_general."""
    m = load_model("two_rings")
    (shipped,) = [e for e in m.elements if e.type_name == "flexible_ring_contact"]
    ratios = {"lp": 1.0}
    worst = 0.0
    cases = [(shipped, dict(mu=0.1)), (shipped, dict(mu=0.1, c_t=50.0, c_c=20.0,
                                                    frame="rotating")),
             (shipped, dict(mu=0.1, slip_regularization=5.0, rotating="outer",
                            other_spool="lp", c_c=20.0))]
    pair = _ring_pair(12, 16)
    cases += [(pair, dict()), (pair, dict(mu=0.2, c_t=30.0, slip_regularization=2.0)),
              (pair, dict(frame="rotating", c_c=10.0, mu=0.1))]
    for el, variant in cases:
        el.params.update(dict(mu=0.0, c_t=0.0, c_c=0.0, slip_regularization=0.0,
                              frame="inertial", rotating="inner", other_spool=None), **variant)
        el.refresh()
        worst = max(worst, ring_kernel_error(el, ratios, 2))
    assert worst < 1e-12, worst


def ring_kernel_error(el, ratios, nt, rng=RNG):
    """``_kernel_error`` of a flexible_ring_contact on ``nt`` random states: displacements of
    twice the clearance, velocities 100 times that per second, random angles and speeds."""
    kern = el.compiled_kernel(ratios.__getitem__)
    n = len(el.dofs())
    sc = 2 * abs(el.clearance())
    u, v = rng.normal(size=(n, nt)) * sc, rng.normal(size=(n, nt)) * 100 * sc
    phi, om = rng.uniform(-5, 5, nt), rng.normal(size=nt) * 50
    return _kernel_error(el, kern, u, v, phi, om, ratios)[0]


def march_two_rings(model):
    """(compiled, vectorized) time histories of a two_rings-like model in 10 modes, one
    revolution released from the inner ring (nodes 1–16) pushed 0.8 mm along y, generalized-α
    64/rev; the inner ring checked to move (> 0.1 mm)."""
    s = assemble(model)
    p = NonlinearProblem(s)
    x0 = np.zeros(2 * s.n)
    x0[[s.index(node, "uy") for node in range(1, 17)]] = 8e-4
    kw = dict(n_revolutions=1, x0=x0, method="generalized_alpha", reduced=10,
              steps_per_rev=64, dofs="outputs")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert np.abs(ref.q).max() > 1e-4
    return fast, ref


def test_compiled_march_of_the_shipped_two_rings():
    """models/two_rings.yaml (two flexible tubes in line contact, the inner one spinning) in
    10 modes, one revolution released from the inner ring pushed 0.8 mm along y (gap
    0.5 mm: in contact), generalized-α 64/rev: compiled vs vectorized to 1e-10 relative."""
    fast, ref = march_two_rings(load_model("two_rings"))
    assert _same(fast, ref, 1e-10) < 1e-10
    assert fast.njev == ref.njev


def test_an_interrupt_during_a_python_step_cut_keeps_the_samples(monkeypatch):
    """An interrupt (Ctrl-C) while the compiled loop's failed step is cut by the Python step
    returned a KeyError ('state': the Python step's partial statistics) instead of the samples
    so far: now the march stops there, success False, 'interrupted …', its samples those of
    the uninterrupted run (the same steps: exact equality)."""
    from windmill_fe.problem.reduced import ReducedProblem
    p = jeffcott(speed=1.2)
    kw = dict(n_revolutions=10, x0=None, method="newmark", max_newton=2, steps_per_rev=32,
              progress=False, compiled=True)
    full = integrate(p, **kw)
    original = ReducedProblem._nl_eval
    calls = []

    def evaluate(self, *a, **k):   # Python force evaluations: the initial acceleration, cuts
        calls.append(1)
        if len(calls) == 40:
            raise KeyboardInterrupt
        return original(self, *a, **k)

    monkeypatch.setattr(ReducedProblem, "_nl_eval", evaluate)
    part = integrate(p, **kw)
    assert len(calls) == 40   # interrupted inside a step cut
    assert not part.success and part.message.startswith("interrupted at t = ")
    n = len(part.t)
    assert 0 < n < len(full.t)
    assert np.array_equal(part.q, full.q[:, :n]) and np.array_equal(part.t, full.t[:n])
