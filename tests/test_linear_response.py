"""FRF and unbalance response (windmill_fe.linear) against closed forms and each other:
the SDOF FRF in closed form (every kind), direct against modal superposition (all modes: the
same linear algebra two ways), massless DOFs (the static part), free-free warnings, the
Jeffcott unbalance response in closed form, spool ratios and argument errors. The systems and
the tiny test element come from tests/test_linear.py.

Tolerances, and why:

* 1e-8 FRF direct vs modal (relative to max |H|): the same linear algebra two ways, each at
  ~1e-12; the margin covers the biorthonormalisation of nearly degenerate pairs.
* closed forms (SDOF, Jeffcott) to 1e-12 – 1e-10 relative: dense solves of well-conditioned
  1–4 DOF systems carry ~1e-15; a wrong sign or factor shows at ≥ 1e-3.
"""
from __future__ import annotations

import numpy as np
import pytest

from windmill_fe.linear import frf, unbalance_response
from windmill_fe.model import Output, Unbalance
from test_linear import (TWO_PI, _MatrixElement, _model, beam, jeffcott,  # noqa: F401
                         massless_damper_system, rotor_system, system)


def test_sdof_frf_closed_form_and_kinds():
    m, c, k = 1.5, 12.0, 6.0e4
    s = system([(3, "uy")], [[m]], [[c]], [[k]])
    f = np.linspace(0.0, 60.0, 301)
    w = TWO_PI * f
    ref = 1.0 / (k - m * w ** 2 + 1j * c * w)
    for method in ("direct", "modal"):
        h = frf(s, [(3, "uy")], [(3, "uy")], f, method=method)
        assert h.H.shape == (301, 1, 1) and h.kind == "receptance" and h.method == method
        np.testing.assert_allclose(h.H[:, 0, 0], ref, rtol=1e-10)
    mob = frf(s, [(3, "uy")], [(3, "uy")], f, kind="mobility")
    np.testing.assert_allclose(mob.H[:, 0, 0], 1j * w * ref, rtol=1e-10)
    acc = frf(s, 0, 0, f, kind="accelerance")
    np.testing.assert_allclose(acc.H[:, 0, 0], -(w ** 2) * ref, rtol=1e-10)
    np.testing.assert_allclose(acc.to("receptance").H[1:, 0, 0], ref[1:], rtol=1e-10)
    assert h.inputs == [(3, "uy")] and h.outputs == [(3, "uy")]


@pytest.mark.parametrize("speed", [0.0, 2.0])
def test_frf_direct_equals_modal_all_modes(speed):
    """Gyroscopic, non-proportionally damped Jeffcott with coupled tilt (complex modes, left ≠
    right eigenvectors; at standstill exactly repeated pairs): full modal expansion = direct."""
    s = jeffcott(k12=0.3, c=0.05)
    f = np.linspace(0.0, 0.6, 400)
    ins = [(1, "uy"), (1, "rz")]
    outs = [(1, "uy"), (1, "uz"), (1, "ry")]
    hd = frf(s, ins, outs, f, speed=speed)
    hm = frf(s, ins, outs, f, speed=speed, method="modal")
    scale = np.abs(hd.H).max()
    np.testing.assert_allclose(hm.H, hd.H, rtol=0, atol=1e-8 * scale)


def test_frf_direct_equals_modal_beam_rotor():
    s = rotor_system(n_el=12)
    f = np.linspace(1.0, 400.0, 300)
    ins = [(4, "uy"), (8, "uz")]
    outs = [(4, "uy"), (4, "uz"), (8, "rz")]
    hd = frf(s, ins, outs, f, speed=1000.0)
    hm = frf(s, ins, outs, f, speed=1000.0, method="modal")
    np.testing.assert_allclose(hm.H, hd.H, rtol=0, atol=1e-8 * np.abs(hd.H).max())


def test_frf_modal_massless_dof_static_part():
    """Massless undamped DOF: its static compliance (the infinite eigenvalues) is added, so
    the full modal FRF still equals the direct one, also for inputs and outputs there."""
    m, kr, kc, ks = 2.0, 1.0e4, 3.0e4, 5.0e3
    K = np.array([[kr + kc, -kc], [-kc, kc + ks]])
    s = system([(1, "uy"), (2, "uy")], np.diag([m, 0.0]), np.diag([4.0, 0.0]), K)
    f = np.linspace(0.0, 30.0, 200)
    hd = frf(s, [0, 1], [0, 1], f)
    hm = frf(s, [0, 1], [0, 1], f, method="modal")
    np.testing.assert_allclose(hm.H, hd.H, rtol=0, atol=1e-10 * np.abs(hd.H).max())
    s2, _ = massless_damper_system()
    hd = frf(s2, [0, 2], [0, 1, 2, 3], f)
    hm = frf(s2, [0, 2], [0, 1, 2, 3], f, method="modal")
    np.testing.assert_allclose(hm.H, hd.H, rtol=0, atol=1e-10 * np.abs(hd.H).max())


def test_frf_sparse_modal_equals_dense_modal_truncated():
    """Sparse route (Krylov–Schur right vectors, inverse-iteration left vectors) against the
    dense one with the same 12 modes: the same truncated sum."""
    s = rotor_system(n_el=30)
    f = np.linspace(1.0, 300.0, 200)
    ins, outs = [(10, "uy"), (20, "uz")], [(10, "uy"), (15, "uz")]
    a = frf(s, ins, outs, f, speed=800.0, method="modal", n_modes=12, sparse=False)
    b = frf(s, ins, outs, f, speed=800.0, method="modal", n_modes=12, sparse=True)
    np.testing.assert_allclose(b.H, a.H, rtol=0, atol=1e-8 * np.abs(a.H).max())
    # and the truncation is good below the 12th mode (sanity, not a tolerance claim)
    d = frf(s, ins, outs, f[:50], speed=800.0)
    assert np.abs(b.H[:50] - d.H).max() < 0.05 * np.abs(d.H).max()


def test_frf_modal_free_free_warns():
    s = beam(6)
    with pytest.warns(RuntimeWarning, match="rigid-body"):
        frf(s, [(0, "uy")], [(0, "uy")], [10.0, 20.0], method="modal")


# ============================================================================ unbalance

def test_unbalance_response_jeffcott_sdof():
    """Disc m on isotropic k, c with unbalance m e at phase θ: Y = m e Ω² e^{iθ} /
    (k − mΩ² + icΩ), Z = −iY; circular forward orbit of radius |Y|."""
    m, k, c, me, th = 3.0, 2.0e5, 40.0, 1e-4, 0.7
    s = system([(5, "uy"), (5, "uz")], np.eye(2) * m, np.eye(2) * c, np.eye(2) * k,
               unbalances=[(5, me, th)], outputs={"disc": [(5, "uy"), (5, "uz")]})
    W = np.linspace(0.0, 600.0, 121)
    r = unbalance_response(s, W)
    Y = me * W ** 2 * np.exp(1j * th) / (k - m * W ** 2 + 1j * c * W)
    np.testing.assert_allclose(r.Y[:, 0], Y, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(r.Z[:, 0], -1j * Y, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(r.amplitude("disc"), np.abs(Y), rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(r.phase("disc")[1:], np.angle(Y[1:]), rtol=1e-12)
    np.testing.assert_allclose(r.semi_minor[1:, 0], np.abs(Y[1:]), rtol=1e-10)
    assert np.all(r.whirl[1:, 0] == "forward")
    cz = r.complex_amplitude("disc")
    assert cz.shape == (2, len(W))
    # by node id and by (node, dof), same numbers
    r2 = unbalance_response(s, W, outputs=[5, (5, "uz")])
    np.testing.assert_allclose(r2.Y[:, 0], Y, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(r2.Y[:, 1], -1j * Y, rtol=1e-12, atol=1e-300)
    assert np.all(np.isnan(r2.Z[:, 1]))
    assert r2.output_names == ["node 5", "5.uz"]


def test_unbalance_spool_ratio():
    """A spool at twice the reference speed: excitation at ω = 2Ω with m e (2Ω)²."""
    m, k, c, me = 1.0, 1.0e4, 5.0, 1e-3
    s = system([(1, "uy"), (1, "uz")], np.eye(2) * m, np.eye(2) * c, np.eye(2) * k,
               unbalances=[(1, me, 0.0)], ratio=2.0)
    W = np.linspace(10.0, 100.0, 10)
    r = unbalance_response(s, W)
    w = 2 * W
    np.testing.assert_allclose(r.Y[:, 0], me * w ** 2 / (k - m * w ** 2 + 1j * c * w), rtol=1e-12)
    assert r.ratio == 2.0
    np.testing.assert_allclose(r.excitation_frequency, w)


def test_unbalance_via_assembly_and_errors():
    m, k, c = 2.0, 1e4, 10.0
    E = _MatrixElement
    els = [E({"dofs": [(1, "uy"), (1, "uz")], "M": np.eye(2) * m, "C": np.eye(2) * c,
              "K": np.eye(2) * k}, spool="rotor")]
    s = _model(els, [Unbalance(1, "rotor", 1e-3, 0.0)], {"disc": Output("disc", 1, ("uy", "uz"))})
    r = unbalance_response(s, [50.0, 70.0])
    assert r.output_names == ["disc"]
    np.testing.assert_allclose(r.Y[:, 0], 1e-3 * np.array([50.0, 70.0]) ** 2 /
                               (k - m * np.array([50.0, 70.0]) ** 2 + 1j * c * np.array([50, 70])),
                               rtol=1e-12)
    with pytest.raises(ValueError, match="unknown output 'nope'.*disc"):
        unbalance_response(s, [1.0], outputs=["nope"])
    with pytest.raises(ValueError, match="node 7"):
        unbalance_response(s, [1.0], outputs=[7])
    with pytest.raises(ValueError, match="unknown spool"):
        unbalance_response(s, [1.0], spool="hp")
    with pytest.raises(ValueError, match="speeds"):
        unbalance_response(s, [])
    s2 = system([(1, "uy"), (1, "uz")], np.eye(2), K=np.eye(2))
    with pytest.raises(ValueError, match="no unbalance"):
        unbalance_response(s2, [1.0])
