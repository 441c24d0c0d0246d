"""What an element receives about the spools' motion: the per-spool angle/speed state
(:class:`SpoolState`) and the helpers elements use to read it (:func:`spool_motion`,
:func:`cos_sin`, :func:`phase_slice`). Part of the element protocol: elements import these from
here, never from the problem layer. Angles [rad], speeds [rad/s], arrays time-last.
"""
from __future__ import annotations

import numpy as np


class SpoolState(dict):
    """What a nonlinear element receives as ``phase``: a dict {spool: angle φ_s (n_t,)} [rad]
    (so plain-dict code keeps working) that also carries the spin speeds.

    ``speed`` {spool: Ω_s (n_t,)} [rad/s]; ``reference_phase`` / ``reference_speed`` (n_t,): the
    reference spool's φ and Ω (ratio 1), for elements that name no spool. Elements that need
    speeds (rotating offsets, friction direction, rotating contact points) read them with
    ``getattr(phase, "speed", None)`` and raise a clear error when given a plain dict.
    """

    def __init__(self, phase: dict, speed: dict, reference_phase=None, reference_speed=None):
        super().__init__(phase)
        self.speed = dict(speed)
        self.reference_phase = reference_phase
        self.reference_speed = reference_speed

    @classmethod
    def make(cls, phi, omega=0.0, ratios: dict | None = None) -> "SpoolState":
        """From a reference angle φ and speed Ω (scalars or (n_t,)) and spool ratios
        (default: one spool per key of ``ratios``; none -> only the reference)."""
        phi, omega = np.broadcast_arrays(np.atleast_1d(np.asarray(phi, float)),
                                         np.atleast_1d(np.asarray(omega, float)))
        ratios = ratios or {}
        return cls({s: r * phi for s, r in ratios.items()},
                   {s: r * omega for s, r in ratios.items()}, phi.copy(), omega.copy())

    def angle(self, spool: str | None) -> np.ndarray:
        """φ of ``spool`` (None: the reference)."""
        if spool is None:
            return self.reference_phase
        return self[spool]

    def spin(self, spool: str | None) -> np.ndarray:
        """Ω of ``spool`` (None: the reference)."""
        if spool is None:
            return self.reference_speed
        return self.speed[spool]


def cos_sin(theta, out=None) -> np.ndarray:
    """(cos θ, sin θ) as the rows of a (2, …) array, from one tangent of the half angle:
    t = tan(θ/2), cos θ = 2/(1 + t²) − 1, sin θ = 2t/(1 + t²) — to ~3e-16, and about 1.5x
    faster than np.cos plus np.sin (numpy's tan is vectorized, its cos and sin are not).
    Exact at θ = 0 and at ±1e-16 of θ = ±π (tan(π/2) of a double is finite)."""
    theta = np.asarray(theta, float)
    if out is None:
        out = np.empty((2,) + theta.shape)
    t = np.tan(0.5 * theta)
    r = 1.0 / (1.0 + t * t)
    np.multiply(r, 2.0, out=out[0])
    out[0] -= 1.0
    np.multiply(t, 2.0 * r, out=out[1])
    return out


def phase_slice(phase, sl: slice):
    """The samples ``sl`` of what an element receives as ``phase`` (a :class:`SpoolState` or a
    plain dict of angles), for elements that evaluate long batches in cache-sized chunks."""
    if isinstance(phase, SpoolState):
        cut = lambda x: None if x is None else np.asarray(x)[..., sl]  # noqa: E731
        return SpoolState({k: cut(a) for k, a in phase.items()},
                          {k: cut(w) for k, w in phase.speed.items()},
                          cut(phase.reference_phase), cut(phase.reference_speed))
    return {k: np.asarray(a)[..., sl] for k, a in phase.items()}


def spool_motion(phase, spool: str | None, n_t: int, *, need_speed: bool = False,
                 who: str = "element", why: str = "", copy: bool = True
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(φ_s [rad], Ω_s [rad/s]) of ``spool`` (None: the reference spool) as writable (n_t,)
    arrays, from what an element receives as ``phase``: a :class:`SpoolState`, or a plain dict
    of angles (then Ω is unknown; with ``spool`` None the only key is the reference, if there is
    one). A missing angle is 0. A missing speed is 0 unless ``need_speed``: then a ValueError
    names ``who`` and ``why`` the speeds are needed. ``copy=False``: read-only arrays that may
    be the caller's own (no copy when they already are float (n_t,) arrays; for hot paths)."""
    if hasattr(phase, "angle") and hasattr(phase, "spin"):
        ang, spd = phase.angle(spool), phase.spin(spool)
    else:
        if spool is not None:
            ang = phase[spool]
        elif len(phase) == 1:
            ang = next(iter(phase.values()))
        else:
            ang = None
        spd = None
    if spd is None and need_speed:
        raise ValueError(f"{who} needs the spool speeds{f' ({why})' if why else ''}: pass a "
                         "SpoolState (windmill_fe.problem.nonlinear), not a plain dict of angles")
    if (not copy and type(ang) is np.ndarray and type(spd) is np.ndarray
            and ang.shape == spd.shape == (n_t,) and ang.dtype == spd.dtype == np.float64):
        return ang, spd
    out = tuple(np.broadcast_to(np.asarray(0.0 if x is None else x, float), (n_t,))
                for x in (ang, spd))
    return out if not copy else (np.array(out[0]), np.array(out[1]))
