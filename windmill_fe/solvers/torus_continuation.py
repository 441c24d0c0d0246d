"""Tori started at a Neimark–Sacker point of a periodic branch and continued in λ (the drivers of
:class:`~windmill_fe.solvers.quasi_periodic.QuasiPeriodicBalance`; docs/quasi-periodic.md).

:func:`quasi_periodic_from_neimark_sacker`: from a periodic HBM solution at (or near) the
bifurcation, ω₂ from the critical Hill exponent (centre selection, see the module doc of
:mod:`~windmill_fe.solvers.quasi_periodic`), the critical eigenvector as the null vector of the
k₂ = 1 block of the torus Jacobian, a torus of small anchor amplitude ε with λ free (pinned
amplitude), Newton-corrected. :func:`continue_torus`: pseudo-arclength in (y, ω₂; λ) with
:class:`~windmill_fe.solvers.arclength.Tracer` (tangent, bordered corrector), every accepted
torus with ‖R‖∞ ≤ tol, to a target λ (solved there at fixed λ).
"""
from __future__ import annotations

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.torus import TorusBranch, TorusSolution
from windmill_fe.solvers.arclength import Tracer
from windmill_fe.solvers.quasi_periodic import QuasiPeriodicBalance

__all__ = ["quasi_periodic_from_neimark_sacker", "continue_torus", "critical_frequency"]

#: the torus has collapsed onto the periodic orbit when its k₂ ≠ 0 content falls below this
#: share of the start's
COLLAPSE_SHARE = 1e-3
#: the critical eigenvector's support in k₁ (its k₂ = 1 lines): the pairs carrying more than
#: this share of the largest pair's weight
SUPPORT_SHARE = 1e-6


def critical_frequency(hbm, y, lam, **hill_options) -> tuple[float, complex]:
    """(ω₂ = |Im η| [rad/s], η) of the critical complex Hill exponent η (largest real part
    among those with Im η ≠ 0, centre selection) of the periodic solution y at λ."""
    from windmill_fe.solvers.stability import hill_stability
    hr = hill_stability(hbm, y, lam, **hill_options)
    ex = np.asarray(hr.exponents, complex)
    cplx = ex[np.abs(ex.imag) > 1e-9 * max(hr.omega, 1.0)]
    if cplx.size == 0:
        raise ConvergenceError("no complex Floquet exponent: not a Neimark-Sacker point",
                               f"{hbm.parameter.name} = {float(lam):.10g}")
    eta = cplx[np.argmax(cplx.real)]
    return float(abs(eta.imag)), complex(eta)


def quasi_periodic_from_neimark_sacker(formulation_or_problem, solution, lam=None, *,
                                       harmonics: int | None = None, torus_harmonics: int = 3,
                                       index_set: str = "box", n_grid=None,
                                       amplitude: float | None = None, tol: float = 1e-9,
                                       omega2: float | None = None):
    """The torus born at a Neimark–Sacker point: returns (formulation, :class:`TorusSolution`).

    ``formulation_or_problem``: the :class:`~windmill_fe.solvers.hbm.HarmonicBalance` of the
    periodic branch (or a NonlinearProblem: HBM with ``harmonics``, λ the speed);
    ``solution``: a PeriodicSolution of it at (or near) the bifurcation — e.g. the branch
    point nearest a 'neimark_sacker' event — or its unknowns y (then give ``lam``).
    ``amplitude``: the start's anchor amplitude ε in the HBM's scaled units (default 2e-2 ×
    the largest scaled coefficient of the orbit). ``omega2``: override the Hill estimate.
    The returned torus has λ(ε) on the torus branch and ‖R‖∞ ≤ ``tol``; continue it with
    :func:`continue_torus`. Raises ConvergenceError where no torus is found."""
    hbm = formulation_or_problem
    if not hasattr(hbm, "harmonics_of"):
        from windmill_fe.solvers.hbm import HarmonicBalance
        hbm = HarmonicBalance(hbm, 5 if harmonics is None else int(harmonics))
    if hasattr(solution, "harmonics"):
        y = hbm.pack(solution.harmonics)
        lam = float(solution.parameter) if lam is None else float(lam)
    else:
        if lam is None:
            raise ValueError("give lam with the unknowns y of the periodic solution")
        y, lam = np.asarray(solution, float), float(lam)
    where = f"Neimark-Sacker start at {hbm.parameter.name} = {lam:.10g}"
    w2 = critical_frequency(hbm, y, lam)[0] if omega2 is None else float(omega2)
    qp = QuasiPeriodicBalance(hbm, harmonics, torus_harmonics, index_set=index_set,
                              n_grid=n_grid, tol=tol)
    m = qp.n_nl
    blocks = np.flatnonzero(qp.block_k2 == 1)
    idx = (blocks[:, None] * m + np.arange(m)[None, :]).ravel()
    cos = blocks[~qp.block_sin[blocks]]
    w1 = qp.speed_of(lam) / qp.nu
    for _ in range(2):
        zp = qp.embed(y, lam, w2)
        _, J = qp.evaluate(zp, lam, dlam=False)
        s, V = np.linalg.svd(J[np.ix_(idx, idx)])[1:]
        v = np.zeros(qp.n_unknowns)
        v[idx] = V[-1]                                  # the critical eigenvector (k₂ = 1)
        Vb = v[:-1].reshape(qp.n_blocks, m)
        c = Vb[cos] - 1j * Vb[cos + 1]                  # (n_pairs with k₂ = 1, m)
        # the representative ω₂ + jω₁ whose eigenvector is centred on k₁ = 0 (module doc)
        weight = np.sum(np.abs(c) ** 2, axis=1)
        k1 = qp.pairs[qp.block_pair[cos], 0][weight > SUPPORT_SHARE * weight.max()]
        shift = int(np.floor(0.5 * (k1.min() + k1.max()) + 0.5))
        if omega2 is not None or shift == 0 or w2 + shift * w1 <= 0:
            break
        w2 += shift * w1
    # anchor: the largest complex entry a − ib; a rotation θ₂ → θ₂ + β makes it real > 0
    i, j = np.unravel_index(np.argmax(np.abs(c)), c.shape)
    c = c * np.exp(-1j * np.angle(c[i, j])) / abs(c[i, j])
    Vb[cos], Vb[cos + 1] = c.real, -c.imag
    qp.set_anchor(cos[i], j)
    eps = 2e-2 * float(np.abs(y).max()) if amplitude is None else float(amplitude)
    z0 = zp + eps * np.append(Vb.ravel(), 0.0)
    try:
        z, lam_t, it, rn = qp.solve_pinned(z0, lam, eps)
    except ConvergenceError as exc:
        raise ConvergenceError(f"no torus of amplitude {eps:.3g} (smallest singular values "
                               f"of the k2 = 1 block {s[-2:]}: {exc})", where) from None
    torus = qp.solution(z, lam_t, iterations=it)
    _check(qp, torus, where)
    return qp, torus


def _check(qp, torus: TorusSolution, where: str) -> None:
    if not torus.residual_norm <= qp.tol * (1 + 1e-12):
        raise ConvergenceError(f"torus residual {torus.residual_norm:.3e} above tol "
                               f"{qp.tol:.1e}", where)


def continue_torus(formulation: QuasiPeriodicBalance, start: TorusSolution, target: float, *,
                   ds: float = 0.05, ds_min: float = 1e-5, ds_max: float = 0.5,
                   max_points: int = 200, direction="amplitude",
                   lam_scale: float | None = None, max_corrector: int = 12) -> TorusBranch:
    """Pseudo-arclength continuation of a torus in λ from ``start`` until λ reaches ``target``
    (the last point solved there at fixed λ). ``direction``: 'amplitude' (the way the anchor
    amplitude grows: away from a Neimark–Sacker point) or ±1 (λ increasing / decreasing).
    Arclength in z = (y, ω₂/ω₁, λ/``lam_scale``) (default scale max(|λ₀|, 1e-3)); steps
    ``ds`` in [ds_min, ds_max], grown ×1.5 after a corrector of ≤ 4 iterations, halved on
    failure. Every point has ‖R‖∞ ≤ tol. Returns a :class:`TorusBranch` (status 'complete',
    'ds_min', 'max_points' or 'collapsed')."""
    qp = formulation
    lam0 = float(start.parameter)
    ls = float(lam_scale) if lam_scale is not None else max(abs(lam0), 1e-3)
    ys = np.ones(qp.n_unknowns)
    ys[-1] = max(qp.speed_of(lam0) / qp.nu, 1e-9)
    tr = Tracer(qp, ys, ls, qp.tol, int(max_corrector))
    z = qp.pack(start)
    x = np.append(z / ys, lam0 / ls)
    content0 = qp.torus_content(z)
    t_prev = np.zeros(x.size)
    if direction == "amplitude":
        t_prev[qp.amp_index] = 1.0
    elif direction in (1, -1):
        t_prev[-1] = float(direction)
    else:
        raise ValueError(f"direction must be 'amplitude', 1 or -1, got {direction!r}")
    R, A = tr.eval(x)
    t, _ = tr.tangent(A, t_prev)
    points = [start]
    status, message = "max_points", f"{max_points} points reached"
    side0 = np.sign(lam0 - target)
    e_lam = np.zeros(x.size)
    force_land = False
    e_lam[-1] = 1.0
    while len(points) < max_points:
        x_pred = x + ds * t
        landing = force_land or (side0 != 0 and np.sign(tr.lam(x_pred) - target) != side0)
        force_land = False
        if landing:
            # the step crosses the target: predict onto λ = target, correct at fixed λ
            x_pred = x + (target / ls - x[-1]) / t[-1] * t
            res = tr.correct(x_pred, e_lam)
        else:
            res = tr.correct(x_pred, t)
        if res is None:
            ds *= 0.5
            if ds < ds_min:
                status = "ds_min"
                message = (f"the step fell below ds_min = {ds_min:g} at "
                           f"{qp.parameter.name} = {tr.lam(x):.10g}")
                break
            continue
        xn, _, it, A = res
        zn, lam_n = tr.y(xn), (float(target) if landing else tr.lam(xn))  # landed: exactly
        if not landing and side0 != 0 and np.sign(lam_n - target) != side0:
            # the corrector (not the predictor) crossed the target: land from x instead
            force_land = True
            continue
        if qp.torus_content(zn) < COLLAPSE_SHARE * content0:
            if landing:     # fell onto the periodic orbit: a shorter step
                ds *= 0.5
                continue
            status = "collapsed"
            message = (f"the torus collapsed onto the periodic orbit near "
                       f"{qp.parameter.name} = {lam_n:.10g} (a Neimark-Sacker point)")
            break
        torus = qp.solution(zn, lam_n, iterations=it)
        _check(qp, torus, f"torus at {qp.parameter.name} = {lam_n:.10g}")
        points.append(torus)
        if landing:
            status, message = "complete", f"reached {qp.parameter.name} = {target:.10g}"
            break
        t, _ = tr.tangent(A, t)
        x = xn
        if it <= 4:
            ds = min(1.5 * ds, ds_max)
    names = list(qp.system.outputs)
    amps = np.array([[p.amplitudes()[k] for k in names] for p in points]).reshape(-1, len(names))
    return TorusBranch(parameter_name=qp.parameter.name, nu=qp.nu,
                       parameters=np.array([p.parameter for p in points]),
                       speeds=np.array([p.speed for p in points]),
                       omega2=np.array([p.omega2 for p in points]), amplitudes=amps,
                       residual_norms=np.array([p.residual_norm for p in points]),
                       pairs=qp.pairs.copy(),
                       coefficients=np.array([p.coefficients for p in points]),
                       output_names=names, outputs={k: list(v) for k, v in
                                                    qp.system.outputs.items()},
                       status=status, message=message, target=float(target))
