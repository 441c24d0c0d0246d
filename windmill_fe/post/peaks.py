"""Spectral peaks of a full spectrum: local maxima not explained by the leakage of a stronger
peak, refined between lines with the window's kernel, with their whirl direction and nearest
engine-order fraction p/q.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from windmill_fe.post.sampled import positive_number
from windmill_fe.post.spectrum import FullSpectrum, window_weights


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
    w = None if spec.window in ("rectangular", "custom") else window_weights(spec.window, n)[1]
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
    sp = spectrum.speed_hz if speed_hz is None else positive_number(speed_hz, "speed_hz")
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
