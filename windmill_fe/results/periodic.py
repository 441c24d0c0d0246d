"""Result types of the periodic solvers: one periodic solution (:class:`PeriodicSolution`), its
Hill/Floquet stability (:class:`HillResult`), a continued branch (:class:`Branch`) and the
distinct solutions of a multi-start search (:class:`Solutions`).

Value types only: they import neither the solvers that produce them nor the viz layer
(``plot`` resolves its drawing function by name, :func:`windmill_fe.results.base.plotting`).
Speeds [rad/s], periods [s]; amplitudes in the model's length unit.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from windmill_fe.results.base import Result, plotting


@dataclass(eq=False)
class PeriodicSolution(Result):
    """One periodic solution.

    ``t`` (n_t,) samples of one period T = 2πν/Ω [s]; ``q`` (n_dof, n_t) displacements at all
    DOFs of the (physical) system; ``harmonics`` (n_dof, n_h) complex coefficients at
    frequencies ``frequencies`` [rad/s] when the method is spectral; ``stable`` and the Floquet
    ``multipliers`` (or Hill exponents in ``exponents``); ``residual_norm`` of the accepted
    point; ``outputs`` maps output names to DOF indices (a (uy, uz) pair = radial whirl).
    """

    parameter: float
    speed: float
    nu: int
    method: str
    t: np.ndarray
    q: np.ndarray
    harmonics: np.ndarray | None = None
    frequencies: np.ndarray | None = None
    stable: bool | None = None
    multipliers: np.ndarray | None = None
    exponents: np.ndarray | None = None
    residual_norm: float = float("nan")
    iterations: int = 0
    outputs: dict[str, list[int]] = field(default_factory=dict)
    parameter_name: str = "speed"

    _arrays: ClassVar[tuple[str, ...]] = ("t", "q", "harmonics", "frequencies", "multipliers",
                                          "exponents")

    @property
    def period(self) -> float:
        return 2 * np.pi * self.nu / self.speed if self.speed else float("nan")

    def state_at(self, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(q, q') at time(s) ``t`` [s] from the Fourier series of the orbit — the harmonics
        when the method is spectral, else the rFFT of the samples: (n_dof,) each for a scalar
        t, (n_dof, n_t) for an array (e.g. an initial state for time marching or shooting)."""
        if self.harmonics is not None and self.frequencies is not None:
            X = np.asarray(self.harmonics, complex)
            w = np.asarray(self.frequencies, float)
        else:
            nt = self.q.shape[1]
            X = np.fft.rfft(self.q, axis=1) / nt
            X[:, 1:] *= 2
            if nt % 2 == 0:
                X[:, -1] /= 2
            w = 2 * np.pi * np.arange(X.shape[1]) / self.period
        E = np.exp(1j * np.multiply.outer(w, np.asarray(t, float)))
        return np.real(np.tensordot(X, E, 1)), np.real(np.tensordot(X * (1j * w), E, 1))

    def radial(self, name: str) -> np.ndarray:
        """Radial displacement |uy + i uz| over the period for a (uy, uz) output."""
        idx = self.outputs[name]
        if len(idx) != 2:
            raise ValueError(f"output {name!r} is not a radial (uy, uz) pair")
        return np.hypot(self.q[idx[0]], self.q[idx[1]])

    def amplitude(self, name: str) -> float:
        """Maximum radial amplitude of an output over the period (single DOF: max |q|)."""
        idx = self.outputs[name]
        if len(idx) == 2:
            return float(np.max(self.radial(name)))
        return float(np.max(np.abs(self.q[idx[0]])))

    def amplitudes(self) -> dict[str, float]:
        return {name: self.amplitude(name) for name in self.outputs}

    def plot(self, kind: str = "orbit", ax=None, output=None, **kw):
        """``kind``: 'orbit' (uy vs uz over the period with the 1/rev strobe, the default),
        'spectrum' (full spectrum), 'multipliers' (Floquet multipliers), 'compass' / 'depth'
        (force phasors / contact penetration; pass ``problem=``) —
        :func:`windmill_fe.viz.plots.plot`."""
        plot = plotting('plot')
        return plot(self, kind, output=output, ax=ax, **kw)


@dataclass
class HillResult:
    """Hill stability of one periodic solution.

    ``exponents`` the selected characteristic exponents λ [1/s] (sorted by decreasing real part);
    ``stable`` max Re λ < ``tol``; ``eigenvalues`` every finite Hill eigenvalue, with per
    eigenvalue ``centroid`` n̄ and central weight ``weight0`` of its eigenvector; ``selected``
    indices of the chosen ones; ``omega`` = Ω/ν; ``H`` the truncation; ``method`` 'full' or
    'craig_bampton' (``n_modes`` kept); ``selection`` the rule.
    """

    exponents: np.ndarray
    stable: bool
    max_real: float
    tol: float
    eigenvalues: np.ndarray
    centroid: np.ndarray
    weight0: np.ndarray
    selected: np.ndarray
    omega: float
    H: int
    method: str
    selection: str
    n_modes: int = 0

    @property
    def multipliers(self) -> np.ndarray:
        """Floquet multipliers e^{λT}, T = 2π/ω, of the selected exponents."""
        return np.exp(self.exponents * 2 * np.pi / self.omega)

    def plot(self, ax=None, **kw):
        """Floquet multipliers in the complex plane with the unit circle
        (:func:`windmill_fe.viz.plots.multipliers`)."""
        multipliers = plotting('multipliers')
        return multipliers(self, ax=ax, **kw)


@dataclass(eq=False)
class Branch(Result):
    """A solution branch traced by :func:`continue_branch`.

    Per point (arrays of length n_points, in path order): ``parameters`` λ, ``speeds`` Ω [rad/s],
    ``states`` y (n_points, n_unknowns) of the formulation, ``amplitudes`` (n_points, n_outputs)
    the maximum radial amplitude of each named output (``output_names``) over the period,
    ``stable`` (bool; meaningful only if ``stability_known``), ``spectral_radius`` max |μ| of the
    Floquet multipliers (from Hill exponents μ = e^{ηT} for HBM; NaN when not computed),
    ``residual_norms`` ‖F‖₂ of the accepted point, ``iterations`` of its corrector,
    ``arclength`` s and ``dlam_ds`` dλ/ds of the unit tangent (scaled variables).

    ``events``: list of dicts {kind: 'fold' | 'branch_point' | 'stability_change', parameter,
    index (first point after the event), arclength, detail, amplitudes (where evaluated),
    located (how: 'secant', 'kink', 'hermite', 'extremum', 'interpolated', 'fold')}; folds
    also carry ``grazing`` (a corner of a kinked law, not a smooth fold), stability changes
    ``bifurcation`` ('real_plus_one' | 'period_doubling' | 'neimark_sacker'), ``multiplier``
    [re, im] and ``to``.
    ``status`` (the contract the CLI's exit code follows): 'complete' (the branch ended where
    it should: ``stop_reason`` 'completed' = reached the target bound, 'bounds' = turned back
    and left through the other bound, 'closed_loop' = an isola closed on itself, 'stopped' =
    the user's stop rule), 'ds_min' (the step fell below ds_min), 'max_points', 'interrupted'
    (KeyboardInterrupt: the partial branch), 'failed' (a solver error after the first point:
    the partial branch); ``stop_reason`` repeats the last four. ``message`` names where and why
    it stopped. Files written before ``status`` had these values load as 'complete' (their
    old status becomes ``stop_reason``).
    Arcs (:func:`windmill_fe.solvers.coverage.cover_range`: a range covered by several
    continuation arcs where the solution set is not one connected curve): ``arc`` the arc
    index of each point (all 0 for one arc; arcs are consecutive runs of points, drawn as
    separate lines), ``arcs`` one report per arc {start, status, stop_reason, message},
    ``gaps`` the [a, b] intervals of λ no arc reached — then ``status`` is 'gap' (incomplete:
    the CLI exits 3) and ``stop_reason`` 'gap'; covered by several arcs, 'complete' with
    ``stop_reason`` 'covered'. Events carry the ``arc`` they were found on.
    Adaptive H (:func:`windmill_fe.solvers.adaptive_harmonics.continue_adaptive`):
    ``harmonics_per_point`` the truncation H of each point (``states`` padded with NaN to the
    largest size: :meth:`state_of`), ``truncation_error`` the estimated relative orbit error
    of each point; both None for a fixed harmonic set (and in older files), in the JSON as
    per-point ``H`` / ``truncation_error`` and ``H_range``.
    ``gap``: the contact clearance if the problem has one (for plots). ``minor_events``: sign
    changes of dλ/ds where λ does not turn back by ``fold_tol`` (ripples of the discretized
    problem, e.g. the AFT of a kinked contact law) and the stability changes at them, kept
    out of ``events``.
    """

    parameter_name: str
    parameters: np.ndarray
    speeds: np.ndarray
    states: np.ndarray
    output_names: list
    amplitudes: np.ndarray
    stable: np.ndarray
    stability_known: bool
    spectral_radius: np.ndarray
    residual_norms: np.ndarray
    iterations: np.ndarray
    arclength: np.ndarray
    dlam_ds: np.ndarray
    events: list = field(default_factory=list)
    method: str = ""
    nu: int = 1
    gap: float | None = None
    status: str = "complete"
    message: str = ""
    elapsed: float = float("nan")
    n_evaluations: int = 0
    minor_events: list = field(default_factory=list)
    stop_reason: str = ""
    arc: np.ndarray | None = None
    arcs: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    harmonics_per_point: np.ndarray | None = None
    truncation_error: np.ndarray | None = None

    #: every value of ``status``; the CLI exits 3 on the INCOMPLETE ones, 130 on 'interrupted'
    STATUSES: ClassVar = ("complete", "ds_min", "max_points", "interrupted", "failed", "gap")
    INCOMPLETE: ClassVar = ("ds_min", "max_points", "failed", "gap")
    #: ``stop_reason`` values of a complete branch (also the ``status`` of older files)
    COMPLETE_REASONS: ClassVar = ("completed", "bounds", "closed_loop", "stopped", "covered")

    _arrays: ClassVar = ("parameters", "speeds", "states", "amplitudes", "stable",
                         "spectral_radius", "residual_norms", "iterations", "arclength",
                         "dlam_ds", "arc", "harmonics_per_point", "truncation_error")

    def __post_init__(self):
        status = str(self.status or "complete")
        if status in self.COMPLETE_REASONS:   # a file written before the status contract
            self.stop_reason = self.stop_reason or status
            status = "complete"
        if status not in self.STATUSES:
            raise ValueError(f"Branch.status must be one of {', '.join(self.STATUSES)}, "
                             f"got {status!r}")
        self.status = status
        self.stop_reason = str(self.stop_reason or (
            "completed" if status == "complete" else status))
        n = len(self.parameters)
        self.arc = (np.zeros(n, int) if self.arc is None or (np.size(self.arc) == 0 and n)
                    else np.asarray(self.arc, int).reshape(-1))
        if self.arc.shape != (n,):
            raise ValueError(f"Branch.arc must hold one arc index per point ({n}), got "
                             f"{self.arc.shape}")
        if self.harmonics_per_point is not None:
            self.harmonics_per_point = np.asarray(self.harmonics_per_point, int).reshape(-1)
        if self.truncation_error is not None:
            self.truncation_error = np.asarray(self.truncation_error, float).reshape(-1)
        self.arcs = [dict(a) for a in (self.arcs or [])]
        self.gaps = [[float(a), float(b)] for a, b in (self.gaps or [])]

    def state_of(self, i: int) -> np.ndarray:
        """The unknowns y of point i (without the NaN padding of an adaptive-H branch, whose
        points have different sizes)."""
        y = np.asarray(self.states[i], float)
        return y[~np.isnan(y)] if self.harmonics_per_point is not None else y

    @property
    def harmonics_range(self) -> tuple[int, int] | None:
        """(smallest, largest) H along an adaptive-H branch, None for a fixed set."""
        h = self.harmonics_per_point
        return None if h is None or not len(h) else (int(np.min(h)), int(np.max(h)))

    def arc_slices(self) -> list[slice]:
        """The points of each arc (consecutive in path order), one slice per arc."""
        if not self.n_points:
            return []
        cut = np.flatnonzero(np.diff(self.arc) != 0) + 1
        edges = [0, *cut.tolist(), self.n_points]
        return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]

    def arc_summary(self) -> list[dict]:
        """[{from, to, n_points, status, stop_reason, message, start, range}] per arc: λ at
        the arc's first and last points, the λ-interval it covers (``range``, with its folds),
        where it was started (the ``arcs`` reports of :func:`~.coverage.cover_range`, else this
        branch's own status for its one arc)."""
        out = []
        for k, sl in enumerate(self.arc_slices()):
            d = {"from": float(self.parameters[sl.start]),
                 "to": float(self.parameters[sl.stop - 1]),
                 "n_points": int(sl.stop - sl.start)}
            info = self.arcs[k] if k < len(self.arcs) else {
                "status": self.status, "stop_reason": self.stop_reason,
                "message": self.message}
            d.update({key: info[key] for key in ("status", "stop_reason", "message", "start",
                                                  "range") if key in info})
            out.append(d)
        return out

    @property
    def complete(self) -> bool:
        """True when the branch ended where it should (status 'complete')."""
        return self.status == "complete"

    def __len__(self) -> int:
        return len(self.parameters)

    @property
    def n_points(self) -> int:
        return len(self.parameters)

    def amplitude(self, output: str | None = None) -> np.ndarray:
        """Maximum radial amplitude of one output along the branch (default: the first)."""
        j = 0 if output is None else self.output_names.index(output)
        return self.amplitudes[:, j]

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["kind"] == kind]

    @property
    def folds(self) -> list[dict]:
        return self.events_of("fold")

    def to_dict(self) -> dict:
        """The CLI's JSON document (stable keys): {"points": [{"parameter", "amplitudes":
        {name: max radial amplitude}, "stable", "residual_norm"}], "events": [{"kind",
        "parameter"}]} plus descriptive keys (parameter_name, method, status, message, …)."""
        pts = []
        for i in range(self.n_points):
            pts.append({
                "parameter": float(self.parameters[i]),
                "speed": float(self.speeds[i]),
                "amplitudes": {name: float(self.amplitudes[i, j])
                               for j, name in enumerate(self.output_names)},
                "stable": bool(self.stable[i]) if self.stability_known else None,
                "residual_norm": float(self.residual_norms[i]),
                "spectral_radius": _num(self.spectral_radius[i]),
                "iterations": int(self.iterations[i]),
                "arc": int(self.arc[i]),
            })
            if self.harmonics_per_point is not None:   # adaptive H (solvers.adaptive_harmonics)
                pts[-1]["H"] = int(self.harmonics_per_point[i])
                pts[-1]["truncation_error"] = _num(self.truncation_error[i]) if (
                    self.truncation_error is not None) else None
        evs = []
        for e in self.events:
            d = {"kind": e["kind"], "parameter": float(e["parameter"]),
                 "index": int(e.get("index", -1))}
            if e.get("detail"):
                d["detail"] = e["detail"]
            for key in ("located", "grazing", "bifurcation", "arc"):
                if key in e:
                    d[key] = e[key]
            if e.get("amplitudes"):
                d["amplitudes"] = {k: float(v) for k, v in e["amplitudes"].items()}
            evs.append(d)
        extra = {} if self.harmonics_per_point is None else {
            "H_range": list(self.harmonics_range or ())}
        return {"parameter_name": self.parameter_name, "method": self.method, "nu": self.nu,
                **extra,
                "status": self.status, "message": self.message,
                "stop_reason": self.stop_reason, "gap": self.gap,
                "arcs": self.arc_summary(), "gaps": [list(g) for g in self.gaps],
                "points": pts, "events": evs}

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)

    def plot(self, output: str | None = None, ax=None, **kw):
        """Amplitude of ``output`` (default: every output) against λ: stable points '+',
        unstable 'o' (the seed's Fig. 4.41 style), the path as a thin line, folds as black
        diamonds, branch points as squares, the gap as a dashed line when known
        (:func:`windmill_fe.viz.plots.envelope`)."""
        envelope = plotting('envelope')
        return envelope(self, output, ax=ax, **kw)


@dataclass(eq=False)
class BranchPicture(Result):
    """Every periodic branch of a range and the events linking them
    (:func:`windmill_fe.solvers.branch_switching.follow_picture`: ``windmill continue
    --subharmonic auto``).

    Stored flat, one row per point of every branch: ``branch_of_point`` (the branch index),
    ``parameters``, ``speeds``, ``amplitudes`` (n, n_outputs), ``stable``, ``residual_norms``,
    ``spectral_radius``, ``harmonics_per_point`` (H of each point), ``states`` (padded with
    NaN to the largest size); ``branches`` one dict per branch {nu, method, status,
    stop_reason, message, stability_known, H_range, events (the branch's own, indices within
    it)}; ``events`` the picture's: {kind: fold | period_doubling | neimark_sacker |
    branch_point, parameter, links (the branch indices: [parent] or [parent, child]), …}.
    :meth:`branch` rebuilds one :class:`Branch`.
    """

    parameter_name: str
    output_names: list
    branch_of_point: np.ndarray
    parameters: np.ndarray
    speeds: np.ndarray
    amplitudes: np.ndarray
    stable: np.ndarray
    residual_norms: np.ndarray
    spectral_radius: np.ndarray
    harmonics_per_point: np.ndarray
    states: np.ndarray
    branches: list = field(default_factory=list)
    events: list = field(default_factory=list)
    status: str = "complete"
    message: str = ""
    elapsed: float = float("nan")
    gap: float | None = None

    _arrays: ClassVar = ("branch_of_point", "parameters", "speeds", "amplitudes", "stable",
                         "residual_norms", "spectral_radius", "harmonics_per_point", "states")

    @classmethod
    def from_branches(cls, branches, events, status="complete", message="", elapsed=0.0,
                      harmonics=None):
        """The picture of ``branches`` (Branch list, the first the root) and ``events``.
        ``harmonics``: H of each branch with a fixed set (default: its states' size)."""
        n_max = max(b.states.shape[1] for b in branches)
        names = list(branches[0].output_names)

        def hs(k, b):
            if b.harmonics_per_point is not None:
                return np.asarray(b.harmonics_per_point, int)
            h = -1 if harmonics is None else int(harmonics[k])
            return np.full(b.n_points, h, int)

        st = []
        for b in branches:
            a = np.full((b.n_points, n_max), np.nan)
            a[:, :b.states.shape[1]] = b.states
            st.append(a)
        metas = []
        for k, b in enumerate(branches):
            h = hs(k, b)
            metas.append({"nu": int(b.nu), "method": b.method, "status": b.status,
                          "stop_reason": b.stop_reason, "message": b.message,
                          "stability_known": bool(b.stability_known),
                          "H_range": [int(h.min()), int(h.max())] if len(h) else [],
                          "events": [{k2: v for k2, v in e.items() if k2 != "amplitudes"}
                                     for e in b.events]})
        cat = np.concatenate
        return cls(parameter_name=branches[0].parameter_name, output_names=names,
                   branch_of_point=cat([np.full(b.n_points, k, int)
                                        for k, b in enumerate(branches)]),
                   parameters=cat([b.parameters for b in branches]),
                   speeds=cat([b.speeds for b in branches]),
                   amplitudes=np.vstack([b.amplitudes for b in branches]),
                   stable=cat([b.stable for b in branches]),
                   residual_norms=cat([b.residual_norms for b in branches]),
                   spectral_radius=cat([b.spectral_radius for b in branches]),
                   harmonics_per_point=cat([hs(k, b) for k, b in enumerate(branches)]),
                   states=np.vstack(st), branches=metas, events=list(events),
                   status=status, message=message, elapsed=float(elapsed),
                   gap=branches[0].gap)

    @property
    def n_branches(self) -> int:
        return len(self.branches)

    def points_of(self, k: int) -> np.ndarray:
        """Row indices of branch k's points."""
        return np.flatnonzero(self.branch_of_point == k)

    def branch(self, k: int) -> Branch:
        """Branch k as a :class:`Branch` (the per-point fields the picture keeps; arclength,
        iterations and tangents are not kept: zeros)."""
        i = self.points_of(k)
        m = self.branches[k]
        n = len(i)
        h = self.harmonics_per_point[i]
        return Branch(parameter_name=self.parameter_name, parameters=self.parameters[i],
                      speeds=self.speeds[i], states=self.states[i],
                      output_names=list(self.output_names), amplitudes=self.amplitudes[i],
                      stable=self.stable[i], stability_known=bool(m["stability_known"]),
                      spectral_radius=self.spectral_radius[i],
                      residual_norms=self.residual_norms[i], iterations=np.zeros(n, int),
                      arclength=np.zeros(n), dlam_ds=np.zeros(n), events=list(m["events"]),
                      method=m["method"], nu=int(m["nu"]), gap=self.gap,
                      status=m["status"], message=m["message"], stop_reason=m["stop_reason"],
                      harmonics_per_point=h if np.all(h >= 0) else None)

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    def to_dict(self) -> dict:
        """JSON: {"parameter_name", "status", "message", "branches": [{"nu", "H_range",
        "status", "message", "points": [{parameter, speed, amplitudes, stable,
        residual_norm, H}]}], "events": [{kind, parameter, links, …}]}."""
        out = []
        for k, m in enumerate(self.branches):
            pts = []
            for i in self.points_of(k):
                pts.append({"parameter": float(self.parameters[i]),
                            "speed": float(self.speeds[i]),
                            "amplitudes": {name: float(self.amplitudes[i, j])
                                           for j, name in enumerate(self.output_names)},
                            "stable": bool(self.stable[i]) if m["stability_known"] else None,
                            "residual_norm": float(self.residual_norms[i]),
                            "spectral_radius": _num(self.spectral_radius[i]),
                            "H": int(self.harmonics_per_point[i])})
            out.append({"index": k, "nu": m["nu"], "H_range": m["H_range"],
                        "method": m["method"], "status": m["status"],
                        "stop_reason": m["stop_reason"], "message": m["message"],
                        "points": pts})
        return {"parameter_name": self.parameter_name, "status": self.status,
                "message": self.message, "gap": self.gap, "branches": out,
                "events": [dict(e) for e in self.events]}

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)

    def plot(self, output: str | None = None, ax=None, **kw):
        """Every branch's amplitude against λ on one axes (Branch.plot of each), the amplitude
        axis spanning all of them."""
        fig = None
        for k in range(self.n_branches):
            fig = self.branch(k).plot(output, ax=ax, **kw)
            if ax is None:
                ax = fig.axes[0]
        j = 0 if output is None else self.output_names.index(output)
        top = float(np.nanmax(self.amplitudes[:, j])) if self.amplitudes.size else 0.0
        if ax is not None and top > 0:
            ax.set_ylim(0.0, max(1.05 * top, ax.get_ylim()[1]))
        return fig


def _num(x):
    x = float(x)
    return None if not np.isfinite(x) else x


class Solutions(list):
    """The distinct solutions of a multi-start search (a list of PeriodicSolution) with
    ``states`` (unknowns y of each), ``counts`` (how many starts converged to each),
    ``found_from`` (name of the first start that reached each), ``parameter``, ``n_starts``,
    ``n_converged``, ``n_failed``, ``failures`` (why each failed start failed), ``status``
    ('complete', or 'interrupted' when Ctrl-C stopped the search: the solutions found so far)
    and ``message``."""

    def __init__(self, sols=(), states=(), counts=(), parameter=float("nan"), n_starts=0,
                 n_failed=0, failures=(), found_from=(), status: str = "complete",
                 message: str = ""):
        super().__init__(sols)
        self.states = list(states)
        self.counts = list(counts)
        self.parameter = parameter
        self.n_starts = n_starts
        self.n_failed = n_failed
        self.failures = list(failures)
        self.found_from = list(found_from)
        self.status = status
        self.message = message

    @property
    def n_converged(self) -> int:
        return self.n_starts - self.n_failed

    def plot(self, kind: str = "orbit", ax=None, output=None, **kw):
        """Orbits of every solution, one panel each ('orbit'), or their Floquet multipliers
        ('multipliers') — :func:`windmill_fe.viz.plots.plot`."""
        plot = plotting('plot')
        return plot(self, kind, output=output, ax=ax, **kw)

    def save(self, path, *, model=None) -> list:
        """Write every solution as its own PeriodicSolution file (what ``windmill plot``,
        ``animate`` and ``export`` read): ``path`` = 'DIR/NAME.npz' gives 'DIR/NAME_1.npz',
        'DIR/NAME_2.npz', … in the order of the list. Each file is written atomically
        (:meth:`Result.save <windmill_fe.results.Result.save>`: no half-written file) and, with
        ``model``, records its hash. Returns the paths."""
        from pathlib import Path
        path = Path(path)
        stem, suffix = (path.stem, path.suffix) if path.suffix else (path.name, ".npz")
        return [sol.save(path.with_name(f"{stem}_{i}{suffix}"), model=model)
                for i, sol in enumerate(self, 1)]

    def to_dict(self) -> dict:
        """JSON-ready: {"parameter", "n_starts", "n_converged", "n_failed", "status",
        "message", "solutions": [{"amplitudes", "stable", "residual_norm", "count",
        "spectral_radius", "found_from"}]}."""
        out = []
        found = self.found_from + [None] * (len(self) - len(self.found_from))
        for s, c, f in zip(self, self.counts, found):
            mu = s.multipliers
            rho = None
            if mu is not None and len(mu):
                rho = float(np.max(np.abs(mu)))
            elif s.exponents is not None and len(s.exponents):
                rho = float(np.max(np.abs(np.exp(np.asarray(s.exponents) * s.period))))
            out.append({"amplitudes": {k: float(v) for k, v in s.amplitudes().items()},
                        "stable": None if s.stable is None else bool(s.stable),
                        "residual_norm": float(s.residual_norm), "count": int(c),
                        "spectral_radius": rho, "found_from": f})
        return {"parameter": float(self.parameter), "n_starts": int(self.n_starts),
                "n_converged": int(self.n_converged), "n_failed": int(self.n_failed),
                "status": self.status, "message": self.message, "solutions": out}
