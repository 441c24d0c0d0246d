"""Whirl-signal post-processing (windmill_fe.post.signals): full spectra (seed 5.1-5.2), integer-
revolution records, strobe, envelopes, waterfalls and the Table 6.3 sideband finder.

References are synthetic truths: records built from chosen forward / backward components at
engine-order fractions, r(φ) = Σ c_k e^{i o_k φ}, whose DFT lines are known exactly; the seed's
Table 6.3 (frequencies, ratios, sideband orders); the algebraic full annular rub of the 4-DOF
Jeffcott rotor (seed 2.16, 2.21-2.24, as in tests/test_time.py) for a real solver output.
"""
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from windmill_fe import ConvergenceError, load_model
from windmill_fe.post import signals as sg
from windmill_fe.system.assembly import assemble
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.base import PeriodicSolution
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.time import integrate, sweep

TWO_PI = 2 * np.pi
# forward +1 EO, backward -1 EO, forward +1/2 EO, backward -3/11 EO (chosen amplitudes, phases)
COMPONENTS = {1.0: 1.0 + 0.5j, -1.0: 0.3 - 0.2j, 0.5: 0.2j, -3 / 11: 0.05 * np.exp(1j)}
MACHINE = 1e-12  # ~1e4 ulp of the O(1) amplitudes: FFT round-off over a few thousand samples


def synth(phi, components=COMPONENTS):
    """r(φ) = Σ c_k e^{i o_k φ}."""
    return sum(c * np.exp(1j * o * phi) for o, c in components.items())


def leakage(spec, orders):
    """Energy fraction of the spectrum off the lines nearest the given orders."""
    e = spec.magnitude ** 2
    on = spec.line(np.asarray(orders) * spec.speed_hz)
    return 1.0 - e[np.unique(on)].sum() / e.sum()


def max_amplitude_error(spec, components=COMPONENTS):
    o = np.array(list(components))
    c = np.array(list(components.values()))
    return np.abs(spec.amplitude_at(o * spec.speed_hz) - c).max()


# ------------------------------------------------------------------------------ whirl, spectra

def test_whirl_and_full_spectrum_of_forward_and_backward_lines():
    """5.2: a forward R_f e^{iωt} lands on +ω only, a backward R_b e^{-iωt} on -ω only."""
    n, dt = 64, 1e-3
    t = np.arange(n) * dt
    w = TWO_PI * 5 / (n * dt)  # 5 lines
    y = np.cos(w * t) * 2.0 + 0.5 * np.cos(w * t + 0.3)
    z = np.sin(w * t) * 2.0 - 0.5 * np.sin(w * t + 0.3)
    r = sg.whirl(y, z)
    np.testing.assert_allclose(r, 2.0 * np.exp(1j * w * t) + 0.5 * np.exp(-1j * (w * t + 0.3)),
                               atol=1e-15)
    S = sg.full_spectrum(r, dt)
    assert np.all(np.diff(S.frequency_hz) > 0) and S.frequency_hz[0] < 0 < S.frequency_hz[-1]
    assert S.resolution_hz == pytest.approx(1 / (n * dt), rel=1e-15)
    f = w / TWO_PI
    np.testing.assert_allclose(S.amplitude_at([f, -f]), [2.0, 0.5 * np.exp(-0.3j)], atol=1e-14)
    assert np.abs(S.forward().amplitude).max() == pytest.approx(2.0, rel=1e-14)
    assert np.abs(S.backward().amplitude).max() == pytest.approx(0.5, rel=1e-14)
    assert np.all(S.backward().frequency_hz < 0) and np.all(S.forward().frequency_hz > 0)
    # dB re the largest line: the backward line is 20 log10(0.25) below
    assert S.db()[S.line(-f)][0] == pytest.approx(20 * np.log10(0.25), abs=1e-12)
    # one probe only (real y): one-sided amplitudes X with y = Re Σ X e^{iωt}
    S1 = sg.full_spectrum(y, dt, one_sided=True)
    assert S1.frequency_hz[0] == 0 and np.all(S1.frequency_hz >= 0)
    np.testing.assert_allclose(S1.synthesize(t), y, atol=1e-13)
    np.testing.assert_allclose(S1.amplitude_at(f), 2.0 + 0.5 * np.exp(0.3j), atol=1e-14)


def test_machine_precision_after_integer_revolution_trimming_and_leakage_before():
    """Constant speed, 64 samples per revolution, 44 revolutions plus 17 samples: the trimmed
    record (44 = 4·11 revolutions, so ±1, 1/2 and 3/11 EO are on lines) returns every phasor to
    machine precision and nothing elsewhere; the untrimmed one leaks (measured 0.21 of the
    energy off the input lines; asserted > 0.05, leakage well above round-off)."""
    f_shaft, spr = 10.0, 64
    t = np.arange(44 * spr + 17) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    r = synth(phi)
    tt, rr = sg.trim_to_revolutions(t, phi, r)
    assert tt.size == 44 * spr and np.array_equal(rr, r[:44 * spr])  # sliced, bit for bit
    S = sg.full_spectrum(rr, t[1] - t[0], speed_hz=f_shaft)
    assert max_amplitude_error(S) < MACHINE
    others = np.ones(S.amplitude.size, bool)
    others[S.line(np.array(list(COMPONENTS)) * f_shaft)] = False
    assert np.abs(S.amplitude[others]).max() < MACHINE
    assert leakage(S, list(COMPONENTS)) < 1e-15 * 10  # round-off only
    np.testing.assert_allclose(S.order[S.line(0.5 * f_shaft)], 0.5, rtol=1e-14)
    # the record is rebuilt from the phasors, also between samples
    tm = 0.5 * (tt[:-1] + tt[1:])
    np.testing.assert_allclose(S.synthesize(tm), synth(TWO_PI * f_shaft * tm), atol=MACHINE)
    S0 = sg.full_spectrum(r, t[1] - t[0], speed_hz=f_shaft)
    assert leakage(S0, list(COMPONENTS)) > 0.05
    assert max_amplitude_error(S0) > 1e-3
    q0, q1 = sg.is_quasi_periodic(S0), sg.is_quasi_periodic(S)
    assert q0.quasi_periodic and q0.leakage > 0.05
    assert not q1.quasi_periodic and q1.leakage < 1e-12


def test_varying_speed_angle_domain_is_exact_time_domain_leaks():
    """Run-up Ω = Ω0 + Ω̇t (Ω̇/Ω0 = 1 %/s over 44 revolutions, ~8 s), sampled uniformly in φ as
    ``integrate`` does: the order spectrum of the trimmed record is exact (EO components are
    periodic in φ); the time-domain spectrum of the same samples (taken as uniform in t at the
    mean speed) smears them."""
    w0, acc, spr = TWO_PI * 5.0, TWO_PI * 0.05, 64
    phi = TWO_PI * np.arange(int(44.7 * spr)) / spr
    t = (-w0 + np.sqrt(w0 * w0 + 2 * acc * phi)) / acc  # φ = Ω0 t + Ω̇ t²/2 inverted
    r = synth(phi)
    tt, pp, rr = sg.trim_to_revolutions(t, phi, phi, r)
    assert tt.size == 44 * spr
    S = sg.order_spectrum(tt, pp, rr)
    o = np.array(list(COMPONENTS))
    lines = np.rint((o - S.order[0]) / (S.order[1] - S.order[0])).astype(int)
    np.testing.assert_allclose(S.order[lines], o, atol=1e-12)
    assert np.abs(S.amplitude[lines] - np.array(list(COMPONENTS.values()))).max() < MACHINE
    assert S.speed_hz == pytest.approx(pp[-1] / TWO_PI / (tt[-1] - tt[0]), rel=1e-14)
    # the same record sampled uniformly in time (exact values): EO lines smeared
    tu = tt[0] + (tt[-1] - tt[0] + (tt[-1] - tt[-2])) * np.arange(tt.size) / tt.size
    St = sg.full_spectrum(synth(w0 * tu + 0.5 * acc * tu ** 2), tu[1] - tu[0],
                          speed_hz=S.speed_hz)
    assert leakage(St, list(COMPONENTS)) > 0.05


def test_interpolated_end_point_resampling_time_and_angle():
    """When no sample falls on φ0 + 2πk the end point is interpolated and the span resampled
    by cubic splines; errors are bounded by the spline's (5/384) h⁴ max|r''''|
    (h = one sample of φ, |r''''| ≤ Σ|c_k| o_k⁴ ≤ 1.6 per rad⁴): constant speed with an
    incommensurate sample rate (uniform in t) and a run-up sampled uniformly in t resampled to
    uniform φ. Both are far better than the untrimmed records (leakage > 0.3)."""
    # constant speed, 64.37 samples per revolution
    f_shaft, spr = 7.3, 64.37
    t = np.arange(int(44.6 * spr)) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    r = synth(phi)
    bound = 5 / 384 * (TWO_PI / spr) ** 4 * 1.6
    tt, rr = sg.trim_to_revolutions(t, phi, r)
    assert np.allclose(np.diff(tt), np.diff(tt)[0], rtol=1e-9, atol=0)
    assert (tt[-1] - tt[0]) * tt.size / (tt.size - 1) == pytest.approx(44 / f_shaft, rel=1e-12)
    S = sg.full_spectrum(rr, tt[1] - tt[0], speed_hz=f_shaft, t0=tt[0])
    assert max_amplitude_error(S) < bound
    assert leakage(sg.full_spectrum(r, t[1] - t[0], speed_hz=f_shaft), list(COMPONENTS)) > 0.3
    # run-up sampled uniformly in t, resampled to uniform angle (order tracking)
    w0, acc = TWO_PI * 5.0, TWO_PI * 0.05
    t = np.linspace(0.0, 9.0, int(9 * 64 * 5.3))
    phi = w0 * t + 0.5 * acc * t * t
    h = np.diff(phi).max()
    out = sg.trim_to_revolutions(t, phi, phi, synth(phi), n_rev=44, uniform="angle")
    S = sg.order_spectrum(*out)
    lines = np.rint((np.array(list(COMPONENTS)) - S.order[0]) * 44).astype(int)
    err = np.abs(S.amplitude[lines] - np.array(list(COMPONENTS.values()))).max()
    assert err < 5 / 384 * h ** 4 * 1.6
    # the resampled times follow φ(t): t at the new angles solves the quadratic
    t_exact = (-w0 + np.sqrt(w0 * w0 + 2 * acc * out[1])) / acc
    assert np.abs(out[0] - t_exact).max() < 5 / 384 * np.diff(t).max() ** 4 * 1e3


def test_trim_by_once_per_rev_digital_and_analog_tacho():
    """A digital 1/rev pulse high on the first sample of each revolution gives the same exact
    slice as the spool angle; an analog tacho sin(φ − φ_p) with an incommensurate sample rate
    (edges between samples, interpolated, then the spline resample) recovers the phasors,
    shifted by the pulse's phase φ_p, within the O(h³) error of the interpolated edges plus the
    spline bound of the previous test."""
    f_shaft, spr = 10.0, 64
    n = 45 * spr + 40
    t = np.arange(n) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t  # revolutions start on samples
    r = synth(phi)
    pulse = (np.arange(n) % spr == 0).astype(float)  # the edge at sample 0 is not seen
    tt, rr = sg.trim_by_once_per_rev(t, pulse, r)
    assert tt.size == 44 * spr and np.array_equal(rr, r[spr:45 * spr])
    S = sg.full_spectrum(rr, t[1] - t[0], speed_hz=f_shaft)
    at_start = {o: c * np.exp(1j * o * TWO_PI) for o, c in COMPONENTS.items()}  # φ(t0) = 2π
    assert max_amplitude_error(S, at_start) < MACHINE
    spr = 64.37
    t = np.arange(int(46.2 * spr)) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    phi_p = 0.7
    tt, rr = sg.trim_by_once_per_rev(t, np.sin(phi - phi_p), synth(phi), threshold=0.0,
                                    n_rev=44)
    S = sg.full_spectrum(rr, tt[1] - tt[0], speed_hz=f_shaft)
    shifted = {o: c * np.exp(1j * o * phi_p) for o, c in COMPONENTS.items()}  # φ = φ_p at t0
    h = TWO_PI / spr
    # the zero crossing of a sine interpolated linearly errs by ≤ h³/(36√3) rad (≈ 1.5e-5 here),
    # which turns each phasor by o_k times that: Σ|c_k||o_k| ≤ 1.6
    bound = h ** 3 / (36 * np.sqrt(3)) * 1.6 + 5 / 384 * h ** 4 * 1.6
    assert max_amplitude_error(S, shifted) < bound


@pytest.mark.parametrize("window", [None, "hann", "blackman"])
def test_off_line_tone_is_one_peak_at_its_frequency(window):
    """A tone δ lines off its line (record not an integer number of its periods): find_peaks
    returns one peak — none of the leakage lines within 60 dB (a rectangular window's
    sidelobes at 1/(πd) stay above -60 dB for 300 lines) — at the tone's frequency to 1e-3 of
    a line (the single-tone inversion of the window's kernel; measured ≤ 3e-4)."""
    n = 4096
    for delta in (0.1, 0.3, 0.49, -0.2):
        k = 700 + delta
        S = sg.full_spectrum(np.exp(2j * np.pi * k * np.arange(n) / n), 1.0 / n, window=window)
        peaks = sg.find_peaks(S, threshold_db=-60)
        assert len(peaks) == 1
        assert abs(peaks[0].frequency_hz - k) < 1e-3
        assert sg.is_quasi_periodic(S, 50.0).quasi_periodic  # off every EO fraction line


# ------------------------------------------------------------------------------ Table 6.3

# (figure, Ω [Hz], ω_rs [Hz], ≈ ω_rs/Ω, sideband orders i as Table 6.3 lists them (units Ω/q))
TABLE_6_3 = [
    ("6.8", 21.95, 12.00, Fraction(6, 11), [1, 2, 3, 4, 5, 6, 7, 11, 16]),
    ("6.9", 23.63, 12.33, Fraction(12, 23), [1, 11, 12, 13, 23, 24, 34]),
    ("6.10", 25.32, 12.63, Fraction(1, 2), [0.5, 1, 1.5, 2, 3, 4]),
    ("6.11", 27.00, 12.63, Fraction(15, 32), [2, 4, 13, 15, 17, 28, 30, 32, 49]),
]
GRID = {"6.8": 11, "6.9": 23, "6.10": 4, "6.11": 32}  # 6.10: half orders of Ω/2 → Ω/4


def table_record(fig, f_shaft, f_rs, ratio, sidebands, exact: bool):
    """A record with the seed's sidebands i·Ω/q (q = the ratio's denominator; ω_rs is the
    sideband i = p, the strongest line at 0 dB; the others at -3 … -30 dB with random phases;
    1 EO at -4 dB as the seed's "4-7 dB below" remark), over 352 revolutions (345 for 1/23;
    both multiples of every grid, resolution ≈ 0.07 Hz ≈ the seed's 0.064 Hz), 128 samples per
    revolution. ``exact``: ω_rs at exactly p/q·Ω; else at the table's rounded ω_rs (the other
    sidebands stay on i·Ω/q, which is all the table gives)."""
    q = ratio.denominator
    n_rev = 345 if q == 23 else 352
    spr = 128
    t = np.arange(n_rev * spr) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    rng = np.random.default_rng(63)
    r = np.zeros(t.size, complex)
    for j, i in enumerate(sidebands):
        order = Fraction(i).limit_denominator(4) / q
        if order == ratio:
            r += np.exp(1j * (float(ratio) * phi if exact else TWO_PI * f_rs * t))
            continue
        level = -4.0 if order == 1 else -3.0 - 27.0 * ((j * 7) % len(sidebands)) / len(sidebands)
        r += 10 ** (level / 20) * np.exp(1j * (float(order) * phi + rng.uniform(0, TWO_PI)))
    return t, r


@pytest.mark.parametrize("fig, f_shaft, f_rs, ratio, sidebands", TABLE_6_3,
                         ids=[c[0] for c in TABLE_6_3])
@pytest.mark.parametrize("exact", [True, False], ids=["exact", "rounded"])
def test_sideband_finder_recovers_table_6_3(fig, f_shaft, f_rs, ratio, sidebands, exact):
    """Exact synthesis: ω_rs = p/q·Ω. Rounded: ω_rs as printed (12.00/21.95 = 0.5467 vs
    6/11 = 0.5455: 0.027 Hz off, 0.44 lines here; 12.63/27.00 is as close to 7/15, 0.39
    lines, as to 15/32, 0.34 lines, but 7/15 does not hold the sidebands 2, 13, … of Ω/32). In
    both, the finder's smallest grid holding every peak within half a line (the spectral
    resolution) gives the table's ratio and
    exactly the sideband orders put in (none missed, none invented: the off-line ω_rs leaks
    over 40 dB, and that leakage must not count as sidebands)."""
    t, r = table_record(fig, f_shaft, f_rs, ratio, sidebands, exact)
    S = sg.full_spectrum(r, t[1] - t[0], speed_hz=f_shaft)
    a = sg.sideband_analysis(S, f_shaft, max_denominator=32, db_range=40)
    assert a.fraction == ratio
    assert a.grid == GRID[fig]
    assert a.orders == [Fraction(i).limit_denominator(4) for i in sidebands]
    assert not a.unexplained
    assert a.dominant.direction == "forward" and a.dominant.db == pytest.approx(0.0, abs=1e-12)
    expected_ratio = float(ratio) if exact else f_rs / f_shaft
    # ratio: exact case to round-off; rounded case from the refined peak (rectangular-window
    # interpolation, biased by the neighbouring lines' leakage: within 0.1 line)
    tol = 1e-12 if exact else 0.1 * S.resolution_hz / f_shaft
    assert a.ratio == pytest.approx(expected_ratio, abs=tol)
    qp = sg.is_quasi_periodic(S, f_shaft)
    # exact: periodic; rounded: the off-line ω_rs (0.44, 0.42, 0.34 lines off for 6.8, 6.10,
    # 6.11) is flagged; 12.33 Hz is 12/23·23.63 to 0.0013 Hz (0.02 line): periodic at this
    # resolution (leakage 9e-4 < 1e-3)
    assert qp.quasi_periodic == (not exact and fig != "6.9")
    assert (qp.leakage < 1e-12) if exact else (qp.leakage > 0.1 or fig == "6.9")


def test_sideband_finder_backward_sidebands_and_given_dominant():
    """Backward sidebands come out with negative orders; a given dominant frequency is used."""
    f_shaft, spr, n_rev = 20.0, 64, 66
    t = np.arange(n_rev * spr) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    r = (np.exp(1j * phi) + 0.6 * np.exp(1j * 6 / 11 * phi) + 0.2 * np.exp(-1j * 5 / 11 * phi)
         + 0.1 * np.exp(-1j * 1 / 11 * phi))
    S = sg.full_spectrum(r, t[1] - t[0], speed_hz=f_shaft)
    a = sg.sideband_analysis(S)
    assert a.fraction == Fraction(6, 11) and a.grid == 11
    assert a.orders == [-5, -1, 6, 11]
    b = sg.sideband_analysis(S, dominant=-5 / 11 * f_shaft)
    assert b.fraction == Fraction(-5, 11)
    # a grid finer than max_denominator allows: the best grid holds what it can (here Ω/1:
    # the 1 EO line) and the dominant is reported unexplained with its nearest p/q ≤ 8
    c = sg.sideband_analysis(S, max_denominator=8)
    assert c.grid == 1 and c.dominant in c.unexplained
    assert c.fraction == Fraction(4, 7)  # the closest p/q with q ≤ 8 to 0.5455
    peaks = sg.find_peaks(S, threshold_db=-30)
    assert [p.direction for p in peaks] == ["forward", "forward", "backward", "backward"]
    assert peaks[2].fraction == Fraction(-5, 11) and abs(peaks[2].fraction_error) < 1e-13
    np.testing.assert_allclose(peaks[1].amplitude, 0.6, atol=1e-13)


# ------------------------------------------------------------------------------ strobe, envelope

@pytest.mark.parametrize("nu", [1, 2, 11, 32])
def test_strobe_of_nu_periodic_orbit_has_nu_clusters(nu):
    """r = e^{iφ} + 0.4 e^{i(p/ν)φ} + 0.2 e^{-i(1/ν)φ} (p coprime to ν, ν revolutions period),
    sampled at an incommensurate rate with a strobe phase between samples: the strobe points
    (spline-interpolated, error ~1e-7 here) form ν clusters of radius ≪ their spacing."""
    f_shaft, spr, n_rev = 5.0, 61.7, 8 * 32 + 3
    t = np.arange(int(n_rev * spr)) / (spr * f_shaft)
    phi = TWO_PI * f_shaft * t
    p = {1: 1, 2: 1, 11: 6, 32: 15}[nu]
    r = np.exp(1j * phi) + 0.4 * np.exp(1j * p / nu * phi) + 0.2 * np.exp(-1j / nu * phi)
    ts, rs = sg.strobe(t, phi, r, phase0=0.25)
    m = np.arange(rs.size)
    truth_phi = 0.25 + TWO_PI * m
    np.testing.assert_allclose(ts, truth_phi / (TWO_PI * f_shaft), rtol=0, atol=1e-9)
    truth = np.exp(1j * truth_phi) + 0.4 * np.exp(1j * p / nu * truth_phi) \
        + 0.2 * np.exp(-1j / nu * truth_phi)
    assert np.abs(rs - truth).max() < 5 / 384 * (TWO_PI / spr) ** 4 * 1.6 * 10
    assert sg.count_clusters(rs, tol=1e-4) == nu
    assert sg.count_clusters(rs) == nu  # default tolerance: 1e-3 of the orbit size


def test_strobe_of_quasi_periodic_orbit_traces_a_curve():
    """ω/Ω irrational (golden ratio): no two strobe points coincide (every point its own cluster
    at a tolerance well below their spacing on the traced ellipse)."""
    spr = 64
    phi = TWO_PI * np.arange(200 * spr) / spr
    t = phi / TWO_PI
    r = np.exp(1j * phi) + 0.5 * np.exp(1j * (np.sqrt(5) - 1) / 2 * phi)
    _, rs = sg.strobe(t, phi, r)
    assert rs.size == 200
    assert sg.count_clusters(rs, tol=1e-4) == 200
    # and its spectrum is flagged: the golden-ratio line is off every p/q ≤ 32 grid line and
    # leaks (measured 0.083 of the energy off the peak lines)
    qp = sg.is_quasi_periodic(sg.full_spectrum(r, t[1] - t[0], speed_hz=1.0), 1.0)
    assert qp.quasi_periodic and qp.leakage > 0.05


def test_revolution_envelope_closed_form():
    """r = A e^{iφ} + B e^{-iφ} (an elliptic orbit): |r| ∈ [|A| − |B|, |A| + |B|], reached
    four times a revolution; sampled at 4·64 points per revolution (extremes on samples), in a
    run-up whose mean speed per revolution is 2π / Δt with Δt from the inverted φ(t)."""
    w0, acc, spr = TWO_PI * 3.0, TWO_PI * 0.2, 256
    phi = TWO_PI * np.arange(int(20.5 * spr)) / spr
    t = (-w0 + np.sqrt(w0 * w0 + 2 * acc * phi)) / acc
    A, B = 2.0, 0.5  # extremes at φ = 0, π/2, π, 3π/2: on samples
    env = sg.revolution_envelope(t, phi, A * np.exp(1j * phi) + B * np.exp(-1j * phi))
    assert env.r_max.size == 20
    np.testing.assert_allclose(env.r_max, 2.5, rtol=1e-12)
    np.testing.assert_allclose(env.r_min, 1.5, rtol=1e-12)
    tb = (-w0 + np.sqrt(w0 * w0 + 2 * acc * TWO_PI * np.arange(21))) / acc
    np.testing.assert_allclose(env.speed, TWO_PI / np.diff(tb), rtol=1e-12)
    np.testing.assert_allclose(env.t_start, tb[:-1], rtol=1e-12, atol=1e-14)


# ------------------------------------------------------------------------------ waterfalls

def test_waterfall_and_zmod_of_records():
    """Records at three speeds with 1 EO forward (amplitude a_s) and 1/2 EO backward: the order
    map (Z-mod) holds a_s at order +1 and 0.3 at -1/2 for every speed, the frequency map the
    same at ±f_s; records of different lengths are binned onto one axis (max-hold)."""
    speeds_hz = np.array([10.0, 12.0, 15.0])
    amps = np.array([1.0, 2.0, 0.5])
    spr, n_rev = 64, 16
    recs, dts = [], []
    for f, a in zip(speeds_hz, amps):
        t = np.arange(n_rev * spr) / (spr * f)
        phi = TWO_PI * f * t
        recs.append(a * np.exp(1j * phi) + 0.3 * np.exp(-0.5j * phi))
        dts.append(t[1])
    Z = sg.zmod(recs, TWO_PI * speeds_hz, dts)
    assert Z.axis_kind == "order" and Z.amplitude.shape == (3, n_rev * spr)
    j1, jh = np.argmin(np.abs(Z.axis - 1)), np.argmin(np.abs(Z.axis + 0.5))
    np.testing.assert_allclose(Z.amplitude[:, j1], amps, rtol=1e-12)
    np.testing.assert_allclose(Z.amplitude[:, jh], 0.3, rtol=1e-12)
    np.testing.assert_allclose(Z.speed_hz, speeds_hz, rtol=1e-15)
    W = sg.waterfall(recs, TWO_PI * speeds_hz, dts, max_frequency_hz=40.0)
    assert W.axis_kind == "frequency_hz" and W.axis.max() <= 40.0
    peak_f = W.axis[np.argmax(W.amplitude, axis=1)]
    res = np.diff(W.axis)[0]
    assert np.all(np.abs(peak_f - speeds_hz) <= res / 2)
    np.testing.assert_allclose(W.amplitude.max(axis=1), amps, rtol=1e-12)
    # unequal lengths (the 12 Hz record 24 revolutions): same map
    t = np.arange(24 * spr) / (spr * 12.0)
    recs[1] = 2.0 * np.exp(1j * TWO_PI * 12.0 * t) + 0.3 * np.exp(-0.5j * TWO_PI * 12.0 * t)
    Z2 = sg.zmod(recs, TWO_PI * speeds_hz, dts)
    np.testing.assert_allclose(Z2.amplitude[:, np.argmin(np.abs(Z2.axis - 1))], amps, rtol=1e-12)
    assert Z2.db().max() == 0.0


def test_waterfall_from_sweep_history():
    """A synthetic run-up history (uniform in φ, like ``integrate``): 1 EO forward of constant
    amplitude 1.5 and -2 EO of 0.2: the order map holds both exactly (window boundaries on
    samples); with a fixed 4 Hz backward tone instead, the frequency map has it in every
    window within half a window's resolution, and the window speeds are the mean speeds."""
    w0, acc, spr = TWO_PI * 8.0, TWO_PI * 0.5, 64
    phi = TWO_PI * np.arange(int(96.4 * spr)) / spr
    t = (-w0 + np.sqrt(w0 * w0 + 2 * acc * phi)) / acc
    r = 1.5 * np.exp(1j * phi) + 0.2 * np.exp(-2j * phi)
    hist = SimpleNamespace(t=t, phi=phi, q=np.vstack([r.real, r.imag]),
                           outputs={"rotor": [0, 1]})
    Z = sg.waterfall_from_sweep(hist, "rotor", window_rev=16, axis="order")
    assert Z.amplitude.shape[0] == 6
    np.testing.assert_allclose(Z.amplitude[:, np.argmin(np.abs(Z.axis - 1))], 1.5, rtol=1e-12)
    tb = (-w0 + np.sqrt(w0 * w0 + 2 * acc * TWO_PI * 16 * np.arange(7))) / acc
    np.testing.assert_allclose(Z.speed, TWO_PI * 16 / np.diff(tb), rtol=1e-10)
    np.testing.assert_allclose(Z.amplitude[:, np.argmin(np.abs(Z.axis + 2))], 0.2, rtol=1e-12)
    r = 1.5 * np.exp(1j * phi) + 0.2 * np.exp(-1j * TWO_PI * 4.0 * t)
    hist.q = np.vstack([r.real, r.imag])
    W = sg.waterfall_from_sweep(hist, "rotor", window_rev=16, axis="frequency")
    neg = W.axis < 0
    f_peak = W.axis[neg][np.argmax(W.amplitude[:, neg], axis=1)]
    res = (W.speed_hz / 16).max()  # the coarsest line spacing: the common axis
    assert np.all(np.abs(f_peak + 4.0) <= res)


# ------------------------------------------------------------------------------ bad input

def test_bad_input_raises_clear_value_errors():
    t = np.linspace(0, 1, 100)
    phi = TWO_PI * 3 * t
    r = np.exp(1j * phi)
    with pytest.raises(ValueError, match=r"signals\[0\]: expected 100 samples \(as t\), found 99"):
        sg.trim_to_revolutions(t, phi, r[:-1])
    with pytest.raises(ValueError, match="phi: expected 100 samples"):
        sg.strobe(t, phi[:50], r)
    bad = phi.copy()
    bad[40] = bad[38]
    with pytest.raises(ValueError, match=r"strictly monotonic; phi\[39\]"):
        sg.trim_to_revolutions(t, bad, r)
    with pytest.raises(ValueError, match=r"strictly monotonic"):
        sg.revolution_envelope(t, bad, r)
    with pytest.raises(ValueError, match="0.5 revolutions, shorter than one revolution"):
        sg.trim_to_revolutions(t, phi / 6, r)
    with pytest.raises(ValueError, match="shorter than one revolution"):
        sg.revolution_envelope(t, phi / 6, r)
    with pytest.raises(ValueError, match="spans only 3 revolutions, 4 were asked for"):
        sg.trim_to_revolutions(t, phi, r, n_rev=4)
    with pytest.raises(ValueError, match="1 rising edge"):
        sg.trim_by_once_per_rev(t, (np.arange(100) == 50).astype(float), r)
    with pytest.raises(ValueError, match="y and z must have the same shape"):
        sg.whirl(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="dt: expected a positive finite number"):
        sg.full_spectrum(r, 0.0)
    with pytest.raises(ValueError, match=r"r: non-finite value nan at index 3"):
        sg.full_spectrum(np.where(np.arange(100) == 3, np.nan, 1.0), 0.1)
    with pytest.raises(ValueError, match="window: expected one of"):
        sg.full_spectrum(r, 0.1, window="hanning-ish")
    with pytest.raises(ValueError, match="one_sided: expected a real signal"):
        sg.full_spectrum(r, 0.1, one_sided=True)
    with pytest.raises(ValueError, match="speed_hz: the shaft speed"):
        sg.sideband_analysis(sg.full_spectrum(r, 0.1))
    with pytest.raises(ValueError, match="speeds: expected one speed per record"):
        sg.waterfall([r, r], [1.0], 0.1)
    with pytest.raises(ValueError, match="no output 'disc'"):
        sg.whirl_of(SimpleNamespace(outputs={"rotor": [0, 1]}, t=t, q=np.zeros((2, 100))),
                    "disc")
    with pytest.raises(ValueError, match="not a radial"):
        sg.whirl_of(SimpleNamespace(outputs={"rotor": [0]}, t=t, q=np.zeros((2, 100))),
                    "rotor")


# ------------------------------------------------------------------------------ solver output

def _rub_orbit(w, gm=0.5, h=2.0, mu=0.1, kc=20.0, zr=0.05, zs=0.07, gk=2.0):
    """Algebraic full annular rub (tests/test_time.py): rotor and stator phasors (R_r, R_s) on
    the upper branch; 1-D root in the penetration δ."""
    cs = 2 * zs * np.sqrt(gk)
    Hr = 1 / (1 - w * w + 2j * zr * w)
    Hs = 1 / (gk - gm * w * w + 1j * w * cs)

    def g(d):
        return abs((h + d) + (Hr + Hs) * (1 + 1j * mu) * kc * d) - abs(Hr) * w * w
    d = np.linspace(1e-12, 30, 30001)
    v = g(d)
    k = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))[-1]
    dd = brentq(g, d[k], d[k + 1], xtol=1e-15)
    e = Hr * w * w * 1j / ((h + dd) + (Hr + Hs) * (1 + 1j * mu) * kc * dd)
    Rs = Hs * (1 + 1j * mu) * kc * dd * e
    return Rs + (h + dd) * e, Rs


@pytest.fixture(scope="module")
def rub_history():
    """models/jeffcott_4dof.yaml (ring contact included) at Ω = 1.2, started on the full
    annular rub orbit, 12 revolutions by Radau (rtol 1e-4)."""
    w = 1.2
    p = NonlinearProblem(assemble(load_model("models/jeffcott_4dof.yaml")), speed=w)
    Rr, Rs = _rub_orbit(w)
    s, n = p.system, p.n
    x0 = np.zeros(2 * n)
    for node, R in ((1, Rr), (2, Rs)):
        iy, iz = s.index(node, "uy"), s.index(node, "uz")
        x0[[iy, iz]] = R.real, R.imag
        x0[[n + iy, n + iz]] = (1j * w * R).real, (1j * w * R).imag
    return w, Rr, Rs, integrate(p, n_revolutions=12.3, x0=x0, method="Radau")


def test_solver_output_full_spectrum_shows_one_eo_forward(rub_history):
    """Full annular rub: the rotor's full spectrum is one forward 1 EO line R_r (the algebraic
    phasor within 50 rtol, the integrator's error measure in tests/test_time.py); everything
    else below -60 dB (the integration error); the strobe is one cluster at R_r; the
    revolution envelope equals the TimeHistory's own envelope."""
    w, Rr, Rs, th = rub_history
    t, phi, r = sg.record_of(th, "rotor")
    np.testing.assert_array_equal(r, sg.whirl_of(th, "rotor"))
    tt, rr = sg.trim_to_revolutions(t, phi, r)
    assert tt.size == 12 * 64  # integrate samples 64 per revolution, uniform in φ
    S = sg.full_spectrum(rr, tt[1] - tt[0], speed_hz=w / TWO_PI)
    peaks = sg.find_peaks(S, threshold_db=-60)
    assert len(peaks) == 1
    pk = peaks[0]
    # the refined frequency sees the neighbour lines at the integration-error level (~1e-7 of
    # the peak): an offset of that order of a line (0.016 EO per line here)
    assert pk.direction == "forward" and pk.fraction == 1 and abs(pk.fraction_error) < 1e-6
    assert abs(pk.amplitude - Rr) / abs(Rr) < 50 * th.rtol
    ts, rs = sg.strobe(t, phi, r)
    assert sg.count_clusters(rs, tol=50 * th.rtol * abs(Rr)) == 1
    assert abs(rs.mean() - Rr) / abs(Rr) < 50 * th.rtol
    env = sg.revolution_envelope(t, phi, r)
    speed, amp = th.envelope("rotor")
    np.testing.assert_allclose(env.r_max, amp, rtol=1e-15)  # np.abs vs np.hypot: 1 ulp
    np.testing.assert_allclose(env.speed, speed, rtol=1e-12)
    Ss = sg.full_spectrum(sg.trim_to_revolutions(t, phi, sg.whirl_of(th, "stator"))[1],
                          tt[1] - tt[0], speed_hz=w / TWO_PI)
    assert abs(Ss.amplitude_at(w / TWO_PI)[0] - Rs) / abs(Rs) < 50 * th.rtol


def test_periodic_solution_whirl_is_exact():
    """A PeriodicSolution's period grid (end excluded) is already an integer-revolution record:
    ν = 2 with 1 EO forward and 1/2 EO backward lines returns them to machine precision."""
    w, nu, n = 3.0, 2, 96
    T = TWO_PI * nu / w
    t = np.arange(n) * T / n
    r = 0.8 * np.exp(1j * w * t) + 0.1j * np.exp(-0.5j * w * t)
    sol = PeriodicSolution(parameter=w, speed=w, nu=nu, method="test", t=t,
                           q=np.vstack([r.real, r.imag, np.zeros(n)]), outputs={"disc": [0, 1]})
    tt, phi, rr = sg.record_of(sol, "disc")
    np.testing.assert_allclose(phi, w * t, rtol=1e-15)
    S = sg.full_spectrum(rr, t[1], speed_hz=w / TWO_PI)
    np.testing.assert_allclose(S.amplitude_at(np.array([1, -0.5]) * w / TWO_PI), [0.8, 0.1j],
                               atol=MACHINE)
    a = sg.sideband_analysis(S)
    assert a.grid == 2 and a.orders == [-1, 2] and a.fraction == Fraction(-1, 2)


def test_waterfall_of_a_real_run_up():
    """``sweep`` of models/jeffcott_4dof.yaml from Ω = 0.5 to 0.7 at Ω̇ = 0.001 (no contact:
    amplitude < 0.95 < gap 2): the order map's 1 EO line follows the linear steady state
    Ω²/|1 − Ω² + 2iζ_rΩ| at each window's mean speed within 0.5 % (the slow sweep's lag and
    the in-window amplitude growth: measured ≤ 0.16 %); the frequency map peaks within one
    common bin of each window's speed; the envelope's speeds are the history's own."""
    p = NonlinearProblem(assemble(load_model("models/jeffcott_4dof.yaml")), speed=0.5)
    th = sweep(p, 0.5, 0.7, 0.001)
    Z = sg.waterfall_from_sweep(th, "rotor", window_rev=4, axis="order")
    w = Z.speed
    steady = w * w / np.abs(1 - w * w + 2j * 0.05 * w)
    np.testing.assert_allclose(Z.amplitude[:, np.argmin(np.abs(Z.axis - 1))], steady, rtol=5e-3)
    assert np.all(Z.axis[np.argmax(Z.amplitude, axis=1)] == 1.0)
    W = sg.waterfall_from_sweep(th, "rotor", window_rev=4)
    peak = W.axis[np.argmax(W.amplitude, axis=1)]
    assert np.all(np.abs(peak - W.speed_hz) <= W.axis[1] - W.axis[0])
    env = sg.revolution_envelope(*sg.record_of(th, "rotor"))
    np.testing.assert_allclose(env.speed, th.env_speed, rtol=1e-12)


def test_sideband_finder_with_a_hann_window_on_rounded_table_values():
    """The same rounded Table 6.3 records through a Hann window (less leakage, wider main
    lobe): same ratios, grids and sideband orders."""
    for fig, f_shaft, f_rs, ratio, sidebands in TABLE_6_3:
        t, r = table_record(fig, f_shaft, f_rs, ratio, sidebands, exact=False)
        a = sg.sideband_analysis(sg.full_spectrum(r, t[1] - t[0], window="hann"), f_shaft)
        assert (a.fraction, a.grid) == (ratio, GRID[fig]), fig
        assert a.orders == [Fraction(i).limit_denominator(4) for i in sidebands], fig


def _case_d_half_eo_orbit():
    """Seed case D (4.5.1, Fig. 4.21; as tests/test_hbm.py): models/jeffcott_4dof.yaml with a
    massless stator and stator offset 1 e^{iπ/2}, Ω = 2.4; the period-2 (½ EO) HBM orbit
    (16 components of Ω/2), reached from the period-1 orbit plus a ½-EO perturbation."""
    model = load_model("jeffcott_4dof")
    for i, e in enumerate(model.elements):
        if e.name == "stator":
            model.elements[i] = type(e)({**e.params, "mass": 0.0}, name="stator")
    rub = next(e for e in model.elements if e.name == "rub")
    rub.params.update(stator_offset=1.0, stator_offset_phase=np.pi / 2)
    rub.refresh()
    w = 2.4
    prob = NonlinearProblem(assemble(model), speed=w)
    s1 = HarmonicBalance(prob, 8, nu=1, n_time=256).solve(w, tol=1e-10, stability=False)
    h2 = HarmonicBalance(prob, 16, nu=2, n_time=256)
    X2 = np.zeros((prob.n, 17), complex)
    X2[:, 0::2] = s1.harmonics[:, :9]
    rng = np.random.default_rng(3)
    for _ in range(6):
        Xp = X2.copy()
        Xp[:, 1] += rng.uniform(0.5, 3) * (rng.normal(size=prob.n) + 1j * rng.normal(size=prob.n))
        try:
            return w, h2.solve(w, h2.pack(Xp), tol=1e-10, stability=False)
        except ConvergenceError:
            continue
    pytest.fail("no period-2 HBM orbit of case D from 6 perturbed starts")


def test_half_engine_order_orbit_of_case_d():
    """The full spectrum of the HBM orbit's samples equals its own harmonics X_y, X_z turned
    into whirl phasors, forward (X_y + iX_z)/2 at +kΩ/2 and backward (X̄_y + iX̄_z)/2 at −kΩ/2
    (an independent conversion) to round-off; repeated over 16 periods (32 revolutions), the
    sideband finder puts every line within 60 dB on the Ω/2 grid with the ½ EO forward line
    dominant, the record is periodic (no leakage), and the strobe shows 2 clusters."""
    w, sol = _case_d_half_eo_orbit()
    t, phi, r = sg.record_of(sol, "rotor")
    S = sg.full_spectrum(r, t[1] - t[0], speed_hz=w / TWO_PI)
    iy, iz = sol.outputs["rotor"]
    Y, Z = sol.harmonics[iy], sol.harmonics[iz]
    fk = np.arange(17) * (w / 2) / TWO_PI
    fwd = np.r_[Y[0].real + 1j * Z[0].real, (Y[1:] + 1j * Z[1:]) / 2]
    bwd = (np.conj(Y[1:]) + 1j * np.conj(Z[1:])) / 2
    scale = np.abs(r).max()
    assert np.abs(S.amplitude_at(fk) - fwd).max() < 1e-14 * 10 * scale
    assert np.abs(S.amplitude_at(-fk[1:]) - bwd).max() < 1e-14 * 10 * scale
    t16, phi16, r16 = sg.record_of(sol, "rotor", periods=16)
    S16 = sg.full_spectrum(r16, t16[1] - t16[0], speed_hz=w / TWO_PI)
    a = sg.sideband_analysis(S16, db_range=60)
    assert a.grid == 2 and a.fraction == Fraction(1, 2) and not a.unexplained
    assert a.dominant.direction == "forward" and a.dominant.db == pytest.approx(0, abs=1e-12)
    big = np.abs(np.r_[fwd, bwd]) >= np.abs(fwd[1]) * 1e-3  # the harmonics within 60 dB
    assert len(a.peaks) == int(big.sum())
    qp = sg.is_quasi_periodic(S16, db_range=60)
    assert not qp.quasi_periodic and qp.leakage < 1e-6  # the energy of harmonics below -60 dB
    _, rs = sg.strobe(t16, phi16, r16)
    assert rs.size == 32 and sg.count_clusters(rs) == 2
