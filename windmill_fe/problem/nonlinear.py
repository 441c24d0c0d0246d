"""NonlinearProblem: linear system + nonlinear elements + excitation — what every solver consumes.

Equation of motion (seed 3.1):  M q'' + (C + Ω G) q' + K q = f_u(φ, Ω, Ω̇) + f_0 + f_nl(q, q', φ)
with φ the reference spool angle (each spool turns at ratio_s·φ). Arrays are time-last.

The nonlinear DOFs (the union of every nonlinear element's DOFs) are numbered once: ``nl_index``
holds their global indices; :meth:`evaluate_nl` works on that subset (the shape solvers and the
exact condensation want), :meth:`force` on full vectors.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.sparse as sp

from windmill_fe.system.assembly import LinearSystem, dof_keys
from windmill_fe.element import AssemblyContext, is_nonlinear
from windmill_fe.element.motion import SpoolState, cos_sin, phase_slice, spool_motion  # noqa: F401 (re-exported)
from windmill_fe.errors import ModelError, Problem


@dataclass(frozen=True)
class SpeedLaw:
    """Reference speed Ω(t) [rad/s], angle φ(t) = ∫Ω dt [rad] and Ω̇(t) [rad/s²]."""

    omega: Callable[[np.ndarray], np.ndarray]
    phi: Callable[[np.ndarray], np.ndarray]
    omega_dot: Callable[[np.ndarray], np.ndarray]
    #: Ω as a function of φ (for solvers that evaluate forces at angles, not times: HBM/AFT);
    #: None if the law does not define it (then pass ``speed=`` explicitly).
    omega_of_phi: Callable[[np.ndarray], np.ndarray] | None = None

    @classmethod
    def constant(cls, speed: float, phi0: float = 0.0) -> "SpeedLaw":
        s = float(speed)
        return cls(Ramp(s, 0.0, phi0, "omega"), Ramp(s, 0.0, phi0, "phi"),
                   Ramp(s, 0.0, phi0, "omega_dot"), Ramp(s, 0.0, phi0, "omega_of_phi"))

    @classmethod
    def ramp(cls, speed0: float, accel: float, phi0: float = 0.0) -> "SpeedLaw":
        """Run-up (accel > 0) or run-down (accel < 0): Ω = Ω0 + Ω̇ t, φ = φ0 + Ω0 t + Ω̇ t²/2."""
        w0, a = float(speed0), float(accel)
        return cls(Ramp(w0, a, phi0, "omega"), Ramp(w0, a, phi0, "phi"),
                   Ramp(w0, a, phi0, "omega_dot"), Ramp(w0, a, phi0, "omega_of_phi"))


class Ramp:
    """One function of the law Ω = Ω0 + Ω̇ t (Ω̇ = 0: constant speed) — ``omega`` Ω(t),
    ``phi`` φ(t) = φ0 + Ω0 t + Ω̇ t²/2, ``omega_dot`` Ω̇(t), ``omega_of_phi`` Ω(φ) from
    Ω² = Ω0² + 2 Ω̇ (φ − φ0) on the branch with the sign of Ω0. A module-level class rather than
    a lambda, so that problems pickle for process-based executors."""

    def __init__(self, w0: float, accel: float, phi0: float, kind: str):
        self.w0, self.a, self.phi0, self.kind = float(w0), float(accel), float(phi0), kind

    def __call__(self, x):
        x = np.asarray(x, float)
        w0, a = self.w0, self.a
        if self.kind == "omega":
            return np.full_like(x, w0) if a == 0 else w0 + a * x
        if self.kind == "phi":
            return self.phi0 + w0 * x + 0.5 * a * x ** 2 if a else self.phi0 + w0 * x
        if self.kind == "omega_dot":
            return np.full_like(x, a)
        if a == 0:
            return np.full_like(x, w0)
        w2 = np.maximum(w0 * w0 + 2.0 * a * (x - self.phi0), 0.0)
        return np.copysign(np.sqrt(w2), w0 if w0 else a)


class NonlinearProblem:
    """The linear system, its nonlinear elements and the excitation at a given speed law."""

    def __init__(self, system: LinearSystem, elements: Sequence | None = None,
                 speed: float | SpeedLaw | None = None):
        if elements is None:
            elements = [e for e in (system.model.elements if system.model else []) if
                        is_nonlinear(e)]
        self.system = system
        self.elements = list(elements)
        self.spool_names = list(system.spool_ratio)
        self.speed_law = speed if isinstance(speed, SpeedLaw) else SpeedLaw.constant(
            speed if speed is not None else (system.model.reference_speed if system.model else 0.0))
        if system.model is not None:  # elements cache their geometry once coordinates are known
            ctx = AssemblyContext(system.model.coords, system.model.spool_ratio)
            problems = [system.model.problem(getattr(el, "yaml_path", "elements"),
                                             f"{el.name}: {key}: {msg}")
                        for el in self.elements for key, msg in el.check(ctx)]
            if problems:
                raise ModelError(problems)
        locs = []
        for el in self.elements:
            keys = dof_keys(list(el.dofs()))
            g = system.dof_map.lookup(keys)
            locs.append(g)
        allg = np.concatenate(locs) if locs else np.zeros(0, np.int64)
        self.nl_index = np.unique(allg[allg >= 0])
        # per element: positions of its DOFs in nl_index (-1 for constrained DOFs: held at 0)
        self._pos = [np.where(g >= 0, np.searchsorted(self.nl_index, np.maximum(g, 0)), -1)
                     for g in locs]
        # one element whose DOFs are exactly the nonlinear DOFs in order: no gather/scatter
        self._single = (len(self._pos) == 1 and
                        np.array_equal(self._pos[0], np.arange(len(self.nl_index))))

    @classmethod
    def from_model(cls, model, speed=None) -> "NonlinearProblem":
        from windmill_fe.system.assembly import assemble
        return cls(assemble(model), speed=speed)

    @property
    def n(self) -> int:
        return self.system.n

    @property
    def n_nl(self) -> int:
        return len(self.nl_index)

    @property
    def explicitly_speed_dependent(self) -> bool:
        """Whether any element's forces read the spin speeds at frozen states
        (:attr:`NonlinearElement.explicitly_speed_dependent`, default True)."""
        return any(getattr(el, "explicitly_speed_dependent", True) for el in self.elements)

    def speed_at(self, phi) -> np.ndarray:
        """Reference speed Ω at reference angle(s) φ, from the speed law."""
        law = self.speed_law
        if law.omega_of_phi is None:
            raise ValueError("this speed law does not give Ω(φ): pass speed= explicitly")
        return np.asarray(law.omega_of_phi(np.atleast_1d(np.asarray(phi, float))), float)

    def phases(self, phi, speed=None) -> SpoolState:
        """Each spool's angle and speed for reference angle(s) φ and reference speed(s) Ω
        (default: Ω(φ) of the speed law): {spool: ratio_s φ} with ``.speed`` {spool: ratio_s Ω}."""
        phi = np.atleast_1d(np.asarray(phi, float))
        omega = self.speed_at(phi) if speed is None else np.broadcast_to(
            np.asarray(speed, float), phi.shape)
        return SpoolState.make(phi, omega, self.system.spool_ratio)

    # --- nonlinear forces ---------------------------------------------------------------
    def evaluate_nl(self, q_nl, v_nl, phi, jacobian: bool = True, speed=None,
                    compact: bool = False):
        """Forces on the nonlinear DOFs: f (n_nl, n_t) and, if asked, ∂f/∂q, ∂f/∂v
        (n_nl, n_nl, n_t), for states on the nonlinear DOFs (n_nl, n_t), reference angle φ and
        reference speed Ω (scalar or (n_t,); default: Ω(φ) of the speed law). ``compact``:
        the Jacobians as the one element's CompactJacobian where it offers them
        (``evaluate_compact``, windmill_fe/element/compact.py), else the dense arrays."""
        q_nl = np.atleast_2d(np.asarray(q_nl, float))
        v_nl = np.atleast_2d(np.asarray(v_nl, float))
        nt = q_nl.shape[1]
        if speed is not None and np.ndim(speed) == 0 and np.shape(phi) == (nt,):
            # one speed for all samples (the HBM): SpoolState.make's result without its
            # broadcasting (a third of an HBM evaluation's element call on one contact DOF)
            phi = np.array(phi, float)
            omega = np.full(nt, float(speed))
            ratios = self.system.spool_ratio or {}
            phase = SpoolState({s: r * phi for s, r in ratios.items()},
                               {s: r * omega for s, r in ratios.items()}, phi, omega)
        else:
            phase = self.phases(np.broadcast_to(np.asarray(phi, float), (nt,)),
                                None if speed is None else np.broadcast_to(
                                    np.asarray(speed, float), (nt,)))
        if self._single:
            el = self.elements[0]
            out = (el.evaluate_compact(q_nl, v_nl, phase) if compact and jacobian
                   and el.evaluate_compact is not None else None)
            return out if out is not None else el.evaluate(q_nl, v_nl, phase, jacobian=jacobian)
        f = np.zeros((self.n_nl, nt))
        Ju = np.zeros((self.n_nl, self.n_nl, nt)) if jacobian else None
        Jv = np.zeros((self.n_nl, self.n_nl, nt)) if jacobian else None
        for el, pos in zip(self.elements, self._pos):
            ok = pos >= 0
            u = np.zeros((len(pos), nt)); v = np.zeros((len(pos), nt))
            u[ok] = q_nl[pos[ok]]; v[ok] = v_nl[pos[ok]]
            fe, ju, jv = el.evaluate(u, v, phase, jacobian=jacobian)
            np.add.at(f, pos[ok], fe[ok])
            if jacobian:
                p = pos[ok]
                Ju[np.ix_(p, p)] += ju[np.ix_(ok, ok)]
                Jv[np.ix_(p, p)] += jv[np.ix_(ok, ok)]
        return f, Ju, Jv

    def force(self, q, v, phi, speed=None) -> np.ndarray:
        """Nonlinear force on all DOFs, (n, n_t), for full states q, v (n, n_t)."""
        q = np.asarray(q, float).reshape(self.n, -1)
        v = np.asarray(v, float).reshape(self.n, -1)
        f = np.zeros_like(q)
        if self.n_nl:
            f[self.nl_index] = self.evaluate_nl(q[self.nl_index], v[self.nl_index], phi,
                                                jacobian=False, speed=speed)[0]
        return f

    def external_force(self, t) -> np.ndarray:
        """f_u(t) + f_0, (n, n_t), along the speed law."""
        t = np.atleast_1d(np.asarray(t, float))
        law = self.speed_law
        f = self.system.unbalance_force(law.phi(t), law.omega(t), law.omega_dot(t))
        if self.system.f0 is not None:
            f += self.system.f0[:, None]
        return f

    # --- first-order form for ODE solvers ------------------------------------------------
    def first_order(self):
        """The first-order form of this problem: :func:`~windmill_fe.problem.reduced.
        full_coordinates` (the unreduced problem behind the ReducedProblem interface, identity
        basis), built once per set of system matrices (a matrix of ``system`` replaced, e.g. by
        a parameter, builds it anew) and following this problem's speed law. Needs a regular
        mass matrix (x = [q, q'])."""
        sysm = self.system
        key = (sysm, sysm.M, sysm.C, sysm.K, sysm.f0, *sysm.G.values())  # held: ids stay unique
        form, built_for = self.__dict__.get("_first_order", (None, ()))
        if form is None or len(built_for) != len(key) or any(
                a is not b for a, b in zip(built_for, key)):
            if np.any(np.abs(self.system.M.diagonal()) == 0):
                raise ModelError([Problem("the mass matrix is singular (massless DOFs): the "
                                          "first-order form needs a reduction that condenses "
                                          "them (windmill_fe.system.reduction)", path="elements")])
            from windmill_fe.problem.reduced import full_coordinates
            form = full_coordinates(self)
            self._first_order = (form, key)
        form.speed_law = self.speed_law
        return form

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_first_order", None)  # a cache (factorisations): rebuilt on demand
        return state

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """x' for x = [q, q'] (2n,), SciPy's ``fun(t, y)``: the one first-order form
        (:meth:`ReducedProblem.rhs <windmill_fe.problem.reduced.ReducedProblem.rhs>` on the
        identity basis, :meth:`first_order`)."""
        return self.first_order().rhs(t, x)

    def rhs_jacobian(self, t: float, x: np.ndarray) -> sp.csr_matrix:
        """∂x'/∂x as a sparse (2n, 2n) matrix (SciPy's ``jac``), of :meth:`rhs`."""
        return sp.csr_matrix(self.first_order().rhs_jacobian(t, x))
