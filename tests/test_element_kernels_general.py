"""The compiled per-sample kernels of the general contact geometries (issue 17 item 1):
flexible_ring_contact between rings that are NOT coaxial (the general pairing, full pair rows
L_n, L_t) and blade_casing_contact on a casing ring with Fourier interpolation (dense shape
functions N⁽ᵏ⁾ = S⁽ᵏ⁾(θ) A, with and without ``points`` snapping) — each against the element's
vectorized ``evaluate`` on random states (force, ∂f/∂u, ∂f/∂v), and a time march through the
compiled loop against the vectorized path on a shipped model turned into each case.
"""
import itertools

import numpy as np
import pytest
import yaml

from windmill_fe import load_model
from windmill_fe.io.sources import shipped_model_path
from windmill_fe.problem.nonlinear import NonlinearProblem, SpoolState
from windmill_fe.solvers.time import integrate
from windmill_fe.system.assembly import assemble

from test_time_compiled import _kernel_error, _ring_pair, _same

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
    (the Grams L_xᵀ diag(w) L_y pair by pair instead of batched products; measured ≤ 3e-14).
    The regularized friction at v_reg = 5 m/s (slip ≲ 3 m/s: tanh not saturated — at deep
    saturation (1 − s²)/v_reg carries no significant digit, see test_time_compiled)."""
    ratios = {"lp": 1.0, "hp": -0.6}
    worst = 0.0
    for variant in RING_VARIANTS:
        el = _ring_pair(12, 16, shift=1e-3, law=law, **variant)
        assert not el.coaxial
        kern = el.compiled_kernel(ratios.__getitem__)
        n = len(el.dofs())
        sc = 2 * abs(el.clearance())
        u, v = RNG.normal(size=(n, 3)) * sc, RNG.normal(size=(n, 3)) * 100 * sc
        phi, om = RNG.uniform(-5, 5, 3), RNG.normal(size=3) * 50
        worst = max(worst, _kernel_error(el, kern, u, v, phi, om, ratios)[0])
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
    (1 + max |entry|) (round-off, as above)."""
    m = _shifted_two_rings()
    (el,) = [e for e in m.elements if e.type_name == "flexible_ring_contact"]
    assert not el.coaxial
    ratios = {"lp": 1.0}
    worst = 0.0
    for variant in (dict(), dict(c_t=50.0, c_c=20.0, frame="rotating", slip_regularization=5.0)):
        el.params.update(variant)
        el.refresh()
        kern = el.compiled_kernel(ratios.__getitem__)
        n = len(el.dofs())
        sc = 2 * abs(el.clearance())
        u, v = RNG.normal(size=(n, 2)) * sc, RNG.normal(size=(n, 2)) * 100 * sc
        phi, om = RNG.uniform(-5, 5, 2), RNG.normal(size=2) * 50
        worst = max(worst, _kernel_error(el, kern, u, v, phi, om, ratios)[0])
    assert worst < 1e-12, worst


def test_compiled_march_of_non_coaxial_rings():
    """The shifted two_rings in 10 modes, one revolution released from the inner ring pushed
    0.8 mm along y (in contact), generalized-α 64/rev: ``compiled=True`` (which needs a kernel
    for every element) reproduces the vectorized path to 1e-10 relative, same Newton
    evaluations (the same algorithm; round-off only)."""
    s = assemble(_shifted_two_rings())
    p = NonlinearProblem(s)
    x0 = np.zeros(2 * s.n)
    x0[[s.index(node, "uy") for node in range(1, 17)]] = 8e-4
    kw = dict(n_revolutions=1, x0=x0, method="generalized_alpha", reduced=10,
              steps_per_rev=64, dofs="outputs")
    fast = integrate(p, compiled=True, **kw)
    ref = integrate(p, compiled=False, **kw)
    assert np.abs(ref.q).max() > 1e-4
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


def _uneven(bc, m):
    """The casing nodes of ``bc`` moved round their circle (uneven spacing): coordinates."""
    ids = [int(i) for i in bc.params["casing"]]
    xyz = m.coords(ids)
    centre = bc.geo.centre
    ang = np.arctan2(xyz[:, 2] - centre[1], xyz[:, 1] - centre[0])
    ang = ang + 0.3 * (2 * np.pi / len(ids)) * np.sin(np.arange(len(ids)))
    r = np.hypot(xyz[:, 1] - centre[0], xyz[:, 2] - centre[1])
    out = {int(bc.params["disc_node"]): tuple(m.coords([bc.params["disc_node"]])[0])}
    out.update({i: (xyz[k, 0], centre[0] + r[k] * np.cos(ang[k]),
                    centre[1] + r[k] * np.sin(ang[k])) for k, i in enumerate(ids)})
    return out


@pytest.mark.parametrize("points", [None, 256])
def test_blade_casing_fourier_kernel_matches_evaluate(points):
    """The shipped bladed disc (23 blades) on its 32-node casing ring with Fourier
    interpolation (exact contact angle, or snapped to 256 points) — equally and unevenly
    spaced nodes — every friction / damping / torsion / friction-on-casing variant: kernel =
    ``evaluate`` per sample to 1e-12 of (1 + max |entry|). Round-off only: ``evaluate`` sums
    against the fields in coefficient space (S (A w)), the kernel with the nodal shape
    functions ((S A) w), and builds the harmonics by repeated products (error ~ m ε; measured
    ≤ 4e-13). Regularized friction at v_reg = 20 m/s (tanh not saturated, as in
    test_time_compiled)."""
    m = _fourier_bladed_disc(points)
    (bc,) = [e for e in m.elements if e.type_name == "blade_casing_contact"]
    ratios = {s: m.spool_ratio(s) for s in m.spools}
    sc = 3 * abs(bc.clearance())
    worst = 0.0
    for geometry in ("uniform", "uneven"):
        if geometry == "uneven":
            assert bc.bind(_uneven(bc, m)) == [] and not bc.geo.uniform
        for mu, ct, c, torsion, vreg, onc in itertools.product(
                [0, 0.3], [0, 0.2], [0, 0.001], [False, True], [0, 20.0], [True, False]):
            if onc is False and not mu:
                continue
            bc.params.update(mu=mu, c_t=ct, c_c=c, torsion=torsion, slip_regularization=vreg,
                             friction_on_casing=onc)
            bc.refresh()
            assert bc.params["interpolation"] == "fourier"
            kern = bc.compiled_kernel(ratios.__getitem__)
            n = len(bc.dofs())
            u, v = RNG.normal(size=(n, 3)) * sc, RNG.normal(size=(n, 3)) * 50 * sc
            phi, om = RNG.uniform(-5, 5, 3), RNG.normal(size=3) * 100
            err, f = _kernel_error(bc, kern, u, v, phi, om, ratios)
            assert np.any(f[3:])          # the casing nodes are loaded
            worst = max(worst, err)
    assert worst < 1e-12, worst


def test_compiled_march_of_the_bladed_disc_in_a_fourier_casing():
    """bladed_disc_casing with the casing ring Fourier-interpolated, 12 modes, one revolution
    from the linear state, generalized-α 128/rev: ``compiled=True`` vs the vectorized path to
    1e-10 relative, same Newton evaluations (round-off only)."""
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
