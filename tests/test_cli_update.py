"""``windmill update`` end to end on a synthetic case: FRFs of the seed shaft with known
"true" parameters written as a UFF file, updated back from the nominal model; the real LADISK
record (.lvm) through the PARAMS measurement map; file and argument checks (issues 14.9,
15)."""
from pathlib import Path

import numpy as np
import pytest

import windmill_fe as wf
from windmill_fe.cli.main import main
from windmill_fe.results import FRF, load_result
from windmill_fe.updating.measured import write_uff
from windmill_fe.updating.parameters import ParameterSet, parameter
from windmill_fe.updating.sensitivities import ModalModel
from windmill_fe.updating.update import modal_frf
from shared_data import shared_data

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


# ============================================================================ issue 14.9 / 15

ROOT = Path(__file__).resolve().parents[1]
#: the shipped LADISK hammer test, beside the repository (a missing file fails the tests)
LVM = shared_data("ladisk-beam-impact", "acceleration.lvm")
EXAMPLE_PARAMS = ROOT / "examples" / "update_impact_bar_params.yaml"
BAR_PARAMS = """parameters:
  - {name: h, kind: section, key: height, select: {group: bar}, bounds: [2.0e-3, 40.0e-3]}
  - {name: E, kind: E, select: {material: steel}, bounds: [50.0e9, 400.0e9]}
"""
BAND = ["--fmin", "300", "--fmax", "10000"]


def _run(argv):
    """Exit code of ``windmill ARGV`` (main's return value, or a SystemExit's code)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.fixture(scope="module")
def bar(tmp_path_factory):
    """The LADISK record as the UFF route sees it: its H1 FRF written as a UFF (5 g
    accelerometer and hammer on node 1, +z), PARAMS without a measurement section, and the
    CLI's result on that UFF (the reference of the .lvm route)."""
    from windmill_fe.updating.extraction import frf_from_impact_lvm
    d = tmp_path_factory.mktemp("bar")
    frf = frf_from_impact_lvm(LVM)
    write_uff(frf, d / "h1.uff")
    (d / "P.yaml").write_text(BAR_PARAMS)
    code = _run(["update", "impact_bar", "--frf", str(d / "h1.uff"), "--params",
                 str(d / "P.yaml"), "-o", str(d / "uff_out"), "--modes", "5", *BAND])
    assert code == 0
    return d, frf, load_result(d / "uff_out" / "update_result.npz")


def test_cli_update_from_lvm_recovers_the_uff_route(bar, tmp_path, capsys):
    """14.9: the shipped .lvm goes straight in (H1 by the library's estimator, channels and
    DOFs from the shipped PARAMS example) and gives the parameters the UFF route gives. The
    UFF stores the frequency axis to 6 digits and H to 12: 1e-5 relative on h and E (observed
    1.6e-9 on h, 7e-7 on E)."""
    d, _, ref = bar
    code = _run(["update", "impact_bar", "--frf", str(LVM), "--params", str(EXAMPLE_PARAMS),
                 "-o", str(tmp_path / "o"), "--modes", "5", *BAND])
    out = capsys.readouterr().out
    assert code == 0, out
    res = load_result(tmp_path / "o" / "update_result.npz")
    np.testing.assert_allclose(res.values, ref.values, rtol=1e-5)
    # a steel bar: h ≈ 11.6 mm, E ≈ 226 GPa, all five modes within 0.1 %, confident pairs
    assert 11e-3 < res.values[0] < 12.2e-3 and 200e9 < res.values[1] < 250e9
    assert np.max(np.abs(res.error_after)) < 1e-3
    assert np.all(res.confidence > 0.99) and res.pairing_ok
    assert "pairing confidence" in out


def test_cli_update_weak_pole_is_not_paired(bar, tmp_path, capsys):
    """14.9: without --modes the extraction also returns the weak pole at 2777 Hz (strength
    0.003 of the strongest mode; the five bending modes have ≥ 0.049): it is left unpaired
    and reported, and the update equals the five-mode one (the five frequencies are the same
    poles: 1e-6)."""
    d, _, ref = bar
    code = _run(["update", "impact_bar", "--frf", str(LVM), "--params", str(EXAMPLE_PARAMS),
                 "-o", str(tmp_path / "o"), *BAND])
    out = capsys.readouterr().out
    assert code == 0, out
    res = load_result(tmp_path / "o" / "update_result.npz")
    assert len(res.f_measured) == 5 and len(res.excluded) == 1
    assert res.excluded[0].startswith("2777") and "not paired" in res.excluded[0]
    assert "Measured modes not paired" in out
    np.testing.assert_allclose(res.values, ref.values, rtol=1e-6)


def test_cli_update_direction_map_changes_the_dof(bar, tmp_path, capsys):
    """14.9: a foreign UFF whose response is +X in its own axes reads as the bar's axial DOF
    ux: refused (exit 2, not one bending plane); the PARAMS measurement map puts it on uz and
    the update is the reference one (same H: 1e-9); a map with -uz flips the sign of H."""
    from windmill_fe.updating.measured import read_uff, relabel
    from windmill_fe.updating.parameters import read_measurement
    d, frf, ref = bar
    foreign = tmp_path / "foreign.uff"
    write_uff(FRF(frf.frequencies, frf.H, frf.kind, [(1, "uz")], [(1, "ux")]), foreign)
    plain = tmp_path / "P.yaml"
    plain.write_text(BAR_PARAMS)
    code = _run(["update", "impact_bar", "--frf", str(foreign), "--params", str(plain),
                 "-o", str(tmp_path / "o0"), "--modes", "5", *BAND])
    assert code == 2 and "ux" in capsys.readouterr().err
    mapped = tmp_path / "M.yaml"
    mapped.write_text(BAR_PARAMS + "measurement:\n  input: {node: 1, dof: uz}\n"
                      "  outputs:\n    - {node: 1, dof: uz}\n")
    code = _run(["update", "impact_bar", "--frf", str(foreign), "--params", str(mapped),
                 "-o", str(tmp_path / "o1"), "--modes", "5", *BAND])
    assert code == 0, capsys.readouterr()
    res = load_result(tmp_path / "o1" / "update_result.npz")
    np.testing.assert_allclose(res.values, ref.values, rtol=1e-9)
    flipped = tmp_path / "F.yaml"
    flipped.write_text(mapped.read_text().replace("- {node: 1, dof: uz}", "- {node: 1, dof: -uz}"))
    m = read_measurement(flipped)
    raw = read_uff(foreign)
    again = relabel(raw, m.outputs, [m.input])
    assert again.outputs == [(1, "uz")] and again.inputs == [(1, "uz")]
    assert np.array_equal(again.H, -np.asarray(raw.H))


def test_cli_update_truncated_uff_is_an_error(case, tmp_path, capsys):
    """15.4: half of a 5-channel UFF used to give 2 channels and "converged": now exit 2 naming
    the file and the incomplete dataset."""
    d, _ = case
    text = (d / "measured.uff").read_text()
    half = tmp_path / "half.uff"
    half.write_text(text[:len(text) // 2])
    code = _run(["update", "rig_shaft_collets_masses", "--frf", str(half), "--params",
                 str(d / "PARAMS.yaml"), "-o", str(tmp_path / "o"), "--fmax", "780"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "half.uff" in err and "truncated universal file: dataset #3" in err
    assert not (tmp_path / "o").exists()


def test_cli_update_validates_files_first(case, tmp_path, capsys):
    """15: a Latin-1 PARAMS.yaml, an output folder under a file, a missing FRF: exit 2 with
    the file named, before any computation (nothing written)."""
    d, _ = case
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(PARAMS.replace("steel", "st\xe4hl").encode("latin-1"))
    args = ["update", "rig_shaft_collets_masses", "--frf", str(d / "measured.uff")]
    code = _run(args + ["--params", str(latin), "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and f"{latin}:2:" in err and "not UTF-8" in err
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code = _run(args + ["--params", str(d / "PARAMS.yaml"), "-o", str(blocker / "sub")])
    err = capsys.readouterr().err
    assert code == 2 and "is a file" in err
    code = _run(args + ["--params", str(d / "PARAMS.yaml"), "-o", str(tmp_path / "o"),
                        "--fmin", "500", "--fmax", "100"])
    assert code == 2 and "--fmin 500 must be below --fmax 100" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_cli_update_refused_pairing_exits_3_with_the_report(tmp_path, capsys):
    """14.9: the weak 2777 Hz pole forced in (--min-strength 0) and paired by order pulled the
    thickness 73 % off with exit 0; now the final pairing is refused: exit 3, the reason on
    stderr, the report and result still written (success False)."""
    out = tmp_path / "o"
    code = _run(["update", "impact_bar", "--frf", str(LVM), "--params", str(EXAMPLE_PARAMS),
                 "-o", str(out), "--modes", "6", "--pairing", "order", "--min-strength", "0",
                 *BAND])
    cap = capsys.readouterr()
    assert code == 3, cap.out
    assert "pairing refused (ambiguous or weak): measured mode" in cap.err
    assert "pairing REFUSED" in cap.out
    res = load_result(out / "update_result.npz")
    assert not res.success and not res.pairing_ok and np.min(res.confidence) < 0.5
    assert (out / "report.md").is_file()


def test_cli_update_lvm_needs_the_measurement_map(tmp_path, capsys):
    """A time record without a PARAMS measurement section: exit 2, saying what to add."""
    plain = tmp_path / "P.yaml"
    plain.write_text(BAR_PARAMS)
    code = _run(["update", "impact_bar", "--frf", str(LVM), "--params", str(plain), "-o",
                 str(tmp_path / "o"), *BAND])
    err = capsys.readouterr().err
    assert code == 2 and "needs a 'measurement:' section" in err and str(plain) in err


def test_run_update_from_python_is_the_cli_job(case, capsys, tmp_path):
    """windmill_fe.updating.job.run_update (the orchestration `windmill update` calls) from
    Python: the same parameters bit for bit and the same printed summary as the command, and
    bad input refused before any computation."""
    from windmill_fe.updating.job import run_update
    d, f_true = case
    job = run_update("rig_shaft_collets_masses", d / "measured.uff", d / "PARAMS.yaml",
                     tmp_path / "py", fmax=780.0, modes=5)
    assert job.success and job.status == "converged"
    code = main(["update", "rig_shaft_collets_masses", "--frf", str(d / "measured.uff"),
                 "--params", str(d / "PARAMS.yaml"), "-o", str(tmp_path / "cli"), "--fmax",
                 "780", "--modes", "5"])
    text = capsys.readouterr().out
    assert code == 0, text
    cli = load_result(tmp_path / "cli" / "update_result.npz")
    # the same computation in the same process: identical numbers (no tolerance)
    assert np.array_equal(cli.values, job.result.values)
    assert text == "\n".join(job.summary_lines()).replace(str(tmp_path / "py"),
                                                          str(tmp_path / "cli")) + "\n"
    truth = np.array([E_TRUE, M_TRUE])     # the synthetic truth, within 3 std (as above)
    assert np.all(np.abs(job.result.values - truth) < 3 * job.result.std)
    with pytest.raises(wf.ModelError, match="--fmin 800 must be below --fmax 780"):
        run_update("no_such_model", d / "measured.uff", d / "PARAMS.yaml", tmp_path / "x",
                   fmin=800.0, fmax=780.0)   # checked before the model is even looked up
    assert not (tmp_path / "x").exists()
