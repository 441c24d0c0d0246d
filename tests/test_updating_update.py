"""Least-squares updating on synthetic truth: FRFs of the collet model with parameters
perturbed by ±20 % and 1 % noise are updated back from the nominal (wrong) start to the true
values within the noise-implied uncertainty σ²(JᵀJ)⁻¹."""
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.results import FRF
from windmill_fe.updating.correlation import auto_mac, frac, mac, pair_modes
from windmill_fe.updating.parameters import ParameterSet, parameter
from windmill_fe.updating.sensitivities import ModalModel
from windmill_fe.updating.update import ModalData, modal_frf, peak_pick_modes, update

NOISE = 0.01  # relative complex noise on every FRF line
ZETA = 0.01   # modal damping of the synthetic truth


@pytest.fixture(scope="module")
def synthetic():
    m = wf.load_model("rig_shaft_collets_masses_E")
    ps = ParameterSet([
        parameter("E_shaft", "E", {"material": "steel"}, bounds=(100e9, 400e9)),
        parameter("E_collet", "E", {"material": "collet_steel"}, bounds=(50e9, 2000e9)),
        parameter("m_collet", "point_mass", {"group": "collet_mass"}, bounds=(0.01, 0.5)),
    ], m)
    truth = ps.initial * np.array([1.2, 0.8, 1.2])
    modes = ModalModel(ps).solve(truth)[2]
    f = np.arange(10.0, 800.0, 0.5)
    outs = [(n, "uy") for n in (1, 11, 21, 31, 41)]
    H = modal_frf(modes, [(1, "uy")], outs, f, ZETA)
    rng = np.random.default_rng(7)
    noise = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    meas = FRF(f, H * (1 + NOISE * noise), "receptance", [(1, "uy")], outs)
    return m, ps, truth, modes, meas


def test_modal_frf_matches_direct_frf():
    # modal synthesis with all block modes vs the direct solve of K − ω²M + iωC with
    # proportional damping C = βK: ζ_k = β ω_k / 2 exactly
    beta = 2e-5
    m = wf.load_model("rig_shaft_free_free", overrides=[f"elements[0].beta={beta}"])
    ps = ParameterSet([parameter("E", "E", {"material": "steel"})], m)
    modes = ModalModel(ps).solve(ps.initial)[2]
    f = np.linspace(5, 900, 60)
    zeta = beta * np.sqrt(modes.lam[modes.n_rigid:]) / 2
    H = modal_frf(modes, [(1, "uy")], [(1, "uy"), (11, "uy")], f, zeta)
    from windmill_fe.linear import frf
    ref = frf(wf.assemble(m), [(1, "uy")], [(1, "uy"), (11, "uy")], f).H
    np.testing.assert_allclose(H, ref, rtol=1e-8, atol=1e-12 * np.abs(ref).max())  # round-off


def test_update_recovers_truth_within_noise(synthetic):
    m, ps, truth, modes_true, meas = synthetic
    # stage 1: modes picked from the noisy FRF, frequencies + shapes, from the nominal start
    picked = peak_pick_modes(meas, 20, 780)
    assert picked.frequency_hz.size == 5
    np.testing.assert_allclose(picked.frequency_hz, modes_true.frequency_hz[:5], rtol=2e-3)
    r1 = update(m, picked, ps, objective="frequencies+shapes")
    assert r1.success
    assert np.all(np.abs(r1.error_before) > 0.03)       # the start is wrong by > 3 %
    assert np.all(np.abs(r1.values / truth - 1) < 0.02)  # close (picking accuracy ~1e-3)
    assert np.all(r1.mac_after > 0.999)
    # stage 2: the FRFs themselves, known damping and noise level sigma per residual
    sigma = NOISE / np.sqrt(2)
    r2 = update(m, ModalData(picked.frequency_hz, np.full(5, ZETA)), ps, objective="frf",
                frf=meas, start=r1.values, noise_sigma=sigma, fmin=20, fmax=780)
    assert r2.success
    z = (r2.values - truth) / r2.std
    assert np.all(np.abs(z) < 3.5), z          # 3.5 sigma: p ≈ 5e-4 per parameter
    assert np.all(r2.std / truth < 2e-3), r2.std / truth   # the bound is tight
    # the covariance is the noise's: residual RMS ≈ sigma (chi-square with ~15000 dof)
    band = (meas.frequencies >= 20) & (meas.frequencies <= 780)
    H_fit = modal_frf(r2.modes, meas.inputs, meas.outputs, meas.frequencies[band], ZETA)
    rel = (H_fit - meas.H[band]) / np.abs(meas.H[band])
    assert np.sqrt(np.mean(np.abs(rel) ** 2) / 2) == pytest.approx(sigma, rel=0.03)


def test_regularization_pulls_towards_start(synthetic):
    m, ps, truth, _, meas = synthetic
    picked = peak_pick_modes(meas, 20, 780)
    free = update(m, picked, ps, objective="frequencies")
    tied = update(m, picked, ps, objective="frequencies", regularization=1e2)
    d_free = np.abs(free.values / ps.initial - 1)
    d_tied = np.abs(tied.values / ps.initial - 1)
    assert np.all(d_tied < d_free)   # a heavy Tikhonov weight keeps every parameter nearer x0


def test_result_roundtrip_and_write_model(synthetic, tmp_path):
    m, ps, truth, modes_true, meas = synthetic
    picked = peak_pick_modes(meas, 20, 780)
    r = update(m, picked, ps, objective="frequencies+shapes")
    p = r.save(tmp_path / "r.npz")
    from windmill_fe.results import load_result
    assert load_result(p) == r
    r.write_model(tmp_path / "m.yaml")
    back = wf.load_model(tmp_path / "m.yaml")
    s = wf.assemble(back)
    from windmill_fe.updating.sensitivities import block_index, block_modes
    f = block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:5]
    np.testing.assert_allclose(f, r.f_after, rtol=1e-9)  # written digits: 9 significant
    assert "| E_collet |" in r.table()


def test_correlation_numbers():
    # MAC of orthogonal / parallel vectors, pairing by MAC against a swapped order, FRAC
    A = np.eye(3)[:, :2]
    np.testing.assert_allclose(auto_mac(A), np.eye(2), atol=0)
    B = np.array([[0.0, 2.0], [1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(mac(A, B), [[0, 1], [1, 0]], atol=0)
    pr = pair_modes([10.0, 11.0], [10.5, 10.4], A, B)
    assert list(pr.model_index) == [1, 0]
    np.testing.assert_allclose(pr.error, [0.04, 10.5 / 11 - 1])
    # one DOF (no usable MAC), a start 16-20 % off: order-preserving frequency pairing, and the
    # strict k-th with k-th pairing
    fa = np.array([562.8, 1541.4, 2992.9, 4900.0, 7189.6, 9871.3])
    fm = np.array([695.7, 1898.0, 3671.3, 5975.0, 8747.2])
    assert list(pair_modes(fm, fa).model_index) == [0, 1, 2, 4, 5]   # least Σ|ln f_a/f_m|
    assert list(pair_modes(fm, fa, order=True).model_index) == [0, 1, 2, 3, 4]
    assert list(pair_modes(fm[::-1], fa, order=True).model_index) == [4, 3, 2, 1, 0]
    H = np.random.default_rng(0).standard_normal((50, 2, 1)) + 0j
    np.testing.assert_allclose(frac(H, 3 * H), 1.0, rtol=1e-14)
    np.testing.assert_allclose(frac(H, 1j * H), 1.0, rtol=1e-14)  # FRAC ignores a phase


def test_bad_arguments():
    m = wf.load_model("rig_shaft_free_free")
    ps = [parameter("E", "E", {"material": "steel"})]
    with pytest.raises(ValueError, match="unknown objective"):
        update(m, ModalData([55.0]), ps, objective="shapes")
    with pytest.raises(ValueError, match="needs measured shapes"):
        update(m, ModalData([55.0]), ps, objective="frequencies+shapes")
    with pytest.raises(ValueError, match="needs a measured FRF"):
        update(m, ModalData([55.0]), ps, objective="frf")
    with pytest.raises(ValueError, match="coupled"):
        update(m, ModalData([55.0]), ps, dofs=("uy",))


def test_covariance_matches_monte_carlo():
    # 30 noisy repetitions of five frequencies (σ = 0.2 % each, Gaussian): the scatter of the
    # updated parameters is the predicted σ²(JᵀJ)⁻¹ (30 samples: a sample std is within ±35 %
    # of the true one with probability > 0.99)
    m = wf.load_model("rig_shaft_collets_masses")
    ps = ParameterSet([parameter("E", "E", {"material": "steel"}, bounds=(100e9, 400e9)),
                       parameter("m", "point_mass", {"group": "collet_mass"},
                                 bounds=(0.01, 0.5))], m)
    truth = ps.initial * np.array([0.9, 1.15])
    f_true = ModalModel(ps).solve(truth)[2].frequency_hz[:5]
    rng = np.random.default_rng(3)
    sig = 2e-3
    est, std = [], None
    for _ in range(30):
        f = f_true * (1 + sig * rng.standard_normal(5))
        r = update(m, ModalData(f), ps, noise_sigma=sig)
        est.append(r.values)
        std = r.std
    est = np.array(est)
    ratio = est.std(axis=0, ddof=1) / std
    assert np.all((ratio > 0.65) & (ratio < 1.35)), ratio
    # and the estimates are unbiased to their standard error
    assert np.all(np.abs(est.mean(0) - truth) < 3 * std / np.sqrt(30))


def test_write_model_puts_measured_damping_into_modal_damping(synthetic, tmp_path):
    # issue 7: exact synthetic modes with a different damping ratio per mode; the written
    # model's modal_damping gives back exactly those ratios on the paired modes
    m, ps, truth, modes_true, meas = synthetic
    # mode 3 (261 Hz) "not measured": it lies between paired modes and gets their mean
    zeta = np.array([0.01, 0.015, 0.02, 0.005])
    f_true = modes_true.frequency_hz[[0, 1, 3, 4]]
    data = ModalData(f_true, zeta)
    r = update(m, data, ps, objective="frequencies")
    assert r.success and r.damping_written == "modal"
    np.testing.assert_allclose(r.f_after, f_true, rtol=1e-6)  # three parameters, four modes
    path = r.write_model(tmp_path / "damped.yaml")
    text = path.read_text()
    assert "modal_damping:" in text and "alpha: 0.0" in text
    back = wf.load_model(path)
    s = wf.assemble(back)
    md = wf.linear.modal(s, 0.0, 14)
    fz = np.abs(md.eigenvalues) / (2 * np.pi)   # undamped frequency of each damped mode
    z = -md.eigenvalues.real / np.abs(md.eigenvalues)
    for f, zk in zip(r.f_after, zeta):
        near = np.flatnonzero(np.abs(fz / f - 1) < 1e-6)  # the y/z pair of the paired mode
        assert near.size == 2, (f, fz)
        # eigen-solver round-off on ζ (measured ~1e-11 relative); 9 digits written for f
        np.testing.assert_allclose(z[near], zk, rtol=1e-8)
    # the model's other modes below the highest paired one get the mean (the FRF objective's
    # convention for unpaired modes); no Rayleigh damping is left in the beams
    table = s.modal_damping
    top = np.flatnonzero(table.ratio > 0).max()
    paired = [int(np.argmin(np.abs(table.frequency_hz - f))) for f in r.f_after]
    others = [k for k in range(top + 1) if k not in paired]
    assert others == [2]
    np.testing.assert_allclose(table.ratio[others], np.mean(zeta), rtol=1e-12)  # written repr
    near3 = np.flatnonzero(np.abs(fz / table.frequency_hz[2] - 1) < 1e-6)
    np.testing.assert_allclose(z[near3], np.mean(zeta), rtol=1e-8)
    assert np.all(table.ratio[top + 1:] == 0)
    beams = [e for e in back.elements if "alpha" in type(e).fields]
    assert beams and all(e.params["alpha"] == 0 and e.params["beta"] == 0 for e in beams)
    # updating the written model again (it has modal_damping: not used by the updating itself)
    # replaces its modal_damping with the new measured one
    r3 = update(back, data, ps, objective="frequencies")
    np.testing.assert_allclose(r3.f_after, r.f_after, rtol=1e-6)  # the same optimum
    t3 = wf.assemble(wf.load_model(r3.write_model(tmp_path / "again.yaml"))).modal_damping
    np.testing.assert_allclose(t3.ratio[:5], table.ratio[:5], rtol=1e-12)
    # on request, the previous behaviour: a Rayleigh fit in the beams, no modal_damping
    r2 = update(back, data, ps, objective="frequencies", write_damping="rayleigh")
    back2 = wf.load_model(r2.write_model(tmp_path / "rayleigh.yaml"))
    assert r2.damping_written == "rayleigh" and back2.modal_damping is None
    b2 = [e for e in back2.elements if "alpha" in type(e).fields]
    np.testing.assert_allclose([b2[0].params["alpha"], b2[0].params["beta"]], r2.rayleigh,
                               rtol=1e-12)
    with pytest.raises(ValueError, match="write_damping must be"):
        update(m, data, ps, objective="frequencies", write_damping="viscous")
