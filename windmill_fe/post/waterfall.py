"""Waterfalls and Z-mod maps (seed 4.5, 5.4): full-spectrum magnitudes over speed, on a
frequency or an engine-order axis, from records at several speeds or from a run-up / run-down.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windmill_fe.post.sampled import (TWO_PI, check_increasing, cubic_spline, finite_vector,
                                      monotonic_angle, positive_number)
from windmill_fe.post.spectrum import full_dft, full_spectrum, window_weights
from windmill_fe.post.whirl import record_of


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
        ref = float(self.amplitude.max()) if ref is None else positive_number(ref, "ref")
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
        bins = finite_vector(bins, "bins", complex_ok=False, min_len=2)
        check_increasing(bins, "bins")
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
        positive_number(d, f"dt[{i}]")
    recs = [finite_vector(x, f"records[{i}]", min_len=2) for i, x in enumerate(recs)]
    lengths = {x.size for x in recs}
    wname = window_weights(window, min(lengths))[0]
    axes, mags = [], []
    if len(lengths) == 1:  # one FFT call for all rows
        n = recs[0].size
        X = np.abs(full_dft(np.vstack(recs), window_weights(window, n)[1]))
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
    finite_vector(t, "history.t", complex_ok=False, min_len=2)
    check_increasing(t, "history.t")
    _, u = monotonic_angle(phi)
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
    t_of_u = cubic_spline(u, t)
    t_a, t_b = t_of_u(u0), t_of_u(u0 + span)
    frac = np.arange(n) / n
    if axis == "order":
        grid_u = u0[:, None] + span * frac[None, :]
        R = cubic_spline(u, r)(grid_u)
    elif axis == "frequency":
        grid_t = t_a[:, None] + (t_b - t_a)[:, None] * frac[None, :]
        R = cubic_spline(t, r)(grid_t)
    else:
        raise ValueError(f"axis: expected 'frequency' or 'order', found {axis!r}")
    speeds = span / (t_b - t_a)
    if axis == "order":
        name, w = window_weights(window, n)
        X = np.abs(full_dft(R, w))
        order = np.fft.fftshift(np.fft.fftfreq(n, window_rev / n))
        lim = max_order
        return _bin_spectra([order] * n_win, list(X), speeds, bins, lim, "order", name)
    dts = (t_b - t_a) / n
    return waterfall(R, speeds, dts, axis="frequency", window=window, bins=bins,
                     max_frequency_hz=max_frequency_hz)
