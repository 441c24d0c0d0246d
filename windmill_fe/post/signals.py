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

The functions live in one module per kind — :mod:`.sampled` (checks and resampling),
:mod:`.whirl`, :mod:`.spectrum`, :mod:`.revolutions` (trimming, strobe, envelope),
:mod:`.waterfall`, :mod:`.peaks`, :mod:`.sidebands` — and are all importable from here.
"""
from windmill_fe.post.peaks import Peak, find_peaks
from windmill_fe.post.revolutions import (RevolutionEnvelope, count_clusters, revolution_envelope,
                                          strobe, trim_by_once_per_rev, trim_to_revolutions)
from windmill_fe.post.sampled import TWO_PI  # noqa: F401  (kept importable from here)
from windmill_fe.post.sidebands import (QuasiPeriodicity, SidebandAnalysis, is_quasi_periodic,
                                        sideband_analysis)
from windmill_fe.post.spectrum import FullSpectrum, full_spectrum, order_spectrum
from windmill_fe.post.waterfall import Waterfall, waterfall, waterfall_from_sweep, zmod
from windmill_fe.post.whirl import record_of, whirl, whirl_of

__all__ = ["whirl", "whirl_of", "record_of", "FullSpectrum", "full_spectrum", "order_spectrum",
           "trim_to_revolutions", "trim_by_once_per_rev", "strobe", "count_clusters",
           "RevolutionEnvelope", "revolution_envelope", "Waterfall", "waterfall", "zmod",
           "waterfall_from_sweep", "Peak", "find_peaks", "SidebandAnalysis",
           "sideband_analysis", "QuasiPeriodicity", "is_quasi_periodic"]
