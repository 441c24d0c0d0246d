"""The seed's section 7.2 study (von Groll): E of the uniform shaft tuned onto a reference set of
free-free bending frequencies within 1 %, then the three collet models against reference
frequencies of a finer collet model (models/rig_shaft_collets_reference.yaml):
(a) thicker shaft sections: too stiff above mode 2; (b) lumped masses: too soft;
(c) masses + locally raised E: matches after updating."""
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.updating.parameters import parameter
from windmill_fe.updating.sensitivities import block_index, block_modes
from windmill_fe.updating.update import ModalData, update


def bending(model, n=6):
    s = wf.assemble(model)
    return block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:n]


@pytest.fixture(scope="module")
def shaft_E():
    # reference "measurement" of the bare shaft: 100 elements, E = 205 GPa (the seed prints no
    # measured frequencies; chosen), density from the weight as in the model (0.883 kg)
    ref = wf.load_model("rig_shaft_free_free", overrides=[
        "nodes[0].line.count=101", "elements[0].chain.last=101", "materials.steel.E=205e9"])
    f_ref = bending(ref, 5)
    m = wf.load_model("rig_shaft_free_free")
    res = update(m, ModalData(f_ref), [parameter("E", "E", {"material": "steel"},
                                                 bounds=(100e9, 300e9))])
    return res, f_ref


def test_step1_E_alone_matches_five_frequencies(shaft_E):
    res, f_ref = shaft_E
    assert np.all(np.abs(res.error_before) > 0.014)   # nominal 211 GPa: 1.45-1.51 % high
    assert np.max(np.abs(res.error_after)) < 0.01     # the seed's "well within 1 %"
    assert np.max(np.abs(res.error_after)) < 5e-4     # measured: 0.04 % (mesh 20 vs 100)
    assert res.values[0] == pytest.approx(205e9, rel=1e-3)  # the reference E, to mesh error


@pytest.fixture(scope="module")
def collets(shaft_E):
    E = shaft_E[0].values[0]
    f_ref = bending(wf.load_model("rig_shaft_collets_reference"), 6)
    out = {}
    for k in ("thick", "masses"):
        m = wf.load_model(f"rig_shaft_collets_{k}", overrides=[f"materials.steel.E={E}"])
        out[k] = bending(m, 6) / f_ref - 1
    return E, f_ref, out


def test_a_thick_sections_too_stiff_above_mode_2(collets):
    _, _, err = collets
    e = err["thick"]
    # seed: "the first two natural frequencies matched well, the higher remaining 4
    # frequencies were overestimated"; measured here +0.4 %, +1.8 %, then +4.1 .. +6.4 %
    assert np.all(np.abs(e[:2]) < 0.02)
    assert np.all(e[2:] > 0.035)


def test_b_lumped_masses_too_soft(collets):
    _, _, err = collets
    e = err["masses"]
    # seed: "the first natural frequency matched well, but the other ones were
    # underestimated"; measured here -0.6 %, then -2.5 .. -6.7 %
    assert abs(e[0]) < 0.01
    assert np.all(e[1:] < -0.02)


def test_c_masses_and_raised_E_match_after_updating(collets, tmp_path):
    E, f_ref, _ = collets
    m = wf.load_model("rig_shaft_collets_masses_E", overrides=[
        f"materials.steel.E={E}", f"materials.collet_steel.E={E}"])
    res = update(m, ModalData(f_ref[:5]),
                 [parameter("E_collet", "E", {"material": "collet_steel"},
                            bounds=(50e9, 5000e9))])
    assert res.success
    assert np.all(res.error_before < -0.005)            # it starts as (b): too soft
    assert np.max(np.abs(res.error_after)) < 0.01       # measured: 0.37 % at most
    assert res.values[0] > 2 * E                        # a locally raised E (measured 3.2x)
    # the updated model, written and loaded again, gives the updated frequencies
    res.write_model(tmp_path / "c.yaml")
    np.testing.assert_allclose(bending(wf.load_model(tmp_path / "c.yaml"), 5), res.f_after,
                               rtol=1e-9)  # 9 significant digits written
