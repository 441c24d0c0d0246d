"""Full (two-sided) spectra of whirl records (seed 5.1–5.2): :class:`FullSpectrum`,
:func:`full_spectrum` (time domain) and :func:`order_spectrum` (angle domain). Conventions in
:mod:`windmill_fe.post.signals`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from windmill_fe.post.sampled import (TWO_PI, check_increasing, finite_vector, is_uniform,
                                      monotonic_angle, positive_number, same_length_vectors)

WINDOWS = ("rectangular", "hann", "hamming", "blackman", "flattop")


def window_weights(window, n: int) -> tuple[str, np.ndarray | None]:
    """(name, weights or None for rectangular)."""
    if window is None or (isinstance(window, str) and window in ("rectangular", "boxcar",
                                                                "none")):
        return "rectangular", None
    if isinstance(window, str):
        if window not in WINDOWS:
            raise ValueError(f"window: expected one of {', '.join(WINDOWS)} or an array of "
                             f"{n} weights, found {window!r}")
        from scipy.signal import get_window
        return window, get_window(window, n, fftbins=True)
    w = np.asarray(window, dtype=float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ValueError(f"window: expected {n} finite weights with a positive sum, found an "
                         f"array of shape {w.shape}")
    return "custom", w


def full_dft(x: np.ndarray, w: np.ndarray | None) -> np.ndarray:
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
        ref = float(mag.max()) if ref is None else positive_number(ref, "ref")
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
    dt = positive_number(dt, "dt")
    x = finite_vector(r, "r", min_len=2)
    if one_sided and x.dtype.kind == "c":
        raise ValueError("one_sided: expected a real signal (one probe); a complex whirl has "
                         "independent forward and backward lines: use one_sided=False")
    if speed_hz is not None:
        speed_hz = positive_number(speed_hz, "speed_hz")
    n = x.size
    name, w = window_weights(window, n)
    df = 1.0 / (n * dt)
    if one_sided:
        X = (np.fft.rfft(x if w is None else x * w) / (n if w is None else w.sum()))
        f = np.fft.rfftfreq(n, dt)
        X[1:(n + 1) // 2] *= 2.0  # not the DC line, nor the Nyquist line of an even N
    else:
        X = full_dft(x, w)
        f = np.fft.fftshift(np.fft.fftfreq(n, dt))
    return FullSpectrum(f, X, df, speed_hz, name, float(t0), bool(one_sided))


def order_spectrum(t, phi, r, *, window=None) -> FullSpectrum:
    """Full spectrum of a record sampled uniformly in the spool angle φ [rad] (an angle-domain
    or "order" spectrum): lines at orders m / (number of revolutions), exact for EO components
    at any (slowly varying) speed. ``frequency_hz`` = order × the record's mean speed [Hz],
    ``t0`` = t[0]. The record should span an integer number of revolutions
    (:func:`trim_to_revolutions`, end sample excluded).
    """
    tt = finite_vector(t, "t", complex_ok=False, min_len=2)
    ph, x = same_length_vectors(tt, "t", [phi, r], ["phi", "r"])
    check_increasing(tt, "t")
    _, u = monotonic_angle(ph.real)
    if not is_uniform(u, 1e-8):
        raise ValueError("phi: order_spectrum needs samples uniform in the spool angle (use "
                         "trim_to_revolutions(..., uniform='angle') to resample)")
    dphi = (u[-1] - u[0]) / (u.size - 1)
    n = u.size
    name, w = window_weights(window, n)
    X = full_dft(x, w)
    order = np.fft.fftshift(np.fft.fftfreq(n, dphi / TWO_PI))
    mean_speed_hz = (u[-1] - u[0]) / (TWO_PI * (tt[-1] - tt[0]))
    return FullSpectrum(order * mean_speed_hz, X, mean_speed_hz / (n * dphi / TWO_PI),
                        float(mean_speed_hz), name, float(tt[0]), False, order)
