"""``windmill update`` end to end on a synthetic case: FRFs of the seed shaft with known
"true" parameters written as a UFF file, updated back from the nominal model."""
import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.cli import main
from windmill_fe.results import FRF, load_result
from windmill_fe.updating.measured import write_uff
from windmill_fe.updating.parameters import ParameterSet, parameter
from windmill_fe.updating.sensitivities import ModalModel
from windmill_fe.updating.update import modal_frf

E_TRUE, M_TRUE = 0.9 * 211e9, 1.2 * 0.073761

PARAMS = """parameters:
  - {name: E_shaft, kind: E, select: {material: steel}, bounds: [100e9, 400e9]}
  - {name: m_collet, kind: point_mass, select: {group: collet_mass}, bounds: [0.01, 0.5]}
"""


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_update")
    m = wf.load_model("rig_shaft_collets_masses")
    ps = ParameterSet([parameter("E", "E", {"material": "steel"}),
                       parameter("m", "point_mass", {"group": "collet_mass"})], m)
    modes = ModalModel(ps).solve([E_TRUE, M_TRUE])[2]
    f = np.arange(20.0, 800.0, 0.5)
    outs = [(n, "uy") for n in (1, 11, 21, 31, 41)]
    H = modal_frf(modes, [(1, "uy")], outs, f, 0.01, "accelerance")
    write_uff(FRF(f, H, "accelerance", [(1, "uy")], outs), d / "measured.uff")
    (d / "PARAMS.yaml").write_text(PARAMS)
    return d, modes.frequency_hz[:5]


def test_cli_update_end_to_end(case, capsys):
    d, f_true = case
    out = d / "out"
    code = main(["update", "rig_shaft_collets_masses", "--frf", str(d / "measured.uff"),
                 "--params", str(d / "PARAMS.yaml"), "-o", str(out), "--fmax", "780",
                 "--modes", "5"])
    text = capsys.readouterr().out
    assert code == 0, text
    for name in ("report.md", "mac.png", "auto_mac.png", "frf_overlay.png", "stabilization.png",
                 "updated_model.yaml", "update_result.npz"):
        assert (out / name).stat().st_size > 100, name
    res = load_result(out / "update_result.npz")
    # the extracted shapes differ from the model's by ~0.3 % (residual sigma): the covariance
    # std of each parameter (< 1 % of it, so the bound means something) bounds the error
    truth = np.array([E_TRUE, M_TRUE])
    assert np.all(res.std < 0.01 * truth), res.std
    assert np.all(np.abs(res.values - truth) < 3 * res.std), (res.values, res.std)
    np.testing.assert_allclose(res.f_after, f_true, rtol=5e-4)  # pairs match the truth
    assert "| E_shaft |" in text and "| m_collet |" in text
    # the written model loads again and has the true frequencies
    m = wf.load_model(out / "updated_model.yaml")
    s = wf.assemble(m)
    from windmill_fe.updating.sensitivities import block_index, block_modes
    f_back = block_modes(s, block_index(s, ("uy", "rz"))).frequency_hz[:5]
    np.testing.assert_allclose(f_back, f_true, rtol=1e-3)  # within the parameter tolerance
    # the measured damping went into the model's modal_damping at the paired modes (issue 7)
    t = s.modal_damping
    k = [int(np.argmin(np.abs(t.frequency_hz - f))) for f in res.f_after]
    np.testing.assert_allclose(t.ratio[k], res.damping_measured, rtol=1e-12)  # written repr
    np.testing.assert_allclose(res.damping_measured, 0.01, rtol=0.05)  # extracted from ζ = 1 %
    beams = [e for e in m.elements if e.type_name == "timoshenko_beam"]
    assert all(e.params["alpha"] == 0 and e.params["beta"] == 0 for e in beams)


def test_cli_update_bad_params_exit_2(case, capsys, tmp_path):
    d, _ = case
    bad = tmp_path / "P.yaml"
    bad.write_text("parameters:\n  - {name: E, kind: E, select: {group: nowhere}}\n")
    code = main(["update", "rig_shaft_collets_masses", "--frf", str(d / "measured.uff"),
                 "--params", str(bad), "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "matches no element" in err and f"{bad}:2:" in err


def test_cli_update_missing_frf_exit_2(case, capsys, tmp_path):
    d, _ = case
    code = main(["update", "rig_shaft_collets_masses", "--frf", str(tmp_path / "none.uff"),
                 "--params", str(d / "PARAMS.yaml"), "-o", str(tmp_path / "o")])
    assert code == 2 and "none.uff" in capsys.readouterr().err
