"""FRF estimation from sampled force and response: H1/H2 with coherence, impact checks.

Estimators (averaged over the impacts k of a record, one input, any number of outputs):

    H1 = Σ_k conj(F_k) Y_k / Σ_k |F_k|²        (noise on the response averages out)
    H2 = Σ_k |Y_k|² / Σ_k conj(Y_k) F_k        (noise on the force averages out)
    γ² = |Σ conj(F) Y|² / (Σ |F|² Σ |Y|²) = H1 / H2   (1 for a single record)

F_k, Y_k are the FFTs (``numpy.fft.rfft``, zero-padded to ``n_fft``) of equal-length segments,
one per impact. The averaging is written here, vectorized over impacts, outputs and lines, in
a dozen lines: pyFRF does the same sums one record at a time through a stateful ``add_data``
loop, which neither vectorizes over outputs nor knows the impact segmentation and windows
below.

Windows (both optional, applied after removing the force offset):

* force window: the force is kept from one pulse width before each detected pulse to one
  pulse width after it and set to zero elsewhere (rectangular), removing the hammer's noise
  and offset between impacts without touching the pulse;
* exponential window w(t) = exp(−t/τ), t from each segment's start, applied to force AND
  response. Since y·w = (h·w) * (f·w) exactly, the windowed FRF is H(ω − i/τ): every pole
  moves by exactly −1/τ (added damping Δζ = 1/(τ ω_n)). The estimate records τ
  (``MeasuredFRF.window_tau``) and the modal extraction adds 1/τ back to Re λ.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from windmill_fe.updating.measured_frf import MeasuredFRF, MeasurementError


# ============================================================================ impact check

@dataclass
class ImpactCheck:
    """Pulses found in a force signal: ``starts``/``ends``/``peak_index`` sample indices
    (ends exclusive), ``peaks`` [signal units, offset removed], ``baseline`` the offset,
    ``hits`` indices (into the pulse arrays) of the impacts kept, ``faults`` messages."""

    starts: np.ndarray
    ends: np.ndarray
    peak_index: np.ndarray
    peaks: np.ndarray
    baseline: float
    hits: np.ndarray
    faults: list

    @property
    def width(self) -> int:
        """Longest pulse [samples]."""
        return int(np.max(self.ends - self.starts)) if self.starts.size else 0


def _runs(mask):
    """(starts, ends) of the runs of True in a boolean array (ends exclusive)."""
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _flat_top(x, starts, ends, peak_abs, n_flat, rel=1e-4):
    """Indices of runs (one per pulse) with ≥ n_flat consecutive samples within ``rel`` of
    the pulse's extreme value: the signature of an ADC clipping the pulse."""
    bad = []
    for k, (a, b) in enumerate(zip(starts, ends)):  # a few pulses, not samples
        seg = np.abs(x[a:b])
        top = seg.max()
        s, e = _runs(seg >= top * (1 - rel))
        if (e - s).max() >= n_flat:
            bad.append(k)
    return bad


def check_overload(signal, *, name: str = "signal", source: str = "", adc_range=None,
                   n_flat: int = 3, on_fault: str = "raise") -> list:
    """Clipping of ``signal``: its extreme held flat for ≥ ``n_flat`` samples, or reaching
    ``adc_range`` (the converter's full scale, signal units). Returns the fault messages;
    ``on_fault`` "raise" (MeasurementError naming ``source`` and the fault), "warn" or
    "ignore"."""
    x = np.asarray(signal, float)
    x = x - np.median(x)
    faults = []
    m = np.abs(x)
    i = int(np.argmax(m))
    s, e = _runs(m >= m[i] * (1 - 1e-4))
    longest = int((e - s).max()) if s.size else 0
    if longest >= n_flat:
        k = int(np.argmax(e - s))
        faults.append(f"overload on {name}: {longest} consecutive samples flat at the extreme "
                      f"{np.asarray(signal)[s[k]]:.6g} (samples {s[k]}…{e[k] - 1}), the signal "
                      "was clipped at the ADC range")
    if adc_range is not None:
        raw = np.abs(np.asarray(signal, float))
        if raw.max() >= 0.999 * float(adc_range):
            faults.append(f"overload on {name}: |value| {raw.max():.6g} reaches the ADC range "
                          f"{float(adc_range):.6g} at sample {int(np.argmax(raw))}")
    _report(faults, source, on_fault)
    return faults


def _report(faults, source, on_fault):
    if not faults or on_fault == "ignore":
        return
    msg = "; ".join(faults)
    if on_fault == "raise":
        raise MeasurementError(source, msg)
    if on_fault == "warn":
        warnings.warn(f"{source}: {msg}" if source else msg, stacklevel=3)
        return
    raise ValueError(f"on_fault must be 'raise', 'warn' or 'ignore'; found {on_fault!r}")


def check_impact(force, dt: float, *, n_hits: int = 1, source: str = "",
                 threshold: float = 0.1, adc_range=None, n_flat: int = 3,
                 on_fault: str = "raise") -> ImpactCheck:
    """Find the hammer pulses of ``force`` (sampled at ``dt`` [s]) and check them.

    A pulse is a run of samples whose offset-free value (offset = median of the signal)
    exceeds ``threshold`` × the largest one, on the side of that largest one. Faults:

    * double hit: more pulses than ``n_hits`` (the ``n_hits`` largest are the impacts; each
      extra one is reported with its time, size and distance from the nearest impact);
    * fewer pulses than ``n_hits``;
    * overload: a pulse's extreme held flat for ≥ ``n_flat`` samples, or reaching
      ``adc_range``.

    ``on_fault``: "raise" (MeasurementError naming ``source`` and every fault), "warn" or
    "ignore". Returns the :class:`ImpactCheck`.
    """
    f = np.asarray(force, float)
    if f.ndim != 1 or f.size < 8:
        raise MeasurementError(source, f"force must be a 1-D record of ≥ 8 samples; found "
                               f"shape {f.shape}")
    if not np.all(np.isfinite(f)):
        raise MeasurementError(source, f"force has {int((~np.isfinite(f)).sum())} NaN/inf "
                               f"samples; first at sample {int(np.flatnonzero(~np.isfinite(f))[0])}")
    base = float(np.median(f))
    x = f - base
    sign = 1.0 if x.max() >= -x.min() else -1.0
    xs = sign * x
    top = xs.max()
    if not top > 0:
        raise MeasurementError(source, "force is constant: no impact found")
    starts, ends = _runs(xs > threshold * top)
    # sub-threshold dips of one or two samples inside a pulse do not split it
    if starts.size > 1:
        keep = np.r_[True, starts[1:] - ends[:-1] > 2]
        starts = starts[keep]
        ends = np.maximum.reduceat(ends, np.flatnonzero(keep))
    peak_index = np.array([a + int(np.argmax(xs[a:b])) for a, b in zip(starts, ends)], int)
    peaks = x[peak_index]
    order = np.argsort(-np.abs(peaks), kind="stable")
    hits = np.sort(order[:n_hits])
    faults = []
    t = lambda i: i * dt  # noqa: E731
    if starts.size < n_hits:
        faults.append(f"expected {n_hits} impacts, found {starts.size} pulse(s) above "
                      f"{threshold:.0%} of the peak")
    for k in np.sort(order[n_hits:]):
        near = hits[np.argmin(np.abs(starts[hits] - starts[k]))]
        faults.append(f"double hit: a second pulse at t = {t(starts[k]):.6g} s "
                      f"({abs(peaks[k]):.4g}, {abs(peaks[k]) / abs(peaks[near]):.0%} of the "
                      f"impact), {1e3 * abs(t(starts[k]) - t(starts[near])):.4g} ms "
                      f"{'after' if starts[k] > starts[near] else 'before'} the impact at "
                      f"t = {t(starts[near]):.6g} s (a record of several deliberate impacts: "
                      "give their number)")
    for k in _flat_top(x, starts[hits], ends[hits], top, n_flat):
        j = hits[k]
        faults.append(f"overload: impact at t = {t(starts[j]):.6g} s is flat-topped at "
                      f"{f[peak_index[j]]:.6g} (clipped at the ADC range)")
    if adc_range is not None and np.abs(f).max() >= 0.999 * float(adc_range):
        faults.append(f"overload: force {np.abs(f).max():.6g} reaches the ADC range "
                      f"{float(adc_range):.6g}")
    _report(faults, source, on_fault)
    return ImpactCheck(starts=starts, ends=ends, peak_index=peak_index, peaks=peaks,
                       baseline=base, hits=hits, faults=faults)


# ============================================================================ estimation

def estimate_frf(force, response, dt: float, *, estimator: str = "H1", hits=None,
                 force_window: bool = False, exponential_tau: float | None = None,
                 response_kind: str = "accelerance", n_fft: int | None = None,
                 pretrigger: float | None = None, input_label=(1, "uz"), output_labels=None,
                 check: bool = True, adc_range=None, source: str = "") -> MeasuredFRF:
    """H1 or H2 FRF estimate (module notes) from a force record and response records.

    ``force`` (n,) [N]; ``response`` (n,) or (n_out, n) in SI units of ``response_kind``
    ("receptance": displacement [m], "mobility": velocity [m/s], "accelerance":
    acceleration [m/s²]); ``dt`` [s].

    ``hits``: None — the whole record is one impact; an int n — the record holds n impacts,
    found by :func:`check_impact`, cut into n equal segments (each starting ``pretrigger`` [s]
    before its impact, default as much as the first impact allows, at most a tenth of the
    spacing) and averaged; or a sequence of impact sample indices. ``force_window``,
    ``exponential_tau`` [s]: the windows of the module notes. ``n_fft``: FFT length (≥ the
    segment; zero-padded), default the segment length. ``check``: run
    :func:`check_impact` (double hits, overload; MeasurementError naming ``source``) and
    check the responses for clipping. The 0 Hz line is dropped (offset, not dynamics).
    """
    if estimator not in ("H1", "H2"):
        raise ValueError(f"estimator must be 'H1' or 'H2'; found {estimator!r}")
    if response_kind not in ("receptance", "mobility", "accelerance"):
        raise ValueError(f"response_kind must be receptance, mobility or accelerance; found "
                         f"{response_kind!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive time step [s]; found {dt!r}")
    f = np.asarray(force, float)
    y = np.atleast_2d(np.asarray(response, float))
    if f.ndim != 1 or y.ndim != 2 or y.shape[1] != f.size:
        raise MeasurementError(source, f"force (n,) and response (n_out, n) must share n "
                               f"samples; found {f.shape} and {np.shape(response)}")
    for name, arr in (("force", f[None]), ("response", y)):
        bad = ~np.isfinite(arr)
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise MeasurementError(source, f"{name} channel {r} has {int(bad[r].sum())} NaN/inf "
                                   f"samples; first at sample {c}")
    n_hits = 1 if hits is None else (len(hits) if np.ndim(hits) else int(hits))
    chk = check_impact(f, dt, n_hits=n_hits, source=source, adc_range=adc_range,
                       on_fault="raise" if check else "ignore")
    if check:
        for j in range(y.shape[0]):
            check_overload(y[j], name=f"response channel {j}", source=source)
    f = f - chk.baseline
    y = y - np.median(y, axis=1, keepdims=True)
    n = f.size
    if hits is None:
        seg_starts = np.array([0])
        length = n
        pulse_starts = chk.starts[chk.hits]
    else:
        pulse_starts = (np.sort(np.asarray(hits, int)) if np.ndim(hits)
                        else chk.starts[chk.hits])
        if pulse_starts.size != n_hits or pulse_starts.size < 1:
            raise MeasurementError(source, f"expected {n_hits} impacts, found "
                                   f"{pulse_starts.size}")
        spacing = int(np.min(np.diff(pulse_starts))) if pulse_starts.size > 1 else n
        pre = (min(int(pulse_starts[0]), spacing // 10) if pretrigger is None
               else int(round(pretrigger / dt)))
        if pre > pulse_starts[0]:
            raise MeasurementError(source, f"pretrigger {pre * dt:.6g} s is longer than the "
                                   f"record before the first impact ({pulse_starts[0] * dt:.6g} s)")
        seg_starts = pulse_starts - pre
        length = min(spacing, n - int(seg_starts[-1]))
    idx = seg_starts[:, None] + np.arange(length)[None, :]           # (n_seg, L)
    F = f[idx]                                                       # (n_seg, L)
    Y = y[:, idx]                                                    # (n_out, n_seg, L)
    if force_window:
        w = max(chk.width, 1)
        lo = pulse_starts - seg_starts - w                              # per segment
        hi = pulse_starts - seg_starts + 2 * w
        k = np.arange(length)[None, :]
        F = np.where((k >= lo[:, None]) & (k < hi[:, None]), F, 0.0)
    tau = 0.0
    if exponential_tau is not None:
        tau = float(exponential_tau)
        if not tau > 0:
            raise ValueError(f"exponential_tau must be > 0 [s]; found {exponential_tau!r}")
        ew = np.exp(-np.arange(length) * dt / tau)
        F, Y = F * ew, Y * ew
    n_fft = length if n_fft is None else int(n_fft)
    if n_fft < length:
        raise ValueError(f"n_fft = {n_fft} is shorter than the segment ({length} samples)")
    Fs = np.fft.rfft(F, n=n_fft, axis=-1)                            # (n_seg, n_f)
    Ys = np.fft.rfft(Y, n=n_fft, axis=-1)                            # (n_out, n_seg, n_f)
    Gff = np.sum(np.abs(Fs) ** 2, axis=0)                            # (n_f,)
    Gfy = np.sum(np.conj(Fs)[None] * Ys, axis=1)                     # (n_out, n_f)
    Gyy = np.sum(np.abs(Ys) ** 2, axis=1)
    keep = slice(1, None)                                            # drop 0 Hz
    with np.errstate(divide="ignore", invalid="ignore"):
        H = Gfy / Gff if estimator == "H1" else Gyy / np.conj(Gfy)
        coh = np.abs(Gfy) ** 2 / (Gff * Gyy)
    freq = np.fft.rfftfreq(n_fft, dt)[keep]
    H, coh = H[:, keep].T, np.clip(coh[:, keep].T, 0.0, 1.0)
    if not np.all(np.isfinite(H)):
        k = int(np.flatnonzero(~np.all(np.isfinite(H), axis=1))[0])
        raise MeasurementError(source, f"force spectrum is zero at {freq[k]:.6g} Hz: no "
                               "excitation there, the FRF is undefined")
    n_out = H.shape[1]
    outputs = ([(1 + j, "uz") for j in range(n_out)] if output_labels is None
               else list(output_labels))
    return MeasuredFRF(frequencies=freq, H=H[:, :, None], kind=response_kind,
                       inputs=[tuple(input_label)], outputs=outputs, method="measured",
                       coherence=coh[:, :, None], source=str(source), estimator=estimator,
                       n_averages=int(seg_starts.size), window_tau=tau)


__all__ = ["ImpactCheck", "check_impact", "check_overload", "estimate_frf"]
