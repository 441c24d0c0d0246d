"""The compiled per-sample kernels of the general contact geometries (issue 17 item 1):
flexible_ring_contact between rings that are NOT coaxial (the general pairing, full pair rows
L_n, L_t) and blade_casing_contact on a casing ring with Fourier interpolation (dense shape
functions N⁽ᵏ⁾ = S⁽ᵏ⁾(θ) A, with and without ``points`` snapping) — each against the element's
vectorized ``evaluate`` on random states (force, ∂f/∂u, ∂f/∂v), and a time march through the
compiled loop against the vectorized path on a shipped model turned into each case.
"""
import numpy as np
import pytest
import yaml

from windmill_fe import load_model
from windmill_fe.io.sources import shipped_model_path
from windmill_fe.problem.nonlinear import NonlinearProblem, SpoolState
from windmill_fe.solvers.time import integrate
from windmill_fe.system.assembly import assemble

from test_time_compiled import (_kernel_error, _ring_pair, _same, casing_kernel_error,
                                march_two_rings, ring_kernel_error)

RNG = np.random.default_rng(1717)

# ------------------------------------------------------------------------------ flexible rings

RING_VARIANTS = [
    dict(),                                                     # frictionless, inner spins
    dict(mu=0.2),                                               # Coulomb (sign)
    dict(mu=0.2, c_t=30.0, slip_regularization=5.0, c_c=10.0),  # tanh, damping
    dict(frame="rotating", c_c=10.0, mu=0.1, c_t=20.0),         # co-rotating DOFs (N term)
    dict(rotating="outer", other_spool="hp", mu=0.2, c_c=5.0),  # both rings spin (spools)
    dict(frame="rotating", rotating="outer", other_spool="hp", mu=0.1, c_t=20.0,
         slip_regularization=5.0),
    dict(safeguard=False, c_c=10.0, mu=0.1),
    dict(stiffness_per="point", k_c=1e7, offset=2e-4, mu=0.1, c_c=1e-2),
]


@pytest.mark.parametrize("law", ["linear", "hunt_crossley", "smooth_linear"])
def test_flexible_ring_kernel_of_non_coaxial_rings_matches_evaluate(law):
    """Rings of 12 and 16 nodes, the outer one's centre 1 mm off the inner one's (radial gap
    2.5 mm: an eccentric pairing, n_k ≠ e_r of the inner ring), every spin / frame /
    friction / damping / safeguard variant: kernel = ``evaluate`` per sample (with and without
    Jacobians) to 1e-12 of (1 + max |entry|). Round-off only: the same sums in another order
    (the Grams L_xᵀ diag(w) L_y pair by pair instead of batched products; measured ≤ 1e-14).
    The regularized friction at v_reg = 5 m/s (slip ≲ 3 m/s: tanh not saturated — at deep
    saturation (1 − s²)/v_reg carries no significant digit, see test_time_compiled)."""
    ratios = {"lp": 1.0, "hp": -0.6}
    worst = 0.0
    for variant in RING_VARIANTS:
        el = _ring_pair(12, 16, shift=1e-3, law=law, **variant)
        assert not el.coaxial
        worst = max(worst, ring_kernel_error(el, ratios, 3, RNG))
    assert worst < 1e-12, worst


def _shifted_two_rings(shift=3e-4):
    """models/two_rings.yaml with the outer ring's nodes moved by ``shift`` along y (the rings
    no longer coaxial; gap 0.5 mm − shift on +y)."""
    data = yaml.safe_load(shipped_model_path("two_rings").read_text())
    for node in data["nodes"]:
        if node["id"] > 100:
            node["y"] = float(node["y"]) + shift
    return load_model(text=yaml.safe_dump(data))


def test_flexible_ring_kernel_of_the_shifted_shipped_rings_matches_evaluate():
    """The shipped two_rings (16 + 16 nodes, 1024 points) with the outer ring 0.3 mm off
    centre, inner ring spinning, friction and damping: kernel = ``evaluate`` to 1e-12 of
    (1 + max |entry|) (round-off, as above; measured 2e-15)."""
    m = _shifted_two_rings()
    (el,) = [e for e in m.elements if e.type_name == "flexible_ring_contact"]
    assert not el.coaxial
    ratios = {"lp": 1.0}
    worst = 0.0
    for variant in (dict(), dict(c_t=50.0, c_c=20.0, frame="rotating", slip_regularization=5.0)):
        el.params.update(variant)
        el.refresh()
        worst = max(worst, ring_kernel_error(el, ratios, 2, RNG))
    assert worst < 1e-12, worst


def test_compiled_march_of_non_coaxial_rings():
    """The shifted two_rings in 10 modes, one revolution released from the inner ring pushed
    0.8 mm along y (in contact), generalized-α 64/rev: ``compiled=True`` (which needs a kernel
    for every element) reproduces the vectorized path to 1e-10 relative, same Newton
    evaluations (the same algorithm; round-off only, measured 3e-15)."""
    m = _shifted_two_rings()
    (el,) = [e for e in m.elements if e.type_name == "flexible_ring_contact"]
    assert not el.coaxial
    fast, ref = march_two_rings(m)
    assert _same(fast, ref, 1e-10) < 1e-10
    assert fast.njev == ref.njev


# ------------------------------------------------------------------------------ blade casing

def _fourier_bladed_disc(points=None):
    """models/bladed_disc_casing.yaml with the casing ring Fourier-interpolated."""
    data = yaml.safe_load(shipped_model_path("bladed_disc_casing").read_text())
    (bc,) = [e for e in data["elements"] if e["type"] == "blade_casing_contact"]
    bc["interpolation"] = "fourier"
    if points:
        bc["points"] = int(points)
    return load_model(text=yaml.safe_dump(data))


@pytest.mark.parametrize("points", [None, 256])
def test_blade_casing_fourier_kernel_matches_evaluate(points):
    """The shipped bladed disc (23 blades) on its 32-node casing ring with Fourier
    interpolation (exact contact angle, or snapped to 256 points) — equally and unevenly
    spaced nodes — every friction / damping / torsion / friction-on-casing variant: kernel =
    ``evaluate`` per sample to 1e-12 of (1 + max |entry|). Round-off only: both sum against
    the fields in coefficient space (S (A w)), but ``evaluate`` builds the harmonics by
    repeated products (error ~ m ε) and sums in another order; the penetration
    δ = |a| − ρ_c(θ) is a difference of two radii, so the force carries an absolute round-off
    of ~k_c R ε per blade (measured ≤ 3e-13). Regularized friction at v_reg = 20 m/s (tanh
    not saturated, as in test_time_compiled)."""
    m = _fourier_bladed_disc(points)
    (bc,) = [e for e in m.elements if e.type_name == "blade_casing_contact"]
    assert bc.params["interpolation"] == "fourier"
    assert casing_kernel_error(m, bc) < 1e-12


def test_compiled_march_of_the_bladed_disc_in_a_fourier_casing():
    """bladed_disc_casing with the casing ring Fourier-interpolated, 12 modes, one revolution
    from the linear state, generalized-α 128/rev: ``compiled=True`` vs the vectorized path to
    1e-10 relative, same Newton evaluations (round-off only, measured 2e-12); the blades rub
    at most samples."""
    p = NonlinearProblem(assemble(_fourier_bladed_disc()))
    kw = dict(n_revolutions=1, x0="linear", method="generalized_alpha", reduced=12,
              dofs="outputs")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    (bc,) = p.elements
    rows = [list(ref.dof_labels).index(d) for d in bc.dofs()]
    st = bc.kinematics(ref.q[rows], ref.v[rows] if ref.v is not None else 0 * ref.q[rows],
                       SpoolState.make(ref.phi, ref.omega, {"rotor": 1.0}))
    assert np.mean(np.any(st["f_n"] > 0, axis=0)) > 0.5     # blades rub most of the time
    assert _same(fast, ref, 1e-10) < 1e-10
    assert fast.njev == ref.njev


def test_without_numba_the_new_kernels_run_as_plain_python(monkeypatch):
    """numba missing (simulated): the non-coaxial ring kernel and the Fourier-casing kernel run
    as plain Python with the same numbers (1e-12 of (1 + max |entry|), round-off as above) —
    the packing of their parameters is read in full (an offset past the packed list fails
    here, where numba would read past it silently)."""
    from windmill_fe.element import kernels
    monkeypatch.setattr(kernels, "_NUMBA", False)
    el = _ring_pair(6, 8, shift=5e-4, points=32, mu=0.2, c_t=10.0, c_c=5.0,
                    slip_regularization=5.0, frame="rotating")
    assert ring_kernel_error(el, {"lp": 1.0}, 1, RNG) < 1e-12
    m = _fourier_bladed_disc(64)
    (bc,) = [e for e in m.elements if e.type_name == "blade_casing_contact"]
    bc.params.update(mu=0.3, c_c=0.001, c_t=0.2, torsion=True)
    bc.refresh()
    ratios = {s: m.spool_ratio(s) for s in m.spools}
    n = len(bc.dofs())
    sc = 3 * abs(bc.clearance())
    u, v = RNG.normal(size=(n, 1)) * sc, RNG.normal(size=(n, 1)) * 50 * sc
    kern = bc.compiled_kernel(ratios.__getitem__)
    assert _kernel_error(bc, kern, u, v, RNG.uniform(-5, 5, 1), RNG.normal(size=1) * 100,
                         ratios)[0] < 1e-12
