"""Complex whirl records r = y + i z (seed 5.4) of two radial signals or of a radial output of
a TimeHistory / PeriodicSolution."""
from __future__ import annotations

import numpy as np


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
