"""Post-processing of whirl signals (seed 5.4, chapter 6): full spectra, integer-revolution
records, the 1/rev strobe, per-revolution envelopes, waterfalls / Z-mod maps and the sideband
finder of Table 6.3.

Conventions
-----------
A radial displacement is the complex whirl r = y + i z (ARCHITECTURE.md). Its full spectrum is
the DFT of the complex record (seed 5.1)

    R(k) = 1/N Σ_n r(n) e^{-i 2π k n / N},    r(n) = Σ_k R(k) e^{i 2π k n / N},

read on a SIGNED frequency axis f_k = k / (N dt), k = -N/2 … N/2 - 1 (R(N/2 + k) = R(-k)):
positive frequencies are forward whirl, negative ones backward whirl (5.2). ``amplitude`` holds
the complex phasors R(k), so a periodic record is rebuilt exactly as
r(t) = Σ_k R(k) e^{i 2π f_k (t - t0)} (``FullSpectrum.synthesize``), t0 the record's first time.
Engine orders are ``order = f / (Ω / 2π)``.

Leakage. A component sits exactly on a DFT line only when the record spans an integer number
of its periods. For a component at a fraction p/q of the engine order that holds after the
record is cut to k revolutions with q dividing k: :func:`trim_to_revolutions` (from the spool
angle φ) and :func:`trim_by_once_per_rev` (from a tacho pulse) do that cut, and then no window
is needed (seed 5.4, chapter 6). A speed that varies within the record makes EO components
periodic in φ, not in t: their lines are sharp in the angle domain (:func:`order_spectrum` of a
record uniform in φ, as ``windmill_fe.solvers.time.integrate`` samples it).

Units: t [s], φ [rad], speeds [rad/s] unless a name ends in ``_hz``; r in the unit of the
displacement (m in SI models).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import NamedTuple, Sequence

import numpy as np

__all__ = ["whirl", "whirl_of", "record_of", "FullSpectrum", "full_spectrum", "order_spectrum",
           "trim_to_revolutions", "trim_by_once_per_rev", "strobe", "count_clusters",
           "RevolutionEnvelope", "revolution_envelope", "Waterfall", "waterfall", "zmod",
           "waterfall_from_sweep", "Peak", "find_peaks", "SidebandAnalysis",
           "sideband_analysis", "QuasiPeriodicity", "is_quasi_periodic"]

TWO_PI = 2.0 * np.pi
_WINDOWS = ("rectangular", "hann", "hamming", "blackman", "flattop")


# ============================================================================ checks

def _vector(x, name: str, *, complex_ok: bool = True, min_len: int = 1) -> np.ndarray:
    """1-D finite array ``x`` or a ValueError naming ``name`` and what was found."""
    a = np.asarray(x)
    if a.dtype.kind not in ("f", "i", "u", "c", "b"):
        raise ValueError(f"{name}: expected a numeric array, found dtype {a.dtype}")
    if a.dtype.kind == "c" and not complex_ok:
        raise ValueError(f"{name}: expected real values, found a complex array")
    if a.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, found shape {a.shape}")
    if a.size < min_len:
        raise ValueError(f"{name}: expected at least {min_len} samples, found {a.size}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name}: non-finite value {a[bad]} at index {bad}")
    return a.astype(complex if a.dtype.kind == "c" else float, copy=False)


def _positive(x, name: str) -> float:
    v = float(x)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name}: expected a positive finite number, found {x!r}")
    return v


def _same_length(ref: np.ndarray, ref_name: str, arrays: Sequence, names: Sequence[str]):
    out = []
    for a, nm in zip(arrays, names):
        v = _vector(a, nm)
        if v.size != ref.size:
            raise ValueError(f"{nm}: expected {ref.size} samples (as {ref_name}), found {v.size}")
        out.append(v)
    return out


def _increasing(x: np.ndarray, name: str) -> None:
    d = np.diff(x)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"{name}: expected strictly increasing values, found {name}[{i}] = "
                         f"{x[i]!r} followed by {name}[{i + 1}] = {x[i + 1]!r}")


def _monotonic_angle(phi: np.ndarray) -> tuple[float, np.ndarray]:
    """(sign s, s·(φ − φ0)) of a strictly monotonic spool angle, else a ValueError."""
    if phi.size < 2:
        raise ValueError(f"phi: expected at least 2 samples, found {phi.size}")
    s = 1.0 if phi[-1] >= phi[0] else -1.0
    u = s * (phi - phi[0])
    d = np.diff(u)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"phi: the spool angle must be strictly monotonic; phi[{i}] = {phi[i]!r},"
                         f" phi[{i + 1}] = {phi[i + 1]!r} (a stopped or reversing spool?)")
    return s, u


def _uniform(x: np.ndarray, rtol: float = 1e-9) -> bool:
    d = np.diff(x)
    return bool(d.size and np.all(np.abs(d - d.mean()) <= rtol * abs(d.mean())))


# ============================================================================ whirl

def whirl(y, z) -> np.ndarray:
    """Complex whirl r = y + i z (seed 5.4) of two perpendicular radial signals [m]."""
    ya = np.asarray(y, dtype=float)
    za = np.asarray(z, dtype=float)
    if ya.shape != za.shape:
        raise ValueError(f"whirl: y and z must have the same shape, found {ya.shape} and "
                         f"{za.shape}")
    return ya + 1j * za


def _output_rows(result, output: str) -> list[int]:
    outs = getattr(result, "outputs", None)
    if not isinstance(outs, dict):
        raise ValueError(f"{type(result).__name__} has no named outputs")
    if output not in outs:
        raise ValueError(f"no output {output!r} in the {type(result).__name__}; "
                         f"have: {', '.join(outs) or 'none'}")
    rows = list(outs[output])
    if len(rows) != 2:
        raise ValueError(f"output {output!r} is not a radial (uy, uz) pair: it has "
                         f"{len(rows)} DOF(s)")
    return rows


def record_of(result, output: str, *, periods: int = 1
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], φ [rad], r) of a radial output of a TimeHistory or a PeriodicSolution.

    A PeriodicSolution runs at constant speed with φ = Ω t; its t spans one period T = 2πν/Ω,
    end point excluded, so its full spectrum is exact as it stands. ``periods`` > 1 repeats
    it (t + jT, φ + jΩT): the lines between its harmonics are then exactly zero, so every
    harmonic is a local maximum for :func:`find_peaks`, and the strobe sees ``periods``·ν
    revolutions.
    """
    rows = _output_rows(result, output)
    t = np.asarray(result.t, dtype=float)
    r = np.asarray(result.q[rows[0]], float) + 1j * np.asarray(result.q[rows[1]], float)
    phi = getattr(result, "phi", None)
    periodic = phi is None
    if periodic:
        phi = float(result.speed) * t
    phi = np.asarray(phi, dtype=float)
    if int(periods) != periods or periods < 1:
        raise ValueError(f"periods: expected a positive integer, found {periods!r}")
    if periods > 1:
        if not periodic:
            raise ValueError("periods: only a PeriodicSolution can be repeated")
        T = float(result.period)
        j = np.arange(int(periods))[:, None]
        t = (t[None, :] + j * T).ravel()
        phi = (phi[None, :] + j * float(result.speed) * T).ravel()
        r = np.tile(r, int(periods))
    return t, phi, r


def whirl_of(result, output: str) -> np.ndarray:
    """Complex whirl r = uy + i uz of a radial output of a TimeHistory or PeriodicSolution."""
    return record_of(result, output)[2]


# ============================================================================ spectra

def _window(window, n: int) -> tuple[str, np.ndarray | None]:
    """(name, weights or None for rectangular)."""
    if window is None or (isinstance(window, str) and window in ("rectangular", "boxcar",
                                                                "none")):
        return "rectangular", None
    if isinstance(window, str):
        if window not in _WINDOWS:
            raise ValueError(f"window: expected one of {', '.join(_WINDOWS)} or an array of "
                             f"{n} weights, found {window!r}")
        from scipy.signal import get_window
        return window, get_window(window, n, fftbins=True)
    w = np.asarray(window, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ValueError(f"window: expected {n} finite weights with a positive sum, found an "
                         f"array of shape {w.shape}")
    return "custom", w


def _dft(x: np.ndarray, w: np.ndarray | None) -> np.ndarray:
    """Seed 5.1 along the last axis, fft-shifted (signed lines), coherent-gain corrected."""
    n = x.shape[-1]
    if w is None:
        X = np.fft.fft(x, axis=-1) / n
    else:
        X = np.fft.fft(x * w, axis=-1) / w.sum()
    return np.fft.fftshift(X, axes=-1)


@dataclass(eq=False)
class FullSpectrum:
    """Full (two-sided) spectrum of a complex whirl record (seed 5.1–5.2).

    ``frequency_hz`` (n,) signed, ascending [Hz] (negative = backward whirl); ``amplitude`` (n,)
    complex phasors R(k) (r(t) = Σ R(k) e^{i2π f_k (t − t0)} for a periodic record, rectangular
    window); ``resolution_hz`` the line spacing 1/(N dt); ``speed_hz`` the shaft speed [Hz]
    (None if unknown) for the engine-order axis; ``order_axis`` the orders when they are
    exact (angle-domain spectrum) else None; ``window`` its name; ``t0`` [s] the time of the
    first sample; ``one_sided``: real input, f ≥ 0, amplitudes X with x(t) = Re Σ X e^{iωt}.
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    resolution_hz: float
    speed_hz: float | None = None
    window: str = "rectangular"
    t0: float = 0.0
    one_sided: bool = False
    order_axis: np.ndarray | None = None

    @property
    def magnitude(self) -> np.ndarray:
        """|R(k)| [unit of r]."""
        return np.abs(self.amplitude)

    @property
    def phase(self) -> np.ndarray:
        """arg R(k) [rad]."""
        return np.angle(self.amplitude)

    @property
    def order(self) -> np.ndarray:
        """Engine order f / (Ω/2π) of each line."""
        if self.order_axis is not None:
            return self.order_axis
        if self.speed_hz is None:
            raise ValueError("this spectrum has no shaft speed: pass speed_hz to full_spectrum")
        return self.frequency_hz / self.speed_hz

    @property
    def order_resolution(self) -> float:
        """Line spacing in engine orders."""
        if self.speed_hz is None:
            raise ValueError("this spectrum has no shaft speed: pass speed_hz to full_spectrum")
        return self.resolution_hz / self.speed_hz

    def db(self, ref: float | None = None, floor_db: float = -300.0) -> np.ndarray:
        """20 log10(|R| / ref) [dB], ref = the largest |R| by default; floored at ``floor_db``."""
        mag = self.magnitude
        ref = float(mag.max()) if ref is None else _positive(ref, "ref")
        if ref == 0.0:
            return np.full(mag.shape, floor_db)
        with np.errstate(divide="ignore"):
            out = 20.0 * np.log10(mag / ref)
        return np.maximum(out, floor_db)

    def _subset(self, keep: np.ndarray) -> "FullSpectrum":
        oa = None if self.order_axis is None else self.order_axis[keep]
        return FullSpectrum(self.frequency_hz[keep], self.amplitude[keep], self.resolution_hz,
                            self.speed_hz, self.window, self.t0, self.one_sided, oa)

    def forward(self) -> "FullSpectrum":
        """The forward-whirl lines (f > 0)."""
        return self._subset(self.frequency_hz > 0)

    def backward(self) -> "FullSpectrum":
        """The backward-whirl lines (f < 0), frequencies kept negative."""
        return self._subset(self.frequency_hz < 0)

    def line(self, frequency_hz) -> np.ndarray:
        """Index of the line nearest each frequency [Hz] (vectorized)."""
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        k = np.rint((f - self.frequency_hz[0]) / self.resolution_hz).astype(np.int64)
        return np.clip(k, 0, self.frequency_hz.size - 1)

    def amplitude_at(self, frequency_hz) -> np.ndarray:
        """Complex amplitude of the line nearest each frequency [Hz]."""
        return self.amplitude[self.line(frequency_hz)]

    def synthesize(self, t) -> np.ndarray:
        """Σ_k R(k) e^{i 2π f_k (t − t0)} at times t [s] (the inverse of 5.1 between samples;
        for one-sided spectra the real part Re Σ X e^{iωt})."""
        tt = np.asarray(t, dtype=float)
        ph = np.exp(2j * np.pi * np.multiply.outer(tt - self.t0, self.frequency_hz))
        out = ph @ self.amplitude
        return out.real if self.one_sided else out


def full_spectrum(r, dt, *, window=None, one_sided: bool = False, speed_hz: float | None = None,
                  t0: float = 0.0) -> FullSpectrum:
    """Full spectrum (seed 5.1–5.2) of a whirl record r sampled every ``dt`` [s].

    ``window``: None (rectangular; exact for an integer-revolution record), a name
    ('hann', 'hamming', 'blackman', 'flattop') or N weights; windowed amplitudes are divided by
    the window sum (coherent gain), so a component on a line keeps its amplitude.
    ``one_sided``: r real (one probe); returns f ≥ 0 with X(0) = R(0), X(f) = 2 R(f)
    (x(t) = Re Σ X e^{iωt}, the package's harmonic convention). ``speed_hz``: shaft speed
    [Hz] for the order axis. ``t0`` [s]: time of the first sample (phase reference).
    """
    dt = _positive(dt, "dt")
    x = _vector(r, "r", min_len=2)
    if one_sided and x.dtype.kind == "c":
        raise ValueError("one_sided: expected a real signal (one probe); a complex whirl has "
                         "independent forward and backward lines: use one_sided=False")
    if speed_hz is not None:
        speed_hz = _positive(speed_hz, "speed_hz")
    n = x.size
    name, w = _window(window, n)
    df = 1.0 / (n * dt)
    if one_sided:
        X = (np.fft.rfft(x if w is None else x * w) / (n if w is None else w.sum()))
        f = np.fft.rfftfreq(n, dt)
        X[1:(n + 1) // 2] *= 2.0  # not the DC line, nor the Nyquist line of an even N
    else:
        X = _dft(x, w)
        f = np.fft.fftshift(np.fft.fftfreq(n, dt))
    return FullSpectrum(f, X, df, speed_hz, name, float(t0), bool(one_sided))


def order_spectrum(t, phi, r, *, window=None) -> FullSpectrum:
    """Full spectrum of a record sampled uniformly in the spool angle φ [rad] (an angle-domain
    or "order" spectrum): lines at orders m / (number of revolutions), exact for EO components
    at any (slowly varying) speed. ``frequency_hz`` = order × the record's mean speed [Hz],
    ``t0`` = t[0]. The record should span an integer number of revolutions
    (:func:`trim_to_revolutions`, end sample excluded).
    """
    tt = _vector(t, "t", complex_ok=False, min_len=2)
    ph, x = _same_length(tt, "t", [phi, r], ["phi", "r"])
    _increasing(tt, "t")
    _, u = _monotonic_angle(ph.real)
    if not _uniform(u, 1e-8):
        raise ValueError("phi: order_spectrum needs samples uniform in the spool angle (use "
                         "trim_to_revolutions(..., uniform='angle') to resample)")
    dphi = (u[-1] - u[0]) / (u.size - 1)
    n = u.size
    name, w = _window(window, n)
    X = _dft(x, w)
    order = np.fft.fftshift(np.fft.fftfreq(n, dphi / TWO_PI))
    mean_speed_hz = (u[-1] - u[0]) / (TWO_PI * (tt[-1] - tt[0]))
    return FullSpectrum(order * mean_speed_hz, X, mean_speed_hz / (n * dphi / TWO_PI),
                        float(mean_speed_hz), name, float(tt[0]), False, order)


# ============================================================================ trimming

def _spline(x, y):
    from scipy.interpolate import CubicSpline
    return CubicSpline(x, y, axis=-1)


def _resample(x_old: np.ndarray, x_new: np.ndarray, signals: list) -> list:
    """Cubic-spline values of every signal at x_new (O(h⁴) for smooth signals)."""
    if not signals:
        return []
    stack = np.vstack(signals)
    return list(_spline(x_old, stack)(x_new))


def _cast(values: list, like: list) -> list:
    return [v if np.iscomplexobj(o) else np.real(v) for v, o in zip(values, like)]


def trim_to_revolutions(t, phi, *signals, n_rev: int | None = None, uniform: str = "auto"):
    """Cut a record to an integer number k of shaft revolutions of the spool angle φ.

    Returns ``(t, *signals)`` covering φ ∈ [φ0, φ0 + 2πk) with the end sample excluded (so the
    record is one period of every component at p/q EO with q | k: those fall exactly on DFT
    lines). k = ``n_rev`` or the largest that fits. Pass φ among ``signals`` to get it trimmed.

    When a sample falls on φ0 + 2πk (to 1e-8 of a step; e.g. ``integrate`` output, uniform in
    φ) the record is sliced, bit for bit. Otherwise the end point is interpolated and the span
    is resampled by cubic splines (O(h⁴)) onto as many points as it held, uniform in time
    (``uniform='time'``) or in angle (``'angle'``, an order-tracking resample for varying speed);
    ``'auto'`` keeps the input's kind (uniform in φ and not in t → 'angle', else 'time').

    Errors: mismatched lengths, non-increasing t, non-monotonic φ, a record shorter than one
    revolution, or n_rev larger than the record.
    """
    tt = _vector(t, "t", complex_ok=False, min_len=2)
    ph = _same_length(tt, "t", [phi], ["phi"])[0].real
    sig = _same_length(tt, "t", signals, [f"signals[{i}]" for i in range(len(signals))])
    _increasing(tt, "t")
    _, u = _monotonic_angle(ph)
    if uniform not in ("auto", "time", "angle"):
        raise ValueError(f"uniform: expected 'auto', 'time' or 'angle', found {uniform!r}")
    step = float(np.median(np.diff(u)))
    k_max = int(math.floor((u[-1] + 1e-8 * step) / TWO_PI))
    if k_max < 1:
        raise ValueError(f"phi: the record spans {u[-1] / TWO_PI:.6g} revolutions, shorter than "
                         f"one revolution; nothing to trim to")
    if n_rev is None:
        k = k_max
    else:
        if int(n_rev) != n_rev or n_rev < 1:
            raise ValueError(f"n_rev: expected a positive integer, found {n_rev!r}")
        k = int(n_rev)
        if k > k_max:
            raise ValueError(f"n_rev: the record spans only {u[-1] / TWO_PI:.6g} revolutions, "
                             f"{k} were asked for")
    u_end = TWO_PI * k
    i_end = int(np.searchsorted(u, u_end - 1e-8 * step))
    if i_end < u.size and abs(u[i_end] - u_end) <= 1e-8 * step:
        return (tt[:i_end], *[x[:i_end] for x in sig])
    n = int(np.searchsorted(u, u_end))  # samples with u < u_end
    if uniform == "auto":
        uniform = "angle" if (_uniform(u, 1e-8) and not _uniform(tt, 1e-8)) else "time"
    t_of_u = _spline(u, tt)
    if uniform == "time":
        t_end = float(t_of_u(u_end))
        t_new = tt[0] + (t_end - tt[0]) * np.arange(n) / n
        vals = _resample(tt, t_new, sig)
    else:
        u_new = u_end * np.arange(n) / n
        t_new = t_of_u(u_new)
        vals = _resample(u, u_new, sig)
    return (t_new, *_cast(vals, sig))


def trim_by_once_per_rev(t, pulse, *signals, threshold: float | None = None,
                         n_rev: int | None = None, interpolate: bool | None = None):
    """Cut a record to an integer number of revolutions marked by a 1/rev (tacho) pulse.

    A revolution starts at each rising crossing of ``threshold`` (default: mid-range of the
    pulse). ``interpolate``: place the crossing between samples by linear interpolation
    (default: yes unless the pulse has only two levels, a digital tacho, whose edge is its first
    high sample). The record runs from the first edge to the edge k = ``n_rev`` (default: the
    last) later, end excluded; it is sliced when both edges are samples, else resampled
    uniformly in time by cubic splines over [first edge, k-th edge). Returns ``(t, *signals)``.
    """
    tt = _vector(t, "t", complex_ok=False, min_len=2)
    p = _same_length(tt, "t", [pulse], ["pulse"])[0]
    if np.iscomplexobj(p):
        raise ValueError("pulse: expected a real tacho signal, found complex values")
    sig = _same_length(tt, "t", signals, [f"signals[{i}]" for i in range(len(signals))])
    _increasing(tt, "t")
    lo, hi = float(p.min()), float(p.max())
    if hi == lo:
        raise ValueError("pulse: the tacho signal is constant; no 1/rev edges found")
    thr = 0.5 * (lo + hi) if threshold is None else float(threshold)
    if interpolate is None:
        interpolate = np.unique(p).size > 2
    below = p < thr
    edge = np.flatnonzero(below[:-1] & ~below[1:]) + 1  # first sample at/above threshold
    if edge.size < 2:
        raise ValueError(f"pulse: found {edge.size} rising edge(s) through {thr:g}; at least 2 "
                         f"(one full revolution) are needed")
    if interpolate:
        a, b = p[edge - 1], p[edge]
        t_edge = tt[edge - 1] + (thr - a) / (b - a) * (tt[edge] - tt[edge - 1])
    else:
        t_edge = tt[edge]
    k_max = edge.size - 1
    k = k_max if n_rev is None else int(n_rev)
    if n_rev is not None and (int(n_rev) != n_rev or not 1 <= k <= k_max):
        raise ValueError(f"n_rev: expected an integer in 1..{k_max} (revolutions between "
                         f"edges), found {n_rev!r}")
    t_a, t_b = float(t_edge[0]), float(t_edge[k])
    i0 = int(np.searchsorted(tt, t_a))
    i1 = int(np.searchsorted(tt, t_b))
    on = (not interpolate) or (tt[min(i0, tt.size - 1)] == t_a and tt[min(i1, tt.size - 1)] == t_b)
    if on:
        return (tt[i0:i1], *[x[i0:i1] for x in sig])
    n = i1 - i0
    t_new = t_a + (t_b - t_a) * np.arange(n) / n
    return (t_new, *_cast(_resample(tt, t_new, sig), sig))


# ============================================================================ strobe

def strobe(t, phi, r, *, phase0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """1/rev strobe (seed 6.3.3): (times [s], r) where φ ≡ ``phase0`` (mod 2π) [rad].

    Crossings are located and r evaluated there by cubic splines in φ (exact at samples that
    lie on a crossing, O(h⁴) between), all crossings at once. A ν-periodic orbit (components at
    multiples of Ω/ν) shows ν distinct points (:func:`count_clusters`).
    """
    tt = _vector(t, "t", complex_ok=False, min_len=2)
    ph, x = _same_length(tt, "t", [phi, r], ["phi", "r"])
    ph = ph.real
    _increasing(tt, "t")
    s, u = _monotonic_angle(ph)
    a = s * (ph[0] - float(phase0))  # u of the crossings: 2πm − a, m integer
    m = np.arange(math.ceil(a / TWO_PI - 1e-12), math.floor((u[-1] + a) / TWO_PI + 1e-12) + 1)
    uc = TWO_PI * m - a
    uc = uc[(uc >= -1e-12 * TWO_PI) & (uc <= u[-1] * (1 + 1e-14))]
    uc = np.clip(uc, 0.0, u[-1])
    if uc.size == 0:
        return np.zeros(0), np.zeros(0, dtype=x.dtype)
    vals = _spline(u, np.vstack([tt.astype(x.dtype), x]))(uc)
    return vals[0].real, (vals[1] if np.iscomplexobj(x) else vals[1].real)


def count_clusters(points, tol: float | None = None) -> int:
    """Number of distinct clusters in a set of points (complex, or (n, 2) real).

    Two points belong to one cluster when a chain of points closer than ``tol`` joins them
    (single linkage; a k-d tree, no n² loop). Default ``tol``: 1e-3 × the largest |point|
    (the orbit's size about the origin, i.e. the bearing centre).
    """
    p = np.asarray(points)
    if p.ndim == 1:
        p = _vector(p, "points", min_len=0)
        xy = np.column_stack([p.real, p.imag]) if np.iscomplexobj(p) else p[:, None]
    elif p.ndim == 2:
        xy = np.asarray(p, dtype=float)
    else:
        raise ValueError(f"points: expected complex (n,) or real (n, d), found shape {p.shape}")
    if xy.shape[0] == 0:
        return 0
    if tol is None:
        scale = float(np.max(np.linalg.norm(xy, axis=1)))
        tol = 1e-3 * scale if scale > 0 else 1e-300
    tol = _positive(tol, "tol")
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pairs = cKDTree(xy).query_pairs(tol, output_type="ndarray")
    n = xy.shape[0]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return int(connected_components(g, directed=False)[0])


# ============================================================================ envelope

@dataclass(eq=False)
class RevolutionEnvelope:
    """Per complete revolution j: ``t_start`` [s] (φ = φ0 + 2πj), ``t_end`` [s], mean
    ``speed`` 2π/(t_end − t_start) [rad/s], ``r_max`` / ``r_min`` the largest / smallest |r|
    of the samples in [t_start, t_end)."""

    t_start: np.ndarray
    t_end: np.ndarray
    speed: np.ndarray
    r_max: np.ndarray
    r_min: np.ndarray

    @property
    def speed_hz(self) -> np.ndarray:
        return self.speed / TWO_PI


def revolution_envelope(t, phi, r) -> RevolutionEnvelope:
    """Max |r|, min |r| and mean speed of each complete revolution of φ (vectorized with
    ``reduceat``; the same revolutions as ``TimeHistory.envelope``)."""
    tt = _vector(t, "t", complex_ok=False, min_len=2)
    ph, x = _same_length(tt, "t", [phi, r], ["phi", "r"])
    _increasing(tt, "t")
    s, u = _monotonic_angle(ph.real)
    rev = np.floor(u / TWO_PI + 1e-9).astype(np.int64)
    n_full = int(rev[-1])
    if n_full < 1:
        raise ValueError(f"phi: the record spans {u[-1] / TWO_PI:.6g} revolutions, shorter than "
                         f"one revolution")
    keep = rev < n_full
    counts = np.bincount(rev[keep], minlength=n_full)
    if np.any(counts == 0):
        j = int(np.flatnonzero(counts == 0)[0])
        raise ValueError(f"phi: revolution {j} holds no sample (sampling coarser than once per "
                         f"revolution)")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    a = np.abs(x[keep])
    tb = np.interp(TWO_PI * np.arange(n_full + 1), u, tt)
    return RevolutionEnvelope(tb[:-1], tb[1:], s * TWO_PI / np.diff(tb),
                              np.maximum.reduceat(a, starts), np.minimum.reduceat(a, starts))


# ============================================================================ waterfall

@dataclass(eq=False)
class Waterfall:
    """Full-spectrum magnitudes over speed: ``amplitude`` (n_speeds, n_axis) |R| of each
    record on the common ``axis`` (``axis_kind`` 'frequency_hz' [Hz] or 'order' [EO]),
    ``speed`` (n_speeds,) [rad/s]. Lines of a record are put on the nearest axis bin; a bin
    holding several lines keeps the largest."""

    speed: np.ndarray
    axis: np.ndarray
    amplitude: np.ndarray
    axis_kind: str = "frequency_hz"
    window: str = "rectangular"

    @property
    def speed_hz(self) -> np.ndarray:
        return self.speed / TWO_PI

    def db(self, ref: float | None = None, floor_db: float = -300.0) -> np.ndarray:
        """20 log10(amplitude / ref) [dB], ref = the overall maximum by default."""
        ref = float(self.amplitude.max()) if ref is None else _positive(ref, "ref")
        if ref == 0.0:
            return np.full(self.amplitude.shape, floor_db)
        with np.errstate(divide="ignore"):
            return np.maximum(20.0 * np.log10(self.amplitude / ref), floor_db)


def _bin_spectra(axes: list, mags: list, speeds: np.ndarray, bins, max_abs, kind, window_name):
    """Put each record's lines onto a common axis (max-hold per bin, vectorized)."""
    a0 = axes[0]
    same = all(a.shape == a0.shape and
               np.allclose(a, a0, rtol=0, atol=1e-12 * np.abs(a0).max()) for a in axes)
    if bins is None and same:
        keep = np.ones(a0.size, bool) if max_abs is None else np.abs(a0) <= float(max_abs)
        return Waterfall(speeds, a0[keep], np.vstack(mags)[:, keep], kind, window_name)
    if bins is None:
        res = max(float(np.median(np.diff(a))) for a in axes)
        top = max(float(np.max(np.abs(a))) for a in axes)
        if max_abs is not None:
            top = min(top, float(max_abs))
        m = int(math.floor(top / res + 1e-9))
        bins = res * np.arange(-m, m + 1)
    else:
        bins = _vector(bins, "bins", complex_ok=False, min_len=2)
        _increasing(bins, "bins")
    if (all(a.shape == bins.shape for a in axes) and
            all(np.allclose(a, bins, rtol=0, atol=1e-12 * np.abs(bins).max()) for a in axes)):
        return Waterfall(speeds, bins, np.vstack(mags), kind, window_name)
    lens = np.array([a.size for a in axes])
    row = np.repeat(np.arange(len(axes)), lens)
    f = np.concatenate(axes)
    v = np.concatenate(mags)
    edges = np.concatenate([[bins[0] - 0.5 * (bins[1] - bins[0])], 0.5 * (bins[1:] + bins[:-1]),
                            [bins[-1] + 0.5 * (bins[-1] - bins[-2])]])
    col = np.searchsorted(edges, f) - 1
    ok = (col >= 0) & (col < bins.size)
    out = np.zeros((len(axes), bins.size))
    np.maximum.at(out, (row[ok], col[ok]), v[ok])
    return Waterfall(speeds, bins, out, kind, window_name)


def waterfall(records, speeds, dt, *, axis: str = "frequency", window=None, bins=None,
              max_frequency_hz: float | None = None, max_order: float | None = None) -> Waterfall:
    """Waterfall (speed × frequency or × order) of full-spectrum magnitudes |R|.

    ``records``: a sequence of complex whirl records (or a 2-D array, one record per row;
    equal-length rows are transformed in one FFT call); ``speeds`` [rad/s] of each record;
    ``dt`` [s] a scalar or one per record. ``axis``: 'frequency' (Hz) or 'order' (f/(Ω/2π)).
    ``bins``: the common axis (default: the coarsest line spacing of the records, up to
    ``max_frequency_hz`` / ``max_order``). Each record should hold an integer number of
    revolutions (:func:`trim_to_revolutions`) unless a ``window`` is used.
    """
    if axis not in ("frequency", "order"):
        raise ValueError(f"axis: expected 'frequency' or 'order', found {axis!r}")
    sp = np.atleast_1d(np.asarray(speeds, dtype=float))
    if isinstance(records, np.ndarray) and records.ndim == 2:
        recs = list(records)
    elif isinstance(records, np.ndarray) and records.ndim == 1 and records.dtype != object:
        recs = [records]
    else:
        recs = list(records)
    if sp.ndim != 1 or sp.size != len(recs):
        raise ValueError(f"speeds: expected one speed per record ({len(recs)}), found "
                         f"{sp.size}")
    if np.any(~np.isfinite(sp)) or np.any(sp <= 0):
        raise ValueError("speeds: expected positive finite speeds [rad/s]")
    dts = np.broadcast_to(np.asarray(dt, dtype=float), (len(recs),)) if np.ndim(dt) == 0 \
        else np.asarray(dt, dtype=float)
    if dts.shape != (len(recs),):
        raise ValueError(f"dt: expected a scalar or one per record ({len(recs)}), found shape "
                         f"{dts.shape}")
    for i, d in enumerate(dts):
        _positive(d, f"dt[{i}]")
    recs = [_vector(x, f"records[{i}]", min_len=2) for i, x in enumerate(recs)]
    lengths = {x.size for x in recs}
    wname = _window(window, min(lengths))[0]
    axes, mags = [], []
    if len(lengths) == 1:  # one FFT call for all rows
        n = recs[0].size
        X = np.abs(_dft(np.vstack(recs), _window(window, n)[1]))
        for i in range(len(recs)):
            f = np.fft.fftshift(np.fft.fftfreq(n, dts[i]))
            axes.append(f if axis == "frequency" else f / (sp[i] / TWO_PI))
            mags.append(X[i])
    else:
        for i, x in enumerate(recs):
            S = full_spectrum(x, dts[i], window=window)
            axes.append(S.frequency_hz if axis == "frequency" else
                        S.frequency_hz / (sp[i] / TWO_PI))
            mags.append(S.magnitude)
    kind = "frequency_hz" if axis == "frequency" else "order"
    lim = max_frequency_hz if axis == "frequency" else max_order
    return _bin_spectra(axes, mags, sp, bins, lim, kind, wname)


def zmod(records, speeds, dt, **kw) -> Waterfall:
    """Z-mod map (seed 4.5, 5.4): the :func:`waterfall` on the engine-order axis (EO lines are
    vertical), magnitudes |R|; use ``.db()`` for the colour scale."""
    kw.setdefault("axis", "order")
    return waterfall(records, speeds, dt, **kw)


def waterfall_from_sweep(history, output: str, *, window_rev: int = 8, hop_rev: int | None = None,
                         axis: str = "frequency", window=None, bins=None,
                         max_frequency_hz: float | None = None,
                         max_order: float | None = None) -> Waterfall:
    """Waterfall of a run-up / run-down TimeHistory cut into windows of ``window_rev``
    revolutions every ``hop_rev`` (default ``window_rev``) revolutions of φ.

    Each window is resampled (cubic splines of the whole record) onto as many points as it
    holds, uniform in time for ``axis='frequency'`` or in φ for ``axis='order'``, so each
    spans exactly ``window_rev`` revolutions; speed = the window's mean speed [rad/s].
    """
    t, phi, r = record_of(history, output)
    _vector(t, "history.t", complex_ok=False, min_len=2)
    _increasing(t, "history.t")
    _, u = _monotonic_angle(phi)
    window_rev = int(window_rev)
    hop = window_rev if hop_rev is None else int(hop_rev)
    if window_rev < 1 or hop < 1:
        raise ValueError(f"window_rev, hop_rev: expected positive integers, found {window_rev}, "
                         f"{hop}")
    total = u[-1] / TWO_PI
    n_win = int(math.floor((total - window_rev) / hop + 1e-9)) + 1
    if total < window_rev or n_win < 1:
        raise ValueError(f"history: the record spans {total:.6g} revolutions, shorter than "
                         f"window_rev = {window_rev}")
    spr = (u.size - 1) / total  # samples per revolution
    n = max(int(round(spr * window_rev)), 2)
    u0 = TWO_PI * hop * np.arange(n_win)
    span = TWO_PI * window_rev
    t_of_u = _spline(u, t)
    t_a, t_b = t_of_u(u0), t_of_u(u0 + span)
    frac = np.arange(n) / n
    if axis == "order":
        grid_u = u0[:, None] + span * frac[None, :]
        R = _spline(u, r)(grid_u)
    elif axis == "frequency":
        grid_t = t_a[:, None] + (t_b - t_a)[:, None] * frac[None, :]
        R = _spline(t, r)(grid_t)
    else:
        raise ValueError(f"axis: expected 'frequency' or 'order', found {axis!r}")
    speeds = span / (t_b - t_a)
    if axis == "order":
        name, w = _window(window, n)
        X = np.abs(_dft(R, w))
        order = np.fft.fftshift(np.fft.fftfreq(n, window_rev / n))
        lim = max_order
        return _bin_spectra([order] * n_win, list(X), speeds, bins, lim, "order", name)
    dts = (t_b - t_a) / n
    return waterfall(R, speeds, dts, axis="frequency", window=window, bins=bins,
                     max_frequency_hz=max_frequency_hz)


# ============================================================================ peaks

@dataclass(frozen=True)
class Peak:
    """One spectral peak: ``frequency_hz`` (refined between lines) [Hz], ``line_hz`` of its
    line, complex ``amplitude`` R of that line, ``magnitude`` |R|, ``phase`` [rad], ``db``
    re the largest peak, ``direction`` 'forward' | 'backward' | 'static' (f = 0) | 'none'
    (one-sided spectrum of a real signal), ``order`` f/
    (Ω/2π) (None without a speed), ``fraction`` its nearest p/q with q ≤ max_denominator
    (``fractions.Fraction``) and ``fraction_error`` = order − p/q [EO]."""

    frequency_hz: float
    line_hz: float
    amplitude: complex
    magnitude: float
    phase: float
    db: float
    direction: str
    order: float | None = None
    fraction: Fraction | None = None
    fraction_error: float | None = None


class _Kernel:
    """|W(ν)| / |W(0)| of a window's transform against the offset ν in lines (symmetric),
    tabulated on ``n_kernel`` samples of the window zero-padded ``oversample`` times (the
    kernel's shape in lines does not depend on N for N ≫ ν) and continued beyond n_kernel/2
    lines by the 1/ν decay of the rectangular window's sidelobes (an upper bound for tapered
    windows)."""

    def __init__(self, w: np.ndarray | None, n: int, oversample: int = 64, n_kernel: int = 2048):
        m = min(n, n_kernel)
        if w is None:
            ww = np.ones(m)
        elif m == n:
            ww = np.asarray(w, float)
        else:
            ww = np.interp(np.linspace(0.0, n - 1.0, m, endpoint=False), np.arange(n), w)
        W = np.abs(np.fft.fft(ww, m * oversample))
        half = m * oversample // 2
        self.nu = np.arange(half + 1) / oversample
        self.W = W[:half + 1] / W[0]
        # running maximum from the far end: an envelope that never underestimates
        self.env = np.maximum.accumulate(self.W[::-1])[::-1]
        self.top = self.nu[-1]
        # single tone δ lines off its peak line: neighbour ratios K(1 − δ)/K(δ), K(1 + δ)/K(δ)
        self.delta = np.linspace(0.0, 0.5, 257)
        k0 = self(self.delta)
        self.alpha = np.maximum.accumulate(self(1.0 - self.delta) / k0)  # kept increasing
        self.beta = self(1.0 + self.delta) / k0

    def __call__(self, nu: np.ndarray) -> np.ndarray:
        a = np.abs(nu)
        inside = np.interp(np.minimum(a, self.top), self.nu, self.W)
        far = self.env[-1] * self.top / np.maximum(a, self.top)
        return np.where(a <= self.top, inside, far)


def _offsets(mag: np.ndarray, k: np.ndarray, kern: "_Kernel",
             consistency: float = 0.05) -> np.ndarray:
    """Offsets δ [lines] of the tones behind peaks k from |R| at k−1, k, k+1 and the window's
    kernel K: the larger neighbour's ratio α = K(1 − |δ|)/K(|δ|) is inverted for |δ| ≤ 1/2
    (rectangular: α/(1 + α); Hann: (2α − 1)/(1 + α)), then the other neighbour must match a
    single tone, |β − K(1 + |δ|)/K(|δ|)| ≤ ``consistency`` + 0.2 of it; otherwise (neighbours
    that are components of their own, as in a periodic record) and for a peak alone on its
    line (neighbours below 1e-9 of it) δ = 0."""
    n = mag.size
    a, b, c = mag[np.clip(k - 1, 0, n - 1)], mag[k], mag[np.clip(k + 1, 0, n - 1)]
    right = c >= a
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.where(right, c, a) / b
        beta = np.where(right, a, c) / b
    d = np.interp(alpha, kern.alpha, kern.delta)
    pred = np.interp(d, kern.delta, kern.beta)
    ok = (np.abs(beta - pred) <= consistency + 0.2 * pred) & (a + c > 1e-9 * b)
    return np.where(ok, np.where(right, d, -d), 0.0)


def _spectrum_kernel(spec: FullSpectrum) -> _Kernel:
    """The kernel of the spectrum's window (a custom window is taken as rectangular)."""
    n = spec.amplitude.size
    if spec.one_sided:
        n = max(2 * (n - 1), 2)
    w = None if spec.window in ("rectangular", "custom") else _window(spec.window, n)[1]
    return _Kernel(w, n)


def _peak_indices(spec: FullSpectrum, floor: float, reject_leakage: bool,
                  kern: "_Kernel | None" = None, offset_margin: float = 0.05,
                  level_margin: float = 1.5) -> np.ndarray:
    """Lines that are local maxima above ``floor`` and not explained by the leakage of a
    stronger peak: a tone δ lines off its peak line a (δ refined from the neighbours) with
    peak |R_a| puts |R_a| |W(b − a − δ)| / |W(δ)| on line b (W the window's kernel, δ
    widened by ± ``offset_margin`` lines, the level by ``level_margin``)."""
    mag = spec.magnitude
    n = mag.size
    if n < 3:
        return np.flatnonzero(mag >= floor)
    left = np.concatenate([[-np.inf], mag[:-1]])
    right = np.concatenate([mag[1:], [-np.inf]])
    cand = np.flatnonzero((mag >= left) & (mag > right) & (mag >= floor) & (mag > 0))
    if not reject_leakage or cand.size < 2 or spec.one_sided:
        return cand
    kern = _spectrum_kernel(spec) if kern is None else kern
    m = mag[cand]
    top = cand[np.argsort(-m, kind="stable")[:256]]  # the strongest leak the most
    delta = _offsets(mag, top, kern)
    d = (cand[None, :] - top[:, None]).astype(float)
    d = (d + n / 2) % n - n / 2  # circular distance of lines
    # a refined offset may err by ± offset_margin; a peak taken as on its line (δ = 0) does not
    margin = np.where(delta != 0.0, offset_margin, 0.0)
    shifts = np.linspace(-1.0, 1.0, 5)
    nu = d[:, :, None] - (delta[:, None, None] + margin[:, None, None] * shifts[None, None, :])
    ratio = kern(nu).max(axis=2) / np.maximum(kern(np.abs(delta) + margin), 1e-300)[:, None]
    bound = mag[top][:, None] * ratio * level_margin
    stronger = mag[top][:, None] > m[None, :]
    leaked = np.any(stronger & (bound >= m[None, :]), axis=0)
    return cand[~leaked]


def find_peaks(spectrum: FullSpectrum, *, speed_hz: float | None = None,
               threshold_db: float = -40.0, max_denominator: int = 32,
               reject_leakage: bool = True) -> list[Peak]:
    """Peaks of a full spectrum, largest first: lines that are local maxima of |R| within
    ``threshold_db`` (≤ 0) of the largest, excluding lines that leakage (the window's kernel,
    1.5 margin) of a stronger peak can explain. Each gets its direction, its frequency refined
    between lines when its neighbours are those of a single tone (the window's kernel; a peak
    whose neighbours are components of their own stays on its line), and with
    a speed [Hz] (argument or the spectrum's) its engine order and nearest fraction p/q
    (``Fraction.limit_denominator(max_denominator)``).
    """
    if not isinstance(spectrum, FullSpectrum):
        raise ValueError(f"spectrum: expected a FullSpectrum, found {type(spectrum).__name__}")
    if threshold_db > 0:
        raise ValueError(f"threshold_db: expected a level ≤ 0 dB re the largest peak, found "
                         f"{threshold_db}")
    if int(max_denominator) != max_denominator or max_denominator < 1:
        raise ValueError(f"max_denominator: expected a positive integer, found "
                         f"{max_denominator!r}")
    sp = spectrum.speed_hz if speed_hz is None else _positive(speed_hz, "speed_hz")
    mag = spectrum.magnitude
    top = float(mag.max())
    if top == 0.0:
        return []
    kern = _spectrum_kernel(spectrum)
    idx = _peak_indices(spectrum, top * 10 ** (threshold_db / 20), reject_leakage, kern)
    idx = idx[np.argsort(-mag[idx], kind="stable")]
    delta = _offsets(mag, idx, kern)
    f_line = spectrum.frequency_hz[idx]
    f = f_line + delta * spectrum.resolution_hz
    peaks = []
    for i, k in enumerate(idx):  # a short list of peaks, not the lines
        fi = float(f[i])
        order = frac = err = None
        if sp is not None:
            order = fi / sp
            frac = Fraction(order).limit_denominator(int(max_denominator))
            err = order - float(frac)
        direction = "forward" if f_line[i] > 0 else ("backward" if f_line[i] < 0 else "static")
        if spectrum.one_sided and f_line[i] > 0:
            direction = "none"
        a = complex(spectrum.amplitude[k])
        peaks.append(Peak(fi, float(f_line[i]), a, abs(a), float(np.angle(a)),
                          float(20 * np.log10(abs(a) / top)), direction, order, frac, err))
    return peaks


# ============================================================================ sidebands

@dataclass(eq=False)
class SidebandAnalysis:
    """Sideband analysis (seed 6.3.3, Table 6.3).

    ``dominant``: the strongest non-synchronous peak (None if every strong peak is an integer
    EO); ``ratio`` its f/(Ω/2π); ``grid`` q, the smallest denominator ≤ max_denominator whose
    lines i·Ω/q hold every peak within ``tolerance_hz``; ``fraction`` the ratio on that grid,
    p/q reduced (e.g. 6/11); ``sidebands`` (i, Peak) of every peak with i its order in units of
    Ω/``fraction.denominator`` (Fraction; negative = backward), as Table 6.3 lists them
    (e.g. 0.5, 1, 1.5 for the 1/2 case whose grid is Ω/4); ``grid_orders`` the integers
    i·(grid) of the same peaks on the grid Ω/q; ``unexplained`` peaks off every grid tried.
    """

    speed_hz: float
    peaks: list
    dominant: Peak | None
    ratio: float | None
    fraction: Fraction | None
    grid: int
    sidebands: list
    grid_orders: list
    unexplained: list
    tolerance_hz: float

    @property
    def orders(self) -> list:
        """Sideband orders i (units of Ω / fraction.denominator), ascending, 0 omitted."""
        return sorted(i for i, _ in self.sidebands if i != 0)


def sideband_analysis(spectrum: FullSpectrum, speed_hz: float | None = None, *,
                      dominant: float | None = None, max_denominator: int = 32,
                      db_range: float = 40.0, tolerance_hz: float | None = None
                      ) -> SidebandAnalysis:
    """Dominant non-synchronous frequency ratio ω_rs/Ω as a small rational p/q and the
    sidebands i·Ω/q present (seed Table 6.3).

    Peaks (:func:`find_peaks`) within ``db_range`` dB of the largest are placed on grids Ω/q,
    q = 1 … ``max_denominator``; the smallest q whose grid holds all of them within
    ``tolerance_hz`` (default: half a line spacing — the resolution: a component lies within
    half a line of its nearest line) is chosen; if none holds all, the one holding most with
    the dominant; if none holds the dominant (``max_denominator`` too small), the one holding
    most, the dominant then in ``unexplained`` and ``fraction`` its nearest p/q.
    ``dominant``: its frequency [Hz] if known (the nearest peak within a line is taken), else
    the strongest peak that is not an integer EO. Speed [Hz]: argument or the spectrum's.
    """
    sp = spectrum.speed_hz if speed_hz is None else _positive(speed_hz, "speed_hz")
    if sp is None:
        raise ValueError("speed_hz: the shaft speed [Hz] is needed for the sideband analysis")
    if db_range <= 0:
        raise ValueError(f"db_range: expected a positive range in dB, found {db_range}")
    tol = 0.5 * spectrum.resolution_hz if tolerance_hz is None else _positive(tolerance_hz,
                                                                         "tolerance_hz")
    peaks = find_peaks(spectrum, speed_hz=sp, threshold_db=-float(db_range),
                       max_denominator=max_denominator)
    if not peaks:
        return SidebandAnalysis(sp, [], None, None, None, 1, [], [], [], tol)
    o = np.array([p.order for p in peaks])
    tol_o = tol / sp
    qs = np.arange(1, int(max_denominator) + 1)
    resid = np.abs(o[None, :] * qs[:, None] - np.rint(o[None, :] * qs[:, None])) / qs[:, None]
    fits = resid <= tol_o  # (q, peak)
    if dominant is None:
        off_int = np.flatnonzero(np.abs(o - np.rint(o)) > tol_o)
        di = int(off_int[0]) if off_int.size else None  # peaks are sorted, largest first
    else:
        fd = float(dominant)
        f = np.array([p.frequency_hz for p in peaks])
        di = int(np.argmin(np.abs(f - fd)))
        near = max(tol, spectrum.resolution_hz)
        if abs(f[di] - fd) > near:
            raise ValueError(f"dominant: no peak within {near:g} Hz of {fd:g} Hz (nearest "
                             f"{f[di]:g} Hz)")
    n_fit = fits.sum(axis=1)
    if di is not None and fits[:, di].any():
        n_fit = np.where(fits[:, di], n_fit, -1)  # the grid must hold the dominant
    best = int(np.argmax(n_fit))  # first (smallest q) of the largest count
    q = int(qs[best])
    dom = None if di is None else peaks[di]
    ratio = frac = None
    if dom is not None:
        ratio = dom.order
        frac = (Fraction(int(np.rint(ratio * q)), q) if fits[best, di] else
                Fraction(ratio).limit_denominator(int(max_denominator)))
    den = frac.denominator if frac is not None else q
    grid_orders, sidebands, unexplained = [], [], []
    for p, ok in zip(peaks, fits[best]):
        if ok:
            i = int(np.rint(p.order * q))
            grid_orders.append(i)
            sidebands.append((Fraction(i * den, q), p))
        else:
            unexplained.append(p)
    return SidebandAnalysis(sp, peaks, dom, ratio, frac, q, sidebands, grid_orders,
                            unexplained, tol)


class QuasiPeriodicity(NamedTuple):
    """``quasi_periodic`` flag and ``leakage``: the fraction of the record's energy Σ|R|²
    outside the lines of its peaks (≈ 0 for a periodic, integer-revolution record)."""

    quasi_periodic: bool
    leakage: float


def is_quasi_periodic(spectrum: FullSpectrum, speed_hz: float | None = None, *,
                      max_denominator: int = 32, db_range: float = 40.0,
                      max_leakage: float = 1e-3, line_tolerance: float = 0.05
                      ) -> QuasiPeriodicity:
    """Flag records that are not periodic in the shaft revolution: a peak within ``db_range``
    dB of the largest that is not an EO fraction p/q (q ≤ ``max_denominator``) within
    ``line_tolerance`` lines, or leakage (energy off the peak lines) above ``max_leakage``.
    Use it on a rectangular-window, integer-revolution record."""
    sp = spectrum.speed_hz if speed_hz is None else _positive(speed_hz, "speed_hz")
    if sp is None:
        raise ValueError("speed_hz: the shaft speed [Hz] is needed")
    peaks = find_peaks(spectrum, speed_hz=sp, threshold_db=-float(db_range),
                       max_denominator=max_denominator)
    e = spectrum.magnitude ** 2
    total = float(e.sum())
    if total == 0.0:
        return QuasiPeriodicity(False, 0.0)
    lines = spectrum.line([p.line_hz for p in peaks]) if peaks else np.zeros(0, int)
    leak = float(max(0.0, 1.0 - e[lines].sum() / total))
    tol_o = line_tolerance * spectrum.resolution_hz / sp
    off = [p for p in peaks if abs(p.fraction_error) > tol_o]
    return QuasiPeriodicity(bool(off) or leak > max_leakage, leak)
