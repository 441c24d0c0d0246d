"""Modal extraction (pLSCF + automatic stable-pole selection + LSFD) against known poles and
residues, a windmill_fe FE model, an exactly simulated windowed impact test, the peaks of the
real LADISK hammer-test FRF, and sdypy-EMA (peer code)."""
from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from windmill_fe.results import damping_ratio, load_result
from windmill_fe.updating.estimation import estimate_frf
from windmill_fe.updating.extraction import (ModalEstimate, extract_modes, frf_from_impact_lvm,
                                             modes_from_impact_lvm, peak_frequencies)
from windmill_fe.updating.measured import MeasuredFRF, MeasurementError
from shared_data import shared_data

ROOT = Path(__file__).resolve().parents[1]
#: the shipped LADISK hammer test, beside the repository (a missing file fails the tests)
LVM = shared_data("ladisk-beam-impact", "acceleration.lvm")

FN = np.array([120.0, 310.0, 505.0, 730.0])          # [Hz]
ZETA = np.array([0.01, 0.02, 0.005, 0.015])


def _poles(fn=FN, zeta=ZETA):
    w = 2 * np.pi * fn
    return -zeta * w + 1j * w * np.sqrt(1 - zeta ** 2)


def _synthetic(n_out=6, n_in=2, noise=0.0, kind="receptance", seed=0):
    """H = Σ R/(iω−λ) + conj, R_r = φ_r L_rᵀ / (2i ω_d): real shapes φ, participations L."""
    rng = np.random.default_rng(seed)
    lam = _poles()
    phi = rng.standard_normal((FN.size, n_out))
    L = rng.standard_normal((FN.size, n_in))
    R = np.einsum("ro,ri->roi", phi, L) / (2j * lam.imag)[:, None, None]
    f = np.arange(50.0, 900.0, 0.5)
    iw = 2j * np.pi * f
    H = (np.einsum("fr,roi->foi", 1 / (iw[:, None] - lam), R)
         + np.einsum("fr,roi->foi", 1 / (iw[:, None] - lam.conj()), R.conj()))
    if noise:
        H = H * (1 + noise * (rng.standard_normal(H.shape)
                              + 1j * rng.standard_normal(H.shape)) / np.sqrt(2))
    frf = MeasuredFRF(frequencies=f, H=H, kind="receptance",
                      inputs=[(k + 1, "uz") for k in range(n_in)],
                      outputs=[(k + 1, "uz") for k in range(n_out)], method="synthetic")
    return (frf if kind == "receptance" else frf.to(kind)), lam, phi, R


def _mac_diag(a, b):
    num = np.abs(np.sum(np.conj(a) * b, axis=0)) ** 2
    return num / (np.sum(np.abs(a) ** 2, 0) * np.sum(np.abs(b) ** 2, 0))


# ============================================================================ synthetic

@pytest.mark.parametrize("n_out,n_in,kind", [(1, 1, "receptance"), (6, 1, "accelerance"),
                                             (6, 2, "mobility")])
def test_exact_poles_residues_recovered(n_out, n_in, kind):
    frf, lam, phi, R = _synthetic(n_out, n_in, kind=kind)
    me = extract_modes(frf, fmin=60.0, fmax=850.0, max_order=40)
    assert me.n_modes == 4
    # noise-free rational data: the LSCF model is exact up to its z-domain fit; 1e-6 and 1e-4
    # are far below any physical need and well above the observed 1e-8 / 1e-5
    assert_allclose(me.frequency_hz, lam.imag / (2 * np.pi), rtol=1e-6)
    assert_allclose(me.damping_ratio, ZETA, rtol=1e-4)
    assert_allclose(me.residues, R[:, :n_out, :n_in], rtol=1e-4, atol=1e-6 * np.abs(R).max())
    assert _mac_diag(me.shapes, phi[:, :n_out].T.astype(complex)).min() > 1 - 1e-8 or n_out == 1
    # the identified model reproduces the FRF
    syn = me.synthesize(frf.frequencies, kind=kind)
    assert_allclose(syn.H, frf.H, rtol=0, atol=1e-4 * np.abs(frf.H).max())


@pytest.mark.parametrize("n_in", [1, 2])
def test_one_percent_noise(n_in):
    # seed 0: every mode has a participation |L| ≥ 0.09 at input 1 (seed 4 would give mode 3
    # L ≈ 0.003: barely excited, its ζ then only to ~75 %)
    frf, lam, phi, _ = _synthetic(6, n_in, noise=0.01, seed=0)
    me = extract_modes(frf, fmin=60.0, fmax=850.0, max_order=40)
    assert me.n_modes == 4
    # acceptance: frequencies ≤ 0.1 %; damping ≤ 5 % (1 % complex noise on ~1700 lines gives
    # observed errors of ~1e-5 and ~0.3 %)
    assert_allclose(me.frequency_hz, lam.imag / (2 * np.pi), rtol=1e-3)
    assert_allclose(me.damping_ratio, ZETA, rtol=0.05)
    assert _mac_diag(me.shapes, phi.T.astype(complex)).min() > 0.999
    # shapes from a real-mode system are real after normalisation (imag / real ≪ 1)
    assert np.abs(me.shapes.imag).max() < 0.02


def test_n_modes_keeps_the_most_significant_and_errors():
    frf, lam, _, _ = _synthetic(3, 1)
    me = extract_modes(frf, fmin=60.0, fmax=850.0, n_modes=4, max_order=40)
    assert_allclose(me.frequency_hz, lam.imag / (2 * np.pi), rtol=1e-6)
    with pytest.raises(MeasurementError, match=r"asked for 6 modes in 60…850 Hz, found only 4 "
                                               r"stable ones at 119\.994, 309\.938, 504\.994, 729\.918 Hz"):
        extract_modes(frf, fmin=60.0, fmax=850.0, n_modes=6, max_order=40)
    rng = np.random.default_rng(0)
    noise = MeasuredFRF(frequencies=frf.frequencies, kind="receptance", inputs=[(1, "uz")],
                        outputs=[(1, "uz")], source="noise.uff",
                        H=(rng.standard_normal(frf.frequencies.size)
                           + 1j * rng.standard_normal(frf.frequencies.size))[:, None, None])
    with pytest.raises(MeasurementError, match=r"noise\.uff: no stable mode in 60…850 Hz"):
        extract_modes(noise, fmin=60.0, fmax=850.0, max_order=30)
    with pytest.raises(MeasurementError, match=r"band 2000…3000 Hz holds 0 lines"):
        extract_modes(frf, fmin=2000.0, fmax=3000.0)


def test_mass_normalised_shapes_from_driving_point():
    """H_oi = Σ φ_o φ_i / (ω_n² − ω² + 2iζω_nω) with mass-normalised φ: the driving point
    (output 1 = input 1) gives φ back."""
    fn, zeta = FN[:3], ZETA[:3]
    wn = 2 * np.pi * fn
    rng = np.random.default_rng(7)
    phi = rng.standard_normal((3, 4))                     # (mode, output) [1/√kg]
    phi[:, 0] = np.abs(phi[:, 0]) + 0.2                   # driving point not at a node
    f = np.arange(50.0, 700.0, 0.5)
    w = 2 * np.pi * f
    den = wn[None] ** 2 - w[:, None] ** 2 + 2j * zeta * wn * w[:, None]
    H = np.einsum("fr,ro->fo", 1 / den, phi * phi[:, :1])[:, :, None]
    frf = MeasuredFRF(frequencies=f, H=H, kind="receptance", inputs=[(1, "uz")],
                      outputs=[(k + 1, "uz") for k in range(4)])
    me = extract_modes(frf, fmin=60.0, fmax=690.0, max_order=30)
    # A_r = 2iω_d R_r is φφᵀ exactly for viscous proportional damping; rounding only
    assert_allclose(me.mass_normalised_shapes(), phi.T, rtol=1e-6)


# ============================================================================ FE model

def test_fe_free_free_shaft_with_one_percent_noise():
    """linear.frf of models/rig_shaft_free_free.yaml with Rayleigh damping C = αM + βK,
    7 uy responses to a uy force at the free end, 1 % complex noise; truth: linear.modal."""
    from windmill_fe import linear
    from windmill_fe.system.assembly import assemble
    from windmill_fe.io import load_model

    s = assemble(load_model(ROOT / "models" / "rig_shaft_free_free.yaml"))
    s = dataclasses.replace(s, C=(4.0 * s.M + 2e-6 * s.K).tocsr())
    md = linear.modal(s, n_modes=14)
    bend = md.eigenvalues[md.frequency_hz > 1.0][::2][:5]   # y/z pairs: one of each
    f = np.arange(20.0, 800.0, 0.25)
    outs = [(n, "uy") for n in (1, 4, 7, 11, 15, 18, 21)]
    fe = linear.frf(s, [(1, "uy")], outs, f, kind="accelerance")
    rng = np.random.default_rng(1)
    H = fe.H * (1 + 0.01 * (rng.standard_normal(fe.H.shape)
                            + 1j * rng.standard_normal(fe.H.shape)) / np.sqrt(2))
    me = extract_modes(MeasuredFRF.from_frf(fe, H=H), fmin=30.0, fmax=790.0, max_order=40)
    assert me.n_modes == 5
    # acceptance: ≤ 0.1 % in frequency (observed ≤ 3e-6), ≤ 5 % in damping (observed ≤ 0.5 %)
    assert_allclose(me.frequency_hz, bend.imag / (2 * np.pi), rtol=1e-3)
    assert_allclose(me.damping_ratio, -bend.real / np.abs(bend), rtol=0.05)
    # shapes against the FE mode shapes at the response DOFs (uy of one of each pair)
    rows = [md.dofs.index(o) for o in outs]
    phis = md.shapes[rows][:, md.frequency_hz > 1.0][:, ::2][:, :5]
    assert _mac_diag(me.shapes, phis).min() > 0.99


# ============================================================================ window

def test_exponential_window_damping_bias_is_corrected():
    """Impact test simulated exactly (impulse-invariant response of 2 modes, sampled h(t)
    convolved with a half-sine force); an exponential window of τ = 0.1 s adds
    about 1/(τ ω_n) (0.8 % at 200 Hz: ζ ×2.6) to ζ, and the extraction takes it back out."""
    dt = 1 / 8192
    n = 8192                                   # 1 s record: mode 1 has decayed to e^{-6.3}
    fn, zeta = np.array([200.0, 640.0]), np.array([0.005, 0.004])
    lam = _poles(fn, zeta)
    t = np.arange(n) * dt
    h = 2 * np.real(np.exp(np.outer(t, lam)) @ (np.array([1.0, 0.6]) / (2j * lam.imag)))
    force = np.zeros(n)
    force[20:26] = 50 * np.sin(np.pi * np.arange(1, 7) / 7)
    y = signal.fftconvolve(force, h)[:n] * dt
    tau = 0.1
    frf = estimate_frf(force, y, dt, exponential_tau=tau, response_kind="receptance")
    assert frf.window_tau == tau
    me = extract_modes(frf, fmin=100.0, fmax=1000.0, max_order=30)
    raw = extract_modes(dataclasses.replace(frf, window_tau=0.0), fmin=100.0, fmax=1000.0,
                        max_order=30)
    # the windowed record is exactly the sampled response of poles λ − 1/τ (h·w sampled), so
    # only the z-domain fit is left: 1e-4 in ζ and 1e-6 in f are ≫ the observed 1e-7 / 1e-10.
    # Without the correction ζ is that of λ − 1/τ: +159 % and +62 %
    assert_allclose(raw.damping_ratio, damping_ratio(lam - 1 / tau), rtol=1e-4)
    assert_allclose(me.damping_ratio, zeta, rtol=1e-4)
    assert_allclose(me.frequency_hz, lam.imag / (2 * np.pi), rtol=1e-6)


# ============================================================================ results

def test_modal_estimate_save_load_and_stabilization_plot(tmp_path):
    from matplotlib.figure import Figure

    frf, _, _, _ = _synthetic(3, 1, noise=0.01)
    me = extract_modes(frf, fmin=60.0, fmax=850.0, max_order=30)
    back = load_result(me.save(tmp_path / "me.npz"))
    assert isinstance(back, ModalEstimate) and back == me
    st = me.stabilization
    # every selected mode is backed by ≥ min_count (30 % of 30 = 9) fully stable poles
    counts = np.bincount(st.cluster[st.cluster >= 0], minlength=me.n_modes)
    assert counts.min() >= 9 and np.all(st.status[st.cluster >= 0] == 3)
    fig = st.plot()
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xlim() == (60.0, 850.0) and ax.get_ylabel() == "model order"
    assert len(ax.lines) >= 4 + 4  # markers per status + one line per selected mode


# ============================================================================ real data

def test_real_hammer_test_five_bending_modes():
    frf = frf_from_impact_lvm(LVM)
    assert frf.kind == "accelerance" and frf.estimator == "H1" and frf.source == str(LVM)
    me = modes_from_impact_lvm(LVM)
    assert me.n_modes == 5 and me.source == str(LVM)
    # README: roughly 0.7, 1.9, 3.7, 6.0, 8.7 kHz
    assert_allclose(me.frequency_hz, [700, 1900, 3700, 6000, 8700], rtol=0.03)
    # against the measured FRF's own peaks (|H| max, parabola through 3 lines): ≤ 0.3 %
    # (at ζ ≈ 0.1–0.5 % the damped peak of the accelerance sits within ζ² of f_d; the
    # parabola on ~1 Hz lines is good to a fraction of a line; observed ≤ 0.02 %)
    peaks = peak_frequencies(frf, me.frequency_hz)
    assert_allclose(me.frequency_hz, peaks, rtol=3e-3)
    assert np.all((me.damping_ratio > 1e-4) & (me.damping_ratio < 0.02))
    # the stiffening of shear and rotary inertia: ratios below Euler-Bernoulli's (README)
    eb = np.array([2.757, 5.404, 8.933, 13.344])
    assert np.all(me.frequency_hz[1:] / me.frequency_hz[0] < eb)


# ============================================================================ peer code

def test_against_sdypy_ema_lscf():
    """sdypy-EMA's LSCF (its own implementation) with its closest-stable-pole selection near
    the true frequencies, on the 1 %-noise single-input data: both estimates agree."""
    import sdypy.EMA as EMA  # the peer (test extra)
    frf, lam, _, _ = _synthetic(6, 1, noise=0.01, seed=0)
    me = extract_modes(frf, fmin=60.0, fmax=850.0, max_order=40)
    model = EMA.Model(frf=frf.H[:, :, 0].T, freq=frf.frequencies, lower=60.0, upper=850.0,
                      pol_order_high=40, frf_form="receptance")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.get_poles(method="lscf", show_progress=False)
        model.select_closest_poles(FN, f_window=20)
    # two least-squares estimators on the same noisy data: ≤ 0.05 % in frequency, ≤ 10 % in ζ
    assert_allclose(me.natural_frequency_hz, model.nat_freq, rtol=5e-4)
    assert_allclose(me.damping_ratio, model.nat_xi, rtol=0.1)


def test_ladisk_modes_against_sdypy_ema_lscf():
    """The real record (issue 15.8, the comparison in docs/updating.md): sdypy-EMA's LSCF
    (order ≤ 60, its closest stable poles to ours) and our automatic extraction agree on the
    five bending frequencies to 2e-4 (two LSCF estimators on one noisy record: 7e-5 observed)
    and on the damping ratios to 15 % (observed ≤ 11.5 %, modes 3 and 5; ≤ 1 % for the
    others)."""
    import sdypy.EMA as EMA
    frf = frf_from_impact_lvm(LVM)
    me = extract_modes(frf, fmin=300.0, fmax=10000.0, n_modes=5, max_order=60)
    model = EMA.Model(frf=frf.H[:, :, 0].T, freq=frf.frequencies, lower=300.0, upper=10000.0,
                      pol_order_high=60, frf_form="accelerance")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.get_poles(method="lscf", show_progress=False)
        model.select_closest_poles(me.frequency_hz, f_window=50)
    assert_allclose(model.nat_freq, me.frequency_hz, rtol=2e-4)
    assert_allclose(model.nat_xi, me.damping_ratio, rtol=0.15)


def test_example_script_runs(tmp_path):
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "update_extract_impact", ROOT / "examples" / "update_extract_impact.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    modes = mod.main(LVM, tmp_path)
    assert modes.n_modes == 5
    assert_allclose(modes.frequency_hz[0], 695.7, rtol=1e-3)  # mode 1 of the test above
    assert {p.name for p in tmp_path.iterdir()} == {"impact_h1.uff", "impact_modes.npz",
                                                    "impact_stabilization.png"}
