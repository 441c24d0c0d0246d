"""YAML ``modal_damping:`` (issue 7): C_modal = Σ 2ζ_k ω_k (Mφ_k)(Mφ_k)ᵀ on the seed's free-free
test-rig shaft (models/rig_shaft_free_free.yaml), checked against the undamped model's own
modes and the closed-form modal FRF."""
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

import windmill_fe as wf
from windmill_fe import linear
from windmill_fe.system import assembly
from windmill_fe.errors import ModelError

FREE_FREE = (Path(__file__).parents[1] / "models" / "rig_shaft_free_free.yaml").read_text()
ZETA = np.array([0.01, 0.02, 0.005])  # first three bending pairs (55.5, 152.9, 299.4 Hz)
DAMPING = """
modal_damping:
  ratios:
    - {frequency: 55.5 Hz, ratio: 0.01}
    - {mode: 2, ratio: 0.02}
    - {frequency: 1881.5 rad/s, ratio: 0.005}
"""


def load(extra: str, name="shaft.yaml"):
    return wf.load_model(name, text=FREE_FREE + extra)


@pytest.fixture(scope="module")
def shafts():
    s0 = wf.assemble(load(""))
    s = wf.assemble(load(DAMPING))
    return s0, s


def _zeta(modes):
    return -modes.eigenvalues.real / np.abs(modes.eigenvalues)


@pytest.mark.parametrize("sparse", [False, True])
def test_modal_ratios_come_back_exactly(shafts, sparse):
    s0, s = shafts
    m0 = linear.modal(s0, 0.0, 10, sparse=sparse)
    m = linear.modal(s, 0.0, 10, sparse=sparse)
    target = np.repeat(ZETA, 2)  # each y/z pair (a cluster) gets the ratio
    # eigen-solver round-off only: measured 4e-11 (dense QZ), 6e-11 (sparse Krylov) relative
    assert_allclose(_zeta(m)[:6], target, rtol=(1e-9 if sparse else 1e-10))
    # the 4th and 5th pairs were not listed: undamped (round-off: 1e-14 dense, 4e-12 sparse)
    assert np.all(np.abs(_zeta(m)[6:]) < 1e-10)
    # undamped frequency unchanged, damped one ω√(1−ζ²) (round-off: 1.3e-11 measured)
    w0 = np.abs(m0.eigenvalues)
    assert_allclose(np.abs(m.eigenvalues), w0, rtol=1e-10)
    assert_allclose(m.eigenvalues.imag[:6], w0[:6] * np.sqrt(1 - target ** 2), rtol=1e-10)
    assert m.n_rigid == m0.n_rigid == 6
    # the applied table: the six rigid modes excluded, clusters of 2 for the bending pairs
    t = s.modal_damping
    assert t.n_rigid == 6 and list(t.multiplicity[:3]) == [2, 2, 2]
    assert_allclose(t.ratio[:3], ZETA, rtol=0) and not np.any(t.ratio[3:])
    # the ROSS frequencies of this shaft (models/rig_shaft_free_free.yaml header, 5 digits)
    assert_allclose(t.frequency_hz[:3], [55.504, 152.89, 299.44], rtol=1e-4)


def test_rigid_body_modes_stay_undamped(shafts):
    _, s = shafts
    # the six rigid-body motions built from the node coordinates (x along the shaft):
    # translations ux, uy, uz; rotation about x (rx); about z: uy = x θ, rz = θ;
    # about y: uz = −x θ, ry = θ
    dofs = s.dofs
    x = np.array([s.model.nodes[n].xyz[0] for n, _ in dofs])
    name = np.array([d for _, d in dofs])
    R = np.zeros((s.n, 6))
    for j, d in enumerate(("ux", "uy", "uz", "rx")):
        R[name == d, j] = 1.0
    R[name == "uy", 4], R[name == "rz", 4] = x[name == "uy"], 1.0
    R[name == "uz", 5], R[name == "ry", 5] = -x[name == "uz"], 1.0
    K = s.K.toarray()
    scale = np.abs(K).max() * np.abs(R).max()
    assert np.abs(K @ R).max() < 1e-9 * scale  # they are rigid-body motions of this K
    # mass-normalised rigid-body modes: their modal damping coefficients RᵀCR (2ζω of a
    # rigid mode, 1/s) against 2ζ₁ω₁ = 7 1/s of the first bending pair; what is left is the
    # round-off of φ_kᵀMR = 0 in the flexible modes (measured 9e-17 relative)
    Mr = R.T @ s.M.toarray() @ R
    Rn = R @ np.linalg.inv(np.linalg.cholesky(Mr)).T
    assert_allclose(Rn.T @ s.M.toarray() @ Rn, np.eye(6), atol=1e-12)  # the normalisation
    CR = Rn.T @ s.C.toarray() @ Rn
    c1 = 2 * ZETA[0] * 2 * np.pi * s.modal_damping.frequency_hz[0]
    assert np.abs(CR).max() < 1e-9 * c1, np.abs(CR).max() / c1


def test_c_modal_is_diagonal_in_the_undamped_modes(shafts):
    s0, s = shafts
    lam, Phi = sla.eigh(s0.K.toarray(), s0.M.toarray())  # independent solve, mass-normalised
    w = np.sqrt(np.abs(lam))
    Cm = Phi.T @ s.C.toarray() @ Phi
    expect = np.zeros(s.n)
    expect[6:12] = 2 * np.repeat(ZETA, 2) * w[6:12]  # 6 rigid, then the three bending pairs
    # the y/z pairs are exactly degenerate: within a pair Cm is 2ζω·I whatever basis eigh
    # chose, so the whole matrix is diagonal; round-off relative to max 2ζω (measured 1.2e-11)
    assert_allclose(Cm, np.diag(expect), atol=1e-9 * expect.max())


def test_frf_matches_the_modal_closed_form(shafts):
    s0, s = shafts
    lam, Phi = sla.eigh(s0.K.toarray(), s0.M.toarray())
    w_k = np.sqrt(np.abs(lam[6:]))
    zeta = np.zeros(w_k.size)
    zeta[:6] = np.repeat(ZETA, 2)
    i_end, i_mid = s.index(1, "uy"), s.index(11, "uy")
    f_res = w_k[[0, 2, 4]] / (2 * np.pi)
    f = np.concatenate([f_res, [30.0, 100.0, 420.0]])
    H = linear.frf(s, [(1, "uy")], [(1, "uy"), (11, "uy")], f).H[:, :, 0]
    w = 2 * np.pi * f
    # closed form: rigid modes −φφᵀ/ω², flexible φφᵀ/(ω_k² − ω² + 2iζ_k ω_k ω)
    po, pi = Phi[[i_end, i_mid]], Phi[i_end]
    den = w_k[None, :] ** 2 - w[:, None] ** 2 + 2j * zeta * w_k * w[:, None]
    H_ref = (po[:, 6:][None] * pi[6:] / den[:, None, :]).sum(-1) \
        - (po[:, :6] * pi[:6]).sum(-1)[None] / w[:, None] ** 2
    # exact modal damping: the direct solve equals the modal sum up to round-off (6e-10
    # measured: the conditioning of the low modes, ε λ_max/λ₁)
    assert_allclose(H, H_ref, rtol=1e-8)
    # single-mode closed form at each resonance: H ≈ Σ_pair φ_o φ_i / (2iζω²). Its imaginary
    # part is the resonant pair's alone up to the off-resonance damped pairs (measured
    # ≤ 5e-5); the real part carries the rigid-body and other modes (up to 6 % of |H|, in
    # quadrature: |H| within 0.3 % measured)
    for j, k in enumerate((0, 2, 4)):
        pair = [6 + k, 7 + k]
        single = (Phi[i_end, pair] ** 2).sum() / (2j * ZETA[j] * w_k[k] ** 2)
        assert abs(H[j, 0].imag / single.imag - 1) < 1e-3, (j, H[j, 0], single)
        assert abs(abs(H[j, 0]) / abs(single) - 1) < 0.01, (j, H[j, 0], single)


def test_default_ratio_covers_the_lowest_clusters():
    s = wf.assemble(load("""
modal_damping:
  ratios: [{mode: 2, ratio: 0.03}]
  default: 0.004
  modes: 4
"""))
    t = s.modal_damping
    assert_allclose(t.ratio[:5], [0.004, 0.03, 0.004, 0.004, 0.0], rtol=0)
    z = _zeta(linear.modal(s, 0.0, 10))
    assert_allclose(z, np.repeat([0.004, 0.03, 0.004, 0.004, 0.0], 2), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("yaml_text, path, line, words", [
    ("  ratios: [{mode: 1, ratio: -0.01}]", "modal_damping.ratios[0].ratio", 2, ">= 0"),
    ("  ratios: [{mode: 1, ratio: 1.5}]", "modal_damping.ratios[0].ratio", 2, "[0, 1)"),
    ("  ratios: [{mode: 1, ratio: 0.01, zeta: 2}]", "modal_damping.ratios[0].zeta", 2,
     "unknown key 'zeta'"),
    ("  ratios: [{mode: 1, frequency: 55 Hz, ratio: 0.01}]", "modal_damping.ratios[0]", 2,
     "exactly one of frequency, mode (found frequency and mode)"),
    ("  ratios: [{ratio: 0.01}]", "modal_damping.ratios[0]", 2, "(found neither)"),
    ("  ratio: [{mode: 1, ratio: 0.01}]", "modal_damping.ratio", 2, "did you mean 'ratios'"),
    ("  default: 0.01", "modal_damping", 2, "default: needs modes:"),
    ("  ratios: {mode: 1, ratio: 0.01}", "modal_damping.ratios", 2, "expected a list"),
])
def test_bad_entries_are_located_at_load(yaml_text, path, line, words):
    with pytest.raises(ModelError) as exc:
        load("\nmodal_damping:\n" + yaml_text + "\n")
    text = str(exc.value)
    n0 = FREE_FREE.count("\n") + 1
    assert f"shaft.yaml:{n0 + line}:" in text and path in text and words in text, text


@pytest.mark.parametrize("yaml_text, path, words", [
    # 80 Hz lies between the first two pairs (55.5, 152.9 Hz): the error names the nearest
    ("  ratios:\n    - {frequency: 80 Hz, ratio: 0.01}", "modal_damping.ratios[0].frequency",
     "no model mode within 10 % of 80 Hz: the nearest is mode 1 at 55.5036 Hz (-30.6 %)"),
    ("  ratios:\n    - {mode: 200, ratio: 0.01}", "modal_damping.ratios[0].mode",
     "mode 200: the model has 80 flexible mode clusters"),
    ("  ratios:\n    - {mode: 1, ratio: 0.01}\n    - {frequency: 56 Hz, ratio: 0.02}",
     "modal_damping.ratios[1]", "this entry and modal_damping.ratios[0] both give a ratio "
     "to mode 1 at 55.5036 Hz"),
])
def test_bad_matches_are_located_at_assembly(yaml_text, path, words):
    m = load("\nmodal_damping:\n" + yaml_text + "\n")
    with pytest.raises(ModelError) as exc:
        wf.assemble(m)
    text = str(exc.value)
    line = FREE_FREE.count("\n") + 3 + yaml_text.count("\n")  # the last entry's line
    assert f"shaft.yaml:{line}:" in text and path in text and words in text, text


def test_too_many_dofs_is_refused(monkeypatch):
    m = load(DAMPING)
    monkeypatch.setattr(assembly, "MODAL_DAMPING_MAX_DOFS", 100)  # the shaft has 126 DOFs
    with pytest.raises(ModelError, match=r"the model has 126 DOFs with mass, at most 100"):
        wf.assemble(m)



def test_uncoupled_part_with_a_massless_node():
    # the shaft plus an uncoupled stator: a 0.5 kg mass on two 1e5 N/m springs in series
    # through a massless node (condensed statically): ω = √(k/2 / m) = 316.23 rad/s (50.33 Hz)
    text = FREE_FREE.replace("\nelements:\n", """
  - {id: 30, x: 2.0}
  - {id: 31, x: 2.0}
elements:
  - {type: point_mass, node: 30, mass: 0.5, dofs: [uy, uz]}
  - {type: bearing, nodes: [30, 31], k: 1.0e5}
  - {type: bearing, nodes: [31], k: 1.0e5}
""").replace("\noutputs:", """
modal_damping:
  ratios:
    - {frequency: 50 Hz, ratio: 0.03}
    - {frequency: 55 Hz, ratio: 0.01}
outputs:""")
    s = wf.assemble(wf.load_model("stator.yaml", text=text))
    f_stator = np.sqrt(0.5e5 / 0.5) / (2 * np.pi)
    t = s.modal_damping
    # closed form of the condensed stator mode (round-off of the condensation, ~1e-15)
    assert_allclose(t.frequency_hz[0], f_stator, rtol=1e-12)
    assert_allclose(t.ratio[:2], [0.03, 0.01], rtol=0) and list(t.multiplicity[:2]) == [2, 2]
    z = _zeta(linear.modal(s, 0.0, 4))
    assert_allclose(z, [0.03, 0.03, 0.01, 0.01], rtol=1e-9)  # eigen-solver round-off
    # the two parts stay uncoupled (exact zeros), the massless node has no damping at all
    stator = [s.index(n, d) for n in (30, 31) for d in ("uy", "uz")]
    shaft = np.setdiff1d(np.arange(s.n), stator)
    C = s.C.toarray()
    assert not C[np.ix_(shaft, stator)].any() and not C[stator[2:]].any()


def test_python_built_modal_damping():
    # the dataclasses without a YAML file: same matrix, errors carry the given path
    import dataclasses
    from windmill_fe.model import ModalDamping, ModalRatio
    base = dataclasses.replace(load(""), locate=None, source=None)
    md = ModalDamping((ModalRatio(0.01, frequency=2 * np.pi * 55.5), ModalRatio(0.02, mode=2),
                       ModalRatio(0.005, frequency=1881.5)))
    s = wf.assemble(dataclasses.replace(base, modal_damping=md))
    ref = wf.assemble(load(DAMPING))
    assert_allclose(s.C.toarray(), ref.C.toarray(), rtol=0, atol=0)  # same numbers, same path
    bad = ModalDamping((ModalRatio(0.01, mode=99, path="my.entry"),))
    with pytest.raises(ModelError, match=r"my\.entry\.mode: mode 99: the model has 80"):
        wf.assemble(dataclasses.replace(base, modal_damping=bad))


def test_subspace_iteration_path_matches_dense(shafts, monkeypatch):
    # components above MODAL_DENSE_MAX_DOFS DOFs with mass get their lowest modes by block
    # subspace iteration: forced here on the shaft's four parts (axial, torsion, two planes)
    _, s_dense = shafts
    monkeypatch.setattr(assembly, "MODAL_DENSE_MAX_DOFS", 10)
    s = wf.assemble(load(DAMPING))
    t = s.modal_damping
    assert t.frequency_hz.size < s_dense.modal_damping.frequency_hz.size  # only the lowest
    # same matrix up to the iteration's convergence (backward error 1e-14; measured 2e-11)
    C, Cd = s.C.toarray(), s_dense.C.toarray()
    assert np.abs(C - Cd).max() < 1e-9 * np.abs(Cd).max()
    # dense eigh resolves λ₁ to ~ε λ_max/λ₁ only (measured 3e-11 apart)
    assert_allclose(t.frequency_hz[:3], s_dense.modal_damping.frequency_hz[:3], rtol=1e-10)
    assert list(t.multiplicity[:3]) == [2, 2, 2]  # both copies of each pair found
    z = _zeta(linear.modal(s, 0.0, 8))
    # measured 1.6e-10 relative (dense: 4e-11)
    assert_allclose(z[:6], np.repeat(ZETA, 2), rtol=1e-9)
    assert np.all(np.abs(z[6:]) < 1e-10)


def test_cross_coupled_stiffness_uses_the_conservative_part(monkeypatch):
    # a bearing with k_yz = −k_zy makes K non-symmetric; the ratios refer to the undamped modes
    # of the symmetric part, on both paths (the subspace iteration used to stall on the
    # non-symmetric K: residual 1.6e-8, found by benchmarks/linear.py)
    from windmill_fe_elements.bearing import Bearing
    model = load("""
modal_damping:
  ratios:
    - {frequency: 55.5 Hz, ratio: 0.01}
    - {frequency: 152.9 Hz, ratio: 0.02}
""")
    node = min(model.nodes)
    # soft (a few Hz on the 0.9 kg shaft), so the bending modes stay where they were
    model.elements.append(Bearing(dict(nodes=[node], kyy=300.0, kzz=300.0, kyz=100.0,
                                       kzy=-100.0), name="cross"))
    dense = wf.assemble(model)
    assert abs(dense.K - dense.K.T).max() > 100  # really non-symmetric
    monkeypatch.setattr(assembly, "MODAL_DENSE_MAX_DOFS", 10)
    sub = wf.assemble(model)
    C, Cd = sub.C.toarray(), dense.C.toarray()
    # same matrix up to the subspace iteration's convergence (as the symmetric case above)
    assert np.abs(C - Cd).max() < 1e-9 * np.abs(Cd).max()
    Ks = 0.5 * (dense.K + dense.K.T).toarray()
    w2 = sla.eigh(Ks, dense.M.toarray(), eigvals_only=True)
    w_flex = np.sqrt(w2[w2 > (2 * np.pi * 0.1) ** 2])  # above the rigid-body modes' round-off
    f_sym = w_flex / (2 * np.pi)
    # every cluster of the table is a frequency of the symmetric part (eigh to ~1e-10)
    for f in sub.modal_damping.frequency_hz:
        assert np.min(np.abs(f_sym - f) / f) < 1e-8
