"""Measured FRFs: MeasuredFRF, readers/writers (UFF 58, CSV, npz, npy, LabVIEW lvm), H1/H2
estimation and impact checks — against file-format precision, synthetic truth and the raw text
of the real LADISK record."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from windmill_fe.results import FRF, load_result
from windmill_fe.updating.estimation import check_impact, check_overload, estimate_frf
from windmill_fe.updating.extraction import frf_from_impact_lvm
from windmill_fe.updating.measured import (MeasuredFRF, MeasurementError, read_frf, read_lvm,
                                           write_csv, write_uff)
from shared_data import shared_data

#: the shipped LADISK hammer test, beside the repository (a missing file fails the tests)
LVM = shared_data("ladisk-beam-impact", "acceleration.lvm")


def _mimo(n_f=201, seed=0):
    """A 3-output × 2-input MeasuredFRF with coherence, coordinates and a negative direction."""
    rng = np.random.default_rng(seed)
    f = 10.0 + 0.5 * np.arange(n_f)            # 6-digit exact start and step
    H = rng.standard_normal((n_f, 3, 2)) + 1j * rng.standard_normal((n_f, 3, 2))
    coh = rng.uniform(0.2, 1.0, (n_f, 3, 2))
    xyz = np.array([[0.0, 0.0, 0.0], [0.25, 0.0, 0.01], [0.5, 0.0, -0.01]])
    return MeasuredFRF(frequencies=f, H=H, kind="accelerance", inputs=[(1, "uz"), (3, "uy")],
                       outputs=[(1, "uz"), (2, "uz"), (3, "uy")], method="measured",
                       coherence=coh, coordinates=xyz, directions=["+uz", "-uz", "+uy"],
                       source="synthetic")


def _round(x, fmt):
    """Values as a text format stores them (the file precision)."""
    return np.array([float(fmt % v) for v in np.ravel(x)]).reshape(np.shape(x))


# ============================================================================ MeasuredFRF

def test_measured_frf_save_load_exact_in_fresh_process(tmp_path):
    m = _mimo()
    path = m.save(tmp_path / "m.npz")
    assert load_result(path) == m
    # a fresh interpreter finds the type without importing windmill_fe.updating first
    code = ("import sys; from windmill_fe.results import load_result; "
            f"r = load_result({str(path)!r}); print(type(r).__name__, r.H.shape, r.directions)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[0] == "MeasuredFRF"


def test_to_kind_scales_by_iomega_and_keeps_metadata():
    m = _mimo()
    r = m.to("receptance")
    w = 2 * np.pi * m.frequencies
    # accelerance = −ω² receptance exactly (two factors iω); rounding only
    assert_allclose(r.H * (-(w ** 2))[:, None, None], m.H, rtol=1e-14)
    assert isinstance(r, MeasuredFRF) and r.kind == "receptance"
    assert np.array_equal(r.coherence, m.coherence) and r.directions == m.directions


def test_from_frf_of_an_fe_result():
    f = np.linspace(1.0, 10.0, 10)
    fe = FRF(frequencies=f, H=np.ones((10, 1, 1), complex), kind="receptance",
             inputs=[(1, "uy")], outputs=[(2, "uy")])
    m = MeasuredFRF.from_frf(fe, source="fe")
    assert m.outputs == [(2, "uy")] and m.coherence is None and m.source == "fe"


# ============================================================================ UFF 58

def test_uff_round_trip_exact_to_file_precision(tmp_path):
    m = _mimo()
    path = write_uff(m, tmp_path / "m.uff")
    r = read_frf(path)
    assert r.outputs == m.outputs and r.inputs == m.inputs
    assert r.directions == m.directions and r.kind == "accelerance"
    # ordinates: double-precision ASCII %20.11e, so exactly the values rounded to that format
    assert np.array_equal(r.H.real, _round(m.H.real, "%20.11e"))
    assert np.array_equal(r.H.imag, _round(m.H.imag, "%20.11e"))
    assert np.array_equal(r.coherence, _round(m.coherence, "%20.11e"))
    # abscissa: start and step in %13.5e; 10 Hz and 0.5 Hz are exact in it
    assert np.array_equal(r.frequencies, m.frequencies)
    assert_allclose(r.coordinates, m.coordinates, rtol=0, atol=1e-12)  # dataset 15 %25.16e
    assert r.source == str(path)
    # a second round trip changes nothing: already at file precision
    r2 = read_frf(write_uff(r, tmp_path / "m2.uff"))
    assert np.array_equal(r2.H, r.H) and np.array_equal(r2.coherence, r.coherence)


def test_uff_negative_direction_folds_sign(tmp_path):
    """The file stores H for −Z of output 2; MeasuredFRF holds H for +uz (sign folded)."""
    import pyuff
    f = np.arange(1.0, 11.0)
    h = (1 + 2j) * np.ones(10)
    sets = [pyuff.prepare_58(func_type=4, rsp_node=5, rsp_dir=-3, ref_node=1, ref_dir=3,
                             data=h, x=f, abscissa_spacing=1, ordinate_spec_data_type=8,
                             orddenom_spec_data_type=13, abscissa_spec_data_type=18)]
    pyuff.UFF(str(tmp_path / "neg.uff")).write_sets(sets, mode="overwrite")
    r = read_frf(tmp_path / "neg.uff")
    assert r.kind == "receptance" and r.outputs == [(5, "uz")] and r.directions == ["-uz"]
    assert np.array_equal(r.H[:, 0, 0], -h)


def _uff58(path, entries, func_type=4):
    import pyuff
    sets = [pyuff.prepare_58(func_type=func_type, rsp_node=o, rsp_dir=3, ref_node=i, ref_dir=3,
                             data=np.ones(x.size) * (1 + 1j), x=x, abscissa_spacing=1,
                             ordinate_spec_data_type=12, orddenom_spec_data_type=13,
                             abscissa_spec_data_type=18) for o, i, x in entries]
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


def test_uff_wrong_dataset_type(tmp_path):
    import pyuff
    p = tmp_path / "nodes.uff"
    pyuff.UFF(str(p)).write_sets([pyuff.prepare_15(
        node_nums=np.array([1]), def_cs=np.array([0]), disp_cs=np.array([0]),
        color=np.array([1]), x=np.array([0.0]), y=np.array([0.0]), z=np.array([0.0]))],
        mode="overwrite")
    with pytest.raises(MeasurementError, match=r"nodes\.uff.*no dataset 58.*datasets found: 15"):
        read_frf(p)
    x = np.arange(1.0, 6.0)
    p = _uff58(tmp_path / "time.uff", [(1, 1, x)], func_type=1)
    with pytest.raises(MeasurementError, match=r"time\.uff.*function type 1 \(time response\) "
                                               r"is not an FRF"):
        read_frf(p)


def test_uff_mismatched_frequency_axes(tmp_path):
    p = _uff58(tmp_path / "mix.uff", [(1, 1, np.arange(1.0, 6.0)), (2, 1, np.arange(2.0, 7.0))])
    with pytest.raises(MeasurementError, match=r"mix\.uff: mismatched frequency axes: dataset "
                                               r"58 #2 \(response node 2\)"):
        read_frf(p)


def test_uff_missing_pair_of_a_mimo_grid(tmp_path):
    x = np.arange(1.0, 6.0)
    p = _uff58(tmp_path / "grid.uff", [(1, 1, x), (2, 1, x), (1, 2, x)])
    with pytest.raises(MeasurementError, match=r"grid\.uff: missing FRF: output \(2, 'uz'\) / "
                                               r"input \(2, 'uz'\)"):
        read_frf(p)


# ============================================================================ CSV, npz, npy

def test_csv_round_trip_exact_and_polar_layout(tmp_path):
    m = _mimo()
    r = read_frf(write_csv(m, tmp_path / "m.csv"))
    assert np.array_equal(r.H, m.H) and np.array_equal(r.coherence, m.coherence)  # repr exact
    assert r.outputs == m.outputs and r.inputs == m.inputs and r.kind == m.kind
    # hand-written polar layout: |H| = 2, phase −90° → H = −2i
    p = tmp_path / "polar.csv"
    p.write_text("# kind: mobility\nfrequency_hz,3:uy/1:uy:mag,3:uy/1:uy:phase_deg\n"
                 "10,2,-90\n20,2,-90\n30,2,-90\n")
    r = read_frf(p)
    assert r.kind == "mobility" and r.outputs == [(3, "uy")]
    assert_allclose(r.H[:, 0, 0], -2j, atol=1e-15)  # cos(−π/2) rounding


def test_csv_faults_are_located(tmp_path):
    p = tmp_path / "nan.csv"
    p.write_text("# kind: receptance\nfrequency_hz,1:uz/1:uz:re,1:uz/1:uz:im\n"
                 "1,1,0\n2,nan,0\n3,1,0\n")
    with pytest.raises(MeasurementError, match=r"nan\.csv: H has 1 NaN/inf values; first at "
                                               r"2 Hz \(line 1\)"):
        read_frf(p)
    p = tmp_path / "head.csv"
    p.write_text("# kind: receptance\nfrequency_hz,real\n1,1\n2,1\n")
    with pytest.raises(MeasurementError, match=r"head\.csv: line 2, column 2: header 'real'"):
        read_frf(p)
    p = tmp_path / "nokind.csv"
    p.write_text("frequency_hz,1:uz/1:uz:re,1:uz/1:uz:im\n1,1,0\n2,1,0\n")
    with pytest.raises(MeasurementError, match=r"nokind\.csv: FRF kind unknown"):
        read_frf(p)


def test_npz_and_npy_readers(tmp_path):
    f = np.array([1.0, 2.0, 3.0])
    H = np.array([1 + 1j, 2 + 0j, 3 - 1j])
    np.savez(tmp_path / "plain.npz", frequencies=f, H=H, kind="receptance")
    r = read_frf(tmp_path / "plain.npz")
    assert r.H.shape == (3, 1, 1) and np.array_equal(r.H[:, 0, 0], H)
    assert r.outputs == [(1, "uz")] and r.kind == "receptance"
    np.savez(tmp_path / "bad.npz", frequencies=f, H=H[:2], kind="receptance")
    with pytest.raises(MeasurementError, match=r"bad\.npz: mismatched frequency axes: H has 2 "
                                               r"lines, the frequency axis 3"):
        read_frf(tmp_path / "bad.npz")
    np.save(tmp_path / "a.npy", np.column_stack([f, H, 2 * H]))
    r = read_frf(tmp_path / "a.npy", kind="mobility", outputs=[(4, "uy"), (5, "uy")])
    assert r.H.shape == (3, 2, 1) and np.array_equal(r.H[:, 1, 0], 2 * H)
    m = _mimo()  # a saved result is read back whole
    assert read_frf(m.save(tmp_path / "res.npz")) == m
    with pytest.raises(MeasurementError, match=r"unknown FRF file type '\.txt'"):
        read_frf(tmp_path / "x.txt")


# ============================================================================ lvm

def test_read_lvm_real_file_decimal_comma():
    rec = read_lvm(LVM)
    assert rec.dt == 2e-5 and rec.n_samples == 50030
    assert list(rec.channels) == ["Acceleration (Trigger)", "Force (Trigger)"]
    assert rec.units == {"Acceleration (Trigger)": "g", "Force (Trigger)": "Newtons"}
    # independent parse of the raw text: data rows after the second header, comma → point
    lines = LVM.read_text().splitlines()
    start = [i for i, ln in enumerate(lines) if ln.startswith("X_Value")][0] + 1
    raw = np.array([[float(v.replace(",", ".")) for v in ln.split("\t")[1:3]]
                    for ln in lines[start:start + 200]])
    assert np.array_equal(rec.channels["Acceleration (Trigger)"][:200], raw[:, 0])
    assert np.array_equal(rec.channels["Force (Trigger)"][:200], raw[:, 1])
    assert_allclose(rec.si("acc")[:3], raw[:3, 0] * 9.80665, rtol=1e-15)  # g → m/s²


def test_read_lvm_ignores_a_hostile_pickle_beside_the_file(tmp_path):
    """Issue 15.1: lvm_read.read unpickled ``<file>.pkl`` even with read_from_pickle=False.
    A pickle whose loading creates a file sits beside a copy of the real record (written
    after it, so lvm_read's "cache is newer" test passes): reading must not create the file,
    and the data must be those of lvm_read's own text parser (read_str, no cache)."""
    import pickle
    import shutil

    import lvm_read  # the former reader (test extra): the reference for the parse

    lvm = tmp_path / "x.lvm"
    shutil.copyfile(LVM, lvm)
    marker = tmp_path / "pwned"

    class Payload:
        def __reduce__(self):
            return open, (str(marker), "w")

    (tmp_path / "x.lvm.pkl").write_bytes(pickle.dumps(Payload()))
    rec = read_lvm(lvm)
    assert not marker.exists(), "read_lvm executed the pickle beside the .lvm"
    frf_from_impact_lvm(lvm)
    assert not marker.exists(), "frf_from_impact_lvm executed the pickle beside the .lvm"
    ref = lvm_read.read_str(LVM.read_text(encoding="utf-8"))
    seg = ref[0]
    assert seg["Channel names"][:2] == list(rec.channels)
    for k, name in enumerate(rec.channels):     # bit for bit: both parse the same decimals
        assert np.array_equal(rec.channels[name], seg["data"][:, k])
    assert rec.dt == seg["Delta_X"][0] and rec.t0 == seg["X0"][0]
    assert list(rec.units.values()) == seg["Y_Unit_Label"][:2]


def test_read_lvm_formats_agree_with_lvm_read(tmp_path):
    """Comma separator, decimal point, one shared X column, two segments: the same channels,
    samples and Δt as lvm_read's text parser; segment 1 is the second block."""
    import lvm_read

    head = ("LabVIEW Measurement,\nWriter_Version,2\nReader_Version,2\nSeparator,Comma\n"
            "Decimal_Separator,.\nMulti_Headings,Yes\nX_Columns,One\nTime_Pref,Relative\n"
            "***End_of_Header***,\n,\n")
    seg = ("Channels,2,\nSamples,3,3,\nY_Unit_Label,m/s^2,N,\nX_Dimension,Time,Time,\n"
           "X0,0.5,0.5,\nDelta_X,0.25,0.25,\n***End_of_Header***,,,\nX_Value,acc,force,Comment\n")
    rows0 = "0.5,1.5,-2.0\n0.75,1e-3,3.25\n1.0,-4.5,7\n"
    rows1 = "1.25,9.0,8.0\n1.5,7.0,6.0\n1.75,5.0,4.0\n"
    text = head + seg + rows0 + "\n" + seg + rows1
    p = tmp_path / "multi.lvm"
    p.write_text(text)
    ref = lvm_read.read_str(text)
    for k in (0, 1):
        rec = read_lvm(p, segment=k)
        assert list(rec.channels) == ["acc", "force"] and rec.dt == 0.25 and rec.t0 == 0.5
        assert np.array_equal(np.column_stack(list(rec.channels.values())),
                              ref[k]["data"][:, 1:3])
    with pytest.raises(MeasurementError, match=r"multi\.lvm: segment 2 missing; the file has "
                                               r"2 segment\(s\)"):
        read_lvm(p, segment=2)
    bad = tmp_path / "bad.lvm"
    bad.write_text("Some other text\n1,2\n")
    with pytest.raises(MeasurementError, match=r"bad\.lvm: line 1: not a LabVIEW measurement"):
        read_lvm(bad)


def test_lvm_channel_missing_names_file_and_channels():
    with pytest.raises(MeasurementError, match=r"acceleration\.lvm: channel 'velocity' missing; "
                                               r"the record has 'Acceleration \(Trigger\)', "
                                               r"'Force \(Trigger\)'"):
        frf_from_impact_lvm(LVM, response_channel="velocity")


def test_lvm_with_nan_sample(tmp_path):
    txt = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
           "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tRelative\n"
           "***End_of_Header***\t\n\nChannels\t2\t\nSamples\t4\t4\t\nY_Unit_Label\tg\tN\t\n"
           "X0\t0\t0\t\nDelta_X\t0.001\t0.001\t\n***End_of_Header***\t\t\t\n"
           "X_Value\ta\tb\tComment\n\t1.0\t2.0\n\t1.5\t\n\t1.0\t2.0\n\t1.0\t2.0\n")
    p = tmp_path / "short.lvm"
    p.write_text(txt)
    with pytest.raises(MeasurementError, match=r"short\.lvm: channel 'b': 1 missing or "
                                               r"non-numeric samples; first at sample 1"):
        read_lvm(p)


# ============================================================================ estimation

def _system(dt):
    """A discrete two-mode system (bilinear transform of 2 resonators) as (b, a)."""
    fs = 1 / dt
    b = np.array([1.0])
    a = np.array([1.0])
    for fn, z in ((400.0, 0.02), (1300.0, 0.01)):
        w = 2 * np.pi * fn
        bb, aa = signal.bilinear([w ** 2], [1, 2 * z * w, w ** 2], fs)
        b, a = np.convolve(b, bb), np.convolve(a, aa)
    return b, a


def _hammer(n, starts, dt, width=0.4e-3, amp=100.0):
    t = np.arange(n) * dt
    f = np.zeros(n)
    for s in starts:
        tt = t - s * dt
        f += np.where((tt >= 0) & (tt <= width), amp * np.sin(np.pi * tt / width), 0.0)
    return f


def test_h1_h2_against_a_known_discrete_system():
    dt = 1e-4
    L = 8192
    starts = 200 + L * np.arange(4)
    n = 4 * L + 200
    force = _hammer(n, starts, dt)
    b, a = _system(dt)
    y = signal.lfilter(b, a, force)
    frf = estimate_frf(force, y, dt, hits=4, response_kind="receptance", check=True)
    assert frf.n_averages == 4 and frf.estimator == "H1"
    w, h_true = signal.freqz(b, a, worN=frf.frequencies, fs=1 / dt)
    band = frf.frequencies < 3000
    # exact relation Y = H F per segment except the previous impact's tail (decayed to
    # e^{-ζωT} ≈ 1e-18 at 400 Hz over a segment) and rounding
    assert_allclose(frf.H[band, 0, 0], h_true[band], rtol=1e-8)
    assert_allclose(frf.coherence[band], 1.0, atol=1e-8)
    # response noise: H1 stays unbiased, H2 = H1 / γ² exactly (identity of the estimators)
    rng = np.random.default_rng(3)
    yn = y + 0.05 * np.std(y) * rng.standard_normal(n)
    h1 = estimate_frf(force, yn, dt, hits=4, response_kind="receptance", check=False)
    h2 = estimate_frf(force, yn, dt, hits=4, estimator="H2", response_kind="receptance",
                      check=False)
    assert_allclose(h2.H, h1.H / h1.coherence, rtol=1e-9)
    peak = np.argmin(np.abs(frf.frequencies - 400.0))
    assert_allclose(h1.H[peak, 0, 0], h_true[peak], rtol=0.02)  # noise 5 % RMS, peak SNR high
    assert h1.coherence[band].min() < 0.99  # noise is seen somewhere
    # impacts given by sample index: the same segments as found automatically (pulses start
    # one sample after the half-sine's zero); n_fft = 2 L halves the line spacing
    by_index = estimate_frf(force, y, dt, hits=starts + 1, response_kind="receptance")
    assert np.array_equal(by_index.H, frf.H)
    padded = estimate_frf(force, y, dt, hits=4, response_kind="receptance", n_fft=2 * L)
    assert_allclose(padded.frequencies[1::2], frf.frequencies, rtol=1e-15)
    # same lines; zero padding of decayed data changes nothing where the force has energy
    # (the half-sine's spectral zeros start at 3.75 kHz)
    assert_allclose(padded.H[1::2][band], frf.H[band], rtol=1e-8)


def test_double_hit_and_overload_are_reported_with_file():
    dt = 2e-5
    force = _hammer(20000, [100], dt)
    chk = check_impact(force, dt, source="rig.lvm")
    assert chk.starts.size == 1 and not chk.faults
    double = force + 0.3 * _hammer(20000, [100 + 250], dt)   # 5 ms later, 30 %
    # pulses start at the first sample above 10 % of the peak: sample 101 and 353
    with pytest.raises(MeasurementError, match=r"rig\.lvm: double hit: a second pulse at "
                                               r"t = 0\.00706 s \(30, 30% of the impact\), "
                                               r"5\.04 ms after the impact at t = 0\.00202 s"):
        check_impact(double, dt, source="rig.lvm")
    with pytest.raises(MeasurementError, match=r"rig\.lvm: double hit"):
        estimate_frf(double, np.sin(np.arange(20000.0)), dt, source="rig.lvm")
    clipped = np.minimum(force, 80.0)
    with pytest.raises(MeasurementError, match=r"rig\.lvm: overload: impact at t = 0\.00202 s is "
                                               r"flat-topped at 80"):
        check_impact(clipped, dt, source="rig.lvm")
    with pytest.warns(UserWarning, match="overload on accelerometer"):
        check_overload(np.clip(np.sin(np.arange(2000) / 30), -0.9, 0.9),
                       name="accelerometer", on_fault="warn")


def test_real_record_impact_is_clean_and_its_faults_are_caught(tmp_path):
    rec = read_lvm(LVM)
    force = rec.si("force")
    chk = check_impact(force, rec.dt, source=str(LVM))
    assert chk.starts.size == 1 and chk.starts[0] == 31 and not chk.faults
    with pytest.raises(MeasurementError, match=r"acceleration\.lvm: double hit"):
        check_impact(force + 0.5 * np.roll(force - chk.baseline, 400), rec.dt, source=str(LVM))


def test_estimate_frf_input_faults():
    dt = 1e-3
    f = _hammer(1000, [10], dt)
    y = np.sin(np.arange(1000.0))
    y[50] = np.nan
    with pytest.raises(MeasurementError, match=r"run\.lvm: response channel 0 has 1 NaN/inf "
                                               r"samples; first at sample 50"):
        estimate_frf(f, y, dt, source="run.lvm")
    with pytest.raises(MeasurementError, match=r"must share n samples"):
        estimate_frf(f, y[:10], dt)


# ============================================================================ measurement map

def test_measurement_map_is_read_checked_and_located():
    """The PARAMS ``measurement:`` section: signed DOFs, channels, impact options; every fault
    reported together at file:line:column (issue 14.9)."""
    from windmill_fe.errors import ModelError
    from windmill_fe.updating.parameters import read_measurement
    good = ("parameters:\n  - {name: E, kind: E, select: {material: steel}}\n"
            "measurement:\n  input: {node: 3, dof: uy, channel: hammer}\n  outputs:\n"
            "    - {node: 11, dof: -uz, channel: acc}\n    - {node: 12, dof: +uz}\n"
            "  hits: 2\n  exponential_tau: 0.05\n")
    m = read_measurement(good)
    assert m.input.label == (3, "uy") and m.input.channel == "hammer" and m.input.sign == 1
    assert [(o.label, o.sign, o.channel) for o in m.outputs] == [((11, "uz"), -1.0, "acc"),
                                                                 ((12, "uz"), 1.0, None)]
    assert m.hits == 2 and m.force_window is True and m.exponential_tau == 0.05
    assert read_measurement("parameters:\n  - {name: E, kind: E, select: {group: a}}\n") is None
    bad = good.replace("dof: uy", "dof: axial").replace("hits: 2", "hitz: 2").replace(
        "{node: 12, dof: +uz}", "{node: 11, dof: -uz}").replace("0.05", "-1")
    with pytest.raises(ModelError) as e:
        read_measurement(bad)
    text = str(e.value)
    assert "4 problems" in text
    assert "<string>:4:25: measurement.input.dof: expected a DOF" in text
    assert "<string>:8:3: measurement.hitz: unknown key 'hitz' (did you mean 'hits'?)" in text
    assert "<string>:7:7: measurement.outputs[1]: DOF 11:uz is given twice" in text
    assert "measurement.exponential_tau: expected a time constant [s] > 0" in text


def test_lvm_channels_on_signed_model_dofs():
    """frf_from_lvm puts the record's channels on the mapped DOFs; a sensor along −z flips H
    exactly; a map with more outputs than a file has is refused naming both counts."""
    from windmill_fe.updating.extraction import frf_from_lvm
    from windmill_fe.updating.measured import relabel
    from windmill_fe.updating.parameters import MeasuredChannel
    hammer = MeasuredChannel(1, "uz", 1.0, "force")
    plus = frf_from_lvm(LVM, hammer, [MeasuredChannel(7, "uz", 1.0, "acc")])
    minus = frf_from_lvm(LVM, hammer, [MeasuredChannel(7, "uz", -1.0, "acc")])
    assert plus.outputs == [(7, "uz")] and plus.inputs == [(1, "uz")]
    assert np.array_equal(minus.H, -plus.H)
    assert np.array_equal(plus.H, frf_from_impact_lvm(LVM, response_label=(7, "uz")).H)
    with pytest.raises(MeasurementError, match=r"the measurement map gives 2 output\(s\) and 1 "
                                               r"input\(s\); the file has 1 output\(s\) \(7:uz\)"):
        relabel(plus, [MeasuredChannel(7, "uz"), MeasuredChannel(8, "uz")], [hammer])
    with pytest.raises(MeasurementError, match=r"time data need the record's channel"):
        frf_from_lvm(LVM, MeasuredChannel(1, "uz"), [MeasuredChannel(7, "uz", 1.0, "acc")])
