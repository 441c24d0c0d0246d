"""Force phasors of a periodic solution: the compass plots of seed Figs 4.11–4.16.

A periodic solution of M q'' + (C + ΩG) q' + K q = f_u + f_nl (seed 3.1) balances, harmonic by
harmonic, the forces acting on every DOF (d'Alembert: the inertia force −M q'' counts as a force
on the body). At the harmonic of frequency ω = e·Ω (engine order e, normally 1), with
q(t) = Re(X e^{iωt}) and every force written f(t) = Re(F e^{iωt})::

    inertia      F_I = ω² M X             (= −M q'', the d'Alembert force)
    stiffness    F_K = −K(Ω) X            (elastic restoring force)
    damping      F_C = −iω C(Ω) X
    gyroscopic   F_G = −iω Ω G X
    contact      F_c = first-harmonic Fourier coefficient of f_nl(q(t), q'(t), φ(t)) over the
                       period (the nonlinear elements' own forces; DFT on n_time samples)
    unbalance    F_u = m e Ω_s² e^{iθ}(1, −i) on (uy, uz) of each unbalanced spool turning at
                       |ratio| = e  (``LinearSystem.unbalance_amplitude``)

and F_I + F_K + F_C + F_G + F_c + F_u = −R_e, minus the HBM residual (3.11) of that harmonic:
zero for an exact solution. The seed's remark (4.3.2) that "the contact force is the only
external force on the stator ... equal in magnitude, and in opposite direction, to the
combined stator inertia, stiffness and damping forces" is this balance on the stator.

Bodies and phasors. A body is a set of nodes (default: one per radial output of the model, e.g.
``rotor`` and ``stator`` of ``models/jeffcott_4dof.yaml``). Its force is the sum of the (uy, uz)
forces of its nodes — internal forces of an FE body cancel, leaving the forces on the body as a
whole. A planar force (F_y, F_z) at one harmonic is the complex signal F_y(t) + i F_z(t) =
F₊ e^{iωt} + F₋ e^{−iωt} with F₊ = (F_y + iF_z)/2 (forward whirl), F₋ = conj((F_y − iF_z)/2)
(backward). F₊ is the force seen in the frame whirling forward at ω (an arrow from the origin of
the seed's compass plots); for the isotropic full annular rub F₋ = 0. The phase reference is a
shift of the time origin that puts the unbalance force at 0° (the seed's reference): with
α = arg F₊,u every F₊ is multiplied by e^{−iα} and every F₋ by e^{+iα}.
Units: those of the model (N for SI models).

Sign convention: the terms are the forces acting on the body (inertia F_I = +ω² M X), so that
all of them sum to zero and the stator's inertia + stiffness + damping arrows point opposite to
the contact force on it, as the seed describes; the left-hand-side terms M q'', K q, C q' of
the equation of motion are their negatives.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from windmill_fe.results.base import plotting

__all__ = ["ForceBalance", "force_balance", "TERMS"]

#: the force terms, in plotting order
TERMS = ("inertia", "stiffness", "damping", "gyroscopic", "contact", "unbalance")


@dataclass
class ForceBalance:
    """Force phasors of one harmonic of a periodic solution (see the module doc).

    ``forward[body][term]`` and ``backward[body][term]`` complex phasors F₊, F₋ [N] of each term
    (:data:`TERMS`) summed over the body's nodes, already rotated by ``reference`` (the unit
    phasor e^{i arg F₊,u} taken out; 1 when no reference was applied); ``vectors[term]`` the
    complex amplitudes on all DOFs (n,) before the rotation; ``speed`` Ω [rad/s], ``order`` e,
    ``frequency`` ω = eΩ [rad/s]; ``bodies`` {body: [node, ...]}.
    """

    speed: float
    order: float
    frequency: float
    forward: dict
    backward: dict
    vectors: dict
    bodies: dict
    reference: complex = 1.0 + 0j
    parameter: float = float("nan")
    parameter_name: str = "speed"
    dof_labels: list = field(default_factory=list)

    def terms(self, body: str, component: str = "forward") -> dict:
        """{term: phasor} of one body ('forward' or 'backward' component)."""
        src = self.forward if component == "forward" else self.backward
        if body not in src:
            raise KeyError(f"no body {body!r}; have {', '.join(src)}")
        return dict(src[body])

    def total(self, body: str, component: str = "forward") -> complex:
        """Sum of every force on the body (≈ 0 for a converged solution)."""
        return complex(sum(self.terms(body, component).values()))

    def structural(self, body: str, component: str = "forward") -> complex:
        """Inertia + stiffness + damping + gyroscopic forces of the body: the blue (rotor) and
        green (stator) arrows of seed Figs 4.14–4.16."""
        t = self.terms(body, component)
        return complex(sum(t[k] for k in ("inertia", "stiffness", "damping", "gyroscopic")))

    def residual(self) -> np.ndarray:
        """Sum of all force vectors on every DOF (n,) complex: minus the harmonic's residual."""
        return sum(self.vectors.values())

    def relative_residual(self) -> float:
        """max |Σ F| over the DOFs divided by the largest term magnitude on any DOF."""
        scale = max(float(np.abs(v).max()) if v.size else 0.0 for v in self.vectors.values())
        r = float(np.abs(self.residual()).max()) if self.residual().size else 0.0
        return r / scale if scale > 0 else r

    def plot(self, ax=None, **kw):
        """Compass plots (seed Figs 4.11–4.16): :func:`windmill_fe.viz.plots.compass`."""
        compass = plotting('compass')
        return compass(self, ax=ax, **kw)


def _harmonics_of(sol, order: float):
    """(X (n,) complex amplitude at frequency order·Ω, all harmonics (n, n_h), frequencies
    (n_h,) [rad/s]) of a PeriodicSolution; spectral solutions use their coefficients,
    others the DFT of the sampled period (uniform samples over exactly one period)."""
    W = float(sol.speed)
    if sol.harmonics is not None and sol.frequencies is not None:
        Xall = np.asarray(sol.harmonics, complex)
        freqs = np.asarray(sol.frequencies, float)
    else:
        t = np.asarray(sol.t, float)
        q = np.asarray(sol.q, float)
        T = sol.period
        if t.size > 1 and abs((t[-1] - t[0]) - T) <= 1e-9 * T:  # closed record: drop the end
            t, q = t[:-1], q[:, :-1]
        dt = np.diff(t)
        if t.size < 3 or np.ptp(dt) > 1e-6 * dt.mean() or abs(t.size * dt.mean() - T) > 1e-6 * T:
            raise ValueError(f"{sol.method} solution: its {len(sol.t)} samples do not cover one "
                             f"period T = {T:.6g} s uniformly, and it has no harmonic "
                             f"coefficients: cannot take the Fourier coefficients")
        N = t.size
        C = np.fft.rfft(q, axis=1) / N
        C[:, 1:] *= 2.0
        if N % 2 == 0:
            C[:, -1] /= 2.0
        # shift to t = 0 at the first sample's time
        k = np.arange(C.shape[1])
        freqs = k * (2 * np.pi / T)
        Xall = C * np.exp(-1j * freqs * t[0])
    hit = np.flatnonzero(np.abs(freqs - order * W) <= 1e-9 * max(abs(W), 1.0))
    if hit.size == 0:
        have = ", ".join(f"{f / W:g}" for f in freqs) if W else "?"
        raise ValueError(f"the solution has no harmonic at engine order {order:g} "
                         f"(it has engine orders {have})")
    return Xall[:, hit[0]], Xall, freqs


def _default_bodies(system) -> dict:
    """{output name: [node]} for every radial (uy, uz) output of the system."""
    dofs = system.dofs
    out = {}
    for name, idx in system.outputs.items():
        if len(idx) == 2:
            out[name] = sorted({int(dofs[i][0]) for i in idx})
    return out


def force_balance(solution, problem, *, order: float = 1.0, bodies: dict | None = None,
                  n_time: int | None = None, reference="unbalance") -> ForceBalance:
    """Force phasors of a :class:`~windmill_fe.solvers.base.PeriodicSolution` of
    ``problem`` (a :class:`~windmill_fe.problem.nonlinear.NonlinearProblem`) at engine order ``order``.

    ``bodies``: {name: [node, ...]} or {name: output name} (default: one body per radial output).
    ``n_time``: samples of the period for the contact force's Fourier coefficient (default:
    the solution's own samples for HBM — its AFT grid, so that the balance reproduces the HBM
    residual exactly — else 1024). ``reference``: 'unbalance' (unbalance at 0°; no rotation if
    there is no unbalance at this order), None (no rotation) or a complex number whose angle is
    taken out. Raises ValueError for a solution without that harmonic or a body that is not in
    the model.
    """
    system = problem.system
    if getattr(solution, "q", None) is None or solution.q.shape[0] != system.n:
        raise ValueError(f"the solution has {getattr(solution, 'q', np.zeros((0, 0))).shape[0]} "
                         f"DOF rows but the problem {system.n}: not a solution of this problem")
    W = float(solution.speed)
    order = float(order)
    w = order * W
    X, Xall, freqs = _harmonics_of(solution, order)
    M, C, K, G = system.matrices_at(W)
    vec = {"inertia": w * w * (M @ X), "stiffness": -(K @ X), "damping": -1j * w * (C @ X),
           "gyroscopic": -1j * w * W * (G @ X)}
    # contact: nonlinear force over one period, its Fourier coefficient at ω
    T = solution.period
    if n_time is None:
        n_time = len(solution.t) if (solution.method == "hbm" and solution.harmonics is not None
                                     ) else 1024
    N = int(n_time)
    k_max = int(round(np.max(np.abs(freqs)) / abs(W / solution.nu))) if W else 1
    if N < 2 * k_max + 1:
        raise ValueError(f"n_time = {N} < 2 k_max + 1 = {2 * k_max + 1}: the contact force's "
                         f"Fourier coefficient would alias")
    t = np.arange(N) * (T / N)
    E = np.exp(1j * np.outer(freqs, t))                       # (n_h, N)
    q = (Xall @ E).real
    v = (Xall @ (1j * freqs[:, None] * E)).real
    f = problem.force(q, v, W * t, speed=W)                  # (n, N)
    Fc = f @ np.exp(-1j * w * t) / N
    if w != 0:
        Fc = 2.0 * Fc
    vec["contact"] = Fc
    Fu = np.zeros(system.n, complex)
    for spool in {u.spool for u in system.unbalances}:
        ratios = {u.ratio for u in system.unbalances if u.spool == spool}
        for r in ratios:
            if abs(abs(r) - order) <= 1e-12 * max(order, 1.0) and order > 0:
                a = system.unbalance_amplitude(W, spool=spool)
                Fu += a.conj() if r < 0 else a
    if order == 0 and system.f0 is not None:
        Fu += np.asarray(system.f0, float)
    vec["unbalance"] = Fu
    # bodies
    dofs = system.dofs
    node_of = np.array([int(d[0]) for d in dofs])
    name_of = np.array([str(d[1]) for d in dofs])
    if bodies is None:
        bodies = _default_bodies(system)
    resolved = {}
    for name, nodes in bodies.items():
        if isinstance(nodes, str):
            if nodes not in system.outputs:
                raise ValueError(f"body {name!r}: no output {nodes!r} in the model (outputs: "
                                 f"{', '.join(system.outputs)})")
            nodes = sorted({int(dofs[i][0]) for i in system.outputs[nodes]})
        nodes = [int(n) for n in np.atleast_1d(nodes)]
        missing = [n for n in nodes if not np.any((node_of == n) & (name_of == "uy"))]
        if missing:
            raise ValueError(f"body {name!r}: node(s) {missing} have no uy DOF in the model")
        resolved[name] = nodes
    iy = {name: np.flatnonzero(np.isin(node_of, nodes) & (name_of == "uy"))
          for name, nodes in resolved.items()}
    iz = {name: np.flatnonzero(np.isin(node_of, nodes) & (name_of == "uz"))
          for name, nodes in resolved.items()}
    fwd, bwd = {}, {}
    for name in resolved:
        fwd[name], bwd[name] = {}, {}
        for term, F in vec.items():
            Fy = complex(F[iy[name]].sum())
            Fz = complex(F[iz[name]].sum())
            fwd[name][term] = (Fy + 1j * Fz) / 2
            bwd[name][term] = np.conj((Fy - 1j * Fz) / 2)
    # reference phase
    ref = 1.0 + 0j
    if isinstance(reference, str):
        if reference != "unbalance":
            raise ValueError(f"reference must be 'unbalance', None or a complex number, got "
                             f"{reference!r}")
        iyu = np.array([u.iy for u in system.unbalances], int)
        izu = np.array([u.iz for u in system.unbalances], int)
        Fp = (Fu[iyu].sum() + 1j * Fu[izu].sum()) / 2 if iyu.size else 0.0
        if abs(Fp) > 0:
            ref = Fp / abs(Fp)
    elif reference is not None:
        z = complex(reference)
        if z == 0:
            raise ValueError("reference phasor must be nonzero")
        ref = z / abs(z)
    rot = np.conj(ref)
    for name in resolved:
        for term in vec:
            fwd[name][term] *= rot
            bwd[name][term] *= np.conj(rot)  # a time shift: F₋ e^{−iωt} turns the other way
    return ForceBalance(speed=W, order=order, frequency=w, forward=fwd, backward=bwd,
                        vectors=vec, bodies=resolved, reference=ref,
                        parameter=float(getattr(solution, "parameter", W)),
                        parameter_name=str(getattr(solution, "parameter_name", "speed")),
                        dof_labels=[(int(n), str(d)) for n, d in zip(node_of, name_of)])
