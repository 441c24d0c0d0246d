"""Sideband analysis (seed 6.3.3, Table 6.3) and the quasi-periodicity flag of a full
spectrum, both from its peaks (:func:`~windmill_fe.post.peaks.find_peaks`).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from windmill_fe.post.peaks import Peak, find_peaks
from windmill_fe.post.sampled import positive_number
from windmill_fe.post.spectrum import FullSpectrum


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
    sp = spectrum.speed_hz if speed_hz is None else positive_number(speed_hz, "speed_hz")
    if sp is None:
        raise ValueError("speed_hz: the shaft speed [Hz] is needed for the sideband analysis")
    if db_range <= 0:
        raise ValueError(f"db_range: expected a positive range in dB, found {db_range}")
    tol = 0.5 * spectrum.resolution_hz if tolerance_hz is None else positive_number(tolerance_hz,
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
    sp = spectrum.speed_hz if speed_hz is None else positive_number(speed_hz, "speed_hz")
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
