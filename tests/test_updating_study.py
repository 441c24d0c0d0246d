"""The seed's section 7.2 study (von Groll): E of the uniform shaft tuned onto a reference set of
free-free bending frequencies within 1 %, then the three collet models against reference
frequencies of a finer collet model (models/rig_shaft_collets_reference.yaml):
(a) thicker shaft sections: too stiff above mode 2; (b) lumped masses: too soft;
(c) masses + locally raised E: matches after updating."""
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.results import FRF
from windmill_fe.updating.extraction import extract_modes
from windmill_fe.updating.parameters import parameter
from windmill_fe.updating.sensitivities import block_index, block_modes
from windmill_fe.updating.update import as_modal_data, modal_frf, update

ZETA = 0.005  # modal damping of the reference "measurements"


def bending(model, n=6):
    s = wf.assemble(model)
    return block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:n]


POINTS = np.array([0.0, 0.15, 0.35, 0.65, 0.9])  # accelerometer positions x [m], asymmetric


def node_at(model, x):
    """Shaft node (id < 1000) at axial position x [m]."""
    ids = [n for n in model.nodes if n < 1000]
    return min(ids, key=lambda n: abs(model.nodes[n].xyz[0] - x))


def measure(reference, target, n_modes):
    """Reference FRFs (accelerance, hammer at x = 0, accelerometers at POINTS, off the nodal
    points of the symmetric modes) and the lowest ``n_modes`` of all stable modes extracted
    from them (pLSCF, 20-1050 Hz), shape rows labelled by the ``target`` model's nodes."""
    s = wf.assemble(reference)
    modes = block_modes(s, block_index(s, ("uy", "rz")))
    outs = [(node_at(reference, x), "uy") for x in POINTS]
    f = np.arange(5.0, 1100.0, 0.25)
    H = modal_frf(modes, [outs[0]], outs, f, ZETA, "accelerance")
    frf = FRF(f, H, "accelerance", [outs[0]], outs)
    est = extract_modes(frf, fmin=20.0, fmax=1050.0)   # every stable mode of the band
    labels = [(node_at(target, x), "uy") for x in POINTS]
    data = as_modal_data(est, dofs=labels)
    keep = np.argsort(data.frequency_hz)[:n_modes]
    data = type(data)(data.frequency_hz[keep], data.damping_ratio[keep],
                      data.shapes[:, keep], labels)
    return frf, data, modes.frequency_hz[:n_modes]


@pytest.fixture(scope="module")
def shaft_E():
    # reference "measurement" of the bare shaft: 100 elements, E = 205 GPa (the seed prints no
    # measured frequencies; chosen), density from the weight as in the model (0.883 kg)
    ref = wf.load_model("rig_shaft_free_free", overrides=[
        "nodes[0].line.count=101", "elements[0].chain.last=101", "materials.steel.E=205e9"])
    m = wf.load_model("rig_shaft_free_free")
    _, data, f_true = measure(ref, m, 5)
    # extraction from the noise-free FRFs: 2e-5 relative (pLSCF on 0.25 Hz lines)
    np.testing.assert_allclose(data.frequency_hz, f_true, rtol=1e-4)
    res = update(m, data, [parameter("E", "E", {"material": "steel"}, bounds=(100e9, 300e9))],
                 objective="frequencies")
    return res, data.frequency_hz


def test_step1_E_alone_matches_five_frequencies(shaft_E):
    res, f_ref = shaft_E
    assert np.all(np.abs(res.error_before) > 0.014)   # nominal 211 GPa: 1.45-1.51 % high
    assert np.max(np.abs(res.error_after)) < 0.01     # the seed's "well within 1 %"
    assert np.max(np.abs(res.error_after)) < 5e-4     # measured: 0.04 % (mesh 20 vs 100)
    assert res.values[0] == pytest.approx(205e9, rel=1e-3)  # the reference E, to mesh error


@pytest.fixture(scope="module")
def collets(shaft_E):
    E = shaft_E[0].values[0]
    frf, data, _ = measure(wf.load_model("rig_shaft_collets_reference"),
                           wf.load_model("rig_shaft_collets_masses_E"), 6)
    f_ref = data.frequency_hz
    out = {}
    for k in ("thick", "masses"):
        m = wf.load_model(f"rig_shaft_collets_{k}", overrides=[f"materials.steel.E={E}"])
        out[k] = bending(m, 6) / f_ref - 1
    return E, f_ref, out, data


def test_a_thick_sections_too_stiff_above_mode_2(collets):
    err = collets[2]
    e = err["thick"]
    # seed: "the first two natural frequencies matched well, the higher remaining 4
    # frequencies were overestimated"; measured here +0.4 %, +1.8 %, then +4.1 .. +6.4 %
    assert np.all(np.abs(e[:2]) < 0.02)
    assert np.all(e[2:] > 0.035)


def test_b_lumped_masses_too_soft(collets):
    err = collets[2]
    e = err["masses"]
    # seed: "the first natural frequency matched well, but the other ones were
    # underestimated"; measured here -0.6 %, then -2.5 .. -6.7 %
    assert abs(e[0]) < 0.01
    assert np.all(e[1:] < -0.02)


def test_c_masses_and_raised_E_match_after_updating(collets, tmp_path):
    E, f_ref, _, data = collets
    m = wf.load_model("rig_shaft_collets_masses_E", overrides=[
        f"materials.steel.E={E}", f"materials.collet_steel.E={E}"])
    # the first five bending modes, as the seed's first step (one parameter cannot also hold
    # mode 6: it stays 1.6 % low)
    first5 = type(data)(data.frequency_hz[:5], data.damping_ratio[:5], data.shapes[:, :5],
                        data.dofs)
    res = update(m, first5, [parameter("E_collet", "E", {"material": "collet_steel"},
                                       bounds=(50e9, 5000e9))], objective="frequencies")
    assert res.success
    assert np.all(res.error_before < -0.005)            # it starts as (b): too soft
    assert np.max(np.abs(res.error_after)) < 0.01       # measured: 0.37 % at most
    assert res.values[0] > 2 * E                        # a locally raised E (measured 3.2x)
    assert np.all(res.mac_after > 0.99)                 # and the shapes agree
    # the measured modal damping (ζ = 0.5 % on every mode, extracted to 1e-3) went into the
    # model's Rayleigh coefficients: the model format has no modal damping, and a two-term
    # fit of a constant ζ over 43-950 Hz is off by up to a factor 2 at the band ends
    np.testing.assert_allclose(res.damping_measured, ZETA, rtol=1e-2)
    a, b = res.rayleigh
    w = 2 * np.pi * res.f_measured
    zeta_model = a / (2 * w) + b * w / 2
    assert np.all((zeta_model > 0.5 * ZETA) & (zeta_model < 2 * ZETA)), zeta_model
    # the updated model, written and loaded again, gives the updated frequencies
    res.write_model(tmp_path / "c.yaml")
    np.testing.assert_allclose(bending(wf.load_model(tmp_path / "c.yaml"), 5), res.f_after,
                               rtol=1e-9)  # 9 significant digits written
