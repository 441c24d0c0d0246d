"""Exudyn as the alternative multibody backend (issue 21): the same problem integrated by
Exudyn's solvers, returned as our :class:`~windmill_fe.results.time.TimeHistory`.

Registered as the time-integration methods ``exudyn-rk44`` (classical Runge–Kutta 4, fixed
step), ``exudyn-dopri5`` (Dormand–Prince 5(4), step-size control by rtol/atol) and
``exudyn-genalpha`` (Exudyn's generalized-α, spectral radius ρ∞, Newton with our analytic
Jacobian) — ``integrate(problem, ..., method="exudyn-rk44")`` or ``windmill simulate MODEL
--method exudyn-rk44``. Install with ``pip install -e ".[exudyn]"`` (the compiled module needs
the libGL and libX11 shared libraries).

The Exudyn model (:func:`build_exudyn`) of the problem in the coordinates integrated (physical,
or reduced: modal truncation / Craig–Bampton, exactly as the native integrators choose them) is
one ``NodeGenericODE2`` holding every coordinate and one ``ObjectGenericODE2``:

    M q'' + D_ref q' + K q = f_user(t, q, q')                               (seed 3.1)
    D_ref = C + Ω_ref G,  Ω_ref = Ω(t0)
    f_user = Φᵀ(f_u(φ, Ω, Ω̇) + f_0) − (Ω(t) − Ω_ref) G q' + Φ_nlᵀ f_nl(Φ_nl q, Φ_nl q', φ, Ω)

with φ = ∫Ω dt and Ω(t), Ω̇(t) of the speed law (run-up / run-down), the unbalance of spool s
(ratio r, angle θ = rφ + phase) F_y + i F_z = m e (Ω_s² − i Ω̇_s) e^{iθ} (LinearSystem.unbalance_force).
M, K, D_ref are constant ``MatrixContainer`` s: dense arrays for dense coordinates, SciPy **CSR**
for sparse ones (Exudyn silently transposes a CSC matrix, which flips the sign of G; COO is
rejected), K and D in the same format. The contact forces come from the elements themselves,
one sample per call of the force user function: through their compiled per-sample kernels
(:mod:`windmill_fe.element.kernels`, route ``'kernel'``, the fastest) where every element has
one and numba is installed, else through the problem's vectorized ``evaluate_nl`` (route
``'evaluate'``). For the implicit solver a ``jacobianUserFunction`` returns the exact
f_ODE2·(−∂f_user/∂q) + f_ODE2_t·(−∂f_user/∂q') from the elements' ∂f/∂u, ∂f/∂v (Exudyn adds
K and D_ref itself: the constant matrices are never differentiated numerically).

Headless and quiet: no renderer (``SC.renderer.Start()`` aborts the process without a display:
never called), no solution file, sensors stored in memory only; nothing is written into the
working directory. The sensor records q and q' at every step; the outputs are sampled from them
at the native sample times (uniform in φ) by cubic Hermite interpolation (O(h⁴)), the same rule
as the native fixed-step integrators.

Massless coordinates (e.g. the seed's case A, γ_m = 0) make M singular: the explicit solvers
cannot integrate them and Exudyn's generalized-α does not treat them as first-order DOFs, so they
are refused with a clear message (integrate them with the native ``generalized_alpha``, or give
them a small mass).
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import CubicHermiteSpline

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.time import TimeHistory, stored_rows
from windmill_fe.solvers.integration_common import initial_state, integration_form
from windmill_fe.solvers.time import fixed_step_size, resolve_span

__all__ = ["METHODS", "integrate_exudyn", "build_exudyn", "ExudynModel", "require_exudyn",
           "rk44", "dopri5", "genalpha"]

#: registered method name -> Exudyn DynamicSolverType name
METHODS = {"exudyn-rk44": "RK44", "exudyn-dopri5": "DOPRI5",
           "exudyn-genalpha": "GeneralizedAlpha"}
ROUTES = ("auto", "kernel", "evaluate")
#: how f_user reaches Exudyn: a Python callback, or Exudyn's symbolic user function
#: (:mod:`windmill_fe.backends.exudyn_symbolic`, evaluated in C++; ring contacts only)
USER_FUNCTIONS = ("python", "symbolic")

#: keywords of windmill_fe.solvers.time.integrate that only the native integrators use; given a
#: value other than their default they are refused (ValueError), never silently ignored
_NATIVE_ONLY = {"compiled": (None, False), "max_cuts": (10,), "newton_tol": (1e-3,),
                "max_newton": (12,)}


def require_exudyn():
    """The ``exudyn`` module, or ImportError saying how to install it."""
    try:
        import exudyn
    except ImportError as e:
        raise ImportError(
            "the Exudyn backend needs the optional package 'exudyn' (pip install -e '.[exudyn]' "
            "or pip install exudyn; its compiled module needs the libGL and libX11 shared "
            f"libraries): {e}") from e
    return exudyn


# ============================================================================ model

class ExudynModel:
    """The Exudyn system of one problem form: ``SC``, ``mbs``, the node, the object and the
    sensors; :meth:`solve` runs one of :data:`METHODS`. Built by :func:`build_exudyn`."""

    def __init__(self, exu, SC, mbs, node, obj, sensors, forcing, route):
        self.exu, self.SC, self.mbs, self.node, self.obj = exu, SC, mbs, node, obj
        self.sensors, self.forcing, self.route = sensors, forcing, route

    def solve(self, method, t0, t1, *, steps=None, rho_inf=0.8, rtol=1e-4, atol=1e-6,
              first_step=None, settings=None):
        """Integrate from t0 to t1 [s]: ``steps`` fixed steps (RK44, generalized-α) or, for
        DOPRI5, rtol/atol with the largest step (t1 − t0)/steps and ``first_step``. ``settings``: extra SimulationSettings as {'timeIntegration.newton.
        relativeTolerance': 1e-10, ...}. Returns (success, message, stats, t, q, v) with the
        sensor's time and state at every step."""
        exu = self.exu
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.startTime, ti.endTime = float(t0), float(t1)
        ti.numberOfSteps = int(steps)
        ti.verboseMode = 0
        ti.stepInformation = 0
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = 0.0          # every step, in memory (storeInternal)
        ti.generalizedAlpha.spectralRadius = float(rho_inf)
        ti.generalizedAlpha.computeInitialAccelerations = True
        if method == "exudyn-dopri5":
            ti.automaticStepSize = True
            ti.relativeTolerance, ti.absoluteTolerance = float(rtol), float(atol)
            if first_step is not None:
                ti.initialStepSize = float(first_step)
        else:
            ti.automaticStepSize = False
        if method == "exudyn-genalpha":
            # Exudyn's modified Newton (its default): our analytic Jacobian, recomputed only
            # when the convergence slows — 4.5× faster than a full Newton on 100 coordinates
            # (benchmarks/backends.py), the same steps to the Newton tolerance
            ti.newton.useModifiedNewton = True
            ti.newton.relativeTolerance = 1e-10
            ti.newton.absoluteTolerance = 1e-12
        for key, value in (settings or {}).items():
            obj = ss
            *path, last = key.split(".")
            for p in path:
                obj = getattr(obj, p)
            if not hasattr(obj, last):
                raise ValueError(f"Exudyn SimulationSettings has no {key!r}")
            setattr(obj, last, value)
        solver_type = getattr(exu.DynamicSolverType, METHODS[method])
        message = ""
        try:
            with _quiet_console(exu):
                success = bool(self.mbs.SolveDynamic(ss, solverType=solver_type,
                                                     storeSolver=True))
        except KeyboardInterrupt:
            raise
        except Exception as e:  # Exudyn raises on solver failures (Newton, step size)
            success, message = False, f"Exudyn {METHODS[method]} failed: {e}"
        err = self.forcing.error
        if err is not None:   # an exception inside a user function (Exudyn only reports it)
            if isinstance(err, KeyboardInterrupt):
                raise err
            success, message = False, f"Exudyn {METHODS[method]}: user function failed: {err!r}"
        it = self.mbs.sys["dynamicSolver"].it
        stats = dict(nfev=self.forcing.nfev, njev=self.forcing.njev,
                     nlu=int(it.newtonJacobiCount), n_steps=int(it.currentStepIndex) - 1,
                     newton_steps=int(it.newtonStepsCount),
                     rejected=int(it.rejectedAutomaticStepSizeSteps))
        dq = self.mbs.GetSensorStoredData(self.sensors[0])
        dv = self.mbs.GetSensorStoredData(self.sensors[1])
        t = dq[:, 0]
        if not success and t.size:
            message += f" (last step completed at t = {t[-1]:.6g} s)"
        if success and not message:
            message = (f"Exudyn {METHODS[method]}: {stats['n_steps']} steps to t = "
                       f"{t[-1]:.6g} s, {stats['newton_steps']} Newton iterations, "
                       f"{stats['rejected']} rejected steps" if t.size else "Exudyn: no steps")
        return success, message, stats, t, dq[:, 1:].T, dv[:, 1:].T


class _quiet_console:
    """Exudyn's console output off while it solves (errors come back as exceptions)."""

    def __init__(self, exu):
        self.exu = exu

    def __enter__(self):
        self.before = self.exu.config.printToConsole
        self.exu.config.printToConsole = False

    def __exit__(self, *exc):
        self.exu.config.printToConsole = self.before


class _Forcing:
    """f_user(t, q, q') and its Jacobian for the ObjectGenericODE2 user functions (one sample
    per call; ``q``, ``q_t`` arrive as Python lists)."""

    def __init__(self, form, t0, route, sparse):
        self.form = form
        law = form.speed_law
        self.law = law
        self.ramp = _ramp_parameters(law)
        t0a = np.array([float(t0)])
        self.w_ref = float(law.omega(t0a)[0])
        red = form.reduced
        n = form.n
        self.n, self.sparse = n, sparse
        D, K = form.linear_at(self.w_ref)
        self.D_ref, self.K = D, K
        constant_speed = self.ramp is not None and self.ramp[1] == 0.0
        if red.speed_dependent and not constant_speed:
            raise ValueError("the Exudyn backend needs speed-independent matrices (besides the "
                             "gyroscopic Ω G) for a speed law that varies: use a native "
                             "integrator")
        G = red.matrices_at(self.w_ref)[3]
        self.G = None
        if not constant_speed and (sp.issparse(G) and G.nnz or not sp.issparse(G) and np.any(G)):
            self.G = sp.csr_matrix(G) if sp.issparse(G) else np.asarray(G, float)
        self._setup_unbalance()
        B = form.nl_basis
        self.B = sp.csr_matrix(B) if sp.issparse(B) else np.asarray(B, float)
        self.BT = self.B.T.tocsr() if sp.issparse(self.B) else np.ascontiguousarray(self.B.T)
        self.select = _selection(self.B)   # Φ_nl a row selection (physical coordinates)
        self.n_nl = form.n_nl
        self.single = None
        self.route = self._choose_route(route)
        self.nfev = self.njev = 0
        self.error = None

    # --- set-up -------------------------------------------------------------------------
    def _setup_unbalance(self):
        """Per spool ratio r: vectors (a_r, b_r) with Φᵀ f_u = Σ_r Re ζ_r a_r + Im ζ_r b_r,
        ζ_r = (r²Ω² − i r Ω̇) e^{i r φ}; checked against ``form.external_force``."""
        form = self.form
        red = form.reduced
        sysm = red.system
        P = red.basis
        groups: dict = {}
        for u in getattr(sysm, "unbalances", []):
            py = np.asarray(_dense(P[[u.iy]])).ravel()
            pz = np.asarray(_dense(P[[u.iz]])).ravel()
            c = u.me * np.exp(1j * u.phase)
            a, b = groups.setdefault(float(u.ratio), [np.zeros(self.n), np.zeros(self.n)])
            a += c.real * py + c.imag * pz
            b += -c.imag * py + c.real * pz
        self.unb = [(r, a, b) for r, (a, b) in groups.items()]
        self.ratios = [r for r in groups]
        self.AB = np.ascontiguousarray(np.stack([v for a, b in groups.values() for v in (a, b)],
                                                axis=1)) if groups else np.zeros((self.n, 0))
        f0 = getattr(sysm, "f0", None)
        self.f0 = np.zeros(self.n) if f0 is None else np.asarray(red.project(f0), float).ravel()
        # the same forcing as the native integrators (their ReducedProblem.external_force)
        law = self.law
        for t in (0.0, 0.37, 1.91):
            ref = form.external_force(t)[:, 0]
            phi, om, od = (float(law.phi(np.array([t]))[0]), float(law.omega(np.array([t]))[0]),
                           float(law.omega_dot(np.array([t]))[0]))
            f = self.external(phi, om, od)
            if np.abs(f - ref).max() > 1e-12 * (np.abs(ref).max() + 1e-300):
                raise RuntimeError("Exudyn backend: the unbalance forcing does not reproduce "
                                   "the problem's external force")

    def _choose_route(self, route):
        if route not in ROUTES:
            raise ValueError(f"force_route must be one of {', '.join(ROUTES)} (got {route!r})")
        if not self.n_nl or route == "evaluate":
            return "evaluate"
        from windmill_fe.solvers.marching import compiled_kernels
        kern = compiled_kernels(self.form)
        if kern is None:
            if route == "kernel":
                raise ValueError("force_route='kernel' needs numba and a compiled kernel for "
                                 "every nonlinear element: use 'evaluate'")
            return "evaluate"
        pos = [kern.pos[kern.poff[e]:kern.poff[e + 1]] for e in range(len(kern.functions))]
        self.kernels = [(fn, kern.fp[kern.foff[e]:kern.foff[e + 1]],
                         kern.ip[kern.ioff[e]:kern.ioff[e + 1]], p, np.asarray(p >= 0),
                         np.zeros(p.size), np.zeros((p.size, p.size)),
                         np.zeros((p.size, p.size)))
                        for e, (fn, p) in enumerate(zip(kern.functions, pos))]
        self.single = self.kernels[0] if (len(self.kernels) == 1 and np.array_equal(
            pos[0], np.arange(self.n_nl))) else None
        return "kernel"

    # --- evaluation ---------------------------------------------------------------------
    def speed(self, t):
        """(φ, Ω, Ω̇) at t (plain floats; closed form for constant / ramp laws)."""
        r = self.ramp
        if r is not None:
            w0, a, p0 = r
            return p0 + w0 * t + 0.5 * a * t * t, w0 + a * t, a
        tt = np.array([t])
        law = self.law
        return float(law.phi(tt)[0]), float(law.omega(tt)[0]), float(law.omega_dot(tt)[0])

    def external(self, phi, om, od):
        """Φᵀ(f_u + f_0) at (φ, Ω, Ω̇): Σ_r Re ζ_r a_r + Im ζ_r b_r + f_0 (plain-float ζ_r)."""
        z = []
        for r in self.ratios:
            w2, wd = r * r * om * om, r * od
            c, s_ = math.cos(r * phi), math.sin(r * phi)
            z += (w2 * c + wd * s_, w2 * s_ - wd * c)
        return self.f0 + self.AB @ z if z else self.f0.copy()

    def nonlinear(self, qn, vn, phi, om, jac):
        """(f, Ju, Jv) on the physical nonlinear DOFs for one sample."""
        if self.route == "evaluate":
            f, Ju, Jv = self.form.evaluate_nl(qn[:, None], vn[:, None], phi, jacobian=jac,
                                              speed=om)
            return f[:, 0], (Ju[:, :, 0] if jac else None), (Jv[:, :, 0] if jac else None)
        if self.single is not None:   # one element on exactly the nonlinear DOFs, in order
            fn, fp, ip, _, _, fl, Jul, Jvl = self.single
            fn(qn, vn, phi, om, fp, ip, fl, Jul, Jvl, jac)
            return fl, (Jul if jac else None), (Jvl if jac else None)
        nn = qn.size
        f = np.zeros(nn)
        Ju = np.zeros((nn, nn)) if jac else None
        Jv = np.zeros((nn, nn)) if jac else None
        for fn, fp, ip, pos, ok, fl, Jul, Jvl in self.kernels:
            p = pos[ok]
            ul = np.zeros(pos.size); vl = np.zeros(pos.size)
            ul[ok] = qn[p]; vl[ok] = vn[p]
            fn(ul, vl, phi, om, fp, ip, fl, Jul, Jvl, jac)
            f[p] += fl[ok]
            if jac:
                Ju[np.ix_(p, p)] += Jul[np.ix_(ok, ok)]
                Jv[np.ix_(p, p)] += Jvl[np.ix_(ok, ok)]
        return f, Ju, Jv

    def force(self, mbs, t, item, q, q_t):
        """forceUserFunction: f_user(t, q, q')."""
        try:
            self.nfev += 1
            phi, om, od = self.speed(t)
            f = self.external(phi, om, od)
            if self.G is not None:
                f = f - (om - self.w_ref) * (self.G @ np.asarray(q_t))
            if self.n_nl:
                q = np.asarray(q); v = np.asarray(q_t)
                sel = self.select
                if sel is not None:
                    fn = self.nonlinear(q[sel], v[sel], phi, om, False)[0]
                    f[sel] += fn
                else:
                    fn = self.nonlinear(self.B @ q, self.B @ v, phi, om, False)[0]
                    f = f + self.BT @ fn
            return f
        except BaseException as e:  # noqa: B036 — Exudyn swallows it: keep it for solve()
            self.error = self.error or e
            raise

    def jacobian(self, mbs, t, item, q, q_t, fODE2, fODE2_t):
        """jacobianUserFunction: f_ODE2·(−∂f_user/∂q) + f_ODE2_t·(−∂f_user/∂q')."""
        try:
            self.njev += 1
            phi, om, od = self.speed(t)
            J = None
            if self.n_nl:
                q = np.asarray(q); v = np.asarray(q_t)
                _, Ju, Jv = self.nonlinear(self.B @ q, self.B @ v, phi, om, True)
                Jn = -(fODE2 * Ju + fODE2_t * Jv)
                J = self.BT @ sp.csr_matrix(Jn) @ self.B if self.sparse else \
                    self.BT @ Jn @ self.B
            if self.G is not None:
                g = (fODE2_t * (om - self.w_ref)) * self.G
                J = g if J is None else J + g
            if J is None:
                J = sp.csr_matrix((self.n, self.n)) if self.sparse else np.zeros((self.n, self.n))
            if self.sparse:
                mc = self.exu_matrix(sp.csr_matrix(J))
                return mc
            return np.asarray(J)
        except BaseException as e:  # noqa: B036
            self.error = self.error or e
            raise


def _ramp_parameters(law):
    """(Ω0, Ω̇, φ0) of a constant or ramp :class:`SpeedLaw` (checked against the law at a few
    times), or None (any other law: evaluated through its functions)."""
    fn = getattr(law, "omega", None)
    w0, a, p0 = (getattr(fn, k, None) for k in ("w0", "a", "phi0"))
    if not all(isinstance(x, float) for x in (w0, a, p0)):
        return None
    t = np.array([0.0, 0.7, 3.1])
    ok = (np.allclose(law.omega(t), w0 + a * t, rtol=1e-14, atol=0)
          and np.allclose(law.phi(t), p0 + w0 * t + 0.5 * a * t * t, rtol=1e-14, atol=1e-300)
          and np.allclose(law.omega_dot(t), a, rtol=0, atol=0))
    return (w0, a, p0) if ok else None


def _dense(A):
    return A.toarray() if sp.issparse(A) else np.asarray(A)


def _selection(B):
    """Column indices j_i if Φ_nl picks coordinates (row i = e_{j_i}, as in physical
    coordinates), else None."""
    Bd = _dense(B)
    if Bd.size == 0 or not np.all((Bd == 0) | (Bd == 1)) or np.any(Bd.sum(axis=1) != 1):
        return None
    return np.ascontiguousarray(np.argmax(Bd, axis=1))


def build_exudyn(form, t0, q0, v0, route="auto", jacobian=True, user_functions="python"):
    """The Exudyn system (:class:`ExudynModel`) of a problem form (a
    :class:`~windmill_fe.problem.reduced.ReducedProblem`) with initial state (q0, v0) at t0.
    ``jacobian`` False leaves out the jacobianUserFunction (Exudyn then differentiates the whole
    object numerically, constant matrices included: for comparisons only). ``user_functions``
    'python' (a callback per force evaluation) or 'symbolic' (Exudyn's symbolic user function,
    :mod:`~windmill_fe.backends.exudyn_symbolic`; ValueError where it does not apply)."""
    if user_functions not in USER_FUNCTIONS:
        raise ValueError(f"user_functions must be one of {', '.join(USER_FUNCTIONS)} "
                         f"(got {user_functions!r})")
    exu = require_exudyn()
    from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, SensorNode

    if form.massless_idx.size:
        raise ValueError(
            f"the Exudyn backend cannot integrate massless coordinates ({form.massless_idx.size}"
            " with zero mass, e.g. a massless stator): their rows make Exudyn's mass matrix "
            "singular (explicit solvers) and its generalized-α has no first-order DOFs. Use the "
            "native method='generalized_alpha' (or 'Radau'), or give them a small mass")
    red = form.reduced
    sparse = bool(red.sparse)
    forcing = _Forcing(form, t0, route, sparse)

    def matrix(A):
        """Dense array, or a sparse MatrixContainer from CSR (never CSC: Exudyn transposes it)."""
        if not sparse:
            return np.ascontiguousarray(_dense(A), dtype=float)
        mc = exu.MatrixContainer()
        mc.SetWithSparseMatrix(sp.csr_matrix(A))
        return mc

    forcing.exu_matrix = matrix
    M = red.M if not red.speed_dependent else red.matrices_at(forcing.w_ref)[0]
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    n = form.n
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n,
                                       initialCoordinates=[float(x) for x in q0],
                                       initialCoordinates_t=[float(x) for x in v0],
                                       numberOfODE2Coordinates=n))
    keep = None
    force = forcing.force
    if user_functions == "symbolic":
        from windmill_fe.backends.exudyn_symbolic import symbolic_force
        force, keep = symbolic_force(exu, mbs, forcing)
    obj = mbs.AddObject(ObjectGenericODE2(
        nodeNumbers=[node], massMatrix=matrix(M), stiffnessMatrix=matrix(forcing.K),
        dampingMatrix=matrix(forcing.D_ref), forceUserFunction=force,
        jacobianUserFunction=forcing.jacobian if jacobian else 0,
        visualization={"show": False, "color": [-1.0] * 4, "triangleMesh": [],
                       "showNodes": False, "graphicsDataUserFunction": 0}))
    sensors = [mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True, writeToFile=False,
                                        outputVariableType=kind))
               for kind in (exu.OutputVariableType.Coordinates,
                            exu.OutputVariableType.Coordinates_t)]
    mbs.Assemble()
    model = ExudynModel(exu, SC, mbs, node, obj, sensors, forcing, forcing.route)
    model.user_functions, model.symbolic = user_functions, (force, keep)
    return model


# ============================================================================ integrate

def integrate_exudyn(problem, t_span=None, x0=None, *, method: str = "exudyn-rk44",
                     n_revolutions: float | None = None, speed_law=None, rtol: float = 1e-4,
                     atol: float = 1e-6, max_step: float | None = None,
                     first_step: float | None = None, samples_per_rev: int = 64, t_eval=None,
                     dt: float | None = None, steps_per_rev: int = 128, rho_inf: float = 0.8,
                     reduced=None, dofs="all", store_velocity: bool = False,
                     progress: bool | None = None, raise_on_failure: bool = False,
                     force_route: str = "auto", jacobian: bool = True,
                     user_functions: str = "python", settings: dict | None = None,
                     **native) -> TimeHistory:
    """Integrate ``problem`` (a NonlinearProblem or ReducedProblem) with Exudyn — the
    arguments and the result of :func:`windmill_fe.solvers.time.integrate`.

    ``method`` one of :data:`METHODS`. ``dt`` / ``steps_per_rev`` the fixed step of RK44 and
    generalized-α (2π / (|Ω|max · steps_per_rev)); for DOPRI5 ``rtol``, ``atol`` control the
    step, its largest step is ``max_step`` (default that fixed step) and its first
    ``first_step``. ``rho_inf`` the spectral radius of generalized-α. ``force_route``
    'auto' | 'kernel' | 'evaluate' (see the module doc); ``jacobian`` False: no
    jacobianUserFunction (Exudyn's numerical Jacobian; comparisons only). ``user_functions``
    'python' | 'symbolic': the force as a Python callback or as Exudyn's symbolic user function
    (ring contacts, constant / ramp speed; the Jacobian stays Python; stats 'nfev' then counts
    the Python calls only). ``settings`` extra Exudyn
    SimulationSettings by dotted name. The native-only keywords (``compiled``,
    ``newton_tol``, ``max_newton``, ``max_cuts``) are accepted at their defaults and refused
    otherwise. Failure: ``success=False`` with the samples up to there (``raise_on_failure``:
    ConvergenceError with the time)."""
    wall0 = _time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"unknown Exudyn method {method!r}: expected one of "
                         f"{', '.join(METHODS)}")
    for key, value in native.items():
        if key not in _NATIVE_ONLY:
            raise TypeError(f"integrate_exudyn() got an unexpected keyword argument {key!r}")
        if not any(value is d or value == d for d in _NATIVE_ONLY[key]):
            raise ValueError(f"{key}={value!r} applies to the native integrators only, not to "
                             f"method={method!r}")
    if max_step is not None and method != "exudyn-dopri5":
        raise ValueError(f"max_step applies to adaptive methods, not to {method!r} (give dt)")
    form = integration_form(problem, reduced, speed_law)
    law = form.speed_law
    t0, t1, t_eval = resolve_span(law, t_span, n_revolutions, t_eval, samples_per_rev)
    q0, v0 = initial_state(form, x0, t0)
    rows, outs, labels = stored_rows(form.reduced.system, form.nl_index, dofs)
    # the fixed step (RK44, generalized-α), or DOPRI5's largest step
    h = fixed_step_size(law, t0, t1, dt if max_step is None else max_step, steps_per_rev)
    steps = max(int(round((t1 - t0) / h)), 1)

    from windmill_fe.progress import Progress
    model = build_exudyn(form, t0, q0, v0, force_route, jacobian, user_functions)
    with Progress(f"integrate ({method})", enabled=progress, heartbeat=True):
        success, message, stats, ts, Qs, Vs = model.solve(
            method, t0, t1, steps=steps, rho_inf=rho_inf, rtol=rtol, atol=atol,
            first_step=first_step, settings=settings)
    finite = np.isfinite(Qs).all(axis=0) & np.isfinite(Vs).all(axis=0)
    if not finite.all():
        bad = int(np.argmin(finite))
        success = False
        message = (f"the state became non-finite at t = {ts[bad]:.6g} s (the march diverged: a "
                   "step too large for the contact stiffness, or an unbounded response); "
                   "samples up to there are kept")
        ts, Qs, Vs = ts[:bad], Qs[:, :bad], Vs[:, :bad]
    if ts.size and ts[-1] < t1 - 1e-9 * max(abs(t1), 1.0) and success:
        success, message = False, f"Exudyn stopped at t = {ts[-1]:.6g} s before t1 = {t1:.6g} s"
    if not success and raise_on_failure:
        raise ConvergenceError(message, f"time integration ({method}) at t = "
                               f"{ts[-1] if ts.size else t0:.6g} s")
    # the steps the sensor recorded (a repeated time: the initial values written twice)
    keep = np.concatenate([[True], np.diff(ts) > 0]) if ts.size else np.zeros(0, bool)
    ts, Qs, Vs = ts[keep], Qs[:, keep], Vs[:, keep]
    te = t_eval[t_eval <= (ts[-1] + 1e-12 * max(abs(ts[-1]), 1.0) if ts.size else -np.inf)]
    if ts.size >= 2:   # cubic Hermite in (q, q') per step; q' sampled as its derivative
        spline = CubicHermiteSpline(ts, Qs, Vs, axis=1)
        Q = spline(te)
        V = spline.derivative()(te) if store_velocity else None
    else:
        Q = Qs[:, :te.size]
        V = Vs[:, :te.size] if store_velocity else None
    q_phys = form.reduced.expand(Q, rows)
    v_phys = form.reduced.expand(V, rows) if V is not None else None
    return TimeHistory.from_samples(
        te, q_phys, law.phi(te), law.omega(te), dof_index=rows, dof_labels=labels,
        outputs=outs, v=v_phys, method=method, stats=stats, success=success, message=message,
        reduction=form.reduced.describe(), rtol=rtol, atol=atol,
        step=float("nan") if method == "exudyn-dopri5" else (t1 - t0) / steps,
        wall_time=_time.perf_counter() - wall0)


def rk44(problem, t_span=None, x0=None, **kw) -> TimeHistory:
    """Entry point ``exudyn-rk44``: :func:`integrate_exudyn` with Exudyn's RK44."""
    kw["method"] = "exudyn-rk44"
    return integrate_exudyn(problem, t_span, x0, **kw)


def dopri5(problem, t_span=None, x0=None, **kw) -> TimeHistory:
    """Entry point ``exudyn-dopri5``: :func:`integrate_exudyn` with Exudyn's DOPRI5."""
    kw["method"] = "exudyn-dopri5"
    return integrate_exudyn(problem, t_span, x0, **kw)


def genalpha(problem, t_span=None, x0=None, **kw) -> TimeHistory:
    """Entry point ``exudyn-genalpha``: :func:`integrate_exudyn` with Exudyn's
    generalized-α."""
    kw["method"] = "exudyn-genalpha"
    return integrate_exudyn(problem, t_span, x0, **kw)

